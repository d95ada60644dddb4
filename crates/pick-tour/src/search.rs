//! Seeded local search for fields beyond the exact solver: a savings or nearest-neighbour
//! start, then moves inside and between trips, with perturbation restarts.

use std::cell::RefCell;
use std::collections::{BTreeSet, HashMap};

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::exact::best_trip_order;
use crate::model::{BASKET, HOME, ball_index, check_solvable, trip_cost};
use crate::nearest::greedy_trips;
use crate::{CostMatrix, Tour, TourError, TourProblem, evaluate};

/// Largest [`SearchOptions::with_restarts`].
pub const MAX_RESTARTS: usize = 100_000;
/// Largest [`SearchOptions::with_max_passes`].
pub const MAX_PASSES: usize = 10_000;
/// Largest [`SearchOptions::with_kick`].
pub const MAX_KICK: usize = 1_000;
/// Longest trip the local search orders exactly (Held-Karp, `2^len * len^2` steps); longer
/// trips are ordered by 2-opt and or-opt.
pub const TRIP_EXACT_MAX: usize = 8;
/// Most short-trip orders the local search keeps (cleared when full: bounds its memory).
pub const MAX_CACHED_TRIPS: usize = 1 << 20;
/// How many nearest balls of each ball the local search pairs it with (savings joins and
/// the trips the moves between trips try); with at most `NEIGHBOURS + 1` balls every pair is
/// tried.
pub const NEIGHBOURS: usize = 16;
/// Longest run of consecutive balls an or-opt move carries inside a trip.
pub const OR_OPT_MAX_SEGMENT: usize = 3;
/// A move is taken only if it lowers the time by more than this fraction of it (at least
/// this many seconds): round-off never counts as progress, so a pass cannot cycle.
pub const IMPROVEMENT_TOLERANCE: f64 = 1e-12;

/// How hard [`local_search`] works; [`SearchOptions::default`] is what [`crate::solve`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SearchOptions {
    restarts: usize,
    max_passes: usize,
    kick: usize,
}

impl Default for SearchOptions {
    /// 200 perturbation restarts, at most 100 improving passes each, kicks of 3 random moves.
    fn default() -> Self {
        Self {
            restarts: 200,
            max_passes: 100,
            kick: 3,
        }
    }
}

impl SearchOptions {
    /// Perturbation restarts after the first descent (0: one descent from the start only).
    ///
    /// # Errors
    /// [`TourError::InvalidOption`] above [`MAX_RESTARTS`].
    pub fn with_restarts(self, restarts: usize) -> Result<Self, TourError> {
        check_option("restarts", restarts, 0, MAX_RESTARTS, "in [0, 100000]")?;
        Ok(Self { restarts, ..self })
    }

    /// Bound on the improving passes of one descent (each pass tries every move once).
    ///
    /// # Errors
    /// [`TourError::InvalidOption`] for 0 or above [`MAX_PASSES`].
    pub fn with_max_passes(self, max_passes: usize) -> Result<Self, TourError> {
        check_option("max_passes", max_passes, 1, MAX_PASSES, "in [1, 10000]")?;
        Ok(Self { max_passes, ..self })
    }

    /// Random relocations and swaps applied to the best tour before each restart's descent.
    ///
    /// # Errors
    /// [`TourError::InvalidOption`] for 0 or above [`MAX_KICK`].
    pub fn with_kick(self, kick: usize) -> Result<Self, TourError> {
        check_option("kick", kick, 1, MAX_KICK, "in [1, 1000]")?;
        Ok(Self { kick, ..self })
    }

    /// Perturbation restarts.
    #[must_use]
    pub const fn restarts(&self) -> usize {
        self.restarts
    }

    /// Bound on the improving passes of one descent.
    #[must_use]
    pub const fn max_passes(&self) -> usize {
        self.max_passes
    }

    /// Random moves per perturbation.
    #[must_use]
    pub const fn kick(&self) -> usize {
        self.kick
    }
}

fn check_option(
    field: &'static str,
    value: usize,
    min: usize,
    max: usize,
    requirement: &'static str,
) -> Result<(), TourError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(TourError::InvalidOption {
            field,
            value,
            requirement,
        })
    }
}

/// A good tour by iterated local search, deterministic for a seed.
///
/// Starts from the better of the Clarke-Wright savings tour (asymmetric: joining the route
/// ending at `i` to the route starting at `j` saves `c(i, basket) + c(basket, j) - c(i, j)`)
/// and the nearest-neighbour tour, so it is never worse than [`crate::nearest_neighbour`]. A
/// descent applies improving moves until none is left (at most `max_passes` passes): inside a
/// trip 2-opt (reverse a run) and or-opt (move a run of up to [`OR_OPT_MAX_SEGMENT`] balls);
/// between trips relocate a ball, swap two balls, exchange tails (2-opt*), merge two trips,
/// split one, and choose which trip starts from home. Each restart kicks the best tour with
/// `kick` random relocations or swaps (ChaCha8 seeded with `seed`) and descends again; the best
/// tour seen is returned.
///
/// # Errors
/// The errors of an unsolvable problem as for [`crate::nearest_neighbour`];
/// [`TourError::NoFeasibleTour`] when no start of finite cost is found.
pub fn local_search(
    p: &TourProblem,
    c: &CostMatrix,
    seed: u64,
    opts: &SearchOptions,
) -> Result<Tour, TourError> {
    check_solvable(p, c)?;
    if p.balls() == 0 {
        return Ok(Tour {
            trips: Vec::new(),
            total: 0.0,
        });
    }
    let shared = Shared::new(c, p.balls());
    let mut starts = vec![savings_trips(p, c, &shared.near)];
    starts.extend(greedy_trips(p, c));
    let mut best: Option<Routes> = None;
    for trips in starts {
        let mut routes = Routes::new(p, c, &shared, trips);
        routes.descend(opts.max_passes);
        if best
            .as_ref()
            .is_none_or(|b| improves(routes.total(), b.total()))
        {
            best = Some(routes);
        }
    }
    let Some(mut best) = best.filter(|b| b.total().is_finite()) else {
        return Err(TourError::NoFeasibleTour {
            solver: "local search",
        });
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..opts.restarts {
        let mut routes = best.clone();
        routes.kick(&mut rng, opts.kick);
        routes.descend(opts.max_passes);
        if improves(routes.total(), best.total()) {
            best = routes;
        }
    }
    let total = evaluate(p, c, &best.trips)?;
    Ok(Tour {
        trips: best.trips,
        total,
    })
}

/// `new` is a real improvement on `old` (any finite value improves on `+inf`).
fn improves(new: f64, old: f64) -> bool {
    if old.is_infinite() {
        new.is_finite()
    } else {
        new < old - IMPROVEMENT_TOLERANCE * old.max(1.0)
    }
}

/// A uniform index below `n > 0` (multiply-shift: deterministic on every platform).
fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    // Casts: the product of a u64 and n < 2^64 shifted by 64 is < n, which fits usize.
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// The [`NEIGHBOURS`] balls nearest each ball (by the round trip `c(i, j) + c(j, i)`, then
/// by index): the only joins the savings start considers and, through the trips holding them,
/// the only trip pairs the moves between trips try.
fn neighbours(c: &CostMatrix, balls: usize) -> Vec<Vec<usize>> {
    (0..balls)
        .map(|i| {
            let round =
                |j: usize| c.at(ball_index(i), ball_index(j)) + c.at(ball_index(j), ball_index(i));
            let mut others: Vec<usize> = (0..balls).filter(|&j| j != i).collect();
            others.sort_by(|&x, &y| round(x).total_cmp(&round(y)).then(x.cmp(&y)));
            others.truncate(NEIGHBOURS);
            others
        })
        .collect()
}

/// Clarke-Wright savings for asymmetric costs: one round trip per ball, then joins (to one of
/// the ball's [`NEIGHBOURS`]) by decreasing saving while the capacity allows; the route
/// cheapest to start from home (against from the basket) becomes trip 0. A join that removes a `+inf` leg ranks first.
fn savings_trips(p: &TourProblem, c: &CostMatrix, near: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let n = p.balls();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, near_i) in near.iter().enumerate() {
        for &j in near_i {
            let link = c.at(ball_index(i), ball_index(j));
            if link.is_infinite() {
                continue;
            }
            let (out, back) = (c.at(ball_index(i), BASKET), c.at(BASKET, ball_index(j)));
            let saving = if out.is_finite() && back.is_finite() {
                out + back - link
            } else {
                f64::INFINITY
            };
            if saving > 0.0 {
                pairs.push((saving, i, j));
            }
        }
    }
    pairs.sort_by(|x, y| y.0.total_cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    // route_of[b]: the route holding ball b; routes[r]: its balls in order (empty once joined).
    let mut route_of: Vec<usize> = (0..n).collect();
    let mut routes: Vec<Vec<usize>> = (0..n).map(|b| vec![b]).collect();
    for (_, i, j) in pairs {
        let (ri, rj) = (route_of[i], route_of[j]);
        if ri == rj
            || routes[ri].last() != Some(&i)
            || routes[rj].first() != Some(&j)
            || routes[ri].len() + routes[rj].len() > p.capacity()
        {
            continue;
        }
        let tail = std::mem::take(&mut routes[rj]);
        for &b in &tail {
            route_of[b] = ri;
        }
        routes[ri].extend(tail);
    }
    let mut trips: Vec<Vec<usize>> = routes.into_iter().filter(|r| !r.is_empty()).collect();
    let gain = |t: &[usize]| trip_cost(p, c, HOME, t) - trip_cost(p, c, BASKET, t);
    let first = (0..trips.len())
        .filter(|&k| trip_cost(p, c, HOME, &trips[k]).is_finite())
        .min_by(|&a, &b| gain(&trips[a]).total_cmp(&gain(&trips[b])))
        .unwrap_or(0);
    trips.swap(0, first);
    trips
}

/// A short trip's start and sorted balls: `[start, ball + 1, ..., 0, ...]`.
type TripKey = [u16; TRIP_EXACT_MAX + 1];

/// Best orders (cost, balls padded to [`TRIP_EXACT_MAX`]) of the short trips seen so far.
type TripCache = RefCell<HashMap<TripKey, (f64, [u16; TRIP_EXACT_MAX]), BuildTripHasher>>;

/// The cache key of a trip of at most [`TRIP_EXACT_MAX`] `sorted` balls from `start`.
fn trip_key(start: usize, sorted: &[usize]) -> TripKey {
    let mut key = [0u16; TRIP_EXACT_MAX + 1];
    // Casts: start is HOME or BASKET; balls < MAX_BALLS < u16::MAX.
    key[0] = start as u16;
    for (slot, &b) in key[1..].iter_mut().zip(sorted) {
        *slot = b as u16 + 1;
    }
    key
}

/// A multiply-rotate hasher for the small integer keys of the trip cache (the standard
/// SipHash dominated the search's time); only speed depends on it, never a result.
#[derive(Default, Clone, Copy)]
struct TripHasher(u64);

/// Odd multiplier of the trip hasher (from FxHash).
const TRIP_HASH_MULTIPLIER: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl std::hash::Hasher for TripHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.0 = (self.0.rotate_left(5) ^ u64::from_le_bytes(word))
                .wrapping_mul(TRIP_HASH_MULTIPLIER);
        }
    }
}

/// Builds [`TripHasher`]s.
type BuildTripHasher = std::hash::BuildHasherDefault<TripHasher>;

/// What every copy of one search shares.
struct Shared {
    /// Best orders of the short trips seen so far.
    cache: TripCache,
    /// Each ball's nearest balls ([`neighbours`]).
    near: Vec<Vec<usize>>,
}

impl Shared {
    fn new(c: &CostMatrix, balls: usize) -> Self {
        Self {
            cache: TripCache::default(),
            near: neighbours(c, balls),
        }
    }
}

/// A tour under search: trips (trip 0 from home) and each trip's cost. Every trip is kept in
/// its best order found ([`Routes::optimise`]), so the moves between trips change which balls a
/// trip holds and the order follows.
#[derive(Clone)]
struct Routes<'a> {
    p: &'a TourProblem,
    c: &'a CostMatrix,
    /// The trip cache and the neighbour lists, shared by every copy of the search.
    shared: &'a Shared,
    trips: Vec<Vec<usize>>,
    costs: Vec<f64>,
    /// Trips changed since their moves were last tried (don't-look bits): a sweep tries only
    /// the pairs with at least one dirty trip.
    dirty: Vec<bool>,
}

impl<'a> Routes<'a> {
    fn new(
        p: &'a TourProblem,
        c: &'a CostMatrix,
        shared: &'a Shared,
        trips: Vec<Vec<usize>>,
    ) -> Self {
        let mut routes = Self {
            p,
            c,
            shared,
            trips,
            costs: Vec::new(),
            dirty: Vec::new(),
        };
        routes.reorder_all();
        routes
    }

    /// Puts every trip in its best order and recomputes the costs.
    fn reorder_all(&mut self) {
        let trips = std::mem::take(&mut self.trips);
        let (costs, trips) = trips
            .into_iter()
            .enumerate()
            .map(|(k, t)| self.arrange(k, t))
            .unzip();
        self.costs = costs;
        self.trips = trips;
        self.dirty = vec![true; self.trips.len()];
    }

    /// The trips' total (basket -> home is the same for every tour and left out).
    fn total(&self) -> f64 {
        self.costs.iter().sum()
    }

    /// The start of a trip at position `k`: home for trip 0, else the basket.
    const fn start(k: usize) -> usize {
        if k == 0 { HOME } else { BASKET }
    }

    /// The cost of `trip` as ordered, placed at position `k`.
    fn cost_as(&self, k: usize, trip: &[usize]) -> f64 {
        trip_cost(self.p, self.c, Self::start(k), trip)
    }

    /// `trip` at position `k` ordered as well as the search orders a trip it keeps: exact up
    /// to [`TRIP_EXACT_MAX`] balls ([`Routes::optimise`]), else 2-opt and or-opt from the
    /// given order.
    fn arrange(&self, k: usize, trip: Vec<usize>) -> (f64, Vec<usize>) {
        let (cost, trip) = self.optimise(k, trip);
        self.settle(k, cost, trip)
    }

    /// A trip the search has just accepted at position `k` with `cost`: a long one (over
    /// [`TRIP_EXACT_MAX`] balls) is improved by 2-opt and or-opt, a short one is already in
    /// its best order.
    fn settle(&self, k: usize, cost: f64, trip: Vec<usize>) -> (f64, Vec<usize>) {
        if trip.len() > TRIP_EXACT_MAX {
            self.two_opt_or_opt(k, trip)
        } else {
            (cost, trip)
        }
    }

    /// A candidate trip at position `k` and its cost: in its best order (Held-Karp, cached)
    /// up to [`TRIP_EXACT_MAX`] balls; a longer one as given (it is improved by
    /// [`Routes::settle`] only once a move is accepted: 2-opt on every candidate of every
    /// move would cost `len^3` each). An empty trip costs nothing.
    fn optimise(&self, k: usize, trip: Vec<usize>) -> (f64, Vec<usize>) {
        if trip.is_empty() {
            return (0.0, trip);
        }
        if trip.len() <= TRIP_EXACT_MAX {
            // The key: the start, then the balls sorted (the order found does not depend on
            // the order given, so a cached answer is the answer).
            let set = sorted(&trip);
            let key = trip_key(Self::start(k), &set);
            let mut cache = self.shared.cache.borrow_mut();
            if let Some(&(cost, order)) = cache.get(&key) {
                return (
                    cost,
                    order[..trip.len()]
                        .iter()
                        .map(|&b| usize::from(b))
                        .collect(),
                );
            }
            let (cost, order) = best_trip_order(self.p, self.c, Self::start(k), &set);
            // +inf for every order: keep the given one (its cost is +inf as well).
            let order = if cost.is_finite() { order } else { trip };
            if cache.len() >= MAX_CACHED_TRIPS {
                cache.clear();
            }
            let mut packed = [0u16; TRIP_EXACT_MAX];
            for (slot, &b) in packed.iter_mut().zip(&order) {
                // Cast: balls < MAX_BALLS < u16::MAX.
                *slot = b as u16;
            }
            cache.insert(key, (cost, packed));
            return (cost, order);
        }
        (self.cost_as(k, &trip), trip)
    }

    /// A bound below the cost [`Routes::optimise`] gives `trip` at position `k`: the
    /// [`Routes::lower_bound`] of a short trip, the exact cost of a long one as ordered (O(len),
    /// cheaper than the bound's O(len^2)).
    fn quick_bound(&self, k: usize, trip: &[usize]) -> f64 {
        if trip.len() > TRIP_EXACT_MAX {
            self.cost_as(k, trip)
        } else {
            self.lower_bound(k, trip)
        }
    }

    /// A lower bound on the cost of `trip` at position `k` in any order, the largest of
    /// three. A trip's legs are one from the start, one to the basket and `len - 1` between
    /// its balls. (1) Every ball is entered from the start or another ball of the trip, and
    /// one ball flies to the basket. (2) Every ball leaves to another ball or the basket, and
    /// the start flies to one ball. (3) The cheapest leg from the start, the cheapest to the
    /// basket, and the `len - 1` smallest of the balls' cheapest in-legs from other balls (or
    /// of their out-legs to other balls). Each leg costs at least its cheapest choice (`len^2`
    /// steps, against Held-Karp's `2^len len^2`: many candidate moves are refused here).
    /// Empty: 0.
    fn lower_bound(&self, k: usize, trip: &[usize]) -> f64 {
        if trip.is_empty() {
            return 0.0;
        }
        let start = Self::start(k);
        let (mut from_start, mut to_basket) = (f64::INFINITY, f64::INFINITY);
        let (mut into, mut out) = (Smallest::default(), Smallest::default());
        let (mut into_or_start, mut out_or_basket) = (0.0, 0.0);
        for &b in trip {
            let bi = ball_index(b);
            let others = || {
                trip.iter()
                    .filter(move |&&x| x != b)
                    .map(|&x| ball_index(x))
            };
            let (b_start, b_basket) = (self.c.at(start, bi), self.c.at(bi, BASKET));
            let b_into = others()
                .map(|x| self.c.at(x, bi))
                .fold(f64::INFINITY, f64::min);
            let b_out = others()
                .map(|x| self.c.at(bi, x))
                .fold(f64::INFINITY, f64::min);
            into.add(b_into);
            out.add(b_out);
            into_or_start += b_into.min(b_start);
            out_or_basket += b_out.min(b_basket);
            from_start = from_start.min(b_start);
            to_basket = to_basket.min(b_basket);
        }
        let ends = from_start + to_basket;
        let bound = (into_or_start + to_basket)
            .max(out_or_basket + from_start)
            .max(ends + into.all_but_largest())
            .max(ends + out.all_but_largest());
        // Cast: trip lengths are <= MAX_BALLS, exact in f64.
        bound + self.p.dwell() * (trip.len() + 1) as f64
    }

    /// 2-opt and or-opt on a long trip at position `k`, first improvement, until neither
    /// improves. Each candidate is priced in O(1) from prefix sums of the path's legs forwards
    /// and backwards (a reversed run flies its legs the other way: costs are asymmetric), or in
    /// O(len) when a `+inf` leg makes the difference undefined (or the trip itself costs
    /// `+inf`, where every difference is lost); an accepted move is re-priced
    /// from scratch. Every accepted move lowers the cost by more than the tolerance, and the
    /// rounds are bounded by `len^3`.
    fn two_opt_or_opt(&self, k: usize, mut trip: Vec<usize>) -> (f64, Vec<usize>) {
        let len = trip.len();
        let mut cost = self.cost_as(k, &trip);
        let c = |i: usize, j: usize| self.c.at(i, j);
        for _ in 0..len * len * len {
            // The path P: start, the balls, the basket; F and R: prefix sums of its legs
            // flown forwards and backwards.
            let path: Vec<usize> = std::iter::once(Self::start(k))
                .chain(trip.iter().map(|&b| ball_index(b)))
                .chain(std::iter::once(BASKET))
                .collect();
            let (mut fwd, mut bwd) = (vec![0.0; path.len()], vec![0.0; path.len()]);
            for m in 1..path.len() {
                fwd[m] = fwd[m - 1] + c(path[m - 1], path[m]);
                bwd[m] = bwd[m - 1] + c(path[m], path[m - 1]);
            }
            let priced = |delta: f64, t: &dyn Fn() -> Vec<usize>| {
                if delta.is_nan() || cost.is_infinite() {
                    self.cost_as(k, &t())
                } else {
                    cost + delta
                }
            };
            let mut accepted: Option<Vec<usize>> = None;
            'search: for i in 0..len {
                let x = i + 1;
                for j in i + 1..len {
                    // Reverse trip[i..=j] = path[x..=y].
                    let y = j + 1;
                    let delta = c(path[x - 1], path[y]) + c(path[x], path[y + 1])
                        - c(path[x - 1], path[x])
                        - c(path[y], path[y + 1])
                        + (bwd[y] - bwd[x])
                        - (fwd[y] - fwd[x]);
                    let reversed = || {
                        let mut t = trip.clone();
                        t[i..=j].reverse();
                        t
                    };
                    if improves(priced(delta, &reversed), cost) {
                        accepted = Some(reversed());
                        break 'search;
                    }
                }
                for seg in 1..=OR_OPT_MAX_SEGMENT.min(len - i) {
                    // Move trip[i..i + seg] = path[x..=y] to position `to` of the rest.
                    let y = i + seg;
                    let removed = c(path[x - 1], path[y + 1])
                        - c(path[x - 1], path[x])
                        - c(path[y], path[y + 1]);
                    for to in (0..=len - seg).filter(|&to| to != i) {
                        let (u, v) = if to < i {
                            (path[to], path[to + 1])
                        } else {
                            (path[to + seg], path[to + seg + 1])
                        };
                        let delta = removed + c(u, path[x]) + c(path[y], v) - c(u, v);
                        let moved = || {
                            let mut t = trip.clone();
                            let run: Vec<usize> = t.drain(i..i + seg).collect();
                            t.splice(to..to, run);
                            t
                        };
                        if improves(priced(delta, &moved), cost) {
                            accepted = Some(moved());
                            break 'search;
                        }
                    }
                }
            }
            let Some(t) = accepted else { break };
            let exact = self.cost_as(k, &t);
            if !improves(exact, cost) {
                // The O(1) price was off by round-off: stop rather than cycle.
                break;
            }
            (cost, trip) = (exact, t);
        }
        (cost, trip)
    }

    /// Improving sweeps until none improves or `max_passes` is reached.
    fn descend(&mut self, max_passes: usize) {
        for _ in 0..max_passes {
            if !(self.between() | self.promote()) {
                break;
            }
        }
    }

    /// Replaces trips `a` and `b` (`a != b`) by the best orders of `ta` and `tb` if that is
    /// cheaper; an emptied trip is removed (never trip 0: callers keep it non-empty).
    fn try_pair(&mut self, a: usize, b: usize, ta: Vec<usize>, tb: Vec<usize>) -> bool {
        let old = self.costs[a] + self.costs[b];
        if !improves(self.quick_bound(a, &ta) + self.quick_bound(b, &tb), old) {
            return false;
        }
        let (ca, ta) = self.optimise(a, ta);
        if ca.is_infinite() && self.costs[a].is_finite() {
            return false;
        }
        let (cb, tb) = self.optimise(b, tb);
        if !improves(ca + cb, old) {
            return false;
        }
        let ((ca, ta), (cb, tb)) = (self.settle(a, ca, ta), self.settle(b, cb, tb));
        self.trips[a] = ta;
        self.trips[b] = tb;
        self.costs[a] = ca;
        self.costs[b] = cb;
        self.dirty[a] = true;
        self.dirty[b] = true;
        self.drop_empty();
        true
    }

    /// Removes empty trips other than trip 0 (kept non-empty by every move).
    fn drop_empty(&mut self) {
        let mut k = 1;
        while k < self.trips.len() {
            if self.trips[k].is_empty() {
                self.trips.remove(k);
                self.costs.remove(k);
                self.dirty.remove(k);
            } else {
                k += 1;
            }
        }
    }

    /// One sweep of relocate, swap, 2-opt*, merge and split between trips, first improvement
    /// per pair; pairs of two clean trips are skipped, and a trip is clean once its pairs have
    /// been tried without a change to it.
    fn between(&mut self) -> bool {
        let cap = self.p.capacity();
        let mut any = false;
        let mut a = 0;
        while a < self.trips.len() {
            // An earlier move may have renumbered the trips: the list is then only a set of
            // candidate pairs, each still a valid move.
            for b in self.near_trips(a) {
                let (len, a_ok) = (self.trips.len(), a < self.trips.len());
                if a_ok && b < len && a != b && (self.dirty[a] || self.dirty[b]) {
                    any |= self.relocate(a, b, cap) || self.swap(a, b) || self.tails(a, b, cap);
                    if a < b && b < self.trips.len() {
                        any |= self.merge(a, b, cap);
                    }
                }
            }
            if a < self.trips.len() && self.dirty[a] && !self.split(a) {
                self.dirty[a] = false;
            } else if a < self.trips.len() && self.dirty[a] {
                any = true;
            }
            a += 1;
        }
        any
    }

    /// The other trips holding a neighbour of a ball of trip `a`, in increasing order.
    fn near_trips(&self, a: usize) -> Vec<usize> {
        let mut trip_of = vec![0; self.p.balls()];
        for (k, trip) in self.trips.iter().enumerate() {
            for &b in trip {
                trip_of[b] = k;
            }
        }
        let mut near: Vec<usize> = self.trips[a]
            .iter()
            .flat_map(|&x| self.shared.near[x].iter().map(|&y| trip_of[y]))
            .filter(|&k| k != a)
            .collect();
        near.sort_unstable();
        near.dedup();
        near
    }

    /// Moves one ball of trip `a` into trip `b` (at its cheapest insertion point; the order is
    /// then optimised).
    fn relocate(&mut self, a: usize, b: usize, cap: usize) -> bool {
        if self.trips[b].len() >= cap || (a == 0 && self.trips[0].len() == 1) {
            return false;
        }
        for i in 0..self.trips[a].len() {
            let mut ta = self.trips[a].clone();
            let ball = ta.remove(i);
            let mut tb = self.trips[b].clone();
            tb.insert(self.cheapest_insertion(b, ball), ball);
            if self.try_pair(a, b, ta, tb) {
                return true;
            }
        }
        false
    }

    /// Where inserting `ball` into trip `b` adds the least: each position priced in O(1) as
    /// `c(u, ball) + c(ball, v) - c(u, v)` (the first on a tie; `+inf` legs price as `+inf`).
    fn cheapest_insertion(&self, b: usize, ball: usize) -> usize {
        let path: Vec<usize> = std::iter::once(Self::start(b))
            .chain(self.trips[b].iter().map(|&x| ball_index(x)))
            .chain(std::iter::once(BASKET))
            .collect();
        let bi = ball_index(ball);
        let price = |to: usize| {
            let (u, v) = (path[to], path[to + 1]);
            let old = self.c.at(u, v);
            let new = self.c.at(u, bi) + self.c.at(bi, v);
            if new.is_infinite() {
                f64::INFINITY
            } else if old.is_infinite() {
                f64::NEG_INFINITY
            } else {
                new - old
            }
        };
        (0..path.len() - 1)
            .min_by(|&x, &y| price(x).total_cmp(&price(y)).then(x.cmp(&y)))
            .unwrap_or(0)
    }

    /// Swaps one ball of trip `a` with one of trip `b`.
    fn swap(&mut self, a: usize, b: usize) -> bool {
        for i in 0..self.trips[a].len() {
            for j in 0..self.trips[b].len() {
                let (mut ta, mut tb) = (self.trips[a].clone(), self.trips[b].clone());
                std::mem::swap(&mut ta[i], &mut tb[j]);
                if self.try_pair(a, b, ta, tb) {
                    return true;
                }
            }
        }
        false
    }

    /// 2-opt*: trip `a` keeps its head up to `i` and takes `b`'s tail from `j`, and back.
    fn tails(&mut self, a: usize, b: usize, cap: usize) -> bool {
        let (la, lb) = (self.trips[a].len(), self.trips[b].len());
        for i in 1..=la {
            for j in 0..lb {
                if i + (lb - j) > cap || j + (la - i) > cap || (b == 0 && j == 0) {
                    continue;
                }
                let ta: Vec<usize> = self.trips[a][..i]
                    .iter()
                    .chain(&self.trips[b][j..])
                    .copied()
                    .collect();
                let tb: Vec<usize> = self.trips[b][..j]
                    .iter()
                    .chain(&self.trips[a][i..])
                    .copied()
                    .collect();
                if self.try_pair(a, b, ta, tb) {
                    return true;
                }
            }
        }
        false
    }

    /// Joins trips `a < b` into trip `a` (both concatenations tried as starting orders) when
    /// they fit in the tool.
    fn merge(&mut self, a: usize, b: usize, cap: usize) -> bool {
        if self.trips[a].len() + self.trips[b].len() > cap {
            return false;
        }
        let orders = if self.trips[a].len() + self.trips[b].len() <= TRIP_EXACT_MAX {
            1
        } else {
            2
        };
        for joined in [
            [self.trips[a].as_slice(), self.trips[b].as_slice()].concat(),
            [self.trips[b].as_slice(), self.trips[a].as_slice()].concat(),
        ]
        .into_iter()
        .take(orders)
        {
            if self.try_pair(a, b, joined, Vec::new()) {
                return true;
            }
        }
        false
    }

    /// Splits trip `a` into its head (kept at `a`) and its tail (a new basket trip).
    fn split(&mut self, a: usize) -> bool {
        for i in 1..self.trips[a].len() {
            let (ch, head) = self.optimise(a, self.trips[a][..i].to_vec());
            let (ct, tail) = self.optimise(1, self.trips[a][i..].to_vec());
            if improves(ch + ct, self.costs[a]) {
                let ((ch, head), (ct, tail)) = (self.settle(a, ch, head), self.settle(1, ct, tail));
                self.trips[a] = head;
                self.costs[a] = ch;
                self.dirty[a] = true;
                self.trips.push(tail);
                self.costs.push(ct);
                self.dirty.push(true);
                return true;
            }
        }
        false
    }

    /// Lets a trip that gains from starting at home be trip 0.
    fn promote(&mut self) -> bool {
        for k in 1..self.trips.len() {
            if !(self.dirty[0] || self.dirty[k]) {
                continue;
            }
            let (c0, t0) = self.optimise(k, self.trips[0].clone());
            let (ck, tk) = self.optimise(0, self.trips[k].clone());
            if improves(c0 + ck, self.costs[0] + self.costs[k]) {
                let ((c0, t0), (ck, tk)) = (self.settle(k, c0, t0), self.settle(0, ck, tk));
                self.trips[0] = tk;
                self.trips[k] = t0;
                self.costs[0] = ck;
                self.costs[k] = c0;
                self.dirty[0] = true;
                self.dirty[k] = true;
                return true;
            }
        }
        false
    }

    /// `moves` random relocations (into any trip with room, or a new trip) or swaps, then
    /// every changed trip reordered.
    fn kick(&mut self, rng: &mut ChaCha8Rng, moves: usize) {
        let cap = self.p.capacity();
        let before: BTreeSet<Vec<usize>> = self.trips.iter().cloned().collect();
        for _ in 0..moves {
            let a = below(rng, self.trips.len());
            let i = below(rng, self.trips[a].len());
            let b = below(rng, self.trips.len() + 1);
            if b == self.trips.len() || (b != a && self.trips[b].len() < cap) {
                if a == 0 && self.trips[0].len() == 1 {
                    continue;
                }
                let ball = self.trips[a].remove(i);
                if b == self.trips.len() {
                    self.trips.push(vec![ball]);
                } else {
                    let to = below(rng, self.trips[b].len() + 1);
                    self.trips[b].insert(to, ball);
                }
            } else {
                let j = below(rng, self.trips[b].len());
                if a == b {
                    self.trips[a].swap(i, j);
                } else {
                    let (x, y) = (self.trips[a][i], self.trips[b][j]);
                    self.trips[a][i] = y;
                    self.trips[b][j] = x;
                }
            }
            // Trip 0 never empties (guarded above), so it stays trip 0.
            self.trips.retain(|t| !t.is_empty());
        }
        // Only the trips the kick changed are reordered and need their moves tried again
        // (trip 0 stays trip 0, so an unchanged trip keeps its start and its cost).
        self.dirty = self.trips.iter().map(|t| !before.contains(t)).collect();
        let trips = std::mem::take(&mut self.trips);
        (self.costs, self.trips) = trips
            .into_iter()
            .enumerate()
            .map(|(k, t)| {
                if self.dirty[k] {
                    self.arrange(k, t)
                } else {
                    (self.cost_as(k, &t), t)
                }
            })
            .unzip();
    }
}

/// The sum of all values added but the largest (0 for one value), `+inf` if two are `+inf`.
#[derive(Default)]
struct Smallest {
    sum: f64,
    largest: f64,
    infinite: usize,
}

impl Smallest {
    fn add(&mut self, value: f64) {
        if value.is_infinite() {
            self.infinite += 1;
        } else {
            self.sum += value;
            self.largest = self.largest.max(value);
        }
    }

    fn all_but_largest(&self) -> f64 {
        match self.infinite {
            0 => self.sum - self.largest,
            1 => self.sum,
            _ => f64::INFINITY,
        }
    }
}

/// The balls of a trip in increasing order.
fn sorted(trip: &[usize]) -> Vec<usize> {
    let mut v = trip.to_vec();
    v.sort_unstable();
    v
}

#[cfg(test)]
mod tests {
    use super::{ChaCha8Rng, Routes, Shared, below};
    use crate::{CostMatrix, Node, TourProblem};
    use rand_core::{RngCore, SeedableRng};

    /// One trip's worth of balls (capacity = balls) with `dwell`, and random asymmetric costs
    /// in [1, 10) s, `impossible` of them `+inf`, basket -> home free.
    fn random_problem(
        rng: &mut ChaCha8Rng,
        balls: usize,
        impossible: f64,
        dwell: f64,
    ) -> (TourProblem, CostMatrix) {
        let p = TourProblem::new(balls).unwrap();
        let p = p.with_capacity(balls).unwrap().with_dwell(dwell).unwrap();
        let c = CostMatrix::from_fn(balls, |_, to| {
            // Casts: a 20-bit integer, exact in f64.
            let u = (rng.next_u64() >> 44) as f64 / f64::from(1u32 << 20);
            match to {
                Node::Home => 0.0,
                _ if u < impossible => f64::INFINITY,
                _ => 1.0 + 9.0 * u,
            }
        })
        .unwrap();
        (p, c)
    }

    /// The pruning bound never exceeds the best order's cost (else moves would be lost).
    #[test]
    fn lower_bound_never_exceeds_the_best_trip_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for round in 0..50 {
            let balls = 3 + round % 7;
            let (p, c) = random_problem(&mut rng, balls, 0.1, 0.1);
            let shared = Shared::new(&c, balls);
            let routes = Routes::new(&p, &c, &shared, vec![(0..balls).collect()]);
            let mut pick = ChaCha8Rng::seed_from_u64(round as u64);
            for k in [0, 1] {
                let len = 1 + below(&mut pick, balls);
                let trip: Vec<usize> = (0..len).collect();
                let bound = routes.lower_bound(k, &trip);
                let (best, _) = routes.optimise(k, trip);
                assert!(bound <= best, "round {round}: bound {bound} > best {best}");
            }
        }
    }

    /// The O(1) prices of 2-opt and or-opt are right: the result admits no improving
    /// reversal or run move when each is priced in full.
    #[test]
    fn two_opt_or_opt_ends_in_a_local_optimum_priced_in_full() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for round in 0..20 {
            let balls = 12 + round % 9;
            let (p, c) = random_problem(&mut rng, balls, 0.05, 0.0);
            let shared = Shared::new(&c, balls);
            let routes = Routes::new(&p, &c, &shared, vec![(0..balls).collect()]);
            for k in [0, 1] {
                let (cost, trip) = routes.two_opt_or_opt(k, (0..balls).rev().collect());
                assert!(cost.to_bits() == routes.cost_as(k, &trip).to_bits());
                let len = trip.len();
                for i in 0..len {
                    for j in i + 1..len {
                        let mut t = trip.clone();
                        t[i..=j].reverse();
                        assert!(
                            !super::improves(routes.cost_as(k, &t), cost),
                            "2-opt {i} {j}"
                        );
                    }
                    for seg in 1..=super::OR_OPT_MAX_SEGMENT.min(len - i) {
                        for to in (0..=len - seg).filter(|&to| to != i) {
                            let mut t = trip.clone();
                            let run: Vec<usize> = t.drain(i..i + seg).collect();
                            t.splice(to..to, run);
                            assert!(!super::improves(routes.cost_as(k, &t), cost), "or-opt");
                        }
                    }
                }
            }
        }
    }
}
