//! Times the paper's experiment 2 joint path (docs/PAPER.md §6) with [`quintic::smooth`]:
//! Table 1 limits, without and with the jerk limit [250, 250, 250, 375, 375] °/s³.
//!
//! `cargo run --release -p quintic --example spline_experiment2 [WAYPOINTS]` — with a number,
//! times a synthetic path of that many waypoints instead (a deterministic sine sweep).
//! Environment overrides of [`quintic::SplineOptions`]: `SPLINE_COLLOCATION`, `SPLINE_CUTS`,
//! `SPLINE_RHO`, `SPLINE_MAX_ITER`, `SPLINE_TOL`, `SPLINE_STALL`, `SPLINE_STALL_WINDOW`, `SPLINE_WALL_S`
//! (wall-clock budget, s). `SPLINE_COUPLED=1` holds the tool vertical as the pipeline does
//! on experiment 2 ([`quintic::smooth_coupled`] with `theta2 + theta3 + theta4` and
//! `theta5 - theta1` constant). `SPLINE_ONLY=jerk` (or any other value: the variant without it) times one variant.

use std::time::Instant;

use quintic::{Limits, LinearCoupling, SplineOptions, smooth_coupled};

/// Experiment 2's joint angles (deg), the `joints` of the pipeline's `plan --json`.
const EXPERIMENT2: &str = include_str!("../tests/data/experiment2_joints_deg.csv");

/// Table 1 velocity limits (°/s).
const VMAX_DEG: [f64; 5] = [120.0, 120.0, 120.0, 150.0, 150.0];
/// Table 1 acceleration limits (°/s²).
const AMAX_DEG: [f64; 5] = [50.0, 50.0, 50.0, 75.0, 75.0];
/// The brief's jerk limits (°/s³).
const JMAX_DEG: [f64; 5] = [250.0, 250.0, 250.0, 375.0, 375.0];

fn parse(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .skip(1)
                .map(|c| c.trim().parse::<f64>().map_or(f64::NAN, f64::to_radians))
                .collect()
        })
        .collect()
}

/// A deterministic path of `n` waypoints: five joints sweeping sines of different periods.
fn synthetic(n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|k| {
            let t = k as f64;
            (0..5)
                .map(|j| {
                    let jf = j as f64;
                    (0.4 + 0.1 * jf) * (t * (0.21 + 0.05 * jf)).sin() + 0.02 * t
                })
                .collect()
        })
        .collect()
}

fn main() -> Result<(), quintic::QuinticError> {
    let arg = std::env::args()
        .nth(1)
        .and_then(|a| a.parse::<usize>().ok());
    let points = arg.map_or_else(|| parse(EXPERIMENT2), synthetic);
    let mut limits = Vec::new();
    for j in 0..5 {
        limits.push(Limits::new(
            VMAX_DEG[j].to_radians(),
            AMAX_DEG[j].to_radians(),
        )?);
    }
    let jerk: Vec<Limits> = limits
        .iter()
        .zip(JMAX_DEG)
        .map(|(l, j)| l.with_jerk(j.to_radians()))
        .collect::<Result<_, _>>()?;
    let only = std::env::var("SPLINE_ONLY").ok();
    for (name, lim) in [("no jerk limit", &limits), ("jerk limit", &jerk)] {
        if only
            .as_deref()
            .is_some_and(|o| (o == "jerk") != (name == "jerk limit"))
        {
            continue;
        }
        let t0 = Instant::now();
        let mut opts = SplineOptions::default();
        if let Some(c) = std::env::var("SPLINE_COLLOCATION")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.collocation_points = c;
        }
        if let Some(c) = std::env::var("SPLINE_CUTS")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.max_cut_rounds = c;
        }
        if let Some(c) = std::env::var("SPLINE_RHO")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.initial_trust_radius = c;
        }
        if let Some(c) = std::env::var("SPLINE_MAX_ITER")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.max_iterations = c;
        }
        if let Some(c) = std::env::var("SPLINE_TOL")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.tolerance = c;
        }
        if let Some(c) = std::env::var("SPLINE_STALL")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.stall_tolerance = c;
        }
        if let Some(c) = std::env::var("SPLINE_STALL_WINDOW")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.stall_iterations = c;
        }
        if let Some(c) = std::env::var("SPLINE_WALL_S")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            opts.max_wall_time = Some(std::time::Duration::from_secs_f64(c));
        }
        let couplings = if std::env::var_os("SPLINE_COUPLED").is_some() {
            let coupling = |c: [f64; 5]| {
                let offset = c.iter().zip(&points[0]).map(|(a, q)| a * q).sum();
                LinearCoupling::new(c.to_vec(), offset)
            };
            vec![
                coupling([0.0, 1.0, 1.0, 1.0, 0.0])?,
                coupling([-1.0, 0.0, 0.0, 0.0, 1.0])?,
            ]
        } else {
            Vec::new()
        };
        let s = smooth_coupled(&points, lim, &couplings, &opts)?;
        let wall = t0.elapsed();
        let r = s.report();
        println!(
            "{} waypoints, {name}: total {:.4} s (seed {:?} {:.4} s, rest-to-rest {:.4} s), \
             {} iterations, {} accepted, {} solver failures, stop {:?}, limit ratio {:.12}, {:.1} ms",
            points.len(),
            s.total_duration(),
            r.seed,
            r.seed_total,
            r.rest_to_rest_total,
            r.iterations,
            r.accepted_steps,
            r.solver_failures,
            r.stop,
            r.limit_ratio,
            wall.as_secs_f64() * 1e3
        );
        let c = s.counts();
        println!(
            "  {} QPs, {} rows and {} interior-point iterations in all",
            c.qp_solves, c.rows, c.interior_point_iterations
        );
    }
    Ok(())
}
