//! Admissible lower bounds of a leg's duration (s) from the joint configurations at its
//! waypoints: no motion within the joints' velocity and acceleration limits is faster.

/// Shortest rest-to-rest time (s) over `d` (rad) with speed `v` and acceleration `a`: the
/// bang-bang (trapezoidal) profile.
#[must_use]
pub fn rest_to_rest(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// Shortest time (s) over `d` (rad) from rest to any final speed (accelerate, then cruise).
#[must_use]
pub fn from_rest(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    if d >= v * v / (2.0 * a) {
        d / v + v / (2.0 * a)
    } else {
        (2.0 * d / a).sqrt()
    }
}

/// Per-joint limits `(velocity, acceleration)` (rad/s, rad/s²).
pub type JointLimits = [(f64, f64)];

/// The slowest joint's time of `phase(d, v, a)` between `qa` and `qb`.
fn slowest(qa: &[f64], qb: &[f64], limits: &JointLimits, phase: fn(f64, f64, f64) -> f64) -> f64 {
    qa.iter()
        .zip(qb)
        .zip(limits)
        .map(|((x, y), &(v, a))| phase(y - x, v, a))
        .fold(0.0, f64::max)
}

/// Cruise time over `d` at speed `v` (no acceleration phase: any entry and exit speed).
fn cruise(d: f64, v: f64, _a: f64) -> f64 {
    d.abs() / v
}

/// A lower bound (s) of a leg that starts at rest at `a`, passes `a_up` (the top of the
/// lift-off) and `b_up` (the top of the descent) and ends at rest at `b`: the larger of the
/// slowest joint's rest-to-rest time from `a` to `b` and the sum of the three parts' bounds
/// (lift-off from rest, the middle at full speed, descent to rest). Both hold for any
/// motion through those waypoints in that order within the limits.
#[must_use]
pub fn leg(a: &[f64], a_up: &[f64], b_up: &[f64], b: &[f64], limits: &JointLimits) -> f64 {
    let whole = slowest(a, b, limits, rest_to_rest);
    let parts = slowest(a, a_up, limits, from_rest)
        + slowest(a_up, b_up, limits, cruise)
        + slowest(b_up, b, limits, from_rest);
    whole.max(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_to_rest_matches_the_trapezoid_and_triangle() {
        // Triangle: d = 1, a = 1: t = 2 s (peak speed 1 below v = 2).
        assert!((rest_to_rest(1.0, 2.0, 1.0) - 2.0).abs() < 1e-12);
        // Trapezoid: d = 10, v = 1, a = 1: 1 s up, 1 s down (1 rad), 9 s cruise.
        assert!((rest_to_rest(10.0, 1.0, 1.0) - 11.0).abs() < 1e-12);
        // From rest: d = 0.5, a = 1 reaches speed 1 = v exactly at t = 1 s.
        assert!((from_rest(0.5, 1.0, 1.0) - 1.0).abs() < 1e-12);
        assert!((from_rest(2.5, 1.0, 1.0) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn leg_bound_is_at_least_each_part() {
        let l = [(1.0, 1.0), (1.0, 1.0)];
        let (a, a_up, b_up, b) = ([0.0, 0.0], [0.0, 0.1], [1.0, 0.1], [1.0, 0.0]);
        let t = leg(&a, &a_up, &b_up, &b, &l);
        assert!(t >= rest_to_rest(1.0, 1.0, 1.0));
        let parts = from_rest(0.1, 1.0, 1.0) + 1.0 + from_rest(0.1, 1.0, 1.0);
        assert!((t - parts.max(2.0)).abs() < 1e-12, "{t}");
    }
}
