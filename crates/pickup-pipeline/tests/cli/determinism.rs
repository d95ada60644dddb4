//! Results independent of the machine's speed: the planners stop on their deterministic
//! budgets (steps, iterations), so `planner.time_limit` (the wall-clock safety net, 60 s by
//! default) changes nothing while it is not reached; a run it does stop is reported as
//! depending on the machine's speed (`planner.stop_reason = "time-limit"` in the JSON, a
//! sentence in the text).

use serde_json::Value;

use crate::support::{pickup, scenario_file, workspace};

/// What the text reports say of a run the clock stopped.
const STOP_SENTENCE: &str = "stopped on the time limit (result depends on the machine's speed)";

/// A time limit no planner can meet (s): the clock stops the run before its first step.
const TINY_TIME_LIMIT_S: &str = "1e-9";

/// `scenarios/paper/NAME.toml` with `time_limit = LIMIT` in its `[planner]` section.
fn with_time_limit(name: &str, limit: &str) -> String {
    let file = workspace().join(format!("scenarios/paper/{name}.toml"));
    let text = std::fs::read_to_string(file).expect("paper scenario");
    assert!(
        text.contains("\n[planner]\n"),
        "{name} has a [planner] section"
    );
    let text = text.replacen(
        "\n[planner]\n",
        &format!("\n[planner]\ntime_limit = {limit}\n"),
        1,
    );
    scenario_file(&format!("det-{name}-{limit}"), &text)
}

/// The JSON without its wall-clock fields (`planning_time_s`), which are allowed to differ.
fn without_wall_clock(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.remove("planning_time_s");
            m.values_mut().for_each(without_wall_clock);
        }
        Value::Array(a) => a.iter_mut().for_each(without_wall_clock),
        _ => {}
    }
}

fn json_of(args: &[&str]) -> Value {
    let r = pickup(args);
    assert_eq!(r.code, 0, "{args:?}: {}", r.stderr);
    let mut v = r.json();
    without_wall_clock(&mut v);
    v
}

/// No key `stop_reason` anywhere in `v`.
fn no_stop_reason(v: &Value) -> bool {
    match v {
        Value::Object(m) => !m.contains_key("stop_reason") && m.values().all(no_stop_reason),
        Value::Array(a) => a.iter().all(no_stop_reason),
        _ => true,
    }
}

#[test]
fn an_unreached_time_limit_changes_no_plan_and_no_rrt_star_path() {
    for name in ["apf-vs-rrt-2d", "general-obstacle"] {
        let default = format!("scenarios/paper/{name}.toml");
        let default = default.as_str();
        let reference = json_of(&["compare", default, "--json"]);
        assert!(no_stop_reason(&reference), "{name}: {reference:#}");
        let rrt = &reference["planners"][2];
        assert_eq!(rrt["method"], "rrt-star");
        assert_eq!(rrt["status"], "reached");
        for limit in ["3600", "100.5"] {
            let file = with_time_limit(name, limit);
            let again = json_of(&["compare", &file, "--json"]);
            assert_eq!(reference, again, "{name}, time_limit = {limit}");
        }
        // And the same twice in a row.
        assert_eq!(
            reference,
            json_of(&["compare", default, "--json"]),
            "{name}"
        );
    }
    let file = with_time_limit("general-obstacle", "3600");
    let reference = json_of(&["plan", "scenarios/paper/general-obstacle.toml", "--json"]);
    assert!(no_stop_reason(&reference), "{reference:#}");
    assert_eq!(reference, json_of(&["plan", &file, "--json"]));
}

#[test]
fn a_plan_the_time_limit_stops_says_it_depends_on_the_machine() {
    let file = with_time_limit("general-obstacle", TINY_TIME_LIMIT_S);
    let r = pickup(&["plan", &file, "--json"]);
    assert_eq!(r.code, 1, "the plan fails: {}", r.stderr);
    let v = r.json();
    assert_eq!(v["status"], "planner-failed", "{v:#}");
    assert_eq!(v["planner"]["status"], "time budget spent", "{v:#}");
    assert_eq!(v["planner"]["stop_reason"], "time-limit", "{v:#}");
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains(STOP_SENTENCE), "{}", r.stderr);
    // `compare` runs every planner: each one stopped by the clock says so.
    let r = pickup(&["compare", &file, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = r.json();
    let planners = v["planners"].as_array().expect("planners");
    assert_eq!(planners.len(), 3);
    for p in planners {
        assert_eq!(p["status"], "time budget spent", "{p:#}");
        assert_eq!(p["stop_reason"], "time-limit", "{p:#}");
    }
    let r = pickup(&["compare", &file]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.stdout.matches(STOP_SENTENCE).count(), 3, "{}", r.stdout);
}

/// An arm study scene (`benches/examples/arm_scenes`, seed 19): a box at the upper arm's
/// height that the tool-only path's motion hits; the whole-arm APF does not verify, so the
/// whole-arm RRT* fallback plans the motion.
const ARM_SCENE: &str = r#"name = "arm-scene-19"
[units]
length = "cm"
[robot]
preset = "paper-5dof"
link_radius = 1
[task]
start = [37.2050, 21.1412, 2.9137]
goal = [36.9439, -13.7542, 7.9244]
branch = "elbow-up"
[[obstacles]]
shape = "box"
center = [21.6438, 0.1748, 33.3439]
half_extents = [3.7124, 3.0067, 4.5436]
[planner]
method = "improved-apf"
mode = "spatial"
step = 2
[timing]
method = "exact"
motion = "rest-to-rest"
[output]
sample_rate = 100
"#;

#[test]
fn a_whole_arm_rrt_star_motion_is_the_same_for_any_unreached_time_limit() {
    let default = scenario_file("det-arm-default", ARM_SCENE);
    let reference = json_of(&["plan", &default, "--json"]);
    assert_eq!(reference["status"], "verified", "{reference:#}");
    assert_eq!(
        reference["planner_used"], "rrt-star (whole arm, tool space)",
        "{reference:#}"
    );
    assert!(no_stop_reason(&reference), "{reference:#}");
    for limit in ["3600", "59.5"] {
        let text = ARM_SCENE.replacen(
            "[planner]\n",
            &format!("[planner]\ntime_limit = {limit}\n"),
            1,
        );
        let file = scenario_file(&format!("det-arm-{limit}"), &text);
        assert_eq!(
            reference,
            json_of(&["plan", &file, "--json"]),
            "time_limit = {limit}"
        );
    }
    assert_eq!(
        reference,
        json_of(&["plan", &default, "--json"]),
        "a second run"
    );
}
