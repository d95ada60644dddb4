//! Loading: bytes → TOML's spanned tree (`toml::de::DeTable`) → the validated [`Scenario`].
//!
//! One reader per value kind (a number with its dimension and bound, an integer, an array of
//! numbers, a point, a choice from a name table, any serde leaf) writes each valid value into
//! a slot that holds its default (the leaf crates' own constructors), so a section is its
//! defaults plus one line per key. Numbers are decoded once by the toml crate (any base).
//! Every problem is collected with its key path, line and column; a table's allowed keys are
//! the keys read from it. Everything `plan` checks later (the planners' and the GA's own
//! validation, the D-H chain, the obstacle fields) is checked here on the leaf crates' types,
//! once the keys it depends on are valid, and reported at the key that causes it.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use apf_plan::{
    Apf, ApfOptions, Influence, MAX_SAMPLES_PER_STEP, Mode, PlanError, Repulsion, RrtStar,
    RrtStarOptions,
};
use cosine_ga::{Adaptation, GaConfig, GaError};
use dh_kin::{Chain, Convention, Joint};
use glam::DVec3;
use quintic::Limits;
use serde::de::{DeserializeOwned, IntoDeserializer};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::model::{
    AngleUnit, BranchChoice, Diagnostic, LengthUnit, Motion, Obstacle, OutputSpec, PlannerMethod,
    PlannerSpec, RobotModel, RobotSpec, Scenario, ScenarioError, TaskSpec, TimingMethod,
    TimingSpec, ToolSpec, TourSpec, Units,
};

/// Upper bounds that keep every run bounded (documented in `scenarios/README.md`).
pub mod bounds {
    /// Largest APF step budget.
    pub const MAX_STEPS: u64 = 1_000_000;
    /// Largest RRT* iteration budget.
    pub const MAX_ITERATIONS: u64 = 1_000_000;
    /// Largest GA population.
    pub const POPULATION: u64 = 10_000;
    /// Largest GA generation count.
    pub const GENERATIONS: u64 = 100_000;
    /// Largest bits per gene.
    pub const BITS: u64 = 30;
    /// Smallest sampling rate (Hz).
    pub const MIN_SAMPLE_RATE_HZ: f64 = 1.0;
    /// Largest sampling rate (Hz).
    pub const SAMPLE_RATE_HZ: f64 = 100_000.0;
    /// Largest number of joints of a custom robot.
    pub const JOINTS: usize = 32;
    /// Largest planner time budget (s).
    pub const TIME_LIMIT_S: f64 = 3600.0;
    /// Largest coordinate or SIZE, in metres (the scenes are a workcell, not a planet).
    pub const LENGTH_M: f64 = 1.0e4;
    /// Largest link capsule radius (m).
    pub const LINK_RADIUS_M: f64 = 1.0;
    /// Largest magnitude of a fixed angle (the tool's pitch and yaw, a D-H link's alpha
    /// and offset), rad: one turn. Beyond it the angle says nothing a smaller one does not,
    /// and near `f64::MAX` nothing at all (its remainder modulo a turn is lost).
    pub const ANGLE_RAD: f64 = std::f64::consts::TAU;
    /// Largest duration search range end (s).
    pub const TIME_RANGE_S: f64 = 3600.0;
    /// Most oracle calls of one GA run, `population * (generations + 1)`.
    pub const GA_EVALUATIONS: u64 = 2_000_000;
    /// Most `[[balls]]` of a tour.
    pub const BALLS: usize = 1000;
    /// Largest `task.capacity` (balls the tool holds).
    pub const CAPACITY: u64 = 1000;
    /// Largest `task.approach_height` (m).
    pub const APPROACH_HEIGHT_M: f64 = 1.0;
    /// Largest `task.dwell` (s).
    pub const DWELL_S: f64 = 3600.0;
}

/// Seed of the GA and of RRT* when the file gives none (the schema's, not a leaf crate's).
const DEFAULT_SEED: u64 = 1;
/// RRT* iteration budget when the file gives none: the deterministic bound that ends an
/// RRT* search (same seed, same path on any machine).
const DEFAULT_RRT_ITERATIONS: usize = 5000;
/// Wall-clock safety net of a plan's planner runs together when the file gives none (s; the
/// runs share it, `run::plan`): far beyond what
/// the deterministic budgets (steps, iterations) take on the project's scenarios, so that it
/// fires only on pathological input; a run it stops is reported as depending on the
/// machine's speed (`apf_plan::Stats::time_limited`).
pub const DEFAULT_TIME_LIMIT_S: f64 = 60.0;
/// The paper's baseline duration of a segment (docs/PAPER.md §6: 18 s for 9 segments).
const DEFAULT_BASELINE_SEGMENT_S: f64 = 2.0;
/// Trajectory sampling rate when the file gives none (Hz).
const DEFAULT_SAMPLE_RATE_HZ: f64 = 1000.0;
/// The paper's length unit (cm): the default `repulsion_gain` of the improved APF is the
/// leaf crate's 20.5 of this unit to the power `4 - n` (docs/PAPER.md §5).
const PAPER_LENGTH_M: f64 = 0.01;

// The file's names of the leaf crates' choices: each value named once, here.
const PRESETS: &[(&str, bool)] = &[("paper-5dof", true)];
const CONVENTIONS: &[(&str, Convention)] = &[
    ("modified", Convention::Modified),
    ("standard", Convention::Standard),
];
const MODES: &[(&str, Mode)] = &[("planar", Mode::Planar), ("spatial", Mode::Spatial)];
const FORCES: &[(&str, Repulsion)] = &[
    ("paper", Repulsion::Printed),
    ("gradient", Repulsion::Exact),
];
const INFLUENCES: &[(&str, Influence)] = &[
    ("surface", Influence::Surface),
    ("centre", Influence::Centre),
    ("center", Influence::Centre),
];
/// `tool.approach`: whether a custom chain must meet the approach direction.
const APPROACHES: &[(&str, bool)] = &[("pitch", true), ("free", false)];

/// Where a number of a section goes.
type Slot<S> = fn(&mut S) -> &mut f64;

/// The `[planner]` numbers that go straight into the spec: key, dimension, bound, slot.
const PLANNER_NUMBERS: [(&str, Dim, Limit, Slot<PlannerSpec>); 7] = [
    ("step", Length, Positive, |s| &mut s.improved.step),
    ("attraction_gain", One, Positive, |s| {
        &mut s.improved.attraction_gain
    }),
    ("influence", Length, Positive, |s| {
        &mut s.improved.influence_distance
    }),
    ("goal_exponent", One, Between(0.0, 8.0), |s| {
        &mut s.improved.goal_exponent
    }),
    ("clearance", Length, NonNegative, |s| &mut s.clearance),
    ("goal_bias", One, PROB, |s| &mut s.rrt.goal_bias),
    ("time_limit", One, PositiveUpTo(bounds::TIME_LIMIT_S), |s| {
        &mut s.improved.time_budget_s
    }),
];

/// An obstacle's `shape`.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shape {
    Sphere,
    Cylinder,
    Box,
    Ground,
}
const SHAPES: &[(&str, Shape)] = &[
    ("sphere", Shape::Sphere),
    ("cylinder", Shape::Cylinder),
    ("box", Shape::Box),
    ("ground", Shape::Ground),
];

/// The physical dimension of a number, which decides its scale to SI.
#[derive(Clone, Copy)]
enum Dim {
    /// Dimensionless, seconds or hertz (no unit conversion).
    One,
    /// A length in the file's length unit.
    Length,
    /// An angle in the file's angle unit.
    Angle,
    /// An angle per second to the given power (1 to 3: velocity, acceleration, jerk) in the
    /// file's angle unit per second.
    AngleRate(u8),
}

/// A number's dimension and bound.
type Num = (Dim, Limit);

/// A bound on an SI value.
#[derive(Clone, Copy)]
enum Limit {
    Any,
    Positive,
    NonNegative,
    Between(f64, f64),
    PositiveUpTo(f64),
    Magnitude(f64),
}

use Dim::{Angle, AngleRate, Length, One};
use Limit::{Any, Between, Magnitude, NonNegative, Positive, PositiveUpTo};

/// A coordinate or signed length: within the workcell.
const COORD: Limit = Magnitude(bounds::LENGTH_M);
/// A size: positive and within the workcell.
const SIZE: Limit = PositiveUpTo(bounds::LENGTH_M);
/// A probability.
const PROB: Limit = Between(0.0, 1.0);
/// A fixed angle: within one turn.
const TURN: Limit = Magnitude(bounds::ANGLE_RAD);

/// `path.key`, quoting a key that is not bare (`a.""`, `a."x y"`).
fn join(path: &str, key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-".contains(c));
    let key = if bare {
        key.to_string()
    } else {
        format!("{key:?}")
    };
    if path.is_empty() {
        key
    } else {
        format!("{path}.{key}")
    }
}

/// A number for a message: plain when moderate, scientific when huge or tiny, and zero
/// without its sign.
fn num(v: f64) -> String {
    match v.abs() {
        0.0 => "0".into(),
        a if (1e-4..1e6).contains(&a) => format!("{v}"),
        _ => format!("{v:e}"),
    }
}

/// The symbol of an angle per second to `power` (`deg/s`, `rad/s^2`, ...).
fn angle_rate_symbol(unit: AngleUnit, power: u8) -> &'static str {
    match (unit, power) {
        (AngleUnit::Deg, 1) => "deg/s",
        (AngleUnit::Deg, 2) => "deg/s^2",
        (AngleUnit::Deg, _) => "deg/s^3",
        (AngleUnit::Rad, 1) => "rad/s",
        (AngleUnit::Rad, 2) => "rad/s^2",
        (AngleUnit::Rad, _) => "rad/s^3",
    }
}

/// `x` and its unit for a message (`2000 cm`, `91 deg`, `-2 rad/s^2`; no unit for times
/// and ratios).
fn with_unit(x: f64, unit: &str) -> String {
    let sep = if unit.is_empty() { "" } else { " " };
    format!("{}{sep}{unit}", num(x))
}

/// 1-based line and column (in characters) of a byte offset of `source`.
fn position(source: &str, offset: usize) -> (usize, usize) {
    Lines::new(source).position(source, offset)
}

/// Byte offsets where the lines of a text start: line and column of an offset in
/// `O(log lines + line length)`, so locating every key of a large file (thousands of
/// obstacles) stays linear overall.
struct Lines {
    starts: Vec<usize>,
}

impl Lines {
    fn new(source: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(source.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self { starts }
    }

    fn position(&self, source: &str, offset: usize) -> (usize, usize) {
        let offset = offset.min(source.len());
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let start = self.starts[line - 1];
        let column = source
            .get(start..offset)
            .map_or(0, |text| text.chars().count());
        (line, column + 1)
    }
}

/// The key path and start of the last key called `name` before byte `before` (the first
/// definition of a duplicate key), searching tables and arrays of tables.
fn find_key(t: &DeTable<'_>, path: &str, name: &str, before: usize) -> Option<(String, usize)> {
    let mut found = Vec::new();
    for (k, v) in t.iter() {
        let key = join(path, k.get_ref());
        if k.get_ref() == name && k.span().start <= before {
            found.push((key.clone(), k.span().start));
        }
        let inner: Vec<(String, &DeTable<'_>)> = match v.get_ref() {
            DeValue::Table(inner) => vec![(key, inner)],
            DeValue::Array(items) => (items.iter().enumerate())
                .filter_map(|(i, item)| {
                    item.get_ref()
                        .as_table()
                        .map(|t| (format!("{key}[{i}]"), t))
                })
                .collect(),
            _ => Vec::new(),
        };
        found.extend(
            inner
                .into_iter()
                .filter_map(|(p, t)| find_key(t, &p, name, before)),
        );
    }
    found.into_iter().max_by_key(|f| f.1)
}

/// "expected `what`, found `v`'s TOML type".
fn expected(what: &str, v: &Spanned<DeValue<'_>>) -> String {
    format!("expected {what}, found {}", v.get_ref().type_str())
}

/// "`a` or `b`" / "one of `a`, `b`, `c`": the names of a choice for a message.
fn names<T>(choices: &[(&str, T)]) -> String {
    let quoted: Vec<String> = choices.iter().map(|(n, _)| format!("`{n}`")).collect();
    match quoted.as_slice() {
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", quoted.join(", ")),
    }
}

/// The state of one load: the source, every problem found, where each key read is, and the
/// file's units (`None` when the file's value is wrong: unit-dependent values are then
/// neither converted nor cross-checked).
struct Loader<'a> {
    source: &'a str,
    lines: Lines,
    diagnostics: Vec<Diagnostic>,
    locations: BTreeMap<String, (usize, usize)>,
    length: Option<LengthUnit>,
    angle: Option<AngleUnit>,
    /// The table an absent optional section reads from (all defaults).
    empty: &'a DeTable<'a>,
}

impl Loader<'_> {
    fn report(&mut self, key: &str, span: Option<Range<usize>>, message: impl Into<String>) {
        let (line, column) = span.map_or((0, 0), |s| self.lines.position(self.source, s.start));
        let (key, message) = (key.to_string(), message.into());
        self.diagnostics.push(Diagnostic {
            key,
            line,
            column,
            message,
        });
    }

    /// Whether nothing was reported since `mark` (a diagnostics count) and the units are
    /// known: the condition for cross-checks, so they never cascade from a reported problem.
    fn clean(&self, mark: usize) -> bool {
        self.diagnostics.len() == mark && self.length.is_some() && self.angle.is_some()
    }

    /// SI per file unit of `dim` and the unit's symbol for messages (lengths, angles and
    /// angle rates; none for dimensionless numbers); `None` when the file's unit is wrong.
    fn scale(&self, dim: Dim) -> Option<(f64, &'static str)> {
        match dim {
            One => Some((1.0, "")),
            Length => self.length.map(|u| (u.metres(), u.symbol())),
            Angle => self.angle.map(|u| (u.radians(), u.symbol())),
            AngleRate(power) => self
                .angle
                .map(|u| (u.radians(), angle_rate_symbol(u, power))),
        }
    }

    /// An SI value `x` of `dim` as the file writes it, with its unit (`2000 cm`).
    fn file(&self, x: f64, dim: Dim) -> String {
        let (scale, unit) = self.scale(dim).unwrap_or((1.0, ""));
        with_unit(x / scale, unit)
    }

    /// Decodes `v` with serde when its TOML type is one of `kinds` (any when empty),
    /// reporting that `what` was expected otherwise.
    fn decode<T: DeserializeOwned>(
        &mut self,
        key: &str,
        v: &Spanned<DeValue<'_>>,
        kinds: &[&str],
        what: &str,
    ) -> Option<T> {
        let result = if kinds.is_empty() || kinds.contains(&v.get_ref().type_str()) {
            T::deserialize(v.clone().into_deserializer()).map_err(|e| e.message().to_string())
        } else {
            Err(expected(what, v))
        };
        result
            .map_err(|message| self.report(key, Some(v.span()), message))
            .ok()
    }

    /// One number (file units) at `key`, checked against `limit` (SI), in SI; `None` when
    /// invalid (reported) or when the unit is wrong (then only its sign was checked).
    fn number(&mut self, key: &str, v: &Spanned<DeValue<'_>>, (dim, limit): Num) -> Option<f64> {
        let x: f64 = self.decode(key, v, &["integer", "float"], "a number")?;
        let scale = self.scale(dim);
        let si = x * scale.map_or(1.0, |s| s.0);
        let file = |y: f64| self.file(y, dim);
        let found = format!("found {}", with_unit(x, scale.map_or("", |s| s.1)));
        let positive = matches!(limit, Positive | PositiveUpTo(_));
        let error = match limit {
            _ if !x.is_finite() => Some(format!("must be a finite number, found {x}")),
            _ if positive && x <= 0.0 => Some(format!("must be > 0, {found}")),
            NonNegative if x < 0.0 => Some(format!("must be >= 0, {found}")),
            _ if scale.is_none() => None,
            _ if positive && !si.is_normal() => Some(format!(
                "must be > 0, {found}: too small ({} in SI units is below the smallest normal f64, {:e})",
                num(si),
                f64::MIN_POSITIVE
            )),
            PositiveUpTo(hi) if si > hi => {
                Some(format!("must be > 0 and <= {}, {found}", file(hi)))
            }
            Between(lo, hi) if !(lo..=hi).contains(&si) => {
                Some(format!("must be in [{}, {}], {found}", file(lo), file(hi)))
            }
            Magnitude(hi) if si.abs() > hi => {
                Some(format!("must be within ±{}, {found}", file(hi)))
            }
            _ => None,
        };
        let Some(message) = error else {
            return scale.map(|_| si);
        };
        self.report(key, Some(v.span()), message);
        None
    }
}

/// One table being read. The keys read from it are its allowed keys: dropping it reports
/// the others as unknown.
struct Reader<'l, 'a> {
    l: &'l mut Loader<'a>,
    path: String,
    /// What the table is, for unknown keys (e.g. "a box").
    what: &'static str,
    entries: &'a DeTable<'a>,
    span: Range<usize>,
    read: Vec<&'static str>,
}

/// A table found in the file, to be read with [`Reader::open`].
type Found<'a> = (String, &'a DeTable<'a>, Range<usize>);

impl Drop for Reader<'_, '_> {
    fn drop(&mut self) {
        let what = if self.what.is_empty() {
            String::new()
        } else {
            format!(" for {}", self.what)
        };
        for (k, _) in self
            .entries
            .iter()
            .filter(|(k, _)| !self.read.contains(&k.get_ref().as_ref()))
        {
            let message = format!(
                "unknown key{what}; expected one of: {}",
                self.read.join(", ")
            );
            self.l
                .report(&join(&self.path, k.get_ref()), Some(k.span()), message);
        }
    }
}

impl<'a> Reader<'_, 'a> {
    /// Reads the table `found` (borrowing the loader until dropped).
    fn open<'m>(l: &'m mut Loader<'a>, (path, entries, span): Found<'a>) -> Reader<'m, 'a> {
        Reader {
            l,
            path,
            what: "",
            entries,
            span,
            read: Vec::new(),
        }
    }

    fn key(&self, key: &str) -> String {
        join(&self.path, key)
    }

    fn value(&self, key: &str) -> Option<&'a Spanned<DeValue<'a>>> {
        self.entries
            .iter()
            .find(|(k, _)| k.get_ref().as_ref() == key)
            .map(|(_, v)| v)
    }

    /// Reports at `key` (its value, or the table when the key is absent).
    fn at(&mut self, key: &str, message: impl Into<String>) {
        let span = self.value(key).map_or(self.span.clone(), Spanned::span);
        self.l.report(&self.key(key), Some(span), message);
    }

    /// Reports `key` missing; true when it is there.
    fn require(&mut self, key: &str, what: &str) -> bool {
        let there = self.value(key).is_some();
        if !there {
            self.at(key, format!("missing required key ({what})"));
        }
        there
    }

    /// Marks `keys` as known without reading them (their table is already invalid).
    fn skip(&mut self, keys: &[&'static str]) {
        self.read.extend_from_slice(keys);
    }

    /// The diagnostics count, for [`Loader::clean`].
    fn mark(&self) -> usize {
        self.l.diagnostics.len()
    }

    /// The value at `key` (marked read, its location recorded) and its key path.
    fn get(&mut self, key: &'static str) -> Option<(String, &'a Spanned<DeValue<'a>>)> {
        if !self.read.contains(&key) {
            self.read.push(key);
        }
        let (path, v) = (self.key(key), self.value(key)?);
        self.l.locations.insert(
            path.clone(),
            self.l.lines.position(self.l.source, v.span().start),
        );
        Some((path, v))
    }

    /// Any serde leaf (a string, a boolean) into `slot`; true unless present and invalid.
    fn leaf<T: DeserializeOwned>(&mut self, key: &'static str, slot: &mut T) -> bool {
        let Some((path, v)) = self.get(key) else {
            return true;
        };
        self.l
            .decode(&path, v, &[], "")
            .map(|x| *slot = x)
            .is_some()
    }

    /// A name from `choices` into `slot`; true unless present and invalid.
    fn choice<T: Copy>(
        &mut self,
        key: &'static str,
        choices: &[(&str, T)],
        slot: &mut impl From<T>,
    ) -> bool {
        let Some((path, v)) = self.get(key) else {
            return true;
        };
        let Some(name) = self.l.decode::<String>(&path, v, &["string"], "a string") else {
            return false;
        };
        let found = choices.iter().find(|(n, _)| *n == name);
        match found {
            Some(&(_, x)) => *slot = x.into(),
            None => self.at(key, format!("expected {}, found `{name}`", names(choices))),
        }
        found.is_some()
    }

    /// An integer in `[min, max]` into `slot`; true unless present and invalid.
    fn int<T: TryFrom<u64>>(
        &mut self,
        key: &'static str,
        min: u64,
        max: u64,
        slot: &mut T,
    ) -> bool {
        let Some((path, v)) = self.get(key) else {
            return true;
        };
        let Some(x) = self.l.decode::<i128>(&path, v, &["integer"], "an integer") else {
            return false;
        };
        let within = u64::try_from(x).ok().filter(|x| (min..=max).contains(x));
        match within.and_then(|x| T::try_from(x).ok()) {
            Some(x) => *slot = x,
            None => self.at(
                key,
                format!("must be an integer in [{min}, {max}], found {x}"),
            ),
        }
        within.is_some()
    }

    /// A number into `slot` (SI); true unless present and invalid or not convertible.
    fn num(&mut self, key: &'static str, n: Num, slot: &mut impl From<f64>) -> bool {
        let Some((path, v)) = self.get(key) else {
            return true;
        };
        self.l
            .number(&path, v, n)
            .map(|x| *slot = x.into())
            .is_some()
    }

    /// An array of numbers (SI) with one of the lengths `lengths` (any when empty), every bad
    /// element reported with its index; `None` when absent or invalid.
    fn nums(&mut self, key: &'static str, lengths: &[usize], n: Num) -> Option<Vec<f64>> {
        let (path, v) = self.get(key)?;
        let items = v.get_ref().as_array();
        let count = items.map_or(0, |items| items.len());
        let message = match items {
            None => expected("an array of numbers", v),
            Some(_) if !lengths.is_empty() && !lengths.contains(&count) => {
                let want: Vec<String> = lengths.iter().map(ToString::to_string).collect();
                format!("expected {} numbers, found {count}", want.join(" or "))
            }
            Some(items) => {
                let each = items.iter().enumerate();
                let out: Vec<_> = each
                    .map(|(i, x)| self.l.number(&format!("{path}[{i}]"), x, n))
                    .collect();
                return out.into_iter().collect();
            }
        };
        self.at(key, message);
        None
    }

    /// A fixed-length array of numbers (SI).
    fn array<const N: usize>(&mut self, key: &'static str, n: Num) -> Option<[f64; N]> {
        self.nums(key, &[N], n)?.try_into().ok()
    }

    /// A point `[x, y]` (z = 0) or `[x, y, z]` (m) into `slot`.
    fn point(&mut self, key: &'static str, slot: &mut DVec3) {
        if let Some(v) = self.nums(key, &[2, 3], (Length, COORD)) {
            *slot = DVec3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0));
        }
    }

    /// The table at `key`; `None` when absent or not a table (reported).
    fn found(&mut self, key: &'static str) -> Option<Found<'a>> {
        let (path, v) = self.get(key)?;
        let Some(inner) = v.get_ref().as_table() else {
            self.at(key, expected("a table", v));
            return None;
        };
        Some((path, inner, v.span()))
    }

    /// The sub-table at `key`; `None` when absent or not a table (reported).
    fn table(&mut self, key: &'static str) -> Option<Reader<'_, 'a>> {
        let found = self.found(key)?;
        Some(Reader::open(self.l, found))
    }

    /// An optional section: its table, or an empty one (all defaults).
    fn section(&mut self, key: &'static str) -> Reader<'_, 'a> {
        let found = self.found(key);
        let found = found.unwrap_or_else(|| (self.key(key), self.l.empty, self.span.clone()));
        Reader::open(self.l, found)
    }

    /// The tables of the array of tables at `key`, each element that is not one reported.
    fn tables(&mut self, key: &'static str) -> Vec<Found<'a>> {
        let Some((path, v)) = self.get(key) else {
            return Vec::new();
        };
        let Some(items) = v.get_ref().as_array() else {
            self.at(key, expected("an array of tables", v));
            return Vec::new();
        };
        let mut out = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            let (key, span) = (format!("{path}[{i}]"), item.span());
            self.l.locations.insert(
                key.clone(),
                self.l.lines.position(self.l.source, span.start),
            );
            match item.get_ref().as_table() {
                Some(inner) => out.push((key, inner, span)),
                None => self.l.report(&key, Some(span), expected("a table", item)),
            }
        }
        out
    }
}

fn scenario(root: &mut Reader<'_, '_>, fallback_name: &str) -> Scenario {
    let (mut name, mut description) = (fallback_name.to_string(), String::new());
    root.leaf("name", &mut name);
    root.leaf("description", &mut description);
    let mut units = Units::default();
    let mut u = root.section("units");
    let length = u.choice("length", LengthUnit::ALL, &mut units.length);
    let angle = u.choice("angle", AngleUnit::ALL, &mut units.angle);
    (u.l.length, u.l.angle) = (length.then_some(units.length), angle.then_some(units.angle));
    drop(u);
    let robot = root.table("robot").map(|mut r| robot(&mut r));
    let given = root.require("task", "a [task] table with start and goal");
    let balls_given = root.value("balls").is_some();
    let mut t = root.section("task");
    // A tour (a basket or balls) may omit the start and the goal.
    let tour_given = balls_given || TOUR_KEYS.iter().any(|k| t.value(k).is_some());
    let task = task(&mut t, given && !tour_given);
    let tour = tour_keys(&mut t, tour_given);
    drop(t);
    let tour = tour.map(|spec| balls(root, spec));
    let task = match &tour {
        // A tour without start and goal: the tour's ends (the ground's touch points).
        Some(t) if !tour_ends_given(root) => TaskSpec {
            start: t.home,
            goal: t.basket,
            ..task
        },
        _ => task,
    };
    let mut obstacles = Vec::new();
    for found in root.tables("obstacles") {
        let mut o = Reader::open(root.l, found);
        let at = (o.path.clone(), o.value("shape").map(Spanned::span));
        obstacles.extend(obstacle(&mut o).map(|ob| (ob, at)));
    }
    let grounds: Vec<_> = obstacles
        .iter()
        .filter(|o| matches!(o.0, Obstacle::Ground { .. }))
        .collect();
    for (_, (path, span)) in grounds.iter().skip(1) {
        let message = format!(
            "at most one ground is allowed; `{}` is one already",
            grounds[0].1.0
        );
        root.l
            .report(&format!("{path}.shape"), span.clone(), message);
    }
    let planner = planner(&mut root.section("planner"));
    let timing = timing(&mut root.section("timing"));
    let mut output = OutputSpec {
        sample_rate: DEFAULT_SAMPLE_RATE_HZ,
    };
    let rate = Between(bounds::MIN_SAMPLE_RATE_HZ, bounds::SAMPLE_RATE_HZ);
    root.section("output")
        .num("sample_rate", (One, rate), &mut output.sample_rate);
    let obstacles = obstacles.into_iter().map(|o| o.0).collect();
    let locations = std::mem::take(&mut root.l.locations);
    Scenario {
        name,
        description,
        units,
        robot,
        task,
        obstacles,
        planner,
        timing,
        output,
        tour,
        locations,
    }
}

/// Whether `[task]` gives `start` (a tour may omit start and goal).
fn tour_ends_given(root: &Reader<'_, '_>) -> bool {
    root.l.locations.contains_key("task.start")
}

/// The tour keys of `[task]`.
const TOUR_KEYS: [&str; 6] = [
    "basket",
    "capacity",
    "approach_height",
    "dwell",
    "home",
    "pick_all",
];

/// The tour keys of `[task]` (`basket`, `capacity`, `approach_height`, `dwell`, `home`,
/// the basket by default, `pick_all`) without the balls; `None` unless `given` (the file has balls or
/// one of these keys), then `basket` is required.
fn tour_keys(t: &mut Reader<'_, '_>, given: bool) -> Option<TourSpec> {
    let mut spec = TourSpec {
        balls: Vec::new(),
        basket: DVec3::ZERO,
        capacity: super::model::DEFAULT_CAPACITY,
        approach_height: super::model::DEFAULT_APPROACH_HEIGHT,
        dwell: super::model::DEFAULT_DWELL,
        home: DVec3::ZERO,
        pick_all: false,
    };
    if given {
        t.require(
            "basket",
            "[x, y] or [x, y, z]: a tour empties the tool there",
        );
    }
    t.point("basket", &mut spec.basket);
    t.int("capacity", 1, bounds::CAPACITY, &mut spec.capacity);
    let height = Between(0.0, bounds::APPROACH_HEIGHT_M);
    t.num(
        "approach_height",
        (Length, height),
        &mut spec.approach_height,
    );
    t.num(
        "dwell",
        (One, Between(0.0, bounds::DWELL_S)),
        &mut spec.dwell,
    );
    spec.home = spec.basket;
    t.point("home", &mut spec.home);
    t.leaf("pick_all", &mut spec.pick_all);
    given.then_some(spec)
}

/// `[[balls]]` (each `position`, required) into `spec`: at least one, at most
/// [`bounds::BALLS`].
fn balls(root: &mut Reader<'_, '_>, mut spec: TourSpec) -> TourSpec {
    for found in root.tables("balls") {
        let mut b = Reader::open(root.l, found);
        b.what = "a ball";
        let mut p = DVec3::ZERO;
        b.require("position", "[x, y] or [x, y, z]");
        b.point("position", &mut p);
        spec.balls.push(p);
    }
    if spec.balls.is_empty() {
        root.at(
            "balls",
            "a tour needs at least one [[balls]] entry with a `position`",
        );
    } else if spec.balls.len() > bounds::BALLS {
        let message = format!(
            "a tour holds at most {} balls, found {}",
            bounds::BALLS,
            spec.balls.len()
        );
        root.at("balls", message);
    }
    spec
}

fn robot(r: &mut Reader<'_, '_>) -> RobotSpec {
    let (mark, mut paper) = (r.mark(), false);
    let (model, dof) = if !r.choice("preset", PRESETS, &mut paper) {
        r.skip(&["convention", "links"]);
        (None, None)
    } else if paper {
        r.what = "the preset paper-5dof";
        (Some(RobotModel::Paper5Dof), Some(RobotSpec::paper().dof()))
    } else {
        chain(r)
    };
    let (lengths, table1): (Vec<usize>, _) =
        (dof.into_iter().collect(), RobotSpec::table1_limits());
    let mut per_joint = |key: &'static str, power: u8, pick: fn(&Limits) -> f64| {
        if let (false, Some(n)) = (paper, dof) {
            r.require(key, &format!("{n} per-joint limits"));
        }
        let default = paper.then(|| table1.iter().map(pick).collect());
        r.nums(key, &lengths, (AngleRate(power), Positive))
            .or(default)
            .unwrap_or_default()
    };
    let velocity = per_joint("max_velocity", 1, |l| l.velocity);
    let acceleration = per_joint("max_acceleration", 2, |l| l.acceleration);
    let jerk = r.nums("max_jerk", &lengths, (AngleRate(3), Positive));
    let mut link_radius = 0.0;
    r.num(
        "link_radius",
        (Length, Between(0.0, bounds::LINK_RADIUS_M)),
        &mut link_radius,
    );
    let limits = velocity
        .iter()
        .zip(&acceleration)
        .enumerate()
        .map(|(j, (&v, &a))| {
            let limits = Limits::new(v, a);
            match jerk.as_ref().and_then(|k| k.get(j)) {
                Some(&k) => limits.and_then(|l| l.with_jerk(k)),
                None => limits,
            }
        });
    let limits = limits.collect::<Result<Vec<_>, _>>().unwrap_or_else(|e| {
        if r.l.clean(mark) {
            r.at(
                if jerk.is_some() {
                    "max_jerk"
                } else {
                    "max_velocity"
                },
                e.to_string(),
            );
        }
        Vec::new()
    });
    let model = model.unwrap_or(RobotModel::Paper5Dof);
    RobotSpec {
        model,
        limits,
        link_radius,
    }
}

/// A custom chain (`convention`, `links`) and its number of joints.
fn chain(r: &mut Reader<'_, '_>) -> (Option<RobotModel>, Option<usize>) {
    let mut convention = Convention::Modified;
    r.choice("convention", CONVENTIONS, &mut convention);
    if !r.require(
        "links",
        "`preset` or `links = [{ alpha, a, d, offset, min, max }, ...]`",
    ) {
        r.skip(&["links"]);
        return (None, None);
    }
    let (mark, tables) = (r.mark(), r.tables("links"));
    let count = tables.len();
    if !(1..=bounds::JOINTS).contains(&count) {
        r.at(
            "links",
            format!("expected 1 to {} links, found {count}", bounds::JOINTS),
        );
        return (None, None);
    }
    let joints: Vec<Joint> = tables
        .into_iter()
        .map(|l| joint(&mut Reader::open(r.l, l)))
        .collect();
    if !r.l.clean(mark) {
        return (None, Some(count));
    }
    match Chain::new(convention, joints.clone()) {
        Ok(_) => (Some(RobotModel::Custom { convention, joints }), Some(count)),
        Err(e) => {
            r.at("links", e.to_string());
            (None, Some(count))
        }
    }
}

fn joint(l: &mut Reader<'_, '_>) -> Joint {
    let mut j = Joint::revolute(0.0, 0.0, 0.0);
    l.num("alpha", (Angle, TURN), &mut j.alpha);
    l.num("a", (Length, COORD), &mut j.a);
    l.num("d", (Length, COORD), &mut j.d);
    l.num("offset", (Angle, TURN), &mut j.offset);
    let valid = l.num("min", (Angle, Any), &mut j.min) & l.num("max", (Angle, Any), &mut j.max);
    if valid && j.min > j.max {
        let (min, max) = (l.l.file(j.min, Angle), l.l.file(j.max, Angle));
        l.at("min", format!("min ({min}) is above max ({max})"));
    }
    j
}

/// `[task]`; `given` is false when the file has none (already reported).
fn task(t: &mut Reader<'_, '_>, given: bool) -> TaskSpec {
    let tool = ToolSpec {
        pitch: 0.0,
        yaw: 0.0,
        constrain_approach: true,
        hold: true,
        max_tilt: super::model::DEFAULT_MAX_TILT,
    };
    let mut task = TaskSpec {
        start: DVec3::ZERO,
        goal: DVec3::ZERO,
        tool,
        branch: BranchChoice::Auto,
    };
    for (key, slot) in [("start", &mut task.start), ("goal", &mut task.goal)] {
        if given {
            t.require(key, "[x, y] or [x, y, z]");
        }
        t.point(key, slot);
    }
    t.choice("branch", BranchChoice::ALL, &mut task.branch);
    if let Some(mut tool) = t.table("tool") {
        let s = &mut task.tool;
        tool.num("pitch", (Angle, TURN), &mut s.pitch);
        tool.num("yaw", (Angle, TURN), &mut s.yaw);
        tool.choice("approach", APPROACHES, &mut s.constrain_approach);
        tool.leaf("hold", &mut s.hold);
        tool.num(
            "max_tilt",
            (Angle, PositiveUpTo(std::f64::consts::FRAC_PI_2)),
            &mut s.max_tilt,
        );
    }
    task
}

fn obstacle(o: &mut Reader<'_, '_>) -> Option<Obstacle> {
    let (mark, mut shape) = (o.mark(), None);
    o.require("shape", &names(SHAPES));
    let valid = o.choice("shape", SHAPES, &mut shape);
    let Some(shape) = shape.filter(|_| valid) else {
        o.skip(&["center", "radius", "height", "half_extents"]);
        return None;
    };
    let mut center = DVec3::ZERO;
    if shape != Shape::Ground {
        o.require("center", "[x, y] or [x, y, z]");
        o.point("center", &mut center);
    }
    let mut length = |key: &'static str| {
        let mut x = 0.0;
        o.require(key, "a positive length");
        o.num(key, (Length, SIZE), &mut x);
        x
    };
    let (what, spec) = match shape {
        Shape::Sphere => (
            "a sphere",
            Obstacle::Sphere {
                center,
                radius: length("radius"),
            },
        ),
        Shape::Cylinder => {
            let radius = length("radius");
            (
                "a cylinder",
                Obstacle::Cylinder {
                    center,
                    radius,
                    height: length("height"),
                },
            )
        }
        Shape::Box => {
            o.require("half_extents", "[hx, hy, hz], positive");
            let h = o
                .array::<3>("half_extents", (Length, SIZE))
                .unwrap_or_default();
            (
                "a box",
                Obstacle::Box {
                    center,
                    half_extents: DVec3::from(h),
                },
            )
        }
        Shape::Ground => {
            let mut height = 0.0;
            o.num("height", (Length, COORD), &mut height);
            ("the ground", Obstacle::Ground { height })
        }
    };
    o.what = what;
    if !o.l.clean(mark) {
        return None;
    }
    if let Err(e) = crate::run::obstacle_fields(&[spec]) {
        o.l.report(&o.path, Some(o.span.clone()), e.to_string());
    }
    Some(spec)
}

fn planner(p: &mut Reader<'_, '_>) -> PlannerSpec {
    let (mark, c) = (p.mark(), ApfOptions::classic());
    let improved = ApfOptions {
        time_budget_s: DEFAULT_TIME_LIMIT_S,
        ..ApfOptions::improved()
    };
    let rrt = RrtStarOptions {
        seed: DEFAULT_SEED,
        max_iterations: DEFAULT_RRT_ITERATIONS,
        ..Default::default()
    };
    let method = PlannerMethod::ImprovedApf;
    let mut s = PlannerSpec {
        method,
        improved,
        classic: c,
        rrt,
        clearance: 0.0,
        path_tolerance: None,
    };
    let (mut epsilon, mut steer) = (None, None);
    p.choice("method", PlannerMethod::ALL, &mut s.method);
    p.choice("mode", MODES, &mut s.improved.mode);
    for (key, dim, limit, slot) in PLANNER_NUMBERS {
        p.num(key, (dim, limit), slot(&mut s));
    }
    p.num("repulsion_gain", (One, Positive), &mut epsilon);
    p.num("steer", (Length, Positive), &mut steer);
    p.num("path_tolerance", (Length, SIZE), &mut s.path_tolerance);
    let (o, r) = (&mut s.improved, &mut s.rrt);
    p.choice("force", FORCES, &mut o.repulsion);
    p.choice("influence_from", INFLUENCES, &mut o.influence);
    p.int("max_steps", 0, bounds::MAX_STEPS, &mut o.max_steps);
    p.int("seed", 0, u64::MAX, &mut r.seed);
    p.int(
        "max_iterations",
        0,
        bounds::MAX_ITERATIONS,
        &mut r.max_iterations,
    );
    p.leaf("shortcut", &mut r.shortcut);
    // epsilon is written in the file's length unit to the power the force law needs:
    // 4 - n for the improved forms (eq. (31)), 3 for the classic one.
    let (n, ls) = (o.goal_exponent, p.l.length.map_or(1.0, LengthUnit::metres));
    let paper_gain = o.repulsion_gain * PAPER_LENGTH_M.powf(1.0 - n);
    o.repulsion_gain = epsilon.map_or(paper_gain, |e| e * ls.powf(4.0 - n));
    let repulsion_gain = epsilon.map_or(c.repulsion_gain, |e| e * ls.powi(3));
    let (repulsion, influence, local_minimum) = (c.repulsion, c.influence, c.local_minimum);
    s.classic = ApfOptions {
        repulsion,
        influence,
        local_minimum,
        repulsion_gain,
        ..*o
    };
    (r.time_budget_s, r.mode, r.steer) = (o.time_budget_s, o.mode, steer.unwrap_or(o.step));
    if p.l.clean(mark) {
        let steer_key = if steer.is_some() { "steer" } else { "step" };
        let apf =
            [&s.improved, &s.classic].map(|o| Apf::new(*o).err().map(|e| (e, "step", o.step)));
        let rrt = RrtStar::new(s.rrt)
            .err()
            .map(|e| (e, steer_key, s.rrt.steer));
        let mut reported = Vec::new();
        for (e, step_key, length) in apf.into_iter().chain([rrt]).flatten() {
            let (key, message) = plan_error(p.l, &e, step_key, length, s.improved.check_resolution);
            if !reported.contains(&key) {
                p.at(key, message);
                reported.push(key);
            }
        }
    }
    s
}

/// The `[planner]` key behind a planner's rejection, and the message for it.
fn plan_error(
    l: &Loader<'_>,
    e: &PlanError,
    step_key: &'static str,
    length: f64,
    resolution: f64,
) -> (&'static str, String) {
    let field = match e {
        PlanError::NonFinite { field, .. }
        | PlanError::NotPositive { field, .. }
        | PlanError::Negative { field, .. }
        | PlanError::OutOfRange { field, .. }
        | PlanError::BelowMinimum { field, .. }
        | PlanError::TooSmall { field, .. } => *field,
        _ => "",
    };
    let key = match field {
        "check_resolution" | "step" | "steer" => step_key,
        "influence_distance" => "influence",
        "time_budget_s" => "time_limit",
        "attraction_gain" | "repulsion_gain" | "goal_exponent" | "goal_bias" => field,
        _ => "",
    };
    if field != "check_resolution" {
        return (key, format!("rejected by the planner: {e} (in SI units)"));
    }
    let file = |x: f64| l.file(x, Length);
    let (most, apart, per) = (
        file(resolution * MAX_SAMPLES_PER_STEP),
        file(resolution),
        num(MAX_SAMPLES_PER_STEP),
    );
    let found = file(length);
    let message = format!(
        "must be <= {most} (the planner certifies each step with samples {apart} apart, at most {per} per step), found {found}"
    );
    (key, message)
}

fn timing(t: &mut Reader<'_, '_>) -> TimingSpec {
    let mark = t.mark();
    let ga = GaConfig {
        seed: DEFAULT_SEED,
        ..GaConfig::paper()
    };
    let (method, baseline_segment_time) = (TimingMethod::CosineGa, DEFAULT_BASELINE_SEGMENT_S);
    let (fixed, linear) = (Adaptation::fixed_default(), Adaptation::linear_default());
    // The fastest motion that applies (issue 9): `optimal`, `smooth` where it cannot.
    let (motion, refine) = (Motion::Optimal, true);
    let mut s = TimingSpec {
        method,
        baseline_segment_time,
        ga,
        fixed,
        linear,
        motion,
        refine,
    };
    let g = &mut s.ga;
    t.choice("method", TimingMethod::ALL, &mut s.method);
    // Bounded like a duration of the search range: the baseline total (segments x this)
    // stays finite in every report.
    t.num(
        "baseline_segment_time",
        (One, PositiveUpTo(bounds::TIME_RANGE_S)),
        &mut s.baseline_segment_time,
    );
    t.int("bits", 1, bounds::BITS, &mut g.encoding.bits);
    match t.array::<2>("time_range", (One, Between(0.0, bounds::TIME_RANGE_S))) {
        Some([t0, tf]) if t0 >= tf => {
            t.at(
                "time_range",
                format!("lower end {} must be below upper end {}", num(t0), num(tf)),
            );
        }
        Some([t0, tf]) => (g.encoding.t0, g.encoding.tf) = (t0, tf),
        None => {}
    }
    let sizes = t.int("population", 2, bounds::POPULATION, &mut g.population)
        & t.int("generations", 1, bounds::GENERATIONS, &mut g.generations);
    let (crossover, mutation) = (
        t.array::<2>("crossover", (One, PROB)),
        t.array::<2>("mutation", (One, PROB)),
    );
    if let Some([k1, k2, k3, k4]) = t.array::<4>("linear", (One, PROB)) {
        s.linear = Adaptation::Linear { k1, k2, k3, k4 };
    }
    t.leaf("elitism", &mut g.elitism);
    t.int("seed", 0, u64::MAX, &mut g.seed);
    t.leaf("refine", &mut s.refine);
    t.choice("motion", Motion::ALL, &mut s.motion);
    if let Adaptation::Cosine { pc1, pc2, pm1, pm2 } = &mut g.adaptation {
        [*pc1, *pc2] = crossover.unwrap_or([*pc1, *pc2]);
        [*pm1, *pm2] = mutation.unwrap_or([*pm1, *pm2]);
        s.fixed = Adaptation::Fixed { pc: *pc1, pm: *pm1 };
    }
    let calls = (g.population as u64).saturating_mul((g.generations as u64).saturating_add(1));
    if sizes && calls > bounds::GA_EVALUATIONS {
        let most = bounds::GA_EVALUATIONS;
        t.at("generations", format!("population x (generations + 1) = {calls} oracle calls per GA run, above the limit {most}"));
    }
    let laws = [s.ga.adaptation, s.fixed, s.linear];
    let error = laws.into_iter().find_map(|adaptation| {
        GaConfig {
            adaptation,
            ..s.ga.clone()
        }
        .validate()
        .err()
    });
    if let Some(e) = error.filter(|_| t.l.diagnostics.len() == mark) {
        t.at(ga_key(&e), format!("rejected by the GA: {e}"));
    }
    s
}

/// The `[timing]` key behind a GA configuration error.
fn ga_key(e: &GaError) -> &'static str {
    match e {
        GaError::Bits { .. } => "bits",
        GaError::Population { .. } => "population",
        GaError::Generations { .. } => "generations",
        GaError::Probability { field, .. } if field.starts_with("adaptation.pc") => "crossover",
        GaError::Probability { field, .. } if field.starts_with("adaptation.pm") => "mutation",
        GaError::Probability { .. } => "linear",
        _ => "time_range",
    }
}

/// Reads and validates a scenario file.
///
/// # Errors
/// Every problem in the file, each with its key path and line; an unreadable file is one
/// problem naming the path, a file that is not UTF-8 one problem at the first bad byte.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let origin = path.display().to_string();
    let one = |(line, column), message| {
        let diagnostics = vec![Diagnostic {
            key: String::new(),
            line,
            column,
            message,
        }];
        ScenarioError {
            origin: origin.clone(),
            diagnostics,
        }
    };
    let bytes =
        std::fs::read(path).map_err(|e| one((0, 0), format!("cannot read {origin}: {e}")))?;
    let source = std::str::from_utf8(&bytes).map_err(|e| {
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        one(
            position(valid, at),
            format!("invalid UTF-8 at byte {at}: a scenario file must be UTF-8 text"),
        )
    })?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    parse(source, &origin, stem.as_deref().unwrap_or("scenario"))
}

/// Parses and validates scenario text; `fallback_name` is used when `name` is absent.
///
/// # Errors
/// Every problem in the text, each with its key path and line.
pub fn parse(source: &str, origin: &str, fallback_name: &str) -> Result<Scenario, ScenarioError> {
    let (doc, errors) = DeTable::parse_recoverable(source);
    let (units, empty) = (Units::default(), DeTable::default());
    let (diagnostics, locations) = (Vec::new(), BTreeMap::new());
    let (length, angle) = (Some(units.length), Some(units.angle));
    let mut l = Loader {
        source,
        lines: Lines::new(source),
        diagnostics,
        locations,
        length,
        angle,
        empty: &empty,
    };
    let scenario = errors.is_empty().then(|| {
        let root = (String::new(), doc.get_ref(), doc.span());
        scenario(&mut Reader::open(&mut l, root), fallback_name)
    });
    for e in &errors {
        let (message, span) = (e.message().trim(), e.span());
        let name = span.clone().and_then(|s| source.get(s)).unwrap_or_default();
        let name = name.trim_matches(|c| c == '"' || c == '\'');
        let first = span.as_ref().filter(|_| message == "duplicate key");
        match first.and_then(|s| find_key(doc.get_ref(), "", name, s.start).map(|f| (f, s.start))) {
            Some(((key, at), start)) if start > at => {
                let line = position(source, at).0;
                l.report(
                    &key,
                    span,
                    format!("TOML syntax: duplicate key (first defined on line {line})"),
                );
            }
            Some(((key, _), _)) => l.report(&key, span, "TOML syntax: duplicate key"),
            None => l.report("", span, format!("TOML syntax: {message}")),
        }
    }
    l.diagnostics
        .sort_by_key(|p| (p.line == 0, p.line, p.column));
    match scenario {
        Some(s) if l.diagnostics.is_empty() => Ok(s),
        _ => Err(ScenarioError {
            origin: origin.to_string(),
            diagnostics: l.diagnostics,
        }),
    }
}
