//! The local search against the exact optimum and nearest neighbour, its determinism, and
//! `solve`'s dispatch.

mod common;

use common::{asymmetric, euclidean, problem, tour_cost};
use pick_tour::{
    EXACT_MAX_BALLS, Order, SearchOptions, exact, local_search, nearest_neighbour, solve,
};

/// The gap to the exact optimum the issue allows.
const MAX_GAP: f64 = 0.01;
/// Round-off between two sums of the same legs.
const SUM_TOLERANCE: f64 = 1e-12;

#[test]
fn local_search_within_one_percent_of_exact_up_to_twelve_balls() {
    let opts = SearchOptions::default();
    let mut gaps = Vec::new();
    for (k, balls) in [5usize, 8, 10, 12].into_iter().enumerate() {
        for capacity in [1usize, 2, 3, 5] {
            for asym in [false, true] {
                let seed = (1000 * k + 10 * capacity + usize::from(asym)) as u64;
                let c = if asym {
                    asymmetric(balls, seed, 0.0)
                } else {
                    euclidean(balls, seed, [0.3, -0.9])
                };
                let p = problem(balls, capacity);
                let opt = exact(&p, &c).unwrap().total;
                let ls = local_search(&p, &c, seed, &opts).unwrap();
                let gap = ls.total / opt - 1.0;
                assert!(
                    gap >= -SUM_TOLERANCE,
                    "local search below the optimum: {gap}"
                );
                assert!(
                    gap <= MAX_GAP,
                    "{balls} balls cap {capacity} asym {asym}: gap {:.3} %",
                    100.0 * gap
                );
                assert!((tour_cost(&p, &c, &ls.trips) - ls.total).abs() <= SUM_TOLERANCE * opt);
                gaps.push(gap);
            }
        }
    }
    assert_eq!(gaps.len(), 32);
}

#[test]
fn local_search_is_never_worse_than_nearest_neighbour() {
    let opts = SearchOptions::default().with_restarts(20).unwrap();
    for seed in 0..12u64 {
        let balls = 15 + 5 * (seed % 4) as usize;
        let capacity = 1 + (seed % 5) as usize;
        let c = if seed % 2 == 0 {
            asymmetric(balls, seed, 0.0)
        } else {
            euclidean(balls, seed, [1.0, 0.0])
        };
        let p = problem(balls, capacity);
        let nn = nearest_neighbour(&p, &c).unwrap();
        let ls = local_search(&p, &c, seed, &opts).unwrap();
        assert!(
            ls.total <= nn.total * (1.0 + SUM_TOLERANCE),
            "seed {seed}: local search {} > nearest neighbour {}",
            ls.total,
            nn.total
        );
        assert!(ls.trips.iter().all(|t| t.len() <= capacity));
    }
}

#[test]
fn local_search_is_deterministic_for_a_seed() {
    let c = asymmetric(25, 4242, 0.0);
    let p = problem(25, 4);
    let opts = SearchOptions::default().with_restarts(30).unwrap();
    let a = local_search(&p, &c, 7, &opts).unwrap();
    let b = local_search(&p, &c, 7, &opts).unwrap();
    assert_eq!(a, b);
}

#[test]
fn local_search_handles_impossible_legs() {
    let mut solved = 0;
    for seed in 0..30u64 {
        let c = asymmetric(9, 7000 + seed, 0.3);
        let p = problem(9, 3);
        match (
            exact(&p, &c),
            local_search(&p, &c, seed, &SearchOptions::default()),
        ) {
            (Ok(opt), Ok(ls)) => {
                assert!(ls.total.is_finite() && ls.total >= opt.total * (1.0 - SUM_TOLERANCE));
                solved += 1;
            }
            (Err(_), Ok(ls)) => panic!("seed {seed}: local search found {ls:?}, exact none"),
            (_, Err(_)) => {}
        }
    }
    assert!(solved > 10, "only {solved} solved");
}

#[test]
fn long_trips_beyond_exact_trip_order_are_searched() {
    // Capacities above TRIP_EXACT_MAX: those trips are ordered by 2-opt / or-opt.
    for (balls, capacity) in [(10usize, 9usize), (12, 10), (12, 12)] {
        for asym in [false, true] {
            let (seed, c) = common::field(balls, capacity, asym, 3);
            let p = problem(balls, capacity);
            let opt = exact(&p, &c).unwrap().total;
            let ls = local_search(&p, &c, seed, &SearchOptions::default()).unwrap();
            assert!(
                ls.total <= opt * (1.0 + MAX_GAP),
                "{balls}/{capacity} asym {asym}: {} vs {opt}",
                ls.total
            );
            assert!((tour_cost(&p, &c, &ls.trips) - ls.total).abs() <= SUM_TOLERANCE * opt);
        }
    }
}

#[test]
fn solve_dispatches_on_the_exact_limit() {
    let c = euclidean(10, 5, [0.0, 0.5]);
    let p = problem(10, 3);
    assert_eq!(
        solve(&p, &c, Order::Optimal, 0).unwrap(),
        exact(&p, &c).unwrap()
    );
    assert_eq!(
        solve(&p, &c, Order::Nearest, 0).unwrap(),
        nearest_neighbour(&p, &c).unwrap()
    );
    let big = EXACT_MAX_BALLS + 2;
    let c = euclidean(big, 6, [0.0, 0.5]);
    let p = problem(big, 3);
    assert_eq!(
        solve(&p, &c, Order::Optimal, 9).unwrap(),
        local_search(&p, &c, 9, &SearchOptions::default()).unwrap()
    );
}
