//! The obstacle index against the linear scan, on random scenes: same values, same
//! obstacle indices, bit for bit. Bounding boxes of every primitive, the ground.

use apf_plan::{
    Aabb, Apf, Capsule, Cuboid, Cylinder, DistanceField, Ground, Mode, ObstacleSet, Planner,
    Problem, RrtStar, RrtStarOptions, Sphere, Union, certify::segment_minimum,
};
use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use test_support::unit_f64;

/// Random scenes per test.
const SCENES: u64 = 12;
/// Random queries per scene.
const QUERIES: usize = 200;

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit_f64(rng.next_u64())
}

fn point(rng: &mut ChaCha8Rng, half: f64) -> DVec3 {
    DVec3::new(
        uniform(rng, -half, half),
        uniform(rng, -half, half),
        uniform(rng, -half, half),
    )
}

/// `n` random obstacles of every kind in a 2 m cube, with a ground now and then, several
/// of them deliberately identical (ties must go to the lowest index).
fn scene(seed: u64, n: usize) -> Vec<Box<dyn DistanceField>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Box<dyn DistanceField>> = Vec::new();
    for k in 0..n {
        let c = point(&mut rng, 1.0);
        let r = uniform(&mut rng, 0.01, 0.15);
        let f: Box<dyn DistanceField> = match rng.next_u64() % 6 {
            0 => Box::new(Sphere::new(c, r).unwrap()),
            1 => Box::new(Cylinder::new(c, r, uniform(&mut rng, 0.05, 0.6)).unwrap()),
            2 => Box::new(Cuboid::new(c, DVec3::new(r, 0.5 * r, 1.5 * r)).unwrap()),
            3 => Box::new(Capsule::new(c, c + point(&mut rng, 0.2), r).unwrap()),
            4 => Box::new(
                Union::new(vec![
                    Box::new(Sphere::new(c, r).unwrap()),
                    Box::new(Sphere::new(c + point(&mut rng, 0.2), r).unwrap()),
                ])
                .unwrap(),
            ),
            _ if k % 3 == 0 => Box::new(Ground::new(uniform(&mut rng, -1.5, -0.8)).unwrap()),
            _ => Box::new(Sphere::new(c, r).unwrap()),
        };
        out.push(f);
        if k % 17 == 5 {
            // An exact copy of the previous obstacle: a tie on every query.
            out.push(Box::new(Sphere::new(c, r).unwrap()));
            out.push(Box::new(Sphere::new(c, r).unwrap()));
        }
    }
    out
}

/// The linear scan: smallest value, lowest index on a tie.
fn scan(values: impl Iterator<Item = f64>) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (i, d) in values.enumerate() {
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best
}

#[test]
fn nearest_equals_the_linear_scan_on_random_scenes() {
    for seed in 0..SCENES {
        let boxes = scene(seed, 40 + 60 * seed as usize);
        let obs: Vec<&dyn DistanceField> = boxes.iter().map(|b| b.as_ref()).collect();
        let set = ObstacleSet::new(&obs);
        assert_eq!(set.len(), obs.len());
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        for _ in 0..QUERIES {
            let p = point(&mut rng, 1.3);
            let got = set.nearest(p).unwrap();
            let (i, d) = scan(obs.iter().map(|o| o.distance(p))).unwrap();
            assert_eq!(got.index, i, "seed {seed} at {p:?}");
            assert_eq!(got.distance.to_bits(), d.to_bits(), "seed {seed} at {p:?}");
            assert_eq!(set.distance(p).to_bits(), d.to_bits());
        }
    }
}

#[test]
fn within_equals_the_linear_scan_on_random_scenes() {
    for seed in 0..SCENES {
        let boxes = scene(seed, 300);
        let obs: Vec<&dyn DistanceField> = boxes.iter().map(|b| b.as_ref()).collect();
        let set = ObstacleSet::new(&obs);
        let mut rng = ChaCha8Rng::seed_from_u64(2000 + seed);
        for q in 0..QUERIES {
            let p = point(&mut rng, 1.3);
            let r = [0.0, 0.02, 0.1, 0.4][q % 4];
            let got: Vec<(usize, u64)> = set
                .within(p, r)
                .iter()
                .map(|n| (n.index, n.distance.to_bits()))
                .collect();
            let want: Vec<(usize, u64)> = obs
                .iter()
                .enumerate()
                .map(|(i, o)| (i, o.distance(p)))
                .filter(|(_, d)| *d <= r)
                .map(|(i, d)| (i, d.to_bits()))
                .collect();
            assert_eq!(got, want, "seed {seed} at {p:?}, radius {r}");
            // Every obstacle left out of the candidates is farther than r.
            let cand = set.candidates(&Aabb::point(p), r);
            for (i, o) in obs.iter().enumerate() {
                if !cand.contains(&i) {
                    assert!(o.distance(p) > r, "obstacles[{i}] skipped at {p:?}");
                }
            }
        }
    }
}

#[test]
fn segment_and_capsule_minimum_equal_the_linear_scan() {
    for seed in 0..SCENES / 2 {
        let boxes = scene(seed, 200);
        let obs: Vec<&dyn DistanceField> = boxes.iter().map(|b| b.as_ref()).collect();
        let set = ObstacleSet::new(&obs);
        let mut rng = ChaCha8Rng::seed_from_u64(3000 + seed);
        for _ in 0..QUERIES / 4 {
            let a = point(&mut rng, 1.2);
            let b = a + point(&mut rng, 0.3);
            let got = set.segment_minimum(a, b).unwrap();
            let mins: Vec<_> = obs.iter().map(|o| segment_minimum(*o, a, b)).collect();
            let (i, lb) = scan(mins.iter().map(|m| m.lower_bound)).unwrap();
            assert_eq!(got.index, i, "seed {seed}, segment {a:?}-{b:?}");
            assert_eq!(got.minimum.lower_bound.to_bits(), lb.to_bits());
            assert_eq!(got.minimum, mins[i]);
            let cap = set.capsule_minimum(a, b, 0.05).unwrap();
            assert_eq!(cap.index, i);
            assert_eq!(cap.minimum.lower_bound.to_bits(), (lb - 0.05).to_bits());
        }
    }
}

/// The polyline query against the plain scan of every (piece, obstacle) pair: the
/// smallest capsule lower bound, ties to the first piece, then the lowest index, on small
/// sets (scanned box by box) and large ones (the tree). The polylines share vertices (a vertex nearest to an obstacle ties its two pieces), some
/// have a zero-length piece, and the scenes hold identical obstacles.
#[test]
fn polyline_minimum_equals_the_scan_over_pieces_and_obstacles() {
    let mut ties = 0;
    for seed in 0..SCENES {
        // Small sets (no tree: every field by its box) and large ones (the tree).
        let n = if seed % 2 == 0 {
            5 + 9 * seed as usize
        } else {
            150 + 40 * seed as usize
        };
        let boxes = scene(seed, n);
        let obs: Vec<&dyn DistanceField> = boxes.iter().map(|b| b.as_ref()).collect();
        let set = ObstacleSet::new(&obs);
        let mut rng = ChaCha8Rng::seed_from_u64(4000 + seed);
        for q in 0..QUERIES / 4 {
            let mut points = vec![point(&mut rng, 1.2)];
            for k in 0..2 + q % 5 {
                let last = points[points.len() - 1];
                // A repeated vertex now and then: a piece of zero length.
                let step = if k == 1 && q % 7 == 0 {
                    DVec3::ZERO
                } else {
                    point(&mut rng, 0.3)
                };
                points.push(last + step);
            }
            let radius = [0.0, 0.02, 0.05][q % 3];
            let got = set.polyline_minimum(&points, radius).unwrap();
            let mut want: Option<(f64, usize, usize)> = None;
            let mut values = Vec::new();
            for (piece, w) in points.windows(2).enumerate() {
                for (i, o) in obs.iter().enumerate() {
                    let v = segment_minimum(*o, w[0], w[1]).lower_bound - radius;
                    values.push(v);
                    if want.is_none_or(|(b, _, _)| v < b) {
                        want = Some((v, piece, i));
                    }
                }
            }
            let (v, piece, i) = want.unwrap();
            ties += values.iter().filter(|x| x.to_bits() == v.to_bits()).count() - 1;
            assert_eq!(
                (got.minimum.lower_bound.to_bits(), got.piece, got.index),
                (v.to_bits(), piece, i),
                "seed {seed}, query {q}: {got:?}"
            );
            let mut m = segment_minimum(obs[i], points[piece], points[piece + 1]);
            m.lower_bound -= radius;
            m.minimum -= radius;
            assert_eq!(got.minimum, m);
            // The same as the capsule query of every piece, the first piece on a tie.
            let per_piece = points
                .windows(2)
                .map(|w| set.capsule_minimum(w[0], w[1], radius).unwrap())
                .enumerate()
                .fold(
                    None::<(usize, apf_plan::SegmentNearest)>,
                    |b, (k, n)| match b {
                        Some((_, c)) if c.minimum.lower_bound <= n.minimum.lower_bound => b,
                        _ => Some((k, n)),
                    },
                )
                .unwrap();
            assert_eq!((per_piece.0, per_piece.1.index), (piece, i));
        }
    }
    assert!(ties > 0, "no tie met");
    let obs: Vec<&dyn DistanceField> = Vec::new();
    let empty = ObstacleSet::new(&obs);
    assert!(
        empty
            .polyline_minimum(&[DVec3::ZERO, DVec3::X], 0.0)
            .is_none()
    );
}

/// The scan's answer of `polyline_minimum` for these obstacles: the smallest certified
/// segment minimum less `radius`, the first piece and then the first obstacle on a tie.
fn polyline_scan(obs: &[&dyn DistanceField], points: &[DVec3], radius: f64) -> (u64, usize, usize) {
    let mut want: Option<(f64, usize, usize)> = None;
    for (piece, w) in points.windows(2).enumerate() {
        for (i, o) in obs.iter().enumerate() {
            let v = segment_minimum(*o, w[0], w[1]).lower_bound - radius;
            if want.is_none_or(|(b, _, _)| v < b) {
                want = Some((v, piece, i));
            }
        }
    }
    let (v, piece, i) = want.unwrap();
    (v.to_bits(), piece, i)
}

/// A convex field as steep as `1e5` (a sphere's distance scaled), without a closed form:
/// its golden-section minimum lies up to `L · 3e-13 · length` below what it sampled.
struct Steep(Sphere, f64);
impl DistanceField for Steep {
    fn distance(&self, p: DVec3) -> f64 {
        self.1 * self.0.distance(p)
    }
    fn lipschitz(&self) -> f64 {
        self.1
    }
    fn convex(&self) -> bool {
        true
    }
    fn bounds(&self) -> Option<Aabb> {
        self.0.bounds()
    }
}

/// Where the search's shortcuts would fail: a non-convex union without a closed form (a
/// small sphere above the piece's middle, a cylinder's top below it) whose golden-section
/// minimum misses the dip at the middle, so its value there must not bound the answer; and
/// a steep convex field whose golden-section bound lies far below its samples. Both give
/// the scan's answer (from the second session-19 review, which found both).
#[test]
fn polyline_minimum_matches_the_scan_for_non_convex_and_steep_fields() {
    let (a, b) = (DVec3::ZERO, DVec3::X);
    let union = Union::new(vec![
        Box::new(Sphere::new(DVec3::new(0.5, 0.0, 0.06), 0.05).unwrap()),
        Box::new(Cylinder::new(DVec3::new(0.0, 0.0, -1.05), 0.5, 2.0).unwrap()),
    ])
    .unwrap();
    let beside = Sphere::new(DVec3::new(0.5, -0.2, 0.0), 0.17).unwrap();
    let obs: Vec<&dyn DistanceField> = vec![&union, &beside];
    // The union's value at the middle (1 cm) is below the answer (3 cm, the sphere beside).
    assert!(union.distance(a.lerp(b, 0.5)) < 0.02);
    let steep = Steep(Sphere::new(DVec3::new(-0.5, 0.0, 0.0), 0.5).unwrap(), 1e5);
    let cut = Sphere::new(DVec3::new(0.5, 0.3, 0.0), 0.3 + 1e-8).unwrap();
    let obs2: Vec<&dyn DistanceField> = vec![&steep, &cut];
    for obs in [&obs, &obs2] {
        let set = ObstacleSet::new(obs);
        let got = set.polyline_minimum(&[a, b], 0.0).unwrap();
        assert_eq!(
            (got.minimum.lower_bound.to_bits(), got.piece, got.index),
            polyline_scan(obs, &[a, b], 0.0),
            "{got:?}"
        );
    }
}

#[test]
fn empty_set_answers_nothing() {
    let set = ObstacleSet::new(&[]);
    assert!(set.is_empty());
    assert!(set.nearest(DVec3::ZERO).is_none());
    assert!(set.distance(DVec3::ZERO).is_infinite());
    assert!(set.within(DVec3::ZERO, 1.0).is_empty());
    assert!(set.segment_minimum(DVec3::ZERO, DVec3::ONE).is_none());
    assert!(
        set.min_clearance(&[DVec3::ZERO, DVec3::ONE], 0.1)
            .is_infinite()
    );
}

/// A field with a broken box and one that returns NaN: both still answered, never skipped.
struct Broken {
    nan: bool,
}
impl DistanceField for Broken {
    fn distance(&self, p: DVec3) -> f64 {
        if self.nan { f64::NAN } else { p.length() - 0.1 }
    }
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::new(DVec3::ONE, -DVec3::ONE))
    }
}

#[test]
fn broken_boxes_are_checked_directly_and_nan_ranks_first() {
    let s = Sphere::new(DVec3::new(0.5, 0.0, 0.0), 0.1).unwrap();
    let ok = Broken { nan: false };
    let obs: [&dyn DistanceField; 2] = [&s, &ok];
    let set = ObstacleSet::new(&obs);
    assert_eq!(set.unbounded(), &[1]);
    assert_eq!(set.nearest(DVec3::new(-0.3, 0.0, 0.0)).unwrap().index, 1);
    let nan = Broken { nan: true };
    let obs: [&dyn DistanceField; 2] = [&s, &nan];
    let set = ObstacleSet::new(&obs);
    let n = set.nearest(DVec3::new(0.5, 0.0, 0.0)).unwrap();
    assert_eq!(n.index, 1);
    assert!(n.distance.is_nan());
    assert_eq!(set.within(DVec3::ZERO, 0.0).len(), 1);
}

#[test]
fn every_primitive_box_bounds_its_distance() {
    let boxes = scene(77, 300);
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for (i, f) in boxes.iter().enumerate() {
        let Some(b) = f.bounds() else {
            assert!(
                f.distance(DVec3::new(0.0, 0.0, 1e5)) > 1e4,
                "only the ground is unbounded"
            );
            continue;
        };
        assert!(b.is_valid(), "obstacles[{i}] box {b:?}");
        for _ in 0..50 {
            let p = point(&mut rng, 1.5);
            let d = f.distance(p);
            if !b.contains(p) {
                assert!(
                    d >= b.distance_to_point(p) - 1e-12,
                    "obstacles[{i}] at {p:?}: {d} below its box distance"
                );
            }
            if d <= 0.0 {
                assert!(
                    b.contains(p),
                    "obstacles[{i}]: inside point {p:?} out of its box"
                );
            }
        }
    }
}

/// Experiment 2's pole and `n` spheres far from the walk (beyond the influence distance
/// and the edge checks).
fn far_spheres(n: usize) -> Vec<Sphere> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    (0..n)
        .map(|_| {
            let mut c = point(&mut rng, 3.0);
            c.z = c.z.abs() + 1.0;
            Sphere::new(c, 0.05).unwrap()
        })
        .collect()
}

#[test]
fn far_obstacles_change_no_plan() {
    let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.10), 0.01, 0.20).unwrap();
    let ground = Ground::new(-0.02).unwrap();
    let spheres = far_spheres(2000);
    let few: [&dyn DistanceField; 2] = [&pole, &ground];
    let mut many: Vec<&dyn DistanceField> = vec![&pole, &ground];
    many.extend(spheres.iter().map(|s| s as &dyn DistanceField));
    let (start, goal) = (DVec3::new(0.59, 0.0, 0.15), DVec3::new(0.45, 0.20, 0.0));
    let rrt = RrtStar::new(RrtStarOptions {
        seed: 3,
        max_iterations: 400,
        ..RrtStarOptions::default()
    })
    .unwrap();
    let planners: [&dyn Planner; 4] = [
        &Apf::improved(Mode::Planar),
        &Apf::improved(Mode::Spatial),
        &Apf::classic(Mode::Spatial),
        &rrt,
    ];
    for planner in planners {
        let a = planner.plan(&Problem::new(start, goal, &few)).unwrap();
        let b = planner.plan(&Problem::new(start, goal, &many)).unwrap();
        assert_eq!(a.status, b.status, "{}", planner.name());
        assert_eq!(a.path, b.path, "{}", planner.name());
        assert_eq!(a.stats.sub_targets, b.stats.sub_targets);
        assert_eq!(
            a.stats.min_clearance.to_bits(),
            b.stats.min_clearance.to_bits()
        );
    }
}

#[test]
fn ground_is_an_obstacle_like_any_other() {
    let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.10), 0.01, 0.20).unwrap();
    let ground = Ground::new(0.01).unwrap();
    let obs: [&dyn DistanceField; 2] = [&pole, &ground];
    // The goal on the floor at z = 0 is 1 cm under the ground: obstacles[1] is named.
    let p = Problem::new(
        DVec3::new(0.59, 0.0, 0.15),
        DVec3::new(0.45, 0.20, 0.0),
        &obs,
    );
    assert!(matches!(
        Apf::improved(Mode::Spatial).plan(&p),
        Err(apf_plan::PlanError::GoalInsideObstacle { obstacle: 1, .. })
    ));
    // Raised to 2 cm, every planner keeps the path above the ground.
    let p = Problem::new(
        DVec3::new(0.59, 0.0, 0.15),
        DVec3::new(0.45, 0.20, 0.02),
        &obs,
    );
    let set = ObstacleSet::new(&obs);
    assert_eq!(set.unbounded(), &[1]);
    for plan in [
        Apf::improved(Mode::Spatial).plan(&p).unwrap(),
        RrtStar::new(RrtStarOptions::default())
            .unwrap()
            .plan(&p)
            .unwrap(),
    ] {
        assert!(plan.status.is_reached());
        assert!(plan.path.iter().all(|q| q.z >= 0.01));
        assert!(set.min_clearance(&plan.path, 1e-4) >= 0.0);
    }
}

#[test]
fn prebuilt_index_gives_the_same_plans_and_must_match_the_slice() {
    let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.10), 0.01, 0.20).unwrap();
    let spheres = far_spheres(500);
    let mut obs: Vec<&dyn DistanceField> = vec![&pole];
    obs.extend(spheres.iter().map(|s| s as &dyn DistanceField));
    let set = ObstacleSet::new(&obs);
    let (start, goal) = (DVec3::new(0.59, 0.0, 0.15), DVec3::new(0.45, 0.20, 0.0));
    let plain = Problem::new(start, goal, &obs);
    let indexed = plain.with_index(&set).unwrap();
    for planner in [
        &Apf::improved(Mode::Planar) as &dyn Planner,
        &RrtStar::new(RrtStarOptions::default()).unwrap(),
    ] {
        let (a, b) = (
            planner.plan(&plain).unwrap(),
            planner.plan(&indexed).unwrap(),
        );
        assert_eq!(a.status, b.status, "{}", planner.name());
        assert_eq!(a.path, b.path, "{}", planner.name());
        assert_eq!(
            a.stats.min_clearance.to_bits(),
            b.stats.min_clearance.to_bits()
        );
    }
    let other = obs.clone();
    assert!(matches!(
        Problem::new(start, goal, &other).with_index(&set),
        Err(apf_plan::PlanError::IndexMismatch {
            index: 501,
            obstacles: 501
        })
    ));
}
