//! How `timing.motion = "via"` scales with the number of path points: `timing::time_path`
//! (exact durations, experiment 2's limits, no couplings) on seeded planner-like joint paths
//! (every joint from a start to a goal drawn in [-1, 1] rad, in steps that wobble by a
//! tenth of a mean step), for each size the total of the motion and the wall time of one
//! `time_path` (`RAYON_NUM_THREADS=1` times it on one thread).
//!
//! `cargo run --release -p pickup-benches --example via_scale [-- N1 N2 ...]`
//! (default sizes 10, 100, 1000, 3000).
#![allow(missing_docs)]

use std::path::PathBuf;
use std::time::Instant;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use pickup_pipeline::robot::Robot;
use pickup_pipeline::scenario::{Motion, TimingMethod, load};
use pickup_pipeline::timing::time_path;

fn main() {
    let sizes: Vec<usize> = {
        let given: Vec<usize> = std::env::args()
            .skip(1)
            .filter_map(|a| a.parse().ok())
            .collect();
        if given.is_empty() {
            vec![10, 100, 1000, 3000]
        } else {
            given
        }
    };
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper/general-obstacle.toml");
    let scenario = load(&file).expect("experiment 2 loads");
    let spec = scenario.robot.clone().expect("robot");
    let robot = Robot::from_spec(&spec).expect("robot");
    let limits = robot.rate_limits();
    let mut timing = scenario.timing.clone();
    timing.motion = Motion::Via;
    timing.method = TimingMethod::Exact;
    let dof = limits.len();
    for &n in &sizes {
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let mut unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let ends: Vec<[f64; 2]> = (0..dof)
            .map(|_| [2.0 * unit() - 1.0, 2.0 * unit() - 1.0])
            .collect();
        // A wobble of a tenth of a mean step, so that the path keeps its direction.
        let wobble = 0.1 / n as f64;
        let joints: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1) as f64;
                ends.iter()
                    .map(|[a, b]| {
                        let w = if k == 0 || k == n - 1 {
                            0.0
                        } else {
                            wobble * (unit() - 0.5)
                        };
                        a + (b - a) * s + w
                    })
                    .collect()
            })
            .collect();
        let started = Instant::now();
        let timed = time_path(&timing, &joints, &limits, &[]).expect("timed");
        let wall = started.elapsed().as_secs_f64();
        let total: f64 = timed.segments.iter().map(|s| s.duration).sum();
        println!("{n:6} points: via {total:10.4} s in {wall:8.3} s wall");
    }
}
