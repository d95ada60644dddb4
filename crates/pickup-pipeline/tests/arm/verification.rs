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
