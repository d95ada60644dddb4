//! Where the tool-only motion fails: custom chains whose first IK solution collides (a
//! planar arm whose elbow hits a sphere and a six-joint arm over the ground beside a pole
//! take the tool path from another of their solutions; across its base, the six-joint arm
//! takes the joint-space route, RRT-Connect over the whole arm's configurations), a paper-arm scene
//! that no tool-space motion solves, and a property test: every plan `pickup plan` would
//! return with exit 0 (a verified outcome) passes this suite's own re-check of the whole arm
//! at every output sample: obstacles, the ground and self-collision, with `independent`'s
//! distance code (no arm.rs).

use glam::DVec3;
use pickup_pipeline::report;
use pickup_pipeline::run::{self, Outcome, PlannerUsed};
use pickup_pipeline::scenario::{self, BranchChoice, Obstacle, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

use crate::independent::{capsule_clearance, segment_segment, signed_distance};

/// Slack of the re-check (m): its dense sampling's step and FK rounding.
const RECHECK_SLACK: f64 = 3e-4;

/// How far the tool tip may be below the ground at an end (m): `arm::GROUND_TOUCH_TOLERANCE`.
const TIP_TOUCH_SLACK: f64 = 1e-4;

/// Points of the arm polyline that no joint moves (the base column), found here by FK at
/// two configurations.
fn fixed_points(o: &Outcome) -> usize {
    let dof = o.robot.dof();
    let a = o.robot.chain().link_points(&vec![0.0; dof]).expect("fk");
    let b = o.robot.chain().link_points(&vec![0.7; dof]).expect("fk");
    a.iter()
        .zip(&b)
        .take_while(|(p, q)| (**p - **q).length() < 1e-12)
        .count()
}

/// Re-checks every output sample of a verified outcome: every arm piece (dh-kin's link
/// points, capsules of the link radius) keeps the required clearance from every obstacle;
/// with a ground, every moving point is above it by the radius and the clearance and the tool
/// tip is not below it; no two non-adjacent pieces (pieces between them longer than two
/// radii, not both in the base) closer than two radii. Returns the samples checked.
fn recheck_arm(o: &Outcome) -> usize {
    let s = &o.scenario;
    let r = o.robot.link_radius;
    let fixed = fixed_points(o);
    let mut checked = 0;
    for sample in o.trajectory.sample(s.output.sample_rate).expect("samples") {
        let p = o.robot.chain().link_points(&sample.position).expect("fk");
        let lengths: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        for obstacle in &s.obstacles {
            if let Obstacle::Ground { height } = *obstacle {
                for (k, point) in p.iter().enumerate().skip(fixed.saturating_sub(1)) {
                    let above = signed_distance(obstacle, *point);
                    if k + 1 == p.len() {
                        assert!(
                            above >= -TIP_TOUCH_SLACK,
                            "{}: tip below ground {height}",
                            s.name
                        );
                    } else {
                        assert!(
                            above - r >= s.planner.clearance - RECHECK_SLACK,
                            "{}: t = {}: point {k} is {above} m above the ground",
                            s.name,
                            sample.t
                        );
                    }
                }
                continue;
            }
            for w in p.windows(2) {
                let c = capsule_clearance(obstacle, w[0], w[1], r);
                assert!(
                    c >= s.planner.clearance - RECHECK_SLACK,
                    "{}: t = {}: a piece is {c} m from {obstacle:?}",
                    s.name,
                    sample.t
                );
            }
        }
        for i in 0..lengths.len() {
            for j in i + 2..lengths.len() {
                let between: f64 = lengths[i + 1..j].iter().sum();
                if between < 2.0 * r || j + 1 < fixed {
                    continue;
                }
                let d = segment_segment(p[i], p[i + 1], p[j], p[j + 1]);
                assert!(
                    d >= 2.0 * r - RECHECK_SLACK,
                    "{}: t = {}: pieces {i} and {j} are {d} m apart",
                    s.name,
                    sample.t
                );
            }
        }
        checked += 1;
    }
    checked
}

/// A planar three-joint custom chain (modified D-H, two 0.3 m links) whose first numeric IK
/// solution keeps the elbow on the side of a sphere: the tool's straight line is 17 cm from
/// it, that elbow passes through it.
const CUSTOM_CHAIN: &str = "[robot]\nconvention = \"modified\"\nlinks = [{ a = 0 }, { a = 0.3 }, { a = 0.3 }]\n\
max_velocity = [60, 60, 60]\nmax_acceleration = [60, 60, 60]\n[task]\nstart = [0.45, -0.2, 0]\n\
goal = [0.45, 0.2, 0]\ntool = { approach = \"free\" }\n[[obstacles]]\nshape = \"sphere\"\n\
center = [0.246, 0.172, 0]\nradius = 0.03\n[timing]\nmethod = \"exact\"\n[output]\nsample_rate = 200\n";

#[test]
fn a_custom_chain_whose_elbow_hits_a_sphere_takes_the_tool_path_on_its_other_elbow() {
    let s = scenario::parse(CUSTOM_CHAIN, "custom.toml", "custom").expect("valid");
    assert!(run::geometry_problems(&s).is_empty());
    let o = run::plan(&s).expect("plan");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    // The tool path, IK started from another of the chain's solutions than the first.
    assert_eq!(
        o.planner_used,
        PlannerUsed::ToolPoint(scenario::PlannerMethod::ImprovedApf)
    );
    let first = o.robot.path_ik(&[s.task.start], s.task.tool).expect("ik");
    let start = o.joints.first().expect("joints");
    assert!(
        first[0].iter().zip(start).any(|(a, b)| (a - b).abs() > 0.1),
        "{first:?} {start:?}"
    );
    assert!(recheck_arm(&o) > 100);
    // The plan ends where the task says (FK of the last output sample, this suite's check).
    let last = o.joints.last().expect("joints");
    assert!((o.robot.tool_position(last).expect("fk") - s.task.goal).length() < 1e-6);
}

/// The plan starts and ends where the task says (FK of its first and last joints).
fn assert_ends_at_the_task(o: &Outcome, s: &Scenario) {
    for (q, p) in [
        (o.joints.first().expect("joints"), s.task.start),
        (o.joints.last().expect("joints"), s.task.goal),
    ] {
        assert!((o.robot.tool_position(q).expect("fk") - p).length() < 1e-6);
    }
}

/// A six-joint arm of the UR5's shape (standard D-H, 3 cm links) over the ground, a pole
/// between start and goal. Of its eight solutions at the goal (`Robot::ik_solutions`), some
/// put the elbow under the ground (the only one the pipeline took before it searched for
/// several, 18 cm too low, made the file invalid); others are clear, so the task is valid,
/// and the tool path plans from one of them.
fn six_joint_arm() -> String {
    format!(
        "{}[task]\nstart = [0.4, 0.3, 0.05]\ngoal = [-0.3, 0.45, 0.05]\n\
         [[obstacles]]\nshape = \"cylinder\"\ncenter = [0.1, 0.45, 0.3]\nradius = 0.03\nheight = 0.6\n\
         [[obstacles]]\nshape = \"ground\"\n[output]\nsample_rate = 200\n",
        test_support::UR5_SHAPED_ROBOT
    )
}

#[test]
fn a_six_joint_arm_whose_first_ik_solution_is_under_the_ground_plans_on_another() {
    let s = scenario::parse(&six_joint_arm(), "six.toml", "six").expect("valid");
    // The premise, re-checked here by FK: at the goal some solutions put a moving link
    // point (not the base, not the tool tip) within the link radius of the ground, some none.
    let robot =
        pickup_pipeline::robot::Robot::from_spec(s.robot.as_ref().expect("robot")).expect("chain");
    let under: Vec<bool> = robot
        .ik_solutions(s.task.goal, s.task.tool)
        .iter()
        .map(|q| {
            let points = robot.chain().link_points(q).expect("fk");
            points[1..points.len() - 1]
                .iter()
                .any(|p| p.z < robot.link_radius)
        })
        .collect();
    assert!(
        under.iter().any(|&u| u) && under.iter().any(|&u| !u),
        "{under:?}"
    );
    let problems = run::geometry_problems(&s);
    assert!(problems.is_empty(), "{problems:?}");
    let o = run::plan(&s).expect("plan");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert!(
        matches!(o.planner_used, PlannerUsed::ToolPoint(_)),
        "{:?}",
        o.planner_used
    );
    assert!(recheck_arm(&o) > 100);
    // The ends meet the task's tool orientation (pointing down) and every sample keeps it
    // within `task.tool.max_tilt` (the motion is `optimal`, whose knots move off the path
    // points), re-checked by FK.
    for q in [&o.joints[0], &o.joints[o.joints.len() - 1]] {
        let pose = o.robot.chain().fk(q).expect("fk");
        assert!(pose.matrix3.z_axis.dot(DVec3::NEG_Z) > 1.0 - 1e-6);
    }
    let cos_max = s.task.tool.max_tilt.cos();
    for sample in o.trajectory.sample(500.0).expect("samples") {
        let pose = o.robot.chain().fk(&sample.position).expect("fk");
        assert!(
            pose.matrix3.z_axis.dot(DVec3::NEG_Z) >= cos_max - 1e-12,
            "t = {}",
            sample.t
        );
    }
    assert_ends_at_the_task(&o, &s);
}

/// The same arm over the ground alone, start and goal on either side of the base (scene 59
/// of `benches/examples/chain_study.rs`): the straight tool path passes 10 cm from the base
/// axis, where the tool cannot point down (numeric IK fails there), so the joint-space route
/// plans it, between clear solutions at the ends.
#[test]
fn a_six_joint_arm_across_its_base_takes_the_joint_space_route() {
    let text = six_joint_arm()
        .replace(
            "[[obstacles]]\nshape = \"cylinder\"\ncenter = [0.1, 0.45, 0.3]\nradius = 0.03\nheight = 0.6\n",
            "",
        )
        .replace("start = [0.4, 0.3, 0.05]", "start = [-0.229, 0.3724, 0.05]")
        .replace("goal = [-0.3, 0.45, 0.05]", "goal = [0.0143, -0.3542, 0.05]");
    let s = scenario::parse(&text, "six.toml", "six").expect("valid");
    assert_eq!(s.obstacles.len(), 1);
    assert!(run::geometry_problems(&s).is_empty());
    let o = run::plan(&s).expect("plan");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert_eq!(o.planner_used, PlannerUsed::JointSpace);
    assert!(o.whole_arm);
    assert!(recheck_arm(&o) > 100);
    let json = serde_json::to_value(report::json(&o)).expect("json");
    assert_eq!(json["planner_used"], "rrt-connect (whole arm, joint space)");
    assert_eq!(json["planner"]["method"], "rrt-connect");
    assert_ends_at_the_task(&o, &s);
}

/// The same arm with a sphere round its goal's arm (scene 35 of the chain study has such
/// an end): every one of the eight solutions collides, so the file is invalid, and the
/// diagnostic names the key, describes four solutions and counts the rest.
#[test]
fn a_six_joint_arm_whose_every_solution_at_the_goal_collides_is_invalid() {
    let text = six_joint_arm().replace(
        "[[obstacles]]\nshape = \"cylinder\"\ncenter = [0.1, 0.45, 0.3]\nradius = 0.03\nheight = 0.6\n",
        "[[obstacles]]\nshape = \"sphere\"\ncenter = [-0.3, 0.45, 0.45]\nradius = 0.3\n",
    );
    let s = scenario::parse(&text, "six.toml", "six").expect("valid");
    let problems = run::geometry_problems(&s);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert_eq!(problems[0].key, "task.goal");
    let message = &problems[0].message;
    assert!(
        message.contains("every allowed arm configuration"),
        "{message}"
    );
    assert!(message.contains("numeric solution 4 of 8"), "{message}");
    assert!(!message.contains("numeric solution 5 of 8"), "{message}");
    assert!(
        message.contains("and 4 more (`pickup ik` lists them)"),
        "{message}"
    );
    assert!(matches!(run::plan(&s), Err(run::PipelineError::Invalid(_))));
}

/// Scene 46 of the chain study: the same arm between two poles. Its tool path's arm meets the
/// first pole, so the joint-space route plans it, the tool free to tilt between the ends.
/// That path's `smooth` motion rounded a corner 0.6 mm into the pole, so the plan failed
/// verification, until the pieces where the motion meets something were split on the
/// path's certified edges and timed again (`run::MAX_CORNER_ROUNDS`). The default motion,
/// `optimal`, applies on that route (no tool orientation to hold) and is faster.
#[test]
fn a_six_joint_arms_joint_space_motion_clears_the_pole_it_would_cut_into() {
    let text = format!(
        "{}[task]\nstart = [-0.6191, 0.1290, 0.0500]\ngoal = [0.3134, 0.4518, 0.0500]\n\
         [[obstacles]]\nshape = \"cylinder\"\ncenter = [-0.2850, 0.2143, 0.3443]\nradius = 0.0384\nheight = 0.6886\n\
         [[obstacles]]\nshape = \"cylinder\"\ncenter = [0.0729, 0.4013, 0.2453]\nradius = 0.0201\nheight = 0.4906\n\
         [[obstacles]]\nshape = \"ground\"\n[output]\nsample_rate = 200\n",
        test_support::UR5_SHAPED_ROBOT
    );
    let mut s = scenario::parse(&text, "chain-46.toml", "chain-46").expect("valid");
    let optimal = run::plan(&s).expect("plan");
    s.timing.motion = scenario::Motion::Smooth;
    let smooth = run::plan(&s).expect("plan");
    for o in [&optimal, &smooth] {
        assert!(o.verified(), "{:?}", o.verification.violations(s.units));
        assert_eq!(o.planner_used, PlannerUsed::JointSpace);
        assert!(o.timing.fallback.is_none(), "{:?}", o.timing.fallback);
        assert!(recheck_arm(o) > 100);
        assert_ends_at_the_task(o, &s);
    }
    let (a, b) = (optimal.timing.total(), smooth.timing.total());
    assert!(a < b, "optimal {a} s against smooth {b} s");
    let json = serde_json::to_value(report::json(&optimal)).expect("json");
    assert_eq!(json["motion"], "optimal");
    assert!(json.get("motion_fallback").is_none());
}

/// A box at the upper arm's height that no tool-space motion on the elbow-up branch clears
/// (arm study, seed 202), timed rest-to-rest (the default `optimal` bends the tool-space
/// RRT* path's own motion clear, so the joint-space route would not be reached). The
/// joint-space search within the configurations that hold the tool passes it.
const BOX_SCENE: &str = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 1\n\
[task]\nbranch = \"elbow-up\"\nstart = [28.2739, -12.2803, 8.5081]\ngoal = [31.0433, 29.0540, 7.7544]\n\
[[obstacles]]\nshape = \"box\"\ncenter = [20.8647, 1.9562, 33.3626]\nhalf_extents = [2.8267, 2.4132, 3.8077]\n\
[planner]\nmethod = \"improved-apf\"\nmode = \"spatial\"\nstep = 2\n[timing]\nmethod = \"exact\"\n\
motion = \"rest-to-rest\"\n[output]\nsample_rate = 100\n";

#[test]
fn a_box_no_tool_space_motion_clears_is_passed_in_joint_space_tool_held_deterministically() {
    let s = scenario::parse(BOX_SCENE, "box.toml", "box").expect("valid");
    let o = run::plan(&s).expect("plan");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert_eq!(o.planner_used, PlannerUsed::JointSpaceHeld);
    assert_eq!(
        o.planner_used.name(),
        "rrt-connect (whole arm, joint space, tool held)"
    );
    assert!(o.whole_arm);
    // The tool's frame turns nowhere along the motion (FK of every output sample against
    // the start's), and its tip ends at the goal.
    let rotation = |q: &[f64]| o.robot.chain().fk(q).expect("fk").matrix3;
    let first = rotation(&o.joints[0]);
    let mut samples = 0;
    for sample in o.trajectory.sample(s.output.sample_rate).expect("samples") {
        let m = rotation(&sample.position);
        let turn = (m - first)
            .to_cols_array()
            .iter()
            .fold(0.0_f64, |a, x| a.max(x.abs()));
        assert!(turn <= 1e-9, "t = {}: the tool turned by {turn}", sample.t);
        samples += 1;
    }
    assert!(samples > 50);
    let last = o.joints.last().expect("joints");
    assert!((o.robot.tool_position(last).expect("fk") - s.task.goal).length() < 1e-6);
    assert!(recheck_arm(&o) > 50);
    // The executed tool path follows the reported path within the tolerance.
    assert!(o.path_deviation <= s.planner.path_tolerance_or_default() + 1e-9);
    // Same seed, same motion.
    let again = run::plan(&s).expect("plan");
    assert_eq!(again.joints, o.joints);
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

/// Seeded scenes that block the links (poles, boxes, spheres at the elbow's height), with the
/// ground at z = 0 and 1.5 cm links.
fn property_scene(rng: &mut ChaCha8Rng, k: usize) -> Scenario {
    let side = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    let end = |rng: &mut ChaCha8Rng, sign: f64| {
        let az = sign * uniform(rng, 20.0, 40.0).to_radians();
        let rho = uniform(rng, 32.0, 42.0);
        DVec3::new(rho * az.cos(), rho * az.sin(), uniform(rng, 0.0, 10.0))
    };
    let (a, b) = (end(rng, -side), end(rng, side));
    let az = uniform(rng, -8.0, 8.0).to_radians();
    let r = uniform(rng, 14.0, 22.0);
    let obstacle = match k % 3 {
        0 => format!(
            "shape = \"cylinder\"\ncenter = [{}, {}, 20]\nradius = {}\nheight = 40",
            r * az.cos(),
            r * az.sin(),
            uniform(rng, 1.0, 2.0)
        ),
        1 => format!(
            "shape = \"box\"\ncenter = [{}, {}, {}]\nhalf_extents = [2, 2, 3]",
            r * az.cos(),
            r * az.sin(),
            uniform(rng, 26.0, 32.0)
        ),
        _ => format!(
            "shape = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {}",
            r * az.cos(),
            r * az.sin(),
            uniform(rng, 28.0, 40.0),
            uniform(rng, 2.0, 3.5)
        ),
    };
    let text = format!(
        "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 1.5\n\
         [task]\nstart = [{}, {}, {}]\ngoal = [{}, {}, {}]\n[[obstacles]]\n{obstacle}\n\
         [[obstacles]]\nshape = \"ground\"\nheight = 0\n[planner]\nmode = \"spatial\"\nstep = 2\n\
         [timing]\nmethod = \"exact\"\n[output]\nsample_rate = 200\n",
        a.x, a.y, a.z, b.x, b.y, b.z
    );
    let mut s = scenario::parse(&text, "property.toml", "property").expect("valid scene");
    s.task.branch = BranchChoice::Auto;
    s
}

#[test]
fn every_plan_with_exit_0_passes_an_independent_whole_arm_recheck_at_every_sample() {
    let mut rng = ChaCha8Rng::seed_from_u64(88);
    let (mut verified, mut whole_arm, mut samples) = (0, 0, 0);
    for k in 0..9 {
        let s = property_scene(&mut rng, k);
        if !run::geometry_problems(&s).is_empty() {
            continue;
        }
        let Ok(o) = run::plan(&s) else { continue };
        // `pickup plan` exits 0 exactly when the outcome is verified.
        if o.verified() {
            verified += 1;
            whole_arm += usize::from(o.planner_used.is_whole_arm());
            samples += recheck_arm(&o);
        }
    }
    assert!(verified >= 5, "{verified} verified plans");
    assert!(whole_arm >= 2, "{whole_arm} whole-arm replans among them");
    assert!(samples > 1000, "{samples} samples re-checked");
}

/// The text of the leg from ball 0 to ball 2 of `scenarios/tour/six-joint-field.toml`,
/// `tool` its `task.tool`.
fn six_joint_leg(tool: &str) -> String {
    format!(
        "{}[task]\nstart = [0.5, 0.1, 0.05]\ngoal = [-0.45, 0.2, 0.05]\ntool = {tool}\n\
         [[obstacles]]\nshape = \"ground\"\n\
         [[obstacles]]\nshape = \"box\"\ncenter = [0.0, -0.5, 0.05]\nhalf_extents = [0.06, 0.06, 0.05]\n\
         [timing]\nmotion = \"smooth\"\n[output]\nsample_rate = 100\n",
        test_support::UR5_SHAPED_ROBOT
    )
}

/// That leg with the tool held (the default): its path reaches joint 1's +180 deg limit
/// and the numeric IK turns the arm over between two path points 0.03 mm apart (twice), so
/// the tool tilts about 90 deg on the way. Verification says so ("tool-tilt"), and the
/// tilt is re-checked here by FK at the samples.
#[test]
fn a_leg_that_turns_the_arm_over_fails_on_the_held_tools_tilt() {
    let s = scenario::parse(&six_joint_leg("{ hold = true }"), "leg.toml", "leg").expect("valid");
    let v = run::Verticals {
        lift: 0.08,
        descent: 0.08,
    };
    let o = run::plan_leg(&s, v).expect("plan");
    assert!(!o.verified());
    let findings = o.verification.findings(s.units);
    let tilt = findings
        .iter()
        .find(|f| f.check == pickup_pipeline::verify::Check::ToolTilt)
        .expect("a tilt finding");
    assert!(
        tilt.message.contains("from its held approach"),
        "{}",
        tilt.message
    );
    let worst = o
        .trajectory
        .sample(100.0)
        .expect("samples")
        .iter()
        .map(|x| {
            let z = o.robot.chain().fk(&x.position).expect("fk").matrix3.z_axis;
            z.cross(DVec3::NEG_Z).length().atan2(z.dot(DVec3::NEG_Z))
        })
        .fold(0.0f64, f64::max);
    assert!(worst > 1.0, "{} deg", worst.to_degrees());
    let reported = o.verification.tool_tilt.expect("held").tilt;
    assert!(
        (reported - worst).abs() < 1e-9,
        "{reported} against {worst}"
    );
}

/// The same leg with the tool free between the balls (as the tour file has it; 8 cm straight
/// up, across, 8 cm straight down, `smooth`): its one start's spline swung 0.002 deg past
/// joint 1's +180 deg limit, so the leg failed verification. No other start exists for a
/// leg (it must start in the place's configuration), so that start is timed again with the
/// motion kept within the joints' ranges, and verifies.
#[test]
fn a_leg_whose_smooth_motion_swings_past_a_joint_limit_is_timed_within_the_ranges() {
    let text = six_joint_leg("{ hold = false }");
    let s = scenario::parse(&text, "leg.toml", "leg").expect("valid");
    let v = run::Verticals {
        lift: 0.08,
        descent: 0.08,
    };
    let o = run::plan_leg(&s, v).expect("plan");
    assert!(o.verified(), "{:?}", o.verification.violations(s.units));
    assert!(recheck_arm(&o) > 100);
    // Re-checked here: every joint within its limits at every sample.
    for sample in o.trajectory.sample(200.0).expect("samples") {
        for (q, joint) in sample.position.iter().zip(o.robot.chain().joints()) {
            assert!(*q >= joint.min - 1e-9 && *q <= joint.max + 1e-9, "{q}");
        }
    }
}
