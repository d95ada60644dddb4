//! A sphere.

use glam::DVec3;

use super::{Aabb, DistanceField, closest_fraction, unit_or};
use crate::PlanError;
use crate::error::{finite_point, positive};

/// A solid sphere, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    center: DVec3,
    radius: f64,
}

impl Sphere {
    /// A sphere with centre `center` (m) and radius `radius` (m, > 0).
    ///
    /// # Errors
    /// [`PlanError::NonFinitePoint`] / [`PlanError::NonFinite`] for NaN or infinite input,
    /// [`PlanError::NotPositive`] for a radius <= 0.
    pub fn new(center: DVec3, radius: f64) -> Result<Self, PlanError> {
        Ok(Self {
            center: finite_point("sphere center", center)?,
            radius: positive("sphere radius", radius)?,
        })
    }

    /// Centre, m.
    #[must_use]
    pub fn center(&self) -> DVec3 {
        self.center
    }

    /// Radius, m.
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.radius
    }
}

impl DistanceField for Sphere {
    /// The signed distance of a convex shape.
    fn convex(&self) -> bool {
        true
    }

    fn distance(&self, p: DVec3) -> f64 {
        (p - self.center).length() - self.radius
    }

    /// `(p - center) / |p - center|`; +x at the centre itself.
    fn gradient(&self, p: DVec3) -> DVec3 {
        unit_or(p - self.center, DVec3::X)
    }

    fn core_distance(&self, p: DVec3) -> f64 {
        (p - self.center).length()
    }

    /// `center ± radius`.
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::centered(self.center, DVec3::splat(self.radius)))
    }

    /// At the segment's point closest to the centre (inside the sphere too: the distance
    /// grows with the distance to the centre).
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let s = closest_fraction(a, b, self.center);
        Some((self.distance(a.lerp(b, s)), s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_radius() {
        assert!(matches!(
            Sphere::new(DVec3::ZERO, 0.0),
            Err(PlanError::NotPositive { .. })
        ));
        assert!(matches!(
            Sphere::new(DVec3::NAN, 1.0),
            Err(PlanError::NonFinitePoint { .. })
        ));
    }

    #[test]
    fn distance_is_signed() {
        let s = Sphere::new(DVec3::new(1.0, 0.0, 0.0), 0.5).unwrap();
        assert!((s.distance(DVec3::new(3.0, 0.0, 0.0)) - 1.5).abs() < 1e-15);
        assert!((s.distance(DVec3::new(1.0, 0.0, 0.0)) + 0.5).abs() < 1e-15);
        assert!((s.core_distance(DVec3::new(3.0, 0.0, 0.0)) - 2.0).abs() < 1e-15);
    }
}
