//! Independent verification of an output trajectory.
//!
//! Nothing here trusts the timing: joint limits are checked on the exact extrema of every
//! quintic (ends plus the real roots of the next derivative), and clearance is checked at
//! every sample and bounded in between.
//!
//! - At a sample, the tool point's clearance is its distance to each obstacle; the arm's
//!   readings are those of the one whole-arm model the planners use too
//!   ([`crate::arm::ArmModel`]): the exact minimum along every straight piece of the arm (the
//!   D-H L-shapes between frames) minus the link radius, for every obstacle
//!   ([`apf_plan::certify::segment_minimum`]; the obstacles are convex), and the ground and
//!   self-collision slacks. Tool and arm must keep `planner.clearance`; the slacks must be
//!   >= 0.
//! - Between two samples, every arm point moves at most `T = dt * sum_j r_j * vmax_j`, where
//!   `vmax_j` is joint j's exact peak |velocity| over the segments the interval touches and
//!   `r_j` bounds the distance of any arm point beyond joint j from its axis. The distances
//!   are `L`-Lipschitz (`L` = 1 for the scene's obstacles; the slacks are scaled to be
//!   1-Lipschitz in the arm's travel), so a reading in between is at least
//!   `(c_a + c_b - L T) / 2`. Where that bound is inconclusive (below the requirement while
//!   both samples are above it) the interval is halved, up to [`MAX_REFINE_DEPTH`] times
//!   ([`apf_plan::certify::certify_interval`]), and at most [`MAX_REFINE_PROBES`] midpoint
//!   poses over the whole verification: past that budget an inconclusive interval keeps
//!   its (sound) bound, so the verdict can only grow more cautious, never wrong. An arm
//!   that touches something at exactly the requirement over a long stretch would otherwise
//!   take `2^MAX_REFINE_DEPTH` poses per sample interval (a fuzz case, the paper arm folded
//!   onto itself with `link_radius = 0`: a plan of 11.7 s, nine tenths of it here). The obstacle channels
//!   (tool, arm) and the body channels (ground, self) are certified in two separate passes,
//!   so that halvings one needs do not change the other's samples.
//! - A held tool ([`crate::arm::HeldTool`], `task.tool`): its tilt from the asked approach
//!   at every sample, and between two samples at most `(t_a + t_b + W) / 2`, where `W`
//!   bounds how far the approach can turn in between: the tool frame turns at most at
//!   `sum_j vmax_j` (revolute joints), and where the pitch tilts the asked approach away
//!   from the base axis it turns with the tool point's azimuth, at most `sin|pitch| v / r`
//!   (`v` the tool point's speed bound, `r` its least distance from the axis). Halved as
//!   the clearances are, certified on its own as the body channels are (from the same FK
//!   of every sample); it fails above `task.tool.max_tilt`.

use apf_plan::DistanceField;
use apf_plan::certify::{Certificate, IntervalSpec, Reading, Sample, certify_interval};
use glam::DVec3;
use quintic::Trajectory;

use crate::arm::{ArmModel, ArmReading, Contact, HeldTool};
use crate::display::{self, Format};
use crate::robot::Robot;
use crate::scenario::Units;
use crate::timing::LIMIT_SLACK;

/// The worst use of one limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitUse {
    /// Joint (0-based).
    pub joint: usize,
    /// Segment (0-based).
    pub segment: usize,
    /// Time from the trajectory start (s).
    pub time: f64,
    /// Signed peak value (rad/s or rad/s²).
    pub value: f64,
    /// The limit (rad/s or rad/s²).
    pub limit: f64,
}

impl LimitUse {
    /// `|value| / limit`.
    #[must_use]
    pub fn ratio(&self) -> f64 {
        self.value.abs() / self.limit
    }
}

/// The closest a joint comes to its position limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionMargin {
    /// Joint (0-based).
    pub joint: usize,
    /// Segment (0-based).
    pub segment: usize,
    /// Time of the extreme position from the trajectory start (s).
    pub time: f64,
    /// Distance to the nearer limit (rad; negative outside).
    pub margin: f64,
}

/// A closest approach to an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Clearance at the closest sample (m; negative inside).
    pub clearance: f64,
    /// Certified lower bound between samples (m).
    pub lower_bound: f64,
    /// Time of the closest sample (s).
    pub time: f64,
    /// Obstacle index.
    pub obstacle: usize,
    /// For links: link index (0 = base column); `None` for the tool point.
    pub link: Option<usize>,
}

/// Everything verification found.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Samples checked.
    pub samples: usize,
    /// Worst velocity use (exact extrema).
    pub velocity: Option<LimitUse>,
    /// Worst acceleration use (exact extrema).
    pub acceleration: Option<LimitUse>,
    /// Worst jerk use (exact extrema) over the joints that have a jerk limit.
    pub jerk: Option<LimitUse>,
    /// Largest |v| seen at the samples divided by its limit (a cross-check of the extrema).
    pub sampled_velocity_ratio: f64,
    /// Largest |a| seen at the samples divided by its limit.
    pub sampled_acceleration_ratio: f64,
    /// Tool-point closest approach; `None` without obstacles.
    pub tool: Option<Approach>,
    /// Whole-arm closest approach (capsules of the link radius); `None` without obstacles.
    pub links: Option<Approach>,
    /// Required clearance around the tool point and the whole arm's surface (m).
    pub required_clearance: f64,
    /// Smallest distance of any joint to its position limits over the trajectory (exact).
    pub position_margin: Option<PositionMargin>,
    /// Closest approach to the ground (slack, see [`crate::arm`]); `None` without ground.
    pub ground: Option<BodyApproach>,
    /// Closest approach of two non-adjacent arm pieces (slack, see [`crate::arm`]); `None`
    /// when no pair is checked.
    pub self_collision: Option<BodyApproach>,
    /// The tool's largest tilt from its held approach ([`crate::arm::HeldTool`]); `None`
    /// when the motion does not hold the tool.
    pub tool_tilt: Option<ToolTilt>,
}

/// The largest tilt of a held tool's approach axis along the motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolTilt {
    /// Largest tilt sampled (rad).
    pub tilt: f64,
    /// Certified upper bound of the tilt between samples (rad).
    pub upper_bound: f64,
    /// Time of the most tilted sample (s).
    pub time: f64,
    /// The most tilt allowed (rad, `task.tool.max_tilt`).
    pub max_tilt: f64,
}

/// A closest approach of the arm to the ground or to itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyApproach {
    /// Smallest slack sampled (m, scaled as [`crate::arm`] says; negative: violated).
    pub slack: f64,
    /// Certified lower bound of the slack between samples (m).
    pub lower_bound: f64,
    /// Time of the closest sample (s).
    pub time: f64,
    /// What was closest.
    pub contact: Contact,
}

impl Verification {
    /// Largest `|v| / vmax` over the trajectory.
    #[must_use]
    pub fn max_velocity_ratio(&self) -> f64 {
        self.velocity.map_or(0.0, |u| u.ratio())
    }

    /// Largest `|a| / amax` over the trajectory.
    #[must_use]
    pub fn max_acceleration_ratio(&self) -> f64 {
        self.acceleration.map_or(0.0, |u| u.ratio())
    }

    /// Largest `|jerk| / jmax` over the joints with a jerk limit (0 without any).
    #[must_use]
    pub fn max_jerk_ratio(&self) -> f64 {
        self.jerk.map_or(0.0, |u| u.ratio())
    }

    /// Every joint within its velocity, acceleration, jerk and position limits, and a held
    /// tool within its tilt: no limit among [`Self::findings`].
    #[must_use]
    pub fn within_limits(&self) -> bool {
        self.failed_checks().iter().all(|f| !f.check.is_limit())
    }

    /// Tool and whole arm clear of the obstacles by the required margin, above the
    /// ground, and clear of itself, certified between samples: no clearance among
    /// [`Self::findings`].
    #[must_use]
    pub fn collision_free(&self) -> bool {
        self.failed_checks().iter().all(|f| !f.check.is_clearance())
    }

    /// Every failed check, in one order (the rate limits, the position limits, the tool's
    /// clearance, the arm's, the ground, itself, the held tool's tilt), each with its data and its sentence in
    /// `units` at [`crate::display`] precision; empty exactly when [`Self::within_limits`]
    /// and [`Self::collision_free`] both hold. A sampled penetration is a collision with
    /// its depth; "may touch" only where the samples are clear but the certified bound
    /// between them is inconclusive. The arm, as the tool, fails below the required
    /// clearance (not only below 0).
    #[must_use]
    pub fn findings(&self, units: Units) -> Vec<Finding> {
        let f = Format::new(units);
        let mut out = self.failed_checks();
        for finding in &mut out {
            finding.message = finding.sentence(&f);
        }
        out
    }

    /// [`Self::findings`] without their sentences (empty `message`). A check whose value is
    /// NaN fails.
    pub(crate) fn failed_checks(&self) -> Vec<Finding> {
        let mut out = Vec::new();
        let rates = [
            (Check::Velocity, self.velocity, Quantity::AngularVelocity),
            (
                Check::Acceleration,
                self.acceleration,
                Quantity::AngularAcceleration,
            ),
            (Check::Jerk, self.jerk, Quantity::AngularJerk),
        ];
        for (check, usage, quantity) in rates {
            if let Some(u) = usage.filter(|u| above(u.ratio(), 1.0 + LIMIT_SLACK)) {
                out.push(Finding {
                    check,
                    evidence: Evidence::Violated,
                    quantity,
                    value: u.value.abs(),
                    limit: u.limit,
                    site: Site::Joint {
                        joint: u.joint,
                        segment: u.segment,
                        time: u.time,
                    },
                    message: String::new(),
                });
            }
        }
        if let Some(p) = self
            .position_margin
            .filter(|p| below(p.margin, -dh_kin::LIMIT_TOLERANCE))
        {
            out.push(Finding {
                check: Check::Position,
                evidence: Evidence::Violated,
                quantity: Quantity::Angle,
                value: -p.margin,
                limit: 0.0,
                site: Site::Joint {
                    joint: p.joint,
                    segment: p.segment,
                    time: p.time,
                },
                message: String::new(),
            });
        }
        let obstacles = [
            (Check::ToolClearance, self.tool),
            (Check::ArmClearance, self.links),
        ];
        for (check, approach) in obstacles {
            if let Some(c) = approach.filter(|c| below(c.lower_bound, self.required_clearance)) {
                out.push(Finding {
                    check,
                    evidence: evidence(c.clearance, self.required_clearance),
                    quantity: Quantity::Length,
                    value: c.lower_bound,
                    limit: self.required_clearance,
                    site: Site::Approach {
                        contact: Contact::Obstacle {
                            obstacle: c.obstacle,
                            piece: c.link,
                        },
                        time: c.time,
                        sampled: c.clearance,
                    },
                    message: String::new(),
                });
            }
        }
        let bodies = [
            (Check::Ground, self.ground),
            (Check::SelfCollision, self.self_collision),
        ];
        for (check, approach) in bodies {
            if let Some(c) = approach.filter(|c| below(c.lower_bound, 0.0)) {
                out.push(Finding {
                    check,
                    evidence: evidence(c.slack, 0.0),
                    quantity: Quantity::Length,
                    value: c.lower_bound,
                    limit: 0.0,
                    site: Site::Approach {
                        contact: c.contact,
                        time: c.time,
                        sampled: c.slack,
                    },
                    message: String::new(),
                });
            }
        }
        if let Some(t) = self
            .tool_tilt
            .filter(|t| above(t.upper_bound, t.max_tilt + TILT_SLACK))
        {
            out.push(Finding {
                check: Check::ToolTilt,
                evidence: if above(t.tilt, t.max_tilt + TILT_SLACK) {
                    Evidence::Violated
                } else {
                    Evidence::Inconclusive
                },
                quantity: Quantity::Angle,
                value: t.upper_bound,
                limit: t.max_tilt,
                site: Site::Tool {
                    time: t.time,
                    sampled: t.tilt,
                },
                message: String::new(),
            });
        }
        out
    }

    /// The sentences of [`Self::findings`] (empty when the trajectory passes).
    #[must_use]
    pub fn violations(&self, units: Units) -> Vec<String> {
        self.findings(units)
            .into_iter()
            .map(|finding| finding.message)
            .collect()
    }
}

/// `x` fails a lower limit: below it, or NaN.
fn below(x: f64, limit: f64) -> bool {
    x < limit || x.is_nan()
}

/// `x` fails an upper limit: above it, or NaN.
fn above(x: f64, limit: f64) -> bool {
    x > limit || x.is_nan()
}

/// How a failing clearance or slack whose smallest sampled value is `sampled` was
/// established against its requirement `required` (>= 0).
fn evidence(sampled: f64, required: f64) -> Evidence {
    if sampled < 0.0 {
        Evidence::Collision
    } else if sampled < required {
        Evidence::Violated
    } else {
        Evidence::Inconclusive
    }
}

/// Which check of [`Verification`] a [`Finding`] fails.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Check {
    /// A joint's peak |velocity| above its limit (exact extrema).
    Velocity,
    /// A joint's peak |acceleration| above its limit (exact extrema).
    Acceleration,
    /// A joint's peak |jerk| above its limit (exact extrema; joints with a jerk limit).
    Jerk,
    /// A joint beyond its position limits (exact extrema).
    Position,
    /// The tool point closer to an obstacle than the required clearance.
    ToolClearance,
    /// The whole arm's surface closer to an obstacle than the required clearance.
    ArmClearance,
    /// The arm's ground slack below 0.
    Ground,
    /// The slack of two non-adjacent arm pieces below 0.
    SelfCollision,
    /// A held tool's approach axis tilted beyond `task.tool.max_tilt` (certified between
    /// samples).
    ToolTilt,
}

impl Check {
    /// A limit of the motion: a joint's (velocity, acceleration, jerk, position) or the held
    /// tool's tilt; not a clearance.
    #[must_use]
    pub fn is_limit(self) -> bool {
        !self.is_clearance()
    }

    /// A clearance: the tool's or the arm's from the obstacles, the ground, itself.
    #[must_use]
    pub fn is_clearance(self) -> bool {
        matches!(
            self,
            Self::ToolClearance | Self::ArmClearance | Self::Ground | Self::SelfCollision
        )
    }

    /// Its key in `report.json` (`failures[].kind`): `velocity-limit`, `acceleration-limit`,
    /// `jerk-limit`, `position-limit`, `tool-clearance`, `arm-clearance`,
    /// `ground-clearance`, `self-collision`, `tool-tilt`.
    #[must_use]
    pub fn key(self) -> &'static str {
        match self {
            Self::Velocity => "velocity-limit",
            Self::Acceleration => "acceleration-limit",
            Self::Jerk => "jerk-limit",
            Self::Position => "position-limit",
            Self::ToolClearance => "tool-clearance",
            Self::ArmClearance => "arm-clearance",
            Self::Ground => "ground-clearance",
            Self::SelfCollision => "self-collision",
            Self::ToolTilt => "tool-tilt",
        }
    }
}

/// How a [`Finding`] was established.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Evidence {
    /// A clearance or slack is negative at a sample: a collision, with its depth.
    Collision,
    /// The checked value itself breaks the limit: an exact extremum beyond a joint limit, or
    /// a sampled clearance at or above 0 but below the required clearance.
    Violated,
    /// Every sample passes, but the certified bound between two of them does not (after
    /// [`MAX_REFINE_DEPTH`] halvings): the trajectory may break the requirement there.
    Inconclusive,
}

impl Evidence {
    /// Its key in `report.json` (`failures[].evidence`): `collision`, `violated`,
    /// `inconclusive`.
    #[must_use]
    pub fn key(self) -> &'static str {
        match self {
            Self::Collision => "collision",
            Self::Violated => "violated",
            Self::Inconclusive => "inconclusive",
        }
    }
}

/// The physical quantity of a [`Finding`]'s value and limit (SI inside).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Quantity {
    /// An angle (rad).
    Angle,
    /// An angular velocity (rad/s).
    AngularVelocity,
    /// An angular acceleration (rad/s²).
    AngularAcceleration,
    /// An angular jerk (rad/s³).
    AngularJerk,
    /// A length (m), or a slack of the arm model (m, scaled as [`crate::arm`] says).
    Length,
}

impl Quantity {
    /// `x` (SI) as text in `f`'s units with the unit, at [`crate::display`] precision.
    #[must_use]
    pub fn text(self, f: &Format, x: f64) -> String {
        match self {
            Self::Angle => f.angle(x),
            Self::AngularVelocity => f.angular_velocity(x),
            Self::AngularAcceleration => f.angular_acceleration(x),
            Self::AngularJerk => f.angular_jerk(x),
            Self::Length => f.length(x),
        }
    }

    /// `x` (SI) as a number in `f`'s units, rounded as [`Quantity::text`] prints it.
    #[must_use]
    pub fn number(self, f: &Format, x: f64) -> f64 {
        match self {
            Self::Length => f.length_number(x),
            _ => f.angle_number(x),
        }
    }

    /// The unit of [`Quantity::number`] in `f`'s units, ASCII (`deg/s^2`, `cm`).
    #[must_use]
    pub fn unit(self, f: &Format) -> String {
        let au = f.angle_unit();
        match self {
            Self::Angle => au.to_string(),
            Self::AngularVelocity => format!("{au}/s"),
            Self::AngularAcceleration => format!("{au}/s^2"),
            Self::AngularJerk => format!("{au}/s^3"),
            Self::Length => f.length_unit().to_string(),
        }
    }
}

/// Where and when a [`Finding`] happens.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Site {
    /// A joint limit: the joint and segment (0-based), and the time of the extremum (s).
    Joint {
        /// Joint (0-based).
        joint: usize,
        /// Segment (0-based).
        segment: usize,
        /// Time of the extremum from the trajectory start (s).
        time: f64,
    },
    /// A closest approach: what was closest, the time of the closest sample (s), and the
    /// clearance or slack sampled there (SI).
    Approach {
        /// What was closest (obstacle and arm piece, the ground, two arm pieces).
        contact: Contact,
        /// Time of the closest sample from the trajectory start (s).
        time: f64,
        /// Smallest clearance or slack at the samples (m).
        sampled: f64,
    },
    /// The held tool's orientation: the time of the most tilted sample (s) and its tilt
    /// (rad).
    Tool {
        /// Time of the most tilted sample from the trajectory start (s).
        time: f64,
        /// Largest tilt at the samples (rad).
        sampled: f64,
    },
}

impl Site {
    /// The time of the finding from the trajectory start (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        match *self {
            Self::Joint { time, .. } | Self::Approach { time, .. } | Self::Tool { time, .. } => {
                time
            }
        }
    }
}

/// One failed check of a [`Verification`], as data and as a sentence: the one list that the
/// console, `report.json`, `report.md`, `report.html`, `path.svg` and the tour all render
/// ([`Verification::findings`]), so that they cannot disagree.
///
/// `value` is what was checked against `limit`:
/// - rate limits: the peak |value| (fails above the limit by more than [`LIMIT_SLACK`]
///   relative);
/// - position limits: how far the joint goes beyond them (limit 0; fails above
///   [`dh_kin::LIMIT_TOLERANCE`]);
/// - tool and arm clearance: the certified lower bound between samples, against the required
///   clearance `planner.clearance` (fails below it: the required clearance is the contract,
///   for the arm as for the tool);
/// - ground and self: the certified lower bound of the slack, against 0 (fails below it);
/// - the held tool's tilt: the certified upper bound between samples, against
///   `task.tool.max_tilt` (fails above it by more than [`TILT_SLACK`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The check that fails.
    pub check: Check,
    /// How it was established.
    pub evidence: Evidence,
    /// The quantity of `value`, `limit` and a sampled clearance.
    pub quantity: Quantity,
    /// The value checked (SI, see the type's docs).
    pub value: f64,
    /// The limit it breaks (SI).
    pub limit: f64,
    /// Where and when.
    pub site: Site,
    /// The same as a sentence, in the units [`Verification::findings`] was given, at
    /// [`crate::display`] precision.
    pub message: String,
}

impl Finding {
    /// The sentence of a finding, from its data alone, in `f`'s units.
    fn sentence(&self, f: &Format) -> String {
        let q = |x: f64| self.quantity.text(f, x);
        let name = match self.check {
            Check::Velocity => "velocity",
            Check::Acceleration => "acceleration",
            Check::Jerk => "jerk",
            _ => "",
        };
        match self.site {
            Site::Joint {
                joint,
                segment,
                time,
            } => {
                let (j, s, t) = (joint + 1, segment + 1, display::time(time));
                if self.check == Check::Position {
                    format!(
                        "joint {j} leaves its position limits by {} in segment {s} at t = {t}",
                        q(self.value)
                    )
                } else {
                    format!(
                        "joint {j} {name} {} exceeds its limit {} in segment {s} at t = {t}",
                        q(self.value),
                        q(self.limit)
                    )
                }
            }
            Site::Tool { time, sampled } => {
                let t = display::time(time);
                if !sampled.is_finite() {
                    format!(
                        "the tool's held approach is undefined at t = {t}: the tool point is on \
                         the base axis, where a tool pitch (`task.tool.pitch`) has no azimuth to \
                         tilt away from"
                    )
                } else if self.evidence == Evidence::Violated {
                    format!(
                        "the tool tilts {} from its held approach at t = {t} (at most {} \
                         allowed, `task.tool.max_tilt`)",
                        q(sampled),
                        q(self.limit)
                    )
                } else {
                    format!(
                        "the tool may tilt {} from its held approach between samples near \
                         t = {t} (sampled {}, at most {} allowed; the certified bound is \
                         inconclusive)",
                        q(self.value),
                        q(sampled),
                        q(self.limit)
                    )
                }
            }
            Site::Approach {
                contact,
                time,
                sampled,
            } => {
                let t = display::time(time);
                match contact {
                    Contact::Obstacle { obstacle: o, piece } => {
                        if self.check == Check::ToolClearance {
                            self.tool_sentence(f, o, &t, sampled)
                        } else {
                            self.arm_sentence(f, o, piece.map_or(0, |i| i + 1), &t, sampled)
                        }
                    }
                    _ => {
                        let what = if self.check == Check::Ground {
                            "the ground"
                        } else {
                            "itself"
                        };
                        let contact = contact.describe();
                        if self.evidence == Evidence::Collision {
                            format!(
                                "collision: the arm meets {what} at t = {t}: {contact} (by {})",
                                q(-sampled)
                            )
                        } else {
                            format!(
                                "the arm may touch {what} between samples near t = {t}: \
                                 {contact} (sampled slack {}, certified bound {}: inconclusive)",
                                q(sampled),
                                q(self.value)
                            )
                        }
                    }
                }
            }
        }
    }

    /// The sentence of a tool-clearance finding near `obstacles[o]` at time `t`.
    fn tool_sentence(&self, f: &Format, o: usize, t: &str, sampled: f64) -> String {
        let required = f.length(self.limit);
        match self.evidence {
            Evidence::Collision => format!(
                "collision: the tool point is inside `obstacles[{o}]` by {} at t = {t} \
                 (required clearance {required})",
                f.length(-sampled)
            ),
            Evidence::Violated => format!(
                "the tool point comes within {} of `obstacles[{o}]` at t = {t} (required \
                 clearance {required})",
                f.length(sampled)
            ),
            Evidence::Inconclusive => format!(
                "the tool point may come within {} of `obstacles[{o}]` between samples near \
                 t = {t} (sampled {}, required clearance {required}; the certified bound is \
                 inconclusive)",
                f.length(self.value.max(0.0)),
                f.length(sampled)
            ),
        }
    }

    /// The sentence of an arm-clearance finding of arm piece `piece` (1-based) near
    /// `obstacles[o]` at time `t`.
    fn arm_sentence(&self, f: &Format, o: usize, piece: usize, t: &str, sampled: f64) -> String {
        match self.evidence {
            Evidence::Collision => format!(
                "collision: arm piece {piece} (counted from the base) penetrates \
                 `obstacles[{o}]` by {} at t = {t}",
                f.length(-sampled)
            ),
            Evidence::Violated => format!(
                "arm piece {piece} (counted from the base) comes within {} of \
                 `obstacles[{o}]` at t = {t}, closer than the required {}",
                f.length(sampled),
                f.length(self.limit)
            ),
            Evidence::Inconclusive => format!(
                "arm piece {piece} (counted from the base) may touch `obstacles[{o}]` \
                 between samples near t = {t} (required clearance {}, sampled clearance {}, \
                 certified bound {}: inconclusive)",
                f.length(self.limit),
                f.length(sampled),
                f.length(self.value)
            ),
        }
    }
}

/// Why verification could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VerifyError {
    /// Sampling failed.
    #[error("sampling: {0}")]
    Quintic(#[from] quintic::QuinticError),
    /// Forward kinematics failed.
    #[error("kinematics: {0}")]
    Kinematics(#[from] dh_kin::KinError),
    /// Sampling the whole trajectory would take too many samples.
    #[error(
        "a {duration} s trajectory sampled at {rate_hz} Hz needs more than {limit} samples; \
         lower `output.sample_rate`"
    )]
    TooManySamples {
        /// Trajectory duration (s).
        duration: f64,
        /// Sample rate (Hz).
        rate_hz: f64,
        /// Most samples verified.
        limit: usize,
    },
}

/// Clearances of one configuration at its time: the tool point's (tagged with the obstacle)
/// and the arm's (tagged with the obstacle and the arm piece), in that order.
type Pose = Sample<(usize, Option<usize>), 2>;

/// The ground and self-collision slacks of one configuration (arm.rs), in that order; a
/// channel that does not apply reads `+inf`.
type BodyPose = Sample<Option<Contact>, 2>;

/// A tilt's tolerance above `task.tool.max_tilt` (rad): rounding of the approach axis.
pub const TILT_SLACK: f64 = 1e-9;

/// The held tool's tilt of one configuration: `-tilt` (rad) as the one channel's
/// "clearance", so that [`certify_interval`] bounds it from above.
type TiltPose = Sample<(), 1>;

/// The readings of one configuration: obstacles, body slacks, the held tool's tilt.
type Poses = (Option<Pose>, Option<BodyPose>, Option<TiltPose>);

/// Most samples verification takes (and `trajectory.csv` holds).
pub const MAX_SAMPLES: usize = 500_000;

/// Most halvings of one sample interval when its certified bound is not conclusive.
pub const MAX_REFINE_DEPTH: u32 = 10;

/// Most midpoint poses the halvings of one verification take over all its intervals and
/// both passes (twice [`MAX_SAMPLES`]); past it an inconclusive interval keeps its bound.
pub const MAX_REFINE_PROBES: u64 = 2 * MAX_SAMPLES as u64;

struct ClearanceCheck<'a> {
    robot: &'a Robot,
    trajectory: &'a Trajectory,
    model: &'a ArmModel<'a>,
    required: f64,
    /// Largest Lipschitz constant of the obstacles' fields.
    lipschitz: f64,
    /// Per joint: bound on the distance of any arm point beyond it from its axis (m).
    radii: Vec<f64>,
    /// Scratch for the arm's polyline of one pose (m), reused by every pose.
    arm: std::cell::RefCell<Vec<DVec3>>,
    /// Per segment, per joint: exact peak |velocity| (rad/s).
    peak_speed: Vec<Vec<f64>>,
    tool: Option<Approach>,
    links: Option<Approach>,
    ground: Option<BodyApproach>,
    self_collision: Option<BodyApproach>,
    tool_tilt: Option<ToolTilt>,
    /// Midpoint poses left to the halvings ([`MAX_REFINE_PROBES`]).
    probes_left: std::cell::Cell<u64>,
}

impl ClearanceCheck<'_> {
    /// Takes one midpoint pose from the budget; false once it is spent.
    fn spend_probe(&self) -> bool {
        let left = self.probes_left.get();
        self.probes_left.set(left.saturating_sub(1));
        left > 0
    }

    fn pose(&self, t: f64, q: &[f64]) -> Result<Option<Pose>, VerifyError> {
        let tip = self.robot.tool_position(q)?;
        let mut arm = self.arm.borrow_mut();
        self.model.points_into(q, &mut arm)?;
        Ok(self.pose_of(t, tip, &arm))
    }

    /// The obstacle readings of the arm polyline `arm` with tool point `tip` at time `t`.
    fn pose_of(&self, t: f64, tip: DVec3, arm: &[DVec3]) -> Option<Pose> {
        // Both readings only name obstacles.
        let tag = |r: ArmReading| match r.contact {
            Contact::Obstacle { obstacle, piece } => (r.value, obstacle, piece),
            _ => (r.value, 0, None),
        };
        let tool = self.model.point_reading(tip).map(tag);
        let link = self.model.obstacle_reading(arm).map(tag);
        tool.zip(link).map(|(tool, link)| Pose {
            t,
            readings: [
                Reading {
                    clearance: tool.0,
                    tag: (tool.1, None),
                },
                Reading {
                    clearance: link.0,
                    tag: (link.1, link.2),
                },
            ],
        })
    }

    fn body_pose(&self, t: f64, q: &[f64]) -> Result<Option<BodyPose>, VerifyError> {
        let mut arm = self.arm.borrow_mut();
        self.model.points_into(q, &mut arm)?;
        Ok(self.body_pose_of(t, &arm))
    }

    /// The ground and self readings of the arm polyline `arm` at time `t`.
    fn body_pose_of(&self, t: f64, arm: &[DVec3]) -> Option<BodyPose> {
        let (ground, own) = (self.model.ground_reading(arm), self.model.self_reading(arm));
        if ground.is_none() && own.is_none() {
            return None;
        }
        let reading = |r: Option<ArmReading>| Reading {
            clearance: r.map_or(f64::INFINITY, |r| r.value),
            tag: r.map(|r| r.contact),
        };
        Some(BodyPose {
            t,
            readings: [reading(ground), reading(own)],
        })
    }

    /// Every kind of reading of configuration `q` at time `t` (the held tool's tilt where it
    /// is held), from one FK of the tool.
    fn poses(&self, t: f64, q: &[f64]) -> Result<Poses, VerifyError> {
        let tool = self.robot.chain().fk(q)?;
        let mut arm = self.arm.borrow_mut();
        self.model.points_into(q, &mut arm)?;
        Ok((
            self.pose_of(t, tool.translation, &arm),
            self.body_pose_of(t, &arm),
            self.model
                .held_tool()
                .map(|held| Self::tilt_pose_of(held, t, &tool)),
        ))
    }

    /// The first and last segment (0-based) that `ta..tb` touches.
    fn segments_of(&self, ta: f64, tb: f64) -> (usize, usize) {
        let starts = self.trajectory.segment_starts();
        let seg = |t: f64| starts.partition_point(|&s| s <= t).saturating_sub(1);
        let sa = seg(ta);
        (
            sa,
            seg(tb).min(self.peak_speed.len().saturating_sub(1)).max(sa),
        )
    }

    /// Largest distance any arm point can travel between `ta` and `tb` (m).
    fn travel(&self, ta: f64, tb: f64) -> f64 {
        let (sa, sb) = self.segments_of(ta, tb);
        let speed: f64 = self
            .radii
            .iter()
            .enumerate()
            .map(|(j, r)| {
                r * self.peak_speed[sa..=sb]
                    .iter()
                    .map(|s| s[j])
                    .fold(0.0, f64::max)
            })
            .sum();
        speed * (tb - ta).abs()
    }

    fn record(slot: &mut Option<Approach>, t: f64, d: f64, bound: f64, o: usize, l: Option<usize>) {
        let cur = slot.get_or_insert(Approach {
            clearance: d,
            lower_bound: bound,
            time: t,
            obstacle: o,
            link: l,
        });
        if d < cur.clearance {
            cur.clearance = d;
            cur.time = t;
            cur.obstacle = o;
            cur.link = l;
        }
        cur.lower_bound = cur.lower_bound.min(bound);
    }

    fn record_body(slot: &mut Option<BodyApproach>, c: &Certificate<Option<Contact>>) {
        let Some(contact) = c.tag else {
            return;
        };
        let cur = slot.get_or_insert(BodyApproach {
            slack: c.minimum,
            lower_bound: c.lower_bound,
            time: c.at,
            contact,
        });
        if c.minimum < cur.slack {
            cur.slack = c.minimum;
            cur.time = c.at;
            cur.contact = contact;
        }
        cur.lower_bound = cur.lower_bound.min(c.lower_bound);
    }

    /// The tilt pose of configuration `q` at time `t`.
    fn tilt_pose(&self, held: HeldTool, t: f64, q: &[f64]) -> Result<TiltPose, VerifyError> {
        Ok(Self::tilt_pose_of(held, t, &self.robot.chain().fk(q)?))
    }

    /// The tilt pose of the tool frame `tool` at time `t`.
    fn tilt_pose_of(held: HeldTool, t: f64, tool: &glam::DAffine3) -> TiltPose {
        TiltPose {
            t,
            readings: [Reading {
                clearance: -held.tilt(tool),
                tag: (),
            }],
        }
    }

    /// How far (rad) the tool's approach can turn from the asked one between `ta` and `tb`:
    /// the tool frame turns at most at `sum_j vmax_j` (every joint is revolute), and the
    /// asked approach, where the pitch tilts it away from the base axis, turns with the tool
    /// point's azimuth, at most `sin|pitch| v / r` (`v` the tool point's speed bound, `r` its
    /// least distance from the base axis over the interval, from both ends; unbounded, `pi`,
    /// where that may reach the axis).
    fn tilt_travel(&self, held: HeldTool, ta: f64, tb: f64) -> f64 {
        let (sa, sb) = self.segments_of(ta, tb);
        let turn: f64 = (0..self.radii.len())
            .map(|j| {
                self.peak_speed[sa..=sb]
                    .iter()
                    .map(|s| s[j])
                    .fold(0.0, f64::max)
            })
            .sum::<f64>()
            * (tb - ta).abs();
        if held.pitch == 0.0 {
            return turn;
        }
        let travel = self.travel(ta, tb);
        let radius = |t: f64| {
            self.robot
                .tool_position(&self.trajectory.position_at(t))
                .map_or(f64::NAN, |p| p.truncate().length())
        };
        let r = radius(ta).min(radius(tb)) - 0.5 * travel;
        if r.is_nan() || r <= 0.0 {
            return std::f64::consts::PI;
        }
        turn + held.pitch.sin().abs() * travel / r
    }

    /// As [`ClearanceCheck::interval`] for the held tool's tilt (bounded from above by its
    /// turn, [`ClearanceCheck::tilt_travel`]), certified on its own as the body slacks are.
    fn tilt_interval(
        &mut self,
        held: HeldTool,
        a: &TiltPose,
        b: &TiltPose,
        max_depth: u32,
    ) -> Result<(), VerifyError> {
        let spec = IntervalSpec {
            margins: [-held.max_tilt],
            lipschitz: 1.0,
            max_depth,
            stop_at_failure: false,
        };
        let [c] = certify_interval(
            a,
            b,
            &spec,
            &mut |ta, tb| self.tilt_travel(held, ta, tb),
            &mut |t| {
                if !self.spend_probe() {
                    return Ok(None);
                }
                self.tilt_pose(held, t, &self.trajectory.position_at(t))
                    .map(Some)
            },
        )?;
        let worst = self.tool_tilt.get_or_insert(ToolTilt {
            tilt: 0.0,
            upper_bound: 0.0,
            time: 0.0,
            max_tilt: held.max_tilt,
        });
        // `-minimum` is the interval's largest sampled tilt (NaN as `+inf`).
        if -c.minimum > worst.tilt || c.minimum.is_nan() {
            worst.tilt = -c.minimum;
            worst.time = c.at;
        }
        worst.upper_bound = worst.upper_bound.max(-c.lower_bound);
        Ok(())
    }

    /// Certifies the interval between two poses (the tool and the arm against the required
    /// clearance), halving it at most `max_depth` times while a bound is below its
    /// requirement but the sampled clearances are above it.
    fn interval(&mut self, a: &Pose, b: &Pose, max_depth: u32) -> Result<(), VerifyError> {
        let spec = IntervalSpec {
            margins: [self.required, self.required],
            lipschitz: self.lipschitz,
            max_depth,
            stop_at_failure: false,
        };
        let [tool, links] =
            certify_interval(a, b, &spec, &mut |ta, tb| self.travel(ta, tb), &mut |t| {
                if !self.spend_probe() {
                    return Ok(None);
                }
                self.pose(t, &self.trajectory.position_at(t))
            })?;
        for (slot, c) in [(&mut self.tool, tool), (&mut self.links, links)] {
            Self::record(slot, c.at, c.minimum, c.lower_bound, c.tag.0, c.tag.1);
        }
        Ok(())
    }

    /// As [`ClearanceCheck::interval`] for the ground and self slacks (1-Lipschitz in the
    /// arm's travel, required >= 0), certified on their own so that their halvings do not
    /// change the obstacle channels' samples.
    fn body_interval(
        &mut self,
        a: &BodyPose,
        b: &BodyPose,
        max_depth: u32,
    ) -> Result<(), VerifyError> {
        let spec = IntervalSpec {
            margins: [0.0, 0.0],
            lipschitz: 1.0,
            max_depth,
            stop_at_failure: false,
        };
        let [ground, own] =
            certify_interval(a, b, &spec, &mut |ta, tb| self.travel(ta, tb), &mut |t| {
                if !self.spend_probe() {
                    return Ok(None);
                }
                self.body_pose(t, &self.trajectory.position_at(t))
            })?;
        Self::record_body(&mut self.ground, &ground);
        Self::record_body(&mut self.self_collision, &own);
        Ok(())
    }
}

/// Verifies `trajectory` for `robot` among `obstacles`, sampled at `rate_hz`.
///
/// # Errors
/// [`VerifyError`] when sampling or kinematics reject the input.
pub fn verify(
    robot: &Robot,
    trajectory: &Trajectory,
    model: &ArmModel<'_>,
    rate_hz: f64,
) -> Result<Verification, VerifyError> {
    verify_with_probes(robot, trajectory, model, rate_hz, MAX_REFINE_PROBES)
}

/// [`verify`] with at most `probes` midpoint poses for the halvings of inconclusive
/// intervals (instead of [`MAX_REFINE_PROBES`]); 0 certifies from the samples alone.
///
/// # Errors
/// As [`verify`].
pub fn verify_with_probes(
    robot: &Robot,
    trajectory: &Trajectory,
    model: &ArmModel<'_>,
    rate_hz: f64,
    probes: u64,
) -> Result<Verification, VerifyError> {
    let required_clearance = model.clearance();
    let expected = trajectory.total_duration() * rate_hz;
    if expected.is_nan() || expected > MAX_SAMPLES as f64 {
        return Err(VerifyError::TooManySamples {
            duration: trajectory.total_duration(),
            rate_hz,
            limit: MAX_SAMPLES,
        });
    }
    let mut velocity: Option<LimitUse> = None;
    let mut acceleration: Option<LimitUse> = None;
    let mut jerk: Option<LimitUse> = None;
    let mut peak_speed = Vec::with_capacity(trajectory.segments().len());
    let mut position_margin: Option<PositionMargin> = None;
    for (s, seg) in trajectory.segments().iter().enumerate() {
        let start = trajectory.segment_starts()[s];
        let mut speeds = Vec::with_capacity(seg.joints().len());
        for (j, q) in seg.joints().iter().enumerate() {
            let p = q.peaks();
            speeds.push(p.velocity.magnitude());
            let range = q.position_extrema();
            let (lo, hi) = (range.min.value, range.max.value);
            let limits = &robot.chain().joints()[j];
            let (margin, at) = if lo - limits.min <= limits.max - hi {
                (lo - limits.min, range.min.time)
            } else {
                (limits.max - hi, range.max.time)
            };
            if position_margin.is_none_or(|p| margin < p.margin) {
                position_margin = Some(PositionMargin {
                    joint: j,
                    segment: s,
                    time: start + at,
                    margin,
                });
            }
            for (slot, ext, limit) in [
                (&mut velocity, p.velocity, robot.max_velocity[j]),
                (&mut acceleration, p.acceleration, robot.max_acceleration[j]),
            ] {
                let candidate = LimitUse {
                    joint: j,
                    segment: s,
                    time: start + ext.time,
                    value: ext.value,
                    limit,
                };
                if slot.is_none_or(|u| candidate.ratio() > u.ratio()) {
                    *slot = Some(candidate);
                }
            }
            if let Some(limit) = robot.max_jerk[j] {
                let candidate = LimitUse {
                    joint: j,
                    segment: s,
                    time: start + p.jerk.time,
                    value: p.jerk.value,
                    limit,
                };
                if jerk.is_none_or(|u| candidate.ratio() > u.ratio()) {
                    jerk = Some(candidate);
                }
            }
        }
        peak_speed.push(speeds);
    }

    let samples = trajectory.sample(rate_hz)?;
    let mut sampled_velocity_ratio = 0.0f64;
    let mut sampled_acceleration_ratio = 0.0f64;
    let mut check = ClearanceCheck {
        robot,
        trajectory,
        model,
        required: required_clearance,
        lipschitz: model
            .obstacles()
            .iter()
            .map(|o| o.lipschitz())
            .fold(0.0, f64::max),
        radii: robot.chain().axis_radii(),
        arm: std::cell::RefCell::new(Vec::with_capacity(2 * robot.dof() + 1)),
        peak_speed,
        tool: None,
        links: None,
        ground: None,
        self_collision: None,
        tool_tilt: None,
        probes_left: std::cell::Cell::new(probes),
    };
    let mut previous: Option<Pose> = None;
    let mut previous_body: Option<BodyPose> = None;
    let mut previous_tilt: Option<TiltPose> = None;
    for sample in &samples {
        for (j, (&v, &a)) in sample.velocity.iter().zip(&sample.acceleration).enumerate() {
            sampled_velocity_ratio = sampled_velocity_ratio.max(v.abs() / robot.max_velocity[j]);
            sampled_acceleration_ratio =
                sampled_acceleration_ratio.max(a.abs() / robot.max_acceleration[j]);
        }
        let (pose, body, tilt) = check.poses(sample.t, &sample.position)?;
        if let (Some(tilt), Some(held)) = (tilt, model.held_tool()) {
            match &previous_tilt {
                Some(prev) => check.tilt_interval(held, prev, &tilt, MAX_REFINE_DEPTH)?,
                None => check.tilt_interval(held, &tilt, &tilt, 0)?,
            }
            previous_tilt = Some(tilt);
        }
        if let Some(body) = body {
            match &previous_body {
                Some(prev) => check.body_interval(prev, &body, MAX_REFINE_DEPTH)?,
                None => check.body_interval(&body, &body, 0)?,
            }
            previous_body = Some(body);
        }
        let Some(pose) = pose else {
            continue;
        };
        match &previous {
            Some(prev) => check.interval(prev, &pose, MAX_REFINE_DEPTH)?,
            None => check.interval(&pose, &pose, 0)?,
        }
        previous = Some(pose);
    }
    let (tool, links, tool_tilt) = (check.tool, check.links, check.tool_tilt);
    let (ground, self_collision) = (check.ground, check.self_collision);
    Ok(Verification {
        samples: samples.len(),
        velocity,
        acceleration,
        jerk,
        sampled_velocity_ratio,
        sampled_acceleration_ratio,
        tool,
        links,
        required_clearance,
        position_margin,
        ground,
        self_collision,
        tool_tilt,
    })
}
