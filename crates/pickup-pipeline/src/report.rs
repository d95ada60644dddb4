//! Reports of a plan: the paper-style tables, `report.json`, `report.md`,
//! `trajectory.csv` and SVG plots. Everything is expressed in the scenario file's units.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Serialize;

use crate::display::{self, Format};
use crate::html::HtmlTable;
use crate::output::{OutputError, write_set};
use crate::plot::{Panel, PlotError, Series, render};
use crate::run::PipelineError;
use crate::run::{Outcome, PlannerRun, PlannerUsed};
use crate::scenario::{Motion, Scenario};
use crate::summary;

use crate::arm::Contact;
use crate::timing::TimingError;
use crate::verify::{Check, Finding, Site, Verification};

/// Why a report was not built or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// Sampling the trajectory failed.
    #[error("sampling the trajectory for `{file}`: {source}")]
    Sample {
        /// The output being built.
        file: &'static str,
        /// The quintic error.
        source: quintic::QuinticError,
    },
    /// Forward kinematics failed at a sample.
    #[error("the tool position for `{file}` at t = {time} s: {source}")]
    Kinematics {
        /// The output being built.
        file: &'static str,
        /// Time of the sample (s).
        time: f64,
        /// The kinematics error.
        source: dh_kin::KinError,
    },
    /// A plot was not drawn.
    #[error("`{file}`: {source}")]
    Plot {
        /// The plot file.
        file: &'static str,
        /// The drawing error.
        source: PlotError,
    },
    /// Building `report.html` failed.
    #[error("report.html: {0}")]
    Html(String),
    /// Serialising `report.json` failed.
    #[error("report.json: {0}")]
    Json(#[from] serde_json::Error),
    /// Writing the set of files failed (nothing of it was left behind).
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Every file `pickup plan --out` may write. An earlier run's files of these names are
/// replaced as one set (see [`crate::output`]): a later run that writes fewer (a failed plan)
/// removes the rest, so the directory never mixes two runs.
pub const OUTPUT_FILES: &[&str] = &[
    "report.json",
    "report.md",
    "trajectory.csv",
    "path.svg",
    "joints.svg",
    "tool.svg",
    "limits.svg",
    "ga.svg",
    "report.html",
];

/// `report.json` (in the scenario's units; `time` in seconds). Its display values are rounded
/// as the text prints them ([`crate::display`]): lengths to 0.01 mm in the file's unit,
/// angles (and angular rates) to 0.001 deg or 1e-5 rad, times to 0.1 ms, limit ratios to
/// [`display::RATIO_DECIMALS`] and percentages to [`display::PERCENT_DECIMALS`] decimals. The
/// samples at full precision are in `trajectory.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct JsonReport {
    /// Scenario name.
    pub scenario: String,
    /// Scenario description.
    pub description: String,
    /// `verified` or `verification-failed` (failed plans: [`JsonFailedPlan::status`]).
    pub status: String,
    /// Every violation as data (empty when verified).
    pub failures: Vec<JsonFailure>,
    /// Units of every number below.
    pub units: JsonUnits,
    /// Planner summary.
    pub planner: JsonPlanner,
    /// Which planner produced the path when the whole arm was replanned or the held
    /// joint-space route's motion replaced a slower one
    /// ([`crate::run::PlannerUsed::name`], e.g. `rrt-connect (whole arm, joint space)`);
    /// absent when the scenario's planner's tool-point path was used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planner_used: Option<String>,
    /// The route whose verified `optimal` motion a faster one replaced
    /// ([`crate::run::Outcome::replaced`]): its name and total time; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replaced_route: Option<JsonReplacedRoute>,
    /// Tool path `[[x, y, z], ...]` (length unit).
    pub path: Vec<[f64; 3]>,
    /// Joint angles at every path point `[[q1..qN], ...]` (angle unit).
    pub joints: Vec<Vec<f64>>,
    /// Timing method (`cosine-ga`, `fixed-ga`, `linear-ga`, `exact`).
    pub timing_method: String,
    /// The motion that ran: `rest-to-rest`, `via`, `smooth` or `optimal` (the scenario's
    /// `timing.motion`, unless `motion_fallback` says otherwise).
    pub motion: String,
    /// Where the scenario's motion did not run: the motion it asked for and why; absent
    /// otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion_fallback: Option<JsonMotionFallback>,
    /// The spline's knots and pieces (`smooth` and `optimal` motion only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spline: Option<JsonSpline>,
    /// The physical lower bound of the whole move (s): the slowest joint's time-optimal
    /// rest-to-rest (bang-bang) time from the first path point to the last
    /// ([`summary::lower_bound`]); absent when it is undefined.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound_time: Option<f64>,
    /// The joint that sets the lower bound (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound_joint: Option<usize>,
    /// `total_time / lower_bound_time` (`>= 1`); absent when the bound is 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lower_bound_ratio: Option<f64>,
    /// With a jerk limit (`robot.max_jerk`), the tighter bound: the slowest joint's
    /// time-optimal rest-to-rest time under its velocity, acceleration and jerk limits
    /// ([`summary::jerk_lower_bound`], s); absent without a jerk limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jerk_lower_bound_time: Option<f64>,
    /// The joint that sets [`JsonReport::jerk_lower_bound_time`] (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jerk_lower_bound_joint: Option<usize>,
    /// `total_time / jerk_lower_bound_time` (`>= 1`); absent when the bound is 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jerk_lower_bound_ratio: Option<f64>,
    /// Per segment.
    pub segments: Vec<JsonSegment>,
    /// Optimised total (s).
    pub total_time: f64,
    /// Baseline total (s).
    pub baseline_total_time: f64,
    /// `100 (baseline - total) / baseline`.
    pub reduction_percent: f64,
    /// Total of the exact per-segment optima for the same motion (s).
    pub exact_total_time: f64,
    /// Verification results.
    pub verification: JsonVerification,
}

/// One violation or failure as data, in the scenario's units. Indices of joints, segments,
/// path points and arm pieces count from 1 (as the tables do); obstacle indices from 0, as
/// their key `obstacles[i]`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct JsonFailure {
    /// A verification finding ([`crate::verify::Check::key`]): `velocity-limit`,
    /// `acceleration-limit`, `jerk-limit`, `position-limit`, `tool-clearance`,
    /// `arm-clearance`, `ground-clearance`, `self-collision`; a failed plan:
    /// `planner-not-reached`, `ik-unreachable`, `timing-infeasible`, `timing-too-long`, `zero-segment`,
    /// `timing`, `trajectory`, `verification`.
    pub kind: String,
    /// The same, as a sentence.
    pub message: String,
    /// For a verification finding, how it was established
    /// ([`crate::verify::Evidence::key`]): `collision` (a sample inside), `violated` (the
    /// value itself breaks the limit), `inconclusive` (the samples pass, the certified bound
    /// between them does not).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evidence: Option<String>,
    /// Joint (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<usize>,
    /// Segment (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segment: Option<usize>,
    /// Path point (1-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_point: Option<usize>,
    /// Arm piece counted from the base (1-based; 0 = the tool point standing for the arm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm_piece: Option<usize>,
    /// The second arm piece of a `self-collision` (1-based, nearer the tool than
    /// `arm_piece`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub other_arm_piece: Option<usize>,
    /// Obstacle index (0-based).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<usize>,
    /// The obstacle's key, `obstacles[i]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle_key: Option<String>,
    /// A position `[x, y, z]` (length unit): where the planner stopped, the unreachable point.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// Time from the trajectory start (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// The offending value (in `unit`): for a verification finding, the value checked
    /// against `limit` ([`crate::verify::Finding`]: a peak rate, how far beyond the position
    /// limits, the certified lower bound of a clearance or slack).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// For a clearance or slack finding, its smallest value at the samples (in `unit`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampled: Option<f64>,
    /// The limit it breaks (in `unit`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// Unit of `value` and `limit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
}

/// `report.json` of a plan that failed before a trajectory existed (planner, IK, timing).
#[derive(Debug, Clone, Serialize)]
pub struct JsonFailedPlan {
    /// Scenario name.
    pub scenario: String,
    /// Scenario description.
    pub description: String,
    /// `planner-failed`, `ik-failed`, `timing-failed`, `trajectory-failed` or
    /// `verification-error`.
    pub status: String,
    /// Units of every number below.
    pub units: JsonUnits,
    /// Planner summary, when the planner ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planner: Option<JsonPlanner>,
    /// The tool path so far (length unit): the planner's partial path, or the path IK saw.
    pub path: Vec<[f64; 3]>,
    /// What failed, as data.
    pub failures: Vec<JsonFailure>,
}

/// Units block of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct JsonUnits {
    /// Length unit.
    pub length: String,
    /// Angle unit (velocities per second, accelerations per second squared).
    pub angle: String,
    /// Time unit.
    pub time: String,
}

/// Planner block of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct JsonPlanner {
    /// Planner method.
    pub method: String,
    /// Status label.
    pub status: String,
    /// Steps or iterations.
    pub steps: usize,
    /// Virtual sub-target activations.
    pub sub_targets: usize,
    /// Path length (length unit).
    pub length: f64,
    /// Minimum surface clearance along the path (length unit).
    pub min_clearance: f64,
    /// Planning wall time (s).
    pub planning_time_s: f64,
    /// Why the planning stopped, when it is not reproducible: `time-limit` when the
    /// wall-clock safety net (`planner.time_limit`) stopped a planner run, so that the result
    /// depends on the machine's speed ([`display::TIME_LIMIT_STOP`]). Absent when only the
    /// deterministic budgets and the searches themselves ended the runs (same seed, same
    /// result on any machine).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
}

/// One segment of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct JsonSegment {
    /// First path point (1-based, as the paper numbers them).
    pub from: usize,
    /// Second path point (1-based).
    pub to: usize,
    /// Baseline duration (s).
    pub baseline: f64,
    /// Per-joint shortest feasible durations found by the method (s).
    pub joint_times: Vec<f64>,
    /// Common duration: the largest joint time (s).
    pub duration: f64,
    /// Per-joint exact optima (s).
    pub exact_joint_times: Vec<f64>,
    /// Exact optimum of the common duration (s).
    pub exact_duration: f64,
    /// GA results before grid refinement (s): one per joint for rest-to-rest motion, one
    /// for the whole segment for via motion; empty for the exact method.
    pub ga_joint_times: Vec<f64>,
    /// Oracle calls on this segment, GA and refinement (0 for the exact method).
    pub oracle_calls: u64,
    /// A GA method's duration did not run (rest-to-rest: the exact duration lies past the
    /// GA's range; via: see the timing's docs), the segment lasts its exact duration
    /// ([`crate::timing::SegmentTiming::ga_missed`]); absent otherwise.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub ga_missed: bool,
}

/// The knots of a spline motion, read from the trajectory itself.
#[derive(Debug, Clone, Serialize)]
pub struct JsonSpline {
    /// Time of every knot from the start (s): 0, then the end of every piece.
    pub knot_times: Vec<f64>,
    /// Duration of every piece (s).
    pub durations: Vec<f64>,
    /// Joint angles at every knot `[[q1..qN], ...]` (angle unit).
    pub knots: Vec<Vec<f64>>,
}

/// The spline block of an outcome whose motion (the one that ran) is `smooth` or `optimal`.
fn spline_json(o: &Outcome, f: &Format) -> Option<JsonSpline> {
    if !matches!(
        o.timing.ran(o.scenario.timing.motion),
        Motion::Smooth | Motion::Optimal
    ) {
        return None;
    }
    let traj = &o.trajectory;
    let segments = traj.segments();
    let mut knots: Vec<Vec<f64>> = segments
        .iter()
        .map(|seg| {
            seg.joints()
                .iter()
                .map(|q| f.angle_number(q.position(0.0)))
                .collect()
        })
        .collect();
    knots.extend(segments.last().map(|seg| {
        seg.joints()
            .iter()
            .map(|q| f.angle_number(q.position(seg.duration())))
            .collect()
    }));
    let mut knot_times: Vec<f64> = traj
        .segment_starts()
        .iter()
        .map(|&t| display::time_number(t))
        .collect();
    knot_times.push(display::time_number(traj.total_duration()));
    Some(JsonSpline {
        knot_times,
        durations: segments
            .iter()
            .map(|seg| display::time_number(seg.duration()))
            .collect(),
        knots,
    })
}

/// Verification block of the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct JsonVerification {
    /// Largest |v|/vmax over the trajectory (exact extrema).
    pub max_velocity_ratio: f64,
    /// Largest |a|/amax over the trajectory (exact extrema).
    pub max_acceleration_ratio: f64,
    /// Largest |jerk|/jmax over the joints with a jerk limit (exact extrema); absent without
    /// `robot.max_jerk`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_jerk_ratio: Option<f64>,
    /// Smallest tool-point surface clearance at the samples (length unit; null without obstacles).
    pub min_clearance: Option<f64>,
    /// Certified lower bound of the tool clearance between samples (length unit).
    pub min_clearance_bound: Option<f64>,
    /// Smallest whole-arm clearance at the samples (length unit).
    pub min_link_clearance: Option<f64>,
    /// Certified lower bound of the whole-arm clearance between samples (length unit).
    pub min_link_clearance_bound: Option<f64>,
    /// Tool and links clear (certified bounds).
    pub collision_free: bool,
    /// Every joint within its velocity, acceleration, jerk and position limits, and a held
    /// tool within its tilt.
    pub within_limits: bool,
    /// Smallest distance of any joint to its position limits (angle unit, exact).
    pub min_position_margin: Option<f64>,
    /// Largest tilt of the held tool's approach at the samples (angle unit); absent where
    /// the motion does not hold the tool.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tool_tilt: Option<f64>,
    /// Certified upper bound of that tilt between samples (angle unit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tool_tilt_bound: Option<f64>,
    /// The most tilt allowed (angle unit, `task.tool.max_tilt`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tilt: Option<f64>,
    /// Samples checked.
    pub samples: usize,
    /// Sample rate (Hz).
    pub sample_rate: f64,
    /// Violations, named (empty when verified).
    pub violations: Vec<String>,
    /// Both checks passed.
    pub verified: bool,
}

fn point(s: &Scenario, p: glam::DVec3) -> [f64; 3] {
    let q = p / s.units.length.metres();
    [q.x, q.y, q.z]
}

fn planner_json(s: &Scenario, run: &PlannerRun) -> JsonPlanner {
    let f = Format::new(s.units);
    JsonPlanner {
        method: run.method.name().to_string(),
        status: run.plan.status.label().to_string(),
        steps: run.plan.stats.steps,
        sub_targets: run.plan.stats.sub_targets.len(),
        length: f.length_number(run.plan.stats.length),
        min_clearance: f.length_number(run.min_clearance),
        planning_time_s: display::time_number(run.plan.stats.planning_time_s),
        stop_reason: display::stop_reason(&run.plan.stats)
            .map(|_| display::TIME_LIMIT_STOP_KEY.to_string()),
    }
}

fn units_json(s: &Scenario) -> JsonUnits {
    JsonUnits {
        length: s.units.length.symbol().into(),
        angle: s.units.angle.symbol().into(),
        time: "s".into(),
    }
}

/// Every violation of a verification as data, in the scenario's units: one object per
/// [`Verification::findings`], in their order, with their sentences (the same list the
/// console prints, so that the two cannot disagree).
#[must_use]
pub fn violation_failures(s: &Scenario, v: &Verification) -> Vec<JsonFailure> {
    let f = Format::new(s.units);
    v.findings(s.units)
        .into_iter()
        .map(|finding| finding_json(&finding, &f))
        .collect()
}

/// One finding as `report.json` writes it, in `f`'s units.
fn finding_json(finding: &Finding, f: &Format) -> JsonFailure {
    let q = finding.quantity;
    let mut out = JsonFailure {
        kind: finding.check.key().into(),
        message: finding.message.clone(),
        evidence: Some(finding.evidence.key().into()),
        time: Some(display::time_number(finding.site.time())),
        value: Some(q.number(f, finding.value)),
        limit: Some(q.number(f, finding.limit)),
        unit: Some(q.unit(f)),
        ..JsonFailure::default()
    };
    match finding.site {
        Site::Joint { joint, segment, .. } => {
            out.joint = Some(joint + 1);
            out.segment = Some(segment + 1);
        }
        Site::Tool { sampled, .. } => out.sampled = Some(q.number(f, sampled)),
        Site::Approach {
            contact, sampled, ..
        } => {
            out.sampled = Some(q.number(f, sampled));
            match contact {
                Contact::Obstacle { obstacle, piece } => {
                    out.obstacle = Some(obstacle);
                    out.obstacle_key = Some(format!("obstacles[{obstacle}]"));
                    if finding.check == Check::ArmClearance {
                        out.arm_piece = Some(piece.map_or(0, |i| i + 1));
                    }
                }
                Contact::Ground { piece } => out.arm_piece = Some(piece + 1),
                Contact::Tip => {}
                Contact::SelfPair { first, second } => {
                    out.arm_piece = Some(first + 1);
                    out.other_arm_piece = Some(second + 1);
                }
            }
        }
    }
    out
}

/// The route a faster motion replaced ([`JsonReport::replaced_route`]).
#[derive(Debug, Clone, Serialize)]
pub struct JsonReplacedRoute {
    /// Its name ([`crate::run::PlannerUsed::name`]).
    pub planner_used: String,
    /// Its motion's total time (s).
    pub total_time: f64,
}

/// The motion a fallback replaced ([`JsonReport::motion_fallback`]).
#[derive(Debug, Clone, Serialize)]
pub struct JsonMotionFallback {
    /// The scenario's `timing.motion`.
    pub asked: String,
    /// Why it did not run (the console's sentence).
    pub reason: String,
}

/// Builds the JSON report of an outcome.
#[must_use]
pub fn json(o: &Outcome) -> JsonReport {
    let s = &o.scenario;
    let f = Format::new(s.units);
    let v = &o.verification;
    let total = o.timing.total();
    let baseline = o.timing.baseline_total();
    let time = display::time_number;
    let times = |h: &[f64]| h.iter().map(|&h| time(h)).collect::<Vec<_>>();
    let bound = summary::lower_bound(o);
    let jerk_bound = summary::jerk_lower_bound(o);
    JsonReport {
        scenario: s.name.clone(),
        description: s.description.clone(),
        status: if o.verified() {
            "verified"
        } else {
            "verification-failed"
        }
        .into(),
        failures: violation_failures(s, v),
        units: units_json(s),
        planner: JsonPlanner {
            method: match o.planner_used {
                PlannerUsed::JointSpace | PlannerUsed::JointSpaceHeld => "rrt-connect".to_string(),
                PlannerUsed::JointLine => "joint-line".to_string(),
                _ => o.planner.method.name().to_string(),
            },
            ..planner_json(s, &o.planner)
        },
        // Left out for the tool-point plans (the paper's method), so their reports keep
        // their keys.
        planner_used: (!matches!(o.planner_used, PlannerUsed::ToolPoint(_)))
            .then(|| o.planner_used.name()),
        replaced_route: o.replaced.map(|r| JsonReplacedRoute {
            planner_used: r.planner_used.name(),
            total_time: time(r.total),
        }),
        path: o.path.iter().map(|&p| f.point_number(p)).collect(),
        joints: o
            .joints
            .iter()
            .map(|q| q.iter().map(|&a| f.angle_number(a)).collect())
            .collect(),
        timing_method: s.timing.method.name().into(),
        motion: o.timing.ran(s.timing.motion).name().into(),
        motion_fallback: o.timing.fallback.as_ref().map(|f| JsonMotionFallback {
            asked: s.timing.motion.name().into(),
            reason: f.reason.clone(),
        }),
        spline: spline_json(o, &f),
        lower_bound_time: bound.map(|b| time(b.time)),
        lower_bound_joint: bound.map(|b| b.joint + 1),
        lower_bound_ratio: bound
            .and_then(|b| b.ratio(total))
            .map(display::ratio_number),
        jerk_lower_bound_time: jerk_bound.map(|b| time(b.time)),
        jerk_lower_bound_joint: jerk_bound.map(|b| b.joint + 1),
        jerk_lower_bound_ratio: jerk_bound
            .and_then(|b| b.ratio(total))
            .map(display::ratio_number),
        segments: o
            .timing
            .segments
            .iter()
            .map(|seg| JsonSegment {
                from: seg.from + 1,
                to: seg.from + 2,
                baseline: time(seg.baseline),
                joint_times: times(&seg.joint_times),
                duration: time(seg.duration),
                exact_joint_times: times(&seg.exact_joint_times),
                exact_duration: time(seg.exact_duration),
                ga_joint_times: seg.ga.iter().map(|g| time(g.ga_duration)).collect(),
                oracle_calls: seg.ga.iter().map(|g| g.oracle_calls + g.refine_calls).sum(),
                ga_missed: seg.ga_missed,
            })
            .collect(),
        total_time: time(total),
        baseline_total_time: time(baseline),
        reduction_percent: display::percent_number(100.0 * (baseline - total) / baseline),
        exact_total_time: time(o.timing.exact_total()),
        verification: JsonVerification {
            max_velocity_ratio: display::ratio_number(v.max_velocity_ratio()),
            max_acceleration_ratio: display::ratio_number(v.max_acceleration_ratio()),
            max_jerk_ratio: v.jerk.map(|u| display::ratio_number(u.ratio())),
            min_clearance: v.tool.map(|a| f.length_number(a.clearance)),
            min_clearance_bound: v.tool.map(|a| f.length_number(a.lower_bound)),
            min_link_clearance: v.links.map(|a| f.length_number(a.clearance)),
            min_link_clearance_bound: v.links.map(|a| f.length_number(a.lower_bound)),
            collision_free: v.collision_free(),
            within_limits: v.within_limits(),
            min_position_margin: v.position_margin.map(|p| f.angle_number(p.margin)),
            max_tool_tilt: v.tool_tilt.map(|t| f.angle_number(t.tilt)),
            max_tool_tilt_bound: v.tool_tilt.map(|t| f.angle_number(t.upper_bound)),
            max_tilt: v.tool_tilt.map(|t| f.angle_number(t.max_tilt)),
            samples: v.samples,
            sample_rate: s.output.sample_rate,
            violations: v.violations(s.units),
            verified: o.verified(),
        },
    }
}

/// The paper-style tables (Tables 4-7) and the verdict, as plain text in the scenario
/// file's units ([`crate::display`] precision).
#[must_use]
pub fn tables(o: &Outcome) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "{}", summary::heading(o));
    let _ = writeln!(t, "{}\n", summary::planner_line(o));
    for table in summary::paper_tables(o) {
        let _ = writeln!(t, "{}", table.caption);
        t.push_str(&text_table(&table));
        t.push('\n');
    }
    for line in summary::verdict(o).lines {
        let _ = writeln!(t, "{line}");
    }
    t
}

/// A table as aligned plain text: every column right-aligned to its widest cell.
#[must_use]
pub fn text_table(table: &HtmlTable) -> String {
    let columns = table
        .rows
        .iter()
        .map(Vec::len)
        .chain(std::iter::once(table.header.len()))
        .max()
        .unwrap_or(0);
    let mut widths = vec![0usize; columns];
    for row in std::iter::once(&table.header).chain(&table.rows) {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in std::iter::once(&table.header).chain(&table.rows) {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .map(|(cell, &w)| format!("{cell:>w$}"))
            .collect();
        let _ = writeln!(out, "{}", cells.join("  "));
    }
    out
}

/// `report.md`: the tables in Markdown with the units of every file, the verdict and the
/// plots and `report.html` linked ([`crate::markdown::render`]).
#[must_use]
pub fn markdown(o: &Outcome) -> String {
    crate::markdown::render(o)
}

/// `trajectory.csv` at the output sample rate, at full precision (not rounded as the display
/// values), every column named with its unit in the scenario file's units: `t_s, q1_deg ..
/// qN_deg, v1_deg_s .., a1_deg_s2 .., j1_deg_s3 .., x_cm, y_cm, z_cm` (with `rad` / `m` /
/// `mm` as the file says). The jerk at a knot, where it may jump, is the next piece's.
///
/// # Errors
/// [`ReportError`] for sampling or kinematics errors.
pub fn trajectory_csv(o: &Outcome) -> Result<String, ReportError> {
    const FILE: &str = "trajectory.csv";
    let s = &o.scenario;
    let robot = &o.robot;
    let samples = o
        .trajectory
        .sample(s.output.sample_rate)
        .map_err(|source| ReportError::Sample { file: FILE, source })?;
    let dof = robot.dof();
    let (lu, au) = (s.units.length.symbol(), s.units.angle.symbol());
    let mut out = String::from("t_s");
    for (prefix, unit) in [
        ("q", au.to_string()),
        ("v", format!("{au}_s")),
        ("a", format!("{au}_s2")),
        ("j", format!("{au}_s3")),
    ] {
        for j in 1..=dof {
            let _ = write!(out, ",{prefix}{j}_{unit}");
        }
    }
    let _ = writeln!(out, ",x_{lu},y_{lu},z_{lu}");
    for sample in &samples {
        let _ = write!(out, "{:.6}", sample.t);
        let jerk: Vec<f64> = (0..dof)
            .map(|j| crate::plot::jerk_at(o, sample.t, j))
            .collect();
        for col in [
            &sample.position,
            &sample.velocity,
            &sample.acceleration,
            &jerk,
        ] {
            for &x in col {
                let _ = write!(out, ",{:.9}", s.to_file_angle(x));
            }
        }
        let p =
            robot
                .tool_position(&sample.position)
                .map_err(|source| ReportError::Kinematics {
                    file: FILE,
                    time: sample.t,
                    source,
                })?;
        let p = point(s, p);
        let _ = writeln!(out, ",{:.6},{:.6},{:.6}", p[0], p[1], p[2]);
    }
    Ok(out)
}

/// The SVG plots of an outcome: `(file name, svg text)` ([`crate::plot::all`]).
///
/// # Errors
/// [`ReportError::Plot`] for drawing or sampling errors.
pub fn plots(o: &Outcome) -> Result<Vec<(&'static str, String)>, ReportError> {
    crate::plot::all(o).map_err(plot_error("plots"))
}

/// `path.svg` of a failed plan: the tool path `path` (m) of planner `method`, top view,
/// among the numbered obstacles.
///
/// # Errors
/// [`ReportError::Plot`] when drawing fails.
pub fn path_plot(s: &Scenario, method: &str, path: &[DVec3]) -> Result<String, ReportError> {
    let lu = s.units.length.symbol();
    let k = 1.0 / s.units.length.metres();
    let path: Vec<[f64; 3]> = path.iter().map(|&p| point(s, p)).collect();
    let xy = path.iter().map(|p| (p[0], p[1])).collect();
    render(&[Panel {
        title: "tool path, top view".into(),
        x_label: format!("x ({lu})"),
        y_label: format!("y ({lu})"),
        series: vec![Series::line(method, xy)],
        shapes: crate::plot::obstacle_shapes_top(s, k),
        equal: true,
        ..Panel::default()
    }])
    .map_err(plot_error("path.svg"))
}

fn plot_error(file: &'static str) -> impl Fn(PlotError) -> ReportError {
    move |source| ReportError::Plot { file, source }
}

/// Writes every report file into `dir`, all or nothing ([`crate::output::write_set`]).
///
/// All contents are built first, so a failure to build one writes none.
///
/// # Errors
/// [`ReportError`]: building a file failed, or writing the set did (the directory is then
/// as it was).
pub fn write_all(o: &Outcome, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let mut files: Vec<(&str, String)> = vec![
        (
            "report.json",
            serde_json::to_string_pretty(&json(o))? + "\n",
        ),
        ("report.md", markdown(o)),
        (
            "report.html",
            crate::html_report::page(o).map_err(ReportError::Html)?,
        ),
        ("trajectory.csv", trajectory_csv(o)?),
    ];
    files.extend(plots(o)?);
    write_files(dir, &files)
}

fn write_files(dir: &Path, files: &[(&str, String)]) -> Result<Vec<PathBuf>, ReportError> {
    let bytes: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (*n, t.as_bytes())).collect();
    Ok(write_set(dir, &bytes, OUTPUT_FILES)?)
}

/// The tool path a failed plan got to (m): the planner's partial path, or the path IK saw;
/// `None` for errors that are not plan failures or carry no path.
fn failed_path(e: &PipelineError) -> Option<(&PlannerRun, &[DVec3])> {
    match e {
        PipelineError::NotReached { run, .. } => Some((run, &run.plan.path)),
        PipelineError::Unreachable { run, path, .. } => Some((run, path)),
        _ => None,
    }
}

fn timing_failure(e: &TimingError) -> JsonFailure {
    let message = e.to_string();
    match *e {
        TimingError::NoFeasibleDuration {
            segment,
            joint,
            tf,
            exact,
            ..
        } => JsonFailure {
            kind: "timing-infeasible".into(),
            message,
            segment: Some(segment),
            joint,
            value: Some(display::time_number(exact)),
            limit: Some(display::time_number(tf)),
            unit: Some("s".into()),
            ..JsonFailure::default()
        },
        TimingError::TooLong {
            segment,
            duration,
            max,
        } => JsonFailure {
            kind: "timing-too-long".into(),
            message,
            segment: Some(segment),
            value: duration.is_finite().then(|| display::time_number(duration)),
            limit: Some(display::time_number(max)),
            unit: Some("s".into()),
            ..JsonFailure::default()
        },
        TimingError::ZeroSegment { segment } => JsonFailure {
            kind: "zero-segment".into(),
            message,
            segment: Some(segment),
            ..JsonFailure::default()
        },
        _ => JsonFailure {
            kind: "timing".into(),
            message,
            ..JsonFailure::default()
        },
    }
}

/// The report of a plan that failed before it had a trajectory to verify, in the scenario's
/// units; `None` for errors of the input (invalid scenario, no robot, options a planner
/// rejects), which are not plan failures.
#[must_use]
pub fn failed_json(s: &Scenario, e: &PipelineError) -> Option<JsonFailedPlan> {
    let f = Format::new(s.units);
    let (status, failure) = match e {
        PipelineError::NotReached {
            status,
            steps,
            stop,
            goal_distance,
            run,
            ..
        } => {
            let obstacle = match *status {
                apf_plan::Status::LocalMinimum { obstacle, .. } => obstacle,
                _ => None,
            };
            let lu = f.length_unit();
            (
                "planner-failed",
                JsonFailure {
                    kind: "planner-not-reached".into(),
                    message: format!(
                        "the {} planner did not reach the goal: {} after {steps} steps at {}, \
                         {} from the goal{}",
                        s.planner.method.name(),
                        status.label(),
                        f.point(*stop),
                        f.length(*goal_distance),
                        display::stop_reason(&run.plan.stats)
                            .map_or(String::new(), |r| format!("; {r}")),
                    ),
                    obstacle,
                    obstacle_key: obstacle.map(|i| format!("obstacles[{i}]")),
                    position: Some(f.point_number(*stop)),
                    value: Some(f.length_number(*goal_distance)),
                    limit: Some(0.0),
                    unit: Some(lu.to_string()),
                    ..JsonFailure::default()
                },
            )
        }
        PipelineError::Unreachable {
            index,
            point: p,
            source,
            ..
        } => (
            "ik-failed",
            JsonFailure {
                kind: "ik-unreachable".into(),
                message: format!(
                    "inverse kinematics: path point {} at {} has no joint solution: {}",
                    index + 1,
                    f.point(*p),
                    display::kin_error(&f, source)
                ),
                path_point: Some(index + 1),
                position: Some(f.point_number(*p)),
                ..JsonFailure::default()
            },
        ),
        PipelineError::Timing(t) => (
            "timing-failed",
            JsonFailure {
                message: e.to_string(),
                ..timing_failure(t)
            },
        ),
        PipelineError::Trajectory(_) => (
            "trajectory-failed",
            JsonFailure {
                kind: "trajectory".into(),
                message: e.to_string(),
                ..JsonFailure::default()
            },
        ),
        PipelineError::Verify(_) => (
            "verification-error",
            JsonFailure {
                kind: "verification".into(),
                message: e.to_string(),
                ..JsonFailure::default()
            },
        ),
        _ => return None,
    };
    let run = failed_path(e);
    Some(JsonFailedPlan {
        scenario: s.name.clone(),
        description: s.description.clone(),
        status: status.into(),
        units: units_json(s),
        planner: run.map(|(r, _)| planner_json(s, r)),
        path: run.map_or_else(Vec::new, |(_, p)| {
            p.iter().map(|&x| f.point_number(x)).collect()
        }),
        failures: vec![failure],
    })
}

/// Writes the report of a failed plan into `dir`, all or nothing: `report.json` and, when
/// the failure has a path, `path.svg`. Files of an earlier run there are replaced as one set.
/// `Ok(None)` for errors that are not plan failures ([`failed_json`]).
///
/// # Errors
/// [`ReportError`] for drawing or writing failures.
pub fn write_failed(
    s: &Scenario,
    e: &PipelineError,
    dir: &Path,
) -> Result<Option<Vec<PathBuf>>, ReportError> {
    let Some(report) = failed_json(s, e) else {
        return Ok(None);
    };
    let mut files = vec![("report.json", serde_json::to_string_pretty(&report)? + "\n")];
    if let Some((run, path)) = failed_path(e) {
        files.push(("path.svg", path_plot(s, run.method.name(), path)?));
    }
    write_files(dir, &files).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::{Approach, BodyApproach, LimitUse, PositionMargin, ToolTilt};

    /// Experiment 2's file (cm, deg), for its units.
    fn scenario() -> Scenario {
        crate::scenario::parse(
            include_str!("../../../scenarios/paper/general-obstacle.toml"),
            "general-obstacle.toml",
            "general-obstacle",
        )
        .expect("the paper's scenario")
    }

    /// A verification that fails every check at once: velocity and jerk over their limits,
    /// a joint beyond its position limits, the tool inside an obstacle, the arm clear of it
    /// (certified bound >= 0) but closer than the required clearance, the ground met and the
    /// arm possibly touching itself between samples.
    fn failing() -> Verification {
        let approach = Approach {
            clearance: -0.002,
            lower_bound: -0.0021,
            time: 0.5,
            obstacle: 1,
            link: None,
        };
        Verification {
            samples: 100,
            velocity: Some(LimitUse {
                joint: 1,
                segment: 2,
                time: 0.25,
                value: -2.5,
                limit: 2.0,
            }),
            acceleration: Some(LimitUse {
                joint: 0,
                segment: 0,
                time: 0.1,
                value: 0.5,
                limit: 1.0,
            }),
            jerk: Some(LimitUse {
                joint: 4,
                segment: 3,
                time: 1.5,
                value: 9.0,
                limit: 6.0,
            }),
            sampled_velocity_ratio: 1.2,
            sampled_acceleration_ratio: 0.5,
            tool: Some(approach),
            links: Some(Approach {
                clearance: 0.0006,
                lower_bound: 0.0004,
                time: 0.75,
                obstacle: 0,
                link: Some(2),
            }),
            required_clearance: 0.001,
            position_margin: Some(PositionMargin {
                joint: 3,
                segment: 1,
                time: 0.6,
                margin: -0.01,
            }),
            ground: Some(BodyApproach {
                slack: -0.003,
                lower_bound: -0.0031,
                time: 1.0,
                contact: Contact::Ground { piece: 1 },
            }),
            self_collision: Some(BodyApproach {
                slack: 0.001,
                lower_bound: -0.0002,
                time: 1.25,
                contact: Contact::SelfPair {
                    first: 0,
                    second: 3,
                },
            }),
            tool_tilt: Some(ToolTilt {
                tilt: 0.05,
                upper_bound: 0.06,
                time: 0.9,
                max_tilt: 2f64.to_radians(),
            }),
        }
    }

    #[test]
    fn the_json_failures_are_the_texts_findings_one_for_one() {
        let s = scenario();
        let v = failing();
        assert!(!v.within_limits() && !v.collision_free());
        let text = v.violations(s.units);
        let json = violation_failures(&s, &v);
        let kinds: Vec<&str> = json.iter().map(|f| f.kind.as_str()).collect();
        // The acceleration (ratio 0.5) passes; everything else fails, in one order.
        assert_eq!(
            kinds,
            [
                "velocity-limit",
                "jerk-limit",
                "position-limit",
                "tool-clearance",
                "arm-clearance",
                "ground-clearance",
                "self-collision",
                "tool-tilt"
            ]
        );
        let messages: Vec<&str> = json.iter().map(|f| f.message.as_str()).collect();
        assert_eq!(messages, text);
        // Each message speaks of its own check.
        for (kind, message) in kinds.iter().zip(&messages) {
            let word = match *kind {
                "velocity-limit" => "velocity",
                "jerk-limit" => "jerk",
                "position-limit" => "position limits",
                "tool-clearance" => "tool point",
                "arm-clearance" => "arm piece 3",
                "ground-clearance" => "the ground",
                "tool-tilt" => "the tool tilts 2.865 deg",
                _ => "itself",
            };
            assert!(message.contains(word), "{kind}: {message}");
        }
        // The arm clear of the obstacle but closer than required is a failure in both lists,
        // against the required clearance (cm), with the sampled clearance beside the bound.
        let arm = &json[4];
        assert_eq!(arm.evidence.as_deref(), Some("violated"));
        assert_eq!(arm.limit, Some(0.1));
        assert_eq!(arm.value, Some(0.04));
        assert_eq!(arm.sampled, Some(0.06));
        assert_eq!(arm.arm_piece, Some(3));
        assert_eq!(arm.obstacle_key.as_deref(), Some("obstacles[0]"));
        assert!(
            text[4].contains("closer than the required 0.100 cm"),
            "{}",
            text[4]
        );
        // The tool is inside: a collision with its depth.
        assert_eq!(json[3].evidence.as_deref(), Some("collision"));
        assert!(
            text[3].contains("inside `obstacles[1]` by 0.200 cm"),
            "{}",
            text[3]
        );
        // Rates in the file's units: |value| and limit in deg/s.
        assert_eq!(json[0].joint, Some(2));
        assert_eq!(json[0].segment, Some(3));
        assert_eq!(json[0].unit.as_deref(), Some("deg/s"));
        assert_eq!(json[0].value, Some(143.239));
        // The position limit: how far beyond (0.01 rad in deg), where and when.
        assert_eq!((json[2].joint, json[2].segment), (Some(4), Some(2)));
        assert_eq!((json[2].value, json[2].limit), (Some(0.573), Some(0.0)));
        assert_eq!(json[2].time, Some(0.6));
        assert!(
            text[2].ends_with("by 0.573 deg in segment 2 at t = 0.6000 s"),
            "{}",
            text[2]
        );
        // Ground and self: named pieces, the self pair inconclusive.
        assert_eq!(json[5].arm_piece, Some(2));
        assert_eq!(json[5].evidence.as_deref(), Some("collision"));
        assert_eq!(
            (json[6].arm_piece, json[6].other_arm_piece),
            (Some(1), Some(4))
        );
        assert_eq!(json[6].evidence.as_deref(), Some("inconclusive"));
    }

    #[test]
    fn a_check_that_reads_nan_fails_in_the_list_and_the_verdict() {
        let s = scenario();
        let mut v = failing();
        v.velocity = None;
        v.jerk = None;
        v.position_margin = None;
        v.tool = None;
        v.links = v.links.map(|a| Approach {
            lower_bound: f64::NAN,
            ..a
        });
        v.ground = None;
        v.self_collision = None;
        v.tool_tilt = None;
        assert!(v.within_limits());
        assert!(!v.collision_free());
        let json = violation_failures(&s, &v);
        assert_eq!(json.len(), 1);
        assert_eq!(json[0].kind, "arm-clearance");
        assert_eq!(v.violations(s.units).len(), 1);
    }

    /// A held approach that is undefined (the tool on the base axis with a pitch) is a tilt
    /// finding that says so, not an infinite angle.
    #[test]
    fn an_undefined_approach_is_a_tilt_finding_that_says_why() {
        let s = scenario();
        let mut v = failing();
        v.tool_tilt = v.tool_tilt.map(|t| ToolTilt {
            tilt: f64::INFINITY,
            upper_bound: f64::INFINITY,
            ..t
        });
        let json = violation_failures(&s, &v);
        let tilt = json
            .iter()
            .find(|f| f.kind == "tool-tilt")
            .expect("a tilt finding");
        assert!(tilt.message.contains("undefined"), "{}", tilt.message);
        assert!(!tilt.message.contains("inf"), "{}", tilt.message);
    }

    #[test]
    fn a_passing_verification_has_no_findings() {
        let s = scenario();
        let mut v = failing();
        v.velocity = None;
        v.jerk = None;
        v.position_margin = v
            .position_margin
            .map(|p| PositionMargin { margin: 0.1, ..p });
        v.tool = None;
        v.links = v.links.map(|a| Approach {
            lower_bound: 0.001,
            ..a
        });
        v.ground = None;
        v.self_collision = None;
        // A held tool within its tilt, at the allowance exactly.
        v.tool_tilt = v.tool_tilt.map(|t| ToolTilt {
            tilt: 0.01,
            upper_bound: t.max_tilt,
            ..t
        });
        assert!(v.within_limits() && v.collision_free());
        assert!(violation_failures(&s, &v).is_empty());
        assert!(v.violations(s.units).is_empty());
    }
}
