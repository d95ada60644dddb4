//! The exact order: Held-Karp over every ball subset that fits in one trip, then a
//! set-partition dynamic programme over the subsets.

use crate::model::{BASKET, HOME, ball_index, check_solvable};
use crate::{CostMatrix, Tour, TourError, TourProblem, evaluate};

/// Largest number of balls [`exact`] accepts: its tables hold `2^n * n` path costs from each of
/// the two starts (2 x 16 MB at 16) and its partition step visits `3^n` subset pairs
/// (43 M at 16, about a quarter of a second; see docs/BENCHMARKS.md).
pub const EXACT_MAX_BALLS: usize = 16;

/// "No predecessor" in the Held-Karp back-pointers.
const NO_PRED: u8 = u8::MAX;

/// The minimum-time tour, exact for asymmetric costs and `+inf` legs.
///
/// For every subset `S` of at most `capacity` balls, Held-Karp gives the cheapest path
/// basket -> `S` -> basket and home -> `S` -> basket; then `g(S)`, the cheapest way to serve
/// `S` by basket trips, is the minimum over the trip `T` holding the lowest ball of `S` of
/// `trip(T) + g(S \ T)` (trips from the basket commute, so fixing one ball loses nothing); the
/// tour is the best home trip `T` plus `g(all \ T)` plus basket -> home. Ties go to the first
/// candidate in a fixed order, so the result is deterministic.
///
/// # Errors
/// [`TourError::TooManyBalls`] above [`EXACT_MAX_BALLS`]; the errors of an unsolvable problem
/// as for [`crate::nearest_neighbour`]; [`TourError::NoFeasibleTour`] when every tour has a
/// `+inf` leg.
pub fn exact(p: &TourProblem, c: &CostMatrix) -> Result<Tour, TourError> {
    let n = p.balls();
    if n > EXACT_MAX_BALLS {
        return Err(TourError::TooManyBalls {
            balls: n,
            limit: EXACT_MAX_BALLS,
        });
    }
    check_solvable(p, c)?;
    if n == 0 {
        return Ok(Tour {
            trips: Vec::new(),
            total: 0.0,
        });
    }
    let cap = p.capacity().min(n);
    let all: Vec<usize> = (0..n).collect();
    let from_basket = Paths::new(c, &all, cap, BASKET);
    let from_home = Paths::new(c, &all, cap, HOME);
    // Trip costs with their dwell (+inf above the capacity), once per subset.
    let trips_from = |paths: &Paths<'_>| -> Vec<f64> {
        (0..1usize << n)
            .map(|s| {
                if s == 0 || s.count_ones() as usize > cap {
                    f64::INFINITY
                } else {
                    paths.trip(s) + p.dwell() * f64::from(s.count_ones() + 1)
                }
            })
            .collect()
    };
    let (trip_basket, trip_home) = (trips_from(&from_basket), trips_from(&from_home));

    let full = (1usize << n) - 1;
    // g[S]: cheapest basket trips serving S; choice[S]: the trip holding S's lowest ball.
    let mut g = vec![f64::INFINITY; 1 << n];
    let mut choice = vec![0usize; 1 << n];
    g[0] = 0.0;
    for s in 1..=full {
        let low = s & s.wrapping_neg();
        let rest = s ^ low;
        // The trip holding `low` takes up to cap - 1 more balls of `rest`.
        for_each_subset(rest, cap - 1, |sub| {
            let t = sub | low;
            let cand = trip_basket[t] + g[s ^ t];
            if cand < g[s] {
                g[s] = cand;
                choice[s] = t;
            }
        });
    }
    let mut best = (f64::INFINITY, 0usize);
    for t in 1..=full {
        let cand = trip_home[t] + g[full ^ t];
        if cand < best.0 {
            best = (cand, t);
        }
    }
    if best.0.is_infinite() {
        return Err(TourError::NoFeasibleTour { solver: "exact" });
    }
    let mut trips = vec![from_home.order(best.1)];
    let mut s = full ^ best.1;
    // Each step removes a non-empty trip from s: at most n steps.
    while s != 0 {
        let t = choice[s];
        trips.push(from_basket.order(t));
        s ^= t;
    }
    let total = evaluate(p, c, &trips)?;
    Ok(Tour { trips, total })
}

/// Calls `f` on every subset of `set` with at most `max` elements (the empty one first), in
/// a fixed order: every submask when `max` covers `set` (2^|set| calls), else by size with
/// Gosper's hack over the positions of `set`'s bits (sum of C(|set|, k) for k <= max calls).
fn for_each_subset(set: usize, max: usize, mut f: impl FnMut(usize)) {
    let m = set.count_ones() as usize;
    if max >= m {
        let mut sub = set;
        loop {
            f(sub);
            if sub == 0 {
                return;
            }
            sub = (sub - 1) & set;
        }
    }
    let mut bits = [0usize; EXACT_MAX_BALLS];
    let mut rest = set;
    for slot in bits.iter_mut().take(m) {
        *slot = rest & rest.wrapping_neg();
        rest ^= *slot;
    }
    f(0);
    for k in 1..=max {
        // The k-subsets of m positions in increasing order: C(m, k) steps.
        let mut x: usize = (1 << k) - 1;
        while x < (1 << m) {
            let mut mask = 0;
            let mut y = x;
            while y != 0 {
                mask |= bits[y.trailing_zeros() as usize];
                y &= y - 1;
            }
            f(mask);
            let low = x & x.wrapping_neg();
            let ripple = x + low;
            x = (((ripple ^ x) >> 2) / low) | ripple;
        }
    }
}

/// The cheapest visiting order of `trip` from `start` (a dense index) back to the basket,
/// by Held-Karp over its balls, with its cost (legs and dwell, `+inf` if none is possible).
/// For trips of at most [`crate::search::TRIP_EXACT_MAX`] balls (`2^len * len^2` steps).
pub(crate) fn best_trip_order(
    p: &TourProblem,
    c: &CostMatrix,
    start: usize,
    trip: &[usize],
) -> (f64, Vec<usize>) {
    let paths = Paths::new(c, trip, trip.len(), start);
    let full = (1usize << trip.len()) - 1;
    // Cast: a trip holds <= EXACT_MAX_BALLS balls, exact in f64.
    let dwell = p.dwell() * (trip.len() + 1) as f64;
    (paths.trip(full) + dwell, paths.order(full))
}

/// Held-Karp from one start over the subsets of at most `cap` of the balls `balls` (local bit
/// `j` of a subset is ball `balls[j]`).
struct Paths<'a> {
    c: &'a CostMatrix,
    balls: &'a [usize],
    /// `cost[S * n + j]`: cheapest path start -> every ball of S -> ending at local ball j in S.
    cost: Vec<f64>,
    /// The local ball before j on that path, [`NO_PRED`] when j is the first.
    pred: Vec<u8>,
}

impl<'a> Paths<'a> {
    fn new(c: &'a CostMatrix, balls: &'a [usize], cap: usize, start: usize) -> Self {
        let n = balls.len();
        let at = |i: usize, j: usize| c.at(ball_index(balls[i]), ball_index(balls[j]));
        let mut cost = vec![f64::INFINITY; (1 << n) * n];
        let mut pred = vec![NO_PRED; (1 << n) * n];
        for s in 1usize..(1 << n) {
            if s.count_ones() as usize > cap {
                continue;
            }
            for j in 0..n {
                if s & (1 << j) == 0 {
                    continue;
                }
                let prev = s ^ (1 << j);
                if prev == 0 {
                    cost[s * n + j] = c.at(start, ball_index(balls[j]));
                    continue;
                }
                let mut best = (f64::INFINITY, NO_PRED);
                for i in 0..n {
                    if prev & (1 << i) != 0 {
                        let cand = cost[prev * n + i] + at(i, j);
                        if cand < best.0 {
                            // Cast: i < n <= EXACT_MAX_BALLS < u8::MAX.
                            best = (cand, i as u8);
                        }
                    }
                }
                cost[s * n + j] = best.0;
                pred[s * n + j] = best.1;
            }
        }
        Self {
            c,
            balls,
            cost,
            pred,
        }
    }

    /// The last local ball of the cheapest trip over `s` (back to the basket included) and its
    /// cost.
    fn best_end(&self, s: usize) -> (f64, usize) {
        let n = self.balls.len();
        let mut best = (f64::INFINITY, 0);
        for j in 0..n {
            if s & (1 << j) != 0 {
                let cand = self.cost[s * n + j] + self.c.at(ball_index(self.balls[j]), BASKET);
                if cand < best.0 {
                    best = (cand, j);
                }
            }
        }
        best
    }

    /// The cheapest trip's legs over `s` (back to the basket included), `+inf` if none.
    fn trip(&self, s: usize) -> f64 {
        self.best_end(s).0
    }

    /// The balls of the cheapest trip over `s` in visiting order.
    fn order(&self, s: usize) -> Vec<usize> {
        let n = self.balls.len();
        let (_, mut j) = self.best_end(s);
        let mut set = s;
        let mut order = Vec::with_capacity(s.count_ones() as usize);
        // Each step removes one ball from set: at most n steps.
        while set != 0 {
            order.push(self.balls[j]);
            let prev = self.pred[set * n + j];
            set ^= 1 << j;
            if prev == NO_PRED {
                break;
            }
            j = usize::from(prev);
        }
        order.reverse();
        order
    }
}

#[cfg(test)]
mod tests {
    use super::for_each_subset;

    /// Every subset of at most `max` elements exactly once, checked against a filter over all
    /// masks.
    #[test]
    fn for_each_subset_visits_each_small_subset_once() {
        for set in [
            0usize,
            0b1,
            0b1011_0110,
            0b1111_1111_1111,
            0b1000_0000_0001_0101,
        ] {
            for max in 0..=13 {
                let mut seen = Vec::new();
                for_each_subset(set, max, |s| seen.push(s));
                let mut expected: Vec<usize> = (0..=set)
                    .filter(|&s| s & !set == 0 && s.count_ones() as usize <= max)
                    .collect();
                seen.sort_unstable();
                expected.sort_unstable();
                assert_eq!(seen, expected, "set {set:b} max {max}");
            }
        }
    }
}
