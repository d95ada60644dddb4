//! `quintic::optimal` on dense paths (the knot reduction) and on seeds that do not clear the
//! margin (the feasibility restoration), against a disc obstacle in joint space certified
//! here rigorously by dense samples and the clearance's Lipschitz bound.

use quintic::{Limits, OptimalOptions, QuinticError, SeedKind, Spline, SplineOptions, smooth};

mod disc;
use disc::{DISC, MARGIN, certified_clear};

/// Velocity limit of both joints (rad/s).
const VMAX: f64 = 2.0;

fn limits() -> Vec<Limits> {
    (0..2).map(|_| Limits::new(VMAX, 1.0).unwrap()).collect()
}

fn options() -> OptimalOptions {
    OptimalOptions {
        clearance_margin: MARGIN,
        ..OptimalOptions::default()
    }
}

/// `count` points along the polyline `corners`, equally spaced in its length (the corners'
/// neighbourhood is cut by the spacing), first and last corner included.
fn densified(corners: &[[f64; 2]], count: usize) -> Vec<Vec<f64>> {
    let lengths: Vec<f64> = corners
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .collect();
    let total: f64 = lengths.iter().sum();
    (0..count)
        .map(|k| {
            let mut s = total * k as f64 / (count - 1) as f64;
            let mut i = 0;
            while i + 1 < lengths.len() && s > lengths[i] {
                s -= lengths[i];
                i += 1;
            }
            let f = (s / lengths[i]).clamp(0.0, 1.0);
            let (a, b) = (corners[i], corners[i + 1]);
            vec![a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
        })
        .collect()
}

/// A dense path (40 waypoints, more interior ones than `max_knots`) around the disc: the
/// seeds go through a reduced set, the result is certified, has fewer knots than the path
/// has waypoints, and is never slower than `smooth` through the whole path.
#[test]
fn a_dense_path_is_reduced_and_optimal_stays_no_slower_than_smooth() {
    let points = densified(&[[0.0, 0.0], [0.3, 0.35], [0.7, 0.35], [1.0, 0.0]], 40);
    assert!(points.len() > OptimalOptions::default().max_knots + 2);
    let lim = limits();
    let mut certify = |s: &Spline| certified_clear(s, &DISC, VMAX);
    let s = quintic::optimal(&points, &lim, &DISC, &[], &options(), &mut certify).unwrap();
    assert!(certified_clear(&s, &DISC, VMAX));
    assert!(s.report().limit_ratio <= 1.0);
    // Without the reduction every seed has a knot per waypoint, and the programme (knot
    // insertion stops at `max_knots`) keeps them all.
    assert!(
        s.waypoints().len() < points.len(),
        "{} knots for {} waypoints",
        s.waypoints().len(),
        points.len()
    );
    assert_eq!(s.waypoints()[0], points[0]);
    assert_eq!(s.waypoints().last(), points.last());
    let fixed = smooth(&points, &lim, &SplineOptions::default()).unwrap();
    assert!(
        s.total_duration() <= fixed.total_duration(),
        "optimal {} s vs smooth {} s",
        s.total_duration(),
        fixed.total_duration()
    );
    eprintln!(
        "dense path: optimal {:.4} s with {} knots, smooth {:.4} s through {} waypoints, {:?}",
        s.total_duration(),
        s.waypoints().len(),
        fixed.total_duration(),
        points.len(),
        s.report()
    );
}

/// A dense path that wiggles by 0.1 mrad along a straight line clear of the disc: the
/// reduction keeps only its ends (one chord clears), and the result is still optimised with
/// interior knots (the single rest-to-rest piece is about 20 % slower than bang-bang, and
/// `smooth` through the 30 waypoints about 5 %), never slower than `smooth`.
#[test]
fn a_path_reduced_to_its_ends_is_still_optimised_and_no_slower_than_smooth() {
    let points: Vec<Vec<f64>> = (0..30)
        .map(|k| {
            let x = f64::from(k) / 29.0;
            vec![x, 0.5 + 1e-4 * (f64::from(k) * 1.7).sin()]
        })
        .collect();
    let lim = limits();
    let mut certify = |s: &Spline| certified_clear(s, &DISC, VMAX);
    let s = quintic::optimal(&points, &lim, &DISC, &[], &options(), &mut certify).unwrap();
    assert!(certified_clear(&s, &DISC, VMAX));
    assert_ne!(s.report().stop, quintic::StopReason::SinglePiece);
    assert!(s.waypoints().len() > 2, "{} knots", s.waypoints().len());
    let fixed = smooth(&points, &lim, &SplineOptions::default()).unwrap();
    assert!(
        s.total_duration() <= fixed.total_duration(),
        "optimal {} s vs smooth {} s",
        s.total_duration(),
        fixed.total_duration()
    );
    // Never faster than physics: joint 0 moves 1 rad at 1 rad/s², bang-bang 2 s.
    assert!(s.total_duration() >= 2.0, "{}", s.total_duration());
    eprintln!(
        "reduced to its ends: optimal {:.4} s with {} knots, smooth {:.4} s, {:?}",
        s.total_duration(),
        s.waypoints().len(),
        fixed.total_duration(),
        s.report()
    );
}

/// A path whose middle waypoint lies 10 mrad inside the disc (every motion through the
/// waypoints passes there), from a start and a goal whose straight line runs through the
/// disc's centre (the bent line has no side to push to): no seed clears the margin. The
/// restoration pushes the knots out; without it (`restore_depth = 0`: only seeds that clear
/// the margin already) there is no seed.
#[test]
fn a_seed_inside_the_margin_is_restored_and_certified() {
    let points = vec![
        vec![0.0, 0.0],
        vec![0.3, 0.3],
        vec![0.5, DISC.radius - 1e-2],
        vec![0.7, 0.3],
        vec![1.0, 0.0],
    ];
    let lim = limits();
    let mut certify = |s: &Spline| certified_clear(s, &DISC, VMAX);
    let without = OptimalOptions {
        restore_depth: 0.0,
        ..options()
    };
    let err = quintic::optimal(&points, &lim, &DISC, &[], &without, &mut certify)
        .map(|s| (s.total_duration(), *s.report()));
    assert!(
        matches!(err, Err(QuinticError::SeedInfeasible { .. })),
        "{err:?}"
    );
    let s = quintic::optimal(&points, &lim, &DISC, &[], &options(), &mut certify).unwrap();
    assert_eq!(s.report().seed, SeedKind::Restored);
    assert!(certified_clear(&s, &DISC, VMAX));
    assert!(s.report().limit_ratio <= 1.0);
    // Never faster than physics: joint 0 moves 1 rad at 1 rad/s², bang-bang 2 s.
    assert!(s.total_duration() >= 2.0, "{}", s.total_duration());
    eprintln!("restored: {:.4} s, {:?}", s.total_duration(), s.report());
}

/// `quintic::optimal` refuses `options` with [`QuinticError::InvalidOption`] on `field`.
fn assert_invalid(options: &OptimalOptions, field: &str) {
    let mut yes = |_: &Spline| true;
    let points = vec![vec![0.0, 0.0], vec![1.0, 0.5]];
    let err = quintic::optimal(&points, &limits(), &DISC, &[], options, &mut yes).unwrap_err();
    assert!(
        matches!(err, QuinticError::InvalidOption { field: f, .. } if f == field),
        "{field}: {err:?}"
    );
}

#[test]
fn a_negative_or_nan_restore_depth_is_a_typed_error() {
    for depth in [-1.0, f64::NAN] {
        let options = OptimalOptions {
            restore_depth: depth,
            ..OptimalOptions::default()
        };
        assert_invalid(&options, "restore_depth");
    }
}

#[test]
fn a_stage_trust_radius_outside_its_range_is_a_typed_error() {
    let initial = OptimalOptions::default().spline.initial_trust_radius;
    for radius in [-1e-3, initial, 2.0 * initial, f64::NAN, f64::INFINITY] {
        let options = OptimalOptions {
            stage_trust_radius: radius,
            ..OptimalOptions::default()
        };
        assert_invalid(&options, "stage_trust_radius");
    }
}
