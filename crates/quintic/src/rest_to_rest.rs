//! Closed forms for the paper's rest-to-rest quintic (docs/PAPER.md §3).
//!
//! `q(t) = q_a + D (10 s³ - 15 s⁴ + 6 s⁵)`, `s = t / h`, `D = q_b - q_a`, zero velocity and
//! acceleration at both ends. Its peaks are
//! - velocity `15 |D| / (8 h)` at `s = 1/2`,
//! - acceleration `10 |D| / (sqrt(3) h²)` at `s = (3 ∓ sqrt 3) / 6`,
//! - jerk `60 |D| / h³` at `s = 0` and `s = 1`,
//!
//! so the shortest duration meeting the limits of one joint is
//! `h* = max(15 |D| / (8 vmax), sqrt(10 |D| / (sqrt(3) amax)), cbrt(60 |D| / jmax))`
//! (the last term only with a jerk limit, which goes beyond the paper). A joint that does
//! not move (`D = 0`) needs no time: `h* = 0`.

use crate::Limits;
use crate::error::{QuinticError, check_finite};

/// Phase `s = t / h` of the velocity peak.
pub const VELOCITY_PEAK_PHASE: f64 = 0.5;

/// Phase `s = (3 - sqrt 3) / 6` of the first acceleration peak (the second is at `1 - s`).
pub const ACCELERATION_PEAK_PHASE: f64 = (3.0 - 1.732_050_807_568_877_2) / 6.0;

/// `sqrt(3)`.
const SQRT_3: f64 = 1.732_050_807_568_877_2;

/// The closed form `k |D| / h^n`, returning 0 for `D = 0` and +inf for a duration that is
/// not positive (or a non-finite distance), so the result is never NaN.
fn peak(k: f64, distance: f64, duration: f64, power: i32) -> f64 {
    if distance == 0.0 {
        return 0.0;
    }
    if !(distance.is_finite() && duration.is_finite() && duration > 0.0) {
        return f64::INFINITY;
    }
    k * distance.abs() / duration.powi(power)
}

/// Peak |velocity| (rad/s) of a rest-to-rest move over `distance` (rad) in `duration` (s):
/// `15 |D| / (8 h)`.
///
/// Returns 0 when `distance = 0` (for any duration) and +inf for a non-positive or
/// non-finite duration or a non-finite distance (never NaN).
#[must_use]
pub fn peak_velocity(distance: f64, duration: f64) -> f64 {
    peak(15.0 / 8.0, distance, duration, 1)
}

/// Peak |acceleration| (rad/s²): `10 |D| / (sqrt(3) h²)`. Edge cases as
/// [`peak_velocity`].
#[must_use]
pub fn peak_acceleration(distance: f64, duration: f64) -> f64 {
    peak(10.0 / SQRT_3, distance, duration, 2)
}

/// Peak |jerk| (rad/s³): `60 |D| / h³`, at both ends. Edge cases as [`peak_velocity`].
#[must_use]
pub fn peak_jerk(distance: f64, duration: f64) -> f64 {
    peak(60.0, distance, duration, 3)
}

/// How close a rest-to-rest move over `distance` (rad) in `duration` (s) comes to
/// `limits`, from the closed forms: the largest of `peak_velocity / vmax`,
/// `peak_acceleration / amax` and (with a jerk limit) `peak_jerk / jmax`. The same number
/// as [`crate::Quintic::limit_ratio`] of [`crate::Quintic::rest_to_rest`] up to rounding,
/// without building the polynomial or solving for its extrema (the fast path of a
/// duration search).
///
/// Returns 0 when `distance = 0` (for any duration) and +inf for a non-positive or
/// non-finite duration or a non-finite distance, as [`peak_velocity`] (never NaN).
///
/// # Errors
/// [`QuinticError::InvalidLimit`] for a limit that is not finite and strictly positive.
pub fn limit_ratio(distance: f64, duration: f64, limits: &Limits) -> Result<f64, QuinticError> {
    limits.validate()?;
    let mut ratio = (peak_velocity(distance, duration) / limits.velocity)
        .max(peak_acceleration(distance, duration) / limits.acceleration);
    if let Some(j) = limits.jerk {
        ratio = ratio.max(peak_jerk(distance, duration) / j);
    }
    Ok(ratio)
}

/// The shortest duration (s) of a rest-to-rest move over `distance` (rad) that keeps
/// |velocity| and |acceleration| (and |jerk|, if limited) within `limits`. `D = 0` gives 0.
///
/// # Errors
/// [`QuinticError::NonFinite`] for a non-finite distance, or naming `min_duration` when
/// the result overflows (a huge distance over tiny limits), [`QuinticError::InvalidLimit`]
/// for a limit that is not finite and strictly positive.
pub fn min_duration(distance: f64, limits: &Limits) -> Result<f64, QuinticError> {
    single_joint(distance, limits, "min_duration", min_duration_unchecked)
}

/// `time(distance, limits)` with the distance and the limits checked first and the result
/// checked finite (naming `name` when it overflows): the checks of every single-joint time
/// here, as [`slowest_joint`] has them for several joints.
fn single_joint(
    distance: f64,
    limits: &Limits,
    name: &str,
    time: fn(f64, &Limits) -> f64,
) -> Result<f64, QuinticError> {
    check_finite(|| "distance".to_string(), distance)?;
    limits.validate()?;
    let t = time(distance, limits);
    check_finite(|| format!("{name} (distance / limits overflows)"), t)?;
    Ok(t)
}

fn min_duration_unchecked(distance: f64, limits: &Limits) -> f64 {
    let d = distance.abs();
    if d == 0.0 {
        return 0.0;
    }
    let mut h = (15.0 * d / (8.0 * limits.velocity))
        .max((10.0 * d / (SQRT_3 * limits.acceleration)).sqrt());
    if let Some(j) = limits.jerk {
        h = h.max((60.0 * d / j).cbrt());
    }
    h
}

/// The shortest common duration (s) of a multi-joint rest-to-rest move from `from` to `to`
/// (rad, one entry per joint) under per-joint `limits`: the largest single-joint
/// [`min_duration`] (docs/PAPER.md §3: the segment's duration is the largest over the joints).
///
/// # Errors
/// [`QuinticError::LengthMismatch`] when the three slices differ in length,
/// [`QuinticError::NonFinite`] / [`QuinticError::InvalidLimit`] as [`min_duration`], and
/// [`QuinticError::NonFinite`] naming `to[j] - from[j]` when the displacement overflows.
pub fn min_common_duration(
    from: &[f64],
    to: &[f64],
    limits: &[Limits],
) -> Result<f64, QuinticError> {
    slowest_joint(from, to, limits, "min_duration", min_duration_unchecked)
}

/// The largest `time(to[j] - from[j], limits[j])` over the joints, every input checked
/// (lengths, finiteness, limits, overflow of the displacement and of `time`, named `name`).
fn slowest_joint(
    from: &[f64],
    to: &[f64],
    limits: &[Limits],
    name: &str,
    time: fn(f64, &Limits) -> f64,
) -> Result<f64, QuinticError> {
    for (field, len) in [("to", to.len()), ("limits", limits.len())] {
        if len != from.len() {
            return Err(QuinticError::LengthMismatch {
                field: field.to_string(),
                expected: from.len(),
                found: len,
            });
        }
    }
    let mut h = 0.0_f64;
    for (j, ((&a, &b), l)) in from.iter().zip(to).zip(limits).enumerate() {
        check_finite(|| format!("from[{j}]"), a)?;
        check_finite(|| format!("to[{j}]"), b)?;
        l.validate_named(&|| format!("limits[{j}]"))?;
        let d = b - a;
        check_finite(
            || format!("to[{j}] - from[{j}] (displacement overflows)"),
            d,
        )?;
        let hj = time(d, l);
        check_finite(
            || format!("{name} of joint {j} (distance / limits overflows)"),
            hj,
        )?;
        h = h.max(hj);
    }
    Ok(h)
}

/// The time-optimal rest-to-rest time (s) of one joint over `distance` (rad) under the
/// velocity and acceleration limits of `limits`: the bang-bang profile (full acceleration,
/// then full deceleration) `2 sqrt(|D| / amax)` when its peak speed `sqrt(|D| amax)` stays
/// within `vmax`, otherwise the trapezoid (accelerate, cruise at `vmax`, decelerate)
/// `|D| / vmax + vmax / amax`. `D = 0` gives 0.
///
/// No motion from rest to rest over `distance` within these limits can be shorter, whatever
/// its shape (quintic or not, stopping on the way or not), so it is a lower bound of every
/// timing of the move, the physical limit a trajectory's total is compared with. The jerk
/// limit, if any, is ignored: a jerk limit only lengthens the optimum, so the bound stays a
/// bound (not the tightest one).
///
/// # Errors
/// [`QuinticError::NonFinite`] for a non-finite distance, or naming `bang_bang_time` when the
/// result overflows, [`QuinticError::InvalidLimit`] for a limit that is not finite and
/// strictly positive.
pub fn bang_bang_time(distance: f64, limits: &Limits) -> Result<f64, QuinticError> {
    single_joint(distance, limits, "bang_bang_time", bang_bang_unchecked)
}

fn bang_bang_unchecked(distance: f64, limits: &Limits) -> f64 {
    let d = distance.abs();
    if d == 0.0 {
        return 0.0;
    }
    let (v, a) = (limits.velocity, limits.acceleration);
    // The triangle's peak speed sqrt(d a) reaches v exactly when d = v² / a.
    if d <= v * (v / a) {
        2.0 * (d / a).sqrt()
    } else {
        d / v + v / a
    }
}

/// The time-optimal rest-to-rest time (s) of one joint over `distance` (rad) under all of
/// `limits`, the jerk limit included: without one, [`bang_bang_time`]; with one, the
/// double-S profile (jerk `±jmax` phases of `tj` round constant-acceleration phases of `ta`,
/// then a cruise), in closed form by the three cases of which limits the move reaches:
/// - `vmax` (cruise): the acceleration phase reaches `a* = min(amax, sqrt(vmax jmax))` and
///   lasts `Ta = vmax / a* + a* / jmax`; the time is `|D| / vmax + Ta`;
/// - `amax` but not `vmax`: the peak speed `vp` solves `vp² / amax + vp amax / jmax = |D|`,
///   the time is `2 (vp / amax + amax / jmax)`;
/// - neither: `4 (|D| / (2 jmax))^(1/3)`.
///
/// No motion within the limits is shorter, so this is the tighter lower bound where a jerk
/// limit applies (at least [`bang_bang_time`], equal to it as `jmax` grows; where the
/// limits' products leave the range of `f64`, the bang-bang time).
///
/// # Errors
/// As [`bang_bang_time`] (naming `limited_time`).
pub fn limited_time(distance: f64, limits: &Limits) -> Result<f64, QuinticError> {
    single_joint(distance, limits, "limited_time", limited_unchecked)
}

fn limited_unchecked(distance: f64, limits: &Limits) -> f64 {
    let bang_bang = bang_bang_unchecked(distance, limits);
    let Some(j) = limits.jerk else {
        return bang_bang;
    };
    // Products of limits far outside any robot's (1e-300, 1e300) can underflow or overflow
    // on the way and give a time below the bang-bang one, which is a bound in any case.
    let t = double_s_unchecked(distance, limits, j);
    if t >= bang_bang { t } else { bang_bang }
}

/// The double-S time of [`limited_time`] under `limits` and the jerk limit `j`.
fn double_s_unchecked(distance: f64, limits: &Limits, j: f64) -> f64 {
    let d = distance.abs();
    if d == 0.0 {
        return 0.0;
    }
    let (v, a) = (limits.velocity, limits.acceleration);
    // Reaching v: the acceleration phase's peak a* and duration, and the distance of the
    // acceleration and deceleration phases together (v times that duration).
    let peak = a.min((v * j).sqrt());
    let ramp = v / peak + peak / j;
    if d >= v * ramp {
        return d / v + ramp;
    }
    // Not reaching v. Reaching a needs a peak speed vp >= a² / j, where the distance is
    // vp (vp / a + a / j); below it the profile is jerk phases only.
    let vp_min = a * a / j;
    if d >= vp_min * (vp_min / a + a / j) {
        // vp² / a + vp a / j - d = 0, the positive root, written without cancellation.
        let b = a / j;
        let vp = 2.0 * d / (b + (b * b + 4.0 * d / a).sqrt());
        return 2.0 * (vp / a + a / j);
    }
    4.0 * (d / (2.0 * j)).cbrt()
}

/// The slowest joint's [`limited_time`] from `from` to `to` (rad): the tightest of these
/// lower bounds where a jerk limit applies.
///
/// # Errors
/// As [`bang_bang_common_time`] (naming `limited_time`).
pub fn limited_common_time(
    from: &[f64],
    to: &[f64],
    limits: &[Limits],
) -> Result<f64, QuinticError> {
    slowest_joint(from, to, limits, "limited_time", limited_unchecked)
}

/// The lower bound (s) of any rest-to-rest motion of several joints from `from` to `to`
/// (rad, one entry per joint) under per-joint `limits`: the slowest joint's
/// [`bang_bang_time`] (every joint must complete its own move).
///
/// # Errors
/// [`QuinticError::LengthMismatch`] when the three slices differ in length, and the errors of
/// [`bang_bang_time`] naming the joint (`from[j]`, `limits[j]`, the displacement).
pub fn bang_bang_common_time(
    from: &[f64],
    to: &[f64],
    limits: &[Limits],
) -> Result<f64, QuinticError> {
    slowest_joint(from, to, limits, "bang_bang_time", bang_bang_unchecked)
}

#[cfg(test)]
mod tests {
    use super::*;
    use test_support::assert_close;

    #[test]
    fn phase_constant_matches_formula() {
        assert_close!(ACCELERATION_PEAK_PHASE, (3.0 - 3f64.sqrt()) / 6.0, 1e-16);
        assert_close!(SQRT_3, 3f64.sqrt(), 0.0);
    }

    #[test]
    fn zero_distance_and_edge_cases() {
        let l = Limits::new(1.0, 1.0).unwrap();
        assert_close!(min_duration(0.0, &l).unwrap(), 0.0, 0.0);
        assert_close!(peak_velocity(0.0, 0.0), 0.0, 0.0);
        assert!(peak_velocity(1.0, 0.0).is_infinite());
        assert!(peak_acceleration(1.0, -1.0).is_infinite());
        assert!(peak_jerk(f64::NAN, 1.0).is_infinite());
        assert!(min_duration(f64::NAN, &l).is_err());
        let bad = Limits {
            velocity: 1.0,
            acceleration: 0.0,
            jerk: None,
            position: None,
        };
        assert!(matches!(
            min_duration(1.0, &bad),
            Err(QuinticError::InvalidLimit { .. })
        ));
        let bad = Limits {
            velocity: 1.0,
            acceleration: 1.0,
            jerk: Some(f64::INFINITY),
            position: None,
        };
        assert!(matches!(
            min_duration(1.0, &bad),
            Err(QuinticError::InvalidLimit { .. })
        ));
        assert!(Limits::new(-1.0, 1.0).is_err());
    }

    #[test]
    fn which_limit_binds() {
        // Velocity-bound: 15 D / 8 v = 1.875 with D = v = 1; the acceleration term with a
        // large amax is smaller.
        let l = Limits::new(1.0, 100.0).unwrap();
        assert_close!(min_duration(1.0, &l).unwrap(), 1.875, 1e-15);
        let l = Limits::new(100.0, 1.0).unwrap();
        assert_close!(
            min_duration(-1.0, &l).unwrap(),
            (10.0 / 3f64.sqrt()).sqrt(),
            1e-15
        );
        let l = Limits::new(100.0, 100.0).unwrap().with_jerk(1.0).unwrap();
        assert_close!(min_duration(1.0, &l).unwrap(), 60f64.cbrt(), 1e-14);
    }

    /// Brute force, independent of the closed form: the farthest a joint can go from rest
    /// to rest in `t` under |v| <= vmax, |a| <= amax follows the speed envelope
    /// `min(amax s, vmax, amax (t - s))` (accelerate as hard as allowed, brake as late as
    /// possible); integrated with the midpoint rule on `STEPS` pieces.
    fn farthest(t: f64, vmax: f64, amax: f64) -> f64 {
        const STEPS: usize = 4000;
        let dt = t / STEPS as f64;
        (0..STEPS)
            .map(|i| {
                let s = (i as f64 + 0.5) * dt;
                (amax * s).min(vmax).min(amax * (t - s)) * dt
            })
            .sum()
    }

    /// The shortest time on a grid of `GRID` steps up to `t_max` that reaches `d`.
    fn brute_force_time(d: f64, vmax: f64, amax: f64, t_max: f64) -> f64 {
        const GRID: usize = 20_000;
        (1..=GRID)
            .map(|i| t_max * i as f64 / GRID as f64)
            .find(|&t| farthest(t, vmax, amax) >= d)
            .unwrap_or(f64::INFINITY)
    }

    #[test]
    fn bang_bang_time_matches_a_brute_force_search_in_both_regimes() {
        // (distance, vmax, amax): triangles (v never reached) and trapezoids.
        for (d, v, a) in [
            (1.0, 10.0, 1.0),
            (
                61.9f64.to_radians(),
                120f64.to_radians(),
                50f64.to_radians(),
            ),
            (3.0, 1.0, 2.0),
            (0.5, 0.5, 1.0),
            (0.25, 0.5, 1.0), // exactly at the corner: d = v² / a
        ] {
            let l = Limits::new(v, a).unwrap();
            let t = bang_bang_time(d, &l).unwrap();
            let t_max = 2.0 * t;
            let step = t_max / 20_000.0;
            let brute = brute_force_time(d, v, a, t_max);
            assert!(
                (brute - t).abs() <= 2.0 * step,
                "d {d} v {v} a {a}: closed form {t}, brute force {brute}"
            );
            // Sign of the move does not matter.
            assert_close!(bang_bang_time(-d, &l).unwrap(), t, 0.0);
        }
    }

    #[test]
    fn bang_bang_time_bounds_the_quintic_and_names_the_papers_limit() {
        // docs/PAPER.md §3 and issue 9: joint 3 moves 61.9 deg with amax 50 deg/s² (vmax
        // 120 deg/s not reached): 2 sqrt(61.9 / 50) = 2.2253 s.
        let l = Limits::new(120f64.to_radians(), 50f64.to_radians()).unwrap();
        let d = 61.9f64.to_radians();
        assert_close!(
            bang_bang_time(d, &l).unwrap(),
            2.0 * (61.9f64 / 50.0).sqrt(),
            1e-12
        );
        // A jerk limit is ignored (still a bound).
        let lj = l.with_jerk(1.0).unwrap();
        assert_close!(
            bang_bang_time(d, &lj).unwrap(),
            bang_bang_time(d, &l).unwrap(),
            0.0
        );
        // Every quintic rest-to-rest move is slower than the bang-bang bound.
        for k in 1..50 {
            let d = 0.05 * f64::from(k);
            assert!(min_duration(d, &l).unwrap() > bang_bang_time(d, &l).unwrap());
        }
    }

    #[test]
    fn bang_bang_common_time_is_the_slowest_joint_and_rejects_bad_input() {
        let l = [
            Limits::new(1.0, 1.0).unwrap(),
            Limits::new(1.0, 4.0).unwrap(),
        ];
        let t = bang_bang_common_time(&[0.0, 0.0], &[0.5, -3.0], &l).unwrap();
        // joint 1: triangle 2 sqrt(0.5); joint 2: trapezoid 3 / 1 + 1 / 4.
        assert_close!(t, 3.25, 1e-15);
        assert_close!(
            bang_bang_common_time(&[1.0], &[1.0], &l[..1]).unwrap(),
            0.0,
            0.0
        );
        assert!(matches!(
            bang_bang_common_time(&[0.0], &[1.0, 2.0], &l),
            Err(QuinticError::LengthMismatch { .. })
        ));
        assert!(matches!(
            bang_bang_common_time(&[f64::NAN], &[1.0], &l[..1]),
            Err(QuinticError::NonFinite { .. })
        ));
        assert!(matches!(
            bang_bang_time(f64::INFINITY, &l[0]),
            Err(QuinticError::NonFinite { .. })
        ));
        let bad = Limits {
            velocity: 1.0,
            acceleration: -1.0,
            jerk: None,
            position: None,
        };
        assert!(matches!(
            bang_bang_time(1.0, &bad),
            Err(QuinticError::InvalidLimit { .. })
        ));
        // An overflowing result is an error, not +inf.
        let tiny = Limits::new(1e-300, 1e-300).unwrap();
        assert!(bang_bang_time(1e300, &tiny).is_err());
    }

    #[test]
    fn limited_time_in_its_three_cases_by_hand() {
        // Cruise: jerk 1 s up to a = 1 and 1 s down to v = 1 (1 m), 8 m at 1 m/s, the same
        // down: 12 s.
        let l = Limits::new(1.0, 1.0).unwrap().with_jerk(1.0).unwrap();
        assert_close!(limited_time(10.0, &l).unwrap(), 12.0, 1e-14);
        // Acceleration reached, not the speed: vp² + vp - 10 = 0, 2 (vp + 1).
        let l = Limits::new(10.0, 1.0).unwrap().with_jerk(1.0).unwrap();
        let vp = (41f64.sqrt() - 1.0) / 2.0;
        assert_close!(limited_time(-10.0, &l).unwrap(), 2.0 * (vp + 1.0), 1e-14);
        // Jerk phases only: 1 s up, 1 s down (1 m at 1 m/s), the same down: 4 s for 2 m.
        let l = Limits::new(10.0, 10.0).unwrap().with_jerk(1.0).unwrap();
        assert_close!(limited_time(2.0, &l).unwrap(), 4.0, 1e-14);
        // Without a jerk limit, the bang-bang time; no distance, no time.
        let l = Limits::new(2.0, 3.0).unwrap();
        assert_close!(
            limited_time(5.0, &l).unwrap(),
            bang_bang_time(5.0, &l).unwrap(),
            0.0
        );
        assert_close!(
            limited_time(0.0, &l.with_jerk(1.0).unwrap()).unwrap(),
            0.0,
            0.0
        );
        assert!(limited_time(f64::NAN, &l).is_err());
    }

    #[test]
    fn limited_time_lies_between_bang_bang_and_the_quintic_and_is_continuous() {
        // Any motion within the limits (the jerk-limited quintic of `min_duration`) takes at
        // least the optimum, which takes at least the bang-bang time; across each case
        // boundary the time is continuous and it grows with the distance.
        for (v, a, j) in [
            (1.0, 1.0, 1.0),
            (10.0, 1.0, 1.0),
            (10.0, 10.0, 1.0),
            (1.1, 0.87, 4.36),
        ] {
            let l = Limits::new(v, a).unwrap().with_jerk(j).unwrap();
            let mut last = 0.0;
            for k in 1..=400 {
                let d = 0.05 * f64::from(k);
                let t = limited_time(d, &l).unwrap();
                assert!(t >= bang_bang_time(d, &l).unwrap() * (1.0 - 1e-12), "{d}");
                assert!(t <= min_duration(d, &l).unwrap() * (1.0 + 1e-12), "{d}");
                assert!(t > last, "{d}");
                last = t;
            }
            let peak = a.min((v * j).sqrt());
            let cruise = v * (v / peak + peak / j);
            let accel = (a * a / j) * (a / j + a / j);
            for edge in [cruise, accel] {
                let (below, above) = (edge * (1.0 - 1e-9), edge * (1.0 + 1e-9));
                let jump = limited_time(above, &l).unwrap() - limited_time(below, &l).unwrap();
                assert!(jump.abs() < 1e-6, "{v} {a} {j} at {edge}: {jump}");
            }
        }
        // Limits whose products underflow never give less than the bang-bang time.
        let tiny = Limits::new(1e-300, 1e-300)
            .unwrap()
            .with_jerk(1e-300)
            .unwrap();
        for d in [1e-300, 1.0, 1e300] {
            if let Ok(t) = limited_time(d, &tiny) {
                assert!(t >= bang_bang_time(d, &tiny).unwrap(), "{d}: {t}");
            }
        }
        // A very large jerk limit gives the bang-bang time.
        let l = Limits::new(1.0, 2.0).unwrap();
        let stiff = l.with_jerk(1e12).unwrap();
        for d in [0.1, 0.5, 3.0] {
            let (t, b) = (
                limited_time(d, &stiff).unwrap(),
                bang_bang_time(d, &l).unwrap(),
            );
            assert!((t - b).abs() <= 1e-5 * b, "{d}: {t} vs {b}");
        }
        let from = [0.0, 1.0];
        let to = [1.0, -1.0];
        let ls = [
            stiff,
            Limits::new(1.0, 1.0).unwrap().with_jerk(1.0).unwrap(),
        ];
        assert_close!(
            limited_common_time(&from, &to, &ls).unwrap(),
            limited_time(2.0, &ls[1]).unwrap(),
            0.0
        );
    }
}
