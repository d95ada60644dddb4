//! Joint-space planning: RRT-Connect over any configuration space the caller describes.
//!
//! Beyond the paper (docs/PAPER.md §5 plans the tool point only): when no tool-space path
//! exists with the tool held as required, the arm can still move in joint space. The crate
//! knows nothing of arms; the caller implements [`ConfigSpace`]: the dimension, the box of
//! allowed configurations, a signed clearance at a configuration, and a bound on how far any
//! point of the robot moves along a straight joint-space segment.
//!
//! Every edge is certified with that travel bound (the clearance changes by at most the
//! travel, so between two configurations with clearances `c_a`, `c_b` it stays above
//! `(c_a + c_b - travel) / 2`), by [`certify_interval`] on pieces at most
//! [`RrtConnectOptions::step`] long, halved while inconclusive ([`RrtConnectOptions::max_depth`]
//! times at most; an edge still inconclusive then is refused). [`RrtConnect`] grows a tree
//! from each end (Kuffner & LaValle 2000: extend one toward a random sample, connect the
//! other greedily toward the new node, swap), then shortcuts the path greedily with
//! certified edges and, when [`RrtConnectOptions::smoothing_rounds`] asks for it, with random
//! partial shortcuts between points along the path (seeded; deterministic).

use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

use crate::PlanError;
use crate::certify::{
    IntervalSpec, MAX_BISECTION_DEPTH, MAX_DEPTH_CAP, MAX_EDGE_SAMPLES, Reading, Sample,
    certify_interval,
};
use crate::error::{finite, non_negative, positive};
use crate::problem::{Clock, shortcut};
use crate::rrt::unit_f64;

/// A configuration space, described by the caller (object safe: the planner takes
/// `&dyn ConfigSpace`). Configurations are slices of [`dim`](Self::dim) numbers in the
/// caller's units (radians for revolute joints).
pub trait ConfigSpace {
    /// Number of coordinates (>= 1).
    fn dim(&self) -> usize;

    /// `(min, max)` of every coordinate: [`dim`](Self::dim) finite pairs with `min <= max`.
    fn bounds(&self) -> &[(f64, f64)];

    /// Signed clearance at `q`, m: the smallest distance from the robot to the obstacles,
    /// negative in collision. A configuration is free when it is at least the planner's
    /// margin. NaN counts as `-inf` (in collision).
    fn clearance(&self, q: &[f64]) -> f64;

    /// Upper bound (m, >= 0) on how far any point of the robot moves along the straight
    /// joint-space segment `a`-`b`. The clearance must not change faster than that:
    /// `|clearance(q) - clearance(q')| <= travel_bound(q, q')` for `q`, `q'` on the
    /// segment, or the certificates are unsound. A NaN or negative value certifies
    /// nothing.
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64;
}

impl<T: ConfigSpace + ?Sized> ConfigSpace for &T {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        (**self).bounds()
    }
    fn clearance(&self, q: &[f64]) -> f64 {
        (**self).clearance(q)
    }
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        (**self).travel_bound(a, b)
    }
}

/// Most extensions of one greedy connect, whatever the step: bounds the work of an
/// iteration.
pub const MAX_CONNECT_STEPS: usize = 1 << 16;

/// Most steps across the configuration box's diagonal: `step >= diagonal /
/// MAX_STEPS_ACROSS` is required, so that a connect and a shortcut edge stay bounded.
pub const MAX_STEPS_ACROSS: f64 = 1e6;

/// Options of [`RrtConnect`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtConnectOptions {
    /// Seed of the ChaCha8 stream: same seed, same path.
    pub seed: u64,
    /// Most iterations (random samples drawn): the deterministic budget that ends a search;
    /// same seed and budget, same path on any machine.
    pub max_iterations: usize,
    /// Wall-clock safety net, s (>= 0; infinite by default). Set it beyond what
    /// `max_iterations` and `smoothing_rounds` take: a run it stops (search, shortcutting or
    /// smoothing) depends on the machine's speed and says so ([`JointStats::time_limited`]).
    pub time_budget_s: f64,
    /// Longest extension, Euclidean in configuration coordinates (> 0, at least the box
    /// diagonal / [`MAX_STEPS_ACROSS`]); also the longest piece an edge is certified in.
    pub step: f64,
    /// Clearance every configuration on the path must keep, m (>= 0).
    pub margin: f64,
    /// Most halvings of an inconclusive piece (at most [`MAX_DEPTH_CAP`]).
    pub max_depth: u32,
    /// Shorten the path greedily with certified edges.
    pub shortcut: bool,
    /// Rounds of random partial shortcuts after the greedy one (0: none): two points drawn
    /// along the path (ChaCha8 from `seed`, a stream of its own), joined by a straight edge
    /// when it is certified; bounded by the rounds and the time budget.
    pub smoothing_rounds: usize,
}

impl Default for RrtConnectOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            max_iterations: 5000,
            time_budget_s: f64::INFINITY,
            step: 0.1,
            margin: 0.0,
            max_depth: MAX_BISECTION_DEPTH,
            shortcut: true,
            smoothing_rounds: 0,
        }
    }
}

/// How a joint-space run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum JointStatus {
    /// The path ends on the goal.
    Reached,
    /// The start's clearance is below the margin (NaN counts as below); the path is empty.
    StartInCollision {
        /// Clearance at the start, m.
        clearance: f64,
    },
    /// The goal's clearance is below the margin; the path is empty.
    GoalInCollision {
        /// Clearance at the goal, m.
        clearance: f64,
    },
    /// The iteration budget ran out (for example because no path exists).
    IterationBudgetSpent {
        /// Distance from the path's last configuration to the goal (configuration units).
        gap: f64,
    },
    /// The time budget ran out.
    TimeBudgetSpent {
        /// Distance from the path's last configuration to the goal (configuration units).
        gap: f64,
    },
}

impl JointStatus {
    /// True for [`JointStatus::Reached`].
    #[must_use]
    pub fn is_reached(&self) -> bool {
        matches!(self, Self::Reached)
    }
}

/// Statistics of a joint-space run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStats {
    /// Iterations run.
    pub iterations: usize,
    /// Nodes of the tree grown from the start.
    pub start_tree_nodes: usize,
    /// Nodes of the tree grown from the goal.
    pub goal_tree_nodes: usize,
    /// Length of the path, Euclidean in configuration coordinates.
    pub length: f64,
    /// Certified lower bound of the clearance along the whole path, m (the clearance of a
    /// one-configuration path; infinite for an empty one).
    pub min_clearance: f64,
    /// Wall-clock planning time, s.
    pub planning_time_s: f64,
    /// True when the wall-clock safety net ([`RrtConnectOptions::time_budget_s`]) stopped any
    /// part of the run (the search, the shortcutting or the smoothing): the result then
    /// depends on the machine's speed and load. False when only the deterministic budgets
    /// (iterations, smoothing rounds) and the search itself ended it.
    pub time_limited: bool,
}

/// The result of a joint-space run.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPlan {
    /// How the run ended.
    pub status: JointStatus,
    /// Configurations from the start; every edge certified to keep the margin. Ends on the
    /// goal when reached, at the start tree's configuration nearest to the goal when a
    /// budget ran out; empty when the start or goal is in collision.
    pub path: Vec<Vec<f64>>,
    /// Statistics.
    pub stats: JointStats,
}

/// The certificate of a straight joint-space edge, from [`certify_joint_edge`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointEdgeCertificate {
    /// True when the whole edge keeps the margin.
    pub clear: bool,
    /// Certified lower bound of the clearance over the part examined, m (the whole edge
    /// when `clear`; up to the first failing piece otherwise).
    pub lower_bound: f64,
}

fn lerp_into(out: &mut Vec<f64>, a: &[f64], b: &[f64], t: f64) {
    out.clear();
    out.extend(a.iter().zip(b).map(|(x, y)| x + (y - x) * t));
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x) * (y - x))
        .sum::<f64>()
        .sqrt()
}

/// Certifies that the straight edge `a`-`b` of `space` keeps `clearance >= margin`, given
/// the clearances `ca`, `cb` (m) at its ends: pieces at most `step` long (at most
/// [`MAX_EDGE_SAMPLES`]), each certified by [`certify_interval`] with the space's travel
/// bound and at most `max_depth` halvings (clamped to [`MAX_DEPTH_CAP`]). Stops at the
/// first piece that is not certified, and within it at the first failing halving
/// ([`IntervalSpec::stop_at_failure`]).
#[must_use]
pub fn certify_joint_edge(
    space: &dyn ConfigSpace,
    a: &[f64],
    b: &[f64],
    ends: (f64, f64),
    margin: f64,
    step: f64,
    max_depth: u32,
) -> JointEdgeCertificate {
    let n = (dist(a, b) / step).ceil();
    let n = if n.is_finite() && n >= 1.0 {
        (n as usize).min(MAX_EDGE_SAMPLES)
    } else {
        1
    };
    let spec = IntervalSpec {
        margins: [margin],
        lipschitz: 1.0,
        max_depth: max_depth.min(MAX_DEPTH_CAP),
        stop_at_failure: true,
    };
    let (mut qa, mut qb) = (Vec::new(), Vec::new());
    let mut travel = |ta: f64, tb: f64| {
        lerp_into(&mut qa, a, b, ta);
        lerp_into(&mut qb, a, b, tb);
        let t = space.travel_bound(&qa, &qb);
        if t >= 0.0 { t } else { f64::INFINITY }
    };
    let mut q = Vec::new();
    let mut read = |t: f64| {
        lerp_into(&mut q, a, b, t);
        Sample {
            t,
            readings: [Reading {
                clearance: space.clearance(&q),
                tag: (),
            }],
        }
    };
    let at = |t: f64, c: f64| Sample {
        t,
        readings: [Reading {
            clearance: c,
            tag: (),
        }],
    };
    let mut out = JointEdgeCertificate {
        clear: true,
        lower_bound: f64::INFINITY,
    };
    let mut prev = at(0.0, ends.0);
    for k in 1..=n {
        let next = if k == n {
            at(1.0, ends.1)
        } else {
            read(k as f64 / n as f64)
        };
        let mut probe = |t: f64| Ok::<_, std::convert::Infallible>(Some(read(t)));
        let Ok([c]) = certify_interval(&prev, &next, &spec, &mut travel, &mut probe);
        out.lower_bound = out.lower_bound.min(c.lower_bound);
        if !c.clear {
            out.clear = false;
            return out;
        }
        prev = next;
    }
    out
}

/// Stream offset of the smoothing's random draws (apart from the tree growth's).
const SMOOTHING_STREAM: u64 = 1;

/// The point at fraction `u` of the path's length, and the index of its edge.
fn along(path: &[Vec<f64>], u: f64) -> (usize, Vec<f64>) {
    let total: f64 = path.windows(2).map(|w| dist(&w[0], &w[1])).sum();
    let mut left = u * total;
    let mut q = Vec::new();
    for (i, w) in path.windows(2).enumerate() {
        let l = dist(&w[0], &w[1]);
        if left <= l || i + 2 == path.len() {
            let t = if l > 0.0 {
                (left / l).clamp(0.0, 1.0)
            } else {
                0.0
            };
            lerp_into(&mut q, &w[0], &w[1], t);
            return (i, q);
        }
        left -= l;
    }
    (0, path[0].clone())
}

/// Random partial shortcuts: `rounds` times, two points along the path, replaced by the
/// straight edge between them when `clear` certifies it (the path only gets shorter).
fn smooth(
    mut path: Vec<Vec<f64>>,
    rounds: usize,
    seed: u64,
    clear: &dyn Fn(&Vec<f64>, &Vec<f64>) -> bool,
    out_of_time: &dyn Fn() -> bool,
) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(SMOOTHING_STREAM);
    for _ in 0..rounds {
        if path.len() < 3 || out_of_time() {
            break;
        }
        let (u, v) = (unit_f64(&mut rng), unit_f64(&mut rng));
        let ((i, a), (j, b)) = (along(&path, u.min(v)), along(&path, u.max(v)));
        if j <= i || !clear(&a, &b) {
            continue;
        }
        let mut next = path[..=i].to_vec();
        for q in [a, b] {
            if next.last() != Some(&q) {
                next.push(q);
            }
        }
        for q in &path[j + 1..] {
            if next.last() != Some(q) {
                next.push(q.clone());
            }
        }
        path = next;
    }
    path
}

/// RRT-Connect in a caller's [`ConfigSpace`] (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RrtConnect {
    options: RrtConnectOptions,
}

/// One tree: flat coordinates, parents and clearances of its nodes.
struct Tree {
    dim: usize,
    coords: Vec<f64>,
    parent: Vec<usize>,
    clearance: Vec<f64>,
}

const ROOT: usize = usize::MAX;

impl Tree {
    fn new(dim: usize, root: &[f64], clearance: f64) -> Self {
        Self {
            dim,
            coords: root.to_vec(),
            parent: vec![ROOT],
            clearance: vec![clearance],
        }
    }
    fn len(&self) -> usize {
        self.parent.len()
    }
    fn node(&self, i: usize) -> &[f64] {
        &self.coords[i * self.dim..(i + 1) * self.dim]
    }
    fn nearest(&self, q: &[f64]) -> usize {
        let mut best = (0, f64::INFINITY);
        for i in 0..self.len() {
            let d = dist(self.node(i), q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }
    fn add(&mut self, q: &[f64], parent: usize, clearance: f64) -> usize {
        self.coords.extend_from_slice(q);
        self.parent.push(parent);
        self.clearance.push(clearance);
        self.len() - 1
    }
    /// The configurations from the root to `i`.
    fn path_to(&self, mut i: usize) -> Vec<Vec<f64>> {
        let mut out = Vec::new();
        let mut guard = self.len();
        while i != ROOT && guard > 0 {
            out.push(self.node(i).to_vec());
            i = self.parent[i];
            guard -= 1;
        }
        out.reverse();
        out
    }
}

/// Certifies an edge from its two ends and their clearances.
type EdgeCheck<'e> = dyn Fn(&[f64], &[f64], f64, f64) -> JointEdgeCertificate + 'e;

/// What one extension did.
enum Extend {
    /// The target was reached (node id).
    Reached(usize),
    /// A step toward it was added (node id).
    Advanced(usize),
    /// The step was blocked.
    Trapped,
}

/// A clearance as the planner ranks it: NaN is `-inf`.
fn rank(c: f64) -> f64 {
    if c.is_nan() { f64::NEG_INFINITY } else { c }
}

impl RrtConnect {
    /// A planner with `options`.
    ///
    /// # Errors
    /// [`PlanError::NotPositive`] for a step <= 0, [`PlanError::NonFinite`] for a NaN or
    /// infinite step or margin, [`PlanError::Negative`] for a negative margin or a negative
    /// or NaN time budget.
    pub fn new(options: RrtConnectOptions) -> Result<Self, PlanError> {
        positive("step", options.step)?;
        non_negative("margin", options.margin)?;
        if options.time_budget_s.is_nan() || options.time_budget_s < 0.0 {
            return Err(PlanError::Negative {
                field: "time_budget_s",
                value: options.time_budget_s,
            });
        }
        Ok(Self { options })
    }

    /// The validated options.
    #[must_use]
    pub fn options(&self) -> &RrtConnectOptions {
        &self.options
    }

    /// Checks the space and the two end configurations.
    fn validate(
        &self,
        space: &dyn ConfigSpace,
        start: &[f64],
        goal: &[f64],
    ) -> Result<(), PlanError> {
        let dim = space.dim();
        if dim == 0 {
            return Err(PlanError::TooSmall {
                field: "configuration space dim",
                value: 0,
                min: 1,
            });
        }
        let bounds = space.bounds();
        for (what, len) in [
            ("bounds", bounds.len()),
            ("start", start.len()),
            ("goal", goal.len()),
        ] {
            if len != dim {
                return Err(PlanError::DimensionMismatch { what, len, dim });
            }
        }
        let mut diagonal2 = 0.0;
        for (joint, &(min, max)) in bounds.iter().enumerate() {
            if !(min.is_finite() && max.is_finite() && min <= max) {
                return Err(PlanError::InvalidJointBounds { joint, min, max });
            }
            diagonal2 += (max - min) * (max - min);
        }
        for (what, q) in [("start", start), ("goal", goal)] {
            for (joint, (&value, &(min, max))) in q.iter().zip(bounds).enumerate() {
                finite(what, value)?;
                if !(min..=max).contains(&value) {
                    return Err(PlanError::JointOutOfBounds {
                        what,
                        joint,
                        value,
                        min,
                        max,
                    });
                }
            }
        }
        let min_step = diagonal2.sqrt() / MAX_STEPS_ACROSS;
        if self.options.step < min_step {
            return Err(PlanError::BelowMinimum {
                field: "step",
                value: self.options.step,
                min: min_step,
            });
        }
        Ok(())
    }

    /// Plans from `start` to `goal` in `space`.
    ///
    /// A run that fails (start or goal in collision, a budget spent) is still `Ok`: its
    /// [`JointPlan::status`] says why.
    ///
    /// # Errors
    /// Bad input only: a zero dimension ([`PlanError::TooSmall`]), bounds, start or goal of
    /// the wrong length ([`PlanError::DimensionMismatch`]), non-finite or inverted bounds
    /// ([`PlanError::InvalidJointBounds`]), a non-finite start or goal coordinate
    /// ([`PlanError::NonFinite`]) or one outside its bounds
    /// ([`PlanError::JointOutOfBounds`]), a step below the box diagonal /
    /// [`MAX_STEPS_ACROSS`] ([`PlanError::BelowMinimum`]).
    pub fn plan(
        &self,
        space: &dyn ConfigSpace,
        start: &[f64],
        goal: &[f64],
    ) -> Result<JointPlan, PlanError> {
        let o = &self.options;
        let clock = Clock::start(o.time_budget_s);
        self.validate(space, start, goal)?;
        let out_of_time = || clock.out_of_time();
        let (cs, cg) = (space.clearance(start), space.clearance(goal));
        let mut stats = JointStats {
            iterations: 0,
            start_tree_nodes: 0,
            goal_tree_nodes: 0,
            length: 0.0,
            min_clearance: f64::INFINITY,
            planning_time_s: 0.0,
            time_limited: false,
        };
        let infeasible = if rank(cs) < o.margin {
            Some(JointStatus::StartInCollision { clearance: cs })
        } else if rank(cg) < o.margin {
            Some(JointStatus::GoalInCollision { clearance: cg })
        } else {
            None
        };
        if let Some(status) = infeasible {
            stats.planning_time_s = clock.elapsed_s();
            return Ok(JointPlan {
                status,
                path: Vec::new(),
                stats,
            });
        }
        let edge = |a: &[f64], b: &[f64], ca: f64, cb: f64| {
            certify_joint_edge(space, a, b, (ca, cb), o.margin, o.step, o.max_depth)
        };
        let dim = space.dim();
        let mut trees = [Tree::new(dim, start, cs), Tree::new(dim, goal, cg)];
        let (status, path) = if edge(start, goal, cs, cg).clear {
            (JointStatus::Reached, vec![start.to_vec(), goal.to_vec()])
        } else {
            self.grow(space, &mut trees, &edge, &out_of_time, &mut stats, goal)
        };
        stats.start_tree_nodes = trees[0].len();
        stats.goal_tree_nodes = trees[1].len();
        let clear_of =
            |a: &Vec<f64>, b: &Vec<f64>| edge(a, b, space.clearance(a), space.clearance(b));
        let path = if o.shortcut && path.len() > 2 {
            shortcut(&path, &|a, b| clear_of(a, b).clear, &out_of_time)
        } else {
            path
        };
        let path = if o.smoothing_rounds > 0 && path.len() > 2 {
            smooth(
                path,
                o.smoothing_rounds,
                o.seed,
                &|a, b| clear_of(a, b).clear,
                &out_of_time,
            )
        } else {
            path
        };
        stats.length = path.windows(2).map(|w| dist(&w[0], &w[1])).sum();
        stats.min_clearance = match path.as_slice() {
            [] => f64::INFINITY,
            [q] => space.clearance(q),
            _ => path
                .windows(2)
                .map(|w| clear_of(&w[0], &w[1]).lower_bound)
                .fold(f64::INFINITY, f64::min),
        };
        stats.planning_time_s = clock.elapsed_s();
        stats.time_limited = clock.fired();
        Ok(JointPlan {
            status,
            path,
            stats,
        })
    }

    /// The bidirectional loop: the status and the path (start to goal when reached).
    fn grow(
        &self,
        space: &dyn ConfigSpace,
        trees: &mut [Tree; 2],
        edge: &EdgeCheck<'_>,
        out_of_time: &dyn Fn() -> bool,
        stats: &mut JointStats,
        goal: &[f64],
    ) -> (JointStatus, Vec<Vec<f64>>) {
        let o = &self.options;
        let bounds = space.bounds();
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
        let mut sample = vec![0.0; space.dim()];
        // `a` is the tree being extended this iteration: 0 (start) or 1 (goal).
        let mut a = 0usize;
        let mut timed_out = false;
        while stats.iterations < o.max_iterations {
            if out_of_time() {
                timed_out = true;
                break;
            }
            stats.iterations += 1;
            for (s, &(lo, hi)) in sample.iter_mut().zip(bounds) {
                *s = lo + (hi - lo) * unit_f64(&mut rng);
            }
            let new = match self.extend(space, &mut trees[a], &sample, edge) {
                Extend::Trapped => {
                    a = 1 - a;
                    continue;
                }
                Extend::Advanced(id) | Extend::Reached(id) => id,
            };
            let target = trees[a].node(new).to_vec();
            let steps = (dist(trees[1 - a].node(trees[1 - a].nearest(&target)), &target) / o.step)
                .ceil()
                .min(MAX_CONNECT_STEPS as f64) as usize
                + 2;
            let mut met = None;
            for _ in 0..steps {
                match self.extend(space, &mut trees[1 - a], &target, edge) {
                    Extend::Advanced(_) => {}
                    Extend::Reached(id) => {
                        met = Some(id);
                        break;
                    }
                    Extend::Trapped => break,
                }
            }
            if let Some(other) = met {
                let (si, gi) = if a == 0 { (new, other) } else { (other, new) };
                let mut path = trees[0].path_to(si);
                let mut back = trees[1].path_to(gi);
                back.reverse();
                // The meeting configuration is in both halves: keep it once.
                path.extend(back.into_iter().skip(1));
                return (JointStatus::Reached, path);
            }
            a = 1 - a;
        }
        let closest = trees[0].nearest(goal);
        let gap = dist(trees[0].node(closest), goal);
        let status = if timed_out {
            JointStatus::TimeBudgetSpent { gap }
        } else {
            JointStatus::IterationBudgetSpent { gap }
        };
        (status, trees[0].path_to(closest))
    }

    /// One step of at most `step` from the node of `tree` nearest to `target`.
    fn extend(
        &self,
        space: &dyn ConfigSpace,
        tree: &mut Tree,
        target: &[f64],
        edge: &EdgeCheck<'_>,
    ) -> Extend {
        let o = &self.options;
        let near = tree.nearest(target);
        let from = tree.node(near).to_vec();
        let d = dist(&from, target);
        if d == 0.0 {
            return Extend::Reached(near);
        }
        let reaches = d <= o.step;
        let mut q = Vec::with_capacity(from.len());
        if reaches {
            q.extend_from_slice(target);
        } else {
            lerp_into(&mut q, &from, target, o.step / d);
        }
        let c = space.clearance(&q);
        if rank(c) < o.margin || !edge(&from, &q, tree.clearance[near], c).clear {
            return Extend::Trapped;
        }
        let id = tree.add(&q, near, c);
        if reaches {
            Extend::Reached(id)
        } else {
            Extend::Advanced(id)
        }
    }
}
