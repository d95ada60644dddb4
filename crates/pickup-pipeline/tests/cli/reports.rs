//! What `plan`, `fk` and `ik` show a person: messages and tables in the file's units without
//! float noise, plots within their size budget, `report.md` as Markdown, `report.html`
//! offline, the honest baseline comparison, and the `--free` hint.

use std::process::Command;
use std::time::{Duration, Instant};

use test_support::{assert_close, paper, parse_csv};

use crate::support::*;

/// Experiment 2 written in millimetres (every length times 10, the repulsion gain in mm³).
fn experiment_2_in_mm() -> String {
    let text = experiment_2();
    let out = text
        .replace("length = \"cm\"", "length = \"mm\"")
        .replace("start = [59, 0, 15]", "start = [590, 0, 150]")
        .replace("goal = [45, 20, 0]", "goal = [450, 200, 0]")
        .replace("center = [53, 10, 20]", "center = [530, 100, 200]")
        .replace("radius = 1\n", "radius = 10\n")
        .replace("height = 40", "height = 400")
        .replace("step = 3\n", "step = 30\n")
        .replace("repulsion_gain = 20.5", "repulsion_gain = 20500")
        .replace("influence = 4\n", "influence = 40\n");
    assert_ne!(out, text);
    out
}

/// Runs `plan FILE --out DIR EXTRA..` (which must succeed) and returns DIR.
fn plan_out(name: &str, file: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = temp_dir(name).join("r");
    let mut args = vec!["plan", file, "--out", out.to_str().expect("utf-8")];
    args.extend_from_slice(extra);
    let r = pickup(&args);
    assert_eq!(r.code, 0, "{name}: {}", r.stderr);
    out
}

/// Experiment 2's file text.
fn experiment_2() -> String {
    std::fs::read_to_string(workspace().join(EXP2)).expect("experiment 2")
}

const EXP2: &str = "scenarios/paper/general-obstacle.toml";

/// Float noise in text: a number with ten or more decimals.
fn long_decimals(text: &str) -> Option<String> {
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'.' && i > 0 && b[i - 1].is_ascii_digit() {
            let run = b[i + 1..].iter().take_while(|c| c.is_ascii_digit()).count();
            if run >= 10 {
                let start = i.saturating_sub(8);
                return Some(text[start..(i + 1 + run).min(text.len())].to_string());
            }
            i += run + 1;
        } else {
            i += 1;
        }
    }
    None
}

/// `inf`, `NaN` or `-0.0`-style tokens in text (words such as "infeasible" are fine).
fn non_numbers(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
        .filter(|w| {
            let w = w.trim_end_matches('.');
            matches!(
                w.to_ascii_lowercase().as_str(),
                "inf" | "-inf" | "nan" | "infinity" | "-infinity"
            ) || (w.starts_with("-0") && w[1..].chars().all(|c| c == '0' || c == '.'))
        })
        .map(str::to_string)
        .collect()
}

/// Float noise of any kind: a run of [`NOISE_DIGITS`] or more digits (with or without a
/// decimal point inside it, as `0.30000000000000004` or `58999999999999996`).
fn digit_run(text: &str) -> Option<String> {
    let mut run = String::new();
    for c in text.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || (c == '.' && !run.is_empty()) {
            run.push(c);
        } else {
            if run.chars().filter(char::is_ascii_digit).count() >= NOISE_DIGITS {
                return Some(run);
            }
            run.clear();
        }
    }
    None
}

/// Digits in a row that only float noise produces (an f64 prints at most 17 significant
/// digits; the reports keep 9 or fewer).
const NOISE_DIGITS: usize = 15;

pub(crate) fn assert_clean(what: &str, text: &str) {
    assert!(
        digit_run(text).is_none(),
        "{what}: a run of {NOISE_DIGITS}+ digits {:?}",
        digit_run(text)
    );
    assert!(
        long_decimals(text).is_none(),
        "{what}: float noise {:?}\n{text}",
        long_decimals(text)
    );
    let bad = non_numbers(text);
    assert!(bad.is_empty(), "{what}: {bad:?}\n{text}");
}

/// The rows of the console table that follows the line starting with `caption`.
fn table_after<'a>(text: &'a str, caption: &str) -> Vec<Vec<&'a str>> {
    text.lines()
        .skip_while(|l| !l.starts_with(caption))
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect()
}

#[test]
fn the_noise_checks_catch_float_noise_and_pass_printed_values() {
    for noisy in [
        "x 0.30000000000000004",
        "[58.99999999999999, 0]",
        "1e-17 58999999999999996",
    ] {
        assert!(
            digit_run(noisy).is_some() || long_decimals(noisy).is_some(),
            "{noisy}"
        );
    }
    assert!(digit_run("[58.99999999999999, 0]").is_some());
    assert_eq!(non_numbers("min clearance inf cm"), ["inf"]);
    assert_eq!(non_numbers("x = NaN, -0.000"), ["NaN", "-0.000"]);
    for clean in [
        "59.000 cm, 2.458 deg, 5.1011 s",
        "samples 8632 at 1000 Hz",
        "infeasible",
    ] {
        assert!(
            digit_run(clean).is_none() && long_decimals(clean).is_none(),
            "{clean}"
        );
        assert!(non_numbers(clean).is_empty(), "{clean}");
    }
}

#[test]
fn cm_and_mm_files_print_tables_and_messages_in_their_units_without_float_noise() {
    let cm = pickup(&["plan", EXP2]);
    assert_eq!(cm.code, 0, "{}", cm.stderr);
    let mm_file = scenario_file("exp2-mm", &experiment_2_in_mm());
    let mm = pickup(&["plan", &mm_file]);
    assert_eq!(mm.code, 0, "{}", mm.stderr);
    for (run, unit, decimals) in [(&cm, "cm", 3), (&mm, "mm", 2)] {
        assert_clean(unit, &run.stdout);
        assert_clean(unit, &run.stderr);
        assert!(
            run.stdout.contains(&format!("Path points ({unit})")),
            "{}",
            run.stdout
        );
        assert!(run.stdout.contains("min clearance 1.4") || unit == "mm");
        assert!(run.stdout.contains(&format!(" {unit} (certified >= ")));
        // Lengths resolve 0.01 mm: 3 decimals in cm, 2 in mm.
        let rows = table_after(&run.stdout, "Path points");
        assert_eq!(rows.len(), 10, "{}", run.stdout);
        for cell in &rows[1][1..] {
            let d = cell.split('.').nth(1).map_or(0, str::len);
            assert_eq!(d, decimals, "{unit} cell {cell}");
        }
        // Angles to 0.001 deg.
        let angles = table_after(&run.stdout, "Joint angles");
        assert_eq!(angles[1][1].split('.').nth(1).map(str::len), Some(3));
    }
    // report.json in each file's units, without float noise either.
    for (file, unit) in [(EXP2, "cm"), (mm_file.as_str(), "mm")] {
        let r = pickup(&["plan", file, "--json"]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        assert_clean(&format!("{unit} report.json"), &r.stdout);
        let j = r.json();
        assert_eq!(j["units"]["length"], unit);
        assert_eq!(j["units"]["angle"], "deg");
        let start = vec_f(&j["path"][0]);
        let k = if unit == "mm" { 10.0 } else { 1.0 };
        assert_eq!(
            start,
            [59.0 * k, 0.0, 15.0 * k],
            "{unit}: the file's start, exactly"
        );
    }
    // The same path: the mm table is the cm table times 10, to the printed 0.01 mm.
    let (a, b) = (
        table_after(&cm.stdout, "Path points"),
        table_after(&mm.stdout, "Path points"),
    );
    for (ra, rb) in a.iter().zip(&b) {
        for k in 1..4 {
            let (x, y): (f64, f64) = (ra[k].parse().expect("cm"), rb[k].parse().expect("mm"));
            assert_close!(10.0 * x, y, 0.011, "point {} axis {k}", ra[0]);
        }
    }
    // The printed angles are the plan's, rounded to 0.001 deg (JSON at full precision).
    let json = pickup(&["plan", EXP2, "--json"]).json();
    let joints = json["joints"].as_array().expect("joints");
    let angles = table_after(&cm.stdout, "Joint angles");
    assert_eq!(angles.len(), joints.len());
    for (row, want) in angles.iter().zip(joints) {
        for (k, w) in vec_f(want).iter().enumerate() {
            let got: f64 = row[k + 1].parse().expect("angle");
            assert_close!(got, *w, 0.0005, "point {} q{}", row[0], k + 1);
        }
    }
}

#[test]
fn ik_with_a_cm_robot_file_takes_the_files_units() {
    let file = EXP2;
    let r = pickup(&["ik", "--robot", file, "57.28", "2.458", "13.333"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("(57.280, 2.458, 13.333) cm"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("q1 (deg)") && r.stdout.contains("front/positive"));
    assert_clean("ik table", &r.stdout);
    let j = pickup(&["ik", "--json", "--robot", file, "57.28", "2.458", "13.333"]).json();
    assert_eq!(j["units"]["length"], "cm");
    let q = vec_f(&j["solutions"][0]["q"]);
    let t5 = parse_csv(paper::TABLE5_JOINT_ANGLES_DEG);
    for k in 0..5 {
        assert_close!(q[k], t5[1].values[k], 0.01, "Table 5 point 2 q{}", k + 1);
    }
    // Independent FK (closed form, cm) of the solution is the target.
    let p = paper_fk_cm(&q);
    for (k, want) in [57.28, 2.458, 13.333].iter().enumerate() {
        assert_close!(p[k], *want, 1e-6, "FK axis {k}");
    }
    // A flag overrides the file: the same point in metres.
    let m = pickup(&[
        "ik", "--json", "--robot", file, "--length", "m", "0.5728", "0.02458", "0.13333",
    ])
    .json();
    assert_close!(
        f(&m["solutions"][0]["q"][1]),
        q[1],
        1e-6,
        "q2 with --length m"
    );
    // fk with the file: cm and deg, without float noise in the JSON.
    let r = pickup(&["fk", "--json", "--robot", file, "0", "0", "0", "0", "0"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("59.0") && !r.stdout.contains("58.99999"));
    assert!(
        !r.stdout.contains("e-1"),
        "noise such as 1.1e-17:\n{}",
        r.stdout
    );
    let t = pickup(&["fk", "--robot", file, "0", "0", "0", "0", "0"]);
    assert!(
        t.stdout
            .contains("tool position (59.000, 0.000, 15.000) cm"),
        "{}",
        t.stdout
    );
    assert_clean("fk table", &t.stdout);
}

#[test]
fn a_custom_chains_ik_failure_suggests_free() {
    let text = "[robot]\nconvention = \"modified\"\nlinks = [{ a = 0 }, { a = 0.3 }, { a = 0.3 }]\nmax_velocity = [60, 60, 60]\nmax_acceleration = [60, 60, 60]\n[task]\nstart = [0.6, 0, 0]\ngoal = [-0.3, 0.4, 0]\ntool = { approach = \"free\" }\n";
    let file = scenario_file("planar-ik", text);
    let r = pickup(&["ik", "--robot", &file, "-0.3", "0.4", "0"]);
    assert_eq!(r.code, 1, "{}\n{}", r.stdout, r.stderr);
    assert!(
        r.stderr.contains("--free") && r.stderr.contains("approach = \"free\""),
        "{}",
        r.stderr
    );
    assert_clean("ik failure", &r.stderr);
    let r = pickup(&[
        "ik", "--json", "--free", "--robot", &file, "-0.3", "0.4", "0",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let q: Vec<f64> = vec_f(&r.json()["solutions"][0]["q"])
        .iter()
        .map(|d| d.to_radians())
        .collect();
    assert_close!(0.3 * (q[0].cos() + (q[0] + q[1]).cos()), -0.3, 1e-6, "x");
    assert_close!(0.3 * (q[0].sin() + (q[0] + q[1]).sin()), 0.4, 1e-6, "y");
}

#[test]
fn no_obstacle_prints_no_inf() {
    let text = experiment_2();
    let start = text.find("[[obstacles]]").expect("obstacles");
    let end = text.find("[planner]").expect("planner");
    let file = scenario_file(
        "no-obstacle",
        &format!("{}{}", &text[..start], &text[end..]),
    );
    let out = temp_dir("no-obstacle-out").join("r");
    let r = pickup(&["plan", &file, "--out", out.to_str().expect("utf-8")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("no obstacle"), "{}", r.stdout);
    assert_clean("tables", &r.stdout);
    let md = std::fs::read_to_string(out.join("report.md")).expect("md");
    assert_clean("report.md", &md);
    // report.json: no clearance to speak of is `null`, never a number or `inf`.
    let json = std::fs::read_to_string(out.join("report.json")).expect("json");
    assert_clean("report.json", &json);
    let j: serde_json::Value = serde_json::from_str(&json).expect("JSON");
    assert!(
        j["verification"]["min_clearance"].is_null(),
        "{}",
        j["verification"]
    );
    assert!(j["planner"]["min_clearance"].is_null(), "{}", j["planner"]);
    for svg in ["path.svg", "joints.svg", "limits.svg", "tool.svg"] {
        let text = std::fs::read_to_string(out.join(svg)).expect(svg);
        assert!(!text.contains("inf<") && !text.contains("NaN"), "{svg}");
    }
}

#[test]
fn report_md_is_markdown_with_the_tables_verdict_and_linked_plots() {
    let out = plan_out("md", EXP2, &[]);
    let md = std::fs::read_to_string(out.join("report.md")).expect("md");
    assert!(!md.contains("```"), "the report is not a code block");
    assert!(md.contains("## Verdict: verified"));
    assert!(md.contains("| point | x | y | z |"), "{md}");
    assert!(md.contains("| 10 | 45.000 | 20.000 | 0.000 |"), "{md}");
    assert!(md.contains("| segment | before | optimized | difference | rate % |"));
    assert!(md.contains("[report.html](report.html)"));
    for svg in ["path.svg", "joints.svg", "limits.svg", "tool.svg", "ga.svg"] {
        assert!(md.contains(&format!("]({svg})")), "{svg} not linked");
        assert!(out.join(svg).exists(), "{svg} linked but not written");
    }
    assert_clean("report.md", &md);
}

#[test]
fn svg_plots_of_experiment_2_stay_within_100_kb_without_negative_zero_ticks() {
    let out = plan_out("svg-budget", EXP2, &[]);
    for name in ["path.svg", "joints.svg", "limits.svg", "tool.svg", "ga.svg"] {
        let svg = std::fs::read_to_string(out.join(name)).expect(name);
        assert!(svg.len() < 100_000, "{name}: {} bytes", svg.len());
        for bad in ["NaN", "inf<", ">-0<", ">-0.0<", ">-0.00<", ">-0.000<"] {
            assert!(!svg.contains(bad), "{name} contains {bad}");
        }
    }
    let path = std::fs::read_to_string(out.join("path.svg")).expect("path");
    for label in ["obstacles[0]", "start", "goal", "arm at least clearance"] {
        assert!(path.contains(label), "path.svg lacks {label}");
    }
}

#[test]
fn svg_plots_of_smooth_jerk_limited_motions_and_experiment_3_stay_within_100_kb() {
    let jerk = experiment_2()
        .replace("motion = \"rest-to-rest\"", "motion = \"smooth\"")
        .replace(
            "max_acceleration = [50, 50, 50, 75, 75]",
            "max_acceleration = [50, 50, 50, 75, 75]\nmax_jerk = [250, 250, 250, 375, 375]",
        );
    assert!(jerk.contains("max_jerk"), "the file's limits line moved");
    let file = scenario_file("svg-jerk", &jerk);
    for (name, file) in [
        ("svg-jerk-out", file.as_str()),
        ("svg-exp3-out", "scenarios/paper/local-minimum.toml"),
    ] {
        let out = plan_out(name, file, &[]);
        for svg in ["path.svg", "joints.svg", "limits.svg", "tool.svg"] {
            let text = std::fs::read_to_string(out.join(svg)).expect(svg);
            assert!(text.len() < 100_000, "{name} {svg}: {} bytes", text.len());
            assert!(
                !text.contains("NaN") && !text.contains("inf<"),
                "{name} {svg}"
            );
        }
        let limits = std::fs::read_to_string(out.join("limits.svg")).expect("limits");
        // Jerk is drawn: as a ratio to its limit where one is set, in deg/s³ otherwise.
        let want = if name == "svg-jerk-out" {
            "jerk / jmax"
        } else {
            "jerk (deg/s³)"
        };
        assert!(limits.contains(want), "{name}: limits.svg lacks {want}");
    }
}

#[test]
fn exact_timing_writes_no_ga_plot() {
    let out = plan_out("exact-no-ga", EXP2, &["--timing", "exact"]);
    assert!(!out.join("ga.svg").exists());
    let md = std::fs::read_to_string(out.join("report.md")).expect("md");
    assert!(!md.contains("ga.svg"));
}

#[test]
fn plan_out_writes_a_report_html_that_loads_nothing_from_the_network() {
    let out = plan_out("html", EXP2, &[]);
    let page = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    assert!(page.starts_with("<!DOCTYPE html>") || page.starts_with("<!doctype html>"));
    for bad in [
        "http://",
        "https://",
        "//cdn",
        "<link",
        "src=",
        "@import",
        "url(",
        "fetch(",
        "XMLHttpRequest",
        "WebSocket",
        "EventSource",
        "sendBeacon",
        "import(",
        "<iframe",
        "<object",
        "<embed",
    ] {
        assert!(!page.contains(bad), "report.html contains {bad}");
    }
    // One file: every script and style inline, nothing beside it that it needs.
    assert!(page.contains("<script>") || page.contains("<script type=\"module\">"));
    // The tables, the plots and the scene are in the page.
    for want in [
        "Path points (cm)",
        "45.000",
        "obstacles[0]",
        "<svg",
        "joint 5",
    ] {
        assert!(page.contains(want), "report.html lacks {want}");
    }
}

/// Runs pickup with a deadline; `None` when it had to be killed.
fn pickup_within(args: &[&str], deadline: Duration) -> Option<i32> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(args)
        .current_dir(workspace())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn pickup");
    let start = Instant::now();
    while start.elapsed() < deadline {
        if let Some(status) = child.try_wait().expect("wait") {
            return Some(status.code().unwrap_or(-1));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn a_1e308_acceleration_limit_does_not_hang_the_plots() {
    let text = experiment_2().replace(
        "max_acceleration = [50, 50, 50, 75, 75]",
        "max_acceleration = [50, 1e308, 50, 75, 75]",
    );
    let file = scenario_file("huge-limit", &text);
    let out = temp_dir("huge-limit-out").join("r");
    let code = pickup_within(
        &["plan", &file, "--out", out.to_str().expect("utf-8")],
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(0), "pickup hung or failed");
    for name in ["path.svg", "joints.svg", "limits.svg", "tool.svg"] {
        let svg = std::fs::read_to_string(out.join(name)).expect(name);
        assert!(svg.len() < 100_000, "{name}: {} bytes", svg.len());
    }
}

#[test]
fn an_infeasible_baseline_is_named_and_not_claimed_as_a_saving() {
    let text = experiment_2()
        .replace(
            "max_acceleration = [50, 50, 50, 75, 75]",
            "max_acceleration = [5, 5, 5, 5, 5]",
        )
        .replace("time_range = [0, 5]", "time_range = [0, 10]")
        .replace("method = \"cosine-ga\"", "method = \"exact\"");
    let file = scenario_file("slow-arm", &text);
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("itself exceeds the limits"),
        "{}",
        r.stdout
    );
    assert!(!r.stdout.contains("% shorter"), "{}", r.stdout);
    assert!(r.stdout.contains("before infeasible"));
    assert!(r.stdout.contains("above the exact rest-to-rest optimum"));
    assert_clean("slow arm", &r.stdout);
}

#[test]
fn a_smooth_motion_reports_its_knots_the_lower_bound_and_the_ratio() {
    let file = scenario_file(
        "smooth-outputs",
        &experiment_2().replace("motion = \"rest-to-rest\"", "motion = \"smooth\""),
    );
    let out = temp_dir("smooth-outputs-out").join("r");
    let r = pickup(&["plan", &file, "--out", out.to_str().expect("utf-8")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = report_json(&out);
    assert_eq!(j["motion"], "smooth");
    let spline = &j["spline"];
    let (times, durations) = (vec_f(&spline["knot_times"]), vec_f(&spline["durations"]));
    let knots = spline["knots"].as_array().expect("knots");
    assert_eq!(times.len(), durations.len() + 1);
    assert_eq!(knots.len(), times.len());
    // Knot times are the running sums of the durations, ending at the total (every value
    // rounded to 0.1 ms: one rounding per term).
    let mut t = 0.0;
    for (i, d) in durations.iter().enumerate() {
        assert!(*d > 0.0);
        assert_close!(times[i], t, (i as f64 + 1.0) * HALF_S, "knot {i}");
        t += d;
    }
    let total = f(&j["total_time"]);
    assert_close!(*times.last().expect("end"), total, HALF_S, "last knot");
    // smooth passes through every path point: the knots are the joint table.
    for (k, q) in knots.iter().zip(j["joints"].as_array().expect("joints")) {
        for (a, b) in vec_f(k).iter().zip(vec_f(q)) {
            assert_close!(*a, b, 2.0 * HALF_DEG, "knot angle");
        }
    }
    // The lower bound, recomputed: joint by joint 2 sqrt(d / a) (triangle) or
    // d / v + v / a (trapezoid) over the whole move, the slowest joint.
    let (first, last) = (vec_f(&j["joints"][0]), vec_f(&knots[knots.len() - 1]));
    let (mut bound, mut slowest) = (0.0f64, 0);
    for k in 0..5 {
        let (v, a) = (
            paper::TABLE1_MAX_VELOCITY_DEG[k],
            paper::TABLE1_MAX_ACCELERATION_DEG[k],
        );
        let d = (last[k] - first[k]).abs();
        let t = if d <= v * v / a {
            2.0 * (d / a).sqrt()
        } else {
            d / v + v / a
        };
        if t > bound {
            (bound, slowest) = (t, k + 1);
        }
    }
    // Issue 9: joint 3's 61.9 deg at 50 deg/s^2, 2.2255 s.
    assert_eq!(slowest, 3);
    assert_close!(bound, 2.2255, 1e-3, "experiment 2's physical limit");
    // 2 sqrt(d / a) moves by d' / sqrt(d a) per unit of d: 2 HALF_DEG on d, 1e-3 s at most.
    assert_close!(f(&j["lower_bound_time"]), bound, 1e-3, "lower bound");
    assert_eq!(j["lower_bound_joint"], 3);
    assert_close!(
        f(&j["lower_bound_ratio"]),
        total / f(&j["lower_bound_time"]),
        1e-4,
        "ratio"
    );
    assert!(f(&j["lower_bound_ratio"]) >= 1.0);
    // The console names the motion and prints the bound and the ratio, as the JSON says.
    assert!(
        r.stdout.contains(&format!(
            "motion smooth: total {total:.4} s; lower bound {:.4} s (joint 3's",
            f(&j["lower_bound_time"])
        )),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains(&format!("total / bound {:.4}", f(&j["lower_bound_ratio"])))
    );
    // The CSV carries the jerk in its own columns, with units.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
    let header = csv.lines().next().expect("header");
    assert!(header.contains(",a5_deg_s2,j1_deg_s3,") && header.contains(",j5_deg_s3,x_cm"));
    // A rest-to-rest file has no spline block, but the bound all the same.
    let rest = pickup(&["plan", EXP2, "--json"]).json();
    assert!(rest.get("spline").is_none());
    assert_close!(
        f(&rest["lower_bound_time"]),
        f(&j["lower_bound_time"]),
        0.0,
        "bound"
    );
}

#[test]
fn many_obstacles_keep_path_svg_within_its_budget_and_say_how_many_are_in_view() {
    // Experiment 2 plus 200 spheres on a circle 150 cm from the base, far from the path:
    // the plan is experiment 2's, the plot must not draw and label all 201 obstacles.
    let text = experiment_2();
    let at = text.find("[planner]").expect("planner");
    let mut far = String::new();
    for i in 0..200 {
        let a = f64::from(i) * std::f64::consts::TAU / 200.0;
        far.push_str(&format!(
            "[[obstacles]]\nshape = \"sphere\"\ncenter = [{:.3}, {:.3}, 20]\nradius = 1\n",
            150.0 * a.cos(),
            150.0 * a.sin()
        ));
    }
    let file = scenario_file(
        "many-obstacles",
        &format!("{}{far}{}", &text[..at], &text[at..]),
    );
    let out = plan_out("many-obstacles-out", &file, &["--timing", "exact"]);
    let svg = std::fs::read_to_string(out.join("path.svg")).expect("path.svg");
    assert!(svg.len() < 100_000, "path.svg: {} bytes", svg.len());
    assert!(
        svg.contains("1 of 201 obstacles in view"),
        "title lacks the count"
    );
    assert!(svg.contains("obstacles[0]") && !svg.contains("obstacles[1]<"));
    assert!(svg.contains("201 obstacles not cut"));
}

#[test]
fn report_html_of_an_mm_file_prints_at_the_mm_precision() {
    let file = scenario_file("html-mm", &experiment_2_in_mm());
    let out = plan_out("html-mm-out", &file, &["--timing", "exact"]);
    let page = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    // The page's read-out takes its decimals from the report: 0.01 mm is 2 decimals in mm.
    assert!(
        page.contains("\"decimals\":{\"length\":2,\"angle\":3,\"time\":4,\"ratio\":4}"),
        "report.html lacks the mm decimals"
    );
    assert!(page.contains("Path points (mm)") && page.contains("450.00"));
}
