//! The ground: a horizontal half-space.

use glam::DVec3;

use super::DistanceField;
use crate::PlanError;
use crate::error::finite;

/// The solid half-space `z <= height` (world frame, m): the floor under the workspace.
///
/// Signed distance `z - height`, gradient `+z`, and no bounding box
/// ([`DistanceField::bounds`] is `None`), so an [`ObstacleSet`](crate::ObstacleSet) keeps
/// it out of its index and checks it directly at every query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    height: f64,
}

impl Ground {
    /// The ground surface at `height` (m).
    ///
    /// # Errors
    /// [`PlanError::NonFinite`] for a NaN or infinite height.
    pub fn new(height: f64) -> Result<Self, PlanError> {
        Ok(Self {
            height: finite("ground height", height)?,
        })
    }

    /// Height of the surface, m.
    #[must_use]
    pub fn height(&self) -> f64 {
        self.height
    }
}

impl DistanceField for Ground {
    /// The signed distance of a convex shape.
    fn convex(&self) -> bool {
        true
    }

    fn distance(&self, p: DVec3) -> f64 {
        p.z - self.height
    }

    /// `+z` everywhere.
    fn gradient(&self, _p: DVec3) -> DVec3 {
        DVec3::Z
    }

    /// At the lower end (the distance is linear along any segment); `a` on a tie.
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let (da, db) = (self.distance(a), self.distance(b));
        Some(if db < da { (db, 1.0) } else { (da, 0.0) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_non_finite_height() {
        assert!(matches!(
            Ground::new(f64::NAN),
            Err(PlanError::NonFinite {
                field: "ground height",
                ..
            })
        ));
    }

    #[test]
    fn distance_is_height_above_the_surface() {
        let g = Ground::new(0.25).unwrap();
        assert!((g.distance(DVec3::new(3.0, -7.0, 1.0)) - 0.75).abs() < 1e-15);
        assert!((g.distance(DVec3::new(0.0, 0.0, 0.0)) + 0.25).abs() < 1e-15);
        assert!(g.bounds().is_none());
        assert!((g.core_distance(DVec3::new(1.0, 2.0, 1.25)) - 1.0).abs() < 1e-15);
        assert_eq!(g.gradient(DVec3::new(5.0, 5.0, -5.0)), DVec3::Z);
    }
}
