#![doc = include_str!("../README.md")]

mod error;
mod exact;
mod model;
mod nearest;
mod search;

pub use error::TourError;
pub use exact::{EXACT_MAX_BALLS, exact};
pub use model::{CostMatrix, MAX_BALLS, MAX_DWELL, Node, Tour, TourProblem, evaluate};
pub use nearest::nearest_neighbour;
pub use search::{
    IMPROVEMENT_TOLERANCE, MAX_CACHED_TRIPS, MAX_KICK, MAX_PASSES, MAX_RESTARTS, NEIGHBOURS,
    OR_OPT_MAX_SEGMENT, SearchOptions, TRIP_EXACT_MAX, local_search,
};

/// Which order [`solve`] computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Order {
    /// The greedy [`nearest_neighbour`] order.
    Nearest,
    /// The [`exact`] optimum up to [`EXACT_MAX_BALLS`] balls, [`local_search`] with
    /// [`SearchOptions::default`] beyond.
    Optimal,
}

/// The tour of `order` (`seed` drives the local search beyond [`EXACT_MAX_BALLS`] balls).
///
/// # Errors
/// Those of the solver used.
pub fn solve(p: &TourProblem, c: &CostMatrix, order: Order, seed: u64) -> Result<Tour, TourError> {
    match order {
        Order::Nearest => nearest_neighbour(p, c),
        Order::Optimal if p.balls() <= EXACT_MAX_BALLS => exact(p, c),
        Order::Optimal => local_search(p, c, seed, &SearchOptions::default()),
    }
}
