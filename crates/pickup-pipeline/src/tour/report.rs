//! The reports of a tour: `report.json`, the joined `trajectory.csv` (with a `leg` column),
//! the top view `tour.svg`, `report.html` (the joined trajectory animated), and the text.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{Node, TourOutcome};
use crate::plot::{Glyph, PALETTE, Panel, Series, Shape, render};
use crate::report::{JsonMotionFallback, JsonUnits, JsonVerification, ReportError};

/// Every file `pickup tour --out` writes (all or nothing, [`crate::output::write_set`]).
pub const TOUR_FILES: &[&str] = &["report.json", "trajectory.csv", "tour.svg", "report.html"];

/// A place's name in reports: `home`, `basket`, `ball 3` (the file's `balls[3]`).
#[must_use]
pub fn node_name(n: Node) -> String {
    n.to_string()
}

/// One leg in `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct JsonLeg {
    /// Where it starts.
    pub from: String,
    /// Where it ends.
    pub to: String,
    /// Trip (0-based) it belongs to; the last leg (basket to home) belongs to none.
    pub trip: Option<usize>,
    /// Duration of its motion (s); 0 when both ends are one place.
    pub time: f64,
    /// Path points of its motion.
    pub path_points: usize,
    /// Planned with the whole arm's fields.
    pub whole_arm: bool,
    /// The verified time reverse of the leg planned the other way (docs/TOUR.md).
    pub reversed: bool,
    /// Largest horizontal distance of the tool from the vertical line during the lift-off
    /// and the descent (length unit, [`super::vertical_deviation`]).
    pub vertical_deviation: f64,
    /// The motion that ran (the scenario's `timing.motion` unless `motion_fallback` says
    /// otherwise; null without motion).
    pub motion: Option<String>,
    /// Where the scenario's motion did not run on this leg: the motion it asked for and
    /// why; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion_fallback: Option<JsonMotionFallback>,
    /// Its own verification (null without motion).
    pub verification: Option<JsonVerification>,
}

/// A skipped ball in `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct JsonSkipped {
    /// Index in the file (`balls[i]`).
    pub ball: usize,
    /// Position (length unit).
    pub position: [f64; 3],
    /// Why.
    pub reason: String,
}

/// The nearest-neighbour comparison in `report.json`.
#[derive(Debug, Clone, Serialize)]
pub struct JsonNearest {
    /// Its trips (file ball indices).
    pub trips: Vec<Vec<usize>>,
    /// Its total time (s) on the real leg times.
    pub total_time: f64,
    /// Time the chosen order saves against it (s).
    pub saving: f64,
    /// The same in percent of the nearest-neighbour total.
    pub saving_percent: f64,
}

/// `report.json` of a tour.
#[derive(Debug, Clone, Serialize)]
pub struct JsonTour {
    /// Scenario name.
    pub scenario: String,
    /// Description.
    pub description: String,
    /// `verified` or `verification-failed` (the joined trajectory).
    pub status: String,
    /// Units of lengths and angles.
    pub units: JsonUnits,
    /// `optimal` or `nearest`.
    pub order: String,
    /// Balls the tool holds.
    pub capacity: usize,
    /// Dwell per pick and per release (s).
    pub dwell: f64,
    /// Approach height (length unit).
    pub approach_height: f64,
    /// The scenario's timing motion (each leg's `motion` names the one that ran).
    pub motion: String,
    /// The order: one list of file ball indices per trip.
    pub trips: Vec<Vec<usize>>,
    /// The visit order of the places, home to home.
    pub order_of_places: Vec<String>,
    /// Every leg, in order.
    pub legs: Vec<JsonLeg>,
    /// Balls left out, with why.
    pub skipped: Vec<JsonSkipped>,
    /// Total time (s): legs plus dwells.
    pub total_time: f64,
    /// Time in motion (s).
    pub motion_time: f64,
    /// Time dwelling (s).
    pub dwell_time: f64,
    /// The nearest-neighbour order on the real leg times (null when it has no feasible tour).
    pub nearest: Option<JsonNearest>,
    /// Lazy-evaluation rounds.
    pub rounds: usize,
    /// Whether the last round's tour used planned legs only (optimal for the real times with
    /// the exact solver).
    pub converged: bool,
    /// Legs planned for real.
    pub legs_planned: usize,
    /// Legs run as the verified time reverse of the other direction's plan.
    pub legs_reversed: usize,
    /// Legs the ordering could use.
    pub pairs: usize,
    /// `time-limit` when the wall-clock safety net (`planner.time_limit`) stopped a planner
    /// run of a leg planned, so that the tour depends on the machine's speed
    /// ([`crate::display::TIME_LIMIT_STOP`]); absent otherwise (same file, same tour).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// Verification of the joined trajectory (every sample, the whole arm).
    pub verification: JsonVerification,
}

/// The trip of every leg (`None` for the final basket-to-home leg).
fn trips_of_legs(o: &TourOutcome) -> Vec<Option<usize>> {
    let mut trip = 0;
    o.legs
        .iter()
        .map(|l| {
            if l.to == Node::Home {
                return None;
            }
            let t = trip;
            if l.to == Node::Basket {
                trip += 1;
            }
            Some(t)
        })
        .collect()
}

/// `report.json`'s data.
#[must_use]
pub fn json(o: &TourOutcome) -> JsonTour {
    let s = &o.scenario;
    let spec = s.tour.as_ref();
    let joined = crate::report::json(&o.joined.outcome);
    let motion_time: f64 = o.legs.iter().map(super::Leg::duration).sum();
    let total = o.joined.outcome.trajectory.total_duration();
    let k = 1.0 / s.units.length.metres();
    let mut places = vec![node_name(Node::Home)];
    places.extend(o.legs.iter().map(|l| node_name(l.to)));
    JsonTour {
        scenario: s.name.clone(),
        description: s.description.clone(),
        status: joined.status.clone(),
        units: joined.units.clone(),
        order: match o.order {
            super::Order::Nearest => "nearest".into(),
            super::Order::Optimal => "optimal".into(),
        },
        capacity: spec.map_or(1, |t| t.capacity),
        dwell: spec.map_or(0.0, |t| t.dwell),
        approach_height: spec.map_or(0.0, |t| t.approach_height * k),
        motion: s.timing.motion.name().into(),
        trips: o.tour.trips.clone(),
        order_of_places: places,
        legs: o
            .legs
            .iter()
            .zip(trips_of_legs(o))
            .map(|(l, trip)| {
                let own = l.outcome.as_ref().map(|x| crate::report::json(x));
                JsonLeg {
                    from: node_name(l.from),
                    to: node_name(l.to),
                    trip,
                    time: l.duration(),
                    path_points: l.outcome.as_ref().map_or(0, |x| x.path.len()),
                    whole_arm: l.outcome.as_ref().is_some_and(|x| x.whole_arm),
                    reversed: l.reversed,
                    vertical_deviation: l
                        .outcome
                        .as_ref()
                        .map_or(0.0, |x| super::vertical_deviation(x) * k),
                    motion: own.as_ref().map(|j| j.motion.clone()),
                    motion_fallback: own.as_ref().and_then(|j| j.motion_fallback.clone()),
                    verification: own.map(|j| j.verification),
                }
            })
            .collect(),
        skipped: o
            .skipped
            .iter()
            .map(|b| JsonSkipped {
                ball: b.ball,
                position: (b.position * k).to_array(),
                reason: b.reason.clone(),
            })
            .collect(),
        total_time: total,
        motion_time,
        dwell_time: total - motion_time,
        nearest: o.nearest.as_ref().map(|n| JsonNearest {
            trips: n.trips.clone(),
            total_time: n.total,
            saving: n.total - o.tour.total,
            saving_percent: if n.total > 0.0 {
                100.0 * (n.total - o.tour.total) / n.total
            } else {
                0.0
            },
        }),
        rounds: o.rounds,
        converged: o.converged,
        legs_planned: o.legs_planned,
        legs_reversed: o.legs_reversed,
        pairs: o.pairs,
        stop_reason: o
            .time_limited
            .then(|| crate::display::TIME_LIMIT_STOP_KEY.to_string()),
        verification: joined.verification,
    }
}

/// The text `pickup tour` prints.
#[must_use]
pub fn text(o: &TourOutcome) -> String {
    let j = json(o);
    let mut t = String::new();
    let _ = writeln!(t, "{} — {}", j.scenario, j.description);
    let _ = writeln!(
        t,
        "order {} (capacity {}, dwell {} s, {} motion): {} trip(s), {} ball(s), {} skipped",
        j.order,
        j.capacity,
        j.dwell,
        j.motion,
        j.trips.len(),
        j.trips.iter().map(Vec::len).sum::<usize>(),
        j.skipped.len()
    );
    for (k, trip) in j.trips.iter().enumerate() {
        let balls: Vec<String> = trip.iter().map(|b| format!("ball {b}")).collect();
        let _ = writeln!(t, "  trip {}: {} -> basket", k + 1, balls.join(" -> "));
    }
    let lu = &j.units.length;
    let _ = writeln!(
        t,
        "{:<4} {:<10} {:<10} {:>9} {:>18}  motion",
        "leg",
        "from",
        "to",
        "time (s)",
        format!("off vertical {lu}")
    );
    for (i, l) in j.legs.iter().enumerate() {
        let _ = writeln!(
            t,
            "{:<4} {:<10} {:<10} {:>9.3} {:>18.3}  {}",
            i,
            l.from,
            l.to,
            l.time,
            l.vertical_deviation,
            l.motion.as_deref().unwrap_or("-")
        );
    }
    // Each reason once, with the legs it applies to (one cause often makes many legs fall
    // back the same way).
    let mut reasons: Vec<(&str, Vec<String>)> = Vec::new();
    for (i, l) in j.legs.iter().enumerate() {
        let Some(f) = &l.motion_fallback else {
            continue;
        };
        match reasons.iter_mut().find(|(r, _)| *r == f.reason) {
            Some((_, legs)) => legs.push(i.to_string()),
            None => reasons.push((&f.reason, vec![i.to_string()])),
        }
    }
    for (reason, legs) in reasons {
        let _ = writeln!(t, "leg(s) {}: {reason}", legs.join(", "));
    }
    let _ = writeln!(
        t,
        "total {:.3} s ({:.3} s moving, {:.3} s dwelling); {} of {} legs planned ({} more \
         reversed) in {} round(s){}",
        j.total_time,
        j.motion_time,
        j.dwell_time,
        j.legs_planned,
        j.pairs,
        j.legs_reversed,
        j.rounds,
        if j.converged {
            ""
        } else {
            " (not converged: the last round's tour)"
        }
    );
    if j.stop_reason.is_some() {
        let _ = writeln!(t, "a leg's planning {}", crate::display::TIME_LIMIT_STOP);
    }
    if let Some(n) = &j.nearest {
        let _ = writeln!(
            t,
            "nearest-neighbour order: {:.3} s; this order saves {:.3} s ({:.1} %)",
            n.total_time, n.saving, n.saving_percent
        );
    }
    for b in &j.skipped {
        let _ = writeln!(t, "skipped ball {}: {}", b.ball, b.reason);
    }
    let v = &j.verification;
    if v.verified {
        let _ = writeln!(
            t,
            "verified: the joined trajectory ({} samples) within every limit, the whole arm clear",
            v.samples
        );
    } else {
        let _ = writeln!(t, "NOT verified: {}", v.violations.join("; "));
    }
    t
}

/// `trajectory.csv` of the joined tour: `plan`'s columns and `leg` (the index of the leg in
/// `report.json`, the one before it while dwelling).
///
/// # Errors
/// [`ReportError`] for sampling or kinematics errors.
pub fn trajectory_csv(o: &TourOutcome) -> Result<String, ReportError> {
    let plain = crate::report::trajectory_csv(&o.joined.outcome)?;
    let mut out = String::with_capacity(plain.len() + plain.len() / 8);
    for (i, line) in plain.lines().enumerate() {
        out.push_str(line);
        if i == 0 {
            out.push_str(",leg\n");
            continue;
        }
        let t: f64 = line
            .split(',')
            .next()
            .and_then(|x| x.parse().ok())
            .unwrap_or(0.0);
        let leg = o.joined.leg_at(t).unwrap_or(0);
        let _ = writeln!(out, ",{leg}");
    }
    Ok(out)
}

/// Samples of each leg's executed tool path in `tour.svg`.
const SVG_LEG_SAMPLES: usize = 60;

/// A trip (`None`: the way home) and its tool path in the top view.
type TripPath = (Option<usize>, Vec<(f64, f64)>);

/// `tour.svg`: the top view of the tour (the executed tool path), one colour per trip, the balls numbered as in the
/// file, the basket, home, skipped balls crossed, the obstacles.
///
/// # Errors
/// [`ReportError::Plot`] when drawing fails.
pub fn svg(o: &TourOutcome) -> Result<String, ReportError> {
    let s = &o.scenario;
    let (k, lu) = (1.0 / s.units.length.metres(), s.units.length.symbol());
    let xy = |p: glam::DVec3| (p.x * k, p.y * k);
    let mut series = Vec::new();
    let trips = trips_of_legs(o);
    let mut current: Option<TripPath> = None;
    for (l, trip) in o.legs.iter().zip(trips) {
        // The executed tool path (FK of the motion), not the planned waypoints: across, a
        // joint-space leg curves.
        let points: Vec<(f64, f64)> = l
            .outcome
            .as_ref()
            .map(|x| {
                let total = x.trajectory.total_duration();
                (0..=SVG_LEG_SAMPLES)
                    .filter_map(|k| {
                        let t = total * k as f64 / SVG_LEG_SAMPLES as f64;
                        let q = x.trajectory.sample_at(t).position;
                        o.robot.tool_position(&q).ok().map(xy)
                    })
                    .collect()
            })
            .unwrap_or_default();
        match &mut current {
            Some((t, pts)) if *t == trip => pts.extend(points),
            _ => {
                if let Some((t, pts)) = current.take() {
                    series.push((t, pts));
                }
                current = Some((trip, points));
            }
        }
    }
    series.extend(current);
    let series = series
        .into_iter()
        .map(|(t, pts)| match t {
            Some(t) => {
                Series::line(format!("trip {}", t + 1), pts).colored(PALETTE[t % PALETTE.len()])
            }
            None => Series::line("to home", pts).colored(plotters::style::RGBColor(90, 90, 90)),
        })
        .collect();
    let mut shapes = crate::plot::obstacle_shapes_top(s, k);
    if let Some(spec) = &s.tour {
        for (i, &b) in spec.balls.iter().enumerate() {
            let skipped = o.skipped.iter().any(|x| x.ball == i);
            let (glyph, color) = if skipped {
                (Glyph::Cross, plotters::style::RGBColor(200, 0, 0))
            } else {
                (Glyph::Dot, plotters::style::RGBColor(210, 200, 0))
            };
            shapes.push(Shape::Marker {
                at: xy(b),
                glyph,
                color,
                label: String::new(),
            });
            shapes.push(Shape::Label(xy(b), i.to_string()));
        }
        shapes.push(Shape::Marker {
            at: xy(spec.basket),
            glyph: Glyph::Triangle,
            color: plotters::style::RGBColor(0, 0, 0),
            label: "basket".into(),
        });
        if (spec.home - spec.basket).length() >= super::SAME_PLACE {
            shapes.push(Shape::Marker {
                at: xy(spec.home),
                glyph: Glyph::Triangle,
                color: plotters::style::RGBColor(0, 120, 0),
                label: "home".into(),
            });
        }
    }
    render(&[Panel {
        title: format!("pick tour, top view: {:.3} s", o.tour.total),
        x_label: format!("x ({lu})"),
        y_label: format!("y ({lu})"),
        series,
        shapes,
        equal: true,
        ..Panel::default()
    }])
    .map_err(|source| ReportError::Plot {
        file: "tour.svg",
        source,
    })
}

/// Writes [`TOUR_FILES`] into `dir`, all or nothing.
///
/// # Errors
/// [`ReportError`]: building a file failed, or writing the set did (the directory is then
/// as it was).
pub fn write_all(o: &TourOutcome, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let files: Vec<(&str, String)> = vec![
        (
            "report.json",
            serde_json::to_string_pretty(&json(o))? + "\n",
        ),
        ("trajectory.csv", trajectory_csv(o)?),
        ("tour.svg", svg(o)?),
        (
            "report.html",
            crate::html_report::page(&o.joined.outcome).map_err(ReportError::Html)?,
        ),
    ];
    let bytes: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (*n, t.as_bytes())).collect();
    Ok(crate::output::write_set(dir, &bytes, TOUR_FILES)?)
}
