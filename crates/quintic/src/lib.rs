#![doc = include_str!("../README.md")]

mod error;
mod limits;
mod polynomial;
pub mod rest_to_rest;
pub mod roots;
pub mod spline;
mod timing;
mod trajectory;

pub use error::{Quantity, QuinticError};
pub use limits::{Limits, RANGE_TOLERANCE};
pub use polynomial::{
    Extremum, MAX_DURATION, MIN_DURATION, Peaks, PositionExtrema, Quintic, State,
};
pub use spline::{
    ConfigConstraint, LinearCoupling, MAX_COLLOCATION_POINTS, OptimalOptions,
    SMOOTH_COUPLING_TOLERANCE, SeedKind, SolveCounts, Spline, SplineOptions, SplineReport,
    StopReason, optimal, project_onto_couplings, smooth, smooth_coupled,
};
pub use timing::{DurationSearch, MIN_GRID_RATIO, MIN_SEARCH_TOLERANCE, min_common_duration};
pub use trajectory::{
    JoinGap, JointPeaks, MAX_SAMPLE_VALUES, MAX_SAMPLES, Peak, SAMPLE_MERGE_FRACTION, Sample,
    Segment, Trajectory, via_point_velocities,
};
