//! Test helpers shared by the pickup crates. Not published.
//!
//! - [`assert_close!`]: compares two floating-point values with an absolute tolerance and
//!   prints the actual difference when it fails.
//! - [`parse_csv`]: a minimal reader for the paper's numeric CSV tables (header row, then
//!   rows of numbers; a non-numeric first column such as `1-2` is kept as a label).
//! - [`paper`]: the paper's tables, as CSV text and (Tables 1 and 5) as arrays, the one
//!   home of these numbers for every test and benchmark.
//! - [`unit_f64`]: a uniform `f64` in `[0, 1)` from 64 random bits, for seeded generators.
//! - [`CUSTOM_ARM_SCENARIO`]: the paper arm written out as a custom D-H chain, a scenario
//!   fixture for the pipeline's tests.

/// A uniform `f64` in `[0, 1)` from the top 53 bits of `bits` (one `next_u64` draw of a
/// seeded ChaCha generator): every result is a multiple of `2^-53`, the same on every
/// platform.
#[must_use]
pub fn unit_f64(bits: u64) -> f64 {
    /// `2^-53`: the spacing of the results.
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    (bits >> 11) as f64 * SCALE
}

/// Asserts that `|actual - expected| <= tol`, printing both values and the difference.
///
/// ```
/// test_support::assert_close!(1.0, 1.0 + 1e-12, 1e-9);
/// test_support::assert_close!(2.0, 2.05, 0.1, "segment {}", 3);
/// ```
#[macro_export]
macro_rules! assert_close {
    ($actual:expr, $expected:expr, $tol:expr $(,)?) => {
        $crate::assert_close!($actual, $expected, $tol, "values differ")
    };
    ($actual:expr, $expected:expr, $tol:expr, $($msg:tt)+) => {{
        let (a, e, t): (f64, f64, f64) = ($actual as f64, $expected as f64, $tol as f64);
        let diff = (a - e).abs();
        assert!(
            diff <= t && a.is_finite() == e.is_finite(),
            "{}: actual {} expected {} |diff| {:e} > tol {:e}",
            format!($($msg)+),
            a,
            e,
            diff,
            t
        );
    }};
}

/// One row of a CSV table: the first column as text, the remaining columns as numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The first column verbatim (a point number or a segment label such as `1-2`).
    pub label: String,
    /// The remaining columns parsed as `f64`.
    pub values: Vec<f64>,
}

/// Parses CSV text with one header row into rows.
///
/// # Panics
/// Panics (this is test support) when a value after the first column is not a number.
#[must_use]
pub fn parse_csv(text: &str) -> Vec<Row> {
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let mut cols = line.split(',').map(str::trim);
            let label = cols.next().unwrap_or_default().to_string();
            let values = cols
                .map(|c| {
                    c.parse::<f64>()
                        .unwrap_or_else(|_| panic!("not a number: {c:?} in {line:?}"))
                })
                .collect();
            Row { label, values }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_labels_and_values() {
        let rows = parse_csv("segment,a,b\n1-2,0.5,1\n2-3,2,3.25\n");
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].label, "2-3");
        assert_close!(rows[1].values[1], 3.25, 0.0);
    }

    #[test]
    fn unit_f64_spans_zero_to_just_below_one() {
        assert_close!(unit_f64(0), 0.0, 0.0);
        assert_close!(unit_f64(u64::MAX), 1.0 - 2f64.powi(-53), 0.0);
        assert_close!(unit_f64(1 << 63), 0.5, 0.0);
        // The low 11 bits are dropped.
        assert_close!(unit_f64((1 << 63) | 0x7FF), 0.5, 0.0);
    }

    #[test]
    fn table1_arrays_are_the_csv() {
        let rows = parse_csv(paper::TABLE1_JOINT_LIMITS);
        assert_eq!(rows.len(), 5);
        for (j, row) in rows.iter().enumerate() {
            assert_eq!(row.label, (j + 1).to_string());
            assert_close!(row.values[0], paper::TABLE1_MAX_VELOCITY_DEG[j], 0.0);
            assert_close!(row.values[1], paper::TABLE1_MAX_ACCELERATION_DEG[j], 0.0);
        }
    }

    #[test]
    fn table5_array_is_the_csv() {
        let rows = parse_csv(paper::TABLE5_JOINT_ANGLES_DEG);
        assert_eq!(rows.len(), paper::TABLE5_JOINT_ANGLES.len());
        for (row, angles) in rows.iter().zip(&paper::TABLE5_JOINT_ANGLES) {
            assert_eq!(row.values.len(), 5);
            for (v, a) in row.values.iter().zip(angles) {
                assert_close!(*v, *a, 0.0, "point {}", row.label);
            }
        }
    }

    /// Table 7's optimised total, the number the paper's GA is judged by (8.718 s), and its
    /// "after" column is the per-segment maximum of Table 6 (a fixture check: it moved here
    /// from cosine-ga's tests, which test crate code).
    /// Half a unit of the 4th decimal, the precision Tables 6 and 7 are printed to (s).
    const TABLE_PRINT_TOL_S: f64 = 5e-5;
    /// The paper quotes the total to 3 decimals (s).
    const TOTAL_TOL_S: f64 = 1e-3;

    #[test]
    fn table7_total_is_8_718_s_and_the_maxima_of_table6() {
        let table7 = parse_csv(paper::TABLE7_SEGMENT_TIMES_S);
        let table6 = parse_csv(paper::TABLE6_GA_JOINT_TIMES_S);
        assert_eq!(table7.len(), 9);
        assert_eq!(table6.len(), 9);
        let total: f64 = table7.iter().map(|r| r.values[1]).sum();
        assert_close!(total, 8.718, TOTAL_TOL_S, "Table 7 total");
        for (seg, joints) in table7.iter().zip(&table6) {
            assert_eq!(seg.label, joints.label);
            let max = joints.values.iter().copied().fold(0.0, f64::max);
            assert_close!(
                seg.values[1],
                max,
                TABLE_PRINT_TOL_S,
                "segment {}",
                seg.label
            );
        }
    }

    #[test]
    #[should_panic(expected = "tol")]
    fn assert_close_fails_when_far() {
        assert_close!(1.0, 1.5, 0.1);
    }
}

/// The paper's tables as CSV text (copied from the paper's data; corrected values as
/// described in `docs/PAPER.md`). Lengths in cm, angles in degrees, times in seconds.
pub mod paper {
    /// Table 1: joint velocity (deg/s) and acceleration (deg/s^2) limits.
    pub const TABLE1_JOINT_LIMITS: &str = include_str!("../data/table1_joint_limits.csv");
    /// Table 1's velocity limits (deg/s), joints 1..5 (the CSV's second column).
    pub const TABLE1_MAX_VELOCITY_DEG: [f64; 5] = [120.0, 120.0, 120.0, 150.0, 150.0];
    /// Table 1's acceleration limits (deg/s²), joints 1..5 (the CSV's third column).
    pub const TABLE1_MAX_ACCELERATION_DEG: [f64; 5] = [50.0, 50.0, 50.0, 75.0, 75.0];
    /// Table 2: improved-APF 2-D path (cm).
    pub const TABLE2_APF_2D_PATH_CM: &str = include_str!("../data/table2_apf_2d_path_cm.csv");
    /// Table 3: RRT* 2-D path (cm).
    pub const TABLE3_RRTSTAR_2D_PATH_CM: &str =
        include_str!("../data/table3_rrtstar_2d_path_cm.csv");
    /// Table 4: improved-APF 3-D path of experiment 2 (cm).
    pub const TABLE4_APF_3D_PATH_CM: &str = include_str!("../data/table4_apf_3d_path_cm.csv");
    /// Table 5: joint angles of experiment 2 (deg).
    pub const TABLE5_JOINT_ANGLES_DEG: &str = include_str!("../data/table5_joint_angles_deg.csv");
    /// Table 5's joint angles (deg), points 1..10, joints 1..5 (the CSV as an array).
    pub const TABLE5_JOINT_ANGLES: [[f64; 5]; 10] = [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [2.46, -9.41, 29.06, -19.65, 2.46],
        [5.05, -11.60, 39.94, -28.34, 5.05],
        [7.80, -12.52, 47.88, -35.36, 7.80],
        [8.67, -14.87, 60.99, -46.12, 8.67],
        [11.02, -15.11, 68.87, -53.76, 11.02],
        [14.50, -12.85, 68.52, -55.66, 14.50],
        [18.01, -10.33, 67.19, -56.86, 18.01],
        [21.52, -7.56, 64.86, -57.31, 21.52],
        [23.96, -4.64, 61.91, -57.28, 23.96],
    ];
    /// Table 6: GA joint times per segment (s).
    pub const TABLE6_GA_JOINT_TIMES_S: &str = include_str!("../data/table6_ga_joint_times_s.csv");
    /// Table 7: segment times before/after optimisation (s), experiment 2.
    pub const TABLE7_SEGMENT_TIMES_S: &str = include_str!("../data/table7_segment_times_s.csv");
    /// Table 8: improved-APF path of the local-minimum experiment (cm).
    pub const TABLE8_APF_LOCAL_MINIMUM_PATH_CM: &str =
        include_str!("../data/table8_apf_local_minimum_path_cm.csv");
    /// Table 9: segment times of the local-minimum experiment (s).
    pub const TABLE9_SEGMENT_TIMES_S: &str = include_str!("../data/table9_segment_times_s.csv");
}

/// A scenario (TOML, cm and degrees) with the paper arm written out as modified D-H links
/// instead of its preset, Table 1's limits, a pole between start and goal, and no
/// `[planner]` or `[timing]` table: tests append what they need. Its tool orientation is not
/// a linear coupling of the joints, and its IK is the numeric one.
pub const CUSTOM_ARM_SCENARIO: &str = r#"
name = "custom-arm"
[units]
length = "cm"
angle = "deg"
[robot]
convention = "modified"
links = [
  { alpha = 0,   a = 0,  d = 24 },
  { alpha = -90, a = 0,  d = 0 },
  { alpha = 0,   a = 33, d = 0 },
  { alpha = 0,   a = 21, d = 0 },
  { alpha = -90, a = 5,  d = 9 },
]
max_velocity = [120, 120, 120, 150, 150]
max_acceleration = [50, 50, 50, 75, 75]
[task]
start = [59, 0, 15]
goal = [45, 20, 0]
[[obstacles]]
shape = "cylinder"
center = [53, 10, 20]
radius = 1
height = 40
"#;

/// The `[robot]` table (m, degrees: the scenario defaults) of a six-joint arm of the UR5's
/// shape, standard D-H, Table 1-like limits, 3 cm links: a custom chain with several IK
/// shapes at every reachable point (shoulder, elbow and wrist each either way). Tests and
/// studies append `[task]` and what else they need.
pub const UR5_SHAPED_ROBOT: &str = "[robot]\nconvention = \"standard\"\nlinks = [\
{ alpha = 90, a = 0, d = 0.089 }, { alpha = 0, a = -0.425, d = 0 }, { alpha = 0, a = -0.392, d = 0 }, \
{ alpha = 90, a = 0, d = 0.109 }, { alpha = -90, a = 0, d = 0.095 }, { alpha = 0, a = 0, d = 0.082 }]\n\
max_velocity = [120, 120, 120, 150, 150, 150]\nmax_acceleration = [50, 50, 50, 75, 75, 75]\n\
link_radius = 0.03\n";
