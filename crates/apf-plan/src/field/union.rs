//! The union of several distance fields.

use glam::DVec3;

use super::{Aabb, DistanceField};
use crate::PlanError;

/// The union of several obstacles: the distance is the smallest member distance, the
/// gradient and core distance are the nearest member's.
///
/// Outside, the minimum of exact distances is the exact distance to the union; inside
/// overlapping members it is a lower bound of the depth, which is all the planners need.
pub struct Union {
    members: Vec<Box<dyn DistanceField>>,
}

impl Union {
    /// The union of `members` (at least one).
    ///
    /// # Errors
    /// [`PlanError::EmptyUnion`] when `members` is empty.
    pub fn new(members: Vec<Box<dyn DistanceField>>) -> Result<Self, PlanError> {
        if members.is_empty() {
            return Err(PlanError::EmptyUnion);
        }
        Ok(Self { members })
    }

    /// Number of members.
    #[must_use]
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Always false: a union has at least one member.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// The member nearest to `p` (m) and its distance, m.
    fn nearest(&self, p: DVec3) -> (&dyn DistanceField, f64) {
        let mut best: (&dyn DistanceField, f64) = (self.members[0].as_ref(), f64::INFINITY);
        for m in &self.members {
            let d = m.distance(p);
            if d < best.1 || best.1.is_nan() {
                best = (m.as_ref(), d);
            }
        }
        best
    }
}

impl std::fmt::Debug for Union {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Union")
            .field("members", &self.members.len())
            .finish()
    }
}

impl DistanceField for Union {
    fn distance(&self, p: DVec3) -> f64 {
        self.nearest(p).1
    }

    fn gradient(&self, p: DVec3) -> DVec3 {
        self.nearest(p).0.gradient(p)
    }

    fn core_distance(&self, p: DVec3) -> f64 {
        self.nearest(p).0.core_distance(p)
    }

    /// The largest member constant: the minimum of `L_i`-Lipschitz functions is
    /// `max L_i`-Lipschitz.
    fn lipschitz(&self) -> f64 {
        self.members
            .iter()
            .map(|m| m.lipschitz())
            .fold(0.0, f64::max)
    }

    /// The smallest of the members' exact minima (the union's distance is the smallest of
    /// theirs), the first member on a tie; `None` unless every member has one.
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        for m in &self.members {
            let (v, s) = m.exact_segment_minimum(a, b)?;
            if best.is_none_or(|(bv, _)| v < bv) {
                best = Some((v, s));
            }
        }
        best
    }

    /// The box of the members' boxes; `None` when any member is unbounded.
    fn bounds(&self) -> Option<Aabb> {
        let mut out: Option<Aabb> = None;
        for m in &self.members {
            let b = m.bounds()?;
            out = Some(out.map_or(b, |o| o.union(&b)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Sphere;

    #[test]
    fn nearest_member_wins() {
        let u = Union::new(vec![
            Box::new(Sphere::new(DVec3::ZERO, 1.0).unwrap()),
            Box::new(Sphere::new(DVec3::new(10.0, 0.0, 0.0), 2.0).unwrap()),
        ])
        .unwrap();
        let p = DVec3::new(7.0, 0.0, 0.0);
        assert!((u.distance(p) - 1.0).abs() < 1e-15);
        assert!((u.core_distance(p) - 3.0).abs() < 1e-15);
        assert!((u.gradient(p) - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-15);
        assert!(matches!(Union::new(Vec::new()), Err(PlanError::EmptyUnion)));
    }
}
