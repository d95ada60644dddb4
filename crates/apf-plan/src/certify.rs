//! Clearance certification: lower bounds of a distance along a segment or over a parameter
//! interval that hold everywhere, not only at the samples.
//!
//! Two tools, used by the planners (every edge they keep) and by callers that verify
//! motions (the pipeline's trajectory check):
//!
//! - [`segment_minimum`]: the minimum of a field along a straight segment, with a certified
//!   lower bound: in closed form where the field has one
//!   ([`DistanceField::exact_segment_minimum`]), otherwise by golden-section search, which
//!   assumes the field is **convex along the segment** (true of the signed distance of a
//!   convex obstacle: sphere, cylinder, box, capsule; not of a [`Union`](crate::Union) of
//!   several, unless every member has a closed form).
//! - [`certify_interval`]: interval halving over a parameter interval `[ta, tb]` for any
//!   clearance function whose change is bounded by `lipschitz * travel(ta, tb)`, where
//!   `travel` is a caller-given bound on how far the point (or the whole arm) moves between
//!   `ta` and `tb`. [`certify_segment`] is its convenience for a point on a straight edge,
//!   the planners' case.
//!
//! The bound used between two samples `c_a`, `c_b` is the Lipschitz one: along a path of
//! length at most `T` the clearance stays above `(c_a + c_b - L T) / 2`. It needs the true
//! Lipschitz constant `L` of the field ([`DistanceField::lipschitz`]): exact distances have
//! `L = 1`, but a field that changes faster (a scaled or whole-arm clearance) must say so,
//! or the bound is unsound.
//!
//! A NaN clearance counts as `-inf`: a field that cannot be evaluated certifies nothing.

use glam::DVec3;

use crate::field::DistanceField;

/// Golden-section shrinkings of the bracket in [`segment_minimum`]: `0.618^60 ≈ 3e-13` of the
/// segment's length is left, so the bound is within `3e-13 · L · length` of the minimum.
pub const GOLDEN_ITERATIONS: u32 = 60;

/// Most sub-intervals [`certify_segment`] cuts an edge into, so that a huge edge or a tiny
/// resolution stays bounded.
pub const MAX_EDGE_SAMPLES: usize = 1 << 20;

/// Halvings of one sub-interval that [`certify_segment`] allows when its Lipschitz bound is
/// inconclusive (at most `2^12` extra samples per sub-interval).
pub const MAX_BISECTION_DEPTH: u32 = 12;

/// Largest `max_depth` that [`certify_interval`] honours; deeper requests are clamped, so
/// that one interval costs at most `2^MAX_DEPTH_CAP` probes.
pub const MAX_DEPTH_CAP: u32 = 24;

/// The minimum of a field along a segment, from [`segment_minimum`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentMinimum {
    /// Certified lower bound of the field along the whole segment, m: a closed-form minimum
    /// less [`EXACT_SLACK`] `· (1 + max(|a|, |b|))`, or the smallest value sampled minus
    /// `L · bracket · length` (convex fields only); `-inf` when a sample was NaN.
    pub lower_bound: f64,
    /// The closed-form minimum, or the smallest value sampled, m (NaN when a sample was
    /// NaN).
    pub minimum: f64,
    /// Where it is attained or was sampled: fraction of the way from `a` to `b`, in [0, 1].
    pub fraction: f64,
    /// Where it is attained or was sampled, m.
    pub point: DVec3,
}

impl SegmentMinimum {
    /// True when the whole segment is certified to keep `margin` (m): `lower_bound >= margin`.
    #[must_use]
    pub fn clear_of(&self, margin: f64) -> bool {
        self.lower_bound >= margin
    }
}

/// The minimum of `field` along the segment `a`-`b` (m), with a certified lower bound: in
/// closed form where the field has one (below), otherwise by golden-section search
/// ([`GOLDEN_ITERATIONS`] shrinkings).
///
/// Assumes `field` is convex along the segment (the signed distance of one convex
/// obstacle is): then the minimum lies in the final bracket, and since the field is
/// `L`-Lipschitz ([`DistanceField::lipschitz`]) it is at least the smallest sample minus
/// `L · bracket length`. For a non-convex field the result is only an upper estimate.
///
/// Where the field knows its minimum along the segment in closed form
/// ([`DistanceField::exact_segment_minimum`]: spheres, the ground, boxes, capsules off
/// parallel, cylinders beside their side, unions of those), that is the minimum, and the bound is it less
/// [`EXACT_SLACK`] times `1 + max(|a|, |b|)` for rounding; no search is made (a segment of
/// zero length is its point's value, by either way).
#[must_use]
pub fn segment_minimum(field: &dyn DistanceField, a: DVec3, b: DVec3) -> SegmentMinimum {
    // A point's minimum is its value, without allowance (the search's answer below).
    if a != b
        && let Some((minimum, fraction)) = field.exact_segment_minimum(a, b)
        && minimum.is_finite()
        && (0.0..=1.0).contains(&fraction)
    {
        return SegmentMinimum {
            lower_bound: minimum - EXACT_SLACK * (1.0 + a.length().max(b.length())),
            minimum,
            fraction,
            point: a.lerp(b, fraction),
        };
    }
    golden_segment_minimum(field, a, b)
}

/// Relative rounding allowance of a closed-form segment minimum in [`segment_minimum`]:
/// its bound is the minimum less `EXACT_SLACK · (1 + max(|a|, |b|))` m. A few operations on
/// coordinates of size `X` round by a few `1.1e-16 X`; 1e-12 is ten thousand times that, and
/// more than the golden-section search leaves (`3e-13 · L · length`).
pub const EXACT_SLACK: f64 = 1e-12;

/// A lower bound (m) of an `L`-Lipschitz field along a piece from its values `[f0, fm, f1]`
/// (m) at the start, the middle and the end, with `lh = L · half length` (m): on each half
/// the Lipschitz bound (`(f0 + fm - lh) / 2` on the first) and, for a `convex` field
/// ([`DistanceField::convex`]), the larger of it and the convexity bound (the chord through
/// the middle and the far end, extended: `min(fm, 2 fm - f1)` on the first); the smaller
/// over the halves. A NaN gives `-inf`. Cheaper than [`segment_minimum`] (three distances,
/// shared between pieces that meet), so a search over many pieces and fields minimises
/// only the pairs whose bound can still win.
#[must_use]
pub fn piece_lower_bound([f0, fm, f1]: [f64; 3], lh: f64, convex: bool) -> f64 {
    let (mut first, mut second) = (0.5 * (f0 + fm - lh), 0.5 * (fm + f1 - lh));
    if convex {
        first = first.max(fm.min(2.0 * fm - f1));
        second = second.max(fm.min(2.0 * fm - f0));
    }
    let b = first.min(second);
    if b.is_nan() || f0.is_nan() || fm.is_nan() || f1.is_nan() {
        f64::NEG_INFINITY
    } else {
        b
    }
}

/// [`segment_minimum`] by golden-section search alone.
fn golden_segment_minimum(field: &dyn DistanceField, a: DVec3, b: DVec3) -> SegmentMinimum {
    let len = (b - a).length();
    let mut best = (f64::INFINITY, 0.0);
    let mut nan = false;
    let mut f = |s: f64| {
        let d = field.distance(a.lerp(b, s));
        if d.is_nan() {
            nan = true;
        } else if d < best.0 {
            best = (d, s);
        }
        d
    };
    f(0.0);
    f(1.0);
    let mut bracket = 0.0;
    if len > 0.0 {
        let ratio = 0.5 * (5f64.sqrt() - 1.0);
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut x1 = hi - ratio * (hi - lo);
        let mut x2 = lo + ratio * (hi - lo);
        let (mut f1, mut f2) = (f(x1), f(x2));
        for _ in 0..GOLDEN_ITERATIONS {
            if f1 <= f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - ratio * (hi - lo);
                f1 = f(x1);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + ratio * (hi - lo);
                f2 = f(x2);
            }
        }
        bracket = hi - lo;
    }
    let (minimum, fraction) = if nan { (f64::NAN, best.1) } else { best };
    let lower_bound = if nan {
        f64::NEG_INFINITY
    } else {
        minimum - field.lipschitz() * bracket * len
    };
    SegmentMinimum {
        lower_bound,
        minimum,
        fraction,
        point: a.lerp(b, fraction),
    }
}

/// One channel's clearance at a sample, with what the caller wants to know about it (for
/// example which obstacle and which link).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading<T> {
    /// Clearance, m (NaN counts as `-inf`).
    pub clearance: f64,
    /// The caller's tag.
    pub tag: T,
}

/// The clearances of `N` channels (tool point, arm, ...) at one parameter value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<T, const N: usize> {
    /// Parameter value (time, fraction along an edge, ...).
    pub t: f64,
    /// One reading per channel.
    pub readings: [Reading<T>; N],
}

/// What [`certify_interval`] needs besides the samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalSpec<const N: usize> {
    /// Margin each channel must keep, m.
    pub margins: [f64; N],
    /// Lipschitz constant of the clearances with respect to the travel (1 for exact
    /// distances, [`DistanceField::lipschitz`] in general).
    pub lipschitz: f64,
    /// Most halvings of the interval (clamped to [`MAX_DEPTH_CAP`]).
    pub max_depth: u32,
    /// Stop at the first sub-interval whose bound stays below a channel's margin (at the
    /// depth limit, or where the bound is conclusive): the interval is then not clear
    /// whatever the rest holds, so a yes-or-no check (a planner's edge) needs no more, and
    /// each result covers only the part examined up to there. False: every sub-interval
    /// is examined, for a bound over the whole interval (what a verification reports).
    pub stop_at_failure: bool,
}

/// One channel's result of [`certify_interval`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate<T> {
    /// Certified lower bound of the clearance over the whole interval, m.
    pub lower_bound: f64,
    /// Smallest clearance sampled, m.
    pub minimum: f64,
    /// Parameter value of that sample.
    pub at: f64,
    /// The caller's tag of that sample.
    pub tag: T,
    /// True when `lower_bound >= margin`.
    pub clear: bool,
}

/// A clearance with NaN replaced by `-inf` (nothing certified).
fn sane(c: f64) -> f64 {
    if c.is_nan() { f64::NEG_INFINITY } else { c }
}

/// Certifies every channel over the parameter interval between samples `a` and `b`.
///
/// Between two samples the clearance is at least `(c_a + c_b - L · travel(t_a, t_b)) / 2`,
/// where `travel(t_a, t_b)` (m) bounds how far the point or body moves between the two
/// parameter values and `L` is [`IntervalSpec::lipschitz`]. Where that bound is below a
/// channel's margin while both samples are above it (inconclusive), the interval is halved:
/// `probe(t)` gives the sample at the midpoint `t` (its [`Sample::t`] should be `t`). At most [`IntervalSpec::max_depth`]
/// halvings; at the limit, or when `probe` returns `None`, the bound stands as it is (it
/// is sound, only not conclusive). Each channel's result is the smallest bound and the
/// smallest sample (the first in parameter order among equal ones, the earlier end of a
/// tie) over the sub-intervals (those up to the first failing one with
/// [`IntervalSpec::stop_at_failure`]: a clearance exactly on the margin then costs
/// `max_depth` probes, not `2^max_depth - 1`).
///
/// # Errors
/// The first error `probe` returns.
pub fn certify_interval<T: Copy, E, const N: usize>(
    a: &Sample<T, N>,
    b: &Sample<T, N>,
    spec: &IntervalSpec<N>,
    travel: &mut dyn FnMut(f64, f64) -> f64,
    probe: &mut dyn FnMut(f64) -> Result<Option<Sample<T, N>>, E>,
) -> Result<[Certificate<T>; N], E> {
    let mut out: [Option<Certificate<T>>; N] = [None; N];
    let depth = spec.max_depth.min(MAX_DEPTH_CAP);
    halve(a, b, spec, depth, travel, probe, &mut out)?;
    Ok(out.map(|c| c.expect("every channel is recorded at least once")))
}

/// Halves `a`-`b` into `out`; `Ok(false)` when [`IntervalSpec::stop_at_failure`] ends the
/// examination (a channel's bound is below its margin).
fn halve<T: Copy, E, const N: usize>(
    a: &Sample<T, N>,
    b: &Sample<T, N>,
    spec: &IntervalSpec<N>,
    depth_left: u32,
    travel: &mut dyn FnMut(f64, f64) -> f64,
    probe: &mut dyn FnMut(f64) -> Result<Option<Sample<T, N>>, E>,
    out: &mut [Option<Certificate<T>>; N],
) -> Result<bool, E> {
    let reach = spec.lipschitz * travel(a.t, b.t);
    let bounds: [f64; N] = std::array::from_fn(|k| {
        0.5 * (sane(a.readings[k].clearance) + sane(b.readings[k].clearance) - reach)
    });
    let inconclusive = (0..N).any(|k| {
        let m = spec.margins[k];
        bounds[k] < m && sane(a.readings[k].clearance).min(sane(b.readings[k].clearance)) >= m
    });
    if inconclusive && depth_left > 0 {
        let t = 0.5 * (a.t + b.t);
        if let Some(m) = probe(t)? {
            if !halve(a, &m, spec, depth_left - 1, travel, probe, out)? {
                return Ok(false);
            }
            return halve(&m, b, spec, depth_left - 1, travel, probe, out);
        }
    }
    for k in 0..N {
        let (ca, cb) = (sane(a.readings[k].clearance), sane(b.readings[k].clearance));
        let (closer, c) = if ca <= cb { (a, ca) } else { (b, cb) };
        let bound = sane(bounds[k]).min(c);
        let slot = out[k].get_or_insert(Certificate {
            lower_bound: bound,
            minimum: c,
            at: closer.t,
            tag: closer.readings[k].tag,
            clear: true,
        });
        if c < slot.minimum {
            slot.minimum = c;
            slot.at = closer.t;
            slot.tag = closer.readings[k].tag;
        }
        slot.lower_bound = slot.lower_bound.min(bound);
        slot.clear = slot.lower_bound >= spec.margins[k];
    }
    Ok(!spec.stop_at_failure || out.iter().flatten().all(|c| c.clear))
}

/// The certificate of a point moving along a straight edge, from [`certify_segment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentCertificate {
    /// True when the whole edge is certified to keep the margin.
    pub clear: bool,
    /// Certified lower bound of the distance over the part of the edge examined, m (the
    /// whole edge when `clear`; up to the first failing piece otherwise).
    pub lower_bound: f64,
    /// Smallest distance sampled on the part examined, m.
    pub minimum: f64,
    /// Where it was sampled, m.
    pub point: DVec3,
}

/// Certifies that the edge `a`-`b` (m) keeps `distance(p) >= margin` everywhere, for a
/// `distance` that is `lipschitz`-Lipschitz in space.
///
/// The edge is cut into sub-intervals at most `resolution` (m) long (at most
/// [`MAX_EDGE_SAMPLES`]), each certified by [`certify_interval`] with at most
/// [`MAX_BISECTION_DEPTH`] halvings; the travel over a fraction `s` of the edge is
/// `s · |b - a|`. Stops at the first sub-interval that is not certified, and within it at
/// its first failing piece ([`IntervalSpec::stop_at_failure`]): a failing edge costs no
/// more probes than it takes to find where it fails.
#[must_use]
pub fn certify_segment(
    distance: &mut dyn FnMut(DVec3) -> f64,
    a: DVec3,
    b: DVec3,
    margin: f64,
    resolution: f64,
    lipschitz: f64,
) -> SegmentCertificate {
    let len = (b - a).length();
    let n = edge_samples(a, b, resolution);
    let spec = IntervalSpec {
        margins: [margin],
        lipschitz,
        max_depth: MAX_BISECTION_DEPTH,
        stop_at_failure: true,
    };
    let mut travel = |ta: f64, tb: f64| (tb - ta).abs() * len;
    let mut read = |t: f64| Sample {
        t,
        readings: [Reading {
            clearance: distance(a.lerp(b, t)),
            tag: (),
        }],
    };
    let mut out = SegmentCertificate {
        clear: true,
        lower_bound: f64::INFINITY,
        minimum: f64::INFINITY,
        point: a,
    };
    let mut prev = read(0.0);
    for k in 1..=n {
        let next = read(k as f64 / n as f64);
        let mut probe = |t: f64| Ok::<_, std::convert::Infallible>(Some(read(t)));
        let Ok([c]) = certify_interval(&prev, &next, &spec, &mut travel, &mut probe);
        if k == 1 || c.minimum < out.minimum {
            out.minimum = c.minimum;
            out.point = a.lerp(b, c.at);
        }
        out.lower_bound = out.lower_bound.min(c.lower_bound);
        if !c.clear {
            out.clear = false;
            return out;
        }
        prev = next;
    }
    out
}

/// Number of sub-intervals of the edge `a`-`b` no longer than `resolution` (>= 1, at most
/// [`MAX_EDGE_SAMPLES`]).
#[must_use]
pub fn edge_samples(a: DVec3, b: DVec3, resolution: f64) -> usize {
    let len = (b - a).length();
    let n = (len / resolution).ceil();
    if n.is_finite() && n >= 1.0 {
        (n as usize).min(MAX_EDGE_SAMPLES)
    } else {
        1
    }
}
