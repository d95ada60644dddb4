//! Segment timing: where the GA's oracle trait meets the quintic crate.
//!
//! For every segment between consecutive path points and every joint, the shortest duration
//! that keeps the joint's quintic motion within its velocity and acceleration limits
//! (docs/PAPER.md §3-4). The paper finds it with the cosine-adaptive GA; [`TimingMethod::Exact`]
//! computes it exactly (closed form for rest-to-rest motion). The segment lasts as long as
//! its slowest joint, and every joint is re-timed to that common duration.

use cosine_ga::{DurationOracle, GaConfig, Verdict};
use quintic::{DurationSearch, Limits, Quintic, State};
use rayon::prelude::*;

use crate::scenario::{Motion, TimingMethod, TimingSpec};

/// A limit holds when `peak <= limit * (1 + LIMIT_SLACK)`: floating-point slack only.
pub const LIMIT_SLACK: f64 = 1e-9;
/// Relative change of every segment duration below which the via-point iteration stops.
const VIA_CONVERGENCE: f64 = 1e-9;
/// Most rounds of the via-point iteration after its first (velocities depend on durations
/// and back; each round times every segment).
const VIA_MAX_ROUNDS: usize = 50;
/// The via-point iteration stops after this many rounds without a faster motion than its
/// fastest so far. Over the motion study's 64 `via` plans (`motion_study 30`), 20 gives the
/// same summed totals as no such stop to within 0.03 % in 3-7 % less time; 10 loses 0.1 %
/// (docs/BENCHMARKS.md, session 17).
const VIA_PATIENCE: usize = 20;
/// Most grid values [`SegmentOracle::feasible_between`] checks between its two durations
/// (the paper's 9-bit grid has 512 in all; a 30-bit one would otherwise take up to 10⁹
/// oracle calls per segment).
pub const MAX_BETWEEN_CHECKS: u64 = 4096;

/// The GA oracle of a whole segment (all joints share one duration): feasible when every
/// joint's quintic between its boundary states is within its limits. Used for via-point
/// motion, where a joint's feasibility is not monotone in the duration, so the common
/// duration must be judged on all joints at once.
#[derive(Debug, Clone)]
pub struct SegmentOracle {
    /// One oracle per joint.
    pub joints: Vec<JointOracle>,
}

impl SegmentOracle {
    /// Whether the segment is feasible at `from` and `to` (s) and at every value of
    /// `encoding`'s grid between them: the two lie in one window of feasible durations (to
    /// the grid's resolution: a band of infeasible durations narrower than a grid step can
    /// go unseen). Where the grid holds more than [`MAX_BETWEEN_CHECKS`] values between them,
    /// that many evenly spread ones are checked. At most `MAX_BETWEEN_CHECKS + 2` oracle
    /// calls.
    #[must_use]
    pub fn feasible_between(&self, from: f64, to: f64, encoding: &cosine_ga::Encoding) -> bool {
        let (lo, hi) = (from.min(to), from.max(to));
        let ok = |h: f64| verdict(self.limit_ratio(h)).is_feasible();
        if !(ok(lo) && ok(hi)) {
            return false;
        }
        let (first, last) = (encoding.ceil_integer(lo), encoding.ceil_integer(hi));
        let count = last.saturating_sub(first);
        if count <= MAX_BETWEEN_CHECKS {
            return (first..last).all(|n| ok(encoding.decode(n)));
        }
        (0..MAX_BETWEEN_CHECKS).all(|k| {
            // The k-th of MAX_BETWEEN_CHECKS evenly spread values (exact in u128).
            let offset = u128::from(k) * u128::from(count) / u128::from(MAX_BETWEEN_CHECKS);
            let n = first + u64::try_from(offset).unwrap_or(count - 1);
            ok(encoding.decode(n))
        })
    }

    /// The largest limit ratio over the joints for a segment lasting `h` seconds.
    #[must_use]
    pub fn limit_ratio(&self, h: f64) -> f64 {
        self.joints
            .iter()
            .map(|j| j.limit_ratio(h))
            .fold(0.0, f64::max)
    }
}

impl DurationOracle for SegmentOracle {
    fn genes(&self) -> usize {
        1
    }

    fn evaluate(&self, durations: &[f64]) -> Verdict {
        verdict(
            durations
                .first()
                .map_or(f64::INFINITY, |&h| self.limit_ratio(h)),
        )
    }
}

/// The verdict for a largest limit ratio (peak / limit): feasible within [`LIMIT_SLACK`],
/// otherwise missing by the excess ratio.
fn verdict(ratio: f64) -> Verdict {
    if ratio <= 1.0 + LIMIT_SLACK {
        Verdict::Feasible
    } else {
        Verdict::Infeasible { miss: ratio - 1.0 }
    }
}

/// The GA oracle of one joint on one segment: a quintic from `from` to `to` (boundary
/// states, rad, rad/s, rad/s²) lasting the candidate duration, judged on its exact peaks.
#[derive(Debug, Clone, Copy)]
pub struct JointOracle {
    /// Start state.
    pub from: State,
    /// End state.
    pub to: State,
    /// Limits of the joint.
    pub limits: Limits,
}

impl JointOracle {
    /// The limit ratio (peak / limit, [`Quintic::limit_ratio`]) of the segment lasting `h`
    /// seconds: the closed form [`quintic::rest_to_rest::limit_ratio`] for rest-to-rest
    /// motion (0 for a joint at rest throughout), the exact extrema otherwise; infinite for
    /// a moving joint and `h <= 0`, or when quintic rejects the input.
    #[must_use]
    pub fn limit_ratio(&self, h: f64) -> f64 {
        let ratio = if at_rest(&self.from) && at_rest(&self.to) {
            let d = self.to.position - self.from.position;
            quintic::rest_to_rest::limit_ratio(d, h, &self.limits)
        } else {
            Quintic::new(self.from, self.to, h).and_then(|q| q.limit_ratio(&self.limits))
        };
        ratio.unwrap_or(f64::INFINITY)
    }
}

impl DurationOracle for JointOracle {
    fn genes(&self) -> usize {
        1
    }

    fn evaluate(&self, durations: &[f64]) -> Verdict {
        verdict(
            durations
                .first()
                .map_or(f64::INFINITY, |&h| self.limit_ratio(h)),
        )
    }
}

/// What the GA did on one joint-segment pair (or one whole segment for via-point motion).
#[derive(Debug, Clone, PartialEq)]
pub struct GaRun {
    /// The GA's best feasible duration, before any refinement (s).
    pub ga_duration: f64,
    /// Oracle calls the GA made.
    pub oracle_calls: u64,
    /// Oracle calls of the grid refinement (0 when off).
    pub refine_calls: u64,
    /// Best feasible duration seen after each generation (s); `None` before the first.
    pub best_so_far: Vec<Option<f64>>,
    /// Why the GA stopped.
    pub termination: cosine_ga::Termination,
}

/// The timing of one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentTiming {
    /// Index of the first path point (0-based).
    pub from: usize,
    /// Baseline duration (s).
    pub baseline: f64,
    /// Shortest feasible duration per joint, each joint alone (s): found by the method for
    /// rest-to-rest motion (the paper's Table 6), exact for via-point motion.
    pub joint_times: Vec<f64>,
    /// The common segment duration (s): the largest joint time for rest-to-rest motion; for
    /// via-point motion the shortest duration feasible for all joints together.
    pub duration: f64,
    /// The exact optimum per joint for the same boundary states (s).
    pub exact_joint_times: Vec<f64>,
    /// The exact optimum of the common duration (s).
    pub exact_duration: f64,
    /// GA runs: one per joint (rest-to-rest), one per segment (via), none (exact); none
    /// either for a via segment whose GA found no feasible duration in its range, or a
    /// rest-to-rest segment whose exact duration lies past that range (then
    /// [`SegmentTiming::ga_missed`]).
    pub ga: Vec<GaRun>,
    /// A GA method's duration did not run, and the segment lasts its exact duration.
    /// Rest-to-rest motion: the exact duration lies past the GA's range
    /// (`timing.time_range`), so no duration the GA can encode is feasible (a joint turning
    /// the long way round its position range between two waypoints). Via-point motion:
    /// the via velocities are found for the exact durations, and
    /// a longer duration can break them: the quintic's dip between boundary velocities that
    /// stay fixed can exceed the acceleration limit over a band of durations, so the
    /// segment is feasible in a window from its exact duration (which can be narrower than
    /// the GA's grid step) and again only beyond the band. Set where the GA's duration is
    /// past such a band (some grid value between the exact duration and it is infeasible,
    /// [`SegmentOracle::feasible_between`]) or where the GA found no feasible duration in
    /// its range.
    pub ga_missed: bool,
}

/// Timing of a whole path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathTiming {
    /// Per segment.
    pub segments: Vec<SegmentTiming>,
    /// Velocity at every path point (rad/s): zeros for rest-to-rest motion.
    pub velocities: Vec<Vec<f64>>,
    /// Acceleration at every path point (rad/s²): zeros except for `smooth` motion.
    pub accelerations: Vec<Vec<f64>>,
    /// What the minimum-time spline optimiser did (`smooth` and `optimal` motion).
    pub spline: Option<quintic::SplineReport>,
    /// The motion that ran in place of the one the scenario asked for, and why; `None`
    /// when the asked motion ran.
    pub fallback: Option<MotionFallback>,
}

/// A motion that replaced the scenario's (`optimal` falling back to `smooth` where it
/// cannot apply; a joint-space path's `smooth` or `via` motion timed `rest-to-rest` where
/// it cut a corner of the path into an obstacle).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MotionFallback {
    /// The motion that ran.
    pub motion: Motion,
    /// Why, one sentence per replacement (the last names the motion that ran).
    pub reason: String,
}

impl PathTiming {
    /// The segments (0-based) whose GA duration did not run ([`SegmentTiming::ga_missed`]).
    #[must_use]
    pub fn ga_missed(&self) -> Vec<usize> {
        let missed = self
            .segments
            .iter()
            .enumerate()
            .filter(|(_, s)| s.ga_missed);
        missed.map(|(i, _)| i).collect()
    }

    /// The common durations (s), one per segment.
    #[must_use]
    pub fn durations(&self) -> Vec<f64> {
        self.segments.iter().map(|s| s.duration).collect()
    }

    /// The motion that ran: `asked` (the scenario's `timing.motion`) unless a fallback
    /// replaced it.
    #[must_use]
    pub fn ran(&self, asked: Motion) -> Motion {
        self.fallback.as_ref().map_or(asked, |f| f.motion)
    }

    /// Total optimised time (s).
    #[must_use]
    pub fn total(&self) -> f64 {
        self.segments.iter().map(|s| s.duration).sum()
    }

    /// Total baseline time (s).
    #[must_use]
    pub fn baseline_total(&self) -> f64 {
        self.segments.iter().map(|s| s.baseline).sum()
    }

    /// Total of the exact per-segment optima (s) for the same boundary states.
    #[must_use]
    pub fn exact_total(&self) -> f64 {
        self.segments.iter().map(|s| s.exact_duration).sum()
    }
}

/// Why timing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimingError {
    /// The GA found no feasible duration.
    #[error(
        "segment {segment}{}: the GA found no feasible duration in [{t0:.4}, {tf:.4}] s (the \
         exact optimum is {exact:.4} s); {}",
        joint.map_or(String::new(), |j| format!(", joint {j}")),
        if exact > tf {
            "widen `timing.time_range`"
        } else {
            "raise `timing.population` or `timing.generations`, or enable `timing.elitism`"
        }
    )]
    NoFeasibleDuration {
        /// Segment (1-based, as the reports count them).
        segment: usize,
        /// Joint (1-based); `None` for a whole-segment GA.
        joint: Option<usize>,
        /// Range start (s).
        t0: f64,
        /// Range end (s).
        tf: f64,
        /// The exact optimum (s).
        exact: f64,
    },
    /// A segment's exact duration is longer than a trajectory's piece may last (limits so
    /// low that the motion would take longer than [`quintic::MAX_DURATION`]).
    #[error(
        "segment {segment}: its shortest feasible duration is {duration:.4e} s, beyond the \
         longest a segment may last ({max:e} s); raise the joints' limits (`robot.max_velocity`, \
         `robot.max_acceleration`, `robot.max_jerk`)"
    )]
    TooLong {
        /// Segment (1-based).
        segment: usize,
        /// Its exact (shortest feasible) duration (s).
        duration: f64,
        /// [`quintic::MAX_DURATION`] (s).
        max: f64,
    },
    /// Every joint is still on a segment (two equal path points).
    #[error("segment {segment}: no joint moves (two equal path points)")]
    ZeroSegment {
        /// Segment (1-based).
        segment: usize,
    },
    /// The GA rejected its configuration.
    #[error("GA configuration: {0}")]
    Ga(#[from] cosine_ga::GaError),
    /// The motion needs more than [`time_path`] is given: `optimal` moves the knots under
    /// the arm's clearance, so it is timed by [`optimal_path`] (as `run::plan` does).
    #[error(
        "`timing.motion = \"{}\"` needs the arm's clearance constraint: time it with \
         `optimal_path` (`pickup plan` does), or use `smooth`, `via` or `rest-to-rest`",
        motion.name()
    )]
    MotionUnavailable {
        /// The motion the scenario asks for.
        motion: Motion,
    },
    /// The quintic crate rejected an input.
    #[error("quintic: {0}")]
    Quintic(#[from] quintic::QuinticError),
}

/// The GA configuration of a timing spec (seed mixed per segment and joint).
#[must_use]
pub fn ga_config(spec: &TimingSpec, segment: usize, joint: usize) -> GaConfig {
    let config = spec.ga_config();
    GaConfig {
        seed: pair_seed(config.seed, segment, joint),
        ..config
    }
}

/// A well-mixed seed per joint-segment pair (SplitMix64 finaliser), so pairs are independent
/// and the whole run still follows from one seed.
fn pair_seed(seed: u64, segment: usize, joint: usize) -> u64 {
    let mut z = seed
        ^ (segment as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (joint as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn at_rest(s: &State) -> bool {
    s.velocity == 0.0 && s.acceleration == 0.0
}

/// The exact shortest common duration of joints moving between `from` and `to` together.
fn exact_common(oracles: &[JointOracle]) -> Result<f64, TimingError> {
    let from: Vec<State> = oracles.iter().map(|o| o.from).collect();
    let to: Vec<State> = oracles.iter().map(|o| o.to).collect();
    let limits: Vec<Limits> = oracles.iter().map(|o| o.limits).collect();
    if oracles.iter().all(|o| at_rest(&o.from) && at_rest(&o.to)) {
        let position = |states: &[State]| states.iter().map(|s| s.position).collect::<Vec<_>>();
        return Ok(quintic::rest_to_rest::min_common_duration(
            &position(&from),
            &position(&to),
            &limits,
        )?);
    }
    Ok(quintic::min_common_duration(
        &from,
        &to,
        &limits,
        &DurationSearch::default(),
    )?)
}

/// One oracle per joint of a segment from `from` to `to`.
fn joint_oracles(from: &[State], to: &[State], limits: &[Limits]) -> Vec<JointOracle> {
    from.iter()
        .zip(to)
        .zip(limits)
        .map(|((a, b), l)| JointOracle {
            from: *a,
            to: *b,
            limits: *l,
        })
        .collect()
}

/// `duration`, the exact common duration of segment `index`, when a trajectory piece may
/// last that long: no method can time the segment longer (extreme limits).
fn bounded(index: usize, duration: f64) -> Result<f64, TimingError> {
    if duration > quintic::MAX_DURATION {
        return Err(TimingError::TooLong {
            segment: index + 1,
            duration,
            max: quintic::MAX_DURATION,
        });
    }
    Ok(duration)
}

/// The exact common duration of segment `index` alone, with [`time_segment`]'s checks
/// for `timing.method = "exact"`: what each round of the via iteration needs (the
/// per-joint times and the configured method wait for its velocities).
fn exact_segment_duration(
    index: usize,
    from: &[State],
    to: &[State],
    limits: &[Limits],
) -> Result<f64, TimingError> {
    let duration = bounded(index, exact_common(&joint_oracles(from, to, limits))?)?;
    if duration.is_nan() || duration <= 0.0 {
        return Err(TimingError::ZeroSegment { segment: index + 1 });
    }
    Ok(duration)
}

/// `time(i)` of every segment `i < segments`, in parallel (rayon): the segments of a
/// path are timed independently (each GA from its own seed), and the first error is the
/// lowest segment's, so the result is the same for any number of threads.
fn per_segment<T: Send>(
    segments: usize,
    time: impl Fn(usize) -> Result<T, TimingError> + Sync + Send,
) -> Result<Vec<T>, TimingError> {
    let results: Vec<Result<T, TimingError>> = (0..segments).into_par_iter().map(time).collect();
    results.into_iter().collect()
}

/// Runs the configured GA on `oracle` (and refines its result when asked).
fn run_ga(
    spec: &TimingSpec,
    oracle: &dyn DurationOracle,
    segment: usize,
    joint: Option<usize>,
    exact: f64,
) -> Result<(f64, GaRun), TimingError> {
    let config = ga_config(spec, segment, joint.unwrap_or(usize::MAX));
    let outcome = cosine_ga::run(&config, oracle)?;
    let best = outcome
        .best
        .as_ref()
        .ok_or(TimingError::NoFeasibleDuration {
            segment: segment + 1,
            joint: joint.map(|j| j + 1),
            t0: config.encoding.t0,
            tf: config.encoding.tf,
            exact,
        })?;
    let (refined, refine_calls) = if spec.refine {
        let r = cosine_ga::refine_on_grid(oracle, &config.encoding, best.duration)?;
        (r.duration, r.oracle_calls)
    } else {
        (best.duration, 0)
    };
    Ok((
        refined,
        GaRun {
            ga_duration: best.duration,
            oracle_calls: outcome.oracle_calls,
            refine_calls,
            best_so_far: outcome.history.iter().map(|h| h.best_so_far).collect(),
            termination: outcome.termination,
        },
    ))
}

/// Times one segment with the given boundary states (one per joint).
fn time_segment(
    spec: &TimingSpec,
    index: usize,
    from: &[State],
    to: &[State],
    limits: &[Limits],
) -> Result<SegmentTiming, TimingError> {
    let oracles = joint_oracles(from, to, limits);
    // The common search first: its errors name the joint (each joint's own search sees one
    // joint, so its errors would all say joint 0).
    let exact_duration = bounded(index, exact_common(&oracles)?)?;
    let exact_joint_times = oracles
        .iter()
        .map(|o| exact_common(std::slice::from_ref(o)))
        .collect::<Result<Vec<_>, _>>()?;
    let rest = oracles.iter().all(|o| at_rest(&o.from) && at_rest(&o.to));
    let mut ga = Vec::new();
    let mut ga_missed = false;
    let (joint_times, duration) = match (spec.method, rest) {
        (TimingMethod::Exact, _) => (exact_joint_times.clone(), exact_duration),
        (_, true) if exact_duration > spec.ga.encoding.tf => {
            // No duration in the GA's range can move the slowest joint (a rest-to-rest
            // quintic is feasible from its optimum on, and that lies past the range): the
            // segment lasts its exact duration (`SegmentTiming::ga_missed`).
            ga_missed = true;
            (exact_joint_times.clone(), exact_duration)
        }
        (_, true) => {
            // The paper: one GA per joint; the segment lasts as long as its slowest joint.
            let mut times = Vec::with_capacity(oracles.len());
            for (j, o) in oracles.iter().enumerate() {
                let (h, run) = run_ga(spec, o, index, Some(j), exact_joint_times[j])?;
                times.push(h);
                ga.push(run);
            }
            let duration = times.iter().copied().fold(0.0, f64::max);
            (times, duration)
        }
        (_, false) => {
            // Via-point motion: one GA on the whole segment; its duration runs where it lies
            // in the window of the exact duration the via velocities were found for
            // (`SegmentTiming::ga_missed`).
            let segment = SegmentOracle { joints: oracles };
            let encoding = ga_config(spec, index, usize::MAX).encoding;
            let duration = match run_ga(spec, &segment, index, None, exact_duration) {
                Ok((h, run)) => {
                    ga.push(run);
                    if segment.feasible_between(exact_duration, h, &encoding) {
                        h
                    } else {
                        ga_missed = true;
                        exact_duration
                    }
                }
                Err(TimingError::NoFeasibleDuration { .. }) => {
                    ga_missed = true;
                    exact_duration
                }
                Err(e) => return Err(e),
            };
            (exact_joint_times.clone(), duration)
        }
    };
    if duration.is_nan() || duration <= 0.0 {
        return Err(TimingError::ZeroSegment { segment: index + 1 });
    }
    Ok(SegmentTiming {
        from: index,
        baseline: spec.baseline_segment_time,
        joint_times,
        duration,
        exact_joint_times,
        exact_duration,
        ga,
        ga_missed,
    })
}

/// Relative size of a coupling's velocity residual that `keep_couplings` takes as kept
/// (the waypoints keep the couplings to `quintic::SMOOTH_COUPLING_TOLERANCE`, so the
/// heuristic's averaged slopes keep them to about that over a duration).
const VIA_COUPLING_TOLERANCE: f64 = 1e-9;

/// Via velocities `v` at one waypoint made to keep every coupling, the `held` joints
/// (a position range's) set at rest. The heuristic's velocities are averages of slopes
/// between waypoints that keep the couplings, so they keep them too, except where the
/// heuristic (a joint turning) or a range sets a joint at rest and the joints it is coupled
/// with not. Those velocities are projected onto the couplings: the least change of the
/// free joints' velocities (`quintic::project_onto_couplings` with the held joints'
/// coefficients at 0). A coupling the projection cannot keep (no free joint moves it) or
/// that takes one of its joints past its velocity limit in `limits` (no duration would
/// time a piece that starts there) has its joints held at rest too, and the rest is
/// projected again; each such round holds at least one more joint, so at most `dof`
/// rounds, and all coupled joints rest if any were left. With the accelerations at 0 and
/// one duration per segment, every piece then keeps the couplings along its whole length:
/// a quintic is linear in its boundary states.
fn keep_couplings(
    v: &mut [f64],
    held: &[bool],
    limits: &[Limits],
    couplings: &[quintic::LinearCoupling],
) {
    let coefficient =
        |c: &quintic::LinearCoupling, j: usize| c.coefficients.get(j).copied().unwrap_or(0.0);
    let kept = |v: &[f64], c: &quintic::LinearCoupling| {
        let (r, size) = (0..v.len()).fold((0.0f64, 0.0f64), |(r, s), j| {
            let t = coefficient(c, j) * v[j];
            (r + t, s + t.abs())
        });
        r.abs() <= VIA_COUPLING_TOLERANCE * size
    };
    let mut held: Vec<bool> = (0..v.len())
        .map(|j| held.get(j).copied().unwrap_or(false))
        .collect();
    for _ in 0..=v.len() {
        for (x, &h) in v.iter_mut().zip(&held) {
            if h {
                *x = 0.0;
            }
        }
        // The couplings over the free joints: the held ones (at rest) do not move.
        let free: Vec<quintic::LinearCoupling> = couplings
            .iter()
            .map(|c| quintic::LinearCoupling {
                coefficients: (0..v.len())
                    .map(|j| if held[j] { 0.0 } else { coefficient(c, j) })
                    .collect(),
                offset: 0.0,
            })
            .collect();
        quintic::project_onto_couplings(v, &free);
        let mut changed = false;
        for c in couplings {
            let past = (0..v.len()).any(|j| {
                coefficient(c, j) != 0.0 && limits.get(j).is_some_and(|l| v[j].abs() > l.velocity)
            });
            if past || !kept(v, c) {
                for (j, h) in held.iter_mut().enumerate() {
                    if coefficient(c, j) != 0.0 && !*h {
                        *h = true;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            return;
        }
    }
    for c in couplings {
        for (j, x) in v.iter_mut().enumerate() {
            if coefficient(c, j) != 0.0 {
                *x = 0.0;
            }
        }
    }
}

/// Times a joint path (one joint vector per point, rad) for the given limits.
///
/// Rest-to-rest motion (the paper): each joint-segment pair independently, the segment as
/// long as its slowest joint. Via-point motion (beyond the paper): boundary velocities from
/// the classic via-point heuristic depend on the durations, so exact common durations and
/// velocities are iterated toward a fixed point (bounded rounds; the iteration often
/// cycles instead, and the velocities of its round with the fastest exact timing are kept);
/// then the configured method times every segment for those velocities, judging all joints
/// together. With position
/// ranges in `limits`, a via piece that leaves one has its joint's velocities held at rest
/// and the path is timed again (bounded rounds, `hold_past_ranges`). `smooth` and `via`
/// motion keep `couplings` between the joints along the whole motion
/// (`quintic::smooth_coupled`; `via` projects its velocities onto them,
/// `keep_couplings`); every waypoint must keep them. Rest-to-rest motion keeps them by
/// itself: each piece moves every joint by the same rest-to-rest quintic shape over one
/// duration. The trajectory is verified independently afterwards in any case.
///
/// # Errors
/// [`TimingError`] naming the segment and joint.
pub fn time_path(
    spec: &TimingSpec,
    joints: &[Vec<f64>],
    limits: &[Limits],
    couplings: &[quintic::LinearCoupling],
) -> Result<PathTiming, TimingError> {
    let dof = limits.len();
    let states = |velocities: &[Vec<f64>], i: usize| -> Vec<State> {
        joints[i]
            .iter()
            .zip(&velocities[i])
            .map(|(&p, &v)| State::new(p, v, 0.0))
            .collect()
    };
    let segments = joints.len().saturating_sub(1);
    let time_all = |spec: &TimingSpec, velocities: &[Vec<f64>]| {
        per_segment(segments, |i| {
            time_segment(
                spec,
                i,
                &states(velocities, i),
                &states(velocities, i + 1),
                limits,
            )
        })
    };
    let zero_velocities = vec![vec![0.0; dof]; joints.len()];
    match spec.motion {
        Motion::RestToRest => Ok(PathTiming {
            segments: time_all(spec, &zero_velocities)?,
            accelerations: zero_velocities.clone(),
            velocities: zero_velocities,
            spline: None,
            fallback: None,
        }),
        Motion::Smooth => smooth_path(spec, joints, limits, couplings),
        // Without the arm there is no constraint to move the knots under: `optimal_path`.
        motion @ Motion::Optimal => Err(TimingError::MotionUnavailable { motion }),
        Motion::Via => {
            // The heuristic's velocities with the `held` ones at 0, the couplings kept.
            let via = |durations: &[f64], held: &[Vec<bool>]| {
                let mut v = quintic::via_point_velocities(joints, durations)?;
                for (vk, hk) in v.iter_mut().zip(held) {
                    keep_couplings(vk, hk, limits, couplings);
                }
                Ok::<_, TimingError>(v)
            };
            let exact_durations = |velocities: &[Vec<f64>]| {
                per_segment(segments, |i| {
                    exact_segment_duration(
                        i,
                        &states(velocities, i),
                        &states(velocities, i + 1),
                        limits,
                    )
                })
            };
            let initial = exact_durations(&zero_velocities)?;
            let change = |next: &[f64], before: &[f64]| {
                next.iter()
                    .zip(before)
                    .map(|(a, b)| ((a - b) / b).abs())
                    .fold(0.0, f64::max)
            };
            // Exact durations and the heuristic's velocities iterated toward a fixed point,
            // the `held` velocities at 0. The iteration need not converge: on most of the
            // motion study's paths it cycles (the total falls for some rounds, jumps up,
            // falls again), and its last round can be far slower than its best (7.93 s
            // against 4.49 s on one). So the velocities whose exact timing is the fastest
            // are kept, with those durations, and the iteration stops once
            // `VIA_PATIENCE` rounds brought none faster.
            let fixed_point = |held: &[Vec<bool>]| {
                let mut durations = initial.clone();
                // (total, its durations, its velocities): every round's total is finite
                // (`exact_segment_duration` refuses NaN), so the first round sets it.
                let mut best = (f64::INFINITY, Vec::new(), Vec::new());
                let mut stale = 0;
                for _ in 0..=VIA_MAX_ROUNDS {
                    let velocities = via(&durations, held)?;
                    let next = exact_durations(&velocities)?;
                    let moved = change(&next, &durations);
                    durations = next;
                    let total: f64 = durations.iter().sum();
                    if total < best.0 {
                        best = (total, durations.clone(), velocities);
                        stale = 0;
                    } else {
                        stale += 1;
                    }
                    if moved < VIA_CONVERGENCE || stale >= VIA_PATIENCE {
                        break;
                    }
                }
                Ok::<_, TimingError>((best.1, best.2))
            };
            // With position ranges, the pieces that leave one have their velocities held at
            // rest, first for the exact durations (the configured method, the GA, runs once
            // they stand), then for the durations that run. Each hold round holds at least
            // one more (waypoint, joint), so `joints × dof + 1` rounds end it: with every
            // velocity held, the pieces are rest-to-rest quintics, monotone between their
            // waypoints.
            let mut held = vec![vec![false; dof]; joints.len()];
            let ranged = limits.iter().any(|l| l.position.is_some());
            let rounds = joints.len() * dof + 1;
            let mut round = 0;
            loop {
                round += 1;
                let may_hold = ranged && round < rounds;
                let (durations, velocities) = fixed_point(&held)?;
                if may_hold && hold_past_ranges(joints, &velocities, &durations, limits, &mut held)?
                {
                    continue;
                }
                let segments = time_all(spec, &velocities)?;
                let ran: Vec<f64> = segments.iter().map(|s| s.duration).collect();
                if may_hold && hold_past_ranges(joints, &velocities, &ran, limits, &mut held)? {
                    continue;
                }
                return Ok(PathTiming {
                    segments,
                    velocities,
                    accelerations: zero_velocities,
                    spline: None,
                    fallback: None,
                });
            }
        }
    }
}

/// Via motion within position ranges: where a segment's quintic (`velocities` at its ends,
/// accelerations 0, its duration from `durations`, s) leaves a joint's range
/// ([`Limits::range_holds`], exact extrema), that joint's velocities at both ends of the
/// segment are held at 0 (`held`). The heuristic sets a fast velocity before a waypoint at
/// a range's edge, from which the joint overshoots it. Returns whether a velocity was newly
/// held (none can be once both ends of every offending piece rest: a rest-to-rest quintic
/// between two waypoints in range stays between them).
///
/// # Errors
/// [`TimingError::Quintic`] when a segment's quintic cannot be built.
fn hold_past_ranges(
    joints: &[Vec<f64>],
    velocities: &[Vec<f64>],
    durations: &[f64],
    limits: &[Limits],
    held: &mut [Vec<bool>],
) -> Result<bool, TimingError> {
    let mut more = false;
    for (i, &duration) in durations.iter().enumerate() {
        for (j, l) in limits.iter().enumerate() {
            if l.position.is_none() {
                continue;
            }
            let q = Quintic::new(
                State::new(joints[i][j], velocities[i][j], 0.0),
                State::new(joints[i + 1][j], velocities[i + 1][j], 0.0),
                duration,
            )?;
            if !l.range_holds(&q) {
                for k in [i, i + 1] {
                    if !held[k][j] && velocities[k][j] != 0.0 {
                        held[k][j] = true;
                        more = true;
                    }
                }
            }
        }
    }
    Ok(more)
}

/// `smooth` motion: the minimum-time C2 quintic spline through every path point
/// ([`quintic::smooth`]: via velocities, via accelerations and durations optimised under the
/// velocity, acceleration and, where set, jerk limits, certified by exact extrema). Each
/// segment also reports, for comparison, the exact shortest duration of its joints alone and
/// together for the spline's own boundary states.
fn smooth_path(
    spec: &TimingSpec,
    joints: &[Vec<f64>],
    limits: &[Limits],
    couplings: &[quintic::LinearCoupling],
) -> Result<PathTiming, TimingError> {
    let spline = quintic::smooth_coupled(
        joints,
        limits,
        couplings,
        &quintic::SplineOptions::default(),
    )?;
    spline_timing(spec, &spline, limits)
}

/// The [`PathTiming`] of a certified spline through its own knots
/// ([`quintic::Spline::waypoints`]): each segment also reports, for comparison, the exact
/// shortest duration of its joints alone and together for the spline's boundary states.
fn spline_timing(
    spec: &TimingSpec,
    spline: &quintic::Spline,
    limits: &[Limits],
) -> Result<PathTiming, TimingError> {
    let joints = spline.waypoints();
    let exact = TimingSpec {
        method: TimingMethod::Exact,
        ..spec.clone()
    };
    let state = |k: usize| -> Vec<State> {
        (0..limits.len())
            .map(|j| {
                State::new(
                    joints[k][j],
                    spline.velocities()[k][j],
                    spline.accelerations()[k][j],
                )
            })
            .collect()
    };
    let segments = spline
        .durations()
        .iter()
        .enumerate()
        .map(|(i, &h)| {
            let mut seg = time_segment(&exact, i, &state(i), &state(i + 1), limits)?;
            seg.baseline = spec.baseline_segment_time;
            seg.duration = h;
            Ok(seg)
        })
        .collect::<Result<Vec<_>, TimingError>>()?;
    Ok(PathTiming {
        segments,
        velocities: spline.velocities().to_vec(),
        accelerations: spline.accelerations().to_vec(),
        spline: Some(*spline.report()),
        fallback: None,
    })
}

/// `optimal` motion ([`quintic::optimal`]): from the path's joint waypoints (a seed, not a
/// constraint) to the goal, the interior knots free under the configuration `constraint`
/// (the whole arm, [`crate::clearance_oracle::ArmClearance`]) and the `couplings` (the tool
/// orientation, [`crate::clearance_oracle::tool_couplings`]); every accepted step passes
/// `certify` (the pipeline's verification). Returns the timing through the optimiser's own
/// knots and the spline.
///
/// # Errors
/// [`TimingError::Quintic`] when the optimiser cannot start (a coupling broken at the first
/// or the last waypoint, no certified seed) or rejects its input. Interior waypoints that
/// break a coupling (a path from the joint-space route that let the tool tilt) are moved onto
/// the couplings first; the motion then holds the tool where `smooth` through the original
/// waypoints would not, and may be slower than it.
pub fn optimal_path(
    spec: &TimingSpec,
    joints: &[Vec<f64>],
    limits: &[Limits],
    constraint: &dyn quintic::ConfigConstraint,
    couplings: &[quintic::LinearCoupling],
    certify: &mut dyn FnMut(&quintic::Spline) -> bool,
) -> Result<(PathTiming, quintic::Spline), TimingError> {
    let options = optimal_options();
    let spline = quintic::optimal(joints, limits, constraint, couplings, &options, certify)?;
    Ok((spline_timing(spec, &spline, limits)?, spline))
}

/// Clearance (m) the optimiser asks of the sampled motion beyond the requirement, so that
/// the verification's bound between samples (the arm's travel between samples, halved up to
/// `verify::MAX_REFINE_DEPTH` times) can certify it.
pub const OPTIMAL_CLEARANCE_MARGIN: f64 = 2e-4;

/// How far below [`OPTIMAL_CLEARANCE_MARGIN`] (m) the optimiser's feasibility restoration
/// pushes a seed out (`quintic::OptimalOptions::restore_depth`): the arm study's whole-arm
/// paths that no seed cleared missed the margin by 0.12-0.96 mm; a path deeper inside an
/// obstacle (the tool-only paths before whole-arm planning, 20-31 mm there) is left to the
/// planner, as before.
pub const OPTIMAL_RESTORE_DEPTH: f64 = 2e-3;

/// The options `optimal_path` runs [`quintic::optimal`] with.
#[must_use]
pub fn optimal_options() -> quintic::OptimalOptions {
    quintic::OptimalOptions {
        clearance_margin: OPTIMAL_CLEARANCE_MARGIN,
        restore_depth: OPTIMAL_RESTORE_DEPTH,
        ..quintic::OptimalOptions::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Experiment 2's scenario (`scenarios/paper/general-obstacle.toml`): the paper's GA.
    fn experiment2() -> crate::scenario::Scenario {
        let text = include_str!("../../../scenarios/paper/general-obstacle.toml");
        crate::scenario::parse(text, "general-obstacle.toml", "general").expect("valid")
    }

    fn oracle(d: f64) -> JointOracle {
        JointOracle {
            from: State::rest(0.0),
            to: State::rest(d),
            limits: Limits::new(1.0, 1.0).expect("limits"),
        }
    }

    #[test]
    fn oracle_agrees_with_the_closed_form_optimum() {
        let o = oracle(0.8);
        let h = quintic::rest_to_rest::min_duration(0.8, &o.limits).expect("h");
        assert!(o.evaluate(&[h * (1.0 + 1e-12)]).is_feasible());
        assert!(!o.evaluate(&[h * (1.0 - 1e-6)]).is_feasible());
        match o.evaluate(&[h / 2.0]) {
            Verdict::Infeasible { miss } => {
                assert!(miss > 1.0, "halving h should double v: {miss}")
            }
            Verdict::Feasible => panic!("h/2 cannot be feasible"),
        }
    }

    /// One joint moving 9 mrad at 0.9 rad/s through both ends (1 rad/s, 1.5 rad/s²): a
    /// constant velocity for 10 ms, and any other duration makes the quintic dip between
    /// the fixed boundary velocities, past the acceleration limit until the dip is slow
    /// (about 3.5 s).
    fn via_like() -> SegmentOracle {
        SegmentOracle {
            joints: vec![JointOracle {
                from: State::new(0.0, 0.9, 0.0),
                to: State::new(0.009, 0.9, 0.0),
                limits: Limits::new(1.0, 1.5).expect("limits"),
            }],
        }
    }

    #[test]
    fn feasible_between_sees_the_band_that_breaks_fixed_boundary_velocities() {
        let enc = cosine_ga::Encoding::paper();
        let o = via_like();
        let ok = |h: f64| o.limit_ratio(h) <= 1.0 + LIMIT_SLACK;
        // The premise: feasible at 10 ms and at the top of the range, not one grid step
        // (9.8 ms) after 10 ms.
        assert!(ok(0.01) && ok(enc.tf) && !ok(0.01 + enc.step()));
        assert!(o.feasible_between(0.01, 0.01, &enc));
        assert!(!o.feasible_between(0.01, enc.tf, &enc));
        assert!(!o.feasible_between(enc.tf, 0.01, &enc));
        // A monotone (rest-to-rest) segment: one window from its optimum up.
        let rest = SegmentOracle {
            joints: vec![oracle(0.8)],
        };
        let h = quintic::rest_to_rest::min_duration(0.8, &rest.joints[0].limits).expect("h");
        assert!(rest.feasible_between(h * (1.0 + 1e-12), enc.tf, &enc));
        assert!(!rest.feasible_between(0.9 * h, enc.tf, &enc));
    }

    #[test]
    fn a_via_segment_whose_ga_duration_lies_past_the_band_lasts_its_exact_duration() {
        let s = experiment2();
        let spec = TimingSpec {
            motion: Motion::Via,
            ..s.timing.clone()
        };
        assert_eq!(spec.method, TimingMethod::CosineGa);
        let o = &via_like().joints[0];
        let seg = time_segment(&spec, 0, &[o.from], &[o.to], &[o.limits]).expect("timed");
        assert!(seg.ga_missed, "{seg:?}");
        assert_eq!(seg.duration.to_bits(), seg.exact_duration.to_bits());
        assert!(
            (seg.exact_duration - 0.01).abs() < 1e-3,
            "{}",
            seg.exact_duration
        );
        // The GA ran, and found a duration past the band.
        assert_eq!(seg.ga.len(), 1);
        assert!(seg.ga[0].ga_duration > 0.1, "{:?}", seg.ga[0]);
    }

    #[test]
    fn a_via_segment_whose_ga_finds_no_feasible_duration_lasts_its_exact_duration() {
        let s = experiment2();
        let mut spec = TimingSpec {
            motion: Motion::Via,
            ..s.timing.clone()
        };
        // A GA range inside the band of durations that break the boundary velocities.
        spec.ga.encoding.t0 = 0.5;
        spec.ga.encoding.tf = 1.0;
        let o = &via_like().joints[0];
        let segment = SegmentOracle { joints: vec![*o] };
        // The premise: the GA alone finds nothing there.
        assert!(matches!(
            run_ga(&spec, &segment, 0, None, 0.01),
            Err(TimingError::NoFeasibleDuration { .. })
        ));
        let seg = time_segment(&spec, 0, &[o.from], &[o.to], &[o.limits]).expect("timed");
        assert!(seg.ga_missed, "{seg:?}");
        assert!(seg.ga.is_empty());
        assert_eq!(seg.duration.to_bits(), seg.exact_duration.to_bits());
        assert!(segment.limit_ratio(seg.duration) <= 1.0 + LIMIT_SLACK);
    }

    #[test]
    fn a_rest_to_rest_segment_past_the_ga_range_lasts_its_exact_duration() {
        let s = experiment2();
        let spec = s.timing.clone();
        assert_eq!(
            (spec.method, spec.motion),
            (TimingMethod::CosineGa, Motion::RestToRest)
        );
        let tf = spec.ga.encoding.tf;
        // Joint 1 turns 8 rad at 1 rad/s (15 s at the least, three times the range), joint 2
        // moves 0.1 rad.
        let (far, near) = (oracle(8.0), oracle(0.1));
        let far_time = quintic::rest_to_rest::min_duration(8.0, &far.limits).expect("h");
        assert!(far_time > 2.0 * tf, "{far_time}");
        // The premise: the paper's GA alone finds nothing for joint 1 (the old error).
        assert!(matches!(
            run_ga(&spec, &far, 0, Some(0), far_time),
            Err(TimingError::NoFeasibleDuration { .. })
        ));
        let (from, to) = ([far.from, near.from], [far.to, near.to]);
        let seg = time_segment(&spec, 0, &from, &to, &[far.limits, near.limits]).expect("timed");
        assert!(seg.ga_missed && seg.ga.is_empty(), "{seg:?}");
        assert_eq!(seg.duration.to_bits(), seg.exact_duration.to_bits());
        assert!(
            (seg.duration - far_time).abs() <= 1e-9 * far_time,
            "{seg:?}"
        );
        assert_eq!(seg.joint_times, seg.exact_joint_times);
        let segment = SegmentOracle {
            joints: vec![far, near],
        };
        assert!(segment.limit_ratio(seg.duration) <= 1.0 + LIMIT_SLACK);
        // Within the range, the paper's GA times every joint as before.
        let (from, to) = ([near.from, near.from], [near.to, near.to]);
        let seg = time_segment(&spec, 0, &from, &to, &[near.limits, near.limits]).expect("timed");
        assert!(!seg.ga_missed && seg.ga.len() == 2, "{seg:?}");
    }

    /// Limits so low that a segment would outlast any trajectory piece: an error that names
    /// the segment and the duration in a few digits, for every method (before, the GA's
    /// failure printed the optimum's 150 digits, or the exact duration reached the
    /// trajectory as an invalid duration).
    #[test]
    fn a_segment_longer_than_any_trajectory_piece_is_a_timing_error() {
        let s = experiment2();
        let crawl = Limits::new(1.0, 1e-300).expect("limits");
        let (from, to) = (State::rest(0.0), State::rest(1.0));
        for method in [TimingMethod::CosineGa, TimingMethod::Exact] {
            let spec = TimingSpec {
                method,
                ..s.timing.clone()
            };
            let e = time_segment(&spec, 2, &[from], &[to], &[crawl]).expect_err("too long");
            let TimingError::TooLong {
                segment,
                duration,
                max,
            } = e
            else {
                panic!("{e:?}");
            };
            assert_eq!(segment, 3);
            assert!(duration > 1e149 && duration.is_finite() && max == quintic::MAX_DURATION);
            let message = e.to_string();
            assert!(
                message.len() < 300 && message.contains("e150 s"),
                "{message}"
            );
        }
    }

    #[test]
    fn feasible_between_on_a_fine_grid_checks_a_spread_and_still_sees_the_band() {
        // A 30-bit grid: about 10^9 values between the ends, of which MAX_BETWEEN_CHECKS
        // evenly spread ones are checked.
        let mut enc = cosine_ga::Encoding::paper();
        enc.bits = 30;
        let rest = SegmentOracle {
            joints: vec![oracle(0.8)],
        };
        let h = quintic::rest_to_rest::min_duration(0.8, &rest.joints[0].limits).expect("h");
        let (first, last) = (enc.ceil_integer(h), enc.ceil_integer(enc.tf));
        assert!(last - first > 1000 * MAX_BETWEEN_CHECKS);
        assert!(rest.feasible_between(h * (1.0 + 1e-12), enc.tf, &enc));
        assert!(!rest.feasible_between(0.9 * h, enc.tf, &enc));
        // The band between 10 ms and about 3.5 s spans millions of grid values: seen.
        assert!(!via_like().feasible_between(0.01, enc.tf, &enc));
    }

    /// Joint `j`'s quintic of every segment of a timed via path (accelerations 0).
    fn via_pieces(joints: &[Vec<f64>], t: &PathTiming, j: usize) -> Vec<Quintic> {
        (0..t.segments.len())
            .map(|i| {
                Quintic::new(
                    State::new(joints[i][j], t.velocities[i][j], 0.0),
                    State::new(joints[i + 1][j], t.velocities[i + 1][j], 0.0),
                    t.segments[i].duration,
                )
                .expect("quintic")
            })
            .collect()
    }

    /// The lowest and highest position of a timed via path, by dense sampling of each
    /// segment's quintic (an independent check of the exact extrema).
    fn sampled_span(joints: &[Vec<f64>], t: &PathTiming) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in via_pieces(joints, t, 0) {
            for k in 0..=2000 {
                let p = q.position(q.duration() * f64::from(k) / 2000.0);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    #[test]
    fn a_via_motion_with_position_ranges_stays_inside_them() {
        // Up to 0.99, a short step to the range's edge at 1.0, back to 0.2: the heuristic's
        // velocity at 0.99 carries the joint past 1.0 (1.036 rad, exact timing).
        let joints: Vec<Vec<f64>> = [0.0, 0.5, 0.99, 1.0, 0.2]
            .iter()
            .map(|&q| vec![q])
            .collect();
        let free = Limits::new(1.0, 1.0).expect("limits");
        let ranged = free.with_position(0.0, 1.0).expect("range");
        let s = experiment2();
        for method in [TimingMethod::Exact, TimingMethod::CosineGa] {
            let spec = TimingSpec {
                motion: Motion::Via,
                method,
                ..s.timing.clone()
            };
            let unbounded = time_path(&spec, &joints, &[free], &[]).expect("timed");
            let (_, hi) = sampled_span(&joints, &unbounded);
            assert!(hi > 1.0 + 1e-6, "{method:?}: the premise: {hi}");
            let kept = time_path(&spec, &joints, &[ranged], &[]).expect("timed");
            let (lo, hi) = sampled_span(&joints, &kept);
            assert!(lo >= -1e-9 && hi <= 1.0 + 1e-9, "{method:?}: [{lo}, {hi}]");
            // Still a via motion away from the edge (it passes 0.5 moving, stops at 0.99),
            // and every segment within the rate limits.
            assert!(
                kept.velocities[1][0] > 0.1,
                "{method:?}: {:?}",
                kept.velocities
            );
            assert_eq!(
                kept.velocities[2][0].to_bits(),
                0.0_f64.to_bits(),
                "{method:?}"
            );
            for (i, q) in via_pieces(&joints, &kept, 0).iter().enumerate() {
                assert!(
                    q.limit_ratio(&free).expect("ratio") <= 1.0 + 1e-9,
                    "{method:?} {i}"
                );
            }
        }
    }

    /// Experiment 2's timing with exact via motion, and uniform numbers in [0, 1) from
    /// `seed`.
    fn exact_via(seed: u64) -> (TimingSpec, impl FnMut() -> f64) {
        use rand_chacha::ChaCha8Rng;
        use rand_core::{RngCore, SeedableRng};
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let spec = TimingSpec {
            motion: Motion::Via,
            method: TimingMethod::Exact,
            ..experiment2().timing
        };
        (spec, unit)
    }

    /// The paper arm's tool couplings (`theta2 + theta3 + theta4`, `theta5 - theta1`).
    fn tool_couplings(offsets: [f64; 2]) -> Vec<quintic::LinearCoupling> {
        vec![
            quintic::LinearCoupling::new(vec![0.0, 1.0, 1.0, 1.0, 0.0], offsets[0]).expect("c"),
            quintic::LinearCoupling::new(vec![-1.0, 0.0, 0.0, 0.0, 1.0], offsets[1]).expect("c"),
        ]
    }

    #[test]
    fn via_velocities_keep_the_couplings_the_held_joints_at_rest() {
        let couplings = tool_couplings([0.0, 0.0]);
        let limits = vec![Limits::new(1.0, 1.0).expect("limits"); 5];
        // Joint 2 turns (the heuristic rests it), joints 3 and 4 do not.
        let mut v = vec![0.3, 0.0, 0.5, -0.4, 0.3];
        keep_couplings(&mut v, &[false; 5], &limits, &couplings);
        let residual = |v: &[f64]| {
            couplings
                .iter()
                .map(|c| c.residual(v) + c.offset)
                .fold(0.0f64, |m, r| m.max(r.abs()))
        };
        assert!(residual(&v) <= 1e-15, "{v:?}");
        // The least change: the residual 0.1 shared by the three joints.
        assert!((v[1] + 0.1 / 3.0).abs() < 1e-15 && (v[2] - (0.5 - 0.1 / 3.0)).abs() < 1e-15);
        assert!(v[0].to_bits() == 0.3f64.to_bits() && v[4].to_bits() == 0.3f64.to_bits());
        // A held joint stays at rest; the others take the change.
        let mut v = vec![0.3, 0.0, 0.5, -0.4, 0.3];
        keep_couplings(
            &mut v,
            &[false, true, false, false, false],
            &limits,
            &couplings,
        );
        assert!(v[1].abs() <= 0.0, "{v:?}");
        assert!(residual(&v) <= 1e-15, "{v:?}");
        // One free joint in a coupling follows the held one: joint 5 at rest, so joint 1.
        let mut v = vec![0.3, 0.0, 0.5, -0.4, 0.0];
        keep_couplings(
            &mut v,
            &[false, false, false, false, true],
            &limits,
            &couplings,
        );
        assert!(v[0].abs() <= 0.0 && v[4].abs() <= 0.0, "{v:?}");
        assert!(residual(&v) <= 1e-15, "{v:?}");
        // Held joints are set at rest, whatever they were given.
        let mut v = vec![0.3, 0.2, 0.5, -0.4, 0.3];
        keep_couplings(
            &mut v,
            &[false, true, true, true, false],
            &limits,
            &couplings,
        );
        assert!(v[1..4].iter().all(|x| x.abs() <= 0.0), "{v:?}");
        assert!(residual(&v) <= 1e-15, "{v:?}");
        // Couplings that share a joint (q1 + q2, q2 + q3 held): one exact projection, not
        // a rest of every coupled joint; the fifth joint untouched.
        let shared = vec![
            quintic::LinearCoupling::new(vec![1.0, 1.0, 0.0, 0.0, 0.0], 0.0).expect("c"),
            quintic::LinearCoupling::new(vec![0.0, 1.0, 1.0, 0.0, 0.0], 0.0).expect("c"),
        ];
        let kept = |v: &[f64]| {
            shared
                .iter()
                .map(|c| c.residual(v).abs())
                .fold(0.0, f64::max)
        };
        let mut v = vec![0.2, 0.0, 0.3, 0.1, 0.7];
        keep_couplings(&mut v, &[false; 5], &limits, &shared);
        assert!(kept(&v) <= 1e-15, "{v:?}");
        assert!(v[..3].iter().all(|x| x.abs() > 0.01), "{v:?}");
        assert!(v[4].to_bits() == 0.7f64.to_bits());
        // The least change: v - v0 is in the couplings' row space (1,1,0) and (0,1,1),
        // i.e. orthogonal to their null space (1,-1,1).
        let change = [v[0] - 0.2, v[1], v[2] - 0.3];
        assert!(
            (change[0] - change[1] + change[2]).abs() <= 1e-15,
            "{change:?}"
        );
        // A shared coupling pushed past a limit: its joints rest, the other one is kept by
        // its remaining free joint (q2 + q3 with q2 at rest: q3 at rest too).
        let mut tight = limits.clone();
        tight[0] = Limits::new(0.05, 1.0).expect("limits");
        let mut v = vec![0.2, 0.0, 0.3, 0.1, 0.7];
        keep_couplings(&mut v, &[false; 5], &tight, &shared);
        assert!(kept(&v) <= 1e-15, "{v:?}");
        assert!(v[..3].iter().all(|x| x.abs() <= 0.0), "{v:?}");
        assert!(v[3].to_bits() == 0.1f64.to_bits());
        // A projection past a velocity limit (with joint 4's limit 1.5, joint 3 at 0.98
        // gains 0.42 / 3): the coupling rests; the other keeps its velocities. (With equal
        // limits a projected velocity `(2 v3 - v4) / 3` stays within them.)
        let mut wide = limits.clone();
        wide[3] = Limits::new(1.5, 1.0).expect("limits");
        let mut v = vec![0.3, 0.0, 0.98, -1.4, 0.3];
        keep_couplings(&mut v, &[false; 5], &wide, &couplings);
        assert!(v[1..4].iter().all(|x| x.abs() <= 0.0), "{v:?}");
        assert!(v[0].to_bits() == 0.3f64.to_bits() && v[4].to_bits() == 0.3f64.to_bits());
    }

    #[test]
    fn via_motion_keeps_the_couplings_along_every_piece() {
        let (spec, mut unit) = exact_via(21);
        let limits = crate::scenario::RobotSpec::table1_limits();
        let (mut rested, mut moving) = (0, 0);
        for case in 0..40 {
            let offsets = [unit() - 0.5, unit() - 0.5];
            let couplings = tool_couplings(offsets);
            // Random joints 1-3; joints 4 and 5 from the couplings.
            let joints: Vec<Vec<f64>> = (0..3 + case % 6)
                .map(|_| {
                    let q: Vec<f64> = (0..3).map(|_| 2.0 * unit() - 1.0).collect();
                    vec![
                        q[0],
                        q[1],
                        q[2],
                        offsets[0] - q[1] - q[2],
                        offsets[1] + q[0],
                    ]
                })
                .collect();
            let t = time_path(&spec, &joints, &limits, &couplings).expect("timed");
            // The heuristic rests a joint where it turns; count the waypoints where one of
            // joints 2-4 rests and another does not (the coupling needed the projection).
            let needed: Vec<usize> = (1..joints.len() - 1)
                .filter(|&k| {
                    let turns = |j: usize| {
                        (joints[k][j] - joints[k - 1][j]) * (joints[k + 1][j] - joints[k][j]) <= 0.0
                    };
                    (1..4).any(turns) && !(1..4).all(turns)
                })
                .collect();
            rested += needed.len();
            // There the projection keeps the coupled joints moving (resting them all would
            // also keep the coupling, slower).
            moving += needed
                .iter()
                .filter(|&&k| (1..4).all(|j| t.velocities[k][j].abs() > 1e-6))
                .count();
            // Sampled, independently of the velocities: every coupling along every piece.
            let pieces: Vec<Vec<Quintic>> = (0..5).map(|j| via_pieces(&joints, &t, j)).collect();
            for (i, segment) in t.segments.iter().enumerate() {
                for k in 0..=200 {
                    let time = segment.duration * f64::from(k) / 200.0;
                    let q: Vec<f64> = pieces.iter().map(|p| p[i].position(time)).collect();
                    for c in &couplings {
                        let r = c.residual(&q);
                        assert!(r.abs() <= 1e-9, "case {case} segment {i} t {time}: {r}");
                    }
                }
            }
        }
        assert!(
            rested > 10,
            "the premise: turning joints among coupled ones ({rested})"
        );
        assert!(
            2 * moving > rested,
            "the coupled joints keep moving at {moving} of {rested}"
        );
    }

    #[test]
    fn via_motions_over_random_paths_stay_within_ranges_as_tight_as_the_waypoints() {
        let (spec, mut unit) = exact_via(9);
        // Whether the via motion of `joints` leaves `limits`' ranges, by dense sampling
        // (independent of the exact extrema the holds use); checks the rate limits too.
        let leaves = |joints: &[Vec<f64>], t: &PathTiming, limits: &[Limits], case: usize| {
            let mut out = false;
            for (j, l) in limits.iter().enumerate() {
                let (lo, hi) = l.position.expect("range");
                for q in via_pieces(joints, t, j) {
                    assert!(
                        q.limit_ratio(l).expect("ratio") <= 1.0 + 1e-9,
                        "case {case}"
                    );
                    out |= (0..=400).any(|k| {
                        let p = q.position(q.duration() * f64::from(k) / 400.0);
                        p < lo - 1e-9 || p > hi + 1e-9
                    });
                }
            }
            out
        };
        let mut left_without_holds = 0;
        for case in 0..200 {
            let dof = 1 + (case % 3);
            let n = 3 + (case % 6);
            let joints: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..dof).map(|_| 2.0 * unit() - 1.0).collect())
                .collect();
            let limits: Vec<Limits> = (0..dof)
                .map(|j| {
                    let free = Limits::new(0.5 + 2.0 * unit(), 0.5 + 2.0 * unit()).expect("limits");
                    // The range as tight as the waypoints allow: its ends are waypoints.
                    let lo = joints.iter().map(|q| q[j]).fold(f64::INFINITY, f64::min);
                    let hi = joints
                        .iter()
                        .map(|q| q[j])
                        .fold(f64::NEG_INFINITY, f64::max);
                    free.with_position(lo, hi).expect("range")
                })
                .collect();
            let kept = time_path(&spec, &joints, &limits, &[]).expect("timed");
            assert!(
                !leaves(&joints, &kept, &limits, case),
                "case {case} leaves a range"
            );
            // The same path timed without the ranges, judged against them.
            let rates: Vec<Limits> = limits
                .iter()
                .map(|l| Limits {
                    position: None,
                    ..*l
                })
                .collect();
            let free = time_path(&spec, &joints, &rates, &[]).expect("timed");
            if leaves(&joints, &free, &limits, case) {
                left_without_holds += 1;
            }
        }
        // The premise: without the holds, a good share of these motions leave a range.
        assert!(left_without_holds >= 40, "{left_without_holds} of 200");
    }

    #[test]
    fn a_via_motion_is_never_slower_than_the_rounds_of_its_iteration() {
        let (spec, mut unit) = exact_via(17);
        let mut last_slower = 0;
        for case in 0..80 {
            let dof = 1 + (case % 3);
            let n = 6 + (case % 20);
            // Planner-like paths: each joint from one end to the other in uneven steps.
            let ends: Vec<[f64; 2]> = (0..dof)
                .map(|_| [2.0 * unit() - 1.0, 2.0 * unit() - 1.0])
                .collect();
            let joints: Vec<Vec<f64>> = (0..n)
                .map(|k| {
                    let s = k as f64 / (n - 1) as f64;
                    ends.iter()
                        .map(|[a, b]| {
                            let wobble = if k == 0 || k == n - 1 {
                                0.0
                            } else {
                                0.1 * (unit() - 0.5)
                            };
                            a + (b - a) * s + wobble
                        })
                        .collect()
                })
                .collect();
            let limits: Vec<Limits> = (0..dof)
                .map(|_| Limits::new(0.5 + 2.0 * unit(), 0.5 + 2.0 * unit()).expect("limits"))
                .collect();
            let timed = time_path(&spec, &joints, &limits, &[]).expect("timed");
            let total: f64 = timed.segments.iter().map(|s| s.duration).sum();
            // The iteration's rounds, recomputed here: the exact durations of the
            // heuristic's velocities for the durations of the round before (the first for
            // the rest-to-rest durations), without the kept best and the early stops.
            let exact = |v: &[Vec<f64>]| -> Vec<f64> {
                (0..n - 1)
                    .map(|i| {
                        let states = |k: usize| -> Vec<State> {
                            (0..dof)
                                .map(|j| State::new(joints[k][j], v[k][j], 0.0))
                                .collect()
                        };
                        time_segment(&spec, i, &states(i), &states(i + 1), &limits)
                            .expect("segment")
                            .duration
                    })
                    .collect()
            };
            let mut durations = exact(&vec![vec![0.0; dof]; n]);
            let mut totals = Vec::new();
            for _ in 0..=VIA_MAX_ROUNDS {
                let v = quintic::via_point_velocities(&joints, &durations).expect("via");
                durations = exact(&v);
                totals.push(durations.iter().sum::<f64>());
            }
            // Never slower than any round before the patience can stop it (the plain
            // heuristic, the first, among them).
            for (k, &t) in totals.iter().enumerate().take(VIA_PATIENCE + 1) {
                assert!(
                    total <= t * (1.0 + 1e-9),
                    "case {case} round {k}: {total} > {t}"
                );
            }
            // The last round is what the iteration without the kept best returned.
            if totals[VIA_MAX_ROUNDS] > total * 1.01 {
                last_slower += 1;
            }
        }
        // The premise: on a good share of these paths the iteration cycles and its last
        // round is more than 1 % slower than its best.
        assert!(last_slower >= 20, "{last_slower} of 80");
    }

    #[test]
    fn segments_timed_in_parallel_give_the_same_result_for_any_number_of_threads() {
        let (_, mut unit) = exact_via(23);
        let joints: Vec<Vec<f64>> = (0..30)
            .map(|k| {
                (0..5)
                    .map(|j| 0.05 * f64::from(k) * (1.0 + 0.2 * j as f64) + 0.02 * unit())
                    .collect()
            })
            .collect();
        let limits = vec![Limits::new(1.0, 1.5).expect("limits"); 5];
        let in_pool = |threads: usize, spec: &TimingSpec, joints: &[Vec<f64>]| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| time_path(spec, joints, &limits, &[]))
        };
        let bits = |t: &PathTiming| -> Vec<u64> {
            t.segments
                .iter()
                .flat_map(|s| std::iter::once(s.duration).chain(s.joint_times.iter().copied()))
                .chain(t.velocities.iter().flatten().copied())
                .map(f64::to_bits)
                .collect()
        };
        let paper = experiment2().timing;
        for motion in [Motion::RestToRest, Motion::Via] {
            for method in [TimingMethod::CosineGa, TimingMethod::Exact] {
                let spec = TimingSpec {
                    motion,
                    method,
                    ..paper.clone()
                };
                let one = in_pool(1, &spec, &joints).expect("timed");
                let four = in_pool(4, &spec, &joints).expect("timed");
                assert_eq!(bits(&one), bits(&four), "{motion:?} {method:?}");
            }
        }
        // Two segments that cannot be timed: the error names the first, on any pool.
        let mut stuck = joints.clone();
        stuck[5] = stuck[4].clone();
        stuck[20] = stuck[19].clone();
        let spec = TimingSpec {
            motion: Motion::RestToRest,
            method: TimingMethod::Exact,
            ..paper
        };
        for threads in [1, 4] {
            match in_pool(threads, &spec, &stuck) {
                Err(TimingError::ZeroSegment { segment }) => assert_eq!(segment, 5, "{threads}"),
                other => panic!("{threads} threads: {other:?}"),
            }
        }
    }

    #[test]
    fn the_error_of_segments_timed_in_parallel_is_the_lowest_failing_ones() {
        // The lower failing segment fails last in time (it waits), so a collection that
        // kept whichever error came first would name the higher one on a pool of several
        // threads.
        let time = |i: usize| -> Result<usize, TimingError> {
            match i {
                3 => {
                    std::thread::sleep(std::time::Duration::from_millis(50));
                    Err(TimingError::ZeroSegment { segment: 4 })
                }
                57 => Err(TimingError::ZeroSegment { segment: 58 }),
                _ => Ok(i),
            }
        };
        for threads in [1, 2, 4] {
            let result = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| per_segment(64, time));
            match result {
                Err(TimingError::ZeroSegment { segment }) => assert_eq!(segment, 4, "{threads}"),
                other => panic!("{threads} threads: {other:?}"),
            }
        }
        assert_eq!(
            per_segment(64, |i| Ok::<_, TimingError>(2 * i)).expect("all"),
            { (0..64).map(|i| 2 * i).collect::<Vec<_>>() }
        );
    }

    #[test]
    fn a_boundary_over_its_limit_is_named_by_its_own_joint() {
        let limits = vec![Limits::new(1.0, 1.0).expect("limits"); 4];
        let from: Vec<State> = (0..4)
            .map(|j| State::new(0.0, if j == 2 { 1.5 } else { 0.1 }, 0.0))
            .collect();
        let to: Vec<State> = (0..4).map(|_| State::new(1.0, 0.0, 0.0)).collect();
        let spec = TimingSpec {
            method: TimingMethod::Exact,
            ..experiment2().timing
        };
        for e in [
            time_segment(&spec, 0, &from, &to, &limits).map(|s| s.duration),
            exact_segment_duration(0, &from, &to, &limits),
        ] {
            match e {
                Err(TimingError::Quintic(quintic::QuinticError::InfeasibleBoundary {
                    joint,
                    ..
                })) => assert_eq!(joint, 2),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn still_joint_is_feasible_at_zero() {
        let o = oracle(0.0);
        assert!(o.evaluate(&[0.0]).is_feasible());
        assert!(!oracle(0.1).evaluate(&[0.0]).is_feasible());
    }

    #[test]
    fn refinement_of_the_joint_oracle_ends_on_the_grid_optimum() {
        let o = oracle(0.8);
        let enc = cosine_ga::Encoding::paper();
        let exact = quintic::rest_to_rest::min_duration(0.8, &o.limits).expect("h");
        let grid_opt = enc.decode(enc.ceil_integer(exact));
        let max_calls = u64::from(enc.bits) + 1;
        for start in [grid_opt, grid_opt + 5.0 * enc.step(), enc.tf] {
            let r = cosine_ga::refine_on_grid(&o, &enc, start).expect("valid");
            assert!(
                (r.duration - grid_opt).abs() < 1e-12,
                "from {start}: {} vs {grid_opt}",
                r.duration
            );
            assert!(
                (1..=max_calls).contains(&r.oracle_calls),
                "{} calls",
                r.oracle_calls
            );
            assert!(o.evaluate(&[r.duration]).is_feasible());
            assert!(!o.evaluate(&[r.duration - enc.step()]).is_feasible());
        }
        // From the top of the grid every halving is needed: exactly bits + 1 calls.
        let r = cosine_ga::refine_on_grid(&o, &enc, enc.tf).expect("valid");
        assert_eq!(r.oracle_calls, max_calls);
        // A still joint goes to the bottom of the range.
        let still = cosine_ga::refine_on_grid(&oracle(0.0), &enc, 1.0).expect("valid");
        assert!(still.duration.abs() < 1e-12);
    }

    #[test]
    fn pair_seeds_differ() {
        let a = pair_seed(1, 0, 0);
        assert_ne!(a, pair_seed(1, 0, 1));
        assert_ne!(a, pair_seed(1, 1, 0));
        assert_ne!(a, pair_seed(2, 0, 0));
        assert_eq!(a, pair_seed(1, 0, 0));
    }
}
