//! One `optimal` plan of one scene, for profiling (`callgrind`, `perf`) and A/B runs.
//!
//! `cargo run --release -p pickup-benches --example optimal_scene -- SCENE [jerk]`
//!
//! `SCENE` is an arm-study seed (`benches/examples/arm_scenes`, elbow-up branch, 1 cm link
//! radius, as `motion_study`) or `e2` / `e3` (experiments 2 and 3). `jerk` adds
//! `robot.max_jerk = [250, 250, 250, 375, 375]` deg/s³. Prints the path's length, the
//! total, whether it verified, the planner used, the fallback's reason and the optimiser's
//! report; the wall time is the plan's (planner included), on a shared machine only a rough
//! figure. `OPTIMAL_SCENE_TOML=1` prints a drawn scene's file first (without the branch,
//! which `arm_scenes::parse` forces to elbow-up).
#![allow(missing_docs)]

#[path = "arm_scenes/mod.rs"]
mod arm_scenes;

use std::path::PathBuf;
use std::time::Instant;

use pickup_pipeline::run;
use pickup_pipeline::scenario::{Motion, Scenario, TimingMethod, load};

/// The jerk limits of issue 9 (deg/s³), joints 1 to 5 (as `motion_study`).
const JERK_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "33".to_string());
    let jerk = args.next().is_some_and(|a| a == "jerk");
    let mut s: Scenario = match which.as_str() {
        "e2" | "e3" => {
            let file = if which == "e2" {
                "general-obstacle.toml"
            } else {
                "local-minimum.toml"
            };
            let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join(format!("../scenarios/paper/{file}"));
            load(&path).expect("the paper's scenario loads")
        }
        seed => {
            let seed: u64 = seed.parse().expect("SCENE: a seed or e2 / e3");
            let (text, _) = arm_scenes::scene(seed, 1.0).expect("the seed draws a scene");
            if std::env::var_os("OPTIMAL_SCENE_TOML").is_some() {
                println!("{text}");
            }
            arm_scenes::parse(&text).expect("drawn scene parses")
        }
    };
    s.timing.method = TimingMethod::Exact;
    s.timing.motion = Motion::Optimal;
    if jerk {
        let robot = s.robot.as_mut().expect("the scenes have a robot");
        for (l, j) in robot.limits.iter_mut().zip(JERK_DEG) {
            *l = l.with_jerk(j.to_radians()).expect("a positive jerk limit");
        }
    }
    let t0 = Instant::now();
    let o = run::plan(&s).expect("plan");
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "scene {which}{}: path {} points, knots {}, total {:.4} s, verified {}, wall {wall:.2} s",
        if jerk { " jerk" } else { "" },
        o.path.len(),
        o.joints.len(),
        o.trajectory.total_duration(),
        o.verified(),
    );
    println!(
        "planner: {} (whole arm: {})",
        o.planner_used.name(),
        o.whole_arm
    );
    if let Some(f) = &o.timing.fallback {
        println!("fallback: {}", f.reason);
    }
    if let Some(r) = &o.timing.spline {
        println!("report: {r:?}");
    }
}
