//! The exact solver against an independent brute force, and the structural facts of issue 13.

mod common;

use common::{asymmetric, brute_force, euclidean, problem, tour_cost};
use pick_tour::{Node, TourProblem, evaluate, exact, nearest_neighbour};

/// Relative agreement of two sums of the same legs in different orders.
const SUM_TOLERANCE: f64 = 1e-12;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SUM_TOLERANCE * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn exact_equals_brute_force_on_random_asymmetric_matrices() {
    let mut checked = 0;
    for balls in 1..=7 {
        for capacity in 1..=balls.min(4) {
            for seed in 0..3 {
                let seed = (balls * 100 + capacity * 10 + seed) as u64;
                let c = asymmetric(balls, seed, 0.0);
                let p = problem(balls, capacity);
                let tour = exact(&p, &c).unwrap();
                let brute = brute_force(&p, &c);
                assert!(
                    close(tour.total, brute),
                    "{balls} balls cap {capacity} seed {seed}: exact {} brute {brute}",
                    tour.total
                );
                assert!(close(tour_cost(&p, &c, &tour.trips), tour.total));
                checked += 1;
            }
        }
    }
    assert!(checked > 50);
}

#[test]
fn exact_equals_brute_force_at_eight_balls() {
    for (seed, capacity) in [(1u64, 3usize), (2, 8), (3, 2)] {
        let c = asymmetric(8, 800 + seed, 0.0);
        let p = TourProblem::new(8)
            .unwrap()
            .with_capacity(capacity)
            .unwrap();
        let tour = exact(&p, &c).unwrap();
        assert!(close(tour.total, brute_force(&p, &c)), "seed {seed}");
    }
    let c = euclidean(8, 7, [0.5, -1.5]);
    let p = TourProblem::new(8).unwrap().with_capacity(3).unwrap();
    assert!(close(exact(&p, &c).unwrap().total, brute_force(&p, &c)));
}

#[test]
fn exact_equals_brute_force_with_impossible_legs() {
    let mut feasible = 0;
    for seed in 0..40u64 {
        let balls = 3 + (seed % 4) as usize;
        let c = asymmetric(balls, 5000 + seed, 0.35);
        let p = TourProblem::new(balls).unwrap().with_capacity(2).unwrap();
        let brute = brute_force(&p, &c);
        match exact(&p, &c) {
            Ok(tour) => {
                assert!(close(tour.total, brute), "seed {seed}");
                feasible += 1;
            }
            Err(e) => assert!(brute.is_infinite(), "seed {seed}: {e} but brute {brute}"),
        }
    }
    assert!(feasible > 5, "only {feasible} feasible instances");
}

#[test]
fn capacity_three_never_slower_than_capacity_one() {
    for seed in 0..20u64 {
        let c = if seed % 2 == 0 {
            asymmetric(9, seed, 0.0)
        } else {
            euclidean(9, seed, [0.0, 0.0])
        };
        let base = TourProblem::new(9).unwrap().with_dwell(0.2).unwrap();
        let one = exact(&base, &c).unwrap().total;
        let three = exact(&base.with_capacity(3).unwrap(), &c).unwrap().total;
        assert!(three <= one, "seed {seed}: cap 3 {three} > cap 1 {one}");
    }
}

#[test]
fn capacity_one_tour_is_the_sum_of_round_trips() {
    for seed in 0..10u64 {
        let c = asymmetric(6, 900 + seed, 0.0);
        let p = TourProblem::new(6).unwrap().with_dwell(0.5).unwrap();
        let tour = exact(&p, &c).unwrap();
        let cost = |a, b| c.cost(a, b).unwrap();
        // Round trips from the basket; the best ball to fly to first from home instead.
        let round = |b| cost(Node::Basket, Node::Ball(b)) + cost(Node::Ball(b), Node::Basket) + 1.0;
        let all: f64 = (0..6).map(round).sum();
        let first = (0..6)
            .map(|b| cost(Node::Home, Node::Ball(b)) - cost(Node::Basket, Node::Ball(b)))
            .fold(f64::INFINITY, f64::min);
        let expected = all + first + cost(Node::Basket, Node::Home);
        assert!(close(tour.total, expected), "seed {seed}");
        assert!(tour.trips.iter().all(|t| t.len() == 1));
    }
}

#[test]
fn exact_is_never_worse_than_nearest_neighbour() {
    for seed in 0..20u64 {
        let c = euclidean(10, seed, [1.0, 1.0]);
        let p = TourProblem::new(10).unwrap().with_capacity(4).unwrap();
        let opt = exact(&p, &c).unwrap();
        let nn = nearest_neighbour(&p, &c).unwrap();
        assert!(opt.total <= nn.total + SUM_TOLERANCE * nn.total);
        assert!(close(
            evaluate(&p, &c, &nn.trips).unwrap(),
            tour_cost(&p, &c, &nn.trips)
        ));
    }
}

#[test]
fn zero_balls_is_an_empty_tour_of_zero_cost() {
    let c = pick_tour::CostMatrix::new(0).unwrap();
    let p = TourProblem::new(0).unwrap().with_capacity(3).unwrap();
    for tour in [exact(&p, &c).unwrap(), nearest_neighbour(&p, &c).unwrap()] {
        assert!(tour.trips.is_empty());
        assert!(tour.total == 0.0);
    }
}
