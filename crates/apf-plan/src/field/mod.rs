//! Signed distance fields: the only way the planners see obstacles.
//!
//! Every field works in the **world frame, in metres**: [`DistanceField::distance`] is the
//! signed Euclidean distance from a point to the obstacle's surface (negative inside). The
//! planners certify whole edges from samples with the field's Lipschitz constant
//! [`DistanceField::lipschitz`] (|distance(p) - distance(q)| <= L |p - q|): 1 for the exact
//! distances of every primitive here and for their [`Union`].
//!
//! A field may also say where it is: [`DistanceField::bounds`], a world-frame box holding
//! its obstacle, which lets an [`ObstacleSet`](crate::ObstacleSet) skip far obstacles
//! without evaluating them. Every bounded primitive gives its box; the [`Ground`] is
//! unbounded.

mod aabb;
mod capsule;
mod cuboid;
mod cylinder;
mod ground;
mod sphere;
mod union;

pub use aabb::Aabb;
pub use capsule::{CAPSULE_MIN_SIN2, Capsule};
pub use cuboid::Cuboid;
pub use cylinder::Cylinder;
pub use ground::Ground;
pub use sphere::Sphere;
pub use union::Union;

use glam::DVec3;

/// Step of the central finite differences of the default [`DistanceField::gradient`], m.
///
/// 1 um: the truncation error of a central difference of a smooth field is O(step^2)
/// (1e-12 m^-1 relative for curvatures of 1 m^-1), the rounding error about
/// 1e-16 / 1e-6 = 1e-10 for coordinates near 1 m.
pub const FD_STEP: f64 = 1e-6;

/// A signed distance field in the world frame, in metres.
///
/// Object safe: planners take `&dyn DistanceField`. Only [`distance`](Self::distance) is
/// required; primitives override [`gradient`](Self::gradient) with the analytic one and
/// [`bounds`](Self::bounds) with their box.
pub trait DistanceField {
    /// Signed distance from `p` (m, world frame) to the surface, m: positive outside,
    /// zero on the surface, negative inside.
    fn distance(&self, p: DVec3) -> f64;

    /// Gradient of [`distance`](Self::distance) at `p` (m, world frame), dimensionless; a
    /// unit vector wherever the field is an exact distance and differentiable.
    ///
    /// The default is a central finite difference with step [`FD_STEP`].
    fn gradient(&self, p: DVec3) -> DVec3 {
        let h = FD_STEP;
        let dx = DVec3::new(h, 0.0, 0.0);
        let dy = DVec3::new(0.0, h, 0.0);
        let dz = DVec3::new(0.0, 0.0, h);
        DVec3::new(
            self.distance(p + dx) - self.distance(p - dx),
            self.distance(p + dy) - self.distance(p - dy),
            self.distance(p + dz) - self.distance(p - dz),
        ) / (2.0 * h)
    }

    /// Distance from `p` (m, world frame) to the obstacle's *core*, m: the centre of a
    /// sphere, the axis of a cylinder, the segment of a capsule. It is the surface distance
    /// plus the core radius, and is what the paper calls "the distance to the obstacle's
    /// centre" in its printed repulsive force (docs/PAPER.md §5).
    ///
    /// The default (a shape without a round core, such as a box) is the surface distance
    /// itself: a core radius of zero. It is never less than [`distance`](Self::distance)
    /// (the core radius is not negative); an [`ObstacleSet`](crate::ObstacleSet) relies
    /// on that when it looks for obstacles whose core is within a distance.
    fn core_distance(&self, p: DVec3) -> f64 {
        self.distance(p)
    }

    /// A world-frame box (m) that bounds the field from below outside it:
    /// `distance(p) >= box distance from p` for every `p` outside the box (so the box
    /// contains the obstacle, the zero sublevel set). True for an exact signed distance
    /// whose box contains the obstacle; a conservative field that underestimates its
    /// distance must not return the obstacle's box (it may return `None`).
    ///
    /// `None` (the default) means unbounded or unknown: an
    /// [`ObstacleSet`](crate::ObstacleSet) then evaluates the field at every query (the
    /// [`Ground`] does this on purpose).
    fn bounds(&self) -> Option<Aabb> {
        None
    }

    /// A bound `L` on `|gradient|` in the world frame (dimensionless): `|distance(p) -
    /// distance(q)| <= L |p - q|` for all `p`, `q`. It is 1 for true signed distance
    /// fields (every primitive here and their [`Union`]); a field that changes faster
    /// (scaled, or a clearance of a moving body) must override it. The certifier
    /// ([`crate::certify`]) and the planners' edge checks use it; a value that is too
    /// small makes their bounds unsound.
    fn lipschitz(&self) -> f64 {
        1.0
    }

    /// Whether [`distance`](Self::distance) is a convex function of the point: true for
    /// the signed distance of a convex shape (every primitive here), false (the default)
    /// for a [`Union`] or any field not known to be. Searches along a segment may then
    /// bound its minimum by convexity ([`crate::certify::piece_lower_bound`]); a field
    /// that claims it wrongly makes those bounds unsound.
    fn convex(&self) -> bool {
        false
    }

    /// The exact minimum of [`distance`](Self::distance) along the segment `a`-`b` (m,
    /// world frame), where the shape has a closed form for it: `(minimum, fraction)`, the
    /// value (m) and where it is attained (fraction of the way from `a` to `b`, in
    /// [0, 1]). [`crate::certify::segment_minimum`] takes it instead of its golden-section
    /// search (62 evaluations of the field).
    ///
    /// `None` (the default) where no closed form applies: a shape may answer only part of
    /// the cases (the [`Cylinder`] answers segments beside its side, the [`Capsule`] those
    /// not near-parallel to its axis). An answer must be the true minimum up to rounding,
    /// or the certificate built on it is unsound.
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let _ = (a, b);
        None
    }
}

/// Fraction of the way from `a` to `b` (m) of the point of that segment closest to `p` (0
/// for a segment of zero length): the projection onto the line, clamped to [0, 1].
#[must_use]
pub fn closest_fraction(a: DVec3, b: DVec3, p: DVec3) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

impl<T: DistanceField + ?Sized> DistanceField for &T {
    fn distance(&self, p: DVec3) -> f64 {
        (**self).distance(p)
    }
    fn gradient(&self, p: DVec3) -> DVec3 {
        (**self).gradient(p)
    }
    fn core_distance(&self, p: DVec3) -> f64 {
        (**self).core_distance(p)
    }
    fn lipschitz(&self) -> f64 {
        (**self).lipschitz()
    }
    fn convex(&self) -> bool {
        (**self).convex()
    }
    fn bounds(&self) -> Option<Aabb> {
        (**self).bounds()
    }
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        (**self).exact_segment_minimum(a, b)
    }
}

impl<T: DistanceField + ?Sized> DistanceField for Box<T> {
    fn distance(&self, p: DVec3) -> f64 {
        (**self).distance(p)
    }
    fn gradient(&self, p: DVec3) -> DVec3 {
        (**self).gradient(p)
    }
    fn core_distance(&self, p: DVec3) -> f64 {
        (**self).core_distance(p)
    }
    fn lipschitz(&self) -> f64 {
        (**self).lipschitz()
    }
    fn convex(&self) -> bool {
        (**self).convex()
    }
    fn bounds(&self) -> Option<Aabb> {
        (**self).bounds()
    }
    fn exact_segment_minimum(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        (**self).exact_segment_minimum(a, b)
    }
}

/// Unit vector along `v`, or `fallback` when `v` is (numerically) zero: the direction used
/// on a primitive's singular set (a sphere's centre, a capsule's axis).
#[must_use]
pub(crate) fn unit_or(v: DVec3, fallback: DVec3) -> DVec3 {
    let n = v.length();
    if n > f64::MIN_POSITIVE * 1e10 && n.is_finite() {
        v / n
    } else {
        fallback
    }
}
