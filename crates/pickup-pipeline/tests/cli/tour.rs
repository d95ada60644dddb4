//! `pickup tour`: the whole pick tour (issue 13). Every total is re-checked independently:
//! against single-ball tours, against a brute force over every order on the real leg times,
//! and the joined trajectory sample by sample (limits, closed-form FK, the ground).

use std::collections::BTreeMap;

use pickup_pipeline::tour::{self, Node, Order, TourOptions};
use test_support::parse_csv;

use crate::support::*;

/// Ball centres (cm) on both sides of the field's pole, within the paper arm's reach.
const BALLS: [[f64; 3]; 6] = [
    [35.0, 20.0, 3.3],
    [45.0, 30.0, 3.3],
    [50.0, 12.0, 3.3],
    [40.0, -15.0, 3.3],
    [52.0, -20.0, 3.3],
    [30.0, -25.0, 3.3],
];

/// Table 1 of docs/PAPER.md §2 (deg/s, deg/s²).
const VMAX: [f64; 5] = [120.0, 120.0, 120.0, 150.0, 150.0];
const AMAX: [f64; 5] = [50.0, 50.0, 50.0, 75.0, 75.0];

/// Floating-point slack of the limit checks (the verifier's own).
const SLACK: f64 = 1e-9;

/// A tour scenario (cm, deg) with the ground, one pole and the basket's box.
fn field(balls: &[[f64; 3]], capacity: usize) -> String {
    let mut s = String::from(
        "name = \"field\"\n[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\n\
         [task]\nbasket = [15, -40, 14]\n",
    );
    s += &format!("capacity = {capacity}\n");
    s += "[[obstacles]]\nshape = \"ground\"\n";
    s += "[[obstacles]]\nshape = \"cylinder\"\ncenter = [62, 0, 10]\nradius = 1\nheight = 20\n";
    s += "[[obstacles]]\nshape = \"box\"\ncenter = [15, -40, 4]\nhalf_extents = [5, 5, 4]\n";
    for b in balls {
        s += &format!("[[balls]]\nposition = [{}, {}, {}]\n", b[0], b[1], b[2]);
    }
    s
}

fn tour_json(name: &str, text: &str, extra: &[&str]) -> serde_json::Value {
    let file = scenario_file(name, text);
    let mut args = vec!["tour", file.as_str(), "--json"];
    args.extend_from_slice(extra);
    let r = pickup(&args);
    assert_eq!(r.code, 0, "{}", r.stderr);
    r.json()
}

#[test]
fn three_balls_with_capacity_one_take_the_sum_of_their_round_trips() {
    let three = tour_json("tour-three", &field(&BALLS[..3], 1), &[]);
    assert_eq!(three["trips"].as_array().expect("trips").len(), 3);
    let singles: f64 = (0..3)
        .map(|i| {
            f(&tour_json(&format!("tour-single-{i}"), &field(&BALLS[i..=i], 1), &[])["total_time"])
        })
        .sum();
    let total = f(&three["total_time"]);
    assert!((total - singles).abs() < 1e-9, "{total} vs {singles}");
    // The legs and the six dwells add up to the total.
    let legs: f64 = three["legs"]
        .as_array()
        .expect("legs")
        .iter()
        .map(|l| f(&l["time"]))
        .sum();
    assert!(
        (legs + 6.0 * 0.2 - total).abs() < 1e-9,
        "{legs} + 1.2 vs {total}"
    );
}

#[test]
fn capacity_three_is_never_slower_than_capacity_one() {
    let one = f(&tour_json("tour-cap1", &field(&BALLS[..4], 1), &[])["total_time"]);
    let three = tour_json("tour-cap3", &field(&BALLS[..4], 3), &[]);
    let t3 = f(&three["total_time"]);
    assert!(t3 <= one + 1e-9, "capacity 3: {t3} s, capacity 1: {one} s");
    assert!(
        three["trips"]
            .as_array()
            .expect("trips")
            .iter()
            .all(|t| t.as_array().expect("trip").len() <= 3)
    );
    // The nearest-neighbour comparison is on the same real leg times: never faster.
    assert!(f(&three["nearest"]["total_time"]) >= t3 - 1e-9);
}

/// A verified tour report that skipped no ball and picked `balls` in its trips.
fn assert_verified_picking_all(report: &serde_json::Value, balls: usize) {
    assert_eq!(report["status"], "verified");
    assert_eq!(report["verification"]["verified"], true);
    assert!(report["skipped"].as_array().expect("skipped").is_empty());
    let picked: usize = report["trips"]
        .as_array()
        .expect("trips")
        .iter()
        .map(|t| t.as_array().expect("trip").len())
        .sum();
    assert_eq!(picked, balls);
}

/// The paper's arm written out as modified D-H links (test_support's custom arm): a custom
/// chain, so every configuration comes from numeric IK, and a leg's end at a place (IK
/// continued down onto it) and the next leg's start there (IK from the seeds) are two solves
/// of one point. They must meet to 1e-9 rad; before the solutions were polished to 1e-12
/// they differed by about 1e-8 and the tour failed ("the legs do not meet").
#[test]
fn a_custom_chains_legs_meet_at_every_place() {
    let links = "[robot]\nconvention = \"modified\"\nlinks = [{ alpha = 0, a = 0, d = 24 }, \
                 { alpha = -90, a = 0, d = 0 }, { alpha = 0, a = 33, d = 0 }, \
                 { alpha = 0, a = 21, d = 0 }, { alpha = -90, a = 5, d = 9 }]\n\
                 max_velocity = [120, 120, 120, 150, 150]\nmax_acceleration = [50, 50, 50, 75, 75]\n";
    let text = field(&BALLS[..4], 2).replace("[robot]\npreset = \"paper-5dof\"\n", links);
    assert!(text.contains("convention = \"modified\""));
    let report = tour_json("tour-custom-chain", &text, &[]);
    assert_verified_picking_all(&report, 4);
}

/// `scenarios/tour/six-joint-field.toml`: a six-joint arm of the UR5's shape (no analytic IK,
/// eight shapes per pose) over a field of five balls round its base and a basket. A leg's
/// path IK, continued from the start place's configuration, arrived at the goal in another shape (joint 1 or 3 turned by 200-240°) on
/// 11 of its 15 legs, so the legs did not meet and the tour failed; each leg now solves its
/// descent back from the goal place's configuration and crosses between the two raised
/// configurations, and a leg that still arrives elsewhere is a failed leg, not a failed tour.
#[test]
fn a_six_joint_arms_legs_arrive_in_each_places_configuration() {
    let text = include_str!("../../../../scenarios/tour/six-joint-field.toml");
    assert!(text.contains("convention = \"standard\""));
    let report = tour_json("tour-six-joint", text, &[]);
    assert_verified_picking_all(&report, 5);
}

/// The same field asking for `optimal` (the tool free between the balls, as the file has
/// it): every moving leg runs `optimal` and names it in `report.json` and the text, no leg
/// falls back, and the tour is faster than the file's own `smooth` legs.
#[test]
fn a_tours_legs_name_the_motion_that_ran() {
    let text = include_str!("../../../../scenarios/tour/six-joint-field.toml");
    assert!(!text.contains("[timing]"));
    let file = scenario_file(
        "tour-six-joint-optimal",
        &format!("{text}\n[timing]\nmotion = \"optimal\"\n"),
    );
    let out = temp_dir("tour-six-joint-optimal-out");
    let r = pickup(&["tour", &file, "--out", out.to_str().expect("utf-8")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report = report_json(&out);
    assert_eq!(report["motion"], "optimal");
    let legs = report["legs"].as_array().expect("legs");
    let mut moving = 0;
    for (i, leg) in legs.iter().enumerate() {
        if f(&leg["time"]) == 0.0 {
            assert!(leg["motion"].is_null(), "leg {i}: {leg}");
            continue;
        }
        moving += 1;
        assert_eq!(leg["motion"], "optimal", "leg {i}");
        assert!(leg["motion_fallback"].is_null(), "leg {i}: {leg}");
    }
    assert!(moving >= 5, "{moving}");
    assert!(!r.stdout.contains("leg(s)"), "{}", r.stdout);
    let smooth = tour_json("tour-six-joint", text, &[]);
    assert!(
        f(&report["total_time"]) < f(&smooth["total_time"]),
        "{} against {}",
        report["total_time"],
        smooth["total_time"]
    );
}

/// Every order of `n` balls split into trips of at most `capacity`, the least total on
/// `times` (brute force, independent of pick-tour).
fn brute_force(n: usize, capacity: usize, dwell: f64, times: &BTreeMap<(Node, Node), f64>) -> f64 {
    fn permutations(items: &mut Vec<usize>, k: usize, out: &mut Vec<Vec<usize>>) {
        if k == items.len() {
            out.push(items.clone());
            return;
        }
        for i in k..items.len() {
            items.swap(k, i);
            permutations(items, k + 1, out);
            items.swap(k, i);
        }
    }
    let mut orders = Vec::new();
    permutations(&mut (0..n).collect(), 0, &mut orders);
    // Home is the basket in these fields: that leg has no motion (and is not planned).
    let leg = |a: Node, b: Node| match times.get(&(a, b)) {
        Some(&t) => t,
        None if (a, b) == (Node::Basket, Node::Home) => 0.0,
        None => f64::INFINITY,
    };
    let mut best = f64::INFINITY;
    for order in &orders {
        // Bit k of `cuts` set: a trip ends after the k-th ball of the order.
        for cuts in 0u32..(1 << (n - 1)) {
            let mut trips = vec![vec![order[0]]];
            for k in 1..n {
                if cuts & (1 << (k - 1)) != 0 {
                    trips.push(Vec::new());
                }
                trips.last_mut().expect("trip").push(order[k]);
            }
            if trips.iter().any(|t| t.len() > capacity) {
                continue;
            }
            let mut total = dwell * (n + trips.len()) as f64 + leg(Node::Basket, Node::Home);
            for (k, trip) in trips.iter().enumerate() {
                let mut at = if k == 0 { Node::Home } else { Node::Basket };
                for &b in trip {
                    total += leg(at, Node::Ball(b));
                    at = Node::Ball(b);
                }
                total += leg(at, Node::Basket);
            }
            best = best.min(total);
        }
    }
    best
}

#[test]
fn optimal_order_equals_brute_force_and_the_lazy_evaluation_plans_fewer_legs() {
    let path = scenario_file("tour-brute", &field(&BALLS, 2));
    let s = pickup_pipeline::run::load_checked(std::path::Path::new(&path)).expect("valid");
    let options = TourOptions {
        threads: 2,
        ..TourOptions::default()
    };
    // Six balls: every pair planned, the brute force runs on real times only.
    let all = tour::plan_tour(&s, options).expect("tour");
    assert_eq!(
        all.leg_times.len(),
        all.pairs - 1,
        "every pair but basket -> home (one place)"
    );
    // Each unordered pair is planned once (home is the basket here): basket <-> ball and
    // ball <-> ball; the other direction is its verified time reverse.
    let n = BALLS.len();
    assert_eq!(all.legs_planned, n + n * (n - 1) / 2);
    // The lower bounds are admissible: no leg planned (or reversed) is faster.
    let (kept, _, bounds) = tour::bound_costs(&s).expect("bounds");
    let local = |node: Node| match node {
        Node::Ball(i) => Node::Ball(kept.iter().position(|&k| k == i).expect("kept")),
        other => other,
    };
    for (&(a, b), &t) in &all.leg_times {
        let bound = bounds.cost(local(a), local(b)).expect("bound");
        assert!(
            bound <= t,
            "leg {a} -> {b}: bound {bound} s above its time {t} s"
        );
    }
    let best = brute_force(BALLS.len(), 2, 0.2, &all.leg_times);
    assert!(
        (all.tour.total - best).abs() < 1e-9,
        "{} vs brute force {best}",
        all.tour.total
    );
    // The lazy evaluation on the same field: the same optimum (the exact solver on lower
    // bounds is optimal once its tour uses planned legs only), fewer legs planned.
    let lazy = tour::plan_tour(
        &s,
        TourOptions {
            plan_all_pairs_max: 0,
            ..options
        },
    )
    .expect("lazy");
    assert!(lazy.converged);
    assert!(
        (lazy.tour.total - best).abs() < 1e-9,
        "lazy {} vs {best}",
        lazy.tour.total
    );
    assert!(lazy.legs_planned <= all.legs_planned);
    for (k, t) in &lazy.leg_times {
        assert_eq!(all.leg_times.get(k), Some(t), "leg {k:?} is planned alike");
    }
    // Nearest neighbour on the same times is no faster.
    let nn = tour::plan_tour(
        &s,
        TourOptions {
            order: Order::Nearest,
            ..options
        },
    )
    .expect("nn");
    assert!(nn.tour.total >= best - 1e-9);
}

#[test]
fn unreachable_and_colliding_balls_are_reported_and_skipped() {
    let mut balls = BALLS[..2].to_vec();
    balls.push([70.0, 0.0, 3.3]); // beyond reach
    balls.push([15.0, -40.0, 3.0]); // inside the basket's box
    let text = field(&balls, 2);
    let j = tour_json("tour-skip", &text, &[]);
    let skipped = j["skipped"].as_array().expect("skipped");
    assert_eq!(skipped.len(), 2, "{skipped:?}");
    assert_eq!(skipped[0]["ball"], 2);
    let reason = skipped[0]["reason"].as_str().expect("reason");
    assert!(reason.contains("out of reach"), "{reason}");
    assert_eq!(skipped[1]["ball"], 3);
    let reason = skipped[1]["reason"].as_str().expect("reason");
    assert!(
        reason.contains("collides") && reason.contains("obstacles[2]"),
        "{reason}"
    );
    let picked: Vec<u64> = j["trips"]
        .as_array()
        .expect("trips")
        .iter()
        .flat_map(|t| {
            t.as_array()
                .expect("trip")
                .iter()
                .map(|b| b.as_u64().expect("ball"))
        })
        .collect();
    let mut sorted = picked.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, vec![0, 1]);
    // --all: a skipped ball fails the command.
    let file = scenario_file("tour-skip-all", &text);
    let r = pickup(&["tour", &file, "--all"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("--all: 2 ball(s) skipped"),
        "{}",
        r.stderr
    );
    // The same from the file's `task.pick_all`.
    let strict = text.replace("capacity = 2\n", "capacity = 2\npick_all = true\n");
    let r = pickup(&["tour", &scenario_file("tour-skip-key", &strict)]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr.contains("task.pick_all: 2 ball(s) skipped"),
        "{}",
        r.stderr
    );
}

#[test]
fn joined_trajectory_is_verified_at_every_sample() {
    let file = scenario_file("tour-joined", &field(&BALLS[..3], 2));
    let dir = temp_dir("tour-joined-out");
    let out = dir.join("out");
    let r = pickup(&["tour", &file, "--out", out.to_str().expect("utf-8")]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report = report_json(&out);
    assert_eq!(report["verification"]["verified"], true);
    assert_eq!(report["status"], "verified");
    // The legs into the basket run the basket -> ball plans backwards: the checks below
    // re-check reversed legs sample by sample.
    let reversed = report["legs"]
        .as_array()
        .expect("legs")
        .iter()
        .filter(|l| l["reversed"] == true)
        .count();
    assert!(reversed > 0, "no reversed leg in {report}");
    // Counted over both orders evaluated (the nearest-neighbour comparison's too).
    assert!(report["legs_reversed"].as_u64() >= Some(reversed as u64));
    for name in ["tour.svg", "report.html"] {
        assert!(out.join(name).is_file(), "{name}");
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).expect("csv");
    let header = csv.lines().next().expect("header");
    assert!(
        header.starts_with("t_s,q1_deg") && header.ends_with("x_cm,y_cm,z_cm,leg"),
        "{header}"
    );
    let rows = parse_csv(&csv);
    // Columns by their header names (the values exclude the time column).
    let col = |name: &str| {
        header
            .split(',')
            .position(|h| h.trim() == name)
            .unwrap_or_else(|| panic!("no column {name} in {header}"))
            - 1
    };
    let (x, leg) = (col("x_cm"), col("leg"));
    let legs = report["legs"].as_array().expect("legs").len();
    let total = f(&report["total_time"]);
    let dt = 1.0 / 1000.0;
    let mut last_leg = 0.0;
    for (k, row) in rows.iter().enumerate() {
        let t: f64 = row.label.parse().expect("t");
        let v = &row.values;
        let (q, vel, acc) = (&v[0..5], &v[5..10], &v[10..15]);
        for j in 0..5 {
            assert!(
                vel[j].abs() <= VMAX[j] * (1.0 + SLACK),
                "t {t}: v{} = {}",
                j + 1,
                vel[j]
            );
            assert!(
                acc[j].abs() <= AMAX[j] * (1.0 + SLACK),
                "t {t}: a{} = {}",
                j + 1,
                acc[j]
            );
        }
        // The tool position from the closed-form FK, and the ground.
        let p = paper_fk_cm(q);
        for (a, b) in p.iter().zip(&v[x..x + 3]) {
            assert!(
                (a - b).abs() < 1e-4,
                "t {t}: fk {p:?} vs csv {:?}",
                &v[x..x + 3]
            );
        }
        assert!(v[x + 2] > 0.0, "t {t}: the tool at z = {} cm", v[x + 2]);
        // Continuity: no joint moves faster than its limit between samples.
        if let Some(prev) = k.checked_sub(1).map(|i| &rows[i].values) {
            for j in 0..5 {
                assert!(
                    (q[j] - prev[j]).abs() <= VMAX[j] * dt * (1.0 + 1e-6) + 1e-6,
                    "t {t}: jump in q{}",
                    j + 1
                );
            }
        }
        assert!(
            v[leg] >= last_leg && (v[leg] as usize) < legs,
            "t {t}: leg {}",
            v[leg]
        );
        last_leg = v[leg];
        assert!(t <= total + dt);
    }
    assert!(
        (rows.len() as f64 - total / dt).abs() <= 2.0,
        "{} samples for {total} s",
        rows.len()
    );
}

#[test]
fn threads_one_and_two_and_a_second_run_give_the_same_report() {
    let text = field(&BALLS[..4], 2);
    let one = tour_json("tour-t1", &text, &["--threads", "1"]);
    let two = tour_json("tour-t2", &text, &["--threads", "2"]);
    assert_eq!(one, two);
    // A second run (another process, another moment's load): the same report, and no leg's
    // planning was stopped by the clock (the deterministic budgets ended every search).
    let again = tour_json("tour-t2-again", &text, &["--threads", "2"]);
    assert_eq!(two, again);
    assert!(one.get("stop_reason").is_none(), "{one:#}");
}

#[test]
fn plan_on_a_tour_scenario_says_to_use_tour() {
    let file = scenario_file("tour-plan", &field(&BALLS[..1], 1));
    let r = pickup(&["plan", &file]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains(&format!(": use `pickup tour {file}`")),
        "{}",
        r.stderr
    );
    // One message in plain words: no run of spaces inside it.
    assert!(!r.stderr.trim().contains("  "), "{}", r.stderr);
    let r = pickup(&["validate", &file]);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn the_example_tours_validate() {
    for file in [
        "scenarios/tour/tennis-court.toml",
        "scenarios/tour/field-20.toml",
        "scenarios/tour/six-joint-field.toml",
    ] {
        let r = pickup(&["validate", file]);
        assert_eq!(r.code, 0, "{file}: {}", r.stderr);
    }
}
