//! An axis-aligned box.

use glam::DVec3;

use super::{Aabb, DistanceField};
use crate::PlanError;
use crate::error::{finite_point, positive};

/// A solid axis-aligned box, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cuboid {
    center: DVec3,
    half_extents: DVec3,
}

impl Cuboid {
    /// A box with centre `center` (m) and half side lengths `half_extents` (m, each > 0).
    ///
    /// # Errors
    /// [`PlanError::NonFinitePoint`] for NaN or infinite input, [`PlanError::NotPositive`]
    /// for a half extent <= 0.
    pub fn new(center: DVec3, half_extents: DVec3) -> Result<Self, PlanError> {
        finite_point("cuboid half_extents", half_extents)?;
        positive("cuboid half_extents.x", half_extents.x)?;
        positive("cuboid half_extents.y", half_extents.y)?;
        positive("cuboid half_extents.z", half_extents.z)?;
        Ok(Self {
            center: finite_point("cuboid center", center)?,
            half_extents,
        })
    }

    /// A box from its lower and upper corners (m, `min < max` on every axis).
    ///
    /// # Errors
    /// As [`Cuboid::new`].
    pub fn from_corners(min: DVec3, max: DVec3) -> Result<Self, PlanError> {
        Self::new(0.5 * (min + max), 0.5 * (max - min))
    }

    /// Centre, m.
    #[must_use]
    pub fn center(&self) -> DVec3 {
        self.center
    }

    /// Half side lengths, m.
    #[must_use]
    pub fn half_extents(&self) -> DVec3 {
        self.half_extents
    }
}

impl DistanceField for Cuboid {
    /// The signed distance of a convex shape.
    fn convex(&self) -> bool {
        true
    }

    fn distance(&self, p: DVec3) -> f64 {
        let q = (p - self.center).abs() - self.half_extents;
        q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
    }

    /// Analytic: outside, from the nearest surface point; inside, along the axis of the
    /// nearest face (the first such axis on a tie).
    fn gradient(&self, p: DVec3) -> DVec3 {
        let w = p - self.center;
        let sign = DVec3::new(
            if w.x < 0.0 { -1.0 } else { 1.0 },
            if w.y < 0.0 { -1.0 } else { 1.0 },
            if w.z < 0.0 { -1.0 } else { 1.0 },
        );
        let q = w.abs() - self.half_extents;
        let outside = q.max(DVec3::ZERO);
        let len = outside.length();
        if len > 0.0 {
            return sign * outside / len;
        }
        let m = q.max_element();
        let axis = if q.x >= m {
            DVec3::X
        } else if q.y >= m {
            DVec3::Y
        } else {
            DVec3::Z
        };
        sign * axis
    }

    /// `center ± half_extents`: the box itself.
    fn bounds(&self) -> Option<Aabb> {
        Some(Aabb::centered(self.center, self.half_extents))
    }

    /// The box's distance along `a + (b - a) t` is convex in `t`, and between the
    /// fractions where a coordinate crosses a face plane or the centre plane (at most nine)
    /// it has one formula: with `q_i(t) = |w_i(t)| - e_i` affine there, either some
    /// `q_i > 0` and it is `sqrt(Σ_{q_i > 0} q_i²)` (least at the vertex of that quadratic,
    /// clamped to the piece), or none is and it is `max_i q_i` (least at a piece end or
    /// where two of the lines cross). The field is evaluated at every such candidate and
    /// the least wins: each is a real point of the segment, and the minimiser is among
    /// them.
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let w0 = a - self.center;
        let dw = b - a;
        let e = self.half_extents;
        // The piece ends: 0, 1 and the crossings of the planes w_i = -e_i, 0, e_i.
        let mut cuts = [0.0f64; 11];
        cuts[1] = 1.0;
        let mut n = 2;
        for i in 0..3 {
            if dw[i] != 0.0 {
                for plane in [-e[i], 0.0, e[i]] {
                    let t = (plane - w0[i]) / dw[i];
                    if t > 0.0 && t < 1.0 {
                        cuts[n] = t;
                        n += 1;
                    }
                }
            }
        }
        let cuts = &mut cuts[..n];
        cuts.sort_by(f64::total_cmp);
        let mut best = (f64::INFINITY, 0.0);
        let mut consider = |t: f64| {
            let t = t.clamp(0.0, 1.0);
            let v = self.distance(a.lerp(b, t));
            if v < best.0 {
                best = (v, t);
            }
        };
        for &t in cuts.iter() {
            consider(t);
        }
        for piece in cuts.windows(2) {
            let (t0, t1) = (piece[0], piece[1]);
            if t1 <= t0 {
                continue;
            }
            // q_i(t) = alpha_i + beta_i t on this piece (the signs of w_i and q_i fixed).
            let mid = 0.5 * (t0 + t1);
            let mut alpha = [0.0; 3];
            let mut beta = [0.0; 3];
            let mut outside = [false; 3];
            for i in 0..3 {
                let sign = if w0[i] + dw[i] * mid < 0.0 { -1.0 } else { 1.0 };
                alpha[i] = sign * w0[i] - e[i];
                beta[i] = sign * dw[i];
                outside[i] = alpha[i] + beta[i] * mid > 0.0;
            }
            if outside.iter().any(|&o| o) {
                let (mut num, mut den) = (0.0, 0.0);
                for i in (0..3).filter(|&i| outside[i]) {
                    num += alpha[i] * beta[i];
                    den += beta[i] * beta[i];
                }
                if den > 0.0 {
                    consider((-num / den).clamp(t0, t1));
                }
            } else {
                for (i, k) in [(0, 1), (0, 2), (1, 2)] {
                    let slope = beta[i] - beta[k];
                    if slope != 0.0 {
                        let t = (alpha[k] - alpha[i]) / slope;
                        if t > t0 && t < t1 {
                            consider(t);
                        }
                    }
                }
            }
        }
        // A non-finite value or place (coordinates near overflow): the search answers.
        (best.0.is_finite() && best.1.is_finite()).then_some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_flat_box() {
        assert!(matches!(
            Cuboid::new(DVec3::ZERO, DVec3::new(1.0, 0.0, 1.0)),
            Err(PlanError::NotPositive {
                field: "cuboid half_extents.y",
                ..
            })
        ));
    }

    #[test]
    fn distances() {
        let b = Cuboid::from_corners(DVec3::ZERO, DVec3::ONE).unwrap();
        assert!((b.distance(DVec3::new(2.0, 0.5, 0.5)) - 1.0).abs() < 1e-15);
        assert!((b.distance(DVec3::new(0.5, 0.5, 0.5)) + 0.5).abs() < 1e-15);
        assert!((b.distance(DVec3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-15);
        assert!((b.core_distance(DVec3::new(2.0, 0.5, 0.5)) - 1.0).abs() < 1e-15);
    }
}
