//! Whole-arm study: `pickup plan` (`run::plan`) on seeded scenes built to block the arm's
//! links, not the tool's straight line, against an independent long-budget joint-space search.
//!
//! `cargo run --release -p pickup-benches --example arm_study [-- SCENES [LINK_RADIUS_CM]]`
//!
//! Each scene: the paper's arm, tool pointing down, start and goal 20 to 45 degrees either
//! side of the x axis, 30 to 45 cm from the base axis, 0 to 12 cm high; one obstacle in
//! the arm's way, by kind (seed mod 3):
//! - a tall pole (30 to 45 cm high, radius 1 to 2.5 cm) between the base and the tool's
//!   path, 12 to 25 cm from the base axis at an azimuth between the ends';
//! - a box at the upper arm's height (z 25 to 35 cm), 10 to 22 cm from the base axis;
//! - a sphere (radius 2 to 4 cm) at the elbow of the configuration at the straight path's
//!   midpoint, up to 3 cm off it.
//!
//! Every scene is planned on the elbow-up branch (`task.branch = "elbow-up"`; the scenes
//! have no ground, and for these floor-level targets the elbow-down branch would put the
//! elbow below the floor).
//!
//! A scene whose start or goal pose already collides (`run::end_pose_problems`) or whose
//! straight tool line touches the obstacle is drawn again (counted). `plan` runs once per
//! scenario planner (improved APF, classic APF, and RRT* on the first 30 scenes; spatial,
//! 2 cm step; timing exact;
//! 100 Hz verification), and reports which route produced the plan (`run::PlannerUsed`).
//!
//! Whether a clear motion exists is decided by this file's own long-budget search in joint
//! space ([`StudySpace`]): `apf_plan::RrtConnect` (6 000 iterations, 0.05 rad step, two
//! seeds; 60 s wall-clock cap) between the elbow-up end configurations, over a clearance written here (closed-form
//! distances of the shapes, convex minimisation along every arm piece, segment distances for
//! self-collision; no `ArmModel`, no tool-space field), every edge certified, each path then
//! shortened by random certified shortcuts. Its shortest executed tool path (FK along the
//! joint-space lines) is the "best found", with the planners' own verified motions.
#![allow(missing_docs)]

#[path = "arm_scenes/mod.rs"]
mod arm_scenes;

use std::time::Instant;

use apf_plan::{ConfigSpace, RrtConnect, RrtConnectOptions, certify_joint_edge};
use dh_kin::{Branch, Chain, PitchYawArm, PitchYawTarget};
use glam::DVec3;
use pickup_pipeline::run::{self, PlannerUsed};
use pickup_pipeline::scenario::{Obstacle, PlannerMethod, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

use arm_scenes::{KINDS, SAMPLE_RATE, parse, scene};

/// Length of the executed tool path (m): FK at every verification sample.
fn executed_length(o: &run::Outcome) -> f64 {
    let Ok(samples) = o.trajectory.sample(SAMPLE_RATE) else {
        return f64::NAN;
    };
    let tips: Vec<DVec3> = samples
        .iter()
        .filter_map(|s| o.robot.tool_position(&s.position).ok())
        .collect();
    tips.windows(2).map(|w| (w[1] - w[0]).length()).sum()
}

/// Iterations of one long-budget joint-space run.
const LONG_ITERATIONS: usize = 6_000;
/// Step of the long-budget joint-space runs (rad).
const LONG_STEP: f64 = 0.05;
/// Halvings allowed per inconclusive edge piece in the long search.
const LONG_DEPTH: u32 = 16;
/// Seeds of the long search per scene.
const LONG_SEEDS: u64 = 2;
/// Wall-clock budget of one long run (s).
const LONG_TIME_S: f64 = 60.0;
/// Random shortcut attempts on each long-search path.
const SHORTCUT_ROUNDS: usize = 300;
/// Iterations of the golden-section minimisation along a piece (relative bracket 0.618^n).
const GOLDEN_ITERATIONS: usize = 60;
/// Slack subtracted from every minimised distance (m): the bracket left by the minimisation.
const MIN_SLACK: f64 = 1e-7;
/// Joint-space spacing of the FK samples that measure a joint path's tool length (rad).
const LENGTH_SPACING: f64 = 0.005;

/// Signed distance from `p` to an obstacle, written out per shape (this study's own).
fn shape_distance(o: &Obstacle, p: DVec3) -> f64 {
    match *o {
        Obstacle::Sphere { center, radius } => (p - center).length() - radius,
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => {
            let radial = (p - center).truncate().length() - radius;
            let axial = (p.z - center.z).abs() - 0.5 * height;
            if radial > 0.0 && axial > 0.0 {
                radial.hypot(axial)
            } else {
                radial.max(axial)
            }
        }
        Obstacle::Box {
            center,
            half_extents,
        } => {
            let q = (p - center).abs() - half_extents;
            q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
        }
        Obstacle::Ground { height } => p.z - height,
    }
}

/// Minimum of a convex function of `t` in `[0, 1]` by golden section.
fn convex_min(f: impl Fn(f64) -> f64) -> f64 {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (0.0, 1.0);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..GOLDEN_ITERATIONS {
        if fc < fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    f(0.0).min(f(1.0)).min(fc).min(fd) - MIN_SLACK
}

/// Distance from `p` to the segment `a`-`b`.
fn point_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let d = b - a;
    let t = if d.length_squared() > 0.0 {
        ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * t - p).length()
}

/// The study's own whole-arm clearance over the paper arm's joint angles: every piece of
/// dh-kin's link polyline as a capsule of the link radius against every obstacle (convex:
/// minimised along the piece), self-collision of non-adjacent pieces (the base column
/// included), the required clearance subtracted. Travel bound: dh-kin's axis radii.
struct StudySpace {
    chain: Chain,
    obstacles: Vec<Obstacle>,
    radius: f64,
    clearance: f64,
    bounds: Vec<(f64, f64)>,
    radii: Vec<f64>,
    pairs: Vec<(usize, usize)>,
}

impl StudySpace {
    fn new(s: &Scenario) -> Self {
        let chain = PitchYawArm::paper().chain().clone();
        let radius = s.robot.as_ref().map_or(0.0, |r| r.link_radius);
        let p0 = chain.link_points(&[0.0; 5]).expect("fk");
        let p1 = chain.link_points(&[1.0; 5]).expect("fk");
        let fixed = p0
            .iter()
            .zip(&p1)
            .take_while(|(a, b)| (**a - **b).length() < 1e-12)
            .count();
        let len: Vec<f64> = p0.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let mut pairs = Vec::new();
        for i in 0..len.len() {
            for j in i + 2..len.len() {
                let between: f64 = len[i + 1..j].iter().sum();
                if between >= 2.0 * radius && j + 1 >= fixed {
                    pairs.push((i, j));
                }
            }
        }
        Self {
            bounds: chain
                .joints()
                .iter()
                .map(|j| (j.min - 1e-9, j.max + 1e-9))
                .collect(),
            radii: chain.axis_radii(),
            chain,
            obstacles: s.obstacles.clone(),
            radius,
            clearance: s.planner.clearance,
            pairs,
        }
    }
}

impl ConfigSpace for StudySpace {
    fn dim(&self) -> usize {
        5
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn clearance(&self, q: &[f64]) -> f64 {
        let Ok(p) = self.chain.link_points(q) else {
            return f64::NEG_INFINITY;
        };
        let mut worst = f64::INFINITY;
        for w in p.windows(2) {
            for o in &self.obstacles {
                let d = convex_min(|t| shape_distance(o, w[0].lerp(w[1], t)));
                worst = worst.min(d - self.radius - self.clearance);
            }
        }
        for &(i, j) in &self.pairs {
            let d = convex_min(|t| point_segment(p[i].lerp(p[i + 1], t), p[j], p[j + 1]));
            worst = worst.min(0.5 * (d - 2.0 * self.radius));
        }
        worst
    }
    fn travel_bound(&self, a: &[f64], b: &[f64]) -> f64 {
        self.radii
            .iter()
            .zip(a.iter().zip(b))
            .map(|(r, (x, y))| r * (y - x).abs())
            .sum()
    }
}

/// Tool-path length (m) of a joint-space polyline: FK every [`LENGTH_SPACING`] rad.
fn joint_path_tool_length(chain: &Chain, path: &[Vec<f64>]) -> f64 {
    let mut total = 0.0;
    let mut prev: Option<DVec3> = None;
    for w in path.windows(2) {
        let d: f64 = w[0]
            .iter()
            .zip(&w[1])
            .map(|(x, y)| (y - x) * (y - x))
            .sum::<f64>()
            .sqrt();
        let n = ((d / LENGTH_SPACING).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let q: Vec<f64> = w[0]
                .iter()
                .zip(&w[1])
                .map(|(x, y)| x + t * (y - x))
                .collect();
            let Ok(f) = chain.fk(&q) else { continue };
            if let Some(p) = prev {
                total += (f.translation - p).length();
            }
            prev = Some(f.translation);
        }
    }
    total
}

fn lerp(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
}

/// The point at arc parameter `u` (0..1 of the joint-space length) of `path`, and its edge.
fn along(path: &[Vec<f64>], u: f64) -> (usize, Vec<f64>) {
    let lens: Vec<f64> = path
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(x, y)| (y - x) * (y - x))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let total: f64 = lens.iter().sum();
    let mut left = u * total;
    for (i, &l) in lens.iter().enumerate() {
        if left <= l || i + 1 == lens.len() {
            return (
                i,
                lerp(&path[i], &path[i + 1], (left / l.max(1e-300)).min(1.0)),
            );
        }
        left -= l;
    }
    (0, path[0].clone())
}

/// Random certified shortcuts between two points along the path (bounded rounds).
fn smooth(space: &StudySpace, mut path: Vec<Vec<f64>>, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..SHORTCUT_ROUNDS {
        if path.len() < 3 {
            break;
        }
        let (mut u, mut v) = (unit_f64(rng.next_u64()), unit_f64(rng.next_u64()));
        if u > v {
            std::mem::swap(&mut u, &mut v);
        }
        let ((i, a), (j, b)) = (along(&path, u), along(&path, v));
        if j <= i {
            continue;
        }
        let (ca, cb) = (space.clearance(&a), space.clearance(&b));
        if certify_joint_edge(space, &a, &b, (ca, cb), 0.0, LONG_STEP, LONG_DEPTH).clear {
            let mut next = path[..=i].to_vec();
            next.push(a);
            next.push(b);
            next.extend_from_slice(&path[j + 1..]);
            next.dedup();
            path = next;
        }
    }
    path
}

/// The long-budget joint-space search: the shortest executed tool path found (m), `None` when
/// no run reached the goal.
fn long_search(s: &Scenario) -> Option<f64> {
    let space = StudySpace::new(s);
    let arm = PitchYawArm::paper();
    let ends = |p: DVec3| -> Vec<Vec<f64>> {
        let target = PitchYawTarget::new(p, s.task.tool.pitch, s.task.tool.yaw);
        arm.ik(&target)
            .map(|v| {
                v.iter()
                    .filter(|x| x.within_limits && x.branch == Branch::PAPER)
                    .map(|x| x.q.to_vec())
                    .filter(|q| space.clearance(q) >= 0.0)
                    .collect()
            })
            .unwrap_or_default()
    };
    let (starts, goals) = (ends(s.task.start), ends(s.task.goal));
    let mut best: Option<f64> = None;
    for seed in 0..LONG_SEEDS {
        for start in &starts {
            for goal in &goals {
                let planner = RrtConnect::new(RrtConnectOptions {
                    seed,
                    max_iterations: LONG_ITERATIONS,
                    time_budget_s: LONG_TIME_S,
                    step: LONG_STEP,
                    margin: 0.0,
                    max_depth: LONG_DEPTH,
                    shortcut: true,
                    smoothing_rounds: 0,
                })
                .expect("options");
                let Ok(plan) = planner.plan(&space, start, goal) else {
                    continue;
                };
                if !plan.status.is_reached() {
                    continue;
                }
                let path = smooth(&space, plan.path, seed);
                let len = joint_path_tool_length(&space.chain, &path);
                best = Some(best.map_or(len, |b: f64| b.min(len)));
            }
        }
    }
    best
}

/// Scenes (the first seeds) on which RRT* is also run as the scenario's planner.
const RRT_SCENES: u64 = 30;

/// A scene's text, its rejected draws, the planners' runs and the long search's best length.
type SceneResult = (String, usize, Vec<Run>, Option<f64>);

/// Draws scene `seed`, plans it with the first `methods` planners (RRT* on the first
/// [`RRT_SCENES`] only) and runs the long search (unless `quick`).
fn study_scene(seed: u64, link_radius_cm: f64, methods: usize, quick: bool) -> Option<SceneResult> {
    let (text, draws) = scene(seed, link_radius_cm)?;
    let s = parse(&text).expect("drawn scene parses");
    // RRT* as the scenario's planner refines its whole budget (seconds a scene).
    let n = if seed < RRT_SCENES {
        methods
    } else {
        methods.min(2)
    };
    let runs: Vec<Run> = METHODS[..n].iter().map(|&m| plan_with(&text, m)).collect();
    let long = if quick { None } else { long_search(&s) };
    Some((text, draws, runs, long))
}

/// The planners `plan` is run with, as the scenario's `planner.method`.
const METHODS: [PlannerMethod; 3] = [
    PlannerMethod::ImprovedApf,
    PlannerMethod::Apf,
    PlannerMethod::RrtStar,
];

/// One `plan` run of a scene: verified, the route, the time (s), the executed length (m).
struct Run {
    verified: bool,
    used: Option<PlannerUsed>,
    time: f64,
    length: f64,
}

fn plan_with(text: &str, method: PlannerMethod) -> Run {
    let mut s = parse(text).expect("drawn scene parses");
    s.planner.method = method;
    let t0 = Instant::now();
    let result = run::plan(&s);
    let time = t0.elapsed().as_secs_f64();
    match result {
        Ok(o) if o.verified() => Run {
            verified: true,
            used: Some(o.planner_used),
            time,
            length: executed_length(&o),
        },
        _ => Run {
            verified: false,
            used: None,
            time,
            length: f64::NAN,
        },
    }
}

fn route(u: Option<PlannerUsed>) -> usize {
    match u {
        Some(PlannerUsed::ToolPoint(_)) => 0,
        Some(PlannerUsed::ToolSpaceArm(_)) => 1,
        Some(PlannerUsed::JointSpace | PlannerUsed::JointSpaceHeld) => 2,
        _ => 3,
    }
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 * q) as usize).min(v.len() - 1)]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let scenes: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(210);
    let link_radius_cm: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let verbose = std::env::var_os("STUDY_VERBOSE").is_some();
    // STUDY_QUICK: the improved APF only, no long search (to find scenes of a route).
    let quick = std::env::var_os("STUDY_QUICK").is_some();
    let methods = if quick { 1 } else { METHODS.len() };
    let mut rejected = 0;
    let mut given_up = 0;
    // Per kind: scenes, clear motion found by the long search.
    let mut kinds = [[0usize; 2]; 3];
    // Per method: verified on scenes with a motion, verified where none was found, routes
    // (tool point, tool space, joint space), times, length ratios to the best.
    let mut verified = [[0usize; 2]; 3];
    // Per method: scenes run, of them with a motion found by the long search.
    let mut ran = [[0usize; 2]; 3];
    let mut routes = [[0usize; 4]; 3];
    let mut times: [Vec<f64>; 3] = Default::default();
    let mut ratios: [Vec<f64>; 3] = Default::default();
    let mut straight: [Vec<f64>; 3] = Default::default();
    // The scenes run on STUDY_THREADS threads (default 4; results kept in seed order).
    let threads: u64 = std::env::var("STUDY_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(4)
        .max(1);
    let mut results: Vec<(u64, Option<SceneResult>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    (0..scenes)
                        .filter(|seed| seed % threads == t)
                        .map(|seed| (seed, study_scene(seed, link_radius_cm, methods, quick)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("study thread"))
            .collect()
    });
    results.sort_by_key(|r| r.0);
    for (seed, result) in results {
        let kind = (seed % 3) as usize;
        let Some((text, draws, runs, long)) = result else {
            given_up += 1;
            continue;
        };
        rejected += draws;
        let s = parse(&text).expect("drawn scene parses");
        kinds[kind][0] += 1;
        kinds[kind][1] += usize::from(long.is_some());
        let best = runs
            .iter()
            .filter(|r| r.verified)
            .map(|r| r.length)
            .chain(long)
            .fold(f64::INFINITY, f64::min);
        let line = (s.task.goal - s.task.start).length();
        for (m, r) in runs.iter().enumerate() {
            ran[m][0] += 1;
            ran[m][1] += usize::from(long.is_some());
            times[m].push(r.time);
            if r.verified {
                verified[m][usize::from(long.is_none())] += 1;
                ratios[m].push(r.length / best);
                straight[m].push(r.length / line);
            }
            routes[m][route(r.used)] += 1;
            if verbose && !r.verified {
                eprintln!(
                    "seed {seed} ({}), {}: no verified plan; long search {:?}\n{text}",
                    KINDS[kind],
                    METHODS[m].name(),
                    long
                );
            }
        }
        if verbose
            && runs.iter().any(|r| {
                r.used.is_some_and(|u| {
                    matches!(u, PlannerUsed::JointSpace | PlannerUsed::JointSpaceHeld)
                })
            })
        {
            eprintln!("seed {seed}: joint-space scene\n{text}");
        }
        if verbose {
            eprintln!(
                "seed {seed}: {:?} long {:?}",
                runs.iter()
                    .map(|r| (r.used.map(|u| u.name()), r.time, r.length))
                    .collect::<Vec<_>>(),
                long
            );
        }
    }
    let total: usize = kinds.iter().map(|k| k[0]).sum();
    let with_motion: usize = kinds.iter().map(|k| k[1]).sum();
    println!(
        "arm study: {total} scenes, link radius {link_radius_cm} cm, {rejected} draws rejected (end pose colliding or tool line within 2 cm), {given_up} seeds given up"
    );
    println!("| kind | scenes | clear motion found by the long joint-space search |");
    println!("|---|---|---|");
    for (k, c) in kinds.iter().enumerate() {
        println!("| {} | {} | {} |", KINDS[k], c[0], c[1]);
    }
    println!("| all | {total} | {with_motion} |");
    println!();
    println!(
        "| planner | scenes run | verified where a motion exists | verified, none found | tool point | tool-space arm | joint space | median length / best | 90th pct | median length / straight | median time ms | 90th pct ms | max ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for m in 0..methods {
        println!(
            "| {} | {} | {} of {} ({:.1} %) | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} |",
            METHODS[m].name(),
            ran[m][0],
            verified[m][0],
            ran[m][1],
            100.0 * verified[m][0] as f64 / ran[m][1].max(1) as f64,
            verified[m][1],
            routes[m][0],
            routes[m][1],
            routes[m][2],
            pct(&mut ratios[m], 0.5),
            pct(&mut ratios[m], 0.9),
            pct(&mut straight[m], 0.5),
            1e3 * pct(&mut times[m], 0.5),
            1e3 * pct(&mut times[m], 0.9),
            1e3 * pct(&mut times[m], 1.0),
        );
    }
}
