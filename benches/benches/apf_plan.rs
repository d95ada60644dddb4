#![allow(missing_docs)]
//! Criterion benches of apf-plan's hot paths: the improved APF on experiment 2 and on a
//! 20-obstacle scene, RRT* on the paper's 2-D scene (experiment 1), and both planners on
//! scenes of 1 to 10 000 random spheres and poles (`scan_scene`, the same generator as
//! `obstacle_index.rs`), which shows what the obstacle index saves per step; and
//! `certify::segment_minimum` per shape, its closed form against the golden-section search
//! of the same field seen only through its distance.

use std::hint::black_box;

use apf_plan::certify::segment_minimum;
use apf_plan::{
    Apf, Capsule, Cuboid, Cylinder, DistanceField, Ground, Mode, ObstacleSet, Planner, Problem,
    RrtStar, RrtStarOptions, Sphere,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::DVec3;
use pickup_benches::scan_scene;

const CM: f64 = 0.01;

fn experiment2(c: &mut Criterion) {
    let cyl = Cylinder::new(DVec3::new(53.0, 10.0, 10.0) * CM, CM, 20.0 * CM).unwrap();
    let obs: [&dyn DistanceField; 1] = [&cyl];
    let problem = Problem::new(
        DVec3::new(59.0, 0.0, 15.0) * CM,
        DVec3::new(45.0, 20.0, 0.0) * CM,
        &obs,
    );
    let apf = Apf::improved(Mode::Planar);
    assert!(apf.plan(&problem).unwrap().status.is_reached());
    c.bench_function("improved_apf_experiment2_planar", |b| {
        b.iter(|| apf.plan(black_box(&problem)).unwrap())
    });
}

fn twenty_obstacles(c: &mut Criterion) {
    // 20 spheres and cylinders around the line from start to goal (deterministic layout).
    let start = DVec3::new(0.60, -0.20, 0.15);
    let goal = DVec3::new(0.40, 0.25, 0.05);
    let u = (goal - start).normalize();
    let side = u.cross(DVec3::Z).normalize();
    let mut fields: Vec<Box<dyn DistanceField>> = Vec::new();
    for k in 0..20 {
        let t = 0.1 + 0.8 * k as f64 / 19.0;
        let off = 0.04 * ((k as f64) * 2.3).sin();
        let c = start.lerp(goal, t) + side * off;
        if k % 2 == 0 {
            fields.push(Box::new(Sphere::new(c, 0.01).unwrap()));
        } else {
            fields.push(Box::new(Cylinder::new(c, 0.008, 0.1).unwrap()));
        }
    }
    let obs: Vec<&dyn DistanceField> = fields.iter().map(|b| b.as_ref()).collect();
    let problem = Problem::new(start, goal, &obs);
    let apf = Apf::improved(Mode::Spatial);
    assert!(apf.plan(&problem).unwrap().status.is_reached());
    c.bench_function("improved_apf_20_obstacles_spatial", |b| {
        b.iter(|| apf.plan(black_box(&problem)).unwrap())
    });
}

fn rrt_2d(c: &mut Criterion) {
    let s = Sphere::new(DVec3::new(50.0, 50.0, 0.0) * CM, CM).unwrap();
    let obs: [&dyn DistanceField; 1] = [&s];
    // A 1 cm clearance, so that the straight line (2.35 cm from the centre) is not free.
    let problem = Problem::new(
        DVec3::new(1.0, 18.0, 0.0) * CM,
        DVec3::new(60.0, 60.0, 0.0) * CM,
        &obs,
    )
    .with_clearance(0.015)
    .unwrap();
    let rrt = RrtStar::new(RrtStarOptions {
        mode: Mode::Planar,
        seed: 1,
        max_iterations: 2000,
        ..RrtStarOptions::default()
    })
    .unwrap();
    assert!(rrt.plan(&problem).unwrap().status.is_reached());
    let mut g = c.benchmark_group("rrt_star");
    g.sample_size(10);
    g.bench_function("rrt_star_experiment1_2d_2000_iterations", |b| {
        b.iter(|| rrt.plan(black_box(&problem)).unwrap())
    });
    g.finish();
}

/// Obstacle counts of the scaling benches.
const COUNTS: [usize; 5] = [1, 10, 100, 1_000, 10_000];

fn obstacle_count(c: &mut Criterion) {
    let (start, goal) = (DVec3::new(-0.15, -0.1, 0.3), DVec3::new(0.15, 0.1, 0.3));
    let apf = Apf::improved(Mode::Spatial);
    let rrt = RrtStar::new(RrtStarOptions {
        seed: 2,
        max_iterations: 200,
        ..RrtStarOptions::default()
    })
    .unwrap();
    let mut g = c.benchmark_group("obstacle_count");
    g.sample_size(10);
    for n in COUNTS {
        let fields = scan_scene(n, start, goal, 7);
        let obs: Vec<&dyn DistanceField> = fields.iter().map(|b| b.as_ref()).collect();
        let problem = Problem::new(start, goal, &obs);
        assert!(apf.plan(&problem).unwrap().status.is_reached());
        g.bench_with_input(BenchmarkId::new("improved_apf_spatial", n), &n, |b, _| {
            b.iter(|| apf.plan(black_box(&problem)).unwrap())
        });
        g.bench_with_input(
            BenchmarkId::new("rrt_star_200_iterations", n),
            &n,
            |b, _| b.iter(|| rrt.plan(black_box(&problem)).unwrap()),
        );
        // The same with the index built once outside the loop (`Problem::with_index`).
        let set = ObstacleSet::new(&obs);
        let indexed = problem.with_index(&set).unwrap();
        g.bench_with_input(
            BenchmarkId::new("improved_apf_spatial_prebuilt", n),
            &n,
            |b, _| b.iter(|| apf.plan(black_box(&indexed)).unwrap()),
        );
        g.bench_with_input(BenchmarkId::new("rrt_star_200_prebuilt", n), &n, |b, _| {
            b.iter(|| rrt.plan(black_box(&indexed)).unwrap())
        });
    }
    g.finish();
}

/// A field seen only through its distance: `segment_minimum` of it is the golden search.
struct SearchOnly<'a>(&'a dyn DistanceField);

impl DistanceField for SearchOnly<'_> {
    fn distance(&self, p: DVec3) -> f64 {
        self.0.distance(p)
    }
}

/// 64 arm-like pieces (30 cm, fixed pseudo-random directions) around each shape, closed
/// form against search; each iteration minimises all 64.
fn segment_minima(c: &mut Criterion) {
    let pole = Cylinder::new(DVec3::new(0.4, 0.0, 0.5), 0.02, 1.0).unwrap();
    let shapes: [(&str, Box<dyn DistanceField>); 5] = [
        (
            "sphere",
            Box::new(Sphere::new(DVec3::new(0.4, 0.0, 0.2), 0.05).unwrap()),
        ),
        ("ground", Box::new(Ground::new(0.0).unwrap())),
        ("pole_beside", Box::new(pole)),
        (
            "box",
            Box::new(Cuboid::new(DVec3::new(0.4, 0.0, 0.1), DVec3::new(0.1, 0.05, 0.1)).unwrap()),
        ),
        (
            "capsule",
            Box::new(
                Capsule::new(DVec3::new(0.3, -0.2, 0.3), DVec3::new(0.5, 0.2, 0.4), 0.03).unwrap(),
            ),
        ),
    ];
    let pieces: Vec<(DVec3, DVec3)> = (0..64)
        .map(|k| {
            let f = k as f64;
            let a = DVec3::new(
                0.2 + 0.004 * f,
                0.3 * (1.7 * f).sin(),
                0.2 + 0.3 * (0.9 * f).cos().abs(),
            );
            let d = DVec3::new((2.3 * f).cos(), (3.1 * f).sin(), 0.5 * (1.3 * f).sin()).normalize();
            (a, a + 0.3 * d)
        })
        .collect();
    let mut g = c.benchmark_group("segment_minimum_64");
    for (name, field) in &shapes {
        let field = field.as_ref();
        g.bench_function(BenchmarkId::new("closed_form", name), |b| {
            b.iter(|| {
                pieces
                    .iter()
                    .map(|&(a, e)| segment_minimum(field, black_box(a), e).lower_bound)
                    .fold(f64::INFINITY, f64::min)
            })
        });
        let search = SearchOnly(field);
        g.bench_function(BenchmarkId::new("golden_search", name), |b| {
            b.iter(|| {
                pieces
                    .iter()
                    .map(|&(a, e)| segment_minimum(&search, black_box(a), e).lower_bound)
                    .fold(f64::INFINITY, f64::min)
            })
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    experiment2,
    twenty_obstacles,
    rrt_2d,
    obstacle_count,
    segment_minima
);
criterion_main!(benches);
