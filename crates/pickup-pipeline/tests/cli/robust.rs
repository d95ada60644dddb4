//! Robust edges: extreme but valid numbers, broken pipes, failed plans as data, exit code 3
//! for I/O errors, and `--out` written all or nothing.

use std::io::Read as _;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::*;

const BASE: &str = "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\n";
const PAPER: &str = "scenarios/paper/general-obstacle.toml";

/// Wall-clock bound of one run in the test profile. The release binary takes well under a
/// second; this leaves room for a debug build on a loaded machine, not for a hang.
const WALL_LIMIT: Duration = Duration::from_secs(20);

fn paper_text() -> String {
    std::fs::read_to_string(workspace().join(PAPER)).expect("paper scenario")
}

/// Every entry of `dir` with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("read dir")
        .map(|e| {
            let e = e.expect("entry");
            let bytes = if e.path().is_dir() {
                b"<dir>".to_vec()
            } else {
                std::fs::read(e.path()).expect("read")
            };
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    out.sort();
    out
}

/// Runs `pickup args`, killed after `limit`: (exit code, stderr, wall time); the code is
/// `None` when it was killed.
fn pickup_within(args: &[&str], limit: Duration) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(args)
        .current_dir(workspace())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pickup");
    let mut stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let code = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let took = start.elapsed();
    (code, reader.join().expect("stderr reader"), took)
}

fn names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).collect()
}

#[test]
fn limits_of_1e308_with_out_finish_in_bounded_time() {
    for key in ["max_acceleration", "max_velocity"] {
        let (from, to) = match key {
            "max_acceleration" => ("[50, 50, 50, 75, 75]", "[50, 1e308, 50, 75, 75]"),
            _ => ("[120, 120, 120, 150, 150]", "[120, 1e308, 120, 150, 150]"),
        };
        let text = paper_text().replacen(&format!("{key} = {from}"), &format!("{key} = {to}"), 1);
        assert!(text.contains(to), "{key}: the edit did not apply");
        let file = scenario_file(&format!("huge-{key}"), &text);
        let out = temp_dir(&format!("huge-{key}-out")).join("out");
        let out_s = out.display().to_string();
        let (code, stderr, took) = pickup_within(&["plan", &file, "--out", &out_s], WALL_LIMIT);
        assert_eq!(
            code,
            Some(0),
            "{key}: killed or failed after {took:?}: {stderr}"
        );
        for name in [
            "report.json",
            "trajectory.csv",
            "path.svg",
            "joints.svg",
            "tool.svg",
            "ga.svg",
        ] {
            let text = std::fs::read_to_string(out.join(name)).expect(name);
            for bad in ["NaN", "inf"] {
                assert!(!text.contains(bad), "{key}: {name} contains {bad}");
            }
        }
    }
}

/// Runs `pickup args` with stdout closed before the command writes (planning takes longer
/// than closing a pipe) and returns (exit code, stderr).
fn with_closed_stdout(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(args)
        .current_dir(workspace())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pickup");
    drop(child.stdout.take());
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut stderr)
        .expect("read stderr");
    let status = child.wait().expect("wait");
    (status.code().unwrap_or(-1), stderr)
}

#[test]
fn a_broken_pipe_ends_quietly_with_the_commands_own_code() {
    let budget = scenario_file(
        "pipe-budget",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[planner]\nmax_steps = 2\n"
        ),
    );
    for (args, code) in [
        (vec!["plan", PAPER, "--json"], 0),
        (vec!["plan", PAPER], 0),
        (vec!["compare", PAPER, "--json"], 0),
        (vec!["validate", PAPER], 0),
        (vec!["plan", budget.as_str(), "--json"], 1),
    ] {
        let (got, stderr) = with_closed_stdout(&args);
        assert_eq!(got, code, "{args:?}: {stderr}");
        assert!(
            !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn stdout_on_a_full_device_is_exit_3() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return; // no /dev/full on this platform
    };
    let out = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(["plan", PAPER, "--json"])
        .current_dir(workspace())
        .stdout(full)
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("stdout"), "{stderr}");
}

#[test]
fn a_planner_failure_is_reported_as_data() {
    let file = scenario_file(
        "fail-budget",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[planner]\nmax_steps = 2\nstep = 3\n"
        ),
    );
    let out = temp_dir("fail-budget-out").join("out");
    let out_s = out.display().to_string();
    let r = pickup(&["plan", &file, "--json", "--out", &out_s]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let j = r.json();
    let file_json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report.json"))
            .expect("JSON");
    assert_eq!(j, file_json, "--json and report.json differ");
    assert_eq!(j["status"], "planner-failed");
    assert_eq!(j["planner"]["status"], "step budget spent");
    assert_eq!(j["planner"]["steps"], 2);
    let path = j["path"].as_array().expect("path");
    assert_eq!(path.len(), 3, "start and two 3 cm steps");
    let fail = &j["failures"][0];
    assert_eq!(fail["kind"], "planner-not-reached");
    assert_eq!(fail["unit"], "cm");
    // Where it stopped is the path's last point; the distance to the goal is re-computed.
    let stop = vec_f(&fail["position"]);
    assert_eq!(stop, vec_f(&path[2]));
    let gap = ((stop[0] - 45.0).powi(2) + (stop[1] - 20.0).powi(2) + stop[2].powi(2)).sqrt();
    // Both rounded to 0.001 cm: the distance from the printed stop point is within half a
    // unit of each printed digit, propagated (a distance moves at most as far as its point).
    let gap_tol = 3f64.sqrt() * HALF_CM + HALF_CM;
    assert!((f(&fail["value"]) - gap).abs() <= gap_tol, "{fail}");
    assert!(r.stderr.contains("did not reach"), "{}", r.stderr);
    crate::reports::assert_clean("planner failure stderr", &r.stderr);
    crate::reports::assert_clean("planner failure report", &r.stdout);
    // The plots that make sense: the path, nothing of a trajectory.
    assert_eq!(names(&out), ["path.svg", "report.json"]);
}

#[test]
fn an_ik_failure_names_the_path_point() {
    // The path bends outward round the sphere, beyond the arm's reach at z = 15 cm.
    let file = scenario_file(
        "fail-ik",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [58.5, 5, 15]\n[[obstacles]]\nshape = \"sphere\"\ncenter = [58.6, 2.5, 15]\nradius = 1\n[planner]\nclearance = 0\n"
        ),
    );
    let out = temp_dir("fail-ik-out").join("out");
    let out_s = out.display().to_string();
    let r = pickup(&["plan", &file, "--json", "--out", &out_s]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["status"], "ik-failed");
    let fail = &j["failures"][0];
    assert_eq!(fail["kind"], "ik-unreachable");
    let k = fail["path_point"].as_u64().expect("path point") as usize;
    let p = vec_f(&fail["position"]);
    assert_eq!(p, vec_f(&j["path"][k - 1]), "the point is path point {k}");
    // Independently: with the tool pointing down the wrist sits d5 = 9 cm above the tool,
    // and the shoulder-to-wrist distance must not exceed a2 + a3 = 54 cm (docs/PAPER.md §1;
    // the a4 = 5 cm offset points along the reach).
    let rho = p[0].hypot(p[1]) - 5.0;
    let reach = rho.hypot(p[2] + 9.0 - 24.0);
    assert!(reach > 54.0, "point {p:?} is within reach ({reach} cm)");
    assert!(
        r.stderr.contains(&format!("path point {k}")),
        "{}",
        r.stderr
    );
    // The failure speaks the file's units without float noise, in the message and the data.
    crate::reports::assert_clean("ik failure stderr", &r.stderr);
    crate::reports::assert_clean("ik failure report", &r.stdout);
    assert_eq!(names(&out), ["path.svg", "report.json"]);
}

#[test]
fn a_verification_failure_lists_each_violation_with_its_data() {
    let file = scenario_file(
        "fail-verify",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[[obstacles]]\nshape = \"box\"\ncenter = [20, 4, 30]\nhalf_extents = [3, 2, 10]\n[timing]\nmotion = \"rest-to-rest\"\n"
        ),
    );
    let out = temp_dir("fail-verify-out").join("out");
    let out_s = out.display().to_string();
    let r = pickup(&["plan", &file, "--json", "--out", &out_s]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["status"], "verification-failed");
    let failures = j["failures"].as_array().expect("failures");
    let arm = failures
        .iter()
        .find(|f| f["kind"] == "arm-clearance")
        .expect("an arm-clearance failure");
    assert_eq!(arm["obstacle"], 0);
    assert_eq!(arm["obstacle_key"], "obstacles[0]");
    assert_eq!(arm["unit"], "cm");
    assert!(arm["arm_piece"].as_u64().expect("arm piece") >= 1);
    let t = f(&arm["time"]);
    assert!(t >= 0.0 && t <= f(&j["total_time"]), "{arm}");
    // The same number reaches both fields (one division by the unit).
    let bound = f(&j["verification"]["min_link_clearance_bound"]);
    assert!(
        (f(&arm["value"]) - bound).abs() <= 1e-12 * bound.abs(),
        "{arm}"
    );
    assert!(f(&arm["value"]) < f(&arm["limit"]));
    // One list: report.json's failures carry the sentences of its violations, in order, and
    // the console's error lists the same.
    let messages: Vec<&str> = failures
        .iter()
        .map(|f| f["message"].as_str().expect("message"))
        .collect();
    let violations: Vec<&str> = j["verification"]["violations"]
        .as_array()
        .expect("violations")
        .iter()
        .map(|v| v.as_str().expect("a sentence"))
        .collect();
    assert_eq!(messages, violations);
    let console: Vec<&str> = r
        .stderr
        .lines()
        .skip_while(|l| !l.contains("fails verification"))
        .skip(1)
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(console, messages, "{}", r.stderr);
    // A failed verification still writes the whole set.
    assert_eq!(
        names(&out),
        [
            "ga.svg",
            "joints.svg",
            "limits.svg",
            "path.svg",
            "report.html",
            "report.json",
            "report.md",
            "tool.svg",
            "trajectory.csv"
        ]
    );
}

/// A GA too small to find the narrow feasible window of a segment (its exact optimum
/// 1.7616 s, within 0.5 % of the range's end, four oracle calls per joint): the failure
/// names the segment, the joint, the range and the optimum, and what to raise. (A range
/// that ends below the optimum is no failure: that segment lasts its exact duration.)
#[test]
fn a_timing_failure_names_segment_joint_and_range() {
    let file = scenario_file(
        "fail-timing",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[timing]\nmotion = \"rest-to-rest\"\ntime_range = [0, 1.77]\npopulation = 2\ngenerations = 1\n"
        ),
    );
    let r = pickup(&["plan", &file, "--json"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["status"], "timing-failed");
    let fail = &j["failures"][0];
    assert_eq!(fail["kind"], "timing-infeasible");
    assert_eq!(fail["limit"], 1.77);
    let exact = f(&fail["value"]);
    assert!(
        exact > 0.99 * 1.77 && exact <= 1.77,
        "the exact optimum lies in the range's last percent: {exact}"
    );
    assert!(fail["segment"].as_u64().is_some() && fail["joint"].as_u64().is_some());
    assert!(
        r.stderr.contains("raise `timing.population`"),
        "{}",
        r.stderr
    );
}

#[test]
fn out_onto_or_under_a_file_is_exit_3_and_touches_nothing() {
    let dir = temp_dir("out-file");
    let file = dir.join("taken");
    std::fs::write(&file, "mine").expect("file");
    for target in [file.clone(), file.join("sub"), file.join("sub/deeper")] {
        let t = target.display().to_string();
        let r = pickup(&["plan", PAPER, "--out", &t]);
        assert_eq!(r.code, 3, "{t}: {}", r.stderr);
        assert!(
            r.stderr.contains(&file.display().to_string()) && r.stderr.contains("not a directory"),
            "{t}: {}",
            r.stderr
        );
    }
    assert_eq!(snapshot(&dir), [("taken".to_string(), b"mine".to_vec())]);
}

#[test]
fn out_is_replaced_as_a_whole_set_or_left_as_it_was() {
    let parent = temp_dir("out-set");
    let out = parent.join("out");
    let out_s = out.display().to_string();
    let r = pickup(&["plan", PAPER, "--out", &out_s]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::write(out.join("notes.txt"), "mine").expect("user file");
    let earlier = snapshot(&out);
    assert_eq!(earlier.len(), 10, "nine outputs and the user's file");

    // One output name taken by a directory: exit 3, nothing changed, no temporaries.
    let csv = out.join("trajectory.csv");
    std::fs::remove_file(&csv).expect("rm");
    std::fs::create_dir(&csv).expect("dir in the way");
    let blocked = snapshot(&out);
    let r = pickup(&["plan", PAPER, "--timing", "exact", "--out", &out_s]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("trajectory.csv"), "{}", r.stderr);
    assert_eq!(
        snapshot(&out),
        blocked,
        "a refused run changed the directory"
    );
    assert_eq!(
        names(&parent),
        ["out"],
        "temporaries left beside the target"
    );

    // Unblocked, a failed plan replaces the whole set: its two files, no stale trajectory.
    std::fs::remove_dir(&csv).expect("rmdir");
    let budget = scenario_file(
        "out-set-budget",
        &format!(
            "{BASE}[task]\nstart = [59, 0, 15]\ngoal = [45, 20, 0]\n[planner]\nmax_steps = 2\n"
        ),
    );
    let r = pickup(&["plan", &budget, "--out", &out_s]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert_eq!(names(&out), ["notes.txt", "path.svg", "report.json"]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).expect("kept"),
        "mine"
    );
    assert_eq!(names(&parent), ["out"]);
}

#[test]
fn help_documents_the_exit_codes() {
    let r = pickup(&["--help"]);
    assert_eq!(r.code, 0);
    for needle in [
        "Exit codes",
        "0  success",
        "1  the plan failed",
        "2  invalid input",
        "3  I/O error",
    ] {
        assert!(
            r.stdout.contains(needle),
            "{needle:?} missing in\n{}",
            r.stdout
        );
    }
}
