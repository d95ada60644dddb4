//! Free knots ("optimal"): the interior knots move too, under a constraint over
//! configurations that this crate knows nothing behind.
//!
//! # The programme
//!
//! Same sequential convex programme as [`super::smooth`] (linearised limits with
//! correction rounds, trust region, uniform time scaling, exact-extrema certificate), with
//! the interior knot positions as further variables and two more kinds of rows:
//! - the constraint's clearance, linearised (value and gradient from the
//!   [`ConfigConstraint`]) at [`OptimalOptions::clearance_phases`] phases of every piece:
//!   `c(q(s)) + ∇c · Δq(s) >= margin`, one row per channel where the constraint is the
//!   smallest of several readings ([`ConfigConstraint::channels`]: a minimum linearised as
//!   one row sees only its smallest reading);
//! - the [`LinearCoupling`]s, kept exactly: they hold along the whole motion iff they hold
//!   for the knot positions, velocities and accelerations (every piece is linear in them and
//!   all joints share the duration), so `Σ c_j Δx_kj = 0` for each. They are solved for one
//!   joint each (Gauss-Jordan elimination, largest coefficient as pivot): the QP keeps only
//!   the other joints' knot variables and no equality rows; an eliminated knot velocity or
//!   acceleration keeps its limit as a row (on experiment 2, the tool's two couplings take
//!   a five-knot QP from 81 columns to 51, and the run's QPs from 228 rows on average to
//!   169; callgrind of `pickup
//!   plan` 8.48 G to 5.57 G instructions; totals over the motion study's 124 `optimal`
//!   plans 0.14 % lower, docs/BENCHMARKS.md "optimal, session 5").
//!
//! Time scaling does not change the path, so it keeps the clearance. A step is accepted
//! only when the scaled candidate meets the limits by the exact extrema, its clearance is
//! `>= margin` at [`OptimalOptions::check_samples`] samples of every piece, and the
//! caller's `certify` accepts the [`Spline`]: the sampled check is not a certificate, the
//! caller's verification is. When `certify` rejects a candidate that the sampled check
//! passed, the margin is tightened ([`OptimalOptions::margin_growth`]) for the rest of the
//! run.
//!
//! # Seeds and knots
//!
//! The first and the last waypoint must keep the couplings; an interior waypoint that
//! breaks one (a path planned without them, e.g. by a whole-arm joint-space search) is
//! first moved to the nearest point that keeps them (the start plus the null-space part of
//! its offset from the start; [`SplineReport::projected_waypoints`]), and "the waypoints"
//! below are the moved ones. A motion that holds the couplings can then be slower than
//! [`super::smooth`] through the original waypoints, which does not hold them.
//!
//! Every seed is certified like a step (limits, sampled clearance, `certify`):
//! 1. rest-to-rest through the waypoints (keeps every coupling; where it is not clear,
//!    the bent straight line (3.) is the only seed, and neither clearing is an error);
//! 2. the fixed-knot optimum of [`super::smooth`] through the waypoints, its knot velocities
//!    and accelerations projected onto the couplings' null space and time-scaled: a seed
//!    only where the bent line (3.) does not clear. At the end the fixed-knot optimum
//!    under the couplings ([`super::smooth_coupled`]; without couplings the same motion as
//!    this seed) is tried at the first clearance margin, so that the result is never
//!    slower than it wherever it clears the sampled check and passes `certify`, unless the
//!    result is already faster than any motion through the waypoints can be (each
//!    joint's travel along them, `Σ |Δq_j|`, takes at least its bang-bang time);
//! 3. the straight joint line from the first to the last waypoint (one rest-to-rest piece
//!    split at equal times), **bent** where it is not clear: each interior knot is pushed
//!    along the clearance gradient (projected onto the couplings) by the deficit of its
//!    pieces, at most [`MAX_BEND_ROUNDS`] rounds;
//! 4. a **coarse subset**: the best of 1-2 resampled at [`OptimalOptions::initial_knots`]
//!    interior knots (states of the motion at equal time fractions; the Hermite pieces
//!    between them follow it closely, not exactly);
//! 5. where neither 1. nor 3. clears: the **restoration** (module `restore`): 2. and 1.
//!    with their interior knots pushed out along the clearance gradient, at most
//!    [`MAX_RESTORE_ROUNDS`] rounds, for a seed at most [`OptimalOptions::restore_depth`]
//!    below the margin.
//!
//! On a **dense** path (more interior waypoints than [`OptimalOptions::max_knots`]) whose
//! rest-to-rest motion clears, seeds 1-2 go through a Douglas-Peucker-like subset of the
//! waypoints whose straight joint chords clear the margin (module `restore`), and the
//! fixed-knot optimum through all the waypoints is tried at the end as in 2.
//!
//! The programme runs from the faster coarse seed (3-4) with `initial_knots` interior knots
//! (on experiment 3 and the arm study's scenes where both cleared, the faster start also
//! ended its stage ahead; running both cost a third of the subproblems); then, while it
//! pays (a relative gain of at least [`OptimalOptions::knot_gain`]) and
//! [`OptimalOptions::max_knots`] allows, it splits the
//! [`OptimalOptions::knots_per_stage`] longest pieces at their middles (exactly: a quintic
//! split at an interior time is the two quintics of its states there) and runs again. The
//! result is the fastest certified motion seen (the last stage's too, when it gained less
//! than `knot_gain`), so never slower than any seed. A stage stops when a subproblem
//! predicts less than [`OptimalOptions::stage_tolerance`] from inside its trust region,
//! when its total gained
//! less than [`OptimalOptions::stall_tolerance`] over the last
//! [`OptimalOptions::stall_iterations`] subproblems (on experiment 2 the 3-knot stage
//! otherwise crawls 130 subproblems at a relative 1e-6 each), and a stage that more knots
//! can follow stops when its trust radius falls below
//! [`OptimalOptions::stage_trust_radius`]. Bounded by
//! [`OptimalOptions::max_total_iterations`] subproblems and the optional
//! [`OptimalOptions::max_wall_time`]; deterministic without the latter.

use super::subproblem::{self, FreeKnots};
use super::{
    Iterate, SeedKind, SolveCounts, Spline, SplineOptions, SplineReport, StopReason, build,
    distinct_knots, rest_seed,
};
use crate::{Limits, QuinticError};
use std::time::{Duration, Instant};

mod restore;
pub use restore::MAX_RESTORE_ROUNDS;

/// Relative step of the default central-difference gradient of [`ConfigConstraint`]
/// (times `max(1, |q_j|)`).
pub const GRADIENT_STEP: f64 = 1e-6;

/// A constraint over joint configurations: feasible where `clearance(q) >= 0`.
///
/// Implemented by the caller (for example with the arm's geometry and the obstacles); this
/// crate only evaluates it.
pub trait ConfigConstraint {
    /// Number of joints of a configuration.
    fn dof(&self) -> usize;

    /// The clearance at `q` (rad), `>= 0` where feasible, in any unit.
    fn clearance(&self, q: &[f64]) -> f64;

    /// The gradient of [`ConfigConstraint::clearance`] at `q`, written to `out` (one entry
    /// per joint). The default is a central difference with step
    /// `GRADIENT_STEP * max(1, |q_j|)`.
    fn gradient(&self, q: &[f64], out: &mut [f64]) {
        let mut x = q.to_vec();
        for (j, o) in out.iter_mut().enumerate() {
            let step = GRADIENT_STEP * q[j].abs().max(1.0);
            x[j] = q[j] + step;
            let up = self.clearance(&x);
            x[j] = q[j] - step;
            let down = self.clearance(&x);
            x[j] = q[j];
            *o = (up - down) / (2.0 * step);
        }
    }

    /// How many readings the clearance is the smallest of, each linearised on its own in
    /// the subproblems (so that one does not hide another where it is the smaller); default
    /// 1, the clearance itself.
    fn channels(&self) -> usize {
        1
    }

    /// Reading `channel` (`< channels()`) at `q`, in the clearance's unit; the clearance is
    /// the smallest of them. Default: the clearance.
    fn channel_clearance(&self, channel: usize, q: &[f64]) -> f64 {
        let _ = channel;
        self.clearance(q)
    }

    /// The gradient of reading `channel` at `q` into `out`. Default: the clearance's.
    fn channel_gradient(&self, channel: usize, q: &[f64], out: &mut [f64]) {
        let _ = channel;
        self.gradient(q, out);
    }
}

/// A linear equality between joints, `Σ coefficients[j] q_j = offset` (e.g. the paper's
/// tool held vertical: `theta2 + theta3 + theta4 = 0`, `theta5 - theta1 = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearCoupling {
    /// One coefficient per joint.
    pub coefficients: Vec<f64>,
    /// The right-hand side (rad).
    pub offset: f64,
}

impl LinearCoupling {
    /// A coupling from its coefficients and offset.
    ///
    /// # Errors
    /// [`QuinticError::NonFinite`] for a non-finite coefficient or offset.
    pub fn new(coefficients: Vec<f64>, offset: f64) -> Result<LinearCoupling, QuinticError> {
        for (j, &c) in coefficients.iter().enumerate() {
            crate::error::check_finite(|| format!("coupling.coefficients[{j}]"), c)?;
        }
        crate::error::check_finite(|| "coupling.offset".to_string(), offset)?;
        Ok(LinearCoupling {
            coefficients,
            offset,
        })
    }

    /// `Σ coefficients[j] q_j - offset` (rad).
    #[must_use]
    pub fn residual(&self, q: &[f64]) -> f64 {
        self.coefficients
            .iter()
            .zip(q)
            .map(|(c, x)| c * x)
            .sum::<f64>()
            - self.offset
    }
}

/// `x` (one value per joint: velocities, accelerations or a position offset) moved by the
/// least change (Euclidean) that makes every coupling's homogeneous part vanish,
/// `Σ coefficients[j] x_j = 0`: its projection onto the null space of the coefficient rows
/// (an orthonormal basis of their span by Gram-Schmidt; a row that depends on the ones
/// before it adds nothing). A joint whose coefficient is 0 in every coupling is left as it
/// is. [`crate::smooth_coupled`] and [`optimal`] project their seeds' knot states so.
pub fn project_onto_couplings(x: &mut [f64], couplings: &[LinearCoupling]) {
    NullSpace::new(couplings).project(x);
}

/// Options of [`optimal`]. `Default` gives the values documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimalOptions {
    /// The options of each stage's programme (see [`SplineOptions`]) and of the fixed-knot
    /// seed ([`super::smooth`]); its `max_iterations` bounds one stage, its `max_wall_time`
    /// is not used (see [`OptimalOptions::max_wall_time`]), and its `tolerance` stops only
    /// the fixed-knot seed (the stages stop on [`OptimalOptions::stage_tolerance`]).
    pub spline: SplineOptions,
    /// Interior phases per piece where the clearance is linearised (>= 1); default 8.
    pub clearance_phases: usize,
    /// Samples per piece of the clearance check of every candidate (>= 1); default 64.
    pub check_samples: usize,
    /// Largest |coupling residual| accepted at a waypoint (rad, >= 0); default 1e-9.
    pub coupling_tolerance: f64,
    /// Clearance asked of every accepted step, at the linearisation phases and the check
    /// samples (>= 0, units of the clearance); default 0. A caller whose certificate needs
    /// a margin between samples (e.g. a Lipschitz bound) sets it here so that the
    /// optimiser does not push the motion into steps that `certify` rejects.
    pub clearance_margin: f64,
    /// Factor (>= 1) by which the margin grows each time `certify` rejects a candidate the
    /// sampled check passed; default 2.
    pub margin_growth: f64,
    /// Interior knots of the coarse seeds (>= 1); default 3.
    pub initial_knots: usize,
    /// Most interior knots the knot insertion goes to (>= `initial_knots`); default 9.
    pub max_knots: usize,
    /// Pieces split per insertion stage (>= 1); default 2.
    pub knots_per_stage: usize,
    /// Least relative gain of the total time for which knot insertion goes on (in
    /// [0, 1)); default 2e-3.
    pub knot_gain: f64,
    /// A stage stops ([`StopReason::Converged`]) when a subproblem's first QP predicts a
    /// relative decrease of the total time below this, its step inside the trust region (in
    /// [0, 1)); default 1e-7. It takes the place of [`SplineOptions::tolerance`] in the
    /// stages; the fixed-knot seed, [`super::smooth`], stops on the latter (over the motion
    /// study the free-knot stages lost 0.4-0.7 % of their totals at its 1e-3).
    pub stage_tolerance: f64,
    /// A stage stops ([`StopReason::Stalled`]) when its total decreased by less than this
    /// relative amount over the last [`OptimalOptions::stall_iterations`] subproblems (in
    /// [0, 1); 0 never stops on a stall); default 1e-4.
    pub stall_tolerance: f64,
    /// The window of [`OptimalOptions::stall_tolerance`], in subproblems (>= 1); default 3.
    /// Over the motion study's `optimal` plans (session 16, clarabel asked for 1e-5 in the
    /// free-knot QPs), 3 instead of 6 takes 7 % fewer QPs for summed totals within 0.03 %
    /// (docs/BENCHMARKS.md, session 16).
    pub stall_iterations: usize,
    /// A stage that knot insertion can still follow (at most
    /// [`OptimalOptions::max_knots`] `- knots_per_stage` interior knots) stops when its trust
    /// radius falls below this (the relative units of
    /// [`SplineOptions::initial_trust_radius`]; in [0, `initial_trust_radius`), 0 never):
    /// a collapsed trust region there means the knots, not the model, hold the progress back,
    /// and the next stage's extra knots move on at larger steps. Where no stage follows
    /// after all (the next one gained less than [`OptimalOptions::knot_gain`], or the
    /// knots could not be split), the stage the result came from resumes without the rule.
    /// Default 0.01: on
    /// experiment 2 the 3-knot stage otherwise crawls from 2.55 s to 2.39 s over 70
    /// subproblems at radii of 0.004-0.016 (125 subproblems in all, 2.2514 s; with the
    /// rule 71, 2.2398 s); over the motion study's 124 `optimal` plans the totals sum to
    /// 0.02 % less (0.03 instead of 0.01 loses 0.35 %; docs/BENCHMARKS.md "optimal,
    /// session 5").
    pub stage_trust_radius: f64,
    /// Bound on subproblems over all seeds and stages (>= 1); default 600.
    pub max_total_iterations: usize,
    /// Optional wall-clock budget of the whole optimisation (the result then depends on the
    /// machine's speed); default `None` (deterministic).
    pub max_wall_time: Option<Duration>,
    /// How far below the margin (units of the clearance, >= 0, may be infinite) a seed's
    /// sampled clearance may lie for the feasibility restoration to push it out (module
    /// `restore`); 0 restores only seeds at the margin already; default infinite.
    pub restore_depth: f64,
}

impl Default for OptimalOptions {
    fn default() -> Self {
        OptimalOptions {
            spline: SplineOptions::default(),
            clearance_phases: 8,
            check_samples: 64,
            coupling_tolerance: 1e-9,
            clearance_margin: 0.0,
            margin_growth: 2.0,
            initial_knots: 3,
            max_knots: 9,
            knots_per_stage: 2,
            knot_gain: 2e-3,
            stage_tolerance: 1e-7,
            stall_tolerance: 1e-4,
            stall_iterations: 3,
            stage_trust_radius: 0.01,
            max_total_iterations: 600,
            max_wall_time: None,
            restore_depth: f64::INFINITY,
        }
    }
}

/// Largest accepted [`OptimalOptions::clearance_phases`] and
/// [`OptimalOptions::check_samples`].
pub const MAX_CLEARANCE_SAMPLES: usize = 10_000;

/// Largest accepted [`OptimalOptions::max_knots`].
pub const MAX_FREE_KNOTS: usize = 1000;

/// Rounds of the bending of the straight-line seed.
pub const MAX_BEND_ROUNDS: usize = 40;

/// Each bending round pushes a knot by its deficit times this (over-relaxation, so that
/// the bent line clears the margin rather than touching it).
const BEND_OVERSHOOT: f64 = 1.5;

/// The linearised clearance rows ask for this times the margin that the sampled check of a
/// candidate asks for: room for the clearance between the linearisation phases.
const ROW_MARGIN_FACTOR: f64 = 2.0;

/// Times one stage's programme runs again from its latest certified step after the caller
/// refused its last one.
pub const MAX_CERTIFY_RETRIES: usize = 3;

/// Most local minima of the sampled clearance per piece added as linearisation phases.
pub const MAX_MINIMA_PER_PIECE: usize = 4;

/// Smallest unit of a knot move, as a fraction of what the joint travels in a mean piece
/// at its velocity limit.
const MIN_POSITION_SCALE: f64 = 0.01;

/// Squared norms below this (of a projected gradient, of a coupling row) count as zero.
const TINY_NORM2: f64 = 1e-24;

impl OptimalOptions {
    /// Checks every option is in range.
    ///
    /// # Errors
    /// [`QuinticError::InvalidOption`] naming the first bad option.
    pub fn validate(&self) -> Result<(), QuinticError> {
        self.spline.validate()?;
        let bad = |field, value: usize, requirement| QuinticError::InvalidOption {
            field,
            value: value as f64,
            requirement,
        };
        let samples = "in [1, MAX_CLEARANCE_SAMPLES (10000)]";
        if !(1..=MAX_CLEARANCE_SAMPLES).contains(&self.clearance_phases) {
            return Err(bad("clearance_phases", self.clearance_phases, samples));
        }
        if !(1..=MAX_CLEARANCE_SAMPLES).contains(&self.check_samples) {
            return Err(bad("check_samples", self.check_samples, samples));
        }
        if !(1..=MAX_FREE_KNOTS).contains(&self.initial_knots) {
            return Err(bad(
                "initial_knots",
                self.initial_knots,
                "in [1, MAX_FREE_KNOTS (1000)]",
            ));
        }
        if !(self.initial_knots..=MAX_FREE_KNOTS).contains(&self.max_knots) {
            return Err(bad(
                "max_knots",
                self.max_knots,
                "in [initial_knots, MAX_FREE_KNOTS (1000)]",
            ));
        }
        if !(1..=MAX_FREE_KNOTS).contains(&self.knots_per_stage) {
            return Err(bad(
                "knots_per_stage",
                self.knots_per_stage,
                "in [1, MAX_FREE_KNOTS (1000)]",
            ));
        }
        if self.max_total_iterations == 0 {
            return Err(bad("max_total_iterations", 0, ">= 1"));
        }
        if self.stall_iterations == 0 {
            return Err(bad("stall_iterations", 0, ">= 1"));
        }
        for (field, value, ok, requirement) in [
            (
                "clearance_margin",
                self.clearance_margin,
                self.clearance_margin >= 0.0 && self.clearance_margin.is_finite(),
                "finite and >= 0",
            ),
            (
                "coupling_tolerance",
                self.coupling_tolerance,
                self.coupling_tolerance >= 0.0 && self.coupling_tolerance.is_finite(),
                "finite and >= 0",
            ),
            (
                "margin_growth",
                self.margin_growth,
                self.margin_growth >= 1.0 && self.margin_growth.is_finite(),
                "finite and >= 1",
            ),
            (
                "knot_gain",
                self.knot_gain,
                (0.0..1.0).contains(&self.knot_gain),
                "in [0, 1)",
            ),
            (
                "stage_tolerance",
                self.stage_tolerance,
                (0.0..1.0).contains(&self.stage_tolerance),
                "in [0, 1)",
            ),
            (
                "stall_tolerance",
                self.stall_tolerance,
                (0.0..1.0).contains(&self.stall_tolerance),
                "in [0, 1)",
            ),
            (
                "restore_depth",
                self.restore_depth,
                self.restore_depth >= 0.0,
                ">= 0 (may be infinite)",
            ),
            (
                "stage_trust_radius",
                self.stage_trust_radius,
                self.stage_trust_radius >= 0.0
                    && self.stage_trust_radius < self.spline.initial_trust_radius,
                "in [0, spline.initial_trust_radius)",
            ),
        ] {
            if !ok {
                return Err(QuinticError::InvalidOption {
                    field,
                    value,
                    requirement,
                });
            }
        }
        Ok(())
    }
}

/// The smallest sampled clearance of `it` and when (s from the start).
fn sampled_clearance(
    it: &Iterate,
    constraint: &dyn ConfigConstraint,
    samples: usize,
) -> Result<(f64, f64), QuinticError> {
    let worst = piece_clearances(it, constraint, samples)?;
    let mut start = 0.0;
    let mut out = (f64::INFINITY, 0.0);
    for (i, &(c, t)) in worst.iter().enumerate() {
        if c < out.0 {
            out = (c, start + t);
        }
        start += it.h[i];
    }
    Ok(out)
}

/// Per piece, the smallest sampled clearance (NaN counts as `-inf`) and when (s from the
/// piece's start).
fn piece_clearances(
    it: &Iterate,
    constraint: &dyn ConfigConstraint,
    samples: usize,
) -> Result<Vec<(f64, f64)>, QuinticError> {
    Ok(profile(it, constraint, samples)?
        .iter()
        .zip(&it.h)
        .map(|(values, &h)| {
            values
                .iter()
                .enumerate()
                .fold((f64::INFINITY, 0.0), |w, (k, &c)| {
                    if c < w.0 {
                        (c, h * k as f64 / samples as f64)
                    } else {
                        w
                    }
                })
        })
        .collect())
}

/// Per piece, the clearance at `samples + 1` equally spaced phases (NaN as `-inf`).
fn profile(
    it: &Iterate,
    constraint: &dyn ConfigConstraint,
    samples: usize,
) -> Result<Vec<Vec<f64>>, QuinticError> {
    let dof = it.dof;
    let mut q = vec![0.0; dof];
    (0..it.h.len())
        .map(|i| {
            let pieces: Vec<_> = (0..dof)
                .map(|j| it.quintic(i, j))
                .collect::<Result<_, _>>()?;
            Ok((0..=samples)
                .map(|k| {
                    let t = it.h[i] * k as f64 / samples as f64;
                    for (qj, piece) in q.iter_mut().zip(&pieces) {
                        *qj = piece.position(t);
                    }
                    let c = constraint.clearance(&q);
                    if c.is_nan() { f64::NEG_INFINITY } else { c }
                })
                .collect())
        })
        .collect()
}

/// Per piece of a [`profile`], the phases of its local minima (at most
/// [`MAX_MINIMA_PER_PIECE`], lowest first): the linearisation there holds the dips between
/// the fixed phases.
fn minima_of(profile: &[Vec<f64>]) -> Vec<Vec<f64>> {
    profile
        .iter()
        .map(|values| {
            let samples = values.len().saturating_sub(1);
            let mut minima: Vec<(f64, f64)> = (1..samples)
                .filter(|&k| values[k] <= values[k - 1] && values[k] < values[k + 1])
                .map(|k| (values[k], k as f64 / samples as f64))
                .collect();
            minima.sort_by(|a, b| a.0.total_cmp(&b.0));
            minima
                .into_iter()
                .take(MAX_MINIMA_PER_PIECE)
                .map(|m| m.1)
                .collect()
        })
        .collect()
}

/// A lower bound (s) of every motion through `waypoints` in order, at rest at both ends,
/// under `limits`: the slowest joint's sum, over the monotone runs of its waypoint values,
/// of the bang-bang time of the run's travel.
///
/// Why it bounds: split joint `j`'s waypoint values `x_0, ..., x_n` at their turning
/// points into runs (maximal monotone stretches; equal neighbours belong to either). Where
/// the values rise to a turning point `x_k` and fall after it, the motion's position on
/// the time interval from the previous run's extremum to the pass through the next
/// turning point has an interior maximum of at least `x_k`, where its velocity is zero
/// (likewise for a fall and a minimum). So the motion splits into consecutive intervals,
/// each from rest to rest (in velocity) covering at least its run's travel, and each
/// needs at least the bang-bang time of that travel under `vmax` and `amax`. Without a
/// turning point this is the bang-bang time of the net travel. The jerk limit is left
/// out: at an interior turning point the acceleration is not zero, so the jerk-limited
/// rest-to-rest time would not bound there.
/// 0 where a bound cannot be formed (so that nothing is skipped on it).
fn through_waypoints_bound(waypoints: &[Vec<f64>], limits: &[Limits]) -> f64 {
    limits
        .iter()
        .enumerate()
        .map(|(j, l)| {
            let mut total = 0.0;
            // The current run's travel and whether it rises (`None` before the first move).
            let (mut run, mut rising) = (0.0, None::<bool>);
            for w in waypoints.windows(2) {
                let d = w[1][j] - w[0][j];
                if !(d.abs() > 0.0 && d.is_finite()) {
                    continue;
                }
                let up = d > 0.0;
                if rising.is_some_and(|r| r != up) {
                    total += crate::rest_to_rest::bang_bang_time(run, l).unwrap_or(0.0);
                    run = 0.0;
                }
                rising = Some(up);
                run += d.abs();
            }
            total + crate::rest_to_rest::bang_bang_time(run, l).unwrap_or(0.0)
        })
        .fold(0.0, f64::max)
}

/// The spline of an iterate whose knots may have moved (the knots are its waypoints).
fn spline_of(
    it: &Iterate,
    limits: &[Limits],
    report: SplineReport,
    counts: SolveCounts,
) -> Result<Spline, QuinticError> {
    let points: Vec<Vec<f64>> = it.p.chunks(it.dof).map(<[f64]>::to_vec).collect();
    let map: Vec<usize> = (0..points.len()).collect();
    build(&points, &points, &map, it, limits, report).map(|spline| Spline { counts, ..spline })
}

/// Projects vectors onto the null space of the couplings' coefficient rows.
pub(super) struct NullSpace {
    /// Orthonormal basis of the rows' span (Gram-Schmidt).
    basis: Vec<Vec<f64>>,
}

impl NullSpace {
    pub(super) fn new(couplings: &[LinearCoupling]) -> NullSpace {
        let mut basis: Vec<Vec<f64>> = Vec::new();
        for c in couplings {
            let mut r = c.coefficients.clone();
            for b in &basis {
                let d: f64 = r.iter().zip(b).map(|(x, y)| x * y).sum();
                r.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            let n2: f64 = r.iter().map(|x| x * x).sum();
            if n2 > TINY_NORM2 {
                let n = n2.sqrt();
                r.iter_mut().for_each(|x| *x /= n);
                basis.push(r);
            }
        }
        NullSpace { basis }
    }

    pub(super) fn project(&self, x: &mut [f64]) {
        for b in &self.basis {
            let d: f64 = x.iter().zip(b).map(|(u, v)| u * v).sum();
            x.iter_mut().zip(b).for_each(|(u, v)| *u -= d * v);
        }
    }
}

/// `distinct` (the distinct waypoints, whose ends keep the couplings) with every interior
/// waypoint that breaks a coupling by more than `tolerance` moved onto the couplings: the
/// start plus the null-space part of the waypoint's offset from it (the nearest point of
/// the couplings' affine set, which the start lies in). The interior waypoints are a seed,
/// not a constraint; a path planned without the couplings (e.g. a whole-arm joint-space
/// search) still seeds the optimisation this way. Returns the waypoints, distinct again,
/// and how many moved.
fn onto_couplings(
    distinct: Vec<Vec<f64>>,
    limits: &[Limits],
    couplings: &[LinearCoupling],
    tolerance: f64,
) -> Result<(Vec<Vec<f64>>, usize), QuinticError> {
    let last = distinct.len() - 1;
    let breaking: Vec<usize> = (1..last)
        .filter(|&k| {
            couplings
                .iter()
                .any(|c| c.residual(&distinct[k]).abs() > tolerance)
        })
        .collect();
    if breaking.is_empty() {
        return Ok((distinct, 0));
    }
    let null = NullSpace::new(couplings);
    let mut points = distinct;
    let start = points[0].clone();
    for &k in &breaking {
        let mut offset: Vec<f64> = points[k].iter().zip(&start).map(|(x, s)| x - s).collect();
        null.project(&mut offset);
        points[k] = start.iter().zip(&offset).map(|(s, d)| s + d).collect();
    }
    let (points, _) = distinct_knots(&points, limits)?;
    Ok((points, breaking.len()))
}

/// The state (position, velocity, acceleration per joint) of `it` at time `t` (s).
fn state_at(it: &Iterate, t: f64) -> Result<[Vec<f64>; 3], QuinticError> {
    let m = it.h.len();
    let mut start = 0.0;
    let mut i = 0;
    while i + 1 < m && start + it.h[i] <= t {
        start += it.h[i];
        i += 1;
    }
    let local = (t - start).clamp(0.0, it.h[i]);
    let mut out = [
        Vec::with_capacity(it.dof),
        Vec::with_capacity(it.dof),
        Vec::with_capacity(it.dof),
    ];
    for j in 0..it.dof {
        let s = it.quintic(i, j)?.state(local);
        out[0].push(s.position);
        out[1].push(s.velocity);
        out[2].push(s.acceleration);
    }
    Ok(out)
}

/// An iterate through the states of `it` at `times` (interior, increasing), with its ends.
fn resampled(it: &Iterate, times: &[f64]) -> Result<Iterate, QuinticError> {
    let dof = it.dof;
    let total = it.total();
    let m = times.len() + 1;
    let mut p = it.p[..dof].to_vec();
    let mut v = it.v[..dof].to_vec();
    let mut a = it.a[..dof].to_vec();
    for &t in times {
        let [pos, vel, acc] = state_at(it, t)?;
        p.extend(pos);
        v.extend(vel);
        a.extend(acc);
    }
    let last = it.h.len() * dof;
    p.extend_from_slice(&it.p[last..]);
    v.extend_from_slice(&it.v[last..]);
    a.extend_from_slice(&it.a[last..]);
    let mut knots = vec![0.0];
    knots.extend_from_slice(times);
    knots.push(total);
    let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
    let mut out = Iterate {
        dof,
        p,
        displacement: vec![0.0; m * dof],
        h,
        v,
        a,
    };
    out.refresh_displacements();
    Ok(out)
}

/// `it` with its `count` longest pieces split at their middles (the same motion).
fn split_longest(it: &Iterate, count: usize) -> Result<Iterate, QuinticError> {
    let mut order: Vec<usize> = (0..it.h.len()).collect();
    order.sort_by(|&x, &y| it.h[y].total_cmp(&it.h[x]).then(x.cmp(&y)));
    let mut chosen: Vec<usize> = order.into_iter().take(count).collect();
    chosen.sort_unstable();
    let mut times = Vec::with_capacity(it.h.len() - 1 + chosen.len());
    let mut start = 0.0;
    for i in 0..it.h.len() {
        if chosen.binary_search(&i).is_ok() {
            times.push(start + 0.5 * it.h[i]);
        }
        start += it.h[i];
        if i + 1 < it.h.len() {
            times.push(start);
        }
    }
    resampled(it, &times)
}

/// Which fixed-knot optimum [`Run::fixed_knot_seed`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FixedKnots {
    /// [`super::smooth`] without the couplings, its knot states then projected onto them:
    /// a slower motion than `Held` where a coupled joint has other limits than its partner
    /// (experiment 2: 3.7461 s against 3.4090 s), but the better start (session 18: from
    /// `Held` experiment 2's `optimal` ends at 2.2867 s instead of 2.2344 s in 561 ms
    /// instead of 394 ms, the motion study's sum +0.21 %). The seed.
    Projected,
    /// [`super::smooth_coupled`] under the couplings (the pipeline's `motion = "smooth"`):
    /// tried at the end, so that the result is never slower than it where it passes the
    /// sampled check and `certify`.
    Held,
}

/// What one run of [`optimal`] carries from stage to stage.
struct Run<'a, 'c> {
    limits: &'a [Limits],
    constraint: &'a dyn ConfigConstraint,
    couplings: &'a [LinearCoupling],
    options: &'a OptimalOptions,
    certify: &'c mut dyn FnMut(&Spline) -> bool,
    /// The clearance asked of every accepted step (grows when `certify` rejects).
    margin: f64,
    deadline: Option<Instant>,
    report: SplineReport,
    /// The convex subproblems' work so far (the `smooth` seed's included).
    counts: SolveCounts,
    /// Whether [`OptimalOptions::stage_trust_radius`] may end a stage.
    stage_rule: bool,
    /// Whether the last [`Run::steps`] ended on that rule.
    cut: bool,
}

impl Run<'_, '_> {
    fn out_of_time(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Time-scales `it` to its limits and keeps it when its sampled clearance clears the
    /// margin (provisional: not certified by the caller yet).
    fn sampled(&self, it: &Iterate) -> Option<Iterate> {
        let next = it.certified(self.limits)?;
        self.clear_profile(&next)?;
        Some(next)
    }

    /// `next` (already time-scaled and certified) when its sampled clearance clears the
    /// margin, with the local minima of that clearance ([`minima_of`]) for the next
    /// subproblem.
    fn clear_with_minima(&self, next: Iterate) -> Option<(Iterate, Vec<Vec<f64>>)> {
        let values = self.clear_profile(&next)?;
        Some((next, minima_of(&values)))
    }

    /// The sampled clearance [`profile`] of `it` when its least value clears the margin.
    fn clear_profile(&self, it: &Iterate) -> Option<Vec<Vec<f64>>> {
        let values = profile(it, self.constraint, self.options.check_samples).ok()?;
        let c = values
            .iter()
            .flatten()
            .fold(f64::INFINITY, |m, &c| m.min(c));
        (c >= self.margin).then_some(values)
    }

    /// Whether the caller's `certify` accepts `it` (tightening the margin when not).
    fn certifies(&mut self, it: &Iterate) -> bool {
        let ok =
            spline_of(it, self.limits, self.report, self.counts).is_ok_and(|s| (self.certify)(&s));
        if !ok {
            self.margin *= self.options.margin_growth;
        }
        ok
    }

    /// [`Run::sampled`], then [`Run::certifies`].
    fn accept(&mut self, it: &Iterate) -> Option<Iterate> {
        let next = self.sampled(it)?;
        self.certifies(&next).then_some(next)
    }

    /// The fixed-knot optimum through `distinct` (more than two waypoints) as `kind` says,
    /// its knot velocities and accelerations projected onto the couplings (positions keep
    /// them already), on the pieces of `rest`, accepted like a step.
    fn fixed_knot_seed(
        &mut self,
        distinct: &[Vec<f64>],
        rest: &Iterate,
        kind: FixedKnots,
    ) -> Option<Iterate> {
        let seed = self.fixed_knot_candidate(distinct, rest, kind)?;
        self.accept(&seed)
    }

    /// [`Run::fixed_knot_seed`] before its acceptance (couplings checked).
    fn fixed_knot_candidate(
        &mut self,
        distinct: &[Vec<f64>],
        rest: &Iterate,
        kind: FixedKnots,
    ) -> Option<Iterate> {
        if distinct.len() <= 2 {
            return None;
        }
        let spline = &self.options.spline;
        let fixed = match kind {
            FixedKnots::Projected => super::smooth(distinct, self.limits, spline),
            // Where `smooth_coupled` fails (for example, waypoints that keep a coupling only
            // to more than `SMOOTH_COUPLING_TOLERANCE`, under a `coupling_tolerance` above
            // it), the uncoupled optimum, projected.
            FixedKnots::Held => {
                super::smooth_coupled(distinct, self.limits, self.couplings, spline)
                    .or_else(|_| super::smooth(distinct, self.limits, spline))
            }
        }
        .ok()?;
        let work = fixed.counts();
        self.counts.qp_solves += work.qp_solves;
        self.counts.interior_point_iterations += work.interior_point_iterations;
        self.counts.rows += work.rows;
        let null = NullSpace::new(self.couplings);
        let mut seed = rest.clone();
        seed.h = fixed
            .trajectory()
            .segments()
            .iter()
            .map(|s| s.duration())
            .collect();
        seed.v = fixed.velocities().iter().flatten().copied().collect();
        seed.a = fixed.accelerations().iter().flatten().copied().collect();
        seed.v.chunks_mut(rest.dof).for_each(|x| null.project(x));
        seed.a.chunks_mut(rest.dof).for_each(|x| null.project(x));
        self.keeps_couplings(&seed).then_some(seed)
    }

    /// The couplings' residual of every knot of `it` within the tolerance (positions with
    /// their offsets, velocities and accelerations homogeneous)?
    fn keeps_couplings(&self, it: &Iterate) -> bool {
        let tol = self.options.coupling_tolerance;
        self.couplings.iter().all(|c| {
            let homogeneous = |x: &[f64]| {
                c.coefficients
                    .iter()
                    .zip(x)
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    .abs()
                    <= tol
            };
            it.p.chunks(it.dof).all(|x| c.residual(x).abs() <= tol)
                && it.v.chunks(it.dof).all(homogeneous)
                && it.a.chunks(it.dof).all(homogeneous)
        })
    }

    /// One round of knot moves toward `target` clearance (the bent line and the
    /// feasibility restoration): each interior knot of `it` moves for the worse of its two
    /// pieces (`worst`: per piece its least sampled clearance and that sample's time), along
    /// the constraint's gradient at that sample projected onto the couplings (`null`), by
    /// `BEND_OVERSHOOT` times the deficit over the gradient's squared norm. `grad` is
    /// scratch of one entry per joint. `None` when a position cannot be evaluated.
    fn clearance_moves(
        &self,
        it: &Iterate,
        worst: &[(f64, f64)],
        null: &NullSpace,
        target: f64,
        grad: &mut [f64],
    ) -> Option<Vec<f64>> {
        let dof = it.dof;
        let mut moves = vec![0.0; it.p.len()];
        for k in 1..it.h.len() {
            let (i, (c, t)) = [(k - 1, worst[k - 1]), (k, worst[k])]
                .into_iter()
                .min_by(|a, b| a.1.0.total_cmp(&b.1.0))?;
            if c >= target || !c.is_finite() {
                continue;
            }
            let q: Vec<f64> = (0..dof)
                .map(|j| it.quintic(i, j).map(|p| p.position(t)))
                .collect::<Result<_, _>>()
                .ok()?;
            self.constraint.gradient(&q, grad);
            null.project(grad);
            let n2: f64 = grad.iter().map(|g| g * g).sum();
            if !(n2 > TINY_NORM2 && n2.is_finite()) {
                continue;
            }
            let step = BEND_OVERSHOOT * (target - c) / n2;
            for j in 0..dof {
                moves[k * dof + j] += step * grad[j];
            }
        }
        Some(moves)
    }

    /// The straight joint line from the first to the last knot of `rest` with `knots`
    /// interior knots, bent clear of the constraint (see the module docs).
    fn bent_line(&self, rest: &Iterate, knots: usize) -> Option<Iterate> {
        let dof = rest.dof;
        let last = rest.h.len() * dof;
        let ends = [rest.p[..dof].to_vec(), rest.p[last..].to_vec()];
        let line = rest_seed(&ends, self.limits).ok()?.0;
        let h = line.total() / (knots + 1) as f64;
        let times: Vec<f64> = (1..=knots).map(|k| h * k as f64).collect();
        let mut it = resampled(&line, &times).ok()?;
        let null = NullSpace::new(self.couplings);
        let samples = self.options.check_samples;
        let target = self.margin.max(f64::MIN_POSITIVE);
        let mut grad = vec![0.0; dof];
        for _ in 0..MAX_BEND_ROUNDS {
            let worst = piece_clearances(&it, self.constraint, samples).ok()?;
            if worst.iter().all(|&(c, _)| c >= target) {
                return Some(it);
            }
            let moves = self.clearance_moves(&it, &worst, &null, target, &mut grad)?;
            it.p.iter_mut().zip(&moves).for_each(|(p, d)| *p += d);
            it.refresh_displacements();
            it = it.certified(self.limits)?;
        }
        None
    }

    /// The sequential convex programme from the certified `start`: its steps are kept on
    /// the sampled check ([`Run::sampled`]); at the end the caller certifies the last one
    /// and, if it refuses, earlier ones (the last but 1, 2, 4, ... back to `start`), the
    /// margin tightened; from the latest certified one the programme runs again with the
    /// tighter margin, at most [`MAX_CERTIFY_RETRIES`] times. The certified result.
    fn descend(&mut self, start: Iterate) -> Iterate {
        let mut certified = start;
        for _ in 0..=MAX_CERTIFY_RETRIES {
            let budget = self.iterations_left();
            let history = self.steps(certified.clone(), budget);
            let Some(last) = history.len().checked_sub(1) else {
                return certified;
            };
            let mut back = 0;
            loop {
                let index = last.saturating_sub(back);
                if self.certifies(&history[index]) {
                    certified = history[index].clone();
                    if index == last {
                        return certified;
                    }
                    break;
                }
                if index == 0 {
                    break;
                }
                back = (2 * back).max(1);
            }
            if self.iterations_left() == 0 || self.out_of_time() {
                break;
            }
        }
        certified
    }

    /// The programme's accepted steps from `current` (certified by the sampled check and
    /// the exact extrema only), at most `budget` subproblems, in order.
    fn steps(&mut self, mut current: Iterate, budget: usize) -> Vec<Iterate> {
        let mut history = Vec::new();
        let (m, dof) = (current.h.len(), current.dof);
        if m == 1 {
            return history;
        }
        let opts = SplineOptions {
            tolerance: self.options.stage_tolerance,
            ..self.options.spline
        };
        let layout = subproblem::Layout {
            m,
            dof,
            free_positions: true,
        };
        let total = current.total();
        let phases: Vec<f64> = (0..=self.options.clearance_phases + 1)
            .map(|k| k as f64 / (self.options.clearance_phases + 1) as f64)
            .collect();
        // The unit of a knot move: the joint's mean displacement per piece (or, for a joint
        // that does not move, what it could travel in a mean piece at MIN_POSITION_SCALE of
        // its velocity limit).
        let position_scale: Vec<f64> = self
            .limits
            .iter()
            .enumerate()
            .map(|(j, l)| {
                let mean = (0..m)
                    .map(|i| current.displacement[i * dof + j].abs())
                    .sum::<f64>()
                    / m as f64;
                mean.max(MIN_POSITION_SCALE * l.velocity * total / m as f64)
            })
            .collect();
        let mut minima = profile(&current, self.constraint, self.options.check_samples)
            .map(|values| minima_of(&values))
            .unwrap_or_default();
        let mut rho = opts.initial_trust_radius;
        let mut totals = vec![current.total()];
        let (window, gain) = (self.options.stall_iterations, self.options.stall_tolerance);
        for _ in 0..budget.min(opts.max_iterations) {
            if let Some(&before) = totals
                .len()
                .checked_sub(window + 1)
                .and_then(|k| totals.get(k))
                && before - current.total() < gain * before
            {
                self.report.stop = StopReason::Stalled;
                break;
            }
            if self.out_of_time() {
                self.report.stop = StopReason::WallTimeLimit;
                break;
            }
            if rho < opts.min_trust_radius {
                self.report.stop = StopReason::TrustRegionCollapsed;
                break;
            }
            // A stage that knot insertion can still follow ends once its trust region has
            // collapsed: the knots, not the model, then hold the progress back. (Should no
            // stage follow after all, `optimal` resumes this one without the rule.)
            if self.stage_rule
                && rho < self.options.stage_trust_radius
                && m - 1 + self.options.knots_per_stage <= self.options.max_knots
            {
                self.cut = true;
                break;
            }
            self.report.iterations += 1;
            let free = FreeKnots {
                constraint: self.constraint,
                couplings: self.couplings,
                phases: phases.clone(),
                piece_phases: minima.clone(),
                position_scale: position_scale.clone(),
                margin: self.margin * ROW_MARGIN_FACTOR,
            };
            let Some(step) = subproblem::solve_counted(
                &current,
                self.limits,
                rho,
                &opts,
                self.deadline,
                Some(&free),
                &[],
                &mut self.counts,
            ) else {
                self.report.solver_failures += 1;
                rho *= super::REJECT_FACTOR;
                totals.push(current.total());
                continue;
            };
            if step.converged {
                self.report.stop = StopReason::Converged;
                break;
            }
            let before = current.total();
            let try_step = |y: &[f64]| {
                let trial = subproblem::apply(&current, y, self.limits, &layout, Some(&free));
                let next = trial
                    .certified(self.limits)
                    .filter(|t| t.total() < before)?;
                self.clear_with_minima(next)
            };
            // Backtracked like a fixed-knot step: over the motion study this takes 0.36 %
            // off the summed totals (docs/BENCHMARKS.md, session 16).
            let (accepted, fraction) = super::first_accepted(&step.candidates, try_step);
            match accepted {
                Some((next, next_minima)) => {
                    minima = next_minima;
                    let ratio = (before - next.total()) / before / step.predicted;
                    rho = super::trust_radius_after(rho, fraction, ratio);
                    current = next;
                    history.push(current.clone());
                    self.report.accepted_steps += 1;
                }
                None => rho *= super::REJECT_FACTOR,
            }
            totals.push(current.total());
        }
        history
    }

    fn iterations_left(&self) -> usize {
        self.options
            .max_total_iterations
            .saturating_sub(self.report.iterations)
    }
}

/// The minimum-time C2 quintic spline from the first to the last of `waypoints` whose
/// interior knots are free, under per-joint `limits`, the configuration `constraint`
/// (clearance `>= 0`, sampled) and the linear `couplings` (exact); the interior waypoints
/// are a seed, not a constraint (see the module documentation for the seeds and the knot
/// insertion). Every accepted step, and so the result, passes the caller's `certify`.
/// [`Spline::waypoints`] of the result are its own knots.
///
/// # Errors
/// As [`super::smooth`]; [`QuinticError::LengthMismatch`] when the constraint or a coupling
/// has another number of joints; [`QuinticError::CouplingViolated`] when the first or the
/// last waypoint breaks a coupling by more than [`OptimalOptions::coupling_tolerance`]
/// (interior waypoints that break one are moved onto the couplings first, as
/// [`SplineReport::projected_waypoints`] counts);
/// [`QuinticError::SeedInfeasible`] when neither the rest-to-rest motion through the
/// waypoints nor the bent straight line nor a restored seed (module `restore`) clears the
/// margin and passes `certify` (the clearance and time reported are the first's).
pub fn optimal(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
    constraint: &dyn ConfigConstraint,
    couplings: &[LinearCoupling],
    options: &OptimalOptions,
    certify: &mut dyn FnMut(&Spline) -> bool,
) -> Result<Spline, QuinticError> {
    options.validate()?;
    let started = Instant::now();
    let (distinct, _) = distinct_knots(waypoints, limits)?;
    let dof = limits.len();
    if constraint.dof() != dof {
        return Err(QuinticError::LengthMismatch {
            field: "constraint.dof()".to_string(),
            expected: dof,
            found: constraint.dof(),
        });
    }
    super::check_couplings(
        &distinct,
        &[0, distinct.len() - 1],
        dof,
        couplings,
        options.coupling_tolerance,
    )?;
    let (distinct, projected_waypoints) =
        onto_couplings(distinct, limits, couplings, options.coupling_tolerance)?;
    let (rest, rest_to_rest_total) = rest_seed(&distinct, limits)?;
    let mut run = Run {
        limits,
        constraint,
        couplings,
        options,
        certify,
        margin: options.clearance_margin,
        deadline: options.max_wall_time.map(|budget| started + budget),
        counts: SolveCounts::default(),
        stage_rule: true,
        cut: false,
        report: SplineReport {
            seed: SeedKind::RestToRest,
            seed_total: rest.total(),
            rest_to_rest_total,
            iterations: 0,
            accepted_steps: 0,
            solver_failures: 0,
            stop: StopReason::IterationLimit,
            limit_ratio: f64::NAN,
            projected_waypoints,
        },
    };
    let (clearance, time) = sampled_clearance(&rest, constraint, options.check_samples)?;
    // Knot reduction of a dense, clear path (module `restore`): the seeds go through the
    // kept waypoints (`points`); the whole path (`full`) stays for the comparison with
    // `smooth` at the end.
    let reduction = (clearance >= run.margin)
        .then(|| run.reduced(&distinct))
        .flatten()
        .and_then(|kept| {
            let (r, _) = rest_seed(&kept, limits).ok()?;
            run.accept(&r).map(|r| (kept, r))
        });
    let (points, rest, rest_ok, full) = match reduction {
        Some((kept, r)) => (kept, r.clone(), Some(r), Some(rest)),
        None => {
            let ok = (clearance >= run.margin)
                .then(|| run.accept(&rest))
                .flatten();
            (distinct.clone(), rest, ok, None)
        }
    };
    let mut best = match &rest_ok {
        Some(r) => r.clone(),
        // Through the waypoints the motion is not clear: the straight line bent, else the
        // motions through the waypoints pushed clear (module `restore`).
        None => {
            if let Some(line) = run
                .bent_line(&rest, options.initial_knots)
                .filter(|l| run.keeps_couplings(l))
                .and_then(|l| run.accept(&l))
            {
                run.report.seed = SeedKind::BentLine;
                line
            } else if let Some(restored) = run.restored(&points, &rest) {
                run.report.seed = SeedKind::Restored;
                restored
            } else {
                return Err(QuinticError::SeedInfeasible { clearance, time });
            }
        }
    };
    // The straight line bent, a coarse seed (where the motion through the waypoints is
    // clear; otherwise it is `best` already).
    let knots = options.initial_knots;
    let line = if rest_ok.is_some() {
        run.bent_line(&rest, knots)
            .filter(|l| run.keeps_couplings(l))
            .and_then(|l| run.accept(&l))
    } else {
        None
    };
    // The fixed-knot optimum (`smooth`, projected onto the couplings): a seed where no bent
    // line clears. (The end tries the optimum under the couplings, unless the lower bound
    // of every motion through the waypoints rules it out.)
    if line.is_none()
        && let Some(rest) = &rest_ok
        && let Some(seed) = run.fixed_knot_seed(&points, rest, FixedKnots::Projected)
        && seed.total() < best.total()
    {
        best = seed;
        run.report.seed = SeedKind::FixedKnots;
    }
    run.report.seed_total = best.total();
    // A single piece of the path itself (a reduced path's goes on: its coarse seeds have
    // interior knots, and `smooth` through the whole path is compared at the end).
    if best.h.len() == 1 && full.is_none() {
        run.report.stop = StopReason::SinglePiece;
        return spline_of(&best, limits, run.report, run.counts);
    }
    // Coarse seeds with `initial_knots` interior knots: the best motion so far resampled,
    // and the straight line bent.
    let coarse_times: Vec<f64> = (1..=knots)
        .map(|k| best.total() * k as f64 / (knots + 1) as f64)
        .collect();
    let mut starts = Vec::new();
    if let Ok(coarse) = resampled(&best, &coarse_times)
        && run.keeps_couplings(&coarse)
        && let Some(coarse) = run.accept(&coarse)
    {
        starts.push(coarse);
    }
    starts.extend(line);
    if starts.is_empty() {
        // No coarse seed clears: optimise the knots of the best seed itself.
        starts.push(best.clone());
    }
    // Only the fastest coarse seed is optimised (the first on a tie): on experiment 3 and
    // the arm study's scenes where both cleared, it was also the better after its stage.
    let start = starts
        .into_iter()
        .reduce(|a, b| if b.total() < a.total() { b } else { a })
        .unwrap_or_else(|| best.clone());
    let mut current = run.descend(start);
    // Whether the stage `current` came from ended on the stage rule.
    let mut current_cut = run.cut;
    // Knot insertion while it pays.
    while current.h.len() - 1 + options.knots_per_stage <= options.max_knots
        && run.iterations_left() > 0
        && !run.out_of_time()
    {
        let Some(split) = split_longest(&current, options.knots_per_stage)
            .ok()
            .and_then(|s| run.accept(&s))
        else {
            break;
        };
        let next = run.descend(split);
        // Every certified gain is kept; more knots only where they pay.
        let gain = (current.total() - next.total()) / current.total();
        if next.total() < current.total() {
            current = next;
            current_cut = run.cut;
        }
        if gain < options.knot_gain {
            break;
        }
    }
    // The stage rule ended the result's stage, but no stage followed it: that stage goes on
    // without the rule, to its own stop.
    if current_cut && run.iterations_left() > 0 && !run.out_of_time() {
        run.stage_rule = false;
        let resumed = run.descend(current.clone());
        if resumed.total() < current.total() {
            current = resumed;
        }
    }
    if current.total() < best.total() {
        best = current;
    }
    // Never slower than the fixed-knot optimum under the couplings (what `smooth_coupled`
    // gives) where that motion clears the sampled check and passes `certify`: skipped only
    // where no motion through the waypoints can be faster than the result. The margin grew
    // where `certify` refused the programme's steps (and may grow here); these motions are
    // checked by `certify` itself, so each at the first margin.
    let through: [(&[Vec<f64>], Option<&Iterate>); 2] =
        [(&points, Some(&rest)), (&distinct, full.as_ref())];
    for (waypoints, pieces) in through {
        run.margin = options.clearance_margin;
        if let Some(pieces) = pieces
            && best.total() > through_waypoints_bound(waypoints, limits)
            && let Some(seed) = run.fixed_knot_seed(waypoints, pieces, FixedKnots::Held)
            && seed.total() < best.total()
        {
            best = seed;
        }
    }
    if run.report.iterations >= options.max_total_iterations {
        run.report.stop = StopReason::IterationLimit;
    }
    spline_of(&best, limits, run.report, run.counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A joint that turns back at a waypoint stops there (in velocity) on the way: the
    /// bound counts each run from rest to rest, above the bang-bang time of the whole
    /// travel, and `smooth` (a motion through the same waypoints) is still no faster.
    #[test]
    fn the_waypoint_bound_counts_each_run_of_a_joint_that_turns_back() {
        let limits = vec![Limits::new(1.0, 2.0).unwrap()];
        let waypoints = vec![vec![0.0], vec![1.0], vec![0.0]];
        // Each run of 1 rad: 1 / 1 + 1 / 2 = 1.5 s (1 rad > vmax² / amax = 0.5 rad).
        let bound = through_waypoints_bound(&waypoints, &limits);
        assert_eq!(bound.to_bits(), 3.0f64.to_bits(), "{bound}");
        let travel = crate::rest_to_rest::bang_bang_time(2.0, &limits[0]).unwrap();
        assert!(bound > travel, "{bound} vs {travel}");
        let fixed = super::super::smooth(&waypoints, &limits, &SplineOptions::default()).unwrap();
        assert!(
            fixed.total_duration() >= bound,
            "{} vs {bound}",
            fixed.total_duration()
        );
        // A waypoint repeated or a joint that holds still starts no run.
        let held = vec![vec![0.0], vec![1.0], vec![1.0], vec![2.0]];
        let one = crate::rest_to_rest::bang_bang_time(2.0, &limits[0]).unwrap();
        assert_eq!(
            through_waypoints_bound(&held, &limits).to_bits(),
            one.to_bits()
        );
    }

    proptest! {
        /// The waypoint bound is a lower bound: `smooth` through the same waypoints (its
        /// own certified result, a motion through them at rest at both ends) is never
        /// faster, and neither is the rest-to-rest motion.
        #[test]
        fn the_waypoint_bound_never_exceeds_smooth_or_rest_to_rest(
            raw in proptest::collection::vec(proptest::collection::vec(-1.5f64..1.5, 2), 3..6)
        ) {
            let limits = vec![
                Limits::new(1.0, 2.0).unwrap(),
                Limits::new(0.5, 1.0).unwrap(),
            ];
            let Ok((distinct, _)) = distinct_knots(&raw, &limits) else {
                return Ok(());
            };
            let bound = through_waypoints_bound(&distinct, &limits);
            let fixed = super::super::smooth(&distinct, &limits, &SplineOptions::default())
                .unwrap();
            let (_, rest_total) = rest_seed(&distinct, &limits).unwrap();
            prop_assert!(bound <= fixed.total_duration() * (1.0 + 1e-12), "{bound} vs {}", fixed.total_duration());
            prop_assert!(bound <= rest_total * (1.0 + 1e-12), "{bound} vs {rest_total}");
            // Independently: at least the net start-to-goal bang-bang time of every joint.
            let last = distinct.len() - 1;
            let net = crate::rest_to_rest::bang_bang_common_time(&distinct[0], &distinct[last], &limits).unwrap();
            prop_assert!(bound >= net * (1.0 - 1e-12), "{bound} vs {net}");
        }
    }
}
