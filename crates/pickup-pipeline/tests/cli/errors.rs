//! Every error path: exit codes and messages that name the key, the value and the limit.

use crate::support::*;

#[test]
fn invalid_file_lists_every_problem_with_line_and_exit_2() {
    let file = scenario_file(
        "invalid",
        "name = \"bad\"\n[units]\nlength = \"in\"\n[task]\nstart = [1, 2, nan]\ngoal = [0.4, 0.1]\nspeed = 3\n[[obstacles]]\nshape = \"sphere\"\ncenter = [0, 0]\nradius = 0\n[timing]\npopulation = 0\n",
    );
    for cmd in ["validate", "plan", "compare"] {
        let r = pickup(&[cmd, &file]);
        assert_eq!(r.code, 2, "{cmd}: {}", r.stderr);
        for needle in [
            "line 3",
            "`units.length`",
            "`in`",
            "line 5",
            "`task.start[2]`",
            "finite",
            "line 7",
            "`task.speed`",
            "unknown key",
            "line 11",
            "`obstacles[0].radius`",
            "must be > 0",
            "found 0",
            "line 13",
            "`timing.population`",
            "[2, 10000], found 0",
        ] {
            assert!(
                r.stderr.contains(needle),
                "{cmd}: {needle:?} missing in\n{}",
                r.stderr
            );
        }
    }
}

#[test]
fn missing_file_and_syntax_error_are_exit_2() {
    let r = pickup(&["plan", "no/such/file.toml"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("cannot read"), "{}", r.stderr);
    let file = scenario_file("syntax", "[task\nstart = 1\n");
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("line 1") && r.stderr.contains("TOML syntax"),
        "{}",
        r.stderr
    );
}

const BASE: &str = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\n";

#[test]
fn start_inside_an_obstacle_names_the_key() {
    let file = scenario_file(
        "inside",
        &format!(
            "{BASE}[task]\nstart = [50, 0, 10]\ngoal = [45, 20, 0]\n[[obstacles]]\nshape = \"sphere\"\ncenter = [50, 0, 10]\nradius = 2\n"
        ),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("`task.start`") && r.stderr.contains("inside `obstacles[0]`"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("line 6"), "{}", r.stderr);
}

#[test]
fn unreachable_goal_names_the_key() {
    let file = scenario_file(
        "unreachable",
        &format!("{BASE}[task]\nstart = [59, 0, 15]\ngoal = [90, 0, 0]\n"),
    );
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("`task.goal`") && r.stderr.contains("not reachable"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("out of reach"), "{}", r.stderr);
    // The whole message speaks the file's units (cm, deg), not the kinematics' SI.
    assert!(
        r.stderr
            .contains("target (90.000, 0.000, 0.000) cm (pitch 0.000 deg)")
            && r.stderr.contains("reachable [12.000, 54.000] cm"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains(" m "), "{}", r.stderr);
}

#[test]
fn wrong_joint_count_is_reported() {
    let file = scenario_file(
        "joints",
        "[robot]\npreset = \"paper-5dof\"\nmax_velocity = [1, 2, 3]\nmax_acceleration = [1, 1, 1, 1, 1, 1]\n[task]\nstart = [0.59, 0, 0.15]\ngoal = [0.45, 0.2, 0]\n",
    );
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("expected 5 numbers, found 3"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("expected 5 numbers, found 6"),
        "{}",
        r.stderr
    );
}

#[test]
fn plan_without_robot_says_why() {
    let r = pickup(&["plan", "scenarios/paper/apf-vs-rrt-2d.toml"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("no [robot]") && r.stderr.contains("compare"),
        "{}",
        r.stderr
    );
}

#[test]
fn an_end_pose_with_the_upper_arm_in_a_box_is_invalid_naming_the_end_piece_and_obstacle() {
    // The tool is far from this block, but at the start (the arm stretched along x at the
    // shoulder's height, z = 24 cm) the upper arm runs through it: its deepest point, at
    // x = 20 cm, is 3 cm from the faces x = 17 and 23 cm (4 cm from the bottom, 5 cm from
    // y = -5 cm). At that reach there is no other elbow.
    let file = scenario_file(
        "start-arm-inside",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[[obstacles]]\nshape = \"box\"\ncenter = [20, 5, 30]\nhalf_extents = [3, 10, 10]\n"
        ),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    for part in [
        "`task.start`",
        "arm piece 2 (counted from the base)",
        "`obstacles[0]`",
        "penetration 3.0000 cm",
        "tool pitch",
    ] {
        assert!(r.stderr.contains(part), "{part}: {}", r.stderr);
    }
    // The goal's arm is clear of the block: only the start is named.
    assert!(!r.stderr.contains("`task.goal`"), "{}", r.stderr);
}

#[test]
fn a_link_collision_fails_verification_with_exit_1() {
    // The tool path stays low and far from this block, and the arm clears it at both ends,
    // but the upper arm (shoulder at z = 24 cm) sweeps through it on the way. The start is
    // at full stretch, where the whole-arm fields have no Lipschitz bound, so no replan
    // rescues it.
    let file = scenario_file(
        "link-hit",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[[obstacles]]\nshape = \"box\"\ncenter = [20, 4, 30]\nhalf_extents = [3, 2, 10]\n"
        ),
    );
    let r = pickup(&["plan", &file, "--json"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["verification"]["collision_free"], false);
    assert_eq!(j["verification"]["verified"], false);
    assert!(j["verification"]["min_clearance"].as_f64().expect("tool") > 0.0);
    assert!(
        j["verification"]["min_link_clearance"]
            .as_f64()
            .expect("link")
            < 0.0
    );
    assert!(
        r.stderr.contains("fails verification")
            && r.stderr.contains("arm piece")
            && r.stderr.contains(" cm"),
        "{}",
        r.stderr
    );
}

#[test]
fn planner_that_does_not_reach_is_exit_1() {
    let file = scenario_file(
        "budget",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[planner]\nmax_steps = 2\n"
        ),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("did not reach"), "{}", r.stderr);
}

#[test]
fn bad_command_line_is_exit_2() {
    for args in [
        vec!["fk", "--robot", "paper-5dof", "0", "0"],
        vec!["fk", "--robot", "nope.toml", "0", "0", "0", "0", "0"],
        vec!["fk", "--robot", "paper-5dof", "0", "0", "0", "0", "nan"],
        vec!["ik", "--robot", "paper-5dof", "inf", "0", "0"],
        vec![
            "plan",
            "scenarios/paper/general-obstacle.toml",
            "--timing",
            "fastest",
        ],
        vec!["frobnicate"],
    ] {
        let r = pickup(&args);
        assert_eq!(r.code, 2, "{args:?}: {} {}", r.stdout, r.stderr);
        assert!(!r.stderr.is_empty());
    }
}

#[test]
fn goal_equal_to_start_is_invalid() {
    let file = scenario_file(
        "same",
        &format!("{BASE}[task]\nstart = [59, 0, 15]\ngoal = [59, 0, 15]\n"),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("`task.goal`") && r.stderr.contains("equals the start"),
        "{}",
        r.stderr
    );
}

#[test]
fn too_many_samples_names_the_key() {
    // A 1-bit GA over [0, 3000] s can only answer 3000 s per joint-segment pair: about
    // 27 000 s of motion, 2.7e7 samples at 1 kHz, above the verification limit.
    let file = scenario_file(
        "samples",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[timing]\nmotion = \"rest-to-rest\"\nbits = 1\ntime_range = [0, 3000]\nrefine = false\n"
        ),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("output.sample_rate"), "{}", r.stderr);
}

/// A GA range that ends below a segment's exact rest-to-rest duration cannot hold a
/// feasible duration: that segment lasts its exact duration, and the console and
/// `report.json` say which ones (before, the plan stopped with "widen
/// `timing.time_range`").
#[test]
fn a_ga_range_too_short_for_a_segment_times_it_exactly_and_says_so() {
    let file = scenario_file(
        "range",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[timing]\nmotion = \"rest-to-rest\"\ntime_range = [0, 0.5]\n"
        ),
    );
    let r = pickup(&["plan", &file, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report: serde_json::Value = serde_json::from_str(&r.stdout).expect("json");
    let segments = report["segments"].as_array().expect("segments");
    let missed: Vec<&serde_json::Value> = segments
        .iter()
        .filter(|s| s["ga_missed"] == serde_json::Value::Bool(true))
        .collect();
    assert!(
        !missed.is_empty() && missed.len() < segments.len(),
        "{report}"
    );
    // Each missed segment lasts its exact duration, beyond the range; every other one the
    // GA's, within it.
    for s in segments {
        let (duration, exact) = (
            s["duration"].as_f64().unwrap(),
            s["exact_duration"].as_f64().unwrap(),
        );
        if s["ga_missed"] == serde_json::Value::Bool(true) {
            assert!(duration.to_bits() == exact.to_bits() && exact > 0.5, "{s}");
        } else {
            assert!(duration <= 0.5, "{s}");
        }
    }
    let plain = pickup(&["plan", &file]);
    assert!(
        plain
            .stdout
            .contains("ends below the exact rest-to-rest duration of")
            && plain.stdout.contains(&format!(
                "{} of {} segment(s)",
                missed.len(),
                segments.len()
            )),
        "{}",
        plain.stdout
    );
}

#[test]
fn ga_budget_and_sizes_are_bounded() {
    let file = scenario_file(
        "bounds",
        "[robot]\npreset = \"paper-5dof\"\nlink_radius = 5\n[task]\nstart = [0.59, 0, 0.15]\ngoal = [1e300, 0.2, 0]\n[output]\nsample_rate = 1e-300\n[timing]\npopulation = 10000\ngenerations = 100000\n",
    );
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 2);
    for key in [
        "`robot.link_radius`",
        "`task.goal[0]`",
        "`output.sample_rate`",
        "`timing.generations`",
    ] {
        assert!(r.stderr.contains(key), "{key} missing in {}", r.stderr);
    }
}
