//! Classic and improved artificial potential field planners (docs/PAPER.md §5).
//!
//! Attraction `F_att = eta (X_g - X)` (eq. (25)). Repulsion, per obstacle inside the influence
//! distance `d0`, summed over all obstacles:
//!
//! - classic (eqs. (26)-(28)): `U_rep = 1/2 epsilon (1/d - 1/d0)^2` with `d` the distance to the
//!   obstacle's centre (its [`core_distance`](crate::DistanceField::core_distance)), force
//!   `epsilon (1/d - 1/d0) / d^2` away from the obstacle;
//! - improved (eqs. (29)-(32)): `U*_rep = 1/2 epsilon (1/(d - r) - 1/d0)^2 d_g^n`, with `d - r` the
//!   surface distance and `d_g` the distance to the goal; force `F*_rep1` away from the
//!   obstacle plus `F*_rep2` toward the goal (eq. (31)). [`Repulsion::Printed`] is the paper's
//!   printed magnitude `|F*_rep1| = epsilon (1/(d-r) - 1/d0) d_g^n / d^2`;
//!   [`Repulsion::Exact`] is the exact negative gradient of eq. (29), with `1/(d-r)^2` instead
//!   of `1/d^2`. Both share `|F*_rep2| = n/2 epsilon (1/(d-r) - 1/d0)^2 d_g^(n-1)`.
//!
//! The walk steps a fixed length along the resultant and ends on the goal exactly once it is
//! within one step. A required clearance `c` inflates every obstacle: the surface distance
//! used is `distance - c`.

use std::collections::VecDeque;

use glam::DVec3;

use crate::PlanError;
use crate::certify::{certify_segment, edge_samples};
use crate::error::{check_resolution, finite, non_negative, positive};
use crate::field::{Aabb, DistanceField};
use crate::problem::{
    Clock, Plan, Planner, Problem, SetRef, Stats, Status, SubTargetActivation, Trap, path_length,
    shortcut,
};

/// Which repulsive force the walk uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Repulsion {
    /// Classic APF (eqs. (26)-(28)): centre distance, no goal-distance factor.
    Classic,
    /// Improved APF with the paper's printed force (eq. (31) as printed, `1/d^2`).
    #[default]
    Printed,
    /// Improved APF with the exact negative gradient of eq. (29) (`1/(d-r)^2`).
    Exact,
}

/// Which distance the influence test `<= d0` is applied to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Influence {
    /// The surface distance (minus the clearance): `d - r <= d0`.
    #[default]
    Surface,
    /// The centre (core) distance: `d <= d0`.
    Centre,
}

/// Where a planner works: planar or spatial (the APF walk, RRT*'s sampling).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Mode {
    /// Full 3-D: the APF walks in 3-D, RRT* samples in the bounds' box.
    #[default]
    Spatial,
    /// APF: walk in x-y at the start's height, then `z_k = z_0 + (z_g - z_0) k / N` over the `N`
    /// steps (Table 4). During the walk each obstacle is sampled at every height of the
    /// move's z span (levels at most the check resolution apart) and the smallest distance
    /// is used: the walk avoids the obstacle's shadow on the plane, so the interpolated
    /// path is as safe as the planar one. A planar walk that does not reach the goal stays
    /// at the start's height.
    ///
    /// RRT*: 2-D samples in the bounds' x-y at the start's height; the goal is joined by
    /// its own (certified) edge, so a goal at another height is allowed.
    Planar,
}

/// Local-minimum detection and escape (docs/PAPER.md §5, "Local minimum").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalMinimumOptions {
    /// Place virtual sub-targets to escape (the improved planner); false reports the trap as
    /// [`Status::LocalMinimum`] at once (classic APF).
    pub escape: bool,
    /// Detection window, steps (>= 2): a trap is declared when the net displacement over the
    /// last `window` steps is below `min_net_progress * window * step`.
    pub window: usize,
    /// Fraction of the window's walked length the net displacement must reach, in [0, 1].
    pub min_net_progress: f64,
    /// Most sub-targets placed in one run; beyond it the trap is reported.
    pub max_sub_targets: usize,
    /// Resume toward the goal as soon as the walk is out of the trap (the straight line to
    /// the goal passes the blocking obstacle's core farther than its inflated radius plus
    /// `d0 / 2`, or the core is behind), not only once the sub-target is reached. Off by
    /// default: in the study (docs/PLANNERS.md) it shortens paths slightly but re-traps
    /// the walk more often (success 98.5 % instead of 100 % with the 3 cm step).
    pub leave_when_clear: bool,
}

impl Default for LocalMinimumOptions {
    fn default() -> Self {
        Self {
            escape: true,
            window: 6,
            min_net_progress: 0.25,
            max_sub_targets: 16,
            leave_when_clear: false,
        }
    }
}

/// Options of the APF planners. `Default` is the paper's improved planner with the
/// parameter set that reproduces Tables 2 and 4 (docs/PAPER.md §5), in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApfOptions {
    /// Fixed step length `lambda`, m (> 0). Paper: 0.03.
    pub step: f64,
    /// Attraction gain `eta`, dimensionless (> 0). Paper: 1.
    pub attraction_gain: f64,
    /// Repulsion gain `epsilon` (> 0), m^(4-n) for the improved forms and m^3 for the
    /// classic one (so that forces are lengths, like the attraction). Paper: 20.5 cm^3 =
    /// 20.5e-6 m^3.
    pub repulsion_gain: f64,
    /// Influence distance `d0`, m (> 0). Paper: 0.04.
    pub influence_distance: f64,
    /// What the influence test measures.
    pub influence: Influence,
    /// Goal-distance exponent `n` (>= 0). Paper: 1.
    pub goal_exponent: f64,
    /// Repulsive force.
    pub repulsion: Repulsion,
    /// Planar or spatial walk.
    pub mode: Mode,
    /// Most steps walked: the deterministic budget that ends a walk that neither reaches the
    /// goal nor is trapped.
    pub max_steps: usize,
    /// Wall-clock safety net, s (>= 0; infinite by default). Set it beyond what `max_steps`
    /// takes: a run it stops (walk or shortcutting) depends on the machine's speed and says
    /// so ([`Stats::time_limited`]).
    pub time_budget_s: f64,
    /// Spacing of the samples that certify every step against the field, m (at least
    /// [`MIN_CHECK_RESOLUTION`](crate::MIN_CHECK_RESOLUTION) and
    /// `step / MAX_SAMPLES_PER_STEP`). In planar mode also the spacing of the z-levels,
    /// of which there are at most [`MAX_PLANAR_LEVELS`] + 1.
    pub check_resolution: f64,
    /// Local-minimum detection and escape.
    pub local_minimum: LocalMinimumOptions,
    /// After reaching the goal, shorten the walked path greedily (join each vertex to the
    /// farthest later one with a certified edge): removes the zig-zag of fixed steps and
    /// the back-and-forth before a sub-target. Not in the paper; off by default (it would
    /// change Tables 2 and 4).
    pub shortcut: bool,
}

impl Default for ApfOptions {
    fn default() -> Self {
        Self {
            step: 0.03,
            attraction_gain: 1.0,
            repulsion_gain: 20.5e-6,
            influence_distance: 0.04,
            influence: Influence::Surface,
            goal_exponent: 1.0,
            repulsion: Repulsion::Printed,
            mode: Mode::Spatial,
            max_steps: 1000,
            time_budget_s: f64::INFINITY,
            check_resolution: 0.002,
            local_minimum: LocalMinimumOptions::default(),
            shortcut: false,
        }
    }
}

impl ApfOptions {
    /// The improved planner with the paper's parameters (same as `Default`).
    #[must_use]
    pub fn improved() -> Self {
        Self::default()
    }

    /// The classic APF with the paper's gains, step and `d0`: classic repulsion,
    /// influence tested on the centre distance, no escape from local minima.
    #[must_use]
    pub fn classic() -> Self {
        Self {
            repulsion: Repulsion::Classic,
            influence: Influence::Centre,
            local_minimum: LocalMinimumOptions {
                escape: false,
                ..LocalMinimumOptions::default()
            },
            ..Self::default()
        }
    }

    /// The same options in `mode` (every mode is valid).
    #[must_use]
    pub fn with_mode(self, mode: Mode) -> Self {
        Self { mode, ..self }
    }
}

/// Resultant force below this fraction of the attraction is a stall (dimensionless).
pub const STALL_RATIO: f64 = 1e-9;

/// A side offset below this fraction of the boundary radius means "on the goal line": the
/// sub-target goes to a fixed side.
pub const ON_LINE_RATIO: f64 = 1e-6;

/// Most z-level spacings of a planar walk (levels are then `span / MAX_PLANAR_LEVELS`
/// apart when the check resolution is finer, and the edge margin grows by half that
/// spacing): bounds the work of every planar distance query.
pub const MAX_PLANAR_LEVELS: usize = 1000;

/// Largest magnitude (m) of each force term (attraction, and each obstacle's two
/// repulsion terms) that [`Apf::force`] and the walk use: at an obstacle's centre or with
/// huge gains the formulas overflow; the term is then saturated at this value, and an
/// undefined `0 · inf` magnitude counts as zero. Normal inputs never come near it.
pub const MAX_FORCE: f64 = 1e100;

/// A force magnitude (m) saturated at [`MAX_FORCE`]; NaN (an undefined product) is 0.
fn saturate(k: f64) -> f64 {
    if k.is_nan() { 0.0 } else { k.min(MAX_FORCE) }
}

/// `v / |v|` also when `|v|` overflows (then scaled by the largest component first);
/// zero for a zero or non-finite `v`.
fn unit(v: DVec3) -> DVec3 {
    v.try_normalize()
        .or_else(|| {
            let scale = v.abs().max_element();
            if scale.is_finite() && scale > 0.0 {
                (v / scale).try_normalize()
            } else {
                None
            }
        })
        .unwrap_or(DVec3::ZERO)
}

/// Newton iterations that move a sub-target onto the influence boundary of a non-round
/// obstacle.
const BOUNDARY_ITERATIONS: usize = 4;

/// An APF planner (classic or improved, planar or spatial), built from validated options.
#[derive(Debug, Clone, PartialEq)]
pub struct Apf {
    options: ApfOptions,
    name: String,
}

impl Apf {
    /// A planner with `options`.
    ///
    /// # Errors
    /// [`PlanError::NotPositive`] for a step, gain, influence distance or resolution <= 0,
    /// [`PlanError::BelowMinimum`] for a resolution below
    /// [`MIN_CHECK_RESOLUTION`](crate::MIN_CHECK_RESOLUTION) or `step /`
    /// [`MAX_SAMPLES_PER_STEP`](crate::MAX_SAMPLES_PER_STEP),
    /// [`PlanError::NonFinite`] for NaN or infinite values, [`PlanError::Negative`] for a
    /// negative exponent or time budget, [`PlanError::TooSmall`] for a window below 2,
    /// [`PlanError::OutOfRange`] for a progress fraction outside [0, 1].
    pub fn new(options: ApfOptions) -> Result<Self, PlanError> {
        positive("step", options.step)?;
        positive("attraction_gain", options.attraction_gain)?;
        positive("repulsion_gain", options.repulsion_gain)?;
        positive("influence_distance", options.influence_distance)?;
        non_negative("goal_exponent", options.goal_exponent)?;
        check_resolution(options.check_resolution, options.step)?;
        if options.time_budget_s.is_nan() || options.time_budget_s < 0.0 {
            return Err(PlanError::Negative {
                field: "time_budget_s",
                value: options.time_budget_s,
            });
        }
        let lm = options.local_minimum;
        if lm.window < 2 {
            return Err(PlanError::TooSmall {
                field: "local_minimum.window",
                value: lm.window,
                min: 2,
            });
        }
        finite("local_minimum.min_net_progress", lm.min_net_progress)?;
        if !(0.0..=1.0).contains(&lm.min_net_progress) {
            return Err(PlanError::OutOfRange {
                field: "local_minimum.min_net_progress",
                value: lm.min_net_progress,
                min: 0.0,
                max: 1.0,
            });
        }
        let kind = match options.repulsion {
            Repulsion::Classic => "classic APF",
            Repulsion::Printed => "improved APF",
            Repulsion::Exact => "improved APF, exact gradient",
        };
        let mode = match options.mode {
            Mode::Spatial => "spatial",
            Mode::Planar => "planar",
        };
        Ok(Self {
            options,
            name: format!("{kind} ({mode})"),
        })
    }

    /// The paper's improved planner ([`ApfOptions::improved`]) in `mode`.
    #[must_use]
    pub fn improved(mode: Mode) -> Self {
        Self::new(ApfOptions::improved().with_mode(mode)).expect("paper options are valid")
    }

    /// The classic planner ([`ApfOptions::classic`]) in `mode`.
    #[must_use]
    pub fn classic(mode: Mode) -> Self {
        Self::new(ApfOptions::classic().with_mode(mode)).expect("classic options are valid")
    }

    /// The validated options.
    #[must_use]
    pub fn options(&self) -> &ApfOptions {
        &self.options
    }

    /// The resultant force (m, a length since `eta` is dimensionless) at `p` toward
    /// `target` in `problem`, as the walk computes it (in planar mode with the shadow
    /// sampling described at [`Mode::Planar`]). Exposed for tests and plots.
    ///
    /// Always finite: each term is saturated at [`MAX_FORCE`] (at an obstacle's centre,
    /// or with huge gains, the formulas overflow), and a non-finite `p` or `target` gives
    /// the zero vector. Where an obstacle's gradient is undefined (its centre) the field's
    /// fallback direction is used, and a non-finite gradient counts as zero.
    #[must_use]
    pub fn force(&self, problem: &Problem<'_>, p: DVec3, target: DVec3) -> DVec3 {
        if !p.is_finite() || !target.is_finite() {
            return DVec3::ZERO;
        }
        let scene = Scene::new(problem, &self.options);
        scene.force(&self.options, p, target).0
    }
}

/// One obstacle sampled at a point.
#[derive(Clone, Copy)]
struct Sample {
    distance: f64,
    core: f64,
    gradient: DVec3,
}

/// The obstacles as the walk sees them (planar shadow or 3-D).
///
/// Every query goes through the obstacle index (`set`): only the obstacles that can matter
/// (within the influence distance, or near enough to an edge to need certifying) are
/// evaluated, in index order, so the results are those of a scan over all of them.
struct Scene<'a> {
    obstacles: &'a [&'a dyn DistanceField],
    set: SetRef<'a>,
    clearance: f64,
    /// Margin that edges must keep: clearance plus half the planar level spacing (times the
    /// largest Lipschitz constant).
    margin: f64,
    /// Planar mode: the heights sampled; empty in spatial mode.
    levels: Vec<f64>,
    resolution: f64,
}

impl<'a> Scene<'a> {
    fn new(problem: &Problem<'a>, options: &ApfOptions) -> Self {
        let mut levels = Vec::new();
        let mut margin = problem.clearance;
        if options.mode == Mode::Planar {
            let (z0, zg) = (problem.start.z, problem.goal.z);
            let span = (zg - z0).abs();
            let n = if span > 0.0 {
                (span / options.check_resolution)
                    .ceil()
                    .clamp(1.0, MAX_PLANAR_LEVELS as f64) as usize
            } else {
                0
            };
            levels = (0..=n)
                .map(|k| {
                    if n == 0 {
                        z0
                    } else {
                        z0 + (zg - z0) * k as f64 / n as f64
                    }
                })
                .collect();
            if n > 0 {
                // Between two levels the field changes by at most L times half the spacing.
                let lipschitz = problem
                    .obstacles
                    .iter()
                    .map(|o| o.lipschitz())
                    .fold(0.0, f64::max);
                margin += lipschitz * (0.5 * span / n as f64);
            }
        }
        Self {
            obstacles: problem.obstacles,
            set: problem.obstacle_set(),
            clearance: problem.clearance,
            margin,
            levels,
            resolution: options.check_resolution,
        }
    }

    fn planar(&self) -> bool {
        !self.levels.is_empty()
    }

    /// The region of the world that [`Scene::distance`] samples for the segment `a`-`b`
    /// (m): its box, stretched over the planar levels' heights.
    fn region(&self, a: DVec3, b: DVec3) -> Aabb {
        let mut r = Aabb::around_segment(a, b);
        if let (Some(&z0), Some(&z1)) = (self.levels.first(), self.levels.last()) {
            r.min.z = r.min.z.min(z0.min(z1));
            r.max.z = r.max.z.max(z0.max(z1));
        }
        r
    }

    /// Smallest distance of obstacle `i` at `p` (over the planar levels).
    fn distance(&self, i: usize, p: DVec3) -> f64 {
        let o = self.obstacles[i];
        if self.planar() {
            self.levels
                .iter()
                .map(|&z| o.distance(DVec3::new(p.x, p.y, z)))
                .fold(f64::INFINITY, f64::min)
        } else {
            o.distance(p)
        }
    }

    fn sample(&self, i: usize, p: DVec3) -> Sample {
        let o = self.obstacles[i];
        if !self.planar() {
            return Sample {
                distance: o.distance(p),
                core: o.core_distance(p),
                gradient: o.gradient(p),
            };
        }
        let mut best_z = self.levels[0];
        let mut best = f64::INFINITY;
        for &z in &self.levels {
            let d = o.distance(DVec3::new(p.x, p.y, z));
            if d < best {
                best = d;
                best_z = z;
            }
        }
        let q = DVec3::new(p.x, p.y, best_z);
        let g = o.gradient(q);
        let gxy = DVec3::new(g.x, g.y, 0.0);
        Sample {
            distance: best,
            core: o.core_distance(q),
            gradient: gxy.try_normalize().unwrap_or(DVec3::ZERO),
        }
    }

    /// The first obstacle the edge `a`-`b` comes closer to than the margin, if any.
    ///
    /// An obstacle farther from the edge than the margin plus `L` times the sub-interval
    /// length of [`certify_segment`] is certified at the first level of every sub-interval,
    /// so only the nearer ones are checked.
    fn edge_blocker(&self, a: DVec3, b: DVec3) -> Option<usize> {
        let piece = (b - a).length() / edge_samples(a, b, self.resolution) as f64;
        let radius = self.margin + self.set.lipschitz() * piece;
        let near = self.set.candidates(&self.region(a, b), radius);
        near.into_iter().find(|&i| {
            let mut d = |p: DVec3| self.distance(i, p);
            let lipschitz = self.obstacles[i].lipschitz();
            !certify_segment(&mut d, a, b, self.margin, self.resolution, lipschitz).clear
        })
    }

    /// True when `p` keeps the margin from every obstacle.
    fn point_clear(&self, p: DVec3) -> bool {
        self.set
            .candidates(&self.region(p, p), self.margin)
            .into_iter()
            .all(|i| self.distance(i, p) >= self.margin)
    }

    /// The resultant force at `p` toward `target`, and the obstacle with the largest
    /// repulsion (if any is within influence).
    fn force(&self, o: &ApfOptions, p: DVec3, target: DVec3) -> (DVec3, Option<usize>) {
        let g = target - p;
        let dg = g.length();
        // Ordinary inputs take the plain formulas (bit-identical results); overflowing
        // ones the saturated forms.
        let g_unit = if dg > 0.0 && dg.is_finite() {
            g / dg
        } else {
            unit(g)
        };
        let attraction = o.attraction_gain * g;
        let mut f = if o.attraction_gain * dg <= MAX_FORCE {
            attraction
        } else {
            saturate(o.attraction_gain * dg) * g_unit
        };
        let d0 = o.influence_distance;
        let eps = o.repulsion_gain;
        let n = o.goal_exponent;
        let mut strongest: Option<(usize, f64)> = None;
        // Outside `d0 + clearance` of the surface neither influence test passes (the core
        // distance is never below the surface distance).
        let near = self.set.candidates(&self.region(p, p), d0 + self.clearance);
        for i in near {
            let mut s = self.sample(i, p);
            if !s.gradient.is_finite() {
                s.gradient = DVec3::ZERO;
            }
            // Inflated surface distance, and centre distance.
            let rho = (s.distance - self.clearance).max(f64::MIN_POSITIVE);
            let dc = s.core.max(f64::MIN_POSITIVE);
            let tested = match o.influence {
                Influence::Surface => rho,
                Influence::Centre => dc,
            };
            if tested > d0 {
                continue;
            }
            let rep = match o.repulsion {
                Repulsion::Classic => {
                    let a = (1.0 / dc - 1.0 / d0).max(0.0);
                    saturate(eps * a / (dc * dc)) * s.gradient
                }
                Repulsion::Printed | Repulsion::Exact => {
                    let a = (1.0 / rho - 1.0 / d0).max(0.0);
                    let denom = if o.repulsion == Repulsion::Printed {
                        dc * dc
                    } else {
                        rho * rho
                    };
                    let rep1 = saturate(eps * a / denom * dg.powf(n)) * s.gradient;
                    let rep2 = if n > 0.0 && dg > 0.0 {
                        saturate(0.5 * n * eps * a * a * dg.powf(n - 1.0)) * g_unit
                    } else {
                        DVec3::ZERO
                    };
                    rep1 + rep2
                }
            };
            let m = rep.length();
            if strongest.is_none_or(|(_, best)| m > best) {
                strongest = Some((i, m));
            }
            f += rep;
        }
        (f, strongest.map(|(i, _)| i))
    }

    /// The obstacle nearest to `p` (surface distance), if any.
    fn nearest(&self, p: DVec3) -> Option<usize> {
        self.set
            .nearest_in(&self.region(p, p), &mut |i, _| self.distance(i, p))
            .map(|n| n.index)
    }

    /// A virtual sub-target on obstacle `i`'s influence boundary, beside the line from `p`
    /// to `target`: of the two points at the boundary radius from the obstacle's estimated
    /// core, perpendicular to that line, the obstacle-free one with the shorter detour;
    /// on a tie the side where `p` already is (a fixed side when `p` is on the line).
    fn sub_target(&self, o: &ApfOptions, i: usize, p: DVec3, target: DVec3) -> (DVec3, DVec3, f64) {
        let flat = |v: DVec3| {
            if self.planar() {
                DVec3::new(v.x, v.y, 0.0)
            } else {
                v
            }
        };
        let s = self.sample(i, p);
        let u = flat(target - p).try_normalize().unwrap_or(DVec3::X);
        let normal = s.gradient.try_normalize().unwrap_or(-u);
        let core_radius = (s.core - s.distance).max(0.0);
        let core_point = p - normal * s.core;
        let inflated = core_radius + self.clearance;
        let boundary = match o.influence {
            Influence::Surface => inflated + o.influence_distance,
            Influence::Centre => o.influence_distance,
        };
        let radius = boundary.max(inflated + 0.5 * o.step);
        let w = flat(p - core_point);
        let w = w - u * w.dot(u);
        let side = if w.length() > ON_LINE_RATIO * radius {
            w.normalize()
        } else if self.planar() {
            DVec3::new(-u.y, u.x, 0.0)
        } else {
            u.cross(DVec3::Z)
                .try_normalize()
                .unwrap_or_else(|| u.cross(DVec3::X).normalize())
        };
        let place = |side: DVec3| {
            let mut t = core_point + side * radius;
            if self.planar() {
                t.z = p.z;
            }
            // Non-round obstacles: move onto the boundary along the field's gradient.
            for _ in 0..BOUNDARY_ITERATIONS {
                let st = self.sample(i, t);
                let level = match o.influence {
                    Influence::Surface => st.distance - self.clearance - o.influence_distance,
                    Influence::Centre => st.core - o.influence_distance,
                };
                if !level.is_finite() || level.abs() < 1e-9 * radius {
                    break;
                }
                t -= flat(st.gradient) * level;
            }
            t
        };
        // Of the two sides, the clear one with the shorter detour p -> T -> target; on a
        // tie (or when neither is clear) the side computed above.
        let first = place(side);
        let other = place(-side);
        let detour = |t: DVec3| (t - p).length() + (target - t).length();
        let chosen = match (self.point_clear(first), self.point_clear(other)) {
            (true, true) if detour(other) < detour(first) => other,
            (false, true) => other,
            _ => first,
        };
        (chosen, core_point, inflated)
    }
}

/// True when the straight line from `p` to `goal` no longer runs into the trap: the
/// obstacle's core is behind `p`, or passes farther than `radius` from that line.
fn out_of_trap(p: DVec3, goal: DVec3, core: DVec3, radius: f64) -> bool {
    let Some(u) = (goal - p).try_normalize() else {
        return true;
    };
    let w = core - p;
    let along = w.dot(u);
    along < 0.0 || (w - u * along).length() > radius
}

impl Planner for Apf {
    fn name(&self) -> &str {
        &self.name
    }

    fn plan(&self, problem: &Problem<'_>) -> Result<Plan, PlanError> {
        let o = &self.options;
        let clock = Clock::start(o.time_budget_s);
        problem.validate()?;
        let scene = Scene::new(problem, o);
        let planar = scene.planar();
        let start = problem.start;
        let goal = if planar {
            DVec3::new(problem.goal.x, problem.goal.y, start.z)
        } else {
            problem.goal
        };
        let lm = o.local_minimum;
        let mut walk = vec![start];
        let mut p = start;
        let mut target = goal;
        // The trap being escaped: estimated core point and inflated core radius.
        let mut escaping: Option<(DVec3, f64)> = None;
        let mut history: VecDeque<DVec3> = VecDeque::with_capacity(lm.window + 1);
        history.push_back(p);
        let mut subs: Vec<SubTargetActivation> = Vec::new();
        let mut steps = 0usize;
        let status = loop {
            let goal_distance = (goal - p).length();
            if (target - p).length() == 0.0 && target == goal {
                // Planar: a pure vertical move must clear the obstacles' shadow here.
                if scene.point_clear(p) {
                    break Status::Reached;
                }
                break Status::LocalMinimum {
                    position: p,
                    goal_distance,
                    trap: Trap::Blocked,
                    obstacle: scene.nearest(p),
                };
            }
            if clock.out_of_time() {
                break Status::TimeBudgetSpent { goal_distance };
            }
            if steps >= o.max_steps {
                break Status::StepBudgetSpent { goal_distance };
            }
            if let Some((core, radius)) = escaping
                && lm.leave_when_clear
                && out_of_trap(p, goal, core, radius + 0.5 * o.influence_distance)
            {
                target = goal;
                escaping = None;
                history.clear();
                history.push_back(p);
            }
            let to_target = (target - p).length();
            let trap: (Trap, Option<usize>);
            if to_target <= o.step {
                // Finish on the target exactly.
                match scene.edge_blocker(p, target) {
                    None => {
                        walk.push(target);
                        steps += 1;
                        p = target;
                        if target == goal {
                            break Status::Reached;
                        }
                        // Sub-target reached: resume toward the goal.
                        target = goal;
                        escaping = None;
                        history.clear();
                        history.push_back(p);
                        continue;
                    }
                    Some(i) => trap = (Trap::Blocked, Some(i)),
                }
            } else {
                let (f, strongest) = scene.force(o, p, target);
                let fl = f.length();
                if fl.is_nan() || fl <= STALL_RATIO * o.attraction_gain * to_target {
                    trap = (Trap::Stall, strongest.or_else(|| scene.nearest(p)));
                } else {
                    let next = p + f * (o.step / fl);
                    match scene.edge_blocker(p, next) {
                        Some(i) => trap = (Trap::Blocked, Some(i)),
                        None => {
                            walk.push(next);
                            steps += 1;
                            p = next;
                            history.push_back(p);
                            if history.len() > lm.window {
                                history.pop_front();
                            }
                            let net = history.front().map_or(f64::INFINITY, |h| (p - *h).length());
                            if history.len() == lm.window
                                && net < lm.min_net_progress * (lm.window - 1) as f64 * o.step
                            {
                                let (_, s) = scene.force(o, p, target);
                                trap = (Trap::Oscillation, s.or_else(|| scene.nearest(p)));
                            } else {
                                continue;
                            }
                        }
                    }
                }
            }
            // A trap: escape with a sub-target, or report it.
            let (kind, obstacle) = trap;
            match obstacle {
                Some(i) if lm.escape && subs.len() < lm.max_sub_targets => {
                    let (t, core, radius) = scene.sub_target(o, i, p, target);
                    escaping = Some((core, radius));
                    subs.push(SubTargetActivation {
                        step: steps,
                        position: p,
                        target: t,
                        obstacle: i,
                        trap: kind,
                    });
                    target = t;
                    history.clear();
                    history.push_back(p);
                }
                _ => {
                    break Status::LocalMinimum {
                        position: p,
                        goal_distance,
                        trap: kind,
                        obstacle,
                    };
                }
            }
        };
        let mut path = walk;
        if o.shortcut && status.is_reached() && path.len() > 2 {
            path = shortcut(&path, &|a, b| scene.edge_blocker(*a, *b).is_none(), &|| {
                clock.out_of_time()
            });
        }
        if planar && status.is_reached() {
            let n = path.len() - 1;
            let (z0, zg) = (problem.start.z, problem.goal.z);
            for (k, q) in path.iter_mut().enumerate() {
                q.z = if n == 0 {
                    z0
                } else {
                    z0 + (zg - z0) * k as f64 / n as f64
                };
            }
            if n == 0 && problem.goal != problem.start {
                path.push(problem.goal);
            }
        }
        let stats = Stats {
            steps,
            sub_targets: subs,
            min_clearance: scene.set.min_clearance(&path, o.check_resolution),
            length: path_length(&path),
            planning_time_s: clock.elapsed_s(),
            tree_nodes: 0,
            time_limited: clock.fired(),
        };
        Ok(Plan {
            status,
            path,
            stats,
        })
    }
}
