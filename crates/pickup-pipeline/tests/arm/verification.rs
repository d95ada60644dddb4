//! Verification with the arm model: the ground and self-collision are caught on executed
//! trajectories, named, and certified between samples.

use apf_plan::DistanceField;
use dh_kin::{Elbow, PitchYawTarget, Shoulder};
use glam::DVec3;
use pickup_pipeline::arm::{ArmModel, Contact, Ground};
use pickup_pipeline::robot::Robot;
use pickup_pipeline::scenario::{RobotSpec, Units};
use pickup_pipeline::verify::{verify, verify_with_probes};
use quintic::Trajectory;

use crate::independent::segment_segment;

/// A rest-to-rest trajectory (2 s per segment) through the IK of `points` on `elbow`.
fn trajectory(robot: &Robot, points: &[DVec3], elbow: Elbow) -> Trajectory {
    let arm = robot.pitch_yaw().expect("paper arm");
    let joints: Vec<Vec<f64>> = points
        .iter()
        .map(|&p| {
            arm.ik(&PitchYawTarget::vertical(p))
                .expect("reachable")
                .into_iter()
                .find(|s| s.branch.shoulder == Shoulder::Front && s.branch.elbow == elbow)
                .expect("branch")
                .q
                .to_vec()
        })
        .collect();
    Trajectory::new(&joints, &vec![2.0; points.len() - 1], None, None).expect("trajectory")
}

/// The paper arm over the ground (no obstacles) and a path from (40, -10, 0) cm to
/// (40, 10, 0) cm lifted 5 cm between its ends.
fn over_the_ground(robot: &Robot) -> (ArmModel<'_>, [DVec3; 4]) {
    let fields: &[&dyn DistanceField] = &[];
    let (start, goal) = (DVec3::new(0.40, -0.1, 0.0), DVec3::new(0.40, 0.1, 0.0));
    let model = ArmModel::new(robot.chain(), fields, 0.0, 0.0)
        .expect("model")
        .with_ground(Ground {
            height: 0.0,
            ends: [start, goal],
        })
        .expect("ground");
    let lifted = [start, start + DVec3::Z * 0.05, goal + DVec3::Z * 0.05, goal];
    (model, lifted)
}

#[test]
fn verification_catches_an_elbow_below_the_ground_and_names_it() {
    let robot = Robot::from_spec(&RobotSpec::paper()).expect("robot");
    let (model, lifted) = over_the_ground(&robot);
    // Elbow-up: clear of the ground (the tip rests on it only at the ends).
    let up = verify(
        &robot,
        &trajectory(&robot, &lifted, Elbow::Positive),
        &model,
        200.0,
    )
    .expect("verify");
    assert!(up.collision_free(), "{:?}", up.violations(Units::default()));
    // Elbow-down: the elbow is under the floor.
    let down = verify(
        &robot,
        &trajectory(&robot, &lifted, Elbow::Negative),
        &model,
        200.0,
    )
    .expect("verify");
    assert!(!down.collision_free());
    let g = down.ground.expect("ground approach");
    assert!(matches!(g.contact, Contact::Ground { .. }), "{g:?}");
    assert!(g.lower_bound <= g.slack && g.slack < 0.0);
    let text = down.violations(Units::default()).join("\n");
    assert!(
        text.contains("the ground") && text.contains("arm piece"),
        "{text}"
    );
}

#[test]
fn the_halvings_budget_only_makes_the_verdict_more_cautious() {
    // The elbow-up motion over the ground, sampled at 2 Hz: its ground slack is certified
    // between samples only by halving the intervals.
    let robot = Robot::from_spec(&RobotSpec::paper()).expect("robot");
    let (model, lifted) = over_the_ground(&robot);
    let t = trajectory(&robot, &lifted, Elbow::Positive);
    let full = verify(&robot, &t, &model, 2.0).expect("verify");
    assert!(
        full.collision_free(),
        "{:?}",
        full.violations(Units::default())
    );
    // No halvings: the same samples, the bound between them inconclusive.
    let none = verify_with_probes(&robot, &t, &model, 2.0, 0).expect("verify");
    assert!(!none.collision_free());
    let (g, h) = (none.ground.expect("ground"), full.ground.expect("ground"));
    assert!(
        g.lower_bound < 0.0 && g.lower_bound <= h.lower_bound,
        "{g:?} {h:?}"
    );
    // A budget spent early leaves a bound between the two, never a wrong verdict.
    let some = verify_with_probes(&robot, &t, &model, 2.0, 3).expect("verify");
    let s = some.ground.expect("ground");
    assert!(g.lower_bound <= s.lower_bound && s.lower_bound <= h.lower_bound);
}

#[test]
fn verification_catches_the_tool_passing_through_the_upper_arm() {
    // A straight line from (-30, 13, 5) to (30, 13, 5) cm, tool pointing down, on the
    // paper's elbow: near the base axis the folded arm's upper arm crosses the tool. (At
    // 3 cm from the axis, the example, the front shoulder cannot reach at all.)
    let robot = Robot::from_spec(&RobotSpec::paper()).expect("robot");
    let fields: [&dyn DistanceField; 0] = [];
    let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.0).expect("model");
    let line: Vec<DVec3> = (0..=60)
        .map(|k| DVec3::new(-0.30 + 0.01 * f64::from(k), 0.13, 0.05))
        .collect();
    let t = trajectory(&robot, &line, Elbow::Positive);
    let v = verify(&robot, &t, &model, 200.0).expect("verify");
    assert!(!v.collision_free());
    let c = v.self_collision.expect("self approach");
    let Contact::SelfPair { first, second } = c.contact else {
        panic!("{c:?}");
    };
    // Independent: at the closest sample the two pieces (nearly) touch.
    let q = t.sample_at(c.time).position;
    let points = robot.chain().link_points(&q).expect("fk");
    let d = segment_segment(
        points[first],
        points[first + 1],
        points[second],
        points[second + 1],
    );
    assert!(d < 1e-3, "pieces {first} and {second} are {d} m apart");
    let text = v.violations(Units::default()).join("\n");
    assert!(text.contains("itself"), "{text}");
}

#[test]
fn the_console_and_report_json_list_the_same_findings_of_a_failing_plan() {
    // Experiment 2 planned (exact rest-to-rest), then its trajectory verified again with
    // rate limits at half its largest use and a required clearance 5 mm above the tool's and the arm's
    // closest approach: the limits, the tool and the arm fail at once, the arm clear of the
    // pole (certified bound >= 0) but closer than required, the case report.json used to
    // leave out.
    let mut s = pickup_pipeline::scenario::parse(
        include_str!("../../../../scenarios/paper/general-obstacle.toml"),
        "general-obstacle.toml",
        "general-obstacle",
    )
    .expect("the paper's scenario");
    s.timing.method = pickup_pipeline::scenario::TimingMethod::Exact;
    s.timing.motion = pickup_pipeline::scenario::Motion::RestToRest;
    let mut o = pickup_pipeline::run::plan(&s).expect("experiment 2 plans");
    assert!(o.verified());
    let links = o.verification.links.expect("an obstacle");
    let tool = o.verification.tool.expect("an obstacle");
    assert!(links.lower_bound >= 0.0, "{links:?}");
    let required = tool.clearance.max(links.clearance) + 0.005;
    let fields = pickup_pipeline::run::obstacle_fields(&o.scenario.obstacles).expect("fields");
    let refs: Vec<&dyn DistanceField> = fields.iter().map(AsRef::as_ref).collect();
    // Limits at half the largest use of each: every rate ratio doubles, the worst to 2.
    let mut tight = o.robot.clone();
    let (rv, ra) = (
        o.verification.max_velocity_ratio(),
        o.verification.max_acceleration_ratio(),
    );
    assert!(rv > 0.0 && ra > 0.0);
    for v in &mut tight.max_velocity {
        *v *= 0.5 * rv;
    }
    for a in &mut tight.max_acceleration {
        *a *= 0.5 * ra;
    }
    let model =
        ArmModel::new(tight.chain(), &refs, tight.link_radius, required).expect("the model");
    let v = verify(&tight, &o.trajectory, &model, o.scenario.output.sample_rate).expect("verify");
    o.verification = v;
    o.robot = tight;
    o.scenario.planner.clearance = required;
    assert!(!o.verified());
    let ratio = o.verification.max_velocity_ratio();
    assert!((ratio - 2.0).abs() < 1e-9, "{ratio}");

    let json = pickup_pipeline::report::json(&o);
    let kinds: Vec<&str> = json.failures.iter().map(|f| f.kind.as_str()).collect();
    assert_eq!(
        kinds,
        [
            "velocity-limit",
            "acceleration-limit",
            "tool-clearance",
            "arm-clearance"
        ]
    );
    let arm = &json.failures[3];
    let (value, limit) = (arm.value.expect("value"), arm.limit.expect("limit"));
    assert!(value >= 0.0 && value < limit, "{arm:?}");
    let f = pickup_pipeline::display::Format::new(o.scenario.units);
    // The required clearance in the file's unit, as the one rounding writes it.
    assert_eq!(
        limit.to_bits(),
        f.length_number(required).to_bits(),
        "{limit}"
    );
    // The console's verdict, report.json's failures and its violations: the same sentences
    // in the same order.
    let messages: Vec<&str> = json.failures.iter().map(|f| f.message.as_str()).collect();
    assert_eq!(json.verification.violations, messages);
    let verdict = pickup_pipeline::summary::verdict(&o);
    let console: Vec<&str> = verdict
        .lines
        .iter()
        .filter_map(|l| l.strip_prefix("  - "))
        .collect();
    assert_eq!(console, messages);
    let tables = pickup_pipeline::report::tables(&o);
    let markdown = pickup_pipeline::report::markdown(&o);
    for m in &messages {
        assert!(tables.contains(m), "console tables lack: {m}");
        assert!(markdown.contains(m), "report.md lacks: {m}");
    }
}

/// The paper arm's tool, tipped by its wrist pitch joint alone (joint 4) from pointing
/// straight down: its tilt is that joint's turn, so a trajectory that tips it by `peak`
/// (rad) and back, in two 0.4 s rest-to-rest segments, tilts it exactly `peak` at 0.4 s.
fn wrist_tip(robot: &Robot, peak: f64) -> Trajectory {
    let arm = robot.pitch_yaw().expect("paper arm");
    let q = arm
        .ik(&PitchYawTarget::vertical(DVec3::new(0.40, 0.05, 0.10)))
        .expect("reachable")[0]
        .q
        .to_vec();
    let mut tipped = q.clone();
    tipped[3] += peak;
    Trajectory::new(&[q.clone(), tipped, q], &[0.4, 0.4], None, None).expect("trajectory")
}

/// The tool's tilt from straight down at `q`, by FK here.
fn tilt_by_fk(robot: &Robot, q: &[f64]) -> f64 {
    let z = robot.chain().fk(q).expect("fk").matrix3.z_axis;
    z.cross(DVec3::NEG_Z).length().atan2(z.dot(DVec3::NEG_Z))
}

#[test]
fn a_held_tools_tilt_is_sampled_certified_between_samples_and_named() {
    use pickup_pipeline::arm::HeldTool;
    use pickup_pipeline::verify::Check;
    let robot = Robot::from_spec(&RobotSpec::paper()).expect("robot");
    let fields: &[&dyn DistanceField] = &[];
    let held = |max_tilt_deg: f64| {
        ArmModel::new(robot.chain(), fields, 0.0, 0.0)
            .expect("model")
            .with_held_tool(Some(HeldTool {
                pitch: 0.0,
                max_tilt: max_tilt_deg.to_radians(),
            }))
    };
    // Tipped 1.5 deg and back, held within 2 deg: passes; the samples read the FK tilt,
    // and the certified bound is above every tilt of a dense scan.
    let t = wrist_tip(&robot, 1.5f64.to_radians());
    let v = verify(&robot, &t, &held(2.0), 100.0).expect("verify");
    assert!(v.within_limits(), "{:?}", v.violations(Units::default()));
    let tilt = v.tool_tilt.expect("held");
    let dense = (0..=8000)
        .map(|k| tilt_by_fk(&robot, &t.sample_at(0.8 * k as f64 / 8000.0).position))
        .fold(0.0f64, f64::max);
    assert!((dense - 1.5f64.to_radians()).abs() < 1e-9, "{dense}");
    assert!(tilt.upper_bound >= dense - 1e-12);
    assert!(tilt.tilt <= dense + 1e-12 && tilt.tilt > dense - 1e-6);
    assert!((tilt.time - 0.4).abs() < 1e-9, "{}", tilt.time);
    // Held within 1 deg: a violation, named, in the file's units.
    let v = verify(&robot, &t, &held(1.0), 100.0).expect("verify");
    assert!(!v.within_limits());
    let f = v.findings(Units::default());
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(f[0].check, Check::ToolTilt);
    assert_eq!(f[0].check.key(), "tool-tilt");
    assert!(
        f[0].message
            .starts_with("the tool tilts 1.500 deg from its held approach at t = 0.4000 s"),
        "{}",
        f[0].message
    );
    // Sampled at 2 Hz (t = 0, 0.5 s) with no halvings, the peak at 0.4 s is between
    // samples: inconclusive, not a pass; with halvings it is certified.
    let v = verify_with_probes(&robot, &t, &held(2.0), 2.0, 0).expect("verify");
    let f = v.findings(Units::default());
    assert_eq!(f.len(), 1, "{f:?}");
    assert!(
        f[0].message.starts_with("the tool may tilt"),
        "{}",
        f[0].message
    );
    let v = verify(&robot, &t, &held(2.0), 2.0).expect("verify");
    assert!(v.within_limits(), "{:?}", v.violations(Units::default()));
    // A free tool has no tilt reading.
    let free = ArmModel::new(robot.chain(), fields, 0.0, 0.0).expect("model");
    assert!(
        verify(&robot, &t, &free, 100.0)
            .expect("verify")
            .tool_tilt
            .is_none()
    );
}
