//! Per-joint kinematic limits.

use crate::error::QuinticError;

/// How far beyond its position range a joint may be (rad) and still be within it: the
/// rounding allowance of inverse kinematics and of a verification that checks the same
/// range (the value of `dh_kin::LIMIT_TOLERANCE`, which this crate does not depend on).
pub const RANGE_TOLERANCE: f64 = 1e-9;

/// Velocity, acceleration and optional jerk limits of one joint (magnitudes, symmetric about
/// zero), and its optional position range. Units: rad, rad/s, rad/s², rad/s³ (m, m/s, … for
/// a prismatic joint).
///
/// The fields are public for convenience; every function that uses them validates them
/// (the rates finite and strictly positive, [`QuinticError::InvalidLimit`] otherwise; the
/// range finite and not reversed, [`QuinticError::InvalidRange`] otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest allowed |velocity| (rad/s).
    pub velocity: f64,
    /// Largest allowed |acceleration| (rad/s²).
    pub acceleration: f64,
    /// Largest allowed |jerk| (rad/s³), or `None` for no jerk limit (the paper has none).
    pub jerk: Option<f64>,
    /// The joint's position range `(min, max)` (rad), or `None` for none. The spline
    /// optimisers ([`crate::smooth`], [`crate::optimal`]) keep every piece within it by its
    /// exact position extrema (a spline through waypoints can swing past a waypoint at the
    /// range's edge); the rest-to-rest timings need not (their pieces are monotone between
    /// the waypoints).
    pub position: Option<(f64, f64)>,
}

impl Limits {
    /// Velocity and acceleration limits without a jerk limit.
    ///
    /// # Errors
    /// [`QuinticError::InvalidLimit`] when a limit is not finite and strictly positive.
    pub fn new(velocity: f64, acceleration: f64) -> Result<Limits, QuinticError> {
        let l = Limits {
            velocity,
            acceleration,
            jerk: None,
            position: None,
        };
        l.validate()?;
        Ok(l)
    }

    /// The same limits with a jerk limit `jerk` (rad/s³).
    ///
    /// # Errors
    /// [`QuinticError::InvalidLimit`] when `jerk` is not finite and strictly positive.
    pub fn with_jerk(self, jerk: f64) -> Result<Limits, QuinticError> {
        let l = Limits {
            jerk: Some(jerk),
            ..self
        };
        l.validate()?;
        Ok(l)
    }

    /// The same limits with the position range `[min, max]` (rad).
    ///
    /// # Errors
    /// [`QuinticError::InvalidRange`] when `min` or `max` is not finite or `min > max`.
    pub fn with_position(self, min: f64, max: f64) -> Result<Limits, QuinticError> {
        let l = Limits {
            position: Some((min, max)),
            ..self
        };
        l.validate()?;
        Ok(l)
    }

    /// Whether `q` (rad) lies in the position range, [`RANGE_TOLERANCE`] allowed (always,
    /// without a range).
    #[must_use]
    pub fn contains(&self, q: f64) -> bool {
        self.position
            .is_none_or(|(lo, hi)| q >= lo - RANGE_TOLERANCE && q <= hi + RANGE_TOLERANCE)
    }

    /// Whether the piece `q` of this joint stays in the position range ([`Limits::contains`]
    /// of its exact position extrema); always, without a range (no extrema computed).
    #[must_use]
    pub fn range_holds(&self, q: &crate::Quintic) -> bool {
        self.position.is_none() || {
            let e = q.position_extrema();
            self.contains(e.min.value) && self.contains(e.max.value)
        }
    }

    /// Checks every limit is finite and strictly positive, and the position range finite
    /// and not reversed.
    ///
    /// # Errors
    /// [`QuinticError::InvalidLimit`] naming the first bad limit,
    /// [`QuinticError::InvalidRange`] for a bad position range.
    pub fn validate(&self) -> Result<(), QuinticError> {
        self.validate_named(&|| "limits".to_string())
    }

    /// As [`Limits::validate`], naming the fields `prefix.velocity` etc.
    pub(crate) fn validate_named(&self, prefix: &dyn Fn() -> String) -> Result<(), QuinticError> {
        let check = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(QuinticError::InvalidLimit {
                    field: format!("{}.{name}", prefix()),
                    value: v,
                })
            }
        };
        check("velocity", self.velocity)?;
        check("acceleration", self.acceleration)?;
        if let Some(j) = self.jerk {
            check("jerk", j)?;
        }
        if let Some((lo, hi)) = self.position
            && !(lo.is_finite() && hi.is_finite() && lo <= hi)
        {
            return Err(QuinticError::InvalidRange {
                field: format!("{}.position", prefix()),
                min: lo,
                max: hi,
            });
        }
        Ok(())
    }
}
