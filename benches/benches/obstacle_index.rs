#![allow(missing_docs)]
//! Criterion benches of apf-plan's obstacle index (`ObstacleSet`): building it, the
//! nearest-distance query against the linear scan over the same fields, and the whole-arm
//! query (`polyline_minimum` over a 6-point polyline of capsules) against one
//! `capsule_minimum` per piece and against the scan of every piece-obstacle pair, for 1 to
//! 10 000 random spheres and poles (`pickup_benches::scan_scene`).

use std::hint::black_box;

use apf_plan::certify::segment_minimum;
use apf_plan::{DistanceField, ObstacleSet};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::DVec3;
use pickup_benches::scan_scene;

/// Capsule radius of the whole-arm query (m).
const RADIUS: f64 = 0.02;

/// Obstacle counts measured.
const COUNTS: [usize; 5] = [1, 10, 100, 1_000, 10_000];

/// Query points: a fixed lattice through the scene's middle (deterministic).
fn queries() -> Vec<DVec3> {
    (0..64)
        .map(|k| DVec3::new(k as f64 * 0.01 - 0.32, (k % 8) as f64 * 0.02, 0.3))
        .collect()
}

/// Arm-like polylines: 16 zig-zags of 6 points through the scene's middle (deterministic).
fn polylines() -> Vec<Vec<DVec3>> {
    (0..16)
        .map(|k| {
            let base = DVec3::new(k as f64 * 0.04 - 0.32, (k % 4) as f64 * 0.05 - 0.1, 0.0);
            (0..6)
                .map(|j| base + DVec3::new(0.06 * j as f64, 0.04 * (j % 2) as f64, 0.1 * j as f64))
                .collect()
        })
        .collect()
}

fn by_count(c: &mut Criterion) {
    let (start, goal) = (DVec3::new(-0.15, -0.1, 0.3), DVec3::new(0.15, 0.1, 0.3));
    let points = queries();
    let arms = polylines();
    let mut g = c.benchmark_group("obstacle_index");
    for n in COUNTS {
        let fields = scan_scene(n, start, goal, 7);
        let obs: Vec<&dyn DistanceField> = fields.iter().map(|b| b.as_ref()).collect();
        let set = ObstacleSet::new(&obs);
        g.bench_with_input(BenchmarkId::new("build", n), &n, |b, _| {
            b.iter(|| ObstacleSet::new(black_box(&obs)))
        });
        g.bench_with_input(
            BenchmarkId::new("nearest_64_points_index", n),
            &n,
            |b, _| {
                b.iter(|| {
                    points
                        .iter()
                        .map(|&p| set.distance(black_box(p)))
                        .sum::<f64>()
                })
            },
        );
        g.bench_with_input(
            BenchmarkId::new("nearest_64_points_linear", n),
            &n,
            |b, _| {
                b.iter(|| {
                    points
                        .iter()
                        .map(|&p| {
                            obs.iter()
                                .map(|o| o.distance(black_box(p)))
                                .fold(f64::INFINITY, f64::min)
                        })
                        .sum::<f64>()
                })
            },
        );
        // The whole-arm query: the sum over the arms of the smallest value over their pieces.
        let over_pieces = |piece: &dyn Fn(DVec3, DVec3) -> f64| {
            arms.iter()
                .map(|a| {
                    a.windows(2)
                        .map(|w| piece(black_box(w[0]), w[1]))
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
        };
        g.bench_with_input(BenchmarkId::new("polyline_16_arms_index", n), &n, |b, _| {
            b.iter(|| {
                arms.iter()
                    .filter_map(|a| set.polyline_minimum(black_box(a), RADIUS))
                    .map(|m| m.minimum.lower_bound)
                    .sum::<f64>()
            })
        });
        g.bench_with_input(
            BenchmarkId::new("polyline_16_arms_per_piece", n),
            &n,
            |b, _| {
                b.iter(|| {
                    over_pieces(&|p, q| {
                        set.capsule_minimum(p, q, RADIUS)
                            .map_or(f64::INFINITY, |m| m.minimum.lower_bound)
                    })
                })
            },
        );
        g.bench_with_input(
            BenchmarkId::new("polyline_16_arms_linear", n),
            &n,
            |b, _| {
                b.iter(|| {
                    over_pieces(&|p, q| {
                        obs.iter()
                            .map(|o| segment_minimum(*o, p, q).lower_bound - RADIUS)
                            .fold(f64::INFINITY, f64::min)
                    })
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, by_count);
criterion_main!(benches);
