//! Dense paths and infeasible seeds (session 4): the **knot reduction** of a dense, clear
//! path before the seeds are built, and the **feasibility restoration** of a seed that does
//! not clear the margin.
//!
//! # Knot reduction
//!
//! A planner's path may have many more waypoints than the motion needs knots (the arm
//! study's seed 33: 54). Every seed through all of them carries one piece per waypoint, and
//! the programme then optimises that many pieces (its subproblems grow with them, and knot
//! insertion does not start above [`crate::OptimalOptions::max_knots`]). Where the path has more
//! interior waypoints than [`crate::OptimalOptions::max_knots`] and the rest-to-rest motion through
//! all of them clears the margin, [`reduced_waypoints`] selects a subset in the manner of
//! Douglas-Peucker: from the first and the last waypoint, every chord of the selection is
//! kept when its straight joint line clears the margin at `check_samples` samples per
//! waypoint interval it spans (rest-to-rest motion between two waypoints runs along that
//! line), and otherwise split at the waypoint between its ends farthest from it (joint
//! offsets over the velocity limits). A chord between neighbouring waypoints is the path's
//! own piece, so the selection always ends; the couplings are linear, so the chords between
//! waypoints that keep them keep them too. The seeds are then built through the selection
//! (a selection of the two ends alone is optimised from its coarse seeds like any other, not
//! returned as one rest-to-rest piece);
//! at the end the fixed-knot optimum through **all** the waypoints is still tried where the
//! result could be slower than it (`through_waypoints_bound` of the full path), so the result
//! stays never slower than `smooth` through the path.
//!
//! # Feasibility restoration
//!
//! Where neither the rest-to-rest motion through the waypoints nor the bent straight line
//! clears the margin, before [`QuinticError::SeedInfeasible`]: the fixed-knot optimum through
//! the waypoints (projected onto the couplings) and the rest-to-rest motion, in order of their
//! totals, are each **pushed out** as the bent line is: every round, each interior knot moves
//! along the clearance gradient (projected onto the couplings' null space) at the worst
//! sample of the worse of its two pieces, by the deficit below the margin times
//! `BEND_OVERSHOOT` over the gradient's squared norm, and the motion is time-scaled to its
//! limits; at most [`MAX_RESTORE_ROUNDS`] rounds. The first pushed motion that clears the
//! margin at the sampled check and passes `certify` is the seed
//! ([`SeedKind::Restored`](crate::SeedKind::Restored)). Only seeds whose sampled clearance is
//! at least `margin - restore_depth` ([`crate::OptimalOptions::restore_depth`]) are pushed: a path
//! deep inside an obstacle is a planning problem, not a seed to restore.

use super::{
    ConfigConstraint, FixedKnots, Iterate, NullSpace, Run, TINY_NORM2, piece_clearances,
    sampled_clearance,
};
use crate::Limits;

/// Rounds of the feasibility restoration of one seed.
pub const MAX_RESTORE_ROUNDS: usize = 40;

/// The joint-space distance of `p` from the segment `a`-`b`, every joint over its velocity
/// limit (s at full speed).
fn scaled_distance(p: &[f64], a: &[f64], b: &[f64], limits: &[Limits]) -> f64 {
    let scale = |x: f64, j: usize| x / limits[j].velocity;
    let d: Vec<f64> = (0..p.len()).map(|j| scale(b[j] - a[j], j)).collect();
    let w: Vec<f64> = (0..p.len()).map(|j| scale(p[j] - a[j], j)).collect();
    let dd: f64 = d.iter().map(|x| x * x).sum();
    let s = if dd > TINY_NORM2 {
        (w.iter().zip(&d).map(|(x, y)| x * y).sum::<f64>() / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    w.iter()
        .zip(&d)
        .map(|(x, y)| (x - s * y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Whether the straight joint line from `a` to `b` clears `margin` at `samples + 1` equally
/// spaced points (NaN does not).
fn chord_clear(
    a: &[f64],
    b: &[f64],
    constraint: &dyn ConfigConstraint,
    samples: usize,
    margin: f64,
) -> bool {
    let mut q = a.to_vec();
    (0..=samples).all(|k| {
        let s = k as f64 / samples as f64;
        for (j, x) in q.iter_mut().enumerate() {
            *x = a[j] + s * (b[j] - a[j]);
        }
        constraint.clearance(&q) >= margin
    })
}

/// The indices (increasing, first and last included) of the waypoints the knot reduction
/// keeps (see the module documentation): every chord between consecutive kept waypoints
/// clears `margin` at `samples` samples per waypoint interval it spans, or joins neighbours.
/// At most `2 * waypoints.len()` chords are examined.
pub(super) fn reduced_waypoints(
    waypoints: &[Vec<f64>],
    limits: &[Limits],
    constraint: &dyn ConfigConstraint,
    samples: usize,
    margin: f64,
) -> Vec<usize> {
    let n = waypoints.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut kept = vec![false; n];
    kept[0] = true;
    kept[n - 1] = true;
    // Chords still to examine; each examination keeps one or splits it into two that span
    // fewer intervals, so at most 2n of them.
    let mut stack = vec![(0, n - 1)];
    for _ in 0..2 * n {
        let Some((i, k)) = stack.pop() else { break };
        if k <= i + 1
            || chord_clear(
                &waypoints[i],
                &waypoints[k],
                constraint,
                samples * (k - i),
                margin,
            )
        {
            continue;
        }
        let split = (i + 1..k)
            .map(|m| {
                let d = scaled_distance(&waypoints[m], &waypoints[i], &waypoints[k], limits);
                (m, d)
            })
            .fold((i + 1, f64::NEG_INFINITY), |best, (m, d)| {
                if d > best.1 { (m, d) } else { best }
            })
            .0;
        kept[split] = true;
        stack.push((split, k));
        stack.push((i, split));
    }
    (0..n).filter(|&m| kept[m]).collect()
}

impl Run<'_, '_> {
    /// The knot reduction of a dense path (see the module documentation): the kept
    /// waypoints when the path has more interior waypoints than
    /// [`crate::OptimalOptions::max_knots`] and fewer are kept, `None` otherwise.
    pub(super) fn reduced(&self, distinct: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
        if distinct.len() <= self.options.max_knots + 2 {
            return None;
        }
        let kept = reduced_waypoints(
            distinct,
            self.limits,
            self.constraint,
            self.options.check_samples,
            self.margin,
        );
        (kept.len() < distinct.len()).then(|| kept.iter().map(|&m| distinct[m].clone()).collect())
    }

    /// The feasibility restoration (see the module documentation) of the motions through
    /// `distinct` whose rest-to-rest motion `rest` does not clear: the first pushed seed
    /// that the sampled check and `certify` accept.
    pub(super) fn restored(&mut self, distinct: &[Vec<f64>], rest: &Iterate) -> Option<Iterate> {
        let mut candidates: Vec<Iterate> = Vec::with_capacity(2);
        if let Some(fixed) = self.fixed_knot_candidate(distinct, rest, FixedKnots::Projected) {
            candidates.push(fixed);
        }
        if self.keeps_couplings(rest) {
            candidates.push(rest.clone());
        }
        candidates.sort_by(|a, b| a.total().total_cmp(&b.total()));
        let floor = self.margin - self.options.restore_depth;
        for seed in candidates {
            let Ok((clearance, _)) =
                sampled_clearance(&seed, self.constraint, self.options.check_samples)
            else {
                continue;
            };
            // NaN is not pushed either.
            let within_depth = clearance >= floor;
            if !within_depth {
                continue;
            }
            if let Some(pushed) = self.pushed_clear(seed)
                && self.keeps_couplings(&pushed)
                && let Some(accepted) = self.accept(&pushed)
            {
                return Some(accepted);
            }
        }
        None
    }

    /// `it` with its interior knots pushed out until its sampled clearance meets the margin
    /// (at most [`MAX_RESTORE_ROUNDS`] rounds), time-scaled to the limits; `None` when the
    /// rounds run out or a push leaves the limits' reach.
    fn pushed_clear(&self, mut it: Iterate) -> Option<Iterate> {
        let dof = it.dof;
        let null = NullSpace::new(self.couplings);
        let samples = self.options.check_samples;
        let target = self.margin.max(f64::MIN_POSITIVE);
        let mut grad = vec![0.0; dof];
        it = it.certified(self.limits)?;
        for _ in 0..MAX_RESTORE_ROUNDS {
            let worst = piece_clearances(&it, self.constraint, samples).ok()?;
            if worst.iter().all(|&(c, _)| c >= target) {
                return Some(it);
            }
            let moves = self.clearance_moves(&it, &worst, &null, target, &mut grad)?;
            if moves.iter().all(|&d| d == 0.0) {
                // No interior knot can move (the deficit is at a fixed end, or flat).
                return None;
            }
            it.p.iter_mut().zip(&moves).for_each(|(p, d)| *p += d);
            it.refresh_displacements();
            it = it.certified(self.limits)?;
        }
        None
    }
}
