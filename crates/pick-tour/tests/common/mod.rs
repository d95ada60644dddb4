//! Instance generators and an independent brute force for the pick-tour tests.
#![allow(dead_code, unreachable_pub)]

use pick_tour::{CostMatrix, Node, TourProblem};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// A uniform draw in [0, 1).
pub fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// Every node of `balls` balls.
pub fn nodes(balls: usize) -> Vec<Node> {
    let mut v = vec![Node::Home, Node::Basket];
    v.extend((0..balls).map(Node::Ball));
    v
}

/// Asymmetric costs uniform in [1, 10) s; with `impossible` > 0 that fraction of the ball legs
/// (not basket -> home) is +inf.
pub fn asymmetric(balls: usize, seed: u64, impossible: f64) -> CostMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = CostMatrix::new(balls).unwrap();
    for &a in &nodes(balls) {
        for &b in &nodes(balls) {
            if a == b || b == Node::Home && a != Node::Basket {
                continue;
            }
            let cost = 1.0 + 9.0 * unit(&mut rng);
            let inf = b != Node::Home && unit(&mut rng) < impossible;
            c.set(a, b, if inf { f64::INFINITY } else { cost }).unwrap();
        }
    }
    c
}

/// Random points in a 2 m square, the basket at the centre, home at `home`; leg time = the
/// distance at 1 m/s plus 0.3 s (a descent and lift), basket -> home the plain distance.
pub fn euclidean(balls: usize, seed: u64, home: [f64; 2]) -> CostMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = vec![home, [0.0, 0.0]];
    for _ in 0..balls {
        pts.push([2.0 * unit(&mut rng) - 1.0, 2.0 * unit(&mut rng) - 1.0]);
    }
    let all = nodes(balls);
    let mut c = CostMatrix::new(balls).unwrap();
    for (i, &a) in all.iter().enumerate() {
        for (j, &b) in all.iter().enumerate() {
            if i == j {
                continue;
            }
            let d = (pts[i][0] - pts[j][0]).hypot(pts[i][1] - pts[j][1]);
            let extra = if matches!(b, Node::Ball(_)) { 0.3 } else { 0.0 };
            c.set(a, b, d + extra).unwrap();
        }
    }
    c
}

/// A problem of `balls` balls, `capacity` per trip and 0.2 s dwell (the default).
pub fn problem(balls: usize, capacity: usize) -> TourProblem {
    TourProblem::new(balls)
        .unwrap()
        .with_capacity(capacity)
        .unwrap()
        .with_dwell(0.2)
        .unwrap()
}

/// The seeded field `k` of a study cell: asymmetric costs, or a Euclidean field with home
/// at a corner of the square.
pub fn field(balls: usize, capacity: usize, asym: bool, k: u64) -> (u64, CostMatrix) {
    let seed = 1_000_000 * u64::from(asym) + 1000 * balls as u64 + 100 * capacity as u64 + k;
    let c = if asym {
        asymmetric(balls, seed, 0.0)
    } else {
        euclidean(balls, seed, [-1.0, -1.0])
    };
    (seed, c)
}

/// The cost of `trips` summed here, independently of the crate's `evaluate`.
pub fn tour_cost(p: &TourProblem, c: &CostMatrix, trips: &[Vec<usize>]) -> f64 {
    if trips.is_empty() {
        return 0.0;
    }
    let mut total = 0.0;
    for (k, trip) in trips.iter().enumerate() {
        let mut at = if k == 0 { Node::Home } else { Node::Basket };
        for &b in trip {
            total += c.cost(at, Node::Ball(b)).unwrap() + p.dwell();
            at = Node::Ball(b);
        }
        total += c.cost(at, Node::Basket).unwrap() + p.dwell();
    }
    total + c.cost(Node::Basket, Node::Home).unwrap()
}

/// The minimum over every order of the balls and every split of that order into trips of at
/// most `capacity` balls (Heap's permutations x all 2^(n-1) cut sets), by plain enumeration.
pub fn brute_force(p: &TourProblem, c: &CostMatrix) -> f64 {
    let n = p.balls();
    if n == 0 {
        return 0.0;
    }
    let mut perm: Vec<usize> = (0..n).collect();
    let mut best = f64::INFINITY;
    // Every cut set of this order: a set bit k - 1 starts a new trip before perm[k]; the cost
    // is summed leg by leg (no trip vectors, so 8 balls stay quick).
    let cost = |a: Node, b: Node| c.cost(a, b).unwrap();
    let mut visit = |perm: &[usize]| {
        for cuts in 0u32..(1 << (n - 1)) {
            let (mut total, mut at, mut len) = (0.0, Node::Home, 0);
            let mut fits = true;
            for (k, &b) in perm.iter().enumerate() {
                if k > 0 && cuts & (1 << (k - 1)) != 0 {
                    total += cost(at, Node::Basket) + p.dwell();
                    (at, len) = (Node::Basket, 0);
                }
                total += cost(at, Node::Ball(b)) + p.dwell();
                at = Node::Ball(b);
                len += 1;
                fits &= len <= p.capacity();
            }
            if fits {
                total += cost(at, Node::Basket) + p.dwell() + cost(Node::Basket, Node::Home);
                best = best.min(total);
            }
        }
    };
    // Heap's algorithm, iterative.
    let mut stack = vec![0usize; n];
    visit(&perm);
    let mut i = 1;
    while i < n {
        if stack[i] < i {
            if i % 2 == 0 {
                perm.swap(0, i);
            } else {
                perm.swap(stack[i], i);
            }
            visit(&perm);
            stack[i] += 1;
            i = 1;
        } else {
            stack[i] = 0;
            i += 1;
        }
    }
    best
}
