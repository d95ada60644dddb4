//! Quantities as text, in a scenario file's units and at a precision that matches the
//! quantity: lengths to [`LENGTH_RESOLUTION_M`] (0.01 mm) expressed in the file's unit (m: 5
//! decimals, cm: 3, mm: 2), angles to 0.001 deg or 1e-5 rad, times to [`TIME_DECIMALS`]
//! decimals of a second (0.1 ms).
//!
//! Text never shows `inf`, `NaN`, a 17-digit float or `-0.000`: non-finite values are
//! spelled out ([`NOT_A_NUMBER`], [`UNBOUNDED`]), a value that rounds to zero prints as
//! `0.000`, and magnitudes from [`SCIENTIFIC_FROM`] on print in scientific notation (a limit
//! of `1e308` is `1.000e308`, not 309 digits).

use glam::DVec3;

use crate::scenario::{AngleUnit, LengthUnit, Units};

/// Resolution of every printed length (m): 0.01 mm.
pub const LENGTH_RESOLUTION_M: f64 = 1e-5;
/// Decimals of a printed angle in degrees (0.001 deg).
pub const DEGREE_DECIMALS: usize = 3;
/// Decimals of a printed angle in radians (1e-5 rad).
pub const RADIAN_DECIMALS: usize = 5;
/// Decimals of a printed time in seconds (0.1 ms).
pub const TIME_DECIMALS: usize = 4;
/// Decimals of a printed limit ratio (`|v| / vmax`).
pub const RATIO_DECIMALS: usize = 4;
/// Decimals of a printed percentage.
pub const PERCENT_DECIMALS: usize = 2;
/// Magnitudes from here on print in scientific notation (fixed decimals would print a
/// `1e308` limit with 309 digits).
pub const SCIENTIFIC_FROM: f64 = 1e9;
/// Text of a NaN.
pub const NOT_A_NUMBER: &str = "undefined";
/// Text of an infinite value (with a sign when negative).
pub const UNBOUNDED: &str = "unbounded";

/// What the reports say of a planner run that the wall-clock safety net
/// (`planner.time_limit`) stopped: every other stop is reproducible from the seed.
pub const TIME_LIMIT_STOP: &str =
    "stopped on the time limit (result depends on the machine's speed)";

/// `report.json`'s `planner.stop_reason` of such a run (the key is absent otherwise).
pub const TIME_LIMIT_STOP_KEY: &str = "time-limit";

/// The sentence [`TIME_LIMIT_STOP`] when the wall-clock safety net stopped any part of the
/// run (`apf_plan::Stats::time_limited`), `None` when its deterministic budgets ended it.
#[must_use]
pub fn stop_reason(stats: &apf_plan::Stats) -> Option<&'static str> {
    stats.time_limited.then_some(TIME_LIMIT_STOP)
}

/// `x` with `decimals` decimals; never `-0.000`, `inf` or `NaN` (see the module docs).
#[must_use]
pub fn fixed(x: f64, decimals: usize) -> String {
    if x.is_nan() {
        return NOT_A_NUMBER.into();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            UNBOUNDED.into()
        } else {
            format!("-{UNBOUNDED}")
        };
    }
    if x.abs() >= SCIENTIFIC_FROM {
        return format!("{x:.decimals$e}");
    }
    let text = format!("{x:.decimals$}");
    // A value that rounds to zero prints without its sign.
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}

/// `x` rounded to `decimals` decimals as a number (for JSON display values): `-0.0` becomes
/// `0.0`; non-finite and huge values are returned unchanged.
#[must_use]
pub fn rounded(x: f64, decimals: usize) -> f64 {
    if !x.is_finite() || x.abs() >= SCIENTIFIC_FROM {
        return x;
    }
    let r: f64 = fixed(x, decimals).parse().unwrap_or(x);
    if r == 0.0 { 0.0 } else { r }
}

/// Decimals of a length printed in `unit` so that it resolves [`LENGTH_RESOLUTION_M`].
#[must_use]
pub fn length_decimals(unit: LengthUnit) -> usize {
    match unit {
        LengthUnit::M => 5,
        LengthUnit::Cm => 3,
        LengthUnit::Mm => 2,
    }
}

/// Decimals of an angle (and of angular rates) printed in `unit`.
#[must_use]
pub fn angle_decimals(unit: AngleUnit) -> usize {
    match unit {
        AngleUnit::Deg => DEGREE_DECIMALS,
        AngleUnit::Rad => RADIAN_DECIMALS,
    }
}

/// Formats SI quantities in a file's units (lengths in m, angles in rad, times in s in).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Format {
    units: Units,
}

impl Format {
    /// A formatter for `units`.
    #[must_use]
    pub fn new(units: Units) -> Self {
        Self { units }
    }

    /// The units it writes.
    #[must_use]
    pub fn units(&self) -> Units {
        self.units
    }

    /// Length unit symbol (`m`, `cm`, `mm`).
    #[must_use]
    pub fn length_unit(&self) -> &'static str {
        self.units.length.symbol()
    }

    /// Angle unit symbol (`deg`, `rad`).
    #[must_use]
    pub fn angle_unit(&self) -> &'static str {
        self.units.angle.symbol()
    }

    /// A length (m) as a number in the file's unit, without the unit.
    #[must_use]
    pub fn length_value(&self, metres: f64) -> String {
        fixed(
            metres / self.units.length.metres(),
            length_decimals(self.units.length),
        )
    }

    /// A length (m) in the file's unit, with the unit: `1.235 cm`.
    #[must_use]
    pub fn length(&self, metres: f64) -> String {
        format!("{} {}", self.length_value(metres), self.length_unit())
    }

    /// A length (m) that may be below the printed resolution (a solver's tolerance or
    /// residual): as [`Format::length`], but a non-zero value below
    /// [`LENGTH_RESOLUTION_M`] keeps three significant digits (`6.237e-10 m`).
    #[must_use]
    pub fn fine_length(&self, metres: f64) -> String {
        if metres != 0.0 && metres.abs() < LENGTH_RESOLUTION_M {
            format!(
                "{:.3e} {}",
                metres / self.units.length.metres(),
                self.length_unit()
            )
        } else {
            self.length(metres)
        }
    }

    /// A point (m) in the file's unit: `(59.000, 0.000, 15.000) cm`.
    #[must_use]
    pub fn point(&self, p: DVec3) -> String {
        format!(
            "({}, {}, {}) {}",
            self.length_value(p.x),
            self.length_value(p.y),
            self.length_value(p.z),
            self.length_unit()
        )
    }

    /// A length (m) in the file's unit rounded to the printed precision, as a number.
    #[must_use]
    pub fn length_number(&self, metres: f64) -> f64 {
        rounded(
            metres / self.units.length.metres(),
            length_decimals(self.units.length),
        )
    }

    /// A point (m) in the file's unit, every coordinate rounded as [`Format::length_number`].
    #[must_use]
    pub fn point_number(&self, p: DVec3) -> [f64; 3] {
        [p.x, p.y, p.z].map(|c| self.length_number(c))
    }

    /// An angle (rad) as a number in the file's unit, without the unit.
    #[must_use]
    pub fn angle_value(&self, radians: f64) -> String {
        fixed(
            radians / self.units.angle.radians(),
            angle_decimals(self.units.angle),
        )
    }

    /// An angle (rad) in the file's unit, with the unit: `2.458 deg`.
    #[must_use]
    pub fn angle(&self, radians: f64) -> String {
        format!("{} {}", self.angle_value(radians), self.angle_unit())
    }

    /// An angle (rad) in the file's unit rounded to the printed precision, as a number.
    #[must_use]
    pub fn angle_number(&self, radians: f64) -> f64 {
        rounded(
            radians / self.units.angle.radians(),
            angle_decimals(self.units.angle),
        )
    }

    /// An angular velocity (rad/s) with its unit: `120.000 deg/s`.
    #[must_use]
    pub fn angular_velocity(&self, rad_s: f64) -> String {
        format!("{} {}/s", self.angle_value(rad_s), self.angle_unit())
    }

    /// An angular acceleration (rad/s²) with its unit: `50.000 deg/s²`.
    #[must_use]
    pub fn angular_acceleration(&self, rad_s2: f64) -> String {
        format!("{} {}/s²", self.angle_value(rad_s2), self.angle_unit())
    }

    /// An angular jerk (rad/s³) with its unit: `250.000 deg/s³`.
    #[must_use]
    pub fn angular_jerk(&self, rad_s3: f64) -> String {
        format!("{} {}/s³", self.angle_value(rad_s3), self.angle_unit())
    }
}

/// Decimals of a direction-cosine or other dimensionless error.
pub const UNITLESS_DECIMALS: usize = 6;

/// An inverse-kinematics failure in the file's units at display precision (the IK
/// failures; any other [`dh_kin::KinError`] keeps its own text).
#[must_use]
pub fn kin_error(f: &Format, e: &dh_kin::KinError) -> String {
    use dh_kin::KinError as K;
    match e {
        K::OnBaseAxis {
            point,
            radial_distance,
            tolerance,
        } => format!(
            "target {} lies on the base axis (horizontal distance {} < tolerance {}): theta1 \
             is undefined",
            f.point(*point),
            f.length(*radial_distance),
            f.length(*tolerance)
        ),
        K::InsideBaseCylinder {
            point,
            radial_distance,
            base_radius,
        } => format!(
            "target {} lies inside the base cylinder (horizontal distance {} < base radius {})",
            f.point(*point),
            f.length(*radial_distance),
            f.length(*base_radius)
        ),
        K::OutOfReach {
            point,
            pitch,
            distance,
            min_reach,
            max_reach,
        } => format!(
            "target {} (pitch {}) is out of reach: shoulder-to-wrist distance {}, reachable \
             [{}, {}] {}",
            f.point(*point),
            f.angle(*pitch),
            f.length(*distance),
            f.length_value(*min_reach),
            f.length_value(*max_reach),
            f.length_unit()
        ),
        K::NoBranchWithinLimits {
            point,
            branches,
            joint,
            value,
            min,
            max,
        } => format!(
            "target {}: all {branches} IK branches violate joint limits; first branch: joint \
             {} = {} outside [{}, {}] {}",
            f.point(*point),
            joint + 1,
            f.angle(*value),
            f.angle_value(*min),
            f.angle_value(*max),
            f.angle_unit()
        ),
        K::NotConverged {
            iterations,
            position_error,
            approach_error,
            position_tolerance,
            approach_tolerance,
            ..
        } => format!(
            "numeric IK did not converge after {iterations} iterations: position error {} \
             (tolerance {}), approach error {} (tolerance {})",
            f.fine_length(*position_error),
            f.fine_length(*position_tolerance),
            fixed(*approach_error, UNITLESS_DECIMALS),
            fixed(*approach_tolerance, UNITLESS_DECIMALS)
        ),
        other => other.to_string(),
    }
}

/// A time (s) as a number, 0.1 ms resolution: `1.3503`.
#[must_use]
pub fn time_value(seconds: f64) -> String {
    fixed(seconds, TIME_DECIMALS)
}

/// A time (s) with its unit: `1.3503 s`.
#[must_use]
pub fn time(seconds: f64) -> String {
    format!("{} s", time_value(seconds))
}

/// A time (s) rounded to the printed 0.1 ms, as a number (JSON display values).
#[must_use]
pub fn time_number(seconds: f64) -> f64 {
    rounded(seconds, TIME_DECIMALS)
}

/// A limit ratio rounded to the printed [`RATIO_DECIMALS`], as a number.
#[must_use]
pub fn ratio_number(x: f64) -> f64 {
    rounded(x, RATIO_DECIMALS)
}

/// A percentage rounded to the printed [`PERCENT_DECIMALS`], as a number.
#[must_use]
pub fn percent_number(x: f64) -> f64 {
    rounded(x, PERCENT_DECIMALS)
}

/// A limit ratio (`|value| / limit`): `0.9940`.
#[must_use]
pub fn ratio(x: f64) -> String {
    fixed(x, RATIO_DECIMALS)
}

/// A percentage, without the sign: `52.05`.
#[must_use]
pub fn percent(x: f64) -> String {
    fixed(x, PERCENT_DECIMALS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(length: LengthUnit, angle: AngleUnit) -> Format {
        Format::new(Units { length, angle })
    }

    #[test]
    fn lengths_resolve_a_hundredth_of_a_millimetre_in_every_unit() {
        let d = 0.123_456_789;
        assert_eq!(fmt(LengthUnit::M, AngleUnit::Deg).length(d), "0.12346 m");
        assert_eq!(fmt(LengthUnit::Cm, AngleUnit::Deg).length(d), "12.346 cm");
        assert_eq!(fmt(LengthUnit::Mm, AngleUnit::Deg).length(d), "123.46 mm");
        // The float noise of 0.59 cm-scale arithmetic disappears.
        assert_eq!(
            fmt(LengthUnit::Cm, AngleUnit::Deg).length_value(0.589_999_999_999_999_9),
            "59.000"
        );
    }

    #[test]
    fn angles_print_to_a_thousandth_of_a_degree_or_1e5_rad() {
        let a = 10f64.to_radians();
        assert_eq!(fmt(LengthUnit::M, AngleUnit::Deg).angle(a), "10.000 deg");
        assert_eq!(fmt(LengthUnit::M, AngleUnit::Rad).angle(a), "0.17453 rad");
        assert_eq!(
            fmt(LengthUnit::M, AngleUnit::Rad).angular_velocity(1.0),
            "1.00000 rad/s"
        );
    }

    #[test]
    fn negative_zero_prints_without_its_sign() {
        assert_eq!(fixed(-0.0, 3), "0.000");
        assert_eq!(fixed(-0.000_4, 3), "0.000");
        assert_eq!(fixed(-0.000_6, 3), "-0.001");
        assert_eq!(rounded(-0.000_4, 3).to_bits(), 0f64.to_bits());
    }

    #[test]
    fn non_finite_and_huge_values_are_spelled_out() {
        assert_eq!(fixed(f64::INFINITY, 3), UNBOUNDED);
        assert_eq!(fixed(f64::NEG_INFINITY, 3), format!("-{UNBOUNDED}"));
        assert_eq!(fixed(f64::NAN, 3), NOT_A_NUMBER);
        let huge = fixed(1e308, 3);
        assert_eq!(huge, "1.000e308");
        assert!(huge.len() < 12);
    }

    #[test]
    fn residuals_below_the_resolution_keep_three_digits() {
        let f = fmt(LengthUnit::M, AngleUnit::Deg);
        assert_eq!(f.fine_length(6.236_918_403_906_43e-10), "6.237e-10 m");
        assert_eq!(f.fine_length(0.0), "0.00000 m");
        assert_eq!(f.fine_length(0.5), "0.50000 m");
    }

    #[test]
    fn times_resolve_a_tenth_of_a_millisecond() {
        assert_eq!(time(5.101_145_102_763_318), "5.1011 s");
        assert_eq!(time_value(2.0), "2.0000");
        assert_eq!(ratio(0.994_016_512), "0.9940");
        assert_eq!(percent(52.049_999), "52.05");
    }

    #[test]
    fn rounded_numbers_drop_float_noise() {
        assert_eq!(rounded(58.999_999_999_999_99, 3).to_bits(), 59f64.to_bits());
        assert_eq!(rounded(1.1e-17, 5).to_bits(), 0f64.to_bits());
        assert_eq!(rounded(1e308, 3).to_bits(), 1e308f64.to_bits());
    }
}
