//! `report.html` of a plan: the [`HtmlReport`] built from a [`run::Outcome`]
//! (tables, verdict, plots, obstacles, and the arm at the trajectory's samples with its
//! whole-arm clearance and limit ratios), rendered by [`crate::html::render`].
//!
//! Clearance at a frame is the arm model's obstacle reading ([`crate::arm::ArmModel`]), the
//! measure verification uses at its samples; limit ratios are `|value| / limit` over the joints at the sample.

use crate::html::{
    self, Frame, HtmlReport, HtmlSvg, HtmlUnits, LimitRatios, Obstacle as HtmlObstacle, Scene,
};
use crate::run::{self, Outcome};
use crate::scenario::Obstacle;
use crate::{plot, summary};

/// Most trajectory samples measured for the page (the page keeps at most
/// [`html::MAX_FRAMES`] of them plus the extreme ones): the sample rate is lowered below
/// `output.sample_rate` to stay within it.
pub const MAX_MEASURED_FRAMES: usize = 4 * html::MAX_FRAMES;

fn arr(p: glam::DVec3, k: f64) -> [f64; 3] {
    [p.x * k, p.y * k, p.z * k]
}

/// The page's obstacle; `None` for the ground (the page has its own ground plane).
fn obstacle(o: &Obstacle, k: f64) -> Option<HtmlObstacle> {
    Some(match *o {
        Obstacle::Sphere { center, radius } => HtmlObstacle::Sphere {
            center: arr(center, k),
            radius: radius * k,
        },
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => HtmlObstacle::Cylinder {
            center: arr(center, k),
            radius: radius * k,
            height: height * k,
        },
        Obstacle::Box {
            center,
            half_extents,
        } => HtmlObstacle::Box {
            center: arr(center, k),
            half_extents: arr(half_extents, k),
        },
        Obstacle::Ground { .. } => return None,
    })
}

/// The instants measured: evenly spaced at most [`MAX_MEASURED_FRAMES`] (both ends kept)
/// and the instant of least clearance found by verification.
fn frame_times(o: &Outcome) -> Vec<f64> {
    let total = o.trajectory.total_duration();
    #[allow(clippy::cast_precision_loss)]
    let cap = MAX_MEASURED_FRAMES as f64 - 1.0;
    let by_rate = (total * o.scenario.output.sample_rate).floor();
    let intervals = if by_rate.is_finite() && by_rate >= 1.0 {
        by_rate.min(cap)
    } else {
        1.0
    };
    // `intervals` is a whole number in [1, MAX_MEASURED_FRAMES - 1].
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = intervals as usize;
    let mut times: Vec<f64> = (0..=n)
        .map(|i| {
            #[allow(clippy::cast_precision_loss)]
            let s = i as f64 / n as f64;
            total * s
        })
        .collect();
    if let Some(a) = o.verification.links {
        let i = times.partition_point(|&t| t < a.time);
        if times
            .get(i)
            .is_none_or(|&t| t.to_bits() != a.time.to_bits())
        {
            times.insert(i, a.time);
        }
    }
    times
}

/// The page's data for an outcome.
///
/// # Errors
/// Kinematics, distance-field or plotting errors, as text.
pub fn build(o: &Outcome) -> Result<HtmlReport, String> {
    let s = &o.scenario;
    let k = 1.0 / s.units.length.metres();
    let a = s.units.angle.radians();
    let fields = run::obstacle_fields(&s.obstacles).map_err(|e| e.to_string())?;
    // The obstacles as the arm model sees them (the ground is its own rule, not a field),
    // built once for every frame: above `LINEAR_SCAN_MAX` obstacles it holds an R*-tree.
    let (keys, _) = run::split_obstacles(&s.obstacles);
    let refs: Vec<&dyn apf_plan::DistanceField> =
        keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model = crate::arm::ArmModel::new(o.robot.chain(), &refs, o.robot.link_radius, 0.0)
        .and_then(|m| m.with_keys(keys))
        .map_err(|e| e.to_string())?;
    let jerk_limits: Vec<Option<f64>> = s
        .robot
        .as_ref()
        .map(|r| r.limits.iter().map(|l| l.jerk).collect())
        .unwrap_or_default();
    let mut frames = Vec::new();
    for t in frame_times(o) {
        let sample = o.trajectory.sample_at(t);
        let q = &sample.position;
        let points = o.robot.chain().link_points(q).map_err(|e| e.to_string())?;
        let clearance = model.check_points(&points).obstacles.map(|r| r.value * k);
        let mut link_points: Vec<[f64; 3]> = points.into_iter().map(|p| arr(p, k)).collect();
        let tool = arr(o.robot.tool_position(q).map_err(|e| e.to_string())?, k);
        if link_points.last() != Some(&tool) {
            link_points.push(tool);
        }
        let ratio = |values: &[f64], limits: &[f64]| {
            values
                .iter()
                .zip(limits)
                .map(|(v, l)| v.abs() / l)
                .fold(0.0, f64::max)
        };
        let jerk = jerk_limits
            .iter()
            .enumerate()
            .filter_map(|(j, l)| l.map(|l| (j, l)))
            .map(|(j, l)| plot::jerk_at(o, t, j).abs() / l)
            .reduce(f64::max);
        frames.push(Frame {
            t,
            q: q.iter().map(|v| v / a).collect(),
            link_points,
            tool,
            clearance,
            ratios: LimitRatios {
                velocity: Some(ratio(&sample.velocity, &o.robot.max_velocity)),
                acceleration: Some(ratio(&sample.acceleration, &o.robot.max_acceleration)),
                jerk,
            },
        });
    }
    let mut verdict = summary::verdict(o);
    verdict.lines.push(summary::planner_line(o));
    Ok(HtmlReport {
        title: s.name.clone(),
        subtitle: s.description.clone(),
        units: HtmlUnits::of(s.units),
        verdict,
        tables: summary::paper_tables(o),
        svgs: plot::all(o)
            .map_err(|e| e.to_string())?
            .into_iter()
            .map(|(name, svg)| HtmlSvg {
                name: name.to_string(),
                svg,
            })
            .collect(),
        scene: Scene {
            obstacles: s.obstacles.iter().map(|ob| obstacle(ob, k)).collect(),
            // World frame = robot base frame, origin on the floor (docs/ARCHITECTURE.md).
            ground: s.obstacles.iter().find_map(|o| match *o {
                Obstacle::Ground { height } => Some(height * k),
                _ => None,
            }),
            link_radius: o.robot.link_radius * k,
        },
        joint_names: (1..=o.robot.dof()).map(|j| format!("q{j}")).collect(),
        planned_path: o.path.iter().map(|&p| arr(p, k)).collect(),
        frames,
    })
}

/// `report.html` of an outcome: [`build`] rendered by [`html::render`].
///
/// # Errors
/// As [`build`].
pub fn page(o: &Outcome) -> Result<String, String> {
    Ok(html::render(&build(o)?))
}
