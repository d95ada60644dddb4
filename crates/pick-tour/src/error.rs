//! The crate's error type.

use crate::Node;

/// Everything that can go wrong building a problem, a cost matrix, or ordering a tour.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TourError {
    /// More balls than the crate accepts (the dense matrix grows with its square).
    #[error("balls = {balls} exceeds the limit {limit}")]
    TooManyBalls {
        /// The requested number of balls.
        balls: usize,
        /// [`crate::MAX_BALLS`], or [`crate::EXACT_MAX_BALLS`] for the exact solver.
        limit: usize,
    },
    /// The tool must hold at least one ball.
    #[error("capacity must be >= 1 ball, got {capacity}")]
    InvalidCapacity {
        /// The rejected capacity.
        capacity: usize,
    },
    /// The service time is not a finite number of seconds in `[0, limit]`.
    #[error("dwell must be finite and in [0, {limit}] s, got {value} s")]
    InvalidDwell {
        /// The rejected dwell (s).
        value: f64,
        /// [`crate::MAX_DWELL`] (s).
        limit: f64,
    },
    /// A leg cost is NaN, negative or `-inf` (finite `>= 0` or `+inf` are accepted).
    #[error("cost {from} -> {to} must be finite and >= 0 or +inf, got {value}")]
    InvalidCost {
        /// Where the leg starts.
        from: Node,
        /// Where the leg ends.
        to: Node,
        /// The rejected cost.
        value: f64,
    },
    /// A node names a ball the problem or matrix does not have.
    #[error("{node} is out of range: there are {balls} balls (indices 0..{balls})")]
    NodeOutOfRange {
        /// The offending node.
        node: Node,
        /// How many balls there are.
        balls: usize,
    },
    /// The matrix was built for a different number of balls than the problem.
    #[error("the cost matrix has {matrix} balls, the problem {problem}")]
    SizeMismatch {
        /// Balls of the problem.
        problem: usize,
        /// Balls of the matrix.
        matrix: usize,
    },
    /// A trip visits no ball.
    #[error("trip {trip} is empty: every trip must pick at least one ball")]
    EmptyTrip {
        /// Index of the trip.
        trip: usize,
    },
    /// A trip holds more balls than the tool.
    #[error("trip {trip} picks {len} balls, more than the capacity {capacity}")]
    TripOverCapacity {
        /// Index of the trip.
        trip: usize,
        /// Balls in the trip.
        len: usize,
        /// The problem's capacity.
        capacity: usize,
    },
    /// A ball appears more than once in a tour.
    #[error("ball {ball} is picked more than once")]
    DuplicateBall {
        /// The repeated ball.
        ball: usize,
    },
    /// A ball is missing from a tour.
    #[error("ball {ball} is never picked")]
    MissingBall {
        /// The missing ball.
        ball: usize,
    },
    /// A tour uses a leg whose cost is `+inf`.
    #[error("leg {from} -> {to} is impossible (cost +inf)")]
    ImpossibleLeg {
        /// Where the leg starts.
        from: Node,
        /// Where the leg ends.
        to: Node,
    },
    /// No leg into the ball is possible (every cost into it is `+inf`); remove it first.
    #[error("ball {ball} is unreachable: every leg into it costs +inf")]
    Unreachable {
        /// The unreachable ball.
        ball: usize,
    },
    /// No leg out of the ball is possible (every cost out of it is `+inf`); remove it first.
    #[error("ball {ball} is a dead end: every leg out of it costs +inf")]
    Stranded {
        /// The stranded ball.
        ball: usize,
    },
    /// Every ball can be entered and left, but the solver found no tour of finite cost.
    #[error("{solver} found no tour of finite cost (the +inf legs leave no feasible order)")]
    NoFeasibleTour {
        /// Which solver gave up.
        solver: &'static str,
    },
    /// A search option is out of its range.
    #[error("option {field} = {value} is invalid: {requirement}")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// The rejected value.
        value: usize,
        /// What the value must satisfy.
        requirement: &'static str,
    },
}
