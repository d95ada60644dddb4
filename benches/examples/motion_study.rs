//! Motion study: every `timing.motion` (rest-to-rest exact, via, smooth, optimal), with and
//! without a jerk limit, over the arm study's seeded scenes (`examples/arm_scenes`) and the
//! paper's experiments 2 and 3, against the physical lower bound.
//!
//! `cargo run --release -p pickup-benches --example motion_study [-- SCENES]`
//!
//! For every scene and motion, `run::plan` (the planner included, as `pickup plan` runs it)
//! with `timing.method = "exact"`, once with the scenario's limits (Table 1) and once with
//! `robot.max_jerk = [250, 250, 250, 375, 375]` deg/s³ added. Recorded: the total time,
//! whether the pipeline's verification passed (and the reason when it did not, or when
//! `optimal` fell back to `smooth`), the ratio to the lower bound (the slowest joint's
//! bang-bang rest-to-rest time from start to goal, `summary::lower_bound`, the number the
//! report gives; with the jerk limit also the ratio to `summary::jerk_lower_bound`, the
//! double-S time, printed after the table) and the wall time of the plan.
//!
//! The summary is over the scenes where all four motions of a variant verified (the same
//! scenes for every motion), plus the share verified over all scenes. It then checks issue
//! 9's property on every scene: `optimal` never slower than `smooth`, `smooth` never slower
//! than `via` (both verified), and lists every violation.
//!
//! Deterministic: the scenes come from their seeds (ChaCha), the pipeline has no wall-clock
//! budget in these motions; `STUDY_THREADS` (default 2) threads share the plans, results kept
//! in scene order, so any thread count gives the same table (except the wall times).
//! `MOTION_STUDY_JOINTS=FILE` writes every scene's rest-to-rest joint waypoints (rad), one
//! JSON object per line, for comparisons outside the repository. `STUDY_VERBOSE` prints every
//! plan. `MOTION_STUDY_SEEDS=33,e2` keeps only the listed arm-study seeds (below `SCENES`)
//! and experiments (`e2`, `e3`).
#![allow(missing_docs)]

#[path = "arm_scenes/mod.rs"]
mod arm_scenes;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use pickup_pipeline::run;
use pickup_pipeline::scenario::{Motion, Scenario, TimingMethod, load};
use pickup_pipeline::summary::{jerk_lower_bound, lower_bound};

use arm_scenes::{KINDS, parse, scene};

/// The jerk limits of issue 9 (deg/s³), joints 1 to 5.
const JERK_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

/// Link radius of the study scenes (cm), as the arm study's default.
const LINK_RADIUS_CM: f64 = 1.0;

/// Relative slack of the "never slower" comparisons (rounding of totals).
const ORDER_TOL: f64 = 1e-9;

/// The motions compared, in table order.
const MOTIONS: [Motion; 4] = [
    Motion::RestToRest,
    Motion::Via,
    Motion::Smooth,
    Motion::Optimal,
];

/// One plan of one scene.
#[derive(Clone)]
struct Plan {
    total: f64,
    verified: bool,
    /// Why it did not verify (or failed), or the fallback's reason; empty otherwise.
    why: String,
    ratio: f64,
    /// The total over the bound with the jerk limit (`summary::jerk_lower_bound`; NaN
    /// without a jerk limit).
    jerk_ratio: f64,
    wall: f64,
    /// `optimal` replaced by `smooth`.
    fallback: bool,
}

/// One scene: its name, its plans by `[jerk][motion]`, its rest-to-rest joint waypoints.
struct SceneResult {
    name: String,
    plans: [[Plan; 4]; 2],
    joints: Vec<Vec<f64>>,
}

fn with_jerk(s: &mut Scenario) {
    let robot = s.robot.as_mut().expect("the scenes have a robot");
    for (l, j) in robot.limits.iter_mut().zip(JERK_DEG) {
        *l = l.with_jerk(j.to_radians()).expect("a positive jerk limit");
    }
}

fn plan_one(base: &Scenario, motion: Motion, jerk: bool) -> (Plan, Vec<Vec<f64>>) {
    let mut s = base.clone();
    s.timing.method = TimingMethod::Exact;
    s.timing.motion = motion;
    if jerk {
        with_jerk(&mut s);
    }
    let t0 = Instant::now();
    let result = run::plan(&s);
    let wall = t0.elapsed().as_secs_f64();
    match result {
        Ok(o) => {
            let total = o.trajectory.total_duration();
            let ratio = lower_bound(&o)
                .and_then(|b| b.ratio(total))
                .unwrap_or(f64::NAN);
            let jerk_ratio = jerk_lower_bound(&o)
                .and_then(|b| b.ratio(total))
                .unwrap_or(f64::NAN);
            let verified = o.verified();
            let why = if verified {
                o.timing
                    .fallback
                    .clone()
                    .map(|f| format!("fallback: {}", f.reason))
                    .unwrap_or_default()
            } else {
                o.verification.violations(o.scenario.units).join("; ")
            };
            let plan = Plan {
                total,
                verified,
                why,
                ratio,
                jerk_ratio,
                wall,
                fallback: o.timing.fallback.is_some(),
            };
            (plan, o.joints)
        }
        Err(e) => (
            Plan {
                total: f64::NAN,
                verified: false,
                why: format!("plan failed: {e}"),
                ratio: f64::NAN,
                jerk_ratio: f64::NAN,
                wall,
                fallback: false,
            },
            Vec::new(),
        ),
    }
}

fn study(name: String, s: &Scenario) -> SceneResult {
    let mut joints = Vec::new();
    let plans = [false, true].map(|jerk| {
        MOTIONS.map(|m| {
            let (p, j) = plan_one(s, m, jerk);
            if m == Motion::RestToRest && !jerk {
                joints = j;
            }
            p
        })
    });
    SceneResult {
        name,
        plans,
        joints,
    }
}

fn paper(file: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../scenarios/paper/{file}"));
    load(&path).expect("the paper's scenario loads")
}

/// Which scenes [`scenes`] keeps: `MOTION_STUDY_SEEDS`, a comma-separated list of arm-study
/// seeds and `e2` / `e3` (experiments 2 and 3), e.g. `33,e2`; unset, every scene.
struct Filter(Option<Vec<String>>);

impl Filter {
    fn from_env() -> Filter {
        Filter(std::env::var("MOTION_STUDY_SEEDS").ok().map(|v| {
            v.split(',')
                .map(|t| t.trim().to_string())
                .filter(|t| !t.is_empty())
                .collect()
        }))
    }

    fn keeps(&self, token: &str) -> bool {
        self.0.as_ref().is_none_or(|v| v.iter().any(|t| t == token))
    }
}

/// The scenes: the arm study's seeds `0..scenes` (given-up seeds skipped), then
/// experiments 2 and 3, those the [`Filter`] keeps.
fn scenes(count: u64, filter: &Filter) -> Vec<(String, Scenario)> {
    let mut out: Vec<(String, Scenario)> = (0..count)
        .filter(|seed| filter.keeps(&seed.to_string()))
        .filter_map(|seed| {
            let (text, _) = scene(seed, LINK_RADIUS_CM)?;
            let s = parse(&text).expect("drawn scene parses");
            Some((format!("seed {seed} ({})", KINDS[(seed % 3) as usize]), s))
        })
        .collect();
    if filter.keeps("e2") {
        out.push(("experiment 2".to_string(), paper("general-obstacle.toml")));
    }
    if filter.keeps("e3") {
        out.push(("experiment 3".to_string(), paper("local-minimum.toml")));
    }
    out
}

/// The `q` quantile (nearest rank below) of `v`; NaN when empty.
fn pct(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * q) as usize).min(v.len() - 1)]
}

fn main() {
    let count: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(36);
    let verbose = std::env::var_os("STUDY_VERBOSE").is_some();
    let threads: usize = std::env::var("STUDY_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(2)
        .max(1);
    let all = scenes(count, &Filter::from_env());
    let started = Instant::now();
    // Work shared through one counter (the next scene to take); results put back in scene
    // order, so the thread count changes only the wall times.
    let next = AtomicUsize::new(0);
    let slots: Vec<Option<SceneResult>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    // Each iteration takes a new index; at most `all.len()` of them do work.
                    for _ in 0..=all.len() {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some((name, s)) = all.get(i) else { break };
                        let r = study(name.clone(), s);
                        if verbose {
                            let at = started.elapsed().as_secs_f64();
                            eprintln!("{} done at {at:.0} s", r.name);
                        }
                        mine.push((i, r));
                    }
                    mine
                })
            })
            .collect();
        let mut slots: Vec<Option<SceneResult>> = all.iter().map(|_| None).collect();
        for w in workers {
            for (i, r) in w.join().expect("study thread") {
                slots[i] = Some(r);
            }
        }
        slots
    });
    let results: Vec<SceneResult> = slots.into_iter().flatten().collect();
    let experiments = results
        .iter()
        .filter(|r| r.name.starts_with("experiment"))
        .count();

    if let Some(path) = std::env::var_os("MOTION_STUDY_JOINTS") {
        let mut text = String::new();
        for r in results.iter().filter(|r| !r.joints.is_empty()) {
            let _ = writeln!(
                text,
                "{{\"scene\": \"{}\", \"joints\": {:?}}}",
                r.name, r.joints
            );
        }
        std::fs::write(&path, text).expect("joints file writable");
    }

    println!(
        "motion study: {} scenes ({} arm-study seeds of {count} drawn, {} of experiments 2 and 3), {threads} threads, {:.0} s",
        results.len(),
        results.len() - experiments,
        experiments,
        started.elapsed().as_secs_f64()
    );
    for r in &results {
        for (v, variant) in ["", ", jerk"].iter().enumerate() {
            let line: Vec<String> = MOTIONS
                .iter()
                .zip(&r.plans[v])
                .map(|(m, p)| {
                    format!(
                        "{} {:.4} s x{:.4} {}{} {:.2} s",
                        m.name(),
                        p.total,
                        p.ratio,
                        if p.verified { "ok" } else { "FAILED" },
                        if p.fallback { " (fallback)" } else { "" },
                        p.wall
                    )
                })
                .collect();
            println!("{}{variant}: {}", r.name, line.join(" | "));
            for (m, p) in MOTIONS.iter().zip(&r.plans[v]) {
                if !p.why.is_empty() && (verbose || !p.verified) {
                    println!("  {} {}: {}", r.name, m.name(), p.why);
                }
            }
        }
    }
    println!();
    println!(
        "| motion | jerk limit | verified | median total (s) | 90th pct total (s) | median total / bound | 90th pct total / bound | median wall per plan (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (v, variant) in ["no", "yes"].iter().enumerate() {
        let common: Vec<&SceneResult> = results
            .iter()
            .filter(|r| r.plans[v].iter().all(|p| p.verified))
            .collect();
        for (m, motion) in MOTIONS.iter().enumerate() {
            let verified = results.iter().filter(|r| r.plans[v][m].verified).count();
            let totals: Vec<f64> = common.iter().map(|r| r.plans[v][m].total).collect();
            let ratios: Vec<f64> = common.iter().map(|r| r.plans[v][m].ratio).collect();
            let walls: Vec<f64> = results.iter().map(|r| r.plans[v][m].wall).collect();
            let fallbacks = results.iter().filter(|r| r.plans[v][m].fallback).count();
            let fallback = if fallbacks > 0 {
                format!(" ({fallbacks} fell back to smooth)")
            } else {
                String::new()
            };
            println!(
                "| {} | {variant} | {verified} of {} ({:.0} %){fallback} | {:.3} | {:.3} | {:.4} | {:.4} | {:.3} |",
                motion.name(),
                results.len(),
                100.0 * verified as f64 / results.len() as f64,
                pct(&totals, 0.5),
                pct(&totals, 0.9),
                pct(&ratios, 0.5),
                pct(&ratios, 0.9),
                pct(&walls, 0.5),
            );
        }
        // `optimal` where it applied: the common scenes without a fallback to `smooth`.
        let applied: Vec<&Plan> = common
            .iter()
            .map(|r| &r.plans[v][3])
            .filter(|p| !p.fallback)
            .collect();
        let totals: Vec<f64> = applied.iter().map(|p| p.total).collect();
        let ratios: Vec<f64> = applied.iter().map(|p| p.ratio).collect();
        let walls: Vec<f64> = applied.iter().map(|p| p.wall).collect();
        println!(
            "| optimal, where it applied | {variant} | {} scenes | {:.3} | {:.3} | {:.4} | {:.4} | {:.3} |",
            applied.len(),
            pct(&totals, 0.5),
            pct(&totals, 0.9),
            pct(&ratios, 0.5),
            pct(&ratios, 0.9),
            pct(&walls, 0.5),
        );
        println!(
            "(variant jerk {variant}: totals and ratios over the {} scenes where all four motions verified)",
            common.len()
        );
    }
    // The jerk-limited plans against the tighter bound with the jerk limit.
    let common: Vec<&SceneResult> = results
        .iter()
        .filter(|r| r.plans[1].iter().all(|p| p.verified))
        .collect();
    for (m, motion) in MOTIONS.iter().enumerate() {
        let ratios: Vec<f64> = common.iter().map(|r| r.plans[1][m].jerk_ratio).collect();
        println!(
            "jerk limit, {}: total / bound with the jerk limit, median {:.4}, 90th pct {:.4}",
            motion.name(),
            pct(&ratios, 0.5),
            pct(&ratios, 0.9),
        );
    }
    println!();
    println!("issue 9's property (optimal <= smooth <= via on every scene, both verified):");
    let mut violations = 0;
    let mut compared = 0;
    for r in &results {
        for (v, variant) in ["", ", jerk"].iter().enumerate() {
            let [_, via, smooth, optimal] = &r.plans[v];
            for (slow, fast, a, b) in [
                ("via", "smooth", via, smooth),
                ("smooth", "optimal", smooth, optimal),
            ] {
                if !(a.verified && b.verified) {
                    println!(
                        "  {}{variant}: {fast} vs {slow} not compared ({slow} {}, {fast} {})",
                        r.name,
                        if a.verified {
                            "verified"
                        } else {
                            "not verified"
                        },
                        if b.verified {
                            "verified"
                        } else {
                            "not verified"
                        },
                    );
                    continue;
                }
                compared += 1;
                if b.total > a.total * (1.0 + ORDER_TOL) {
                    violations += 1;
                    println!(
                        "  VIOLATION {}{variant}: {fast} {:.4} s slower than {slow} {:.4} s (+{:.2} %)",
                        r.name,
                        b.total,
                        a.total,
                        100.0 * (b.total / a.total - 1.0)
                    );
                }
            }
        }
    }
    println!("{violations} violations in {compared} comparisons");
}
