//! Tour-ordering study (docs/TOUR.md): the order of `pickup tour` against the
//! nearest-neighbour order on seeded fields.
//!
//! `cargo run --release -p pickup-benches --example tour_study [-- FIELDS [REAL_FIELDS]]`
//!
//! Each field (seed k): the paper's arm, the ground, the basket (15, -40, 14) cm on its box,
//! 0 to 6 obstacles (posts of radius 1 to 2 cm, 8 to 20 cm high, or low boxes up to 6 cm
//! high, 25 to 55 cm from the base axis), 5 to 40 balls (centres 3.3 cm above the ground,
//! 24 to 53 cm from the base axis, azimuth -55 to 80 degrees, at least 4 cm from every
//! obstacle's footprint and 3 cm from each other), capacity 1 to 5, dwell 0.2 s.
//!
//! Costs: the first FIELDS fields (default 120) are ordered on the legs' admissible lower
//! bounds (`tour::bound_costs`: the slowest joint's bang-bang time through the leg's IK
//! configurations, and the vertical parts' bound; no leg planned), so that 5 to 40 balls
//! stay quick. On them: nearest neighbour, the local search (seed 1) and, up to 12 balls,
//! the exact optimum. The next REAL_FIELDS fields (default 8, 5 to 8 balls) run `pickup
//! tour` itself (`tour::plan_tour`): real, verified legs, lazily evaluated; the optimal
//! order against nearest neighbour on the same real times, and the legs planned.
//! `TOUR_STUDY_REAL_MAX_BALLS=N` draws the real fields with 5 to N balls instead (for the
//! real-cost study over the whole 5-40 range: `-- 0 120` with `N = 40`).
#![allow(missing_docs)]

use std::fmt::Write as _;
use std::time::Instant;

use pick_tour::{SearchOptions, exact, local_search, nearest_neighbour};
use pickup_pipeline::scenario;
use pickup_pipeline::tour::{self, Order, TourOptions};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

fn int(rng: &mut ChaCha8Rng, lo: usize, hi: usize) -> usize {
    lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize
}

/// Most draws of one ball before it is left out.
const MAX_DRAWS: usize = 200;

/// Largest field solved exactly for the gap.
const EXACT_UP_TO: usize = 12;

/// One field's scenario text (cm).
fn field(seed: u64, balls_range: (usize, usize)) -> (String, usize, usize, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = int(&mut rng, balls_range.0, balls_range.1);
    let obstacles = int(&mut rng, 0, 6);
    let capacity = int(&mut rng, 1, 5);
    let mut s = format!(
        "name = \"field-{seed}\"\n[units]\nlength = \"cm\"\n[robot]\npreset = \"paper-5dof\"\n\
         [task]\nbasket = [15, -40, 14]\ncapacity = {capacity}\n\
         [[obstacles]]\nshape = \"ground\"\n\
         [[obstacles]]\nshape = \"box\"\ncenter = [15, -40, 4]\nhalf_extents = [5, 5, 4]\n"
    );
    // Footprints (x, y, radius) the balls keep clear of.
    let mut keep = vec![(15.0, -40.0, 8.0)];
    for k in 0..obstacles {
        let (r, az) = (
            uniform(&mut rng, 25.0, 55.0),
            uniform(&mut rng, -50.0, 75.0).to_radians(),
        );
        let (x, y) = (r * az.cos(), r * az.sin());
        if k % 2 == 0 {
            let (radius, h) = (uniform(&mut rng, 1.0, 2.0), uniform(&mut rng, 8.0, 20.0));
            let _ = write!(
                s,
                "[[obstacles]]\nshape = \"cylinder\"\ncenter = [{x:.2}, {y:.2}, {:.2}]\nradius = {radius:.2}\nheight = {h:.2}\n",
                h / 2.0
            );
            keep.push((x, y, radius));
        } else {
            let (hx, hy, hz) = (
                uniform(&mut rng, 1.0, 6.0),
                uniform(&mut rng, 0.3, 3.0),
                uniform(&mut rng, 1.0, 3.0),
            );
            let _ = write!(
                s,
                "[[obstacles]]\nshape = \"box\"\ncenter = [{x:.2}, {y:.2}, {hz:.2}]\nhalf_extents = [{hx:.2}, {hy:.2}, {hz:.2}]\n"
            );
            keep.push((x, y, hx.hypot(hy)));
        }
    }
    let mut placed: Vec<(f64, f64)> = Vec::new();
    for _ in 0..n {
        for _ in 0..MAX_DRAWS {
            let (r, az) = (
                uniform(&mut rng, 24.0, 53.0),
                uniform(&mut rng, -55.0, 80.0).to_radians(),
            );
            let (x, y) = (r * az.cos(), r * az.sin());
            let clear = keep
                .iter()
                .all(|&(ox, oy, or)| (x - ox).hypot(y - oy) > or + 4.0)
                && placed.iter().all(|&(px, py)| (x - px).hypot(y - py) > 3.0);
            if clear {
                placed.push((x, y));
                let _ = write!(s, "[[balls]]\nposition = [{x:.2}, {y:.2}, 3.3]\n");
                break;
            }
        }
    }
    (s, placed.len(), obstacles, capacity)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let fields: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(120);
    let real_fields: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(8);
    let started = Instant::now();
    println!(
        "| field | balls | obstacles | capacity | NN (s) | local search (s) | exact (s) | LS vs exact | saving vs NN |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let (mut gaps, mut savings_c3, mut savings_all) = (Vec::new(), Vec::new(), Vec::new());
    let mut skipped_balls = 0;
    for seed in 0..fields {
        let (text, n, obstacles, capacity) = field(seed, (5, 40));
        let s = scenario::parse(&text, "field.toml", "field").expect("field scenario");
        let (kept, p, c) = tour::bound_costs(&s).expect("bound costs");
        skipped_balls += n - kept.len();
        let nn = nearest_neighbour(&p, &c).expect("nearest neighbour");
        let ls = local_search(&p, &c, 1, &SearchOptions::default()).expect("local search");
        let ex = (kept.len() <= EXACT_UP_TO).then(|| exact(&p, &c).expect("exact"));
        let best = ex.as_ref().map_or(ls.total, |e| e.total);
        let gap = ex.as_ref().map(|e| 100.0 * (ls.total - e.total) / e.total);
        let saving = 100.0 * (nn.total - best) / nn.total;
        gaps.extend(gap);
        savings_all.push(saving);
        if capacity >= 3 {
            savings_c3.push(saving);
        }
        println!(
            "| {seed} | {} | {obstacles} | {capacity} | {:.3} | {:.3} | {} | {} | {saving:.2} % |",
            kept.len(),
            nn.total,
            ls.total,
            ex.as_ref()
                .map_or("—".into(), |e| format!("{:.3}", e.total)),
            gap.map_or("—".into(), |g| format!("{g:.3} %")),
        );
    }
    let worst_gap = gaps.iter().copied().fold(0.0, f64::max);
    println!();
    println!(
        "bound costs: {fields} fields, {skipped_balls} balls skipped (pick pose out of reach or in collision); \
         local search vs exact on {} fields of <= {EXACT_UP_TO} balls: worst {worst_gap:.3} %, median {:.3} %; \
         saving of the optimal order vs nearest neighbour: median {:.2} % (capacity >= 3: median {:.2} % over {} fields)",
        gaps.len(),
        median(gaps.clone()),
        median(savings_all),
        median(savings_c3.clone()),
        savings_c3.len()
    );
    println!("bound-cost part: {:.1} s", started.elapsed().as_secs_f64());
    println!();
    println!(
        "| field | balls | capacity | optimal (s) | NN (s) | saving | legs planned / pairs | rounds | verified | wall (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let real_max_balls: usize = std::env::var("TOUR_STUDY_REAL_MAX_BALLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8)
        .max(5);
    let (mut real_all, mut real_c3, mut real_verified) = (Vec::new(), Vec::new(), 0usize);
    for seed in fields..fields + real_fields {
        let (text, _, _, capacity) = field(seed, (5, real_max_balls));
        let s = scenario::parse(&text, "field.toml", "field").expect("field scenario");
        let t0 = Instant::now();
        let options = TourOptions {
            order: Order::Optimal,
            plan_all_pairs_max: 0,
            ..TourOptions::default()
        };
        match tour::plan_tour(&s, options) {
            Ok(o) => {
                let nn = o.nearest.as_ref().map_or(f64::NAN, |n| n.total);
                let saving = 100.0 * (nn - o.tour.total) / nn;
                if saving.is_finite() {
                    real_all.push(saving);
                    if capacity >= 3 {
                        real_c3.push(saving);
                    }
                }
                real_verified += usize::from(o.verified());
                println!(
                    "| {seed} | {} | {capacity} | {:.3} | {nn:.3} | {:.2} % | {} / {} | {} | {} | {:.1} |",
                    o.tour.trips.iter().map(Vec::len).sum::<usize>(),
                    o.tour.total,
                    100.0 * (nn - o.tour.total) / nn,
                    o.legs_planned,
                    o.pairs,
                    o.rounds,
                    o.verified(),
                    t0.elapsed().as_secs_f64()
                );
            }
            Err(e) => println!("| {seed} | — | {capacity} | failed: {e} | | | | | | |"),
        }
    }
    if real_fields > 0 {
        println!();
        println!(
            "real costs: {real_fields} fields of 5 to {real_max_balls} balls, {real_verified} verified; \
             saving of the optimal order vs nearest neighbour: median {:.2} % (capacity >= 3: median {:.2} % over {} fields, max {:.2} %)",
            median(real_all),
            median(real_c3.clone()),
            real_c3.len(),
            real_c3.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        );
    }
    println!("total: {:.1} s", started.elapsed().as_secs_f64());
}
