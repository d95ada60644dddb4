//! The joint-space route's corner rounds ([`execute_joints`]), on scene 46 of
//! `benches/examples/chain_study.rs`: a UR5-shaped arm over the ground between two poles,
//! whose tool path collides and whose joint-space path's `smooth` motion, rounding the
//! path's corners, took an arm piece 0.6 mm into the first pole before the rounds. (The
//! default `optimal` motion of that route keeps the arm clear by itself.)

use super::*;
use crate::scenario::{self, Units};

const SCENE: &str = "[units]\nlength = \"m\"\nangle = \"deg\"\n[robot]\nconvention = \"standard\"\n\
links = [{ alpha = 90, a = 0, d = 0.089 }, { alpha = 0, a = -0.425, d = 0 }, \
{ alpha = 0, a = -0.392, d = 0 }, { alpha = 90, a = 0, d = 0.109 }, \
{ alpha = -90, a = 0, d = 0.095 }, { alpha = 0, a = 0, d = 0.082 }]\n\
max_velocity = [120, 120, 120, 150, 150, 150]\nmax_acceleration = [50, 50, 50, 75, 75, 75]\n\
link_radius = 0.03\n[task]\nstart = [-0.6191, 0.1290, 0.0500]\ngoal = [0.3134, 0.4518, 0.0500]\n\
[[obstacles]]\nshape = \"cylinder\"\ncenter = [-0.2850, 0.2143, 0.3443]\nradius = 0.0384\nheight = 0.6886\n\
[[obstacles]]\nshape = \"cylinder\"\ncenter = [0.0729, 0.4013, 0.2453]\nradius = 0.0201\nheight = 0.4906\n\
[[obstacles]]\nshape = \"ground\"\n[timing]\nmotion = \"smooth\"\n[output]\nsample_rate = 200\n";

/// The tool-free joint-space route of [`SCENE`] with `corner_rounds` rounds, and its
/// configurations (the knots of the motion) timed as `execute_joints` first times them.
fn joint_route(corner_rounds: usize) -> (Attempt, Attempt) {
    let s = scenario::parse(SCENE, "chain-46.toml", "chain-46").expect("valid");
    let spec = s.robot.as_ref().expect("robot");
    let robot = Robot::from_spec(spec).expect("chain");
    let fields = obstacle_fields(&s.obstacles).expect("fields");
    let (keys, ground) = split_obstacles(&s.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model = arm_model(&s, &robot, &refs, keys, ground).expect("model");
    let candidates = EndCandidates::new(&s, &robot);
    let ends = joint_route_ends(&candidates, &model);
    let tolerance = s.planner.path_tolerance_or_default();
    let attempt = plan_joint_route(
        &s,
        &robot,
        spec,
        &model,
        tolerance,
        &ends,
        false,
        s.planner.rrt.seed,
        &Cell::new(false),
        corner_rounds,
    )
    .expect("plans")
    .expect("a path");
    // The first timing of `execute_joints`, before any round.
    let refine = |_: &[DVec3], joints: &[Vec<f64>], split: &[bool]| {
        let next = split_where(joints, split, |a, b| midpoint(a, b));
        Ok((tool_points(&robot, &next)?, next))
    };
    let path = tool_points(&robot, &attempt.joints).expect("fk");
    let timed = time_path_within(
        &s,
        &robot,
        &model,
        path,
        attempt.joints.clone(),
        tolerance,
        true,
        false,
        &refine,
    )
    .expect("times");
    let as_they_are = finish_attempt(&s, &robot, &model, attempt.planner.clone(), timed);
    (attempt, as_they_are.expect("verifies"))
}

#[test]
fn a_smooth_motion_that_cuts_a_corner_is_split_until_clear_or_timed_rest_to_rest() {
    // No round: the motion is timed rest-to-rest along the certified edges, and says why.
    let (rest, unsplit) = joint_route(0);
    assert!(rest.verified(), "{:?}", rest.verification);
    let fallback = rest.timing.fallback.clone().expect("a fallback");
    assert_eq!(fallback.motion, Motion::RestToRest);
    assert!(
        fallback.reason.starts_with("`smooth` left")
            && fallback.reason.contains("certified edges")
            && fallback.reason.contains("obstacles[0]")
            && fallback.reason.contains("0 round(s)"),
        "{}",
        fallback.reason
    );
    // The premise: the same configurations timed as the scenario asks (`smooth`) collide
    // with the first pole.
    assert!(!unsplit.verification.collision_free());
    assert!(
        unsplit
            .verification
            .findings(Units::default())
            .iter()
            .any(|f| f.message.contains("obstacles[0]")),
        "{:?}",
        unsplit.verification
    );
    // Rest-to-rest stops at every configuration: its velocities there are zero.
    assert!(rest.timing.velocities.iter().flatten().all(|&v| v == 0.0));

    // With the rounds: split until the smooth motion clears, faster than rest-to-rest.
    let (split, _) = joint_route(MAX_CORNER_ROUNDS);
    assert!(split.verified(), "{:?}", split.verification);
    assert!(
        split.timing.fallback.is_none(),
        "{:?}",
        split.timing.fallback
    );
    // Every configuration of the rest-to-rest path is a knot of the split one, in order
    // (the rounds only insert midpoints).
    let mut knots = split.joints.iter();
    for q in &rest.joints {
        assert!(knots.any(|k| k == q), "a configuration was lost");
    }
    assert!(split.joints.len() > rest.joints.len());
    let (a, b) = (split.timing.total(), rest.timing.total());
    assert!(a < b, "smooth {a} s against rest-to-rest {b} s");
}
