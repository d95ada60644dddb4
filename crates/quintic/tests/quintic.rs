//! Integration tests of the quintic crate: property sweeps over random boundary states,
//! closed forms against the general solver, trajectories, and the paper's Table 5/6 data.

use proptest::prelude::*;
use quintic::{
    DurationSearch, Limits, Quantity, Quintic, QuinticError, Segment, State, Trajectory,
    min_common_duration, rest_to_rest, roots, via_point_velocities,
};
use test_support::assert_close;

/// Rounding allowance in units of machine epsilon times the magnitude of the terms summed
/// (a degree-5 Horner evaluation plus the coefficient construction is a few dozen
/// floating-point operations).
const ROUNDING_ULPS: f64 = 256.0;

/// Points per segment of the dense sample that checks the extrema.
const DENSE: usize = 2001;

/// The relative shrink of a shortest duration that must make it infeasible (the issue).
const SHRINK: f64 = 1e-6;

fn eps_scale(terms: f64) -> f64 {
    ROUNDING_ULPS * f64::EPSILON * (1.0 + terms)
}

/// Horner on real-time coefficients (independent of the crate's internal evaluation).
fn poly(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * t + ck)
}

/// Derivative coefficients.
fn deriv(c: &[f64]) -> Vec<f64> {
    c.iter()
        .enumerate()
        .skip(1)
        .map(|(k, &ck)| ck * k as f64)
        .collect()
}

/// Sum of |c_k| t^k: the magnitude that bounds the rounding of `poly(c, t)`.
fn magnitude(c: &[f64], t: f64) -> f64 {
    c.iter()
        .enumerate()
        .map(|(k, ck)| ck.abs() * t.abs().powi(k as i32))
        .sum()
}

/// Rounding scale of derivative `order` of the quintic from `a` to `b` in `h`: the
/// coefficients `b_k` (in `s = t / h`) are sums of terms in `D`, `v h`, `a h²`; their
/// absolute sums bound the rounding, which cancellation can leave much larger than the
/// coefficients themselves (e.g. a motion of lower degree).
fn rounding_scale(a: State, b: State, h: f64, order: usize) -> f64 {
    let d = (b.position - a.position).abs() + a.position.abs().max(b.position.abs());
    let (v0, v1) = ((a.velocity * h).abs(), (b.velocity * h).abs());
    let (a0, a1) = (
        (a.acceleration * h * h).abs(),
        (b.acceleration * h * h).abs(),
    );
    let abs_b = [
        a.position.abs(),
        v0,
        0.5 * a0,
        10.0 * d + 6.0 * v0 + 4.0 * v1 + 1.5 * a0 + 0.5 * a1,
        15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 + a1,
        6.0 * d + 3.0 * v0 + 3.0 * v1 + 0.5 * a0 + 0.5 * a1,
    ];
    let falling = |k: usize| ((k + 1 - order)..=k).map(|i| i as f64).product::<f64>();
    let sum: f64 = (order..6).map(|k| falling(k) * abs_b[k]).sum();
    eps_scale(sum) / h.powi(order as i32)
}

fn state() -> impl Strategy<Value = State> {
    (-3.0..3.0f64, -2.0..2.0f64, -5.0..5.0f64).prop_map(|(p, v, a)| State::new(p, v, a))
}

/// Durations from 1 ms to 1000 s, log-uniform.
fn log_duration() -> impl Strategy<Value = f64> {
    (-3.0..3.0f64).prop_map(|e| 10f64.powf(e))
}

fn limits() -> impl Strategy<Value = Limits> {
    (0.1..5.0f64, 0.1..10.0f64, prop::option::of(0.5..50.0f64)).prop_map(|(v, a, j)| Limits {
        velocity: v,
        acceleration: a,
        jerk: j,
        position: None,
    })
}

/// A quantity's dense-sample check: never above the reported peak, and the peak is
/// attained (the dense maximum is within the Taylor bound `0.5 · M · (dt/2)²` of it, with
/// `M` the maximum |second derivative| of the quantity over the segment).
fn check_peak(
    name: &str,
    h: f64,
    f: impl Fn(f64) -> f64,
    peak: quintic::Extremum,
    second_derivative_max: f64,
    rounding: f64,
) -> Result<(), TestCaseError> {
    prop_assert!(
        (0.0..=h).contains(&peak.time),
        "{name} time {} outside [0, {h}]",
        peak.time
    );
    let at = f(peak.time);
    prop_assert!(
        (at - peak.value).abs() <= rounding,
        "{name}: value at reported time {at} vs reported {}",
        peak.value
    );
    let dt = h / (DENSE - 1) as f64;
    let mut dense_max = 0.0_f64;
    for k in 0..DENSE {
        let t = if k == DENSE - 1 { h } else { k as f64 * dt };
        let v = f(t).abs();
        prop_assert!(
            v <= peak.value.abs() + rounding,
            "{name} at t = {t}: |{v}| exceeds reported peak {} (tol {rounding:e})",
            peak.value
        );
        dense_max = dense_max.max(v);
    }
    let taylor = 0.5 * second_derivative_max * (0.5 * dt).powi(2);
    prop_assert!(
        dense_max >= peak.value.abs() - taylor - rounding,
        "{name}: reported peak {} not attained, dense max {dense_max}",
        peak.value
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn boundary_conditions_hold(a in state(), b in state(), h in log_duration()) {
        let q = Quintic::new(a, b, h).unwrap();
        let c = q.coefficients();
        let d1 = deriv(&c);
        let d2 = deriv(&d1);
        for (t, s) in [(0.0, a), (h, b)] {
            assert_close!(poly(&c, t), s.position, eps_scale(magnitude(&c, t)), "position at {t}");
            assert_close!(poly(&d1, t), s.velocity, eps_scale(magnitude(&d1, t)), "velocity at {t}");
            assert_close!(poly(&d2, t), s.acceleration, eps_scale(magnitude(&d2, t)), "acceleration at {t}");
        }
        // The crate's own evaluation agrees with the coefficients inside the segment.
        for k in 1..10 {
            let t = h * f64::from(k) / 10.0;
            assert_close!(q.position(t), poly(&c, t), eps_scale(magnitude(&c, t)), "position at {t}");
            let st = q.state(t);
            assert_close!(st.velocity, poly(&d1, t), eps_scale(magnitude(&d1, t)), "velocity at {t}");
        }
    }

    #[test]
    fn extrema_never_exceeded_and_attained(a in state(), b in state(), h in log_duration()) {
        let q = Quintic::new(a, b, h).unwrap();
        let c = q.coefficients();
        let d1 = deriv(&c);
        let d2 = deriv(&d1);
        let d3 = deriv(&d2);
        let d4 = deriv(&d3);
        let d5 = deriv(&d4);
        let jerk_max = q.max_abs_jerk().value.abs();
        let snap_max = poly(&d4, 0.0).abs().max(poly(&d4, h).abs()); // snap is linear
        let crackle = d5[0].abs();
        let p = q.peaks();
        check_peak("velocity", h, |t| q.velocity(t), p.velocity, jerk_max,
            rounding_scale(a, b, h, 1))?;
        check_peak("acceleration", h, |t| q.acceleration(t), p.acceleration, snap_max,
            rounding_scale(a, b, h, 2))?;
        check_peak("jerk", h, |t| q.jerk(t), p.jerk, crackle,
            rounding_scale(a, b, h, 3))?;
    }

    /// Boundary states taken from a polynomial of degree <= 4 make the quintic's leading
    /// coefficients vanish up to rounding: the degenerate-leading-coefficient paths of the
    /// root solvers. The segment must reproduce that polynomial and its extrema.
    #[test]
    fn degenerate_lower_degree_motion(
        e in prop::collection::vec(-2.0..2.0f64, 5),
        degree in 0usize..5,
        h in 0.1..3.0f64,
    ) {
        let c: Vec<f64> = e.iter().enumerate().map(|(k, &x)| if k <= degree { x } else { 0.0 }).collect();
        let d1 = deriv(&c);
        let d2 = deriv(&d1);
        let st = |t: f64| State::new(poly(&c, t), poly(&d1, t), poly(&d2, t));
        let (a, b) = (st(0.0), st(h));
        let q = Quintic::new(a, b, h).unwrap();
        for k in 0..=20 {
            let t = h * f64::from(k) / 20.0;
            assert_close!(q.position(t), poly(&c, t), 1e-9 * (1.0 + magnitude(&c, t)), "position at {t}");
        }
        let qc = q.coefficients();
        let jerk_max = q.max_abs_jerk().value.abs();
        let d4 = deriv(&deriv(&deriv(&deriv(&qc))));
        let snap_max = poly(&d4, 0.0).abs().max(poly(&d4, h).abs());
        let p = q.peaks();
        check_peak("velocity", h, |t| q.velocity(t), p.velocity, jerk_max,
            rounding_scale(a, b, h, 1))?;
        check_peak("acceleration", h, |t| q.acceleration(t), p.acceleration, snap_max,
            rounding_scale(a, b, h, 2))?;
    }

    #[test]
    fn closed_forms_agree_with_general_solver(d in -3.0..3.0f64, h in 0.05..5.0f64, p0 in -2.0..2.0f64) {
        let q = Quintic::rest_to_rest(p0, p0 + d, h).unwrap();
        let dd = (p0 + d) - p0; // the displacement the quintic actually has
        let rel = |x: f64| eps_scale(x.abs());
        let v = q.max_abs_velocity();
        assert_close!(v.value.abs(), rest_to_rest::peak_velocity(dd, h), rel(v.value), "peak velocity");
        if dd != 0.0 {
            assert_close!(v.time, rest_to_rest::VELOCITY_PEAK_PHASE * h, 1e-9 * h, "velocity time");
        }
        let a = q.max_abs_acceleration();
        assert_close!(a.value.abs(), rest_to_rest::peak_acceleration(dd, h), rel(a.value), "peak acceleration");
        if dd != 0.0 {
            let s1 = rest_to_rest::ACCELERATION_PEAK_PHASE * h;
            let off = (a.time - s1).abs().min((a.time - (h - s1)).abs());
            prop_assert!(off <= 1e-9 * h, "acceleration peak at {} not at {s1} or {}", a.time, h - s1);
        }
        let j = q.max_abs_jerk();
        assert_close!(j.value.abs(), rest_to_rest::peak_jerk(dd, h), rel(j.value), "peak jerk");
        if dd != 0.0 {
            prop_assert!(j.time.abs() <= 1e-12 * h || (j.time - h).abs() <= 1e-12 * h);
        }
    }

    #[test]
    fn rest_to_rest_min_duration_is_tight(d in -3.0..3.0f64, l in limits()) {
        prop_assume!(d.abs() > 1e-6);
        let h = rest_to_rest::min_duration(d, &l).unwrap();
        let at = Quintic::rest_to_rest(0.0, d, h).unwrap().limit_ratio(&l).unwrap();
        prop_assert!(at <= 1.0 + eps_scale(1.0), "ratio at h* {at}");
        prop_assert!(at >= 1.0 - eps_scale(1.0), "no limit binds at h*: ratio {at}");
        let shorter = Quintic::rest_to_rest(0.0, d, h * (1.0 - SHRINK)).unwrap().limit_ratio(&l).unwrap();
        prop_assert!(shorter > 1.0, "still feasible at (1 - 1e-6) h*: ratio {shorter}");
    }

    #[test]
    fn general_search_matches_closed_form_for_rest_states(
        from in prop::collection::vec(-2.0..2.0f64, 1..6),
        step in prop::collection::vec(-2.0..2.0f64, 5),
        l in limits(),
    ) {
        let to: Vec<f64> = from.iter().zip(&step).map(|(a, s)| a + s).collect();
        let lim = vec![l; from.len()];
        let exact = rest_to_rest::min_common_duration(&from, &to, &lim).unwrap();
        let a: Vec<State> = from.iter().map(|&p| State::rest(p)).collect();
        let b: Vec<State> = to.iter().map(|&p| State::rest(p)).collect();
        let opts = DurationSearch::default();
        let found = min_common_duration(&a, &b, &lim, &opts).unwrap();
        // The search returns the feasible end of a bracket of relative width `tolerance`.
        prop_assert!(found >= exact * (1.0 - eps_scale(1.0)), "search {found} below exact {exact}");
        prop_assert!(found <= exact * (1.0 + opts.tolerance) + eps_scale(exact), "search {found} vs exact {exact}");
    }

    #[test]
    fn general_min_common_duration_is_feasible_and_tight(
        pairs in prop::collection::vec((state(), state(), limits()), 1..5),
        frac in 0.0..1.0f64,
    ) {
        // Scale boundary velocities/accelerations into the limits (by `frac`), so the
        // boundary itself is admissible.
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut lim = Vec::new();
        for (s0, s1, l) in &pairs {
            let fit = |s: &State| State::new(
                s.position,
                s.velocity / 2.0 * frac * l.velocity,
                s.acceleration / 5.0 * frac * l.acceleration,
            );
            a.push(fit(s0));
            b.push(fit(s1));
            lim.push(*l);
        }
        let opts = DurationSearch::default();
        let ratio = |h: f64| {
            a.iter().zip(&b).zip(&lim)
                .map(|((x, y), l)| Quintic::new(*x, *y, h).unwrap().limit_ratio(l).unwrap())
                .fold(0.0_f64, f64::max)
        };
        match min_common_duration(&a, &b, &lim, &opts) {
            Ok(h) => {
                prop_assert!(h > 0.0);
                prop_assert!(ratio(h) <= 1.0, "returned {h} is infeasible: {}", ratio(h));
                if h > opts.min_duration {
                    prop_assert!(ratio(h * (1.0 - SHRINK)) > 1.0, "(1 - 1e-6) {h} still feasible");
                }
            }
            Err(QuinticError::NoFeasibleDuration { .. }) => {
                for k in 0..60 {
                    let h = 1e-3 * 10f64.powf(f64::from(k) / 10.0);
                    prop_assert!(ratio(h) > 1.0, "reported infeasible but {h} s is feasible");
                }
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    #[test]
    fn cubic_recovers_known_roots(
        r in prop::collection::vec(-10.0..10.0f64, 3),
        lead in prop_oneof![-1e3..-1e-3f64, 1e-3..1e3f64],
    ) {
        let mut r = r.clone();
        r.sort_by(f64::total_cmp);
        let (x1, x2, x3) = (r[0], r[1], r[2]);
        let c = [
            -lead * x1 * x2 * x3,
            lead * (x1 * x2 + x1 * x3 + x2 * x3),
            -lead * (x1 + x2 + x3),
            lead,
        ];
        // Clustered roots are ill-conditioned by nature; they are covered by the residual
        // and sign-change sweep below. Here the roots are at least 0.01 apart.
        prop_assume!(x2 - x1 >= 0.01 && x3 - x2 >= 0.01);
        let found = roots::cubic(c[3], c[2], c[1], c[0]);
        prop_assert_eq!(found.len(), 3, "{:?} for roots {:?}", found.as_slice(), r);
        for (&x, y) in r.iter().zip(found.iter()) {
            // A root moves by about (rounding of p) / |p'(x)|.
            let tol = eps_scale(magnitude(&c, x)) / poly(&deriv(&c), x).abs();
            prop_assert!((y - x).abs() <= tol, "root {x}: found {y}, off {:e} > {tol:e}", (y - x).abs());
        }
    }

    #[test]
    fn cubic_and_quadratic_find_every_sign_change(c in prop::collection::vec(-5.0..5.0f64, 4)) {
        let found = roots::cubic(c[3], c[2], c[1], c[0]);
        for y in found.iter() {
            assert_close!(poly(&c, y), 0.0, eps_scale(magnitude(&c, y)) * 16.0, "residual at {y}");
        }
        // Every sign change on a grid over [-20, 20] brackets a reported root.
        let n = 4000;
        let xs: Vec<f64> = (0..=n).map(|k| -20.0 + 40.0 * k as f64 / n as f64).collect();
        for w in xs.windows(2) {
            if poly(&c, w[0]) * poly(&c, w[1]) < 0.0 {
                prop_assert!(found.iter().any(|y| y >= w[0] - 1e-9 && y <= w[1] + 1e-9),
                    "no root reported in [{}, {}] for {c:?}: {:?}", w[0], w[1], found.as_slice());
            }
        }
        // The interval variant finds the same roots inside [0, 1].
        let inside = roots::cubic_in(c[3], c[2], c[1], c[0], 0.0, 1.0);
        let ys: Vec<f64> = (0..=1000).map(|k| f64::from(k) / 1000.0).collect();
        for w in ys.windows(2) {
            if poly(&c, w[0]) * poly(&c, w[1]) < 0.0 {
                prop_assert!(inside.iter().any(|y| y >= w[0] && y <= w[1]),
                    "cubic_in: no root in [{}, {}] for {c:?}: {:?}", w[0], w[1], inside.as_slice());
            }
        }
        for y in inside.iter() {
            prop_assert!((0.0..=1.0).contains(&y));
            assert_close!(poly(&c, y), 0.0, eps_scale(magnitude(&c, y)) * 16.0, "cubic_in residual at {y}");
        }
        let q = roots::quadratic(c[2], c[1], c[0]);
        let qc = [c[0], c[1], c[2]];
        for y in q.iter() {
            assert_close!(poly(&qc, y), 0.0, eps_scale(magnitude(&qc, y)) * 16.0, "quadratic residual at {y}");
        }
        for w in xs.windows(2) {
            if poly(&qc, w[0]) * poly(&qc, w[1]) < 0.0 {
                prop_assert!(q.iter().any(|y| y >= w[0] - 1e-9 && y <= w[1] + 1e-9));
            }
        }
    }

    #[test]
    fn trajectory_samples_peaks_and_continuity(
        joints in 1usize..4,
        raw in prop::collection::vec((prop::collection::vec(-2.0..2.0f64, 3), 0.2..2.0f64), 2..6),
        via in any::<bool>(),
    ) {
        let waypoints: Vec<Vec<f64>> = raw.iter().map(|(p, _)| p[..joints].to_vec()).collect();
        let durations: Vec<f64> = raw.iter().skip(1).map(|(_, h)| *h).collect();
        let traj = if via {
            Trajectory::through_via_points(&waypoints, &durations).unwrap()
        } else {
            Trajectory::new(&waypoints, &durations, None, None).unwrap()
        };
        let total: f64 = durations.iter().sum();
        assert_close!(traj.total_duration(), total, eps_scale(total));
        // Continuity at the joins, from the polynomials themselves.
        for g in traj.join_gaps() {
            let seg = &traj.segments()[g.join];
            let c = seg.joints()[g.joint].coefficients();
            let h = seg.duration();
            let d1 = deriv(&c);
            let d2 = deriv(&d1);
            prop_assert!(g.position <= 2.0 * eps_scale(magnitude(&c, h)), "{g:?}");
            prop_assert!(g.velocity <= 2.0 * eps_scale(magnitude(&d1, h)), "{g:?}");
            prop_assert!(g.acceleration <= 2.0 * eps_scale(magnitude(&d2, h)), "{g:?}");
        }
        // Sampling: starts at 0, spacing 1/rate, ends exactly at the total.
        let rate = 50.0;
        let s = traj.sample(rate).unwrap();
        prop_assert!(s[0].t.abs() <= 0.0);
        prop_assert!((s.last().unwrap().t - traj.total_duration()).abs() <= 0.0);
        for w in s.windows(2) {
            prop_assert!(w[1].t > w[0].t);
            prop_assert!(w[1].t - w[0].t <= 1.0 / rate * (1.0 + 1e-9));
        }
        let expected = (traj.total_duration() * rate - quintic::SAMPLE_MERGE_FRACTION).ceil() as usize + 1;
        prop_assert_eq!(s.len(), expected);
        for (i, w) in waypoints.iter().enumerate() {
            let t: f64 = durations[..i].iter().sum();
            let at = traj.sample_at(t);
            for (j, &wj) in w.iter().enumerate() {
                assert_close!(at.position[j], wj, eps_scale(wj.abs()) * 4.0, "waypoint {i} joint {j}");
            }
        }
        // `position_at` is `sample_at`'s position bit for bit, at the samples, the joins,
        // past both ends and at NaN.
        let total = traj.total_duration();
        let probes = s
            .iter()
            .map(|x| x.t)
            .chain(traj.segment_starts().iter().copied())
            .chain([-1.0, total, total * 2.0, f64::NAN]);
        for t in probes {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&traj.position_at(t)), bits(&traj.sample_at(t).position), "t {}", t);
        }
        // Peaks over the whole trajectory bound every sample and every segment's peaks.
        let peaks = traj.peaks();
        prop_assert_eq!(peaks.len(), joints);
        for p in &peaks {
            for sm in traj.sample(400.0).unwrap() {
                prop_assert!(sm.velocity[p.joint].abs() <= p.velocity.value.abs() * (1.0 + eps_scale(1.0)));
                prop_assert!(sm.acceleration[p.joint].abs() <= p.acceleration.value.abs() * (1.0 + eps_scale(1.0)));
            }
            let seg = &traj.segments()[p.velocity.segment];
            let q = seg.joints()[p.joint];
            assert_close!(q.velocity(p.velocity.local_time), p.velocity.value, eps_scale(p.velocity.value.abs()));
            assert_close!(p.velocity.time, traj.segment_starts()[p.velocity.segment] + p.velocity.local_time, 0.0);
            for seg in traj.segments() {
                let e = seg.joints()[p.joint].peaks();
                prop_assert!(e.velocity.value.abs() <= p.velocity.value.abs());
                prop_assert!(e.acceleration.value.abs() <= p.acceleration.value.abs());
                prop_assert!(e.jerk.value.abs() <= p.jerk.value.abs());
            }
        }
    }
}

#[test]
fn zero_motion_and_zero_duration() {
    let q = Quintic::rest_to_rest(0.7, 0.7, 1.0).unwrap();
    for e in [
        q.max_abs_velocity(),
        q.max_abs_acceleration(),
        q.max_abs_jerk(),
    ] {
        assert_close!(e.value, 0.0, 0.0);
        assert_close!(e.time, 0.0, 0.0);
    }
    assert_close!(q.position(0.4), 0.7, 0.0);
    let err = Quintic::rest_to_rest(0.0, 1.0, 0.0).unwrap_err();
    assert!(matches!(err, QuinticError::InvalidDuration { value, .. } if value.abs() <= 0.0));
    assert!(err.to_string().contains("duration"), "{err}");
    let l = Limits::new(1.0, 1.0).unwrap();
    assert_close!(rest_to_rest::min_duration(0.0, &l).unwrap(), 0.0, 0.0);
    let r = [State::rest(0.3), State::rest(-0.1)];
    let h = min_common_duration(&r, &r, &[l, l], &DurationSearch::default()).unwrap();
    assert_close!(h, 0.0, 0.0);
}

#[test]
fn equal_waypoints_trajectory() {
    let w = vec![vec![0.2, -0.4]; 4];
    let traj = Trajectory::through_via_points(&w, &[0.5, 1.0, 0.25]).unwrap();
    for p in traj.peaks() {
        assert_close!(p.velocity.value, 0.0, 0.0);
        assert_close!(p.acceleration.value, 0.0, 0.0);
        assert_close!(p.jerk.value, 0.0, 0.0);
    }
    for s in traj.sample(100.0).unwrap() {
        assert_close!(s.position[0], 0.2, 0.0);
        assert_close!(s.position[1], -0.4, 0.0);
    }
    traj.check_continuity(0.0).unwrap();
    for v in via_point_velocities(&w, &[0.5, 1.0, 0.25]).unwrap() {
        assert!(v.iter().all(|x| x.abs() <= 0.0));
    }
}

#[test]
fn via_point_heuristic_rule() {
    // Joint 0 keeps going up (slopes 1 then 0.5: average), joint 1 reverses (0), joint 2
    // pauses on the second segment (slope 0: not the same strict sign, so 0).
    let w = vec![
        vec![0.0, 0.0, 0.0],
        vec![1.0, 1.0, 1.0],
        vec![2.0, 0.0, 1.0],
    ];
    let h = [1.0, 2.0];
    let v = via_point_velocities(&w, &h).unwrap();
    let slope = |k: usize, j: usize| (w[k + 1][j] - w[k][j]) / h[k];
    assert_close!(v[1][0], 0.5 * (slope(0, 0) + slope(1, 0)), 0.0);
    assert_close!(v[1][1], 0.0, 0.0);
    assert_close!(v[1][2], 0.0, 0.0);
    for (first, last) in v[0].iter().zip(&v[2]) {
        assert_close!(*first, 0.0, 0.0);
        assert_close!(*last, 0.0, 0.0);
    }
    let traj = Trajectory::through_via_points(&w, &h).unwrap();
    assert_close!(traj.sample_at(1.0).velocity[0], v[1][0], 0.0);
}

#[test]
fn bad_input_is_a_typed_error() {
    let w = vec![vec![0.0, 1.0], vec![1.0, 2.0]];
    assert!(matches!(
        Trajectory::new(&w[..1], &[], None, None),
        Err(QuinticError::TooFew {
            field: "waypoints",
            found: 1,
            min: 2
        })
    ));
    assert!(matches!(
        Trajectory::new(&w, &[1.0, 2.0], None, None),
        Err(QuinticError::LengthMismatch { ref field, expected: 1, found: 2 }) if field == "durations"
    ));
    let e = Trajectory::new(&w, &[-1.0], None, None).unwrap_err();
    assert!(
        e.to_string().contains("durations[0]") && e.to_string().contains("-1"),
        "{e}"
    );
    let ragged = vec![vec![0.0, 1.0], vec![1.0]];
    assert!(matches!(
        Trajectory::new(&ragged, &[1.0], None, None),
        Err(QuinticError::LengthMismatch { ref field, .. }) if field == "waypoints[1]"
    ));
    let v = vec![vec![0.0, f64::NAN], vec![0.0, 0.0]];
    let e = Trajectory::new(&w, &[1.0], Some(&v), None).unwrap_err();
    assert!(e.to_string().contains("velocities[0][1]"), "{e}");
    let traj = Trajectory::new(&w, &[1.0], None, None).unwrap();
    assert!(matches!(
        traj.sample(0.0),
        Err(QuinticError::InvalidOption {
            field: "rate_hz",
            ..
        })
    ));
    assert!(traj.sample(f64::NAN).is_err());
    assert!(matches!(
        traj.sample(1e300),
        Err(QuinticError::TooManySamples { .. })
    ));
    assert!(traj.check_continuity(-1.0).is_err());
    // Limits and search options.
    let l = Limits {
        velocity: f64::NAN,
        acceleration: 1.0,
        jerk: None,
        position: None,
    };
    let e = rest_to_rest::min_common_duration(&[0.0], &[1.0], &[l]).unwrap_err();
    assert!(e.to_string().contains("limits[0].velocity"), "{e}");
    let ok = Limits::new(1.0, 1.0).unwrap();
    let s = [State::new(0.0, 2.0, 0.0)];
    let e = min_common_duration(&s, &[State::rest(1.0)], &[ok], &DurationSearch::default())
        .unwrap_err();
    assert!(matches!(
        e,
        QuinticError::InfeasibleBoundary {
            joint: 0,
            quantity: Quantity::Velocity,
            ..
        }
    ));
    let bad = DurationSearch {
        grid_ratio: 1.0,
        ..DurationSearch::default()
    };
    assert!(matches!(
        min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[ok], &bad),
        Err(QuinticError::InvalidOption {
            field: "grid_ratio",
            ..
        })
    ));
    let seg = Segment::rest_to_rest(&[0.0, 1.0], &[1.0, -1.0], 2.0).unwrap();
    assert!(matches!(
        seg.limit_ratio(&[ok]),
        Err(QuinticError::LengthMismatch { .. })
    ));
    let e = seg
        .limit_ratio(&[
            ok,
            Limits {
                jerk: Some(-1.0),
                ..ok
            },
        ])
        .unwrap_err();
    assert!(e.to_string().contains("limits[1].jerk"), "{e}");
    // The segment ratio is the largest joint ratio.
    let r = seg.limit_ratio(&[ok, ok]).unwrap();
    let per: Vec<f64> = seg
        .joints()
        .iter()
        .map(|q| q.limit_ratio(&ok).unwrap())
        .collect();
    assert_close!(r, per[0].max(per[1]), 0.0);
    assert_eq!(seg.peaks().len(), 2);
    assert!(Segment::new(&[], &[], 1.0).is_err());
    assert!(Segment::rest_to_rest(&[0.0], &[1.0, 2.0], 1.0).is_err());
}

#[test]
fn sampling_a_very_short_trajectory_keeps_both_ends() {
    let traj = Trajectory::new(&[vec![0.0], vec![1e-9]], &[1e-9], None, None).unwrap();
    let s = traj.sample(1000.0).unwrap();
    assert_eq!(s.len(), 2);
    assert_close!(s[0].t, 0.0, 0.0);
    assert_close!(s[1].t, 1e-9, 0.0);
    assert_close!(s[1].position[0], 1e-9, 0.0);
    let e = Trajectory::new(
        &[vec![0.0], vec![1.0], vec![2.0]],
        &[1e308, 1e308],
        None,
        None,
    )
    .unwrap_err();
    assert!(matches!(e, QuinticError::InvalidDuration { .. }), "{e}");
}

#[test]
fn max_iterations_bounds_the_search() {
    // Far from feasible at the lower bound, so two evaluations cannot reach it.
    let l = Limits::new(1.0, 1.0).unwrap();
    let opts = DurationSearch {
        max_iterations: 2,
        ..DurationSearch::default()
    };
    let r = min_common_duration(&[State::rest(0.0)], &[State::rest(100.0)], &[l], &opts);
    assert!(
        matches!(r, Err(QuinticError::NoFeasibleDuration { .. })),
        "{r:?}"
    );
}

#[test]
fn discontinuity_is_reported_when_tolerance_is_below_rounding() {
    // A join is continuous to rounding; a tolerance of zero on a non-trivial motion either
    // passes (exact) or reports the jump with its data: check the data is consistent.
    let w = vec![vec![0.1], vec![1.3], vec![-0.7]];
    let traj = Trajectory::new(
        &w,
        &[0.7, 1.9],
        Some(&[vec![0.0], vec![0.9], vec![0.0]]),
        None,
    )
    .unwrap();
    let max_gap = traj
        .join_gaps()
        .iter()
        .map(|g| g.position.max(g.velocity).max(g.acceleration))
        .fold(0.0_f64, f64::max);
    match traj.check_continuity(0.0) {
        Ok(()) => assert_close!(max_gap, 0.0, 0.0),
        Err(QuinticError::Discontinuity { gap, .. }) => assert!(gap > 0.0 && gap <= max_gap),
        Err(e) => panic!("{e}"),
    }
    traj.check_continuity(max_gap).unwrap();
}

/// Table 5 (joint angles, deg) with Table 1 limits: the exact rest-to-rest optimum per
/// joint and segment; every Table 6 (GA) entry is at or above the optimum rounded up to the
/// 9-bit grid and at most 9 grid steps above (docs/PAPER.md §4), and the exact segment maxima
/// total 8.585 s (docs/PAPER.md §4, ± 0.002 s: the table's angles are rounded to 0.01°).
#[test]
fn paper_tables_5_6_exact_optimum() {
    let angles = test_support::parse_csv(test_support::paper::TABLE5_JOINT_ANGLES_DEG);
    let ga = test_support::parse_csv(test_support::paper::TABLE6_GA_JOINT_TIMES_S);
    let lim: Vec<Limits> = test_support::parse_csv(test_support::paper::TABLE1_JOINT_LIMITS)
        .iter()
        .map(|r| Limits::new(r.values[0].to_radians(), r.values[1].to_radians()).unwrap())
        .collect();
    let grid = 5.0 / 511.0;
    // Table 6 prints 4 decimals.
    let print = 0.5e-4;
    let mut total = 0.0;
    for (k, w) in angles.windows(2).enumerate() {
        let from: Vec<f64> = w[0].values.iter().map(|d| d.to_radians()).collect();
        let to: Vec<f64> = w[1].values.iter().map(|d| d.to_radians()).collect();
        let mut seg_max = 0.0_f64;
        for j in 0..5 {
            let h = rest_to_rest::min_duration(to[j] - from[j], &lim[j]).unwrap();
            seg_max = seg_max.max(h);
            let on_grid = (h / grid).ceil() * grid;
            let paper = ga[k].values[j];
            assert!(
                paper >= on_grid - print - 1e-3,
                "segment {k} joint {j}: GA {paper} below {on_grid}"
            );
            assert!(
                paper <= on_grid + 9.0 * grid + print,
                "segment {k} joint {j}: GA {paper} vs {on_grid}"
            );
        }
        assert_close!(
            seg_max,
            rest_to_rest::min_common_duration(&from, &to, &lim).unwrap(),
            0.0
        );
        total += seg_max;
    }
    assert_close!(total, 8.585, 0.002, "exact optimum total");
}

/// Found by the proptest sweep: two joints trade off (one joint's ratio falls with `h`, the
/// other's rises), leaving a feasible window of about 1 % in `h`, narrower than one 5 %
/// grid step. The search must find it (local-minimum refinement), not report infeasible.
#[test]
fn regression_narrow_feasible_window_between_grid_points() {
    let l0 = Limits {
        velocity: 2.644805325945307,
        acceleration: 1.3948680357690244,
        jerk: None,
        position: None,
    };
    let l1 = Limits {
        velocity: 1.3433195637241964,
        acceleration: 9.609111905883841,
        jerk: None,
        position: None,
    };
    let f = 0.5697987433773429;
    let fit = |s: State, l: &Limits| {
        State::new(
            s.position,
            s.velocity / 2.0 * f * l.velocity,
            s.acceleration / 5.0 * f * l.acceleration,
        )
    };
    let a = [
        fit(
            State::new(2.4358062613906863, 0.8605877930942452, -1.5808550637701804),
            &l0,
        ),
        fit(
            State::new(2.4566344273099965, -0.7034772159565581, 4.950367337145814),
            &l1,
        ),
    ];
    let b = [
        fit(
            State::new(
                -1.6008926369339904,
                -0.18869706047276488,
                -2.013180163462505,
            ),
            &l0,
        ),
        fit(
            State::new(2.8336827987595177, 0.6217256899805885, -2.780782808692029),
            &l1,
        ),
    ];
    let lim = [l0, l1];
    let ratio = |h: f64| {
        (0..2)
            .map(|j| {
                Quintic::new(a[j], b[j], h)
                    .unwrap()
                    .limit_ratio(&lim[j])
                    .unwrap()
            })
            .fold(0.0_f64, f64::max)
    };
    let h = min_common_duration(&a, &b, &lim, &DurationSearch::default()).unwrap();
    assert!(ratio(h) <= 1.0, "ratio {}", ratio(h));
    assert!(ratio(h * (1.0 - SHRINK)) > 1.0);
    // The window is narrow: 5 % above the answer is infeasible again.
    assert!(
        ratio(h * 1.05) > 1.0,
        "window wider than expected; test no longer pins the bug"
    );
}

/// Regression tests from the hostile-input review (each failed before its fix).
mod hardening {
    use quintic::{
        DurationSearch, Limits, MAX_DURATION, MIN_DURATION, MIN_GRID_RATIO, MIN_SEARCH_TOLERANCE,
        Quintic, QuinticError, State, Trajectory, min_common_duration, rest_to_rest, roots,
        via_point_velocities,
    };
    use std::time::Instant;

    fn unit() -> Limits {
        Limits::new(1.0, 1.0).unwrap()
    }

    #[test]
    fn search_tolerance_below_machine_epsilon_is_rejected() {
        let opts = DurationSearch {
            tolerance: 1e-300,
            max_iterations: 100_000_000,
            ..Default::default()
        };
        let e = min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[unit()], &opts)
            .unwrap_err();
        assert!(
            matches!(e, QuinticError::InvalidOption { field: "tolerance", value, .. } if value.to_bits() == 1e-300_f64.to_bits()),
            "{e}"
        );
    }

    #[test]
    fn search_at_smallest_tolerance_finishes_quickly() {
        // The smallest accepted tolerance is still a few doubles wide, so bisection ends
        // long before a huge max_iterations.
        let opts = DurationSearch {
            tolerance: MIN_SEARCH_TOLERANCE,
            max_iterations: 100_000_000,
            ..Default::default()
        };
        let start = Instant::now();
        let h = min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[unit()], &opts)
            .unwrap();
        assert!(
            start.elapsed().as_secs_f64() < 5.0,
            "took {:?}",
            start.elapsed()
        );
        let exact = rest_to_rest::min_duration(1.0, &unit()).unwrap();
        assert!((h - exact).abs() <= 1e-12 * exact, "{h} vs {exact}");
    }

    #[test]
    fn search_grid_ratio_without_progress_is_rejected() {
        for grid_ratio in [1.0 + 1e-17, 1.0 + 1e-12, MIN_GRID_RATIO * 0.999_999_999_99] {
            let opts = DurationSearch {
                grid_ratio,
                ..Default::default()
            };
            let e = min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[unit()], &opts)
                .unwrap_err();
            assert!(
                matches!(
                    e,
                    QuinticError::InvalidOption {
                        field: "grid_ratio",
                        ..
                    }
                ),
                "{grid_ratio}: {e}"
            );
        }
        let opts = DurationSearch {
            grid_ratio: MIN_GRID_RATIO,
            max_iterations: 50,
            ..Default::default()
        };
        // Accepted (bounded by max_iterations, so it may report no feasible duration).
        let r = min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[unit()], &opts);
        assert!(
            matches!(r, Ok(_) | Err(QuinticError::NoFeasibleDuration { .. })),
            "{r:?}"
        );
    }

    #[test]
    fn search_duration_range_is_bounded() {
        for (min_duration, max_duration) in [(1e-12, 1.0), (1.0, 1e12)] {
            let opts = DurationSearch {
                min_duration,
                max_duration,
                ..Default::default()
            };
            let r = min_common_duration(&[State::rest(0.0)], &[State::rest(1.0)], &[unit()], &opts);
            assert!(
                matches!(r, Err(QuinticError::InvalidOption { .. })),
                "{r:?}"
            );
        }
    }

    #[test]
    fn sample_limit_counts_joints_and_memory() {
        let one = Trajectory::new(&[vec![0.0], vec![1.0]], &[1.0], None, None).unwrap();
        let start = Instant::now();
        let e = one.sample(4.99e7).unwrap_err();
        assert!(
            start.elapsed().as_secs_f64() < 1.0,
            "took {:?}",
            start.elapsed()
        );
        assert!(
            matches!(e, QuinticError::TooManySamples { joints: 1, .. }),
            "{e}"
        );
        // 20 joints at 1e6 Hz for 1 s: 1e6 samples (within MAX_SAMPLES) but 2e7 values.
        let w = vec![vec![0.0; 20], vec![1.0; 20]];
        let many = Trajectory::new(&w, &[1.0], None, None).unwrap();
        let e = many.sample(1e6).unwrap_err();
        assert!(
            matches!(e, QuinticError::TooManySamples { joints: 20, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("20 joints"), "{e}");
        // A normal rate still samples.
        assert_eq!(many.sample(100.0).unwrap().len(), 101);
    }

    #[test]
    fn very_short_segment_is_rejected() {
        let e = Quintic::rest_to_rest(0.0, 1.0, 1e-200).unwrap_err();
        assert!(
            matches!(e, QuinticError::InvalidDuration { value, .. } if value.to_bits() == 1e-200_f64.to_bits()),
            "{e}"
        );
        assert!(e.to_string().contains("1e-9"), "{e}");
        // At the bound everything evaluated is finite.
        let q = Quintic::rest_to_rest(0.0, 1.0, MIN_DURATION).unwrap();
        assert!(q.coefficients().iter().all(|c| c.is_finite()));
        let p = q.peaks();
        for v in [p.velocity.value, p.acceleration.value, p.jerk.value] {
            assert!(v.is_finite() && v != 0.0, "{v}");
        }
        assert!(q.jerk(0.0).is_finite() && q.acceleration(0.3 * MIN_DURATION).is_finite());
    }

    #[test]
    fn very_long_segment_is_rejected() {
        let e = Quintic::new(State::rest(0.0), State::new(0.0, 0.0, -1.0), 1e154).unwrap_err();
        assert!(matches!(e, QuinticError::InvalidDuration { .. }), "{e}");
        let q = Quintic::new(State::rest(0.0), State::new(0.0, 0.0, -1.0), MAX_DURATION).unwrap();
        assert!(q.velocity(0.5 * MAX_DURATION).is_finite());
        assert!(q.peaks().velocity.value.is_finite());
    }

    #[test]
    fn derivative_coefficient_overflow_is_rejected() {
        // b = [0, 0, 0, 1e307, -2e307, 1e307] is finite, but the acceleration polynomial's
        // 20 b5 and 12 b4 overflow.
        let e = Quintic::new(State::rest(0.0), State::new(0.0, 0.0, -2e307), 1.0).unwrap_err();
        assert!(matches!(e, QuinticError::NonFinite { .. }), "{e}");
        // Finite normalised coefficients whose real-time ones (b5 / h⁵) overflow.
        let e = Quintic::rest_to_rest(0.0, 1e270, MIN_DURATION).unwrap_err();
        assert!(matches!(e, QuinticError::NonFinite { .. }), "{e}");
    }

    #[test]
    fn overflowing_durations_and_slopes_are_errors() {
        let tiny = Limits::new(f64::MIN_POSITIVE, f64::MIN_POSITIVE).unwrap();
        let e = rest_to_rest::min_duration(1e300, &tiny).unwrap_err();
        assert!(matches!(e, QuinticError::NonFinite { .. }), "{e}");
        let e =
            rest_to_rest::min_common_duration(&[-f64::MAX], &[f64::MAX], &[unit()]).unwrap_err();
        assert!(e.to_string().contains("to[0] - from[0]"), "{e}");
        let e = rest_to_rest::min_common_duration(&[0.0], &[1e300], &[tiny]).unwrap_err();
        assert!(matches!(e, QuinticError::NonFinite { .. }), "{e}");
        let w = [vec![0.0], vec![1e300], vec![2e300]];
        let e = via_point_velocities(&w, &[1e-300, 1e-300]).unwrap_err();
        assert!(matches!(e, QuinticError::InvalidDuration { .. }), "{e}");
        let e = via_point_velocities(&w, &[1e-9, 1e-9]).unwrap_err();
        assert!(matches!(e, QuinticError::NonFinite { .. }), "{e}");
    }

    #[test]
    fn cubic_on_huge_interval_does_not_report_its_ends() {
        let r: Vec<f64> = roots::cubic_in(1.0, 0.0, 0.0, -1.0, -1e300, 1e300)
            .iter()
            .collect();
        assert_eq!(r.len(), 1, "{r:?}");
        assert!((r[0] - 1.0).abs() <= 1e-15, "{r:?}");
        let r: Vec<f64> = roots::cubic_in(1.0, 0.0, -1.0, 0.0, -1e300, 1e300)
            .iter()
            .collect();
        assert_eq!(r.len(), 3, "{r:?}");
        for (x, want) in r.iter().zip([-1.0, 0.0, 1.0]) {
            assert!((x - want).abs() <= 1e-15, "{r:?}");
        }
        assert_eq!(
            roots::cubic_in(1.0, 0.0, 0.0, -1.0, 1e299, 1e300)
                .iter()
                .count(),
            0
        );
    }

    #[test]
    fn accepted_segments_evaluate_finite_at_extreme_inputs() {
        // Extreme inputs drawn from a fixed list: whatever Quintic::new accepts must
        // evaluate to finite values and finite peaks everywhere.
        let vals = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e300,
            -1e300,
            1e-300,
            f64::MAX,
            -f64::MAX,
            1e154,
            1e-154,
            1e-9,
            1e9,
            3e8,
            2e-9,
            f64::MIN_POSITIVE,
        ];
        let mut seed = 12_345_u64;
        let mut pick = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            vals[usize::try_from(seed % vals.len() as u64).unwrap()]
        };
        let mut accepted = 0;
        for _ in 0..20_000 {
            let (a, b) = (
                State::new(pick(), pick(), pick()),
                State::new(pick(), pick(), pick()),
            );
            let h = pick();
            let Ok(q) = Quintic::new(a, b, h) else {
                continue;
            };
            accepted += 1;
            assert!(
                q.coefficients().iter().all(|c| c.is_finite()),
                "{a:?} {b:?} {h}"
            );
            let p = q.peaks();
            for e in [p.velocity, p.acceleration, p.jerk] {
                assert!(
                    e.value.is_finite() && e.time.is_finite(),
                    "{a:?} {b:?} {h}: {p:?}"
                );
            }
            for s in [0.1, 0.5, 0.9] {
                let t = s * h;
                for v in [q.position(t), q.velocity(t), q.acceleration(t), q.jerk(t)] {
                    assert!(v.is_finite(), "{a:?} {b:?} {h} at {t}");
                }
            }
        }
        assert!(accepted > 100, "only {accepted} accepted");
    }
}

/// An upper bound of |acceleration| over `[0, h]` from the real-time coefficients alone
/// (`sum k (k - 1) |c_k| h^(k-2)`), independent of the crate's extrema.
fn acceleration_bound(c: &[f64], h: f64) -> f64 {
    magnitude(&deriv(&deriv(c)), h)
}

/// The dense-sample check of a position range over `[t0, t1]`: the reported values are the
/// positions at the reported times (independently evaluated), no sample leaves the range,
/// and both ends of the range are attained to within the Taylor bound `A (dt/2)² / 2` (the
/// velocity vanishes at an interior extremum; `A` bounds |acceleration|).
fn check_position_range(
    q: &Quintic,
    range: quintic::PositionExtrema,
    t0: f64,
    t1: f64,
    rounding: f64,
) -> Result<(), TestCaseError> {
    let c = q.coefficients();
    for (name, e) in [("min", range.min), ("max", range.max)] {
        prop_assert!(
            (t0..=t1).contains(&e.time),
            "{name} at {} outside [{t0}, {t1}]",
            e.time
        );
        let at = poly(&c, e.time);
        prop_assert!(
            (at - e.value).abs() <= rounding,
            "{name}: position at the reported time {at} vs reported {} (tol {rounding:e})",
            e.value
        );
    }
    prop_assert!(range.min.value <= range.max.value);
    prop_assert!(range.span() >= 0.0);
    let dt = (t1 - t0) / (DENSE - 1) as f64;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..DENSE {
        let t = if k == DENSE - 1 {
            t1
        } else {
            t0 + k as f64 * dt
        };
        let p = poly(&c, t);
        prop_assert!(
            p >= range.min.value - rounding && p <= range.max.value + rounding,
            "position {p} at t = {t} outside [{}, {}] (tol {rounding:e})",
            range.min.value,
            range.max.value
        );
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let taylor = 0.5 * acceleration_bound(&c, q.duration()) * (0.5 * dt).powi(2);
    prop_assert!(
        hi >= range.max.value - taylor - rounding,
        "max {} not attained: dense max {hi}",
        range.max.value
    );
    prop_assert!(
        lo <= range.min.value + taylor + rounding,
        "min {} not attained: dense min {lo}",
        range.min.value
    );
    Ok(())
}

/// Rounding allowance of a position: the crate's evaluation and the real-time Horner of the
/// check each carry a few dozen roundings of the terms' magnitude.
fn position_rounding(a: State, b: State, h: f64) -> f64 {
    rounding_scale(a, b, h, 0)
}

/// Durations from [`quintic::MIN_DURATION`] to [`quintic::MAX_DURATION`], log-uniform.
fn any_duration() -> impl Strategy<Value = f64> {
    (-9.0..9.0f64).prop_map(|e| 10f64.powf(e))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn position_extrema_never_exceeded_and_attained(a in state(), b in state(), h in log_duration()) {
        let q = Quintic::new(a, b, h).unwrap();
        let range = q.position_extrema();
        check_position_range(&q, range, 0.0, h, position_rounding(a, b, h))?;
        // The ends are candidates: the range holds both boundary positions exactly.
        for p in [a.position, b.position] {
            prop_assert!(range.min.value <= p && p <= range.max.value);
        }
    }

    #[test]
    fn position_extrema_in_a_part_of_the_segment(
        a in state(),
        b in state(),
        h in log_duration(),
        u in 0.0..1.0f64,
        w in 0.0..1.0f64,
    ) {
        let q = Quintic::new(a, b, h).unwrap();
        let (t0, t1) = (u.min(w) * h, u.max(w) * h);
        let part = q.position_extrema_in(t0, t1).unwrap();
        let rounding = position_rounding(a, b, h);
        check_position_range(&q, part, t0, t1, rounding)?;
        let whole = q.position_extrema();
        prop_assert!(part.min.value >= whole.min.value - rounding);
        prop_assert!(part.max.value <= whole.max.value + rounding);
        // The whole segment asked for as a part gives the same range.
        prop_assert_eq!(q.position_extrema_in(0.0, h).unwrap(), whole);
    }

    /// Lower-degree motion (zero motion, constant, constant velocity, ...) makes the
    /// velocity's leading coefficients vanish up to rounding, over every accepted duration.
    #[test]
    fn position_extrema_of_degenerate_motion(
        e in prop::collection::vec(-2.0..2.0f64, 5),
        degree in 0usize..5,
        h in any_duration(),
    ) {
        // Coefficients in s = t / h, so the motion stays of moderate size for any h.
        let bs: Vec<f64> = e.iter().enumerate().map(|(k, &x)| if k <= degree { x } else { 0.0 }).collect();
        let c: Vec<f64> = bs.iter().enumerate().map(|(k, &x)| x / h.powi(k as i32)).collect();
        let d1 = deriv(&c);
        let d2 = deriv(&d1);
        let st = |t: f64| State::new(poly(&c, t), poly(&d1, t), poly(&d2, t));
        let (a, b) = (st(0.0), st(h));
        let q = Quintic::new(a, b, h).unwrap();
        check_position_range(&q, q.position_extrema(), 0.0, h, position_rounding(a, b, h))?;
        let (t0, t1) = (0.25 * h, 0.75 * h);
        check_position_range(&q, q.position_extrema_in(t0, t1).unwrap(), t0, t1, position_rounding(a, b, h))?;
    }

    #[test]
    fn quartic_in_finds_every_sign_change(c in prop::collection::vec(-5.0..5.0f64, 5)) {
        let found = roots::quartic_in(c[4], c[3], c[2], c[1], c[0], 0.0, 1.0);
        for y in found.iter() {
            prop_assert!((0.0..=1.0).contains(&y));
            assert_close!(poly(&c, y), 0.0, eps_scale(magnitude(&c, y)) * 16.0, "residual at {y}");
        }
        let xs: Vec<f64> = (0..=2000).map(|k| f64::from(k) / 2000.0).collect();
        for w in xs.windows(2) {
            if poly(&c, w[0]) * poly(&c, w[1]) < 0.0 {
                prop_assert!(found.iter().any(|y| y >= w[0] && y <= w[1]),
                    "no root in [{}, {}] for {c:?}: {:?}", w[0], w[1], found.as_slice());
            }
        }
    }

    #[test]
    fn quartic_in_recovers_known_roots(
        r in prop::collection::vec(0.0..1.0f64, 4),
        lead in prop_oneof![-1e3..-1e-3f64, 1e-3..1e3f64],
    ) {
        let mut r = r.clone();
        r.sort_by(f64::total_cmp);
        // Clustered roots are ill-conditioned by nature (the sweep above covers them).
        prop_assume!(r.windows(2).all(|w| w[1] - w[0] >= 0.01));
        // lead (x - r0)(x - r1)(x - r2)(x - r3), lowest degree first.
        let mut c = vec![lead];
        for &x in &r {
            let mut next = vec![0.0; c.len() + 1];
            for (k, &ck) in c.iter().enumerate() {
                next[k + 1] += ck;
                next[k] -= x * ck;
            }
            c = next;
        }
        let found = roots::quartic_in(c[4], c[3], c[2], c[1], c[0], -0.5, 1.5);
        prop_assert_eq!(found.len(), 4, "{:?} for roots {:?}", found.as_slice(), r);
        for (&x, y) in r.iter().zip(found.iter()) {
            let tol = eps_scale(magnitude(&c, x)) / poly(&deriv(&c), x).abs();
            prop_assert!((y - x).abs() <= tol, "root {x}: found {y}, off {:e} > {tol:e}", (y - x).abs());
        }
    }

    #[test]
    fn rest_to_rest_limit_ratio_agrees_with_general_extrema(
        d in -3.0..3.0f64,
        h in 0.01..10.0f64,
        l in limits(),
    ) {
        let closed = rest_to_rest::limit_ratio(d, h, &l).unwrap();
        let general = Quintic::rest_to_rest(0.0, d, h).unwrap().limit_ratio(&l).unwrap();
        assert_close!(closed, general, eps_scale(general), "d {d}, h {h}");
    }
}

#[test]
fn regression_position_extrema_find_an_overshoot() {
    // Starts at 0 moving fast, must stop at 1: overshoots past 1 before settling (the
    // pipeline's position-limit check depends on this interior maximum).
    let q = Quintic::new(State::new(0.0, 5.0, 0.0), State::rest(1.0), 1.0).unwrap();
    let r = q.position_extrema();
    assert!(r.max.value > 1.0 + 1e-3, "an overshoot: {:?}", r.max);
    assert!(r.max.time > 0.0 && r.max.time < 1.0, "{:?}", r.max);
    assert_close!(q.velocity(r.max.time), 0.0, 1e-12);
    assert_close!(r.min.value, 0.0, 0.0);
    assert_close!(r.min.time, 0.0, 0.0);
}

#[test]
fn regression_position_extrema_of_zero_motion_is_the_start() {
    let q = Quintic::rest_to_rest(0.7, 0.7, 3.0).unwrap();
    let r = q.position_extrema();
    for e in [r.min, r.max] {
        assert_close!(e.value, 0.7, 0.0);
        assert_close!(e.time, 0.0, 0.0);
    }
    assert_close!(r.span(), 0.0, 0.0);
    let r = q.position_extrema_in(1.0, 1.0).unwrap();
    assert_close!(r.min.time, 1.0, 0.0);
    assert_close!(r.max.time, 1.0, 0.0);
}

#[test]
fn position_extrema_in_rejects_bad_intervals() {
    let q = Quintic::rest_to_rest(0.0, 1.0, 2.0).unwrap();
    for (t0, t1, bad) in [
        (-0.1, 1.0, -0.1),
        (0.0, 2.5, 2.5),
        (f64::NAN, 1.0, f64::NAN),
    ] {
        let e = q.position_extrema_in(t0, t1).unwrap_err();
        assert!(
            matches!(e, QuinticError::TimeOutOfRange { value, duration }
                if (value.to_bits() == bad.to_bits()) && duration.to_bits() == 2f64.to_bits()),
            "{e}"
        );
    }
    let e = q.position_extrema_in(1.5, 0.5).unwrap_err();
    assert!(
        matches!(e, QuinticError::ReversedInterval { start, end } if start > end),
        "{e}"
    );
    assert!(e.to_string().contains("[1.5, 0.5]"), "{e}");
}

#[test]
fn regression_rest_to_rest_limit_ratio_is_the_closed_form_peaks_bit_for_bit() {
    // The GA oracle's fast path: (peak velocity / vmax) max (peak acceleration / amax),
    // exactly, so oracle verdicts (and the pipeline's outputs) do not move.
    let l = Limits::new(2.0, 0.9).unwrap();
    for (d, h) in [(0.507, 1.3), (-1.2, 0.4), (1e-6, 7.0), (3.0, 2.2)] {
        let want = (rest_to_rest::peak_velocity(d, h) / l.velocity)
            .max(rest_to_rest::peak_acceleration(d, h) / l.acceleration);
        let got = rest_to_rest::limit_ratio(d, h, &l).unwrap();
        assert_eq!(got.to_bits(), want.to_bits(), "d {d}, h {h}");
    }
    let j = l.with_jerk(3.0).unwrap();
    let got = rest_to_rest::limit_ratio(1.0, 0.5, &j).unwrap();
    assert_close!(got, rest_to_rest::peak_jerk(1.0, 0.5) / 3.0, 0.0);
}

#[test]
fn rest_to_rest_limit_ratio_edge_cases() {
    let l = Limits::new(1.0, 1.0).unwrap();
    assert_close!(rest_to_rest::limit_ratio(0.0, 0.0, &l).unwrap(), 0.0, 0.0);
    assert_close!(
        rest_to_rest::limit_ratio(0.0, f64::NAN, &l).unwrap(),
        0.0,
        0.0
    );
    for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let r = rest_to_rest::limit_ratio(0.5, h, &l).unwrap();
        assert!(r.is_infinite() && r > 0.0, "h {h}: {r}");
    }
    assert!(
        rest_to_rest::limit_ratio(f64::NAN, 1.0, &l)
            .unwrap()
            .is_infinite()
    );
    let bad = Limits {
        velocity: 1.0,
        acceleration: f64::NAN,
        jerk: None,
        position: None,
    };
    assert!(matches!(
        rest_to_rest::limit_ratio(0.5, 1.0, &bad),
        Err(QuinticError::InvalidLimit { field, .. }) if field == "limits.acceleration"
    ));
}

#[test]
fn quartic_in_repeated_and_end_roots() {
    // (x - 0.5)² (x - 0.25) (x - 1): a double root inside, a simple root at the end
    // (every coefficient exact in binary).
    let c = [0.0625, -0.5625, 1.75, -2.25, 1.0]; // lowest degree first
    let r: Vec<f64> = roots::quartic_in(c[4], c[3], c[2], c[1], c[0], 0.0, 1.0)
        .iter()
        .collect();
    assert_eq!(r.len(), 3, "{r:?}");
    for (x, want, tol) in [(r[0], 0.25, 1e-14), (r[1], 0.5, 1e-7), (r[2], 1.0, 1e-14)] {
        assert!((x - want).abs() <= tol, "{r:?}");
    }
    // Identically zero, non-finite, empty interval, negligible leading coefficient.
    assert!(roots::quartic_in(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0).is_empty());
    assert!(roots::quartic_in(f64::NAN, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0).is_empty());
    assert!(roots::quartic_in(1.0, 0.0, 0.0, 0.0, -0.5, 1.0, 0.0).is_empty());
    let r: Vec<f64> = roots::quartic_in(1e-300, 0.0, 0.0, 1.0, -0.5, 0.0, 1.0)
        .iter()
        .collect();
    assert_eq!(r.len(), 1, "{r:?}");
    assert!((r[0] - 0.5).abs() <= 1e-15, "{r:?}");
    // A huge interval is narrowed to the root bound: the ends are not reported.
    let r: Vec<f64> = roots::quartic_in(1.0, 0.0, 0.0, 0.0, -1.0, -1e300, 1e300)
        .iter()
        .collect();
    assert_eq!(r.len(), 2, "{r:?}");
    for (x, want) in r.iter().zip([-1.0, 1.0]) {
        assert!((x - want).abs() <= 1e-15, "{r:?}");
    }
}

/// Allowed difference between the reverse and the forward trajectory at mirrored times,
/// relative to the magnitude of the quantity (the reverse is rebuilt from the boundary
/// states, so they agree up to the rounding of two polynomial constructions).
const REVERSE_TOLERANCE: f64 = 1e-9;

/// Forward difference step (s) of the finite-difference check of the reverse's velocity.
const REVERSE_FD_STEP: f64 = 1e-6;

#[test]
fn reversed_trajectory_is_the_time_reverse_in_position_velocity_acceleration_and_jerk() {
    // Three segments of two joints, moving through the interior waypoints (non-zero
    // velocities and accelerations there), at rest at both ends.
    let points = vec![
        vec![0.0, 1.0],
        vec![0.4, 0.7],
        vec![1.1, 0.9],
        vec![1.5, -0.2],
    ];
    let durations = [0.7, 1.3, 0.9];
    let v = vec![
        vec![0.0, 0.0],
        vec![0.8, -0.3],
        vec![0.5, 0.6],
        vec![0.0, 0.0],
    ];
    let a = vec![
        vec![0.0, 0.0],
        vec![0.2, 1.1],
        vec![-0.9, -0.4],
        vec![0.0, 0.0],
    ];
    let fwd = Trajectory::new(&points, &durations, Some(&v), Some(&a)).unwrap();
    let rev = fwd.reversed().unwrap();
    let total = fwd.total_duration();
    assert_eq!(
        rev.total_duration().to_bits(),
        total.to_bits(),
        "the same duration exactly"
    );
    assert_eq!(rev.segments().len(), 3);
    // Segment k of the reverse is segment 2 - k of the forward, same duration.
    for (k, s) in rev.segments().iter().enumerate() {
        assert_eq!(
            s.duration().to_bits(),
            durations[2 - k].to_bits(),
            "segment {k}"
        );
    }
    // The forward's segment and local time at `t`, found here from the durations.
    let locate = |t: f64| {
        let mut start = 0.0;
        for (i, &h) in durations.iter().enumerate() {
            if t < start + h || i + 1 == durations.len() {
                return (i, t - start);
            }
            start += h;
        }
        unreachable!()
    };
    // Instants that avoid the joins (jerk may jump there).
    for k in 0..=97 {
        let t = total * (f64::from(k) + 0.31) / 98.5;
        let (i, local) = locate(total - t);
        let (ir, local_r) = locate_in(&rev, t);
        assert_eq!(ir, 2 - i, "segment at {t}");
        for j in 0..2 {
            let q = &fwd.segments()[i].joints()[j];
            let r = &rev.segments()[ir].joints()[j];
            // Derivative k of the reverse is (-1)^k times the forward's at the mirror.
            let pairs = [
                ("q", r.position(local_r), q.position(local)),
                ("v", r.velocity(local_r), -q.velocity(local)),
                ("a", r.acceleration(local_r), q.acceleration(local)),
                ("jerk", r.jerk(local_r), -q.jerk(local)),
            ];
            for (what, got, want) in pairs {
                let tol = REVERSE_TOLERANCE * (1.0 + want.abs());
                assert_close!(got, want, tol, "{what} of joint {j} at {t}");
            }
            // Independently of the forward's derivatives: the reverse's velocity is the
            // rate of change of the forward's position at the mirrored time, negated.
            let fd = (fwd.sample_at(total - t + REVERSE_FD_STEP).position[j]
                - fwd.sample_at(total - t - REVERSE_FD_STEP).position[j])
                / (2.0 * REVERSE_FD_STEP);
            assert_close!(rev.sample_at(t).velocity[j], -fd, 1e-6, "fd v at {t}");
        }
    }
    // Ends: the reverse starts where the forward ends, at rest, and vice versa.
    assert_eq!(rev.sample_at(0.0).position, points[3]);
    assert_eq!(rev.sample_at(total).position, points[0]);
    assert_eq!(rev.sample_at(0.0).velocity, vec![0.0, 0.0]);
    // Reversing twice gives the forward back.
    let back = rev.reversed().unwrap();
    for k in 0..=20 {
        let t = total * f64::from(k) / 20.0;
        let (x, y) = (back.sample_at(t), fwd.sample_at(t));
        for j in 0..2 {
            assert_close!(x.position[j], y.position[j], 1e-12, "twice q at {t}");
            assert_close!(x.velocity[j], y.velocity[j], 1e-12, "twice v at {t}");
        }
    }
}

/// The segment of `traj` holding time `t` and the local time in it.
fn locate_in(traj: &Trajectory, t: f64) -> (usize, f64) {
    let starts = traj.segment_starts();
    let i = starts.partition_point(|&s| s <= t).saturating_sub(1);
    (i, t - starts[i])
}
