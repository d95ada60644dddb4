//! The paper's experiments through the CLI, compared with its tables.

use test_support::{assert_close, paper, parse_csv};

use crate::support::*;

const GENERAL: &str = "scenarios/paper/general-obstacle.toml";

/// Path points are printed with 3 decimals in cm; the planner reproduces them to 0.9 mm
/// (apf-plan's reproduction test), so 1 mm.
const PATH_TOL_CM: f64 = 0.1;
/// Joint angles of points that are up to 1 mm from Table 4's: with links of 21-33 cm a
/// 1 mm move turns a joint by up to about 0.3 deg near the stretched start.
const ANGLE_TOL_DEG: f64 = 0.3;

#[test]
fn general_obstacle_reproduces_tables_4_to_7() {
    let run = pickup(&["plan", GENERAL, "--json"]);
    assert_eq!(run.code, 0, "stderr: {}", run.stderr);
    let r = run.json();
    assert_eq!(r["units"]["length"], "cm");
    assert_eq!(r["units"]["angle"], "deg");
    assert_eq!(r["units"]["time"], "s");

    // Table 4: path points.
    let t4 = parse_csv(paper::TABLE4_APF_3D_PATH_CM);
    let path = r["path"].as_array().expect("path");
    assert_eq!(path.len(), t4.len());
    for (p, row) in path.iter().zip(&t4) {
        let p = vec_f(p);
        for k in 0..3 {
            assert_close!(
                p[k],
                row.values[k],
                PATH_TOL_CM,
                "Table 4 point {} axis {k}",
                row.label
            );
        }
    }

    // Table 5: joint angles; and FK of our angles lands on our path (closed form, not dh-kin).
    let t5 = parse_csv(paper::TABLE5_JOINT_ANGLES_DEG);
    let joints = r["joints"].as_array().expect("joints");
    for ((q, row), p) in joints.iter().zip(&t5).zip(path) {
        let q = vec_f(q);
        for j in 0..5 {
            assert_close!(
                q[j],
                row.values[j],
                ANGLE_TOL_DEG,
                "Table 5 point {} joint {}",
                row.label,
                j + 1
            );
        }
        // The JSON rounds angles to 0.001 deg and points to 0.001 cm: the re-checks allow
        // half a unit of each printed digit, propagated.
        let fk = paper_fk_cm(&q);
        let p = vec_f(p);
        let fk_tol = fk_rounding_tolerance(5, PAPER_ARM_REACH_CM, HALF_CM);
        for k in 0..3 {
            assert_close!(fk[k], p[k], fk_tol, "FK of point {} axis {k}", row.label);
        }
        assert_close!(
            q[1] + q[2] + q[3],
            0.0,
            3.0 * HALF_DEG,
            "tool vertical at point {}",
            row.label
        );
        assert_close!(
            q[4],
            q[0],
            2.0 * HALF_DEG,
            "theta5 = theta1 at point {}",
            row.label
        );
    }

    // Tables 6 and 7: every joint time is the grid-rounded optimum recomputed here, the
    // segment lasts as long as its slowest joint.
    let segments = r["segments"].as_array().expect("segments");
    assert_eq!(segments.len(), 9);
    // The optima are recomputed from the printed angles (rounded to 0.001 deg), the times
    // compared with the printed times (0.1 ms): each within the spread that rounding allows.
    let mut exact_total = 0.0;
    let mut exact_tol = 0.0;
    let mut grid_total = 0.0;
    for (i, s) in segments.iter().enumerate() {
        let (a, b) = (vec_f(&joints[i]), vec_f(&joints[i + 1]));
        let times = vec_f(&s["joint_times"]);
        let (mut exact_max, mut max_tol) = (0.0f64, 0.0f64);
        for j in 0..5 {
            let (v, acc) = (
                paper::TABLE1_MAX_VELOCITY_DEG[j],
                paper::TABLE1_MAX_ACCELERATION_DEG[j],
            );
            let exact = rest_to_rest_optimum(b[j] - a[j], v, acc);
            let tol = optimum_rounding_tolerance(b[j] - a[j], v, acc);
            if exact > exact_max {
                (exact_max, max_tol) = (exact, tol);
            }
            assert!(
                times[j] >= exact - tol,
                "segment {i} joint {j}: {} < optimum {exact}",
                times[j]
            );
            // The grid optimum, unless the optimum lies within rounding of a grid point.
            let grid = grid_ceil(exact);
            let on_grid = (times[j] - grid).abs() <= HALF_S
                || (grid_ceil(exact - tol) - times[j]).abs() <= HALF_S
                || (grid_ceil(exact + tol) - times[j]).abs() <= HALF_S;
            assert!(
                on_grid,
                "segment {i} joint {j}: {} not the grid optimum {grid}",
                times[j]
            );
            let ga = f(&s["ga_joint_times"][j]);
            assert!(
                ga >= times[j] - 1e-12,
                "the GA result is refined downwards only"
            );
        }
        let duration = f(&s["duration"]);
        assert_close!(
            duration,
            times.iter().copied().fold(0.0, f64::max),
            1e-12,
            "segment {i} duration"
        );
        assert_close!(f(&s["baseline"]), 2.0, 0.0, "baseline");
        exact_total += exact_max;
        exact_tol += max_tol;
        grid_total += duration;
    }
    let total = f(&r["total_time"]);
    // A rounded total against a sum of rounded durations: ten roundings of 0.05 ms.
    assert_close!(total, grid_total, 10.0 * HALF_S, "total");
    assert_close!(
        f(&r["exact_total_time"]),
        exact_total,
        exact_tol + HALF_S,
        "exact total"
    );
    assert_close!(f(&r["baseline_total_time"]), 18.0, 1e-12, "baseline total");
    // Done means: between the exact optimum and the paper's 8.72 s, at least 51.6 % shorter.
    assert!(
        total >= exact_total - exact_tol && total <= 8.72,
        "total {total} not in [{exact_total}, 8.72]"
    );
    assert!(
        f(&r["reduction_percent"]) >= 51.6,
        "reduction {}",
        r["reduction_percent"]
    );
    // Our path is within 1 mm of Table 4, so the exact optimum is near the 8.585 s of Table 5's
    // angles (docs/PAPER.md §3).
    assert_close!(
        exact_total,
        8.585,
        0.01,
        "exact optimum near the paper path's"
    );

    let v = &r["verification"];
    assert_eq!(v["within_limits"], true);
    assert_eq!(v["collision_free"], true);
    assert_eq!(v["verified"], true);
    assert!(f(&v["max_velocity_ratio"]) <= 1.0 + 1e-9);
    assert!(f(&v["max_acceleration_ratio"]) <= 1.0 + 1e-9);
    // Table 5's angles stay within ±70 deg of the preset's ±180 deg limits.
    assert!(
        f(&v["min_position_margin"]) > 100.0,
        "{}",
        v["min_position_margin"]
    );
    // The tool passes the pole (axis (53, 10), r = 1 cm): recompute from the path vertices.
    let nearest = path
        .iter()
        .map(|p| {
            let p = vec_f(p);
            ((p[0] - 53.0).hypot(p[1] - 10.0)) - 1.0
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        f(&v["min_clearance"]) <= nearest + 1e-9,
        "sampled clearance includes the vertices"
    );
    assert!(f(&v["min_clearance_bound"]) <= f(&v["min_clearance"]));
    assert!(f(&v["min_clearance_bound"]) > 0.0);
}

#[test]
fn general_obstacle_prints_the_tables_and_a_verdict() {
    let run = pickup(&["plan", GENERAL]);
    assert_eq!(run.code, 0, "stderr: {}", run.stderr);
    for needle in [
        "Path points (cm)",
        "Joint angles (deg)",
        "Joint times (s)",
        "Segment times (s)",
        "total",
        "VERIFIED",
    ] {
        assert!(
            run.stdout.contains(needle),
            "missing {needle:?} in\n{}",
            run.stdout
        );
    }
}

#[test]
fn exact_timing_is_the_optimum_and_paper_ga_is_above_it() {
    let exact = pickup(&["plan", GENERAL, "--json", "--timing", "exact"]).json();
    let total = f(&exact["total_time"]);
    assert_close!(
        total,
        f(&exact["exact_total_time"]),
        1e-9,
        "exact method total"
    );
    for method in ["cosine-ga", "fixed-ga", "linear-ga"] {
        let r = pickup(&["plan", GENERAL, "--json", "--timing", method]);
        assert_eq!(r.code, 0, "{method}: {}", r.stderr);
        let r = r.json();
        assert_eq!(r["timing_method"], method);
        assert!(
            f(&r["total_time"]) >= total - 1e-12,
            "{method} below the optimum"
        );
        let raw: f64 = r["segments"]
            .as_array()
            .expect("segments")
            .iter()
            .map(|s| vec_f(&s["ga_joint_times"]).into_iter().fold(0.0, f64::max))
            .sum();
        assert!(
            raw >= f(&r["total_time"]) - 1e-12,
            "{method}: raw GA total {raw} below refined"
        );
    }
}

#[test]
fn same_seed_same_result_different_seed_differs_in_the_raw_ga() {
    let strip = |mut v: serde_json::Value| {
        v["planner"]["planning_time_s"] = serde_json::Value::Null;
        v
    };
    let a = strip(pickup(&["plan", GENERAL, "--json", "--seed", "7"]).json());
    let b = strip(pickup(&["plan", GENERAL, "--json", "--seed", "7"]).json());
    assert_eq!(a, b);
    let raw = |v: &serde_json::Value| -> Vec<f64> {
        v["segments"]
            .as_array()
            .expect("segments")
            .iter()
            .flat_map(|s| vec_f(&s["ga_joint_times"]))
            .collect()
    };
    let others: Vec<Vec<f64>> = (8..11)
        .map(|s| raw(&pickup(&["plan", GENERAL, "--json", "--seed", &s.to_string()]).json()))
        .collect();
    assert!(
        others.iter().any(|o| *o != raw(&a)),
        "seeds 7-10 all gave the same GA times"
    );
}

#[test]
fn via_motion_is_faster_and_still_verified() {
    let text = std::fs::read_to_string(workspace().join(GENERAL))
        .expect("scenario")
        .replace("motion = \"rest-to-rest\"", "motion = \"via\"");
    assert!(
        text.contains("motion = \"via\""),
        "the paper file pins its motion"
    );
    let file = scenario_file("via", &text);
    let via = pickup(&["plan", &file, "--json"]);
    assert_eq!(via.code, 0, "{}", via.stderr);
    let via = via.json();
    let rest = pickup(&["plan", GENERAL, "--json"]).json();
    assert_eq!(via["motion"], "via");
    assert_eq!(via["verification"]["verified"], true);
    let (tv, tr) = (f(&via["total_time"]), f(&rest["total_time"]));
    assert!(tv < tr, "via {tv} s should beat rest-to-rest {tr} s");
}

/// Via motion on a UR5-shaped chain (scene 1 of `benches/examples/chain_study.rs`): its
/// heuristic velocities, found for the exact durations, are feasible on some segments only
/// in a window narrower than the GA's grid step, and again only seconds later; the GA found
/// the later durations and the motion took 24.6 s where its exact durations take 3.01 s.
/// Those segments now last their exact durations, and the console and report say which.
#[test]
fn via_segments_whose_ga_duration_breaks_the_via_velocities_last_their_exact_durations() {
    let text = format!(
        "name = \"chain-01\"\n[units]\nlength = \"m\"\nangle = \"deg\"\n{}[task]\n\
         start = [0.0641, 0.4465, 0.0500]\ngoal = [-0.3244, 0.2000, 0.0500]\n\
         [[obstacles]]\nshape = \"ground\"\n[timing]\nmotion = \"via\"\n",
        test_support::UR5_SHAPED_ROBOT
    );
    let file = scenario_file("via-chain", &text);
    let run = pickup(&["plan", &file, "--json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let json = run.json();
    assert_eq!(json["verification"]["verified"], true);
    assert_eq!(json["timing_method"], "cosine-ga");
    let segments = json["segments"].as_array().expect("segments");
    let missed = segments.iter().filter(|s| s["ga_missed"] == true).count();
    assert!(missed > 0, "no segment missed its window");
    // Every segment within a GA grid step (5 s / 511) of its exact duration, none below.
    let step = 5.0 / 511.0;
    for (i, seg) in segments.iter().enumerate() {
        let (d, e) = (f(&seg["duration"]), f(&seg["exact_duration"]));
        assert!(
            d >= e - 1e-9 && d <= e + step,
            "segment {i}: {d} s against exact {e} s"
        );
        if seg["ga_missed"] == true {
            assert_eq!(d.to_bits(), e.to_bits(), "segment {i}: {d} s against {e} s");
        }
    }
    let text = pickup(&["plan", &file]);
    let line = format!(
        "via: the GA's duration did not run on {missed} of {} segment(s)",
        segments.len()
    );
    assert!(text.stdout.contains(&line), "{}", text.stdout);
}

#[test]
fn local_minimum_honest_and_table9_variant() {
    let honest = pickup(&["plan", "scenarios/paper/local-minimum.toml", "--json"]);
    assert_eq!(honest.code, 0, "{}", honest.stderr);
    let honest = honest.json();
    let variant = pickup(&[
        "plan",
        "scenarios/paper/local-minimum-table9.toml",
        "--json",
    ]);
    assert_eq!(variant.code, 0, "{}", variant.stderr);
    let variant = variant.json();
    for r in [&honest, &variant] {
        assert_eq!(r["planner"]["status"], "reached");
        assert_eq!(r["verification"]["verified"], true);
        let last = vec_f(r["path"].as_array().expect("path").last().expect("goal"));
        assert_close!(last[0], 45.0, 1e-9, "goal x");
        assert_close!(last[1], 10.0, 1e-9, "goal y");
    }
    // docs/PAPER.md §7: joint 3 is the slowest joint; relaxing only its acceleration limit
    // shortens every segment it governs and none other.
    let (hs, vs) = (
        honest["segments"].as_array().expect("segments"),
        variant["segments"].as_array().expect("segments"),
    );
    let mut joint3_slowest = 0;
    for (h, v) in hs.iter().zip(vs) {
        let times = vec_f(&h["exact_joint_times"]);
        let slowest = (0..5)
            .max_by(|&a, &b| times[a].total_cmp(&times[b]))
            .expect("joint");
        joint3_slowest += usize::from(slowest == 2);
        assert!(f(&v["duration"]) <= f(&h["duration"]) + 1e-12);
    }
    assert!(
        joint3_slowest >= hs.len() - 1,
        "joint 3 slowest in {joint3_slowest} of {} segments",
        hs.len()
    );
    // Table 9's printed total (8.31 s) is below what Table 1's limits allow on this path
    // and above the joint-3-relaxed variant.
    let t9: f64 = parse_csv(paper::TABLE9_SEGMENT_TIMES_S)
        .iter()
        .map(|r| r.values[1])
        .sum();
    assert_close!(t9, 8.3078, 1e-4, "Table 9 total");
    assert!(
        f(&honest["total_time"]) > t9,
        "Table 1 limits: {} s",
        honest["total_time"]
    );
    assert!(
        f(&variant["total_time"]) < t9,
        "variant: {} s",
        variant["total_time"]
    );
}

#[test]
fn compare_2d_reproduces_table_2_and_rechecks_every_path() {
    let run = pickup(&["compare", "scenarios/paper/apf-vs-rrt-2d.toml", "--json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let r = run.json();
    let planners = r["planners"].as_array().expect("planners");
    let methods: Vec<&str> = planners
        .iter()
        .map(|p| p["method"].as_str().expect("method"))
        .collect();
    assert_eq!(methods, ["improved-apf", "apf", "rrt-star"]);
    let t2 = parse_csv(paper::TABLE2_APF_2D_PATH_CM);
    for p in planners {
        assert_eq!(p["status"], "reached", "{}", p["method"]);
        let path: Vec<Vec<f64>> = p["path"]
            .as_array()
            .expect("path")
            .iter()
            .map(vec_f)
            .collect();
        // Re-check clearance of every edge against the disc (50, 50), r = 1 cm.
        let mut min = f64::INFINITY;
        for w in path.windows(2) {
            for k in 0..=100 {
                let s = f64::from(k) / 100.0;
                let x = w[0][0] + s * (w[1][0] - w[0][0]);
                let y = w[0][1] + s * (w[1][1] - w[0][1]);
                min = min.min((x - 50.0).hypot(y - 50.0) - 1.0);
            }
        }
        assert!(min > 0.0, "{} touches the obstacle", p["method"]);
        assert!(
            f(&p["min_clearance"]) <= min + 1e-3,
            "{}: reported clearance above the re-check",
            p["method"]
        );
        let straight = (59.0f64).hypot(42.0);
        // The length is printed to 0.001 cm.
        assert!(f(&p["length"]) >= straight - HALF_CM);
        assert!(f(&p["planning_time_s"]) >= 0.0);
    }
    let apf: Vec<Vec<f64>> = planners[0]["path"]
        .as_array()
        .expect("path")
        .iter()
        .map(vec_f)
        .collect();
    assert_eq!(apf.len(), t2.len());
    for (p, row) in apf.iter().zip(&t2) {
        assert_close!(
            p[0],
            row.values[0],
            PATH_TOL_CM,
            "Table 2 point {} x",
            row.label
        );
        assert_close!(
            p[1],
            row.values[1],
            PATH_TOL_CM,
            "Table 2 point {} y",
            row.label
        );
    }
}
