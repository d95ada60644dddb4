//! `report.html`: one self-contained page (no network, inline CSS/JS/SVG) with the report's
//! tables, its SVG plots and an animated 3-D view of the arm following the trajectory among
//! the obstacles.
//!
//! [`HtmlReport`] is plain data, already in the display units of the scenario file (every
//! length in `units.length`, every angle in `units.angle`, time in seconds); [`render`] turns
//! it into the page. Tables, verdict and plots are written as HTML (readable without
//! JavaScript); the 3-D data goes into a `<script type="application/json">` block that the
//! viewer (`assets/report.html`, plain JS on a 2-D canvas with its own orbit camera) reads.
//! The page carries a Content-Security-Policy that forbids every fetch, so it cannot reach
//! the network even by mistake.
//!
//! The file stays small: at most [`MAX_FRAMES`] frames (plus the few extreme ones, see
//! [`render`]) go into the page, every number rounded to [`SIGNIFICANT_DIGITS`] digits.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// The viewer page; `render` fills its markers.
const TEMPLATE: &str = include_str!("../assets/report.html");
/// Marker of the page title (escaped text).
const MARK_TITLE: &str = "{{TITLE}}";
/// Marker of the page header (heading, subtitle, verdict).
const MARK_HEADER: &str = "{{HEADER}}";
/// Marker of the HTML body (tables, plots).
const MARK_BODY: &str = "{{BODY}}";
/// Marker of the viewer's JSON data.
const MARK_DATA: &str = "{{DATA}}";

/// Most frames written into the page, evenly spaced in sample index (first and last kept);
/// the frames of the smallest clearance and of the largest limit ratios are added on top, so
/// the page holds at most `MAX_FRAMES + 4` frames. 2000 frames of a 5-joint arm are about
/// 1 MB of JSON.
pub const MAX_FRAMES: usize = 2000;

/// Significant digits kept for every number in the viewer's data (a 1 m scene in cm keeps
/// 10 µm; the tables carry the exact values).
pub const SIGNIFICANT_DIGITS: usize = 6;

/// Everything the page shows, in display units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HtmlReport {
    /// Page title and heading (e.g. the scenario name).
    pub title: String,
    /// One line under the heading (e.g. the scenario description); may be empty.
    pub subtitle: String,
    /// Units of every number of the report.
    pub units: HtmlUnits,
    /// The verdict banner.
    pub verdict: Verdict,
    /// Tables, shown in order; cells are plain text (escaped by `render`).
    pub tables: Vec<HtmlTable>,
    /// SVG plots, shown in order.
    pub svgs: Vec<HtmlSvg>,
    /// Obstacles, ground and arm thickness.
    pub scene: Scene,
    /// Name of each joint value shown at the scrubbed instant (`q1`, ...); missing names
    /// default to `q<i+1>`.
    pub joint_names: Vec<String>,
    /// Planned tool path: the path points the trajectory passes through (length unit).
    pub planned_path: Vec<[f64; 3]>,
    /// The trajectory's samples in time order (any number; `render` downsamples).
    pub frames: Vec<Frame>,
}

/// Units of the report, as the scenario file names them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HtmlUnits {
    /// Length unit symbol (`"m"`, `"cm"`, `"mm"`).
    pub length: String,
    /// Angle unit symbol (`"deg"`, `"rad"`); joint values are in it.
    pub angle: String,
    /// Decimals of the values shown at the scrubbed instant, as the text prints them.
    #[serde(default)]
    pub decimals: HtmlDecimals,
}

impl HtmlUnits {
    /// The symbols and printed precision of `units` ([`crate::display`]).
    #[must_use]
    pub fn of(units: crate::scenario::Units) -> Self {
        Self {
            length: units.length.symbol().into(),
            angle: units.angle.symbol().into(),
            decimals: HtmlDecimals {
                length: crate::display::length_decimals(units.length),
                angle: crate::display::angle_decimals(units.angle),
                ..HtmlDecimals::default()
            },
        }
    }
}

/// Decimals of each kind of value the page prints (the precision of [`crate::display`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HtmlDecimals {
    /// Lengths in the length unit (0.01 mm).
    pub length: usize,
    /// Angles in the angle unit (0.001 deg or 1e-5 rad).
    pub angle: usize,
    /// Times in seconds (0.1 ms).
    pub time: usize,
    /// Limit ratios.
    pub ratio: usize,
}

impl Default for HtmlDecimals {
    /// The precision of a cm / deg file.
    fn default() -> Self {
        Self {
            length: crate::display::length_decimals(crate::scenario::LengthUnit::Cm),
            angle: crate::display::DEGREE_DECIMALS,
            time: crate::display::TIME_DECIMALS,
            ratio: crate::display::RATIO_DECIMALS,
        }
    }
}

/// The verdict banner: passed or not, and its lines (e.g. "collision-free: yes").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// The plan is verified (green banner) or not (red banner).
    pub passed: bool,
    /// Lines of text, shown in order.
    pub lines: Vec<String>,
}

/// One table: caption, header cells, rows of cells (plain text).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HtmlTable {
    /// Caption above the table.
    pub caption: String,
    /// Header cells.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
}

/// One SVG plot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HtmlSvg {
    /// Caption (e.g. the file name `joints.svg`).
    pub name: String,
    /// The whole SVG document (`<svg ...>...</svg>`, an XML prolog is dropped). A string with
    /// scripts, event handlers, links or foreign objects is not inlined: the page says so.
    pub svg: String,
}

/// The static scene (length unit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Obstacles; the page labels them `obstacles[0]`, `obstacles[1]`, ... in this order.
    /// `None` keeps the place of a scenario obstacle that is not a shape (the ground, drawn
    /// from [`Scene::ground`]), so the labels stay the scenario's indices.
    pub obstacles: Vec<Option<Obstacle>>,
    /// Height of the ground plane (z), or `None` without ground.
    pub ground: Option<f64>,
    /// Radius of the arm's links (0 draws thin lines).
    pub link_radius: f64,
}

/// An obstacle (length unit, world frame, z up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Obstacle {
    /// A sphere.
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// A vertical cylinder.
    Cylinder {
        /// Mid-height centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
        /// Height.
        height: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Centre.
        center: [f64; 3],
        /// Half extents along x, y, z.
        half_extents: [f64; 3],
    },
}

/// The arm at one instant of the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Time from the start (s).
    pub t: f64,
    /// Joint values (angle unit).
    pub q: Vec<f64>,
    /// Points along the arm from the base to the tool (length unit); consecutive points are
    /// the links, drawn as capsules of `scene.link_radius`.
    pub link_points: Vec<[f64; 3]>,
    /// Tool point (length unit); the executed tool path is the sequence of these.
    pub tool: [f64; 3],
    /// Smallest surface distance from the whole arm (links and tool) to any obstacle
    /// (length unit), `None` without obstacles.
    pub clearance: Option<f64>,
    /// The largest limit ratios over the joints at this instant.
    pub ratios: LimitRatios,
}

/// The largest `|value| / limit` over the joints at one instant (1 = at the limit), `None`
/// where no limit applies.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LimitRatios {
    /// Largest `|velocity| / max velocity`.
    pub velocity: Option<f64>,
    /// Largest `|acceleration| / max acceleration`.
    pub acceleration: Option<f64>,
    /// Largest `|jerk| / max jerk`.
    pub jerk: Option<f64>,
}

/// The viewer's data: what goes into the JSON block.
#[derive(Serialize)]
struct ViewerData<'a> {
    title: &'a str,
    units: &'a HtmlUnits,
    joint_names: &'a [String],
    scene: Scene,
    planned_path: Vec<[f64; 3]>,
    frames: Vec<Frame>,
    /// Samples before downsampling.
    total_frames: usize,
}

/// The page of a report: one self-contained HTML document.
///
/// Frames beyond [`MAX_FRAMES`] are downsampled evenly (first and last kept) and the frames
/// of the smallest clearance and of the largest velocity, acceleration and jerk ratios are
/// kept too; numbers are rounded to [`SIGNIFICANT_DIGITS`]; non-finite numbers become `null`
/// (the viewer skips them).
#[must_use]
pub fn render(report: &HtmlReport) -> String {
    let data = ViewerData {
        title: &report.title,
        units: &report.units,
        joint_names: &report.joint_names,
        scene: round_scene(&report.scene),
        planned_path: report.planned_path.iter().map(round3).collect(),
        frames: frame_indices(&report.frames)
            .into_iter()
            .map(|i| round_frame(&report.frames[i]))
            .collect(),
        total_frames: report.frames.len(),
    };
    // Serialising plain structs of numbers and strings cannot fail; stay total anyway.
    let json = serde_json::to_string(&data).unwrap_or_else(|_| "null".to_string());
    let title = escape(&report.title);
    let header = header(report);
    let body = body(report);
    let data = script_safe(&json);
    let mut out = String::with_capacity(TEMPLATE.len() + body.len() + data.len());
    let mut rest = TEMPLATE;
    for (mark, value) in [
        (MARK_TITLE, &title),
        (MARK_HEADER, &header),
        (MARK_BODY, &body),
        (MARK_DATA, &data),
    ] {
        // The markers are checked by a test to occur once each, in this order.
        if let Some(at) = rest.find(mark) {
            out.push_str(&rest[..at]);
            out.push_str(value);
            rest = &rest[at + mark.len()..];
        }
    }
    out.push_str(rest);
    out
}

/// Indices of the frames written into the page, ascending, without repeats.
fn frame_indices(frames: &[Frame]) -> Vec<usize> {
    let n = frames.len();
    if n <= MAX_FRAMES {
        return (0..n).collect();
    }
    let mut picked: Vec<usize> = (0..MAX_FRAMES)
        .map(|i| i * (n - 1) / (MAX_FRAMES - 1))
        .collect();
    let extreme = |key: &dyn Fn(&Frame) -> Option<f64>, sign: f64| {
        frames
            .iter()
            .enumerate()
            .filter_map(|(i, f)| key(f).filter(|v| v.is_finite()).map(|v| (i, sign * v)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    picked.extend(extreme(&|f| f.clearance, -1.0));
    picked.extend(extreme(&|f| f.ratios.velocity, 1.0));
    picked.extend(extreme(&|f| f.ratios.acceleration, 1.0));
    picked.extend(extreme(&|f| f.ratios.jerk, 1.0));
    picked.sort_unstable();
    picked.dedup();
    picked
}

/// `x` to [`SIGNIFICANT_DIGITS`] significant digits; non-finite stays non-finite (`null`).
fn round(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{x:.*e}", SIGNIFICANT_DIGITS - 1)
        .parse()
        .unwrap_or(x)
}

fn round3(p: &[f64; 3]) -> [f64; 3] {
    p.map(round)
}

fn round_scene(s: &Scene) -> Scene {
    Scene {
        obstacles: s
            .obstacles
            .iter()
            .map(|o| {
                o.as_ref().map(|o| match *o {
                    Obstacle::Sphere { center, radius } => Obstacle::Sphere {
                        center: round3(&center),
                        radius: round(radius),
                    },
                    Obstacle::Cylinder {
                        center,
                        radius,
                        height,
                    } => Obstacle::Cylinder {
                        center: round3(&center),
                        radius: round(radius),
                        height: round(height),
                    },
                    Obstacle::Box {
                        center,
                        half_extents,
                    } => Obstacle::Box {
                        center: round3(&center),
                        half_extents: round3(&half_extents),
                    },
                })
            })
            .collect(),
        ground: s.ground.map(round),
        link_radius: round(s.link_radius),
    }
}

fn round_frame(f: &Frame) -> Frame {
    Frame {
        t: round(f.t),
        q: f.q.iter().copied().map(round).collect(),
        link_points: f.link_points.iter().map(round3).collect(),
        tool: round3(&f.tool),
        clearance: f.clearance.map(round),
        ratios: LimitRatios {
            velocity: f.ratios.velocity.map(round),
            acceleration: f.ratios.acceleration.map(round),
            jerk: f.ratios.jerk.map(round),
        },
    }
}

/// JSON made safe inside a `<script>` element: `<`, `>` and `&` only occur inside JSON
/// strings, where `\u003c`, `\u003e`, `\u0026` mean the same; so no `</script`, `<!--` or
/// `]]>` can end or confuse the element. U+2028/U+2029 are escaped for older parsers.
fn script_safe(json: &str) -> String {
    replace_chars(json, |c| match c {
        '<' => Some("\\u003c"),
        '>' => Some("\\u003e"),
        '&' => Some("\\u0026"),
        '\u{2028}' => Some("\\u2028"),
        '\u{2029}' => Some("\\u2029"),
        _ => None,
    })
}

/// Text escaped for HTML content and attribute values.
fn escape(s: &str) -> String {
    replace_chars(s, |c| match c {
        '<' => Some("&lt;"),
        '>' => Some("&gt;"),
        '&' => Some("&amp;"),
        '"' => Some("&quot;"),
        '\'' => Some("&#39;"),
        _ => None,
    })
}

/// `s` with every character that `with` maps replaced by its replacement.
fn replace_chars(s: &str, with: impl Fn(char) -> Option<&'static str>) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match with(c) {
            Some(r) => out.push_str(r),
            None => out.push(c),
        }
    }
    out
}

/// The page's header: heading, subtitle, verdict.
fn header(r: &HtmlReport) -> String {
    let mut b = String::new();
    let _ = writeln!(b, "<h1>{}</h1>", escape(&r.title));
    if !r.subtitle.is_empty() {
        let _ = writeln!(b, "<p class=\"sub\">{}</p>", escape(&r.subtitle));
    }
    let class = if r.verdict.passed { "pass" } else { "fail" };
    let _ = writeln!(b, "<div class=\"verdict {class}\">");
    let head = if r.verdict.passed {
        "Verified"
    } else {
        "Not verified"
    };
    let _ = writeln!(b, "<strong>{head}</strong>");
    for line in &r.verdict.lines {
        let _ = writeln!(b, "<div>{}</div>", escape(line));
    }
    b.push_str("</div>\n");
    b
}

/// The static part of the page below the viewer: tables, plots.
fn body(r: &HtmlReport) -> String {
    let mut b = String::new();
    for t in &r.tables {
        b.push_str("<table>\n");
        let _ = writeln!(b, "<caption>{}</caption>", escape(&t.caption));
        if !t.header.is_empty() {
            b.push_str("<thead><tr>");
            for h in &t.header {
                let _ = write!(b, "<th>{}</th>", escape(h));
            }
            b.push_str("</tr></thead>\n");
        }
        b.push_str("<tbody>\n");
        for row in &t.rows {
            b.push_str("<tr>");
            for c in row {
                let _ = write!(b, "<td>{}</td>", escape(c));
            }
            b.push_str("</tr>\n");
        }
        b.push_str("</tbody></table>\n");
    }
    for s in &r.svgs {
        let _ = writeln!(b, "<figure><figcaption>{}</figcaption>", escape(&s.name));
        match inline_svg(&s.svg) {
            Some(svg) => b.push_str(svg.trim()),
            None => b.push_str("<p class=\"fail\">plot omitted: not a plain SVG document</p>"),
        }
        b.push_str("\n</figure>\n");
    }
    b
}

/// Parts of an SVG string that are not inlined: scripts, event handlers, links, foreign
/// content, entity declarations (lower-case comparison).
const SVG_FORBIDDEN: [&str; 7] = [
    "<script",
    "href",
    "<foreignobject",
    "<!entity",
    "<!doctype",
    "url(",
    "<iframe",
];

/// The SVG without its XML prolog and namespace declarations (HTML parses `<svg>` into the
/// SVG namespace by itself), or `None` when it is not a plain SVG drawing.
fn inline_svg(svg: &str) -> Option<String> {
    let mut s = svg.trim();
    if s.starts_with("<?xml") {
        s = s[s.find("?>")? + 2..].trim_start();
    }
    let lower = s.to_ascii_lowercase();
    if !lower.starts_with("<svg") || !lower.trim_end().ends_with("</svg>") {
        return None;
    }
    let s = s
        .replace(" xmlns=\"http://www.w3.org/2000/svg\"", "")
        .replace(" xmlns:xlink=\"http://www.w3.org/1999/xlink\"", "");
    let lower = s.to_ascii_lowercase();
    if SVG_FORBIDDEN.iter().any(|f| lower.contains(f))
        || lower.contains("://")
        || has_event_handler(&lower)
    {
        return None;
    }
    Some(s)
}

/// An `on<letters>=` attribute after white space (an event handler), in lower-case text.
fn has_event_handler(lower: &str) -> bool {
    let b = lower.as_bytes();
    b.windows(3).enumerate().any(|(i, w)| {
        w[0].is_ascii_whitespace() && w[1] == b'o' && w[2] == b'n' && {
            let rest = &b[i + 3..];
            let letters = rest.iter().take_while(|c| c.is_ascii_alphabetic()).count();
            let after = rest[letters..].iter().find(|c| !c.is_ascii_whitespace());
            letters > 0 && after == Some(&b'=')
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report with `n` frames of a 2-link planar arm and one obstacle of each shape.
    fn report(n: usize) -> HtmlReport {
        let frames = (0..n)
            .map(|i| {
                let t = i as f64 * 0.001;
                let a = t;
                let elbow = [10.0 * a.cos(), 10.0 * a.sin(), 10.0];
                let tool = [elbow[0] + 5.0, elbow[1], 5.0];
                Frame {
                    t,
                    q: vec![a.to_degrees(), 30.0],
                    link_points: vec![[0.0, 0.0, 0.0], [0.0, 0.0, 10.0], elbow, tool],
                    tool,
                    clearance: Some(3.0 + (i as f64 - 700.0).abs() * 1e-3),
                    ratios: LimitRatios {
                        velocity: Some(0.5),
                        acceleration: Some(if i == 1234 { 0.99 } else { 0.2 }),
                        jerk: None,
                    },
                }
            })
            .collect();
        HtmlReport {
            title: "demo </script><b>".into(),
            subtitle: String::new(),
            units: HtmlUnits {
                length: "cm".into(),
                angle: "deg".into(),
                decimals: HtmlDecimals::default(),
            },
            verdict: Verdict {
                passed: true,
                lines: vec!["ok".into()],
            },
            tables: vec![HtmlTable {
                caption: "T".into(),
                header: vec!["a".into()],
                rows: vec![vec!["<1>".into()]],
            }],
            svgs: vec![HtmlSvg {
                name: "p.svg".into(),
                svg: "<?xml version=\"1.0\"?>\n<svg width=\"10\" height=\"10\" xmlns=\"http://www.w3.org/2000/svg\"><rect width=\"5\" height=\"5\"/></svg>".into(),
            }],
            scene: Scene {
                obstacles: [
                    Obstacle::Sphere {
                        center: [1.0, 2.0, 3.0],
                        radius: 1.0,
                    },
                    Obstacle::Cylinder {
                        center: [5.0, 0.0, 10.0],
                        radius: 1.0,
                        height: 20.0,
                    },
                    Obstacle::Box {
                        center: [0.0, 5.0, 1.0],
                        half_extents: [1.0, 2.0, 1.0],
                    },
                ]
                .into_iter()
                .map(Some)
                .collect(),
                ground: Some(0.0),
                link_radius: 0.5,
            },
            joint_names: vec!["q1".into(), "q2".into()],
            planned_path: vec![[15.0, 0.0, 5.0], [5.0, 10.0, 5.0]],
            frames,
        }
    }

    #[test]
    fn template_has_each_marker_once_in_order() {
        let at: Vec<usize> = [MARK_TITLE, MARK_HEADER, MARK_BODY, MARK_DATA]
            .iter()
            .map(|m| {
                assert_eq!(TEMPLATE.matches(m).count(), 1, "{m}");
                TEMPLATE.find(m).unwrap_or(0)
            })
            .collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{at:?}");
    }

    #[test]
    fn downsampling_keeps_ends_and_extremes_within_the_bound() {
        let r = report(9000);
        let idx = frame_indices(&r.frames);
        assert!(idx.len() <= MAX_FRAMES + 4 && idx.len() >= MAX_FRAMES);
        assert_eq!(idx.first(), Some(&0));
        assert_eq!(idx.last(), Some(&8999));
        assert!(idx.contains(&700), "smallest clearance kept");
        assert!(idx.contains(&1234), "largest acceleration ratio kept");
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(frame_indices(&r.frames[..10]), (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn rounding_keeps_six_significant_digits_and_non_finite() {
        assert_eq!(round(123.456_789_1).to_string(), "123.457");
        assert_eq!(round(-1.234_567_8e-9).to_string(), "-0.00000000123457");
        assert!(round(f64::NAN).is_nan());
        assert_eq!(round(0.0).to_bits(), 0.0_f64.to_bits());
        let rel = (round(std::f64::consts::PI) - std::f64::consts::PI).abs() / std::f64::consts::PI;
        assert!(rel < 1e-6, "{rel}");
    }

    #[test]
    fn svg_is_inlined_without_prolog_and_namespace_and_scripts_are_refused() {
        let ok = inline_svg(
            "<?xml version=\"1.0\"?><svg xmlns=\"http://www.w3.org/2000/svg\"><g/></svg>",
        );
        assert_eq!(ok.as_deref(), Some("<svg><g/></svg>"));
        let text = inline_svg("<svg><text>limits on joints: v = 1</text></svg>");
        assert!(text.is_some(), "plain text with \" on\" is not a handler");
        for bad in [
            "<svg><script>alert(1)</script></svg>",
            "<svg><rect onload=\"x()\"/></svg>",
            "<svg><rect\tONCLICK = \"x()\"/></svg>",
            "<svg><image href=\"https://x/y.png\"/></svg>",
            "<div>not svg</div>",
            "<svg><g/>",
        ] {
            assert_eq!(inline_svg(bad), None, "{bad}");
        }
    }

    #[test]
    fn script_safe_json_has_no_markup_and_parses_back_to_the_same_string() {
        let text = "<!-- </script> ]]> & \u{2028}\u{2029} \"q\"";
        let json = serde_json::to_string(&text).unwrap_or_default();
        let safe = script_safe(&json);
        for bad in ['<', '>', '&', '\u{2028}', '\u{2029}'] {
            assert!(!safe.contains(bad), "{bad:?} in {safe}");
        }
        let back: String = serde_json::from_str(&safe).unwrap_or_default();
        assert_eq!(back, text);
    }

    #[test]
    fn the_page_prints_each_unit_at_the_texts_precision() {
        use crate::scenario::{AngleUnit, LengthUnit, Units};
        let u = HtmlUnits::of(Units {
            length: LengthUnit::Mm,
            angle: AngleUnit::Rad,
        });
        assert_eq!((u.length.as_str(), u.angle.as_str()), ("mm", "rad"));
        // 0.01 mm in mm, 1e-5 rad, 0.1 ms.
        assert_eq!((u.decimals.length, u.decimals.angle), (2, 5));
        assert_eq!((u.decimals.time, u.decimals.ratio), (4, 4));
        let page = render(&report(3));
        assert!(page.contains("\"decimals\":{\"length\":3,\"angle\":3,\"time\":4,\"ratio\":4}"));
    }

    #[test]
    fn text_is_escaped_in_the_body() {
        let page = render(&report(3));
        assert!(page.contains("<h1>demo &lt;/script&gt;&lt;b&gt;</h1>"));
        assert!(page.contains("<td>&lt;1&gt;</td>"));
        assert!(page.contains("<svg width=\"10\" height=\"10\"><rect"));
    }

    #[test]
    fn experiment_sized_trajectory_stays_under_two_megabytes() {
        // Experiment 2: 8.63 s at 1 kHz, a 5-joint arm with ~11 link points.
        let mut r = report(8630);
        for f in &mut r.frames {
            f.q = vec![12.345_678_9; 5];
            f.link_points = vec![[f.t * 1.234_567_89, 2.345_678_91, 3.456_789_12]; 11];
        }
        let page = render(&r);
        assert!(page.len() < 2_000_000, "{} bytes", page.len());
    }
}
