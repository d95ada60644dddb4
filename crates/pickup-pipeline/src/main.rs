//! The `pickup` command-line tool. The only place where errors become text and exit codes
//! ([`EXIT_CODES`]).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use dh_kin::PitchYawTarget;
use glam::DVec3;
use pickup_pipeline::display::{self, Format};
use pickup_pipeline::html::HtmlTable;
use pickup_pipeline::report::{self, ReportError};
use pickup_pipeline::robot::{Kinematics, Robot};
use pickup_pipeline::run::{self, PipelineError};
use pickup_pipeline::scenario::{
    self, AngleUnit, LengthUnit, PlannerMethod, RobotSpec, Scenario, TimingMethod, Units,
};
use pickup_pipeline::summary;
use pickup_pipeline::tour::{self, Order, TourError, TourOptions};
use pickup_pipeline::verify::VerifyError;
use serde_json::json;

/// Exit code: the plan failed (the planner did not reach the goal, a path point has no IK
/// solution, no feasible timing, or the trajectory fails verification).
const EXIT_FAILED: u8 = 1;
/// Exit code: invalid input (scenario file, command line).
const EXIT_INPUT: u8 = 2;
/// Exit code: an I/O error (`--out` not writable, taken by a file, full device; stdout not
/// writable for a reason other than a closed pipe).
const EXIT_IO: u8 = 3;

/// The exit codes, as `--help` shows them.
const EXIT_CODES: &str = "Exit codes:
  0  success (a broken pipe on stdout also ends quietly with the command's own code)
  1  the plan failed: planner did not reach the goal, IK, timing, or verification
     (with --out and --json the failure is still reported as data, status and failures)
  2  invalid input: every problem of a scenario file with its key and line
  3  I/O error: --out not writable, onto or under an existing file, device full";

#[derive(Parser)]
#[command(
    name = "pickup",
    version,
    about = "Fast, verified, collision-free motions for a ball-picking manipulator",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a path, time it and verify the trajectory; print the paper-style tables.
    Plan {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Write report.json, report.md, trajectory.csv and SVG plots into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print report.json to stdout instead of the tables.
        #[arg(long)]
        json: bool,
        /// Override `timing.method`.
        #[arg(long, value_parser = ["cosine-ga", "fixed-ga", "linear-ga", "exact"])]
        timing: Option<String>,
        /// Override `timing.seed` (and `planner.seed`).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Plan the whole pick tour of a field: every ball within reach, in the order of trips
    /// that minimises the total time, every leg a smooth, verified whole-arm motion.
    Tour {
        /// Scenario file (TOML) with `task.basket` and `[[balls]]`.
        file: PathBuf,
        /// Write report.json, trajectory.csv, tour.svg and report.html into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print report.json to stdout instead of the summary.
        #[arg(long)]
        json: bool,
        /// The order: `optimal` (exact up to 16 balls, seeded local search beyond) or
        /// `nearest` (nearest neighbour).
        #[arg(long, value_enum, default_value_t = OrderArg::Optimal)]
        order: OrderArg,
        /// Threads planning legs (default: one per core); the result is the same for any.
        #[arg(long)]
        threads: Option<usize>,
        /// Every ball must be picked: a skipped ball (out of reach, in collision) fails
        /// (exit code 1), as `task.pick_all = true` does.
        #[arg(long)]
        all: bool,
    },
    /// Check a scenario file and report every problem with its key and line.
    Validate {
        /// Scenario file (TOML).
        file: PathBuf,
    },
    /// Forward kinematics: tool pose for joint values.
    Fk {
        /// `paper-5dof` or a scenario file with a `[robot]` section.
        #[arg(long)]
        robot: String,
        /// Length unit of the output (default: the file's `[units]`, m for `paper-5dof`).
        #[arg(long, value_enum)]
        length: Option<LengthArg>,
        /// Angle unit of the joint values (default: the file's `[units]`, deg for
        /// `paper-5dof`).
        #[arg(long, value_enum)]
        angle: Option<AngleArg>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Joint values, one per joint.
        #[arg(required = true, allow_negative_numbers = true)]
        q: Vec<f64>,
    },
    /// Inverse kinematics: every branch for a tool position, pitch and yaw.
    Ik {
        /// `paper-5dof` or a scenario file with a `[robot]` section.
        #[arg(long)]
        robot: String,
        /// Length unit of the position (default: the file's `[units]`, m for `paper-5dof`).
        #[arg(long, value_enum)]
        length: Option<LengthArg>,
        /// Angle unit of pitch, yaw and the output (default: the file's `[units]`, deg for
        /// `paper-5dof`).
        #[arg(long, value_enum)]
        angle: Option<AngleArg>,
        /// Tool pitch (0 = pointing straight down).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        pitch: f64,
        /// Tool yaw in the world.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        yaw: f64,
        /// Custom chains: solve for the position only (ignore pitch and yaw), as
        /// `tool = { approach = "free" }` in a file's `[task]`.
        #[arg(long)]
        free: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// x
        #[arg(allow_negative_numbers = true)]
        x: f64,
        /// y
        #[arg(allow_negative_numbers = true)]
        y: f64,
        /// z
        #[arg(allow_negative_numbers = true)]
        z: f64,
    },
    /// Improved APF vs classic APF vs RRT* on a scenario.
    Compare {
        /// Scenario file (TOML).
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum OrderArg {
    Optimal,
    Nearest,
}

#[derive(Clone, Copy, ValueEnum)]
enum LengthArg {
    M,
    Cm,
    Mm,
}

#[derive(Clone, Copy, ValueEnum)]
enum AngleArg {
    Deg,
    Rad,
}

impl From<LengthArg> for LengthUnit {
    fn from(a: LengthArg) -> Self {
        match a {
            LengthArg::M => LengthUnit::M,
            LengthArg::Cm => LengthUnit::Cm,
            LengthArg::Mm => LengthUnit::Mm,
        }
    }
}

impl From<AngleArg> for AngleUnit {
    fn from(a: AngleArg) -> Self {
        match a {
            AngleArg::Deg => AngleUnit::Deg,
            AngleArg::Rad => AngleUnit::Rad,
        }
    }
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn input(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_INPUT,
            message: message.into(),
        }
    }

    fn failed(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_FAILED,
            message: message.into(),
        }
    }

    fn io(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_IO,
            message: message.into(),
        }
    }
}

/// Exit code of a pipeline error: 2 for invalid input, 1 for a plan that failed.
fn pipeline_exit_code(e: &PipelineError) -> u8 {
    match e {
        // The planners fail only on bad input; a failed search is a status.
        PipelineError::Invalid(_)
        | PipelineError::NoRobot { .. }
        | PipelineError::Planner(_)
        | PipelineError::Verify(VerifyError::TooManySamples { .. }) => EXIT_INPUT,
        _ => EXIT_FAILED,
    }
}

impl From<ReportError> for Failure {
    fn from(e: ReportError) -> Self {
        match e {
            ReportError::Output(e) => Self::io(e.to_string()),
            other => Self::failed(format!("building the report: {other}")),
        }
    }
}

/// Writes `text` to stdout. A closed pipe (`| head`) is a quiet end, not an error: the
/// reader has what it wanted. Any other failure is an I/O error (exit code 3).
/// Appends one formatted line to a `String` buffer (printed whole by [`emit`]).
macro_rules! outln {
    ($buf:ident, $($arg:tt)*) => {{
        $buf.push_str(&format!($($arg)*));
        $buf.push('\n');
    }};
}

fn emit(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Failure::io(format!("cannot write to stdout: {e}"))),
    }
}

/// Writes one line to stderr; a closed stderr is ignored (there is no one left to tell).
fn note(text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "pickup: {text}");
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan {
            file,
            out,
            json,
            timing,
            seed,
        } => plan(&file, out.as_deref(), json, timing.as_deref(), seed),
        Command::Tour {
            file,
            out,
            json,
            order,
            threads,
            all,
        } => tour(&file, out.as_deref(), json, order, threads, all),
        Command::Validate { file } => validate(&file),
        Command::Fk {
            robot,
            length,
            angle,
            json,
            q,
        } => fk(&robot, UnitArgs { length, angle }, json, &q),
        Command::Ik {
            robot,
            length,
            angle,
            pitch,
            yaw,
            free,
            json,
            x,
            y,
            z,
        } => ik(
            &robot,
            UnitArgs { length, angle },
            json,
            DVec3::new(x, y, z),
            (pitch, yaw, free),
        ),
        Command::Compare { file, json } => compare(&file, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            note(&f.message);
            ExitCode::from(f.code)
        }
    }
}

fn load(file: &Path) -> Result<Scenario, Failure> {
    run::load_checked(file).map_err(|e| Failure::input(e.to_string()))
}

fn plan(
    file: &Path,
    out: Option<&Path>,
    json: bool,
    timing: Option<&str>,
    seed: Option<u64>,
) -> Result<(), Failure> {
    let mut scenario = load(file)?;
    if scenario.tour.is_some() && !scenario.gives("task.start") {
        return Err(Failure::input(format!(
            "{}: a tour scenario (task.basket and [[balls]], no task.start/goal): use `pickup tour {}`",
            file.display(),
            file.display()
        )));
    }
    if let Some(m) = timing.and_then(TimingMethod::parse) {
        scenario.timing.method = m;
    }
    if let Some(seed) = seed {
        scenario.timing.ga.seed = seed;
        scenario.planner.rrt.seed = seed;
    }
    let outcome = match run::plan(&scenario) {
        Ok(outcome) => outcome,
        Err(e) => return Err(plan_failed(&scenario, &e, out, json)),
    };
    if json {
        let text = serde_json::to_string_pretty(&report::json(&outcome))
            .map_err(|e| Failure::failed(e.to_string()))?;
        emit(&(text + "\n"))?;
    } else {
        emit(&report::tables(&outcome))?;
    }
    if let Some(dir) = out {
        note_written(&report::write_all(&outcome, dir)?);
    }
    if outcome.verified() {
        Ok(())
    } else {
        Err(Failure::failed(format!(
            "the trajectory fails verification:\n  {}",
            outcome
                .verification
                .violations(outcome.scenario.units)
                .join("\n  ")
        )))
    }
}

fn tour(
    file: &Path,
    out: Option<&Path>,
    json: bool,
    order: OrderArg,
    threads: Option<usize>,
    all: bool,
) -> Result<(), Failure> {
    let scenario = load(file)?;
    let options = TourOptions {
        order: match order {
            OrderArg::Optimal => Order::Optimal,
            OrderArg::Nearest => Order::Nearest,
        },
        threads: threads.unwrap_or(0),
        ..TourOptions::default()
    };
    let outcome = tour::plan_tour(&scenario, options).map_err(|e| match e {
        TourError::Pipeline(p) => Failure {
            code: pipeline_exit_code(&p),
            message: p.to_string(),
        },
        TourError::NoTour { .. } | TourError::Pool { .. } => Failure::input(e.to_string()),
        other => Failure::failed(other.to_string()),
    })?;
    if json {
        let text = serde_json::to_string_pretty(&tour::report::json(&outcome))
            .map_err(|e| Failure::failed(e.to_string()))?;
        emit(&(text + "\n"))?;
    } else {
        emit(&tour::report::text(&outcome))?;
    }
    if let Some(dir) = out {
        note_written(&tour::report::write_all(&outcome, dir)?);
    }
    if !outcome.verified() {
        return Err(Failure::failed(format!(
            "the joined tour trajectory fails verification:\n  {}",
            outcome
                .joined
                .outcome
                .verification
                .violations(outcome.scenario.units)
                .join("\n  ")
        )));
    }
    let pick_all = outcome.scenario.tour.as_ref().is_some_and(|t| t.pick_all);
    if (all || pick_all) && !outcome.skipped.is_empty() {
        return Err(Failure::failed(format!(
            "{}: {} ball(s) skipped: {}",
            if all { "--all" } else { "task.pick_all" },
            outcome.skipped.len(),
            outcome
                .skipped
                .iter()
                .map(|b| format!("ball {}: {}", b.ball, b.reason))
                .collect::<Vec<_>>()
                .join("; ")
        )));
    }
    Ok(())
}

fn note_written(written: &[PathBuf]) {
    note(&format!(
        "wrote {}",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ));
}

/// A plan that stopped with `e`: its report as data (stdout with `--json`, `report.json`
/// and the plots that make sense with `--out`), then the failure with its exit code. An I/O
/// error writing the report takes precedence (exit code 3), the plan's failure is still said.
fn plan_failed(scenario: &Scenario, e: &PipelineError, out: Option<&Path>, json: bool) -> Failure {
    let Some(data) = report::failed_json(scenario, e) else {
        return Failure {
            code: pipeline_exit_code(e),
            message: e.to_string(),
        };
    };
    let message = data
        .failures
        .first()
        .map_or_else(|| e.to_string(), |f| f.message.clone());
    let failure = Failure {
        code: pipeline_exit_code(e),
        message,
    };
    let reported = (|| -> Result<(), Failure> {
        if json {
            let text =
                serde_json::to_string_pretty(&data).map_err(|e| Failure::failed(e.to_string()))?;
            emit(&(text + "\n"))?;
        }
        if let Some(dir) = out
            && let Some(written) = report::write_failed(scenario, e, dir)?
        {
            note_written(&written);
        }
        Ok(())
    })();
    match reported {
        Ok(()) => failure,
        Err(io) => {
            note(&failure.message);
            io
        }
    }
}

fn validate(file: &Path) -> Result<(), Failure> {
    let s = load(file)?;
    let robot = match &s.robot {
        Some(r) => format!("{}-joint robot", r.dof()),
        None => "no robot (path planning only)".into(),
    };
    emit(&format!(
        "{}: ok ({}, {} obstacle(s), planner {}, timing {})\n",
        file.display(),
        robot,
        s.obstacles.len(),
        s.planner.method.name(),
        s.timing.method.name()
    ))
}

/// `--length` / `--angle` as given (each overrides the robot file's `[units]`).
#[derive(Clone, Copy)]
struct UnitArgs {
    length: Option<LengthArg>,
    angle: Option<AngleArg>,
}

/// The robot named on the command line (the preset, or a scenario file's `[robot]`) and the
/// units to speak: the flags where given, else the file's `[units]` (m and deg for the
/// preset).
fn robot_arg(name: &str, flags: UnitArgs) -> Result<(Robot, Units), Failure> {
    let (spec, file_units) = if name == "paper-5dof" {
        (RobotSpec::paper(), Units::default())
    } else {
        let s = scenario::load(Path::new(name)).map_err(|e| Failure::input(e.to_string()))?;
        let robot = s.robot.ok_or_else(|| {
            Failure::input(format!(
                "`--robot {name}`: the file has no [robot] section (or use `paper-5dof`)"
            ))
        })?;
        (robot, s.units)
    };
    let units = Units {
        length: flags.length.map_or(file_units.length, LengthUnit::from),
        angle: flags.angle.map_or(file_units.angle, AngleUnit::from),
    };
    let robot =
        Robot::from_spec(&spec).map_err(|e| Failure::input(format!("`--robot {name}`: {e}")))?;
    Ok((robot, units))
}

fn finite(name: &str, v: f64) -> Result<f64, Failure> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Failure::input(format!(
            "{name} must be a finite number, got {v}"
        )))
    }
}

fn units_json(units: Units) -> serde_json::Value {
    json!({ "length": units.length.symbol(), "angle": units.angle.symbol() })
}

/// Decimals kept in fk/ik JSON (in the output's units): float noise such as
/// `0.5900000000000001` or `1.1e-17` is gone, precision far beyond the tables' is kept.
const JSON_DECIMALS: usize = 10;

fn clean(x: f64) -> f64 {
    display::rounded(x, JSON_DECIMALS)
}

fn clean_point(p: DVec3, unit: LengthUnit) -> [f64; 3] {
    (p / unit.metres()).to_array().map(clean)
}

/// Decimals of a printed rotation-matrix entry.
const ROTATION_DECIMALS: usize = 6;

fn fk(name: &str, flags: UnitArgs, as_json: bool, q: &[f64]) -> Result<(), Failure> {
    let (robot, units) = robot_arg(name, flags)?;
    let f = Format::new(units);
    if q.len() != robot.dof() {
        return Err(Failure::input(format!(
            "expected {} joint values, got {}",
            robot.dof(),
            q.len()
        )));
    }
    let q: Vec<f64> = q
        .iter()
        .enumerate()
        .map(|(i, &v)| finite(&format!("q{}", i + 1), v).map(|v| v * units.angle.radians()))
        .collect::<Result<_, _>>()?;
    let pose = robot
        .chain()
        .fk(&q)
        .map_err(|e| Failure::input(e.to_string()))?;
    let frames = robot
        .chain()
        .link_frames(&q)
        .map_err(|e| Failure::input(e.to_string()))?;
    let m = pose.matrix3;
    let rotation = [
        [m.x_axis.x, m.y_axis.x, m.z_axis.x],
        [m.x_axis.y, m.y_axis.y, m.z_axis.y],
        [m.x_axis.z, m.y_axis.z, m.z_axis.z],
    ];
    let limits = robot.chain().check_limits(&q);
    if as_json {
        let out = json!({
            "units": units_json(units),
            "position": clean_point(pose.translation, units.length),
            "rotation": rotation.map(|r| r.map(clean)),
            "within_limits": limits.is_ok(),
            "link_origins": frames
                .iter()
                .map(|fr| clean_point(fr.translation, units.length))
                .collect::<Vec<_>>(),
        });
        return emit(&format!("{out:#}\n"));
    }
    let mut buf = String::new();
    let q_text: Vec<String> = q
        .iter()
        .enumerate()
        .map(|(i, &v)| format!("q{} = {}", i + 1, f.angle(v)))
        .collect();
    outln!(
        buf,
        "robot {name} ({} joints): {}",
        robot.dof(),
        q_text.join(", ")
    );
    outln!(buf, "tool position {}", f.point(pose.translation));
    outln!(
        buf,
        "tool rotation (columns: tool x, y, z axes in the world; z = approach)"
    );
    for row in rotation {
        let cells: Vec<String> = row
            .iter()
            .map(|&v| format!("{:>10}", display::fixed(v, ROTATION_DECIMALS)))
            .collect();
        outln!(buf, "  {}", cells.join(" "));
    }
    match limits {
        Ok(()) => outln!(buf, "within joint limits: yes"),
        Err(e) => outln!(
            buf,
            "within joint limits: no ({})",
            display::kin_error(&f, &e)
        ),
    }
    let origins: Vec<DVec3> = frames.iter().map(|fr| fr.translation).collect();
    let table = summary::points_table(String::new(), "frame", &origins, &f);
    outln!(buf, "frame origins ({})", f.length_unit());
    buf.push_str(&report::text_table(&table));
    emit(&buf)
}

/// One IK solution: joint values (rad), branch name, within the joint limits.
type IkSolution = (Vec<f64>, String, bool);

/// Hint added to a custom chain's IK failure when the approach direction was constrained.
const FREE_HINT: &str = "a custom chain may be unable to point its tool as asked (pitch 0 = \
     straight down) at this position: try `--free` (position only), or \
     `tool = { approach = \"free\" }` in the file's [task]";

fn ik(
    name: &str,
    flags: UnitArgs,
    as_json: bool,
    p: DVec3,
    (pitch, yaw, free): (f64, f64, bool),
) -> Result<(), Failure> {
    let (robot, units) = robot_arg(name, flags)?;
    let f = Format::new(units);
    for (n, v) in [
        ("x", p.x),
        ("y", p.y),
        ("z", p.z),
        ("--pitch", pitch),
        ("--yaw", yaw),
    ] {
        finite(n, v)?;
    }
    let target = PitchYawTarget::new(
        p * units.length.metres(),
        pitch * units.angle.radians(),
        yaw * units.angle.radians(),
    );
    let (solutions, reason): (Vec<IkSolution>, Option<String>) = match &robot.kinematics {
        Kinematics::PitchYaw(arm) => match arm.ik(&target) {
            Ok(sols) => (
                sols.iter()
                    .map(|s| {
                        (
                            s.q.to_vec(),
                            format!("{:?}/{:?}", s.branch.shoulder, s.branch.elbow).to_lowercase(),
                            s.within_limits,
                        )
                    })
                    .collect(),
                None,
            ),
            Err(e) => (Vec::new(), Some(display::kin_error(&f, &e))),
        },
        Kinematics::Chain(_) => {
            let tool = pickup_pipeline::scenario::ToolSpec {
                pitch: target.pitch,
                yaw: target.yaw,
                constrain_approach: !free,
                hold: true,
                max_tilt: pickup_pipeline::scenario::DEFAULT_MAX_TILT,
            };
            // Every distinct shape numeric IK finds ("numeric 1", "numeric 2", ...; one
            // alone is "numeric"), the first where a path from this point starts.
            let all = robot.ik_solutions(target.position, tool);
            let n = all.len();
            // None found: the path's IK, for its reason.
            let none = if n == 0 {
                robot.path_ik(&[target.position], tool).err()
            } else {
                None
            };
            match none {
                None if n > 0 => (
                    all.into_iter()
                        .enumerate()
                        .map(|(k, q)| {
                            let name = if n == 1 {
                                "numeric".to_string()
                            } else {
                                format!("numeric {}", k + 1)
                            };
                            (q, name, true)
                        })
                        .collect(),
                    None,
                ),
                None => (Vec::new(), Some("numeric IK found no solution".to_string())),
                Some(e) => {
                    let mut r = display::kin_error(&f, &e.source);
                    if !free {
                        r = format!("{r}; {FREE_HINT}");
                    }
                    (Vec::new(), Some(r))
                }
            }
        }
    };
    let a = units.angle.radians();
    if as_json {
        let out = json!({
            "units": units_json(units),
            "target": { "position": p.to_array(), "pitch": pitch, "yaw": yaw, "free": free },
            "solutions": solutions.iter().map(|(q, branch, within)| json!({
                "q": q.iter().map(|&v| clean(v / a)).collect::<Vec<_>>(),
                "branch": branch,
                "within_limits": within,
            })).collect::<Vec<_>>(),
            "reason": reason,
        });
        emit(&format!("{out:#}\n"))?;
    } else {
        let mut buf = String::new();
        let orientation = if free && matches!(robot.kinematics, Kinematics::Chain(_)) {
            "position only (--free)".to_string()
        } else {
            format!(
                "pitch {}, yaw {}",
                f.angle(target.pitch),
                f.angle(target.yaw)
            )
        };
        outln!(buf, "target {}, {orientation}", f.point(target.position));
        if !solutions.is_empty() {
            let dof = robot.dof();
            let table = HtmlTable {
                caption: String::new(),
                header: std::iter::once("branch".to_string())
                    .chain((1..=dof).map(|j| format!("q{j} ({})", f.angle_unit())))
                    .chain(std::iter::once("within limits".to_string()))
                    .collect(),
                rows: solutions
                    .iter()
                    .map(|(q, branch, within)| {
                        std::iter::once(branch.clone())
                            .chain(q.iter().map(|&v| f.angle_value(v)))
                            .chain(std::iter::once(if *within { "yes" } else { "no" }.into()))
                            .collect()
                    })
                    .collect(),
            };
            buf.push_str(&report::text_table(&table));
        }
        emit(&buf)?;
    }
    match reason {
        None => Ok(()),
        Some(r) => Err(Failure::failed(format!("unreachable: {r}"))),
    }
}

fn compare(file: &Path, json: bool) -> Result<(), Failure> {
    let s = load(file)?;
    let mut rows = Vec::new();
    for method in [
        PlannerMethod::ImprovedApf,
        PlannerMethod::Apf,
        PlannerMethod::RrtStar,
    ] {
        let run = run::run_planner(&s, method).map_err(|e| Failure::input(e.to_string()))?;
        rows.push(run);
    }
    if json {
        // Display values rounded as the text prints them (as report.json's).
        let f = Format::new(s.units);
        let planners: Vec<_> = rows
            .iter()
            .map(|r| {
                let mut row = json!({
                    "method": r.method.name(),
                    "status": r.plan.status.label(),
                    "path": r.plan.path.iter().map(|&p| f.point_number(p)).collect::<Vec<_>>(),
                    "length": f.length_number(r.plan.stats.length),
                    "min_clearance": f.length_number(r.min_clearance),
                    "planning_time_s": display::time_number(r.plan.stats.planning_time_s),
                });
                // Present only when the clock stopped the run (as report.json's).
                if display::stop_reason(&r.plan.stats).is_some() {
                    row["stop_reason"] = display::TIME_LIMIT_STOP_KEY.into();
                }
                row
            })
            .collect();
        emit(&format!(
            "{:#}\n",
            json!({ "scenario": s.name, "units": { "length": s.units.length.symbol(), "time": "s" }, "planners": planners })
        ))
    } else {
        let lu = s.units.length.symbol();
        let mut t = format!("{} — {}\n", s.name, s.description);
        t += &format!(
            "{:<14} {:<30} {:>8} {:>12} {:>16} {:>12}\n",
            "planner",
            "status",
            "points",
            format!("length {lu}"),
            format!("min clear. {lu}"),
            "time (ms)"
        );
        let f = Format::new(s.units);
        for r in &rows {
            // No obstacle: no clearance to speak of (not "inf").
            let clearance = if r.min_clearance.is_finite() {
                f.length_value(r.min_clearance)
            } else {
                "no obstacle".into()
            };
            t += &format!(
                "{:<14} {:<30} {:>8} {:>12} {:>16} {:>12}\n",
                r.method.name(),
                r.plan.status.label(),
                r.plan.path.len(),
                f.length_value(r.plan.stats.length),
                clearance,
                display::fixed(r.plan.stats.planning_time_s * 1e3, 3)
            );
            if let Some(reason) = display::stop_reason(&r.plan.stats) {
                t += &format!("{:<14} {reason}\n", "");
            }
        }
        emit(&t)
    }
}
