//! What every report of a plan says, as data: the planner line, the paper-style tables
//! (the shapes of the paper's Tables 4-7), the baseline comparison and the verdict, every
//! number formatted by [`crate::display`] in the scenario file's units.
//!
//! The console tables ([`crate::report::tables`]), `report.md` ([`crate::markdown`]) and
//! `report.html` ([`crate::html_report`]) render these same cells.

use glam::DVec3;

use crate::display::{self, Format};
use crate::html::{HtmlTable, Verdict};
use crate::run::{Outcome, PlannerRun, PlannerUsed};
use crate::scenario::PlannerMethod;
use crate::timing::LIMIT_SLACK;

/// The paper's baseline (a fixed duration per rest-to-rest segment) checked against the
/// limits with the closed-form rest-to-rest peaks (docs/PAPER.md §3), independently of the
/// timing method.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// Baseline total (s).
    pub total: f64,
    /// Per segment: the largest limit ratio of the baseline move (`<= 1` feasible).
    pub segment_ratios: Vec<f64>,
    /// Sum of the exact rest-to-rest optima of the segments (s): what the baseline is
    /// replaced by when it is itself infeasible.
    pub rest_to_rest_optimum: f64,
}

impl Baseline {
    /// Largest limit ratio over the segments (0 without segments).
    #[must_use]
    pub fn worst_ratio(&self) -> f64 {
        self.segment_ratios.iter().copied().fold(0.0, f64::max)
    }

    /// Every baseline segment keeps every joint within its limits.
    #[must_use]
    pub fn feasible(&self) -> bool {
        self.worst_ratio() <= 1.0 + LIMIT_SLACK
    }

    /// Whether segment `i`'s baseline move is within the limits.
    #[must_use]
    pub fn segment_feasible(&self, i: usize) -> bool {
        self.segment_ratios
            .get(i)
            .is_some_and(|&r| r <= 1.0 + LIMIT_SLACK)
    }
}

/// The baseline of an outcome, checked (a limit the closed forms reject counts as
/// infeasible: ratio +inf).
#[must_use]
pub fn baseline(o: &Outcome) -> Baseline {
    let limits = o
        .scenario
        .robot
        .as_ref()
        .map(|r| r.limits.clone())
        .unwrap_or_default();
    let mut segment_ratios = Vec::with_capacity(o.timing.segments.len());
    let mut optimum = 0.0;
    for seg in &o.timing.segments {
        let (Some(a), Some(b)) = (o.joints.get(seg.from), o.joints.get(seg.from + 1)) else {
            segment_ratios.push(f64::INFINITY);
            continue;
        };
        let ratio = a
            .iter()
            .zip(b)
            .zip(&limits)
            .map(|((&qa, &qb), l)| {
                quintic::rest_to_rest::limit_ratio(qb - qa, seg.baseline, l)
                    .unwrap_or(f64::INFINITY)
            })
            .fold(0.0, f64::max);
        segment_ratios.push(ratio);
        optimum += quintic::rest_to_rest::min_common_duration(a, b, &limits).unwrap_or(f64::NAN);
    }
    Baseline {
        total: o.timing.baseline_total(),
        segment_ratios,
        rest_to_rest_optimum: optimum,
    }
}

/// A physical lower bound of the whole move from the first path point to the last: the
/// slowest joint's time-optimal rest-to-rest time, from [`lower_bound`] (bang-bang or
/// trapezoid under the velocity and acceleration limits,
/// [`quintic::rest_to_rest::bang_bang_time`]) or [`jerk_lower_bound`] (double-S under the
/// jerk limit too, [`quintic::rest_to_rest::limited_time`]). No motion between the same
/// ends within those limits is faster, whatever the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowerBound {
    /// The bound (s).
    pub time: f64,
    /// The joint that sets it (0-based).
    pub joint: usize,
}

impl LowerBound {
    /// `total / bound` (`>= 1`); `None` when the bound is 0 (start and goal equal).
    #[must_use]
    pub fn ratio(&self, total: f64) -> Option<f64> {
        (self.time > 0.0).then(|| total / self.time)
    }
}

/// The [`LowerBound`] of an outcome; `None` without a robot's limits or path points, or when
/// quintic rejects the input.
#[must_use]
pub fn lower_bound(o: &Outcome) -> Option<LowerBound> {
    slowest_joint(o, quintic::rest_to_rest::bang_bang_time)
}

/// The tighter lower bound where the robot has a jerk limit: the slowest joint's
/// time-optimal rest-to-rest time under its velocity, acceleration and jerk limits (the
/// double-S profile, [`quintic::rest_to_rest::limited_time`]); `None` without a jerk limit
/// (then it is [`lower_bound`]) or where [`lower_bound`] is `None`.
#[must_use]
pub fn jerk_lower_bound(o: &Outcome) -> Option<LowerBound> {
    let limits = &o.scenario.robot.as_ref()?.limits;
    if limits.iter().all(|l| l.jerk.is_none()) {
        return None;
    }
    slowest_joint(o, quintic::rest_to_rest::limited_time)
}

/// The largest `time(last_j - first_j, limits_j)` over the joints of an outcome's first and
/// last path points, with the joint; `None` without a robot or path points, or when `time`
/// rejects a joint's input.
fn slowest_joint(
    o: &Outcome,
    time: fn(f64, &quintic::Limits) -> Result<f64, quintic::QuinticError>,
) -> Option<LowerBound> {
    let limits = &o.scenario.robot.as_ref()?.limits;
    let (first, last) = (o.joints.first()?, o.joints.last()?);
    let mut best: Option<LowerBound> = None;
    for (joint, ((&a, &b), l)) in first.iter().zip(last).zip(limits).enumerate() {
        let time = time(b - a, l).ok()?;
        if best.is_none_or(|x| time > x.time) {
            best = Some(LowerBound { time, joint });
        }
    }
    best
}

/// The motion's line: its name, the total, the lower bound and the ratio to it (and the
/// bound with the jerk limit where there is one).
#[must_use]
pub fn motion_line(o: &Outcome) -> String {
    let total = o.timing.total();
    // The motion that ran: `optimal` falls back to `smooth` where it cannot apply, a
    // joint-space path's motion to `rest-to-rest` where it cut a corner (the fallback line
    // says why).
    let asked = o.scenario.timing.motion.name();
    let name = match &o.timing.fallback {
        Some(f) => format!("{} (in place of {asked})", f.motion.name()),
        None => asked.to_string(),
    };
    let ratio = |b: LowerBound| {
        b.ratio(total)
            .map_or_else(|| display::NOT_A_NUMBER.into(), display::ratio)
    };
    let line = match lower_bound(o) {
        Some(b) => format!(
            "motion {name}: total {}; lower bound {} (joint {}'s bang-bang rest-to-rest time \
             from start to goal), total / bound {}",
            display::time(total),
            display::time(b.time),
            b.joint + 1,
            ratio(b)
        ),
        None => return format!("motion {name}: total {}", display::time(total)),
    };
    match jerk_lower_bound(o) {
        Some(j) => format!(
            "{line}; with the jerk limit {} (joint {}), total / bound {}",
            display::time(j.time),
            j.joint + 1,
            ratio(j)
        ),
        None => line,
    }
}

/// The planner's line: method, status, steps, length and the path's clearance; and
/// [`display::TIME_LIMIT_STOP`] when the wall-clock safety net stopped a planner run.
#[must_use]
pub fn planner_line(o: &Outcome) -> String {
    let mut line = planner_words(o);
    if let Some(r) = o.replaced {
        line.push_str(&format!(
            "; in place of {}, whose motion took {}",
            r.planner_used.name(),
            display::time(r.total)
        ));
    }
    match display::stop_reason(&o.planner.plan.stats) {
        Some(reason) => format!("{line}; {reason}"),
        None => line,
    }
}

fn planner_words(o: &Outcome) -> String {
    let f = Format::new(o.scenario.units);
    let no_obstacle = o.scenario.obstacles.is_empty();
    match o.planner_used {
        PlannerUsed::ToolPoint(_) => planner_summary(&f, &o.planner, no_obstacle),
        PlannerUsed::ToolSpaceArm(_) => format!(
            "{} (whole arm, tool space)",
            planner_summary(&f, &o.planner, no_obstacle)
        ),
        // The run's statistics are RRT-Connect's; its method is not a scenario planner.
        _ => {
            let stats = &o.planner.plan.stats;
            format!(
                "planner {}: {}, {} iterations, {} tree nodes, tool path length {}, {}",
                o.planner_used.name(),
                o.planner.plan.status.label(),
                stats.steps,
                stats.tree_nodes,
                f.length(stats.length),
                clearance_text(&f, o.planner.min_clearance, no_obstacle)
            )
        }
    }
}

/// One planner run in words (`compare` rows use the same words).
#[must_use]
pub fn planner_summary(f: &Format, run: &PlannerRun, no_obstacle: bool) -> String {
    let stats = &run.plan.stats;
    let work = match run.method {
        PlannerMethod::RrtStar => format!("{} iterations", stats.steps),
        PlannerMethod::ImprovedApf | PlannerMethod::Apf => format!(
            "{} steps, {} virtual sub-target(s)",
            stats.steps,
            stats.sub_targets.len()
        ),
    };
    format!(
        "planner {}: {}, {work}, length {}, {}",
        run.method.name(),
        run.plan.status.label(),
        f.length(stats.length),
        clearance_text(f, run.min_clearance, no_obstacle)
    )
}

/// `min clearance 1.464 cm`, or `no obstacle`.
fn clearance_text(f: &Format, metres: f64, no_obstacle: bool) -> String {
    if no_obstacle || !metres.is_finite() {
        "no obstacle".into()
    } else {
        format!("min clearance {}", f.length(metres))
    }
}

/// A table of numbered points (m) in the file's unit: `first` column, then x, y, z.
#[must_use]
pub fn points_table(caption: String, first: &str, points: &[DVec3], f: &Format) -> HtmlTable {
    HtmlTable {
        caption,
        header: [first, "x", "y", "z"].map(String::from).to_vec(),
        rows: points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                vec![
                    (i + 1).to_string(),
                    f.length_value(p.x),
                    f.length_value(p.y),
                    f.length_value(p.z),
                ]
            })
            .collect(),
    }
}

fn segment_label(from: usize) -> String {
    format!("{}-{}", from + 1, from + 2)
}

/// The tables in the shapes of the paper's Tables 4 (path points), 5 (joint angles),
/// 6 (per-joint times) and 7 (segment times).
#[must_use]
pub fn paper_tables(o: &Outcome) -> Vec<HtmlTable> {
    let s = &o.scenario;
    let f = Format::new(s.units);
    let (lu, au) = (f.length_unit(), f.angle_unit());
    let dof = o.joints.first().map_or(0, Vec::len);
    let path = points_table(
        format!("Path points ({lu}), the shape of the paper's Tables 2, 4, 8"),
        "point",
        &o.path,
        &f,
    );
    let joints = HtmlTable {
        caption: format!("Joint angles ({au}), the shape of the paper's Table 5"),
        header: std::iter::once("point".to_string())
            .chain((1..=dof).map(|j| format!("theta{j}")))
            .collect(),
        rows: o
            .joints
            .iter()
            .enumerate()
            .map(|(i, q)| {
                std::iter::once((i + 1).to_string())
                    .chain(q.iter().map(|&a| f.angle_value(a)))
                    .collect()
            })
            .collect(),
    };
    let times = HtmlTable {
        caption: format!(
            "Joint times (s), method {}, motion {}, the shape of the paper's Table 6",
            s.timing.method.name(),
            o.timing.ran(s.timing.motion).name()
        ),
        header: std::iter::once("segment".to_string())
            .chain((1..=dof).map(|j| format!("joint{j}")))
            .chain(["optimized".to_string(), "exact".to_string()])
            .collect(),
        rows: o
            .timing
            .segments
            .iter()
            .map(|seg| {
                std::iter::once(segment_label(seg.from))
                    .chain(seg.joint_times.iter().map(|&h| display::time_value(h)))
                    .chain([
                        display::time_value(seg.duration),
                        display::time_value(seg.exact_duration),
                    ])
                    .collect()
            })
            .collect(),
    };
    let base = baseline(o);
    let segments = HtmlTable {
        caption: "Segment times (s), the shape of the paper's Tables 7, 9".into(),
        header: ["segment", "before", "optimized", "difference", "rate %"]
            .map(String::from)
            .to_vec(),
        rows: o
            .timing
            .segments
            .iter()
            .enumerate()
            .map(|(i, seg)| {
                let rate = if base.segment_feasible(i) {
                    display::percent(100.0 * (seg.baseline - seg.duration) / seg.baseline)
                } else {
                    "before infeasible".into()
                };
                vec![
                    segment_label(seg.from),
                    display::time_value(seg.baseline),
                    display::time_value(seg.duration),
                    display::time_value(seg.baseline - seg.duration),
                    rate,
                ]
            })
            .collect(),
    };
    vec![path, joints, times, segments]
}

/// The comparison of the total with the baseline, honest when the baseline is infeasible.
#[must_use]
pub fn baseline_line(o: &Outcome) -> String {
    let total = o.timing.total();
    let exact = o.timing.exact_total();
    let base = baseline(o);
    if base.feasible() {
        format!(
            "total {} (baseline {}, exact optimum {}): {} % shorter",
            display::time(total),
            display::time(base.total),
            display::time(exact),
            display::percent(100.0 * (base.total - total) / base.total)
        )
    } else {
        let r2r = base.rest_to_rest_optimum;
        format!(
            "total {}, exact optimum {}; the baseline ({} per segment, {}) itself exceeds the \
             limits (largest limit ratio {}): no saving is claimed against it; the total is {} \
             % {} the exact rest-to-rest optimum {}",
            display::time(total),
            display::time(exact),
            display::time(o.scenario.timing.baseline_segment_time),
            display::time(base.total),
            display::ratio(base.worst_ratio()),
            display::percent((100.0 * (total - r2r) / r2r).abs()),
            if total >= r2r { "above" } else { "below" },
            display::time(r2r)
        )
    }
}

/// A motion timed by a GA: the segments whose GA duration did not run
/// ([`crate::timing::SegmentTiming::ga_missed`]), and why; `None` where every one ran.
fn ga_missed_line(o: &Outcome) -> Option<String> {
    let missed = o.timing.ga_missed();
    if missed.is_empty() {
        return None;
    }
    let encoding = &o.scenario.timing.ga.encoding;
    let labels: Vec<String> = missed.iter().map(|&i| segment_label(i)).collect();
    let rest_to_rest = o.timing.velocities.iter().flatten().all(|&v| v == 0.0);
    if rest_to_rest {
        return Some(format!(
            "the GA's range [{}, {}] s (`timing.time_range`) ends below the exact rest-to-rest \
             duration of {} of {} segment(s) ({}): no duration it can encode is feasible there, \
             so those segments last their exact durations",
            display::time_value(encoding.t0),
            display::time_value(encoding.tf),
            missed.len(),
            o.timing.segments.len(),
            labels.join(", "),
        ));
    }
    Some(format!(
        "via: the GA's duration did not run on {} of {} segment(s) ({}): it lay past durations \
         that break the via velocities (found for the exact durations, whose window of feasible \
         durations can be narrower than the GA's {} grid step), or it found none in [{}, {}] s; \
         those segments last their exact durations",
        missed.len(),
        o.timing.segments.len(),
        labels.join(", "),
        display::time(encoding.step()),
        display::time_value(encoding.t0),
        display::time_value(encoding.tf),
    ))
}

/// The verdict: passed or not, with the timing, limit, clearance and violation lines.
#[must_use]
pub fn verdict(o: &Outcome) -> Verdict {
    let s = &o.scenario;
    let f = Format::new(s.units);
    let v = &o.verification;
    let mut lines = vec![
        motion_line(o),
        baseline_line(o),
        format!(
            "verification at {} Hz ({} samples) and exact extrema: max |v|/vmax {}, max |a|/amax {}",
            display::fixed(s.output.sample_rate, 0),
            v.samples,
            display::ratio(v.max_velocity_ratio()),
            display::ratio(v.max_acceleration_ratio())
        ),
    ];
    // Where the asked motion did not run, the console says why.
    lines.splice(1..1, o.timing.fallback.iter().map(|f| f.reason.clone()));
    if let Some(line) = ga_missed_line(o) {
        lines.insert(1, line);
    }
    match (v.tool, v.links) {
        (Some(t), Some(l)) => lines.push(format!(
            "tool clearance min {} (certified >= {}); arm clearance min {} (certified >= {})",
            f.length(t.clearance),
            f.length(t.lower_bound),
            f.length(l.clearance),
            f.length(l.lower_bound)
        )),
        _ => lines.push("clearance: no obstacle".into()),
    }
    if let Some(t) = v.tool_tilt.filter(|t| !t.tilt.is_finite()) {
        lines.push(format!(
            "tool tilt undefined at t = {} (the tool point on the base axis with a pitch)",
            display::time(t.time)
        ));
    } else if let Some(t) = v.tool_tilt {
        lines.push(format!(
            "tool tilt max {} (certified <= {}; held within {}, `task.tool.max_tilt`)",
            f.angle(t.tilt),
            f.angle(t.upper_bound),
            f.angle(t.max_tilt)
        ));
    } else if o.scenario.task.tool.held_tilt().is_some() {
        lines.push("tool free to tilt on this route (no route that holds it was found)".into());
    }
    let passed = o.verified();
    if passed {
        lines.push("VERIFIED: within limits and collision-free".into());
    } else {
        lines.push("FAILED verification:".into());
        lines.extend(
            v.violations(s.units)
                .into_iter()
                .map(|m| format!("  - {m}")),
        );
    }
    Verdict { passed, lines }
}

/// The heading line: scenario name and description.
#[must_use]
pub fn heading(o: &Outcome) -> String {
    let s = &o.scenario;
    if s.description.is_empty() {
        s.name.clone()
    } else {
        format!("{} — {}", s.name, s.description)
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::{AngleUnit, LengthUnit, Units};
    use crate::verify::{Approach, Verification};

    fn verification(sampled: f64, bound: f64) -> Verification {
        let approach = Approach {
            clearance: sampled,
            lower_bound: bound,
            time: 1.25,
            obstacle: 2,
            link: Some(3),
        };
        Verification {
            samples: 10,
            velocity: None,
            acceleration: None,
            jerk: None,
            sampled_velocity_ratio: 0.0,
            sampled_acceleration_ratio: 0.0,
            tool: Some(Approach {
                link: None,
                clearance: 0.5,
                lower_bound: 0.5,
                ..approach
            }),
            links: Some(approach),
            ground: None,
            self_collision: None,
            required_clearance: 0.0,
            position_margin: None,
            tool_tilt: None,
        }
    }

    const CM: Units = Units {
        length: LengthUnit::Cm,
        angle: AngleUnit::Deg,
    };

    #[test]
    fn a_sampled_penetration_is_a_collision_with_its_depth() {
        let v = verification(-0.03, -0.031);
        let msgs = v.violations(CM);
        assert_eq!(msgs.len(), 1, "{msgs:?}");
        assert!(msgs[0].starts_with("collision"), "{}", msgs[0]);
        assert!(msgs[0].contains("by 3.000 cm"), "{}", msgs[0]);
        assert!(msgs[0].contains("`obstacles[2]`") && msgs[0].contains("t = 1.2500 s"));
        assert!(!msgs[0].contains("may touch"));
    }

    #[test]
    fn may_touch_only_where_the_samples_are_clear_but_the_bound_is_not() {
        let v = verification(0.0004, -0.0001);
        let msgs = v.violations(CM);
        assert_eq!(msgs.len(), 1, "{msgs:?}");
        assert!(msgs[0].contains("may touch"), "{}", msgs[0]);
        assert!(
            msgs[0].contains("sampled clearance 0.040 cm"),
            "{}",
            msgs[0]
        );
        assert!(!msgs[0].contains("collision"));
        assert!(verification(0.01, 0.009).violations(CM).is_empty());
    }
}
