//! The planning interface shared by every planner: [`Problem`] in, [`Plan`] out.

use std::cell::Cell;
use std::time::Instant;

use glam::DVec3;

use crate::PlanError;
use crate::certify::edge_samples;
use crate::error::{finite_point, non_negative};
use crate::field::DistanceField;
use crate::set::ObstacleSet;

/// A planner: one object-safe interface for the APF planners and RRT*.
pub trait Planner {
    /// A short human-readable name ("improved APF (spatial)", "RRT*").
    fn name(&self) -> &str;

    /// Plans from `problem.start` to `problem.goal`.
    ///
    /// A run that fails to reach the goal is still `Ok`: its [`Plan::status`] says why.
    ///
    /// # Errors
    /// Bad input only: non-finite points, a negative clearance, a start or goal closer to
    /// an obstacle than the clearance, a field returning NaN there.
    fn plan(&self, problem: &Problem<'_>) -> Result<Plan, PlanError>;
}

impl<T: Planner + ?Sized> Planner for &T {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn plan(&self, problem: &Problem<'_>) -> Result<Plan, PlanError> {
        (**self).plan(problem)
    }
}

impl<T: Planner + ?Sized> Planner for Box<T> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn plan(&self, problem: &Problem<'_>) -> Result<Plan, PlanError> {
        (**self).plan(problem)
    }
}

/// Largest magnitude of a start or goal coordinate (m) that [`Problem::validate`] accepts:
/// a thousand kilometres, far beyond any workspace, so that distances and path lengths
/// stay finite.
pub const MAX_COORDINATE: f64 = 1e6;

/// A planning query, world frame, metres.
#[derive(Clone, Copy)]
pub struct Problem<'a> {
    /// Start point, m.
    pub start: DVec3,
    /// Goal point, m.
    pub goal: DVec3,
    /// The obstacles, each a signed distance field.
    pub obstacles: &'a [&'a dyn DistanceField],
    /// Required margin between the path and every obstacle surface, m (>= 0; default 0).
    pub clearance: f64,
    /// A prebuilt index over `obstacles` ([`Problem::with_index`]); `None` (the default):
    /// every [`Planner::plan`] builds its own, `O(n log n)` in the obstacle count.
    pub index: Option<&'a ObstacleSet<'a>>,
}

impl<'a> Problem<'a> {
    /// A problem with zero clearance. Nothing is validated until [`Planner::plan`] (or
    /// [`Problem::validate`]).
    #[must_use]
    pub fn new(start: DVec3, goal: DVec3, obstacles: &'a [&'a dyn DistanceField]) -> Self {
        Self {
            start,
            goal,
            obstacles,
            clearance: 0.0,
            index: None,
        }
    }

    /// The same problem planned with the prebuilt `index` (built over this problem's own
    /// `obstacles` slice), so that repeated plans among many obstacles do not rebuild it.
    ///
    /// # Errors
    /// [`PlanError::IndexMismatch`] when `index` was built over another slice.
    pub fn with_index(self, index: &'a ObstacleSet<'a>) -> Result<Self, PlanError> {
        let same = std::ptr::eq(index.fields().as_ptr(), self.obstacles.as_ptr())
            && index.len() == self.obstacles.len();
        if !same {
            return Err(PlanError::IndexMismatch {
                index: index.len(),
                obstacles: self.obstacles.len(),
            });
        }
        Ok(Self {
            index: Some(index),
            ..self
        })
    }

    /// The problem's index: the prebuilt one, or one built now.
    pub(crate) fn obstacle_set(&self) -> SetRef<'a> {
        match self.index {
            Some(s) => SetRef::Borrowed(s),
            None => SetRef::Owned(ObstacleSet::new(self.obstacles)),
        }
    }

    /// The same problem with the required clearance `clearance` (m).
    ///
    /// # Errors
    /// [`PlanError::NonFinite`] for a NaN or infinite clearance, [`PlanError::Negative`]
    /// for a negative one.
    pub fn with_clearance(self, clearance: f64) -> Result<Self, PlanError> {
        non_negative("clearance", clearance)?;
        Ok(Self { clearance, ..self })
    }

    /// Checks the input every planner requires: finite start and goal with every
    /// coordinate within [`MAX_COORDINATE`] (m) in magnitude, clearance finite
    /// and >= 0, start and goal at least `clearance` from every obstacle, finite
    /// distances there.
    ///
    /// # Errors
    /// The first problem found, as a [`PlanError`].
    pub fn validate(&self) -> Result<(), PlanError> {
        finite_point("start", self.start)?;
        finite_point("goal", self.goal)?;
        for (field, value) in [("start", self.start), ("goal", self.goal)] {
            if value.abs().max_element() > MAX_COORDINATE {
                return Err(PlanError::PointOutOfRange {
                    field,
                    value,
                    limit: MAX_COORDINATE,
                });
            }
        }
        non_negative("clearance", self.clearance)?;
        for (i, o) in self.obstacles.iter().enumerate() {
            for (point, is_start) in [(self.start, true), (self.goal, false)] {
                let d = o.distance(point);
                if !d.is_finite() {
                    return Err(PlanError::NonFiniteDistance {
                        obstacle: i,
                        point,
                        value: d,
                    });
                }
                if d < self.clearance {
                    let (obstacle, distance, clearance) = (i, d, self.clearance);
                    return Err(if is_start {
                        PlanError::StartInsideObstacle {
                            point,
                            obstacle,
                            distance,
                            clearance,
                        }
                    } else {
                        PlanError::GoalInsideObstacle {
                            point,
                            obstacle,
                            distance,
                            clearance,
                        }
                    });
                }
            }
        }
        Ok(())
    }
}

impl std::fmt::Debug for Problem<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Problem")
            .field("start", &self.start)
            .field("goal", &self.goal)
            .field("obstacles", &self.obstacles.len())
            .field("clearance", &self.clearance)
            .field("index", &self.index.is_some())
            .finish()
    }
}

/// An obstacle index, prebuilt and borrowed or built for one plan.
pub(crate) enum SetRef<'a> {
    Owned(ObstacleSet<'a>),
    Borrowed(&'a ObstacleSet<'a>),
}

impl<'a> std::ops::Deref for SetRef<'a> {
    type Target = ObstacleSet<'a>;
    fn deref(&self) -> &ObstacleSet<'a> {
        match self {
            Self::Owned(s) => s,
            Self::Borrowed(s) => s,
        }
    }
}

/// What stopped a walk that did not reach its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Trap {
    /// The resultant force vanished (attraction and repulsion cancel).
    Stall,
    /// The walk made no net progress over the detection window (it oscillates or circles).
    Oscillation,
    /// The next fixed step would violate the clearance (it would enter an obstacle).
    Blocked,
}

/// How a planning run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Status {
    /// The path ends exactly on the goal.
    Reached,
    /// Trapped in a local minimum that the planner could not (or, for classic APF, does
    /// not try to) escape.
    LocalMinimum {
        /// Where the walk stopped, m.
        position: DVec3,
        /// Distance from there to the goal, m.
        goal_distance: f64,
        /// What kind of trap.
        trap: Trap,
        /// The obstacle judged responsible (index into the problem's slice), if any.
        obstacle: Option<usize>,
    },
    /// The step (APF) or iteration (RRT*) budget ran out before the goal.
    StepBudgetSpent {
        /// Distance from the path's last point to the goal, m.
        goal_distance: f64,
    },
    /// The wall-clock safety net (`time_budget_s`) ran out before the goal: unlike every
    /// other status, this one depends on the machine's speed.
    TimeBudgetSpent {
        /// Distance from the path's last point to the goal, m.
        goal_distance: f64,
    },
}

impl Status {
    /// True for [`Status::Reached`].
    #[must_use]
    pub fn is_reached(&self) -> bool {
        matches!(self, Self::Reached)
    }

    /// A short label ("reached", "local minimum (oscillation)", ...), for tables.
    #[must_use]
    pub fn label(&self) -> &'static str {
        match self {
            Self::Reached => "reached",
            Self::LocalMinimum { trap, .. } => match trap {
                Trap::Stall => "local minimum (stall)",
                Trap::Oscillation => "local minimum (oscillation)",
                Trap::Blocked => "local minimum (step blocked)",
            },
            Self::StepBudgetSpent { .. } => "step budget spent",
            Self::TimeBudgetSpent { .. } => "time budget spent",
        }
    }
}

/// One activation of the local-minimum escape (a virtual sub-target, docs/PAPER.md §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubTargetActivation {
    /// Step count at which the trap was detected.
    pub step: usize,
    /// Where the trap was detected, m.
    pub position: DVec3,
    /// The virtual sub-target placed, m.
    pub target: DVec3,
    /// The obstacle it goes round (index into the problem's slice).
    pub obstacle: usize,
    /// What kind of trap triggered it.
    pub trap: Trap,
}

/// Statistics of a planning run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Stats {
    /// APF: steps walked; RRT*: iterations run.
    pub steps: usize,
    /// Every activation of the local-minimum escape, in order (APF only).
    pub sub_targets: Vec<SubTargetActivation>,
    /// Smallest signed distance from the path (vertices and edges sampled at the
    /// planner's check resolution) to any obstacle surface, m; infinite without obstacles.
    pub min_clearance: f64,
    /// Length of the path, m.
    pub length: f64,
    /// Wall-clock planning time, s.
    pub planning_time_s: f64,
    /// RRT*: nodes in the tree (0 for APF).
    pub tree_nodes: usize,
    /// True when the wall-clock safety net (the options' `time_budget_s`) stopped any part
    /// of the run (the search or the shortcutting): the result then depends on the
    /// machine's speed and load. False when only the deterministic budgets (steps,
    /// iterations) and the search itself ended it: same input, same result on any machine.
    pub time_limited: bool,
}

/// The result of a planning run.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// How the run ended.
    pub status: Status,
    /// The path from the start, m. It ends on the goal exactly when the status is
    /// [`Status::Reached`]; otherwise it ends where the planner stopped. Every edge keeps
    /// the problem's clearance, whatever the status.
    pub path: Vec<DVec3>,
    /// Statistics.
    pub stats: Stats,
}

/// Length of a polyline, m.
#[must_use]
pub fn path_length(path: &[DVec3]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

/// Smallest signed distance (m) from the polyline `path` (m) to any of `obstacles`, with
/// vertices and points at most `resolution` (m) apart along every edge sampled; infinite
/// without obstacles or points.
#[must_use]
pub fn min_clearance(path: &[DVec3], obstacles: &[&dyn DistanceField], resolution: f64) -> f64 {
    sampled_minimum(path, resolution, &mut |p| {
        obstacles
            .iter()
            .map(|o| o.distance(p))
            .fold(f64::INFINITY, f64::min)
    })
}

/// Smallest `distance(p)` over the vertices of `path` (m) and points at most `resolution`
/// (m) apart along every edge (`f64::min`: NaN values are skipped); infinite without points.
pub(crate) fn sampled_minimum(
    path: &[DVec3],
    resolution: f64,
    distance: &mut dyn FnMut(DVec3) -> f64,
) -> f64 {
    let mut best = f64::INFINITY;
    let mut visit = |p: DVec3| best = best.min(distance(p));
    if let Some(first) = path.first() {
        visit(*first);
    }
    for w in path.windows(2) {
        let n = edge_samples(w[0], w[1], resolution);
        for k in 1..=n {
            visit(w[0].lerp(w[1], k as f64 / n as f64));
        }
    }
    best
}

/// The wall-clock safety net of one planning run: whether `budget_s` (s) has run out since
/// the run started, remembering that it did (the run's result then depends on the machine's
/// speed, [`Stats::time_limited`]).
pub(crate) struct Clock {
    t0: Instant,
    budget_s: f64,
    fired: Cell<bool>,
}

impl Clock {
    /// A clock started now with a budget of `budget_s` (s; infinite: never fires).
    pub(crate) fn start(budget_s: f64) -> Self {
        Self {
            t0: Instant::now(),
            budget_s,
            fired: Cell::new(false),
        }
    }

    /// True (and remembered) once the budget is spent.
    pub(crate) fn out_of_time(&self) -> bool {
        let out = self.t0.elapsed().as_secs_f64() >= self.budget_s;
        if out {
            self.fired.set(true);
        }
        out
    }

    /// Whether the budget was ever found spent.
    pub(crate) fn fired(&self) -> bool {
        self.fired.get()
    }

    /// Seconds since the start.
    pub(crate) fn elapsed_s(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }
}

/// Greedy shortcut: from each kept vertex, jump to the farthest later vertex joined by a
/// certified edge (the next vertex always is). At most `len^2 / 2` edge checks; once
/// `out_of_time()` is true no further shortcut is tried and the remaining vertices are
/// kept as they are (their edges are already certified). Generic over the vertex type:
/// points for the tool-space planners, joint vectors for [`crate::RrtConnect`].
pub(crate) fn shortcut<T: Clone>(
    path: &[T],
    clear: &dyn Fn(&T, &T) -> bool,
    out_of_time: &dyn Fn() -> bool,
) -> Vec<T> {
    let last = path.len() - 1;
    let mut out = vec![path[0].clone()];
    let mut i = 0;
    while i < last {
        let mut j = last;
        while j > i + 1 && (out_of_time() || !clear(&path[i], &path[j])) {
            j -= 1;
        }
        out.push(path[j].clone());
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Sphere;

    #[test]
    fn validate_names_the_obstacle() {
        let s = Sphere::new(DVec3::ZERO, 1.0).unwrap();
        let obs: [&dyn DistanceField; 1] = [&s];
        let p = Problem::new(DVec3::ZERO, DVec3::new(3.0, 0.0, 0.0), &obs);
        assert!(matches!(
            p.validate(),
            Err(PlanError::StartInsideObstacle { obstacle: 0, .. })
        ));
        let p = Problem::new(DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.5, 0.0, 0.0), &obs);
        assert!(matches!(
            p.validate(),
            Err(PlanError::GoalInsideObstacle { obstacle: 0, .. })
        ));
        let p = Problem {
            clearance: -1.0,
            ..Problem::new(DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.0, 4.0, 0.0), &obs)
        };
        assert!(matches!(p.validate(), Err(PlanError::Negative { .. })));
        assert!(matches!(
            p.with_clearance(-1.0),
            Err(PlanError::Negative {
                field: "clearance",
                ..
            })
        ));
        assert!(matches!(
            p.with_clearance(f64::NAN),
            Err(PlanError::NonFinite { .. })
        ));
    }
}
