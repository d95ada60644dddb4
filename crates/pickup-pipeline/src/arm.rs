//! One whole-arm clearance model over configurations, used by the planners (through the
//! tool-space fields of [`ToolSpaceArm`]) and by verification ([`crate::verify`]).
//!
//! # Pieces
//!
//! The arm is the polyline of `dh_kin::Chain::link_points` (the D-H L-shapes, base origin
//! first, tool point last); piece `k` (0-based, counted from the base) is the straight
//! segment from point `k` to point `k + 1`, inflated into a capsule of radius
//! `robot.link_radius`. The tool point is the end of the last piece (an arm whose frames all
//! coincide is the tool point alone). The *base pieces* are the leading pieces that no joint
//! moves (the base column of the paper's arm, from the floor to the shoulder).
//!
//! # What is checked
//!
//! - **Obstacles**: per piece and obstacle, the exact minimum of the obstacle's signed
//!   distance along the piece ([`apf_plan::certify::segment_minimum`]; every obstacle is
//!   convex), minus the link radius. Required: at least `planner.clearance`, the free space
//!   around the whole arm's surface.
//! - **Ground** (`Obstacle::Ground { height }`): every point of every moving piece at least
//!   `planner.clearance` above the ground, the link radius included (a capsule's lowest point
//!   is an end's height minus the radius). The base pieces stand on the ground and are
//!   exempt. The tool tip is a point (no radius) that may touch the ground only at the start
//!   and the goal: its height above the ground must be at least
//!   `min(C, GROUND_TIP_SLOPE · d)`, where `d` is the tip's distance from the nearer of the
//!   start and the goal and `C = max(planner.clearance, GROUND_TIP_CLEARANCE)`. At an end
//!   (`d = 0`) it may rest on the ground; moving away it must rise at least
//!   [`GROUND_TIP_SLOPE`] per metre until it is `C` above it, less
//!   [`GROUND_TOUCH_TOLERANCE`] (0.1 mm) everywhere. The last piece is checked at
//!   its wrist end with its radius and at its tip by that rule (heights are linear along a
//!   piece, so the ends are its extremes).
//! - **Self**: no piece closer than `2 · link_radius` to a non-adjacent piece, the base
//!   column included. Pieces are adjacent when consecutive, or when the pieces between them
//!   are together shorter than `2 · link_radius` (their capsules then meet at the joint by
//!   construction); two base pieces never collide.
//!
//! # Readings and their Lipschitz constants
//!
//! Every reading is a number whose sign says clear (>= 0) or not, scaled so that it changes
//! by at most the distance the arm travels: when no arm point moves farther than `T`, a
//! reading changes by at most `T`. Obstacle readings are clearances in metres minus nothing
//! (required `>= planner.clearance`, as verification has always reported them); ground and
//! self readings are *slacks*: the ground slack is the margin over its requirement (the tip
//! term divided by `1 + GROUND_TIP_SLOPE`, the rate at which it can change), the self slack
//! is half the surplus of the distance over `2 · link_radius` (two pieces approach each other
//! at most twice as fast as one point moves).

use apf_plan::DistanceField;
use dh_kin::{Chain, Elbow, KinError, PitchYawArm, PitchYawTarget, Shoulder};
use glam::DVec3;

/// Smallest height (m) that the tool tip keeps above the ground away from the start and
/// the goal when `planner.clearance` is smaller (see the module docs).
pub const GROUND_TIP_CLEARANCE: f64 = 0.001;

/// How far (m) the tool tip may be below its ground requirement: rounding of FK at a tip
/// resting on the ground, and room for the certificate between samples, which cannot prove a
/// reading that starts at exactly zero to stay >= 0.
pub const GROUND_TOUCH_TOLERANCE: f64 = 1e-4;

/// Least rise of the tool tip above the ground per metre of distance from the start or the
/// goal, until it is [`GROUND_TIP_CLEARANCE`] (or `planner.clearance`) above it: about
/// 5.7 degrees.
pub const GROUND_TIP_SLOPE: f64 = 0.1;

/// What a reading is closest to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// `obstacles[obstacle]` (0-based) and arm piece `piece` (0-based from the base; `None`
    /// for an arm that is the tool point alone).
    Obstacle {
        /// Obstacle index in the scenario (`obstacles[i]`).
        obstacle: usize,
        /// Arm piece, counted from the base (0-based).
        piece: Option<usize>,
    },
    /// The ground and arm piece `piece` (0-based from the base).
    Ground {
        /// Arm piece, counted from the base (0-based).
        piece: usize,
    },
    /// The ground and the tool tip.
    Tip,
    /// Two non-adjacent arm pieces (0-based from the base, `first < second`).
    SelfPair {
        /// The piece nearer the base.
        first: usize,
        /// The piece nearer the tool.
        second: usize,
    },
}

impl Contact {
    /// Human-readable description (pieces counted from 1, as the reports do; obstacles by
    /// their key).
    #[must_use]
    pub fn describe(&self) -> String {
        match *self {
            Self::Obstacle { obstacle, piece } => format!(
                "{} and `obstacles[{obstacle}]`",
                piece.map_or_else(|| "the tool point".to_string(), piece_name)
            ),
            Self::Ground { piece } => format!("{} and the ground", piece_name(piece)),
            Self::Tip => "the tool tip and the ground".to_string(),
            Self::SelfPair { first, second } => {
                format!("{} and {}", piece_name(first), piece_name(second))
            }
        }
    }
}

/// "arm piece N (counted from the base)", N 1-based.
#[must_use]
pub fn piece_name(piece: usize) -> String {
    format!("arm piece {} (counted from the base)", piece + 1)
}

/// One reading of the arm: its value (see the module docs for its scale) and what it is
/// closest to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmReading {
    /// Clearance (obstacles, m) or slack (ground, self; m, scaled to be 1-Lipschitz in the
    /// arm's travel). Negative: in collision (or, for a clearance, inside the obstacle).
    pub value: f64,
    /// What it is closest to.
    pub contact: Contact,
}

/// The ground of a scene and the two ends the tool tip may touch it at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Height of the ground plane (m, world z).
    pub height: f64,
    /// The tool's start and goal (m).
    pub ends: [DVec3; 2],
}

/// A tool held along the motion: its approach (z) axis within `max_tilt` of the one the task
/// asks for (`task.tool`: pointing down tilted by `pitch` away from the base axis, the
/// convention of [`dh_kin::PitchYawTarget::approach`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldTool {
    /// Tool pitch (rad; 0 points straight down).
    pub pitch: f64,
    /// Most tilt from the asked approach (rad, in `(0, pi/2]`).
    pub max_tilt: f64,
}

impl HeldTool {
    /// The approach (unit vector) asked with the tool point at `tip` (m): straight down for
    /// pitch 0; otherwise tilted away from the base axis, `None` on it (no azimuth).
    #[must_use]
    pub fn asked_approach(&self, tip: DVec3) -> Option<DVec3> {
        if self.pitch == 0.0 {
            return Some(DVec3::NEG_Z);
        }
        dh_kin::PitchYawTarget::new(tip, self.pitch, 0.0)
            .approach()
            .ok()
    }

    /// The tilt (rad, in `[0, pi]`) of the tool frame `frame` (its z axis the approach)
    /// from the asked approach at its origin; NaN where that is undefined.
    #[must_use]
    pub fn tilt(&self, frame: &glam::DAffine3) -> f64 {
        let z = frame.matrix3.z_axis;
        match self.asked_approach(frame.translation) {
            Some(d) => z.cross(d).length().atan2(z.dot(d)),
            None => f64::NAN,
        }
    }
}

/// The whole-arm clearance model of one scene: the robot's chain and link radius, the
/// obstacles, the ground, the required clearance and the tool's orientation, if held.
#[derive(Clone)]
pub struct ArmModel<'a> {
    chain: &'a Chain,
    obstacles: &'a [&'a dyn DistanceField],
    /// The obstacles as an [`apf_plan::ObstacleSet`] (an R*-tree above
    /// [`apf_plan::LINEAR_SCAN_MAX`], their boxes below), which every reading goes through:
    /// the readings of a scan of every piece and obstacle, found without minimising every
    /// obstacle along every piece.
    index: std::rc::Rc<apf_plan::ObstacleSet<'a>>,
    keys: Vec<usize>,
    ground: Option<Ground>,
    link_radius: f64,
    clearance: f64,
    base_points: usize,
    self_pairs: Vec<(usize, usize)>,
    held: Option<HeldTool>,
}

impl std::fmt::Debug for ArmModel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmModel")
            .field("obstacles", &self.obstacles.len())
            .field("ground", &self.ground)
            .field("link_radius", &self.link_radius)
            .field("clearance", &self.clearance)
            .field("base_points", &self.base_points)
            .field("self_pairs", &self.self_pairs)
            .field("held", &self.held)
            .finish()
    }
}

/// Why an [`ArmModel`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ArmError {
    /// A length parameter is negative or not finite.
    #[error("{quantity} must be finite and >= 0 m, got {value} m")]
    InvalidLength {
        /// Which one (`link_radius`, `clearance`).
        quantity: &'static str,
        /// The value (m).
        value: f64,
    },
    /// The ground height or an end is not finite.
    #[error("the ground height must be finite, got {value} m")]
    InvalidGround {
        /// The value (m).
        value: f64,
    },
    /// The obstacle keys do not match the obstacles.
    #[error("{keys} obstacle keys for {obstacles} obstacles")]
    KeyMismatch {
        /// Number of keys.
        keys: usize,
        /// Number of obstacles.
        obstacles: usize,
    },
    /// Two obstacles were given the same key.
    #[error("obstacle key {key} given twice")]
    DuplicateKey {
        /// The repeated key.
        key: usize,
    },
    /// Forward kinematics failed.
    #[error("kinematics: {0}")]
    Kinematics(#[from] KinError),
}

impl<'a> ArmModel<'a> {
    /// The model of `chain` with capsules of `link_radius` (m) among `obstacles`, requiring
    /// `clearance` (m) around the arm's surface; obstacle `i` is `obstacles[i]` of the file
    /// (see [`ArmModel::with_keys`] when they differ).
    ///
    /// # Errors
    /// [`ArmError::InvalidLength`] for a negative or non-finite radius or clearance.
    pub fn new(
        chain: &'a Chain,
        obstacles: &'a [&'a dyn DistanceField],
        link_radius: f64,
        clearance: f64,
    ) -> Result<Self, ArmError> {
        for (quantity, value) in [("link_radius", link_radius), ("clearance", clearance)] {
            if !value.is_finite() || value < 0.0 {
                return Err(ArmError::InvalidLength { quantity, value });
            }
        }
        let zero = vec![0.0; chain.dof()];
        let one = vec![1.0; chain.dof()];
        let (p0, p1) = (chain.link_points(&zero)?, chain.link_points(&one)?);
        let base_points = p0
            .iter()
            .zip(&p1)
            .take_while(|(a, b)| (**a - **b).length() < dh_kin::LINK_POINT_MERGE)
            .count()
            .max(1);
        let lengths: Vec<f64> = p0.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let mut self_pairs = Vec::new();
        for first in 0..lengths.len() {
            for second in first + 2..lengths.len() {
                let between: f64 = lengths[first + 1..second].iter().sum();
                let both_fixed = second + 1 < base_points;
                if between >= 2.0 * link_radius && !both_fixed {
                    self_pairs.push((first, second));
                }
            }
        }
        let index = std::rc::Rc::new(apf_plan::ObstacleSet::new(obstacles));
        Ok(Self {
            chain,
            obstacles,
            index,
            keys: (0..obstacles.len()).collect(),
            ground: None,
            link_radius,
            clearance,
            base_points,
            self_pairs,
            held: None,
        })
    }

    /// The same model with the tool held as `held` says (`None`: free to tilt).
    #[must_use]
    pub fn with_held_tool(self, held: Option<HeldTool>) -> Self {
        Self { held, ..self }
    }

    /// The tool's orientation the motion must keep, if any ([`ArmModel::with_held_tool`]).
    #[must_use]
    pub fn held_tool(&self) -> Option<HeldTool> {
        self.held
    }

    /// The distance field of the obstacle with key `key` (its index in the file's list, as
    /// a reading's [`Contact::Obstacle`] names it); `None` when no obstacle has that key.
    #[must_use]
    pub fn obstacle_of(&self, key: usize) -> Option<&'a dyn DistanceField> {
        let i = if self.keys.get(key) == Some(&key) {
            key
        } else {
            self.keys.iter().position(|&k| k == key)?
        };
        self.obstacles.get(i).copied()
    }

    /// The same model where obstacle `i` is `obstacles[keys[i]]` of the file (when the
    /// file's list holds shapes that are not distance fields, such as the ground).
    ///
    /// # Errors
    /// [`ArmError::KeyMismatch`] when `keys` does not have one entry per obstacle,
    /// [`ArmError::DuplicateKey`] when two entries are equal (a reading's key must name one
    /// obstacle, [`ArmModel::obstacle_of`]).
    pub fn with_keys(self, keys: Vec<usize>) -> Result<Self, ArmError> {
        if keys.len() != self.obstacles.len() {
            return Err(ArmError::KeyMismatch {
                keys: keys.len(),
                obstacles: self.obstacles.len(),
            });
        }
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(ArmError::DuplicateKey { key: w[0] });
        }
        Ok(Self { keys, ..self })
    }

    /// The same model with a ground plane.
    ///
    /// # Errors
    /// [`ArmError::InvalidGround`] for a non-finite height or end.
    pub fn with_ground(self, ground: Ground) -> Result<Self, ArmError> {
        if !ground.height.is_finite() || !ground.ends.iter().all(|e| e.is_finite()) {
            return Err(ArmError::InvalidGround {
                value: ground.height,
            });
        }
        Ok(Self {
            ground: Some(ground),
            ..self
        })
    }

    /// The chain.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        self.chain
    }

    /// The obstacles.
    #[must_use]
    pub fn obstacles(&self) -> &[&'a dyn DistanceField] {
        self.obstacles
    }

    /// The ground, if any.
    #[must_use]
    pub fn ground(&self) -> Option<Ground> {
        self.ground
    }

    /// Link capsule radius (m).
    #[must_use]
    pub fn link_radius(&self) -> f64 {
        self.link_radius
    }

    /// Required clearance around the arm's surface (m).
    #[must_use]
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// The non-adjacent piece pairs the self check measures.
    #[must_use]
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// The arm's polyline at `q` (rad) into `out` (see [`Chain::link_points_into`]).
    ///
    /// # Errors
    /// [`KinError`] for a bad `q`.
    pub fn points_into(&self, q: &[f64], out: &mut Vec<DVec3>) -> Result<(), KinError> {
        self.chain.link_points_into(q, out)
    }

    /// Smallest clearance of the arm (polyline `points`) to any obstacle, minus the link
    /// radius (m); `None` without obstacles.
    ///
    /// Each piece-obstacle pair is minimised exactly
    /// ([`apf_plan::certify::segment_minimum`]: a closed form, or golden section for convex
    /// fields), through the obstacle set ([`apf_plan::ObstacleSet::polyline_minimum`]): a
    /// pair whose bound cannot beat the best value is skipped; the smallest value wins, the
    /// first piece and then the first obstacle on a tie.
    #[must_use]
    pub fn obstacle_reading(&self, points: &[DVec3]) -> Option<ArmReading> {
        self.tagged(closest_in(&self.index, points, self.link_radius))
    }

    /// A `(clearance, obstacle, piece)` found in the set, as a reading naming the obstacle
    /// by its key.
    fn tagged(&self, found: Option<(f64, usize, Option<usize>)>) -> Option<ArmReading> {
        found.map(|(value, o, piece)| ArmReading {
            value,
            contact: Contact::Obstacle {
                obstacle: self.keys[o],
                piece,
            },
        })
    }

    /// Distance (m) of the point `p` (the tool tip, no link radius) to the nearest obstacle,
    /// with that obstacle's key (`piece` is `None`); `None` without obstacles. Through the
    /// obstacle set ([`apf_plan::ObstacleSet::nearest`]), the same reading as the scan (the
    /// first obstacle on a tie).
    #[must_use]
    pub fn point_reading(&self, p: DVec3) -> Option<ArmReading> {
        self.tagged(closest_in(&self.index, std::slice::from_ref(&p), 0.0))
    }

    /// Clearance of the arm (polyline `points`) to obstacle `i` alone, minus the link
    /// radius (m); `None` when there is no obstacle `i`.
    #[must_use]
    pub fn obstacle_clearance(&self, points: &[DVec3], i: usize) -> Option<ArmReading> {
        let field = self.obstacles.get(i)?;
        let alone = apf_plan::ObstacleSet::new(std::slice::from_ref(field));
        let found = closest_in(&alone, points, self.link_radius);
        self.tagged(found.map(|(value, _, piece)| (value, i, piece)))
    }

    /// The ground slack of the arm (polyline `points`, module docs); `None` without ground.
    #[must_use]
    pub fn ground_reading(&self, points: &[DVec3]) -> Option<ArmReading> {
        let ground = self.ground?;
        let tip = *points.last()?;
        let c = self.clearance.max(GROUND_TIP_CLEARANCE);
        let d = ground
            .ends
            .iter()
            .map(|e| (tip - *e).length())
            .fold(f64::INFINITY, f64::min);
        let tip_slack = (tip.z - ground.height - c.min(GROUND_TIP_SLOPE * d)
            + GROUND_TOUCH_TOLERANCE)
            / (1.0 + GROUND_TIP_SLOPE);
        let mut best = ArmReading {
            value: tip_slack,
            contact: Contact::Tip,
        };
        // Points of moving pieces (from the last base point on), the tip excluded.
        let first = self.base_points.min(points.len()).saturating_sub(1);
        for (k, p) in points
            .iter()
            .enumerate()
            .take(points.len().saturating_sub(1))
            .skip(first)
        {
            let v = p.z - ground.height - self.link_radius - self.clearance;
            if v < best.value {
                // Point k belongs to pieces k-1 and k; name the moving one nearer the tool.
                best = ArmReading {
                    value: v,
                    contact: Contact::Ground { piece: k },
                };
            }
        }
        Some(best)
    }

    /// The self-collision slack of the arm (polyline `points`, module docs); `None` when no
    /// pair of pieces is checked.
    #[must_use]
    pub fn self_reading(&self, points: &[DVec3]) -> Option<ArmReading> {
        let mut best: Option<ArmReading> = None;
        for &(first, second) in &self.self_pairs {
            let (Some(a), Some(b)) = (points.get(first..first + 2), points.get(second..second + 2))
            else {
                continue;
            };
            let v = 0.5 * (segment_distance(a[0], a[1], b[0], b[1]) - 2.0 * self.link_radius);
            if best.is_none_or(|r| v < r.value) {
                best = Some(ArmReading {
                    value: v,
                    contact: Contact::SelfPair { first, second },
                });
            }
        }
        best
    }

    /// Every reading of configuration `q` (rad).
    ///
    /// # Errors
    /// [`KinError`] for a bad `q`.
    pub fn check(&self, q: &[f64]) -> Result<ArmCheck, KinError> {
        let points = self.chain.link_points(q)?;
        Ok(self.check_points(&points))
    }

    /// Every reading of the arm polyline `points`.
    #[must_use]
    pub fn check_points(&self, points: &[DVec3]) -> ArmCheck {
        ArmCheck {
            obstacles: self.obstacle_reading(points),
            ground: self.ground_reading(points),
            self_collision: self.self_reading(points),
        }
    }
}

/// All readings of one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmCheck {
    /// Closest obstacle (clearance, m; required `>= planner.clearance`).
    pub obstacles: Option<ArmReading>,
    /// Ground slack (required `>= 0`).
    pub ground: Option<ArmReading>,
    /// Self-collision slack (required `>= 0`).
    pub self_collision: Option<ArmReading>,
}

impl ArmCheck {
    /// The worst reading against its requirement, as `(shortfall, reading)`: the obstacle
    /// clearance minus `clearance`, the slacks as they are. Negative shortfall: violated.
    #[must_use]
    pub fn worst(&self, clearance: f64) -> Option<(f64, ArmReading)> {
        [
            self.obstacles.map(|r| (r.value - clearance, r)),
            self.ground.map(|r| (r.value, r)),
            self.self_collision.map(|r| (r.value, r)),
        ]
        .into_iter()
        .flatten()
        .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// Smallest clearance of the arm (polyline `points`) to the obstacles of `set`, minus
/// `inflate`: `(clearance, obstacle, piece)`, through
/// [`apf_plan::ObstacleSet::polyline_minimum`] (the smallest certified segment minimum over
/// pieces and obstacles, the first piece and then the first obstacle on a tie: two pieces
/// that meet at the closest point tie, and the contact's piece steers the clearance
/// gradient); an arm of one point is that point (`piece = None`).
fn closest_in(
    index: &apf_plan::ObstacleSet<'_>,
    points: &[DVec3],
    inflate: f64,
) -> Option<(f64, usize, Option<usize>)> {
    if points.len() == 1 {
        return index
            .nearest(points[0])
            .map(|n| (n.distance - inflate, n.index, None));
    }
    index
        .polyline_minimum(points, inflate)
        .map(|n| (n.minimum.lower_bound, n.index, Some(n.piece)))
}

/// Distance from `p` to the segment `a`-`b` (m).
pub(crate) fn point_segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    (p - (a + (b - a) * apf_plan::field::closest_fraction(a, b, p))).length()
}

/// Distance between the segments `p0`-`p1` and `q0`-`q1` (m): the closest pair of points,
/// by the clamped closed form (Ericson, *Real-Time Collision Detection*, 5.1.9).
#[must_use]
pub fn segment_distance(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    let tiny = f64::EPSILON * (1.0 + a.max(e));
    let (s, t) = if a <= tiny && e <= tiny {
        (0.0, 0.0)
    } else if a <= tiny {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= tiny {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > tiny * tiny {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).length()
}

/// Smallest `|sin theta3|` the tool-space region allows by default (about 14.5 degrees from
/// the stretched or folded elbow); lowered down to [`MIN_ELBOW_SINE`] when an end is closer
/// to the stretch.
pub const DEFAULT_ELBOW_SINE: f64 = 0.25;

/// Smallest `|sin theta3|` a tool-space region may use at all: an end closer to the stretched
/// (or folded) elbow than that cannot be planned with whole-arm fields (the Lipschitz bound
/// grows as `1 / |sin theta3|`).
pub const MIN_ELBOW_SINE: f64 = 0.02;

/// Default smallest horizontal distance of the tool point from the base axis in the
/// tool-space region (m); lowered when an end is closer.
pub const DEFAULT_AXIS_DISTANCE: f64 = 0.1;

/// Margin (m) that the start and the goal keep inside the tool-space region's bounds (beyond
/// the required clearance) when the bounds are fitted to them.
pub const REGION_END_MARGIN: f64 = 0.005;

/// Why a tool-space region could not be built for a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegionError {
    /// An end is too close to the stretched or folded elbow.
    #[error(
        "the {end} needs |sin theta3| = {sine:.4} on this branch, below the least the \
         whole-arm fields allow ({limit})"
    )]
    NearElbowSingularity {
        /// `start` or `goal`.
        end: &'static str,
        /// Its `|sin theta3|`.
        sine: f64,
        /// [`MIN_ELBOW_SINE`].
        limit: f64,
    },
    /// An end is too close to the base axis.
    #[error("the {end} is {distance:.4} m from the base axis, too close for whole-arm fields")]
    NearBaseAxis {
        /// `start` or `goal`.
        end: &'static str,
        /// Its horizontal distance from the axis (m).
        distance: f64,
    },
}

/// Where the tool-space fields of the paper's arm hold their Lipschitz bound: tool points
/// at least `rho_min` from the base axis whose wrist (for the held pitch) is between
/// `wrist_min` and `wrist_max` from the shoulder, so that `|sin theta3| >= elbow_sine`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Least horizontal distance of the tool point from the base axis (m).
    pub rho_min: f64,
    /// Least shoulder-wrist distance (m).
    pub wrist_min: f64,
    /// Largest shoulder-wrist distance (m).
    pub wrist_max: f64,
    /// Least `|sin theta3|` over the region.
    pub elbow_sine: f64,
}

/// The paper's arm with the tool held at one pitch and yaw on one elbow branch (front
/// shoulder): the map from tool points to configurations that the tool-space fields use,
/// and its region and Lipschitz bound.
///
/// # The Lipschitz bound
///
/// In the region, with `r_j` = `Chain::axis_radii` (no arm point beyond joint j is farther
/// than `r_j` from its axis), the whole arm moves at most
/// `sum_j r_j |dq_j|` when the configuration changes by `dq`. On the front shoulder
/// `theta1 = atan2(y, x)` and `theta5 = theta1 - yaw` change by at most `|dp| / rho_min`.
/// The wrist in the arm's plane, `(R, Z) = (rho - a4 cos phi + d5 sin phi, d1 - z - a4 sin
/// phi - d5 cos phi)`, moves by at most `|dp|` (pitch `phi` held); the planar two-link
/// Jacobian `J` of `(theta2, theta3)` has `|det J| = a2 a3 |sin theta3|` and Frobenius norm
/// `sqrt(D^2 + a3^2)` (`D` the shoulder-wrist distance), so
/// `|(dtheta2, dtheta3)| <= |dp| sqrt(wrist_max^2 + a3^2) / (a2 a3 elbow_sine)`; and
/// `theta4 = phi - theta2 - theta3`. Hence, by Cauchy-Schwarz, every arm point moves at most
/// `L |dp|` with
///
/// `L = (r1 + r5) / rho_min + sqrt((r2 + r4)^2 + (r3 + r4)^2) sqrt(wrist_max^2 + a3^2) / (a2 a3 elbow_sine)`,
///
/// and every reading of [`ArmModel`] (1-Lipschitz in the arm's travel) is `L`-Lipschitz in
/// the tool point along any segment inside the region. The region's margin (the smallest of
/// `rho - rho_min`, `D - wrist_min`, `wrist_max - D`) is 1-Lipschitz in the tool point, and
/// every field is the minimum of its reading and that margin: negative outside the region,
/// so that an edge certified with `L >= 1` never leaves it (the margin alone, 1-Lipschitz,
/// would fall below the certified bound). The paper arm's joint limits are the whole circle,
/// so the branch stays within them everywhere.
#[derive(Debug, Clone)]
pub struct ToolSpaceArm<'a> {
    arm: &'a PitchYawArm,
    model: &'a ArmModel<'a>,
    elbow: Elbow,
    pitch: f64,
    yaw: f64,
    region: Region,
    lipschitz: f64,
}

/// Which reading a [`ToolSpaceField`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// The whole arm against obstacle `i` of the model.
    Obstacle(usize),
    /// The arm against the ground.
    Ground,
    /// The arm against itself.
    SelfCollision,
}

impl<'a> ToolSpaceArm<'a> {
    /// The paper's `arm` holding the tool at `pitch`, `yaw` (rad) on `elbow` (front
    /// shoulder), with readings from `model`, and a region fitted to contain `start` and
    /// `goal` (m) with [`REGION_END_MARGIN`] plus the model's clearance to spare: the
    /// defaults [`DEFAULT_AXIS_DISTANCE`], [`DEFAULT_ELBOW_SINE`], lowered where an end needs
    /// it.
    ///
    /// # Errors
    /// [`RegionError`] when an end is too close to the base axis or to the elbow's stretch
    /// (or fold) for a useful bound.
    pub fn new(
        arm: &'a PitchYawArm,
        model: &'a ArmModel<'a>,
        elbow: Elbow,
        (pitch, yaw): (f64, f64),
        ends: [DVec3; 2],
    ) -> Result<Self, RegionError> {
        let g = arm.geometry();
        let spare = REGION_END_MARGIN + model.clearance();
        let mut rho_min = DEFAULT_AXIS_DISTANCE;
        let (lo_default, hi_default) = wrist_bounds(arm, DEFAULT_ELBOW_SINE);
        let (mut wrist_min, mut wrist_max) = (lo_default, hi_default);
        let (lo_limit, hi_limit) = wrist_bounds(arm, MIN_ELBOW_SINE);
        for (end, p) in ["start", "goal"].into_iter().zip(ends) {
            let rho = p.truncate().length();
            if rho - spare < MIN_AXIS_FRACTION * DEFAULT_AXIS_DISTANCE {
                return Err(RegionError::NearBaseAxis { end, distance: rho });
            }
            rho_min = rho_min.min(rho - spare);
            let d = wrist_distance(&g, p, pitch);
            let sine = |d: f64| elbow_sine_at(arm, d);
            if d + spare > hi_limit || d - spare < lo_limit {
                return Err(RegionError::NearElbowSingularity {
                    end,
                    sine: sine(d),
                    limit: MIN_ELBOW_SINE,
                });
            }
            wrist_max = wrist_max.max(d + spare);
            wrist_min = wrist_min.min(d - spare);
        }
        let elbow_sine = elbow_sine_at(arm, wrist_max).min(elbow_sine_at(arm, wrist_min));
        let region = Region {
            rho_min,
            wrist_min,
            wrist_max,
            elbow_sine,
        };
        let r = arm.chain().axis_radii();
        let lipschitz = (r[0] + r[4]) / rho_min
            + ((r[1] + r[3]).powi(2) + (r[2] + r[3]).powi(2)).sqrt()
                * (wrist_max * wrist_max + g.a3 * g.a3).sqrt()
                / (g.a2 * g.a3 * elbow_sine);
        Ok(Self {
            arm,
            model,
            elbow,
            pitch,
            yaw,
            region,
            lipschitz,
        })
    }

    /// The region.
    #[must_use]
    pub fn region(&self) -> Region {
        self.region
    }

    /// The Lipschitz bound `L` (see the type's docs).
    #[must_use]
    pub fn lipschitz(&self) -> f64 {
        self.lipschitz
    }

    /// The region's margin at `p` (m): >= 0 inside, 1-Lipschitz.
    #[must_use]
    pub fn margin(&self, p: DVec3) -> f64 {
        let d = wrist_distance(&self.arm.geometry(), p, self.pitch);
        (p.truncate().length() - self.region.rho_min)
            .min(d - self.region.wrist_min)
            .min(self.region.wrist_max - d)
    }

    /// The configuration of this branch at tool point `p` (m), if it exists.
    #[must_use]
    pub fn configuration(&self, p: DVec3) -> Option<[f64; 5]> {
        let target = PitchYawTarget::new(p, self.pitch, self.yaw);
        let branches = self.arm.ik_branches(&target).ok()?;
        branches
            .iter()
            .find(|s| s.branch.shoulder == Shoulder::Front && s.branch.elbow == self.elbow)
            .map(|s| s.q)
    }

    /// The field of `channel` over tool points.
    #[must_use]
    pub fn field(&'a self, channel: Channel) -> ToolSpaceField<'a> {
        ToolSpaceField {
            space: self,
            channel,
        }
    }

    /// Every field the planners need: one per obstacle, the ground (when there is one) and
    /// self-collision (when a pair is checked).
    #[must_use]
    pub fn fields(&'a self) -> Vec<ToolSpaceField<'a>> {
        let mut out: Vec<_> = (0..self.model.obstacles().len())
            .map(|i| self.field(Channel::Obstacle(i)))
            .collect();
        if self.model.ground().is_some() {
            out.push(self.field(Channel::Ground));
        }
        if !self.model.self_pairs().is_empty() {
            out.push(self.field(Channel::SelfCollision));
        }
        out
    }
}

/// Fraction of [`DEFAULT_AXIS_DISTANCE`] below which an end is too close to the base axis.
const MIN_AXIS_FRACTION: f64 = 0.1;

/// Shoulder-wrist distance of the paper-family arm for tool point `p` and pitch `phi`
/// (front shoulder).
fn wrist_distance(g: &dh_kin::PitchYawGeometry, p: DVec3, phi: f64) -> f64 {
    let (s, c) = phi.sin_cos();
    let rho = p.truncate().length();
    let r = rho - g.a4 * c + g.d5 * s;
    let z = g.d1 - p.z - g.a4 * s - g.d5 * c;
    (r * r + z * z).sqrt()
}

/// Shoulder-wrist distances where `|sin theta3| = sine`: `(folded side, stretched side)`.
fn wrist_bounds(arm: &PitchYawArm, sine: f64) -> (f64, f64) {
    let g = arm.geometry();
    let c = (1.0 - sine * sine).max(0.0).sqrt();
    let base = g.a2 * g.a2 + g.a3 * g.a3;
    let k = 2.0 * g.a2 * g.a3 * c;
    ((base - k).max(0.0).sqrt(), (base + k).sqrt())
}

/// `|sin theta3|` at shoulder-wrist distance `d`.
fn elbow_sine_at(arm: &PitchYawArm, d: f64) -> f64 {
    let g = arm.geometry();
    let c = ((d * d - g.a2 * g.a2 - g.a3 * g.a3) / (2.0 * g.a2 * g.a3)).clamp(-1.0, 1.0);
    (1.0 - c * c).max(0.0).sqrt()
}

/// One whole-arm reading as a field over tool points (see [`ToolSpaceArm`]): its value at
/// `p` is the reading of the configuration IK gives at `p` (plus the model's clearance for
/// the ground and self slacks, so that every field must keep the planner's clearance), and
/// never more than the region's margin.
#[derive(Debug, Clone, Copy)]
pub struct ToolSpaceField<'a> {
    space: &'a ToolSpaceArm<'a>,
    channel: Channel,
}

impl ToolSpaceField<'_> {
    /// The channel.
    #[must_use]
    pub fn channel(&self) -> Channel {
        self.channel
    }

    /// The reading at `p` without the region's cap (`None` where the branch does not exist).
    #[must_use]
    pub fn reading(&self, p: DVec3) -> Option<ArmReading> {
        let q = self.space.configuration(p)?;
        let model = self.space.model;
        let points = model.chain().link_points(&q).ok()?;
        let clearance = model.clearance();
        let shift = |r: ArmReading| ArmReading {
            value: r.value + clearance,
            ..r
        };
        match self.channel {
            Channel::Obstacle(i) => model.obstacle_clearance(&points, i),
            Channel::Ground => model.ground_reading(&points).map(shift),
            Channel::SelfCollision => model.self_reading(&points).map(shift),
        }
    }
}

impl DistanceField for ToolSpaceField<'_> {
    fn distance(&self, p: DVec3) -> f64 {
        let margin = self.space.margin(p);
        match self.reading(p) {
            Some(r) => r.value.min(margin),
            None => margin.min(0.0),
        }
    }

    fn lipschitz(&self) -> f64 {
        self.space.lipschitz
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use apf_plan::certify::segment_minimum;
    use apf_plan::{Cuboid, Cylinder, Sphere};

    /// A deterministic stream in [0, 1) (splitmix64), enough for these geometric cases.
    fn unit(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }

    /// The keys name the file's obstacles one to one: a reading's key gives back its field,
    /// a key given twice is refused with it named.
    #[test]
    fn keys_map_back_to_their_obstacles_and_must_be_distinct() {
        let arm = dh_kin::PitchYawArm::paper();
        let (a, b) = (
            Sphere::new(DVec3::new(0.3, 0.0, 0.2), 0.05).unwrap(),
            Sphere::new(DVec3::new(-0.3, 0.0, 0.2), 0.05).unwrap(),
        );
        let fields: Vec<&dyn DistanceField> = vec![&a, &b];
        let model = ArmModel::new(arm.chain(), &fields, 0.0, 0.0)
            .unwrap()
            .with_keys(vec![1, 3])
            .unwrap();
        let p = DVec3::new(-0.3, 0.0, 0.1);
        let field = model.obstacle_of(3).unwrap();
        assert_eq!(field.distance(p).to_bits(), b.distance(p).to_bits());
        assert!(model.obstacle_of(0).is_none() && model.obstacle_of(2).is_none());
        let err = ArmModel::new(arm.chain(), &fields, 0.0, 0.0)
            .unwrap()
            .with_keys(vec![2, 2])
            .unwrap_err();
        assert!(matches!(err, ArmError::DuplicateKey { key: 2 }), "{err}");
        assert_eq!(err.to_string(), "obstacle key 2 given twice");
    }

    /// The reference the readings are checked against: every piece against every obstacle,
    /// each exactly, the smallest value, the first piece and then the first obstacle on a
    /// tie; and how many pairs tie that value. A one-point arm is that point.
    fn scan_every_pair(
        fields: &[&dyn DistanceField],
        points: &[DVec3],
        inflate: f64,
    ) -> ((f64, Contact), usize) {
        let mut values = Vec::new();
        if points.len() == 1 {
            for (o, f) in fields.iter().enumerate() {
                values.push((f.distance(points[0]) - inflate, o, None));
            }
        }
        for (k, w) in points.windows(2).enumerate() {
            for (o, f) in fields.iter().enumerate() {
                values.push((
                    segment_minimum(*f, w[0], w[1]).lower_bound - inflate,
                    o,
                    Some(k),
                ));
            }
        }
        let mut best = values[0];
        for &v in &values[1..] {
            if v.0 < best.0 {
                best = v;
            }
        }
        let ties = values
            .iter()
            .filter(|v| v.0.to_bits() == best.0.to_bits())
            .count()
            - 1;
        let contact = Contact::Obstacle {
            obstacle: best.1,
            piece: best.2,
        };
        ((best.0, contact), ties)
    }

    /// The readings through the obstacle set, small (its boxes) and large (its tree), equal
    /// the scan of every pair to the bit, contact included (obstacle and piece), also where
    /// two pieces meet at the closest point and tie, with and without a link radius; so does
    /// the clearance to one obstacle alone. The contact's piece steers the clearance
    /// gradient, so a different piece on a tie made `optimal` end elsewhere once a scene
    /// grew past 64 obstacles far from the arm (when small sets were scanned another way).
    #[test]
    fn the_readings_equal_the_scan_of_every_pair() {
        let arm = dh_kin::PitchYawArm::paper();
        let pole = Cylinder::new(DVec3::new(0.53, 0.10, 0.20), 0.01, 0.40).unwrap();
        let ball = Sphere::new(DVec3::new(0.30, -0.20, 0.25), 0.03).unwrap();
        let block =
            Cuboid::new(DVec3::new(0.10, 0.35, 0.15), DVec3::new(0.05, 0.04, 0.06)).unwrap();
        let mut state = 11;
        let spheres: Vec<Sphere> = (0..70)
            .map(|_| {
                let r = 0.9 + 2.1 * unit(&mut state);
                let th = std::f64::consts::TAU * unit(&mut state);
                let centre = DVec3::new(r * th.cos(), r * th.sin(), 0.6 * unit(&mut state));
                Sphere::new(centre, 0.01).unwrap()
            })
            .collect();
        let mut fields: Vec<&dyn DistanceField> = vec![&pole, &ball, &block];
        fields.extend(spheres.iter().map(|s| s as &dyn DistanceField));
        assert!(fields.len() > apf_plan::LINEAR_SCAN_MAX);
        let mut pts = Vec::new();
        let (mut ties, mut cases) = (0, 0);
        for (fields, link_radius) in [(&fields[..], 0.0), (&fields[..], 0.02), (&fields[..8], 0.0)]
        {
            let model = ArmModel::new(arm.chain(), fields, link_radius, 0.0).unwrap();
            for case in 0..5_000 {
                let q: Vec<f64> = (0..5).map(|_| (unit(&mut state) - 0.5) * 2.0).collect();
                model.points_into(&q, &mut pts).unwrap();
                let got = model.obstacle_reading(&pts).unwrap();
                let ((value, contact), tied) = scan_every_pair(fields, &pts, link_radius);
                assert_eq!(
                    (got.value.to_bits(), got.contact),
                    (value.to_bits(), contact),
                    "case {case}, link radius {link_radius}: {got:?}"
                );
                ties += usize::from(tied > 0);
                let tip = *pts.last().unwrap();
                let got = model.point_reading(tip).unwrap();
                let ((value, contact), _) = scan_every_pair(fields, &[tip], 0.0);
                assert_eq!(
                    (got.value.to_bits(), got.contact),
                    (value.to_bits(), contact)
                );
                let o = case % fields.len();
                let got = model.obstacle_clearance(&pts, o).unwrap();
                let ((value, contact), _) = scan_every_pair(&fields[o..=o], &pts, link_radius);
                let Contact::Obstacle { piece, .. } = contact else {
                    unreachable!()
                };
                assert_eq!(
                    (got.value.to_bits(), got.contact),
                    (value.to_bits(), Contact::Obstacle { obstacle: o, piece })
                );
                cases += 1;
            }
        }
        // The tie the old scan broke otherwise is common on this arm.
        assert!(ties > 100, "{ties} ties in {cases} cases");
    }
}
