//! The joint-space route's corner rounds ([`execute_joints`]) and the timing passes
//! ([`Pass`]), on scene 46 of
//! `benches/examples/chain_study.rs`: a UR5-shaped arm over the ground between two poles,
//! whose tool path collides and whose joint-space path's `smooth` motion, rounding the
//! path's corners, took an arm piece 0.6 mm into the first pole before the rounds. (The
//! default `optimal` motion of that route keeps the arm clear by itself.)

use super::*;
use crate::scenario::{self, Units};

/// A scene of the UR5-shaped arm (`test_support::UR5_SHAPED_ROBOT`, lengths in m): `rest`
/// is the file after its `[robot]` section.
fn ur5_scene(rest: &str) -> String {
    format!(
        "[units]\nlength = \"m\"\nangle = \"deg\"\n{}{rest}",
        test_support::UR5_SHAPED_ROBOT
    )
}

/// Scene 46 of the chain study (the module's docs).
fn scene() -> String {
    ur5_scene(
        "[task]\nstart = [-0.6191, 0.1290, 0.0500]\ngoal = [0.3134, 0.4518, 0.0500]\n\
[[obstacles]]\nshape = \"cylinder\"\ncenter = [-0.2850, 0.2143, 0.3443]\nradius = 0.0384\nheight = 0.6886\n\
[[obstacles]]\nshape = \"cylinder\"\ncenter = [0.0729, 0.4013, 0.2453]\nradius = 0.0201\nheight = 0.4906\n\
[[obstacles]]\nshape = \"ground\"\n[timing]\nmotion = \"smooth\"\n[output]\nsample_rate = 200\n",
    )
}

/// Runs `f` on the scenario `text` (a variant of [`scene`]), its robot, its arm model and
/// its planner's distance fields.
fn with_scene<R>(
    text: &str,
    f: impl FnOnce(&Scenario, &Robot, &ArmModel<'_>, &[&dyn DistanceField]) -> R,
) -> R {
    let s = scenario::parse(text, "chain-46.toml", "chain-46").expect("valid");
    let spec = s.robot.as_ref().expect("robot");
    let robot = Robot::from_spec(spec).expect("chain");
    let fields = obstacle_fields(&s.obstacles).expect("fields");
    let (keys, ground) = split_obstacles(&s.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model = arm_model(&s, &robot, &refs, keys, ground).expect("model");
    f(&s, &robot, &model, &refs)
}

/// Times the configurations `joints` as `execute_joints` does on its first round, on `pass`.
fn time_configurations(
    s: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    joints: &[Vec<f64>],
    pass: &Pass,
) -> Timed {
    let refine = |_: &[DVec3], joints: &[Vec<f64>], split: &[bool]| {
        let next = split_where(joints, split, |a, b| midpoint(a, b));
        Ok((tool_points(robot, &next)?, next))
    };
    let path = tool_points(robot, joints).expect("fk");
    let tolerance = s.planner.path_tolerance_or_default();
    time_path_within(
        s,
        robot,
        model,
        path,
        joints.to_vec(),
        tolerance,
        true,
        pass,
        &refine,
    )
    .expect("times")
}

/// The tool-free joint-space route of [`scene`] with `corner_rounds` rounds, and its
/// configurations (the knots of the motion) timed as `execute_joints` first times them.
fn joint_route(corner_rounds: usize) -> (Attempt, Attempt) {
    with_scene(&scene(), |s, robot, model, _| {
        let spec = s.robot.as_ref().expect("robot");
        let candidates = EndCandidates::new(s, robot);
        let ends = joint_route_ends(&candidates, model);
        let tolerance = s.planner.path_tolerance_or_default();
        let attempt = plan_joint_route(
            s,
            robot,
            spec,
            model,
            tolerance,
            &ends,
            false,
            s.planner.rrt.seed,
            &PlannerClock::new(s.planner.rrt.time_budget_s),
            corner_rounds,
        )
        .expect("plans")
        .expect("a path");
        // The first timing of `execute_joints`, before any round, with the tool free to tilt
        // as on the route.
        let free = model.clone().with_held_tool(None);
        let timed = time_configurations(s, robot, &free, &attempt.joints, &Pass::default());
        let as_they_are = finish_attempt(s, robot, &free, attempt.planner.clone(), timed);
        (attempt, as_they_are.expect("verifies"))
    })
}

#[test]
fn a_later_pass_does_not_run_optimal_again_where_it_failed_and_keeps_its_reason() {
    let (route, _) = joint_route(MAX_CORNER_ROUNDS);
    // `optimal`, the tool free between the ends (a custom chain's held tool is no linear
    // coupling of its joints).
    let text = scene()
        .replace("motion = \"smooth\"", "motion = \"optimal\"")
        .replace(
            "goal = [0.3134, 0.4518, 0.0500]\n",
            "goal = [0.3134, 0.4518, 0.0500]\ntool = { hold = false }\n",
        );
    assert!(text.contains("\"optimal\"") && text.contains("hold = false"));
    with_scene(&text, |s, robot, model, _| {
        // The first pass runs the optimiser, which applies to this route.
        let (_, _, first, _) =
            time_configurations(s, robot, model, &route.joints, &Pass::default());
        assert_eq!(
            first.ran(Motion::Optimal),
            Motion::Optimal,
            "{:?}",
            first.fallback
        );
        assert!(first.fallback.is_none(), "{:?}", first.fallback);
        // A later pass told that it failed times `smooth` without trying it, and says why
        // in the earlier pass's words.
        let earlier = MotionFallback {
            motion: Motion::Smooth,
            reason: "`optimal` found no certified motion (on an earlier pass); timed as `smooth`"
                .to_string(),
        };
        let pass = Pass {
            ranged: true,
            optimal_failed: Some(earlier.clone()),
        };
        let (_, _, later, _) = time_configurations(s, robot, model, &route.joints, &pass);
        assert_eq!(later.ran(Motion::Optimal), Motion::Smooth);
        let reason = later
            .fallback
            .as_ref()
            .map(|f| (f.motion, f.reason.as_str()));
        assert_eq!(reason, Some((Motion::Smooth, earlier.reason.as_str())));
        let (a, b) = (first.total(), later.total());
        assert!(a < b, "optimal {a} s against smooth {b} s");
    });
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

#[test]
fn a_tool_path_through_a_colliding_configuration_is_not_timed_and_would_have_collided() {
    with_scene(&scene(), |s, robot, model, refs| {
        let run = run_planner_among(s, s.planner.method, refs).expect("plans");
        assert!(run.plan.status.is_reached());
        let candidates = EndCandidates::new(s, robot);
        let ends = joint_route_ends(&candidates, model);
        let starts = ik_starts(&branches(s, robot), Some(&ends));
        let tolerance = s.planner.path_tolerance_or_default();
        let mut skipped = 0;
        for start in &starts {
            let Ok((path, joints)) = densify_plan(s, robot, &run, start, tolerance) else {
                continue;
            };
            if !passes_through_a_collision(s, model, &joints, false) {
                continue;
            }
            skipped += 1;
            // The judgement, re-checked by the verification of the motion it spares: timed
            // as the scenario asks, the path meets something.
            let timed = execute_densified(
                s,
                robot,
                model,
                run.clone(),
                start,
                (path, joints.clone()),
                (tolerance, false),
                &Pass::default(),
            )
            .expect("times");
            assert!(
                !timed.verification.collision_free(),
                "a skipped start verified: {:?}",
                timed.verification
            );
            // `optimal` moves its knots: the same configurations are not judged for it.
            let mut free = s.clone();
            free.timing.motion = Motion::Optimal;
            assert!(!passes_through_a_collision(&free, model, &joints, false));
            // With a strict tolerance only rest-to-rest keeps these configurations (a smooth
            // or via timing may insert points and solve the IK again).
            let mut rest = s.clone();
            rest.timing.motion = Motion::RestToRest;
            assert!(passes_through_a_collision(&rest, model, &joints, true));
            let mut smooth = s.clone();
            smooth.timing.motion = Motion::Smooth;
            assert!(!passes_through_a_collision(&smooth, model, &joints, true));
            // Nor are the ends (a tour leg's tool may touch the ground there): a colliding
            // configuration counts between clear ones, not at the ends.
            let clearance = ArmClearance::new(model);
            let bad = joints[1..joints.len() - 1]
                .iter()
                .find(|q| quintic::ConfigConstraint::clearance(&clearance, q) < 0.0)
                .expect("a colliding interior configuration")
                .clone();
            let good = joints[0].clone();
            assert!(quintic::ConfigConstraint::clearance(&clearance, &good) >= 0.0);
            let inside = [good.clone(), bad.clone(), good.clone()];
            assert!(passes_through_a_collision(s, model, &inside, false));
            let at_the_ends = [bad.clone(), good, bad];
            assert!(!passes_through_a_collision(s, model, &at_the_ends, false));
        }
        // The premise: this scene's tool path collides from some start.
        assert!(skipped > 0, "no start of {} was skipped", starts.len());
    });
}

/// A plan's planner runs share one safety net: each gets what the earlier runs left, none
/// gets more once it is spent (a run overshoots only to its next check), and a run it
/// stopped marks the whole plan.
#[test]
fn the_planner_runs_of_a_plan_share_one_time_limit() {
    // Exact: every amount here is a small binary fraction.
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
    let clock = PlannerClock::new(10.0);
    assert!(same(clock.left(), 10.0));
    clock.spend(4.0, false);
    assert!(same(clock.left(), 6.0));
    assert!(!clock.fired());
    // The next run stops on what is left, a little past it.
    clock.spend(6.25, true);
    assert!(same(clock.left(), 0.0));
    assert!(clock.fired());
    // Every later run gets nothing; a run that the clock did not stop leaves it fired.
    clock.spend(0.5, false);
    assert!(same(clock.left(), 0.0));
    assert!(clock.fired());
    let endless = PlannerClock::new(f64::INFINITY);
    endless.spend(1e9, false);
    assert!(same(endless.left(), f64::INFINITY));
}

/// Scene 16 of the chain study (the ground only) with rest-to-rest motion: the tool path's
/// joint paths from the chain's IK solutions at the start differ by seconds (from the first
/// solution a joint meets its range's edge and turns the long way round).
fn long_way_round() -> String {
    ur5_scene(
        "[task]\nstart = [0.0774, -0.4430, 0.0500]\ngoal = [0.5045, 0.3237, 0.0500]\n\
[[obstacles]]\nshape = \"ground\"\n[timing]\nmotion = \"rest-to-rest\"\n[output]\nsample_rate = 200\n",
    )
}

/// A custom chain's tool path is tried from its fastest start first: the plan's motion is
/// within 2 % of the fastest verified motion over every start (each timed here on its own;
/// the order by the path's rest-to-rest bound is a proxy for it), and the first IK
/// solution's is seconds slower or does not verify (the premise: IK order would have taken
/// it).
#[test]
fn a_custom_chains_tool_path_is_timed_from_its_fastest_start_first() {
    with_scene(&long_way_round(), |s, robot, model, refs| {
        let outcome = plan(s).expect("plans");
        assert!(outcome.verified());
        assert!(matches!(outcome.planner_used, PlannerUsed::ToolPoint(_)));
        let run = run_planner_among(s, s.planner.method, refs).expect("plans");
        let candidates = EndCandidates::new(s, robot);
        let ends = joint_route_ends(&candidates, model);
        let starts = ik_starts(&branches(s, robot), Some(&ends));
        let tolerance = s.planner.path_tolerance_or_default();
        let totals: Vec<Option<f64>> = starts
            .iter()
            .map(|start| {
                let d = densify_plan(s, robot, &run, start, tolerance).ok()?;
                let a = execute_densified(
                    s,
                    robot,
                    model,
                    run.clone(),
                    start,
                    d,
                    (tolerance, false),
                    &Pass::default(),
                )
                .ok()?;
                a.verified().then(|| a.timing.total())
            })
            .collect();
        let fastest = totals
            .iter()
            .flatten()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let total = outcome.timing.total();
        assert!(total <= 1.02 * fastest, "{total} against {totals:?}");
        // The premise: IK order would have taken the first start, whose motion is seconds
        // slower or (its tool swung 90 deg between two path points, a joint turning the
        // long way round) not verified at all.
        assert!(
            totals[0].is_none_or(|first| first > total + 1.0),
            "{totals:?} against {total}"
        );
    });
}
