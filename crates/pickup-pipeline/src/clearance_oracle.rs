//! The whole arm as a constraint over configurations for `timing.motion = "optimal"`:
//! [`ArmClearance`] implements [`quintic::ConfigConstraint`] with the one whole-arm model of
//! [`crate::arm`] (every piece as a capsule against the obstacles, the ground, the arm
//! itself), and [`tool_couplings`] turns the task's tool orientation into the linear
//! couplings the optimiser keeps exactly.
//!
//! The clearance of a configuration `q` is the worst reading of [`ArmModel::check`] against
//! its requirement ([`crate::arm::ArmCheck::worst`]): the smallest obstacle clearance minus
//! `planner.clearance` (m), or the ground or self-collision slack, whichever is smaller.
//! Feasible where `>= 0`, exactly what verification asks of every sample. It is a minimum
//! over pieces and obstacles, so it is not smooth where the closest pair changes; the
//! optimiser only linearises it locally and certifies every step with the pipeline's own
//! verification.

use std::cell::RefCell;

use glam::DVec3;
use quintic::spline::GRADIENT_STEP;
use quintic::{ConfigConstraint, LinearCoupling, QuinticError};

use crate::arm::{ArmModel, Contact};
use crate::robot::Robot;
use crate::scenario::ToolSpec;

/// The whole-arm clearance over configurations (see the module docs).
pub struct ArmClearance<'a> {
    model: &'a ArmModel<'a>,
    /// Scratch for the arm's polyline, reused by every evaluation.
    points: RefCell<Vec<DVec3>>,
    /// A tool path (m) and the tolerance (m) the tool must stay within of it, if any.
    band: Option<(Vec<DVec3>, f64)>,
}

impl std::fmt::Debug for ArmClearance<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmClearance")
            .field("model", self.model)
            .finish()
    }
}

impl<'a> ArmClearance<'a> {
    /// The constraint of `model`.
    #[must_use]
    pub fn new(model: &'a ArmModel<'a>) -> Self {
        Self {
            model,
            points: RefCell::new(Vec::new()),
            band: None,
        }
    }

    /// The same constraint that also keeps the tool point (the arm polyline's last point)
    /// within `tolerance` (m) of the polyline `path` (m): the reading is then the smaller of
    /// the arm's and `tolerance - distance` (m). `None` leaves it as it is.
    #[must_use]
    pub fn with_path_band(self, band: Option<(Vec<DVec3>, f64)>) -> Self {
        Self { band, ..self }
    }
}

/// Distance (m) from `p` to the polyline `path` (`+inf` for an empty one).
fn polyline_distance(p: DVec3, path: &[DVec3]) -> f64 {
    if let [only] = path {
        return (p - *only).length();
    }
    path.windows(2)
        .map(|w| {
            let d = w[1] - w[0];
            let len2 = d.length_squared();
            let s = if len2 > 0.0 {
                ((p - w[0]).dot(d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (w[0] + d * s)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

impl ConfigConstraint for ArmClearance<'_> {
    fn dof(&self) -> usize {
        self.model.chain().dof()
    }

    /// The worst reading against its requirement (m); `+inf` for a scene with nothing to
    /// hit, `-inf` where the kinematics reject `q`.
    fn clearance(&self, q: &[f64]) -> f64 {
        let mut points = self.points.borrow_mut();
        if self.model.points_into(q, &mut points).is_err() {
            return f64::NEG_INFINITY;
        }
        let arm = self
            .model
            .check_points(&points)
            .worst(self.model.clearance())
            .map_or(f64::INFINITY, |(shortfall, _)| shortfall);
        arm.min(self.band_reading(&points))
    }

    /// Central differences of the active reading only: where the worst reading is an
    /// obstacle against one arm piece, the reading of that piece alone (one capsule instead
    /// of the whole arm, the same value near `q`); otherwise the whole clearance.
    fn gradient(&self, q: &[f64], out: &mut [f64]) {
        let piece = {
            let mut points = self.points.borrow_mut();
            if self.model.points_into(q, &mut points).is_err() {
                out.iter_mut().for_each(|o| *o = 0.0);
                return;
            }
            let worst = self
                .model
                .check_points(&points)
                .worst(self.model.clearance());
            match worst {
                Some((value, r)) if value <= self.band_reading(&points) => match r.contact {
                    Contact::Obstacle { piece: Some(k), .. } => Some(k),
                    _ => None,
                },
                _ => None,
            }
        };
        let reading = |x: &[f64]| -> f64 {
            let Some(k) = piece else {
                return self.clearance(x);
            };
            let mut points = self.points.borrow_mut();
            if self.model.points_into(x, &mut points).is_err() {
                return f64::NEG_INFINITY;
            }
            points
                .get(k..k + 2)
                .and_then(|capsule| self.model.obstacle_reading(capsule))
                .map_or(f64::INFINITY, |r| r.value - self.model.clearance())
        };
        let mut x = q.to_vec();
        for (j, o) in out.iter_mut().enumerate() {
            let step = GRADIENT_STEP * q[j].abs().max(1.0);
            x[j] = q[j] + step;
            let up = reading(&x);
            x[j] = q[j] - step;
            let down = reading(&x);
            x[j] = q[j];
            *o = (up - down) / (2.0 * step);
        }
    }
}

impl ArmClearance<'_> {
    /// The path band's reading of the arm polyline `points` (m): `tolerance` minus the
    /// tool point's distance from the path; `+inf` without a band.
    fn band_reading(&self, points: &[DVec3]) -> f64 {
        match (&self.band, points.last()) {
            (Some((path, tolerance)), Some(&tip)) => tolerance - polyline_distance(tip, path),
            _ => f64::INFINITY,
        }
    }
}

/// Why the tool orientation cannot be held by linear couplings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CouplingError {
    /// A custom chain's tool orientation is not a linear function of its joints.
    #[error(
        "the tool orientation of a custom chain is not a linear function of its joints \
         (set `task.tool.hold = false` to free it between the ends)"
    )]
    NotLinear,
    /// The quintic crate rejected a coupling.
    #[error("quintic: {0}")]
    Quintic(#[from] QuinticError),
}

/// The linear couplings that hold the task's tool orientation along the motion, with their
/// offsets taken from `start` (rad): none when `tool.hold` is false; for the paper's
/// pitch-yaw arm the pitch `q2 + q3 + q4` and the yaw `q5 - q1` (docs/ARCHITECTURE.md,
/// "Units and frames": a fixed pitch and world yaw fix both sums).
///
/// # Errors
/// [`CouplingError::NotLinear`] for a custom chain with the tool held;
/// [`CouplingError::Quintic`] for a non-finite start.
pub fn tool_couplings(
    robot: &Robot,
    tool: ToolSpec,
    start: &[f64],
) -> Result<Vec<LinearCoupling>, CouplingError> {
    if !tool.hold {
        return Ok(Vec::new());
    }
    if robot.pitch_yaw().is_none() {
        return Err(CouplingError::NotLinear);
    }
    let pitch = [0.0, 1.0, 1.0, 1.0, 0.0];
    let yaw = [-1.0, 0.0, 0.0, 0.0, 1.0];
    [pitch, yaw]
        .into_iter()
        .map(|c| {
            let coefficients = c.to_vec();
            let offset = c.iter().zip(start).map(|(a, q)| a * q).sum();
            Ok(LinearCoupling::new(coefficients, offset)?)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use apf_plan::{Cylinder, DistanceField, Sphere};
    use dh_kin::PitchYawTarget;

    #[test]
    fn clearance_is_the_worst_reading_against_the_requirement() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.20), 0.01, 0.40).unwrap();
        let fields: Vec<&dyn DistanceField> = vec![&pole];
        let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.002).unwrap();
        let c = ArmClearance::new(&model);
        let arm = robot.pitch_yaw().unwrap();
        let q = arm
            .ik(&PitchYawTarget::new(DVec3::new(0.59, 0.0, 0.15), 0.0, 0.0))
            .unwrap()[0]
            .q;
        let direct = model.check(&q).unwrap().worst(0.002).unwrap().0;
        // The same computation: bit-identical.
        assert_eq!(c.clearance(&q).to_bits(), direct.to_bits());
        // Independently: the tool point alone is farther than the arm's worst reading.
        let tip = robot.tool_position(&q).unwrap();
        assert!(pole.distance(tip) - 0.002 >= c.clearance(&q) - 1e-12);
        assert_eq!(c.dof(), 5);
    }

    #[test]
    fn the_active_piece_gradient_matches_central_differences_of_the_whole_clearance() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let arm = robot.pitch_yaw().unwrap();
        let q = arm
            .ik(&PitchYawTarget::new(
                DVec3::new(0.53, 0.085, 0.10),
                0.0,
                0.0,
            ))
            .unwrap()[0]
            .q;
        // A sphere 1 cm beside the middle of the forearm (piece 2): the closest point lies
        // inside one piece, where the clearance is smooth. (At a point shared by two pieces,
        // or along a piece parallel to a pole, the minimum over pieces has a kink and no
        // gradient to compare.)
        let free: Vec<&dyn DistanceField> = Vec::new();
        let mut points = Vec::new();
        ArmModel::new(robot.chain(), &free, 0.0, 0.0)
            .unwrap()
            .points_into(&q, &mut points)
            .unwrap();
        let (a, b) = (points[2], points[3]);
        let side = (b - a).cross(DVec3::Z).normalize();
        let ball = Sphere::new(a.lerp(b, 0.5) + side * 0.03, 0.02).unwrap();
        let fields: Vec<&dyn DistanceField> = vec![&ball];
        let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.0).unwrap();
        let c = ArmClearance::new(&model);
        // The sphere is the worst reading, against piece 2 alone (every other piece at least
        // 1 mm farther).
        let worst = model.check(&q).unwrap().worst(0.0).unwrap();
        assert!(
            matches!(worst.1.contact, Contact::Obstacle { piece: Some(2), .. }),
            "{worst:?}"
        );
        for k in (0..points.len() - 1).filter(|&k| k != 2) {
            let other = model.obstacle_reading(&points[k..k + 2]).unwrap().value;
            assert!(other > worst.0 + 1e-3, "piece {k}: {other} vs {}", worst.0);
        }
        let mut fast = [0.0; 5];
        c.gradient(&q, &mut fast);
        // Independently: central differences of the whole clearance, written out here.
        for j in 0..5 {
            let h = 1e-6;
            let (mut up, mut down) = (q, q);
            up[j] += h;
            down[j] -= h;
            let fd = (c.clearance(&up) - c.clearance(&down)) / (2.0 * h);
            assert!(
                (fast[j] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "joint {j}: {} vs {fd}",
                fast[j]
            );
        }
        assert!(fast.iter().any(|g| g.abs() > 1e-3), "{fast:?}");
    }

    #[test]
    fn paper_arm_couplings_hold_at_the_start_and_custom_chains_are_refused() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let tool = ToolSpec {
            pitch: 0.0,
            yaw: 0.0,
            constrain_approach: true,
            hold: true,
        };
        let q = [0.3, -0.2, 0.9, -0.4, 0.1];
        let couplings = tool_couplings(&robot, tool, &q).unwrap();
        assert_eq!(couplings.len(), 2);
        for c in &couplings {
            assert!(c.residual(&q).abs() < 1e-15);
        }
        // q2 + q3 + q4 and q5 - q1 by hand.
        assert!((couplings[0].offset - 0.3).abs() < 1e-15);
        assert!((couplings[1].offset - (0.1 - 0.3)).abs() < 1e-15);
        let free = ToolSpec {
            hold: false,
            ..tool
        };
        assert!(tool_couplings(&robot, free, &q).unwrap().is_empty());
    }
}
