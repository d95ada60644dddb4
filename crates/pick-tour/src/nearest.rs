//! The greedy nearest-neighbour order: the baseline every other order is compared with.

use crate::model::{BASKET, HOME, ball_index, check_solvable};
use crate::{CostMatrix, Tour, TourError, TourProblem, evaluate};

/// The greedy order: from where the tool is, pick the remaining ball with the cheapest leg
/// (the lowest index on a tie) until the tool is full or no remaining ball can be reached from
/// here, then release into the basket; trip 0 starts at home.
///
/// # Errors
/// [`TourError::SizeMismatch`], [`TourError::Unreachable`], [`TourError::Stranded`] or
/// [`TourError::ImpossibleLeg`] (basket -> home) for an unsolvable problem;
/// [`TourError::NoFeasibleTour`] when the greedy choice runs into a `+inf` leg.
pub fn nearest_neighbour(p: &TourProblem, c: &CostMatrix) -> Result<Tour, TourError> {
    check_solvable(p, c)?;
    let trips = greedy_trips(p, c).ok_or(TourError::NoFeasibleTour {
        solver: "nearest neighbour",
    })?;
    let total = evaluate(p, c, &trips).map_err(|_| TourError::NoFeasibleTour {
        solver: "nearest neighbour",
    })?;
    Ok(Tour { trips, total })
}

/// The greedy trips, `None` when a trip cannot start (no remaining ball reachable from its
/// start). Each pass of the loop picks a ball or closes a non-empty trip: at most
/// `2 * balls` passes.
pub(crate) fn greedy_trips(p: &TourProblem, c: &CostMatrix) -> Option<Vec<Vec<usize>>> {
    let mut left: Vec<usize> = (0..p.balls()).collect();
    let mut trips: Vec<Vec<usize>> = Vec::with_capacity(p.min_trips());
    let mut trip: Vec<usize> = Vec::with_capacity(p.capacity().min(p.balls()));
    let mut at = HOME;
    while !left.is_empty() {
        let next = if trip.len() < p.capacity() {
            left.iter()
                .enumerate()
                .map(|(k, &b)| (k, c.at(at, ball_index(b))))
                .filter(|(_, cost)| cost.is_finite())
                .min_by(|x, y| x.1.total_cmp(&y.1))
        } else {
            None
        };
        match next {
            Some((k, _)) => {
                let b = left.remove(k);
                trip.push(b);
                at = ball_index(b);
            }
            None if trip.is_empty() => return None,
            None => {
                trips.push(std::mem::take(&mut trip));
                at = BASKET;
            }
        }
    }
    if !trip.is_empty() {
        trips.push(trip);
    }
    Some(trips)
}
