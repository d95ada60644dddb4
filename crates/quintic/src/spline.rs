//! Minimum-time C2 quintic splines through waypoints ("smooth" motion).
//!
//! Beyond the paper (docs/PAPER.md §3 stops at every path point; the via-point heuristic
//! of [`crate::via_point_velocities`] does not, but fixes the velocities by a rule and the
//! accelerations at zero): [`smooth`] chooses the via velocities, the via accelerations and
//! the piece durations of a piecewise quintic through every waypoint to **minimise the total
//! time** under per-joint limits on |velocity|, |acceleration| and, when given, |jerk|.
//!
//! # The problem
//!
//! Knots `k = 0..=m` at the (distinct) waypoints `p_k`, one quintic piece per interval with
//! duration `h_i`; at every knot a velocity `v_k` and an acceleration `a_k` per joint shared
//! by both adjacent pieces (so the spline is C2 by construction), `v = a = 0` at both ends.
//! Minimise `Σ h_i` subject to `|q'(t)| <= vmax_j`, `|q''(t)| <= amax_j`,
//! `|q'''(t)| <= jmax_j` on every piece of every joint. The limit functions are nonlinear
//! (the velocity of a piece is `d Bd'(s) / h + v0 Bv0'(s) + v1 Bv1'(s) + h (a0 Ba0'(s) +
//! a1 Ba1'(s))` in the phase `s = t / h`, see `spline/basis.rs`) and non-convex.
//!
//! # The method: sequential convex programming with an exact certificate
//!
//! 1. **Seed.** Three feasible starts, the best one wins: rest-to-rest (closed-form
//!    shortest durations of [`crate::rest_to_rest::min_common_duration`], zero velocities
//!    and accelerations); the via-point heuristic (velocities of
//!    [`crate::via_point_velocities`] for those durations, zero accelerations) made feasible
//!    by uniform time scaling; and a **time allocation** from those durations: a fixed
//!    number of rounds (`ALLOCATION_ROUNDS`) that set the knot velocities by the via-point
//!    heuristic and the knot accelerations to the second differences of the slopes for the
//!    current durations, then multiply every piece's duration by the square root
//!    (`ALLOCATION_DAMPING`) of its own exact time scale, then uniform time scaling. On
//!    experiment 2 the time allocation starts at 4.645 s (the via heuristic 7.386 s, the
//!    optimum 3.4085 s) and saves a quarter of the QP solves (43 → 32; 71 → 57 with the
//!    jerk limit). The result is never slower than the seed.
//! 2. **Time scaling restores feasibility exactly.** Replacing `h` by `λ h`, `v` by `v / λ`
//!    and `a` by `a / λ²` traces the same path `λ` times slower: every velocity scales by
//!    `1/λ`, acceleration by `1/λ²`, jerk by `1/λ³`. From the exact extrema of every piece
//!    (the roots of the next derivative, [`crate::Quintic::max_abs_velocity`] etc.) the
//!    smallest `λ` with every limit ratio `<= 1` is
//!    `max(r_v, sqrt(r_a), cbrt(r_j))` over pieces and joints. Every candidate is scaled
//!    so (up or down), then checked again with the exact extrema: that certificate is final,
//!    a candidate that fails it is never accepted.
//! 3. **Convex subproblem.** At the current (certified) spline the velocity, acceleration
//!    and jerk of every piece and joint are linearised in `(1/h_i, v_k, a_k)` at collocation
//!    points: a fixed grid of [`SplineOptions::collocation_points`] interior phases plus the
//!    current interior extrema of each quantity (where the linearisation of the peak is
//!    first-order exact) and, for jerk, the piece ends. The durations enter through their
//!    rates `1/h_i` (a step lands at `h_i / (1 + w_i)`): the dominant term of the `n`-th
//!    derivative, `d Bd⁽ⁿ⁾ h⁻ⁿ`, is linear in the rate for the velocity and less curved for
//!    the acceleration and jerk, and the total `Σ h_i / (1 + w_i)` is convex with an exact
//!    second-order term (on experiment 2 this took 18 subproblems to 11, 87 QP solves to
//!    53). With a box trust region of radius `ρ` (relative to `1/h_i`, `vmax_j`, `amax_j`)
//!    and a small proximal term this is a sparse QP, solved by `clarabel`. Rows that cannot
//!    become active inside the box are left out, and so is the collocation row of the
//!    limit the current value points away from (a velocity now positive keeps its upper
//!    row only; should a trial swing to the opposite limit, the correction rounds below put
//!    a cutting plane there): the subproblem has a few rows per piece. Under a coupling
//!    between two joints (with [`smooth_coupled`] or [`optimal`]) the limits one joint's
//!    rows imply for the other (the paper arm's `theta5 = theta1 + c` under looser limits)
//!    get no rows of their own: experiment 2 held, 193.5 M → 178.2 M instructions, with
//!    the jerk limit 602.5 M → 484.4 M (the certificate still checks every joint). The
//!    cost of a solve is about proportional to its rows (measured: 3 k instructions per
//!    collocation row and interior-point iteration), and the one-sided rows took
//!    experiment 2 from 1.279 G to 0.978 G instructions for the same totals.
//!    **Correction rounds** (at most [`SplineOptions::max_cut_rounds`]) then evaluate the
//!    trial spline exactly: where a true peak of a trial piece exceeds its limit, a row is
//!    added at that phase (a cutting plane: the grid only samples "for every phase"), and
//!    every collocation row's bound is shifted by the linearisation error at the trial
//!    point (a second-order correction); the QP is solved again. Measured on experiment 2:
//!    without either, the peaks slide between phases, the time scaling (2.) eats most of
//!    every step and the trust region collapses (3.67 s after 200 iterations); with cuts
//!    only, 3.408 s after 57 iterations (168 with the jerk limit); with cuts and
//!    corrections, 3.408 s after about 35 (40 with the jerk limit). The rounds stop early
//!    once the time scale that certifies the trial gives back less than a tenth of the
//!    predicted decrease (`CORRECTION_ENOUGH` in `spline/subproblem.rs`).
//! 4. **Trust region.** The step is scaled (2.) and accepted when the certified total time
//!    decreases; `ρ` grows when the decrease is at least `GROW_RATIO` of the predicted one
//!    and shrinks when it is below `SHRINK_RATIO`. A rejected step is first shortened
//!    (halved up to `MAX_BACKTRACKS` times, each try one exact certificate, far cheaper
//!    than a subproblem) and `ρ` shrinks with it; only when no fraction is accepted does
//!    `ρ` shrink by `REJECT_FACTOR` for a new subproblem.
//! 5. **Stop** when the first QP of a subproblem predicts a relative decrease below
//!    [`SplineOptions::tolerance`] from inside the trust region (its correction rounds
//!    skipped: the step is not taken), when the certified total decreased by less than
//!    [`SplineOptions::stall_tolerance`] over the last [`SplineOptions::stall_iterations`]
//!    subproblems (the tail of a first-order method: on experiment 2 the last 18 of 33
//!    subproblems gained 0.01 %), `ρ` below [`SplineOptions::min_trust_radius`], or at
//!    [`SplineOptions::max_iterations`] or [`SplineOptions::max_wall_time`]; the best
//!    certified spline so far is returned in every case ([`StopReason`] says which).
//!
//! The result is a local optimum of a non-convex problem (first-order stationary within the
//! tolerance), not a global one.
//!
//! # Why clarabel
//!
//! The subproblem is a sparse convex QP (a banded constraint matrix: each row touches one
//! duration and the states of two knots of one joint). `clarabel` is a maintained pure-Rust
//! interior-point solver for cone programmes with sparse LDLᵀ factorisation (no BLAS or C
//! toolchain), deterministic, with iteration and time limits of its own, and it reports a
//! typed status instead of failing silently. NLopt's SLSQP (the other candidate)
//! was measured on the same problem of experiment 2 (docs/MOTION.md, "Which solver"): with
//! one row per piece at the exact extremum it reaches the same optimum (0.011 % lower) with
//! 29-43x the instructions, since its QP is dense and grows cubically in the knots; with
//! collocation rows it violates the limits between them. clarabel's settings were
//! (callgrind, experiment 2): the tolerance 1e-3 instead of 1e-5 saves a
//! quarter of the instructions for the same totals, 3e-3 another sixth for totals within
//! the stall rule's 1e-4 relative; two Ruiz equilibration rounds instead of ten another
//! tenth (`EQUILIBRATION_ROUNDS` in `spline/subproblem.rs`); presolve off changes nothing.
//! The set-up of each solve (AMD ordering, symbolic factorisation, equilibration, about 30 %
//! of its cost) is not reused between correction rounds: clarabel's `update_A` / `update_b`
//! keep the sparsity pattern, and the rounds add cutting-plane rows (2-53 per round on
//! experiment 2). Slots reserved for them (a row per constraint and sign, overwritten by a
//! cut of that constraint) would cost about as much per interior-point iteration as real
//! rows (measured: duplicated collocation rows 3 k instructions per row and iteration),
//! more than the set-up they save at 4-5 solves per subproblem (not built; see
//! docs/BENCHMARKS.md, "smooth motion, session 4"). A QP solver with warm starts (an
//! active-set or ADMM method) could reuse the previous round's solution; that was not
//! tried.
//!
//! # Free knots
//!
//! [`optimal`] (module `free_knots`) releases the interior knot positions too, under a
//! caller's [`ConfigConstraint`] and [`LinearCoupling`]s.
//!
//! # Repeated waypoints
//!
//! Consecutive waypoints equal in every joint are merged: the spline passes them at the
//! same instant (a zero duration in [`Spline::durations`]). A path with a single distinct
//! point is [`QuinticError::NoMotion`].

mod basis;
mod free_knots;
mod subproblem;

pub use free_knots::{
    ConfigConstraint, GRADIENT_STEP, LinearCoupling, MAX_BEND_ROUNDS, MAX_CERTIFY_RETRIES,
    MAX_CLEARANCE_SAMPLES, MAX_FREE_KNOTS, MAX_MINIMA_PER_PIECE, MAX_RESTORE_ROUNDS,
    OptimalOptions, optimal, project_onto_couplings,
};

use std::time::{Duration, Instant};

use crate::error::QuinticError;
use crate::polynomial::{Quintic, State};
use crate::trajectory::{Trajectory, via_point_velocities};
use crate::{Limits, MAX_DURATION, MIN_DURATION, rest_to_rest};

use basis::Piece;

/// A step is followed by a larger trust region when the certified decrease is at least
/// this fraction of the predicted one.
const GROW_RATIO: f64 = 0.75;

/// A step is followed by a smaller trust region when the certified decrease is below this
/// fraction of the predicted one.
const SHRINK_RATIO: f64 = 0.25;

/// Factor by which the trust radius grows after a good step.
const GROW_FACTOR: f64 = 2.0;

/// Factor by which the trust radius shrinks after a poor step.
const SHRINK_FACTOR: f64 = 0.5;

/// Factor by which the trust radius shrinks after a rejected step or a solver failure.
const REJECT_FACTOR: f64 = 0.25;

/// Factor by which a rejected step is shortened before it is certified again.
const BACKTRACK_FACTOR: f64 = 0.5;

/// Shortened tries of a rejected step before a new subproblem is solved.
const MAX_BACKTRACKS: usize = 3;

/// Largest trust radius (relative units: `Δh / h`, `Δv / vmax`, `Δa / amax`).
const MAX_TRUST_RADIUS: f64 = 1.0;

/// When rounding leaves a time-scaled candidate a hair over a limit, the scale grows by
/// this relative amount (doubling each round) before the candidate is checked again.
const SCALE_NUDGE: f64 = 1e-14;

/// Rounds of the time-allocation seed ([`SeedKind::TimeAllocation`]); each costs one
/// exact extrema evaluation of every piece.
const ALLOCATION_ROUNDS: usize = 20;

/// Exponent with which a round of the time-allocation seed applies a piece's own time
/// scale to its duration (1 would overshoot: the knot states follow the durations, and on
/// experiment 2 the undamped rounds oscillate between 7.8 s and 17 s).
const ALLOCATION_DAMPING: f64 = 0.5;

/// Rounds of [`SCALE_NUDGE`] before a candidate is given up.
const MAX_SCALE_ROUNDS: usize = 16;

/// Options of [`smooth`]. `Default` gives the values documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineOptions {
    /// Bound on convex subproblems (outer iterations); default 200.
    pub max_iterations: usize,
    /// Optional wall-clock budget for the whole optimisation (the result then depends on
    /// the machine's speed); default `None` (deterministic).
    pub max_wall_time: Option<Duration>,
    /// Bound on `clarabel` interior-point iterations per subproblem (>= 1); default 100.
    pub solver_max_iterations: u32,
    /// Interior collocation phases per piece and quantity, on a uniform grid (at most
    /// [`MAX_COLLOCATION_POINTS`]); default 1. The current extrema are always added.
    pub collocation_points: usize,
    /// Initial trust radius (in (0, 1]); default 0.25.
    pub initial_trust_radius: f64,
    /// The optimisation stops when the trust radius falls below this (in (0, initial));
    /// default 1e-6.
    pub min_trust_radius: f64,
    /// Correction rounds per subproblem (re-solves after adding cutting planes at the trial
    /// spline's violated peaks and shifting the rows by the linearisation error); default 4.
    pub max_cut_rounds: usize,
    /// The optimisation stops when a subproblem's first QP predicts a relative decrease of
    /// the total time below this and its step lies inside the trust region, every `|y|`
    /// below 0.9 of the radius (in [0, 1); its correction rounds are then skipped): a step
    /// at the edge can predict little because the radius is small. Default 1e-3. Over the
    /// motion study's 124 fixed-knot plans (`motion_study 60`) 1e-3 instead of 1e-7 costs
    /// 0.003 % of the summed totals (0.010 % with the jerk limit) and saves a third of the
    /// QPs on experiment 2 (28 to 19); without the inside-the-region condition it cost
    /// 0.19 %, and 2e-3 without it 0.2 % on 32 scenes (docs/BENCHMARKS.md, session 16).
    /// The prediction is only as accurate as the QP: clarabel closes its duality gap to
    /// 3e-3 relative.
    pub tolerance: f64,
    /// The optimisation stops when the certified total time decreased by less than this
    /// relative amount over the last [`SplineOptions::stall_iterations`] subproblems (in
    /// [0, 1); 0 switches the rule off); default 1e-4.
    pub stall_tolerance: f64,
    /// Window of the stall rule (>= 1 subproblems); default 2.
    pub stall_iterations: usize,
}

/// Largest accepted [`SplineOptions::collocation_points`].
pub const MAX_COLLOCATION_POINTS: usize = 1000;

impl Default for SplineOptions {
    fn default() -> Self {
        SplineOptions {
            max_iterations: 200,
            max_wall_time: None,
            solver_max_iterations: 100,
            collocation_points: 1,
            initial_trust_radius: 0.25,
            min_trust_radius: 1e-6,
            max_cut_rounds: 4,
            tolerance: 1e-3,
            stall_tolerance: 1e-4,
            stall_iterations: 2,
        }
    }
}

impl SplineOptions {
    /// Checks every option is in range.
    ///
    /// # Errors
    /// [`QuinticError::InvalidOption`] naming the first bad option.
    pub fn validate(&self) -> Result<(), QuinticError> {
        let bad = |field, value, requirement| {
            Err(QuinticError::InvalidOption {
                field,
                value,
                requirement,
            })
        };
        if self.max_iterations == 0 {
            return bad("max_iterations", 0.0, ">= 1");
        }
        if self.solver_max_iterations == 0 {
            return bad("solver_max_iterations", 0.0, ">= 1");
        }
        if self.collocation_points > MAX_COLLOCATION_POINTS {
            return bad(
                "collocation_points",
                self.collocation_points as f64,
                "<= MAX_COLLOCATION_POINTS (1000)",
            );
        }
        if !(self.initial_trust_radius > 0.0 && self.initial_trust_radius <= MAX_TRUST_RADIUS) {
            return bad(
                "initial_trust_radius",
                self.initial_trust_radius,
                "in (0, 1]",
            );
        }
        if !(self.min_trust_radius > 0.0 && self.min_trust_radius < self.initial_trust_radius) {
            return bad(
                "min_trust_radius",
                self.min_trust_radius,
                "in (0, initial_trust_radius)",
            );
        }
        if !(self.tolerance >= 0.0 && self.tolerance < 1.0) {
            return bad("tolerance", self.tolerance, "in [0, 1)");
        }
        if !(self.stall_tolerance >= 0.0 && self.stall_tolerance < 1.0) {
            return bad("stall_tolerance", self.stall_tolerance, "in [0, 1)");
        }
        if self.stall_iterations == 0 {
            return bad("stall_iterations", 0.0, ">= 1");
        }
        Ok(())
    }
}

/// Which feasible start the optimisation began from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SeedKind {
    /// Rest-to-rest pieces with their closed-form shortest durations.
    RestToRest,
    /// The via-point velocity heuristic, zero accelerations, uniformly time-scaled.
    ViaHeuristic,
    /// Time allocation: every piece's duration repeatedly scaled to that piece's own
    /// limits, with the via-point velocities and the slopes' second differences as knot
    /// states, then uniformly time-scaled.
    TimeAllocation,
    /// The fixed-knot optimum of [`smooth`] (free-knot optimisation only).
    FixedKnots,
    /// The straight joint line from the first to the last waypoint, bent clear of the
    /// constraint (free-knot optimisation only, where the waypoints' motion is not clear).
    BentLine,
    /// A motion through the waypoints (the fixed-knot optimum or rest-to-rest) whose knots
    /// were pushed clear of the constraint by the feasibility restoration (free-knot
    /// optimisation only, where neither the waypoints' motion nor the bent line clears).
    Restored,
}

/// Why the optimisation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum StopReason {
    /// A subproblem's first QP predicted a relative decrease below
    /// [`SplineOptions::tolerance`] ([`crate::OptimalOptions::stage_tolerance`] in a
    /// free-knot stage) with its step inside the trust region.
    Converged,
    /// The certified total decreased by less than [`SplineOptions::stall_tolerance`] over
    /// the last [`SplineOptions::stall_iterations`] subproblems.
    Stalled,
    /// The trust radius fell below [`SplineOptions::min_trust_radius`].
    TrustRegionCollapsed,
    /// [`SplineOptions::max_iterations`] subproblems were solved.
    IterationLimit,
    /// [`SplineOptions::max_wall_time`] ran out.
    WallTimeLimit,
    /// Nothing to optimise (a single piece: its rest-to-rest duration is optimal).
    SinglePiece,
}

/// What [`smooth`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineReport {
    /// The seed the optimisation started from.
    pub seed: SeedKind,
    /// The seed's certified total time (s).
    pub seed_total: f64,
    /// The rest-to-rest total time (s), `Σ` of the closed-form shortest durations.
    pub rest_to_rest_total: f64,
    /// Convex subproblems solved (or attempted).
    pub iterations: usize,
    /// Steps accepted.
    pub accepted_steps: usize,
    /// Subproblems for which the solver reported no solution.
    pub solver_failures: usize,
    /// Why the loop stopped.
    pub stop: StopReason,
    /// The result's largest limit ratio (peak / limit over every piece, joint and
    /// quantity, exact extrema): `<= 1`.
    pub limit_ratio: f64,
    /// Interior waypoints that broke a coupling and were moved onto the couplings before
    /// seeding ([`optimal`] only; 0 for [`smooth`], which passes through every waypoint).
    pub projected_waypoints: usize,
}

/// The work of the convex subproblems of one optimisation ([`Spline::counts`]), for
/// measurements: how much each SCP iteration costs and why.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolveCounts {
    /// QPs handed to `clarabel` (every correction round is one).
    pub qp_solves: usize,
    /// Interior-point iterations over all of them.
    pub interior_point_iterations: u64,
    /// Constraint rows over all of them.
    pub rows: u64,
}

/// A certified minimum-time C2 quintic spline through waypoints (see the module
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    waypoints: Vec<Vec<f64>>,
    durations: Vec<f64>,
    knot_times: Vec<f64>,
    velocities: Vec<Vec<f64>>,
    accelerations: Vec<Vec<f64>>,
    trajectory: Trajectory,
    report: SplineReport,
    counts: SolveCounts,
}

impl Spline {
    /// The waypoints as given (rad).
    #[must_use]
    pub fn waypoints(&self) -> &[Vec<f64>] {
        &self.waypoints
    }

    /// One duration per pair of consecutive waypoints (s); 0 between merged repeats.
    #[must_use]
    pub fn durations(&self) -> &[f64] {
        &self.durations
    }

    /// When the spline passes each waypoint (s), from 0 to [`Spline::total_duration`].
    #[must_use]
    pub fn knot_times(&self) -> &[f64] {
        &self.knot_times
    }

    /// The velocity of every joint at every waypoint (rad/s); zero at both ends.
    #[must_use]
    pub fn velocities(&self) -> &[Vec<f64>] {
        &self.velocities
    }

    /// The acceleration of every joint at every waypoint (rad/s²); zero at both ends.
    #[must_use]
    pub fn accelerations(&self) -> &[Vec<f64>] {
        &self.accelerations
    }

    /// The motion as a [`Trajectory`] through the distinct waypoints.
    #[must_use]
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The total time (s).
    #[must_use]
    pub fn total_duration(&self) -> f64 {
        self.trajectory.total_duration()
    }

    /// What the optimisation did.
    #[must_use]
    pub fn report(&self) -> &SplineReport {
        &self.report
    }

    /// The subproblems' work (for [`optimal`]: every stage's, the `smooth` seed's included).
    #[must_use]
    pub fn counts(&self) -> &SolveCounts {
        &self.counts
    }

    /// Whether every joint stays within its position range over the whole spline
    /// ([`Limits::contains`] of every piece's exact position extrema; a joint without a
    /// range always does).
    #[must_use]
    pub fn within_range(&self, limits: &[Limits]) -> bool {
        self.trajectory.segments().iter().all(|seg| {
            seg.joints()
                .iter()
                .zip(limits)
                .all(|(q, l)| l.range_holds(q))
        })
    }
}

/// The optimisation variables at the distinct knots, with the fixed knot positions.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Iterate {
    /// Joints.
    pub dof: usize,
    /// Knot positions (knot-major, `(m + 1) × dof`), the distinct waypoints.
    pub p: Vec<f64>,
    /// `p_{i+1} - p_i` per piece and joint (piece-major).
    pub displacement: Vec<f64>,
    /// Piece durations (s).
    pub h: Vec<f64>,
    /// Knot velocities (knot-major, `(m + 1) × dof`).
    pub v: Vec<f64>,
    /// Knot accelerations (knot-major).
    pub a: Vec<f64>,
}

impl Iterate {
    pub(crate) fn velocity(&self, k: usize, j: usize) -> f64 {
        self.v[k * self.dof + j]
    }

    pub(crate) fn acceleration(&self, k: usize, j: usize) -> f64 {
        self.a[k * self.dof + j]
    }

    pub(crate) fn piece(&self, i: usize, j: usize) -> Piece {
        Piece {
            d: self.displacement[i * self.dof + j],
            h: self.h[i],
            v0: self.velocity(i, j),
            v1: self.velocity(i + 1, j),
            a0: self.acceleration(i, j),
            a1: self.acceleration(i + 1, j),
        }
    }

    /// The quintic of piece `i`, joint `j`, built from the same states as the final
    /// [`Trajectory`] (so the certificate is bit-identical to the trajectory's).
    fn quintic(&self, i: usize, j: usize) -> Result<Quintic, QuinticError> {
        let p = self.piece(i, j);
        let (p0, p1) = (self.p[i * self.dof + j], self.p[(i + 1) * self.dof + j]);
        Quintic::new(State::new(p0, p.v0, p.a0), State::new(p1, p.v1, p.a1), p.h)
    }

    fn total(&self) -> f64 {
        self.h.iter().sum()
    }

    /// Recomputes the displacements from the knot positions.
    pub(crate) fn refresh_displacements(&mut self) {
        let dof = self.dof;
        for i in 0..self.h.len() {
            for j in 0..dof {
                self.displacement[i * dof + j] = self.p[(i + 1) * dof + j] - self.p[i * dof + j];
            }
        }
    }

    /// The smallest uniform time scale `λ` that brings every limit ratio to `<= 1`, from
    /// the exact extrema of every piece.
    fn required_scale(&self, limits: &[Limits]) -> Result<f64, QuinticError> {
        let mut lambda = 0.0_f64;
        for i in 0..self.h.len() {
            lambda = lambda.max(self.piece_scale(i, limits)?);
        }
        Ok(lambda)
    }

    /// The smallest time scale of piece `i` alone (all joints) that brings its limit
    /// ratios to `<= 1`, from its exact extrema.
    fn piece_scale(&self, i: usize, limits: &[Limits]) -> Result<f64, QuinticError> {
        let mut lambda = 0.0_f64;
        for (j, l) in limits.iter().enumerate() {
            let p = self.quintic(i, j)?.peaks();
            lambda = lambda
                .max(p.velocity.magnitude() / l.velocity)
                .max((p.acceleration.magnitude() / l.acceleration).sqrt());
            if let Some(jerk) = l.jerk {
                lambda = lambda.max((p.jerk.magnitude() / jerk).cbrt());
            }
        }
        Ok(lambda)
    }

    /// Whether every piece of every joint with a position range stays within it
    /// ([`Limits::contains`] of its exact position extrema). Invariant under time scaling:
    /// scaling changes when the joints move, not where.
    fn within_range(&self, limits: &[Limits]) -> Result<bool, QuinticError> {
        for i in 0..self.h.len() {
            for (j, l) in limits.iter().enumerate() {
                if l.position.is_some() && !l.range_holds(&self.quintic(i, j)?) {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    /// The largest limit ratio over pieces, joints and quantities (exact extrema).
    fn limit_ratio(&self, limits: &[Limits]) -> Result<f64, QuinticError> {
        let mut ratio = 0.0_f64;
        for i in 0..self.h.len() {
            for (j, l) in limits.iter().enumerate() {
                ratio = ratio.max(self.quintic(i, j)?.limit_ratio_unchecked(l));
            }
        }
        Ok(ratio)
    }

    fn scaled(&self, lambda: f64) -> Iterate {
        let mut out = self.clone();
        for h in &mut out.h {
            *h *= lambda;
        }
        for v in &mut out.v {
            *v /= lambda;
        }
        for a in &mut out.a {
            *a /= lambda * lambda;
        }
        out
    }

    /// Time-scales `self` so that its largest limit ratio is 1 (up to rounding, on the
    /// feasible side) and certifies it with the exact extrema. `None` when no certified
    /// scaling is found (non-finite or out-of-range durations).
    fn certified(&self, limits: &[Limits]) -> Option<Iterate> {
        // No time scale brings a joint back into its position range.
        if !self.within_range(limits).ok()? {
            return None;
        }
        let mut lambda = self.required_scale(limits).ok()?;
        if !(lambda.is_finite() && lambda > 0.0) {
            return None;
        }
        let mut nudge = SCALE_NUDGE;
        for _ in 0..MAX_SCALE_ROUNDS {
            let candidate = self.scaled(lambda);
            if candidate
                .h
                .iter()
                .any(|&h| !(MIN_DURATION..=MAX_DURATION).contains(&h))
            {
                return None;
            }
            if candidate.limit_ratio(limits).ok()? <= 1.0 {
                return Some(candidate);
            }
            lambda *= 1.0 + nudge;
            nudge *= 2.0;
        }
        None
    }
}

/// Validates the input and returns the distinct waypoints and, for every waypoint, the
/// index of its distinct knot.
fn distinct_knots(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
) -> Result<(Vec<Vec<f64>>, Vec<usize>), QuinticError> {
    // The trajectory's own validation: at least two points, rectangular, finite, and
    // positions small enough for finite coefficients.
    let ones = vec![1.0; waypoints.len().saturating_sub(1)];
    Trajectory::new(waypoints, &ones, None, None)?;
    let dof = waypoints[0].len();
    if limits.len() != dof {
        return Err(QuinticError::LengthMismatch {
            field: "limits".to_string(),
            expected: dof,
            found: limits.len(),
        });
    }
    for (j, l) in limits.iter().enumerate() {
        l.validate_named(&|| format!("limits[{j}]"))?;
    }
    for (k, w) in waypoints.iter().enumerate() {
        for (j, (&q, l)) in w.iter().zip(limits).enumerate() {
            if let Some((min, max)) = l.position.filter(|_| !l.contains(q)) {
                return Err(QuinticError::OutsideRange {
                    field: format!("waypoints[{k}][{j}]"),
                    value: q,
                    min,
                    max,
                });
            }
        }
    }
    let mut distinct: Vec<Vec<f64>> = vec![waypoints[0].clone()];
    let mut map = vec![0];
    for p in &waypoints[1..] {
        if p != distinct.last().expect("distinct starts non-empty") {
            distinct.push(p.clone());
        }
        map.push(distinct.len() - 1);
    }
    if distinct.len() < 2 {
        return Err(QuinticError::NoMotion {
            waypoints: waypoints.len(),
        });
    }
    Ok((distinct, map))
}

/// The rest-to-rest seed (closed-form durations, zero velocities and accelerations),
/// certified, with the rest-to-rest total.
fn rest_seed(distinct: &[Vec<f64>], limits: &[Limits]) -> Result<(Iterate, f64), QuinticError> {
    let dof = limits.len();
    let m = distinct.len() - 1;
    let mut h = Vec::with_capacity(m);
    for (i, w) in distinct.windows(2).enumerate() {
        let hi = rest_to_rest::min_common_duration(&w[0], &w[1], limits)?;
        if !(hi.is_finite() && hi <= MAX_DURATION) {
            return Err(QuinticError::InvalidDuration {
                field: format!("rest-to-rest duration of piece {i}"),
                value: hi,
            });
        }
        h.push(hi.max(MIN_DURATION));
    }
    let mut displacement = Vec::with_capacity(m * dof);
    for w in distinct.windows(2) {
        for (j, (b, a)) in w[1].iter().zip(&w[0]).enumerate() {
            let d = b - a;
            crate::error::check_finite(|| format!("waypoint displacement of joint {j}"), d)?;
            displacement.push(d);
        }
    }
    let rest = Iterate {
        dof,
        p: distinct.iter().flatten().copied().collect(),
        displacement,
        h,
        v: vec![0.0; (m + 1) * dof],
        a: vec![0.0; (m + 1) * dof],
    };
    let r2r_total = rest.total();
    let certified = rest.certified(limits).ok_or(QuinticError::NotCertified {
        limit_ratio: rest.limit_ratio(limits)?,
    })?;
    Ok((certified, r2r_total))
}

/// The better of the two feasible seeds (see the module documentation), with the
/// rest-to-rest total.
///
/// Under `couplings` every seed's knot states are projected onto their null space first
/// (the rest-to-rest seed keeps them as it is).
fn seed(
    distinct: &[Vec<f64>],
    limits: &[Limits],
    couplings: &[LinearCoupling],
) -> Result<(Iterate, SeedKind, f64), QuinticError> {
    let (rest, r2r_total) = rest_seed(distinct, limits)?;
    let m = distinct.len() - 1;
    let null = free_knots::NullSpace::new(couplings);
    let mut best = (rest, SeedKind::RestToRest);
    if m > 1
        && let Ok(v) = via_point_velocities(distinct, &best.0.h)
    {
        let mut via = best.0.clone();
        via.v = v.into_iter().flatten().collect();
        via.v.chunks_mut(via.dof).for_each(|x| null.project(x));
        via.a.iter_mut().for_each(|a| *a = 0.0);
        if let Some(via) = via.certified(limits)
            && via.total() < best.0.total()
        {
            best = (via, SeedKind::ViaHeuristic);
        }
    }
    if m > 1
        && let Some(alloc) = allocation_seed(&best.0, distinct, limits, &null)
        && alloc.total() < best.0.total()
    {
        best = (alloc, SeedKind::TimeAllocation);
    }
    Ok((best.0, best.1, r2r_total))
}

/// The time-allocation seed (see the module documentation), from the durations of
/// `start`: [`ALLOCATION_ROUNDS`] rounds of heuristic knot states for the current durations
/// and every piece's duration multiplied by its own time scale to the power
/// [`ALLOCATION_DAMPING`], then certified by uniform time scaling. `None` when a round
/// meets a non-finite scale or the result cannot be certified.
fn allocation_seed(
    start: &Iterate,
    distinct: &[Vec<f64>],
    limits: &[Limits],
    null: &free_knots::NullSpace,
) -> Option<Iterate> {
    let mut it = start.clone();
    let (m, dof) = (it.h.len(), it.dof);
    for _ in 0..ALLOCATION_ROUNDS {
        let v = via_point_velocities(distinct, &it.h).ok()?;
        it.v = v.into_iter().flatten().collect();
        it.v.chunks_mut(dof).for_each(|x| null.project(x));
        for k in 1..m {
            let mean = 0.5 * (it.h[k - 1] + it.h[k]);
            for j in 0..dof {
                let before = it.displacement[(k - 1) * dof + j] / it.h[k - 1];
                let after = it.displacement[k * dof + j] / it.h[k];
                it.a[k * dof + j] = (after - before) / mean;
            }
        }
        it.a.chunks_mut(dof).for_each(|x| null.project(x));
        for i in 0..m {
            let lambda = it.piece_scale(i, limits).ok()?;
            if !(lambda.is_finite() && lambda > 0.0) {
                return None;
            }
            it.h[i] = (it.h[i] * lambda.powf(ALLOCATION_DAMPING)).clamp(MIN_DURATION, MAX_DURATION);
        }
    }
    it.certified(limits)
}

/// Whether the certified totals after each subproblem (`history`, the seed's first)
/// decreased by less than [`SplineOptions::stall_tolerance`] over the last
/// [`SplineOptions::stall_iterations`] subproblems.
fn stalled(history: &[f64], options: &SplineOptions) -> bool {
    let window = options.stall_iterations;
    if options.stall_tolerance <= 0.0 || history.len() <= window {
        return false;
    }
    let last = history[history.len() - 1];
    let before = history[history.len() - 1 - window];
    before - last < options.stall_tolerance * before
}

/// The first of a subproblem's `candidates` that `try_step` accepts; else the first
/// candidate (the subproblem's last solve) backtracked: shortened by [`BACKTRACK_FACTOR`]
/// up to [`MAX_BACKTRACKS`] times (a fraction of a rejected step costs one certificate, a
/// new subproblem a few QP solves).
/// With the fraction of the step taken (1 for a whole candidate).
pub(crate) fn first_accepted<T>(
    candidates: &[Vec<f64>],
    mut try_step: impl FnMut(&[f64]) -> Option<T>,
) -> (Option<T>, f64) {
    if let Some(next) = candidates.iter().find_map(|y| try_step(y)) {
        return (Some(next), 1.0);
    }
    let Some(last) = candidates.first() else {
        return (None, 1.0);
    };
    let mut fraction = 1.0;
    for _ in 0..MAX_BACKTRACKS {
        fraction *= BACKTRACK_FACTOR;
        let y: Vec<f64> = last.iter().map(|v| v * fraction).collect();
        if let Some(next) = try_step(&y) {
            return (Some(next), fraction);
        }
    }
    (None, fraction)
}

/// The trust radius after an accepted step: shrunk with a backtracked step's `fraction`,
/// else [`next_trust_radius`] of its `ratio`.
pub(crate) fn trust_radius_after(rho: f64, fraction: f64, ratio: f64) -> f64 {
    if fraction < 1.0 {
        rho * fraction
    } else {
        next_trust_radius(rho, ratio)
    }
}

/// The trust radius after a step whose certified decrease was `ratio` times the predicted
/// one.
fn next_trust_radius(rho: f64, ratio: f64) -> f64 {
    if ratio >= GROW_RATIO {
        (rho * GROW_FACTOR).min(MAX_TRUST_RADIUS)
    } else if ratio < SHRINK_RATIO {
        rho * SHRINK_FACTOR
    } else {
        rho
    }
}

/// The minimum-time C2 quintic spline through `waypoints` (one joint vector per point, rad)
/// under per-joint `limits` (velocity, acceleration and optional jerk), at rest at both
/// ends; see the module documentation for the method. The result is certified: every
/// piece of every joint meets its limits by its exact extrema, and it is never slower than
/// the rest-to-rest or via-heuristic seed.
///
/// Where a joint has a position range ([`Limits::position`]), every piece stays within it
/// (exact extrema). The optimum without the ranges is computed first and returned where it
/// stays within them; otherwise the optimisation runs again with the ranges in its
/// subproblems (position rows; a knot at a range's edge keeps velocity 0 and an inward
/// acceleration) and every seed and accepted step within them (no time scale brings a joint
/// back into its range, so a step that leaves it is rejected), within what is left of
/// [`SplineOptions::max_wall_time`]. Keeping the iterates inside from the start would
/// cost the common case: their path to an optimum inside the ranges may pass outside.
///
/// # Errors
/// [`QuinticError::TooFew`], [`QuinticError::LengthMismatch`], [`QuinticError::NonFinite`],
/// [`QuinticError::InvalidLimit`], [`QuinticError::InvalidRange`],
/// [`QuinticError::InvalidOption`] for bad input; [`QuinticError::OutsideRange`] for a
/// waypoint outside its joint's range; [`QuinticError::NoMotion`] when every waypoint is
/// the same; [`QuinticError::InvalidDuration`] when a rest-to-rest duration exceeds
/// [`MAX_DURATION`]; [`QuinticError::NotCertified`] if not even the seed can be certified
/// (rounding at extreme inputs).
pub fn smooth(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
    options: &SplineOptions,
) -> Result<Spline, QuinticError> {
    smooth_coupled(waypoints, limits, &[], options)
}

/// Most a waypoint may break a coupling of [`smooth_coupled`] (rad).
pub const SMOOTH_COUPLING_TOLERANCE: f64 = 1e-9;

/// [`smooth`] that keeps linear `couplings` between the joints along the whole motion (the
/// paper's tool held vertical: `theta2 + theta3 + theta4` and `theta5 - theta1` constant).
/// Every waypoint keeps them, so the motion keeps them iff every knot velocity and
/// acceleration does (`Σ c_j v_kj = 0`, `Σ c_j a_kj = 0`: each piece is linear in its end
/// states and all joints share its duration). The seeds' knot states are projected onto
/// the couplings' null space before they are certified, and each subproblem solves the
/// couplings for one joint each (as [`optimal`] does), so every iterate keeps them exactly.
/// No couplings: [`smooth`] itself.
///
/// # Errors
/// As [`smooth`]; [`QuinticError::LengthMismatch`] for a coupling without one coefficient
/// per joint; [`QuinticError::CouplingViolated`] for a waypoint that breaks a coupling by
/// more than [`SMOOTH_COUPLING_TOLERANCE`].
pub fn smooth_coupled(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
    couplings: &[LinearCoupling],
    options: &SplineOptions,
) -> Result<Spline, QuinticError> {
    let every: Vec<usize> = (0..waypoints.len()).collect();
    check_couplings(
        waypoints,
        &every,
        limits.len(),
        couplings,
        SMOOTH_COUPLING_TOLERANCE,
    )?;
    if limits.iter().all(|l| l.position.is_none()) {
        return smooth_within(waypoints, limits, couplings, options);
    }
    options.validate()?;
    let started = Instant::now();
    // The input's own errors first (a waypoint outside its range among them).
    distinct_knots(waypoints, limits)?;
    let unranged: Vec<Limits> = limits
        .iter()
        .map(|l| Limits {
            position: None,
            ..*l
        })
        .collect();
    let free = smooth_within(waypoints, &unranged, couplings, options)?;
    if free.within_range(limits) {
        return Ok(free);
    }
    let remaining = SplineOptions {
        max_wall_time: options
            .max_wall_time
            .map(|budget| budget.saturating_sub(started.elapsed())),
        ..*options
    };
    smooth_within(waypoints, limits, couplings, &remaining)
}

/// Each coupling has one coefficient per joint (`dof`) and the waypoints `at` (indices of
/// `waypoints`) keep it within `tolerance` (rad).
pub(crate) fn check_couplings(
    waypoints: &[Vec<f64>],
    at: &[usize],
    dof: usize,
    couplings: &[LinearCoupling],
    tolerance: f64,
) -> Result<(), QuinticError> {
    for (c, coupling) in couplings.iter().enumerate() {
        if coupling.coefficients.len() != dof {
            return Err(QuinticError::LengthMismatch {
                field: format!("couplings[{c}].coefficients"),
                expected: dof,
                found: coupling.coefficients.len(),
            });
        }
        for &k in at {
            // A waypoint of another length is the waypoints' own error, reported later.
            let Some(w) = waypoints.get(k).filter(|w| w.len() == dof) else {
                continue;
            };
            let residual = coupling.residual(w);
            if residual.is_nan() || residual.abs() > tolerance {
                return Err(QuinticError::CouplingViolated {
                    coupling: c,
                    waypoint: k,
                    residual,
                    tolerance,
                });
            }
        }
    }
    Ok(())
}

/// [`smooth_coupled`] with every iterate kept within the position ranges.
fn smooth_within(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
    couplings: &[LinearCoupling],
    options: &SplineOptions,
) -> Result<Spline, QuinticError> {
    options.validate()?;
    let started = Instant::now();
    let (distinct, map) = distinct_knots(waypoints, limits)?;
    let (mut current, seed_kind, rest_to_rest_total) = seed(&distinct, limits, couplings)?;
    let seed_total = current.total();
    let m = current.h.len();
    let layout = subproblem::Layout {
        m,
        dof: current.dof,
        free_positions: false,
    };

    let mut rho = options.initial_trust_radius;
    let mut iterations = 0;
    let mut accepted_steps = 0;
    let mut solver_failures = 0;
    let mut stop = if m == 1 {
        StopReason::SinglePiece
    } else {
        StopReason::IterationLimit
    };
    let mut counts = SolveCounts::default();
    // The certified total after every subproblem, the seed's first.
    let mut history = vec![seed_total];
    while m > 1 && iterations < options.max_iterations {
        let deadline = options.max_wall_time.map(|budget| started + budget);
        if deadline.is_some_and(|d| Instant::now() >= d) {
            stop = StopReason::WallTimeLimit;
            break;
        }
        if rho < options.min_trust_radius {
            stop = StopReason::TrustRegionCollapsed;
            break;
        }
        iterations += 1;
        let Some(step) = subproblem::solve_counted(
            &current,
            limits,
            rho,
            options,
            deadline,
            None,
            couplings,
            &mut counts,
        ) else {
            solver_failures += 1;
            rho *= REJECT_FACTOR;
            continue;
        };
        if step.converged {
            stop = StopReason::Converged;
            break;
        }
        let total = current.total();
        let try_step = |y: &[f64]| {
            subproblem::apply(&current, y, limits, &layout, None)
                .certified(limits)
                .filter(|next| next.total() < total)
        };
        let (accepted, fraction) = first_accepted(&step.candidates, try_step);
        match accepted {
            Some(next) => {
                let actual = (total - next.total()) / total;
                rho = trust_radius_after(rho, fraction, actual / step.predicted);
                current = next;
                accepted_steps += 1;
            }
            None => rho *= REJECT_FACTOR,
        }
        history.push(current.total());
        if stalled(&history, options) {
            stop = StopReason::Stalled;
            break;
        }
    }

    build(
        waypoints,
        &distinct,
        &map,
        &current,
        limits,
        SplineReport {
            seed: seed_kind,
            seed_total,
            rest_to_rest_total,
            iterations,
            accepted_steps,
            solver_failures,
            stop,
            limit_ratio: f64::NAN,
            projected_waypoints: 0,
        },
    )
    .map(|spline| Spline { counts, ..spline })
}

/// The [`Spline`] of a certified iterate, certified once more on the trajectory itself.
fn build(
    waypoints: &[Vec<f64>],
    distinct: &[Vec<f64>],
    map: &[usize],
    it: &Iterate,
    limits: &[Limits],
    mut report: SplineReport,
) -> Result<Spline, QuinticError> {
    let dof = it.dof;
    let rows = |flat: &[f64]| -> Vec<Vec<f64>> { flat.chunks(dof).map(<[f64]>::to_vec).collect() };
    let (v, a) = (rows(&it.v), rows(&it.a));
    let trajectory = Trajectory::new(distinct, &it.h, Some(&v), Some(&a))?;
    let mut ratio = 0.0_f64;
    for seg in trajectory.segments() {
        ratio = ratio.max(seg.limit_ratio(limits)?);
    }
    if ratio > 1.0 {
        return Err(QuinticError::NotCertified { limit_ratio: ratio });
    }
    report.limit_ratio = ratio;
    let starts = trajectory.segment_starts();
    let total = trajectory.total_duration();
    let knot_time = |k: usize| if k < starts.len() { starts[k] } else { total };
    let knot_times: Vec<f64> = map.iter().map(|&k| knot_time(k)).collect();
    let durations = map
        .windows(2)
        .map(|w| if w[0] == w[1] { 0.0 } else { it.h[w[0]] })
        .collect();
    Ok(Spline {
        waypoints: waypoints.to_vec(),
        durations,
        knot_times,
        velocities: map.iter().map(|&k| v[k].clone()).collect(),
        accelerations: map.iter().map(|&k| a[k].clone()).collect(),
        trajectory,
        report,
        counts: SolveCounts::default(),
    })
}
