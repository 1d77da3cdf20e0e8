//! `cpm study`: a grid of runs of one problem with keys varied, each run a
//! child `cpm run --set …` process (isolated; its wall time and peak
//! memory are its own), summarised in a CSV and two charts, each as SVG
//! and PNG (error against the first varied key, wall time against error).
//! A child's outcome is read from its typed report, `summary.json`
//! ([`ChildSummary`]), never from its messages; a refusal is found by the
//! same check in this process before any child starts.
//!
//! A study file (e.g. `problems/studies/heat_spacing.toml`):
//! ```toml
//! [study]
//! title = "Particle spacing on the sine decay"
//! problem = "../heat_sine_decay.toml"     # relative to the study file
//! quantity = "heat.max_temperature"       # dotted path into each run's summary.json
//! reference = 298.1204                    # a number (analytic value), or "last" (the last run of the grid)
//! out = "out/studies/heat_spacing"
//! set = ["time.end=0.5"]                  # overrides common to every run
//! [[study.vary]]
//! key = "particles.spacing"
//! values = [1.0e-3, 5.0e-4, 2.5e-4]
//! ```
//! The error of a run is |q − q_ref| / |q_ref − offset| with `offset` (default
//! 0) letting a temperature rise, not the absolute temperature, be the
//! scale. The grid is the Cartesian product of the `vary` lists, the last
//! list varying fastest. `failures = "record"` makes the study a stability
//! map: a run that stops (exit 3) or is refused (exit 2) is a row with its
//! cause in `outcome` (and no error), and the grid goes on; "last" is then
//! the last *completed* run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Deserialize;

use crate::output::chart::{Chart, Series};

/// One varied key.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// Problem key path (as for `--set`).
    pub key: String,
    /// Values (TOML values: numbers, strings, arrays).
    pub values: Vec<toml::Value>,
}

/// The reference of the error.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Reference {
    /// An analytic (or published) value.
    Value(f64),
    /// `"last"`: the last completed run of the grid (the finest, by the
    /// study's order).
    Named(String),
}

/// The `[study]` table.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Title of the charts.
    #[serde(default)]
    pub title: String,
    /// Problem file, relative to the study file.
    pub problem: String,
    /// Dotted path of the compared quantity in summary.json.
    pub quantity: String,
    /// Reference value or "last".
    pub reference: Reference,
    /// Subtracted from the reference in the error's denominator.
    #[serde(default)]
    pub offset: f64,
    /// Output folder (relative to the working directory).
    pub out: String,
    /// Overrides common to every run.
    #[serde(default)]
    pub set: Vec<String>,
    /// The varied keys.
    pub vary: Vec<Vary>,
    /// Runs at once. Default 1: runs then do not compete for the cores,
    /// so their wall times are comparable.
    #[serde(default = "one")]
    pub jobs: usize,
    /// What a failed run does: `"stop"` (the default) ends the study with
    /// its message; `"record"` (a stability map) writes its outcome (the
    /// cause of a stop, or why the input was refused) in the row and goes
    /// on.
    #[serde(default)]
    pub failures: Failures,
}

/// [`Study::failures`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Failures {
    /// A failed run ends the study.
    #[default]
    Stop,
    /// A failed run is a row with its outcome.
    Record,
}

fn one() -> usize {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    study: Study,
}

/// A study failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file is unreadable or invalid.
    #[error("{file}: {message}")]
    Input {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A run of the grid failed.
    #[error("study run {index} ({}) failed: {}", .set.join(" "), .message.trim())]
    Run {
        /// Its index.
        index: usize,
        /// Its overrides.
        set: Vec<String>,
        /// What it printed.
        message: String,
    },
    /// Writing the results failed.
    #[error("{0}")]
    Output(crate::output::OutputError),
}

/// A study given on the command line (`cpm study FILE --vary key=v1,v2
/// …`): FILE is the problem itself, compared by `quantity` against
/// `reference` (a number, or the name of a published value), one job,
/// stopping at the first failure.
pub fn from_command_line(
    file: &Path,
    vary: &[String],
    quantity: String,
    reference: &str,
    out: &Path,
) -> Result<(Study, PathBuf), StudyError> {
    let bad = |m: String| StudyError::Input {
        file: "--vary".into(),
        message: m,
    };
    let mut v = Vec::new();
    for spec in vary {
        let (k, vals) = spec
            .split_once('=')
            .ok_or_else(|| bad(format!("{spec}: expected key.path=v1,v2,...")))?;
        let values = vals.split(',').map(crate::problem::parse_value).collect();
        v.push(Vary {
            key: k.to_string(),
            values,
        });
    }
    let reference = match reference.parse::<f64>() {
        Ok(x) => Reference::Value(x),
        Err(_) => Reference::Named(reference.to_string()),
    };
    Ok((
        Study {
            title: file.display().to_string(),
            problem: file.display().to_string(),
            quantity,
            reference,
            offset: 0.0,
            out: out.display().to_string(),
            set: Vec::new(),
            vary: v,
            jobs: 1,
            failures: Failures::Stop,
        },
        file.to_path_buf(),
    ))
}

/// The study's rows as the table `cpm study` prints: the varied keys,
/// wall time, particles, steps, the quantity, its error, the largest
/// energy excess and the outcome, `|`-separated, one line per run.
pub fn table(study: &Study, rows: &[StudyRow]) -> String {
    let mut t = study
        .vary
        .iter()
        .map(|v| v.key.as_str())
        .collect::<Vec<_>>()
        .join(" | ")
        + " | wall [s] | particles | steps | quantity | error | max energy excess | outcome\n";
    for r in rows {
        t.push_str(&format!(
            "{} | {:.3} | {} | {} | {:.6e} | {:.3e} | {:.2e} | {}\n",
            r.values.join(" | "),
            r.wall_seconds,
            r.particles,
            r.steps,
            r.quantity,
            r.error,
            r.max_energy_excess,
            r.outcome
        ));
    }
    t
}

/// One row of the study.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StudyRow {
    /// The varied values (TOML text), in `vary` order.
    pub values: Vec<String>,
    /// Wall time of the whole child run [s].
    pub wall_seconds: f64,
    /// Peak resident memory of the child [bytes] (0 when unknown).
    pub peak_rss_bytes: u64,
    /// Particles.
    pub particles: u64,
    /// Steps (explicit, or ARKODE's for conduction-only runs).
    pub steps: u64,
    /// The compared quantity.
    pub quantity: f64,
    /// Its error against the reference.
    pub error: f64,
    /// `completed`, `stopped: <cause>` (exit 3, numerical failure) or
    /// `refused: <message>` (exit 2, bad input).
    pub outcome: String,
    /// The run's largest energy excess (summary.json; NaN when absent).
    pub max_energy_excess: f64,
}

/// Reads a study file.
pub fn load(path: &Path) -> Result<(Study, PathBuf), StudyError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| StudyError::Input {
        file: file.clone(),
        message: format!("cannot read: {e}"),
    })?;
    let s: StudyFile = toml::from_str(&text).map_err(|e| StudyError::Input {
        file: file.clone(),
        message: e.message().trim().replace('\n', "; "),
    })?;
    let s = s.study;
    let bad = |m: String| StudyError::Input {
        file: file.clone(),
        message: m,
    };
    if s.vary.is_empty() || s.vary.iter().any(|v| v.values.is_empty()) {
        return Err(bad(
            "study.vary: needs at least one key with at least one value".into(),
        ));
    }
    if let Reference::Named(n) = &s.reference {
        if n != "last" {
            return Err(bad(format!(
                "study.reference: a number or \"last\" (got \"{n}\")"
            )));
        }
    }
    if s.jobs == 0 {
        return Err(bad("study.jobs: must be at least 1 (got 0)".into()));
    }
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    Ok((s.clone(), dir.join(&s.problem)))
}

/// The TOML text of a value as `--set` takes it.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("\"{s}\""),
        other => other.to_string(),
    }
}

/// The grid: every combination, the last key varying fastest.
pub fn grid(vary: &[Vary]) -> Vec<Vec<String>> {
    let mut out: Vec<Vec<String>> = vec![Vec::new()];
    for v in vary {
        let mut next = Vec::new();
        for prefix in &out {
            for x in &v.values {
                let mut p = prefix.clone();
                p.push(value_text(x));
                next.push(p);
            }
        }
        out = next;
    }
    out
}

fn lookup(v: &serde_json::Value, path: &str) -> Option<f64> {
    let mut cur = v;
    for k in path.split('.') {
        // A number indexes an array ("fracture.cracks.0.angle_deg").
        cur = match (cur.as_array(), k.parse::<usize>()) {
            (Some(a), Ok(i)) => a.get(i)?,
            _ => cur.get(k)?,
        };
    }
    cur.as_f64()
}

/// What a child run reports in its `summary.json` (written by
/// `run::write_summary`, which adds `status` and, on a failure, `error` to
/// the run's report): the fields the study reads. The whole document is
/// kept beside it for the compared quantity, a dotted path the study file
/// names.
#[derive(Debug, Clone, Deserialize)]
pub struct ChildSummary {
    /// How the run ended.
    pub status: ChildStatus,
    /// The cause of a failure (`status = "failed"`).
    #[serde(default)]
    pub error: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Scene information (the particle count).
    pub scene: ChildScene,
    /// The largest energy excess (serde_json writes a NaN as null).
    pub max_energy_excess: Option<f64>,
}

/// [`ChildSummary::status`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChildStatus {
    /// The run reached its end time.
    Completed,
    /// The run stopped on a numerical failure; the summary describes the
    /// last good state.
    Failed,
}

/// [`ChildSummary::scene`].
#[derive(Debug, Clone, Deserialize)]
pub struct ChildScene {
    /// Particles.
    pub particles: u64,
}

/// The child's `timing.json` (the machine-dependent half of its report).
#[derive(Debug, Clone, Default, Deserialize)]
struct ChildTiming {
    /// Peak resident memory [bytes].
    #[serde(default)]
    peak_rss_bytes: u64,
}

/// Reads `dir/summary.json` as a [`ChildSummary`] (and the whole
/// document); the message names the file and what is wrong with it.
pub fn read_child_summary(dir: &Path) -> Result<(ChildSummary, serde_json::Value), String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("{}: missing (the run wrote no summary)", path.display())
        } else {
            format!("{}: cannot read: {e}", path.display())
        }
    })?;
    let bad = |e: serde_json::Error| format!("{}: not a run summary: {e}", path.display());
    let value: serde_json::Value = serde_json::from_str(&text).map_err(bad)?;
    let summary = ChildSummary::deserialize(&value).map_err(bad)?;
    Ok((summary, value))
}

/// Reads `dir/timing.json`; a missing or unreadable one gives zeros (peak
/// memory then "unknown", as the CSV documents).
fn read_child_timing(dir: &Path) -> ChildTiming {
    std::fs::read_to_string(dir.join("timing.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// How one grid point ended: wall time of the child, its summary (None
/// when it was refused), its timing and the outcome text.
struct Ended {
    wall: f64,
    summary: Option<(ChildSummary, serde_json::Value)>,
    timing: ChildTiming,
    outcome: String,
}

/// Runs grid point `k` (overrides `sets`) as a child `cpm run` into `dir`.
///
/// The outcome comes from typed reports, never from the child's messages:
/// the overrides are first checked in this process with the child's own
/// check ([`crate::scene::check_prepared`]; a refusal is then the typed
/// error, and no child is started), and a child that ran is read through
/// its `summary.json` ([`ChildSummary`]: `completed`, or `failed` with the
/// cause). The child's standard error goes to `dir/stderr.txt`, which the
/// messages point to when a child ends without a summary.
fn run_point(
    study: &Study,
    problem: &Path,
    exe: &Path,
    k: usize,
    sets: &[String],
    dir: &Path,
) -> Result<Ended, StudyError> {
    let fail = |message: String| StudyError::Run {
        index: k,
        set: sets.to_vec(),
        message,
    };
    let record = study.failures == Failures::Record;
    if let Err(e) = crate::scene::check_prepared(problem, sets) {
        let cause = e.to_string().trim().replace('\n', "; ");
        if record {
            return Ok(Ended {
                wall: 0.0,
                summary: None,
                timing: ChildTiming::default(),
                outcome: format!("refused: {cause}"),
            });
        }
        return Err(fail(cause));
    }
    // The folder may hold an older run's report, which must not be taken
    // for this child's.
    std::fs::create_dir_all(dir).map_err(|e| {
        StudyError::Output(crate::output::OutputError::io(
            dir,
            "create the run folder",
            e,
        ))
    })?;
    for name in ["summary.json", "timing.json"] {
        match std::fs::remove_file(dir.join(name)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(StudyError::Output(crate::output::OutputError::io(
                    dir.join(name),
                    "remove the previous run's report",
                    e,
                )))
            }
            _ => {}
        }
    }
    let log = dir.join("stderr.txt");
    let stderr = std::fs::File::create(&log)
        .map_err(|e| StudyError::Output(crate::output::OutputError::io(&log, "create", e)))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("run")
        .arg(problem)
        .arg("--out")
        .arg(dir)
        .arg("--force")
        .arg("--quiet")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(stderr);
    for x in sets {
        cmd.arg("--set").arg(x);
    }
    let t0 = std::time::Instant::now();
    let status = cmd
        .status()
        .map_err(|e| fail(format!("cannot start {}: {e}", exe.display())))?;
    let wall = t0.elapsed().as_secs_f64();
    let see = format!("its messages are in {}", log.display());
    let ended = |summary, outcome| Ended {
        wall,
        summary,
        timing: read_child_timing(dir),
        outcome,
    };
    match status.code() {
        Some(0) => {
            let (summary, value) = read_child_summary(dir).map_err(fail)?;
            if summary.status != ChildStatus::Completed {
                return Err(fail(format!(
                    "{}: the run exited 0 but its summary says \"failed\"",
                    dir.join("summary.json").display()
                )));
            }
            Ok(ended(Some((summary, value)), "completed".into()))
        }
        // A numerical failure: the summary says "failed" with the cause and
        // describes the last good state.
        Some(3) => match read_child_summary(dir) {
            Ok((summary, value)) => {
                let cause = match (&summary.status, &summary.error) {
                    (ChildStatus::Failed, Some(c)) => c.clone(),
                    _ => {
                        return Err(fail(format!(
                            "{}: the run stopped (exit 3) but its summary gives no failure",
                            dir.join("summary.json").display()
                        )))
                    }
                };
                if record {
                    Ok(ended(Some((summary, value)), format!("stopped: {cause}")))
                } else {
                    Err(fail(cause))
                }
            }
            // A quasi-static (Newton) failure stops before any summary.
            Err(m) if record => Ok(ended(None, format!("stopped: {m}; {see}"))),
            Err(m) => Err(fail(format!("stopped (exit 3): {m}; {see}"))),
        },
        // Refused after the check here passed (e.g. the folder is locked
        // by another run).
        Some(2) if record => Ok(ended(None, format!("refused (exit 2); {see}"))),
        _ => Err(fail(format!("the run ended with {status}; {see}"))),
    }
}

/// Runs the study with the `cpm` executable `exe`; `jobs` overrides the file's.
pub fn run(
    study: &Study,
    problem: &Path,
    exe: &Path,
    jobs: Option<usize>,
    verbose: bool,
) -> Result<Vec<StudyRow>, StudyError> {
    let out = PathBuf::from(&study.out);
    std::fs::create_dir_all(&out).map_err(|e| {
        StudyError::Output(crate::output::OutputError::io(
            &out,
            "create the study folder",
            e,
        ))
    })?;
    let points = grid(&study.vary);
    let jobs = jobs.unwrap_or(study.jobs).max(1);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Ended, StudyError>>>> =
        Mutex::new((0..points.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= points.len() {
                    break;
                }
                let dir = out.join(format!("run_{k:03}"));
                let mut sets: Vec<String> = study.set.clone();
                for (v, x) in study.vary.iter().zip(&points[k]) {
                    sets.push(format!("{}={x}", v.key));
                }
                if verbose {
                    eprintln!("cpm study: run {k}: {}", sets.join(" "));
                }
                let outcome = run_point(study, problem, exe, k, &sets, &dir);
                if let Ok(mut r) = results.lock() {
                    r[k] = Some(outcome);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_default();
    let mut rows = Vec::new();
    for (k, r) in results.into_iter().enumerate() {
        let ended = r.unwrap_or_else(|| {
            Err(StudyError::Run {
                index: k,
                set: Vec::new(),
                message: "not run".into(),
            })
        })?;
        let completed = ended.outcome == "completed";
        let q = ended
            .summary
            .as_ref()
            .and_then(|(_, v)| lookup(v, &study.quantity));
        let q = match q {
            Some(q) => q,
            None if !completed => f64::NAN,
            None => {
                return Err(StudyError::Run {
                    index: k,
                    set: points[k].clone(),
                    message: format!(
                        "{}: no number at `{}`",
                        out.join(format!("run_{k:03}"))
                            .join("summary.json")
                            .display(),
                        study.quantity
                    ),
                })
            }
        };
        let summary = ended.summary.as_ref().map(|(s, _)| s);
        rows.push(StudyRow {
            values: points[k].clone(),
            wall_seconds: ended.wall,
            peak_rss_bytes: ended.timing.peak_rss_bytes,
            particles: summary.map_or(0, |s| s.scene.particles),
            steps: summary.map_or(0, |s| s.steps),
            quantity: q,
            error: f64::NAN,
            outcome: ended.outcome,
            max_energy_excess: summary
                .and_then(|s| s.max_energy_excess)
                .unwrap_or(f64::NAN),
        });
    }
    // "last": the last completed run (a map's last run may have stopped).
    let reference = match study.reference {
        Reference::Value(v) => v,
        Reference::Named(_) => rows
            .iter()
            .rev()
            .find(|r| r.outcome == "completed")
            .map_or(f64::NAN, |r| r.quantity),
    };
    let scale = (reference - study.offset).abs();
    // Only a completed run has an error: a stopped run's quantity (kept in
    // the row) describes its last good state, not the end.
    for r in rows.iter_mut() {
        r.error = if r.outcome == "completed" {
            (r.quantity - reference).abs() / scale
        } else {
            f64::NAN
        };
    }
    write_results(study, &out, &rows)?;
    Ok(rows)
}

fn write_results(study: &Study, out: &Path, rows: &[StudyRow]) -> Result<(), StudyError> {
    let mut csv = String::new();
    for v in &study.vary {
        csv.push_str(&v.key);
        csv.push(',');
    }
    csv.push_str(
        "wall_seconds,peak_rss_mb,particles,steps,particle_steps_per_second,quantity,error,max_energy_excess,outcome\n",
    );
    for r in rows {
        for v in &r.values {
            csv.push_str(&format!("\"{}\",", v.replace('"', "")));
        }
        csv.push_str(&format!(
            "{:.4},{:.1},{},{},{:.4e},{:.10e},{:.4e},{:.3e},\"{}\"\n",
            r.wall_seconds,
            r.peak_rss_bytes as f64 / 1048576.0,
            r.particles,
            r.steps,
            (r.particles * r.steps) as f64 / r.wall_seconds.max(1e-9),
            r.quantity,
            r.error,
            r.max_energy_excess,
            r.outcome.replace('"', "'")
        ));
    }
    crate::output::atomic_write(&out.join("study.csv"), csv.as_bytes())
        .map_err(StudyError::Output)?;
    // Charts: error against the first varied key (one series per
    // combination of the others), and wall time against error.
    let first = &study.vary[0];
    let numeric = |s: &str| s.trim_matches('"').parse::<f64>().ok();
    /// (label, (x, error) points, (error, wall) points) of one series.
    type Curves = (String, Vec<(f64, f64)>, Vec<(f64, f64)>);
    let mut by_rest: Vec<Curves> = Vec::new();
    // A key whose values are not all numbers (`heat.mode`) is plotted
    // against the index of its value, each tick named by the value.
    let names: Vec<String> = first.values.iter().map(value_text).collect();
    let all_numeric = rows.iter().all(|r| numeric(&r.values[0]).is_some());
    for r in rows {
        let x = match numeric(&r.values[0]) {
            Some(x) if all_numeric => x,
            _ => names.iter().position(|n| *n == r.values[0]).unwrap_or(0) as f64,
        };
        let rest = assignments(&study.vary[1..], &r.values[1..]);
        let label = if rest.is_empty() {
            study.quantity.clone()
        } else {
            rest
        };
        match by_rest.iter_mut().find(|e| e.0 == label) {
            Some(e) => {
                e.1.push((x, r.error));
                e.2.push((r.error, r.wall_seconds));
            }
            None => by_rest.push((label, vec![(x, r.error)], vec![(r.error, r.wall_seconds)])),
        }
    }
    let log_x = rows
        .iter()
        .all(|r| numeric(&r.values[0]).is_some_and(|x| x > 0.0));
    let x_names = if all_numeric { Vec::new() } else { names };
    let err_chart = Chart {
        title: study.title.clone(),
        x_label: first.key.clone(),
        y_label: format!("error of {}", study.quantity),
        log_x,
        log_y: true,
        series: by_rest
            .iter()
            .map(|(l, e, _)| Series {
                label: l.clone(),
                points: e.clone(),
            })
            .collect(),
        lines: Vec::new(),
        x_span: None,
        x_names,
    };
    let cost_chart = Chart {
        title: format!("{}: cost against error", study.title),
        x_label: format!("error of {}", study.quantity),
        y_label: "wall time [s]".into(),
        log_x: true,
        log_y: true,
        series: by_rest
            .iter()
            .map(|(l, _, c)| Series {
                label: l.clone(),
                points: c.clone(),
            })
            .collect(),
        lines: Vec::new(),
        x_span: None,
        x_names: Vec::new(),
    };
    err_chart
        .write(&out.join("error"))
        .map_err(StudyError::Output)?;
    cost_chart
        .write(&out.join("cost"))
        .map_err(StudyError::Output)?;
    crack_speed_chart(study, out, rows)
}

/// A run's varied values as `key=value` pairs separated by spaces (the
/// charts' series labels).
fn assignments(vary: &[Vary], values: &[String]) -> String {
    vary.iter()
        .zip(values)
        .map(|(v, x)| format!("{}={x}", v.key))
        .collect::<Vec<_>>()
        .join(" ")
}

/// crack_speed.svg/.png of a study whose runs grew cracks: the tip speed
/// against time of every crack of every run (its cracks.csv), one series
/// per run and crack, labelled by the run's varied values (the analogue
/// of the source paper's Fig. 4 when the study varies the model). Not
/// written when no run has a crack speed.
fn crack_speed_chart(study: &Study, out: &Path, rows: &[StudyRow]) -> Result<(), StudyError> {
    let mut series = Vec::new();
    let mut t_end: f64 = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let Ok(text) = std::fs::read_to_string(out.join(format!("run_{k:03}")).join("cracks.csv"))
        else {
            continue;
        };
        let label = assignments(&study.vary, &r.values);
        // time,crack,tip_x,tip_y,length,speed
        let mut by_crack: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let (Some(t), Some(c), Some(v)) = (
                f.first().and_then(|x| x.parse::<f64>().ok()),
                f.get(1),
                f.get(5).and_then(|x| x.parse::<f64>().ok()),
            ) else {
                continue;
            };
            t_end = t_end.max(t * 1e6);
            if !v.is_finite() {
                continue;
            }
            match by_crack.iter_mut().find(|e| e.0 == *c) {
                Some(e) => e.1.push((t * 1e6, v)),
                None => by_crack.push((c.to_string(), vec![(t * 1e6, v)])),
            }
        }
        let several = by_crack.len() > 1;
        for (c, points) in by_crack {
            series.push(Series {
                label: if several {
                    format!("{label} crack {c}")
                } else {
                    label.clone()
                },
                points,
            });
        }
    }
    if series.is_empty() {
        return Ok(());
    }
    Chart {
        title: format!("{}: crack tip speed", study.title),
        x_label: "time [µs]".into(),
        y_label: "tip speed [m/s]".into(),
        log_x: false,
        log_y: false,
        series,
        lines: Vec::new(),
        x_span: Some((0.0, t_end)),
        x_names: Vec::new(),
    }
    .write(&out.join("crack_speed"))
    .map_err(StudyError::Output)
}

/// Peak resident memory of this process [bytes] (Linux `VmHWM`; 0 elsewhere).
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_the_product_with_the_last_key_fastest() {
        let v = |k: &str, xs: &[i64]| Vary {
            key: k.into(),
            values: xs.iter().map(|&x| toml::Value::Integer(x)).collect(),
        };
        let g = grid(&[v("a", &[1, 2]), v("b", &[3, 4, 5])]);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], vec!["1", "3"]);
        assert_eq!(g[1], vec!["1", "4"]);
        assert_eq!(g[5], vec!["2", "5"]);
    }
}
