//! End-to-end benchmarks of `pickup plan` (without file I/O): planning, IK, timing,
//! trajectory and verification. The paper's experiment 2 (one obstacle; exact timing and the
//! paper's GA; verification at 1 kHz), and the arm study's first scenes (`arm_scene_<seed>`,
//! seeds 0 to 8, three of each kind: a tall pole, a box at upper-arm height, a sphere at the
//! elbow; exact timing, 100 Hz), whose per-scene times give the median `plan` time of the
//! whole-arm scenes; and `Robot::ik_solutions` of a six-joint custom chain (`ik_solutions_six_joint`:
//! numeric IK from 65 seeds at one point, the cost of each end a custom-chain plan checks).
#![allow(missing_docs)]

#[path = "../examples/arm_scenes/mod.rs"]
mod arm_scenes;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use pickup_pipeline::robot::Robot;
use pickup_pipeline::run;
use pickup_pipeline::scenario::{self, TimingMethod};

const GENERAL: &str = include_str!("../../scenarios/paper/general-obstacle.toml");

fn pipeline(c: &mut Criterion) {
    let base = scenario::parse(GENERAL, "general-obstacle.toml", "general-obstacle")
        .expect("paper scenario");
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(30);
    group.bench_function("parse_scenario", |b| {
        b.iter(|| scenario::parse(black_box(GENERAL), "g.toml", "g").expect("valid"));
    });
    for (name, method) in [
        ("plan_experiment2_exact", TimingMethod::Exact),
        ("plan_experiment2_cosine_ga", TimingMethod::CosineGa),
    ] {
        let mut s = base.clone();
        s.timing.method = method;
        group.bench_function(name, |b| {
            b.iter(|| {
                let o = run::plan(black_box(&s)).expect("plan");
                assert!(o.verified());
                o.timing.total()
            });
        });
    }
    group.finish();
}

/// Arm-study scenes benchmarked: seeds `0..ARM_SCENES`.
const ARM_SCENES: u64 = 9;

fn arm_scenes(c: &mut Criterion) {
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    for seed in 0..ARM_SCENES {
        let Some((text, _)) = arm_scenes::scene(seed, 1.0) else {
            continue;
        };
        let s = arm_scenes::parse(&text).expect("study scene");
        group.bench_function(format!("arm_scene_{seed}"), |b| {
            b.iter(|| {
                let o = run::plan(black_box(&s)).expect("plan");
                assert!(o.verified());
                o.timing.total()
            });
        });
    }
    group.finish();
}

fn ik_solutions(c: &mut Criterion) {
    let text = format!(
        "{}[task]\nstart = [0.4, 0.3, 0.05]\ngoal = [-0.3, 0.45, 0.05]\n",
        test_support::UR5_SHAPED_ROBOT
    );
    let s = scenario::parse(&text, "six.toml", "six").expect("valid");
    let robot = Robot::from_spec(s.robot.as_ref().expect("robot")).expect("chain");
    let mut group = c.benchmark_group("pipeline");
    group.bench_function("ik_solutions_six_joint", |b| {
        b.iter(|| {
            let all = robot.ik_solutions(black_box(DVec3::new(-0.3, 0.45, 0.05)), s.task.tool);
            assert_eq!(all.len(), 8);
            all.len()
        });
    });
    group.finish();
}

criterion_group!(benches, pipeline, arm_scenes, ik_solutions);
criterion_main!(benches);
