//! A capsule: the points within a radius of a segment (an arm link).

use glam::DVec3;

use super::{Aabb, DistanceField, closest_fraction, unit_or};
use crate::PlanError;
use crate::error::{finite_point, positive};

/// A solid capsule around the segment `a`-`b`, world frame, metres. `a == b` is a sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    a: DVec3,
    b: DVec3,
    radius: f64,
}

impl Capsule {
    /// A capsule of radius `radius` (m, > 0) around the segment from `a` to `b` (m).
    ///
    /// # Errors
    /// [`PlanError::NonFinitePoint`] / [`PlanError::NonFinite`] for NaN or infinite input,
    /// [`PlanError::NotPositive`] for a radius <= 0.
    pub fn new(a: DVec3, b: DVec3, radius: f64) -> Result<Self, PlanError> {
        Ok(Self {
            a: finite_point("capsule a", a)?,
            b: finite_point("capsule b", b)?,
            radius: positive("capsule radius", radius)?,
        })
    }

    /// First end of the axis segment, m.
    #[must_use]
    pub fn a(&self) -> DVec3 {
        self.a
    }

    /// Second end of the axis segment, m.
    #[must_use]
    pub fn b(&self) -> DVec3 {
        self.b
    }

    /// Radius, m.
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Vector from the nearest axis point to `p`.
    fn offset(&self, p: DVec3) -> DVec3 {
        p - (self.a + (self.b - self.a) * closest_fraction(self.a, self.b, p))
    }
}

impl DistanceField for Capsule {
    fn distance(&self, p: DVec3) -> f64 {
        self.offset(p).length() - self.radius
    }

    /// Away from the nearest axis point; on the axis itself a fixed unit vector
    /// perpendicular to it.
    fn gradient(&self, p: DVec3) -> DVec3 {
        let ab = self.b - self.a;
        let fallback = unit_or(ab.any_orthonormal_vector(), DVec3::X);
        unit_or(self.offset(p), fallback)
    }

    fn core_distance(&self, p: DVec3) -> f64 {
        self.offset(p).length()
    }

    /// The axis segment's box grown by the radius.
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::around_segment(self.a, self.b).inflated(self.radius))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_middle_and_ends() {
        let c = Capsule::new(DVec3::ZERO, DVec3::new(0.0, 0.0, 1.0), 0.1).unwrap();
        assert!((c.distance(DVec3::new(1.0, 0.0, 0.5)) - 0.9).abs() < 1e-15);
        assert!((c.distance(DVec3::new(0.0, 0.0, 2.0)) - 0.9).abs() < 1e-15);
        assert!((c.distance(DVec3::new(0.0, 0.0, 0.5)) + 0.1).abs() < 1e-15);
        assert!(c.gradient(DVec3::new(0.0, 0.0, 0.5)).is_finite());
    }

    #[test]
    fn degenerate_segment_is_a_sphere() {
        let c = Capsule::new(DVec3::ONE, DVec3::ONE, 0.5).unwrap();
        assert!((c.distance(DVec3::new(1.0, 1.0, 3.0)) - 1.5).abs() < 1e-15);
    }
}
