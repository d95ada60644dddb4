//! A seeded, bounded mutation fuzzer over the scenario loader and the `plan` pipeline
//! (docs/RELIABILITY.md has its figures).
//!
//! Each case mutates one of the paper's scenario files ([`mutate`]) and runs the library's
//! entry points in process (`scenario::parse`, `run::geometry_problems`, `run::plan`, the
//! reports); every [`BINARY_EVERY`]-th case also runs the `pickup` binary (`validate`, and
//! `plan --json --out`). It asserts:
//!
//! - no panic, every run under [`RUN_LIMIT`] (a watchdog aborts the whole test on a hang);
//! - exit codes in {0, 1, 2, 3}, and the binary's code the one the library's result implies;
//! - no non-finite number in any output: JSON (a `null` only where the schema allows one)
//!   and every CSV field;
//! - validate and plan agree: a file validate accepts is never rejected by `plan` as invalid
//!   input (except a scenario without `[robot]`, which `plan` refuses by design);
//! - every verified plan re-verified independently ([`recheck`]).
//!
//! `cargo test -p pickup-pipeline --test fuzz` runs [`CI_CASES`] cases; the long run is
//! `PICKUP_FUZZ_SECONDS=600 cargo test --release -p pickup-pipeline --test fuzz -- --ignored
//! --nocapture` (`PICKUP_FUZZ_SEED` picks the seed).

// Index loops over joints mirror the CSV's columns.
#![allow(clippy::needless_range_loop)]

mod mutate;
mod recheck;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pickup_pipeline::report;
use pickup_pipeline::run::{self, PipelineError};
use pickup_pipeline::scenario;
use pickup_pipeline::verify::VerifyError;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng as _;
use serde_json::Value;

/// Cases of the CI run (about 30 s in the test profile on a shared 2-core machine).
const CI_CASES: u64 = 500;
/// Seed of the CI run.
const CI_SEED: u64 = 20_200_935;
/// Every this many cases also run through the binary.
const BINARY_EVERY: u64 = 10;
/// Wall-clock bound of one run (library or binary). The slowest valid mutations (a GA of
/// 10 000 individuals, a million APF steps) take a few seconds in the test profile.
const RUN_LIMIT: Duration = Duration::from_secs(30);
/// A run this much longer than [`RUN_LIMIT`] is a hang: the watchdog aborts the process.
const WATCHDOG: Duration = Duration::from_secs(120);

/// JSON keys whose value may be `null` (optional by the schema; every other null would be a
/// non-finite number serialised by serde_json).
const NULLABLE: &[&str] = &[
    "min_clearance",
    "min_clearance_bound",
    "min_link_clearance",
    "min_link_clearance_bound",
    "min_position_margin",
];

/// Planner-time input errors validate does not yet catch (issue 11 item 3, the loader's):
/// counted and reported, not failed, so that the loader's fix is seen in the figures. Each
/// entry is a fragment of `plan`'s message.
const KNOWN_VALIDATE_GAPS: &[&str] = &[
    // `output.sample_rate` times the trajectory's duration above verify::MAX_SAMPLES: the
    // duration is known only after timing; validate could bound it by the segments times
    // `timing.time_range`'s end (found by the long run, seed 1, docs/RELIABILITY.md).
    "needs more than 500000 samples",
];

/// The report fields a `timing.baseline_segment_time` near `f64::MAX` made infinite before
/// the loader bounded it (docs/RELIABILITY.md): none is excused any more.
const BASELINE_OVERFLOW: &[&str] = &[];

pub(crate) fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const BASES: [&str; 4] = [
    "general-obstacle",
    "local-minimum",
    "local-minimum-table9",
    "apf-vs-rrt-2d",
];

/// Variants of the paper files with another `timing.motion` (they pin `rest-to-rest`), so
/// that the via and smooth timings and the jerk limit meet mutated input too: the base,
/// the motion, whether `robot.max_jerk = [250, 250, 250, 375, 375]` (deg/s³) is added.
const MOTION_VARIANTS: [(&str, &str, bool); 3] = [
    ("general-obstacle", "via", false),
    ("general-obstacle", "smooth", true),
    ("local-minimum", "via", true),
];

/// The fuzz bases: every paper file and every [`MOTION_VARIANTS`] entry, named.
fn bases() -> Vec<(String, String)> {
    let read = |b: &str| {
        std::fs::read_to_string(workspace().join(format!("scenarios/paper/{b}.toml")))
            .expect("paper scenario")
    };
    let mut out: Vec<(String, String)> = BASES.iter().map(|b| (b.to_string(), read(b))).collect();
    for (base, motion, jerk) in MOTION_VARIANTS {
        let text = read(base);
        let pinned = "motion = \"rest-to-rest\"";
        assert!(text.contains(pinned), "{base} pins rest-to-rest");
        let mut text = text.replacen(pinned, &format!("motion = \"{motion}\""), 1);
        if jerk {
            let acc = text.find("max_acceleration").expect("max_acceleration");
            text.insert_str(acc, "max_jerk = [250, 250, 250, 375, 375]\n");
        }
        let name = format!("{base}-{motion}{}", if jerk { "-jerk" } else { "" });
        out.push((name, text));
    }
    out
}

#[derive(Default)]
struct Figures {
    cases: u64,
    parse_errors: u64,
    geometry_errors: u64,
    plans: BTreeMap<String, u64>,
    binary_codes: BTreeMap<i32, u64>,
    rechecked: u64,
    recheck_skipped: BTreeMap<String, u64>,
    known_gaps: BTreeMap<String, u64>,
    slowest: (Duration, String),
    findings: Vec<String>,
}

impl Figures {
    fn time(&mut self, took: Duration, what: &str) {
        if took > self.slowest.0 {
            self.slowest = (took, what.to_string());
        }
    }
}

/// Walks a JSON value: every number finite (serde_json writes NaN and ±inf as `null`).
fn json_problems(v: &Value, key: &str, out: &mut Vec<String>) {
    match v {
        Value::Null if !NULLABLE.contains(&key) => out.push(format!("`{key}` is null")),
        Value::Number(n) if n.as_f64().is_none_or(|x| !x.is_finite()) => {
            out.push(format!("`{key}` = {n}"));
        }
        Value::Array(a) => a.iter().for_each(|x| json_problems(x, key, out)),
        Value::Object(m) => m.iter().for_each(|(k, x)| json_problems(x, k, out)),
        _ => {}
    }
}

fn csv_problems(csv: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, line) in csv.lines().enumerate().skip(1) {
        if line
            .split(',')
            .any(|x| x.parse::<f64>().map_or(true, |v| !v.is_finite()))
        {
            out.push(format!("csv line {}: {line}", i + 1));
            break;
        }
    }
    out
}

/// Errors `plan` reports as invalid input (exit code 2), the rest being plan failures (1).
fn is_input_error(e: &PipelineError) -> bool {
    matches!(
        e,
        PipelineError::Invalid(_)
            | PipelineError::NoRobot { .. }
            | PipelineError::Planner(_)
            | PipelineError::Verify(VerifyError::TooManySamples { .. })
    )
}

/// A short name of an error's kind, for the figures.
fn error_kind(e: &PipelineError) -> &'static str {
    match e {
        PipelineError::Invalid(_) => "invalid",
        PipelineError::NoRobot { .. } => "no robot",
        PipelineError::Planner(_) => "planner options",
        _ => "other",
    }
}

/// The library's verdict on a case: what `pickup validate` and `pickup plan` must exit with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Verdict {
    validate: i32,
    plan: i32,
    /// The known baseline overflow ([`BASELINE_OVERFLOW`]) applies.
    baseline_overflow: bool,
}

/// One case in process: the library's verdict.
fn library_case(text: &str, name: &str, fig: &mut Figures) -> Verdict {
    let invalid = Verdict {
        validate: 2,
        plan: 2,
        baseline_overflow: false,
    };
    let mut baseline_overflow = false;
    let s = match scenario::parse(text, name, name) {
        Ok(s) => s,
        Err(e) => {
            fig.parse_errors += 1;
            if e.diagnostics.is_empty() {
                fig.findings
                    .push(format!("{name}: a parse error without a diagnostic"));
            }
            return invalid;
        }
    };
    if !run::geometry_problems(&s).is_empty() {
        fig.geometry_errors += 1;
        return invalid;
    }
    let result = run::plan(&s);
    let label = match &result {
        Ok(o) if o.verified() => "verified".to_string(),
        Ok(_) => "verification-failed".to_string(),
        Err(e) => report::failed_json(&s, e)
            .map_or_else(|| format!("input error ({})", error_kind(e)), |j| j.status),
    };
    *fig.plans.entry(label).or_default() += 1;
    let mut problems = Vec::new();
    let plan = match &result {
        Ok(o) => {
            let json = serde_json::to_value(report::json(o)).expect("report.json serialises");
            json_problems(&json, "", &mut problems);
            // Known gap: the loader bounds `timing.baseline_segment_time` below only, so a
            // huge one overflows the baseline total (found by the long run, seed 2).
            #[allow(clippy::cast_precision_loss)]
            let baseline = s.timing.baseline_segment_time * o.timing.segments.len() as f64;
            if baseline.is_infinite() {
                baseline_overflow = true;
                let before = problems.len();
                problems.retain(|p| !BASELINE_OVERFLOW.iter().any(|k| p.contains(k)));
                if problems.len() < before {
                    *fig.known_gaps
                        .entry("baseline_segment_time x segments overflows".into())
                        .or_default() += 1;
                }
            }
            match report::trajectory_csv(o) {
                Ok(csv) => {
                    problems.extend(csv_problems(&csv));
                    if o.verified() {
                        match recheck::recheck(text, &csv) {
                            Ok(p) => {
                                fig.rechecked += 1;
                                problems.extend(p);
                            }
                            Err(skip) => {
                                *fig.recheck_skipped.entry(skip.label()).or_default() += 1;
                            }
                        }
                    }
                }
                Err(e) => problems.push(format!("trajectory.csv: {e}")),
            }
            if fig.cases.is_multiple_of(BINARY_EVERY)
                && let Err(e) = report::plots(o)
            {
                problems.push(format!("plots: {e}"));
            }
            i32::from(!o.verified())
        }
        Err(e) => {
            if let Some(j) = report::failed_json(&s, e) {
                let json = serde_json::to_value(j).expect("failed report serialises");
                json_problems(&json, "", &mut problems);
            }
            if is_input_error(e) && !matches!(e, PipelineError::NoRobot { .. }) {
                let message = e.to_string();
                match KNOWN_VALIDATE_GAPS.iter().find(|k| message.contains(*k)) {
                    Some(k) => *fig.known_gaps.entry((*k).to_string()).or_default() += 1,
                    None => problems.push(format!(
                        "validate accepts, plan rejects as invalid input: {message}"
                    )),
                }
            }
            if is_input_error(e) { 2 } else { 1 }
        }
    };
    for p in problems {
        fig.findings.push(format!("{name}: {p}"));
    }
    Verdict {
        validate: 0,
        plan,
        baseline_overflow,
    }
}

/// Runs the binary with a wall-clock limit: (exit code, stdout, stderr, wall time); the
/// code is `None` when it was killed.
fn binary(args: &[&str]) -> (Option<i32>, String, String, Duration) {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_pickup"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pickup");
    let read = |mut r: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            String::from_utf8_lossy(&v).into_owned()
        })
    };
    let out = read(Box::new(child.stdout.take().expect("stdout")));
    let err = read(Box::new(child.stderr.take().expect("stderr")));
    let code = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status.code();
        }
        if start.elapsed() > RUN_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let took = start.elapsed();
    (
        code,
        out.join().expect("stdout reader"),
        err.join().expect("stderr reader"),
        took,
    )
}

/// One case through the binary, cross-checked against the library's verdict.
fn binary_case(text: &str, name: &str, dir: &Path, verdict: Verdict, fig: &mut Figures) {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).expect("write case");
    let out = dir.join(format!("{name}-out"));
    let (f, o) = (file.display().to_string(), out.display().to_string());
    let mut problems = Vec::new();
    let (validate, _, verr, took) = binary(&["validate", &f]);
    fig.time(took, &format!("{name}: validate"));
    let (plan, stdout, perr, took) = binary(&["plan", &f, "--json", "--out", &o]);
    fig.time(took, &format!("{name}: plan"));
    for (cmd, code, stderr, want) in [
        ("validate", validate, &verr, verdict.validate),
        ("plan", plan, &perr, verdict.plan),
    ] {
        let Some(code) = code else {
            problems.push(format!("{cmd} killed after {RUN_LIMIT:?}"));
            continue;
        };
        *fig.binary_codes.entry(code).or_default() += 1;
        if !(0..=3).contains(&code) || stderr.contains("panicked") {
            problems.push(format!("{cmd} exit {code}: {stderr}"));
        } else if code != want {
            problems.push(format!(
                "{cmd} exit {code}, the library says {want}: {stderr}"
            ));
        }
    }
    if matches!(plan, Some(0 | 1)) {
        match serde_json::from_str::<Value>(&stdout) {
            Ok(j) => {
                json_problems(&j, "", &mut problems);
                if verdict.baseline_overflow {
                    problems.retain(|p| !BASELINE_OVERFLOW.iter().any(|k| p.contains(k)));
                }
            }
            Err(e) => problems.push(format!("plan --json is not JSON ({e}): {stdout}")),
        }
        match std::fs::read_to_string(out.join("report.json")) {
            Ok(t) if t.trim() == stdout.trim() => {}
            Ok(_) => problems.push("report.json differs from --json".into()),
            Err(e) => problems.push(format!("no report.json: {e}")),
        }
    }
    if plan == Some(0) {
        match std::fs::read_to_string(out.join("trajectory.csv")) {
            Ok(csv) => match recheck::recheck(text, &csv) {
                Ok(p) => problems.extend(p),
                Err(skip) => {
                    *fig.recheck_skipped.entry(skip.label()).or_default() += 1;
                }
            },
            Err(e) => problems.push(format!("no trajectory.csv: {e}")),
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&file);
    for p in problems {
        fig.findings.push(format!("{name} (binary): {p}"));
    }
}

/// Runs `cases` cases (or until `deadline`) from `seed`; returns the figures.
fn fuzz(seed: u64, cases: u64, deadline: Option<Duration>) -> Figures {
    let bases = bases();
    let dir = std::env::temp_dir().join(format!("pickup-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("fuzz dir");
    // The watchdog: the case being run and when it started (ms since `start`).
    let start = Instant::now();
    let current: Arc<Mutex<String>> = Arc::new(Mutex::new(String::new()));
    let since = Arc::new(AtomicU64::new(0));
    {
        let (current, since) = (Arc::clone(&current), Arc::clone(&since));
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_secs(1));
                let began = Duration::from_millis(since.load(Ordering::Relaxed));
                if start.elapsed().saturating_sub(began) > WATCHDOG {
                    let case = current.lock().map(|c| c.clone()).unwrap_or_default();
                    eprintln!("fuzz watchdog: a run exceeded {WATCHDOG:?}:\n{case}");
                    std::process::abort();
                }
            }
        });
    }
    let mut fig = Figures::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for case in 0..cases {
        if deadline.is_some_and(|d| start.elapsed() > d) {
            break;
        }
        let b = mutate::below(&mut rng, bases.len());
        let (text, kinds) = mutate::mutated(&mut rng, &bases[b].1);
        let name = format!("case{case}-{}", bases[b].0);
        if let Ok(mut c) = current.lock() {
            *c = format!("{name} {kinds:?}\n{text}");
        }
        since.store(
            u64::try_from(start.elapsed().as_millis()).unwrap_or(u64::MAX),
            Ordering::Relaxed,
        );
        fig.cases += 1;
        let before = fig.findings.len();
        let t0 = Instant::now();
        let verdict = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut local = Figures {
                cases: fig.cases,
                ..Figures::default()
            };
            let v = library_case(&text, &name, &mut local);
            (v, local)
        }));
        let took = t0.elapsed();
        let verdict = match verdict {
            Ok((v, local)) => {
                merge(&mut fig, local);
                Some(v)
            }
            Err(_) => {
                fig.findings.push(format!("{name}: the library panicked"));
                None
            }
        };
        fig.time(took, &name);
        if took > RUN_LIMIT {
            fig.findings
                .push(format!("{name}: the library took {took:?}"));
        }
        if let Some(v) = verdict
            && case % BINARY_EVERY == 0
        {
            binary_case(&text, &name, &dir, v, &mut fig);
        }
        if let Some(first) = fig.findings.get_mut(before) {
            first.push_str(&format!(
                "\n--- mutations {kinds:?} of {}:\n{text}",
                bases[b].0
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    if let Ok(mut c) = current.lock() {
        c.clear();
    }
    since.store(u64::MAX / 2, Ordering::Relaxed);
    fig
}

fn merge(into: &mut Figures, from: Figures) {
    into.parse_errors += from.parse_errors;
    into.geometry_errors += from.geometry_errors;
    for (k, v) in from.plans {
        *into.plans.entry(k).or_default() += v;
    }
    into.rechecked += from.rechecked;
    for (k, v) in from.recheck_skipped {
        *into.recheck_skipped.entry(k).or_default() += v;
    }
    for (k, v) in from.known_gaps {
        *into.known_gaps.entry(k).or_default() += v;
    }
    into.findings.extend(from.findings);
}

fn summary(fig: &Figures, took: Duration) -> String {
    format!(
        "{} cases in {:.1} s: {} parse errors, {} geometry errors, plans {:?}; binary exit codes {:?}; \
         {} verified plans re-checked, skipped {:?}; known validate gaps {:?}; slowest run {:.2} s ({})",
        fig.cases,
        took.as_secs_f64(),
        fig.parse_errors,
        fig.geometry_errors,
        fig.plans,
        fig.binary_codes,
        fig.rechecked,
        fig.recheck_skipped,
        fig.known_gaps,
        fig.slowest.0.as_secs_f64(),
        fig.slowest.1
    )
}

fn check(fig: &Figures, took: Duration) {
    let text = summary(fig, took);
    eprintln!("{text}");
    assert!(
        fig.findings.is_empty(),
        "{} finding(s); {text}\n\n{}",
        fig.findings.len(),
        fig.findings
            .iter()
            .take(10)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n\n")
    );
}

#[test]
fn fuzz_loader_and_plan_seeded_and_bounded() {
    let start = Instant::now();
    let fig = fuzz(CI_SEED, CI_CASES, None);
    check(&fig, start.elapsed());
    // The mutations reach every outcome: files the loader rejects and plans that verify.
    assert!(fig.parse_errors > 0 && fig.plans.get("verified").copied().unwrap_or(0) > 0);
}

/// Cases the long runs found, kept as files: each runs within [`RUN_LIMIT`] with no
/// finding, and keeps its verdict.
#[test]
fn the_long_runs_findings_stay_fixed() {
    let cases = [
        (
            "seed3-case2409",
            include_str!("regressions/seed3-case2409.toml"),
            // The halvings' budget leaves a doubt a doubt: the self-contact still fails.
            "verification-failed",
        ),
        (
            "seed3-case15102",
            include_str!("regressions/seed3-case15102.toml"),
            // The early stop of failing edges changes no verdict: the joint-space route
            // from the one start configuration clear of the arm itself verifies.
            "verified",
        ),
    ];
    for (name, text, verdict) in cases {
        let mut fig = Figures::default();
        let t0 = Instant::now();
        let _ = library_case(text, name, &mut fig);
        let took = t0.elapsed();
        assert!(fig.findings.is_empty(), "{name}: {:?}", fig.findings);
        assert!(took < RUN_LIMIT, "{name} took {took:?}");
        assert_eq!(fig.plans.get(verdict), Some(&1), "{name}: {:?}", fig.plans);
    }
}

/// The long run: `PICKUP_FUZZ_SECONDS` (default 600) of cases from `PICKUP_FUZZ_SEED`.
#[test]
#[ignore = "long: run with --ignored (docs/RELIABILITY.md)"]
fn fuzz_long_run() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let seconds = env("PICKUP_FUZZ_SECONDS", 600);
    let seed = env("PICKUP_FUZZ_SEED", 1);
    let start = Instant::now();
    let fig = fuzz(seed, u64::MAX, Some(Duration::from_secs(seconds)));
    check(&fig, start.elapsed());
}
