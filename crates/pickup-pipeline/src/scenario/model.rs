//! The validated scenario: SI inside (metres, radians, seconds), built from the leaf crates'
//! own types (`dh_kin::Joint`, `apf_plan::ApfOptions`, `cosine_ga::GaConfig`,
//! `quintic::Limits`, ...) wherever one exists. Only [`super::load`] builds it.

use std::collections::BTreeMap;

use apf_plan::{ApfOptions, RrtStarOptions};
use cosine_ga::{Adaptation, GaConfig};
use dh_kin::{Convention, Joint};
use glam::DVec3;
use quintic::Limits;

/// Declares a file choice: a unit enum whose values are each named once, here, with the
/// table of names (`ALL`, which the loader reads), `name` and `parse`.
macro_rules! choice {
    ($(#[$doc:meta])* $ty:ident { $($(#[$vdoc:meta])* $v:ident = $s:literal,)+ }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $ty { $($(#[$vdoc])* $v,)+ }
        impl $ty {
            /// Every value with its name as files write it.
            pub const ALL: &[(&str, Self)] = &[$(($s, Self::$v)),+];
            /// The name used in files and reports.
            #[must_use]
            pub fn name(self) -> &'static str {
                match self { $(Self::$v => $s,)+ }
            }
            /// Parses a name as files write it.
            #[must_use]
            pub fn parse(s: &str) -> Option<Self> {
                Self::ALL.iter().find(|(n, _)| *n == s).map(|&(_, v)| v)
            }
        }
    };
}

choice!(
    /// Length unit of a scenario file.
    LengthUnit {
        /// Metres.
        M = "m",
        /// Centimetres.
        Cm = "cm",
        /// Millimetres.
        Mm = "mm",
    }
);

impl LengthUnit {
    /// Metres per unit.
    #[must_use]
    pub fn metres(self) -> f64 {
        match self {
            Self::M => 1.0,
            Self::Cm => 0.01,
            Self::Mm => 0.001,
        }
    }

    /// The unit's symbol as written in files (`m`, `cm`, `mm`).
    #[must_use]
    pub fn symbol(self) -> &'static str {
        self.name()
    }
}

choice!(
    /// Angle unit of a scenario file (also for angular velocity and acceleration).
    AngleUnit {
        /// Degrees.
        Deg = "deg",
        /// Radians.
        Rad = "rad",
    }
);

impl AngleUnit {
    /// Radians per unit.
    #[must_use]
    pub fn radians(self) -> f64 {
        match self {
            Self::Deg => std::f64::consts::PI / 180.0,
            Self::Rad => 1.0,
        }
    }

    /// The unit's symbol as written in files (`deg`, `rad`).
    #[must_use]
    pub fn symbol(self) -> &'static str {
        self.name()
    }
}

/// The units a file is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Units {
    /// Unit of every length.
    pub length: LengthUnit,
    /// Unit of every angle, angular velocity (unit/s) and acceleration (unit/s²).
    pub angle: AngleUnit,
}

impl Default for Units {
    fn default() -> Self {
        Self {
            length: LengthUnit::M,
            angle: AngleUnit::Deg,
        }
    }
}

/// Table 1 of the paper (docs/PAPER.md §2): per-joint velocity (°/s) and acceleration (°/s²)
/// limits of the paper's arm.
const TABLE1_DEG: [(f64, f64); 5] = [
    (120.0, 50.0),
    (120.0, 50.0),
    (120.0, 50.0),
    (150.0, 75.0),
    (150.0, 75.0),
];

/// Which kinematic model the robot uses.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotModel {
    /// The paper's 5-DOF arm (`preset = "paper-5dof"`).
    Paper5Dof,
    /// Any revolute chain given by its D-H joints (validated by `dh_kin::Chain::new`).
    Custom {
        /// D-H convention.
        convention: Convention,
        /// Joints, base first (SI).
        joints: Vec<Joint>,
    },
}

/// The robot of a scenario (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Kinematic model.
    pub model: RobotModel,
    /// Per-joint velocity, acceleration and optional jerk limits (rad/s, rad/s², rad/s³),
    /// one per joint (`max_velocity`, `max_acceleration`, `max_jerk`).
    pub limits: Vec<Limits>,
    /// Radius of the capsules that model the links for whole-arm clearance (m); 0 = segments.
    pub link_radius: f64,
}

impl RobotSpec {
    /// The paper's arm with Table 1's limits and segment links.
    #[must_use]
    pub fn paper() -> RobotSpec {
        RobotSpec {
            model: RobotModel::Paper5Dof,
            limits: Self::table1_limits(),
            link_radius: 0.0,
        }
    }

    /// Table 1's limits (rad/s, rad/s²), the paper arm's default.
    #[must_use]
    pub fn table1_limits() -> Vec<Limits> {
        TABLE1_DEG
            .iter()
            .map(|&(v, a)| Limits {
                velocity: v.to_radians(),
                acceleration: a.to_radians(),
                jerk: None,
                position: None,
            })
            .collect()
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        match &self.model {
            RobotModel::Paper5Dof => TABLE1_DEG.len(),
            RobotModel::Custom { joints, .. } => joints.len(),
        }
    }
}

/// Tool orientation requested at every path point (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolSpec {
    /// Tool pitch theta2+theta3+theta4 (0 = pointing straight down).
    pub pitch: f64,
    /// Tool yaw in the world (0 with pitch 0 means theta5 = theta1, the paper's choice).
    /// Numeric IK of a custom chain meets the approach direction only, not the yaw.
    pub yaw: f64,
    /// Whether custom chains must meet the approach direction (`tool.approach = "pitch"`,
    /// the default) or only the position (`"free"`). The paper's arm always uses pitch and
    /// yaw (its analytic IK needs them).
    pub constrain_approach: bool,
    /// Whether the orientation is held along the whole motion (`hold = true`, the default);
    /// `false` frees it between the ends (for `motion = "optimal"`, and the joint-space route
    /// then searches all five joints at once). With `true` the joint-space route searches the
    /// held configurations first, and lets the tool tilt only where that finds nothing.
    pub hold: bool,
    /// Most tilt of the tool's approach axis from the asked one along a held motion (rad,
    /// `tool.max_tilt`, default [`DEFAULT_MAX_TILT`]): verified on every motion that holds
    /// the tool (the approach met, `hold = true`). The paper's arm holds it exactly (its
    /// couplings); a custom chain's approach is not linear in its joints, so between its
    /// configurations the tool may tilt, within this.
    pub max_tilt: f64,
}

/// `task.tool.max_tilt` when the file gives none: 2 deg (rad).
pub const DEFAULT_MAX_TILT: f64 = 2.0 * std::f64::consts::PI / 180.0;

impl ToolSpec {
    /// The tilt the motion must keep, if it holds the tool: `Some(max_tilt)` when the
    /// approach is met (`approach = "pitch"`) and held along the motion (`hold = true`).
    #[must_use]
    pub fn held_tilt(&self) -> Option<f64> {
        (self.hold && self.constrain_approach).then_some(self.max_tilt)
    }
}

choice!(
    /// Which inverse-kinematics branch the arm keeps along the path (`task.branch`).
    BranchChoice {
        /// The branch that suits the path (the paper's elbow where it reaches).
        Auto = "auto",
        /// The paper's elbow (`dh_kin::Elbow::Positive` on the front shoulder).
        ElbowUp = "elbow-up",
        /// The other elbow on the front shoulder.
        ElbowDown = "elbow-down",
    }
);

/// Start, goal and tool orientation (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpec {
    /// Start of the tool path (m).
    pub start: DVec3,
    /// Goal of the tool path (m).
    pub goal: DVec3,
    /// Tool orientation.
    pub tool: ToolSpec,
    /// Inverse-kinematics branch.
    pub branch: BranchChoice,
}

/// Approach height of a tour when the file gives none (m): 5 cm.
pub const DEFAULT_APPROACH_HEIGHT: f64 = 0.05;
/// Time spent gripping or releasing a ball when the file gives none (s).
pub const DEFAULT_DWELL: f64 = 0.2;
/// Balls the tool holds when the file gives no `task.capacity`.
pub const DEFAULT_CAPACITY: usize = 1;

/// A pick tour (SI): the balls (`[[balls]] position`) and the tour keys of `[task]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TourSpec {
    /// Where the tool picks each ball (m), in file order.
    pub balls: Vec<DVec3>,
    /// Where the tool releases the balls it holds (m, `task.basket`).
    pub basket: DVec3,
    /// Balls the tool holds before it must empty itself into the basket (`task.capacity`).
    pub capacity: usize,
    /// Height of the vertical descent onto and lift-off from a ball or the basket (m).
    pub approach_height: f64,
    /// Time spent gripping or releasing a ball (s).
    pub dwell: f64,
    /// Where the tour starts and ends (m, `task.home`; the basket by default).
    pub home: DVec3,
    /// Every ball must be picked (`task.pick_all`): a skipped ball fails `pickup tour`, as
    /// `--all` does.
    pub pick_all: bool,
}

/// An obstacle (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obstacle {
    /// A sphere.
    Sphere {
        /// Centre (m).
        center: DVec3,
        /// Radius (m).
        radius: f64,
    },
    /// A vertical cylinder; `center` is the mid-height point.
    Cylinder {
        /// Mid-height centre (m).
        center: DVec3,
        /// Radius (m).
        radius: f64,
        /// Height (m).
        height: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Centre (m).
        center: DVec3,
        /// Half extents (m).
        half_extents: DVec3,
    },
    /// The ground plane `z = height`: no arm piece may go below it; the tool tip may touch
    /// it only at the start and the goal. At most one per scenario.
    Ground {
        /// Height of the plane (m).
        height: f64,
    },
}

choice!(
    /// Path planner choice.
    PlannerMethod {
        /// The paper's improved APF (eqs. (29)-(32)).
        ImprovedApf = "improved-apf",
        /// Classic APF (eqs. (24)-(28)).
        Apf = "apf",
        /// RRT* baseline.
        RrtStar = "rrt-star",
    }
);

/// Largest deviation of the timed tool path from the planned one when the file gives no
/// `planner.path_tolerance` (m): 5 mm.
pub const DEFAULT_PATH_TOLERANCE: f64 = 0.005;

/// Planner settings (SI): the leaf planners' options, each validated by its constructor
/// (`apf_plan::Apf::new`, `apf_plan::RrtStar::new`) when the file was loaded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerSpec {
    /// Which planner `plan` uses (`compare` runs all three).
    pub method: PlannerMethod,
    /// The improved APF (docs/PAPER.md §5).
    pub improved: ApfOptions,
    /// The classic APF: the same step, gains and budgets, classic force and influence; its
    /// repulsion gain is in m³ (see `scenarios/README.md`).
    pub classic: ApfOptions,
    /// RRT*.
    pub rrt: RrtStarOptions,
    /// Free space required around the whole arm's surface (m, link radius included), the
    /// same number for planning and verification.
    pub clearance: f64,
    /// Largest deviation of the timed tool path from the planned one (m); `None` when the
    /// file does not set it (see [`PlannerSpec::path_tolerance_or_default`]).
    pub path_tolerance: Option<f64>,
}

impl PlannerSpec {
    /// The APF options of `method` (`None` for RRT*).
    #[must_use]
    pub fn apf(&self, method: PlannerMethod) -> Option<&ApfOptions> {
        match method {
            PlannerMethod::ImprovedApf => Some(&self.improved),
            PlannerMethod::Apf => Some(&self.classic),
            PlannerMethod::RrtStar => None,
        }
    }

    /// The path tolerance (m), [`DEFAULT_PATH_TOLERANCE`] when the file gives none.
    #[must_use]
    pub fn path_tolerance_or_default(&self) -> f64 {
        self.path_tolerance.unwrap_or(DEFAULT_PATH_TOLERANCE)
    }
}

choice!(
    /// Segment timing method.
    TimingMethod {
        /// The paper's cosine-adaptive GA.
        CosineGa = "cosine-ga",
        /// GA with fixed crossover/mutation probabilities.
        FixedGa = "fixed-ga",
        /// GA with Srinivas and Patnaik's linear adaptive law.
        LinearGa = "linear-ga",
        /// The exact optimum (closed form for rest-to-rest, bisection on exact extrema
        /// otherwise).
        Exact = "exact",
    }
);

choice!(
    /// How joints move through path points.
    Motion {
        /// Stop at every path point (the paper).
        RestToRest = "rest-to-rest",
        /// Pass through interior points with heuristic via velocities (beyond the paper).
        Via = "via",
        /// One smooth motion through the path points (beyond the paper).
        Smooth = "smooth",
        /// The time-optimal motion within the path tolerance, the tool orientation free
        /// between the ends when `task.tool.hold = false` (beyond the paper).
        Optimal = "optimal",
    }
);

/// Timing settings (SI). Every GA configuration was validated by
/// `cosine_ga::GaConfig::validate` when the file was loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingSpec {
    /// Method.
    pub method: TimingMethod,
    /// Baseline duration of every segment (s).
    pub baseline_segment_time: f64,
    /// Encoding, population, generations, elitism and seed of every GA run; its adaptation
    /// is the cosine law (`crossover`, `mutation`). [`TimingSpec::ga_config`] picks the law
    /// of [`TimingSpec::method`].
    pub ga: GaConfig,
    /// `fixed-ga`'s probabilities (the first of `crossover` and of `mutation`).
    pub fixed: Adaptation,
    /// `linear-ga`'s Srinivas-Patnaik law (`linear`).
    pub linear: Adaptation,
    /// Rest-to-rest, via-point, smooth or optimal motion.
    pub motion: Motion,
    /// After the GA, step each best duration down the encoding grid while the oracle still
    /// says feasible (a bounded local search that ends on the grid optimum; beyond the
    /// paper). `false` keeps the paper's plain GA result.
    pub refine: bool,
}

impl TimingSpec {
    /// The GA configuration of [`TimingSpec::method`] (the cosine law for `exact`, which
    /// runs no GA).
    #[must_use]
    pub fn ga_config(&self) -> GaConfig {
        let adaptation = match self.method {
            TimingMethod::FixedGa => self.fixed,
            TimingMethod::LinearGa => self.linear,
            TimingMethod::CosineGa | TimingMethod::Exact => self.ga.adaptation,
        };
        GaConfig {
            adaptation,
            ..self.ga.clone()
        }
    }
}

/// Output settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputSpec {
    /// Sampling rate of `trajectory.csv` and of the sampled verification (Hz).
    pub sample_rate: f64,
}

/// One problem found in a scenario file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Dotted key path, e.g. `planner.step` or `obstacles[1].radius` (empty for the whole file).
    pub key: String,
    /// 1-based line of the offending value (0 when unknown).
    pub line: usize,
    /// 1-based column of the offending value (0 when unknown).
    pub column: usize,
    /// What is wrong, naming the value and the limit where there is one.
    pub message: String,
}

impl std::fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line > 0 {
            write!(f, "line {}:{}: ", self.line, self.column)?;
        }
        if !self.key.is_empty() {
            write!(f, "`{}`: ", self.key)?;
        }
        write!(f, "{}", self.message)
    }
}

/// Every problem found in a scenario file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{} problem(s) in {origin}:\n{}", diagnostics.len(), diagnostics.iter().map(|p| format!("  {p}")).collect::<Vec<_>>().join("\n"))]
pub struct ScenarioError {
    /// The file (or `<input>`).
    pub origin: String,
    /// The problems, in file order where known.
    pub diagnostics: Vec<Diagnostic>,
}

/// A validated scenario, SI inside.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// The units the file was written in (reports use them too).
    pub units: Units,
    /// The robot; `None` for path-planning-only scenarios.
    pub robot: Option<RobotSpec>,
    /// Start, goal, tool.
    pub task: TaskSpec,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Planner settings.
    pub planner: PlannerSpec,
    /// Timing settings.
    pub timing: TimingSpec,
    /// Output settings.
    pub output: OutputSpec,
    /// The pick tour (`[[balls]]`, `task.basket`, ...); `None` for a start-goal scenario.
    pub tour: Option<TourSpec>,
    /// Line and column of every key read, for problems found after loading.
    pub(super) locations: BTreeMap<String, (usize, usize)>,
}

impl Scenario {
    /// A diagnostic at `key` (with its line and column when the key was in the file).
    #[must_use]
    pub fn diagnostic(&self, key: &str, message: String) -> Diagnostic {
        let (line, column) = self.locations.get(key).copied().unwrap_or((0, 0));
        Diagnostic {
            key: key.to_string(),
            line,
            column,
            message,
        }
    }

    /// Whether the file gives `key` (a dotted key path such as `task.start`).
    #[must_use]
    pub fn gives(&self, key: &str) -> bool {
        self.locations.contains_key(key)
    }

    /// A length in metres expressed in the file's unit.
    #[must_use]
    pub fn to_file_length(&self, metres: f64) -> f64 {
        metres / self.units.length.metres()
    }

    /// An angle in radians expressed in the file's unit.
    #[must_use]
    pub fn to_file_angle(&self, radians: f64) -> f64 {
        radians / self.units.angle.radians()
    }
}
