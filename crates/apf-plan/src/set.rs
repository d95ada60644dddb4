//! An index over many obstacles: nearest distance, obstacles within a distance, and the
//! minimum along a segment or capsule, with the same numbers as a linear scan.
//!
//! Beyond the paper (docs/PAPER.md §5 has a handful of obstacles, scanned one by one): a
//! field from a scan has thousands. [`ObstacleSet`] puts the box of every bounded obstacle
//! ([`DistanceField::bounds`]) in an R*-tree (`rstar`, bulk-loaded) and answers queries by
//! branch and bound on box distances: outside its box an obstacle's distance is at least
//! the distance to the box, so a box farther than the best value found so far cannot hold
//! a better one. Unbounded fields (the [`Ground`](crate::Ground)) are evaluated at every
//! query.
//!
//! **Exactness.** Every query returns exactly what the linear scan over the slice returns
//! (the same value, the same obstacle index; ties go to the lowest index): a box is skipped
//! only when its distance, less a rounding slack ([`PRUNE_SLACK`]), is *strictly* above the
//! best value, so a skipped obstacle can neither beat nor tie it.
//!
//! **NaN.** A field that returns NaN counts as `-inf` (nothing can be certified against it,
//! as in [`crate::certify`]): it is the nearest obstacle, its value is reported as NaN.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::DVec3;
use rstar::{AABB, RTree, RTreeNode, RTreeObject};

use crate::certify::{SegmentMinimum, segment_minimum};
use crate::field::{Aabb, DistanceField};
use crate::problem::sampled_minimum;

/// Relative slack (dimensionless) of the box lower bounds: an obstacle is skipped only when
/// its box distance `d` from the query region exceeds the best value by more than
/// `PRUNE_SLACK · (1 + scale + d)`, with `scale` the region's largest coordinate magnitude
/// (m). It covers the rounding of the fields' own distance formulas (about `1e-16` of the
/// coordinates), so that skipping never changes a result.
pub const PRUNE_SLACK: f64 = 1e-9;

/// Largest set that [`ObstacleSet`] scans linearly instead of building its tree: below
/// about a hundred obstacles one virtual call per obstacle is cheaper than the tree's
/// traversal (measured in `benches/benches/obstacle_index.rs`, docs/BENCHMARKS.md), and the
/// paper's scenes have one or two. The results are the same either way.
pub const LINEAR_SCAN_MAX: usize = 64;

/// Relative allowance (dimensionless) for a golden-section segment minimum in
/// [`ObstacleSet::polyline_minimum`]: [`segment_minimum`]'s certified bound of a field
/// without a closed form lies up to `L · 0.618^60 · length` (about `3e-13 L length`) below
/// the values it sampled, so a bound is lowered by `SEARCH_SLACK · L · length` before it
/// can rule a pair out. Steep fields (large `L`) need it; for `L = 1` it is below
/// [`PRUNE_SLACK`].
pub const SEARCH_SLACK: f64 = 1e-12;

/// One obstacle and its value, from an [`ObstacleSet`] query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Index of the obstacle in the set's slice (`obstacles[index]`).
    pub index: usize,
    /// Its signed distance (or the query's value), m; NaN when the field returned NaN.
    pub distance: f64,
}

/// The obstacle nearest to a segment or capsule, from [`ObstacleSet::segment_minimum`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentNearest {
    /// Index of the obstacle in the set's slice.
    pub index: usize,
    /// Its minimum along the segment, with the certified lower bound; since every other
    /// obstacle's lower bound is at least this one's, `minimum.lower_bound` bounds the
    /// whole set along the segment (closed forms, or convex fields, as for
    /// [`segment_minimum`]).
    pub minimum: SegmentMinimum,
}

/// The obstacle nearest to a polyline of capsules, from [`ObstacleSet::polyline_minimum`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolylineNearest {
    /// The piece: `points[piece]`-`points[piece + 1]`.
    pub piece: usize,
    /// Index of the obstacle in the set's slice.
    pub index: usize,
    /// Its minimum along that piece, the capsule's radius subtracted from both the
    /// minimum and its certified lower bound; `minimum.lower_bound` bounds every obstacle
    /// along every piece.
    pub minimum: SegmentMinimum,
}

/// A value as the queries rank it: NaN is `-inf`.
fn rank(d: f64) -> f64 {
    if d.is_nan() { f64::NEG_INFINITY } else { d }
}

/// True when `(d, i)` ranks before `(best_d, best_i)`: smaller value, then lower index.
fn better(d: f64, i: usize, best: Option<(f64, usize)>) -> bool {
    best.is_none_or(|(bd, bi)| match rank(d).total_cmp(&rank(bd)) {
        Ordering::Less => true,
        Ordering::Equal => i < bi,
        Ordering::Greater => false,
    })
}

/// One bounded obstacle in the tree.
struct Entry {
    index: usize,
    bounds: Aabb,
}

fn envelope(b: &Aabb) -> AABB<[f64; 3]> {
    AABB::from_corners(b.min.to_array(), b.max.to_array())
}

fn aabb(e: &AABB<[f64; 3]>) -> Aabb {
    Aabb::new(DVec3::from_array(e.lower()), DVec3::from_array(e.upper()))
}

impl RTreeObject for Entry {
    type Envelope = AABB<[f64; 3]>;
    fn envelope(&self) -> Self::Envelope {
        envelope(&self.bounds)
    }
}

/// A node of the tree waiting in the best-first queue, smallest bound first.
struct Queued<'t> {
    bound: f64,
    node: &'t RTreeNode<Entry>,
}

impl PartialEq for Queued<'_> {
    fn eq(&self, other: &Self) -> bool {
        self.bound.total_cmp(&other.bound) == Ordering::Equal
    }
}
impl Eq for Queued<'_> {}
impl PartialOrd for Queued<'_> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Queued<'_> {
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

/// A set of obstacles (borrowed distance fields) with a spatial index over their boxes.
///
/// Immutable once built; every query names obstacles by their index in the slice given to
/// [`ObstacleSet::new`].
pub struct ObstacleSet<'a> {
    fields: &'a [&'a dyn DistanceField],
    tree: RTree<Entry>,
    /// Evaluated at every query, ascending: the unbounded fields, or every field of a set
    /// of at most [`LINEAR_SCAN_MAX`].
    direct: Vec<usize>,
    /// The valid box of every field of `direct` (`None` for an unbounded one), in its order.
    direct_bounds: Vec<Option<Aabb>>,
    unbounded: Vec<usize>,
    lipschitz: f64,
}

impl std::fmt::Debug for ObstacleSet<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleSet")
            .field("obstacles", &self.fields.len())
            .field("indexed", &self.tree.size())
            .field("unbounded", &self.unbounded.len())
            .finish()
    }
}

impl<'a> ObstacleSet<'a> {
    /// Indexes `fields`: every field with a finite, non-empty box
    /// ([`DistanceField::bounds`]) goes in the R*-tree (bulk-loaded, `O(n log n)`); a field
    /// without one (`None`, an infinite corner, or a broken box with a NaN corner or
    /// `min > max`) is kept aside and evaluated at every query, which is always correct.
    /// A set of at most [`LINEAR_SCAN_MAX`] fields builds no tree and scans them all.
    #[must_use]
    pub fn new(fields: &'a [&'a dyn DistanceField]) -> Self {
        let mut entries = Vec::with_capacity(fields.len());
        let mut unbounded = Vec::new();
        for (index, f) in fields.iter().enumerate() {
            match f.bounds() {
                Some(b) if b.is_valid() => entries.push(Entry { index, bounds: b }),
                _ => unbounded.push(index),
            }
        }
        let lipschitz = fields.iter().map(|f| f.lipschitz()).fold(0.0, f64::max);
        let (tree, direct) = if fields.len() <= LINEAR_SCAN_MAX {
            (RTree::new(), (0..fields.len()).collect())
        } else {
            (RTree::bulk_load(entries), unbounded.clone())
        };
        let direct_bounds = direct
            .iter()
            .map(|&i| fields[i].bounds().filter(Aabb::is_valid))
            .collect();
        Self {
            fields,
            tree,
            direct,
            direct_bounds,
            unbounded,
            lipschitz,
        }
    }

    /// The fields, in their original order.
    #[must_use]
    pub fn fields(&self) -> &'a [&'a dyn DistanceField] {
        self.fields
    }

    /// Number of obstacles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.fields.len()
    }

    /// True without obstacles.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// The largest Lipschitz constant of the fields (0 without obstacles): that of their
    /// minimum.
    #[must_use]
    pub fn lipschitz(&self) -> f64 {
        self.lipschitz
    }

    /// Indices of the obstacles kept out of the tree (unbounded), ascending.
    #[must_use]
    pub fn unbounded(&self) -> &[usize] {
        &self.unbounded
    }

    /// A lower bound (m) of the distance of any field in box `b` from any point of
    /// `region`, rounding slack included (may be `-inf`-like small, never too large).
    fn lower_bound(region: &Aabb, b: &Aabb) -> f64 {
        let d = region.distance_to(b);
        if d > 0.0 {
            d - PRUNE_SLACK * (1.0 + region.magnitude() + d)
        } else {
            f64::NEG_INFINITY
        }
    }

    /// The obstacle with the smallest `value(i, field)`, ties to the lowest index; `None`
    /// without obstacles.
    ///
    /// `value` must be at least the field's smallest distance over `region` (m, world
    /// frame): for instance its distance at a point of the region, or its minimum over
    /// several points of it. Obstacles whose box is farther from `region` than the best
    /// value found are not evaluated. The result equals the linear scan's
    /// `min over i of value(i, obstacles[i])`.
    #[must_use]
    pub fn nearest_in(
        &self,
        region: &Aabb,
        value: &mut dyn FnMut(usize, &dyn DistanceField) -> f64,
    ) -> Option<Nearest> {
        let mut best: Option<(f64, usize)> = None;
        for &i in &self.direct {
            let d = value(i, self.fields[i]);
            if better(d, i, best) {
                best = Some((d, i));
            }
        }
        let mut queue = BinaryHeap::new();
        for node in self.tree.root().children() {
            let bound = Self::lower_bound(region, &aabb(&node.envelope()));
            queue.push(Queued { bound, node });
        }
        // Each node is pushed once: the loop runs at most as many times as the tree has nodes.
        while let Some(Queued { bound, node }) = queue.pop() {
            if best.is_some_and(|(bd, _)| bound > rank(bd)) {
                break;
            }
            match node {
                RTreeNode::Leaf(e) => {
                    let d = value(e.index, self.fields[e.index]);
                    if better(d, e.index, best) {
                        best = Some((d, e.index));
                    }
                }
                RTreeNode::Parent(p) => {
                    for child in p.children() {
                        let b = Self::lower_bound(region, &aabb(&child.envelope()));
                        if best.is_none_or(|(bd, _)| b <= rank(bd)) {
                            queue.push(Queued {
                                bound: b,
                                node: child,
                            });
                        }
                    }
                }
            }
        }
        best.map(|(distance, index)| Nearest { index, distance })
    }

    /// Indices (ascending) of every obstacle that may come within `radius` (m) of
    /// `region`: the unbounded ones and those whose box is within `radius` of it (rounding
    /// slack included). Every obstacle left out has a distance above `radius` everywhere
    /// in `region`.
    #[must_use]
    pub fn candidates(&self, region: &Aabb, radius: f64) -> Vec<usize> {
        let mut out = self.direct.clone();
        let mut stack: Vec<&RTreeNode<Entry>> = self.tree.root().children().iter().collect();
        // Each node is pushed once: bounded by the tree's node count.
        while let Some(node) = stack.pop() {
            if Self::lower_bound(region, &aabb(&node.envelope())) > radius {
                continue;
            }
            match node {
                RTreeNode::Leaf(e) => out.push(e.index),
                RTreeNode::Parent(p) => stack.extend(p.children()),
            }
        }
        out.sort_unstable();
        out
    }

    /// The nearest obstacle to `p` (m) and its signed distance, m; `None` without
    /// obstacles. Equals the linear scan (smallest distance, lowest index on a tie).
    #[must_use]
    pub fn nearest(&self, p: DVec3) -> Option<Nearest> {
        if self.tree.size() == 0 {
            // A small (or wholly unbounded) set: the plain scan, without the traversal.
            let mut best: Option<(f64, usize)> = None;
            for &i in &self.direct {
                let d = self.fields[i].distance(p);
                if better(d, i, best) {
                    best = Some((d, i));
                }
            }
            return best.map(|(distance, index)| Nearest { index, distance });
        }
        self.nearest_in(&Aabb::point(p), &mut |_, f| f.distance(p))
    }

    /// The smallest signed distance (m) from `p` (m) to any obstacle: `+inf` without
    /// obstacles, NaN when the nearest field returned NaN.
    #[must_use]
    pub fn distance(&self, p: DVec3) -> f64 {
        self.nearest(p).map_or(f64::INFINITY, |n| n.distance)
    }

    /// Every obstacle within `radius` (m) of `p` (m): signed distance `<= radius`, or NaN,
    /// ascending by index (what APF repulsion needs: the obstacles inside the influence
    /// distance).
    #[must_use]
    pub fn within(&self, p: DVec3, radius: f64) -> Vec<Nearest> {
        self.candidates(&Aabb::point(p), radius)
            .into_iter()
            .map(|index| Nearest {
                index,
                distance: self.fields[index].distance(p),
            })
            .filter(|n| rank(n.distance) <= radius)
            .collect()
    }

    /// The obstacle whose minimum along the segment `a`-`b` (m) has the smallest certified
    /// lower bound ([`segment_minimum`]: closed form, or golden section for convex fields),
    /// ties to the lowest index; `None` without obstacles. For whole-arm clearance: the
    /// nearest obstacle to a link. Obstacles whose box is farther from the segment's box
    /// than the best bound are not evaluated; the result equals the linear scan's.
    #[must_use]
    pub fn segment_minimum(&self, a: DVec3, b: DVec3) -> Option<SegmentNearest> {
        // The search keeps the best one's minimum beside its bound, so no lookup (and no
        // invariant to trust) is needed afterwards.
        let mut best: Option<(usize, SegmentMinimum)> = None;
        let mut value = |i: usize, f: &dyn DistanceField| {
            let m = segment_minimum(f, a, b);
            if better(m.lower_bound, i, best.map(|(j, b)| (b.lower_bound, j))) {
                best = Some((i, m));
            }
            m.lower_bound
        };
        let n = self.nearest_in(&Aabb::around_segment(a, b), &mut value)?;
        let (index, minimum) = best?;
        debug_assert_eq!(index, n.index, "the search and the running best agree");
        Some(SegmentNearest { index, minimum })
    }

    /// [`segment_minimum`](Self::segment_minimum) for a capsule of `radius` (m) around the
    /// segment `a`-`b`: the same obstacle, every distance reduced by `radius`.
    #[must_use]
    pub fn capsule_minimum(&self, a: DVec3, b: DVec3, radius: f64) -> Option<SegmentNearest> {
        self.segment_minimum(a, b).map(|mut n| {
            n.minimum.lower_bound -= radius;
            n.minimum.minimum -= radius;
            n
        })
    }

    /// The nearest obstacle to the polyline `points` (m) swept by a capsule of `radius`
    /// (m): over every piece and every obstacle, the smallest certified segment minimum
    /// ([`segment_minimum`]) less `radius`, ties to the first piece, then the lowest index.
    /// That is what [`capsule_minimum`](Self::capsule_minimum) of every piece gives, the
    /// first piece on a tie, and what the linear scan over pieces and obstacles gives. For
    /// whole-arm clearance: the arm's nearest obstacle and link. `None` with fewer than two
    /// points or without obstacles.
    ///
    /// Two phases. First the obstacles come up nearest box first (the tree's nodes under
    /// the whole polyline's box, opened under the pieces' own boxes; the fields outside the
    /// tree sorted by their boxes), and each piece whose box comes near enough gets a
    /// bound from the distances at its ends and middle
    /// ([`piece_lower_bound`](crate::certify::piece_lower_bound), by convexity only for a
    /// [convex](DistanceField::convex) field). A convex field's distances also bound the
    /// answer from above, and an obstacle or piece whose box is beyond that upper bound is
    /// passed over. Then the pairs are minimised exactly, smallest bound first, until a
    /// bound is beyond the best value. Every bound allows for rounding ([`PRUNE_SLACK`])
    /// and for a golden-section minimum's bracket ([`SEARCH_SLACK`]).
    #[must_use]
    pub fn polyline_minimum(&self, points: &[DVec3], radius: f64) -> Option<PolylineNearest> {
        if points.len() < 2 {
            return None;
        }
        let piece_box = |k: usize| Aabb::around_segment(points[k], points[k + 1]);
        let scale = points
            .iter()
            .map(|p| p.abs().max_element())
            .fold(0.0, f64::max);
        // At least the smallest value: the least distance (less `radius`) met at a point of
        // a convex field (whose certified minimum is at most any of its values; a search
        // along a non-convex field may miss a dip and answer above them).
        let mut upper = f64::INFINITY;
        // What a golden-section minimum may lie below a bound (certify: `L · 0.618^60 ·
        // length`), for the node bounds: the largest `L` over the longest piece.
        let longest = points
            .windows(2)
            .map(|w| (w[1] - w[0]).length())
            .fold(0.0, f64::max);
        let node_slack = SEARCH_SLACK * self.lipschitz * longest;
        // (bound, piece, obstacle) of every pair that can still win.
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        let mut at: Vec<Option<f64>> = vec![None; points.len()];
        let mut gather = |index: usize, bounds: Option<&Aabb>, upper: &mut f64| {
            let field = self.fields[index];
            let lipschitz = field.lipschitz();
            at.iter_mut().for_each(|d| *d = None);
            for (piece, w) in points.windows(2).enumerate() {
                let search = SEARCH_SLACK * lipschitz * (w[1] - w[0]).length();
                if let Some(b) = bounds
                    && Self::lower_bound(&piece_box(piece), b) - radius - search > *upper
                {
                    continue;
                }
                let mut end = |k: usize| *at[k].get_or_insert_with(|| field.distance(points[k]));
                let (f0, f1) = (end(piece), end(piece + 1));
                let fm = field.distance(w[0].lerp(w[1], 0.5));
                if field.convex() {
                    for f in [f0, fm, f1] {
                        if f - radius < *upper {
                            *upper = f - radius;
                        }
                    }
                }
                let lh = lipschitz * 0.5 * (w[1] - w[0]).length();
                let bound = crate::certify::piece_lower_bound([f0, fm, f1], lh, field.convex());
                let bound = bound - PRUNE_SLACK * (1.0 + scale + bound.abs()) - search;
                let bound = if bound.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    bound
                };
                pairs.push((bound - radius, piece, index));
            }
        };
        // A node waits under the bound of the whole polyline's box (one box distance); when
        // it comes up, the smallest bound over the pieces' boxes decides whether it opens.
        let whole = points[1..]
            .iter()
            .fold(Aabb::point(points[0]), |acc, &p| acc.union(&Aabb::point(p)));
        let coarse = |b: &Aabb| Self::lower_bound(&whole, b) - radius;
        let fine = |b: &Aabb| {
            (0..points.len() - 1)
                .map(|k| Self::lower_bound(&piece_box(k), b))
                .fold(f64::INFINITY, f64::min)
                - radius
        };
        // The fields outside the tree (all of a small set), nearest box first.
        if let ([i], [bounds]) = (self.direct.as_slice(), self.direct_bounds.as_slice()) {
            gather(*i, bounds.as_ref(), &mut upper);
        } else {
            let mut direct: Vec<(f64, usize, Option<&Aabb>)> = self
                .direct
                .iter()
                .zip(&self.direct_bounds)
                .map(|(&i, b)| (b.as_ref().map_or(f64::NEG_INFINITY, coarse), i, b.as_ref()))
                .collect();
            direct.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            for (b, i, bounds) in direct {
                if b - node_slack > upper {
                    break;
                }
                gather(i, bounds, &mut upper);
            }
        }
        let mut queue = BinaryHeap::new();
        for node in self.tree.root().children() {
            queue.push(Queued {
                bound: coarse(&aabb(&node.envelope())),
                node,
            });
        }
        // Each node is pushed once: the loop runs at most as many times as the tree has nodes.
        while let Some(Queued { bound: b, node }) = queue.pop() {
            if b - node_slack > upper {
                break;
            }
            match node {
                RTreeNode::Leaf(e) => gather(e.index, Some(&e.bounds), &mut upper),
                RTreeNode::Parent(p) => {
                    if fine(&aabb(&node.envelope())) - node_slack > upper {
                        continue;
                    }
                    for child in p.children() {
                        let cb = coarse(&aabb(&child.envelope()));
                        let ruled_out = cb - node_slack > upper;
                        if !ruled_out {
                            queue.push(Queued {
                                bound: cb,
                                node: child,
                            });
                        }
                    }
                }
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
        let mut best: Option<PolylineNearest> = None;
        for (bound, piece, index) in pairs {
            if best
                .as_ref()
                .is_some_and(|c| bound > rank(c.minimum.lower_bound))
            {
                break;
            }
            let mut m = segment_minimum(self.fields[index], points[piece], points[piece + 1]);
            m.lower_bound -= radius;
            m.minimum -= radius;
            let first = best.as_ref().is_none_or(|c| {
                match rank(m.lower_bound).total_cmp(&rank(c.minimum.lower_bound)) {
                    Ordering::Less => true,
                    Ordering::Equal => (piece, index) < (c.piece, c.index),
                    Ordering::Greater => false,
                }
            });
            if first {
                best = Some(PolylineNearest {
                    piece,
                    index,
                    minimum: m,
                });
            }
        }
        best
    }

    /// Smallest signed distance (m) from the polyline `path` (m) to any obstacle, sampled
    /// at the vertices and at most `resolution` (m) apart along every edge:
    /// [`min_clearance`](crate::min_clearance) over the set (equal to it for finite
    /// distances; a NaN here makes the result NaN-ranked `-inf`). Infinite without
    /// obstacles or points.
    #[must_use]
    pub fn min_clearance(&self, path: &[DVec3], resolution: f64) -> f64 {
        sampled_minimum(path, resolution, &mut |p| rank(self.distance(p)))
    }
}
