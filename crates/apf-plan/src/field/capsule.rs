//! A capsule: the points within a radius of a segment (an arm link).

use glam::DVec3;

use super::{Aabb, DistanceField, closest_fraction, unit_or};
use crate::PlanError;
use crate::error::{finite_point, positive};

/// Smallest `sin²` of the angle between a query segment and the axis for which
/// [`Capsule::exact_segment_minimum`] solves for the two lines' closest pair. The solve
/// loses about `-log10(sin²)` digits of the fraction, and where the segment crosses the
/// axis the value moves by up to `sin × |b - a|` per unit of fraction: an error of about
/// `1e-16 |r| / sin` m, `r` the way from the segment's start to the axis. At `1e-4` (an
/// angle of 0.57°) that is `1e-14 |r|`, a hundredth of the certifier's rounding
/// allowance; nearer parallel the golden-section search answers.
pub const CAPSULE_MIN_SIN2: f64 = 1e-4;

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
    /// The signed distance of a convex shape.
    fn convex(&self) -> bool {
        true
    }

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

    /// The distance between the two segments less the radius. `|P(s) - Q(t)|` over the
    /// unit square of the two fractions is convex, so its minimum is the lines' closest
    /// pair when that lies inside the square, and otherwise on an edge of it, where one
    /// end is fixed and the other segment's best point is a clamped projection. The
    /// candidates are the closest pair (clamped) and the four end projections; the field
    /// is evaluated at each and the least wins (every candidate is a real point, so the
    /// answer is never below the true minimum, and one of them is the minimiser).
    /// Segments closer to parallel than [`CAPSULE_MIN_SIN2`] are left to the search
    /// (`None`): there the closest pair is ill-conditioned. So is a non-finite answer
    /// (coordinates near overflow).
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let d1 = b - a;
        let d2 = self.b - self.a;
        let (l1, l2) = (d1.length_squared(), d2.length_squared());
        let mut candidates = [0.0, 1.0, 0.0, 0.0, 0.0];
        let mut count = 2;
        if l1 > 0.0 {
            candidates[count] = closest_fraction(a, b, self.a);
            candidates[count + 1] = closest_fraction(a, b, self.b);
            count += 2;
        }
        if l2 > 0.0 && l1 > 0.0 {
            let c = d1.dot(d2);
            let denom = l1 * l2 - c * c;
            // A NaN from an overflow declines too.
            if denom.is_nan() || denom <= CAPSULE_MIN_SIN2 * l1 * l2 {
                return None;
            }
            // From the axis point nearest `a`, not from the axis end: the rounding of the
            // solve grows with `|r|`, and this `r` is no longer than the way from `a` to
            // any axis point (where the segment crosses the axis, at most its length),
            // however long the axis.
            let r = a - (self.a + d2 * closest_fraction(self.a, self.b, a));
            let (e, f) = (d1.dot(r), d2.dot(r));
            // Stationary point of |r + s d1 - t d2|²: l1 s - c t = -e, c s - l2 t = -f.
            candidates[count] = ((c * f - l2 * e) / denom).clamp(0.0, 1.0);
            count += 1;
        }
        candidates[..count]
            .iter()
            .map(|&s| (self.distance(a.lerp(b, s)), s))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .filter(|&(v, s)| v.is_finite() && s.is_finite())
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
