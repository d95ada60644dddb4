//! `quintic::smooth_coupled` on the paper's experiment 2 joint path (10 waypoints, 5
//! joints, Table 1 limits) with the tool held vertical, as the pipeline runs it (`timing.motion
//! = "smooth"`), without and with the jerk limit [250, 250, 250, 375, 375] deg/s^3;
//! `quintic::smooth` on the same path without the couplings (`smooth_experiment2_free`); and
//! its scaling in the number of waypoints: seeded random-walk joint paths of 10, 50, 200
//! and 1000 waypoints with the same limits.
//!
//! `spline_scaling/iterations_K/N` runs exactly `K` subproblems (the stopping rules off), so
//! its time over `K` is the cost of one SCP iteration at `N` waypoints (plus the seed and
//! the final certificate, both linear and small). With `SPLINE_SCALING_REPORT=1` the bench
//! first prints one full default solve per size up to 200 waypoints (iterations, totals,
//! wall time), with `SPLINE_SCALING_REPORT=full` also the 1000-waypoint one (minutes).
#![allow(missing_docs)]
use std::hint::black_box;
use std::time::Instant;

use test_support::paper::{
    TABLE1_MAX_ACCELERATION_DEG as AMAX_DEG, TABLE1_MAX_VELOCITY_DEG as VMAX_DEG,
};
use test_support::unit_f64;

use criterion::{BenchmarkId, Criterion, criterion_group};
use pickup_pipeline::robot::Robot;
use pickup_pipeline::scenario::{RobotSpec, load};
use quintic::{Limits, LinearCoupling, SplineOptions, smooth, smooth_coupled};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Experiment 2's joint angles (deg): the pipeline's `plan --json` output, kept with the
/// quintic tests.
const EXPERIMENT2: &str =
    include_str!("../../crates/quintic/tests/data/experiment2_joints_deg.csv");

/// Experiment 2's scenario file (its tool orientation).
const PAPER_FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/paper/general-obstacle.toml"
);

/// Jerk limits (deg/s^3) of the jerk-limited variant.
const JMAX_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

/// Waypoint counts of the scaling bench.
const SIZES: [usize; 4] = [10, 50, 200, 1000];

/// Largest step of one joint between consecutive random-walk waypoints (deg): about the
/// steps of experiment 2 (up to 29 deg on joint 3 over 9 segments).
const WALK_STEP_DEG: f64 = 10.0;

/// Seed of the random walks.
const WALK_SEED: u64 = 9;

/// Subproblems per measured solve of the scaling bench.
const SCALING_ITERATIONS: usize = 3;

fn waypoints() -> Vec<Vec<f64>> {
    EXPERIMENT2
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .skip(1)
                .map(|c| c.trim().parse::<f64>().expect("number").to_radians())
                .collect()
        })
        .collect()
}

/// A seeded random walk of `n` waypoints in the 5 joints (rad), each step uniform in
/// `±WALK_STEP_DEG` per joint.
fn random_walk(n: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(WALK_SEED);
    let mut q = vec![0.0_f64; 5];
    let mut out = Vec::with_capacity(n);
    out.push(q.clone());
    for _ in 1..n {
        for x in &mut q {
            *x += (2.0 * unit_f64(rng.next_u64()) - 1.0) * WALK_STEP_DEG.to_radians();
        }
        out.push(q.clone());
    }
    out
}

fn table1() -> Vec<Limits> {
    VMAX_DEG
        .iter()
        .zip(AMAX_DEG)
        .map(|(v, a)| Limits::new(v.to_radians(), a.to_radians()).expect("valid"))
        .collect()
}

/// The tool held vertical, as the pipeline holds it on experiment 2 (its own
/// `tool_couplings` of the paper's arm and tool at `start`).
fn tool_couplings(start: &[f64]) -> Vec<LinearCoupling> {
    let robot = Robot::from_spec(&RobotSpec::paper()).expect("the paper's arm");
    let tool = load(std::path::Path::new(PAPER_FILE))
        .expect("the paper's scenario")
        .task
        .tool;
    pickup_pipeline::clearance_oracle::tool_couplings(&robot, tool, start).expect("couplings")
}

fn spline(c: &mut Criterion) {
    let points = waypoints();
    let couplings = tool_couplings(&points[0]);
    let limits = table1();
    let jerk: Vec<Limits> = limits
        .iter()
        .zip(JMAX_DEG)
        .map(|(l, j)| l.with_jerk(j.to_radians()).expect("valid"))
        .collect();
    let options = SplineOptions::default();
    let mut group = c.benchmark_group("spline");
    group.sample_size(10);
    for (name, limits) in [
        ("smooth_experiment2", &limits),
        ("smooth_experiment2_jerk", &jerk),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                smooth_coupled(black_box(&points), black_box(limits), &couplings, &options)
                    .expect("smooth")
            })
        });
    }
    group.bench_function("smooth_experiment2_free", |b| {
        b.iter(|| smooth(black_box(&points), black_box(&limits), &options).expect("smooth"))
    });
    group.finish();
}

/// Options that run exactly `SCALING_ITERATIONS` subproblems (unless the trust region
/// collapses, which the printed report would show).
fn fixed_iterations() -> SplineOptions {
    SplineOptions {
        max_iterations: SCALING_ITERATIONS,
        tolerance: 0.0,
        stall_tolerance: 0.0,
        ..SplineOptions::default()
    }
}

fn scaling(c: &mut Criterion) {
    let limits = table1();
    let options = fixed_iterations();
    let mut group = c.benchmark_group(format!("spline_scaling/iterations_{SCALING_ITERATIONS}"));
    group.sample_size(10);
    for n in SIZES {
        let points = random_walk(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &points, |b, p| {
            b.iter(|| smooth(black_box(p), black_box(&limits), &options).expect("smooth"))
        });
    }
    group.finish();
}

/// One full default solve per size, printed: iterations used, totals, wall time, time per
/// subproblem.
fn report() {
    let limits = table1();
    let Ok(mode) = std::env::var("SPLINE_SCALING_REPORT") else {
        return;
    };
    let full = mode == "full";
    for n in SIZES {
        if n > 200 && !full {
            continue;
        }
        let points = random_walk(n);
        let started = Instant::now();
        let s = smooth(&points, &limits, &SplineOptions::default()).expect("smooth");
        let wall = started.elapsed().as_secs_f64();
        let r = s.report();
        let c = s.counts();
        let qps = c.qp_solves.max(1) as f64;
        eprintln!(
            "smooth random walk {n} waypoints: total {:.3} s (seed {:?} {:.3} s, rest-to-rest \
             {:.3} s), {} subproblems ({} accepted), stop {:?}, {:.3} s wall, {:.1} ms per \
             subproblem; {} QPs, {:.0} rows and {:.1} interior-point iterations per QP, \
             {:.3} ms per interior-point iteration",
            s.total_duration(),
            r.seed,
            r.seed_total,
            r.rest_to_rest_total,
            r.iterations,
            r.accepted_steps,
            r.stop,
            wall,
            1e3 * wall / r.iterations.max(1) as f64,
            c.qp_solves,
            c.rows as f64 / qps,
            c.interior_point_iterations as f64 / qps,
            1e3 * wall / c.interior_point_iterations.max(1) as f64,
        );
    }
}

criterion_group!(benches, spline, scaling);

fn main() {
    report();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
