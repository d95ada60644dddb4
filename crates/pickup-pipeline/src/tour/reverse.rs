//! Reversed legs: the time reverse of a verified leg from A to B is a motion from B to A of
//! the same duration (docs/TOUR.md, "Leg costs").
//!
//! If `q(t)`, `0 <= t <= T`, is a leg's joint motion, `r(t) = q(T - t)` passes the same
//! configurations in the opposite order, with `r' = -q'`, `r'' = q''`, `r''' = -q'''` at the
//! mirrored instant. Every check a leg passes is a function of the configuration (joint
//! ranges, whole-arm clearance of the obstacles, the ground with the tool tip allowed to
//! touch it near either end of the leg, self-collision) or of the magnitudes |v|, |a|,
//! |jerk| against limits that are magnitudes (Table 1 of docs/PAPER.md §2: the robot has
//! one limit per joint and quantity, the same in both directions). So the reverse meets
//! them all, and it starts and ends at rest exactly when the forward leg ends and starts at
//! rest, which is how consecutive legs of a tour meet ([`super::join::JOIN_TOLERANCE`]).
//! The lift-off of the forward leg is the descent of the reverse and the other way round;
//! both are over `task.approach_height`. A reversed leg is still verified on its own
//! ([`reverse`]) before a tour uses it, and the joined trajectory again.

use apf_plan::DistanceField;

use crate::run::{self, Outcome};
use crate::timing::{PathTiming, SegmentTiming};
use crate::verify::verify;

use super::join::JOIN_TOLERANCE;

/// `true` when `o` starts and ends at rest (velocity and acceleration of every joint within
/// [`JOIN_TOLERANCE`] of 0 at both ends): only such a leg is reversed.
#[must_use]
pub fn reversible(o: &Outcome) -> bool {
    let rest = |rows: &[Vec<f64>]| {
        [rows.first(), rows.last()]
            .into_iter()
            .all(|r| r.is_some_and(|r| r.iter().all(|x| x.abs() <= JOIN_TOLERANCE)))
    };
    rest(&o.timing.velocities) && rest(&o.timing.accelerations)
}

/// The leg `o` (from A to B) run backwards, from B to A, verified on its own at the leg's
/// sample rate with the whole-arm model of its scenario (the ground's touch points are the
/// leg's two ends, as [`run::plan_leg`] sets them): the path, joints, per-segment timing,
/// end states (velocities negated) and trajectory ([`quintic::Trajectory::reversed`]) all
/// reversed consistently, the deviation from the path measured again.
///
/// # Errors
/// Why the reverse could not be built or verified (a message, as a failed leg's reason).
pub fn reverse(o: &Outcome) -> Result<Outcome, String> {
    let trajectory = o
        .trajectory
        .reversed()
        .map_err(|e| format!("the reverse of its motion: {e}"))?;
    let mut scenario = o.scenario.clone();
    std::mem::swap(&mut scenario.task.start, &mut scenario.task.goal);
    // The model is rebuilt here (it is not `Sync`): as `run::plan_leg` builds it.
    let fields = run::obstacle_fields(&scenario.obstacles).map_err(|e| e.to_string())?;
    let (keys, ground) = run::split_obstacles(&scenario.obstacles);
    let refs: Vec<&dyn DistanceField> = keys.iter().map(|&i| fields[i].as_ref()).collect();
    let model =
        run::arm_model(&scenario, &o.robot, &refs, keys, ground).map_err(|e| e.to_string())?;
    let rate = scenario.output.sample_rate;
    let verification = verify(&o.robot, &trajectory, &model, rate).map_err(|e| e.to_string())?;
    let path: Vec<_> = o.path.iter().rev().copied().collect();
    let path_deviation =
        run::path_deviation(&o.robot, &trajectory, &path, rate).map_err(|e| e.to_string())?;
    let mut planner = o.planner.clone();
    planner.plan.path.reverse();
    let negated = |rows: &[Vec<f64>]| -> Vec<Vec<f64>> {
        rows.iter()
            .rev()
            .map(|r| r.iter().map(|x| -x).collect())
            .collect()
    };
    let timing = PathTiming {
        segments: o
            .timing
            .segments
            .iter()
            .rev()
            .enumerate()
            .map(|(from, s)| SegmentTiming { from, ..s.clone() })
            .collect(),
        velocities: negated(&o.timing.velocities),
        accelerations: o.timing.accelerations.iter().rev().cloned().collect(),
        spline: o.timing.spline,
        fallback: o.timing.fallback.clone(),
    };
    Ok(Outcome {
        scenario,
        robot: o.robot.clone(),
        planner,
        path,
        joints: o.joints.iter().rev().cloned().collect(),
        timing,
        trajectory,
        verification,
        path_deviation,
        whole_arm: o.whole_arm,
        planner_used: o.planner_used,
        replaced: o.replaced,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use crate::tour::{place, plan_one, tour_branch, tour_scenario, with_model};

    /// Two balls on both sides of a pole, the ground, the basket (cm).
    const FIELD: &str = "name = \"rev\"\n[units]\nlength = \"cm\"\n[robot]\n\
        preset = \"paper-5dof\"\n[task]\nbasket = [15, -40, 14]\n\
        [[obstacles]]\nshape = \"ground\"\n\
        [[obstacles]]\nshape = \"cylinder\"\ncenter = [42, 0, 10]\nradius = 1\nheight = 20\n\
        [[balls]]\nposition = [35, 20, 3.3]\n[[balls]]\nposition = [40, -15, 3.3]\n";

    /// Slack (m) of a tool point recomputed by FK against the place it should be at.
    const POINT_SLACK: f64 = 1e-9;

    /// Slack (rad) between the reverse's joints and the forward's at the mirrored instant.
    const JOINT_SLACK: f64 = 1e-9;

    #[test]
    fn a_reversed_leg_runs_the_planned_leg_backwards_and_verifies_on_its_own() {
        let s = crate::scenario::parse(FIELD, "rev.toml", "rev").expect("field");
        let spec = s.tour.as_ref().expect("tour");
        let base = tour_scenario(&s, spec);
        let (a, b) = (spec.balls[0], spec.balls[1]);
        let robot = Robot::from_spec(base.robot.as_ref().expect("robot")).expect("robot");
        let branch = tour_branch(&base, &robot);
        let h = spec.approach_height;
        let (pa, pb) = with_model(&base, &robot, |model| {
            (
                place(&base, &robot, model, branch, a, h).expect("place a"),
                place(&base, &robot, model, branch, b, h).expect("place b"),
            )
        })
        .expect("model");
        let fwd = plan_one(&base, &pa, &pb, h).0.expect("leg");
        assert!(reversible(&fwd));
        let rev = reverse(&fwd).expect("reverse");
        assert!(rev.verified(), "{:?}", rev.verification);
        assert_eq!(
            rev.trajectory.total_duration().to_bits(),
            fwd.trajectory.total_duration().to_bits()
        );
        assert_eq!((rev.scenario.task.start, rev.scenario.task.goal), (b, a));
        // Starts at rest over b, ends at rest over a (FK of the trajectory's own ends).
        let t = rev.trajectory.total_duration();
        for (time, at) in [(0.0, b), (t, a)] {
            let q = rev.trajectory.sample_at(time);
            let p = rev.robot.tool_position(&q.position).expect("fk");
            assert!((p - at).length() < POINT_SLACK, "{time}: {p} vs {at}");
            assert!(q.velocity.iter().all(|v| v.abs() <= JOIN_TOLERANCE));
        }
        // At mirrored instants, the same configurations and negated velocities.
        for k in 0..=50 {
            let time = t * f64::from(k) / 50.0;
            let (r, q) = (
                rev.trajectory.sample_at(time),
                fwd.trajectory.sample_at(t - time),
            );
            for j in 0..q.position.len() {
                assert!(
                    (r.position[j] - q.position[j]).abs() < JOINT_SLACK,
                    "{time}"
                );
                assert!(
                    (r.velocity[j] + q.velocity[j]).abs() < JOINT_SLACK,
                    "{time}"
                );
            }
        }
        // The tables agree with the reversed trajectory: point k's joints and velocity.
        let n = fwd.joints.len();
        assert_eq!(rev.joints.len(), n);
        assert_eq!(rev.path.len(), fwd.path.len());
        for k in 0..n {
            assert_eq!(rev.joints[k], fwd.joints[n - 1 - k]);
            assert_eq!(rev.path[k], fwd.path[n - 1 - k]);
            for j in 0..fwd.joints[0].len() {
                assert_eq!(
                    rev.timing.velocities[k][j].to_bits(),
                    (-fwd.timing.velocities[n - 1 - k][j]).to_bits()
                );
            }
        }
        for (k, seg) in rev.timing.segments.iter().enumerate() {
            assert_eq!(seg.from, k);
            assert_eq!(
                seg.duration.to_bits(),
                fwd.timing.segments[n - 2 - k].duration.to_bits()
            );
            assert_eq!(
                seg.duration.to_bits(),
                rev.trajectory.segments()[k].duration().to_bits()
            );
        }
    }
}
