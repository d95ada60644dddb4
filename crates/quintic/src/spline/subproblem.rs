//! One convex subproblem of the sequential convex programme: the limit constraints
//! linearised at the current spline, a box trust region, solved by `clarabel`.
//!
//! Variables (scaled so that every one is O(1)): per piece `i` the relative change of its
//! rate `w_i = Δ(1/h_i) / (1/h_i)`, so that the new duration is `h_i / (1 + w_i)` (fixed
//! knots; with free knots the relative duration change `u_i = Δh_i / h_i`, `h_i (1 + u_i)`);
//! per interior knot `k` and joint `j` the velocity change `Δv_kj / vmax_j` and the
//! acceleration change `Δa_kj / amax_j`. The objective is the relative change of the total
//! time to second order (fixed knots: `Σ h_i (-w_i + w_i²) / T`, the expansion of
//! `Σ h_i / (1 + w_i)`; free knots: the linear `Σ h_i u_i / T`), plus a small proximal term
//! `PROXIMAL_WEIGHT / (2 m) |x|²` over the QP's columns `x` that makes the solution unique
//! (`x = y`, except that with free knots under couplings the variables the couplings solve
//! for are not columns: `Elimination`).
//!
//! Why rates: the dominant terms of a piece's velocity, acceleration and jerk are
//! `d Bd⁽ⁿ⁾(s) h⁻ⁿ`, which are `d Bd⁽ⁿ⁾ σⁿ` in the rate `σ = 1 / h`: linear for the
//! velocity, with a third of the curvature (relative to the value) for the acceleration and
//! half for the jerk. The linearisation is the same at the current point (`w = -u` to first
//! order); the step lands where the model is closer to the truth. Measured on experiment 2
//! (fixed knots): 18 → 11 subproblems and 87 → 53 QP solves (jerk limit: 26 → 17, 116 → 73)
//! for the same optimum (3.4084 s, 3.6403 s). Every
//! row is one collocation constraint `±(g + ∇g · S y) <= L`, divided by the limit `L`; a row
//! that cannot become active anywhere in the box (`±g + ρ Σ |∇g S| < L`) is left out, which
//! does not change the subproblem. With fixed knots a collocation row whose current value
//! points away from its limit (`±g < 0`) is left out too (the cutting planes of the
//! correction rounds keep both signs): on experiment 2 that saves a quarter of the rows
//! for the same totals. Knot velocities and accelerations are bounded exactly by
//! the box (they are variables); those the couplings solve for by rows of their limits,
//! where the box of the kept variables can reach them. A joint's position range (fixed knots)
//! is a row family of its own, `|q(s) - centre| <= half-width` at the same phases (the
//! extrema from the velocity's quartic); a knot at the range's edge keeps velocity 0 and an
//! inward acceleration through its box.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::basis::{Order, PIECE_VARIABLES, Piece, abs_max};
use super::{Iterate, LinearCoupling, SolveCounts, SplineOptions};
use crate::{Limits, MIN_DURATION, RANGE_TOLERANCE};

/// Weight of the proximal term (relative to the linear objective of one piece).
const PROXIMAL_WEIGHT: f64 = 1e-3;

/// Largest relative shrink of one duration in one step (`u_i >= -MAX_SHRINK`): keeps every
/// duration positive whatever the trust radius.
const MAX_SHRINK: f64 = 0.5;

/// A linearised model that exceeds its limit by more than this relative amount after a
/// solve gets a cutting-plane row at its peak phase.
const CUT_TOLERANCE: f64 = 1e-7;

/// Largest share of its reach inside the box by which a clearance row below its margin
/// asks the step to recover.
const CLEARANCE_PUSH: f64 = 0.5;

/// Relative accuracy asked of clarabel (gap and feasibility) for fixed knots; the
/// certificate does not depend on it, only the quality of a step does. Measured
/// (callgrind, experiment 2 with and without the jerk limit, rate variables, before the
/// time-allocation seed): 1e-5 2.59 G instructions, 1e-4 2.45 G, 1e-3 1.96 G, 1e-2 1.47 G;
/// the totals agree to 1e-4 s down to 1e-3 (3.4085 s, 3.6402 s) and lose 1e-3 s at 1e-2.
/// With the seed: 1e-3 1.515 G, 3e-3 1.279 G for 3.4088 s and 3.6405 s, within the stall
/// rule's own 1e-4 relative; on the synthetic sweeps of 25 and 50 waypoints 3e-3 takes 8 %
/// and 18 % fewer interior-point iterations than 1e-3 for totals within 2e-4 relative.
const SOLVER_TOLERANCE: f64 = 3e-3;

/// Ruiz equilibration rounds of clarabel's set-up for fixed knots (its default 10, kept
/// for free knots). Measured (callgrind, experiment 2 with and without the jerk limit):
/// 10 rounds 0.978 G instructions (each round a pass over the KKT data, 8 % of the
/// instructions at 10), 2 rounds 0.881 G, 1 round 0.826 G (fewer interior-point
/// iterations, 677 against 798), none 0.919 G; on the 25-waypoint sine sweep 3.580 G,
/// 3.108 G, 2.830 G; the totals within 2e-4 relative. One round would be cheaper still,
/// but the `optimal` run seeded from it then breaks the stall test of
/// `tests/spline_optimal.rs` (the patient run stops one subproblem before the stalling
/// one), so two.
const EQUILIBRATION_ROUNDS: u32 = 2;

/// Relative accuracy asked of clarabel for free knots (the clearance rows). Measured over
/// the motion study's `optimal` plans (session 16, before the backtracked steps): 1e-7
/// 465 k interior-point iterations, 1e-5 387 k, 1e-4 318 k, 1e-3 268 k; the summed totals
/// -0.02 %, +0.09 % and +0.32 % against 1e-7, and at 1e-4 experiment 2 ends at 2.3210 s
/// instead of 2.2443 s (a different local optimum; 2.2759 s at 1e-5).
const FREE_SOLVER_TOLERANCE: f64 = 1e-5;

/// Correction rounds of a fixed-knot subproblem stop once the uniform time scale that
/// certifies the trial step is at most `1 + CORRECTION_ENOUGH × predicted decrease`.
const CORRECTION_ENOUGH: f64 = 0.1;

/// `+1` where `q` (rad) lies at the upper edge of `l`'s position range (within
/// [`RANGE_TOLERANCE`]), `-1` at the lower edge, `None` inside it or without a range.
fn range_edge(l: &Limits, q: f64) -> Option<f64> {
    let (lo, hi) = l.position?;
    if q >= hi - RANGE_TOLERANCE {
        Some(1.0)
    } else if q <= lo + RANGE_TOLERANCE {
        Some(-1.0)
    } else {
        None
    }
}

/// A [`Layout`] accessor: the variable of knot `k`, joint `j`, if any.
type ColumnOf = fn(&Layout, usize, usize) -> Option<usize>;

/// Where the variables of a spline with `m` pieces and `dof` joints live in `y`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Number of pieces.
    pub m: usize,
    /// Number of joints.
    pub dof: usize,
    /// Whether the interior knot positions are variables too.
    pub free_positions: bool,
}

impl Layout {
    /// Total number of variables.
    pub(crate) fn len(&self) -> usize {
        let per_knot = if self.free_positions { 3 } else { 2 };
        self.m + per_knot * (self.m - 1) * self.dof
    }

    /// Index of the position variable of knot `k`, joint `j` (none at the ends, or when
    /// positions are fixed).
    pub(crate) fn position(&self, k: usize, j: usize) -> Option<usize> {
        (self.free_positions && k > 0 && k < self.m)
            .then(|| self.m + (2 * (self.m - 1) + k - 1) * self.dof + j)
    }

    /// The variables of piece `i`, joint `j`, in the order of [`super::basis::Sensitivity`].
    pub(crate) fn piece_columns(&self, i: usize, j: usize) -> [Option<usize>; PIECE_VARIABLES] {
        [
            Some(i),
            self.velocity(i, j),
            self.velocity(i + 1, j),
            self.acceleration(i, j),
            self.acceleration(i + 1, j),
            self.position(i, j),
            self.position(i + 1, j),
        ]
    }

    /// Whether the duration variables are relative changes of the rates `1 / h`
    /// (`h' = h / (1 + w)`) instead of the durations (`h' = h (1 + u)`).
    pub(crate) fn rate_durations(&self) -> bool {
        !self.free_positions
    }

    /// The duration after a step `y` of its variable.
    pub(crate) fn new_duration(&self, h: f64, y: f64) -> f64 {
        let next = if self.rate_durations() {
            h / (1.0 + y)
        } else {
            h * (1.0 + y)
        };
        next.max(MIN_DURATION)
    }

    /// The relative decrease of the total time of a step `y` from durations `h`.
    pub(crate) fn predicted_decrease(&self, h: &[f64], y: &[f64]) -> f64 {
        let total: f64 = h.iter().sum();
        let next: f64 = h
            .iter()
            .zip(y)
            .map(|(&hi, &yi)| self.new_duration(hi, yi))
            .sum();
        (total - next) / total
    }

    /// Index of the velocity variable of knot `k`, joint `j` (none at the two ends).
    pub(crate) fn velocity(&self, k: usize, j: usize) -> Option<usize> {
        (k > 0 && k < self.m).then(|| self.m + (k - 1) * self.dof + j)
    }

    /// Index of the acceleration variable of knot `k`, joint `j` (none at the two ends).
    pub(crate) fn acceleration(&self, k: usize, j: usize) -> Option<usize> {
        (k > 0 && k < self.m).then(|| self.m + (self.m - 1 + k - 1) * self.dof + j)
    }
}

/// The solution of one subproblem.
#[derive(Debug, Clone)]
pub(crate) struct Step {
    /// Scaled steps `y` to try in order: the last corrected solution, then (if different)
    /// the uncorrected one (a corrected subproblem may trade time for feasibility).
    pub candidates: Vec<Vec<f64>>,
    /// Relative decrease of the total time predicted by the uncorrected subproblem,
    /// `-Σ h_i u_i / T` (>= 0 up to solver accuracy: `y = 0` is feasible).
    pub predicted: f64,
    /// The programme has converged: the uncorrected step predicts less than
    /// [`SplineOptions::tolerance`] and lies inside the trust region (every `|y|` below
    /// [`BOX_INTERIOR`] times the radius), so it is the linearised problem's own optimum,
    /// not one the radius holds back. (The correction rounds are then skipped.)
    pub converged: bool,
}

/// A step whose every `|y|` is below this fraction of the trust radius lies inside the
/// trust region. Where a step lies at its edge, a small prediction can mean a small
/// radius rather than an optimum: on a dense 54-waypoint path of the motion study (arm
/// seed 33) the prediction fell below 1e-3 at a radius of 0.125 with the step at 0.966 of
/// it, and stopping there left `smooth` 2.4 % slower.
const BOX_INTERIOR: f64 = 0.9;

/// Builds and solves the subproblem at `it` with trust radius `rho`. `None` when the solver
/// does not report a solution (numerical trouble, iteration or time limit).
///
/// Correction rounds (at most [`SplineOptions::max_cut_rounds`]): the trial spline
/// `it + S y` is evaluated exactly. Where a true peak (exact extrema of the trial piece)
/// exceeds its limit by more than `CUT_TOLERANCE`, a row is added at that phase (a cutting
/// plane: the collocation rows only sample "for every phase `s`"), and every collocation
/// row's bound is shifted by the linearisation error at the trial point (a second-order
/// correction: `g(x + d) - g(x) - ∇g d` is kept as a constant). The subproblem is then
/// solved again; the last solution whose subproblem the solver solved is returned.
///
/// The QP solves, interior-point iterations and rows it used are added to `counts`.
/// `fixed_couplings` are solved for with fixed knots (`free` is `None`); free knots bring
/// their own.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_counted(
    it: &Iterate,
    limits: &[Limits],
    rho: f64,
    options: &SplineOptions,
    deadline: Option<std::time::Instant>,
    free: Option<&FreeKnots<'_>>,
    fixed_couplings: &[super::LinearCoupling],
    counts: &mut SolveCounts,
) -> Option<Step> {
    let layout = Layout {
        m: it.h.len(),
        dof: it.dof,
        free_positions: free.is_some(),
    };
    let n = layout.len();
    let total: f64 = it.h.iter().sum();
    // Variable scales S and the box.
    let mut scale = vec![0.0; n];
    let mut lower = vec![0.0; n];
    let mut upper = vec![0.0; n];
    // The limits alone (no trust region) of the knot velocities and accelerations, in the
    // same units: the bounds of a variable the couplings eliminate.
    let mut limit_bounds = vec![(f64::NEG_INFINITY, f64::INFINITY); n];
    let rate = layout.rate_durations();
    for (i, &h) in it.h.iter().enumerate() {
        scale[i] = if rate { -h } else { h };
        lower[i] = -rho.min(MAX_SHRINK);
        upper[i] = rho;
    }
    for k in 1..layout.m {
        for (j, l) in limits.iter().enumerate() {
            let states = [
                (layout.velocity(k, j), it.velocity(k, j), l.velocity),
                (
                    layout.acceleration(k, j),
                    it.acceleration(k, j),
                    l.acceleration,
                ),
            ];
            for (column, value, limit) in states {
                if let Some(c) = column {
                    scale[c] = limit;
                    limit_bounds[c] = (
                        ((-limit - value) / limit).min(0.0),
                        ((limit - value) / limit).max(0.0),
                    );
                    lower[c] = (-rho).max(limit_bounds[c].0);
                    upper[c] = rho.min(limit_bounds[c].1);
                }
            }
            // A fixed knot at the edge of its joint's range: any velocity there takes the
            // joint out on one side, and an acceleration away from the range's inside on
            // both; so the velocity stays 0 and the acceleration points inward (rows at
            // phases near the knot could only chase that limit).
            if free.is_none()
                && let Some(edge) = range_edge(l, it.p[k * layout.dof + j])
                && let (Some(cv), Some(ca)) = (layout.velocity(k, j), layout.acceleration(k, j))
            {
                let (v, a) = (it.velocity(k, j), it.acceleration(k, j));
                lower[cv] = (-v / l.velocity).min(0.0).max(lower[cv]);
                upper[cv] = (-v / l.velocity).max(0.0).min(upper[cv]);
                if v == 0.0 {
                    (lower[cv], upper[cv]) = (0.0, 0.0);
                }
                let inward = -a / l.acceleration;
                if edge > 0.0 {
                    upper[ca] = upper[ca].min(inward.max(0.0)).max(lower[ca]);
                } else {
                    lower[ca] = lower[ca].max(inward.min(0.0)).min(upper[ca]);
                }
            }
        }
    }

    if let Some(f) = free {
        for k in 1..layout.m {
            for j in 0..layout.dof {
                if let Some(c) = layout.position(k, j) {
                    scale[c] = f.position_scale[j];
                    lower[c] = -rho;
                    upper[c] = rho;
                }
            }
        }
    }

    // The couplings solved for some joints (their variables are combinations of the others'
    // in the QP, so the couplings hold for every step): free knots' own, or the fixed
    // knots' `fixed_couplings` (their velocities and accelerations alone).
    let couplings = free.map_or(fixed_couplings, |f| f.couplings);
    let elimination = Elimination::new(&layout, couplings, &scale);
    let mut rows = Rows::default();
    match elimination {
        None => {
            for c in 0..n {
                rows.push(&[(c, 1.0)], upper[c]);
                rows.push(&[(c, -1.0)], -lower[c]);
            }
        }
        Some(e) => {
            // The box of the kept variables is the trust region; an eliminated variable
            // keeps only its limit (knot velocity or acceleration), where it can be reached.
            for c in 0..n {
                match e.column[c] {
                    Some(col) => {
                        rows.push(&[(col, 1.0)], upper[c]);
                        rows.push(&[(col, -1.0)], -lower[c]);
                    }
                    None => {
                        let reach: f64 = e.terms[c].iter().map(|t| rho * t.1.abs()).sum();
                        let (below, above) = limit_bounds[c];
                        for (sign, bound) in [(1.0, above), (-1.0, -below)] {
                            if bound < reach {
                                let entries: Vec<(usize, f64)> =
                                    e.terms[c].iter().map(|&(col, f)| (col, sign * f)).collect();
                                rows.push(&entries, bound);
                            }
                        }
                    }
                }
            }
            rows.elimination = Some(e);
        }
    }
    let implied = implied_limits(couplings, limits);
    let grid: Vec<f64> = (1..=options.collocation_points)
        .map(|g| g as f64 / (options.collocation_points + 1) as f64)
        .collect();
    // Fixed knots keep only the rows on the side each value faces (see `add_collocation_rows`).
    let facing_only = free.is_none();
    let mut constraints = Vec::with_capacity(layout.m * layout.dof * 3);
    for i in 0..layout.m {
        for (j, l) in limits.iter().enumerate() {
            let piece = it.piece(i, j);
            let cols = layout.piece_columns(i, j);
            let mut orders = vec![
                (Order::Velocity, l.velocity, 0.0),
                (Order::Acceleration, l.acceleration, 0.0),
            ];
            if let Some(jerk) = l.jerk {
                orders.push((Order::Jerk, jerk, 0.0));
            }
            orders.retain(|&(order, ..)| !implied[j][order as usize - 1]);
            // A position range as `|q(s) - centre| <= half-width` (fixed knots: the free
            // knots' own positions are certified by the acceptance test alone).
            if let Some((lo, hi)) = l.position
                && free.is_none()
                && hi > lo
            {
                // The rows keep half the acceptance's allowance inside the range: no time
                // scale repairs a position, so a step the model lets out is lost.
                let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo) + 0.5 * RANGE_TOLERANCE);
                orders.push((Order::Position, half, it.p[i * layout.dof + j] - centre));
            }
            for (order, limit, offset) in orders {
                let c = Constraint {
                    piece,
                    segment: i,
                    joint: j,
                    order,
                    limit,
                    offset,
                    cols,
                };
                let (critical, count) = piece.critical_phases(order);
                let ends: &[f64] = if order == Order::Jerk {
                    &[0.0, 1.0]
                } else {
                    &[]
                };
                for &s in grid.iter().chain(&critical[..count]).chain(ends) {
                    add_collocation_rows(
                        &mut rows,
                        constraints.len(),
                        &c,
                        s,
                        &scale,
                        rho,
                        facing_only,
                    );
                }
                constraints.push(c);
            }
        }
    }

    if let Some(f) = free {
        add_clearance_rows(&mut rows, it, &layout, f, &scale, rho);
    }

    // The QP's columns: every variable, or the kept ones (the durations first in both).
    let columns = rows.elimination.as_ref().map_or(n, |e| e.columns);
    let mut q = vec![0.0; columns];
    for (i, &h) in it.h.iter().enumerate() {
        q[i] = h / total;
    }
    let mu = PROXIMAL_WEIGHT / layout.m as f64;
    let mut diag = vec![mu; columns];
    if rate {
        // Σ h / (1 + w) = Σ h (1 - w + w² - ...): the exact second-order objective.
        for (i, &h) in it.h.iter().enumerate() {
            q[i] = -h / total;
            diag[i] += 2.0 * h / total;
        }
    }
    let p = CscMatrix::new(
        columns,
        columns,
        (0..=columns).collect(),
        (0..columns).collect(),
        diag,
    );
    // `best` and `first` (with its predicted decrease) in the variables of `layout`;
    // `columns_of_best` in the QP's.
    let mut best: Option<Vec<f64>> = None;
    let mut columns_of_best: Vec<f64>;
    let mut first: Option<(Vec<f64>, f64)> = None;
    let accuracy = if free.is_some() {
        Accuracy {
            tolerance: FREE_SOLVER_TOLERANCE,
            equilibration_rounds: DefaultSettings::<f64>::default().equilibrate_max_iter,
        }
    } else {
        Accuracy {
            tolerance: SOLVER_TOLERANCE,
            equilibration_rounds: EQUILIBRATION_ROUNDS,
        }
    };
    for round in 0..=options.max_cut_rounds {
        match solve_qp(&p, &q, &rows, columns, accuracy, options, deadline, counts) {
            Some(x) => {
                let y = match &rows.elimination {
                    Some(e) => e.expand(&x),
                    None => x.clone(),
                };
                if first.is_none() {
                    // Converged: the caller stops on this prediction, so the correction
                    // rounds would refine a step that is never taken.
                    let predicted = layout.predicted_decrease(&it.h, &y);
                    let inside = y.iter().all(|v| v.abs() < BOX_INTERIOR * rho);
                    if predicted < options.tolerance && inside {
                        return Some(Step {
                            candidates: vec![y],
                            predicted,
                            converged: true,
                        });
                    }
                    first = Some((y.clone(), predicted));
                }
                best = Some(y);
                columns_of_best = x;
            }
            // A corrected subproblem can be infeasible: keep the last solution.
            None if best.is_some() => break,
            None => return None,
        }
        if round == options.max_cut_rounds {
            break;
        }
        let y = best.as_deref().unwrap_or_default();
        let trial = apply(it, y, limits, &layout, free);
        // Cutting planes at true peaks over their limits.
        let mut violated = false;
        for (index, c) in constraints.iter().enumerate() {
            let piece = trial.piece(c.segment, c.joint);
            let zero = [0.0; PIECE_VARIABLES];
            let mut m = piece.model_poly(c.order as usize, &zero);
            m[0] += c.offset;
            let (s, value) = abs_max(&m, c.order);
            let at_knot = c.order != Order::Jerk && (s <= 0.0 || s >= 1.0);
            let over = match c.order {
                Order::Position => value > c.limit,
                _ => value > c.limit * (1.0 + CUT_TOLERANCE),
            };
            if over && !at_knot {
                violated = true;
                add_collocation_rows(&mut rows, index, c, s, &scale, rho, false);
            }
        }
        // The clearance rows: violated at the trial point?
        let mut clearances = Vec::new();
        if let Some(f) = free {
            let mut q = vec![0.0; layout.dof];
            for r in &rows.clearance {
                for (j, qj) in q.iter_mut().enumerate() {
                    *qj = trial.p[r.piece * layout.dof + j]
                        + trial.piece(r.piece, j).position_sensitivity(r.phase).value;
                }
                let truth = f.constraint.channel_clearance(r.channel, &q) - f.margin;
                violated |= truth.is_nan() || truth < 0.0;
                clearances.push(truth);
            }
        }
        if !violated {
            break;
        }
        // Fixed knots: stop correcting once the time scaling that certifies the trial
        // would give back less than `CORRECTION_ENOUGH` of the predicted decrease.
        if free.is_none() {
            let predicted = layout.predicted_decrease(&it.h, y);
            if trial
                .required_scale(limits)
                .is_ok_and(|lambda| lambda <= 1.0 + CORRECTION_ENOUGH * predicted)
                && trial.within_range(limits).unwrap_or(false)
            {
                break;
            }
        }
        // Second-order correction of the clearance rows: keep `c(x + d) - c(x) - ∇c d`
        // (their entries are in the QP's columns).
        for (r, &truth) in rows.clearance.iter().zip(&clearances) {
            let model = r.clearance
                - r.entries
                    .iter()
                    .map(|&(c, a)| a * columns_of_best[c])
                    .sum::<f64>();
            if truth.is_finite() {
                rows.b[r.row] = r.base + (truth - model);
            }
        }
        // Second-order correction of every collocation row at the trial point.
        for r in 0..rows.info.len() {
            let RowInfo {
                row,
                constraint,
                phase,
                sign,
                base,
            } = rows.info[r];
            let c = &constraints[constraint];
            let delta = c.delta(y, &scale);
            let lin = c.piece.sensitivity(c.order, phase);
            let model = lin.value + lin.grad.iter().zip(delta).map(|(g, d)| g * d).sum::<f64>();
            let truth = trial
                .piece(c.segment, c.joint)
                .sensitivity(c.order, phase)
                .value;
            rows.b[row] = base - sign * (truth - model) / c.limit;
        }
    }
    let last = best?;
    let (first, predicted) = first?;
    let mut candidates = vec![last];
    if candidates[0] != first {
        candidates.push(first);
    }
    Some(Step {
        candidates,
        predicted,
        converged: false,
    })
}

/// `it + S y`: durations `h (1 + u)` (kept >= [`MIN_DURATION`]), knot velocities
/// `v + vmax w` and accelerations `a + amax z`.
pub(crate) fn apply(
    it: &Iterate,
    y: &[f64],
    limits: &[Limits],
    layout: &Layout,
    free: Option<&FreeKnots<'_>>,
) -> Iterate {
    let mut next = it.clone();
    for (i, h) in next.h.iter_mut().enumerate() {
        *h = layout.new_duration(*h, y[i]);
    }
    for k in 1..layout.m {
        for (j, l) in limits.iter().enumerate() {
            if let Some(c) = layout.velocity(k, j) {
                next.v[k * layout.dof + j] += l.velocity * y[c];
            }
            if let Some(c) = layout.acceleration(k, j) {
                next.a[k * layout.dof + j] += l.acceleration * y[c];
            }
            if let (Some(c), Some(f)) = (layout.position(k, j), free) {
                next.p[k * layout.dof + j] += f.position_scale[j] * y[c];
            }
        }
    }
    if free.is_some() {
        next.refresh_displacements();
    }
    next
}

/// The free-knot extension of the subproblem: a configuration constraint sampled along
/// every piece, linear couplings between joints, and the scale of the position variables.
pub(crate) struct FreeKnots<'a> {
    /// The constraint over configurations (clearance >= 0).
    pub constraint: &'a dyn super::ConfigConstraint,
    /// Linear equalities between joints.
    pub couplings: &'a [super::LinearCoupling],
    /// Phases of every piece where the clearance is linearised.
    pub phases: Vec<f64>,
    /// Further phases per piece (e.g. where its sampled clearance has a local minimum).
    pub piece_phases: Vec<Vec<f64>>,
    /// Per joint, the unit of a position step (rad).
    pub position_scale: Vec<f64>,
    /// The clearance the rows ask for (`c(q) >= margin`).
    pub margin: f64,
}

/// Rows `-(c(q) - margin + ∇c · Δq(s)) <= 0` of the linearised clearance at every phase of every
/// piece (left out where they cannot become active inside the box).
fn add_clearance_rows(
    rows: &mut Rows,
    it: &Iterate,
    layout: &Layout,
    f: &FreeKnots<'_>,
    scale: &[f64],
    rho: f64,
) {
    let dof = layout.dof;
    let mut q = vec![0.0; dof];
    let mut grad = vec![0.0; dof];
    let mut sens = Vec::with_capacity(dof);
    for i in 0..layout.m {
        let extra = f.piece_phases.get(i).map_or(&[][..], Vec::as_slice);
        for &s in f.phases.iter().chain(extra) {
            sens.clear();
            for (j, qj) in q.iter_mut().enumerate() {
                let ps = it.piece(i, j).position_sensitivity(s);
                *qj = it.p[i * dof + j] + ps.value;
                sens.push(ps);
            }
            for channel in 0..f.constraint.channels() {
                let c0 = f.constraint.channel_clearance(channel, &q) - f.margin;
                f.constraint.channel_gradient(channel, &q, &mut grad);
                if !c0.is_finite() || grad.iter().any(|g| !g.is_finite()) {
                    continue;
                }
                let mut entries: Vec<(usize, f64)> = Vec::with_capacity(1 + 6 * dof);
                for (j, ps) in sens.iter().enumerate() {
                    for (col, &g) in layout.piece_columns(i, j).iter().zip(&ps.grad) {
                        if let Some(c) = *col {
                            let coef = -grad[j] * g * scale[c];
                            match entries.iter_mut().find(|e| e.0 == c) {
                                Some(e) => e.1 += coef,
                                None => entries.push((c, coef)),
                            }
                        }
                    }
                }
                let entries = rows.reduced(&entries);
                let reach: f64 = entries.iter().map(|e| rho * e.1.abs()).sum();
                if c0 - reach > 0.0 {
                    continue;
                }
                // Below the margin the row asks for a recovery, at most CLEARANCE_PUSH of what
                // the box can reach (so that the row stays feasible inside it).
                let base = c0.max(-CLEARANCE_PUSH * reach);
                rows.clearance.push(ClearanceRow {
                    row: rows.b.len(),
                    piece: i,
                    phase: s,
                    channel,
                    clearance: c0,
                    base,
                    entries: entries.clone(),
                });
                rows.push(&entries, base);
            }
        }
    }
}

/// The couplings solved for some joints: every variable of a [`Layout`] as a combination
/// of the QP's columns. Each coupling `Σ c_j x_j = offset` (in reduced row echelon form, by
/// Gauss-Jordan elimination with the largest coefficient as pivot, the last joint on a
/// tie) gives one pivot joint whose position, velocity and acceleration steps at every
/// interior knot follow from the other joints' of that knot. The couplings then hold
/// exactly for every step, without equality rows, and the QP loses those variables
/// (on the tool's two couplings of the pipeline, 30 of 81 columns and 30 equality rows
/// of experiment 2's five-knot QPs). The trust region is the box of the kept variables;
/// an eliminated knot velocity or acceleration keeps its limit as a row where the box can
/// reach it.
#[derive(Debug)]
struct Elimination {
    /// Per variable of the layout, its QP column (none for an eliminated one).
    column: Vec<Option<usize>>,
    /// Per variable of the layout, the QP columns and factors it equals.
    terms: Vec<Vec<(usize, f64)>>,
    /// Number of QP columns.
    columns: usize,
}

/// A coupling row whose largest remaining coefficient is below this (relative to its
/// largest one) depends on the rows before it and is left out.
const PIVOT_TOLERANCE: f64 = 1e-9;

impl Elimination {
    /// The elimination of `couplings` for `layout` (free or fixed positions) with the variable
    /// scales `scale` (positive: limits and position units; a zero or non-finite scale of
    /// an eliminated variable would make its factors non-finite, which [`solve_qp`]
    /// refuses); `None` when there is nothing to eliminate (no couplings, or only zero
    /// ones, which every step keeps). A coupling nearly dependent on the ones before it
    /// (by more than `PIVOT_TOLERANCE`) is still solved for: its factors are then large,
    /// but every coupling holds.
    fn new(layout: &Layout, couplings: &[LinearCoupling], scale: &[f64]) -> Option<Elimination> {
        let dof = layout.dof;
        if couplings.is_empty() {
            return None;
        }
        // Gauss-Jordan on the coefficient rows: `pivot[j]` is the row solved for joint j.
        let mut rows: Vec<Vec<f64>> = couplings.iter().map(|c| c.coefficients.clone()).collect();
        let mut pivot: Vec<Option<usize>> = vec![None; dof];
        for r in 0..rows.len() {
            let size = couplings[r]
                .coefficients
                .iter()
                .fold(0.0f64, |m, c| m.max(c.abs()));
            let mut best: Option<(usize, f64)> = None;
            for (j, &c) in rows[r].iter().enumerate() {
                if pivot[j].is_none()
                    && c.abs() > PIVOT_TOLERANCE * size
                    && best.is_none_or(|(_, b)| c.abs() >= b)
                {
                    best = Some((j, c.abs()));
                }
            }
            let Some((p, _)) = best else {
                continue;
            };
            let d = rows[r][p];
            rows[r].iter_mut().for_each(|x| *x /= d);
            let solved = rows[r].clone();
            for (o, row) in rows.iter_mut().enumerate() {
                let f = row[p];
                if o != r && f != 0.0 {
                    row.iter_mut().zip(&solved).for_each(|(x, s)| *x -= f * s);
                }
            }
            pivot[p] = Some(r);
        }
        if pivot.iter().all(Option::is_none) {
            return None;
        }
        let n = layout.len();
        let mut column = vec![None; n];
        let mut columns = 0;
        let mut eliminated = vec![false; n];
        let kinds: [ColumnOf; 3] = [Layout::position, Layout::velocity, Layout::acceleration];
        for k in 1..layout.m {
            for kind in kinds {
                for (j, solved) in pivot.iter().enumerate() {
                    if let (Some(c), Some(_)) = (kind(layout, k, j), solved) {
                        eliminated[c] = true;
                    }
                }
            }
        }
        for (c, slot) in column.iter_mut().enumerate() {
            if !eliminated[c] {
                *slot = Some(columns);
                columns += 1;
            }
        }
        let mut terms: Vec<Vec<(usize, f64)>> = column
            .iter()
            .map(|col| col.map(|k| vec![(k, 1.0)]).unwrap_or_default())
            .collect();
        for k in 1..layout.m {
            for kind in kinds {
                for (p, solved) in pivot.iter().enumerate() {
                    let (Some(r), Some(cp)) = (*solved, kind(layout, k, p)) else {
                        continue;
                    };
                    // x_p = offset - Σ_{j kept} R_rj x_j, so Δx_p = -Σ R_rj Δx_j; in the
                    // scaled variables y = Δx / scale.
                    for (j, &coefficient) in rows[r].iter().enumerate() {
                        if j == p || pivot[j].is_some() || coefficient == 0.0 {
                            continue;
                        }
                        // Both exist: the same kind of variable at an interior knot, a kept
                        // joint (the proptest below checks every coupling on the result).
                        let cj = kind(layout, k, j).expect("interior knot, same kind");
                        let f = -coefficient * scale[cj] / scale[cp];
                        terms[cp].push((column[cj].expect("a kept joint"), f));
                    }
                }
            }
        }
        Some(Elimination {
            column,
            terms,
            columns,
        })
    }

    /// The step of every variable of the layout from the QP's solution `x`.
    fn expand(&self, x: &[f64]) -> Vec<f64> {
        self.terms
            .iter()
            .map(|t| t.iter().map(|&(c, f)| f * x[c]).sum())
            .collect()
    }
}

/// One limit of one piece and joint.
struct Constraint {
    /// The piece at the current spline.
    piece: Piece,
    segment: usize,
    joint: usize,
    order: Order,
    limit: f64,
    /// What the row's value adds to the piece's `order` derivative: for a position row
    /// the piece's start less its range's centre (fixed knots; `limit` is the half-width),
    /// 0 otherwise.
    offset: f64,
    /// Variable index of `h, v0, v1, a0, a1` (none for the fixed end states).
    cols: [Option<usize>; PIECE_VARIABLES],
}

impl Constraint {
    /// `[Δh, Δv0, Δv1, Δa0, Δa1, Δp0, Δp1]` of the scaled step `y`.
    fn delta(&self, y: &[f64], scale: &[f64]) -> [f64; PIECE_VARIABLES] {
        let mut delta = [0.0; PIECE_VARIABLES];
        for (d, col) in delta.iter_mut().zip(self.cols) {
            if let Some(k) = col {
                *d = y[k] * scale[k];
            }
        }
        delta
    }
}

/// A clearance row `Σ entries · y <= base`, for the second-order correction.
#[derive(Debug, Clone)]
struct ClearanceRow {
    row: usize,
    piece: usize,
    phase: f64,
    /// The constraint's channel ([`super::ConfigConstraint::channels`]).
    channel: usize,
    /// The clearance at the current spline.
    clearance: f64,
    /// The uncorrected bound (the clearance minus the margin, at least `-CLEARANCE_PUSH`
    /// times the row's reach).
    base: f64,
    entries: Vec<(usize, f64)>,
}

/// Where a collocation row came from, for the second-order correction.
#[derive(Debug, Clone, Copy)]
struct RowInfo {
    row: usize,
    constraint: usize,
    phase: f64,
    sign: f64,
    /// The uncorrected bound `1 - sign g / L` (clamped at 0).
    base: f64,
}

/// What clarabel is asked for in [`solve_qp`].
#[derive(Debug, Clone, Copy)]
struct Accuracy {
    /// Relative accuracy (gap and feasibility).
    tolerance: f64,
    /// Ruiz equilibration rounds of the set-up.
    equilibration_rounds: u32,
}

/// Which velocity, acceleration and jerk limits (`[joint][order - 1]`) of which joint a
/// two-joint coupling implies, so the QP needs no rows for them. With
/// `c_i q_i + c_j q_j = offset` held at every iterate (the elimination keeps the couplings
/// exactly), every derivative of joint `j` is `-c_i / c_j` times joint `i`'s, so joint `j`'s
/// limit `L_j` on it follows from joint `i`'s `L_i` wherever `L_i |c_i / c_j| <= L_j`: the
/// paper arm's `theta5 = theta1 + c` under Table 1's 150 against 120 deg/s (75 against
/// 50 deg/s²) leaves joint 5's rows to joint 1's. Of two joints that imply each other, the
/// later one is left out. Position ranges are never implied (the offset moves them), and the
/// certificate still checks every limit of every joint. The waypoints keep the couplings
/// only to the caller's tolerance ([`crate::SMOOTH_COUPLING_TOLERANCE`] by default), so a
/// left-out limit can be passed by that much over a piece: the certificate then scales or
/// rejects the step, which costs a step, never a wrong result.
fn implied_limits(couplings: &[LinearCoupling], limits: &[Limits]) -> Vec<[bool; 3]> {
    let dof = limits.len();
    let order_limit = |l: &Limits, o: usize| match o {
        0 => Some(l.velocity),
        1 => Some(l.acceleration),
        _ => l.jerk,
    };
    // `implies[o][i][j]`: joint i's limit of order o implies joint j's.
    let mut implies = vec![vec![vec![false; dof]; dof]; 3];
    for coupling in couplings {
        let c = &coupling.coefficients;
        let size = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let terms: Vec<usize> = (0..dof.min(c.len()))
            .filter(|&j| c[j].abs() > PIVOT_TOLERANCE * size)
            .collect();
        let &[a, b] = terms.as_slice() else {
            continue;
        };
        for (i, j) in [(a, b), (b, a)] {
            let ratio = (c[i] / c[j]).abs();
            for (o, implies) in implies.iter_mut().enumerate() {
                if let (Some(li), Some(lj)) =
                    (order_limit(&limits[i], o), order_limit(&limits[j], o))
                    && li * ratio <= lj
                {
                    implies[i][j] = true;
                }
            }
        }
    }
    (0..dof)
        .map(|j| {
            std::array::from_fn(|o| {
                (0..dof).any(|i| implies[o][i][j] && (i < j || !implies[o][j][i]))
            })
        })
        .collect()
}

/// Solves `min ½ yᵀ P y + qᵀ y` s.t. `rows` with clarabel, counting the solve in `counts`.
#[allow(clippy::too_many_arguments)]
fn solve_qp(
    p: &CscMatrix<f64>,
    q: &[f64],
    rows: &Rows,
    n: usize,
    accuracy: Accuracy,
    options: &SplineOptions,
    deadline: Option<std::time::Instant>,
    counts: &mut SolveCounts,
) -> Option<Vec<f64>> {
    if !rows.all_finite() {
        return None;
    }
    let time_limit = match deadline {
        Some(d) => {
            let left = d.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return None;
            }
            left.as_secs_f64()
        }
        None => f64::INFINITY,
    };
    let m_rows = rows.b.len();
    let a = rows.csc(n);
    let cones = [SupportedConeT::NonnegativeConeT(m_rows)];
    let settings = DefaultSettings {
        verbose: false,
        max_iter: options.solver_max_iterations,
        time_limit,
        max_threads: 1,
        tol_gap_abs: accuracy.tolerance,
        tol_gap_rel: accuracy.tolerance,
        tol_feas: accuracy.tolerance,
        // Refinement doubles the cost of a solve; the step is certified exactly afterwards.
        iterative_refinement_enable: false,
        equilibrate_max_iter: accuracy.equilibration_rounds,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(p, q, &a, &rows.b, &cones, settings).ok()?;
    solver.solve();
    counts.qp_solves += 1;
    counts.interior_point_iterations += u64::from(solver.info.iterations);
    counts.rows += m_rows as u64;
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        _ => return None,
    }
    let y = solver.solution.x.clone();
    if y.len() != n || y.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(y)
}

/// Adds the (up to two) rows `±(g + ∇g · S y) / L <= 1` of constraint `index` at phase
/// `s`, leaving out a sign that cannot become active inside the box `|y| <= rho` and, when
/// `facing_only`, a sign the current value `g` points away from (`±g < 0`: the quantity
/// would have to change sign and then reach the opposite limit in one step; should a trial
/// do so, the correction rounds put a cutting plane at its peak).
fn add_collocation_rows(
    rows: &mut Rows,
    index: usize,
    c: &Constraint,
    s: f64,
    scale: &[f64],
    rho: f64,
    facing_only: bool,
) {
    let sens = c.piece.sensitivity(c.order, s);
    let g = (sens.value + c.offset) / c.limit;
    let mut full = [(0usize, 0.0f64); PIECE_VARIABLES];
    let mut count = 0;
    for (col, &grad) in c.cols.iter().zip(&sens.grad) {
        if let Some(k) = *col {
            full[count] = (k, grad * scale[k] / c.limit);
            count += 1;
        }
    }
    // In the QP's columns (the couplings' eliminated variables expanded).
    let entries: std::borrow::Cow<'_, [(usize, f64)]> = match rows.elimination {
        Some(_) => rows.reduced(&full[..count]).into(),
        None => (&full[..count]).into(),
    };
    let reach: f64 = entries.iter().map(|e| rho * e.1.abs()).sum();
    for sign in [1.0, -1.0] {
        if sign * g + reach < 1.0 || (facing_only && sign * g < 0.0) {
            continue;
        }
        let base = (1.0 - sign * g).max(0.0);
        rows.info.push(RowInfo {
            row: rows.b.len(),
            constraint: index,
            phase: s,
            sign,
            base,
        });
        rows.push_signed(&entries, sign, base);
    }
}

/// Constraint rows `A y <= b` as triplets, over the QP's columns.
#[derive(Debug, Default)]
struct Rows {
    /// Provenance of the collocation rows.
    info: Vec<RowInfo>,
    /// The clearance rows.
    clearance: Vec<ClearanceRow>,
    /// The couplings solved for some joints, if any: the QP's columns are then its kept
    /// variables.
    elimination: Option<Elimination>,
    row: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    /// `entries` over the layout's variables as entries over the QP's columns (each
    /// column once).
    fn reduced(&self, entries: &[(usize, f64)]) -> Vec<(usize, f64)> {
        let Some(e) = &self.elimination else {
            return entries.to_vec();
        };
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(entries.len() + 4);
        for &(c, a) in entries {
            for &(col, f) in &e.terms[c] {
                match out.iter_mut().find(|t| t.0 == col) {
                    Some(t) => t.1 += a * f,
                    None => out.push((col, a * f)),
                }
            }
        }
        out
    }

    /// Pushes a row over the QP's columns (no column twice).
    fn push(&mut self, entries: &[(usize, f64)], rhs: f64) {
        self.push_signed(entries, 1.0, rhs);
    }

    /// Pushes the row `sign (entries · y) <= rhs` over the QP's columns (no column twice).
    fn push_signed(&mut self, entries: &[(usize, f64)], sign: f64, rhs: f64) {
        let r = self.b.len();
        for &(c, v) in entries {
            self.row.push(r);
            self.col.push(c);
            self.val.push(sign * v);
        }
        self.b.push(rhs);
    }

    /// The matrix in compressed-column form with `n` columns. The rows were pushed in
    /// order and no row repeats a column, so a counting pass per column gives sorted,
    /// duplicate-free columns in `O(nnz)` (clarabel's triplet constructor sorts them: 5 %
    /// of the instructions of experiment 2 by callgrind).
    fn csc(&self, n: usize) -> CscMatrix<f64> {
        let mut colptr = vec![0usize; n + 1];
        for &c in &self.col {
            colptr[c + 1] += 1;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        let mut next = colptr.clone();
        let mut rowval = vec![0usize; self.col.len()];
        let mut nzval = vec![0.0; self.col.len()];
        for ((&r, &c), &v) in self.row.iter().zip(&self.col).zip(&self.val) {
            rowval[next[c]] = r;
            nzval[next[c]] = v;
            next[c] += 1;
        }
        CscMatrix::new(self.b.len(), n, colptr, rowval, nzval)
    }

    fn all_finite(&self) -> bool {
        self.val.iter().chain(&self.b).all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The coupling residual `Σ c_j scale_j y_j` of every interior knot and kind.
    fn residuals(layout: &Layout, couplings: &[LinearCoupling], scale: &[f64], y: &[f64]) -> f64 {
        let kinds: [ColumnOf; 3] = [Layout::position, Layout::velocity, Layout::acceleration];
        let mut worst = 0.0f64;
        for k in 1..layout.m {
            for kind in kinds {
                // Fixed knots have no position variables.
                if kind(layout, k, 0).is_none() {
                    continue;
                }
                for c in couplings {
                    let r: f64 = (0..layout.dof)
                        .map(|j| {
                            let col = kind(layout, k, j).unwrap();
                            c.coefficients[j] * scale[col] * y[col]
                        })
                        .sum();
                    worst = worst.max(r.abs());
                }
            }
        }
        worst
    }

    #[test]
    fn a_joint_that_follows_another_one_to_one_under_looser_limits_needs_no_rows() {
        let limits = |v: [f64; 5], a: [f64; 5], j: Option<[f64; 5]>| -> Vec<Limits> {
            (0..5)
                .map(|i| Limits {
                    velocity: v[i],
                    acceleration: a[i],
                    jerk: j.map(|j| j[i]),
                    position: None,
                })
                .collect()
        };
        let paper = [
            LinearCoupling::new(vec![0.0, 1.0, 1.0, 1.0, 0.0], 0.3).unwrap(),
            LinearCoupling::new(vec![-1.0, 0.0, 0.0, 0.0, 1.0], -0.2).unwrap(),
        ];
        // Table 1: joint 5 follows joint 1 under 150 against 120 (75 against 50); the
        // three-joint coupling implies nothing.
        let table1 = limits(
            [2.09, 2.09, 2.09, 2.62, 2.62],
            [0.87, 0.87, 0.87, 1.31, 1.31],
            Some([4.4, 4.4, 4.4, 6.5, 6.5]),
        );
        let implied = implied_limits(&paper, &table1);
        assert_eq!(implied[4], [true, true, true]);
        assert!(implied[..4].iter().all(|o| *o == [false; 3]));
        // A tighter acceleration on joint 5 is its own (and then implies joint 1's); without
        // jerk limits no jerk is implied.
        let tight = limits(
            [2.09, 2.09, 2.09, 2.62, 2.62],
            [0.87, 0.87, 0.87, 1.31, 0.5],
            None,
        );
        assert_eq!(implied_limits(&paper, &tight)[4], [true, false, false]);
        assert_eq!(implied_limits(&paper, &tight)[0], [false, true, false]);
        // Equal limits: the later joint is left out, never both.
        let equal = limits([1.0; 5], [1.0; 5], Some([1.0; 5]));
        let implied = implied_limits(&paper, &equal);
        assert_eq!((implied[0], implied[4]), ([false; 3], [true; 3]));
        // A ratio: q5 = 2 q1 + c needs joint 5's limits at least twice joint 1's.
        let double = [LinearCoupling::new(vec![2.0, 0.0, 0.0, 0.0, -1.0], 0.0).unwrap()];
        let implied = implied_limits(
            &double,
            &limits([1.0, 1.0, 1.0, 1.0, 2.0], [1.0, 1.0, 1.0, 1.0, 1.9], None),
        );
        assert_eq!(
            (implied[0], implied[4]),
            ([false, true, false], [true, false, false])
        );
        assert!(
            implied_limits(&[], &table1)
                .iter()
                .all(|o| *o == [false; 3])
        );
    }

    #[test]
    fn the_tool_couplings_eliminate_the_wrist_joints() {
        let layout = Layout {
            m: 3,
            dof: 5,
            free_positions: true,
        };
        let couplings = [
            LinearCoupling::new(vec![0.0, 1.0, 1.0, 1.0, 0.0], 0.0).unwrap(),
            LinearCoupling::new(vec![-1.0, 0.0, 0.0, 0.0, 1.0], 0.0).unwrap(),
        ];
        let scale = vec![1.0; layout.len()];
        let e = Elimination::new(&layout, &couplings, &scale).unwrap();
        // 3 durations plus 3 kinds x 2 knots x 3 kept joints.
        assert_eq!(e.columns, 3 + 3 * 2 * 3);
        for k in 1..3 {
            assert!(e.column[layout.velocity(k, 3).unwrap()].is_none());
            assert!(e.column[layout.position(k, 4).unwrap()].is_none());
            assert!(e.column[layout.acceleration(k, 1).unwrap()].is_some());
        }
        // Fixed knots: their velocities and accelerations alone.
        let fixed = Layout {
            free_positions: false,
            ..layout
        };
        let e = Elimination::new(&fixed, &couplings, &vec![1.0; fixed.len()]).unwrap();
        assert_eq!(e.columns, 3 + 2 * 2 * 3);
        assert!(e.column[fixed.velocity(1, 4).unwrap()].is_none());
        assert!(e.column[fixed.acceleration(2, 3).unwrap()].is_none());
        assert!(e.column[fixed.acceleration(2, 2).unwrap()].is_some());
    }

    proptest! {
        /// Whatever the couplings (dependent ones included) and scales, every expanded step
        /// keeps every coupling exactly, and the kept variables are the QP's columns.
        #[test]
        fn expanded_steps_keep_every_coupling(
            raw in proptest::collection::vec(proptest::collection::vec(-2.0f64..2.0, 4), 1..4),
            scales in proptest::collection::vec(0.1f64..10.0, 64),
            x in proptest::collection::vec(-1.0f64..1.0, 64),
            repeat in any::<bool>(),
            free_positions in any::<bool>(),
        ) {
            let layout = Layout { m: 3, dof: 4, free_positions };
            let mut couplings: Vec<LinearCoupling> = raw
                .iter()
                .map(|c| LinearCoupling::new(c.clone(), 0.0).unwrap())
                .collect();
            if repeat {
                let twice: Vec<f64> = raw[0].iter().map(|c| 2.0 * c).collect();
                couplings.push(LinearCoupling::new(twice, 0.0).unwrap());
            }
            let n = layout.len();
            // One scale per variable (knot, kind and joint), as the QP's differ.
            let scale: Vec<f64> = scales[..n].to_vec();
            let any = raw.iter().flatten().any(|&c| c != 0.0);
            let e = Elimination::new(&layout, &couplings, &scale);
            prop_assert_eq!(e.is_some(), any);
            let Some(e) = e else {
                return Ok(());
            };
            prop_assert!(e.columns < n);
            let y = e.expand(&x[..e.columns]);
            let size: f64 = raw.iter().flatten().fold(1.0f64, |m, c| m.max(c.abs()));
            prop_assert!(residuals(&layout, &couplings, &scale, &y) <= 1e-9 * size * size * 100.0);
            for (c, col) in e.column.iter().enumerate() {
                if let Some(k) = col {
                    // A kept variable is its column, bit for bit.
                    prop_assert_eq!(y[c].to_bits(), x[*k].to_bits());
                }
            }
        }
    }
}
