//! RRT* (Karaman & Frazzoli 2011), our baseline for the paper's Table 3 comparison.
//!
//! Seeded ChaCha8 sampling (uniform in a box, with goal bias), steering by at most `steer`,
//! choose-parent and rewiring within `r_n = min(gamma (ln n / n)^(1/d), steer)` with
//! `gamma = gamma_scale * 2 (1 + 1/d)^(1/d) (vol / zeta_d)^(1/d)` (vol: the sampling box's
//! volume, zeta_d: the unit ball's), every edge certified against the field with the
//! clearance, optional greedy shortcutting of the final path.

use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::Mode;
use crate::PlanError;
use crate::certify::certify_segment;
use crate::error::{check_resolution, finite_point, non_negative, positive};
use crate::problem::{Clock, Plan, Planner, Problem, Stats, Status, path_length, shortcut};

/// An axis-aligned sampling box, world frame, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower corner, m.
    pub min: DVec3,
    /// Upper corner, m.
    pub max: DVec3,
}

impl Bounds {
    /// A box from its corners (m, finite, `min <= max` on every axis).
    ///
    /// # Errors
    /// [`PlanError::NonFinitePoint`] or [`PlanError::InvalidBounds`].
    pub fn new(min: DVec3, max: DVec3) -> Result<Self, PlanError> {
        finite_point("bounds min", min)?;
        finite_point("bounds max", max)?;
        if min.cmpgt(max).any() {
            return Err(PlanError::InvalidBounds {
                min,
                max,
                what: "non-empty box",
            });
        }
        Ok(Self { min, max })
    }

    /// The box spanned by `a` and `b` (m), grown by `margin` (m) on every side.
    #[must_use]
    pub fn around(a: DVec3, b: DVec3, margin: f64) -> Self {
        Self {
            min: a.min(b) - DVec3::splat(margin),
            max: a.max(b) + DVec3::splat(margin),
        }
    }

    fn contains(&self, p: DVec3, planar: bool) -> bool {
        let inside = |lo: f64, v: f64, hi: f64| lo <= v && v <= hi;
        inside(self.min.x, p.x, self.max.x)
            && inside(self.min.y, p.y, self.max.y)
            && (planar || inside(self.min.z, p.z, self.max.z))
    }
}

/// Options of [`RrtStar`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrtStarOptions {
    /// Seed of the ChaCha8 stream: same seed, same path.
    pub seed: u64,
    /// Most iterations (samples drawn): the deterministic budget that ends a search (with
    /// [`stop_at_first`](Self::stop_at_first)); same seed and budget, same path on any
    /// machine.
    pub max_iterations: usize,
    /// Wall-clock safety net, s (>= 0; infinite by default). Set it beyond what
    /// `max_iterations` takes: a run it stops (search or shortcutting) depends on the
    /// machine's speed and says so ([`Stats::time_limited`]).
    pub time_budget_s: f64,
    /// Longest new edge, m (> 0); also caps the rewiring radius.
    pub steer: f64,
    /// Probability of sampling the goal, in [0, 1].
    pub goal_bias: f64,
    /// Factor on the rewiring constant `gamma` (> 0; 1 is the usual bound).
    pub gamma_scale: f64,
    /// 2-D or 3-D sampling ([`Mode::Planar`]: x-y at the start's height).
    pub mode: Mode,
    /// Sampling box; `None` is the box of start and goal grown on every side by half their
    /// distance (at least `2 steer`).
    pub bounds: Option<Bounds>,
    /// Spacing of the samples that certify every edge against the field, m (at least
    /// [`MIN_CHECK_RESOLUTION`](crate::MIN_CHECK_RESOLUTION) and
    /// `steer / MAX_SAMPLES_PER_STEP`).
    pub check_resolution: f64,
    /// Shorten the final path greedily (join each vertex to the farthest visible one).
    pub shortcut: bool,
    /// Stop at the first path found instead of spending the iteration budget improving it.
    pub stop_at_first: bool,
}

impl Default for RrtStarOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            max_iterations: 3000,
            time_budget_s: f64::INFINITY,
            steer: 0.05,
            goal_bias: 0.05,
            gamma_scale: 1.0,
            mode: Mode::Spatial,
            bounds: None,
            check_resolution: 0.002,
            shortcut: true,
            stop_at_first: false,
        }
    }
}

/// The RRT* planner.
#[derive(Debug, Clone, PartialEq)]
pub struct RrtStar {
    options: RrtStarOptions,
}

const ROOT: usize = usize::MAX;

/// Converts 64 random bits to a uniform f64 in [0, 1) (the top 53 bits).
pub(crate) fn unit_f64(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl RrtStar {
    /// A planner with `options`.
    ///
    /// # Errors
    /// [`PlanError::NotPositive`] for a steer, gamma scale or resolution <= 0,
    /// [`PlanError::BelowMinimum`] for a resolution below
    /// [`MIN_CHECK_RESOLUTION`](crate::MIN_CHECK_RESOLUTION) or
    /// `steer /` [`MAX_SAMPLES_PER_STEP`](crate::MAX_SAMPLES_PER_STEP),
    /// [`PlanError::OutOfRange`] for a goal bias outside [0, 1], [`PlanError::Negative`]
    /// for a negative or NaN time budget, [`PlanError::InvalidBounds`] for an empty box.
    pub fn new(options: RrtStarOptions) -> Result<Self, PlanError> {
        positive("steer", options.steer)?;
        positive("gamma_scale", options.gamma_scale)?;
        check_resolution(options.check_resolution, options.steer)?;
        non_negative("goal_bias", options.goal_bias)?;
        if options.goal_bias > 1.0 {
            return Err(PlanError::OutOfRange {
                field: "goal_bias",
                value: options.goal_bias,
                min: 0.0,
                max: 1.0,
            });
        }
        if options.time_budget_s.is_nan() || options.time_budget_s < 0.0 {
            return Err(PlanError::Negative {
                field: "time_budget_s",
                value: options.time_budget_s,
            });
        }
        if let Some(b) = options.bounds {
            Bounds::new(b.min, b.max)?;
        }
        Ok(Self { options })
    }

    /// The validated options.
    #[must_use]
    pub fn options(&self) -> &RrtStarOptions {
        &self.options
    }
}

/// The tree.
struct Tree {
    point: Vec<DVec3>,
    parent: Vec<usize>,
    cost: Vec<f64>,
    children: Vec<Vec<usize>>,
}

impl Tree {
    fn nearest(&self, q: DVec3) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, p) in self.point.iter().enumerate() {
            let d = p.distance_squared(q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    fn add(&mut self, p: DVec3, parent: usize, cost: f64) -> usize {
        let id = self.point.len();
        self.point.push(p);
        self.parent.push(parent);
        self.cost.push(cost);
        self.children.push(Vec::new());
        if parent != ROOT {
            self.children[parent].push(id);
        }
        id
    }

    /// Re-parents `q` under `new_parent` with cost `new_cost`, updating the subtree's costs.
    fn rewire(&mut self, q: usize, new_parent: usize, new_cost: f64) {
        let old = self.parent[q];
        if old != ROOT {
            self.children[old].retain(|&c| c != q);
        }
        self.parent[q] = new_parent;
        self.children[new_parent].push(q);
        let delta = new_cost - self.cost[q];
        let mut stack = vec![q];
        // Each node is visited once: the tree has no cycles (q's new parent is a new node
        // that is not in q's subtree).
        let mut budget = self.point.len();
        while let Some(n) = stack.pop() {
            if budget == 0 {
                break;
            }
            budget -= 1;
            self.cost[n] += delta;
            stack.extend_from_slice(&self.children[n]);
        }
    }

    fn path_to(&self, mut i: usize) -> Vec<DVec3> {
        let mut out = Vec::new();
        let mut guard = self.point.len();
        while i != ROOT && guard > 0 {
            out.push(self.point[i]);
            i = self.parent[i];
            guard -= 1;
        }
        out.reverse();
        out
    }
}

impl Planner for RrtStar {
    fn name(&self) -> &str {
        "RRT*"
    }

    fn plan(&self, problem: &Problem<'_>) -> Result<Plan, PlanError> {
        let o = &self.options;
        let clock = Clock::start(o.time_budget_s);
        problem.validate()?;
        let planar = o.mode == Mode::Planar;
        let (start, goal) = (problem.start, problem.goal);
        let bounds = o.bounds.unwrap_or_else(|| {
            let margin = (0.5 * (goal - start).length()).max(2.0 * o.steer);
            Bounds::around(start, goal, margin)
        });
        for (p, what) in [(start, "start"), (goal, "goal")] {
            if !bounds.contains(p, planar) {
                return Err(PlanError::InvalidBounds {
                    min: bounds.min,
                    max: bounds.max,
                    what,
                });
            }
        }
        // Every distance through the index: the nearest obstacle at each sample, exactly.
        let set = problem.obstacle_set();
        let margin = problem.clearance;
        let lipschitz = set.lipschitz();
        let clear = |a: DVec3, b: DVec3| {
            let mut d = |p: DVec3| set.distance(p);
            certify_segment(&mut d, a, b, margin, o.check_resolution, lipschitz).clear
        };
        let extent = bounds.max - bounds.min;
        let (dims, volume, zeta): (f64, f64, f64) = if planar {
            (2.0, extent.x * extent.y, std::f64::consts::PI)
        } else {
            (
                3.0,
                extent.x * extent.y * extent.z,
                4.0 / 3.0 * std::f64::consts::PI,
            )
        };
        let gamma = o.gamma_scale
            * 2.0
            * (1.0 + 1.0 / dims).powf(1.0 / dims)
            * (volume / zeta).powf(1.0 / dims);
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
        let mut tree = Tree {
            point: Vec::new(),
            parent: Vec::new(),
            cost: Vec::new(),
            children: Vec::new(),
        };
        tree.add(start, ROOT, 0.0);
        let mut goal_links: Vec<usize> = Vec::new();
        if clear(start, goal) && (goal - start).length() <= o.steer {
            goal_links.push(0);
        }
        let mut iterations = 0usize;
        let mut out_of_time = false;
        let mut near: Vec<(usize, f64)> = Vec::new();
        while iterations < o.max_iterations {
            if (o.stop_at_first && !goal_links.is_empty()) || start == goal {
                break;
            }
            if clock.out_of_time() {
                out_of_time = true;
                break;
            }
            iterations += 1;
            let sample = if unit_f64(&mut rng) < o.goal_bias {
                goal
            } else {
                let u = DVec3::new(unit_f64(&mut rng), unit_f64(&mut rng), unit_f64(&mut rng));
                let mut s = bounds.min + extent * u;
                if planar {
                    s.z = start.z;
                }
                s
            };
            let ni = tree.nearest(sample);
            let from = tree.point[ni];
            let delta = sample - from;
            let len = delta.length();
            if len <= 0.0 {
                continue;
            }
            let new = if len > o.steer {
                from + delta * (o.steer / len)
            } else {
                sample
            };
            if !clear(from, new) {
                continue;
            }
            let n = (tree.point.len() + 1) as f64;
            let radius = (gamma * (n.ln() / n).powf(1.0 / dims)).min(o.steer);
            near.clear();
            for (i, p) in tree.point.iter().enumerate() {
                let d = p.distance(new);
                if d <= radius || i == ni {
                    near.push((i, d));
                }
            }
            // Choose the parent: cheapest certified edge (the nearest node's is certified).
            near.sort_by(|a, b| (tree.cost[a.0] + a.1).total_cmp(&(tree.cost[b.0] + b.1)));
            let mut parent = (ni, tree.cost[ni] + (new - from).length());
            for &(i, d) in &near {
                let c = tree.cost[i] + d;
                if c >= parent.1 {
                    break;
                }
                if clear(tree.point[i], new) {
                    parent = (i, c);
                    break;
                }
            }
            let id = tree.add(new, parent.0, parent.1);
            // Rewire the neighbours through the new node where that is cheaper.
            for &(i, d) in &near {
                if i == parent.0 {
                    continue;
                }
                let c = parent.1 + d;
                if c < tree.cost[i] && clear(new, tree.point[i]) {
                    tree.rewire(i, id, c);
                }
            }
            let dg = (goal - new).length();
            if dg <= o.steer && (dg == 0.0 || clear(new, goal)) {
                goal_links.push(id);
            }
        }
        let best = goal_links
            .iter()
            .map(|&i| (i, tree.cost[i] + (goal - tree.point[i]).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let (status, mut path) = if start == goal {
            (Status::Reached, vec![start])
        } else if let Some((i, _)) = best {
            let mut path = tree.path_to(i);
            if path.last() != Some(&goal) {
                path.push(goal);
            }
            (Status::Reached, path)
        } else {
            let closest = tree.nearest(goal);
            let goal_distance = (goal - tree.point[closest]).length();
            let status = if out_of_time {
                Status::TimeBudgetSpent { goal_distance }
            } else {
                Status::StepBudgetSpent { goal_distance }
            };
            (status, tree.path_to(closest))
        };
        if o.shortcut && path.len() > 2 {
            path = shortcut(&path, &|a, b| clear(*a, *b), &|| clock.out_of_time());
        }
        let stats = Stats {
            steps: iterations,
            sub_targets: Vec::new(),
            min_clearance: set.min_clearance(&path, o.check_resolution),
            length: path_length(&path),
            planning_time_s: clock.elapsed_s(),
            tree_nodes: tree.point.len(),
            time_limited: clock.fired(),
        };
        Ok(Plan {
            status,
            path,
            stats,
        })
    }
}
