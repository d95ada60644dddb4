//! `quintic::optimal` (free knots) on a toy constraint: a disc obstacle in joint space,
//! certified here rigorously by dense samples and the clearance's Lipschitz bound.

use quintic::{
    ConfigConstraint, Limits, LinearCoupling, OptimalOptions, QuinticError, Spline, SplineOptions,
    rest_to_rest, smooth, smooth_coupled,
};

mod disc;
use disc::{DISC, Disc, MARGIN, certified_clear};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

/// Coupling residual allowed along the motion (rad).
const COUPLING_TOL: f64 = 1e-9;

/// `quintic::optimal` through `points` round `disc`, every step certified by the rigorous
/// clearance certificate (`vmax` 2 rad/s, as `limits`).
fn certified_optimal(
    points: &[Vec<f64>],
    lim: &[Limits],
    disc: &Disc,
    couplings: &[LinearCoupling],
    options: &OptimalOptions,
) -> Spline {
    let mut certify = |s: &Spline| certified_clear(s, disc, 2.0);
    quintic::optimal(points, lim, disc, couplings, options, &mut certify).unwrap()
}

/// The default options with the clearance margin of the certificate.
fn with_margin() -> OptimalOptions {
    OptimalOptions {
        clearance_margin: MARGIN,
        ..OptimalOptions::default()
    }
}

/// `coupling` holds at 101 samples of every piece of `s`.
fn assert_coupling_holds(s: &Spline, coupling: &LinearCoupling) {
    for seg in s.trajectory().segments() {
        for k in 0..=100 {
            let t = seg.duration() * f64::from(k) / 100.0;
            let q: Vec<f64> = seg.joints().iter().map(|p| p.position(t)).collect();
            assert!(
                coupling.residual(&q).abs() <= COUPLING_TOL,
                "{}",
                coupling.residual(&q)
            );
        }
    }
}

fn limits(dof: usize) -> Vec<Limits> {
    (0..dof).map(|_| Limits::new(2.0, 1.0).unwrap()).collect()
}

fn waypoints() -> Vec<Vec<f64>> {
    vec![
        vec![0.0, 0.0],
        vec![0.3, 0.35],
        vec![0.7, 0.35],
        vec![1.0, 0.0],
    ]
}

fn r2r_total(points: &[Vec<f64>], limits: &[Limits]) -> f64 {
    points
        .windows(2)
        .map(|w| rest_to_rest::min_common_duration(&w[0], &w[1], limits).unwrap())
        .sum()
}

#[test]
fn disc_obstacle_free_knots_are_clear_certified_and_faster_than_rest_to_rest() {
    let points = waypoints();
    let lim = limits(2);
    let mut calls = 0;
    let mut certify = |s: &Spline| {
        calls += 1;
        certified_clear(s, &DISC, 2.0)
    };
    let options = OptimalOptions {
        clearance_margin: MARGIN,
        ..OptimalOptions::default()
    };
    let s = quintic::optimal(&points, &lim, &DISC, &[], &options, &mut certify).unwrap();
    assert!(calls >= 1);
    assert!(certified_clear(&s, &DISC, 2.0));
    let min_clearance = s
        .trajectory()
        .sample(1000.0)
        .unwrap()
        .iter()
        .map(|x| DISC.clearance(&x.position))
        .fold(f64::INFINITY, f64::min);
    eprintln!("smallest clearance {min_clearance:.4} rad");
    // The obstacle is active: the motion runs along it.
    assert!(min_clearance < 10.0 * MARGIN);
    assert!(s.report().limit_ratio <= 1.0);
    for seg in s.trajectory().segments() {
        for (q, l) in seg.joints().iter().zip(&lim) {
            assert!(q.max_abs_velocity().magnitude() <= l.velocity);
            assert!(q.max_abs_acceleration().magnitude() <= l.acceleration);
        }
    }
    // Ends fixed, interior knots free (their number adaptive).
    assert_eq!(s.waypoints()[0], points[0]);
    assert_eq!(s.waypoints().last(), points.last());
    let r2r = r2r_total(&points, &lim);
    assert!(s.total_duration() < r2r, "{} vs {r2r}", s.total_duration());
    let fixed = smooth(&points, &lim, &SplineOptions::default()).unwrap();
    assert!(s.total_duration() <= fixed.total_duration());
    // The subproblems' work is counted: every subproblem solved at least one QP, each QP
    // took at least one interior-point iteration and had rows.
    let counts = s.counts();
    assert!(s.report().iterations >= 1);
    assert!(counts.qp_solves >= s.report().iterations - s.report().solver_failures);
    assert!(counts.interior_point_iterations >= counts.qp_solves as u64);
    assert!(counts.rows >= counts.qp_solves as u64);
    eprintln!(
        "free knots {:.4} s, fixed knots {:.4} s, rest-to-rest {r2r:.4} s, {:?}",
        s.total_duration(),
        fixed.total_duration(),
        s.report()
    );
}

#[test]
fn couplings_hold_along_the_whole_motion() {
    // Joint 2 mirrors joint 0: q0 + q2 = 0.
    let disc = Disc { dof: 3, ..DISC };
    let points: Vec<Vec<f64>> = waypoints()
        .iter()
        .map(|p| vec![p[0], p[1], -p[0]])
        .collect();
    let lim = limits(3);
    let coupling = LinearCoupling::new(vec![1.0, 0.0, 1.0], 0.0).unwrap();
    let s = certified_optimal(
        &points,
        &lim,
        &disc,
        std::slice::from_ref(&coupling),
        &OptimalOptions::default(),
    );
    assert!(s.total_duration() < r2r_total(&points, &lim));
    assert_coupling_holds(&s, &coupling);
}

#[test]
fn interior_waypoints_that_break_a_coupling_are_moved_onto_it() {
    // q0 + q2 = 0 at the ends; the interior waypoints break it by 0.2 and -0.15 rad (a
    // path planned without the coupling).
    let disc = Disc { dof: 3, ..DISC };
    let mut points: Vec<Vec<f64>> = waypoints()
        .iter()
        .map(|p| vec![p[0], p[1], -p[0]])
        .collect();
    points[1][2] += 0.2;
    points[2][0] -= 0.15;
    let lim = limits(3);
    let coupling = LinearCoupling::new(vec![1.0, 0.0, 1.0], 0.0).unwrap();
    let s = certified_optimal(
        &points,
        &lim,
        &disc,
        std::slice::from_ref(&coupling),
        &OptimalOptions::default(),
    );
    assert_eq!(s.report().projected_waypoints, 2, "{:?}", s.report());
    assert_coupling_holds(&s, &coupling);
    // The ends are the given ones, and the motion beats rest-to-rest through the moved
    // waypoints (each moved by the residual over the coefficients' norm, along them).
    let ends = s.waypoints();
    assert_eq!(ends[0], points[0]);
    assert_eq!(ends[ends.len() - 1], points[3]);
    let moved: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            let r = coupling.residual(p) / 2.0;
            vec![p[0] - r, p[1], p[2] - r]
        })
        .collect();
    assert!(s.total_duration() < r2r_total(&moved, &lim));
    // Without the coupling nothing moves.
    let free = certified_optimal(&points, &lim, &disc, &[], &OptimalOptions::default());
    assert_eq!(free.report().projected_waypoints, 0);
}

#[test]
fn a_weighted_coupling_between_joints_of_other_limits_holds_along_the_whole_motion() {
    // 2 q0 + q2 = 0, joint 2 with other limits than joint 0: the elimination's factor
    // (coefficients and the ratio of the joints' variable scales) is not 1 here.
    let disc = Disc { dof: 3, ..DISC };
    let points: Vec<Vec<f64>> = waypoints()
        .iter()
        .map(|p| vec![p[0], p[1], -2.0 * p[0]])
        .collect();
    let mut lim = limits(3);
    lim[2] = Limits::new(3.0, 1.7).unwrap();
    let coupling = LinearCoupling::new(vec![2.0, 0.0, 1.0], 0.0).unwrap();
    let s = certified_optimal(
        &points,
        &lim,
        &disc,
        std::slice::from_ref(&coupling),
        &OptimalOptions::default(),
    );
    assert!(s.total_duration() < r2r_total(&points, &lim));
    // The knots moved (not only the seed's), and the coupling holds everywhere.
    assert!(s.report().accepted_steps > 0, "{:?}", s.report());
    assert_coupling_holds(&s, &coupling);
}

#[test]
fn a_straight_line_through_the_obstacle_is_bent_clear() {
    let lim = limits(2);
    // 2.5 cm off the disc's centre at its middle (exactly through the centre the
    // clearance's gradient points along the line, and bending has no side to push to).
    let through = vec![vec![0.0, 0.0], vec![1.0, 0.05]];
    let s = certified_optimal(&through, &lim, &DISC, &[], &with_margin());
    assert_eq!(s.report().seed, quintic::SeedKind::BentLine);
    assert!(certified_clear(&s, &DISC, 2.0));
    assert!(s.report().limit_ratio <= 1.0);
    // It goes around: some sample leaves the line by more than the disc's radius.
    let off = s
        .trajectory()
        .sample(100.0)
        .unwrap()
        .iter()
        .map(|x| x.position[1].abs())
        .fold(0.0, f64::max);
    assert!(off > DISC.radius, "{off}");
    // Never faster than physics: joint 0 moves 1 rad at 1 rad/s², bang-bang 2 s.
    assert!(s.total_duration() >= 2.0, "{}", s.total_duration());
    eprintln!(
        "bent straight line {:.4} s, {:?}",
        s.total_duration(),
        s.report()
    );
}

#[test]
fn a_seed_through_the_obstacle_or_a_broken_coupling_is_an_error() {
    let lim = limits(2);
    // The start inside the disc: nothing can clear.
    let inside = vec![vec![0.5, 0.0], vec![1.0, 0.0]];
    let mut yes = |_: &Spline| true;
    assert!(matches!(
        quintic::optimal(
            &inside,
            &lim,
            &DISC,
            &[],
            &OptimalOptions::default(),
            &mut yes
        ),
        Err(QuinticError::SeedInfeasible { .. })
    ));
    let coupling = LinearCoupling::new(vec![1.0, 1.0], 0.0).unwrap();
    assert!(matches!(
        quintic::optimal(
            &waypoints(),
            &lim,
            &DISC,
            &[coupling],
            &OptimalOptions::default(),
            &mut yes
        ),
        // The goal (distinct waypoint 3, residual 1) breaks it; the interior ones would
        // be moved onto it.
        Err(QuinticError::CouplingViolated { waypoint: 3, .. })
    ));
    let mut no = |_: &Spline| false;
    assert!(matches!(
        quintic::optimal(
            &waypoints(),
            &lim,
            &DISC,
            &[],
            &OptimalOptions::default(),
            &mut no
        ),
        Err(QuinticError::SeedInfeasible { .. })
    ));
}

#[test]
fn a_stalled_stage_stops_early_within_one_percent_of_the_patient_run() {
    let points = waypoints();
    let lim = limits(2);
    // The stall rule alone (the stage rule of `stage_trust_radius` off in both runs).
    let run = |stall_tolerance: f64| {
        let options = OptimalOptions {
            stall_tolerance,
            stage_trust_radius: 0.0,
            ..with_margin()
        };
        certified_optimal(&points, &lim, &DISC, &[], &options)
    };
    let patient = run(0.0);
    let stalling = run(OptimalOptions::default().stall_tolerance);
    // Independently certified, both of them.
    assert!(certified_clear(&patient, &DISC, 2.0));
    assert!(certified_clear(&stalling, &DISC, 2.0));
    // Fewer subproblems (the patient run crawls at the end of each stage), and a total
    // within 1 % of the patient run's (each stage may stop a little early; the knot
    // insertion then starts from there).
    assert!(
        stalling.report().iterations < patient.report().iterations,
        "{:?} vs {:?}",
        stalling.report(),
        patient.report()
    );
    let (a, b) = (stalling.total_duration(), patient.total_duration());
    assert!(a <= b * (1.0 + 1e-2), "stalling {a} s vs patient {b} s");
    eprintln!(
        "stalling {a:.5} s in {} subproblems, patient {b:.5} s in {}",
        stalling.report().iterations,
        patient.report().iterations
    );
}

#[test]
fn a_collapsed_stage_hands_over_to_more_knots_within_one_percent() {
    let points = waypoints();
    let lim = limits(2);
    // With the stage rule at `stage_trust_radius`, at most `max_knots` interior knots; the
    // stall rule off in every run, so that the stage rule alone ends a crawling stage.
    let run = |stage_trust_radius: f64, max_knots: usize| {
        let options = OptimalOptions {
            stage_trust_radius,
            max_knots,
            stall_tolerance: 0.0,
            ..with_margin()
        };
        certified_optimal(&points, &lim, &DISC, &[], &options)
    };
    let rule = OptimalOptions::default().stage_trust_radius;
    let max_knots = OptimalOptions::default().max_knots;
    let without = run(0.0, max_knots);
    let with = run(rule, max_knots);
    assert!(certified_clear(&without, &DISC, 2.0));
    assert!(certified_clear(&with, &DISC, 2.0));
    let (a, b) = (with.total_duration(), without.total_duration());
    eprintln!(
        "stage rule {a:.5} s in {} subproblems, without {b:.5} s in {}",
        with.report().iterations,
        without.report().iterations
    );
    assert!(
        with.report().iterations < without.report().iterations,
        "{:?} vs {:?}",
        with.report(),
        without.report()
    );
    assert!(a <= b * (1.0 + 1e-2), "stage rule {a} s vs without {b} s");
    // Where no stage can follow (no knots to add), the rule never applies.
    let initial = OptimalOptions::default().initial_knots;
    let (on, off) = (run(rule, initial), run(0.0, initial));
    assert_eq!(on.report().iterations, off.report().iterations);
    assert_eq!(
        on.total_duration().to_bits(),
        off.total_duration().to_bits()
    );
}

#[test]
fn stall_options_out_of_range_are_typed_errors() {
    let mut yes = |_: &Spline| true;
    for (options, field) in [
        (
            OptimalOptions {
                stall_iterations: 0,
                ..OptimalOptions::default()
            },
            "stall_iterations",
        ),
        (
            OptimalOptions {
                stall_tolerance: 1.0,
                ..OptimalOptions::default()
            },
            "stall_tolerance",
        ),
        (
            OptimalOptions {
                stall_tolerance: f64::NAN,
                ..OptimalOptions::default()
            },
            "stall_tolerance",
        ),
        (
            OptimalOptions {
                stage_tolerance: 1.0,
                ..OptimalOptions::default()
            },
            "stage_tolerance",
        ),
        (
            OptimalOptions {
                stage_tolerance: -1e-9,
                ..OptimalOptions::default()
            },
            "stage_tolerance",
        ),
    ] {
        let err =
            quintic::optimal(&waypoints(), &limits(2), &DISC, &[], &options, &mut yes).unwrap_err();
        assert!(
            matches!(err, QuinticError::InvalidOption { field: f, .. } if f == field),
            "{err:?}"
        );
    }
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

/// Seeded scenes (3-5 waypoints along a bump, a disc of random centre and radius below
/// it): the result always passes the rigorous certificate and the limits, and wherever
/// `smooth` through the same waypoints is clear too, `optimal` is never slower than it.
#[test]
fn optimal_is_never_slower_than_smooth_on_a_seeded_set_of_scenes() {
    let lim = limits(2);
    let options = OptimalOptions {
        max_total_iterations: 200,
        ..with_margin()
    };
    let mut compared = 0;
    for seed in 0..6u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = 3 + (rng.next_u64() % 3) as usize;
        let points: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                let x = k as f64 / (n - 1) as f64;
                vec![
                    x,
                    0.3 * (std::f64::consts::PI * x).sin() + uniform(&mut rng, -0.05, 0.05),
                ]
            })
            .collect();
        let disc = Disc {
            dof: 2,
            center: [uniform(&mut rng, 0.3, 0.7), uniform(&mut rng, -0.3, -0.15)],
            radius: uniform(&mut rng, 0.05, 0.1),
        };
        let fixed = smooth(&points, &lim, &SplineOptions::default()).unwrap();
        let mut certify = |s: &Spline| certified_clear(s, &disc, 2.0);
        let Ok(opt) = quintic::optimal(&points, &lim, &disc, &[], &options, &mut certify) else {
            continue;
        };
        assert!(certified_clear(&opt, &disc, 2.0), "seed {seed}: not clear");
        assert!(opt.report().limit_ratio <= 1.0);
        if certified_clear(&fixed, &disc, 2.0) {
            compared += 1;
            assert!(
                opt.total_duration() <= fixed.total_duration(),
                "seed {seed}: optimal {} vs smooth {}",
                opt.total_duration(),
                fixed.total_duration()
            );
        }
        eprintln!(
            "seed {seed}: {n} points, smooth {:.4} s, optimal {:.4} s ({} knots)",
            fixed.total_duration(),
            opt.total_duration(),
            opt.waypoints().len()
        );
    }
    assert!(
        compared >= 3,
        "only {compared} scenes where smooth is clear"
    );
}

/// Under a coupling between joints of different limits, `optimal` is never slower than the
/// fixed-knot optimum that keeps the coupling (`smooth_coupled`): with a certificate that
/// refuses every motion whose knots left the waypoints (so no free-knot step is ever
/// taken), and with the default one.
#[test]
fn optimal_is_never_slower_than_the_coupled_smooth_motion() {
    // Joint 2 follows joint 0 (q2 = q0) under looser limits.
    let disc = Disc { dof: 3, ..DISC };
    let points: Vec<Vec<f64>> = waypoints().iter().map(|p| vec![p[0], p[1], p[0]]).collect();
    let lim = vec![
        Limits::new(2.0, 1.0).unwrap(),
        Limits::new(2.0, 1.0).unwrap(),
        Limits::new(3.0, 2.0).unwrap(),
    ];
    let coupling = LinearCoupling::new(vec![1.0, 0.0, -1.0], 0.0).unwrap();
    let couplings = std::slice::from_ref(&coupling);
    let fixed = smooth_coupled(&points, &lim, couplings, &SplineOptions::default()).unwrap();
    assert!(certified_clear(&fixed, &disc, 2.0));
    let on_waypoints = |s: &Spline| {
        s.waypoints().len() == points.len()
            && s.waypoints()
                .iter()
                .zip(&points)
                .all(|(a, b)| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12))
    };
    for knots_fixed in [true, false] {
        let mut certify =
            |s: &Spline| certified_clear(s, &disc, 2.0) && (!knots_fixed || on_waypoints(s));
        let s = quintic::optimal(
            &points,
            &lim,
            &disc,
            couplings,
            &with_margin(),
            &mut certify,
        )
        .unwrap();
        // The same motion re-certified may come out longer by the certificate's scale
        // nudges (1e-14 relative, doubling, at most 16 times: below 1e-9); the gap this
        // guards against is 5 % here (2.9051 s against 2.7684 s).
        assert!(
            s.total_duration() <= fixed.total_duration() * (1.0 + 1e-9),
            "knots fixed {knots_fixed}: optimal {} s, smooth_coupled {} s",
            s.total_duration(),
            fixed.total_duration()
        );
        assert!(certify(&s));
        assert_coupling_holds(&s, &coupling);
    }
}
