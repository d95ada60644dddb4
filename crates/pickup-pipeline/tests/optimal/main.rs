//! `timing.motion = "optimal"` measured, not asserted against a stored number: experiment 2
//! verified within the goal of issue 9 (<= 2.30 s), the tool orientation held at every
//! output sample (re-checked here with FK), the tool point clear of the pole by this file's
//! own distance and experiment 3 reported (`quintic::optimal` against `quintic::smooth` on
//! seeded scenes is a test of `quintic` itself, in its `tests/spline_optimal.rs`).

mod checklist;

use std::path::PathBuf;

use glam::DVec3;
use pickup_pipeline::run::{Outcome, PlannerUsed, ROUTE_COMPARISON_RATIO, plan};
use pickup_pipeline::scenario::{self, Motion, Obstacle, load};
use pickup_pipeline::{report, summary};

/// Issue 9's goal for experiment 2 (s): ahead of Drake's 2.307 s.
const EXP2_GOAL_S: f64 = 2.30;
/// Experiment 2's physical lower bound (s): joint 3, 61.9 deg at 50 deg/s² (rounded down).
const EXP2_LOWER_BOUND_S: f64 = 2.2254;
/// Largest change of the tool frame's rotation matrix entries along the motion (FK
/// rounding only: the couplings are kept exactly).
const ORIENTATION_TOL: f64 = 1e-9;
/// Largest |z| deviation of the approach axis from straight down (FK rounding).
const VERTICAL_TOL: f64 = 1e-9;

fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/paper/{name}"))
}

fn plan_with(name: &str, motion: Motion) -> Outcome {
    let mut s = load(&scenario_path(name)).expect("scenario loads");
    s.timing.motion = motion;
    plan(&s).expect("plans")
}

/// The tool's tilt from vertical (the approach axis, the column of the tool frame nearest
/// the world z axis at the start) is the same at every sample; with pitch 0 the whole tool
/// frame's rotation is the start's (theta5 = theta1 keeps the yaw in the world) and the
/// approach axis points straight down.
fn assert_orientation_held(o: &Outcome) {
    let chain = o.robot.chain();
    let samples = o.trajectory.sample(o.scenario.output.sample_rate).unwrap();
    let first = chain.fk(&samples[0].position).unwrap().matrix3;
    let cols = |r: glam::DMat3| [r.x_axis, r.y_axis, r.z_axis];
    let axis = (0..3)
        .max_by(|&a, &b| cols(first)[a].z.abs().total_cmp(&cols(first)[b].z.abs()))
        .unwrap();
    let tilt = cols(first)[axis].z;
    let vertical = o.scenario.task.tool.pitch == 0.0;
    for s in &samples {
        let r = chain.fk(&s.position).unwrap().matrix3;
        let z = cols(r)[axis].z;
        assert!(
            (z - tilt).abs() <= ORIENTATION_TOL,
            "t = {}: tilt {z} vs {tilt}",
            s.t
        );
        if vertical {
            let diff = (r - first)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(
                diff <= ORIENTATION_TOL,
                "t = {}: rotation moved by {diff}",
                s.t
            );
        }
    }
    if vertical {
        assert!((tilt.abs() - 1.0).abs() <= VERTICAL_TOL, "{tilt}");
    }
}

/// The tool point's distance to every cylinder of the scene at every sample (written out
/// here, not arm.rs), required >= the scenario's clearance.
fn assert_tool_clear(o: &Outcome) {
    let samples = o.trajectory.sample(o.scenario.output.sample_rate).unwrap();
    for s in &samples {
        let p: DVec3 = o.robot.tool_position(&s.position).unwrap();
        for ob in &o.scenario.obstacles {
            if let Obstacle::Cylinder {
                center,
                radius,
                height,
            } = *ob
            {
                let radial = (p - center).truncate().length() - radius;
                let axial = (p.z - center.z).abs() - 0.5 * height;
                let d = if radial > 0.0 && axial > 0.0 {
                    radial.hypot(axial)
                } else {
                    radial.max(axial)
                };
                assert!(d >= o.scenario.planner.clearance, "t = {}: {d} m", s.t);
            }
        }
    }
}

#[test]
fn experiment_2_optimal_is_verified_within_the_goal_with_the_tool_vertical() {
    let started = std::time::Instant::now();
    let o = plan_with("general-obstacle.toml", Motion::Optimal);
    let elapsed = started.elapsed();
    let total = o.trajectory.total_duration();
    eprintln!(
        "experiment 2 optimal: {total:.4} s ({:.4} x the lower bound), {} knots, {:?}, plan {elapsed:?}",
        total / EXP2_LOWER_BOUND_S,
        o.joints.len(),
        o.timing.spline
    );
    assert!(o.verified(), "{:?}", o.verification);
    assert!(o.timing.fallback.is_none(), "{:?}", o.timing.fallback);
    assert!(total <= EXP2_GOAL_S, "{total} s");
    assert!(total >= EXP2_LOWER_BOUND_S, "{total} s beats physics");
    // The ends are the task's.
    let start = o.robot.tool_position(&o.joints[0]).unwrap();
    let goal = o.robot.tool_position(o.joints.last().unwrap()).unwrap();
    assert!((start - o.scenario.task.start).length() < 1e-9);
    assert!((goal - o.scenario.task.goal).length() < 1e-9);
    assert_orientation_held(&o);
    assert_tool_clear(&o);
    // Within 1 % of the bound: no other route is compared.
    assert!(o.replaced.is_none(), "{:?}", o.replaced);
    // Never slower than smooth through the planner's path.
    let smooth = plan_with("general-obstacle.toml", Motion::Smooth);
    assert!(total <= smooth.trajectory.total_duration());
}

#[test]
fn experiment_3_optimal_is_verified_and_not_slower_than_smooth() {
    let o = plan_with("local-minimum.toml", Motion::Optimal);
    let smooth = plan_with("local-minimum.toml", Motion::Smooth);
    let (a, b) = (
        o.trajectory.total_duration(),
        smooth.trajectory.total_duration(),
    );
    eprintln!(
        "experiment 3: optimal {a:.4} s, smooth {b:.4} s, fallback {:?}",
        o.timing.fallback
    );
    assert!(o.verified(), "{:?}", o.verification);
    assert!(a <= b, "{a} vs {b}");
    assert_orientation_held(&o);
}

/// The paper arm written out as a custom chain: its tool orientation is not a linear
/// coupling of the joints, so the default motion (`optimal`) holds the tool through the
/// constraint instead, within `task.tool.max_tilt`: no fallback, verified, the tilt
/// re-checked here by FK at every sample, the ends pointing straight down, and faster than
/// `smooth` through the planner's path. A fallback, where one happens, is named in
/// `report.json`, on the console and in the joint-times table (checked on the same outcome
/// with the fallback `smooth` gives).
#[test]
fn a_custom_chain_with_the_tool_held_runs_optimal_within_its_tilt() {
    let s = pickup_pipeline::scenario::parse(test_support::CUSTOM_ARM_SCENARIO, "<test>", "custom")
        .unwrap();
    assert_eq!(s.timing.motion, Motion::Optimal, "the default motion");
    let o = plan(&s).expect("plans");
    assert!(o.timing.fallback.is_none(), "{:?}", o.timing.fallback);
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    let max_tilt = s.task.tool.max_tilt;
    let tilt_of = |q: &[f64]| {
        let z = o.robot.chain().fk(q).unwrap().matrix3.z_axis;
        z.cross(DVec3::NEG_Z).length().atan2(z.dot(DVec3::NEG_Z))
    };
    let mut worst = 0.0f64;
    for sample in o.trajectory.sample(1000.0).unwrap() {
        worst = worst.max(tilt_of(&sample.position));
    }
    assert!(worst <= max_tilt + 1e-9, "{} deg", worst.to_degrees());
    for q in [&o.joints[0], &o.joints[o.joints.len() - 1]] {
        assert!(tilt_of(q) < 1e-6, "{}", tilt_of(q));
    }
    let reported = o.verification.tool_tilt.expect("held");
    assert!(reported.upper_bound >= worst - 1e-12);
    let mut smooth = s.clone();
    smooth.timing.motion = Motion::Smooth;
    let smooth = plan(&smooth).expect("plans");
    assert!(smooth.verified());
    let (a, b) = (o.timing.total(), smooth.timing.total());
    assert!(a < b, "optimal {a} s against smooth {b} s");

    // A fallback's rendering, on this outcome as `smooth` would give it.
    let mut fell = smooth;
    let reason = "`optimal` found no certified motion (test); timed as `smooth`".to_string();
    fell.timing.fallback = Some(pickup_pipeline::timing::MotionFallback {
        motion: Motion::Smooth,
        reason: reason.clone(),
    });
    fell.scenario.timing.motion = Motion::Optimal;
    let json = serde_json::to_value(report::json(&fell)).expect("json");
    assert_eq!(json["motion"], "smooth");
    assert_eq!(json["motion_fallback"]["asked"], "optimal");
    assert_eq!(json["motion_fallback"]["reason"], reason.as_str());
    let line = summary::motion_line(&fell);
    assert!(
        line.starts_with("motion smooth (in place of optimal): total"),
        "{line}"
    );
    let captions: Vec<String> = summary::paper_tables(&fell)
        .into_iter()
        .map(|t| t.caption)
        .collect();
    assert!(
        captions.iter().any(|c| c.contains("motion smooth,")),
        "{captions:?}"
    );
    assert!(!captions.iter().any(|c| c.contains("motion optimal")));
}

/// The arm study's seed 36 (`benches/examples/arm_scenes`, elbow-up): the whole-arm path's
/// motions pass the pole within the optimiser's 0.2 mm margin (sampled clearance +0.08 mm),
/// so no seed cleared and `optimal` fell back to `smooth` before the feasibility
/// restoration; now the restored seed is optimised, verified and faster than `smooth`.
#[test]
fn a_seed_within_the_margin_is_restored_and_optimal_applies() {
    let text = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 1\n\
        [task]\nstart = [25.2839, 18.2067, 10.0052]\ngoal = [39.1658, -17.5569, 0.6358]\n\
        branch = \"elbow-up\"\n\
        [[obstacles]]\nshape = \"cylinder\"\ncenter = [19.1644, 1.9327, 16.7818]\n\
        radius = 2.1452\nheight = 33.5635\n\
        [planner]\nmethod = \"improved-apf\"\nmode = \"spatial\"\nstep = 2\n\
        [timing]\nmethod = \"exact\"\nmotion = \"optimal\"\n[output]\nsample_rate = 100\n";
    let mut s = pickup_pipeline::scenario::parse(text, "<seed 36>", "seed-36").unwrap();
    let o = plan(&s).expect("plans");
    assert!(o.timing.fallback.is_none(), "{:?}", o.timing.fallback);
    assert!(o.verified());
    assert_eq!(
        o.timing.spline.map(|r| r.seed),
        Some(quintic::SeedKind::Restored)
    );
    assert_orientation_held(&o);
    s.timing.motion = Motion::Smooth;
    let smooth = plan(&s).expect("plans");
    assert!(smooth.verified());
    let (a, b) = (
        o.trajectory.total_duration(),
        smooth.trajectory.total_duration(),
    );
    assert!(a < b, "optimal {a} s vs smooth {b} s");
    eprintln!("seed 36: optimal (restored) {a:.4} s, smooth {b:.4} s");
}

/// A tall pole between the base and the tool's line (arm study, seed 48; elbow-up): the
/// whole-arm tool-space route verifies, but its `optimal` motion goes round the pole the long
/// way, more than `ROUTE_COMPARISON_RATIO` times the bound of its ends.
const POLE_SCENE: &str = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 1\n\
[task]\nbranch = \"elbow-up\"\nstart = [33.3275, 15.2470, 11.1729]\ngoal = [30.1069, -15.7441, 11.2276]\n\
[[obstacles]]\nshape = \"cylinder\"\ncenter = [22.4760, -0.5962, 21.9824]\nradius = 1.5337\nheight = 43.9649\n\
[planner]\nmethod = \"improved-apf\"\nmode = \"spatial\"\nstep = 2\n[timing]\nmethod = \"exact\"\n\
motion = \"optimal\"\n[output]\nsample_rate = 100\n";

#[test]
fn a_slow_optimal_motion_is_replaced_by_the_faster_held_joint_space_route() {
    let s = scenario::parse(POLE_SCENE, "pole.toml", "pole").expect("valid");
    let o = plan(&s).expect("plans");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert!(o.timing.fallback.is_none(), "{:?}", o.timing.fallback);
    assert_eq!(o.planner_used, PlannerUsed::JointSpaceHeld);
    let replaced = o
        .replaced
        .expect("the tool-space route's motion was replaced");
    assert!(
        matches!(
            replaced.planner_used,
            PlannerUsed::ToolPoint(_) | PlannerUsed::ToolSpaceArm(_)
        ),
        "{replaced:?}"
    );
    let total = o.trajectory.total_duration();
    assert!(total < replaced.total, "{total} vs {replaced:?}");
    // The replaced motion was slow against the bound of these ends (one elbow-up solution
    // per end, so the replaced route's ends too): each joint's time-optimal rest-to-rest
    // time under its limits, written out here (no jerk limit: the bang-bang time).
    let limits = &s.robot.as_ref().unwrap().limits;
    let (first, last) = (&o.joints[0], o.joints.last().unwrap());
    let bound = first
        .iter()
        .zip(last)
        .zip(limits)
        .map(|((a, b), l)| {
            let d = (b - a).abs();
            let (v, acc) = (l.velocity, l.acceleration);
            if d <= v * v / acc {
                2.0 * (d / acc).sqrt()
            } else {
                d / v + v / acc
            }
        })
        .fold(0.0_f64, f64::max);
    assert!(
        replaced.total > ROUTE_COMPARISON_RATIO * bound,
        "{replaced:?} vs {bound}"
    );
    assert!(total >= bound, "{total} s beats physics ({bound} s)");
    assert_orientation_held(&o);
    // The report and the console say what was replaced.
    let json = serde_json::to_value(report::json(&o)).expect("json");
    assert_eq!(
        json["planner_used"],
        "rrt-connect (whole arm, joint space, tool held)"
    );
    assert_eq!(
        json["replaced_route"]["planner_used"],
        replaced.planner_used.name().as_str()
    );
    let line = summary::planner_line(&o);
    assert!(line.contains("in place of"), "{line}");
    eprintln!("{line}; total {total:.4} s, bound {bound:.4} s");
    assert!(o.whole_arm);
    assert!(!o.planner.plan.stats.time_limited);
    // Same seed, same choice and motion.
    let again = plan(&s).expect("plans");
    assert_eq!(again.replaced, o.replaced);
    assert_eq!(again.joints, o.joints);
}
