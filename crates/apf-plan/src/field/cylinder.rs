//! A vertical cylinder of finite height.

use glam::{DVec2, DVec3};

use super::{Aabb, DistanceField, closest_fraction, unit_or};
use crate::PlanError;
use crate::error::{finite_point, positive};

/// A solid vertical (z-axis) cylinder, world frame, metres.
///
/// `center` is the mid-height point of the axis; the cylinder spans
/// `center.z - height/2 ..= center.z + height/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    center: DVec3,
    radius: f64,
    height: f64,
}

impl Cylinder {
    /// A cylinder with mid-height axis point `center` (m), radius `radius` (m, > 0) and
    /// height `height` (m, > 0).
    ///
    /// # Errors
    /// [`PlanError::NonFinitePoint`] / [`PlanError::NonFinite`] for NaN or infinite input,
    /// [`PlanError::NotPositive`] for a radius or height <= 0.
    pub fn new(center: DVec3, radius: f64, height: f64) -> Result<Self, PlanError> {
        Ok(Self {
            center: finite_point("cylinder center", center)?,
            radius: positive("cylinder radius", radius)?,
            height: positive("cylinder height", height)?,
        })
    }

    /// Mid-height point of the axis, m.
    #[must_use]
    pub fn center(&self) -> DVec3 {
        self.center
    }

    /// Radius, m.
    #[must_use]
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Height, m.
    #[must_use]
    pub fn height(&self) -> f64 {
        self.height
    }

    /// (radial distance beyond the mantle, axial distance beyond the cap), the radial unit
    /// vector and the axial sign.
    fn parts(&self, p: DVec3) -> (DVec2, DVec3, f64) {
        let w = p - self.center;
        let radial = DVec3::new(w.x, w.y, 0.0);
        let rho = radial.length();
        let q = DVec2::new(rho - self.radius, w.z.abs() - 0.5 * self.height);
        let sign_z = if w.z < 0.0 { -1.0 } else { 1.0 };
        (q, unit_or(radial, DVec3::X), sign_z)
    }
}

impl DistanceField for Cylinder {
    /// The signed distance of a convex shape.
    fn convex(&self) -> bool {
        true
    }

    fn distance(&self, p: DVec3) -> f64 {
        let (q, _, _) = self.parts(p);
        q.x.max(q.y).min(0.0) + q.max(DVec2::ZERO).length()
    }

    /// Analytic: radial on the mantle side, vertical above or below the caps, blended
    /// around the rim; inside, along whichever of the two is nearer. On the axis the radial
    /// direction is +x.
    fn gradient(&self, p: DVec3) -> DVec3 {
        let (q, radial, sign_z) = self.parts(p);
        let up = DVec3::new(0.0, 0.0, sign_z);
        if q.x > 0.0 && q.y > 0.0 {
            (radial * q.x + up * q.y) / q.length()
        } else if q.x >= q.y {
            radial
        } else {
            up
        }
    }

    /// Surface distance plus the radius: beside the mantle, the horizontal distance to
    /// the axis.
    fn core_distance(&self, p: DVec3) -> f64 {
        self.distance(p) + self.radius
    }

    /// `center ± (radius, radius, height / 2)`.
    fn bounds(&self) -> Option<Aabb> {
        let h = DVec3::new(self.radius, self.radius, 0.5 * self.height);
        Some(Aabb::centered(self.center, h))
    }

    /// A segment beside the side: both ends (so every point, `z` being linear along it)
    /// within the height, and the segment's horizontal distance to the axis at least the
    /// radius. There the distance is the horizontal distance to the axis minus the radius,
    /// least where the segment's horizontal projection is closest to the axis. Other
    /// segments (over a cap, or through the cylinder) have no answer here.
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let half = 0.5 * self.height;
        let beside = |p: DVec3| (p.z - self.center.z).abs() <= half;
        if !(beside(a) && beside(b)) {
            return None;
        }
        let flat = |p: DVec3| DVec3::new(p.x, p.y, self.center.z);
        let s = closest_fraction(flat(a), flat(b), self.center);
        let rho = (flat(a.lerp(b, s)) - self.center).length();
        (rho >= self.radius).then_some((rho - self.radius, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            Cylinder::new(DVec3::ZERO, 1.0, -1.0),
            Err(PlanError::NotPositive {
                field: "cylinder height",
                ..
            })
        ));
        assert!(matches!(
            Cylinder::new(DVec3::ZERO, f64::NAN, 1.0),
            Err(PlanError::NonFinite { .. })
        ));
    }

    #[test]
    fn distances_on_each_side() {
        let c = Cylinder::new(DVec3::new(0.0, 0.0, 1.0), 0.5, 2.0).unwrap();
        assert!((c.distance(DVec3::new(2.0, 0.0, 1.0)) - 1.5).abs() < 1e-15);
        assert!((c.distance(DVec3::new(0.0, 0.0, 3.0)) - 1.0).abs() < 1e-15);
        assert!((c.distance(DVec3::new(0.0, 0.0, 1.0)) + 0.5).abs() < 1e-15);
        // Rim corner: (1.5 - 0.5, 3 - 2) away.
        assert!((c.distance(DVec3::new(1.5, 0.0, 3.0)) - 2f64.sqrt()).abs() < 1e-15);
    }
}
