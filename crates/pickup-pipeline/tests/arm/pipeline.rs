//! `run::plan` with the whole arm: scenes where the tool-only path's motion hits a link,
//! ends inside obstacles, the executed path against the plan, and an independent re-check
//! of every verified output at every sample.

use glam::DVec3;
use pickup_pipeline::run::{self, Outcome};
use pickup_pipeline::scenario::{self, BranchChoice, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

use crate::independent::{capsule_clearance, point_segment};

fn scene(body: &str) -> Scenario {
    let text = format!(
        "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 1\n{body}\n\
         [timing]\nmethod = \"exact\"\n[output]\nsample_rate = 200\n"
    );
    let mut s = scenario::parse(&text, "arm.toml", "arm").expect("valid scene");
    // No ground in the model yet: elbow-down would put the elbow under the floor here.
    s.task.branch = BranchChoice::ElbowUp;
    s
}

/// Slack of the independent re-check (m): its dense sampling's step.
const RECHECK_SLACK: f64 = 3e-4;

/// Re-checks every sample of a verified outcome with this suite's own capsule distances:
/// every piece of the arm (dh-kin's link points) clear of every obstacle by the required
/// clearance, less the sampling slack. Returns the smallest clearance seen.
fn recheck(o: &Outcome) -> f64 {
    let s = &o.scenario;
    let spec = s.robot.as_ref().expect("robot");
    let mut worst = f64::INFINITY;
    for sample in o.trajectory.sample(s.output.sample_rate).expect("samples") {
        let points = o.robot.chain().link_points(&sample.position).expect("fk");
        for obstacle in &s.obstacles {
            for w in points.windows(2) {
                let c = capsule_clearance(obstacle, w[0], w[1], spec.link_radius);
                worst = worst.min(c);
                assert!(
                    c >= s.planner.clearance - RECHECK_SLACK,
                    "{}: t = {}: a piece is {c} m from {obstacle:?}",
                    s.name,
                    sample.t
                );
            }
        }
    }
    worst
}

/// The tool-only straight line's clearance to the obstacles (independent).
fn tool_line_clearance(s: &Scenario) -> f64 {
    s.obstacles
        .iter()
        .map(|o| capsule_clearance(o, s.task.start, s.task.goal, 0.0))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_tall_pole_between_base_and_path_is_avoided_by_the_whole_arm() {
    // The tool's straight line at x = 40 cm is 19 cm from the pole; the arm sweeping from
    // -27 to +27 degrees passes through it at azimuth 0.
    let s = scene(
        "[task]\nstart = [40, -20, 5]\ngoal = [40, 20, 5]\n[[obstacles]]\nshape = \"cylinder\"\ncenter = [20, 0, 20]\nradius = 1.5\nheight = 40\n[planner]\nmode = \"spatial\"\nstep = 2\n",
    );
    assert!(tool_line_clearance(&s) > 0.15);
    let o = run::plan(&s).expect("plan");
    assert!(
        o.whole_arm,
        "the tool-only motion hits the pole, so plan replans"
    );
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert!(recheck(&o) > 0.0);
    // `optimal` (the default) keeps within the path tolerance only where the file sets one
    // (scenarios/README.md); since the feasibility restoration it applies here (before, no
    // seed cleared and `smooth` timed the path), and its reported path is its own knots.
    if o.timing.fallback.is_some() || s.planner.path_tolerance.is_some() {
        assert!(o.path_deviation <= s.planner.path_tolerance_or_default());
    }
}

#[test]
fn a_sphere_at_elbow_height_is_avoided_by_the_whole_arm() {
    // The elbow of the straight path's middle configuration is at about (31, 0, 35) cm:
    // wrist 10 cm below the shoulder and 30 cm out, upper arm 19 degrees up.
    let mut s = scene(
        "[task]\nstart = [35, -15, 5]\ngoal = [35, 15, 5]\n[[obstacles]]\nshape = \"sphere\"\ncenter = [31, 0, 35]\nradius = 3\n[planner]\nmode = \"spatial\"\nstep = 2\n",
    );
    // Rest-to-rest follows the tool-only path's joint line into the sphere; `optimal` (the
    // default) bends its own motion clear without replanning.
    s.timing.motion = pickup_pipeline::scenario::Motion::RestToRest;
    assert!(tool_line_clearance(&s) > 0.2);
    let o = run::plan(&s).expect("plan");
    assert!(
        o.whole_arm,
        "the tool-only motion hits the sphere, so plan replans"
    );
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert!(recheck(&o) > 0.0);
}

#[test]
fn a_goal_whose_every_arm_pose_is_inside_an_obstacle_is_invalid_naming_the_key() {
    // The goal's forearm runs through this box (the tool itself is 4 cm below it).
    let s = scene(
        "[task]\nstart = [40, -20, 5]\ngoal = [40, 20, 5]\n[[obstacles]]\nshape = \"box\"\ncenter = [34, 17, 20]\nhalf_extents = [3, 3, 3]\n",
    );
    let problems = run::end_pose_problems(&s);
    assert_eq!(problems.len(), 1, "{problems:?}");
    let p = &problems[0];
    assert_eq!(p.key, "task.goal");
    for part in [
        "`obstacles[0]`",
        "arm piece",
        "penetration",
        " cm",
        "branch",
    ] {
        assert!(p.message.contains(part), "{part}: {}", p.message);
    }
    let e = run::plan(&s).expect_err("invalid");
    assert!(
        matches!(e, run::PipelineError::Invalid(_)),
        "invalid input (exit 2): {e}"
    );
    // With the branch free, both elbows are tried; the message says so.
    let mut auto = s;
    auto.task.branch = BranchChoice::Auto;
    let problems = run::end_pose_problems(&auto);
    assert!(
        problems.is_empty() || problems[0].message.contains("elbow-down"),
        "{problems:?}"
    );
}

#[test]
fn the_executed_tool_path_stays_within_the_path_tolerance_of_the_plan() {
    // Joint interpolation between the two ends turns the base at a steady rate: the tool
    // would follow an arc about 8 cm outside the straight line. (The example,
    // (-30, 3, 5) to (30, 3, 5) cm, passes the tool through the upper arm near the base
    // axis with the tool pointing down: the self check rejects it.)
    let mut s = scene("[task]\nstart = [35, -25, 5]\ngoal = [35, 25, 5]\n");
    s.task.branch = BranchChoice::Auto;
    // The tolerance binds rest-to-rest motion by default (`optimal`, the default motion,
    // only where the file sets it).
    s.timing.motion = pickup_pipeline::scenario::Motion::RestToRest;
    // Links as segments, as in the issue: the straight line is then clear for the arm.
    if let Some(robot) = s.robot.as_mut() {
        robot.link_radius = 0.0;
    }
    for tolerance in [None, Some(0.002)] {
        s.planner.path_tolerance = tolerance;
        let o = run::plan(&s).expect("plan");
        assert!(
            !o.whole_arm && o.verified(),
            "{tolerance:?}: {:?}",
            o.verification.violations(s.units)
        );
        let tol = s.planner.path_tolerance_or_default();
        assert!(o.path_deviation <= tol, "{} > {tol}", o.path_deviation);
        // Independent: every sample's tool point within the tolerance of the straight line.
        let mut worst = 0.0f64;
        for sample in o.trajectory.sample(s.output.sample_rate).expect("samples") {
            let tip = o.robot.tool_position(&sample.position).expect("fk");
            worst = worst.max(point_segment(tip, s.task.start, s.task.goal));
        }
        assert!(worst <= tol + 1e-9, "{worst} > {tol}");
        assert!(o.path.len() > 2, "waypoints were inserted");
    }
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

#[test]
fn every_verified_plan_passes_an_independent_recheck_at_every_sample() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut verified = 0;
    let mut replanned = 0;
    for k in 0..9 {
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        let end = |rng: &mut ChaCha8Rng, sign: f64| {
            let az = sign * uniform(rng, 20.0, 40.0).to_radians();
            let rho = uniform(rng, 32.0, 42.0);
            DVec3::new(rho * az.cos(), rho * az.sin(), uniform(rng, 0.0, 10.0))
        };
        let (a, b) = (end(&mut rng, -side), end(&mut rng, side));
        let az = uniform(&mut rng, -8.0, 8.0).to_radians();
        let r = uniform(&mut rng, 14.0, 22.0);
        let obstacle = match k % 3 {
            0 => format!(
                "shape = \"cylinder\"\ncenter = [{}, {}, 20]\nradius = {}\nheight = 40",
                r * az.cos(),
                r * az.sin(),
                uniform(&mut rng, 1.0, 2.0)
            ),
            1 => format!(
                "shape = \"box\"\ncenter = [{}, {}, {}]\nhalf_extents = [2, 2, 3]",
                r * az.cos(),
                r * az.sin(),
                uniform(&mut rng, 26.0, 32.0)
            ),
            _ => format!(
                "shape = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {}",
                r * az.cos(),
                r * az.sin(),
                uniform(&mut rng, 28.0, 40.0),
                uniform(&mut rng, 2.0, 3.5)
            ),
        };
        let s = scene(&format!(
            "[task]\nstart = [{}, {}, {}]\ngoal = [{}, {}, {}]\n[[obstacles]]\n{obstacle}\n[planner]\nmode = \"spatial\"\nstep = 2\n",
            a.x, a.y, a.z, b.x, b.y, b.z
        ));
        if !run::end_pose_problems(&s).is_empty() || !run::geometry_problems(&s).is_empty() {
            continue;
        }
        let Ok(o) = run::plan(&s) else { continue };
        if o.verified() {
            verified += 1;
            replanned += usize::from(o.whole_arm);
            recheck(&o);
        }
    }
    assert!(verified >= 5, "{verified} verified plans");
    assert!(replanned >= 2, "{replanned} whole-arm replans among them");
}
