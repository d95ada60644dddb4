//! `timing.motion = "optimal"` on the paper's experiment 2: `quintic::optimal` from the
//! planner's joint path (10 waypoints, 5 joints, Table 1 limits) under the whole-arm
//! constraint (`clearance_oracle::ArmClearance`), the vertical tool's couplings and the
//! pipeline's verification as the certificate of every accepted step.
#![allow(missing_docs)]
use std::hint::black_box;
use std::path::PathBuf;

use apf_plan::DistanceField;
use criterion::{Criterion, criterion_group, criterion_main};
use pickup_pipeline::arm::ArmModel;
use pickup_pipeline::clearance_oracle::{ArmClearance, tool_couplings};
use pickup_pipeline::robot::Robot;
use pickup_pipeline::run::{obstacle_fields, plan};
use pickup_pipeline::scenario::{Motion, load};
use pickup_pipeline::timing::optimal_path;
use pickup_pipeline::verify::verify;

fn optimal(c: &mut Criterion) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper/general-obstacle.toml");
    let mut scenario = load(&path).expect("experiment 2 loads");
    // The planner's joint path, as `plan` hands it to the timing.
    scenario.timing.motion = Motion::RestToRest;
    let joints = plan(&scenario).expect("plans").joints;
    scenario.timing.motion = Motion::Optimal;
    let spec = scenario.robot.clone().expect("robot");
    let robot = Robot::from_spec(&spec).expect("robot");
    let fields = obstacle_fields(&scenario.obstacles).expect("fields");
    let refs: Vec<&dyn DistanceField> = fields.iter().map(AsRef::as_ref).collect();
    let model = ArmModel::new(
        robot.chain(),
        &refs,
        robot.link_radius,
        scenario.planner.clearance,
    )
    .expect("model");
    let couplings = tool_couplings(&robot, scenario.task.tool, &joints[0]).expect("couplings");
    let rate = scenario.output.sample_rate;
    // The work of one solve, for comparisons that do not depend on the machine's load.
    {
        let constraint = ArmClearance::new(&model);
        let mut certify = |s: &quintic::Spline| {
            verify(&robot, s.trajectory(), &model, rate)
                .is_ok_and(|v| v.within_limits() && v.collision_free())
        };
        let (_, spline) = optimal_path(
            &scenario.timing,
            &joints,
            &spec.limits,
            &constraint,
            &couplings,
            &mut certify,
        )
        .expect("optimal");
        let (report, counts) = (spline.report(), spline.counts());
        eprintln!(
            "optimal_experiment2: total {:.4} s, {} subproblems, {} QP solves, {} interior-point iterations, {} rows",
            spline.total_duration(),
            report.iterations,
            counts.qp_solves,
            counts.interior_point_iterations,
            counts.rows
        );
    }
    let mut group = c.benchmark_group("optimal");
    group.sample_size(10);
    group.bench_function("optimal_experiment2", |b| {
        b.iter(|| {
            // A fresh constraint per solve: its reading cache must not carry over.
            let constraint = ArmClearance::new(&model);
            let mut certify = |s: &quintic::Spline| {
                verify(&robot, s.trajectory(), &model, rate)
                    .is_ok_and(|v| v.within_limits() && v.collision_free())
            };
            optimal_path(
                &scenario.timing,
                black_box(&joints),
                &spec.limits,
                &constraint,
                &couplings,
                &mut certify,
            )
            .expect("optimal")
        })
    });
    group.finish();
}

criterion_group!(benches, optimal);
criterion_main!(benches);
