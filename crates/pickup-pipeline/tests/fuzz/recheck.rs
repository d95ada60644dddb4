//! Independent re-verification of a verified plan from its `trajectory.csv` and the scenario
//! text, sharing no code with the pipeline: the scenario is read here with the `toml` crate,
//! the paper arm's link points are written out in closed form (docs/PAPER.md §1) and the
//! obstacles' distances are computed here.
//!
//! - Velocity: between consecutive samples the mean velocity `Δq/Δt` is some instantaneous
//!   velocity (mean value theorem), so `|Δq| <= vmax (Δt + e_t) + 2 e_q` must hold.
//! - Acceleration: for three regular samples `h` apart, `(q₊ - 2q + q₋)/h²` is some
//!   instantaneous acceleration (the trajectory is C²), so it is at most `amax` plus the
//!   rounding of the printed angles, `4 e_q / h²`.
//! - Position limits: every sampled angle within the paper arm's ±180°.
//! - Clearance at every sample: the tool point (the CSV's `x, y, z`) at least the required
//!   clearance from every obstacle; every piece of the arm, sampled at [`PIECE_SAMPLES`]
//!   points, at least the link radius. A sampled minimum is never below the true minimum,
//!   so these checks can only miss a violation between points, never invent one.

use toml::{Table, Value};

/// Rounding of the printed angles (9 decimals): half a unit of the last place.
const E_Q: f64 = 5e-10;
/// Rounding of the printed times (6 decimals).
const E_T: f64 = 5e-7;
/// Rounding of the printed tool coordinates (6 decimals), file length unit.
const E_X: f64 = 5e-7;
/// Relative slack on a limit (floating-point evaluation of the quintics).
const REL: f64 = 1e-6;
/// Absolute slack on a distance (m): FK of rounded angles, floating point.
const DIST_TOL_M: f64 = 1e-8;
/// Points per arm piece in the clearance re-check.
const PIECE_SAMPLES: usize = 32;
/// The paper arm's joint limits (deg): ±180° on every joint (docs/PAPER.md §2).
const POSITION_LIMIT_DEG: f64 = 180.0;
/// The paper arm's lengths (m): d1, a2, a3, a4, d5 (docs/PAPER.md §1).
const PAPER_ARM_M: [f64; 5] = [0.24, 0.33, 0.21, 0.05, 0.09];
/// Table 1 limits (deg/s, deg/s²), the preset's defaults.
const TABLE1_V: [f64; 5] = test_support::paper::TABLE1_MAX_VELOCITY_DEG;
const TABLE1_A: [f64; 5] = test_support::paper::TABLE1_MAX_ACCELERATION_DEG;

/// Why a plan could not be re-checked (not a failure of the plan).
#[derive(Debug)]
pub(crate) enum Skip {
    /// Not the paper arm (custom links): no closed form here.
    CustomRobot,
    /// A key this re-check does not read in the form given.
    Unreadable(&'static str),
}

impl Skip {
    /// A label for the figures.
    pub(crate) fn label(&self) -> String {
        match self {
            Skip::CustomRobot => "custom robot".into(),
            Skip::Unreadable(key) => format!("unreadable {key}"),
        }
    }
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    }
}

fn get<'a>(t: &'a Table, path: &[&str]) -> Option<&'a Value> {
    let mut cur = t.get(path[0])?;
    for k in &path[1..] {
        cur = cur.as_table()?.get(*k)?;
    }
    Some(cur)
}

fn num_at(t: &Table, path: &[&str], default: f64, what: &'static str) -> Result<f64, Skip> {
    get(t, path).map_or(Ok(default), |v| num(v).ok_or(Skip::Unreadable(what)))
}

fn vec3(v: &Value, what: &'static str) -> Result<[f64; 3], Skip> {
    let a = v.as_array().ok_or(Skip::Unreadable(what))?;
    let xs: Vec<f64> = a
        .iter()
        .map(num)
        .collect::<Option<_>>()
        .ok_or(Skip::Unreadable(what))?;
    match xs.as_slice() {
        [x, y] => Ok([*x, *y, 0.0]),
        [x, y, z] => Ok([*x, *y, *z]),
        _ => Err(Skip::Unreadable(what)),
    }
}

/// An obstacle in metres.
enum Obstacle {
    Sphere([f64; 3], f64),
    Cylinder([f64; 3], f64, f64),
    Box([f64; 3], [f64; 3]),
}

impl Obstacle {
    /// Signed distance (m), negative inside.
    fn distance(&self, p: [f64; 3]) -> f64 {
        match *self {
            Obstacle::Sphere(c, r) => {
                ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt() - r
            }
            Obstacle::Cylinder(c, r, h) => {
                let radial = (p[0] - c[0]).hypot(p[1] - c[1]) - r;
                let axial = (p[2] - c[2]).abs() - h / 2.0;
                if radial <= 0.0 && axial <= 0.0 {
                    radial.max(axial)
                } else {
                    radial.max(0.0).hypot(axial.max(0.0))
                }
            }
            Obstacle::Box(c, h) => {
                let q: Vec<f64> = (0..3).map(|k| (p[k] - c[k]).abs() - h[k]).collect();
                let outside = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
                let inside = q[0].max(q[1]).max(q[2]).min(0.0);
                outside + inside
            }
        }
    }
}

/// The paper arm's points (m): floor under the base, shoulder, elbow, wrist, the corner of
/// the a4/d5 L-shape, tool; `q` in rad (docs/PAPER.md §1, the closed-form FK).
fn arm_points(q: &[f64]) -> [[f64; 3]; 6] {
    let [d1, a2, a3, a4, d5] = PAPER_ARM_M;
    let (s1, c1) = q[0].sin_cos();
    let (s2, c2) = q[1].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
    // (horizontal distance from the base axis, height) of each point.
    let planar = [
        (0.0, 0.0),
        (0.0, d1),
        (a2 * c2, d1 - a2 * s2),
        (a2 * c2 + a3 * c23, d1 - a2 * s2 - a3 * s23),
        (
            a2 * c2 + a3 * c23 + a4 * c234,
            d1 - a2 * s2 - a3 * s23 - a4 * s234,
        ),
        (
            a2 * c2 + a3 * c23 + a4 * c234 - d5 * s234,
            d1 - a2 * s2 - a3 * s23 - a4 * s234 - d5 * c234,
        ),
    ];
    planar.map(|(rho, z)| [c1 * rho, s1 * rho, z])
}

/// Re-checks a verified plan; `Ok(problems)` lists every violation found (empty: the plan
/// holds).
/// The number of columns of `trajectory.csv` and the index of its `x_*` column.
fn tool_columns(csv: &str) -> (usize, usize) {
    let header: Vec<&str> = csv.lines().next().unwrap_or("").split(',').collect();
    let x = header
        .iter()
        .position(|c| c.starts_with("x_"))
        .unwrap_or(header.len());
    (header.len(), x)
}

pub(crate) fn recheck(scenario: &str, csv: &str) -> Result<Vec<String>, Skip> {
    let t: Table = scenario.parse().map_err(|_| Skip::Unreadable("toml"))?;
    if get(&t, &["robot", "links"]).is_some() {
        return Err(Skip::CustomRobot);
    }
    let length = match get(&t, &["units", "length"]).map(Value::as_str) {
        None => 1.0,
        Some(Some("m")) => 1.0,
        Some(Some("cm")) => 0.01,
        Some(Some("mm")) => 0.001,
        Some(_) => return Err(Skip::Unreadable("units.length")),
    };
    let (angle, deg) = match get(&t, &["units", "angle"]).map(Value::as_str) {
        None | Some(Some("deg")) => (1f64.to_radians(), true),
        Some(Some("rad")) => (1.0, false),
        Some(_) => return Err(Skip::Unreadable("units.angle")),
    };
    // Limits in the file's angle unit (the CSV's).
    let limits = |key: &'static str, table: [f64; 5]| -> Result<Vec<f64>, Skip> {
        match get(&t, &["robot", key]) {
            None => Ok(table
                .iter()
                .map(|d| if deg { *d } else { d.to_radians() })
                .collect()),
            Some(v) => v
                .as_array()
                .and_then(|a| a.iter().map(num).collect::<Option<Vec<f64>>>())
                .filter(|a| a.len() == 5)
                .ok_or(Skip::Unreadable(key)),
        }
    };
    let vmax = limits("max_velocity", TABLE1_V)?;
    let amax = limits("max_acceleration", TABLE1_A)?;
    let rate = num_at(&t, &["output", "sample_rate"], 1000.0, "output.sample_rate")?;
    let clearance = num_at(&t, &["planner", "clearance"], 0.0, "planner.clearance")? * length;
    let radius = num_at(&t, &["robot", "link_radius"], 0.0, "robot.link_radius")? * length;
    let mut obstacles = Vec::new();
    if let Some(list) = t.get("obstacles") {
        for o in list.as_array().ok_or(Skip::Unreadable("obstacles"))? {
            let o = o.as_table().ok_or(Skip::Unreadable("obstacles"))?;
            let field = |k: &str| o.get(k).and_then(num).map(|x| x * length);
            let c = vec3(o.get("center").ok_or(Skip::Unreadable("center"))?, "center")?
                .map(|x| x * length);
            obstacles.push(match o.get("shape").and_then(Value::as_str) {
                Some("sphere") => {
                    Obstacle::Sphere(c, field("radius").ok_or(Skip::Unreadable("radius"))?)
                }
                Some("cylinder") => Obstacle::Cylinder(
                    c,
                    field("radius").ok_or(Skip::Unreadable("radius"))?,
                    field("height").ok_or(Skip::Unreadable("height"))?,
                ),
                Some("box") => Obstacle::Box(
                    c,
                    vec3(
                        o.get("half_extents")
                            .ok_or(Skip::Unreadable("half_extents"))?,
                        "half_extents",
                    )?
                    .map(|x| x * length),
                ),
                _ => return Err(Skip::Unreadable("shape")),
            });
        }
    }

    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut problems = Vec::new();
    // Columns found by their names: t, q1..q5 first, the tool point `x_*, y_*, z_*` wherever
    // the header puts it (after the velocity, acceleration and jerk columns).
    let (columns, x) = tool_columns(csv);
    for (i, line) in csv.lines().enumerate().skip(1) {
        let row: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        if row.len() != columns || row.iter().any(|x| !x.is_finite()) {
            problems.push(format!(
                "csv line {}: not {columns} finite numbers: {line}",
                i + 1
            ));
            return Ok(problems);
        }
        rows.push(row);
    }
    if rows.is_empty() {
        problems.push("csv has no samples".into());
        return Ok(problems);
    }
    let n = rows.len();
    let h = 1.0 / rate;
    for (k, row) in rows.iter().enumerate() {
        let q = &row[1..6];
        for j in 0..5 {
            let lim = POSITION_LIMIT_DEG * if deg { 1.0 } else { 1f64.to_radians() };
            if q[j].abs() > lim * (1.0 + REL) {
                problems.push(format!(
                    "t = {}: joint {} at {} beyond its limit {lim}",
                    row[0],
                    j + 1,
                    q[j]
                ));
            }
        }
        if k + 1 < n {
            let next = &rows[k + 1];
            // Regular samples are exactly 1/rate apart; the last one is the end instant,
            // printed to 6 decimals.
            let dt = if k + 2 < n {
                h
            } else {
                next[0] - row[0] + 2.0 * E_T
            };
            for j in 0..5 {
                let dq = (next[1 + j] - q[j]).abs();
                let bound = vmax[j] * (1.0 + REL) * dt + 2.0 * E_Q;
                if dq > bound {
                    problems.push(format!(
                        "t = {}: joint {} moves {dq} in {dt} s, mean speed {} above its limit {}",
                        row[0],
                        j + 1,
                        dq / dt,
                        vmax[j]
                    ));
                }
            }
        }
        if k >= 1 && k + 2 < n {
            let (prev, next) = (&rows[k - 1], &rows[k + 1]);
            for j in 0..5 {
                let a = (next[1 + j] - 2.0 * q[j] + prev[1 + j]) / (h * h);
                let bound = amax[j] * (1.0 + REL) + 4.0 * E_Q / (h * h);
                if a.abs() > bound {
                    problems.push(format!(
                        "t = {}: joint {} second difference {a} above its limit {}",
                        row[0],
                        j + 1,
                        amax[j]
                    ));
                }
            }
        }
        if obstacles.is_empty() {
            continue;
        }
        let qr: Vec<f64> = q.iter().map(|x| x * angle).collect();
        let points = arm_points(&qr);
        let tool = [row[x] * length, row[x + 1] * length, row[x + 2] * length];
        let fk_gap = (0..3)
            .map(|i| (tool[i] - points[5][i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if fk_gap > E_X * length * 2.0 + DIST_TOL_M {
            problems.push(format!(
                "t = {}: CSV tool point {tool:?} is {fk_gap} m from FK of its angles",
                row[0]
            ));
        }
        for (i, o) in obstacles.iter().enumerate() {
            let d = o.distance(tool);
            if d < clearance - E_X * length * 2.0 - DIST_TOL_M {
                problems.push(format!(
                    "t = {}: tool {d} m from obstacles[{i}], required {clearance} m",
                    row[0]
                ));
            }
            for piece in 0..5 {
                let (a, b) = (points[piece], points[piece + 1]);
                for s in 0..=PIECE_SAMPLES {
                    let u = s as f64 / PIECE_SAMPLES as f64;
                    let p = [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]));
                    let d = o.distance(p);
                    if d < radius - DIST_TOL_M {
                        problems.push(format!(
                            "t = {}: arm piece {} ({p:?}) {d} m from obstacles[{i}], link radius {radius} m",
                            row[0],
                            piece + 1
                        ));
                        break;
                    }
                }
            }
        }
        if problems.len() > 20 {
            break;
        }
    }
    Ok(problems)
}

#[test]
fn recheck_accepts_a_verified_plan_and_rejects_a_doctored_one() {
    let text =
        std::fs::read_to_string(crate::workspace().join("scenarios/paper/general-obstacle.toml"))
            .expect("scenario");
    let s = pickup_pipeline::scenario::parse(&text, "general-obstacle", "general-obstacle")
        .expect("valid");
    let outcome = pickup_pipeline::run::plan(&s).expect("plan");
    assert!(outcome.verified());
    let csv = pickup_pipeline::report::trajectory_csv(&outcome).expect("csv");
    let problems = recheck(&text, &csv).expect("readable");
    assert!(problems.is_empty(), "{problems:?}");
    // Half the acceleration limits: seen at a sample of the peak.
    let slow = text.replace(
        "max_acceleration = [50, 50, 50, 75, 75]",
        "max_acceleration = [25, 25, 25, 37.5, 37.5]",
    );
    let problems = recheck(&slow, &csv).expect("readable");
    assert!(
        problems.iter().any(|p| p.contains("second difference")),
        "{problems:?}"
    );
    // A sphere on the tool's path: the tool and the last arm piece are seen inside it.
    let lines: Vec<&str> = csv.lines().collect();
    let mid: Vec<&str> = lines[lines.len() / 2].split(',').collect();
    let (_, x) = tool_columns(&csv);
    let blocked = format!(
        "{text}\n[[obstacles]]\nshape = \"sphere\"\ncenter = [{}, {}, {}]\nradius = 1\n",
        mid[x],
        mid[x + 1],
        mid[x + 2]
    );
    let problems = recheck(&blocked, &csv).expect("readable");
    assert!(
        problems
            .iter()
            .any(|p| p.contains("tool") && p.contains("obstacles[1]")),
        "{problems:?}"
    );
}
