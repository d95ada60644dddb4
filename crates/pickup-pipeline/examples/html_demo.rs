//! Writes a `report.html` of a small synthetic scene: a 2-joint arm (a yaw joint on a
//! column, an elbow) swinging past a sphere, a pole and a box over the ground, with a
//! rest-to-rest quintic in each joint. It shows what `pickup plan --out` will write.
//!
//! `cargo run -p pickup-pipeline --example html_demo [OUT.html]` (default
//! `target/html_demo/report.html`).

use std::fmt::Write as _;

use pickup_pipeline::html::{
    Frame, HtmlReport, HtmlSvg, HtmlTable, HtmlUnits, LimitRatios, Obstacle, Scene, Verdict, render,
};

/// Height of the column (cm).
const COLUMN: f64 = 30.0;
/// Upper arm, horizontal (cm).
const UPPER: f64 = 38.0;
/// Forearm (cm), tilted down by [`FOREARM_TILT`].
const FOREARM: f64 = 30.0;
/// Downward tilt of the forearm (rad).
const FOREARM_TILT: f64 = 0.5;
/// Link radius (cm).
const LINK_RADIUS: f64 = 2.0;
/// Joint values at the start and the end (deg).
const Q_START: [f64; 2] = [-70.0, 60.0];
/// Joint values at the end (deg).
const Q_END: [f64; 2] = [75.0, -50.0];
/// Duration of the motion (s).
const DURATION: f64 = 4.0;
/// Sample rate (Hz).
const RATE: f64 = 100.0;
/// Limits (deg/s, deg/s², deg/s³), the same for both joints.
const LIMITS: [f64; 3] = [70.0, 60.0, 250.0];
/// Points per link at which the demo measures clearance (an approximation, for the demo
/// only; `pickup plan` measures links exactly).
const LINK_PROBES: usize = 48;

fn obstacles() -> Vec<Obstacle> {
    vec![
        Obstacle::Sphere {
            center: [50.0, 52.0, 20.0],
            radius: 7.0,
        },
        Obstacle::Cylinder {
            center: [60.0, -40.0, 30.0],
            radius: 3.0,
            height: 60.0,
        },
        Obstacle::Box {
            center: [-25.0, -45.0, 8.0],
            half_extents: [10.0, 8.0, 8.0],
        },
    ]
}

/// Arm points (cm) at joint values `q` (deg): base, shoulder, elbow, tool.
fn arm(q: [f64; 2]) -> Vec<[f64; 3]> {
    let (a, b) = (q[0].to_radians(), (q[0] + q[1]).to_radians());
    let shoulder = [0.0, 0.0, COLUMN];
    let elbow = [UPPER * a.cos(), UPPER * a.sin(), COLUMN];
    let reach = FOREARM * FOREARM_TILT.cos();
    let tool = [
        elbow[0] + reach * b.cos(),
        elbow[1] + reach * b.sin(),
        COLUMN - FOREARM * FOREARM_TILT.sin(),
    ];
    vec![[0.0, 0.0, 0.0], shoulder, elbow, tool]
}

/// Surface distance of point `p` from an obstacle (cm).
fn distance(o: &Obstacle, p: [f64; 3]) -> f64 {
    match *o {
        Obstacle::Sphere { center, radius } => {
            let d: f64 = (0..3).map(|k| (p[k] - center[k]).powi(2)).sum();
            d.sqrt() - radius
        }
        Obstacle::Cylinder {
            center,
            radius,
            height,
        } => {
            let radial = (p[0] - center[0]).hypot(p[1] - center[1]) - radius;
            let axial = (p[2] - center[2]).abs() - height / 2.0;
            outside(&[radial, axial])
        }
        Obstacle::Box {
            center,
            half_extents,
        } => outside(&[0, 1, 2].map(|k| (p[k] - center[k]).abs() - half_extents[k])),
    }
}

/// Signed distance from per-axis excesses (box-like shapes).
fn outside(excess: &[f64]) -> f64 {
    let out: f64 = excess.iter().map(|e| e.max(0.0).powi(2)).sum();
    let inside = excess.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if out > 0.0 { out.sqrt() } else { inside }
}

/// Whole-arm clearance (cm): links probed at [`LINK_PROBES`] points, minus the link radius.
fn clearance(points: &[[f64; 3]], obstacles: &[Obstacle]) -> f64 {
    let mut best = f64::INFINITY;
    for w in points.windows(2) {
        for i in 0..=LINK_PROBES {
            let s = i as f64 / LINK_PROBES as f64;
            let p = [0, 1, 2].map(|k| w[0][k] + s * (w[1][k] - w[0][k]));
            for o in obstacles {
                best = best.min(distance(o, p) - LINK_RADIUS);
            }
        }
    }
    best
}

/// Rest-to-rest quintic blend `s(tau)` and its first three derivatives in tau.
fn blend(tau: f64) -> [f64; 4] {
    let (t2, t3) = (tau * tau, tau * tau * tau);
    [
        10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2,
        30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2,
        60.0 * tau - 180.0 * t2 + 120.0 * t3,
        60.0 - 360.0 * tau + 360.0 * t2,
    ]
}

/// A small SVG line chart of the joint values (no plotting library needed here).
fn joint_svg(frames: &[Frame]) -> String {
    let (w, h, pad) = (640.0, 220.0, 30.0);
    let x = |t: f64| pad + (w - 2.0 * pad) * t / DURATION;
    let y = |q: f64| h / 2.0 - (h / 2.0 - pad) * q / 90.0;
    let mut svg = format!(
        "<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" xmlns=\"http://www.w3.org/2000/svg\">\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\" stroke=\"#ccc\"/>\
         <line x1=\"{pad}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#999\"/>",
        y(0.0),
        w - pad,
        y(0.0)
    );
    for (j, color) in ["#1f77b4", "#ff7f0e"].iter().enumerate() {
        let mut d = String::new();
        for f in frames {
            let _ = write!(d, "{:.1},{:.1} ", x(f.t), y(f.q[j]));
        }
        let _ = write!(
            svg,
            "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" points=\"{d}\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"{color}\">q{} (deg)</text>",
            w - 90.0,
            pad + 14.0 * j as f64,
            j + 1
        );
    }
    svg.push_str("<text x=\"300\" y=\"214\" font-size=\"12\">t (s)</text></svg>");
    svg
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/html_demo/report.html".into());
    let obstacles = obstacles();
    let n = (DURATION * RATE).round() as usize;
    let dq = [0, 1].map(|j| Q_END[j] - Q_START[j]);
    let frames: Vec<Frame> = (0..=n)
        .map(|i| {
            let t = i as f64 / RATE;
            let s = blend(t / DURATION);
            let q = [0, 1].map(|j| Q_START[j] + dq[j] * s[0]);
            let ratio = |k: usize| {
                let peak = dq.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
                Some(peak * s[k].abs() / DURATION.powi(k as i32) / LIMITS[k - 1])
            };
            let points = arm(q);
            Frame {
                t,
                q: q.to_vec(),
                tool: points[3],
                clearance: Some(clearance(&points, &obstacles)),
                link_points: points,
                ratios: LimitRatios {
                    velocity: ratio(1),
                    acceleration: ratio(2),
                    jerk: ratio(3),
                },
            }
        })
        .collect();
    let min_clearance = frames
        .iter()
        .filter_map(|f| f.clearance)
        .fold(f64::INFINITY, f64::min);
    let planned: Vec<[f64; 3]> = (0..=4)
        .map(|k| {
            let s = blend(f64::from(k) / 4.0)[0];
            arm([0, 1].map(|j| Q_START[j] + dq[j] * s))[3]
        })
        .collect();
    let fmt = |v: f64| format!("{v:.3}");
    let report = HtmlReport {
        title: "html demo: 2-joint arm past a sphere, a pole and a box".into(),
        subtitle: format!(
            "synthetic scene; rest-to-rest quintic over {DURATION} s, {} samples at {RATE} Hz",
            frames.len()
        ),
        units: HtmlUnits {
            length: "cm".into(),
            angle: "deg".into(),
            decimals: pickup_pipeline::html::HtmlDecimals::default(),
        },
        verdict: Verdict {
            passed: min_clearance > 0.0,
            lines: vec![
                format!("whole-arm clearance >= {} cm (probed)", fmt(min_clearance)),
                "every joint within its velocity, acceleration and jerk limits".into(),
            ],
        },
        tables: vec![
            HtmlTable {
                caption: "Joint motion".into(),
                header: ["joint", "start (deg)", "end (deg)", "peak |v| (deg/s)"]
                    .map(String::from)
                    .to_vec(),
                rows: (0..2)
                    .map(|j| {
                        vec![
                            format!("q{}", j + 1),
                            fmt(Q_START[j]),
                            fmt(Q_END[j]),
                            fmt(dq[j].abs() * 1.875 / DURATION),
                        ]
                    })
                    .collect(),
            },
            HtmlTable {
                caption: "Obstacles".into(),
                header: ["obstacle", "shape"].map(String::from).to_vec(),
                rows: obstacles
                    .iter()
                    .enumerate()
                    .map(|(i, o)| {
                        let shape = match o {
                            Obstacle::Sphere { .. } => "sphere",
                            Obstacle::Cylinder { .. } => "cylinder",
                            Obstacle::Box { .. } => "box",
                        };
                        vec![format!("obstacles[{i}]"), shape.into()]
                    })
                    .collect(),
            },
        ],
        svgs: vec![HtmlSvg {
            name: "joints.svg".into(),
            svg: joint_svg(&frames),
        }],
        scene: Scene {
            obstacles: obstacles.into_iter().map(Some).collect(),
            ground: Some(0.0),
            link_radius: LINK_RADIUS,
        },
        joint_names: vec!["q1".into(), "q2".into()],
        planned_path: planned,
        frames,
    };
    let page = render(&report);
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&out, &page)?;
    println!(
        "wrote {out} ({} bytes, min clearance {min_clearance:.3} cm)",
        page.len()
    );
    Ok(())
}
