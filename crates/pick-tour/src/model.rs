//! Nodes, the cost matrix, the problem and the tour, and the one cost function every solver
//! uses ([`evaluate`]).

use std::fmt;

use crate::TourError;

/// Largest number of balls a [`CostMatrix`] or [`TourProblem`] accepts (the dense matrix holds
/// `(balls + 2)^2` costs: 4098^2 f64 = 134 MB at the limit).
pub const MAX_BALLS: usize = 4096;

/// Largest service time per ball or per basket release (s): one hour.
pub const MAX_DWELL: f64 = 3600.0;

/// A place the tool visits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Node {
    /// Where the tour starts (before the first pick) and ends (after the last release).
    Home,
    /// The depot: every trip ends here (the release) and every trip but the first starts here.
    Basket,
    /// Ball `i`, `i < balls`.
    Ball(usize),
}

impl fmt::Display for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Home => f.write_str("home"),
            Self::Basket => f.write_str("basket"),
            Self::Ball(i) => write!(f, "ball {i}"),
        }
    }
}

/// Dense row index of [`Node::Home`].
pub(crate) const HOME: usize = 0;
/// Dense row index of [`Node::Basket`].
pub(crate) const BASKET: usize = 1;

/// Dense index of ball `i`.
#[inline]
pub(crate) const fn ball_index(i: usize) -> usize {
    i + 2
}

/// A dense, possibly asymmetric matrix of leg costs (s) between [`Node`]s.
///
/// Every cost is finite and `>= 0`, or `+inf` for an impossible leg; a new matrix has every leg
/// impossible. The diagonal is never used.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    balls: usize,
    /// Row-major, `(balls + 2)^2`, rows and columns indexed Home, Basket, Ball(0), ...
    costs: Vec<f64>,
}

impl CostMatrix {
    /// A matrix for `balls` balls with every leg `+inf`.
    ///
    /// # Errors
    /// [`TourError::TooManyBalls`] above [`MAX_BALLS`].
    pub fn new(balls: usize) -> Result<Self, TourError> {
        check_ball_count(balls)?;
        let n = balls + 2;
        Ok(Self {
            balls,
            costs: vec![f64::INFINITY; n * n],
        })
    }

    /// A matrix for `balls` balls with `cost(from, to)` for every leg between two different
    /// nodes (the diagonal stays `+inf`; it is never used).
    ///
    /// # Errors
    /// [`TourError::TooManyBalls`] above [`MAX_BALLS`]; [`TourError::InvalidCost`] for the
    /// first NaN, negative or `-inf` cost.
    pub fn from_fn(
        balls: usize,
        mut cost: impl FnMut(Node, Node) -> f64,
    ) -> Result<Self, TourError> {
        let mut matrix = Self::new(balls)?;
        let n = balls + 2;
        for i in 0..n {
            for j in (0..n).filter(|&j| j != i) {
                let (from, to) = (node_of(i), node_of(j));
                matrix.set(from, to, cost(from, to))?;
            }
        }
        Ok(matrix)
    }

    /// The number of balls the matrix is indexed for.
    #[must_use]
    pub const fn balls(&self) -> usize {
        self.balls
    }

    /// Sets the cost of the leg `from -> to` (s).
    ///
    /// # Errors
    /// [`TourError::NodeOutOfRange`] for a ball index `>= balls`; [`TourError::InvalidCost`] for
    /// NaN, a negative cost or `-inf`.
    pub fn set(&mut self, from: Node, to: Node, cost: f64) -> Result<(), TourError> {
        let (i, j) = (self.index(from)?, self.index(to)?);
        if cost.is_nan() || cost < 0.0 {
            return Err(TourError::InvalidCost {
                from,
                to,
                value: cost,
            });
        }
        let n = self.balls + 2;
        self.costs[i * n + j] = cost;
        Ok(())
    }

    /// The cost of the leg `from -> to` (s), `+inf` when impossible.
    ///
    /// # Errors
    /// [`TourError::NodeOutOfRange`] for a ball index `>= balls`.
    pub fn cost(&self, from: Node, to: Node) -> Result<f64, TourError> {
        Ok(self.at(self.index(from)?, self.index(to)?))
    }

    /// The cost between dense indices (no range check beyond the slice's).
    #[inline]
    pub(crate) fn at(&self, i: usize, j: usize) -> f64 {
        self.costs[i * (self.balls + 2) + j]
    }

    fn index(&self, node: Node) -> Result<usize, TourError> {
        match node {
            Node::Home => Ok(HOME),
            Node::Basket => Ok(BASKET),
            Node::Ball(i) if i < self.balls => Ok(ball_index(i)),
            Node::Ball(_) => Err(TourError::NodeOutOfRange {
                node,
                balls: self.balls,
            }),
        }
    }
}

/// What is to be ordered: how many balls, how many the tool holds, and the service time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TourProblem {
    balls: usize,
    capacity: usize,
    dwell: f64,
}

impl TourProblem {
    /// `balls` balls, capacity 1, no dwell.
    ///
    /// # Errors
    /// [`TourError::TooManyBalls`] above [`MAX_BALLS`].
    pub fn new(balls: usize) -> Result<Self, TourError> {
        check_ball_count(balls)?;
        Ok(Self {
            balls,
            capacity: 1,
            dwell: 0.0,
        })
    }

    /// The same problem with the tool holding up to `capacity` balls per trip.
    ///
    /// # Errors
    /// [`TourError::InvalidCapacity`] for 0.
    pub fn with_capacity(self, capacity: usize) -> Result<Self, TourError> {
        if capacity == 0 {
            return Err(TourError::InvalidCapacity { capacity });
        }
        Ok(Self { capacity, ..self })
    }

    /// The same problem with `dwell` seconds spent at every ball (the grip) and at every basket
    /// release.
    ///
    /// # Errors
    /// [`TourError::InvalidDwell`] unless finite and in `[0, MAX_DWELL]`.
    pub fn with_dwell(self, dwell: f64) -> Result<Self, TourError> {
        if !(0.0..=MAX_DWELL).contains(&dwell) {
            return Err(TourError::InvalidDwell {
                value: dwell,
                limit: MAX_DWELL,
            });
        }
        Ok(Self { dwell, ..self })
    }

    /// The number of balls.
    #[must_use]
    pub const fn balls(&self) -> usize {
        self.balls
    }

    /// Balls the tool holds per trip.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        self.capacity
    }

    /// Service time per ball and per basket release (s).
    #[must_use]
    pub const fn dwell(&self) -> f64 {
        self.dwell
    }

    /// The smallest number of trips any tour needs: `ceil(balls / capacity)`.
    #[must_use]
    pub const fn min_trips(&self) -> usize {
        self.balls.div_ceil(self.capacity)
    }
}

/// An ordered tour: trips of ball indices and its total time.
#[derive(Debug, Clone, PartialEq)]
pub struct Tour {
    /// Trip `k` picks these balls in this order, then releases them into the basket; trip 0
    /// starts at home, every later trip at the basket.
    pub trips: Vec<Vec<usize>>,
    /// Total time (s): every leg, the dwell at every ball and release, and basket -> home.
    pub total: f64,
}

impl Tour {
    /// Every leg of the tour in flying order: home -> the first ball, ..., each trip's last
    /// ball -> basket, basket -> the next trip's first ball, ..., and finally basket -> home.
    /// Empty for an empty tour.
    #[must_use]
    pub fn legs(&self) -> Vec<(Node, Node)> {
        let mut legs = Vec::new();
        for (k, trip) in self.trips.iter().enumerate() {
            let mut at = if k == 0 { Node::Home } else { Node::Basket };
            for &b in trip {
                legs.push((at, Node::Ball(b)));
                at = Node::Ball(b);
            }
            legs.push((at, Node::Basket));
        }
        if !legs.is_empty() {
            legs.push((Node::Basket, Node::Home));
        }
        legs
    }
}

/// The total time (s) of `trips`: trip 0 starts at home, every later trip at the basket, every
/// trip ends at the basket, then basket -> home; plus `dwell` per ball and per release. No
/// balls and no trips cost 0.
///
/// # Errors
/// [`TourError::SizeMismatch`] when the matrix and the problem disagree on the ball count;
/// [`TourError::EmptyTrip`], [`TourError::TripOverCapacity`], [`TourError::NodeOutOfRange`],
/// [`TourError::DuplicateBall`], [`TourError::MissingBall`] unless every ball is picked exactly
/// once in trips of 1 to `capacity` balls; [`TourError::ImpossibleLeg`] for a `+inf` leg.
pub fn evaluate(p: &TourProblem, c: &CostMatrix, trips: &[Vec<usize>]) -> Result<f64, TourError> {
    check_sizes(p, c)?;
    let mut seen = vec![false; p.balls];
    for (k, trip) in trips.iter().enumerate() {
        if trip.is_empty() {
            return Err(TourError::EmptyTrip { trip: k });
        }
        if trip.len() > p.capacity {
            return Err(TourError::TripOverCapacity {
                trip: k,
                len: trip.len(),
                capacity: p.capacity,
            });
        }
        for &b in trip {
            let slot = seen.get_mut(b).ok_or(TourError::NodeOutOfRange {
                node: Node::Ball(b),
                balls: p.balls,
            })?;
            if *slot {
                return Err(TourError::DuplicateBall { ball: b });
            }
            *slot = true;
        }
    }
    if let Some(ball) = seen.iter().position(|s| !s) {
        return Err(TourError::MissingBall { ball });
    }
    if trips.is_empty() {
        return Ok(0.0);
    }
    let mut total = 0.0;
    let mut leg = |from: usize, to: usize| -> Result<(), TourError> {
        let cost = c.at(from, to);
        if cost.is_infinite() {
            return Err(TourError::ImpossibleLeg {
                from: node_of(from),
                to: node_of(to),
            });
        }
        total += cost;
        Ok(())
    };
    for (k, trip) in trips.iter().enumerate() {
        let mut at = if k == 0 { HOME } else { BASKET };
        for &b in trip {
            leg(at, ball_index(b))?;
            at = ball_index(b);
        }
        leg(at, BASKET)?;
    }
    leg(BASKET, HOME)?;
    // Casts: ball and trip counts are <= MAX_BALLS, exact in f64.
    Ok(total + p.dwell * (p.balls + trips.len()) as f64)
}

/// [`TourError::TooManyBalls`] above [`MAX_BALLS`].
const fn check_ball_count(balls: usize) -> Result<(), TourError> {
    if balls > MAX_BALLS {
        return Err(TourError::TooManyBalls {
            balls,
            limit: MAX_BALLS,
        });
    }
    Ok(())
}

/// The node of a dense index.
pub(crate) const fn node_of(index: usize) -> Node {
    match index {
        HOME => Node::Home,
        BASKET => Node::Basket,
        i => Node::Ball(i - 2),
    }
}

/// [`TourError::SizeMismatch`] unless the matrix is indexed for the problem's balls.
pub(crate) const fn check_sizes(p: &TourProblem, c: &CostMatrix) -> Result<(), TourError> {
    if p.balls != c.balls {
        return Err(TourError::SizeMismatch {
            problem: p.balls,
            matrix: c.balls,
        });
    }
    Ok(())
}

/// Checks what every solver needs before it starts: matching sizes, a possible way into and
/// out of every ball, and a possible basket -> home leg.
pub(crate) fn check_solvable(p: &TourProblem, c: &CostMatrix) -> Result<(), TourError> {
    check_sizes(p, c)?;
    let n = p.balls + 2;
    for b in 0..p.balls {
        let bi = ball_index(b);
        if !(0..n).any(|from| from != bi && c.at(from, bi).is_finite()) {
            return Err(TourError::Unreachable { ball: b });
        }
        if !(BASKET..n).any(|to| to != bi && c.at(bi, to).is_finite()) {
            return Err(TourError::Stranded { ball: b });
        }
    }
    if p.balls > 0 && c.at(BASKET, HOME).is_infinite() {
        return Err(TourError::ImpossibleLeg {
            from: Node::Basket,
            to: Node::Home,
        });
    }
    Ok(())
}

/// The cost of one trip (legs plus the dwell at its balls and its release), starting at `start`
/// (a dense index), `+inf` if a leg is impossible. Used by the solvers on valid trips.
#[inline]
pub(crate) fn trip_cost(p: &TourProblem, c: &CostMatrix, start: usize, trip: &[usize]) -> f64 {
    let mut at = start;
    let mut total = 0.0;
    for &b in trip {
        total += c.at(at, ball_index(b));
        at = ball_index(b);
    }
    // Cast: trip lengths are <= MAX_BALLS, exact in f64.
    total + c.at(at, BASKET) + p.dwell * (trip.len() + 1) as f64
}
