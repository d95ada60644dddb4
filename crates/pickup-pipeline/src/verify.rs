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
//!   ([`apf_plan::certify::certify_interval`]). The obstacle channels (tool, arm) and the
//!   body channels (ground, self) are certified in two separate passes, so that halvings
//!   one needs do not change the other's samples.

use apf_plan::DistanceField;
use apf_plan::certify::{Certificate, IntervalSpec, Reading, Sample, certify_interval};
use glam::DVec3;
use quintic::Trajectory;

use crate::arm::{ArmModel, ArmReading, Contact};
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
    /// Smallest distance of any joint to its position limits over the trajectory (rad,
    /// exact; negative outside): `(joint, segment, margin)`.
    pub position_margin: Option<(usize, usize, f64)>,
    /// Closest approach to the ground (slack, see [`crate::arm`]); `None` without ground.
    pub ground: Option<BodyApproach>,
    /// Closest approach of two non-adjacent arm pieces (slack, see [`crate::arm`]); `None`
    /// when no pair is checked.
    pub self_collision: Option<BodyApproach>,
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

    /// Every joint within its velocity and acceleration limits.
    #[must_use]
    pub fn within_limits(&self) -> bool {
        self.max_velocity_ratio() <= 1.0 + LIMIT_SLACK
            && self.max_acceleration_ratio() <= 1.0 + LIMIT_SLACK
            && self.max_jerk_ratio() <= 1.0 + LIMIT_SLACK
            && self
                .position_margin
                .is_none_or(|(_, _, m)| m >= -dh_kin::LIMIT_TOLERANCE)
    }

    /// Tool and whole arm clear of the obstacles by the required margin, above the
    /// ground, and clear of itself, certified between samples.
    #[must_use]
    pub fn collision_free(&self) -> bool {
        self.tool
            .is_none_or(|a| a.lower_bound >= self.required_clearance)
            && self
                .links
                .is_none_or(|a| a.lower_bound >= self.required_clearance)
            && self.ground.is_none_or(|a| a.lower_bound >= 0.0)
            && self.self_collision.is_none_or(|a| a.lower_bound >= 0.0)
    }

    /// Human-readable violations (empty when the trajectory passes), in `units` at
    /// [`crate::display`] precision. A sampled penetration is a collision with its depth;
    /// "may touch" only where the samples are clear but the certified bound between them is
    /// inconclusive.
    #[must_use]
    pub fn violations(&self, units: Units) -> Vec<String> {
        let f = Format::new(units);
        let mut out = Vec::new();
        // Each rate limit: its name, its worst use, how its quantity prints.
        type Quantity = fn(&Format, f64) -> String;
        let rates: [(&str, Option<LimitUse>, Quantity); 3] = [
            ("velocity", self.velocity, Format::angular_velocity),
            (
                "acceleration",
                self.acceleration,
                Format::angular_acceleration,
            ),
            ("jerk", self.jerk, Format::angular_jerk),
        ];
        for (name, usage, quantity) in rates {
            if let Some(u) = usage.filter(|u| u.ratio() > 1.0 + LIMIT_SLACK) {
                out.push(format!(
                    "joint {} {name} {} exceeds its limit {} in segment {} at t = {}",
                    u.joint + 1,
                    quantity(&f, u.value.abs()),
                    quantity(&f, u.limit),
                    u.segment + 1,
                    display::time(u.time)
                ));
            }
        }
        if let Some((j, seg, m)) = self
            .position_margin
            .filter(|&(_, _, m)| m < -dh_kin::LIMIT_TOLERANCE)
        {
            out.push(format!(
                "joint {} leaves its position limits by {} in segment {}",
                j + 1,
                f.angle(-m),
                seg + 1
            ));
        }
        if let Some(c) = self
            .tool
            .filter(|c| c.lower_bound < self.required_clearance)
        {
            let (o, t) = (c.obstacle, display::time(c.time));
            let required = f.length(self.required_clearance);
            out.push(if c.clearance < 0.0 {
                format!(
                    "collision: the tool point is inside `obstacles[{o}]` by {} at t = {t} \
                     (required clearance {required})",
                    f.length(-c.clearance)
                )
            } else if c.clearance < self.required_clearance {
                format!(
                    "the tool point comes within {} of `obstacles[{o}]` at t = {t} (required \
                     clearance {required})",
                    f.length(c.clearance)
                )
            } else {
                format!(
                    "the tool point may come within {} of `obstacles[{o}]` between samples \
                     near t = {t} (sampled {}, required clearance {required}; the certified \
                     bound is inconclusive)",
                    f.length(c.lower_bound.max(0.0)),
                    f.length(c.clearance)
                )
            });
        }
        if let Some(c) = self
            .links
            .filter(|c| c.lower_bound < self.required_clearance)
        {
            let (o, t) = (c.obstacle, display::time(c.time));
            let piece = c.link.map_or(0, |i| i + 1);
            out.push(if c.clearance < 0.0 {
                format!(
                    "collision: arm piece {piece} (counted from the base) penetrates \
                     `obstacles[{o}]` by {} at t = {t}",
                    f.length(-c.clearance)
                )
            } else if c.clearance < self.required_clearance {
                format!(
                    "arm piece {piece} (counted from the base) comes within {} of \
                     `obstacles[{o}]` at t = {t}, closer than the required {}",
                    f.length(c.clearance),
                    f.length(self.required_clearance)
                )
            } else {
                format!(
                    "arm piece {piece} (counted from the base) may touch `obstacles[{o}]` \
                     between samples near t = {t} (required clearance {}, sampled clearance \
                     {}, certified bound {}: inconclusive)",
                    f.length(self.required_clearance),
                    f.length(c.clearance),
                    f.length(c.lower_bound)
                )
            });
        }
        for (what, approach) in [("the ground", self.ground), ("itself", self.self_collision)] {
            if let Some(c) = approach.filter(|c| c.lower_bound < 0.0) {
                out.push(if c.slack < 0.0 {
                    format!(
                        "collision: the arm meets {what} at t = {}: {} (by {})",
                        display::time(c.time),
                        c.contact.describe(),
                        f.length(-c.slack)
                    )
                } else {
                    format!(
                        "the arm may touch {what} between samples near t = {}: {} (sampled \
                         slack {}, certified bound {}: inconclusive)",
                        display::time(c.time),
                        c.contact.describe(),
                        f.length(c.slack),
                        f.length(c.lower_bound)
                    )
                });
            }
        }
        out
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

/// Most samples verification takes (and `trajectory.csv` holds).
pub const MAX_SAMPLES: usize = 500_000;

/// Most halvings of one sample interval when its certified bound is not conclusive.
pub const MAX_REFINE_DEPTH: u32 = 10;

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
}

impl ClearanceCheck<'_> {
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

    /// Both kinds of reading of configuration `q` at time `t`, from one FK.
    fn poses(&self, t: f64, q: &[f64]) -> Result<(Option<Pose>, Option<BodyPose>), VerifyError> {
        let tip = self.robot.tool_position(q)?;
        let mut arm = self.arm.borrow_mut();
        self.model.points_into(q, &mut arm)?;
        Ok((self.pose_of(t, tip, &arm), self.body_pose_of(t, &arm)))
    }

    /// Largest distance any arm point can travel between `ta` and `tb` (m).
    fn travel(&self, ta: f64, tb: f64) -> f64 {
        let starts = self.trajectory.segment_starts();
        let seg = |t: f64| starts.partition_point(|&s| s <= t).saturating_sub(1);
        let (sa, sb) = (
            seg(ta),
            seg(tb).min(self.peak_speed.len().saturating_sub(1)),
        );
        let speed: f64 = self
            .radii
            .iter()
            .enumerate()
            .map(|(j, r)| {
                r * self.peak_speed[sa..=sb.max(sa)]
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

    /// Certifies the interval between two poses (the tool and the arm against the required
    /// clearance), halving it at most `max_depth` times while a bound is below its
    /// requirement but the sampled clearances are above it.
    fn interval(&mut self, a: &Pose, b: &Pose, max_depth: u32) -> Result<(), VerifyError> {
        let spec = IntervalSpec {
            margins: [self.required, self.required],
            lipschitz: self.lipschitz,
            max_depth,
        };
        let [tool, links] =
            certify_interval(a, b, &spec, &mut |ta, tb| self.travel(ta, tb), &mut |t| {
                self.pose(t, &self.trajectory.sample_at(t).position)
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
        };
        let [ground, own] =
            certify_interval(a, b, &spec, &mut |ta, tb| self.travel(ta, tb), &mut |t| {
                self.body_pose(t, &self.trajectory.sample_at(t).position)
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
    let mut position_margin: Option<(usize, usize, f64)> = None;
    for (s, seg) in trajectory.segments().iter().enumerate() {
        let start = trajectory.segment_starts()[s];
        let mut speeds = Vec::with_capacity(seg.joints().len());
        for (j, q) in seg.joints().iter().enumerate() {
            let p = q.peaks();
            speeds.push(p.velocity.magnitude());
            let range = q.position_extrema();
            let (lo, hi) = (range.min.value, range.max.value);
            let limits = &robot.chain().joints()[j];
            let margin = (lo - limits.min).min(limits.max - hi);
            if position_margin.is_none_or(|(_, _, m)| margin < m) {
                position_margin = Some((j, s, margin));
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
    };
    let mut previous: Option<Pose> = None;
    let mut previous_body: Option<BodyPose> = None;
    for sample in &samples {
        for (j, (&v, &a)) in sample.velocity.iter().zip(&sample.acceleration).enumerate() {
            sampled_velocity_ratio = sampled_velocity_ratio.max(v.abs() / robot.max_velocity[j]);
            sampled_acceleration_ratio =
                sampled_acceleration_ratio.max(a.abs() / robot.max_acceleration[j]);
        }
        let (pose, body) = check.poses(sample.t, &sample.position)?;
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
    let (tool, links) = (check.tool, check.links);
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
    })
}
