//! The crate's error type.

use core::fmt;

/// Which kinematic quantity an error or a continuity gap refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Quantity {
    /// Position (rad or m).
    Position,
    /// Velocity (rad/s or m/s).
    Velocity,
    /// Acceleration (rad/s² or m/s²).
    Acceleration,
    /// Jerk (rad/s³ or m/s³).
    Jerk,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Quantity::Position => "position",
            Quantity::Velocity => "velocity",
            Quantity::Acceleration => "acceleration",
            Quantity::Jerk => "jerk",
        })
    }
}

/// Everything that can go wrong in this crate. Bad input is always reported with this type,
/// never with a panic or a NaN.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum QuinticError {
    /// An input value (a position, velocity, acceleration or distance) is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Which input, e.g. `waypoints[2][1]` or `start.velocity`.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// A segment duration is not finite or outside
    /// [[`crate::MIN_DURATION`], [`crate::MAX_DURATION`]].
    #[error(
        "{field} must be a finite duration in [{:e}, {:e}] s, got {value} s",
        crate::MIN_DURATION,
        crate::MAX_DURATION
    )]
    InvalidDuration {
        /// Which duration, e.g. `duration` or `durations[3]`.
        field: String,
        /// The offending value (s).
        value: f64,
    },
    /// A limit (velocity, acceleration or jerk) is not finite or not strictly positive.
    #[error("limit {field} must be finite and > 0, got {value}")]
    InvalidLimit {
        /// Which limit, e.g. `limits[2].acceleration`.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// A position range is not finite or reversed.
    #[error("position range {field} = [{min}, {max}] must be finite with min <= max")]
    InvalidRange {
        /// Which range, e.g. `limits[2].position`.
        field: String,
        /// Its lower end (rad).
        min: f64,
        /// Its upper end (rad).
        max: f64,
    },
    /// A waypoint lies outside its joint's position range, so no motion through it can
    /// stay within the range.
    #[error("{field} = {value} is outside the joint's position range [{min}, {max}]")]
    OutsideRange {
        /// Which waypoint value, e.g. `waypoints[4][0]`.
        field: String,
        /// The value (rad).
        value: f64,
        /// The range's lower end (rad).
        min: f64,
        /// The range's upper end (rad).
        max: f64,
    },
    /// A search or sampling option is out of its valid range.
    #[error("option {field} = {value} is invalid: {requirement}")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What the option must satisfy.
        requirement: &'static str,
    },
    /// A checked evaluation was asked for a time outside `[0, duration]`.
    #[error("time {value} s is outside the segment [0, {duration}] s")]
    TimeOutOfRange {
        /// The requested time (s).
        value: f64,
        /// The segment duration (s).
        duration: f64,
    },
    /// A time interval `[start, end]` whose start is after its end.
    #[error("interval [{start}, {end}] s is reversed: its start must not be after its end")]
    ReversedInterval {
        /// The interval's start (s).
        start: f64,
        /// The interval's end (s).
        end: f64,
    },
    /// Two inputs that must have the same length do not.
    #[error("{field} has length {found}, expected {expected}")]
    LengthMismatch {
        /// Which input, e.g. `durations` or `velocities[1]`.
        field: String,
        /// The required length.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A trajectory needs at least two waypoints, a segment at least one joint.
    #[error("{field} has {found} entries, at least {min} are required")]
    TooFew {
        /// Which input, e.g. `waypoints`.
        field: &'static str,
        /// The number given.
        found: usize,
        /// The minimum.
        min: usize,
    },
    /// Sampling would produce more samples, or more sample values (samples × joints), than
    /// the crate's bounds allow.
    #[error(
        "sampling {duration} s at {rate_hz} Hz gives {count} samples of {joints} joints, more than \
         the limit of {max} samples or {max_values} sample values (samples x joints)"
    )]
    TooManySamples {
        /// Total duration (s).
        duration: f64,
        /// Requested rate (Hz).
        rate_hz: f64,
        /// Samples that would be produced (rounded down).
        count: f64,
        /// The bound on samples ([`crate::MAX_SAMPLES`]).
        max: usize,
        /// Joints per sample.
        joints: usize,
        /// The bound on samples × joints ([`crate::MAX_SAMPLE_VALUES`]).
        max_values: usize,
    },
    /// Two consecutive segments of a trajectory do not join within the tolerance.
    #[error(
        "{quantity} jumps by {gap} at join {join} (after segment {join}) of joint {joint}, tolerance {tolerance}"
    )]
    Discontinuity {
        /// Index of the segment that ends at the join.
        join: usize,
        /// Joint index.
        joint: usize,
        /// The quantity that jumps.
        quantity: Quantity,
        /// The absolute jump.
        gap: f64,
        /// The tolerance it exceeds.
        tolerance: f64,
    },
    /// A boundary state already violates a limit, so no duration can be feasible.
    #[error("joint {joint}: boundary {quantity} {value} exceeds the limit {limit}")]
    InfeasibleBoundary {
        /// Joint index.
        joint: usize,
        /// The quantity at the boundary.
        quantity: Quantity,
        /// Its value.
        value: f64,
        /// The limit it exceeds.
        limit: f64,
    },
    /// No duration in the searched range meets every limit.
    #[error("no duration in [{min_duration}, {max_duration}] s meets the limits")]
    NoFeasibleDuration {
        /// Lower end of the searched range (s).
        min_duration: f64,
        /// Upper end of the searched range (s).
        max_duration: f64,
    },
    /// Every waypoint of a path is the same point: there is no motion to time.
    #[error("all {waypoints} waypoints are the same point: no motion to time")]
    NoMotion {
        /// Number of waypoints given.
        waypoints: usize,
    },
    /// A waypoint breaks a linear coupling between joints (in [`crate::optimal`], the first
    /// or the last: interior ones are moved onto the couplings; in
    /// [`crate::smooth_coupled`], any: its knots are the waypoints).
    #[error(
        "waypoint {waypoint} breaks coupling {coupling}: residual {residual} rad, tolerance {tolerance} rad"
    )]
    CouplingViolated {
        /// Index of the coupling.
        coupling: usize,
        /// Index of the (distinct) waypoint.
        waypoint: usize,
        /// `Σ c_j q_j - offset` (rad).
        residual: f64,
        /// The tolerance it exceeds (rad).
        tolerance: f64,
    },
    /// The seed of a free-knot optimisation is not feasible: its smallest sampled clearance
    /// is negative, or the caller's certificate rejected it.
    #[error(
        "the seed is infeasible: smallest sampled clearance {clearance} at t = {time} s (or rejected by certify)"
    )]
    SeedInfeasible {
        /// The smallest sampled clearance.
        clearance: f64,
        /// When it occurs (s from the start).
        time: f64,
    },
    /// A motion failed its exact-extrema certificate (largest peak / limit over 1).
    #[error("largest limit ratio (peak / limit, exact extrema) is {limit_ratio}, over the limit 1")]
    NotCertified {
        /// The largest limit ratio found.
        limit_ratio: f64,
    },
}

/// Checks that `value` is finite, naming `field` otherwise.
pub(crate) fn check_finite(field: impl FnOnce() -> String, value: f64) -> Result<(), QuinticError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(QuinticError::NonFinite {
            field: field(),
            value,
        })
    }
}

/// Checks that `value` is a finite duration in `[MIN_DURATION, MAX_DURATION]` (s).
pub(crate) fn check_duration(
    field: impl FnOnce() -> String,
    value: f64,
) -> Result<(), QuinticError> {
    if (crate::MIN_DURATION..=crate::MAX_DURATION).contains(&value) {
        Ok(())
    } else {
        Err(QuinticError::InvalidDuration {
            field: field(),
            value,
        })
    }
}
