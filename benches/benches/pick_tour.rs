//! pick-tour: the exact ordering at 8 to 16 balls (capacity 3 and capacity = balls), and the
//! local search (default options) at 20 and 40 balls. The goal: 12 balls with any
//! capacity well under a second.
#![allow(missing_docs)]
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use pick_tour::{SearchOptions, exact, local_search, nearest_neighbour};

// The seeded generators of pick-tour's tests (Euclidean and asymmetric fields).
#[path = "../../crates/pick-tour/tests/common/mod.rs"]
mod common;

fn exact_order(c: &mut Criterion) {
    let mut group = c.benchmark_group("pick_tour/exact");
    group.sample_size(10);
    for balls in [8usize, 10, 12, 14, 16] {
        for capacity in [3, balls] {
            let (_, costs) = common::field(balls, capacity, true, 0);
            let p = common::problem(balls, capacity);
            group.bench_with_input(
                BenchmarkId::new(format!("asymmetric_cap{capacity}"), balls),
                &balls,
                |b, _| b.iter(|| exact(black_box(&p), black_box(&costs)).expect("feasible")),
            );
        }
    }
    group.finish();
}

fn search_order(c: &mut Criterion) {
    let mut group = c.benchmark_group("pick_tour/local_search");
    group.sample_size(10);
    let opts = SearchOptions::default();
    for balls in [20usize, 40] {
        for asym in [false, true] {
            let (seed, costs) = common::field(balls, 3, asym, 0);
            let p = common::problem(balls, 3);
            let kind = if asym { "asymmetric" } else { "euclidean" };
            group.bench_with_input(
                BenchmarkId::new(format!("{kind}_cap3"), balls),
                &balls,
                |b, _| {
                    b.iter(|| local_search(black_box(&p), &costs, seed, &opts).expect("feasible"))
                },
            );
        }
    }
    let (_, costs) = common::field(40, 3, false, 0);
    let p = common::problem(40, 3);
    group.bench_function("nearest_neighbour_euclidean_cap3/40", |b| {
        b.iter(|| nearest_neighbour(black_box(&p), &costs).expect("feasible"))
    });
    group.finish();
}

criterion_group!(benches, exact_order, search_order);
criterion_main!(benches);
