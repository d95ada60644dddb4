//! `quintic::smooth_coupled`: the fixed-knot spline that keeps linear couplings between the
//! joints along the whole motion (the paper's tool held vertical). Re-checked here by dense
//! sampling of the trajectory: every coupling's residual, the velocity and acceleration
//! limits, the positions at the knots.

use proptest::prelude::*;
use quintic::{
    Limits, LinearCoupling, QuinticError, SMOOTH_COUPLING_TOLERANCE, Spline, SplineOptions, smooth,
    smooth_coupled,
};
use test_support::parse_csv;

/// Experiment 2's joint angles (deg), as in `tests/spline.rs`.
const EXPERIMENT2: &str = include_str!("data/experiment2_joints_deg.csv");

const VMAX_DEG: [f64; 5] = [120.0, 120.0, 120.0, 150.0, 150.0];
const AMAX_DEG: [f64; 5] = [50.0, 50.0, 50.0, 75.0, 75.0];
const JMAX_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

/// Issue 9's targets for experiment 2 (s), without and with the jerk limit.
const TARGET_TOTAL: f64 = 3.45;
const TARGET_TOTAL_WITH_JERK: f64 = 3.68;

/// Samples per piece of the dense re-check.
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
fn recheck(s: &Spline, couplings: &[LinearCoupling], limits: &[Limits]) -> [f64; 4] {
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
        let [residual, v, a, knot] = recheck(&held, &couplings, &limits);
        assert!(held.total_duration() <= target, "{}", held.total_duration());
        assert!(residual <= 1e-12, "coupling residual {residual} rad");
        assert!(v <= 1.0 + 1e-9 && a <= 1.0 + 1e-9, "{v} {a}");
        assert!(knot <= 1e-12, "{knot}");
        // The free spline does not keep them (the premise: holding the tool is a
        // constraint, which the free optimum breaks between the waypoints).
        let free = smooth(&points, &limits, &SplineOptions::default()).unwrap();
        assert!(recheck(&free, &couplings, &limits)[0] > 1e-3);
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
                let [residual, v, a, knot] = recheck(&s, std::slice::from_ref(&coupling), &limits);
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
