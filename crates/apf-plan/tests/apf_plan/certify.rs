//! The clearance certifier: its bounds are never above the true minimum (re-checked by
//! dense sampling, independently of the certifier), it honours the field's Lipschitz
//! constant, its depth limit and NaN fields.

use std::convert::Infallible;

use apf_plan::certify::{
    EXACT_SLACK, GOLDEN_ITERATIONS, IntervalSpec, MAX_BISECTION_DEPTH, MAX_DEPTH_CAP, Reading,
    Sample, certify_interval, certify_segment, piece_lower_bound, segment_minimum,
};
use apf_plan::{Capsule, Cuboid, Cylinder, DistanceField, Ground, Sphere, Union};
use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Points of the dense re-check along each segment.
const DENSE: usize = 20_000;
/// Random scenes per test.
const CASES: u64 = 300;
/// Floating-point slack of a comparison between two evaluations of the same field (m).
const ROUNDING: f64 = 1e-12;

fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn point(rng: &mut ChaCha8Rng) -> DVec3 {
    DVec3::new(
        2.0 * unit(rng) - 1.0,
        2.0 * unit(rng) - 1.0,
        2.0 * unit(rng) - 1.0,
    )
}

/// A random convex primitive of the crate, inside the unit cube.
fn primitive(rng: &mut ChaCha8Rng) -> Box<dyn DistanceField> {
    let r = 0.02 + 0.3 * unit(rng);
    match rng.next_u64() % 4 {
        0 => Box::new(Sphere::new(point(rng), r).unwrap()),
        1 => Box::new(Cylinder::new(point(rng), r, 0.05 + unit(rng)).unwrap()),
        2 => Box::new(
            Cuboid::new(
                point(rng),
                DVec3::new(r, 0.02 + 0.3 * unit(rng), 0.02 + 0.3 * unit(rng)),
            )
            .unwrap(),
        ),
        _ => Box::new(Capsule::new(point(rng), point(rng), r).unwrap()),
    }
}

/// The smallest distance at `DENSE + 1` evenly spaced points of `a`-`b`: an upper estimate
/// of the true minimum, and within `L |b - a| / (2 DENSE)` of it.
fn dense_minimum(field: &dyn DistanceField, a: DVec3, b: DVec3) -> f64 {
    (0..=DENSE)
        .map(|k| field.distance(a.lerp(b, k as f64 / DENSE as f64)))
        .fold(f64::INFINITY, f64::min)
}

/// Bitwise equality of two floats (the same evaluation repeated).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

/// A field twice as steep as a sphere's distance: 2-Lipschitz, and it says so.
struct Steep(Sphere);

impl DistanceField for Steep {
    fn distance(&self, p: DVec3) -> f64 {
        2.0 * self.0.distance(p)
    }
    fn lipschitz(&self) -> f64 {
        2.0
    }
}

/// The same steep field claiming to be 1-Lipschitz (a wrong constant).
struct SteepClaimingOne(Sphere);

impl DistanceField for SteepClaimingOne {
    fn distance(&self, p: DVec3) -> f64 {
        2.0 * self.0.distance(p)
    }
}

#[test]
fn segment_minimum_bound_is_never_above_the_dense_minimum_and_is_tight() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..CASES {
        let field = primitive(&mut rng);
        let (a, b) = (point(&mut rng), point(&mut rng));
        let m = segment_minimum(field.as_ref(), a, b);
        let dense = dense_minimum(field.as_ref(), a, b);
        let len = (b - a).length();
        assert!(
            m.lower_bound <= dense,
            "case {case}: bound {} above the dense minimum {dense}",
            m.lower_bound
        );
        assert!(m.lower_bound <= m.minimum);
        // Tight: the true minimum is at least dense - len / (2 DENSE).
        assert!(
            m.lower_bound >= dense - len / DENSE as f64 - ROUNDING,
            "case {case}: bound {} far below the dense minimum {dense}",
            m.lower_bound
        );
        // Where it says the minimum is, the field has that value.
        assert!(same(field.distance(m.point), m.minimum), "case {case}");
        assert!((0.0..=1.0).contains(&m.fraction));
        assert!((m.point - a.lerp(b, m.fraction)).length() <= ROUNDING);
        assert!(m.clear_of(m.lower_bound));
        assert!(!m.clear_of(m.lower_bound + 1e-9));
    }
}

#[test]
fn segment_minimum_is_exact_for_a_sphere() {
    let sphere = Sphere::new(DVec3::new(0.5, 0.3, 0.0), 0.1).unwrap();
    let (a, b) = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
    let m = segment_minimum(&sphere, a, b);
    // The closest point is (0.5, 0, 0), 0.3 from the centre: 0.2 from the surface.
    assert!((m.minimum - 0.2).abs() < 1e-15, "{}", m.minimum);
    assert!((m.point - DVec3::new(0.5, 0.0, 0.0)).length() < 1e-15);
    // The closed form's bound: the minimum less the rounding allowance.
    assert!(m.lower_bound <= 0.2);
    assert!(m.minimum - m.lower_bound <= EXACT_SLACK * (1.0 + b.length()) * 1.001);
    // The golden-section search alone: within its final bracket, 0.618^GOLDEN_ITERATIONS
    // of the length.
    let g = segment_minimum(&GoldenOnly(&sphere), a, b);
    assert!(
        g.lower_bound <= 0.2 && 0.2 - g.lower_bound < 1e-9,
        "{}",
        g.lower_bound
    );
    let bracket = (0.5 * (5f64.sqrt() - 1.0)).powi(GOLDEN_ITERATIONS as i32);
    assert!(g.minimum - g.lower_bound <= 1.001 * bracket);
}

/// A field seen only through its distance: [`segment_minimum`] of it is the golden-section
/// search, the independent reference of the closed forms.
struct GoldenOnly<'a>(&'a dyn DistanceField);

impl DistanceField for GoldenOnly<'_> {
    fn distance(&self, p: DVec3) -> f64 {
        self.0.distance(p)
    }
    fn lipschitz(&self) -> f64 {
        self.0.lipschitz()
    }
}

/// A field with a closed-form segment minimum, a segment, and whether the field is convex
/// (the golden-section search's bound holds): spheres, the ground, cylinders (half of them
/// tall poles with the segment inside their height, so that the closed form applies),
/// boxes, capsules, unions of a sphere and a cylinder (not convex).
fn exact_case(rng: &mut ChaCha8Rng) -> (Box<dyn DistanceField>, DVec3, DVec3, bool) {
    let r = 0.02 + 0.3 * unit(rng);
    let (a, b) = (point(rng), point(rng));
    let (field, convex): (Box<dyn DistanceField>, bool) = match rng.next_u64() % 7 {
        0 => (Box::new(Sphere::new(point(rng), r).unwrap()), true),
        1 => (Box::new(Ground::new(2.0 * unit(rng) - 1.0).unwrap()), true),
        2 => (
            Box::new(Cylinder::new(point(rng), r, 0.05 + unit(rng)).unwrap()),
            true,
        ),
        3 => {
            let c = point(rng);
            (
                Box::new(Cylinder::new(DVec3::new(c.x, c.y, 0.0), r, 2.5).unwrap()),
                true,
            )
        }
        4 => (
            Box::new(
                Cuboid::new(
                    point(rng),
                    DVec3::new(r, 0.02 + 0.3 * unit(rng), 0.02 + 0.3 * unit(rng)),
                )
                .unwrap(),
            ),
            true,
        ),
        5 => (
            Box::new(Capsule::new(point(rng), point(rng), r).unwrap()),
            true,
        ),
        _ => (
            Box::new(
                Union::new(vec![
                    Box::new(Sphere::new(point(rng), r).unwrap()),
                    Box::new(Cylinder::new(point(rng), r, 2.5).unwrap()),
                ])
                .unwrap(),
            ),
            false,
        ),
    };
    (field, a, b, convex)
}

#[test]
fn closed_form_minima_agree_with_the_golden_search_and_dense_sampling() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut answered = 0;
    for case in 0..CASES {
        let (field, a, b, convex) = exact_case(&mut rng);
        let Some((value, s)) = field.exact_segment_minimum(a, b) else {
            continue;
        };
        answered += 1;
        assert!((0.0..=1.0).contains(&s), "case {case}: fraction {s}");
        // It is the field's value where it says.
        assert!(
            (field.distance(a.lerp(b, s)) - value).abs() <= ROUNDING,
            "case {case}"
        );
        // No sample is below it, and it is not above the dense scan's own bound on the
        // true minimum (1-Lipschitz fields: within half a sample spacing of a sample).
        let dense = dense_minimum(field.as_ref(), a, b);
        let len = (b - a).length();
        assert!(
            value <= dense + ROUNDING,
            "case {case}: {value} above {dense}"
        );
        assert!(
            value >= dense - len / DENSE as f64 - ROUNDING,
            "case {case}: {value} far below {dense}"
        );
        // For a convex field the golden-section search's certified bound is not above it.
        if convex {
            let golden = segment_minimum(&GoldenOnly(field.as_ref()), a, b);
            assert!(
                value >= golden.lower_bound - ROUNDING,
                "case {case}: {value} below the golden bound {}",
                golden.lower_bound
            );
        }
        // And `segment_minimum` uses it.
        let m = segment_minimum(field.as_ref(), a, b);
        assert!(
            same(m.minimum, value) && m.lower_bound <= value,
            "case {case}"
        );
    }
    assert!(answered >= CASES / 2, "only {answered} closed-form answers");
}

/// The edge cases of the closed forms, against values worked out by hand.
#[test]
fn closed_forms_at_their_edges() {
    let pole = Cylinder::new(DVec3::new(0.0, 0.0, 1.0), 0.1, 2.0).unwrap();
    let close = |got: Option<(f64, f64)>, value: f64, s: f64| {
        let (v, f) = got.expect("an answer");
        assert!(
            (v - value).abs() < 1e-15 && (f - s).abs() < 1e-15,
            "{v} at {f}"
        );
    };
    // A vertical segment beside the pole: the same distance all along, the first end.
    close(
        pole.exact_segment_minimum(DVec3::new(0.5, 0.0, 0.2), DVec3::new(0.5, 0.0, 1.8)),
        0.4,
        0.0,
    );
    // Along the top rim's height exactly, and touching the side.
    close(
        pole.exact_segment_minimum(DVec3::new(-1.0, 0.3, 2.0), DVec3::new(1.0, 0.3, 2.0)),
        0.2,
        0.5,
    );
    close(
        pole.exact_segment_minimum(DVec3::new(0.1, -1.0, 1.0), DVec3::new(0.1, 1.0, 1.0)),
        0.0,
        0.5,
    );
    // The ground at the far end, and a tie at the first.
    let ground = Ground::new(0.25).unwrap();
    close(
        ground.exact_segment_minimum(DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 0.5)),
        0.25,
        1.0,
    );
    close(
        ground.exact_segment_minimum(DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.0)),
        0.75,
        0.0,
    );
    // A sphere from a segment ending short of the closest approach: the near end.
    let sphere = Sphere::new(DVec3::new(2.0, 1.0, 0.0), 0.5).unwrap();
    close(
        sphere.exact_segment_minimum(DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0)),
        2f64.sqrt() - 0.5,
        1.0,
    );
    // A segment of zero length: the point's value, without allowance.
    let p = DVec3::new(0.5, 0.0, 1.0);
    let m = segment_minimum(&pole, p, p);
    assert!(same(m.lower_bound, pole.distance(p)) && same(m.minimum, pole.distance(p)));
}

/// Boxes and capsules against segments drawn to reach their hard cases: through the box
/// or the capsule's core (negative minima), along a face or an axis (a coordinate or the
/// direction held), ending inside, and near-parallel to the capsule's axis (which the
/// closed form declines). Every answer is checked against the dense scan and the golden
/// search (both shapes are convex).
#[test]
fn box_and_capsule_minima_hold_in_their_hard_cases() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let (mut inside, mut declined, mut answered) = (0, 0, 0);
    for case in 0..CASES {
        let c = point(&mut rng);
        let e = DVec3::new(
            0.05 + 0.3 * unit(&mut rng),
            0.05 + 0.3 * unit(&mut rng),
            0.05 + 0.3 * unit(&mut rng),
        );
        let axis = point(&mut rng);
        let r = 0.02 + 0.2 * unit(&mut rng);
        let (field, a, b): (Box<dyn DistanceField>, DVec3, DVec3) = if case % 2 == 0 {
            // Through the centre's neighbourhood, or with one or two coordinates held.
            let a = c + 0.8 * point(&mut rng);
            let mut b = c + 0.8 * point(&mut rng);
            match case % 8 {
                0 => b.x = a.x,
                2 => {
                    b.y = a.y;
                    b.z = a.z;
                }
                4 => b.z = c.z + e.z, // ending on the top face's plane
                _ => {}
            }
            (Box::new(Cuboid::new(c, e).unwrap()), a, b)
        } else {
            // Crossing the capsule's axis, or beside and nearly parallel to it.
            let a = c + 0.8 * point(&mut rng);
            let b = match case % 8 {
                1 => c + (c - a) + 0.3 * r * point(&mut rng),
                3 => a + (axis - c) + 1e-4 * point(&mut rng),
                _ => c + 0.8 * point(&mut rng),
            };
            (Box::new(Capsule::new(c, axis, r).unwrap()), a, b)
        };
        let Some((value, s)) = field.exact_segment_minimum(a, b) else {
            declined += 1;
            continue;
        };
        answered += 1;
        inside += usize::from(value < 0.0);
        assert!((0.0..=1.0).contains(&s), "case {case}: fraction {s}");
        assert!(
            (field.distance(a.lerp(b, s)) - value).abs() <= ROUNDING,
            "case {case}"
        );
        let dense = dense_minimum(field.as_ref(), a, b);
        assert!(
            value <= dense + ROUNDING,
            "case {case}: {value} above {dense}"
        );
        let golden = segment_minimum(&GoldenOnly(field.as_ref()), a, b);
        assert!(
            value >= golden.lower_bound - ROUNDING,
            "case {case}: {value} below the golden bound {}",
            golden.lower_bound
        );
        assert!(
            value <= golden.minimum + ROUNDING,
            "case {case}: {value} above the golden search's {}",
            golden.minimum
        );
    }
    // The draws reach the cases they are for.
    assert!(inside >= CASES as usize / 10, "{inside} inside");
    assert!(
        declined >= 10 && answered >= CASES as usize * 3 / 4,
        "{declined} / {answered}"
    );
}

/// Box and capsule minima worked out by hand.
#[test]
fn box_and_capsule_closed_forms_at_their_edges() {
    let close = |got: Option<(f64, f64)>, value: f64, s: f64| {
        let (v, f) = got.expect("an answer");
        assert!(
            (v - value).abs() < 1e-15 && (f - s).abs() < 1e-15,
            "{v} at {f}, expected {value} at {s}"
        );
    };
    let unit_box = Cuboid::new(DVec3::ZERO, DVec3::ONE).unwrap();
    // Passing an edge diagonally: closest at the middle, (1.5, 1.5), sqrt(2) (1.5 - 1) off
    // the edge.
    close(
        unit_box.exact_segment_minimum(DVec3::new(3.0, 0.0, 0.0), DVec3::new(0.0, 3.0, 0.0)),
        (2.0 * 0.25f64).sqrt(),
        0.5,
    );
    // Through the centre along x: -1 there (the centre plane is a piece end).
    close(
        unit_box.exact_segment_minimum(DVec3::new(-3.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0)),
        -1.0,
        0.75,
    );
    // Inside, off centre, along x: -0.5 (the y face) wherever |x| <= 0.5; the first such
    // candidate in order, the centre plane (the crossing at x = -0.5 ties it).
    close(
        unit_box.exact_segment_minimum(DVec3::new(-0.9, 0.5, 0.0), DVec3::new(0.9, 0.5, 0.0)),
        -0.5,
        0.5,
    );
    // Along the top face, 0.25 above it: constant, the first end.
    close(
        unit_box.exact_segment_minimum(DVec3::new(-0.5, 0.0, 1.25), DVec3::new(0.5, 0.0, 1.25)),
        0.25,
        0.0,
    );
    let link = Capsule::new(DVec3::ZERO, DVec3::new(0.0, 0.0, 1.0), 0.1).unwrap();
    // Crossing above the axis's middle, 0.5 away: 0.4.
    close(
        link.exact_segment_minimum(DVec3::new(-1.0, 0.5, 0.5), DVec3::new(1.0, 0.5, 0.5)),
        0.4,
        0.5,
    );
    // Through the axis: -radius.
    close(
        link.exact_segment_minimum(DVec3::new(-1.0, 0.0, 0.3), DVec3::new(1.0, 0.0, 0.3)),
        -0.1,
        0.5,
    );
    // Beyond the top end: the end cap, at the point over it.
    close(
        link.exact_segment_minimum(DVec3::new(-1.0, 0.0, 2.0), DVec3::new(1.0, 0.0, 2.0)),
        0.9,
        0.5,
    );
    // A skew segment whose closest pair is interior to both: axis point z = 0.25, segment
    // point (0.3, 0, 0.25), 0.3 away.
    close(
        link.exact_segment_minimum(DVec3::new(0.3, -1.0, -0.75), DVec3::new(0.3, 1.0, 1.25)),
        0.2,
        0.5,
    );
    // A long axis, crossed at 0.63 deg (just above the threshold) through its middle: the
    // closest pair is solved from the axis point nearest `a`, so the answer is the true
    // -radius at the middle however far the axis ends are (from the ends, 1e6 m gave a
    // bound 3e-8 m too high, 665 times the rounding allowance).
    for half_length in [1e2, 1e4, 1e6] {
        let long = Capsule::new(
            DVec3::new(0.0, 0.0, -half_length),
            DVec3::new(0.0, 0.0, half_length),
            0.1,
        )
        .unwrap();
        let (a, b) = (DVec3::new(-0.5, 0.0, -45.16), DVec3::new(0.5, 0.0, 45.16));
        let m = segment_minimum(&long, a, b);
        assert!(
            m.lower_bound <= -0.1 && m.minimum + 0.1 <= EXACT_SLACK * (1.0 + b.length()),
            "axis of {half_length} m: {} / {}",
            m.minimum,
            m.lower_bound
        );
    }
    // Crossing the axis below the angle threshold, off its middle: the search answers,
    // and its bound holds.
    for k in 1..=20 {
        let slope = 1e-4 * f64::from(k);
        let shift = 0.37 + 0.01 * f64::from(k);
        let (a, b) = (
            DVec3::new(-slope, 0.0, shift - 0.5),
            DVec3::new(slope, 0.0, shift + 0.5),
        );
        let m = segment_minimum(&link, a, b);
        assert!(m.lower_bound <= -0.1, "slope {slope}: {}", m.lower_bound);
    }
    // Near overflow: no answer rather than a NaN one.
    let huge = DVec3::new(1e300, -1e300, 1e300);
    for field in [
        &link as &dyn DistanceField,
        &Cuboid::new(DVec3::ZERO, DVec3::ONE).unwrap(),
    ] {
        if let Some((v, s)) = field.exact_segment_minimum(-huge, huge * 0.9) {
            assert!(v.is_finite() && (0.0..=1.0).contains(&s), "{v} at {s}");
        }
    }
    // Parallel to the axis: declined (the search answers).
    assert!(
        link.exact_segment_minimum(DVec3::new(0.5, 0.0, 0.2), DVec3::new(0.5, 0.0, 0.8))
            .is_none()
    );
}

#[test]
fn a_cylinder_answers_only_beside_its_side() {
    let pole = Cylinder::new(DVec3::new(0.0, 0.0, 1.0), 0.1, 2.0).unwrap();
    // Beside: 0.5 from the axis at the middle, within the height.
    let beside = pole.exact_segment_minimum(DVec3::new(-1.0, 0.5, 0.5), DVec3::new(1.0, 0.5, 1.5));
    let (value, s) = beside.unwrap();
    assert!(
        (value - 0.4).abs() < 1e-15 && (s - 0.5).abs() < 1e-15,
        "{value} {s}"
    );
    // Over the top cap, and through the pole: the search answers.
    let over = pole.exact_segment_minimum(DVec3::new(-1.0, 0.0, 2.5), DVec3::new(1.0, 0.0, 1.5));
    assert!(over.is_none());
    let through = pole.exact_segment_minimum(DVec3::new(-1.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.0));
    assert!(through.is_none());
    let m = segment_minimum(&pole, DVec3::new(-1.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.0));
    assert!(m.minimum <= -0.1 + 1e-9, "{}", m.minimum);
}

#[test]
fn segment_minimum_of_a_point_is_the_value_there() {
    let sphere = Sphere::new(DVec3::ZERO, 0.1).unwrap();
    let p = DVec3::new(0.3, 0.0, 0.0);
    let m = segment_minimum(&sphere, p, p);
    assert!(same(m.lower_bound, sphere.distance(p)));
    assert!(same(m.minimum, sphere.distance(p)));
}

#[test]
fn segment_minimum_scales_its_bracket_margin_by_the_lipschitz_constant() {
    let s = Sphere::new(DVec3::new(0.5, 0.3, 0.0), 0.1).unwrap();
    let (a, b) = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
    let steep = segment_minimum(&Steep(s), a, b);
    let plain = segment_minimum(&SteepClaimingOne(s), a, b);
    assert!(same(steep.minimum, plain.minimum));
    assert!(steep.lower_bound < plain.lower_bound);
    assert!(steep.lower_bound <= 0.4);
}

#[test]
fn nan_field_certifies_nothing() {
    struct Nan;
    impl DistanceField for Nan {
        fn distance(&self, _: DVec3) -> f64 {
            f64::NAN
        }
    }
    let (a, b) = (DVec3::ZERO, DVec3::X);
    let m = segment_minimum(&Nan, a, b);
    assert!(same(m.lower_bound, f64::NEG_INFINITY));
    assert!(!m.clear_of(-1e300));
    let mut d = |p: DVec3| Nan.distance(p);
    let c = certify_segment(&mut d, a, b, -1e300, 0.1, 1.0);
    assert!(!c.clear);
    assert!(same(c.lower_bound, f64::NEG_INFINITY));
}

#[test]
fn segment_certificate_is_never_above_the_dense_minimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut clear_seen = (0, 0);
    for case in 0..CASES {
        let fields: Vec<Box<dyn DistanceField>> = (0..3).map(|_| primitive(&mut rng)).collect();
        let union = Union::new(fields).unwrap();
        let (a, b) = (point(&mut rng), point(&mut rng));
        let margin = 0.05 * unit(&mut rng);
        let resolution = 0.01 + 0.2 * unit(&mut rng);
        let mut d = |p: DVec3| union.distance(p);
        let c = certify_segment(&mut d, a, b, margin, resolution, union.lipschitz());
        let dense = dense_minimum(&union, a, b);
        assert!(c.minimum >= c.lower_bound);
        if c.clear {
            clear_seen.0 += 1;
            assert!(
                c.lower_bound <= dense,
                "case {case}: bound {} > dense {dense}",
                c.lower_bound
            );
            assert!(
                dense >= margin,
                "case {case}: certified but dense {dense} < {margin}"
            );
        } else {
            clear_seen.1 += 1;
            assert!(c.lower_bound < margin);
        }
        assert!(same(union.distance(c.point), c.minimum), "case {case}");
    }
    // Both outcomes occur, so the assertions above were exercised.
    assert!(clear_seen.0 > 20 && clear_seen.1 > 20, "{clear_seen:?}");
}

#[test]
fn steep_field_is_certified_with_its_own_lipschitz_constant() {
    // distance = 2 (|p| - 0.1). The edge y = 0.15 passes 0.05 from the surface, where the
    // steep field is 0.1; at the ends it is 2 (sqrt(1.0225) - 0.1) ≈ 1.82. With one
    // sub-interval of length 2, L = 1 gives (1.82 + 1.82 - 2) / 2 ≈ 0.82 >= 0.5 and would
    // certify a margin the edge does not keep; L = 2 gives a negative bound and halves.
    let sphere = Sphere::new(DVec3::ZERO, 0.1).unwrap();
    let (a, b) = (DVec3::new(-1.0, 0.15, 0.0), DVec3::new(1.0, 0.15, 0.0));
    let margin = 0.5;
    let resolution = 10.0;
    let steep = Steep(sphere);
    let true_min = dense_minimum(&steep, a, b);
    assert!(true_min < margin, "{true_min}");

    let mut d = |p: DVec3| steep.distance(p);
    let c = certify_segment(&mut d, a, b, margin, resolution, steep.lipschitz());
    assert!(!c.clear, "L = 2 must not certify: {c:?}");
    assert!(c.lower_bound <= true_min);

    // The same distances with the wrong constant: the unsound answer this test guards.
    let wrong = SteepClaimingOne(sphere);
    let mut d = |p: DVec3| wrong.distance(p);
    let c = certify_segment(&mut d, a, b, margin, resolution, wrong.lipschitz());
    assert!(c.clear && c.lower_bound > true_min, "{c:?}");
}

#[test]
fn edge_grazing_inside_at_the_depth_limit_is_not_certified() {
    // The edge dips 1e-12 m into the sphere at x = 0, which no dyadic sample of the
    // asymmetric edge hits: at the depth limit every sample is outside, yet the edge is
    // not clear. The certifier must keep the (negative) Lipschitz bound, not trust the
    // samples.
    let r = 0.1;
    let sphere = Sphere::new(DVec3::ZERO, r).unwrap();
    let y = r - 1e-12;
    let (a, b) = (DVec3::new(-1.0, y, 0.0), DVec3::new(1.3, y, 0.0));
    let mut calls = 0usize;
    let mut d = |p: DVec3| {
        calls += 1;
        sphere.distance(p)
    };
    let c = certify_segment(&mut d, a, b, 0.0, 10.0, 1.0);
    assert!(!c.clear, "{c:?}");
    assert!(c.lower_bound < 0.0);
    assert!(c.minimum > 0.0, "no sample lands inside: {c:?}");
    // Bounded: two ends plus at most one probe per halving node.
    assert!(
        calls <= 2 + (1usize << (MAX_BISECTION_DEPTH + 1)),
        "{calls}"
    );
}

#[test]
fn edge_through_a_sphere_is_not_clear_and_beside_it_is() {
    let s = Sphere::new(DVec3::ZERO, 0.01).unwrap();
    let mut d = |p: DVec3| s.distance(p);
    let through = certify_segment(&mut d, -DVec3::X, DVec3::X, 0.0, 0.5, 1.0);
    assert!(!through.clear);
    let beside = certify_segment(
        &mut d,
        DVec3::new(-1.0, 0.02, 0.0),
        DVec3::new(1.0, 0.02, 0.0),
        0.0,
        0.5,
        1.0,
    );
    assert!(beside.clear);
    assert!(beside.lower_bound >= 0.0 && beside.lower_bound <= 0.01 + ROUNDING);
}

/// A point moving on a circle of radius `R` about the origin at angular speed 1: over a
/// time interval it travels at most `R |tb - ta|`.
const R: f64 = 0.5;

fn on_circle(t: f64) -> DVec3 {
    DVec3::new(R * t.cos(), R * t.sin(), 0.0)
}

#[test]
fn interval_certificate_over_time_is_sound_and_reports_where() {
    // Two channels: a sphere the circle passes 0.05 from (margin 0.02), and a steep field
    // (L = 2) far away; the travel bound is the arc length.
    let near = Sphere::new(DVec3::new(0.0, 0.6, 0.0), 0.05).unwrap();
    let far = Steep(Sphere::new(DVec3::new(-3.0, 0.0, 0.0), 0.1).unwrap());
    let sample = |t: f64| Sample {
        t,
        readings: [
            Reading {
                clearance: near.distance(on_circle(t)),
                tag: 0usize,
            },
            Reading {
                clearance: far.distance(on_circle(t)),
                tag: 1usize,
            },
        ],
    };
    let spec = IntervalSpec {
        margins: [0.02, 0.0],
        lipschitz: near.lipschitz().max(far.lipschitz()),
        max_depth: 16,
        stop_at_failure: false,
    };
    let (ta, tb) = (0.0, std::f64::consts::PI);
    let mut probes = 0usize;
    let [n, f] = certify_interval(
        &sample(ta),
        &sample(tb),
        &spec,
        &mut |a, b| R * (b - a).abs(),
        &mut |t| {
            probes += 1;
            Ok::<_, Infallible>(Some(sample(t)))
        },
    )
    .unwrap();
    let dense = |field: &dyn DistanceField| {
        (0..=DENSE)
            .map(|k| field.distance(on_circle(ta + (tb - ta) * k as f64 / DENSE as f64)))
            .fold(f64::INFINITY, f64::min)
    };
    let (dn, df) = (dense(&near), dense(&far));
    assert!(n.lower_bound <= dn && f.lower_bound <= df, "{n:?} {f:?}");
    assert!(n.clear, "0.05 from the sphere keeps 0.02: {n:?}");
    assert!(f.clear);
    // The closest sample of the near channel is at the top of the circle, t = pi/2.
    assert!((n.at - std::f64::consts::FRAC_PI_2).abs() < 0.05, "{n:?}");
    assert_eq!(n.tag, 0);
    assert_eq!(f.tag, 1);
    assert!(probes > 0 && probes < 1 << 17);
}

#[test]
fn interval_depth_is_capped_and_probe_errors_propagate() {
    let s = Sphere::new(DVec3::ZERO, 0.1).unwrap();
    let sample = |t: f64| Sample {
        t,
        readings: [Reading {
            clearance: s.distance(DVec3::new(t, 0.11, 0.0)),
            tag: (),
        }],
    };
    let spec = IntervalSpec {
        margins: [0.005],
        lipschitz: 1.0,
        max_depth: 10,
        stop_at_failure: false,
    };
    // Near the sphere the first bounds are inconclusive; halving settles them.
    let [c] = certify_interval(
        &sample(-1.0),
        &sample(1.0),
        &spec,
        &mut |a, b| (b - a).abs(),
        &mut |t| Ok::<_, Infallible>(Some(sample(t))),
    )
    .unwrap();
    assert!(c.clear && c.lower_bound >= 0.005 && c.lower_bound <= 0.01 + ROUNDING);

    // A clearance exactly on the margin is inconclusive everywhere: a full halving tree,
    // `2^depth - 1` probes, to the requested depth or to the cap.
    let flat = |t: f64| Sample {
        t,
        readings: [Reading {
            clearance: 0.005,
            tag: (),
        }],
    };
    for (max_depth, depth) in [(10, 10), (u32::MAX, MAX_DEPTH_CAP)] {
        let mut probes = 0u64;
        let [c] = certify_interval(
            &flat(-1.0),
            &flat(1.0),
            &IntervalSpec { max_depth, ..spec },
            &mut |a, b| (b - a).abs(),
            &mut |t| {
                probes += 1;
                Ok::<_, Infallible>(Some(flat(t)))
            },
        )
        .unwrap();
        assert_eq!(probes, (1u64 << depth) - 1, "max_depth {max_depth}");
        assert!(!c.clear && c.lower_bound < 0.005);
    }

    let out = certify_interval(
        &sample(-1.0),
        &sample(1.0),
        &spec,
        &mut |a, b| (b - a).abs(),
        &mut |_| Err::<Option<Sample<(), 1>>, _>("no pose"),
    );
    assert_eq!(out, Err("no pose"));

    // A probe that cannot sample leaves the (sound, inconclusive) bound.
    let [c] = certify_interval(
        &sample(-1.0),
        &sample(1.0),
        &spec,
        &mut |a, b| (b - a).abs(),
        &mut |_| Ok::<_, Infallible>(None),
    )
    .unwrap();
    assert!(!c.clear && c.lower_bound < 0.0);
}

/// The early stop changes the cost of a failing interval, never a verdict: over random
/// intervals beside random primitives (some clear, some grazing, some through), the verdict
/// with `stop_at_failure` is the full examination's, a clear interval's certificate is the
/// same to the bit (the same probes in the same order), and a failing one never costs
/// more probes. A clearance exactly on the margin fails after `max_depth` probes where the
/// full examination takes `2^max_depth - 1`.
#[test]
fn stopping_at_the_first_failure_keeps_every_verdict_and_costs_less() {
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let (mut clear, mut failing, mut saved) = (0, 0, 0u64);
    for _ in 0..CASES {
        let field = primitive(&mut rng);
        let (a, b) = (point(&mut rng), point(&mut rng));
        let margin = 0.05 * unit(&mut rng);
        let sample = |t: f64| Sample {
            t,
            readings: [Reading {
                clearance: field.distance(a.lerp(b, t)),
                tag: (),
            }],
        };
        let run = |stop_at_failure: bool| {
            let spec = IntervalSpec {
                margins: [margin],
                lipschitz: field.lipschitz(),
                max_depth: 12,
                stop_at_failure,
            };
            let mut probes = 0u64;
            let [c] = certify_interval(
                &sample(0.0),
                &sample(1.0),
                &spec,
                &mut |ta, tb| (tb - ta).abs() * (b - a).length(),
                &mut |t| {
                    probes += 1;
                    Ok::<_, Infallible>(Some(sample(t)))
                },
            )
            .unwrap();
            (c, probes)
        };
        let ((full, full_probes), (early, early_probes)) = (run(false), run(true));
        assert_eq!(full.clear, early.clear, "{a} {b} margin {margin}");
        if full.clear {
            clear += 1;
            assert_eq!((full, full_probes), (early, early_probes));
        } else {
            failing += 1;
            assert!(early_probes <= full_probes);
            assert!(early.lower_bound < margin);
            saved += full_probes - early_probes;
        }
    }
    assert!(
        clear > 0 && failing > 0 && saved > 0,
        "{clear} {failing} {saved}"
    );

    let flat = |t: f64| Sample {
        t,
        readings: [Reading {
            clearance: 0.005,
            tag: (),
        }],
    };
    let mut probes = 0u32;
    let [c] = certify_interval(
        &flat(-1.0),
        &flat(1.0),
        &IntervalSpec {
            margins: [0.005],
            lipschitz: 1.0,
            max_depth: 10,
            stop_at_failure: true,
        },
        &mut |a, b| (b - a).abs(),
        &mut |t| {
            probes += 1;
            Ok::<_, Infallible>(Some(flat(t)))
        },
    )
    .unwrap();
    assert_eq!(probes, 10);
    assert!(!c.clear && c.lower_bound < 0.005);
}

#[test]
fn lipschitz_defaults_to_one_and_is_forwarded() {
    let s = Sphere::new(DVec3::ZERO, 0.1).unwrap();
    assert!(same(s.lipschitz(), 1.0));
    let steep: Box<dyn DistanceField> = Box::new(Steep(s));
    assert!(same(steep.lipschitz(), 2.0));
    // Through the `&T` and `Box<T>` forwarding impls.
    fn generic<F: DistanceField>(f: F) -> f64 {
        f.lipschitz()
    }
    assert!(same(generic(&steep), 2.0));
    let union = Union::new(vec![Box::new(s), steep]).unwrap();
    assert!(
        same(union.lipschitz(), 2.0),
        "a union is as steep as its steepest member"
    );
}

#[test]
fn rrt_star_edge_check_uses_the_field_lipschitz_constant() {
    // Every sample is the goal and one steer reaches it: the first edge tried is the
    // straight start-goal edge, certified in a single sub-interval. It passes 0.1 (steep
    // field) from the sphere, below the 0.5 clearance; only the field's L = 2 reveals it.
    let sphere = Sphere::new(DVec3::ZERO, 0.1).unwrap();
    let (start, goal) = (DVec3::new(-1.0, 0.15, 0.0), DVec3::new(1.0, 0.15, 0.0));
    let rrt = apf_plan::RrtStar::new(apf_plan::RrtStarOptions {
        goal_bias: 1.0,
        steer: 10.0,
        check_resolution: 10.0,
        max_iterations: 20,
        shortcut: false,
        ..apf_plan::RrtStarOptions::default()
    })
    .unwrap();
    let plan = |field: &dyn DistanceField| {
        let obs = [field];
        let problem = apf_plan::Problem::new(start, goal, &obs)
            .with_clearance(0.5)
            .unwrap();
        apf_plan::Planner::plan(&rrt, &problem).unwrap()
    };
    let honest = plan(&Steep(sphere));
    assert!(!honest.status.is_reached(), "{:?}", honest.path);
    assert_eq!(honest.path, vec![start]);
    let fooled = plan(&SteepClaimingOne(sphere));
    assert!(fooled.status.is_reached());
    assert!(dense_minimum(&Steep(sphere), start, goal) < 0.5);
}

/// The three-value piece bound is never above the densely sampled minimum, never looser
/// than the midpoint's Lipschitz bound, often tighter, and `-inf` on a NaN.
#[test]
fn piece_lower_bound_never_exceeds_the_densely_sampled_minimum() {
    let sphere = Sphere::new(DVec3::new(0.1, 0.0, 0.2), 0.05).unwrap();
    let pole = Cylinder::new(DVec3::new(0.2, 0.1, 0.2), 0.02, 0.4).unwrap();
    let block = Cuboid::new(DVec3::new(0.0, 0.2, 0.3), DVec3::new(0.03, 0.04, 0.05)).unwrap();
    let fields: [&dyn DistanceField; 3] = [&sphere, &pole, &block];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut tight = 0;
    for case in 0..3000 {
        let field = fields[case % 3];
        let mut point = || {
            DVec3::new(
                test_support::unit_f64(rng.next_u64()),
                test_support::unit_f64(rng.next_u64()),
                test_support::unit_f64(rng.next_u64()),
            ) * 0.6
                - DVec3::splat(0.2)
        };
        let (a, b) = (point(), point());
        let values = [
            field.distance(a),
            field.distance(a.lerp(b, 0.5)),
            field.distance(b),
        ];
        let bound = piece_lower_bound(values, field.lipschitz() * 0.5 * (b - a).length(), true);
        let dense = (0..=2000)
            .map(|k| field.distance(a.lerp(b, f64::from(k) / 2000.0)))
            .fold(f64::INFINITY, f64::min);
        assert!(
            bound <= dense + 1e-12,
            "case {case}: bound {bound} > {dense}"
        );
        // Never looser than the midpoint's Lipschitz bound.
        let midpoint = values[1] - field.lipschitz() * 0.5 * (b - a).length();
        assert!(
            bound >= midpoint - 1e-12,
            "case {case}: {bound} < {midpoint}"
        );
        tight += usize::from(bound > midpoint + 1e-3);
    }
    assert!(tight > 1000, "{tight} of 3000 tighter by 1 mm");
    assert!(piece_lower_bound([1.0, f64::NAN, 1.0], 0.1, true).is_infinite());
    assert!(piece_lower_bound([1.0, f64::NAN, 1.0], 0.1, false).is_infinite());
}
