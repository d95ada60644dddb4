//! Distance fields: analytic gradients against finite differences, signs, forwarding.

use apf_plan::{Capsule, Cuboid, Cylinder, DistanceField, FD_STEP, Ground, Sphere, Union};
use glam::DVec3;
use proptest::prelude::*;

/// Central differences with FD_STEP agree with an analytic gradient to O(FD_STEP^2)
/// truncation plus rounding (~1e-16 / FD_STEP); 1e-6 leaves a wide margin for both.
const GRADIENT_TOL: f64 = 1e-6;
/// Points closer than this to a kink of the field (m) are skipped: there the one-sided
/// limits differ and a central difference straddles them.
const KINK_MARGIN: f64 = 1e-4;

/// A field with the default (finite-difference) gradient, wrapping another one.
struct Fd<'a>(&'a dyn DistanceField);

impl DistanceField for Fd<'_> {
    fn distance(&self, p: DVec3) -> f64 {
        self.0.distance(p)
    }
}

fn check_gradient(f: &dyn DistanceField, p: DVec3) -> Result<(), TestCaseError> {
    let analytic = f.gradient(p);
    let numeric = Fd(f).gradient(p);
    prop_assert!(
        (analytic - numeric).length() <= GRADIENT_TOL,
        "at {p:?}: analytic {analytic:?} numeric {numeric:?}"
    );
    prop_assert!(
        (analytic.length() - 1.0).abs() <= GRADIENT_TOL,
        "not unit at {p:?}"
    );
    Ok(())
}

fn point() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #[test]
    fn sphere_gradient(c in point(), r in 0.01..0.5f64, p in point()) {
        let s = Sphere::new(c, r).unwrap();
        prop_assume!((p - c).length() > KINK_MARGIN);
        check_gradient(&s, p)?;
        prop_assert!((s.core_distance(p) - s.distance(p) - r).abs() < 1e-12);
    }

    #[test]
    fn cylinder_gradient(c in point(), r in 0.01..0.5f64, h in 0.01..1.0f64, p in point()) {
        let cyl = Cylinder::new(c, r, h).unwrap();
        let w = p - c;
        let qx = w.truncate().length() - r;
        let qz = w.z.abs() - 0.5 * h;
        prop_assume!(w.truncate().length() > KINK_MARGIN && w.z.abs() > KINK_MARGIN);
        // Inside, the field kinks where the mantle and cap distances are equal.
        prop_assume!(!(qx < 0.0 && qz < 0.0) || (qx - qz).abs() > KINK_MARGIN);
        check_gradient(&cyl, p)?;
    }

    #[test]
    fn cuboid_gradient(c in point(), hx in 0.01..0.5f64, hy in 0.01..0.5f64, hz in 0.01..0.5f64, p in point()) {
        let half = DVec3::new(hx, hy, hz);
        let b = Cuboid::new(c, half).unwrap();
        let q = (p - c).abs() - half;
        let w = p - c;
        prop_assume!(w.x.abs() > KINK_MARGIN && w.y.abs() > KINK_MARGIN && w.z.abs() > KINK_MARGIN);
        if q.max_element() < 0.0 {
            // Inside: skip the medial planes where two face distances tie.
            let mut v = [q.x, q.y, q.z];
            v.sort_by(f64::total_cmp);
            prop_assume!(v[2] - v[1] > KINK_MARGIN);
        }
        check_gradient(&b, p)?;
    }

    #[test]
    fn capsule_gradient(a in point(), b in point(), r in 0.01..0.3f64, p in point()) {
        let cap = Capsule::new(a, b, r).unwrap();
        prop_assume!(cap.core_distance(p) > KINK_MARGIN);
        check_gradient(&cap, p)?;
    }

    #[test]
    fn union_is_the_nearest_member(c1 in point(), c2 in point(), p in point()) {
        let s1 = Sphere::new(c1, 0.1).unwrap();
        let s2 = Cylinder::new(c2, 0.1, 0.3).unwrap();
        let u = Union::new(vec![Box::new(s1), Box::new(s2)]).unwrap();
        let (d1, d2) = (s1.distance(p), s2.distance(p));
        prop_assert!((u.distance(p) - d1.min(d2)).abs() < 1e-15);
        prop_assume!((d1 - d2).abs() > KINK_MARGIN && (p - c1).length() > KINK_MARGIN);
        let w = p - c2;
        prop_assume!(w.truncate().length() > KINK_MARGIN && w.z.abs() > KINK_MARGIN);
        let qx = w.truncate().length() - 0.1;
        let qz = w.z.abs() - 0.15;
        prop_assume!(!(qx < 0.0 && qz < 0.0) || (qx - qz).abs() > KINK_MARGIN);
        check_gradient(&u, p)?;
    }

    #[test]
    fn fields_are_one_lipschitz(c in point(), p in point(), q in point()) {
        // The planners certify edges with this bound.
        let fields: [Box<dyn DistanceField>; 4] = [
            Box::new(Sphere::new(c, 0.2).unwrap()),
            Box::new(Cylinder::new(c, 0.2, 0.4).unwrap()),
            Box::new(Cuboid::new(c, DVec3::new(0.1, 0.2, 0.3)).unwrap()),
            Box::new(Capsule::new(c, -c, 0.1).unwrap()),
        ];
        for f in &fields {
            prop_assert!((f.distance(p) - f.distance(q)).abs() <= (p - q).length() + 1e-12);
        }
    }
}

#[test]
fn default_gradient_uses_the_named_step() {
    // A linear field: the central difference is exact up to rounding.
    struct Plane;
    impl DistanceField for Plane {
        fn distance(&self, p: DVec3) -> f64 {
            0.6 * p.x + 0.8 * p.z
        }
    }
    let g = Plane.gradient(DVec3::new(0.3, -0.2, 0.1));
    assert!((g - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-16 / FD_STEP * 10.0);
    assert!((Plane.core_distance(DVec3::X) - 0.6).abs() < 1e-15);
}

#[test]
fn references_and_boxes_forward() {
    let s = Sphere::new(DVec3::ZERO, 0.5).unwrap();
    let p = DVec3::new(0.0, 2.0, 0.0);
    let r: &dyn DistanceField = &s;
    let b: Box<dyn DistanceField> = Box::new(s);
    let rr = &r;
    for f in [rr as &dyn DistanceField, &b] {
        assert!((f.distance(p) - 1.5).abs() < 1e-15);
        assert!((f.core_distance(p) - 2.0).abs() < 1e-15);
        assert!((f.gradient(p) - DVec3::Y).length() < 1e-15);
    }
}

/// Every primitive that claims [`DistanceField::convex`] is midpoint-convex along random
/// segments (inside and outside), and a union of two spheres, which does not claim it, is
/// not: the claim is what lets a search bound a segment's minimum by its chord.
#[test]
fn the_primitives_that_claim_convexity_are_convex_and_a_union_is_not() {
    use rand_chacha::ChaCha8Rng;
    use rand_core::{RngCore, SeedableRng};
    let fields: Vec<Box<dyn DistanceField>> = vec![
        Box::new(Sphere::new(DVec3::new(0.1, 0.0, 0.2), 0.15).unwrap()),
        Box::new(Cylinder::new(DVec3::new(-0.1, 0.1, 0.0), 0.1, 0.4).unwrap()),
        Box::new(Cuboid::new(DVec3::new(0.0, -0.2, 0.1), DVec3::new(0.2, 0.05, 0.1)).unwrap()),
        Box::new(
            Capsule::new(DVec3::new(-0.2, 0.0, 0.0), DVec3::new(0.2, 0.1, 0.3), 0.05).unwrap(),
        ),
        Box::new(Ground::new(-0.1).unwrap()),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut u = || test_support::unit_f64(rng.next_u64()) - 0.5;
    for f in &fields {
        assert!(f.convex());
        for _ in 0..4000 {
            let a = DVec3::new(u(), u(), u());
            let b = DVec3::new(u(), u(), u());
            let t = u() + 0.5;
            let chord = (1.0 - t) * f.distance(a) + t * f.distance(b);
            assert!(f.distance(a.lerp(b, t)) <= chord + 1e-12, "{a} {b} {t}");
        }
    }
    let pair = Union::new(vec![
        Box::new(Sphere::new(DVec3::new(-0.3, 0.0, 0.0), 0.1).unwrap()),
        Box::new(Sphere::new(DVec3::new(0.3, 0.0, 0.0), 0.1).unwrap()),
    ])
    .unwrap();
    assert!(!pair.convex());
    let (a, b) = (DVec3::new(-0.3, 0.0, 0.0), DVec3::new(0.3, 0.0, 0.0));
    assert!(pair.distance(a.lerp(b, 0.5)) > 0.5 * (pair.distance(a) + pair.distance(b)));
}
