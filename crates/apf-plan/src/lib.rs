#![doc = include_str!("../README.md")]

mod apf;
pub mod certify;
mod error;
pub mod field;
mod joint;
mod problem;
mod rrt;
mod set;

pub use apf::{
    Apf, ApfOptions, Influence, LocalMinimumOptions, MAX_FORCE, MAX_PLANAR_LEVELS, Mode,
    ON_LINE_RATIO, Repulsion, STALL_RATIO,
};
pub use error::{MAX_SAMPLES_PER_STEP, MIN_CHECK_RESOLUTION, PlanError};
pub use field::{Aabb, Capsule, Cuboid, Cylinder, DistanceField, FD_STEP, Ground, Sphere, Union};
pub use joint::{
    ConfigSpace, JointEdgeCertificate, JointPlan, JointStats, JointStatus, MAX_CONNECT_STEPS,
    MAX_STEPS_ACROSS, RrtConnect, RrtConnectOptions, certify_joint_edge,
};
pub use problem::{
    MAX_COORDINATE, Plan, Planner, Problem, Stats, Status, SubTargetActivation, Trap,
    min_clearance, path_length,
};
pub use rrt::{Bounds, RrtStar, RrtStarOptions};
pub use set::{
    LINEAR_SCAN_MAX, Nearest, ObstacleSet, PRUNE_SLACK, PolylineNearest, SEARCH_SLACK,
    SegmentNearest,
};
