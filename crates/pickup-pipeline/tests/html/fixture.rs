//! Reports of a planar 2-link arm among one obstacle of each shape, built by hand.

use pickup_pipeline::html::{
    Frame, HtmlReport, HtmlSvg, HtmlTable, HtmlUnits, LimitRatios, Obstacle, Scene, Verdict,
};

/// Column height, upper arm and forearm of the fixture arm (length unit before scaling).
const LINKS: [f64; 3] = [30.0, 40.0, 30.0];

/// Arm points (base, shoulder, elbow, tool) at yaw `a` and elbow angle `b` (rad), scaled.
pub(crate) fn arm(a: f64, b: f64, scale: f64) -> Vec<[f64; 3]> {
    let [h, l1, l2] = LINKS.map(|l| l * scale);
    let elbow = [l1 * a.cos(), l1 * a.sin(), h];
    let tool = [
        elbow[0] + l2 * (a + b).cos(),
        elbow[1] + l2 * (a + b).sin(),
        h,
    ];
    vec![[0.0, 0.0, 0.0], [0.0, 0.0, h], elbow, tool]
}

/// Yaw and elbow angle (rad) at time `t` of a motion of duration `duration`.
pub(crate) fn angles(t: f64, duration: f64) -> (f64, f64) {
    let s = t / duration;
    (-1.2 + 2.4 * s, 0.9 - 1.5 * s)
}

/// `n` frames over 2 s of the arm, every length times `scale`, one obstacle of each shape,
/// ground at 0; the title and a table cell try to close the script element.
pub(crate) fn arm_report(n: usize, scale: f64) -> HtmlReport {
    let duration = 2.0;
    let frames = (0..n)
        .map(|i| {
            let t = if n > 1 {
                duration * i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            let (a, b) = angles(t, duration);
            let points = arm(a, b, scale);
            Frame {
                t,
                q: vec![a.to_degrees(), b.to_degrees()],
                tool: points[3],
                link_points: points,
                clearance: Some(scale * (5.0 + t)),
                ratios: LimitRatios {
                    velocity: Some(0.4 + 0.1 * t),
                    acceleration: Some(0.9),
                    jerk: None,
                },
            }
        })
        .collect();
    HtmlReport {
        title: "fixture </script><script>window.__x = 1</script>".into(),
        subtitle: "a planar arm & three obstacles".into(),
        units: HtmlUnits {
            length: "cm".into(),
            angle: "deg".into(),
            decimals: pickup_pipeline::html::HtmlDecimals::default(),
        },
        verdict: Verdict {
            passed: true,
            lines: vec!["collision-free".into()],
        },
        tables: vec![HtmlTable {
            caption: "Joints".into(),
            header: vec!["joint".into(), "value".into()],
            rows: vec![vec!["q1 </script>".into(), "1.5".into()]],
        }],
        svgs: vec![HtmlSvg {
            name: "joints.svg".into(),
            svg: "<svg width=\"40\" height=\"20\" xmlns=\"http://www.w3.org/2000/svg\">\
                  <line x1=\"0\" y1=\"0\" x2=\"40\" y2=\"20\" stroke=\"black\"/></svg>"
                .into(),
        }],
        scene: Scene {
            obstacles: [
                Obstacle::Sphere {
                    center: [40.0 * scale, 40.0 * scale, 30.0 * scale],
                    radius: 8.0 * scale,
                },
                Obstacle::Cylinder {
                    center: [60.0 * scale, -30.0 * scale, 25.0 * scale],
                    radius: 3.0 * scale,
                    height: 50.0 * scale,
                },
                Obstacle::Box {
                    center: [-30.0 * scale, -40.0 * scale, 10.0 * scale],
                    half_extents: [10.0 * scale, 8.0 * scale, 10.0 * scale],
                },
            ]
            .into_iter()
            .map(Some)
            .collect(),
            ground: Some(0.0),
            link_radius: 2.0 * scale,
        },
        joint_names: vec!["q1".into(), "q2".into()],
        planned_path: vec![arm(-1.2, 0.9, scale)[3], arm(1.2, -0.6, scale)[3]],
        frames,
    }
}
