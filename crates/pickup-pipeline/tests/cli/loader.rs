//! The loader's edges (issue 11): integers in any base decoded once, duplicate and empty
//! keys and invalid UTF-8 located, no cascade after a bad unit, and every bound `plan`
//! checks reported by `validate` first, at the key and line that cause it.

use crate::support::*;
use test_support::paper;

const BASE: &str = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\n[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n";

/// `validate` and `plan` both reject `text` (exit 2) with every needle in the message.
fn rejected_alike(name: &str, text: &str, needles: &[&str]) {
    let file = scenario_file(name, text);
    for cmd in ["validate", "plan"] {
        let r = pickup(&[cmd, &file]);
        assert_eq!(r.code, 2, "{name} {cmd}: {}{}", r.stdout, r.stderr);
        for needle in needles {
            assert!(
                r.stderr.contains(needle),
                "{name} {cmd}: {needle:?} missing in\n{}",
                r.stderr
            );
        }
    }
}

#[test]
fn hex_seeds_are_decoded_once() {
    // 0xff was rejected as out of range; 0xdeadbeef silently became 11386607.
    for seed in ["0xff", "0xdeadbeef", "0o17", "0b101", "1_000"] {
        let text = format!("{BASE}[timing]\nseed = {seed}\n[planner]\nseed = {seed}\n");
        let r = pickup(&["validate", &scenario_file("hex", &text)]);
        assert_eq!(r.code, 0, "{seed}: {}", r.stderr);
    }
}

#[test]
fn duplicate_key_names_its_path_and_both_lines() {
    rejected_alike(
        "duplicate",
        &format!("{BASE}[planner]\nstep = 1\nstep = 2\n"),
        &[
            "line 10:1",
            "`planner.step`",
            "duplicate key",
            "first defined on line 9",
        ],
    );
}

#[test]
fn empty_key_is_reported_with_its_path() {
    rejected_alike(
        "empty-key",
        &format!("\"\" = 1\n{BASE}[planner]\n\"\" = 2\n"),
        &[
            "line 1:1: `\"\"`: unknown key",
            "line 10:1: `planner.\"\"`: unknown key",
        ],
    );
}

#[test]
fn invalid_utf8_is_reported_with_byte_and_line() {
    let path = temp_dir("utf8").join("utf8.toml");
    let mut bytes = BASE.as_bytes().to_vec();
    bytes.extend_from_slice(b"name = \"caf\xe9\"\n");
    std::fs::write(&path, &bytes).expect("write");
    let file = path.display().to_string();
    let at = BASE.len() + "name = \"caf".len();
    for cmd in ["validate", "plan"] {
        let r = pickup(&[cmd, &file]);
        assert_eq!(r.code, 2, "{}", r.stderr);
        let needle = format!("line 8:12: invalid UTF-8 at byte {at}");
        assert!(r.stderr.contains(&needle), "{needle:?} in {}", r.stderr);
    }
}

#[test]
fn bad_unit_does_not_cascade_into_unit_dependent_checks() {
    let text = "[units]\nangle = \"degrees\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = 0.5\nmax_velocity = [1, 1, 1, 1, -1]\n[task]\nstart = [0.59, 0, 0.15]\ngoal = [0.45, 0.2, 0]\ntool = { pitch = 5 }\n";
    let file = scenario_file("unit-cascade", text);
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("`units.angle`") && r.stderr.contains("`deg` or `rad`"),
        "{}",
        r.stderr
    );
    // The sign does not depend on the unit: still reported.
    assert!(
        r.stderr
            .contains("`robot.max_velocity[4]`: must be > 0, found -1"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("2 problem(s)"), "{}", r.stderr);
}

#[test]
fn negative_zero_and_subnormal_gains_are_zero() {
    rejected_alike(
        "zero-gain",
        &format!("{BASE}[planner]\nrepulsion_gain = -0.0\ninfluence = 5e-324\n"),
        &[
            "line 9:18: `planner.repulsion_gain`: must be > 0, found 0",
            "line 10:13: `planner.influence`: must be > 0, found 5e-324 cm: too small",
        ],
    );
    assert!(
        !pickup(&[
            "validate",
            &scenario_file(
                "zero-gain",
                &format!("{BASE}[planner]\nrepulsion_gain = -0.0\n")
            )
        ])
        .stderr
        .contains("-0")
    );
}

#[test]
fn step_too_long_for_the_planner_is_reported_at_load() {
    // Passed validate, then plan failed with "planner: check_resolution must be >= 1, got
    // 0.002" (no key, no line).
    rejected_alike(
        "long-step",
        &format!("{BASE}[planner]\nstep = 1e6\n"),
        &[
            "line 9:8: `planner.step`: must be <= 2000 cm",
            "found 1e6 cm",
        ],
    );
}

#[test]
fn steer_too_long_for_rrt_is_reported_at_load() {
    for (steer, found) in [("10000", "found 10000 cm"), ("1e20", "found 1e20 cm")] {
        rejected_alike(
            "long-steer",
            &format!("{BASE}[planner]\nmethod = \"rrt-star\"\nsteer = {steer}\n"),
            &["line 10:9: `planner.steer`: must be <= 2000 cm", found],
        );
    }
}

#[test]
fn too_many_samples_names_the_key_and_its_line() {
    let file = scenario_file(
        "rate",
        &format!("{BASE}[output]\nsample_rate = 100000\n[timing]\nmotion = \"rest-to-rest\"\n"),
    );
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("line 9:15: `output.sample_rate`: a ")
            && r.stderr.contains("needs more than 500000 samples"),
        "{}",
        r.stderr
    );
}

#[test]
fn ga_grid_too_fine_is_reported_at_load() {
    rejected_alike(
        "grid",
        &format!("{BASE}[timing]\nbits = 30\ntime_range = [0, 1e-4]\n"),
        &[
            "line 10:14: `timing.time_range`",
            "grid step",
            "below the minimum",
        ],
    );
}

#[test]
fn new_keys_pass_validate() {
    let text = format!(
        "{BASE}branch = \"elbow-up\"\ntool = {{ pitch = 0, hold = false }}\n[robot.max_jerk]\n"
    );
    // `[robot.max_jerk]` as a table is a type error at its own line; the array form passes.
    let r = pickup(&["validate", &scenario_file("jerk-table", &text)]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("line 10:1: `robot.max_jerk`: expected an array of numbers, found table"),
        "{}",
        r.stderr
    );
    let text = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nmax_jerk = [300, 300, 300, 400, 500]\n[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\nbranch = \"elbow-up\"\ntool = { hold = false }\n[[obstacles]]\nshape = \"ground\"\nheight = -1\n[planner]\npath_tolerance = 0.5\n[timing]\nmotion = \"optimal\"\n";
    let r = pickup(&["validate", &scenario_file("new-keys", text)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn second_ground_and_bad_tolerance_are_located() {
    rejected_alike(
        "grounds",
        &format!(
            "{BASE}[[obstacles]]\nshape = \"ground\"\n[[obstacles]]\nshape = \"ground\"\n[planner]\npath_tolerance = -1\n"
        ),
        &[
            "line 11:9: `obstacles[1].shape`: at most one ground is allowed; `obstacles[0]` is one already",
            "line 13:18: `planner.path_tolerance`: must be > 0, found -1 cm",
        ],
    );
}

fn paper_with_motion(motion: &str) -> String {
    let text = std::fs::read_to_string("scenarios/paper/general-obstacle.toml")
        .or_else(|_| std::fs::read_to_string("../../scenarios/paper/general-obstacle.toml"))
        .expect("paper scenario");
    assert!(
        text.contains("motion = \"rest-to-rest\""),
        "the paper file pins its motion"
    );
    text.replace(
        "motion = \"rest-to-rest\"",
        &format!("motion = \"{motion}\""),
    )
}

#[test]
fn optimal_motion_plans_verified_and_prints_the_lower_bound() {
    let r = pickup(&[
        "plan",
        &scenario_file("optimal", &paper_with_motion("optimal")),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("VERIFIED"), "{}", r.stdout);
    assert!(
        r.stdout.contains("motion optimal: total") && r.stdout.contains("lower bound 2.2255 s"),
        "{}",
        r.stdout
    );
}

#[test]
fn smooth_motion_on_experiment_2_is_faster_than_via_and_verified() {
    let run = |motion: &str| {
        let r = pickup(&[
            "plan",
            &scenario_file(&format!("motion-{motion}"), &paper_with_motion(motion)),
            "--json",
        ]);
        assert_eq!(r.code, 0, "{motion}: {}", r.stderr);
        r.json()
    };
    let smooth = run("smooth");
    let via = run("via");
    let total = smooth["total_time"].as_f64().expect("total");
    // A nonlinear optimiser reached 3.42 s on this path; the bar is 3.45 s.
    assert!(total <= 3.45, "smooth total {total} s");
    assert!(total < via["total_time"].as_f64().expect("via total"));
    assert_eq!(smooth["verification"]["verified"], true);
    // The tool held vertical along the whole motion (every knot keeps the couplings): 0 to
    // the report's 0.001 deg, against the 2 deg it may tilt.
    assert_eq!(smooth["verification"]["max_tool_tilt"].as_f64(), Some(0.0));
    assert_eq!(smooth["verification"]["max_tilt"].as_f64(), Some(2.0));
    // So does via: its velocities keep the couplings where the heuristic rests one joint of
    // them (it tilted the tool 1.138 deg here before).
    assert_eq!(via["verification"]["verified"], true);
    assert_eq!(via["verification"]["max_tool_tilt"].as_f64(), Some(0.0));
    let ratio = smooth["verification"]["max_acceleration_ratio"]
        .as_f64()
        .expect("ratio");
    assert!(ratio <= 1.0 + 1e-9, "acceleration ratio {ratio}");
}

#[test]
fn jerk_limits_bind_smooth_and_rest_to_rest_motion_and_are_verified() {
    let jerk = "max_acceleration = [50, 50, 50, 75, 75]       # Table 1\nmax_jerk = [250, 250, 250, 375, 375]";
    for (motion, bar) in [("smooth", 3.68), ("rest-to-rest", f64::INFINITY)] {
        let text = paper_with_motion(motion).replace(
            "max_acceleration = [50, 50, 50, 75, 75]       # Table 1",
            jerk,
        );
        assert!(text.contains("max_jerk"), "the paper file names its limits");
        let r = pickup(&[
            "plan",
            &scenario_file(&format!("jerk-{motion}"), &text),
            "--json",
            "--timing",
            "exact",
        ]);
        assert_eq!(r.code, 0, "{motion}: {}", r.stderr);
        let j = r.json();
        let total = j["total_time"].as_f64().expect("total");
        // The bar for smooth with this jerk limit: 3.68 s (an optimiser reached 3.64 s).
        assert!(total <= bar, "{motion}: {total} s");
        let ratio = j["verification"]["max_jerk_ratio"]
            .as_f64()
            .expect("a jerk ratio when max_jerk is set");
        assert!(
            ratio <= 1.0 + 1e-9 && ratio > 0.5,
            "{motion}: jerk ratio {ratio}"
        );
        assert_eq!(j["verification"]["verified"], true);
        // The tighter bound with the jerk limit: at least the bang-bang one, at most the
        // jerk-limited quintic's single piece from start to goal (each joint
        // max(15 d / 8 v, sqrt(10 d / (sqrt 3 a)), cbrt(60 d / j)), Table 1 and the file's
        // jerk written out here), and at most the total; the ratio is total over it.
        let f = |v: &serde_json::Value| v.as_f64().expect("number");
        let bound = f(&j["jerk_lower_bound_time"]);
        assert!(bound >= f(&j["lower_bound_time"]), "{motion}: {bound}");
        // Joint 3's 61.9 deg sets it, as it sets the bang-bang bound.
        assert_eq!(j["jerk_lower_bound_joint"], 3, "{motion}");
        assert!(bound <= total, "{motion}: {bound} vs {total}");
        let joints = j["joints"].as_array().expect("joints");
        let end =
            |k: usize| -> Vec<f64> { joints[k].as_array().expect("row").iter().map(f).collect() };
        let (first, last) = (end(0), end(joints.len() - 1));
        let jerks = [250.0, 250.0, 250.0, 375.0, 375.0];
        let quintic = (0..5)
            .map(|k| {
                let d = (last[k] - first[k]).abs();
                let (v, a) = (
                    paper::TABLE1_MAX_VELOCITY_DEG[k],
                    paper::TABLE1_MAX_ACCELERATION_DEG[k],
                );
                (15.0 * d / (8.0 * v))
                    .max((10.0 * d / (3f64.sqrt() * a)).sqrt())
                    .max((60.0 * d / jerks[k]).cbrt())
            })
            .fold(0.0_f64, f64::max);
        assert!(bound <= quintic + 1e-4, "{motion}: {bound} vs {quintic}");
        assert!(
            (f(&j["jerk_lower_bound_ratio"]) - total / bound).abs() <= 5e-4,
            "{motion}"
        );
        // The console says both bounds.
        let console = pickup(&[
            "plan",
            &scenario_file(&format!("jerk-{motion}"), &text),
            "--timing",
            "exact",
        ]);
        assert!(
            console
                .stdout
                .contains(&format!("; with the jerk limit {bound:.4} s (joint ")),
            "{}",
            console.stdout
        );
    }
    // Without a jerk limit, no such bound.
    let plain = scenario_file("no-jerk", &paper_with_motion("rest-to-rest"));
    let r = pickup(&["plan", &plain, "--json", "--timing", "exact"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.json().get("jerk_lower_bound_time").is_none());
    let console = pickup(&["plan", &plain, "--timing", "exact"]);
    assert!(
        console.stdout.contains("motion rest-to-rest: total "),
        "{}",
        console.stdout
    );
    assert!(
        !console.stdout.contains("with the jerk limit"),
        "{}",
        console.stdout
    );
}

#[test]
fn regression_baseline_segment_time_near_f64_max_is_rejected_at_its_key() {
    let text: String = paper_with_motion("rest-to-rest")
        .lines()
        .map(|l| {
            if l.starts_with("baseline_segment_time") {
                "baseline_segment_time = 1.7976931348623157e308\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(text.contains("e308"), "the paper file sets its baseline");
    for command in ["validate", "plan"] {
        let r = pickup(&[
            command,
            &scenario_file(&format!("baseline-{command}"), &text),
        ]);
        assert_eq!(r.code, 2, "{command}: {}", r.stderr);
        assert!(
            r.stderr.contains("`timing.baseline_segment_time`") && r.stderr.contains("3600"),
            "{command}: {}",
            r.stderr
        );
    }
}
