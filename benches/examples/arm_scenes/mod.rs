//! The arm study's seeded scenes (shared by `examples/arm_study.rs` and
//! `benches/pipeline.rs`): see the study's module docs for what they hold.
#![allow(dead_code)]

use std::fmt::Write as _;

use dh_kin::{PitchYawArm, PitchYawTarget};
use glam::DVec3;
use pickup_pipeline::run;
use pickup_pipeline::scenario::{self, BranchChoice, Scenario};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

pub(crate) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

/// Most draws of one scene before it is given up.
pub(crate) const MAX_DRAWS: usize = 100;

/// Sample rate of the study's verification (Hz).
pub(crate) const SAMPLE_RATE: f64 = 100.0;

/// The kind names, by `seed % 3`.
pub(crate) const KINDS: [&str; 3] = [
    "tall pole",
    "box at upper-arm height",
    "sphere at the elbow",
];

fn point(rng: &mut ChaCha8Rng, side: f64) -> DVec3 {
    let az = side * uniform(rng, 20.0, 45.0).to_radians();
    let rho = uniform(rng, 0.30, 0.45);
    DVec3::new(rho * az.cos(), rho * az.sin(), uniform(rng, 0.0, 0.12))
}

fn toml(start: DVec3, goal: DVec3, obstacle: &str, link_radius_cm: f64, method: &str) -> String {
    let cm = |p: DVec3| {
        format!(
            "[{:.4}, {:.4}, {:.4}]",
            p.x * 100.0,
            p.y * 100.0,
            p.z * 100.0
        )
    };
    let mut s = String::new();
    let _ = write!(
        s,
        "[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\nlink_radius = {link_radius_cm}\n\
         [task]\nstart = {}\ngoal = {}\n{obstacle}\n[planner]\nmethod = \"{method}\"\nmode = \"spatial\"\nstep = 2\n\
         [timing]\nmethod = \"exact\"\nmotion = \"rest-to-rest\"\n[output]\nsample_rate = {SAMPLE_RATE}\n",
        cm(start),
        cm(goal)
    );
    s
}

fn obstacle(rng: &mut ChaCha8Rng, kind: usize, start: DVec3, goal: DVec3) -> String {
    let (a0, a1) = (start.y.atan2(start.x), goal.y.atan2(goal.x));
    let az = a0 + (a1 - a0) * uniform(rng, 0.2, 0.8);
    match kind {
        0 => {
            let rho = uniform(rng, 0.12, 0.25);
            let h = uniform(rng, 0.30, 0.45);
            format!(
                "[[obstacles]]\nshape = \"cylinder\"\ncenter = [{:.4}, {:.4}, {:.4}]\nradius = {:.4}\nheight = {:.4}\n",
                100.0 * rho * az.cos(),
                100.0 * rho * az.sin(),
                50.0 * h,
                100.0 * uniform(rng, 0.01, 0.025),
                100.0 * h
            )
        }
        1 => {
            let rho = uniform(rng, 0.10, 0.22);
            format!(
                "[[obstacles]]\nshape = \"box\"\ncenter = [{:.4}, {:.4}, {:.4}]\nhalf_extents = [{:.4}, {:.4}, {:.4}]\n",
                100.0 * rho * az.cos(),
                100.0 * rho * az.sin(),
                100.0 * uniform(rng, 0.25, 0.35),
                100.0 * uniform(rng, 0.02, 0.04),
                100.0 * uniform(rng, 0.02, 0.04),
                100.0 * uniform(rng, 0.02, 0.05)
            )
        }
        _ => {
            let arm = PitchYawArm::paper();
            let mid = start.lerp(goal, 0.5);
            let elbow = arm
                .ik(&PitchYawTarget::vertical(mid))
                .ok()
                .and_then(|s| s.first().copied())
                .and_then(|s| arm.chain().link_points(&s.q).ok())
                .and_then(|p| p.get(2).copied())
                .unwrap_or(mid);
            let c = elbow
                + DVec3::new(
                    uniform(rng, -0.03, 0.03),
                    uniform(rng, -0.03, 0.03),
                    uniform(rng, -0.03, 0.03),
                );
            format!(
                "[[obstacles]]\nshape = \"sphere\"\ncenter = [{:.4}, {:.4}, {:.4}]\nradius = {:.4}\n",
                100.0 * c.x,
                100.0 * c.y,
                100.0 * c.z,
                100.0 * uniform(rng, 0.02, 0.04)
            )
        }
    }
}

/// A scene of `kind` from `seed`, and how many draws were rejected for it.
pub(crate) fn scene(seed: u64, link_radius_cm: f64) -> Option<(String, usize)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kind = (seed % 3) as usize;
    for draw in 0..MAX_DRAWS {
        let side = if rng.next_u64() % 2 == 0 { 1.0 } else { -1.0 };
        let (start, goal) = (point(&mut rng, -side), point(&mut rng, side));
        let text = toml(
            start,
            goal,
            &obstacle(&mut rng, kind, start, goal),
            link_radius_cm,
            "improved-apf",
        );
        let Ok(s) = parse(&text) else {
            continue;
        };
        if !run::geometry_problems(&s).is_empty() || !run::end_pose_problems(&s).is_empty() {
            continue;
        }
        // The straight tool line must clear the obstacle: the scene blocks the links.
        let fields = run::obstacle_fields(&s.obstacles).ok()?;
        let refs: Vec<&dyn apf_plan::DistanceField> = fields.iter().map(|f| f.as_ref()).collect();
        if apf_plan::min_clearance(&[s.task.start, s.task.goal], &refs, 1e-3) < 0.02 {
            continue;
        }
        return Some((text, draw));
    }
    None
}

/// A study scene from its file text, on the elbow-up branch: the scenes have no ground, and
/// for these floor-level targets the elbow-down branch puts the elbow below the floor.
pub(crate) fn parse(text: &str) -> Result<Scenario, scenario::ScenarioError> {
    let mut s = scenario::parse(text, "study.toml", "study")?;
    s.task.branch = BranchChoice::ElbowUp;
    Ok(s)
}
