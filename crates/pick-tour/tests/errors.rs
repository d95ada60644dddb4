//! Bad input gives the typed error naming the quantity, never a panic.

mod common;

use common::{asymmetric, euclidean};
use pick_tour::{
    CostMatrix, EXACT_MAX_BALLS, MAX_BALLS, Node, SearchOptions, TourError, TourProblem, evaluate,
    exact, local_search, nearest_neighbour,
};

#[test]
fn nan_negative_and_minus_infinity_costs_are_refused() {
    let mut c = CostMatrix::new(2).unwrap();
    for bad in [f64::NAN, -1.0, f64::NEG_INFINITY] {
        let err = c.set(Node::Basket, Node::Ball(1), bad).unwrap_err();
        assert!(
            matches!(
                err,
                TourError::InvalidCost {
                    from: Node::Basket,
                    to: Node::Ball(1),
                    ..
                }
            ),
            "{err}"
        );
    }
    // The matrix is unchanged by a refused cost, and +inf and 0 are accepted.
    assert!(c.cost(Node::Basket, Node::Ball(1)).unwrap().is_infinite());
    c.set(Node::Basket, Node::Ball(1), 0.0).unwrap();
    c.set(Node::Ball(1), Node::Basket, f64::INFINITY).unwrap();
    assert!(c.cost(Node::Basket, Node::Ball(1)).unwrap() == 0.0);
    let msg = CostMatrix::new(1)
        .unwrap()
        .set(Node::Home, Node::Ball(0), f64::NAN)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("home -> ball 0") && msg.contains("NaN"),
        "{msg}"
    );
}

#[test]
fn ball_index_out_of_range_is_refused() {
    let mut c = CostMatrix::new(3).unwrap();
    let err = c.set(Node::Ball(3), Node::Basket, 1.0).unwrap_err();
    assert_eq!(
        err,
        TourError::NodeOutOfRange {
            node: Node::Ball(3),
            balls: 3
        }
    );
    assert!(c.cost(Node::Home, Node::Ball(7)).is_err());
    let c = euclidean(3, 1, [0.0, 0.0]);
    let p = TourProblem::new(3).unwrap().with_capacity(2).unwrap();
    let err = evaluate(&p, &c, &[vec![0, 5], vec![1, 2]]).unwrap_err();
    assert_eq!(
        err,
        TourError::NodeOutOfRange {
            node: Node::Ball(5),
            balls: 3
        }
    );
}

#[test]
fn capacity_zero_and_bad_dwell_are_refused() {
    let p = TourProblem::new(4).unwrap();
    assert_eq!(
        p.with_capacity(0).unwrap_err(),
        TourError::InvalidCapacity { capacity: 0 }
    );
    for bad in [f64::NAN, -0.1, f64::INFINITY, 1e9] {
        assert!(matches!(
            p.with_dwell(bad),
            Err(TourError::InvalidDwell { .. })
        ));
    }
    assert!(matches!(
        TourProblem::new(MAX_BALLS + 1),
        Err(TourError::TooManyBalls { .. })
    ));
    assert!(matches!(
        CostMatrix::new(MAX_BALLS + 1),
        Err(TourError::TooManyBalls { .. })
    ));
}

#[test]
fn evaluate_refuses_malformed_tours() {
    let c = asymmetric(4, 3, 0.0);
    let p = TourProblem::new(4).unwrap().with_capacity(2).unwrap();
    let cases: [(&[Vec<usize>], TourError); 5] = [
        (
            &[vec![0, 1], vec![], vec![2, 3]],
            TourError::EmptyTrip { trip: 1 },
        ),
        (
            &[vec![0, 1, 2], vec![3]],
            TourError::TripOverCapacity {
                trip: 0,
                len: 3,
                capacity: 2,
            },
        ),
        (
            &[vec![0, 1], vec![1, 3]],
            TourError::DuplicateBall { ball: 1 },
        ),
        (&[vec![0, 1], vec![3]], TourError::MissingBall { ball: 2 }),
        (&[], TourError::MissingBall { ball: 0 }),
    ];
    for (trips, expected) in cases {
        assert_eq!(evaluate(&p, &c, trips).unwrap_err(), expected);
    }
    let other = TourProblem::new(5).unwrap();
    assert_eq!(
        evaluate(&other, &c, &[vec![0]]).unwrap_err(),
        TourError::SizeMismatch {
            problem: 5,
            matrix: 4
        }
    );
}

#[test]
fn an_impossible_leg_is_named() {
    let mut c = euclidean(2, 2, [0.0, 0.0]);
    c.set(Node::Ball(0), Node::Ball(1), f64::INFINITY).unwrap();
    let p = TourProblem::new(2).unwrap().with_capacity(2).unwrap();
    assert_eq!(
        evaluate(&p, &c, &[vec![0, 1]]).unwrap_err(),
        TourError::ImpossibleLeg {
            from: Node::Ball(0),
            to: Node::Ball(1)
        }
    );
    // The solvers avoid it.
    let tour = exact(&p, &c).unwrap();
    assert!(tour.total.is_finite());
    assert_ne!(tour.trips, vec![vec![0, 1]]);
}

#[test]
fn unreachable_and_stranded_balls_are_named_by_every_solver() {
    let p = TourProblem::new(4).unwrap().with_capacity(2).unwrap();
    let mut into = euclidean(4, 8, [0.0, 0.0]);
    let mut out = into.clone();
    for from in [
        Node::Home,
        Node::Basket,
        Node::Ball(0),
        Node::Ball(1),
        Node::Ball(3),
    ] {
        into.set(from, Node::Ball(2), f64::INFINITY).unwrap();
    }
    for to in [Node::Basket, Node::Ball(0), Node::Ball(2), Node::Ball(3)] {
        out.set(Node::Ball(1), to, f64::INFINITY).unwrap();
    }
    let opts = SearchOptions::default();
    for (c, expected) in [
        (&into, TourError::Unreachable { ball: 2 }),
        (&out, TourError::Stranded { ball: 1 }),
    ] {
        assert_eq!(exact(&p, c).unwrap_err(), expected);
        assert_eq!(nearest_neighbour(&p, c).unwrap_err(), expected);
        assert_eq!(local_search(&p, c, 0, &opts).unwrap_err(), expected);
    }
    let mut no_home = euclidean(4, 8, [0.0, 0.0]);
    no_home
        .set(Node::Basket, Node::Home, f64::INFINITY)
        .unwrap();
    assert_eq!(
        exact(&p, &no_home).unwrap_err(),
        TourError::ImpossibleLeg {
            from: Node::Basket,
            to: Node::Home
        }
    );
}

#[test]
fn no_feasible_tour_is_an_error_not_a_panic() {
    // Ball 1 can only be entered from ball 0 and the tool holds one ball: no tour exists.
    let mut c = euclidean(2, 4, [0.0, 0.0]);
    c.set(Node::Home, Node::Ball(1), f64::INFINITY).unwrap();
    c.set(Node::Basket, Node::Ball(1), f64::INFINITY).unwrap();
    let p = TourProblem::new(2).unwrap();
    assert_eq!(
        exact(&p, &c).unwrap_err(),
        TourError::NoFeasibleTour { solver: "exact" }
    );
    assert!(matches!(
        local_search(&p, &c, 0, &SearchOptions::default()),
        Err(TourError::NoFeasibleTour { .. })
    ));
    assert!(matches!(
        nearest_neighbour(&p, &c),
        Err(TourError::NoFeasibleTour { .. })
    ));
    // With capacity 2 it exists: home -> 0 -> 1 -> basket.
    let p = p.with_capacity(2).unwrap();
    assert_eq!(exact(&p, &c).unwrap().trips, vec![vec![0, 1]]);
}

#[test]
fn exact_refuses_more_than_its_limit_and_options_are_bounded() {
    let n = EXACT_MAX_BALLS + 1;
    let c = euclidean(n, 1, [0.0, 0.0]);
    let p = TourProblem::new(n).unwrap();
    assert_eq!(
        exact(&p, &c).unwrap_err(),
        TourError::TooManyBalls {
            balls: n,
            limit: EXACT_MAX_BALLS
        }
    );
    let o = SearchOptions::default();
    assert!(matches!(
        o.with_max_passes(0),
        Err(TourError::InvalidOption {
            field: "max_passes",
            ..
        })
    ));
    assert!(matches!(
        o.with_kick(0),
        Err(TourError::InvalidOption { field: "kick", .. })
    ));
    assert!(matches!(
        o.with_restarts(usize::MAX),
        Err(TourError::InvalidOption {
            field: "restarts",
            ..
        })
    ));
    assert_eq!(o.with_restarts(0).unwrap().restarts(), 0);
}

#[test]
fn from_fn_fills_every_leg_and_refuses_a_nan() {
    let c = CostMatrix::from_fn(2, |from, to| match (from, to) {
        (Node::Basket, Node::Home) => 0.0,
        (_, Node::Home) => f64::INFINITY,
        _ => 1.5,
    })
    .unwrap();
    // Stored exactly as given.
    assert_eq!(
        c.cost(Node::Ball(0), Node::Ball(1)).unwrap().to_bits(),
        1.5f64.to_bits()
    );
    assert!(c.cost(Node::Ball(0), Node::Home).unwrap().is_infinite());
    assert!(c.cost(Node::Ball(0), Node::Ball(0)).unwrap().is_infinite());
    let err = CostMatrix::from_fn(2, |from, to| {
        if (from, to) == (Node::Ball(1), Node::Basket) {
            f64::NAN
        } else {
            1.0
        }
    })
    .unwrap_err();
    assert!(matches!(
        err,
        TourError::InvalidCost {
            from: Node::Ball(1),
            to: Node::Basket,
            ..
        }
    ));
}

#[test]
fn legs_list_the_tour_in_flying_order() {
    let tour = pick_tour::Tour {
        trips: vec![vec![2, 0], vec![1]],
        total: 0.0,
    };
    let b = Node::Ball;
    assert_eq!(
        tour.legs(),
        vec![
            (Node::Home, b(2)),
            (b(2), b(0)),
            (b(0), Node::Basket),
            (Node::Basket, b(1)),
            (b(1), Node::Basket),
            (Node::Basket, Node::Home),
        ]
    );
    assert!(
        pick_tour::Tour {
            trips: vec![],
            total: 0.0
        }
        .legs()
        .is_empty()
    );
}
