//! Issue 9's test checklist, re-checked without the crates' own bookkeeping: every number
//! below comes from the pieces' real-time coefficients through this file's own polynomial
//! derivative, evaluation and root finding (not `Quintic::peaks`, not the spline's
//! certificate, not the stored knot states), and the tool's orientation from this file's own
//! modified D-H product of docs/PAPER.md §1's table (not dh-kin).
//!
//! - the exact extrema of every piece of `smooth` and `optimal` within the limits, on seeded
//!   random waypoint sets, with `smooth` never slower than the pipeline's `via` and
//!   `optimal` never slower than `smooth`;
//! - position, velocity and acceleration continuous at every knot (both sides evaluated);
//! - experiment 2's `optimal`: the tool vertical at every output sample;
//! - `robot.max_jerk` honoured by rest-to-rest (peak jerk `60 |D| / h³`, docs/PAPER.md §3)
//!   and by `via`, and binding.

use std::path::PathBuf;

use pickup_pipeline::run::{Outcome, plan};
use pickup_pipeline::scenario::{Motion, Scenario, TimingMethod, load};
use pickup_pipeline::timing::time_path;
use quintic::{
    ConfigConstraint, Limits, OptimalOptions, Segment, Spline, SplineOptions, State, Trajectory,
};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Relative rounding allowed above a limit by the exact extrema evaluated here.
const LIMIT_TOL: f64 = 1e-9;
/// Jump allowed at a knot, relative to the quantity's limit (rounding of two polynomials
/// evaluated at the join; positions relative to 1 rad).
const KNOT_TOL: f64 = 1e-9;
/// Bisection steps of the root finder (the bracket halves each step; it stops earlier when
/// the midpoint no longer moves).
const ROOT_BISECTIONS: usize = 200;
/// Relative slack of the "never slower" comparisons (rounding of totals).
const ORDER_TOL: f64 = 1e-9;
/// A limit binds when some piece uses at least this fraction of it.
const BINDING_RATIO: f64 = 0.99;
/// Largest deviation of the tool's approach axis from straight down (FK rounding).
const VERTICAL_TOL: f64 = 1e-9;
/// Largest distance of this file's FK from the task's ends (m): rounding of the IK.
const END_TOL: f64 = 1e-9;

/// Issue 9's jerk limits (deg/s³), joints 1 to 5.
const JERK_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

// ---------------------------------------------------------------------------------------
// Polynomials, lowest degree first, written out here.

/// `p(t)` by Horner's rule.
fn eval(p: &[f64], t: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &c| acc * t + c)
}

/// The derivative's coefficients.
fn derivative(p: &[f64]) -> Vec<f64> {
    p.iter()
        .enumerate()
        .skip(1)
        .map(|(k, &c)| k as f64 * c)
        .collect()
}

/// The `n`-th derivative's coefficients.
fn nth_derivative(p: &[f64], n: usize) -> Vec<f64> {
    (0..n).fold(p.to_vec(), |q, _| derivative(&q))
}

/// Every sign change of `p` in `[lo, hi]`, located by bisection: `p` is monotone between
/// consecutive roots of its derivative (found recursively), so each such piece holds at most
/// one root. A root of even multiplicity (no sign change) is a root of the derivative and is
/// returned by the recursion's caller as a critical point instead.
fn roots(p: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    if p.len() <= 1 {
        return Vec::new();
    }
    let mut cuts = vec![lo];
    cuts.extend(roots(&derivative(p), lo, hi));
    cuts.push(hi);
    let mut out = Vec::new();
    let pieces = cuts.len() - 1;
    for (k, w) in cuts.windows(2).enumerate() {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (eval(p, a), eval(p, b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fb == 0.0 {
            // The next piece starts at this root (or it is the interval's end).
            if k + 1 == pieces {
                out.push(b);
            }
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        for _ in 0..ROOT_BISECTIONS {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if eval(p, m).signum() == fa.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        out.push(0.5 * (a + b));
    }
    out
}

/// `max |p|` over `[0, h]`: the ends and every critical point inside.
fn max_abs(p: &[f64], h: f64) -> f64 {
    roots(&derivative(p), 0.0, h)
        .into_iter()
        .chain([0.0, h])
        .map(|t| eval(p, t).abs())
        .fold(0.0, f64::max)
}

/// The largest use of each limit (`[velocity, acceleration, jerk]`, as fractions of the
/// limit; jerk 0 without a jerk limit) over every piece of `segs`.
fn limit_use(segs: &[Segment], limits: &[Limits]) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for seg in segs {
        for (q, l) in seg.joints().iter().zip(limits) {
            let c = q.coefficients();
            let h = q.duration();
            worst[0] = worst[0].max(max_abs(&nth_derivative(&c, 1), h) / l.velocity);
            worst[1] = worst[1].max(max_abs(&nth_derivative(&c, 2), h) / l.acceleration);
            if let Some(j) = l.jerk {
                worst[2] = worst[2].max(max_abs(&nth_derivative(&c, 3), h) / j);
            }
        }
    }
    worst
}

/// Every limit within `1 + LIMIT_TOL` by the exact extrema evaluated here.
fn assert_within_limits(traj: &Trajectory, limits: &[Limits], what: &str) {
    let [v, a, j] = limit_use(traj.segments(), limits);
    for (name, r) in [("velocity", v), ("acceleration", a), ("jerk", j)] {
        assert!(r <= 1.0 + LIMIT_TOL, "{what}: {name} at {r} of its limit");
    }
}

/// The largest jump of position, velocity or acceleration at a knot of `segs` (the end of
/// piece `i` and the start of piece `i + 1`, both evaluated here), relative to the
/// quantity's limit (positions to 1 rad), with where it is: `(jump, knot, joint, order)`.
fn largest_knot_jump(segs: &[Segment], limits: &[Limits]) -> (f64, usize, usize, usize) {
    let mut worst = (0.0, 0, 0, 0);
    for (i, w) in segs.windows(2).enumerate() {
        for (j, l) in limits.iter().enumerate() {
            let (left, right) = (&w[0].joints()[j], &w[1].joints()[j]);
            let (cl, cr) = (left.coefficients(), right.coefficients());
            for (n, scale) in [(0, 1.0), (1, l.velocity), (2, l.acceleration)] {
                let a = eval(&nth_derivative(&cl, n), left.duration());
                let b = eval(&nth_derivative(&cr, n), 0.0);
                let jump = (a - b).abs() / scale;
                if jump > worst.0 {
                    worst = (jump, i + 1, j, n);
                }
            }
        }
    }
    worst
}

/// Position, velocity and acceleration continuous at every knot
/// ([`largest_knot_jump`]), at rest at both ends.
fn assert_c2(segs: &[Segment], limits: &[Limits], what: &str) {
    let (jump, knot, joint, order) = largest_knot_jump(segs, limits);
    assert!(
        jump <= KNOT_TOL,
        "{what}: knot {knot} joint {joint}: derivative {order} jumps by {jump} of its limit"
    );
    let (first, last) = (&segs[0], &segs[segs.len() - 1]);
    for (j, l) in limits.iter().enumerate() {
        let (c0, c1) = (
            first.joints()[j].coefficients(),
            last.joints()[j].coefficients(),
        );
        let h = last.joints()[j].duration();
        for (n, scale) in [(1, l.velocity), (2, l.acceleration)] {
            let (a, b) = (
                eval(&nth_derivative(&c0, n), 0.0),
                eval(&nth_derivative(&c1, n), h),
            );
            assert!(
                a.abs() <= KNOT_TOL * scale && b.abs() <= KNOT_TOL * scale,
                "{what}: joint {j} derivative {n} not at rest at the ends: {a}, {b}"
            );
        }
    }
}

#[test]
fn the_checks_catch_a_limit_overrun_and_an_acceleration_jump() {
    // A rest-to-rest move 10 % faster than its shortest duration (the closed form written
    // out here) uses more than its limit; at the shortest duration it is within.
    let l = Limits::new(1.5, 0.8).unwrap();
    let d = 0.7;
    let h = (15.0 * d / (8.0 * l.velocity)).max((10.0 * d / (3f64.sqrt() * l.acceleration)).sqrt());
    let piece = |h: f64| Segment::new(&[State::rest(0.0)], &[State::rest(d)], h).unwrap();
    let [v, a, _] = limit_use(&[piece(0.9 * h)], &[l]);
    assert!(v.max(a) > 1.0 + 0.1, "{v} {a}");
    let [v, a, _] = limit_use(&[piece(h)], &[l]);
    assert!(
        v.max(a) <= 1.0 + LIMIT_TOL && v.max(a) >= 1.0 - LIMIT_TOL,
        "{v} {a}"
    );
    // Two pieces meeting with the same position and velocity but opposite accelerations.
    let mid = |acc: f64| State::new(0.5, 0.4, acc);
    let segs = [
        Segment::new(&[State::rest(0.0)], &[mid(0.3)], 1.0).unwrap(),
        Segment::new(&[mid(-0.3)], &[State::rest(1.0)], 1.0).unwrap(),
    ];
    let (jump, knot, joint, order) = largest_knot_jump(&segs, &[l]);
    assert_eq!((knot, joint, order), (1, 0, 2));
    assert!((jump - 0.6 / l.acceleration).abs() < 1e-12, "{jump}");
}

#[test]
fn the_root_finder_finds_the_extrema_of_a_known_polynomial() {
    // p(t) = (t - 0.2)(t - 0.5)(t - 0.9) = t³ - 1.6 t² + 0.73 t - 0.09: its roots, and the
    // max of |p'| on [0, 1] at t = 1 (p' = 3 t² - 3.2 t + 0.73: 0.73 at 0, 0.53 at 1, its
    // minimum -0.1233.. at 0.5333..).
    let p = [-0.09, 0.73, -1.6, 1.0];
    let r = roots(&p, 0.0, 1.0);
    assert_eq!(r.len(), 3, "{r:?}");
    for (got, want) in r.iter().zip([0.2, 0.5, 0.9]) {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    assert!((max_abs(&derivative(&p), 1.0) - 0.73).abs() < 1e-15);
    assert_eq!(nth_derivative(&p, 2), vec![-3.2, 6.0]);
    // A double root (no sign change) is a critical point of |p|: (t - 0.5)², max on [0, 1]
    // at the ends; its minimum 0 is found as the derivative's root.
    let sq = [0.25, -1.0, 1.0];
    assert_eq!(roots(&derivative(&sq), 0.0, 1.0), vec![0.5]);
    assert!((max_abs(&sq, 1.0) - 0.25).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------
// Random waypoint sets: smooth, via and optimal.

/// A disc of radius `r` around `c` in the plane of joints 0 and 1 (1-Lipschitz in q).
struct Disc {
    dof: usize,
    c: [f64; 2],
    r: f64,
}

impl ConfigConstraint for Disc {
    fn dof(&self) -> usize {
        self.dof
    }

    fn clearance(&self, q: &[f64]) -> f64 {
        (q[0] - self.c[0]).hypot(q[1] - self.c[1]) - self.r
    }
}

/// Samples per piece of the disc's clearance certificate.
const DISC_SAMPLES: usize = 400;
/// Clearance margin asked of the optimiser (rad): above the certificate's bound between
/// samples (`0.5 |v|max dt`, below 5e-3 rad for these pieces).
const DISC_MARGIN: f64 = 5e-3;
/// Waypoint sets drawn.
const CASES: u64 = 10;
/// Interior-point iterations of one `optimal` run (bounded for the test's budget).
const OPTIMAL_ITERATIONS: usize = 120;

/// Clear of the disc between samples: the clearance is 1-Lipschitz in (q0, q1) and between
/// samples `dt` apart they move at most `|(v0, v1)|max dt`, so half that at every sample.
fn disc_clear(traj: &Trajectory, disc: &Disc, limits: &[Limits]) -> bool {
    let speed = limits[0].velocity.hypot(limits[1].velocity);
    traj.segments().iter().all(|seg| {
        let dt = seg.duration() / DISC_SAMPLES as f64;
        let coeffs: Vec<[f64; 6]> = seg.joints().iter().map(|q| q.coefficients()).collect();
        (0..=DISC_SAMPLES).all(|k| {
            let q: Vec<f64> = coeffs.iter().map(|c| eval(c, dt * k as f64)).collect();
            disc.clearance(&q) >= 0.5 * speed * dt
        })
    })
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// Per-joint limits of a drawn set (rad/s, rad/s², rad/s³), some with a jerk limit.
fn drawn_limits(rng: &mut ChaCha8Rng, dof: usize, jerk: bool) -> Vec<Limits> {
    (0..dof)
        .map(|_| {
            let l = Limits::new(uniform(rng, 1.0, 2.5), uniform(rng, 0.6, 1.5)).unwrap();
            if jerk {
                l.with_jerk(uniform(rng, 2.0, 6.0)).unwrap()
            } else {
                l
            }
        })
        .collect()
}

/// A drawn waypoint set: `n` points of `dof` joints along a bent line (joint 0 increasing),
/// and a disc below the bend (off every straight piece by at least its margin), or none.
fn drawn_set(seed: u64) -> (Vec<Vec<f64>>, Vec<Limits>, Option<Disc>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dof = 2 + (rng.next_u64() % 2) as usize;
    let n = 3 + (rng.next_u64() % 4) as usize;
    let jerk = rng.next_u64() % 2 == 0;
    let bend = uniform(&mut rng, 0.2, 0.5);
    let points: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            let x = k as f64 / (n - 1) as f64;
            let mut p = vec![x, bend * (std::f64::consts::PI * x).sin()];
            p[1] += if k == 0 || k == n - 1 {
                0.0
            } else {
                uniform(&mut rng, -0.05, 0.05)
            };
            for _ in 2..dof {
                p.push(uniform(&mut rng, -0.3, 0.3));
            }
            p
        })
        .collect();
    let limits = drawn_limits(&mut rng, dof, jerk);
    let disc = (rng.next_u64() % 3 != 0).then(|| Disc {
        dof,
        c: [
            uniform(&mut rng, 0.35, 0.65),
            uniform(&mut rng, -0.35, -0.2),
        ],
        r: uniform(&mut rng, 0.05, 0.12),
    });
    (points, limits, disc)
}

/// The always-clear constraint: `optimal` with the knots released and no obstacle.
struct Free(usize);

impl ConfigConstraint for Free {
    fn dof(&self) -> usize {
        self.0
    }

    fn clearance(&self, _q: &[f64]) -> f64 {
        1.0
    }
}

/// The pipeline's `timing.motion = "via"` total on `points` (exact durations), `None` when
/// the heuristic via velocities cannot be timed within the limits.
fn via_total(spec: &Scenario, points: &[Vec<f64>], limits: &[Limits]) -> Option<f64> {
    let mut timing = spec.timing.clone();
    timing.method = TimingMethod::Exact;
    timing.motion = Motion::Via;
    time_path(&timing, points, limits, &[])
        .ok()
        .map(|t| t.total())
}

fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/paper/{name}"))
}

#[test]
fn random_waypoint_sets_pass_the_independent_extrema_check_and_optimal_le_smooth_le_via() {
    let paper = load(&scenario_path("general-obstacle.toml")).unwrap();
    let options = OptimalOptions {
        clearance_margin: DISC_MARGIN,
        max_total_iterations: OPTIMAL_ITERATIONS,
        ..OptimalOptions::default()
    };
    let (mut via_compared, mut optimal_compared) = (0, 0);
    for seed in 0..CASES {
        let (points, limits, disc) = drawn_set(seed);
        let what = format!("seed {seed}");
        let smooth = quintic::smooth(&points, &limits, &SplineOptions::default()).unwrap();
        assert_within_limits(smooth.trajectory(), &limits, &what);
        assert_c2(smooth.trajectory().segments(), &limits, &what);
        if let Some(via) = via_total(&paper, &points, &limits) {
            via_compared += 1;
            assert!(
                smooth.total_duration() <= via * (1.0 + ORDER_TOL),
                "{what}: smooth {} slower than via {via}",
                smooth.total_duration()
            );
        }
        let free = Free(points[0].len());
        let constraint: &dyn ConfigConstraint = match &disc {
            Some(d) => d,
            None => &free,
        };
        let clear = |s: &Spline| {
            disc.as_ref()
                .is_none_or(|d| disc_clear(s.trajectory(), d, &limits))
        };
        let mut certify = |s: &Spline| clear(s);
        let opt = quintic::optimal(&points, &limits, constraint, &[], &options, &mut certify)
            .unwrap_or_else(|e| panic!("{what}: optimal failed: {e}"));
        assert_within_limits(opt.trajectory(), &limits, &what);
        assert_c2(opt.trajectory().segments(), &limits, &what);
        assert!(clear(&opt), "{what}: optimal not clear of the disc");
        // The ends are the set's.
        assert_eq!(opt.waypoints()[0], points[0]);
        assert_eq!(opt.waypoints().last(), points.last());
        // Optimal against smooth where smooth itself is clear (otherwise smooth is not a
        // motion optimal could have returned).
        if clear(&smooth) {
            optimal_compared += 1;
            assert!(
                opt.total_duration() <= smooth.total_duration() * (1.0 + ORDER_TOL),
                "{what}: optimal {} slower than smooth {}",
                opt.total_duration(),
                smooth.total_duration()
            );
        }
        eprintln!(
            "{what}: {} points, {} joints, jerk {}, disc {}: smooth {:.4} s, optimal {:.4} s",
            points.len(),
            limits.len(),
            limits[0].jerk.is_some(),
            disc.is_some(),
            smooth.total_duration(),
            opt.total_duration()
        );
    }
    assert!(
        via_compared >= CASES / 2,
        "via timed on {via_compared} sets"
    );
    assert!(
        optimal_compared >= CASES / 2,
        "smooth clear on {optimal_compared} sets"
    );
}

// ---------------------------------------------------------------------------------------
// Experiment 2 through the pipeline.

fn exp2(motion: Motion, method: TimingMethod, jerk: bool) -> Outcome {
    let mut s = load(&scenario_path("general-obstacle.toml")).unwrap();
    s.timing.motion = motion;
    s.timing.method = method;
    if jerk {
        let robot = s.robot.as_mut().unwrap();
        for (l, j) in robot.limits.iter_mut().zip(JERK_DEG) {
            *l = l.with_jerk(j.to_radians()).unwrap();
        }
    }
    plan(&s).unwrap()
}

fn limits_of(o: &Outcome) -> Vec<Limits> {
    o.scenario.robot.as_ref().unwrap().limits.clone()
}

/// docs/PAPER.md §1's modified D-H table (m, rad): `(alpha_{i-1}, a_{i-1}, d_i)`.
const PAPER_DH: [(f64, f64, f64); 5] = [
    (0.0, 0.0, 0.24),
    (-std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    (0.0, 0.33, 0.0),
    (0.0, 0.21, 0.0),
    (-std::f64::consts::FRAC_PI_2, 0.05, 0.09),
];

type Mat4 = [[f64; 4]; 4];

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// `RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`, multiplied out.
fn link(alpha: f64, a: f64, theta: f64, d: f64) -> Mat4 {
    let (sa, ca) = alpha.sin_cos();
    let (st, ct) = theta.sin_cos();
    [
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// The tool frame of the paper's arm at `q` (this file's own FK).
fn paper_fk(q: &[f64]) -> Mat4 {
    let id = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    PAPER_DH
        .iter()
        .zip(q)
        .fold(id, |t, (&(alpha, a, d), &theta)| {
            mul(&t, &link(alpha, a, theta, d))
        })
}

/// Joint positions at every output sample `k / rate` (and the end), from the pieces'
/// coefficients, the piece found from the durations summed here.
fn positions_at_samples(traj: &Trajectory, rate: f64) -> Vec<Vec<f64>> {
    let segs = traj.segments();
    let total: f64 = segs.iter().map(|s| s.duration()).sum();
    let count = (total * rate).floor() as usize;
    let mut out = Vec::with_capacity(count + 2);
    let (mut seg, mut start) = (0, 0.0);
    let times = (0..=count).map(|k| k as f64 / rate).chain([total]);
    for t in times {
        while seg + 1 < segs.len() && t > start + segs[seg].duration() {
            start += segs[seg].duration();
            seg += 1;
        }
        let local = (t - start).clamp(0.0, segs[seg].duration());
        out.push(
            segs[seg]
                .joints()
                .iter()
                .map(|q| eval(&q.coefficients(), local))
                .collect(),
        );
    }
    out
}

/// Obstacles out of the arm's reach change nothing, also once there are enough of them for
/// the obstacle set to put them in its tree instead of going through their boxes one by
/// one (more than `apf_plan::LINEAR_SCAN_MAX`): experiment 2 with 64 small spheres 1.5-3 m
/// from the base plans the same `optimal` motion, to the bit, as without them. (When the
/// arm scanned small sets, before it broke ties between pieces as the index does, the two
/// ended at 2.2344 s and 2.2313 s.)
#[test]
fn far_obstacles_read_through_the_index_leave_the_optimal_motion_unchanged() {
    let mut s = load(&scenario_path("general-obstacle.toml")).unwrap();
    s.timing.motion = Motion::Optimal;
    s.timing.method = TimingMethod::Exact;
    let alone = plan(&s).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let far = apf_plan::LINEAR_SCAN_MAX;
    for _ in 0..far {
        let (r, th, z) = (
            uniform(&mut rng, 1.5, 3.0),
            uniform(&mut rng, 0.0, std::f64::consts::TAU),
            uniform(&mut rng, 0.0, 0.6),
        );
        s.obstacles
            .push(pickup_pipeline::scenario::Obstacle::Sphere {
                center: glam::DVec3::new(r * th.cos(), r * th.sin(), z),
                radius: 0.01,
            });
    }
    assert!(s.obstacles.len() > apf_plan::LINEAR_SCAN_MAX);
    let crowded = plan(&s).unwrap();
    assert!(alone.verified() && crowded.verified());
    let durations = |o: &Outcome| -> Vec<u64> {
        o.trajectory
            .segments()
            .iter()
            .map(|seg| seg.duration().to_bits())
            .collect()
    };
    assert_eq!(
        durations(&alone),
        durations(&crowded),
        "{} s alone, {} s among {far} far spheres",
        alone.trajectory.total_duration(),
        crowded.trajectory.total_duration()
    );
}

#[test]
fn experiment_2_optimal_holds_the_tool_vertical_at_every_sample_is_c2_and_within_limits() {
    let o = exp2(Motion::Optimal, TimingMethod::Exact, false);
    assert!(o.verified(), "{:?}", o.verification);
    let limits = limits_of(&o);
    assert_within_limits(&o.trajectory, &limits, "experiment 2 optimal");
    assert_c2(o.trajectory.segments(), &limits, "experiment 2 optimal");
    let qs = positions_at_samples(&o.trajectory, o.scenario.output.sample_rate);
    assert!(qs.len() > 2000, "{} samples", qs.len());
    // This FK agrees with the task at both ends (so its conventions are the pipeline's).
    for (q, want) in [
        (&qs[0], o.scenario.task.start),
        (&qs[qs.len() - 1], o.scenario.task.goal),
    ] {
        let t = paper_fk(q);
        let got = [t[0][3], t[1][3], t[2][3]];
        let err = (got[0] - want.x)
            .hypot(got[1] - want.y)
            .hypot(got[2] - want.z);
        assert!(err <= END_TOL, "end {got:?} vs {want}: {err} m");
    }
    // The approach axis (the tool frame's z column) straight down at every sample, and the
    // gripper's yaw in the world fixed: the tool frame's x column the same at every sample.
    let x0 = {
        let t = paper_fk(&qs[0]);
        [t[0][0], t[1][0], t[2][0]]
    };
    for (k, q) in qs.iter().enumerate() {
        let t = paper_fk(q);
        let z = [t[0][2], t[1][2], t[2][2]];
        let tilt = z[0].abs().max(z[1].abs()).max((z[2] + 1.0).abs());
        assert!(tilt <= VERTICAL_TOL, "sample {k}: approach axis {z:?}");
        let drift = (0..3).map(|i| (t[i][0] - x0[i]).abs()).fold(0.0, f64::max);
        assert!(
            drift <= VERTICAL_TOL,
            "sample {k}: the tool's yaw moved by {drift}"
        );
    }
}

#[test]
fn max_jerk_is_honoured_and_binding_in_rest_to_rest_exact_and_ga_and_via() {
    // Rest-to-rest, exact: every piece is the paper's quintic; its jerk at t = 0 is the
    // closed form 60 D / h³, within the limit, and every segment as long as the slowest
    // joint's shortest duration written out here (the jerk term included).
    let o = exp2(Motion::RestToRest, TimingMethod::Exact, true);
    assert!(o.verified(), "{:?}", o.verification);
    let limits = limits_of(&o);
    let mut jerk_bound_segments = 0;
    for (i, seg) in o.trajectory.segments().iter().enumerate() {
        let h = seg.duration();
        let mut longest = 0.0f64;
        let mut by_jerk = false;
        for (q, l) in seg.joints().iter().zip(&limits) {
            let c = q.coefficients();
            let d = eval(&c, h) - eval(&c, 0.0);
            let jerk0 = eval(&nth_derivative(&c, 3), 0.0);
            assert!(
                (jerk0 - 60.0 * d / h.powi(3)).abs()
                    <= 1e-9 * (60.0 * d.abs() / h.powi(3)).max(1e-12),
                "segment {i}: jerk at 0 {jerk0} vs 60 D / h³ = {}",
                60.0 * d / h.powi(3)
            );
            let jmax = l.jerk.unwrap();
            assert!(60.0 * d.abs() / h.powi(3) <= jmax * (1.0 + LIMIT_TOL));
            let (tv, ta, tj) = (
                15.0 * d.abs() / (8.0 * l.velocity),
                (10.0 * d.abs() / (3f64.sqrt() * l.acceleration)).sqrt(),
                (60.0 * d.abs() / jmax).cbrt(),
            );
            let t = tv.max(ta).max(tj);
            if t > longest {
                longest = t;
                by_jerk = tj > tv.max(ta);
            }
        }
        assert!(
            (h - longest).abs() <= 1e-9 * longest,
            "segment {i}: {h} s, the slowest joint needs {longest} s"
        );
        jerk_bound_segments += usize::from(by_jerk);
    }
    assert!(jerk_bound_segments > 0, "the jerk limit never binds");
    assert_within_limits(&o.trajectory, &limits, "rest-to-rest exact with jerk");

    // Rest-to-rest timed by the paper's cosine GA: its oracle honours the jerk limit.
    let ga = exp2(Motion::RestToRest, TimingMethod::CosineGa, true);
    assert!(ga.verified(), "{:?}", ga.verification);
    assert_within_limits(&ga.trajectory, &limits, "rest-to-rest cosine GA with jerk");
    assert!(ga.trajectory.total_duration() >= o.trajectory.total_duration() * (1.0 - ORDER_TOL));

    // Via: every piece within the jerk limit by the exact extrema here, and the limit binds.
    let via = exp2(Motion::Via, TimingMethod::Exact, true);
    assert!(via.verified(), "{:?}", via.verification);
    let [_, _, jerk] = limit_use(via.trajectory.segments(), &limits);
    assert!(jerk <= 1.0 + LIMIT_TOL, "via: jerk at {jerk} of its limit");
    assert!(
        jerk >= BINDING_RATIO,
        "via: the jerk limit does not bind ({jerk})"
    );
    let free = exp2(Motion::Via, TimingMethod::Exact, false);
    assert!(via.trajectory.total_duration() > free.trajectory.total_duration());
}
