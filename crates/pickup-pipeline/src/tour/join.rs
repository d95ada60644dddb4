//! The legs and dwells of a tour joined into one trajectory, verified as a whole.

use glam::DVec3;
use quintic::Trajectory;

use super::{Leg, Node, TourError};
use crate::arm::ArmModel;
use crate::robot::Robot;
use crate::run::{Outcome, PlannerRun};
use crate::scenario::Scenario;
use crate::timing::{PathTiming, SegmentTiming};
use crate::verify::verify;

/// Largest difference (rad, rad/s, rad/s²) between the end of a leg and the start of the
/// next: they meet in one configuration, at rest (floating-point slack only).
pub const JOIN_TOLERANCE: f64 = 1e-9;

/// The whole tour as one trajectory.
#[derive(Debug, Clone)]
pub struct Joined {
    /// The tour as one outcome (its path, joints, timing, trajectory and the verification of
    /// the joined trajectory at every sample), as `plan`'s reports take it.
    pub outcome: Outcome,
    /// The leg (index into the tour's legs) of every trajectory segment; `None` for a dwell.
    pub segment_leg: Vec<Option<usize>>,
}

impl Joined {
    /// The leg (index) moving at time `t` (s), or the last leg before it for a dwell.
    #[must_use]
    pub fn leg_at(&self, t: f64) -> Option<usize> {
        let starts = self.outcome.trajectory.segment_starts();
        let seg = starts.partition_point(|&s| s <= t).saturating_sub(1);
        self.segment_leg[..=seg.min(self.segment_leg.len().saturating_sub(1))]
            .iter()
            .rev()
            .find_map(|l| *l)
    }
}

/// A segment at rest at `q` for `duration` (s) (a dwell).
fn rest_timing(from: usize, dof: usize, duration: f64) -> SegmentTiming {
    SegmentTiming {
        from,
        baseline: duration,
        joint_times: vec![duration; dof],
        duration,
        exact_joint_times: vec![duration; dof],
        exact_duration: duration,
        ga: Vec::new(),
        ga_missed: false,
    }
}

/// The largest gap between two joint vectors, with its joint.
pub(super) fn gap(a: &[f64], b: &[f64]) -> (usize, f64) {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold((0, 0.0), |m, (j, g)| if g > m.1 { (j, g) } else { m })
}

/// Joins `legs` (starting at rest at `q_home`) with a dwell of `dwell` s at every ball and
/// basket arrival into one trajectory, and verifies it at every sample with `model` (limits,
/// obstacles, ground, self).
///
/// # Errors
/// [`TourError::Disjoint`] when a leg does not start where and as the previous one ended,
/// trajectory or verification errors.
pub fn join(
    s: &Scenario,
    robot: &Robot,
    model: &ArmModel<'_>,
    q_home: &[f64],
    legs: &[Leg],
    dwell: f64,
) -> Result<Joined, TourError> {
    let dof = robot.dof();
    let zero = vec![0.0; dof];
    let (mut joints, mut path) = (vec![q_home.to_vec()], vec![s.task.start]);
    let (mut velocities, mut accelerations) = (vec![zero.clone()], vec![zero.clone()]);
    let (mut segments, mut segment_leg) = (Vec::new(), Vec::new());
    let (mut deviation, mut whole_arm, mut min_clearance) = (0.0f64, false, f64::INFINITY);
    let mut method = s.planner.method;
    for (k, leg) in legs.iter().enumerate() {
        if let Some(o) = &leg.outcome {
            let last = joints.last().map_or(&[][..], Vec::as_slice);
            for (a, b) in [
                (last, o.joints[0].as_slice()),
                (&zero[..], o.timing.velocities[0].as_slice()),
                (&zero[..], o.timing.accelerations[0].as_slice()),
            ] {
                let (joint, g) = gap(a, b);
                if g > JOIN_TOLERANCE {
                    return Err(TourError::Disjoint {
                        node: leg.from,
                        joint,
                        gap: g,
                        limit: JOIN_TOLERANCE,
                    });
                }
            }
            for (i, seg) in o.timing.segments.iter().enumerate() {
                segments.push(SegmentTiming {
                    from: joints.len() - 1,
                    ..seg.clone()
                });
                joints.push(o.joints[i + 1].clone());
                velocities.push(o.timing.velocities[i + 1].clone());
                accelerations.push(o.timing.accelerations[i + 1].clone());
                path.push(o.path[i + 1]);
                segment_leg.push(Some(k));
            }
            deviation = deviation.max(o.path_deviation);
            whole_arm |= o.whole_arm;
            min_clearance = min_clearance.min(o.planner.min_clearance);
            method = o.planner.method;
        }
        if dwell > 0.0 && matches!(leg.to, Node::Ball(_) | Node::Basket) {
            let q = joints.last().cloned().unwrap_or_default();
            let p = path.last().copied().unwrap_or(DVec3::ZERO);
            segments.push(rest_timing(joints.len() - 1, dof, dwell));
            joints.push(q);
            velocities.push(zero.clone());
            accelerations.push(zero.clone());
            path.push(p);
            segment_leg.push(None);
        }
    }
    let durations: Vec<f64> = segments.iter().map(|g| g.duration).collect();
    let trajectory = Trajectory::new(&joints, &durations, Some(&velocities), Some(&accelerations))?;
    let verification = verify(robot, &trajectory, model, s.output.sample_rate)?;
    let planner = PlannerRun::reached(
        method,
        path.clone(),
        min_clearance,
        apf_plan::Stats::default(),
    );
    Ok(Joined {
        outcome: Outcome {
            scenario: s.clone(),
            robot: robot.clone(),
            planner,
            path,
            joints,
            timing: PathTiming {
                segments,
                velocities,
                accelerations,
                spline: None,
                fallback: None,
            },
            trajectory,
            verification,
            path_deviation: deviation,
            whole_arm,
            // The legs name their own planners (the tour report); the joined motion has none.
            planner_used: crate::run::PlannerUsed::ToolPoint(method),
            replaced: None,
        },
        segment_leg,
    })
}
