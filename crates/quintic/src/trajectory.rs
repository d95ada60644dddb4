//! Multi-joint segments and multi-segment trajectories.

use crate::Limits;
use crate::error::{QuinticError, check_duration, check_finite};
use crate::polynomial::{Extremum, Peaks, Quintic, State};

/// [`Trajectory::sample`] never produces more than this many samples (a bound on memory
/// and time: each [`Sample`] costs about 180 bytes for one joint, so ~350 MB at the bound).
pub const MAX_SAMPLES: usize = 2_000_000;

/// [`Trajectory::sample`] never produces more than this many sample values, samples ×
/// joints (each value is a position, velocity and acceleration, 24 bytes plus the
/// per-sample overhead: ~250 MB of values at the bound, a few hundred MB in all).
pub const MAX_SAMPLE_VALUES: usize = 10_000_000;

/// A regular sample closer than `SAMPLE_MERGE_FRACTION / rate` to the final instant is
/// dropped, so rounding in `k / rate` never yields two samples at (almost) the same time.
pub const SAMPLE_MERGE_FRACTION: f64 = 1e-6;

/// One segment of several joints that all share one duration (docs/PAPER.md §3: every joint is
/// re-timed to the common duration so that all arrive together).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    duration: f64,
    joints: Vec<Quintic>,
}

impl Segment {
    /// A segment from per-joint boundary states and a common duration (s).
    ///
    /// # Errors
    /// [`QuinticError::TooFew`] for zero joints, [`QuinticError::LengthMismatch`] when
    /// `end` and `start` differ in length, [`QuinticError::NonFinite`] naming
    /// `start[j].velocity` etc., [`QuinticError::InvalidDuration`].
    pub fn new(start: &[State], end: &[State], duration: f64) -> Result<Segment, QuinticError> {
        if start.is_empty() {
            return Err(QuinticError::TooFew {
                field: "joints",
                found: 0,
                min: 1,
            });
        }
        if end.len() != start.len() {
            return Err(QuinticError::LengthMismatch {
                field: "end".to_string(),
                expected: start.len(),
                found: end.len(),
            });
        }
        check_duration(|| "duration".to_string(), duration)?;
        let joints = start
            .iter()
            .zip(end)
            .enumerate()
            .map(|(j, (a, b))| {
                a.check(&|| format!("start[{j}]"))?;
                b.check(&|| format!("end[{j}]"))?;
                Quintic::new(*a, *b, duration)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Segment { duration, joints })
    }

    /// A rest-to-rest segment from `from` to `to` (rad, one entry per joint).
    ///
    /// # Errors
    /// As [`Segment::new`] (fields named `start[j].position` / `end[j].position`).
    pub fn rest_to_rest(from: &[f64], to: &[f64], duration: f64) -> Result<Segment, QuinticError> {
        let a: Vec<State> = from.iter().map(|&p| State::rest(p)).collect();
        let b: Vec<State> = to.iter().map(|&p| State::rest(p)).collect();
        Segment::new(&a, &b, duration)
    }

    /// The common duration (s).
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// One quintic per joint, all of [`Segment::duration`].
    #[must_use]
    pub fn joints(&self) -> &[Quintic] {
        &self.joints
    }

    /// Number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// Every joint's peak |velocity|, |acceleration| and |jerk| (times from the segment's
    /// start).
    #[must_use]
    pub fn peaks(&self) -> Vec<Peaks> {
        self.joints.iter().map(Quintic::peaks).collect()
    }

    /// The largest [`Quintic::limit_ratio`] over the joints: the segment meets every
    /// joint's limits iff this is `<= 1`.
    ///
    /// # Errors
    /// [`QuinticError::LengthMismatch`] when `limits` does not have one entry per joint,
    /// [`QuinticError::InvalidLimit`] naming e.g. `limits[2].velocity`.
    pub fn limit_ratio(&self, limits: &[Limits]) -> Result<f64, QuinticError> {
        if limits.len() != self.joints.len() {
            return Err(QuinticError::LengthMismatch {
                field: "limits".to_string(),
                expected: self.joints.len(),
                found: limits.len(),
            });
        }
        let mut ratio = 0.0_f64;
        for (j, (q, l)) in self.joints.iter().zip(limits).enumerate() {
            l.validate_named(&|| format!("limits[{j}]"))?;
            ratio = ratio.max(q.limit_ratio_unchecked(l));
        }
        Ok(ratio)
    }

    /// Every joint's state at local time `t` (s), clamped to `[0, duration]`.
    #[must_use]
    pub fn states(&self, t: f64) -> Vec<State> {
        self.joints.iter().map(|q| q.state(t)).collect()
    }

    /// The time reverse `r(t) = q(h - t)` of the segment: the quintic from the end state
    /// with its velocity negated to the start state with its velocity negated (`r' = -q'`,
    /// `r'' = q''`, `r''' = -q'''`), the same duration. A quintic is fixed by its six
    /// boundary values, so this is the reverse up to rounding.
    ///
    /// # Errors
    /// As [`Segment::new`] (only for states so large that the reverse overflows).
    pub fn reversed(&self) -> Result<Segment, QuinticError> {
        let flip = |s: State| State::new(s.position, -s.velocity, s.acceleration);
        let start: Vec<State> = self.joints.iter().map(|q| flip(q.end())).collect();
        let end: Vec<State> = self.joints.iter().map(|q| flip(q.start())).collect();
        Segment::new(&start, &end, self.duration)
    }
}

/// The state of every joint at one instant of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time since the trajectory's start (s).
    pub t: f64,
    /// Joint positions (rad).
    pub position: Vec<f64>,
    /// Joint velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Joint accelerations (rad/s²).
    pub acceleration: Vec<f64>,
}

/// A peak over a whole trajectory: signed value, the segment it is in and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Signed value at the peak; `value.abs()` is the magnitude.
    pub value: f64,
    /// Index of the segment that contains it (the earliest one on a tie).
    pub segment: usize,
    /// Time since that segment's start (s).
    pub local_time: f64,
    /// Time since the trajectory's start (s).
    pub time: f64,
}

/// One joint's peak |velocity| (rad/s), |acceleration| (rad/s²) and |jerk| (rad/s³) over a
/// whole trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPeaks {
    /// Joint index.
    pub joint: usize,
    /// Largest |velocity|.
    pub velocity: Peak,
    /// Largest |acceleration|.
    pub acceleration: Peak,
    /// Largest |jerk| (jerk may jump at a join; each side's value is a candidate).
    pub jerk: Peak,
}

/// How much one joint's motion jumps where segment `join` meets segment `join + 1`
/// (absolute differences of the two polynomials evaluated at the join).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JoinGap {
    /// Index of the segment that ends at the join.
    pub join: usize,
    /// Joint index.
    pub joint: usize,
    /// |position jump| (rad).
    pub position: f64,
    /// |velocity jump| (rad/s).
    pub velocity: f64,
    /// |acceleration jump| (rad/s²).
    pub acceleration: f64,
}

/// A sequence of multi-joint quintic segments through waypoints, continuous in position,
/// velocity and acceleration at every waypoint by construction.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    segments: Vec<Segment>,
    /// Start time of every segment (s), cumulative sums of the durations.
    starts: Vec<f64>,
    total: f64,
}

/// Validates a per-point table (`waypoints`, `velocities` or `accelerations`).
fn check_table(
    field: &str,
    rows: &[Vec<f64>],
    points: usize,
    joints: usize,
) -> Result<(), QuinticError> {
    if rows.len() != points {
        return Err(QuinticError::LengthMismatch {
            field: field.to_string(),
            expected: points,
            found: rows.len(),
        });
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != joints {
            return Err(QuinticError::LengthMismatch {
                field: format!("{field}[{i}]"),
                expected: joints,
                found: row.len(),
            });
        }
        for (j, &v) in row.iter().enumerate() {
            check_finite(|| format!("{field}[{i}][{j}]"), v)?;
        }
    }
    Ok(())
}

impl Trajectory {
    /// A trajectory through `waypoints` (one joint vector per point, rad) with one duration
    /// per segment (s). `velocities` and `accelerations` give the state at every waypoint
    /// (one vector per point, rad/s and rad/s²); `None` means at rest (the paper's case).
    ///
    /// # Errors
    /// [`QuinticError::TooFew`] for fewer than two waypoints or zero joints,
    /// [`QuinticError::LengthMismatch`] for ragged input or a wrong number of durations,
    /// [`QuinticError::NonFinite`] naming e.g. `velocities[2][1]`,
    /// [`QuinticError::InvalidDuration`] naming e.g. `durations[3]`.
    pub fn new(
        waypoints: &[Vec<f64>],
        durations: &[f64],
        velocities: Option<&[Vec<f64>]>,
        accelerations: Option<&[Vec<f64>]>,
    ) -> Result<Trajectory, QuinticError> {
        if waypoints.len() < 2 {
            return Err(QuinticError::TooFew {
                field: "waypoints",
                found: waypoints.len(),
                min: 2,
            });
        }
        let joints = waypoints[0].len();
        if joints == 0 {
            return Err(QuinticError::TooFew {
                field: "joints",
                found: 0,
                min: 1,
            });
        }
        let points = waypoints.len();
        check_table("waypoints", waypoints, points, joints)?;
        if durations.len() != points - 1 {
            return Err(QuinticError::LengthMismatch {
                field: "durations".to_string(),
                expected: points - 1,
                found: durations.len(),
            });
        }
        for (i, &h) in durations.iter().enumerate() {
            check_duration(|| format!("durations[{i}]"), h)?;
        }
        if let Some(v) = velocities {
            check_table("velocities", v, points, joints)?;
        }
        if let Some(a) = accelerations {
            check_table("accelerations", a, points, joints)?;
        }
        let state = |i: usize| -> Vec<State> {
            (0..joints)
                .map(|j| {
                    State::new(
                        waypoints[i][j],
                        velocities.map_or(0.0, |v| v[i][j]),
                        accelerations.map_or(0.0, |a| a[i][j]),
                    )
                })
                .collect()
        };
        let mut segments = Vec::with_capacity(points - 1);
        let mut starts = Vec::with_capacity(points - 1);
        let mut total = 0.0;
        let mut from = state(0);
        for (i, &h) in durations.iter().enumerate() {
            let to = state(i + 1);
            segments.push(Segment::new(&from, &to, h)?);
            starts.push(total);
            total += h;
            from = to;
        }
        check_finite(|| "sum of durations".to_string(), total)?;
        Ok(Trajectory {
            segments,
            starts,
            total,
        })
    }

    /// A trajectory that does not stop at interior waypoints: velocities from
    /// [`via_point_velocities`], accelerations zero, rest at both ends.
    ///
    /// # Errors
    /// As [`Trajectory::new`].
    pub fn through_via_points(
        waypoints: &[Vec<f64>],
        durations: &[f64],
    ) -> Result<Trajectory, QuinticError> {
        let v = via_point_velocities(waypoints, durations)?;
        Trajectory::new(waypoints, durations, Some(&v), None)
    }

    /// The time reverse `r(t) = q(T - t)` of the whole trajectory (`T` its duration): the
    /// segments in reverse order, each [`Segment::reversed`]. It passes the same
    /// configurations with the same |velocity|, |acceleration| and |jerk| (at mirrored
    /// times), so it meets any symmetric limits the forward trajectory meets; it starts
    /// (ends) at rest exactly when the forward one ends (starts) at rest.
    ///
    /// # Errors
    /// As [`Segment::reversed`].
    pub fn reversed(&self) -> Result<Trajectory, QuinticError> {
        let segments = self
            .segments
            .iter()
            .rev()
            .map(Segment::reversed)
            .collect::<Result<Vec<_>, _>>()?;
        // Mirrored start times, `T - end` of the forward segment (the first ends at the
        // forward's last start): the same total exactly, segment `k` of the reverse spanning
        // the mirror image of the forward's segment `n - 1 - k`.
        let starts = std::iter::once(0.0)
            .chain(self.starts.iter().skip(1).rev().map(|&s| self.total - s))
            .collect();
        Ok(Trajectory {
            segments,
            starts,
            total: self.total,
        })
    }

    /// The segments, in order.
    #[must_use]
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.segments[0].joint_count()
    }

    /// The start time (s) of every segment.
    #[must_use]
    pub fn segment_starts(&self) -> &[f64] {
        &self.starts
    }

    /// Sum of the segment durations (s).
    #[must_use]
    pub fn total_duration(&self) -> f64 {
        self.total
    }

    /// Index of the segment containing time `t` (a join belongs to the later segment; the
    /// final instant to the last segment).
    fn segment_index(&self, t: f64) -> usize {
        // starts is sorted; partition_point gives the count of starts <= t.
        self.starts.partition_point(|&s| s <= t).saturating_sub(1)
    }

    /// The sample at time `t` (s), clamped to `[0, total_duration]` (NaN evaluates at 0).
    #[must_use]
    pub fn sample_at(&self, t: f64) -> Sample {
        let t = self.clamped(t);
        self.sample_in(self.segment_index(t), t)
    }

    /// `t` clamped to `[0, total_duration]`, NaN to 0.
    fn clamped(&self, t: f64) -> f64 {
        if t.is_nan() {
            0.0
        } else {
            t.clamp(0.0, self.total)
        }
    }

    /// The time within segment `i` of trajectory time `t` (the final instant is the last
    /// segment's end).
    fn local_time(&self, i: usize, t: f64) -> f64 {
        if t >= self.total {
            self.segments[i].duration
        } else {
            t - self.starts[i]
        }
    }

    /// The joint positions (rad) at time `t` (s), clamped as in [`Trajectory::sample_at`]:
    /// its `position`, bit for bit, without the velocities and accelerations (what a
    /// position probe needs: a third of the evaluations and one allocation instead of three).
    #[must_use]
    pub fn position_at(&self, t: f64) -> Vec<f64> {
        let t = self.clamped(t);
        let i = self.segment_index(t);
        let local = self.local_time(i, t);
        self.segments[i]
            .joints()
            .iter()
            .map(|q| q.position(local))
            .collect()
    }

    fn sample_in(&self, i: usize, t: f64) -> Sample {
        let seg = &self.segments[i];
        let local = self.local_time(i, t);
        let n = seg.joint_count();
        let mut s = Sample {
            t,
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            acceleration: Vec::with_capacity(n),
        };
        for q in seg.joints() {
            s.position.push(q.position(local));
            s.velocity.push(q.velocity(local));
            s.acceleration.push(q.acceleration(local));
        }
        s
    }

    /// Samples at `rate_hz` (Hz): `t_k = k / rate_hz` for every `t_k` before the end, then
    /// the final instant `total_duration` exactly (a regular sample other than `t = 0`
    /// within [`SAMPLE_MERGE_FRACTION`] of a period of the end is replaced by it).
    ///
    /// # Errors
    /// [`QuinticError::InvalidOption`] for a rate that is not finite and positive,
    /// [`QuinticError::TooManySamples`] when the samples would exceed [`MAX_SAMPLES`] or the
    /// samples × joints would exceed [`MAX_SAMPLE_VALUES`].
    pub fn sample(&self, rate_hz: f64) -> Result<Vec<Sample>, QuinticError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(QuinticError::InvalidOption {
                field: "rate_hz",
                value: rate_hz,
                requirement: "finite and > 0",
            });
        }
        let count = (self.total * rate_hz).floor();
        let joints = self.joint_count();
        // Up to `count + 2` samples are produced; compare in f64 (exact at these sizes).
        #[allow(clippy::cast_precision_loss)]
        let (samples, values) = (count + 2.0, (count + 2.0) * joints as f64);
        #[allow(clippy::cast_precision_loss)]
        if !(samples <= MAX_SAMPLES as f64 && values <= MAX_SAMPLE_VALUES as f64) {
            return Err(QuinticError::TooManySamples {
                duration: self.total,
                rate_hz,
                count,
                max: MAX_SAMPLES,
                joints,
                max_values: MAX_SAMPLE_VALUES,
            });
        }
        // count < MAX_SAMPLES, so the cast is exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let count = count as usize;
        let cutoff = self.total - SAMPLE_MERGE_FRACTION / rate_hz;
        let mut out = Vec::with_capacity(count + 2);
        let mut seg = 0;
        for k in 0..=count {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 / rate_hz;
            if k > 0 && t >= cutoff {
                break;
            }
            while seg + 1 < self.segments.len() && self.starts[seg + 1] <= t {
                seg += 1;
            }
            out.push(self.sample_in(seg, t));
        }
        out.push(self.sample_in(self.segments.len() - 1, self.total));
        Ok(out)
    }

    /// The jumps at every join (segment `i` end versus segment `i + 1` start), computed from
    /// the two polynomials themselves, for every joint.
    #[must_use]
    pub fn join_gaps(&self) -> Vec<JoinGap> {
        let mut out = Vec::new();
        for (i, pair) in self.segments.windows(2).enumerate() {
            for (j, (a, b)) in pair[0].joints().iter().zip(pair[1].joints()).enumerate() {
                let (pa, va, aa) = a.polynomial_state_at_phase(1.0);
                let (pb, vb, ab) = b.polynomial_state_at_phase(0.0);
                out.push(JoinGap {
                    join: i,
                    joint: j,
                    position: (pa - pb).abs(),
                    velocity: (va - vb).abs(),
                    acceleration: (aa - ab).abs(),
                });
            }
        }
        out
    }

    /// Checks that no join jumps by more than `tolerance` (absolute, in the quantity's unit)
    /// in position, velocity or acceleration.
    ///
    /// # Errors
    /// [`QuinticError::InvalidOption`] for a negative or non-finite tolerance,
    /// [`QuinticError::Discontinuity`] for the first join that jumps more.
    pub fn check_continuity(&self, tolerance: f64) -> Result<(), QuinticError> {
        use crate::error::Quantity;
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(QuinticError::InvalidOption {
                field: "tolerance",
                value: tolerance,
                requirement: "finite and >= 0",
            });
        }
        for g in self.join_gaps() {
            for (quantity, gap) in [
                (Quantity::Position, g.position),
                (Quantity::Velocity, g.velocity),
                (Quantity::Acceleration, g.acceleration),
            ] {
                if gap.is_nan() || gap > tolerance {
                    return Err(QuinticError::Discontinuity {
                        join: g.join,
                        joint: g.joint,
                        quantity,
                        gap,
                        tolerance,
                    });
                }
            }
        }
        Ok(())
    }

    /// Per joint, the largest |velocity|, |acceleration| and |jerk| over the whole
    /// trajectory, from the exact per-segment extrema.
    #[must_use]
    pub fn peaks(&self) -> Vec<JointPeaks> {
        let pick = |best: &mut Option<Peak>, e: Extremum, i: usize| {
            if best.is_none_or(|b| e.value.abs() > b.value.abs()) {
                *best = Some(Peak {
                    value: e.value,
                    segment: i,
                    local_time: e.time,
                    time: self.starts[i] + e.time,
                });
            }
        };
        (0..self.joint_count())
            .map(|j| {
                let (mut v, mut a, mut k) = (None, None, None);
                for (i, seg) in self.segments.iter().enumerate() {
                    let p = seg.joints[j].peaks();
                    pick(&mut v, p.velocity, i);
                    pick(&mut a, p.acceleration, i);
                    pick(&mut k, p.jerk, i);
                }
                let none = Peak {
                    value: 0.0,
                    segment: 0,
                    local_time: 0.0,
                    time: 0.0,
                };
                JointPeaks {
                    joint: j,
                    velocity: v.unwrap_or(none),
                    acceleration: a.unwrap_or(none),
                    jerk: k.unwrap_or(none),
                }
            })
            .collect()
    }
}

/// Via-point velocities so that a path need not stop at every point (beyond the paper,
/// which stops at each one): zero at the first and last point; at an interior point the
/// average of the two adjacent segment slopes `(q_k - q_{k-1}) / h_{k-1}` and
/// `(q_{k+1} - q_k) / h_k` when they have the same strict sign, otherwise 0 (the joint
/// reverses or pauses there). Accelerations are meant to be 0 at every point. This is the
/// classic heuristic (e.g. Craig, *Introduction to Robotics*, §7.3); it does not by itself
/// keep the motion within any limit.
///
/// Returns one velocity vector per waypoint (rad/s).
///
/// # Errors
/// As [`Trajectory::new`] for the waypoints and durations; [`QuinticError::NonFinite`]
/// naming `velocities[k][j]` when a slope or its average overflows (e.g. waypoints near
/// `f64::MAX`).
pub fn via_point_velocities(
    waypoints: &[Vec<f64>],
    durations: &[f64],
) -> Result<Vec<Vec<f64>>, QuinticError> {
    // Reuse the trajectory's validation (rest states) so errors are identical.
    Trajectory::new(waypoints, durations, None, None)?;
    let n = waypoints.len();
    let joints = waypoints[0].len();
    let mut out = vec![vec![0.0; joints]; n];
    for k in 1..n - 1 {
        for j in 0..joints {
            let before = (waypoints[k][j] - waypoints[k - 1][j]) / durations[k - 1];
            let after = (waypoints[k + 1][j] - waypoints[k][j]) / durations[k];
            let same_sign = (before > 0.0 && after > 0.0) || (before < 0.0 && after < 0.0);
            check_finite(|| format!("velocities[{k}][{j}] (slope before)"), before)?;
            check_finite(|| format!("velocities[{k}][{j}] (slope after)"), after)?;
            out[k][j] = if same_sign {
                0.5 * before + 0.5 * after
            } else {
                0.0
            };
        }
    }
    Ok(out)
}
