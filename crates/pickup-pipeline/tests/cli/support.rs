//! Running the binary, scenario files, and independent re-checks.

use std::path::{Path, PathBuf};
use std::process::Command;

pub(crate) struct Run {
    pub(crate) code: i32,
    pub(crate) stdout: String,
    pub(crate) stderr: String,
}

impl Run {
    pub(crate) fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.stdout).unwrap_or_else(|e| {
            panic!(
                "stdout is not JSON ({e}):\n{}\nstderr:\n{}",
                self.stdout, self.stderr
            )
        })
    }
}

pub(crate) fn pickup(args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(args)
        .current_dir(workspace())
        .output()
        .expect("run pickup");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

pub(crate) fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh temporary directory for one test.
pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pickup-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Writes a scenario into a temporary directory and returns its path as a string.
pub(crate) fn scenario_file(name: &str, text: &str) -> String {
    let path = temp_dir(name).join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("write scenario");
    path.display().to_string()
}

/// The `report.json` that `plan --out` or `tour --out` wrote into `out`.
pub(crate) fn report_json(out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("valid JSON")
}

pub(crate) fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

pub(crate) fn vec_f(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}

/// The paper arm's forward kinematics in closed form (docs/PAPER.md §1), cm and degrees:
/// independent of dh-kin.
pub(crate) fn paper_fk_cm(q_deg: &[f64]) -> [f64; 3] {
    let q: Vec<f64> = q_deg.iter().map(|d| d.to_radians()).collect();
    let (d1, a2, a3, a4, d5) = (24.0, 33.0, 21.0, 5.0, 9.0);
    let (s2, c2) = q[1].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
    let rho = a2 * c2 + a3 * c23 + a4 * c234 - d5 * s234;
    [
        q[0].cos() * rho,
        q[0].sin() * rho,
        d1 - a2 * s2 - a3 * s23 - a4 * s234 - d5 * c234,
    ]
}

/// Rest-to-rest quintic optimum (s) for a move of `d` with limits `v`, `a` (docs/PAPER.md §3).
pub(crate) fn rest_to_rest_optimum(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    (15.0 * d / (8.0 * v)).max((10.0 * d / (3f64.sqrt() * a)).sqrt())
}

/// The paper's 9-bit grid over [0, 5] s.
pub(crate) const GRID_STEP: f64 = 5.0 / 511.0;

pub(crate) fn grid_ceil(h: f64) -> f64 {
    (h / GRID_STEP - 1e-9).ceil() * GRID_STEP
}

/// Half a unit of the last digit `report.json` keeps (its display values are rounded as the
/// text prints them, README "Outputs"): angles to 0.001 deg, so a printed angle is within
/// this of the plan's.
pub(crate) const HALF_DEG: f64 = 0.0005;
/// Half of 0.01 mm in cm (lengths in a cm file keep 3 decimals).
pub(crate) const HALF_CM: f64 = 0.0005;
/// Half of 0.01 mm in m (5 decimals).
pub(crate) const HALF_M: f64 = 0.000_005;
/// Half of 0.1 ms (times keep 4 decimals).
pub(crate) const HALF_S: f64 = 0.000_05;

/// The sum of the paper arm's link lengths (cm): d1 24 + a2 33 + a3 21 + a4 5 + d5 9. No
/// point of the arm is farther than this from any joint axis.
pub(crate) const PAPER_ARM_REACH_CM: f64 = 92.0;

/// How far the tool point computed from `joints` angles, each rounded to within
/// [`HALF_DEG`], can be from the point of the exact angles, when no point of the arm is
/// farther than `reach` from any joint axis: `joints reach HALF_DEG` (in radians); plus
/// `half_length`, the rounding of the printed point itself.
pub(crate) fn fk_rounding_tolerance(joints: usize, reach: f64, half_length: f64) -> f64 {
    #[allow(clippy::cast_precision_loss)]
    let n = joints as f64;
    n * reach * HALF_DEG.to_radians() + half_length
}

/// How much [`rest_to_rest_optimum`] can move when the two end angles of the move are each
/// rounded to within [`HALF_DEG`]: its spread over `|d| ± 2 HALF_DEG`, plus the rounding of a
/// printed time ([`HALF_S`]).
pub(crate) fn optimum_rounding_tolerance(d: f64, v: f64, a: f64) -> f64 {
    let (lo, hi) = (
        (d.abs() - 2.0 * HALF_DEG).max(0.0),
        d.abs() + 2.0 * HALF_DEG,
    );
    rest_to_rest_optimum(hi, v, a) - rest_to_rest_optimum(lo, v, a) + HALF_S
}
