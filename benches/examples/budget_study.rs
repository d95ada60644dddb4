//! Deterministic budgets: how long `run::plan` takes when only the iteration budgets stop its
//! searches (the wall-clock safety net `planner.time_limit` raised to its largest value, so it
//! cannot fire), on the arm study's scenes and the paper's experiments 2 and 3.
//!
//! `cargo run --release -p pickup-benches --example budget_study [-- SCENES [METHOD]]`
//!
//! METHOD is `rrt-star` (default: the scenario's planner refines its whole budget in tool
//! space, then with the whole arm), `improved-apf` or `apf`. For each scene: the wall time of
//! `plan`, the route that won, the winning run's iterations and tree nodes, whether any search
//! stopped on the clock (it must not), and that a second run gives the same path bit for bit.
#![allow(missing_docs)]

#[path = "arm_scenes/mod.rs"]
mod arm_scenes;

use std::time::Instant;

use pickup_pipeline::run;
use pickup_pipeline::scenario::{self, PlannerMethod, Scenario};

use arm_scenes::{parse, scene};

/// The safety net, raised so that only the deterministic budgets stop a search (s).
const NO_CLOCK_S: f64 = scenario::bounds::TIME_LIMIT_S;

fn without_clock(mut s: Scenario) -> Scenario {
    s.planner.improved.time_budget_s = NO_CLOCK_S;
    s.planner.classic.time_budget_s = NO_CLOCK_S;
    s.planner.rrt.time_budget_s = NO_CLOCK_S;
    s
}

/// One `plan` run: wall time (s), a summary line, the path's bits.
fn timed(s: &Scenario) -> (f64, String, Vec<u64>) {
    let t0 = Instant::now();
    let result = run::plan(s);
    let time = t0.elapsed().as_secs_f64();
    match result {
        Ok(o) => {
            let st = &o.planner.plan.stats;
            let bits = o
                .path
                .iter()
                .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .collect();
            let line = format!(
                "{:<40} verified {:<5} steps {:>5} nodes {:>5} clock {}",
                o.planner_used.name(),
                o.verified(),
                st.steps,
                st.tree_nodes,
                if st.time_limited { "FIRED" } else { "-" },
            );
            (time, line, bits)
        }
        Err(e) => (time, format!("error: {e}"), Vec::new()),
    }
}

fn report(name: &str, s: &Scenario, times: &mut Vec<f64>) {
    let (t, line, bits) = timed(s);
    let (_, _, again) = timed(s);
    times.push(t);
    let same = if bits == again { "same" } else { "DIFFERENT" };
    println!("{name:<22} {t:>8.3} s  {line}  rerun {same}");
}

fn main() {
    let mut args = std::env::args().skip(1);
    let scenes: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(9);
    let method = args
        .next()
        .and_then(|m| {
            PlannerMethod::ALL
                .iter()
                .find(|(name, _)| *name == m)
                .map(|m| m.1)
        })
        .unwrap_or(PlannerMethod::RrtStar);
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper/");
    let mut times = Vec::new();
    for file in ["general-obstacle", "local-minimum"] {
        let s = scenario::load(std::path::Path::new(&format!("{root}{file}.toml")))
            .expect("paper scenario loads");
        report(file, &without_clock(s), &mut times);
    }
    let mut arm = Vec::new();
    for seed in 0..scenes {
        let Some((text, _)) = scene(seed, 1.0) else {
            continue;
        };
        let mut s = parse(&text).expect("drawn scene parses");
        s.planner.method = method;
        report(&format!("arm scene {seed}"), &without_clock(s), &mut arm);
    }
    arm.sort_by(f64::total_cmp);
    if let (Some(median), Some(max)) = (arm.get(arm.len() / 2), arm.last()) {
        println!(
            "arm scenes ({}): median {median:.3} s, max {max:.3} s",
            arm.len()
        );
    }
}
