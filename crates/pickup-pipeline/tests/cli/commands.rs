//! `fk`, `ik`, `validate`, `--out` and custom robots.

use test_support::{assert_close, paper, parse_csv};

use crate::support::*;

#[test]
fn fk_of_zero_is_the_experiment_2_start() {
    let r = pickup(&[
        "fk",
        "--json",
        "--robot",
        "paper-5dof",
        "0",
        "0",
        "0",
        "0",
        "0",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let p = vec_f(&r.json()["position"]);
    for (a, b) in p.iter().zip([0.59, 0.0, 0.15]) {
        assert_close!(*a, b, 1e-12, "position (m)");
    }
    let r = pickup(&[
        "fk",
        "--json",
        "--robot",
        "paper-5dof",
        "--length",
        "cm",
        "--",
        "2.46",
        "-9.41",
        "29.06",
        "-19.65",
        "2.46",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let p = vec_f(&j["position"]);
    let expect = paper_fk_cm(&[2.46, -9.41, 29.06, -19.65, 2.46]);
    for k in 0..3 {
        assert_close!(p[k], expect[k], 1e-9, "fk in cm axis {k}");
    }
    // Tool pointing down: the rotation's third column is (0, 0, -1).
    let rot = j["rotation"].as_array().expect("rotation");
    assert_close!(f(&rot[2][2]), -1.0, 1e-3, "approach z");
    assert_eq!(j["units"]["length"], "cm");
}

#[test]
fn ik_returns_every_branch_with_the_papers_first() {
    let t5 = parse_csv(paper::TABLE5_JOINT_ANGLES_DEG);
    let t4 = parse_csv(paper::TABLE4_APF_3D_PATH_CM);
    let (p, q) = (&t4[9].values, &t5[9].values);
    let (x, y, z) = (p[0].to_string(), p[1].to_string(), p[2].to_string());
    let r = pickup(&[
        "ik",
        "--json",
        "--robot",
        "paper-5dof",
        "--length",
        "cm",
        &x,
        &y,
        &z,
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    let sols = j["solutions"].as_array().expect("solutions");
    assert!(
        sols.len() >= 2 && sols.len() <= 4,
        "{} branches",
        sols.len()
    );
    assert_eq!(sols[0]["branch"], "front/positive");
    let first = vec_f(&sols[0]["q"]);
    for k in 0..5 {
        assert_close!(first[k], q[k], 0.01, "Table 5 point 10 joint {}", k + 1);
    }
    for s in sols {
        let fk = paper_fk_cm(&vec_f(&s["q"]));
        for k in 0..3 {
            assert_close!(fk[k], p[k], 1e-6, "FK of branch {}", s["branch"]);
        }
    }
}

#[test]
fn ik_unreachable_is_exit_1_with_a_reason() {
    let r = pickup(&["ik", "--json", "--robot", "paper-5dof", "2", "0", "0"]);
    assert_eq!(r.code, 1);
    let j = r.json();
    assert_eq!(j["solutions"].as_array().map(Vec::len), Some(0));
    assert!(
        j["reason"]
            .as_str()
            .expect("reason")
            .contains("out of reach")
    );
    let r = pickup(&["ik", "--json", "--robot", "paper-5dof", "0", "0", "0.3"]);
    assert_eq!(r.code, 1);
    assert!(
        r.json()["reason"]
            .as_str()
            .expect("reason")
            .contains("base axis")
    );
}

#[test]
fn validate_accepts_every_paper_scenario() {
    for name in [
        "apf-vs-rrt-2d",
        "general-obstacle",
        "local-minimum",
        "local-minimum-table9",
    ] {
        let r = pickup(&["validate", &format!("scenarios/paper/{name}.toml")]);
        assert_eq!(r.code, 0, "{name}: {}", r.stderr);
        assert!(r.stdout.contains("ok"));
    }
}

#[test]
fn out_writes_every_file_whole() {
    let dir = temp_dir("out");
    let out = dir.join("report");
    let r = pickup(&[
        "plan",
        "scenarios/paper/general-obstacle.toml",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let json = report_json(&out);
    for key in [
        "scenario",
        "units",
        "path",
        "joints",
        "segments",
        "total_time",
        "baseline_total_time",
        "reduction_percent",
        "verification",
    ] {
        assert!(json.get(key).is_some(), "report.json lacks {key}");
    }
    for key in [
        "max_velocity_ratio",
        "max_acceleration_ratio",
        "min_clearance",
        "min_link_clearance",
        "collision_free",
        "within_limits",
    ] {
        assert!(
            json["verification"].get(key).is_some(),
            "verification lacks {key}"
        );
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "t_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,v1_deg_s,v2_deg_s,v3_deg_s,v4_deg_s,v5_deg_s,\
             a1_deg_s2,a2_deg_s2,a3_deg_s2,a4_deg_s2,a5_deg_s2,j1_deg_s3,j2_deg_s3,j3_deg_s3,\
             j4_deg_s3,j5_deg_s3,x_cm,y_cm,z_cm"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().expect("number")).collect())
        .collect();
    assert_eq!(
        rows.len(),
        json["verification"]["samples"].as_u64().expect("samples") as usize
    );
    let (first, last) = (&rows[0], rows.last().expect("rows"));
    assert_close!(first[0], 0.0, 0.0, "first t");
    // The CSV keeps 6 decimals of t; report.json rounds the total to 0.1 ms.
    assert_close!(last[0], f(&json["total_time"]), 1e-6 + HALF_S, "last t");
    for (k, v) in [59.0, 0.0, 15.0].iter().enumerate() {
        assert_close!(first[21 + k], *v, 1e-6, "start point (cm)");
    }
    for (k, v) in [45.0, 20.0, 0.0].iter().enumerate() {
        assert_close!(last[21 + k], *v, 1e-6, "goal point (cm)");
    }
    // Jerk columns: at t = 0 the rest-to-rest quintic's jerk is 60 D / h^3 (docs/PAPER.md
    // §3), D and h from report.json (rounded: 1e-3 relative is far above that rounding).
    let h = f(&json["segments"][0]["duration"]);
    for j in 0..5 {
        let d = f(&json["joints"][1][j]) - f(&json["joints"][0][j]);
        let want = 60.0 * d / h.powi(3);
        assert_close!(
            first[16 + j],
            want,
            1e-3 * want.abs() + 1e-6,
            "jerk of joint {} at 0",
            j + 1
        );
    }
    // Between samples the acceleration changes by the integral of the jerk (trapezoid rule);
    // only the pairs that straddle a knot, where the jerk jumps, may differ.
    let jmax = rows
        .iter()
        .flat_map(|r| r[16..21].iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    let mut straddles = 0;
    for w in rows.windows(2) {
        let dt = w[1][0] - w[0][0];
        let off = (0..5).any(|j| {
            let fd = w[1][11 + j] - w[0][11 + j];
            let integral = 0.5 * (w[0][16 + j] + w[1][16 + j]) * dt;
            (fd - integral).abs() > 1e-3 * jmax * dt
        });
        straddles += usize::from(off);
    }
    let knots = json["segments"].as_array().expect("segments").len() - 1;
    assert!(
        straddles <= knots,
        "{straddles} sample pairs where jerk is not the acceleration's derivative ({knots} knots)"
    );
    // Velocities in the CSV never exceed the limits (deg/s).
    for row in &rows {
        for j in 0..5 {
            assert!(row[6 + j].abs() <= paper::TABLE1_MAX_VELOCITY_DEG[j] * (1.0 + 1e-9));
            assert!(row[16 + j].is_finite());
            assert!(row[11 + j].abs() <= paper::TABLE1_MAX_ACCELERATION_DEG[j] * (1.0 + 1e-9));
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).expect("md");
    assert!(md.contains("Units: length cm"));
    for svg in ["path.svg", "joints.svg", "tool.svg", "ga.svg"] {
        let text = std::fs::read_to_string(out.join(svg)).expect(svg);
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
    }
    // No temporary files are left behind.
    for entry in std::fs::read_dir(&out).expect("dir") {
        let name = entry.expect("entry").file_name();
        assert!(!name.to_string_lossy().ends_with(".tmp"), "left {name:?}");
    }
}

/// The paper arm written out as modified D-H links (`test_support::CUSTOM_ARM_SCENARIO`),
/// planar, exact rest-to-rest timing (as the paper's file pins it: the motion passes the
/// path points): numeric IK must find the analytic path.
fn custom_arm() -> String {
    format!(
        "{}[planner]\nmode = \"planar\"\n[timing]\nmethod = \"exact\"\nmotion = \"rest-to-rest\"\n",
        test_support::CUSTOM_ARM_SCENARIO
    )
}

#[test]
fn custom_chain_plans_with_numeric_ik_like_the_preset() {
    let file = scenario_file("custom", &custom_arm());
    let custom = pickup(&["plan", &file, "--json"]);
    assert_eq!(custom.code, 0, "{}", custom.stderr);
    let custom = custom.json();
    let preset = pickup(&[
        "plan",
        "scenarios/paper/general-obstacle.toml",
        "--json",
        "--timing",
        "exact",
    ])
    .json();
    let (pc, pp) = (
        custom["path"].as_array().expect("p"),
        preset["path"].as_array().expect("p"),
    );
    assert_eq!(pc.len(), pp.len());
    // Numeric IK reaches the path: FK (closed form) of its angles is on the path.
    for (q, p) in custom["joints"].as_array().expect("joints").iter().zip(pc) {
        let fk = paper_fk_cm(&vec_f(q));
        let p = vec_f(p);
        for k in 0..3 {
            // Numeric IK's 1e-4 cm, and the rounding of the printed angles and points.
            let tol = 1e-4 + fk_rounding_tolerance(5, PAPER_ARM_REACH_CM, HALF_CM);
            assert_close!(fk[k], p[k], tol, "custom chain FK axis {k}");
        }
    }
    assert_eq!(custom["verification"]["verified"], true);
    // Positions and approach are met; theta5 is free for a position + approach target, so
    // only joints 1-4 are compared.
    for (a, b) in custom["joints"]
        .as_array()
        .expect("j")
        .iter()
        .zip(preset["joints"].as_array().expect("j"))
    {
        let (a, b) = (vec_f(a), vec_f(b));
        for k in 0..4 {
            assert_close!(a[k], b[k], 1e-3, "joint {} numeric vs analytic", k + 1);
        }
    }
    let r = pickup(&[
        "fk", "--json", "--robot", &file, "--length", "cm", "0", "0", "0", "0", "0",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let p = vec_f(&r.json()["position"]);
    assert_close!(p[0], 59.0, 1e-9, "custom fk x");
    assert_close!(p[2], 15.0, 1e-9, "custom fk z");
}

#[test]
fn planar_chain_with_a_free_approach_plans_by_position() {
    // A 2-link planar arm (modified D-H, 0.3 m links, tool at the third frame): its tool axis
    // is vertical up, so only a position-only target can be met.
    let text = "[robot]\nconvention = \"modified\"\nlinks = [{ a = 0 }, { a = 0.3 }, { a = 0.3 }]\nmax_velocity = [60, 60, 60]\nmax_acceleration = [60, 60, 60]\n[task]\nstart = [0.6, 0, 0]\ngoal = [-0.3, 0.4, 0]\n";
    let pinned = scenario_file("planar-pinned", text);
    let r = pickup(&["validate", &pinned]);
    assert_eq!(
        r.code, 2,
        "the default approach (pointing down) is unreachable"
    );
    assert!(r.stderr.contains("`task.goal`"), "{}", r.stderr);
    let free = scenario_file(
        "planar-free",
        &text.replace(
            "goal = [-0.3, 0.4, 0]\n",
            "goal = [-0.3, 0.4, 0]\ntool = { approach = \"free\" }\n[timing]\nmethod = \"exact\"\n",
        ),
    );
    let r = pickup(&["plan", &free, "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j = r.json();
    assert_eq!(j["verification"]["verified"], true);
    // Independent FK of a planar 2-link arm: (0.3 (c1 + c12), 0.3 (s1 + s12)).
    for (q, p) in j["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .zip(j["path"].as_array().expect("path"))
    {
        let q: Vec<f64> = vec_f(q).iter().map(|d| d.to_radians()).collect();
        let p = vec_f(p);
        // Numeric IK's 1e-6 m, and the rounding of the printed angles (0.001 deg) and points
        // (1e-5 m): no point is farther than 0.6 m from an axis.
        let tol = 1e-6 + fk_rounding_tolerance(2, 0.6, HALF_M);
        assert_close!(0.3 * (q[0].cos() + (q[0] + q[1]).cos()), p[0], tol, "x");
        assert_close!(0.3 * (q[0].sin() + (q[0] + q[1]).sin()), p[1], tol, "y");
    }
}
