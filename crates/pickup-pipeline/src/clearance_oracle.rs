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
//!
//! Readings and gradients are cached per configuration (bit-exact, bounded): a rejected
//! step's next subproblem linearises at the same iterate. The gradient is the active
//! reading's alone: for an obstacle against a piece, the envelope gradient (the field's
//! gradient at the closest point times that point's velocity in joint space, by forward
//! kinematics only), instead of central differences of ten whole-arm readings.

use std::cell::RefCell;
use std::collections::HashMap;

use apf_plan::certify::segment_minimum;

use glam::DVec3;
use quintic::spline::GRADIENT_STEP;
use quintic::{ConfigConstraint, LinearCoupling, QuinticError};

use crate::arm::{ArmModel, Contact, HeldTool, point_segment_distance};
use crate::robot::Robot;
use crate::scenario::ToolSpec;

/// The whole-arm clearance over configurations (see the module docs).
pub struct ArmClearance<'a> {
    model: &'a ArmModel<'a>,
    /// Scratch for the arm's polyline, reused by every evaluation.
    points: RefCell<Vec<DVec3>>,
    /// A tool path (m) and the tolerance (m) the tool must stay within of it, if any.
    band: Option<(Vec<DVec3>, f64)>,
    /// The held tool whose tilt is a reading ([`ArmClearance::with_tilt_reading`]), if any.
    tilt: Option<HeldTool>,
    /// With the tilt reading: the same constraint without it, the first of the two channels
    /// ([`ConfigConstraint::channels`]), with caches of its own.
    arm_only: Option<Box<ArmClearance<'a>>>,
    /// Readings already computed, by configuration (the optimiser asks again for the
    /// same ones: a rejected step's next subproblem linearises at the same iterate).
    clearances: RefCell<HashMap<Vec<u64>, f64>>,
    /// Gradients already computed, by configuration.
    gradients: RefCell<HashMap<Vec<u64>, Vec<f64>>>,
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
            tilt: None,
            arm_only: None,
            clearances: RefCell::new(HashMap::new()),
            gradients: RefCell::new(HashMap::new()),
        }
    }

    /// The same constraint that also keeps the tool point (the arm polyline's last point)
    /// within `tolerance` (m) of the polyline `path` (m): the reading is then the smaller of
    /// the arm's and `tolerance - distance` (m). `None` leaves it as it is.
    #[must_use]
    pub fn with_path_band(self, band: Option<(Vec<DVec3>, f64)>) -> Self {
        self.clearances.borrow_mut().clear();
        self.gradients.borrow_mut().clear();
        let arm_only = self
            .arm_only
            .as_ref()
            .map(|_| Box::new(ArmClearance::new(self.model).with_path_band(band.clone())));
        Self {
            band,
            arm_only,
            ..self
        }
    }

    /// The same constraint that also holds the model's tool ([`ArmModel::held_tool`]) within
    /// its `max_tilt`, as the reading `TILT_LENGTH * (max_tilt - tilt)` (m; a custom chain,
    /// whose approach is not linear in its joints, so that no coupling can hold it). `on`
    /// false, or a model whose tool is free, leaves it as it is.
    #[must_use]
    pub fn with_tilt_reading(self, on: bool) -> Self {
        self.clearances.borrow_mut().clear();
        self.gradients.borrow_mut().clear();
        let tilt = if on { self.model.held_tool() } else { None };
        let arm_only =
            tilt.map(|_| Box::new(ArmClearance::new(self.model).with_path_band(self.band.clone())));
        Self {
            tilt,
            arm_only,
            ..self
        }
    }
}

/// Metres of the constraint's reading per radian of tilt margin
/// ([`ArmClearance::with_tilt_reading`]): 1 m/rad, a degree of margin reads 17.5 mm. The
/// reading is the smallest of the arm's, the band's and the tilt's, so the optimiser sees
/// the tilt where its margin is below the arm's clearance.
pub const TILT_LENGTH: f64 = 1.0;

impl ArmClearance<'_> {
    /// Central differences of the tilt reading alone into `out` (forward kinematics only);
    /// `false` where one is not finite.
    fn tilt_gradient(&self, q: &[f64], out: &mut [f64]) -> bool {
        central_differences(q, out, |x| self.tilt_reading(x));
        out.iter().all(|g| g.is_finite())
    }
}

/// Distance (m) from `p` to the polyline `path` (`+inf` for an empty one).
fn polyline_distance(p: DVec3, path: &[DVec3]) -> f64 {
    if let [only] = path {
        return (p - *only).length();
    }
    path.windows(2)
        .map(|w| point_segment_distance(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

impl ConfigConstraint for ArmClearance<'_> {
    fn dof(&self) -> usize {
        self.model.chain().dof()
    }

    /// The worst reading against its requirement (m); `+inf` for a scene with nothing to
    /// hit, `-inf` where the kinematics reject `q`.
    /// Cached per configuration (bit-exact), [`CACHE_CAPACITY`] entries.
    fn clearance(&self, q: &[f64]) -> f64 {
        if let Some(&c) = self.clearances.borrow().get(&key(q)) {
            return c;
        }
        let c = self.evaluate(q);
        let mut cache = self.clearances.borrow_mut();
        if cache.len() >= CACHE_CAPACITY {
            cache.clear();
        }
        cache.insert(key(q), c);
        c
    }

    /// Where the worst reading is an obstacle against one arm piece: the envelope gradient
    /// of that piece's reading, `∇d(p*) · ∂p*/∂q`, with `p*` the closest point of the piece
    /// (its fraction along the piece held, as the minimum over the piece allows: the
    /// derivative of a minimum is the derivative at the minimiser) and `∂p*/∂q` by central
    /// differences of the arm's polyline (forward kinematics only, no distance). Otherwise
    /// (ground, self-collision, path band) central differences of the whole clearance.
    fn gradient(&self, q: &[f64], out: &mut [f64]) {
        if let Some(g) = self.gradients.borrow().get(&key(q)) {
            out.copy_from_slice(g);
            return;
        }
        if !self.active_gradient(q, out) {
            self.whole_gradient(q, out);
        }
        let mut cache = self.gradients.borrow_mut();
        if cache.len() >= CACHE_CAPACITY {
            cache.clear();
        }
        cache.insert(key(q), out.to_vec());
    }

    /// Two with the tilt reading (the arm's and band's smaller one, then the tilt's), so
    /// that the optimiser linearises each: one scalar would hide the obstacle wherever the
    /// tilt's margin is the smaller. One otherwise.
    fn channels(&self) -> usize {
        if self.arm_only.is_some() { 2 } else { 1 }
    }

    fn channel_clearance(&self, channel: usize, q: &[f64]) -> f64 {
        match (&self.arm_only, channel) {
            (Some(arm), 0) => arm.clearance(q),
            (Some(_), _) => self.tilt_reading(q),
            (None, _) => self.clearance(q),
        }
    }

    fn channel_gradient(&self, channel: usize, q: &[f64], out: &mut [f64]) {
        match (&self.arm_only, channel) {
            (Some(arm), 0) => arm.gradient(q, out),
            (Some(_), _) => {
                if !self.tilt_gradient(q, out) {
                    out.iter_mut().for_each(|o| *o = f64::NAN);
                }
            }
            (None, _) => self.gradient(q, out),
        }
    }
}

/// The reading whose gradient [`ArmClearance::active_gradient`] takes.
#[derive(Clone, Copy)]
enum Active {
    /// One of the arm's readings ([`crate::arm::ArmCheck::worst`]).
    Arm(Contact),
    /// The path band.
    Band,
    /// The held tool's tilt.
    Tilt,
}

/// Entries of each cache of [`ArmClearance`] before it is emptied (bounds its memory).
pub const CACHE_CAPACITY: usize = 4096;

/// A configuration as a cache key: the bits of its angles (the same configuration, to the
/// last bit, gives the same reading).
fn key(q: &[f64]) -> Vec<u64> {
    q.iter().map(|x| x.to_bits()).collect()
}

impl ArmClearance<'_> {
    /// [`ConfigConstraint::clearance`] without the cache.
    fn evaluate(&self, q: &[f64]) -> f64 {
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
            .min(self.tilt_reading(q))
    }

    /// The gradient of the active reading into `out` (see [`ConfigConstraint::gradient`]):
    /// the envelope gradient for an obstacle against a piece, central differences of the
    /// ground, self-collision or band reading alone otherwise (forward kinematics and that
    /// one reading, no obstacle distances); `false` when the kinematics fail or nothing is
    /// active.
    fn active_gradient(&self, q: &[f64], out: &mut [f64]) -> bool {
        let mut points = self.points.borrow_mut();
        if self.model.points_into(q, &mut points).is_err() {
            return false;
        }
        let band = self.band_reading(&points);
        let tilt = self.tilt_reading(q);
        let arm = self
            .model
            .check_points(&points)
            .worst(self.model.clearance());
        let active = match arm {
            Some((value, reading)) if value <= band && value <= tilt => {
                Active::Arm(reading.contact)
            }
            _ if band.is_finite() && band <= tilt => Active::Band,
            _ if tilt.is_finite() => Active::Tilt,
            _ => return false,
        };
        if let Active::Tilt = active {
            drop(points);
            return self.tilt_gradient(q, out);
        }
        let count = points.len();
        let mut x = q.to_vec();
        let mut moved = Vec::with_capacity(count);
        if let Active::Arm(Contact::Obstacle {
            obstacle,
            piece: Some(k),
        }) = active
        {
            // The reading's own obstacle (the scan and the index name the same one).
            let Some(((a, b), field)) = points
                .get(k)
                .zip(points.get(k + 1))
                .zip(self.model.obstacle_of(obstacle))
            else {
                return false;
            };
            let m = segment_minimum(field, *a, *b);
            let (fraction, at) = (m.fraction, m.point);
            let normal = field.gradient(at);
            if !normal.is_finite() {
                return false;
            }
            for (j, o) in out.iter_mut().enumerate() {
                let step = GRADIENT_STEP * q[j].abs().max(1.0);
                let mut ends = [DVec3::ZERO; 2];
                for (end, sign) in ends.iter_mut().zip([1.0, -1.0]) {
                    x[j] = q[j] + sign * step;
                    if self.model.points_into(&x, &mut moved).is_err() || moved.len() != count {
                        return false;
                    }
                    *end = moved[k].lerp(moved[k + 1], fraction);
                }
                x[j] = q[j];
                *o = normal.dot(ends[0] - ends[1]) / (2.0 * step);
            }
            return true;
        }
        let reading = |points: &[DVec3]| -> f64 {
            match active {
                Active::Band => self.band_reading(points),
                Active::Tilt => f64::NAN,
                Active::Arm(Contact::Ground { .. } | Contact::Tip) => self
                    .model
                    .ground_reading(points)
                    .map_or(f64::NAN, |r| r.value),
                Active::Arm(Contact::SelfPair { .. }) => self
                    .model
                    .self_reading(points)
                    .map_or(f64::NAN, |r| r.value),
                // An obstacle against the tool point alone: the whole obstacle reading.
                Active::Arm(Contact::Obstacle { .. }) => self
                    .model
                    .obstacle_reading(points)
                    .map_or(f64::NAN, |r| r.value),
            }
        };
        for (j, o) in out.iter_mut().enumerate() {
            let step = GRADIENT_STEP * q[j].abs().max(1.0);
            let mut values = [0.0; 2];
            for (v, sign) in values.iter_mut().zip([1.0, -1.0]) {
                x[j] = q[j] + sign * step;
                if self.model.points_into(&x, &mut moved).is_err() || moved.len() != count {
                    return false;
                }
                *v = reading(&moved);
            }
            x[j] = q[j];
            *o = (values[0] - values[1]) / (2.0 * step);
        }
        out.iter().all(|g| g.is_finite())
    }

    /// Central differences of the whole clearance into `out`.
    fn whole_gradient(&self, q: &[f64], out: &mut [f64]) {
        central_differences(q, out, |x| self.evaluate(x));
    }
}

/// Central differences of `reading` at `q` into `out`, each joint's step
/// `GRADIENT_STEP * max(1, |q_j|)` (as [`ConfigConstraint::gradient`]'s default).
fn central_differences(q: &[f64], out: &mut [f64], reading: impl Fn(&[f64]) -> f64) {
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

impl ArmClearance<'_> {
    /// The path band's reading of the arm polyline `points` (m): `tolerance` minus the
    /// tool point's distance from the path; `+inf` without a band.
    fn band_reading(&self, points: &[DVec3]) -> f64 {
        match (&self.band, points.last()) {
            (Some((path, tolerance)), Some(&tip)) => tolerance - polyline_distance(tip, path),
            _ => f64::INFINITY,
        }
    }

    /// The tilt reading at `q` (m, [`TILT_LENGTH`] per radian of margin); `+inf` without
    /// it, `-inf` where the kinematics reject `q` or the tilt is undefined.
    fn tilt_reading(&self, q: &[f64]) -> f64 {
        let Some(held) = self.tilt else {
            return f64::INFINITY;
        };
        match self.model.chain().fk(q) {
            Ok(frame) => {
                let r = TILT_LENGTH * (held.max_tilt - held.tilt(&frame));
                if r.is_nan() { f64::NEG_INFINITY } else { r }
            }
            Err(_) => f64::NEG_INFINITY,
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

    /// `c.gradient` at `q` against central differences of the whole clearance, written out
    /// here (independent of the active-reading shortcut), and not zero.
    fn assert_gradient_matches_central_differences(c: &ArmClearance<'_>, q: [f64; 5]) {
        let mut fast = [0.0; 5];
        c.gradient(&q, &mut fast);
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
    fn clearance_is_the_worst_reading_against_the_requirement_and_cached_bit_for_bit() {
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
        // The same computation: bit-identical, and so is the cached second reading.
        assert_eq!(c.clearance(&q).to_bits(), direct.to_bits());
        assert_eq!(c.clearance(&q).to_bits(), direct.to_bits());
        // A cached gradient is the fresh one, bit for bit.
        let (mut first, mut again, mut fresh) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        c.gradient(&q, &mut first);
        c.gradient(&q, &mut again);
        ArmClearance::new(&model).gradient(&q, &mut fresh);
        let bits = |g: [f64; 5]| g.map(f64::to_bits);
        assert_eq!(bits(first), bits(again));
        assert_eq!(bits(first), bits(fresh));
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
        let points = robot.chain().link_points(&q).unwrap();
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
        assert_gradient_matches_central_differences(&c, q);
    }

    #[test]
    fn the_ground_reading_gradient_matches_central_differences_of_the_whole_clearance() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let q = [0.3, -0.2, 0.9, -0.7, 0.3];
        let points = robot.chain().link_points(&q).unwrap();
        // The ground 1 cm below the lowest point past the shoulder, the ends far away: no
        // obstacle, so the ground (a piece's end or the tip) is the worst reading, linear in
        // heights.
        let lowest = points[2..]
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min);
        let far = DVec3::new(10.0, 10.0, 0.0);
        let free: Vec<&dyn DistanceField> = Vec::new();
        let model = ArmModel::new(robot.chain(), &free, 0.005, 0.002)
            .unwrap()
            .with_ground(crate::arm::Ground {
                height: lowest - 0.01,
                ends: [far, far],
            })
            .unwrap();
        let worst = model.check(&q).unwrap().worst(0.002).unwrap();
        assert!(
            matches!(worst.1.contact, Contact::Ground { .. } | Contact::Tip),
            "{worst:?}"
        );
        assert_gradient_matches_central_differences(&ArmClearance::new(&model), q);
    }

    /// With the tilt reading, a configuration whose tool is tipped reads
    /// `TILT_LENGTH * (max_tilt - tilt)` where nothing else is nearer (the tilt by FK here),
    /// its gradient is the reading's own, and without the reading (or with a free tool) the
    /// clearance is the arm's alone.
    #[test]
    fn the_tilt_reading_is_the_held_tools_margin_with_its_gradient() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let fields: Vec<&dyn DistanceField> = Vec::new();
        // 1 deg: a margin of 0.5 deg reads 8.7 mm, below the arm's self-collision slack.
        let held = crate::arm::HeldTool {
            pitch: 0.0,
            max_tilt: 1f64.to_radians(),
        };
        let model = ArmModel::new(robot.chain(), &fields, 0.0, 0.0)
            .unwrap()
            .with_held_tool(Some(held));
        let arm = robot.pitch_yaw().unwrap();
        let mut q = arm
            .ik(&PitchYawTarget::new(DVec3::new(0.45, 0.1, 0.1), 0.0, 0.0))
            .unwrap()[0]
            .q;
        q[3] += 0.5f64.to_radians();
        let c = ArmClearance::new(&model).with_tilt_reading(true);
        let z = robot.chain().fk(&q).unwrap().matrix3.z_axis;
        let tilt = z.cross(DVec3::NEG_Z).length().atan2(z.dot(DVec3::NEG_Z));
        assert!((tilt - 0.5f64.to_radians()).abs() < 1e-12, "{tilt}");
        let want = TILT_LENGTH * (held.max_tilt - tilt);
        assert!(
            (c.clearance(&q) - want).abs() < 1e-12,
            "{} vs {want}",
            c.clearance(&q)
        );
        assert_gradient_matches_central_differences(&c, q);
        // The pitch joints move the tilt one for one, the base joint not at all.
        let mut g = [0.0; 5];
        c.gradient(&q, &mut g);
        for j in 1..4 {
            assert!((g[j] + TILT_LENGTH).abs() < 1e-6, "joint {j}: {g:?}");
        }
        assert!(g[0].abs() < 1e-6, "{g:?}");
        let arm_alone = ArmClearance::new(&model).clearance(&q);
        assert!(arm_alone > want + 0.01, "{arm_alone}");
        // Two channels, each linearised on its own: the arm's (bit for bit the constraint
        // without the tilt) and the tilt's; the clearance is the smaller.
        assert_eq!(c.channels(), 2);
        assert_eq!(c.channel_clearance(0, &q).to_bits(), arm_alone.to_bits());
        assert_eq!(
            c.channel_clearance(1, &q).to_bits(),
            c.clearance(&q).to_bits()
        );
        let (mut g0, mut g1, mut arm_g) = ([0.0; 5], [0.0; 5], [0.0; 5]);
        c.channel_gradient(0, &q, &mut g0);
        c.channel_gradient(1, &q, &mut g1);
        ArmClearance::new(&model).gradient(&q, &mut arm_g);
        assert_eq!(g0.map(f64::to_bits), arm_g.map(f64::to_bits));
        assert_eq!(g1.map(f64::to_bits), g.map(f64::to_bits));
        assert_eq!(ArmClearance::new(&model).channels(), 1);
        let free = ArmModel::new(robot.chain(), &fields, 0.0, 0.0).unwrap();
        assert_eq!(
            ArmClearance::new(&free)
                .with_tilt_reading(true)
                .clearance(&q)
                .to_bits(),
            arm_alone.to_bits()
        );
    }

    #[test]
    fn paper_arm_couplings_hold_at_the_start_and_custom_chains_are_refused() {
        let robot = Robot::from_spec(&crate::scenario::RobotSpec::paper()).unwrap();
        let tool = ToolSpec {
            pitch: 0.0,
            yaw: 0.0,
            constrain_approach: true,
            hold: true,
            max_tilt: crate::scenario::DEFAULT_MAX_TILT,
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
