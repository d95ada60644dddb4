//! The pipeline: scenario → path → joint angles → segment times → quintic trajectory →
//! verification.

use std::cell::Cell;

use apf_plan::{
    Apf, ApfOptions, ConfigSpace, Cuboid, Cylinder, DistanceField, Mode, Plan, PlanError, Planner,
    Problem as PlanProblem, RrtStar, RrtStarOptions, Sphere,
};
use dh_kin::{Branch, Elbow, PitchYawArm, PitchYawTarget, Shoulder};
use glam::DVec3;
use quintic::Trajectory;

use crate::Diagnostic;
use crate::arm::{
    ArmError, ArmModel, Contact, Ground, HeldTool, ToolSpaceArm, piece_name, point_segment_distance,
};
use crate::clearance_oracle::{ArmClearance, CouplingError, tool_couplings};
use crate::joint_plan::{ArmSpace, plan_held_joint_space, plan_joint_space};
use crate::robot::{IkStart, Robot};
use crate::scenario::{
    BranchChoice, Motion, Obstacle, PlannerMethod, PlannerSpec, Scenario, ScenarioError,
};
use crate::timing::{MotionFallback, PathTiming, TimingError, time_path};
use crate::verify::{MAX_SAMPLES, Verification, VerifyError, verify};

/// Why the pipeline stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The scenario is invalid.
    #[error("{0}")]
    Invalid(#[from] ScenarioError),
    /// `plan` needs a robot.
    #[error(
        "scenario `{scenario}` has no [robot] section: it is a path-planning scenario; use \
         `pickup compare` (or add [robot] to plan a trajectory)"
    )]
    NoRobot {
        /// Scenario name.
        scenario: String,
    },
    /// The planner rejected its input.
    #[error("planner: {0}")]
    Planner(#[from] PlanError),
    /// The planner did not reach the goal: where it stopped and why.
    #[error(
        "the {} planner did not reach the goal: {} after {steps} steps at ({:.6}, {:.6}, \
         {:.6}) m, {goal_distance:.6} m from the goal{}",
        .method.name(), .status.label(), .stop.x, .stop.y, .stop.z,
        crate::display::stop_reason(&.run.plan.stats).map_or(String::new(), |r| format!("; {r}"))
    )]
    NotReached {
        /// Planner method.
        method: PlannerMethod,
        /// Its status.
        status: apf_plan::Status,
        /// Steps (APF) or iterations (RRT*) taken.
        steps: usize,
        /// Where the path stopped (m).
        stop: DVec3,
        /// Distance from there to the goal (m).
        goal_distance: f64,
        /// The planner's run (its partial path and statistics), for reports of the failure.
        run: Box<PlannerRun>,
    },
    /// A path point has no IK solution.
    #[error(
        "inverse kinematics: path point {} at ({:.6}, {:.6}, {:.6}) m has no joint solution: \
         {source}",
        .index + 1, .point.x, .point.y, .point.z
    )]
    Unreachable {
        /// Index of the path point (0-based).
        index: usize,
        /// The point (m).
        point: DVec3,
        /// Why the kinematics found no solution.
        source: Box<dh_kin::KinError>,
        /// The planner's run that produced the path, for reports of the failure.
        run: Box<PlannerRun>,
        /// The tool path (m) without repeated points, as IK saw it.
        path: Vec<DVec3>,
    },
    /// Segment timing failed.
    #[error("timing: {0}")]
    Timing(#[from] TimingError),
    /// The trajectory could not be built.
    #[error("trajectory: {0}")]
    Trajectory(#[from] quintic::QuinticError),
    /// Verification could not run.
    #[error("verification: {0}")]
    Verify(#[from] VerifyError),
}

/// Distance fields of the scenario's obstacles.
///
/// # Errors
/// [`PlanError`] when a primitive rejects its parameters (the loader already checks them).
pub fn obstacle_fields(specs: &[Obstacle]) -> Result<Vec<Box<dyn DistanceField>>, PlanError> {
    specs
        .iter()
        .map(|s| -> Result<Box<dyn DistanceField>, PlanError> {
            Ok(match *s {
                Obstacle::Sphere { center, radius } => Box::new(Sphere::new(center, radius)?),
                Obstacle::Cylinder {
                    center,
                    radius,
                    height,
                } => Box::new(Cylinder::new(center, radius, height)?),
                Obstacle::Box {
                    center,
                    half_extents,
                } => Box::new(Cuboid::new(center, half_extents)?),
                // The half-space `z <= height`: its distance is the height above the plane
                // exactly (the arm model has its own rule for the ground, `split_obstacles`).
                Obstacle::Ground { height } => Box::new(apf_plan::Ground::new(height)?),
            })
        })
        .collect()
}

/// The planner `method` configured from the scenario's `[planner]` section.
///
/// # Errors
/// [`PlanError`] for options a planner rejects (the loader already checked them).
pub fn planner(spec: &PlannerSpec, method: PlannerMethod) -> Result<Box<dyn Planner>, PlanError> {
    Ok(match spec.apf(method) {
        Some(options) => Box::new(Apf::new(*options)?),
        None => Box::new(RrtStar::new(spec.rrt)?),
    })
}

/// Geometric problems found after parsing: start or goal inside (or too near) an obstacle,
/// start or goal out of the robot's reach, and (when those are fine) an end pose whose every
/// allowed arm configuration collides ([`end_pose_problems`]). Each names its TOML key and line.
#[must_use]
pub fn geometry_problems(scenario: &Scenario) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let fields = match obstacle_fields(&scenario.obstacles) {
        Ok(f) => f,
        Err(e) => {
            out.push(scenario.diagnostic("obstacles", e.to_string()));
            return out;
        }
    };
    let margin = scenario.planner.clearance;
    let robot = scenario.robot.as_ref().map(Robot::from_spec);
    let ends = task_ends(scenario);
    if !tour_only(scenario)
        && (scenario.task.goal - scenario.task.start).length() < PATH_POINT_MERGE
    {
        out.push(scenario.diagnostic(
            "task.goal",
            format!(
                "{} equals the start: there is nothing to plan",
                fmt_point(scenario, scenario.task.goal)
            ),
        ));
    }
    for &(key, p) in &ends {
        let f = crate::display::Format::new(scenario.units);
        for (i, field) in fields.iter().enumerate() {
            // The ground is the arm model's rule (the tip may touch it at the ends).
            if matches!(scenario.obstacles[i], Obstacle::Ground { .. }) {
                continue;
            }
            let d = field.distance(p);
            if d < margin {
                out.push(scenario.diagnostic(
                    key,
                    format!(
                        "{} is {} `obstacles[{i}]`: surface distance {}, required clearance {}",
                        fmt_point(scenario, p),
                        if d < 0.0 { "inside" } else { "too close to" },
                        f.length(d),
                        f.length(margin),
                    ),
                ));
            }
        }
        if let Some(Ok(robot)) = &robot
            && let Err(e) = robot.path_ik(&[p], scenario.task.tool)
        {
            out.push(scenario.diagnostic(
                key,
                format!(
                    "{} is not reachable: {}",
                    f.point(p),
                    crate::display::kin_error(&f, &e.source)
                ),
            ));
        }
    }
    if let Some(Err(e)) = robot {
        out.push(scenario.diagnostic("robot", e.to_string()));
    }
    if out.is_empty() {
        // The same whole-arm end-pose check `plan` makes before planning (validate == plan).
        out = end_pose_problems(scenario);
    }
    out
}

/// Whether the scenario is a tour without `task.start` and `task.goal` (then its task's
/// start and goal are the tour's home and basket).
fn tour_only(scenario: &Scenario) -> bool {
    scenario.tour.is_some() && !scenario.gives("task.start")
}

/// The ends `validate` and `plan` check, with their keys: the start and the goal, or a
/// tour's home and basket (once when they coincide).
fn task_ends(scenario: &Scenario) -> Vec<(&'static str, DVec3)> {
    let (start, goal) = (scenario.task.start, scenario.task.goal);
    if !tour_only(scenario) {
        return vec![("task.start", start), ("task.goal", goal)];
    }
    let home = if scenario.gives("task.home") && (start - goal).length() >= PATH_POINT_MERGE {
        Some(("task.home", start))
    } else {
        None
    };
    home.into_iter().chain([("task.basket", goal)]).collect()
}

fn fmt_point(scenario: &Scenario, p: DVec3) -> String {
    crate::display::Format::new(scenario.units).point(p)
}

/// Loads, validates (schema and geometry) a scenario file.
///
/// # Errors
/// [`ScenarioError`] listing every problem.
pub fn load_checked(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
    let scenario = crate::scenario::load(path)?;
    let problems = geometry_problems(&scenario);
    if problems.is_empty() {
        Ok(scenario)
    } else {
        Err(ScenarioError {
            origin: path.display().to_string(),
            diagnostics: problems,
        })
    }
}

/// One planner's result on a scenario.
#[derive(Debug, Clone)]
pub struct PlannerRun {
    /// Planner method.
    pub method: PlannerMethod,
    /// The plan (status, path, statistics).
    pub plan: Plan,
    /// Minimum clearance of the returned path, re-checked here along every edge (m).
    pub min_clearance: f64,
}

impl PlannerRun {
    /// A run of `method` that reached its goal along `path` (m), with the path's length and
    /// `min_clearance` (m) in its statistics and every other statistic `stats`'s.
    #[must_use]
    pub fn reached(
        method: PlannerMethod,
        path: Vec<DVec3>,
        min_clearance: f64,
        stats: apf_plan::Stats,
    ) -> Self {
        PlannerRun {
            method,
            plan: Plan {
                status: apf_plan::Status::Reached,
                stats: apf_plan::Stats {
                    length: apf_plan::path_length(&path),
                    min_clearance,
                    ..stats
                },
                path,
            },
            min_clearance,
        }
    }
}

/// Spacing of the clearance re-check along path edges (m).
pub const PATH_CHECK_RESOLUTION: f64 = 0.001;

/// Runs planner `method` on the scenario.
///
/// # Errors
/// [`PlanError`] for bad input.
pub fn run_planner(scenario: &Scenario, method: PlannerMethod) -> Result<PlannerRun, PlanError> {
    let fields = obstacle_fields(&scenario.obstacles)?;
    let (keys, _) = split_obstacles(&scenario.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    run_planner_among(scenario, method, &refs)
}

/// Runs planner `method` on the scenario among already-built obstacle fields.
fn run_planner_among(
    scenario: &Scenario,
    method: PlannerMethod,
    refs: &[&dyn DistanceField],
) -> Result<PlannerRun, PlanError> {
    let problem = PlanProblem::new(scenario.task.start, scenario.task.goal, refs)
        .with_clearance(scenario.planner.clearance)?;
    let plan = planner(&scenario.planner, method)?.plan(&problem)?;
    let min_clearance = apf_plan::min_clearance(&plan.path, refs, PATH_CHECK_RESOLUTION);
    Ok(PlannerRun {
        method,
        plan,
        min_clearance,
    })
}

/// Everything `pickup plan` produces.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The scenario (SI).
    pub scenario: Scenario,
    /// The robot built from the scenario.
    pub robot: Robot,
    /// The planner's result.
    pub planner: PlannerRun,
    /// The tool path used (m): the planner's path without repeated points.
    pub path: Vec<DVec3>,
    /// Joint angles at every path point (rad).
    pub joints: Vec<Vec<f64>>,
    /// Segment timing.
    pub timing: PathTiming,
    /// The quintic trajectory.
    pub trajectory: Trajectory,
    /// Independent verification.
    pub verification: Verification,
    /// Largest distance of the executed tool path (FK of every trajectory sample) from the
    /// planned path (m): see [`path_deviation`].
    pub path_deviation: f64,
    /// Whether the path was planned with the whole arm (its tool-space fields,
    /// [`ToolSpaceArm`], or in joint space): because the tool-only path's motion collided on
    /// every allowed branch, or because the held joint-space route's motion was faster
    /// ([`Outcome::replaced`]).
    pub whole_arm: bool,
    /// Which planner produced the plan.
    pub planner_used: PlannerUsed,
    /// The route whose verified `optimal` motion this plan replaced, because the held
    /// joint-space route's was faster ([`ROUTE_COMPARISON_RATIO`]); `None` otherwise.
    pub replaced: Option<ReplacedRoute>,
}

/// A route whose verified motion [`plan`] replaced with a faster one
/// ([`Outcome::replaced`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplacedRoute {
    /// The route.
    pub planner_used: PlannerUsed,
    /// Its motion's total time (s).
    pub total: f64,
}

/// Which planner produced a plan's path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlannerUsed {
    /// The scenario's planner, on the tool point alone (the paper's method).
    ToolPoint(PlannerMethod),
    /// A planner among the whole arm's tool-space fields ([`ToolSpaceArm`]), tool orientation
    /// held on one branch.
    ToolSpaceArm(PlannerMethod),
    /// RRT-Connect over joint angles with the whole arm ([`crate::joint_plan`]), the path's
    /// tool free to tilt between the ends (`optimal` motion still holds it where the task
    /// does: it moves the path's points onto the tool's couplings).
    JointSpace,
    /// RRT-Connect over the joint angles that hold the tool's orientation (the task's
    /// `tool`), with the whole arm ([`crate::joint_plan::plan_held_joint_space`]).
    JointSpaceHeld,
    /// A tour leg's straight joint-space motion between its raised ends ([`plan_leg`]): no
    /// planner ran; the motion passed the whole-arm verification as it was.
    JointLine,
}

impl PlannerUsed {
    /// Its name in reports: `improved-apf`, `rrt-star (whole arm, tool space)`,
    /// `rrt-connect (whole arm, joint space)`.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Self::ToolPoint(m) => m.name().to_string(),
            Self::ToolSpaceArm(m) => format!("{} (whole arm, tool space)", m.name()),
            Self::JointSpace => "rrt-connect (whole arm, joint space)".to_string(),
            Self::JointSpaceHeld => "rrt-connect (whole arm, joint space, tool held)".to_string(),
            Self::JointLine => "joint-space line (tour leg)".to_string(),
        }
    }

    /// True for a whole-arm replan (tool space or joint space).
    #[must_use]
    pub fn is_whole_arm(&self) -> bool {
        matches!(
            self,
            Self::ToolSpaceArm(_) | Self::JointSpace | Self::JointSpaceHeld
        )
    }
}

impl Outcome {
    /// `true` when the trajectory passed every check.
    #[must_use]
    pub fn verified(&self) -> bool {
        self.verification.within_limits() && self.verification.collision_free()
    }
}

/// Points closer than this (m) are one path point.
const PATH_POINT_MERGE: f64 = 1e-9;

/// Most rounds of Cartesian waypoint insertion (each splits every segment whose executed
/// tool path strays beyond the tolerance at its Cartesian midpoint): a segment is cut into at
/// most `2^MAX_INSERTION_ROUNDS` pieces.
pub const MAX_INSERTION_ROUNDS: usize = 10;

/// Most path points waypoint insertion produces.
pub const MAX_PATH_POINTS: usize = 4096;

/// Samples of the joint-space line per segment at which insertion measures how far the
/// tool strays (rest-to-rest segments follow that line exactly).
pub const INSERTION_SAMPLES: usize = 16;

/// Largest distance (m) of the executed tool path from the planned path: at every sample
/// of `trajectory` at `rate_hz` (segment ends included), the tool point (FK) against the
/// planned segment between the path points that trajectory segment joins.
///
/// # Errors
/// [`PipelineError`] when sampling or FK fail.
pub fn path_deviation(
    robot: &Robot,
    trajectory: &Trajectory,
    path: &[DVec3],
    rate_hz: f64,
) -> Result<f64, PipelineError> {
    Ok(segment_strays(robot, trajectory, path, None, rate_hz)?
        .into_iter()
        .fold(0.0, |m, [d, _]| m.max(d)))
}

/// Per trajectory segment, the largest distance (m) of the sampled tool point from its
/// planned segment (see [`path_deviation`]) and, with `held` (the held tool and, per
/// segment, whether both its ends keep it), the largest sampled tilt (rad) of the tool:
/// one FK per sample for both. The tilt is 0 without `held` and in a segment whose ends
/// already tilt beyond `max_tilt` (splitting it cannot help: its points do not hold the
/// tool), and NaN counts as a tilt past any limit (no asked approach on the base axis).
fn segment_strays(
    robot: &Robot,
    trajectory: &Trajectory,
    path: &[DVec3],
    held: Option<(HeldTool, &[bool])>,
    rate_hz: f64,
) -> Result<Vec<[f64; 2]>, PipelineError> {
    let starts = trajectory.segment_starts();
    let mut worst = vec![[0.0f64; 2]; path.len().saturating_sub(1)];
    for sample in trajectory.sample(rate_hz)? {
        let seg = starts
            .partition_point(|&s| s <= sample.t)
            .saturating_sub(1)
            .min(path.len().saturating_sub(2));
        let (Some(&a), Some(&b)) = (path.get(seg), path.get(seg + 1)) else {
            continue;
        };
        let tool = robot
            .chain()
            .fk(&sample.position)
            .map_err(|e| PipelineError::Verify(e.into()))?;
        let w = &mut worst[seg];
        w[0] = w[0].max(point_segment_distance(tool.translation, a, b));
        if let Some((tool_held, ends)) = held
            && ends.get(seg).copied().unwrap_or(false)
        {
            let tilt = tool_held.tilt(&tool);
            w[1] = if tilt.is_nan() {
                f64::INFINITY
            } else {
                w[1].max(tilt)
            };
        }
    }
    Ok(worst)
}

/// Per segment of the path through `joints`, whether both its ends keep the held tool
/// within its `max_tilt` (see [`segment_strays`]).
fn held_ends(model: &ArmModel<'_>, held: HeldTool, joints: &[Vec<f64>]) -> Vec<bool> {
    let holds = |q: &[f64]| {
        model
            .chain()
            .fk(q)
            .is_ok_and(|frame| held.tilt(&frame) <= held.max_tilt)
    };
    joints
        .windows(2)
        .map(|w| holds(&w[0]) && holds(&w[1]))
        .collect()
}

/// Largest sampled distance (m) of the tool, moving along the joint-space line from
/// `qa` to `qb`, from the segment `a`-`b`.
fn joint_line_deviation(robot: &Robot, qa: &[f64], qb: &[f64], a: DVec3, b: DVec3) -> f64 {
    let mut q = qa.to_vec();
    (1..INSERTION_SAMPLES)
        .map(|k| {
            let s = k as f64 / INSERTION_SAMPLES as f64;
            for ((qi, &x), &y) in q.iter_mut().zip(qa).zip(qb) {
                *qi = x + s * (y - x);
            }
            robot
                .tool_position(&q)
                .map_or(f64::INFINITY, |p| point_segment_distance(p, a, b))
        })
        .fold(0.0, f64::max)
}

fn unreachable(e: crate::robot::PathIkError, run: &PlannerRun, path: &[DVec3]) -> PipelineError {
    PipelineError::Unreachable {
        index: e.index,
        point: e.point,
        source: Box::new(e.source),
        run: Box::new(run.clone()),
        path: path.to_vec(),
    }
}

/// The path with Cartesian waypoints inserted (and its joints) so that joint interpolation
/// between consecutive waypoints keeps the tool within `tolerance` (m) of the planned
/// segment, sampled along the joint-space line ([`INSERTION_SAMPLES`]): every offending
/// segment is split at its Cartesian midpoint, at most [`MAX_INSERTION_ROUNDS`] rounds and
/// [`MAX_PATH_POINTS`] points.
fn densify(
    scenario: &Scenario,
    run: &PlannerRun,
    robot: &Robot,
    start: &IkStart,
    mut path: Vec<DVec3>,
    tolerance: f64,
) -> Result<(Vec<DVec3>, Vec<Vec<f64>>), PipelineError> {
    let tool = scenario.task.tool;
    let mut joints = robot
        .path_ik_on(&path, tool, start)
        .map_err(|e| unreachable(e, run, &path))?;
    for _ in 0..MAX_INSERTION_ROUNDS {
        let mut next = Vec::with_capacity(2 * path.len());
        let mut split = false;
        for (k, w) in path.windows(2).enumerate() {
            next.push(w[0]);
            let room = next.len() + (path.len() - k) < MAX_PATH_POINTS;
            if room
                && joint_line_deviation(robot, &joints[k], &joints[k + 1], w[0], w[1]) > tolerance
            {
                next.push(w[0].lerp(w[1], 0.5));
                split = true;
            }
        }
        next.extend(path.last().copied());
        if !split {
            break;
        }
        path = next;
        joints = robot
            .path_ik_on(&path, tool, start)
            .map_err(|e| unreachable(e, run, &path))?;
    }
    Ok((path, joints))
}

/// The IK branches `plan` tries, in order: the paper's arm honours `task.branch` (auto: the
/// paper's elbow-up first, then elbow-down); other chains have no named branch (`None`; their
/// starts are their clear numeric solutions, [`ik_starts`]).
fn branches(scenario: &Scenario, robot: &Robot) -> Vec<Option<Branch>> {
    let up = Branch::PAPER;
    let down = Branch {
        elbow: Elbow::Negative,
        ..up
    };
    if robot.pitch_yaw().is_none() {
        return vec![None];
    }
    match scenario.task.branch {
        BranchChoice::Auto => vec![Some(up), Some(down)],
        BranchChoice::ElbowUp => vec![Some(up)],
        BranchChoice::ElbowDown => vec![Some(down)],
    }
}

/// Where `plan` starts the IK of a tool-space route, in order: the paper's arm, each of
/// `branches`; a custom chain, each of its clear solutions at the start (`chain_ends`' starts,
/// [`end_configurations`]), or, where none is clear, numeric IK from its seeds (the path's IK
/// then reports what fails).
fn ik_starts(branches: &[Option<Branch>], chain_ends: Option<&Ends>) -> Vec<IkStart> {
    match chain_ends {
        Some((starts, _)) if !starts.is_empty() => {
            starts.iter().cloned().map(IkStart::Configuration).collect()
        }
        _ => branches.iter().copied().map(IkStart::Branch).collect(),
    }
}

/// The first of a custom chain's clear configurations at tool point `p`
/// ([`end_configurations`]: the first in [`Robot::ik_solutions`]' order whose whole arm is
/// clear), where a tour leg starts and a tour's place stands; `None` where none is clear (or
/// the robot is the paper's arm, whose tours keep one branch).
pub(crate) fn first_clear_configuration(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    p: DVec3,
) -> Option<Vec<f64>> {
    robot.pitch_yaw().is_none().then_some(())?;
    let candidates = EndCandidates::new(scenario, robot);
    end_configurations(&candidates, &ArmSpace::new(model), p)
        .into_iter()
        .next()
}

/// Where the ground is and which file obstacles are distance fields: `(field keys, ground)`.
/// `Obstacle::Ground { height }` goes to `ground` (the arm model's own rule: no piece below
/// it, the tip touching it only near the ends) and out of the keys; every other obstacle's
/// key is its index in the file.
pub(crate) fn split_obstacles(specs: &[Obstacle]) -> (Vec<usize>, Option<f64>) {
    let keys = (0..specs.len())
        .filter(|&i| !matches!(specs[i], Obstacle::Ground { .. }))
        .collect();
    let ground = specs.iter().find_map(|o| match *o {
        Obstacle::Ground { height } => Some(height),
        _ => None,
    });
    (keys, ground)
}

/// Everything one attempt of `plan` built.
struct Attempt {
    planner: PlannerRun,
    path: Vec<DVec3>,
    joints: Vec<Vec<f64>>,
    timing: PathTiming,
    trajectory: Trajectory,
    verification: Verification,
    deviation: f64,
}

/// Turns a planned tool path into a timed, verified trajectory on `branch`: Cartesian
/// waypoints inserted where the joint-space line between waypoints strays more than
/// `tolerance` (m) from the planned path (what a rest-to-rest segment follows), IK, timing,
/// the quintic trajectory, verification, the executed path's deviation. With `strict` and a
/// via or smooth motion (which leaves the joint-space line), waypoints are also inserted in
/// the segments whose sampled executed path strays, and the path is timed again, at most
/// [`MAX_INSERTION_ROUNDS`] times. `pass` says what an earlier pass over the same path
/// learned ([`Pass`]).
#[allow(clippy::too_many_arguments)]
fn execute(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    planner_run: PlannerRun,
    start: &IkStart,
    tolerance: f64,
    strict: bool,
    pass: &Pass,
) -> Result<Attempt, PipelineError> {
    let densified = densify_plan(scenario, robot, &planner_run, start, tolerance)?;
    execute_densified(
        scenario,
        robot,
        model,
        planner_run,
        start,
        densified,
        (tolerance, strict),
        pass,
    )
}

/// A densified tool path (m) and its joints (rad), one configuration per point.
type Densified = (Vec<DVec3>, Vec<Vec<f64>>);

/// The first IK start's failure on the tool path: its timed result, or its densified path
/// when that must collide and was not timed ([`passes_through_a_collision`]). One per plan,
/// so its size does not matter.
#[allow(clippy::large_enum_variant)]
enum FirstFailure<'s> {
    /// The start was timed (or failed before timing).
    Timed(Result<Attempt, PipelineError>),
    /// The start's path must collide; it is timed only to report the failure.
    Doomed(&'s IkStart, Densified),
}

/// The least time a motion that stops at every point of the joint path `joints` (rad)
/// can take: the sum over its segments of the slowest joint's time-optimal rest-to-rest
/// time under all of `limits` ([`quintic::rest_to_rest::limited_common_time`]); infinite
/// where a segment has none.
fn path_time_bound(joints: &[Vec<f64>], limits: &[quintic::Limits]) -> f64 {
    joints
        .windows(2)
        .map(|w| {
            quintic::rest_to_rest::limited_common_time(&w[0], &w[1], limits)
                .unwrap_or(f64::INFINITY)
        })
        .sum()
}

/// The first half of [`execute`]: the planned tool path without repeated points, densified
/// for `tolerance` (m) on `start` ([`densify`]), and its joints.
fn densify_plan(
    scenario: &Scenario,
    robot: &Robot,
    planner_run: &PlannerRun,
    start: &IkStart,
    tolerance: f64,
) -> Result<Densified, PipelineError> {
    let mut path = planner_run.plan.path.clone();
    path.dedup_by(|a, b| (*a - *b).length() < PATH_POINT_MERGE);
    densify(scenario, planner_run, robot, start, path, tolerance)
}

/// The second half of [`execute`]: timing, trajectory and verification of a densified
/// path (`tolerance` in m and `strict` as there).
#[allow(clippy::too_many_arguments)]
fn execute_densified(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    planner_run: PlannerRun,
    start: &IkStart,
    (path, joints): Densified,
    (tolerance, strict): (f64, bool),
    pass: &Pass,
) -> Result<Attempt, PipelineError> {
    let refine = |path: &[DVec3], _: &[Vec<f64>], split: &[bool]| {
        let next = split_where(path, split, |a, b| a.lerp(*b, 0.5));
        let joints = robot
            .path_ik_on(&next, scenario.task.tool, start)
            .map_err(|e| unreachable(e, &planner_run, &next))?;
        Ok((next, joints))
    };
    let timed = time_path_within(
        scenario, robot, model, path, joints, tolerance, strict, pass, &refine,
    )?;
    finish_attempt(scenario, robot, model, planner_run, timed)
}

/// Splits the polyline `items` in the middle (`mid`) of every piece `k` with `split[k]`.
fn split_where<T: Clone>(items: &[T], split: &[bool], mid: impl Fn(&T, &T) -> T) -> Vec<T> {
    let mut next = Vec::with_capacity(2 * items.len());
    for (w, &s) in items.windows(2).zip(split) {
        next.push(w[0].clone());
        if s {
            next.push(mid(&w[0], &w[1]));
        }
    }
    next.extend(items.last().cloned());
    next
}

/// How [`time_path_within`] refines a path whose executed motion strays: the new path and
/// joints from the old ones and the pieces to split.
type Refine<'r> = dyn Fn(&[DVec3], &[Vec<f64>], &[bool]) -> Result<(Vec<DVec3>, Vec<Vec<f64>>), PipelineError>
    + 'r;

/// A timed path: its tool points, joints, timing and trajectory.
type Timed = (Vec<DVec3>, Vec<Vec<f64>>, PathTiming, Trajectory);

/// How [`time_path_within`] times a path: the first pass as the scenario asks, a later pass
/// over the same path with what the first one learned.
#[derive(Clone, Debug, Default)]
struct Pass {
    /// A `smooth` or `via` motion keeps the joints within their position ranges
    /// ([`Robot::motion_limits`]); without, the verification alone checks them.
    ranged: bool,
    /// Why `optimal` did not apply to this path on an earlier pass: it is not tried again
    /// (the optimiser is deterministic and its limits always hold the ranges), and the
    /// timing carries the same reason.
    optimal_failed: Option<MotionFallback>,
}

impl Pass {
    /// The pass that keeps a `smooth` or `via` motion within the position ranges, after
    /// `first` swung past one ([`swings_past_a_range`]).
    fn within_ranges(first: &PathTiming) -> Pass {
        Pass {
            ranged: true,
            optimal_failed: first.fallback.clone(),
        }
    }
}

/// Times the joints and builds the trajectory; with `strict` and via-point motion, refines the
/// pieces whose sampled executed tool path strays beyond `tolerance` (m) and times again, at
/// most [`MAX_INSERTION_ROUNDS`] times. An `optimal` motion ([`optimal_attempt`]) returns its
/// own knots and their tool points; where it cannot apply (or did not on an earlier `pass`),
/// the path is timed as `smooth` and the timing carries the reason.
#[allow(clippy::too_many_arguments)]
fn time_path_within(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    path: Vec<DVec3>,
    joints: Vec<Vec<f64>>,
    tolerance: f64,
    strict: bool,
    pass: &Pass,
    refine: &Refine<'_>,
) -> Result<Timed, PipelineError> {
    let mut timing_spec = scenario.timing.clone();
    let mut fallback = None;
    if timing_spec.motion == Motion::Optimal {
        let reason = match &pass.optimal_failed {
            Some(earlier) => Err(earlier.reason.clone()),
            None => optimal_attempt(scenario, robot, model, &joints),
        };
        match reason {
            Ok((timing, trajectory, knots)) => {
                return Ok((tool_points(robot, &knots)?, knots, timing, trajectory));
            }
            Err(reason) => {
                timing_spec.motion = Motion::Smooth;
                fallback = Some(MotionFallback {
                    motion: Motion::Smooth,
                    reason,
                });
            }
        }
    }
    let limits = if pass.ranged {
        robot.motion_limits()
    } else {
        robot.rate_limits()
    };
    let (path, joints, mut timing, trajectory) = time_path_refined(
        scenario,
        robot,
        model,
        &limits,
        &timing_spec,
        (path, joints),
        tolerance,
        strict,
        refine,
    )?;
    timing.fallback = fallback;
    Ok((path, joints, timing, trajectory))
}

/// The tool's couplings ([`tool_couplings`]) that every configuration of `joints` keeps
/// within [`quintic::SMOOTH_COUPLING_TOLERANCE`]: what a `smooth` motion through them holds
/// along the way. None for a custom chain or a free tool; a coupling that some
/// configuration breaks (a yaw unwrapped by a turn, which leaves the tool's approach as it
/// is) is left out.
fn kept_couplings(
    robot: &Robot,
    tool: crate::scenario::ToolSpec,
    joints: &[Vec<f64>],
) -> Vec<quintic::LinearCoupling> {
    let Some(first) = joints.first() else {
        return Vec::new();
    };
    tool_couplings(robot, tool, first)
        .unwrap_or_default()
        .into_iter()
        .filter(|c| {
            joints
                .iter()
                .all(|q| c.residual(q).abs() <= quintic::SMOOTH_COUPLING_TOLERANCE)
        })
        .collect()
}

/// The timing loop of [`time_path_within`] for a motion other than `optimal` (`timing`).
#[allow(clippy::too_many_arguments)]
fn time_path_refined(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    limits: &[quintic::Limits],
    timing_spec: &crate::scenario::TimingSpec,
    (mut path, mut joints): (Vec<DVec3>, Vec<Vec<f64>>),
    tolerance: f64,
    strict: bool,
    refine: &Refine<'_>,
) -> Result<Timed, PipelineError> {
    let rate = scenario.output.sample_rate;
    let mut rounds = 0;
    loop {
        let couplings = kept_couplings(robot, scenario.task.tool, &joints);
        let timing = time_path(timing_spec, &joints, limits, &couplings)?;
        let trajectory = Trajectory::new(
            &joints,
            &timing.durations(),
            Some(&timing.velocities),
            Some(&timing.accelerations),
        )?;
        let samples = trajectory.total_duration() * rate;
        if !strict
            || timing_spec.motion == Motion::RestToRest
            || rounds >= MAX_INSERTION_ROUNDS
            || samples.is_nan()
            || samples > MAX_SAMPLES as f64
        {
            return Ok((path, joints, timing, trajectory));
        }
        rounds += 1;
        let held = model.held_tool();
        let ends = held.map(|h| held_ends(model, h, &joints));
        let max_tilt = held.map_or(f64::INFINITY, |h| h.max_tilt);
        let split: Vec<bool> =
            segment_strays(robot, &trajectory, &path, held.zip(ends.as_deref()), rate)?
                .iter()
                .map(|&[d, t]| d > tolerance || t > max_tilt)
                .collect();
        if split.iter().all(|&s| !s) || path.len() >= MAX_PATH_POINTS {
            return Ok((path, joints, timing, trajectory));
        }
        (path, joints) = refine(&path, &joints, &split)?;
    }
}

/// `optimal` motion on the path's joints ([`crate::timing::optimal_path`]): the whole arm
/// as the constraint, the tool orientation as couplings, and the pipeline's verification of
/// the sampled trajectory as the certificate of every accepted step. With
/// `planner.path_tolerance` set in the file, the tool must also stay within it of the path.
/// `Err` says why the optimiser cannot apply (the caller falls back to `smooth`).
fn optimal_attempt(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    joints: &[Vec<f64>],
) -> Result<(PathTiming, Trajectory, Vec<Vec<f64>>), String> {
    let rate = scenario.output.sample_rate;
    // A custom chain's held tool is not linear in its joints: its tilt is held by the
    // constraint instead of couplings (and verified, as every held motion's).
    let (couplings, tilt_reading) = match tool_couplings(robot, scenario.task.tool, &joints[0]) {
        Ok(couplings) => (couplings, false),
        Err(CouplingError::NotLinear) => (Vec::new(), true),
        Err(e) => return Err(format!("`optimal` does not apply: {e}; timed as `smooth`")),
    };
    let band = scenario
        .planner
        .path_tolerance
        .map(|tolerance| -> Result<_, String> {
            let path = joints
                .iter()
                .map(|q| robot.tool_position(q))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| format!("`optimal` does not apply: kinematics: {e}"))?;
            Ok((path, tolerance))
        })
        .transpose()?;
    let constraint = ArmClearance::new(model)
        .with_path_band(band)
        .with_tilt_reading(tilt_reading);
    let mut certify = |s: &quintic::Spline| {
        verify(robot, s.trajectory(), model, rate)
            .is_ok_and(|v| v.within_limits() && v.collision_free())
    };
    let (timing, spline) = crate::timing::optimal_path(
        &scenario.timing,
        joints,
        &robot.motion_limits(),
        &constraint,
        &couplings,
        &mut certify,
    )
    .map_err(|e| format!("`optimal` found no certified motion ({e}); timed as `smooth`"))?;
    Ok((
        timing,
        spline.trajectory().clone(),
        spline.waypoints().to_vec(),
    ))
}

/// Verifies a timed trajectory and measures its deviation from the path: the [`Attempt`].
fn finish_attempt(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    planner_run: PlannerRun,
    (path, joints, timing, trajectory): Timed,
) -> Result<Attempt, PipelineError> {
    let rate = scenario.output.sample_rate;
    let verification = verify(robot, &trajectory, model, rate).map_err(|e| match e {
        // Too many samples is the sample rate's fault: name its key and line.
        VerifyError::TooManySamples { .. } => PipelineError::Invalid(ScenarioError {
            origin: scenario.name.clone(),
            diagnostics: vec![scenario.diagnostic("output.sample_rate", e.to_string())],
        }),
        other => PipelineError::Verify(other),
    })?;
    // After verification, which rejects sample rates that would take too many samples.
    let deviation = path_deviation(robot, &trajectory, &path, rate)?;
    Ok(Attempt {
        planner: planner_run,
        path,
        joints,
        timing,
        trajectory,
        verification,
        deviation,
    })
}

impl Attempt {
    fn verified(&self) -> bool {
        self.verification.within_limits() && self.verification.collision_free()
    }
}

/// Whether every motion through the configurations `joints` (rad) meets something: the
/// scenario's motion passes through its waypoints (every motion but `optimal`, which moves
/// its knots), and an interior one puts the arm below its required clearance (obstacles,
/// the ground, itself: [`ArmClearance`], the verification's own reading). The ends are left
/// to the end-pose checks (a tour leg's tool may touch the ground there). Timing such a path
/// would only confirm the collision. With `strict` (the timing's tolerance, [`execute`]) a
/// `smooth` or `via` timing may insert points and solve the IK again, so the configurations
/// that run need not be these: only a rest-to-rest motion is judged then.
fn passes_through_a_collision(
    scenario: &Scenario,
    model: &ArmModel<'_>,
    joints: &[Vec<f64>],
    strict: bool,
) -> bool {
    use quintic::ConfigConstraint;
    let motion = scenario.timing.motion;
    if motion == Motion::Optimal || (strict && motion != Motion::RestToRest) || joints.len() < 3 {
        return false;
    }
    let clearance = ArmClearance::new(model);
    joints[1..joints.len() - 1]
        .iter()
        .any(|q| clearance.clearance(q) < 0.0)
}

/// Whether `a` failed verification only because a joint left its position range, in a
/// `smooth` or `via` motion (`asked`: the scenario's motion; a range can constrain those,
/// while rest-to-rest pieces are monotone and `optimal` returns only verified motions).
fn swings_past_a_range(a: &Attempt, asked: Motion) -> bool {
    let failed = a.verification.failed_checks();
    matches!(a.timing.ran(asked), Motion::Smooth | Motion::Via)
        && !failed.is_empty()
        && failed
            .iter()
            .all(|f| f.check == crate::verify::Check::Position)
}

/// Executes a joint-space plan (configurations `waypoints`, rad, every straight edge
/// certified clear): joint-space midpoints inserted wherever the tool, moving along the
/// joint-space line, strays more than `tolerance` (m) from the chord between the tool points
/// ([`densify_joints`]; the midpoints lie on certified edges), timing, the trajectory (with
/// via-point motion, pieces whose executed tool path strays are split in joint space and timed
/// again), verification.
///
/// A `smooth` or `via` motion passes through the configurations but leaves the straight
/// edges between them (it rounds the path's corners), so its arm can meet what the edges
/// pass closely. Where it does, the pieces where it meets something are split at their
/// joint-space midpoints (on the certified edges: the motion's detour from an edge shrinks
/// with its piece) and the path is timed again, at most `corner_rounds` times
/// ([`MAX_CORNER_ROUNDS`]); if the motion still collides, it is timed `rest-to-rest`, which
/// follows the certified edges, and the timing says why ([`PathTiming::fallback`]).
#[allow(clippy::too_many_arguments)]
fn execute_joints(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    planner_run: PlannerRun,
    waypoints: Vec<Vec<f64>>,
    tolerance: f64,
    corner_rounds: usize,
) -> Result<Attempt, PipelineError> {
    let (path, joints) = densify_joints(robot, waypoints, tolerance)?;
    let refine = |_: &[DVec3], joints: &[Vec<f64>], split: &[bool]| {
        let next = split_where(joints, split, |a, b| midpoint(a, b));
        Ok((tool_points(robot, &next)?, next))
    };
    let on_edges = (path.clone(), joints.clone());
    let mut current = (path, joints);
    let mut rounds = 0;
    loop {
        let timed = time_path_within(
            scenario,
            robot,
            model,
            current.0,
            current.1,
            tolerance,
            true,
            &Pass::default(),
            &refine,
        )?;
        let attempt = finish_attempt(scenario, robot, model, planner_run.clone(), timed)?;
        let ran = attempt.timing.ran(scenario.timing.motion);
        // `rest-to-rest` follows the edges; a certified `optimal` motion is verified.
        if attempt.verification.collision_free() || !matches!(ran, Motion::Smooth | Motion::Via) {
            return Ok(attempt);
        }
        let split = colliding_pieces(scenario, model, &attempt)?;
        let room = MAX_PATH_POINTS.saturating_sub(attempt.joints.len());
        let wanted = split.iter().filter(|&&s| s).count();
        if rounds >= corner_rounds || wanted == 0 || wanted > room {
            return rest_to_rest_on_edges(
                scenario,
                robot,
                model,
                planner_run,
                on_edges,
                &attempt,
                rounds,
            );
        }
        rounds += 1;
        let next = split_where(&attempt.joints, &split, |a, b| midpoint(a, b));
        current = (tool_points(robot, &next)?, next);
    }
}

/// Most rounds of the joint-space execution (`execute_joints`) that split the pieces of a
/// joint-space path where the timed motion's arm meets something, before the motion is
/// timed `rest-to-rest`.
pub const MAX_CORNER_ROUNDS: usize = 4;

/// The joint-space midpoint of two configurations.
fn midpoint(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect()
}

/// The pieces of `attempt`'s trajectory (one per pair of consecutive `attempt.joints`)
/// where the whole arm's worst reading (obstacles with the required clearance, the ground,
/// itself; [`ArmClearance`]) is below its requirement at a sample at the output's rate, and
/// the piece of every collision the verification found between samples.
fn colliding_pieces(
    scenario: &Scenario,
    model: &ArmModel<'_>,
    attempt: &Attempt,
) -> Result<Vec<bool>, PipelineError> {
    use quintic::ConfigConstraint;
    let pieces = attempt.joints.len().saturating_sub(1);
    let starts = attempt.trajectory.segment_starts();
    let piece_at = |t: f64| {
        starts
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
            .min(pieces.saturating_sub(1))
    };
    let mut split = vec![false; pieces];
    let clearance = ArmClearance::new(model);
    let samples = attempt
        .trajectory
        .sample(scenario.output.sample_rate)
        .map_err(|e| PipelineError::Verify(e.into()))?;
    for sample in samples {
        if clearance.clearance(&sample.position) < 0.0 {
            split[piece_at(sample.t)] = true;
        }
    }
    for finding in attempt.verification.findings(scenario.units) {
        if !finding.check.is_limit() {
            split[piece_at(finding.site.time())] = true;
        }
    }
    Ok(split)
}

/// The fallback of [`execute_joints`]: the joint-space path `on_edges` (tool points and
/// configurations) timed `rest-to-rest`, with the reason (`attempt`'s collision after
/// `rounds` rounds of splitting).
#[allow(clippy::too_many_arguments)]
fn rest_to_rest_on_edges(
    scenario: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    planner_run: PlannerRun,
    (path, joints): (Vec<DVec3>, Vec<Vec<f64>>),
    attempt: &Attempt,
    rounds: usize,
) -> Result<Attempt, PipelineError> {
    let ran = attempt.timing.ran(scenario.timing.motion);
    let collision = attempt
        .verification
        .findings(scenario.units)
        .into_iter()
        .find(|f| !f.check.is_limit())
        .map_or_else(|| "a collision".to_string(), |f| f.message);
    let sentence = format!(
        "`{}` left the joint-space path's certified edges ({collision}; {rounds} round(s) of \
         splitting the pieces did not clear it); timed as `rest-to-rest`, which follows them",
        ran.name()
    );
    let reason = match &attempt.timing.fallback {
        Some(f) => format!("{}; then {sentence}", f.reason),
        None => sentence,
    };
    let mut timing_spec = scenario.timing.clone();
    timing_spec.motion = Motion::RestToRest;
    // Rest-to-rest motion is never refined (it follows the edges).
    let keep =
        |path: &[DVec3], joints: &[Vec<f64>], _: &[bool]| Ok((path.to_vec(), joints.to_vec()));
    let (path, joints, mut timing, trajectory) = time_path_refined(
        scenario,
        robot,
        model,
        &robot.rate_limits(),
        &timing_spec,
        (path, joints),
        f64::INFINITY,
        false,
        &keep,
    )?;
    timing.fallback = Some(MotionFallback {
        motion: Motion::RestToRest,
        reason,
    });
    finish_attempt(
        scenario,
        robot,
        model,
        planner_run,
        (path, joints, timing, trajectory),
    )
}

/// The tool point (m) at every configuration.
fn tool_points(robot: &Robot, joints: &[Vec<f64>]) -> Result<Vec<DVec3>, PipelineError> {
    joints
        .iter()
        .map(|q| {
            robot
                .tool_position(q)
                .map_err(|e| PipelineError::Verify(e.into()))
        })
        .collect()
}

/// The joint-space path with midpoints inserted (and its tool points) so that the tool, moving
/// along the joint-space line between consecutive configurations, stays within `tolerance`
/// (m) of the chord between their tool points (sampled, [`INSERTION_SAMPLES`]): at most
/// [`MAX_INSERTION_ROUNDS`] rounds and [`MAX_PATH_POINTS`] points.
///
/// # Errors
/// [`PipelineError::Verify`] when FK fails (a configuration of the wrong length).
pub fn densify_joints(
    robot: &Robot,
    mut joints: Vec<Vec<f64>>,
    tolerance: f64,
) -> Result<(Vec<DVec3>, Vec<Vec<f64>>), PipelineError> {
    let mut path = tool_points(robot, &joints)?;
    for _ in 0..MAX_INSERTION_ROUNDS {
        let room = MAX_PATH_POINTS.saturating_sub(joints.len());
        let split: Vec<bool> = joints
            .windows(2)
            .zip(path.windows(2))
            .map(|(q, p)| joint_line_deviation(robot, &q[0], &q[1], p[0], p[1]) > tolerance)
            .collect();
        let wanted = split.iter().filter(|&&s| s).count();
        if wanted == 0 || wanted > room {
            break;
        }
        joints = split_where(&joints, &split, |a, b| midpoint(a, b));
        path = tool_points(robot, &joints)?;
    }
    Ok((path, joints))
}

/// The allowed end configurations at a tool point, each with its name in the end check's
/// diagnostic: the paper's arm, every IK solution within limits on an allowed branch
/// (`task.branch`; auto allows every branch, the shoulder reaching back included); another
/// chain, its distinct numeric IK solutions ([`Robot::ik_solutions`]). `None` where there is
/// none (the reachability check reports that). Each point's are computed once per
/// `EndCandidates` (the end check and the joint-space route's ends share them).
struct EndCandidates<'a> {
    scenario: &'a Scenario,
    robot: &'a Robot,
    memo: std::cell::RefCell<Vec<(DVec3, Option<Named>)>>,
}

/// Configurations (rad), each with its name in a diagnostic.
type Named = Vec<(String, Vec<f64>)>;

impl<'a> EndCandidates<'a> {
    fn new(scenario: &'a Scenario, robot: &'a Robot) -> EndCandidates<'a> {
        EndCandidates {
            scenario,
            robot,
            memo: std::cell::RefCell::new(Vec::new()),
        }
    }

    /// The named configurations at `p` (see the type).
    fn at(&self, p: DVec3) -> Option<Named> {
        if let Some((_, known)) = self.memo.borrow().iter().find(|(q, _)| *q == p) {
            return known.clone();
        }
        let found = self.compute(p);
        self.memo.borrow_mut().push((p, found.clone()));
        found
    }

    fn compute(&self, p: DVec3) -> Option<Named> {
        let (scenario, robot) = (self.scenario, self.robot);
        let tool = scenario.task.tool;
        match robot.pitch_yaw() {
            Some(arm) => {
                let solutions = arm.ik(&PitchYawTarget::new(p, tool.pitch, tool.yaw)).ok()?;
                let allowed = branches(scenario, robot);
                Some(
                    solutions
                        .iter()
                        .filter(|s| s.within_limits)
                        .filter(|s| {
                            scenario.task.branch == BranchChoice::Auto
                                || allowed.contains(&Some(s.branch))
                        })
                        .map(|s| (branch_name(s.branch), s.q.to_vec()))
                        .collect(),
                )
            }
            None => {
                let solutions = robot.ik_solutions(p, tool);
                let n = solutions.len();
                (n > 0).then(|| {
                    solutions
                        .into_iter()
                        .enumerate()
                        .map(|(k, q)| {
                            // `pickup ik`'s names ("numeric k").
                            let name = if n == 1 {
                                "the IK solution".to_string()
                            } else {
                                format!("numeric solution {} of {n}", k + 1)
                            };
                            (name, q)
                        })
                        .collect()
                })
            }
        }
    }
}

/// The end configurations the joint-space route may start or end in at tool point `p`
/// ([`EndCandidates`]) whose whole arm is clear.
fn end_configurations(
    candidates: &EndCandidates<'_>,
    space: &ArmSpace<'_>,
    p: DVec3,
) -> Vec<Vec<f64>> {
    candidates
        .at(p)
        .unwrap_or_default()
        .into_iter()
        .map(|(_, q)| q)
        .filter(|q| space.clearance(&space.to_coordinates(q)) >= 0.0)
        .collect()
}

/// Above this ratio of an `optimal` motion's total to the physical lower bound (the slowest
/// joint's time-optimal rest-to-rest time under all its limits, the jerk limit included:
/// [`quintic::rest_to_rest::limited_common_time`], the least over the end configurations
/// the task allows), [`plan`] also times the held joint-space route's path
/// (`faster_held_route`): within 10 % of the bound no route can gain more than 10 %.
pub const ROUTE_COMPARISON_RATIO: f64 = 1.1;

/// Seeds of the held joint-space search that `faster_held_route` tries (`planner.rrt.seed`
/// plus multiples of [`crate::joint_plan::MAX_END_PAIRS`], so that no two tries share a
/// run's seed): each draws another path, and the optimiser's result depends on which way
/// round the obstacle the path goes.
pub const ROUTE_COMPARISON_SEEDS: u64 = 2;

/// Where a verified `optimal` motion on a tool-space route (the paper's arm, the tool held,
/// not a tour leg's vertical parts) is more than [`ROUTE_COMPARISON_RATIO`] times the lower
/// bound, the held joint-space route's motion ([`plan_joint_route`], [`ROUTE_COMPARISON_SEEDS`]
/// seeds) that verifies and is faster, the fastest of them; `None` otherwise. (A motion
/// that fell back to `smooth` counts with its own total, on either side.) The optimiser
/// is local: the tool-space planners' paths and the joint-space search's can lead it round
/// the obstacle on different sides. `candidates`: the plan's end configurations, whose bound
/// rules a route comparison out.
fn faster_held_route(
    (scenario, robot, spec, model): (
        &Scenario,
        &Robot,
        &crate::scenario::RobotSpec,
        &ArmModel<'_>,
    ),
    candidates: &EndCandidates<'_>,
    tolerance: f64,
    verticals: Verticals,
    outcome: &Outcome,
    clock: &PlannerClock,
) -> Option<Attempt> {
    if scenario.timing.motion != Motion::Optimal
        || !verticals.none()
        || !scenario.task.tool.hold
        || robot.pitch_yaw().is_none()
        || !outcome.verified()
    {
        return None;
    }
    let total = outcome.timing.total();
    // The least bound over the end configurations any route may take (the outcome's own
    // among them), so that a route ending on another branch is not ruled out by this one's.
    let ends = joint_route_ends(candidates, model);
    let (starts, goals) = &ends;
    let (first, last) = (outcome.joints.first()?, outcome.joints.last()?);
    let bound = std::iter::once((first, last))
        .chain(
            starts
                .iter()
                .flat_map(|s| goals.iter().map(move |g| (s, g))),
        )
        .filter_map(|(s, g)| quintic::rest_to_rest::limited_common_time(s, g, &spec.limits).ok())
        .fold(f64::INFINITY, f64::min);
    if bound.is_nan() || bound <= 0.0 || total <= ROUTE_COMPARISON_RATIO * bound {
        return None;
    }
    let mut best: Option<Attempt> = None;
    for k in 0..ROUTE_COMPARISON_SEEDS {
        let seed = scenario
            .planner
            .rrt
            .seed
            .wrapping_add(k * crate::joint_plan::MAX_END_PAIRS as u64);
        let Ok(Some(b)) = plan_joint_route(
            scenario,
            robot,
            spec,
            model,
            tolerance,
            &ends,
            true,
            seed,
            clock,
            MAX_CORNER_ROUNDS,
        ) else {
            continue;
        };
        let to_beat = best.as_ref().map_or(total, |x| x.timing.total());
        if b.verified() && b.timing.total() < to_beat {
            best = Some(b);
        }
    }
    best
}

/// The wall-clock safety net of one plan's planner runs (`planner.time_limit`, s): the runs
/// share it (the tool-point planner, the whole-arm replans, the joint-space searches and
/// their pairs of ends, the route comparison), each stopping once the earlier ones have
/// spent it, so a plan's planning takes about the limit at most, not the limit times its
/// number of runs. It also records whether it stopped any run.
struct PlannerClock {
    /// What is left, s (negative once overspent: each run stops only at its next check).
    left: Cell<f64>,
    /// True once it stopped a run.
    fired: Cell<bool>,
}

impl PlannerClock {
    /// A clock with `limit_s` (s) to spend.
    fn new(limit_s: f64) -> Self {
        Self {
            left: Cell::new(limit_s),
            fired: Cell::new(false),
        }
    }

    /// The safety net of the next run, s (>= 0).
    fn left(&self) -> f64 {
        self.left.get().max(0.0)
    }

    /// Spends a run's `seconds`; `fired`: its safety net stopped it.
    fn spend(&self, seconds: f64, fired: bool) {
        self.left.set(self.left.get() - seconds);
        self.fired.set(self.fired.get() | fired);
    }

    /// True when it stopped any run.
    fn fired(&self) -> bool {
        self.fired.get()
    }
}

/// The start and the goal configurations the joint-space route may take
/// ([`end_configurations`] at the task's start and goal).
type Ends = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The [`Ends`] of the task, computed once for every joint-space run and bound that needs
/// them.
fn joint_route_ends(candidates: &EndCandidates<'_>, model: &ArmModel<'_>) -> Ends {
    let space = ArmSpace::new(model);
    let task = &candidates.scenario.task;
    (
        end_configurations(candidates, &space, task.start),
        end_configurations(candidates, &space, task.goal),
    )
}

/// The joint-space route ([`crate::joint_plan`]): an RRT-Connect run over the whole arm's
/// configurations between the allowed end configurations, executed and verified; `None` when
/// no run reaches the goal; `ends` are the allowed end configurations
/// ([`joint_route_ends`]). With `hold`, the run searches only the configurations that keep
/// the tool's orientation ([`plan_held_joint_space`] with [`tool_couplings`] of each start).
/// `seed` seeds the search (`planner.rrt.seed` on the route itself); its runs take their
/// safety net from the plan's `clock` and spend it. `corner_rounds`: [`execute_joints`]
/// ([`MAX_CORNER_ROUNDS`] on every route).
#[allow(clippy::too_many_arguments)]
fn plan_joint_route(
    scenario: &Scenario,
    robot: &Robot,
    spec: &crate::scenario::RobotSpec,
    model: &ArmModel<'_>,
    tolerance: f64,
    (starts, goals): &Ends,
    hold: bool,
    seed: u64,
    clock: &PlannerClock,
    corner_rounds: usize,
) -> Result<Option<Attempt>, PipelineError> {
    let space = ArmSpace::new(model);
    // End pairs are tried fastest first: by their rest-to-rest time bound under all the
    // limits (the chain study: 58 verified plans of 60 against 56 nearest first in the arm's
    // metric; docs/PLANNERS.md).
    let bound = |s: &[f64], g: &[f64]| {
        quintic::rest_to_rest::limited_common_time(s, g, &spec.limits).unwrap_or(f64::INFINITY)
    };
    let rank: &dyn Fn(&[f64], &[f64]) -> f64 = &bound;
    let search = if hold {
        let couplings_of = |q: &[f64]| tool_couplings(robot, scenario.task.tool, q).ok();
        plan_held_joint_space(
            model,
            &couplings_of,
            starts,
            goals,
            seed,
            clock.left(),
            rank,
        )?
    } else {
        plan_joint_space(&space, starts, goals, seed, clock.left(), rank)?
    };
    clock.spend(search.planning_time_s, search.time_limited);
    let Some(plan) = search.plan else {
        return Ok(None);
    };
    let path = tool_points(robot, &plan.path)?;
    let min_clearance = apf_plan::min_clearance(&path, model.obstacles(), PATH_CHECK_RESOLUTION);
    let stats = apf_plan::Stats {
        steps: plan.stats.iterations,
        planning_time_s: plan.stats.planning_time_s,
        tree_nodes: plan.stats.start_tree_nodes + plan.stats.goal_tree_nodes,
        time_limited: plan.stats.time_limited,
        ..apf_plan::Stats::default()
    };
    let run = PlannerRun::reached(scenario.planner.method, path, min_clearance, stats);
    // The tool-free route's motion is free to tilt the tool too (any chain): `optimal` then
    // applies without couplings, where it could not hold a custom chain's tool and the
    // paper's arm's couplings would contradict the tilting path.
    let (freed, free_model);
    let (scenario, model) = if hold || !scenario.task.tool.hold {
        (scenario, model)
    } else {
        let mut s = scenario.clone();
        s.task.tool.hold = false;
        freed = s;
        free_model = model.clone().with_held_tool(None);
        (&freed, &free_model)
    };
    execute_joints(
        scenario,
        robot,
        model,
        run,
        plan.path,
        tolerance,
        corner_rounds,
    )
    .map(Some)
}

/// When a whole-arm path's executed motion still collides (the arm strays from the
/// configurations planned along the tool path while the tool stays within the tolerance),
/// it is executed once more with the path tolerance divided by this.
pub const ARM_RETRY_TOLERANCE_DIVISOR: f64 = 4.0;

/// Plans with the whole arm: planner `method` among the tool-space fields of
/// [`ToolSpaceArm`] (one per obstacle, the ground, self-collision) on `branch`. The APF's
/// planar mode walks in space here (a planar walk's shadow over z-levels costs the field's
/// Lipschitz constant times the level spacing in margin, too much for these fields).
/// `None` when the region cannot be built (an end near the base axis or the stretch).
/// `budget_s`: the run's wall-clock safety net (s), what the plan's runs have left.
fn plan_whole_arm(
    scenario: &Scenario,
    arm: &PitchYawArm,
    model: &ArmModel<'_>,
    branch: Branch,
    method: PlannerMethod,
    budget_s: f64,
) -> Result<Option<PlannerRun>, PlanError> {
    let tool = scenario.task.tool;
    let Ok(space) = ToolSpaceArm::new(
        arm,
        model,
        branch.elbow,
        (tool.pitch, tool.yaw),
        [scenario.task.start, scenario.task.goal],
    ) else {
        return Ok(None);
    };
    let fields = space.fields();
    let refs: Vec<&dyn DistanceField> = fields.iter().map(|f| f as &dyn DistanceField).collect();
    let problem = PlanProblem::new(scenario.task.start, scenario.task.goal, &refs)
        .with_clearance(scenario.planner.clearance)?;
    let rrt = RrtStarOptions {
        time_budget_s: budget_s,
        ..scenario.planner.rrt
    };
    let planner: Box<dyn Planner> = match scenario.planner.apf(method) {
        Some(options) => Box::new(Apf::new(
            ApfOptions {
                time_budget_s: budget_s,
                ..*options
            }
            .with_mode(Mode::Spatial),
        )?),
        // The fallback after another planner stops at its first path (shortcut as
        // configured): a feasible whole-arm path quickly rather than a refined one.
        None if scenario.planner.method != PlannerMethod::RrtStar => {
            Box::new(RrtStar::new(RrtStarOptions {
                stop_at_first: true,
                ..rrt
            })?)
        }
        None => Box::new(RrtStar::new(rrt)?),
    };
    let plan = planner.plan(&problem)?;
    // The tool path's clearance to the obstacles, as for a tool-only run (the whole arm's
    // is what verification reports).
    let min_clearance =
        apf_plan::min_clearance(&plan.path, model.obstacles(), PATH_CHECK_RESOLUTION);
    Ok(Some(PlannerRun {
        method,
        plan,
        min_clearance,
    }))
}

/// The arm model of a scenario: its obstacles (`fields`, keyed by their place in the
/// file), the ground, the link radius and the required clearance.
pub(crate) fn arm_model<'a>(
    scenario: &Scenario,
    robot: &'a Robot,
    fields: &'a [&'a dyn DistanceField],
    keys: Vec<usize>,
    ground: Option<f64>,
) -> Result<ArmModel<'a>, PipelineError> {
    let invalid = |key: &str, e: ArmError| {
        PipelineError::Invalid(ScenarioError {
            origin: scenario.name.clone(),
            diagnostics: vec![scenario.diagnostic(key, e.to_string())],
        })
    };
    let mut model = ArmModel::new(
        robot.chain(),
        fields,
        robot.link_radius,
        scenario.planner.clearance,
    )
    .map_err(|e| invalid("robot.link_radius", e))?
    .with_keys(keys)
    .map_err(|e| invalid("obstacles", e))?;
    if let Some(height) = ground {
        model = model
            .with_ground(Ground {
                height,
                ends: [scenario.task.start, scenario.task.goal],
            })
            .map_err(|e| invalid("obstacles", e))?;
    }
    let tool = scenario.task.tool;
    Ok(
        model.with_held_tool(tool.held_tilt().map(|max_tilt| HeldTool {
            pitch: tool.pitch,
            max_tilt,
        })),
    )
}

/// Problems with the arm at the start and the goal: for each end, when every allowed
/// configuration (the branches `task.branch` allows, each within limits) has an arm piece
/// inside an obstacle or closer than `planner.clearance`, below the ground, or in
/// self-collision, a diagnostic at `task.start` / `task.goal` naming the piece, the
/// obstacle (`obstacles[i]`), the penetration in the file's units, and what would help.
/// Empty when the scenario has no robot or an end has no IK solution (reported by
/// [`geometry_problems`]).
#[must_use]
pub fn end_pose_problems(scenario: &Scenario) -> Vec<Diagnostic> {
    let Some(Ok(robot)) = scenario.robot.as_ref().map(Robot::from_spec) else {
        return Vec::new();
    };
    let Ok(fields) = obstacle_fields(&scenario.obstacles) else {
        return Vec::new();
    };
    let (keys, ground) = split_obstacles(&scenario.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let Ok(model) = arm_model(scenario, &robot, &refs, keys, ground) else {
        return Vec::new();
    };
    end_pose_problems_with(&EndCandidates::new(scenario, &robot), &model)
}

fn end_pose_problems_with(candidates: &EndCandidates<'_>, model: &ArmModel<'_>) -> Vec<Diagnostic> {
    let (scenario, robot) = (candidates.scenario, candidates.robot);
    let lu = scenario.units.length.symbol();
    let clearance = scenario.planner.clearance;
    let mut out = Vec::new();
    for (key, p) in task_ends(scenario) {
        let Some(configurations) = candidates.at(p) else {
            continue;
        };
        let mut worst = Vec::new();
        let mut clear = configurations.is_empty();
        for (name, q) in &configurations {
            match model.check(q).ok().and_then(|c| c.worst(clearance)) {
                Some((shortfall, r)) if shortfall < 0.0 => worst.push((name, shortfall, r)),
                _ => clear = true,
            }
        }
        if clear {
            continue;
        }
        let listed = worst.len().min(MAX_LISTED_CONFIGURATIONS);
        let mut detail: Vec<String> = worst[..listed]
            .iter()
            .map(|(name, shortfall, r)| {
                let amount = scenario.to_file_length(-shortfall);
                let what = match r.contact {
                    Contact::Obstacle { obstacle, piece } => {
                        let who = piece.map_or_else(|| "the tool point".to_string(), piece_name);
                        if r.value < 0.0 {
                            format!(
                                "{who} is inside `obstacles[{obstacle}]` (penetration {:.4} {lu}{})",
                                scenario.to_file_length(-r.value),
                                if clearance > 0.0 {
                                    format!(
                                        ", required clearance {:.4} {lu}",
                                        scenario.to_file_length(clearance)
                                    )
                                } else {
                                    String::new()
                                }
                            )
                        } else {
                            format!(
                                "{who} is {:.4} {lu} from `obstacles[{obstacle}]`, {amount:.4} {lu} short of the required clearance {:.4} {lu}",
                                scenario.to_file_length(r.value),
                                scenario.to_file_length(clearance)
                            )
                        }
                    }
                    Contact::Ground { .. } | Contact::Tip => {
                        format!("{} {amount:.4} {lu} too low", r.contact.describe())
                    }
                    Contact::SelfPair { .. } => format!(
                        "{} collide (overlap {:.4} {lu})",
                        r.contact.describe(),
                        2.0 * amount
                    ),
                };
                format!("{name}: {what}")
            })
            .collect();
        if worst.len() > listed {
            detail.push(format!(
                "and {} more (`pickup ik` lists them)",
                worst.len() - listed
            ));
        }
        let help = if robot.pitch_yaw().is_some() {
            if scenario.task.branch == BranchChoice::Auto {
                "a tool pitch (`task.tool.pitch`) that lifts the arm, or moving the obstacle"
            } else {
                "another branch (`task.branch` = \"auto\" tries every one), a tool pitch \
                 (`task.tool.pitch`), or moving the obstacle"
            }
        } else {
            "another tool orientation (`task.tool`), or moving the obstacle"
        };
        out.push(scenario.diagnostic(
            key,
            format!(
                "every allowed arm configuration at {} collides: {}; what would help: {help}",
                fmt_point(scenario, p),
                detail.join("; ")
            ),
        ));
    }
    out
}

/// Most colliding configurations an end-pose diagnostic describes: the paper arm's four
/// branches at most, always all; a custom chain's first four of up to
/// [`crate::robot::MAX_NUMERIC_SOLUTIONS`], the rest counted.
const MAX_LISTED_CONFIGURATIONS: usize = 4;

/// The file's name of a branch of the paper's arm.
fn branch_name(b: Branch) -> String {
    let elbow = match b.elbow {
        Elbow::Positive => "elbow-up",
        Elbow::Negative => "elbow-down",
    };
    match b.shoulder {
        Shoulder::Front => elbow.to_string(),
        Shoulder::Back => format!("{elbow} reaching back over the base"),
    }
}

/// Runs the whole pipeline on a validated scenario.
///
/// 1. The arm at the start and the goal is checked ([`end_pose_problems`]): an end where
///    every allowed configuration collides is invalid input.
/// 2. The scenario's planner plans the tool point; the path is executed on each allowed
///    branch (paper's first; a custom chain: from each of its clear IK solutions at the
///    start, [`Robot::ik_solutions`], the joint path with the least rest-to-rest time
///    bound first) and verified with the whole arm. The first verified motion is kept:
///    where the tool-only path is already clear for the arm, the result is what it has
///    always been.
/// 3. Otherwise, where the arm met an obstacle, the ground or itself (paper's arm), the
///    planner plans again with the whole arm ([`ToolSpaceArm`]'s fields) on each branch, and
///    RRT* (the scenario's `[planner]` RRT* options) when that planner does not reach the
///    goal (an APF stuck where the arm meets a pole) or its motion does not verify; each
///    path is executed with Cartesian
///    waypoints inserted wherever the executed motion would stray more than
///    `planner.path_tolerance` (default [`crate::scenario::DEFAULT_PATH_TOLERANCE`]).
/// 4. Where that gives no verified motion either (the paper's arm: after the tool-space route
///    ran; a custom chain: whenever its tool-only motion collided or its path had no IK
///    solution), RRT-Connect plans in joint space with the
///    whole arm ([`crate::joint_plan`]) between the allowed end configurations (auto: any
///    branch): where the task holds the tool (the paper's arm), first among the
///    configurations that keep its orientation ([`PlannerUsed::JointSpaceHeld`]), then with
///    the tool free to tilt on the way ([`PlannerUsed::JointSpace`]); the joint path is
///    densified in joint space to the path tolerance, timed and verified.
///    [`Outcome::planner_used`] says which route won.
/// 5. With `motion = "optimal"` (the paper's arm, the tool held), a verified motion of step 2
///    or 3 more than [`ROUTE_COMPARISON_RATIO`] times the lower bound (the least over the
///    allowed end configurations, the jerk limit included) is compared
///    with the held joint-space route's ([`ROUTE_COMPARISON_SEEDS`] searches): the optimiser
///    is local, and a path round the other side of an obstacle can lead it to a much faster
///    motion. The faster verified motion is kept; [`Outcome::replaced`] names the route it
///    replaced.
///
/// Every attempt inserts waypoints where the joint-space line between waypoints strays
/// beyond the tolerance (what rest-to-rest motion follows; the paper's scenarios stay within
/// the default 5 mm, 3.94 mm on experiment 2, so their paths are unchanged). Via-point
/// motion leaves that line: it is bound by the tolerance (waypoints inserted and the path
/// timed again) when the file sets `planner.path_tolerance` and on whole-arm replans.
///
/// # Errors
/// [`PipelineError`] for a scenario without robot, an end pose in collision, a planner that
/// did not reach the goal, unreachable path points, timing or trajectory failures. A
/// trajectory that fails verification is returned (with [`Outcome::verified`] false), not an
/// error: the first attempt's.
pub fn plan(scenario: &Scenario) -> Result<Outcome, PipelineError> {
    plan_with(scenario, Verticals::default(), false)
}

/// The vertical parts of a leg of a pick tour (m): the tool lifts off the start straight up
/// over `lift` and comes down onto the goal straight down from `descent` above it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Verticals {
    /// Height of the vertical lift-off from the start (m).
    pub lift: f64,
    /// Height of the vertical descent onto the goal (m).
    pub descent: f64,
}

impl Verticals {
    fn none(self) -> bool {
        self.lift <= 0.0 && self.descent <= 0.0
    }

    /// The scenario with its start and goal raised: what the planners plan between.
    fn raise(self, scenario: &Scenario) -> Scenario {
        let mut raised = scenario.clone();
        raised.task.start.z += self.lift.max(0.0);
        raised.task.goal.z += self.descent.max(0.0);
        raised
    }

    /// The planner's run with the vertical parts added before and after its path: the start
    /// and waypoints straight up from it, waypoints straight down onto the goal and the goal,
    /// at most [`VERTICAL_SPACING`] apart (they keep a smooth motion on the vertical line).
    fn wrap(self, scenario: &Scenario, mut run: PlannerRun) -> PlannerRun {
        if self.none() {
            return run;
        }
        let column = |end: DVec3, height: f64| -> Vec<DVec3> {
            if height <= 0.0 {
                return Vec::new();
            }
            // Bounded: height <= 1 m by the loader, so at most 80 points.
            let n = (height / VERTICAL_SPACING)
                .ceil()
                .clamp(1.0, MAX_VERTICAL_POINTS) as usize;
            (0..n)
                .map(|k| end + DVec3::Z * (height * k as f64 / n as f64))
                .collect()
        };
        let mut path = column(scenario.task.start, self.lift);
        path.append(&mut run.plan.path);
        path.extend(column(scenario.task.goal, self.descent).into_iter().rev());
        run.plan.stats.length = apf_plan::path_length(&path);
        run.plan.path = path;
        run
    }

    /// The joint-space motion between the raised ends, as a planner's run of two points
    /// (its clearance is the straight segment's, as for any run's path).
    fn joint_space(raised: &Scenario, refs: &[&dyn DistanceField]) -> PlannerRun {
        let path = vec![raised.task.start, raised.task.goal];
        let min_clearance = apf_plan::min_clearance(&path, refs, PATH_CHECK_RESOLUTION);
        PlannerRun::reached(
            raised.planner.method,
            path,
            min_clearance,
            apf_plan::Stats::default(),
        )
    }
}

/// Largest spacing of the waypoints along a leg's vertical parts (m).
pub const VERTICAL_SPACING: f64 = 0.05;

/// Most waypoints of one vertical part.
const MAX_VERTICAL_POINTS: f64 = 80.0;

/// [`plan`] for one leg of a pick tour from `task.start` to `task.goal`: the path goes
/// straight up from the start over `verticals.lift`, across, and straight down onto the goal
/// from `verticals.descent` (every part timed and verified as one motion). Across, the
/// joint-space motion between the raised points is tried first (no waypoint between them,
/// quick to time, close to the joints' fastest motion); only when it does not verify on any
/// branch do the planners plan a tool path between the raised points, executed within
/// `planner.path_tolerance` as `plan` does. Consecutive legs must meet in one
/// configuration, so a custom chain's leg starts only from its first clear IK solution at
/// the start (`first_clear_configuration`, what the tour's places take) and its joint-space
/// route keeps the first clear solution at each end; otherwise, with `Verticals::default()`,
/// this is [`plan`].
///
/// # Errors
/// As [`plan`].
pub fn plan_leg(scenario: &Scenario, verticals: Verticals) -> Result<Outcome, PipelineError> {
    plan_with(scenario, verticals, true)
}

/// [`plan`] (`tour_leg` false) and [`plan_leg`] (true).
fn plan_with(
    scenario: &Scenario,
    verticals: Verticals,
    tour_leg: bool,
) -> Result<Outcome, PipelineError> {
    let spec = scenario
        .robot
        .as_ref()
        .ok_or_else(|| PipelineError::NoRobot {
            scenario: scenario.name.clone(),
        })?;
    let robot = Robot::from_spec(spec).map_err(|e| {
        PipelineError::Invalid(ScenarioError {
            origin: scenario.name.clone(),
            diagnostics: vec![scenario.diagnostic("robot", e.to_string())],
        })
    })?;
    let fields = obstacle_fields(&scenario.obstacles)?;
    // The ground is the arm model's own rule, not a field the planners avoid (the goal, a
    // ball, lies on it).
    let (keys, ground) = split_obstacles(&scenario.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model = arm_model(scenario, &robot, &refs, keys, ground)?;
    let candidates = EndCandidates::new(scenario, &robot);
    let problems = end_pose_problems_with(&candidates, &model);
    if !problems.is_empty() {
        return Err(PipelineError::Invalid(ScenarioError {
            origin: scenario.name.clone(),
            diagnostics: problems,
        }));
    }
    // The safety net all of this leg's planner runs share; it says whether it stopped any of
    // them: the outcome then depends on the machine's speed (reported as the winning run's
    // `time_limited`).
    let clock = PlannerClock::new(scenario.planner.rrt.time_budget_s);
    let finish = |mut a: Attempt, planner_used: PlannerUsed| Outcome {
        scenario: scenario.clone(),
        robot: robot.clone(),
        planner: {
            a.planner.plan.stats.time_limited |= clock.fired();
            a.planner
        },
        path: a.path,
        joints: a.joints,
        timing: a.timing,
        trajectory: a.trajectory,
        verification: a.verification,
        path_deviation: a.deviation,
        whole_arm: planner_used.is_whole_arm(),
        planner_used,
        replaced: None,
    };
    let branches = branches(scenario, &robot);
    // A custom chain's end configurations, computed once (the starts of its tool-space
    // route and the ends of its joint-space route); the paper arm's, when its joint-space
    // route runs. A tour leg keeps the first of each (what the tour's places take).
    let chain_ends: Option<Ends> = robot.pitch_yaw().is_none().then(|| {
        let (mut starts, mut goals) = joint_route_ends(&candidates, &model);
        if tour_leg {
            starts.truncate(1);
            goals.truncate(1);
        }
        (starts, goals)
    });
    let mut starts = ik_starts(&branches, chain_ends.as_ref());
    // A custom chain's tour leg must also arrive in the goal place's configuration (the
    // first clear one, as the start's): the descent and the raised goal are solved back from
    // it, so the vertical part is the place's own and the legs meet.
    if tour_leg
        && !verticals.none()
        && let Some(goal) = chain_ends.as_ref().and_then(|e| e.1.first())
    {
        let raised_goal = verticals.raise(scenario).task.goal;
        for start in &mut starts {
            if let IkStart::Configuration(q) = start {
                *start = IkStart::Anchored {
                    start: q.clone(),
                    goal: goal.clone(),
                    junction: raised_goal,
                };
            }
        }
    }
    let tolerance = scenario.planner.path_tolerance_or_default();
    // A verified tool-space route, or the held joint-space route's motion where that is
    // faster ([`faster_held_route`]).
    let conclude = |a: Attempt, used: PlannerUsed| -> Outcome {
        let outcome = finish(a, used);
        let context = (scenario, &robot, spec, &model);
        match faster_held_route(context, &candidates, tolerance, verticals, &outcome, &clock) {
            Some(b) => Outcome {
                replaced: Some(ReplacedRoute {
                    planner_used: used,
                    total: outcome.timing.total(),
                }),
                ..finish(b, PlannerUsed::JointSpaceHeld)
            },
            None => {
                // The comparison's searches count for the clock's flag too.
                let mut outcome = outcome;
                outcome.planner.plan.stats.time_limited |= clock.fired();
                outcome
            }
        }
    };
    let raised = if verticals.none() {
        scenario.clone()
    } else {
        verticals.raise(scenario)
    };
    if !verticals.none() {
        let run = verticals.wrap(scenario, Verticals::joint_space(&raised, &refs));
        for start in &starts {
            // No waypoint insertion: across, the motion is free to leave the Cartesian line.
            let free = f64::INFINITY;
            let attempt = execute(
                scenario,
                &robot,
                &model,
                run.clone(),
                start,
                free,
                false,
                &Pass::default(),
            );
            if let Ok(a) = attempt
                && a.verified()
            {
                return Ok(finish(a, PlannerUsed::JointLine));
            }
        }
    }
    let planner_run = run_planner_among(&raised, scenario.planner.method, &refs)?;
    let stats = &planner_run.plan.stats;
    clock.spend(stats.planning_time_s, stats.time_limited);
    if !planner_run.plan.status.is_reached() {
        let stop = planner_run
            .plan
            .path
            .last()
            .copied()
            .unwrap_or(raised.task.start);
        return Err(PipelineError::NotReached {
            method: scenario.planner.method,
            status: planner_run.plan.status,
            steps: planner_run.plan.stats.steps,
            stop,
            goal_distance: (raised.task.goal - stop).length(),
            run: Box::new(planner_run),
        });
    }
    let planner_run = verticals.wrap(scenario, planner_run);
    // The first start's failure, reported if nothing verifies.
    let mut first: Option<FirstFailure<'_>> = None;
    // Whole-arm replanning helps only where the arm met something.
    let mut collided = false;
    let mut past_range: Vec<(&IkStart, Pass)> = Vec::new();
    let strict = scenario.planner.path_tolerance.is_some();
    let execute_tool_path = |start: &IkStart, densified| {
        execute_densified(
            scenario,
            &robot,
            &model,
            planner_run.clone(),
            start,
            densified,
            (tolerance, strict),
            &Pass::default(),
        )
    };
    let tool_path = |start: &IkStart, pass: &Pass| {
        let run = planner_run.clone();
        execute(
            scenario, &robot, &model, run, start, tolerance, strict, pass,
        )
    };
    let densify_from =
        |start: &IkStart| densify_plan(scenario, &robot, &planner_run, start, tolerance);
    // A custom chain's starts, the fastest path first: its IK solutions at the start can
    // lead the same tool path through very different joint paths (one that meets a joint's
    // range edge turns that joint the long way round), so every start's path is solved
    // first. Stable: ties keep the IK order. The paper's arm keeps its branches' order (the
    // paper's first), each path solved when its turn comes.
    let mut paths: Vec<(&IkStart, Option<Result<Densified, PipelineError>>)> =
        starts.iter().map(|start| (start, None)).collect();
    if robot.pitch_yaw().is_none() {
        for (start, densified) in &mut paths {
            *densified = Some(densify_from(start));
        }
        let bound = |d: &Option<Result<Densified, PipelineError>>| match d {
            Some(Ok((_, joints))) => path_time_bound(joints, &spec.limits),
            _ => f64::INFINITY,
        };
        paths.sort_by(|a, b| bound(&a.1).total_cmp(&bound(&b.1)));
    }
    for (start, densified) in paths {
        let densified = densified.unwrap_or_else(|| densify_from(start));
        // A start whose path must collide is not timed; the first start's is, should the
        // plan fail and report it. It counts as a collision (the whole-arm and joint-space
        // routes may follow) even where its timing would have stopped at an error first.
        if let Ok((_, joints)) = &densified
            && passes_through_a_collision(scenario, &model, joints, strict)
        {
            collided = true;
            if first.is_none() {
                first = densified.ok().map(|d| FirstFailure::Doomed(start, d));
            }
            continue;
        }
        match densified.and_then(|d| execute_tool_path(start, d)) {
            Ok(a) if a.verified() => {
                return Ok(conclude(a, PlannerUsed::ToolPoint(scenario.planner.method)));
            }
            other => {
                if let Ok(a) = &other
                    && swings_past_a_range(a, scenario.timing.motion)
                {
                    past_range.push((start, Pass::within_ranges(&a.timing)));
                }
                collided |= other
                    .as_ref()
                    .is_ok_and(|a| !a.verification.collision_free());
                first.get_or_insert(FirstFailure::Timed(other));
            }
        }
    }
    // No start verified, and some failed only by a `smooth` or `via` motion swinging past a
    // joint's position range: those starts again, the motion kept within the ranges (slower
    // than the unconstrained one, which is why the other starts go first).
    for (start, pass) in past_range {
        if let Ok(a) = tool_path(start, &pass)
            && a.verified()
        {
            return Ok(conclude(a, PlannerUsed::ToolPoint(scenario.planner.method)));
        }
    }
    let mut tool_space_ran = false;
    if let Some(arm) = robot.pitch_yaw().filter(|_| collided) {
        let mut methods = vec![scenario.planner.method];
        if scenario.planner.method != PlannerMethod::RrtStar {
            methods.push(PlannerMethod::RrtStar);
        }
        for branch in branches.iter().flatten() {
            for &method in &methods {
                // A replan that cannot start (no region, or an end its fields reject) leaves
                // the tool-only result standing: the input was valid for that.
                let run = plan_whole_arm(&raised, arm, &model, *branch, method, clock.left());
                let Ok(Some(run)) = run else {
                    break;
                };
                tool_space_ran = true;
                clock.spend(run.plan.stats.planning_time_s, run.plan.stats.time_limited);
                if !run.plan.status.is_reached() {
                    continue;
                }
                let run = verticals.wrap(scenario, run);
                for tol in [tolerance, tolerance / ARM_RETRY_TOLERANCE_DIVISOR] {
                    let start = IkStart::Branch(Some(*branch));
                    let densified = densify_plan(scenario, &robot, &run, &start, tol);
                    // A path that must collide is not timed (the finer tolerance may clear).
                    if let Ok((_, joints)) = &densified
                        && passes_through_a_collision(scenario, &model, joints, true)
                    {
                        continue;
                    }
                    let attempt = densified.and_then(|d| {
                        execute_densified(
                            scenario,
                            &robot,
                            &model,
                            run.clone(),
                            &start,
                            d,
                            (tol, true),
                            &Pass::default(),
                        )
                    });
                    match attempt {
                        Ok(a) if a.verified() => {
                            return Ok(conclude(a, PlannerUsed::ToolSpaceArm(method)));
                        }
                        Ok(a) if !a.verification.collision_free() => {}
                        _ => break,
                    }
                }
            }
        }
    }
    // Joint space: any chain, the branch free to change between the ends, the tool held
    // (where the task holds it) and then free to tilt.
    // The paper's arm takes it after the tool-space route ran (not where an end is too near
    // the stretch or the base axis for that route's region, nor after an IK failure along the
    // tool path: those keep the tool-only result); a custom chain, whenever its tool-only
    // motion collided or its path had no IK solution. Not for a tour leg's vertical parts
    // (the route plans between the ends' configurations, not through the raised points).
    let ik_failed = matches!(
        first,
        Some(FirstFailure::Timed(Err(PipelineError::Unreachable { .. })))
    );
    let joint_route = verticals.none()
        && match robot.pitch_yaw() {
            Some(_) => collided && tool_space_ran,
            None => collided || ik_failed,
        };
    if joint_route {
        // The tool held first where the task asks for it (its orientation kept along the
        // whole motion), then free to tilt.
        let can_hold = scenario.task.tool.hold && robot.pitch_yaw().is_some();
        let ends = chain_ends.unwrap_or_else(|| joint_route_ends(&candidates, &model));
        for (hold, used) in [
            (true, PlannerUsed::JointSpaceHeld),
            (false, PlannerUsed::JointSpace),
        ] {
            if hold && !can_hold {
                continue;
            }
            let seed = scenario.planner.rrt.seed;
            if let Ok(Some(a)) = plan_joint_route(
                scenario,
                &robot,
                spec,
                &model,
                tolerance,
                &ends,
                hold,
                seed,
                &clock,
                MAX_CORNER_ROUNDS,
            ) && a.verified()
            {
                return Ok(finish(a, used));
            }
        }
    }
    // The first start's failure is the one to report, timed now if it was skipped.
    let first = first.map(|f| match f {
        FirstFailure::Timed(result) => result,
        FirstFailure::Doomed(start, densified) => execute_tool_path(start, densified),
    });
    match first {
        Some(result) => result.map(|a| finish(a, PlannerUsed::ToolPoint(scenario.planner.method))),
        // `starts` always holds at least one start; an empty list would be the file's.
        None => Err(PipelineError::Invalid(ScenarioError {
            origin: scenario.name.clone(),
            diagnostics: vec![scenario.diagnostic(
                "task.branch",
                "no inverse-kinematics branch is allowed for this robot".into(),
            )],
        })),
    }
}

#[cfg(test)]
mod tests;
