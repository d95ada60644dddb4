//! The local search's gap to the exact optimum and its time, and the exact solver's time, on
//! seeded random fields (Euclidean and asymmetric, the generators of the tests), printed as
//! Markdown tables; then the local search against nearest neighbour beyond the exact limit.
//!
//! `cargo run --release -p pick-tour --example gap_study [FIELDS_PER_CELL]`
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{field, problem};
use pick_tour::{SearchOptions, exact, local_search, nearest_neighbour};

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn kind(asym: bool) -> &'static str {
    if asym { "asymmetric" } else { "Euclidean" }
}

fn main() {
    let per_cell: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let opts = SearchOptions::default();
    println!("local search (default options) against exact, {per_cell} fields per cell\n");
    println!(
        "| costs | balls | capacity | median gap % | p90 gap % | max gap % | optimal found | NN gap median % | exact ms (mean) | local search ms (mean) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for asym in [false, true] {
        for balls in [6usize, 9, 12] {
            for capacity in [1usize, 3, 5] {
                let (mut gaps, mut nn_gaps) = (Vec::new(), Vec::new());
                let (mut t_exact, mut t_ls) = (0.0, 0.0);
                for k in 0..per_cell {
                    let (seed, c) = field(balls, capacity, asym, k);
                    let p = problem(balls, capacity);
                    let t0 = Instant::now();
                    let opt = exact(&p, &c).unwrap();
                    t_exact += t0.elapsed().as_secs_f64();
                    let t0 = Instant::now();
                    let ls = local_search(&p, &c, seed, &opts).unwrap();
                    t_ls += t0.elapsed().as_secs_f64();
                    let nn = nearest_neighbour(&p, &c).unwrap();
                    gaps.push(100.0 * (ls.total / opt.total - 1.0));
                    nn_gaps.push(100.0 * (nn.total / opt.total - 1.0));
                }
                gaps.sort_by(f64::total_cmp);
                nn_gaps.sort_by(f64::total_cmp);
                let found = gaps.iter().filter(|&&g| g < 1e-9).count();
                println!(
                    "| {} | {balls} | {capacity} | {:.3} | {:.3} | {:.3} | {found}/{per_cell} | {:.1} | {:.2} | {:.2} |",
                    kind(asym),
                    quantile(&gaps, 0.5),
                    quantile(&gaps, 0.9),
                    gaps.last().unwrap(),
                    quantile(&nn_gaps, 0.5),
                    1e3 * t_exact / per_cell as f64,
                    1e3 * t_ls / per_cell as f64,
                );
            }
        }
    }
    println!(
        "\nbeyond the exact solver: local search (default options) against nearest neighbour, {per_cell} fields per cell\n"
    );
    println!(
        "| costs | balls | capacity | median gain over NN % | min gain % | local search ms (mean) | ms (max) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for asym in [false, true] {
        for balls in [20usize, 40] {
            for capacity in [1usize, 3, 5] {
                let mut gains = Vec::new();
                let (mut t_ls, mut t_max) = (0.0f64, 0.0f64);
                for k in 0..per_cell {
                    let (seed, c) = field(balls, capacity, asym, k);
                    let p = problem(balls, capacity);
                    let t0 = Instant::now();
                    let ls = local_search(&p, &c, seed, &opts).unwrap();
                    let dt = t0.elapsed().as_secs_f64();
                    (t_ls, t_max) = (t_ls + dt, t_max.max(dt));
                    let nn = nearest_neighbour(&p, &c).unwrap();
                    gains.push(100.0 * (1.0 - ls.total / nn.total));
                }
                gains.sort_by(f64::total_cmp);
                println!(
                    "| {} | {balls} | {capacity} | {:.1} | {:.1} | {:.1} | {:.1} |",
                    kind(asym),
                    quantile(&gains, 0.5),
                    gains[0],
                    1e3 * t_ls / per_cell as f64,
                    1e3 * t_max,
                );
            }
        }
    }
}
