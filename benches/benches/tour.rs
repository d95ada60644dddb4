//! `pickup tour` end to end on the 20-ball bench field (scenarios/tour/field-20.toml, without
//! file I/O): placing, lower bounds, the lazy evaluation (legs planned, timed and verified,
//! the chosen tours' other directions reversed and verified),
//! the nearest-neighbour comparison, the joined trajectory verified at 1 kHz; on 1 and on 2
//! threads (docs/BENCHMARKS.md reports the speed-up).
#![allow(missing_docs)]
use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use pickup_pipeline::scenario;
use pickup_pipeline::tour::{self, TourOptions};

const FIELD: &str = include_str!("../../scenarios/tour/field-20.toml");

fn tour_bench(c: &mut Criterion) {
    let s = scenario::parse(FIELD, "field-20.toml", "field-20").expect("bench field");
    let mut group = c.benchmark_group("tour");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(60));
    for threads in [1, 2] {
        let options = TourOptions {
            threads,
            ..TourOptions::default()
        };
        group.bench_function(format!("field20_threads{threads}"), |b| {
            b.iter(|| {
                let o = tour::plan_tour(black_box(&s), options).expect("tour");
                assert!(o.verified());
                o.tour.total
            });
        });
    }
    group.finish();
}

criterion_group!(benches, tour_bench);
criterion_main!(benches);
