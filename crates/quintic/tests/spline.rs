//! `quintic::smooth` on the paper's experiment 2 and on random waypoint sets: certified by
//! exact extrema (re-checked here with the plain per-piece extrema and by dense sampling),
//! positions exact at the knots, C2 at every knot, at rest at both ends, never slower than
//! the rest-to-rest seed. `quintic::smooth_coupled` (the paper's tool held vertical):
//! every coupling's residual, the limits and the knots re-checked by dense sampling.

use proptest::prelude::*;
use quintic::{
    DurationSearch, Limits, LinearCoupling, QuinticError, SMOOTH_COUPLING_TOLERANCE, SeedKind,
    Spline, SplineOptions, State, StopReason, min_common_duration, rest_to_rest, smooth,
    smooth_coupled, via_point_velocities,
};
use test_support::parse_csv;

/// Experiment 2's joint angles (deg), one row per path point: the `joints` field of
/// `cargo run --release -p pickup-pipeline -- plan scenarios/paper/general-obstacle.toml
/// --json` at commit 323653f (the paper's Table 5 to within 0.005°).
const EXPERIMENT2: &str = include_str!("data/experiment2_joints_deg.csv");

/// Table 1 velocity limits (°/s), acceleration limits (°/s²) and the brief's jerk limits
/// (°/s³).
const VMAX_DEG: [f64; 5] = [120.0, 120.0, 120.0, 150.0, 150.0];
const AMAX_DEG: [f64; 5] = [50.0, 50.0, 50.0, 75.0, 75.0];
const JMAX_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

/// Targets of experiment 2 (s): a nonlinear optimiser reached 3.42 s without a jerk limit.
const TARGET_TOTAL: f64 = 3.45;
const TARGET_TOTAL_WITH_JERK: f64 = 3.68;
/// The pipeline's via-point heuristic on experiment 2 (`timing.motion = "via"`), s.
const VIA_HEURISTIC_TOTAL: f64 = 4.73;

/// Position error allowed at a knot (rad): the boundary state is returned exactly.
const KNOT_POSITION_TOL: f64 = 1e-12;
/// Velocity / acceleration jump allowed at a knot, relative to the limit (rounding of the
/// two polynomials evaluated at the join).
const CONTINUITY_TOL: f64 = 1e-9;
/// Relative rounding allowed when comparing totals with the rest-to-rest closed form.
const TOTAL_TOL: f64 = 1e-12;
/// Rounds of the via-point iteration after its first (durations from velocities and
/// back), as the pipeline's `timing.motion = "via"`.
const VIA_ROUNDS: usize = 50;
/// Relative change of every duration below which the via-point iteration stops.
const VIA_CONVERGENCE: f64 = 1e-9;
/// Rounds without a faster motion after which the via-point iteration stops, as the
/// pipeline's.
const VIA_PATIENCE: usize = 20;
/// Dense sampling per piece for the sampling re-check of the limits.
const SAMPLES_PER_PIECE: usize = 200;

fn experiment2() -> Vec<Vec<f64>> {
    parse_csv(EXPERIMENT2)
        .into_iter()
        .map(|r| r.values.iter().map(|d| d.to_radians()).collect())
        .collect()
}

fn table1(jerk: bool) -> Vec<Limits> {
    (0..5)
        .map(|j| {
            let l = Limits::new(VMAX_DEG[j].to_radians(), AMAX_DEG[j].to_radians()).unwrap();
            if jerk {
                l.with_jerk(JMAX_DEG[j].to_radians()).unwrap()
            } else {
                l
            }
        })
        .collect()
}

/// The rest-to-rest total, computed here from the closed form.
fn rest_to_rest_total(points: &[Vec<f64>], limits: &[Limits]) -> f64 {
    points
        .windows(2)
        .map(|w| rest_to_rest::min_common_duration(&w[0], &w[1], limits).unwrap())
        .sum()
}

/// Evaluates the `n`-th derivative of `c0 + c1 t + … + c5 t⁵` at `t`.
fn derivative_at(c: &[f64; 6], n: usize, t: f64) -> f64 {
    let mut acc = 0.0;
    for k in (n..6).rev() {
        let falling: f64 = (k - n + 1..=k).map(|x| x as f64).product();
        acc = acc * t + c[k] * falling;
    }
    acc
}

/// Every property the brief asks of a result, re-checked without trusting `smooth`.
fn check(spline: &Spline, points: &[Vec<f64>], limits: &[Limits]) {
    let traj = spline.trajectory();
    let dof = limits.len();
    // Certified: the exact extrema of every piece within the limits.
    for seg in traj.segments() {
        for (q, l) in seg.joints().iter().zip(limits) {
            let p = q.peaks();
            assert!(p.velocity.magnitude() <= l.velocity, "velocity {p:?}");
            assert!(
                p.acceleration.magnitude() <= l.acceleration,
                "acceleration {p:?}"
            );
            if let Some(jerk) = l.jerk {
                assert!(p.jerk.magnitude() <= jerk, "jerk {p:?}");
            }
            // Independent of the root finder: dense samples of the real-time polynomial.
            let c = q.coefficients();
            for k in 0..=SAMPLES_PER_PIECE {
                let t = q.duration() * k as f64 / SAMPLES_PER_PIECE as f64;
                assert!(derivative_at(&c, 1, t).abs() <= l.velocity * (1.0 + CONTINUITY_TOL));
                assert!(derivative_at(&c, 2, t).abs() <= l.acceleration * (1.0 + CONTINUITY_TOL));
            }
        }
    }
    assert!(spline.report().limit_ratio <= 1.0);
    // Positions exact at the knots, at their knot times.
    assert_eq!(spline.knot_times().len(), points.len());
    for (k, p) in points.iter().enumerate() {
        let s = traj.sample_at(spline.knot_times()[k]);
        for (j, (got, want)) in s.position.iter().zip(p).enumerate() {
            assert!(
                (got - want).abs() <= KNOT_POSITION_TOL,
                "knot {k} joint {j}: {got} vs {want}"
            );
        }
    }
    // C2: both sides of every join, from the real-time coefficients.
    for w in traj.segments().windows(2) {
        for (j, l) in limits.iter().enumerate() {
            let (a, b) = (&w[0].joints()[j], &w[1].joints()[j]);
            let (ca, cb) = (a.coefficients(), b.coefficients());
            let h = a.duration();
            for (n, scale) in [(0, 1.0), (1, l.velocity), (2, l.acceleration)] {
                let gap = (derivative_at(&ca, n, h) - derivative_at(&cb, n, 0.0)).abs();
                assert!(
                    gap <= CONTINUITY_TOL * scale.max(1.0),
                    "derivative {n} jumps {gap}"
                );
            }
        }
    }
    // At rest at both ends.
    let first = &traj.segments()[0].joints();
    let last = &traj.segments()[traj.segments().len() - 1].joints();
    for j in 0..dof {
        let (c0, c1) = (first[j].coefficients(), last[j].coefficients());
        let h = last[j].duration();
        assert!(derivative_at(&c0, 1, 0.0).abs() <= f64::EPSILON);
        assert!(derivative_at(&c0, 2, 0.0).abs() <= f64::EPSILON);
        assert!(derivative_at(&c1, 1, h).abs() <= CONTINUITY_TOL * limits[j].velocity);
        assert!(derivative_at(&c1, 2, h).abs() <= CONTINUITY_TOL * limits[j].acceleration);
        assert!(spline.velocities()[0][j] == 0.0 && spline.accelerations()[0][j] == 0.0);
        let n = points.len() - 1;
        assert!(spline.velocities()[n][j] == 0.0 && spline.accelerations()[n][j] == 0.0);
    }
    // Never slower than the seed, nor than rest-to-rest.
    let r2r = rest_to_rest_total(points, limits);
    assert!(spline.total_duration() <= r2r * (1.0 + TOTAL_TOL));
    assert!(spline.total_duration() <= spline.report().seed_total);
    let sum: f64 = spline.durations().iter().sum();
    assert!((sum - spline.total_duration()).abs() <= TOTAL_TOL * sum);
}

/// The via-point timing of `points`, computed here as the pipeline's
/// `timing.motion = "via"` does: heuristic via velocities, zero accelerations, every
/// segment the shortest common duration for its boundary states (a general search, not
/// the spline code), iterated toward a fixed point, the fastest round kept (the iteration
/// often cycles) and the iteration stopped after `VIA_PATIENCE` rounds without a faster
/// one. Repeated points are merged first (the
/// spline passes them at one instant). `None` when the via motion does not exist (a
/// heuristic velocity over its limit) or the path does not move.
fn via_point_total(points: &[Vec<f64>], limits: &[Limits]) -> Option<f64> {
    let mut distinct: Vec<Vec<f64>> = vec![points[0].clone()];
    for p in &points[1..] {
        if p != distinct.last().unwrap() {
            distinct.push(p.clone());
        }
    }
    if distinct.len() < 2 {
        return None;
    }
    let search = DurationSearch::default();
    let time_all = |velocities: &[Vec<f64>]| -> Option<Vec<f64>> {
        distinct
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let states = |k: usize, p: &[f64]| -> Vec<State> {
                    p.iter()
                        .zip(&velocities[k])
                        .map(|(&x, &v)| State::new(x, v, 0.0))
                        .collect()
                };
                min_common_duration(&states(i, &w[0]), &states(i + 1, &w[1]), limits, &search).ok()
            })
            .collect()
    };
    let rest = vec![vec![0.0; limits.len()]; distinct.len()];
    let mut durations = time_all(&rest)?;
    let mut best = f64::INFINITY;
    let mut stale = 0;
    for _ in 0..=VIA_ROUNDS {
        let velocities = via_point_velocities(&distinct, &durations).ok()?;
        let next = time_all(&velocities)?;
        let change = next
            .iter()
            .zip(&durations)
            .map(|(a, b)| ((a - b) / b).abs())
            .fold(0.0, f64::max);
        durations = next;
        let total: f64 = durations.iter().sum();
        if total < best {
            best = total;
            stale = 0;
        } else {
            stale += 1;
        }
        if change < VIA_CONVERGENCE || stale >= VIA_PATIENCE {
            break;
        }
    }
    Some(best)
}

#[test]
fn via_point_total_of_experiment2_is_the_pipelines() {
    // The helper above reproduces `timing.motion = "via"` (4.73 s in the pipeline).
    let total = via_point_total(&experiment2(), &table1(false)).unwrap();
    assert!((total - VIA_HEURISTIC_TOTAL).abs() < 0.01, "{total}");
}

#[test]
fn acceleration_is_continuous_at_every_knot_of_experiment2_with_jerk() {
    // Both sides of every knot from the pieces' own evaluation (not the stored knot
    // states): the end of piece i and the start of piece i + 1.
    let points = experiment2();
    let limits = table1(true);
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    let segments = s.trajectory().segments();
    assert_eq!(segments.len(), points.len() - 1);
    for (i, w) in segments.windows(2).enumerate() {
        for (j, l) in limits.iter().enumerate() {
            let (left, right) = (&w[0].joints()[j], &w[1].joints()[j]);
            let h = left.duration();
            let jump = (left.acceleration(h) - right.acceleration(0.0)).abs();
            assert!(
                jump <= CONTINUITY_TOL * l.acceleration,
                "knot {} joint {j}: acceleration jumps by {jump}",
                i + 1
            );
            let jump = (left.velocity(h) - right.velocity(0.0)).abs();
            assert!(jump <= CONTINUITY_TOL * l.velocity, "velocity jumps {jump}");
        }
    }
}

#[test]
fn experiment2_smooth_meets_the_target_and_is_certified() {
    let points = experiment2();
    assert_eq!(points.len(), 10);
    let limits = table1(false);
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    check(&s, &points, &limits);
    assert!(s.total_duration() <= TARGET_TOTAL, "{}", s.total_duration());
    assert!(s.total_duration() < VIA_HEURISTIC_TOTAL);
    // Every subproblem solved at least one QP, each with at least one interior-point
    // iteration and more rows than the box alone.
    let c = s.counts();
    assert!(c.qp_solves >= s.report().iterations - s.report().solver_failures);
    assert!(c.interior_point_iterations >= c.qp_solves as u64);
    assert!(c.rows > c.qp_solves as u64);
    assert!(
        matches!(s.report().stop, StopReason::Converged | StopReason::Stalled),
        "{:?}",
        s.report().stop
    );
}

#[test]
fn experiment2_smooth_with_jerk_limit_meets_the_target() {
    let points = experiment2();
    let limits = table1(true);
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    check(&s, &points, &limits);
    assert!(
        s.total_duration() <= TARGET_TOTAL_WITH_JERK,
        "{}",
        s.total_duration()
    );
}

/// The time-allocation seed of experiment 2 (4.645 s when it was added) starts below the
/// pipeline's whole via-point fixed point (4.73 s), and the one subproblem after it is
/// certified and no slower.
#[test]
fn experiment2_starts_from_the_time_allocation_below_the_via_heuristic() {
    let points = experiment2();
    let limits = table1(false);
    let options = SplineOptions {
        max_iterations: 1,
        ..SplineOptions::default()
    };
    let s = smooth(&points, &limits, &options).unwrap();
    check(&s, &points, &limits);
    let r = s.report();
    assert_eq!(r.seed, SeedKind::TimeAllocation);
    assert!(r.seed_total < VIA_HEURISTIC_TOTAL, "{}", r.seed_total);
    assert!(s.total_duration() <= r.seed_total);
}

#[test]
fn iteration_limit_still_returns_a_certified_spline() {
    let points = experiment2();
    let limits = table1(false);
    let options = SplineOptions {
        max_iterations: 3,
        ..SplineOptions::default()
    };
    let s = smooth(&points, &limits, &options).unwrap();
    check(&s, &points, &limits);
    assert_eq!(s.report().stop, StopReason::IterationLimit);
    assert!(s.report().iterations <= 3);
}

/// A subproblem whose first QP predicts less than the tolerance, its step inside the trust
/// region, stops the programme before its correction rounds: experiment 2 with the tool
/// held (as the pipeline runs it) converges, and
/// the same run cut one subproblem short (deterministic: the same subproblems before it)
/// solved exactly one QP fewer and ends at the same spline.
#[test]
fn a_converged_subproblem_skips_its_correction_rounds() {
    let points = experiment2();
    let limits = table1(false);
    let couplings = tool_couplings(&points[0]);
    let converged =
        smooth_coupled(&points, &limits, &couplings, &SplineOptions::default()).unwrap();
    check(&converged, &points, &limits);
    assert_eq!(converged.report().stop, StopReason::Converged);
    let iterations = converged.report().iterations;
    assert!(iterations > 1, "{:?}", converged.report());
    let short = smooth_coupled(
        &points,
        &limits,
        &couplings,
        &SplineOptions {
            max_iterations: iterations - 1,
            ..SplineOptions::default()
        },
    )
    .unwrap();
    assert_eq!(short.report().stop, StopReason::IterationLimit);
    assert_eq!(
        converged.counts().qp_solves,
        short.counts().qp_solves + 1,
        "{:?} / {:?}",
        converged.counts(),
        short.counts()
    );
    assert_eq!(
        converged.total_duration().to_bits(),
        short.total_duration().to_bits()
    );
}

#[test]
fn repeated_waypoints_are_passed_at_the_same_instant() {
    let limits = table1(false)[..2].to_vec();
    let points = vec![
        vec![0.0, 0.0],
        vec![0.3, 0.1],
        vec![0.3, 0.1],
        vec![0.5, -0.2],
    ];
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    check(&s, &points, &limits);
    assert!(s.durations()[1] == 0.0);
    assert_eq!(s.trajectory().segments().len(), 2);
}

#[test]
fn a_path_without_motion_is_an_error() {
    let limits = table1(false)[..2].to_vec();
    let points = vec![vec![0.1, 0.2]; 3];
    assert!(matches!(
        smooth(&points, &limits, &SplineOptions::default()),
        Err(QuinticError::NoMotion { waypoints: 3 })
    ));
}

#[test]
fn bad_input_is_reported() {
    let limits = table1(false)[..2].to_vec();
    let ok = vec![vec![0.0, 0.0], vec![1.0, 1.0]];
    assert!(matches!(
        smooth(&ok[..1], &limits, &SplineOptions::default()),
        Err(QuinticError::TooFew { .. })
    ));
    assert!(matches!(
        smooth(&ok, &limits[..1], &SplineOptions::default()),
        Err(QuinticError::LengthMismatch { .. })
    ));
    let nan = vec![vec![0.0, f64::NAN], vec![1.0, 1.0]];
    assert!(matches!(
        smooth(&nan, &limits, &SplineOptions::default()),
        Err(QuinticError::NonFinite { .. })
    ));
    let bad = SplineOptions {
        min_trust_radius: 0.0,
        ..SplineOptions::default()
    };
    assert!(matches!(
        smooth(&ok, &limits, &bad),
        Err(QuinticError::InvalidOption {
            field: "min_trust_radius",
            ..
        })
    ));
    let bad = SplineOptions {
        stall_iterations: 0,
        ..SplineOptions::default()
    };
    assert!(matches!(
        smooth(&ok, &limits, &bad),
        Err(QuinticError::InvalidOption {
            field: "stall_iterations",
            ..
        })
    ));
    let bad = SplineOptions {
        stall_tolerance: f64::NAN,
        ..SplineOptions::default()
    };
    assert!(matches!(
        smooth(&ok, &limits, &bad),
        Err(QuinticError::InvalidOption {
            field: "stall_tolerance",
            ..
        })
    ));
}

#[test]
fn two_waypoints_give_the_rest_to_rest_optimum() {
    let limits = table1(true)[..2].to_vec();
    let points = vec![vec![0.0, 0.0], vec![0.7, -0.2]];
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    check(&s, &points, &limits);
    let r2r = rest_to_rest_total(&points, &limits);
    assert!((s.total_duration() - r2r).abs() <= TOTAL_TOL * r2r);
    assert_eq!(s.report().stop, StopReason::SinglePiece);
}

#[test]
fn far_from_zero_positions_are_certified_on_the_trajectory_itself() {
    // The certificate is computed from the same states as the returned trajectory, so a
    // large position offset (rounding in p1 - p0) cannot make the final check fail.
    let limits = table1(false)[..2].to_vec();
    let offset = 1e5;
    let points: Vec<Vec<f64>> = [[0.0, 0.0], [0.3, 0.1], [0.7, -0.2], [1.0, 0.0]]
        .iter()
        .map(|p| p.iter().map(|x| x + offset).collect())
        .collect();
    let s = smooth(&points, &limits, &SplineOptions::default()).unwrap();
    assert!(s.report().limit_ratio <= 1.0);
    assert!(s.total_duration() <= rest_to_rest_total(&points, &limits) * (1.0 + TOTAL_TOL));
}

/// A random path: 2..=6 points of 1..=3 joints, each step either repeated, zero for some
/// joints, or random.
fn path() -> impl Strategy<Value = Vec<Vec<f64>>> {
    (1usize..=3, 2usize..=6).prop_flat_map(|(dof, n)| {
        proptest::collection::vec(
            (
                0u8..4,
                proptest::collection::vec(-1.0f64..1.0, dof),
                proptest::collection::vec(proptest::bool::ANY, dof),
            ),
            n - 1,
        )
        .prop_map(move |steps| {
            let mut points = vec![vec![0.0; dof]];
            for (kind, delta, still) in steps {
                let last = points.last().unwrap().clone();
                let next = match kind {
                    0 => last,
                    1 => last
                        .iter()
                        .zip(&delta)
                        .zip(&still)
                        .map(|((p, d), s)| if *s { *p } else { p + d })
                        .collect(),
                    _ => last.iter().zip(&delta).map(|(p, d)| p + d).collect(),
                };
                points.push(next);
            }
            // One joint that never moves, when there is more than one.
            if dof > 1 {
                for p in &mut points {
                    p[dof - 1] = 0.25;
                }
            }
            points
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn random_paths_are_certified_and_never_slower_than_rest_to_rest_or_via(
        points in path(),
        jerk in proptest::bool::ANY,
    ) {
        let limits = table1(jerk)[..points[0].len()].to_vec();
        let options = SplineOptions { max_iterations: 40, ..SplineOptions::default() };
        match smooth(&points, &limits, &options) {
            Ok(s) => {
                check(&s, &points, &limits);
                if let Some(via) = via_point_total(&points, &limits) {
                    prop_assert!(
                        s.total_duration() <= via * (1.0 + TOTAL_TOL),
                        "smooth {} slower than via {via}",
                        s.total_duration()
                    );
                }
            }
            Err(QuinticError::NoMotion { .. }) => {
                prop_assert!(points.windows(2).all(|w| w[0] == w[1]));
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

/// Each joint's tightest position range: from its lowest to its highest waypoint.
fn tight_ranges(points: &[Vec<f64>], limits: &[Limits]) -> Vec<Limits> {
    limits
        .iter()
        .enumerate()
        .map(|(j, l)| {
            let lo = points.iter().map(|p| p[j]).fold(f64::INFINITY, f64::min);
            let hi = points
                .iter()
                .map(|p| p[j])
                .fold(f64::NEG_INFINITY, f64::max);
            l.with_position(lo, hi).unwrap()
        })
        .collect()
}

/// The largest distance (rad) by which any joint leaves its position range over the
/// trajectory, from dense samples of the real-time polynomials (no root finding).
fn range_excess(spline: &Spline, limits: &[Limits]) -> f64 {
    let mut worst = 0.0_f64;
    for seg in spline.trajectory().segments() {
        for (q, l) in seg.joints().iter().zip(limits) {
            let (lo, hi) = l.position.unwrap();
            let c = q.coefficients();
            for k in 0..=SAMPLES_PER_PIECE {
                let t = q.duration() * k as f64 / SAMPLES_PER_PIECE as f64;
                let x = derivative_at(&c, 0, t);
                worst = worst.max(lo - x).max(x - hi);
            }
        }
    }
    worst
}

/// A joint that turns back at the edge of its range, 0 → 0.9 → 1.0 → 0.2 rad with the range
/// [0, 1] rad: unconstrained, the minimum-time spline passes the turning point moving and
/// swings past it; with the range it stays within, certified, slower but still faster
/// than rest-to-rest (measured: 4.6065 s, 4.7194 s, 5.5541 s).
#[test]
fn a_joint_turning_back_at_its_range_edge_stays_within_the_range() {
    let points: Vec<Vec<f64>> = [0.0, 0.9, 1.0, 0.2].iter().map(|&q| vec![q]).collect();
    let free = table1(false)[..1].to_vec();
    let ranged = tight_ranges(&points, &free);
    let options = SplineOptions::default();
    let unconstrained = smooth(&points, &free, &options).unwrap();
    assert!(
        range_excess(&unconstrained, &ranged) > 1e-4,
        "the premise: the unconstrained spline leaves [0, 1] ({})",
        range_excess(&unconstrained, &ranged)
    );
    let s = smooth(&points, &ranged, &options).unwrap();
    check(&s, &points, &ranged);
    assert!(range_excess(&s, &ranged) <= quintic::RANGE_TOLERANCE);
    eprintln!(
        "turning back: unconstrained {:.4} s, within the range {:.4} s, rest-to-rest {:.4} s",
        unconstrained.total_duration(),
        s.total_duration(),
        rest_to_rest_total(&points, &ranged),
    );
    // The range's rows and the knot at its edge held at rest let the programme converge,
    // where rejecting the steps that leave the range alone stalled at the seed.
    assert_eq!(s.report().stop, StopReason::Converged, "{:?}", s.report());
    assert!(s.total_duration() >= unconstrained.total_duration());
    assert!(s.total_duration() < rest_to_rest_total(&points, &ranged));
}

#[test]
fn a_waypoint_outside_its_range_is_an_error_naming_it() {
    let points: Vec<Vec<f64>> = [0.0, 1.2, 0.5].iter().map(|&q| vec![q]).collect();
    let limits = vec![table1(false)[0].with_position(-1.0, 1.0).unwrap()];
    let e = smooth(&points, &limits, &SplineOptions::default()).unwrap_err();
    assert!(
        matches!(e, QuinticError::OutsideRange { ref field, .. } if field == "waypoints[1][0]"),
        "{e}"
    );
    let e = table1(false)[0].with_position(1.0, -1.0).unwrap_err();
    assert!(matches!(e, QuinticError::InvalidRange { .. }), "{e}");
    let e = table1(false)[0].with_position(f64::NAN, 1.0).unwrap_err();
    assert!(e.to_string().contains("position"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Every joint's range as tight as its waypoints allow (each range's ends are
    /// waypoints): the spline stays within, certified, never slower than rest-to-rest.
    #[test]
    fn random_paths_stay_within_their_tightest_ranges(
        points in path(),
        jerk in proptest::bool::ANY,
    ) {
        let limits = tight_ranges(&points, &table1(jerk)[..points[0].len()]);
        let options = SplineOptions { max_iterations: 40, ..SplineOptions::default() };
        match smooth(&points, &limits, &options) {
            Ok(s) => {
                check(&s, &points, &limits);
                prop_assert!(range_excess(&s, &limits) <= quintic::RANGE_TOLERANCE);
                prop_assert!(
                    s.total_duration() <= rest_to_rest_total(&points, &limits) * (1.0 + TOTAL_TOL)
                );
            }
            Err(QuinticError::NoMotion { .. }) => {
                prop_assert!(points.windows(2).all(|w| w[0] == w[1]));
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

/// The tool held vertical: `q2 + q3 + q4` and `q5 - q1` as at `start`.
fn tool_couplings(start: &[f64]) -> Vec<LinearCoupling> {
    [[0.0, 1.0, 1.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0, 1.0]]
        .iter()
        .map(|c| {
            let offset = c.iter().zip(start).map(|(a, q)| a * q).sum();
            LinearCoupling::new(c.to_vec(), offset).unwrap()
        })
        .collect()
}

/// Largest coupling residual (rad) and largest `|v| / vmax`, `|a| / amax` over dense
/// samples of `s`, and the largest position error at the knots.
fn recheck_coupled(s: &Spline, couplings: &[LinearCoupling], limits: &[Limits]) -> [f64; 4] {
    let t = s.trajectory();
    let total = t.total_duration();
    let n = SAMPLES_PER_PIECE * t.segments().len();
    let mut worst = [0.0f64; 4];
    for k in 0..=n {
        let sample = t.sample_at(total * k as f64 / n as f64);
        for c in couplings {
            worst[0] = worst[0].max(c.residual(&sample.position).abs());
        }
        for (j, l) in limits.iter().enumerate() {
            worst[1] = worst[1].max(sample.velocity[j].abs() / l.velocity);
            worst[2] = worst[2].max(sample.acceleration[j].abs() / l.acceleration);
        }
    }
    for (w, &tk) in s.waypoints().iter().zip(s.knot_times()) {
        let p = t.sample_at(tk).position;
        for (a, b) in w.iter().zip(&p) {
            worst[3] = worst[3].max((a - b).abs());
        }
    }
    worst
}

#[test]
fn experiment2_with_the_tool_held_meets_the_targets_and_keeps_the_couplings_everywhere() {
    let points = experiment2();
    let couplings = tool_couplings(&points[0]);
    for (jerk, target) in [(false, TARGET_TOTAL), (true, TARGET_TOTAL_WITH_JERK)] {
        let limits = table1(jerk);
        let held = smooth_coupled(&points, &limits, &couplings, &SplineOptions::default()).unwrap();
        let [residual, v, a, knot] = recheck_coupled(&held, &couplings, &limits);
        assert!(held.total_duration() <= target, "{}", held.total_duration());
        assert!(residual <= 1e-12, "coupling residual {residual} rad");
        assert!(v <= 1.0 + 1e-9 && a <= 1.0 + 1e-9, "{v} {a}");
        assert!(knot <= 1e-12, "{knot}");
        // The free spline does not keep them (the premise: holding the tool is a
        // constraint, which the free optimum breaks between the waypoints).
        let free = smooth(&points, &limits, &SplineOptions::default()).unwrap();
        assert!(recheck_coupled(&free, &couplings, &limits)[0] > 1e-3);
    }
}

#[test]
fn couplings_that_do_not_fit_are_errors_naming_them() {
    let points = experiment2();
    let limits = table1(false);
    let short = LinearCoupling::new(vec![1.0, 1.0], 0.0).unwrap();
    match smooth_coupled(&points, &limits, &[short], &SplineOptions::default()) {
        Err(QuinticError::LengthMismatch { field, .. }) => {
            assert_eq!(field, "couplings[0].coefficients");
        }
        other => panic!("{other:?}"),
    }
    let mut bent = points.clone();
    bent[4][3] += 1e-6;
    let couplings = tool_couplings(&points[0]);
    match smooth_coupled(&bent, &limits, &couplings, &SplineOptions::default()) {
        Err(QuinticError::CouplingViolated {
            coupling,
            waypoint,
            tolerance,
            ..
        }) => {
            assert_eq!((coupling, waypoint), (0, 4));
            assert_eq!(tolerance.to_bits(), SMOOTH_COUPLING_TOLERANCE.to_bits());
        }
        other => panic!("{other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random paths of three joints on a random coupling's plane: the spline keeps the
    /// coupling at every dense sample, meets the limits, passes the waypoints.
    #[test]
    fn random_coupled_paths_keep_the_coupling_and_the_limits(
        coefficients in proptest::collection::vec(-2.0f64..2.0, 3),
        steps in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 3), 2..6),
        jerk in proptest::bool::ANY,
    ) {
        let norm2: f64 = coefficients.iter().map(|c| c * c).sum();
        prop_assume!(norm2 > 0.01);
        // Each point on the plane `c . q = 0` (the step less its part along c).
        let mut points = vec![vec![0.0; 3]];
        for step in &steps {
            let along: f64 = step.iter().zip(&coefficients).map(|(s, c)| s * c).sum::<f64>() / norm2;
            let last = points.last().unwrap().clone();
            points.push(
                last.iter()
                    .zip(step)
                    .zip(&coefficients)
                    .map(|((p, s), c)| p + s - along * c)
                    .collect(),
            );
        }
        let coupling = LinearCoupling::new(coefficients.clone(), 0.0).unwrap();
        let limits = table1(jerk)[..3].to_vec();
        let options = SplineOptions { max_iterations: 40, ..SplineOptions::default() };
        match smooth_coupled(&points, &limits, std::slice::from_ref(&coupling), &options) {
            Ok(s) => {
                let [residual, v, a, knot] = recheck_coupled(&s, std::slice::from_ref(&coupling), &limits);
                let size = 1.0 + points.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
                prop_assert!(residual <= 1e-9 * size, "residual {residual}");
                prop_assert!(v <= 1.0 + 1e-9 && a <= 1.0 + 1e-9, "{v} {a}");
                prop_assert!(knot <= 1e-9 * size, "{knot}");
            }
            Err(QuinticError::NoMotion { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

/// `project_onto_couplings`: every coupling's homogeneous part vanishes after it, the change
/// lies in the coefficient rows' span (the least change), and a joint no coupling names is
/// left as it is; a dependent row changes nothing.
#[test]
fn projection_onto_couplings_is_the_least_change_that_keeps_them() {
    let c = |a: Vec<f64>| LinearCoupling::new(a, 0.7).expect("coupling");
    let couplings = [
        c(vec![1.0, 1.0, 0.0, 0.0]),
        c(vec![0.0, 1.0, 1.0, 0.0]),
        c(vec![1.0, 2.0, 1.0, 0.0]),
    ];
    let before = [0.2, -0.1, 0.3, 0.9];
    let mut x = before;
    quintic::project_onto_couplings(&mut x, &couplings);
    for k in &couplings {
        let homogeneous: f64 = k.coefficients.iter().zip(&x).map(|(a, v)| a * v).sum();
        assert!(homogeneous.abs() <= 1e-15, "{x:?}");
    }
    // The null space of the rows is spanned by (1, -1, 1, 0) and (0, 0, 0, 1): the change is
    // orthogonal to both.
    let change: Vec<f64> = x.iter().zip(&before).map(|(a, b)| a - b).collect();
    assert!(
        (change[0] - change[1] + change[2]).abs() <= 1e-15,
        "{change:?}"
    );
    assert!(x[3].to_bits() == before[3].to_bits());
}
