//! The library of the criterion benchmarks (`benches/`) and the measurement studies
//! (`examples/`): the paper's data they use (Table 1's limits, Table 5's joint path) lives
//! in `test_support::paper`, the one home of the paper's tables for tests and benchmarks;
//! here is only the random obstacle scene shared by the apf-plan benches. Nothing here is
//! published.

use apf_plan::certify::segment_minimum;
use apf_plan::{Cylinder, DistanceField, Sphere};
use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Side of the cube (m) that holds one obstacle on average in [`scan_scene`]: the cube of
/// `n` obstacles has side `SCENE_CELL_M * n^(1/3)`, so the density, and the number of
/// obstacles near a path, stays the same whatever `n`.
pub const SCENE_CELL_M: f64 = 0.3;

/// Free space kept around the segment start-goal in [`scan_scene`], m: more than the APF's
/// influence distance, so the walk goes straight whatever `n`.
pub const SCENE_CORRIDOR_M: f64 = 0.08;

/// `n` random obstacles, as from a scan: spheres of radius 1-3 cm and vertical poles of
/// radius 1 cm, 20 cm high, alternating, uniform in a cube centred on the origin (side
/// [`SCENE_CELL_M`] `* n^(1/3)`), none within [`SCENE_CORRIDOR_M`] of the segment
/// `start`-`goal` (m). Seeded ChaCha8; fewer than `n` only if `100 n` draws do not find
/// room.
#[must_use]
pub fn scan_scene(n: usize, start: DVec3, goal: DVec3, seed: u64) -> Vec<Box<dyn DistanceField>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let half = 0.5 * SCENE_CELL_M * (n as f64).cbrt();
    let mut out: Vec<Box<dyn DistanceField>> = Vec::with_capacity(n);
    for _ in 0..100 * n {
        if out.len() == n {
            break;
        }
        let c = DVec3::new(unit(), unit(), unit()) * (2.0 * half) - DVec3::splat(half);
        let field: Box<dyn DistanceField> = if out.len().is_multiple_of(2) {
            Box::new(Sphere::new(c, 0.01 + 0.02 * unit()).expect("valid sphere"))
        } else {
            Box::new(Cylinder::new(c, 0.01, 0.2).expect("valid pole"))
        };
        if segment_minimum(field.as_ref(), start, goal).lower_bound >= SCENE_CORRIDOR_M {
            out.push(field);
        }
    }
    out
}
