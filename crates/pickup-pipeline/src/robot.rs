//! The robot of a scenario: a kinematic model plus its joint limits, with inverse
//! kinematics along a path that keeps one branch continuous.

use dh_kin::{
    Branch, Chain, IkSolution, KinError, NumericIkOptions, NumericTarget, PitchYawArm,
    PitchYawTarget,
};
use glam::DVec3;

use crate::scenario::{RobotModel, RobotSpec, ToolSpec};

/// Kinematic model: the paper's pitch-yaw arm (analytic IK) or any chain (numeric IK).
#[derive(Debug, Clone)]
pub enum Kinematics {
    /// The paper's arm family, analytic IK with every branch.
    PitchYaw(PitchYawArm),
    /// Any revolute chain, numeric IK seeded from the previous path point.
    Chain(Chain),
}

/// A robot ready to use: kinematics and limits (SI).
#[derive(Debug, Clone)]
pub struct Robot {
    /// Kinematic model.
    pub kinematics: Kinematics,
    /// Velocity limit per joint (rad/s).
    pub max_velocity: Vec<f64>,
    /// Acceleration limit per joint (rad/s²).
    pub max_acceleration: Vec<f64>,
    /// Jerk limit per joint (rad/s³), `None` where the joint has none (`robot.max_jerk`).
    pub max_jerk: Vec<Option<f64>>,
    /// Link capsule radius (m).
    pub link_radius: f64,
}

/// Where [`Robot::path_ik_on`] starts the path's IK.
#[derive(Debug, Clone, PartialEq)]
pub enum IkStart {
    /// The paper's arm: this branch where it exists within limits at the first point
    /// (`None`: the first within limits in dh-kin's order); a custom chain: numeric IK from
    /// its deterministic seeds.
    Branch(Option<Branch>),
    /// A configuration at (or near) the first point, e.g. one of
    /// [`Robot::ik_solutions`]: a custom chain's numeric IK there is seeded with it; the
    /// paper's arm takes the solution nearest it.
    Configuration(Vec<f64>),
    /// Both ends given (a custom chain's leg of a pick tour, which must arrive in the
    /// place's configuration): the points before the last one within [`ANCHOR_MATCH`] of
    /// `junction` are solved forward from `start` (as [`IkStart::Configuration`]), the rest
    /// backward from the last point, seeded with `goal` (no such point: all forward). The
    /// two parts meet in one joint-space step into the junction, which need not be short
    /// (the shapes can differ).
    Anchored {
        /// A configuration at (or near) the first point.
        start: Vec<f64>,
        /// A configuration at (or near) the last point.
        goal: Vec<f64>,
        /// The first point of the backward part (m).
        junction: DVec3,
    },
}

/// Why the path could not be converted to joint angles.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("path point {index} ({point:?} m) has no joint solution: {source}")]
pub struct PathIkError {
    /// Index of the path point (0-based).
    pub index: usize,
    /// The point (m).
    pub point: DVec3,
    /// The kinematics error.
    #[source]
    pub source: KinError,
}

/// How near (m) a path point must be to [`IkStart::Anchored`]'s junction to be it.
pub const ANCHOR_MATCH: f64 = 1e-6;

/// Numeric IK settings used for custom chains.
const NUMERIC_OPTIONS: NumericIkOptions = NumericIkOptions {
    max_iterations: 500,
    position_tolerance: 1e-7,
    approach_tolerance: 1e-6,
    approach_length: 0.1,
    initial_damping: 1e-3,
};

impl Robot {
    /// Builds the robot of a scenario.
    ///
    /// # Errors
    /// A [`KinError`] when the chain is invalid.
    pub fn from_spec(spec: &RobotSpec) -> Result<Robot, KinError> {
        let kinematics = match &spec.model {
            RobotModel::Paper5Dof => Kinematics::PitchYaw(PitchYawArm::paper()),
            RobotModel::Custom { convention, joints } => {
                Kinematics::Chain(Chain::new(*convention, joints.clone())?)
            }
        };
        Ok(Robot {
            kinematics,
            max_velocity: spec.limits.iter().map(|l| l.velocity).collect(),
            max_acceleration: spec.limits.iter().map(|l| l.acceleration).collect(),
            max_jerk: spec.limits.iter().map(|l| l.jerk).collect(),
            link_radius: spec.link_radius,
        })
    }

    /// Every joint's velocity, acceleration and jerk limits, without position ranges.
    #[must_use]
    pub fn rate_limits(&self) -> Vec<quintic::Limits> {
        self.max_velocity
            .iter()
            .zip(&self.max_acceleration)
            .zip(&self.max_jerk)
            .map(|((&velocity, &acceleration), &jerk)| quintic::Limits {
                velocity,
                acceleration,
                jerk,
                position: None,
            })
            .collect()
    }

    /// [`Robot::rate_limits`] with the chain's position range of every joint (the spline
    /// optimisers keep every piece within it, as the verification checks;
    /// `quintic::RANGE_TOLERANCE` is `dh_kin::LIMIT_TOLERANCE`).
    #[must_use]
    pub fn motion_limits(&self) -> Vec<quintic::Limits> {
        self.rate_limits()
            .into_iter()
            .zip(self.chain().joints())
            .map(|(l, joint)| quintic::Limits {
                position: Some((joint.min, joint.max)),
                ..l
            })
            .collect()
    }

    /// The D-H chain.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        match &self.kinematics {
            Kinematics::PitchYaw(arm) => arm.chain(),
            Kinematics::Chain(chain) => chain,
        }
    }

    /// The paper's arm, when the robot is one (analytic IK).
    #[must_use]
    pub fn pitch_yaw(&self) -> Option<&PitchYawArm> {
        match &self.kinematics {
            Kinematics::PitchYaw(arm) => Some(arm),
            Kinematics::Chain(_) => None,
        }
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.chain().dof()
    }

    /// Tool position (m) at `q` (rad).
    ///
    /// # Errors
    /// A [`KinError`] for a wrong-length or non-finite `q`.
    pub fn tool_position(&self, q: &[f64]) -> Result<DVec3, KinError> {
        Ok(self.chain().fk(q)?.translation)
    }

    /// Joint angles (rad) at every path point with the tool orientation `tool`.
    ///
    /// The paper's arm uses analytic IK: the first point takes the first branch within
    /// limits in dh-kin's documented order (the paper's branch first), every later point the
    /// solution nearest the previous one, unwrapped next to it so that no joint jumps by
    /// 2 pi. Other chains use numeric IK on position and approach direction, seeded with the
    /// previous point's solution.
    ///
    /// # Errors
    /// [`PathIkError`] naming the first point without a solution and why.
    pub fn path_ik(&self, path: &[DVec3], tool: ToolSpec) -> Result<Vec<Vec<f64>>, PathIkError> {
        self.path_ik_on(path, tool, &IkStart::Branch(None))
    }

    /// As [`Robot::path_ik`], starting as `start` says: the paper's arm on a branch when it
    /// is given and exists within limits at the first point; a custom chain from a
    /// configuration (numeric IK at the first point seeded with it); with
    /// [`IkStart::Anchored`], forward from its start up to the junction and backward from
    /// its goal over the rest.
    ///
    /// # Errors
    /// [`PathIkError`] naming the first point without a solution (in the order it is
    /// solved: for the backward part of [`IkStart::Anchored`], the one nearest the goal) and
    /// why.
    pub fn path_ik_on(
        &self,
        path: &[DVec3],
        tool: ToolSpec,
        start: &IkStart,
    ) -> Result<Vec<Vec<f64>>, PathIkError> {
        let mut out: Vec<Vec<f64>> = Vec::with_capacity(path.len());
        let (mut branch, seed) = match start {
            IkStart::Branch(b) => (*b, None),
            IkStart::Configuration(q) => (None, Some(q.as_slice())),
            IkStart::Anchored {
                start,
                goal,
                junction,
            } => {
                // The last point within `ANCHOR_MATCH` of the junction (a path's points may
                // be rounded or merged on the way); none: the whole path forward.
                let k = path
                    .iter()
                    .rposition(|p| (*p - *junction).length() <= ANCHOR_MATCH)
                    .unwrap_or(path.len());
                let mut head =
                    self.path_ik_on(&path[..k], tool, &IkStart::Configuration(start.clone()))?;
                let back: Vec<DVec3> = path[k..].iter().rev().copied().collect();
                let tail = self
                    .path_ik_on(&back, tool, &IkStart::Configuration(goal.clone()))
                    .map_err(|e| PathIkError {
                        index: path.len() - 1 - e.index,
                        ..e
                    })?;
                head.extend(tail.into_iter().rev());
                return Ok(head);
            }
        };
        for (index, &point) in path.iter().enumerate() {
            let err = |source| PathIkError {
                index,
                point,
                source,
            };
            let target = PitchYawTarget::new(point, tool.pitch, tool.yaw);
            let q = match &self.kinematics {
                Kinematics::PitchYaw(arm) => {
                    let solutions = arm.ik(&target).map_err(err)?;
                    // `ik` fails when no branch is within limits, so `pick` finds one; the
                    // limit check below guards that contract anyway.
                    let previous = out.last().map(Vec::as_slice).or(seed);
                    let picked = pick(&solutions, branch, previous).or(solutions.first());
                    branch = picked.map(|s| s.branch);
                    let chosen = picked.map_or([f64::NAN; 5], |s| s.q);
                    let q = match previous {
                        Some(prev) => arm.unwrap_near(&chosen, prev).map_err(err)?,
                        None => chosen,
                    };
                    arm.chain().check_limits(&q).map_err(err)?;
                    q.to_vec()
                }
                Kinematics::Chain(chain) => {
                    let goal = numeric_target(&target, tool);
                    numeric_ik(chain, &goal, out.last().map(Vec::as_slice).or(seed)).map_err(err)?
                }
            };
            out.push(q);
        }
        Ok(out)
    }
}

/// What a custom chain's numeric IK meets at `target`: the position and, where the task
/// constrains it (and the pitch gives one), the approach direction; never the yaw.
fn numeric_target(target: &PitchYawTarget, tool: ToolSpec) -> NumericTarget {
    match target.approach() {
        Ok(approach) if tool.constrain_approach => {
            NumericTarget::with_approach(target.position, approach)
        }
        _ => NumericTarget::position(target.position),
    }
}

/// Options of the polish of every converged numeric solution ([`polish`]).
const POLISH_OPTIONS: NumericIkOptions = NumericIkOptions {
    max_iterations: 20,
    position_tolerance: 1e-12,
    approach_tolerance: 1e-12,
    approach_length: 0.1,
    initial_damping: 1e-6,
};

/// A polished solution is kept only within this (rad, every joint) of the one it polishes.
const POLISH_REACH: f64 = 1e-6;

/// `q` (a numeric solution for `goal` within [`NUMERIC_OPTIONS`]' tolerances) solved on
/// to [`POLISH_OPTIONS`]' (1e-12 m and rad), so that two solves of one point that reach one
/// solution from different seeds agree to about 1e-13 instead of the 1e-7 tolerance (the
/// legs of a pick tour must meet to 1e-9 rad). `q` itself where the polish does not converge
/// or moves it by more than [`POLISH_REACH`].
fn polish(chain: &Chain, goal: &NumericTarget, q: Vec<f64>) -> Vec<f64> {
    match dh_kin::solve_numeric(chain, goal, &q, &POLISH_OPTIONS) {
        Ok(p)
            if p.q
                .iter()
                .zip(&q)
                .all(|(a, b)| (a - b).abs() <= POLISH_REACH) =>
        {
            p.q
        }
        _ => q,
    }
}

/// Restarts of numeric IK from spread-out seeds when the first seed does not converge: the
/// seeds of [`Robot::ik_solutions`], so that a point the path's IK calls unreachable has no
/// solution there either.
const NUMERIC_RESTARTS: usize = SOLUTION_SEEDS;

/// Seeds (beyond the joint-space centre) from which [`Robot::ik_solutions`] collects a
/// custom chain's distinct numeric solutions. Measured on 60 seeded scenes of a
/// UR5-shaped arm over the ground with poles and spheres (a first version of the chain
/// study, docs/PLANNERS.md): 16 seeds verify 53 plans, 32 to 256 seeds 54.
pub const SOLUTION_SEEDS: usize = 64;

/// Most solutions [`Robot::ik_solutions`] returns for a custom chain (an arm like the UR5
/// has eight shapes with the approach given: shoulder, elbow and wrist each either way; a
/// chain whose shape moves with the free turn about the approach, or a redundant one, has a
/// continuum, of which these are samples).
pub const MAX_NUMERIC_SOLUTIONS: usize = 16;

/// Two numeric solutions whose link points ([`Chain::link_points`], what the whole-arm
/// check sees) all agree within this (m) are one shape: a turn of a joint that moves no
/// link point (the last joint about the approach, which numeric IK leaves free, or a whole
/// turn of any joint) gives no new solution.
pub const DISTINCT_SHAPE: f64 = 1e-3;

/// The deterministic seeds of numeric IK, `k = 0, 1, ...`: `k = 0` the joint-space centre
/// (zero, clamped into the limits), then the points of a low-discrepancy sequence (Roberts'
/// R_d sequence, `frac(1/2 + k α_j)` with `α_j = g^-(j+1)` and `g` the root of
/// `g^(d+1) = g + 1`) over each joint's limits, at most one turn from its lower limit
/// (angles a turn apart are one configuration), so that the seeds spread evenly over the
/// configurations of any number of joints. [`Robot::ik_solutions`] and the restarts of the
/// path's numeric IK use them (the caller bounds how many it takes).
fn numeric_seeds(chain: &Chain) -> impl Iterator<Item = Vec<f64>> + '_ {
    let joints = chain.joints();
    let d = joints.len();
    // g by a fixed number of Newton steps from 2 (converges for every d >= 1), once.
    let mut g = 2.0f64;
    for _ in 0..30 {
        let f = g.powi(d as i32 + 1) - g - 1.0;
        let df = (d as f64 + 1.0) * g.powi(d as i32) - 1.0;
        g -= f / df;
    }
    (0usize..).map(move |k| {
        joints
            .iter()
            .enumerate()
            .map(|(j, l)| {
                if k == 0 {
                    return 0.0f64.clamp(l.min, l.max);
                }
                let (lo, hi) = (l.min, l.max.min(l.min + std::f64::consts::TAU));
                let alpha = g.powi(-(j as i32 + 1));
                let u = (0.5 + k as f64 * alpha).fract();
                lo + u * (hi - lo)
            })
            .collect()
    })
}

/// Whether two link polylines differ by more than [`DISTINCT_SHAPE`] at some point.
fn distinct_shape(a: &[DVec3], b: &[DVec3]) -> bool {
    a.len() != b.len()
        || a.iter()
            .zip(b)
            .any(|(x, y)| x.distance(*y) > DISTINCT_SHAPE)
}

impl Robot {
    /// The arm's configurations with the tool at `point` and the orientation `tool`: the
    /// paper's arm, its analytic solutions within limits (every branch, dh-kin's order);
    /// another chain, the solutions of distinct shape ([`DISTINCT_SHAPE`]) that numeric IK
    /// converges to within limits from the joint-space centre and [`SOLUTION_SEEDS`] seeds
    /// spread over the limits, in seed order, at most [`MAX_NUMERIC_SOLUTIONS`].
    /// Deterministic; empty where none exists (or none converges).
    #[must_use]
    pub fn ik_solutions(&self, point: DVec3, tool: ToolSpec) -> Vec<Vec<f64>> {
        let target = PitchYawTarget::new(point, tool.pitch, tool.yaw);
        match &self.kinematics {
            Kinematics::PitchYaw(arm) => arm
                .ik(&target)
                .map(|solutions| {
                    solutions
                        .iter()
                        .filter(|s| s.within_limits)
                        .map(|s| s.q.to_vec())
                        .collect()
                })
                .unwrap_or_default(),
            Kinematics::Chain(chain) => {
                let goal = numeric_target(&target, tool);
                let mut out: Vec<(Vec<f64>, Vec<DVec3>)> = Vec::new();
                for seed in numeric_seeds(chain).take(SOLUTION_SEEDS + 1) {
                    if out.len() >= MAX_NUMERIC_SOLUTIONS {
                        break;
                    }
                    if let Ok(solution) =
                        dh_kin::solve_numeric(chain, &goal, &seed, &NUMERIC_OPTIONS)
                        && chain.check_limits(&solution.q).is_ok()
                        && let Ok(points) = chain.link_points(&solution.q)
                        && out.iter().all(|(_, p)| distinct_shape(p, &points))
                    {
                        out.push((polish(chain, &goal, solution.q), points));
                    }
                }
                out.into_iter().map(|(q, _)| q).collect()
            }
        }
    }
}

/// Numeric IK seeded with `previous` (the previous path point) or, failing that, with the
/// joint-space centre and then [`NUMERIC_RESTARTS`] deterministic seeds spread over the
/// limits ([`numeric_seeds`]). Returns the first converged solution, or the first error.
fn numeric_ik(
    chain: &Chain,
    goal: &NumericTarget,
    previous: Option<&[f64]>,
) -> Result<Vec<f64>, KinError> {
    let seeds = previous
        .map(<[f64]>::to_vec)
        .into_iter()
        .chain(numeric_seeds(chain).take(NUMERIC_RESTARTS + 1));
    let mut first_error = None;
    for seed in seeds {
        match dh_kin::solve_numeric(chain, goal, &seed, &NUMERIC_OPTIONS) {
            Ok(solution) => return Ok(polish(chain, goal, solution.q)),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or(KinError::EmptyChain))
}

/// The solution for the next path point: the previous point's branch when it exists within
/// limits (a branch is continuous in the target away from singularities; the paper keeps
/// one branch along the whole path), else the solution nearest the previous configuration,
/// else (first point) the first within limits in dh-kin's order, the paper's branch first.
fn pick<'a>(
    solutions: &'a [IkSolution],
    branch: Option<Branch>,
    previous: Option<&[f64]>,
) -> Option<&'a IkSolution> {
    let same = branch.and_then(|b| solutions.iter().find(|s| s.branch == b && s.within_limits));
    same.or_else(|| match previous {
        Some(prev) => dh_kin::nearest(solutions, prev),
        None => solutions.iter().find(|s| s.within_limits),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;

    /// The UR5-shaped arm with a task (its tool orientation is used: pointing down).
    fn six_joints() -> String {
        format!(
            "{}[task]\nstart = [0.4, 0.3, 0.05]\ngoal = [-0.3, 0.45, 0.05]\n",
            test_support::UR5_SHAPED_ROBOT
        )
    }

    fn robot_of(text: &str) -> (Robot, ToolSpec) {
        let s = scenario::parse(text, "robot.toml", "robot").expect("valid");
        let robot = Robot::from_spec(s.robot.as_ref().expect("robot")).expect("chain");
        (robot, s.task.tool)
    }

    #[test]
    fn motion_limits_carry_the_chains_ranges_and_rate_limits_none() {
        let text = six_joints().replace(
            "{ alpha = 90, a = 0, d = 0.089 }",
            "{ alpha = 90, a = 0, d = 0.089, min = -170, max = 90 }",
        );
        let (robot, _) = robot_of(&text);
        let ranged = robot.motion_limits();
        assert_eq!(
            ranged[0].position,
            Some((-170f64.to_radians(), 90f64.to_radians()))
        );
        let pi = std::f64::consts::PI;
        assert_eq!(ranged[1].position, Some((-pi, pi)));
        for (r, l) in ranged.iter().zip(robot.rate_limits()) {
            assert_eq!(l.position, None);
            assert_eq!(
                (r.velocity, r.acceleration, r.jerk),
                (l.velocity, l.acceleration, l.jerk)
            );
        }
        assert!((ranged[0].velocity - 120f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn a_six_joint_arms_solutions_are_distinct_shapes_that_meet_the_target() {
        let (robot, tool) = robot_of(&six_joints());
        let chain = robot.chain();
        for point in [DVec3::new(0.4, 0.3, 0.05), DVec3::new(-0.3, 0.45, 0.05)] {
            let solutions = robot.ik_solutions(point, tool);
            // The shoulder, the elbow and the wrist each either way: eight shapes.
            assert_eq!(solutions.len(), 8, "{point}: {solutions:?}");
            let shapes: Vec<Vec<DVec3>> = solutions
                .iter()
                .map(|q| chain.link_points(q).expect("fk"))
                .collect();
            for (q, shape) in solutions.iter().zip(&shapes) {
                chain.check_limits(q).expect("within limits");
                let pose = chain.fk(q).expect("fk");
                // Re-checked here by FK: the position, and the tool pointing down (pitch 0).
                assert!((pose.translation - point).length() < 1e-6, "{q:?}");
                assert!(pose.matrix3.z_axis.dot(DVec3::NEG_Z) > 1.0 - 1e-6, "{q:?}");
                assert_eq!(shape.len(), shapes[0].len());
            }
            for i in 0..shapes.len() {
                for j in i + 1..shapes.len() {
                    let apart = shapes[i]
                        .iter()
                        .zip(&shapes[j])
                        .map(|(a, b)| a.distance(*b))
                        .fold(0.0, f64::max);
                    assert!(
                        apart > DISTINCT_SHAPE,
                        "solutions {i} and {j} are one shape"
                    );
                }
            }
            // Deterministic: the same solutions, bit for bit.
            assert_eq!(robot.ik_solutions(point, tool), solutions);
        }
    }

    #[test]
    fn the_paper_arms_solutions_are_its_analytic_ones_within_limits() {
        let robot = Robot::from_spec(&scenario::RobotSpec::paper()).expect("paper arm");
        let tool = ToolSpec {
            pitch: 0.0,
            yaw: 0.0,
            constrain_approach: true,
            hold: true,
            max_tilt: crate::scenario::DEFAULT_MAX_TILT,
        };
        let point = DVec3::new(0.25, 0.1, 0.05);
        let arm = robot.pitch_yaw().expect("paper arm");
        let analytic: Vec<Vec<f64>> = arm
            .ik(&PitchYawTarget::new(point, 0.0, 0.0))
            .expect("reachable")
            .iter()
            .filter(|s| s.within_limits)
            .map(|s| s.q.to_vec())
            .collect();
        assert!(!analytic.is_empty());
        let solutions = robot.ik_solutions(point, tool);
        assert_eq!(solutions, analytic);
        // Re-checked by FK: each meets the point, pointing down.
        for q in &solutions {
            let pose = robot.chain().fk(q).expect("fk");
            assert!((pose.translation - point).length() < 1e-9, "{q:?}");
            assert!(pose.matrix3.z_axis.dot(DVec3::NEG_Z) > 1.0 - 1e-9, "{q:?}");
        }
    }

    #[test]
    fn an_unreachable_point_has_no_solution() {
        let (robot, tool) = robot_of(&six_joints());
        assert!(
            robot
                .ik_solutions(DVec3::new(3.0, 0.0, 0.0), tool)
                .is_empty()
        );
    }
}
