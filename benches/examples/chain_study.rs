//! Custom-chain study: `pickup plan` (`run::plan`) on seeded scenes of a six-joint arm of
//! the UR5's shape, which has no analytic IK in the project: every configuration comes from
//! numeric IK.
//!
//! `cargo run --release -p pickup-benches --example chain_study [-- SCENES]` (default 60;
//! `STUDY_VERBOSE=1` prints every scene, `STUDY_TOML=K` prints scene K's file only,
//! `STUDY_LIMIT=L` gives every joint the position limits ±L deg instead of ±180 deg,
//! `STUDY_MOTION=M` sets `timing.motion` instead of the default `optimal`, `STUDY_JERK=J`
//! gives every joint the jerk limit J deg/s³, `STUDY_TILT=1` prints every verified plan's
//! largest tool tilt from straight down, by FK).
//!
//! Each scene: the arm (standard D-H, 3 cm links, Table 1-like limits) over the ground, the
//! tool pointing down at start and goal 5 cm above the ground, 30 to 70 cm from the base
//! axis at any azimuth and at least 30 cm apart; 0 to 2 obstacles near the straight line
//! between them (30-70 % of the way, up to 8 cm off it): a pole (radius 2 to 4 cm, 30 to
//! 80 cm high) or a sphere (radius 5 to 10 cm, its centre 20 to 50 cm high). Every scene
//! is kept, feasible or not: the study counts what the tool makes of it.
//!
//! Per scene it reports whether the file is valid (`run::geometry_problems`: an end whose
//! every allowed configuration collides is not), whether the plan verified, the route
//! (`run::PlannerUsed`) and the motion's total time.
#![allow(missing_docs)]

use std::collections::BTreeMap;
use std::time::Instant;

use pickup_pipeline::run;
use pickup_pipeline::scenario;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::{UR5_SHAPED_ROBOT as ARM, unit_f64};

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

/// The scene of seed `k`, as a scenario file.
fn scene(k: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(7_000 + k);
    let end = |rng: &mut ChaCha8Rng| {
        let r = uniform(rng, 0.3, 0.7);
        let t = uniform(rng, 0.0, std::f64::consts::TAU);
        [r * t.cos(), r * t.sin(), 0.05]
    };
    let a = end(&mut rng);
    let mut b = end(&mut rng);
    // Bounded: the chance that a draw is within 30 cm is below one half.
    for _ in 0..1000 {
        if ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() >= 0.3 {
            break;
        }
        b = end(&mut rng);
    }
    let mut arm = match std::env::var("STUDY_LIMIT") {
        Ok(l) => ARM.replace("{ alpha", &format!("{{ min = -{l}, max = {l}, alpha")),
        Err(_) => ARM.to_string(),
    };
    if let Ok(j) = std::env::var("STUDY_JERK") {
        arm += &format!("max_jerk = [{j}, {j}, {j}, {j}, {j}, {j}]\n");
    }
    let mut text = format!(
        "name = \"chain-{k:02}\"\n[units]\nlength = \"m\"\nangle = \"deg\"\n{arm}[task]\n\
         start = [{:.4}, {:.4}, {:.4}]\ngoal = [{:.4}, {:.4}, {:.4}]\n",
        a[0], a[1], a[2], b[0], b[1], b[2]
    );
    let count = rng.next_u64() % 3;
    for _ in 0..count {
        let s = uniform(&mut rng, 0.3, 0.7);
        let c = [
            a[0] + s * (b[0] - a[0]) + uniform(&mut rng, -0.08, 0.08),
            a[1] + s * (b[1] - a[1]) + uniform(&mut rng, -0.08, 0.08),
        ];
        if rng.next_u64() % 2 == 0 {
            let h = uniform(&mut rng, 0.3, 0.8);
            let radius = uniform(&mut rng, 0.02, 0.04);
            text += &format!(
                "[[obstacles]]\nshape = \"cylinder\"\ncenter = [{:.4}, {:.4}, {:.4}]\n\
                 radius = {radius:.4}\nheight = {h:.4}\n",
                c[0],
                c[1],
                h / 2.0
            );
        } else {
            let z = uniform(&mut rng, 0.2, 0.5);
            let radius = uniform(&mut rng, 0.05, 0.1);
            text += &format!(
                "[[obstacles]]\nshape = \"sphere\"\ncenter = [{:.4}, {:.4}, {z:.4}]\n\
                 radius = {radius:.4}\n",
                c[0], c[1]
            );
        }
    }
    text += "[[obstacles]]\nshape = \"ground\"\n[output]\nsample_rate = 200\n";
    if let Ok(m) = std::env::var("STUDY_MOTION") {
        text += &format!("[timing]\nmotion = \"{m}\"\n");
    }
    text
}

fn main() {
    let scenes: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(60);
    let verbose = std::env::var_os("STUDY_VERBOSE").is_some();
    let tilts = std::env::var_os("STUDY_TILT").is_some();
    if let Some(k) = std::env::var("STUDY_TOML")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        print!("{}", scene(k));
        return;
    }
    let started = Instant::now();
    let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
    let mut routes: BTreeMap<String, usize> = BTreeMap::new();
    let mut fallbacks: BTreeMap<String, usize> = BTreeMap::new();
    let mut totals = Vec::new();
    for k in 0..scenes {
        let text = scene(k);
        let s = match scenario::parse(&text, "chain.toml", "chain") {
            Ok(s) => s,
            Err(e) => {
                println!("scene {k}: the generator wrote an invalid file: {e}");
                *outcomes.entry("generator error".into()).or_default() += 1;
                continue;
            }
        };
        let problems = run::geometry_problems(&s);
        let t0 = Instant::now();
        let (what, route, total) = if !problems.is_empty() {
            (
                "invalid (geometry problems: an end collides or is out of reach)",
                String::new(),
                f64::NAN,
            )
        } else {
            match run::plan(&s) {
                Ok(o) if o.verified() => {
                    totals.push(o.timing.total());
                    if tilts {
                        // The tool's largest tilt from straight down, by FK at 1 kHz (the
                        // tool-free route's too, which verification does not read).
                        let mut worst: f64 = 0.0;
                        for x in o.trajectory.sample(1000.0).unwrap_or_default() {
                            if let Ok(frame) = o.robot.chain().fk(&x.position) {
                                let z = frame.matrix3.z_axis;
                                let down = glam::DVec3::NEG_Z;
                                worst = worst.max(z.cross(down).length().atan2(z.dot(down)));
                            }
                        }
                        println!(
                            "scene {k}: tool tilt up to {:.2} deg, route {:?}, ran {:?}",
                            worst.to_degrees(),
                            o.planner_used,
                            o.timing.ran(s.timing.motion)
                        );
                    }
                    if let Some(f) = &o.timing.fallback {
                        *fallbacks.entry(format!("{:?}", f.motion)).or_default() += 1;
                        if verbose {
                            println!("scene {k}: {:?} ran: {}", f.motion, f.reason);
                        }
                    }
                    (
                        "verified",
                        format!("{:?}", o.planner_used),
                        o.timing.total(),
                    )
                }
                Ok(o) => (
                    "not verified",
                    format!("{:?}", o.planner_used),
                    o.timing.total(),
                ),
                Err(e) => {
                    if verbose {
                        println!("scene {k}: {e}");
                    }
                    ("plan error", String::new(), f64::NAN)
                }
            }
        };
        *outcomes.entry(what.into()).or_default() += 1;
        if !route.is_empty() {
            *routes.entry(route.clone()).or_default() += 1;
        }
        if verbose {
            println!(
                "scene {k}: {what} {route} total {total:.4} s, wall {:.2} s",
                t0.elapsed().as_secs_f64()
            );
        }
    }
    println!("{scenes} scenes of a UR5-shaped six-joint arm over the ground (seeds 7000..):");
    for (what, n) in &outcomes {
        println!("  {what}: {n}");
    }
    for (route, n) in &routes {
        println!("  route {route}: {n}");
    }
    for (motion, n) in &fallbacks {
        println!("  verified with {motion} in place of the motion asked: {n}");
    }
    let sum: f64 = totals.iter().sum();
    println!(
        "  verified motions' total time: {sum:.4} s over {} plans; wall {:.1} s",
        totals.len(),
        started.elapsed().as_secs_f64()
    );
}
