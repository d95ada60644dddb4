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

/// Shortest time (s) over `d` (rad) entering at a speed of at most `u` and leaving at at
/// most `w` (rad/s), with speed `v` and acceleration `a`: accelerate from `u` to the peak,
/// decelerate to `w`, cruising at `v` if the peak would exceed it.
#[must_use]
pub fn between_speeds(d: f64, u: f64, w: f64, v: f64, a: f64) -> f64 {
    let (d, u, w) = (d.abs(), u.min(v), w.min(v));
    let peak = (a * d + 0.5 * (u * u + w * w)).sqrt();
    if peak < u.max(w) {
        // Too short to use both speeds: the speed stays at most max(u, w).
        return d / u.max(w);
    }
    if peak <= v {
        (2.0 * peak - u - w) / a
    } else {
        (2.0 * v - u - w) / a + (d - (2.0 * v * v - u * u - w * w) / (2.0 * a)) / v
    }
}

/// Largest speed (rad/s) along a direction at which a joint can arrive at time `t` (s) after
/// starting at rest, having moved `d` (rad, signed along that direction), with speed `v` and
/// acceleration `a`: the bang-bang motion that first accelerates against the direction, then
/// along it (`x(t) = d` fixes the switch), `a (2 S - t)` with `S = sqrt(d / a + t² / 2)`, at
/// most `v`, and 0 where that is negative (a joint arriving against the direction is no
/// faster along it than one at rest). A joint back at its start (`d = 0`) arrives at at most
/// `(√2 - 1) a t`. Where it is positive (`S > t / 2`) it grows with `t` by
/// `a (t / S - 1) < a` per second, which is what [`leg`]'s argument needs.
#[must_use]
pub fn arrival_speed(d: f64, t: f64, v: f64, a: f64) -> f64 {
    let s = (d / a + 0.5 * t * t).max(0.0).sqrt();
    (a * (2.0 * s - t)).clamp(0.0, v)
}

/// Shortest time (s) for one joint to start at rest at `xs[0]`, pass every `xs[i]` in order
/// and end at rest at the last, with speed `v` and acceleration `a`: wherever the sequence
/// turns back the joint's position has an extremum beyond the turning value, where its
/// speed is 0, so the motion is at least one rest-to-rest move over every monotone run.
#[must_use]
pub fn through(xs: &[f64], v: f64, a: f64) -> f64 {
    let mut total = 0.0;
    let first = xs.first().copied().unwrap_or(0.0);
    let (mut start, mut last) = (first, first);
    let mut dir = std::cmp::Ordering::Equal;
    for &x in xs.iter().skip(1) {
        let step = x.total_cmp(&last);
        if step.is_eq() {
            continue;
        }
        if dir.is_ne() && step != dir {
            total += rest_to_rest(last - start, v, a);
            start = last;
        }
        dir = step;
        last = x;
    }
    total + rest_to_rest(last - start, v, a)
}

/// A lower bound (s) of a leg that starts at rest at `a`, passes `a_up` (the top of the
/// lift-off) and `b_up` (the top of the descent) and ends at rest at `b`: the larger of the
/// slowest joint's [`through`] time over the four configurations and the parts' bound. The
/// lift-off takes `t1 >= L1` (its slowest joint from rest), the descent `t3 >= L3`, and in
/// between every joint covers its middle distance `b_up - a_up` entering at a speed along
/// it of at most `u(t1)` = [`arrival_speed`] of its lift `a_up - a` (signed along the middle
/// move) in `t1`, and leaving at at most `w(t3)`, the same of its descent run backwards
/// (`b - b_up` along the middle move, in `t3`) ([`between_speeds`]). A joint that does not
/// move in the lift (the base joint under a vertical lift) enters at at most
/// `(√2 - 1) a t1`: it must be back at its start at `t1`; one that moved against its middle
/// move enters slower still. `t1 + t2` grows with `t1`: a
/// faster entry saves at most `1/a` s per rad/s ([`between_speeds`]' slope in its entry
/// speed is at least `-1/a`), and `u` grows by at most `a` per second of `t1`; the same for
/// `t3`; so `L1 + L3 + ` the slowest joint's middle time at `t1 = L1`, `t3 = L3` holds. Both
/// hold for any motion through those waypoints in that order within the limits.
#[must_use]
pub fn leg(a: &[f64], a_up: &[f64], b_up: &[f64], b: &[f64], limits: &JointLimits) -> f64 {
    let whole = (0..a.len().min(limits.len()))
        .map(|j| {
            let (v, acc) = limits[j];
            through(&[a[j], a_up[j], b_up[j], b[j]], v, acc)
        })
        .fold(0.0, f64::max);
    let (l1, l3) = (
        slowest(a, a_up, limits, from_rest),
        slowest(b_up, b, limits, from_rest),
    );
    let middle = (0..a.len().min(limits.len()))
        .map(|j| {
            let (v, acc) = limits[j];
            let d = b_up[j] - a_up[j];
            let along = if d < 0.0 { -1.0 } else { 1.0 };
            let u = arrival_speed(along * (a_up[j] - a[j]), l1, v, acc);
            let w = arrival_speed(along * (b[j] - b_up[j]), l3, v, acc);
            between_speeds(d, u, w, v, acc)
        })
        .fold(0.0, f64::max);
    whole.max(l1 + l3 + middle)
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
        // Joint 2 goes up 0.1 and back: two rest-to-rest moves of 0.1 (2 sqrt(0.1) each).
        let turns = 4.0 * 0.1f64.sqrt();
        let l = from_rest(0.1, 1.0, 1.0);
        // Joint 1 does not move in the lift: it enters the middle at (√2 - 1) l at most.
        let u = (2f64.sqrt() - 1.0) * l;
        let parts = 2.0 * l + between_speeds(1.0, u, u, 1.0, 1.0);
        assert!((t - parts.max(2.0).max(turns)).abs() < 1e-12, "{t}");
    }

    #[test]
    fn arrival_speed_closed_forms() {
        let (v, a, t) = (10.0, 2.0, 0.5);
        let back = (2f64.sqrt() - 1.0) * a * t;
        assert!((arrival_speed(0.0, t, v, a) - back).abs() < 1e-12);
        // Against the direction: slower than returning to the start, 0 from a quarter of
        // the full-acceleration distance on (S = t / 2).
        let d = -0.1 * a * t * t;
        let want = a * (2.0 * (d / a + 0.5 * t * t).sqrt() - t);
        assert!(want > 0.0 && want < back);
        assert!((arrival_speed(d, t, v, a) - want).abs() < 1e-12);
        assert!(arrival_speed(-0.25 * a * t * t, t, v, a).abs() < 1e-12);
        assert!(arrival_speed(-a * t * t, t, v, a).abs() < 1e-12);
        // Full acceleration all along: a t.
        assert!((arrival_speed(0.5 * a * t * t, t, v, a) - a * t).abs() < 1e-12);
        // The speed limit caps it.
        assert!((arrival_speed(0.5 * a * t * t, t, 0.3, a) - 0.3).abs() < 1e-12);
    }

    /// Random motions checked against [`arrival_speed`].
    const RANDOM_MOTIONS: usize = 2000;
    /// Constant-acceleration steps of each random motion.
    const STEPS: usize = 40;

    #[test]
    fn no_motion_from_rest_arrives_faster_than_arrival_speed() {
        use rand_chacha::ChaCha8Rng;
        use rand_core::{RngCore, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        #[allow(clippy::cast_precision_loss)]
        let mut unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let (v, a) = (1.5, 2.0);
        for _ in 0..RANDOM_MOTIONS {
            let t = 0.05 + unit();
            let dt = t / STEPS as f64;
            // Piecewise-constant acceleration in [-a, a], speed kept within [-v, v]; exact
            // integration of every step.
            let (mut x, mut u) = (0.0f64, 0.0f64);
            let bias = 2.0 * unit() - 1.0;
            for _ in 0..STEPS {
                let acc = (a * (bias + 2.0 * unit() - 1.0)).clamp(-a, a);
                let next = (u + acc * dt).clamp(-v, v);
                x += 0.5 * (u + next) * dt;
                u = next;
            }
            let bound = arrival_speed(x, t, v, a);
            assert!(u <= bound + 1e-9, "t {t}, x {x}: {u} > {bound}");
        }
    }

    #[test]
    fn between_speeds_reduces_to_rest_to_rest_and_saves_with_a_running_start() {
        for d in [0.01, 0.5, 3.0, 20.0] {
            let r = rest_to_rest(d, 2.0, 1.0);
            assert!(
                (between_speeds(d, 0.0, 0.0, 2.0, 1.0) - r).abs() < 1e-12,
                "{d}"
            );
            let fast = between_speeds(d, 1.0, 0.0, 2.0, 1.0);
            // A running start at 1 rad/s saves at most 1/a = 1 s and never costs.
            assert!(
                fast <= r + 1e-12 && fast >= r - 1.0 - 1e-12,
                "{d}: {fast} vs {r}"
            );
        }
        // Entering at full speed: the cruise plus the braking.
        let t = between_speeds(10.0, 2.0, 0.0, 2.0, 1.0);
        assert!((t - (2.0 + (10.0 - 2.0) / 2.0)).abs() < 1e-12, "{t}");
    }

    #[test]
    fn through_splits_at_every_turn_and_merges_monotone_runs() {
        // Monotone: one move of 3.
        let t = through(&[0.0, 1.0, 1.0, 3.0], 10.0, 1.0);
        assert!((t - rest_to_rest(3.0, 10.0, 1.0)).abs() < 1e-12);
        // Up 1, down 2, up 2: three moves.
        let t = through(&[0.0, 1.0, -1.0, 1.0], 10.0, 1.0);
        let want = rest_to_rest(1.0, 10.0, 1.0) + 2.0 * rest_to_rest(2.0, 10.0, 1.0);
        assert!((t - want).abs() < 1e-12, "{t} vs {want}");
    }
}
