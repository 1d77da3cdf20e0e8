//! Regression suite: every shipped problem at a coarse spacing against its
//! stored reference scalars (tests/regression/gold/NAME.json), field by
//! field, with the per-field tolerances of tests/regression/tolerances.toml
//! (each with its reason). The cases are listed in
//! tests/regression/cases.toml; every problem file in problems/ must have
//! one.
//!
//! This is a tripwire, not a verification: the gold values are what cpm
//! computed when they were refreshed, checked then against the
//! verification tests and docs/validation.md. When a change is meant to
//! alter results, refresh them with
//!
//! ```text
//! CPM_REGRESSION_BLESS=1 cargo test --release --test regression
//! ```
//!
//! and review `git diff tests/regression/gold` before committing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use serde_json::Value;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    problem: String,
    #[serde(default)]
    set: Vec<String>,
    /// `run` (default) or `material`.
    #[serde(default)]
    command: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Tolerances {
    rule: Vec<Rule>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Rule {
    path: String,
    kind: Kind,
    #[serde(default)]
    value: f64,
    #[serde(default)]
    floor: f64,
    reason: String,
}

#[derive(Deserialize, Debug, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Exact,
    Rel,
    Abs,
    Ignore,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn cases() -> Vec<Case> {
    let path = root().join("tests/regression/cases.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let c: Cases = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    c.case
}

fn tolerances() -> Vec<Rule> {
    let path = root().join("tests/regression/tolerances.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let t: Tolerances = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    for r in &t.rule {
        assert!(!r.reason.trim().is_empty(), "rule {} has no reason", r.path);
        if matches!(r.kind, Kind::Rel | Kind::Abs) {
            assert!(
                r.value > 0.0,
                "rule {}: a {:?} tolerance needs value > 0",
                r.path,
                r.kind
            );
        }
    }
    t.rule
}

/// `*` matches any run of characters (including none); everything else
/// literally.
fn glob(pattern: &str, s: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == s;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !s.starts_with(first) || s.len() < first.len() + last.len() || !s.ends_with(last) {
        return false;
    }
    let mut rest = &s[first.len()..s.len() - last.len()];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(i) => rest = &rest[i + p.len()..],
            None => return false,
        }
    }
    true
}

/// Flattens a JSON document to `a.b[2].c` → leaf.
fn flatten(v: &Value, prefix: &str, out: &mut BTreeMap<String, Value>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(x, &p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(x, &format!("{prefix}[{i}]"), out);
            }
        }
        leaf => {
            out.insert(prefix.to_string(), leaf.clone());
        }
    }
}

/// The last row of a CSV with a header, as `final.COLUMN` → number, plus
/// the row count.
fn csv_scalars(path: &Path) -> BTreeMap<String, Value> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<&str> = lines.filter(|l| !l.trim().is_empty()).collect();
    let mut out = BTreeMap::new();
    out.insert("rows".to_string(), Value::from(rows.len()));
    let last: Vec<f64> = rows
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    for (h, x) in header.iter().zip(last) {
        out.insert(format!("final.{h}"), Value::from(x));
    }
    out
}

/// Runs a case with the `cpm` binary and returns its flattened scalars.
fn run_case(case: &Case) -> BTreeMap<String, Value> {
    let dir = std::env::temp_dir().join(format!(
        "cpm-regression-{}-{}",
        case.name,
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let material = case.command.as_deref() == Some("material");
    let out = if material {
        dir.join("path.csv")
    } else {
        dir.join("out")
    };
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cpm"));
    cmd.arg(if material { "material" } else { "run" })
        .arg(root().join(&case.problem))
        .arg("--out")
        .arg(&out);
    if !material {
        cmd.arg("--quiet");
    }
    for s in &case.set {
        cmd.arg("--set").arg(s);
    }
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "{}: cpm exited {:?}\n{}",
        case.name,
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    let scalars = if material {
        csv_scalars(&out)
    } else {
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        let mut m = BTreeMap::new();
        flatten(&v, "", &mut m);
        m
    };
    let _ = std::fs::remove_dir_all(&dir);
    scalars
}

/// Compares one field; `Err` with the reason when it is out of tolerance.
fn compare(rule: &Rule, gold: &Value, new: &Value) -> Result<(), String> {
    match rule.kind {
        Kind::Ignore => Ok(()),
        Kind::Exact => {
            if gold == new {
                Ok(())
            } else {
                Err(format!("{gold} -> {new} (exact: {})", rule.reason))
            }
        }
        Kind::Rel | Kind::Abs => match (gold.as_f64(), new.as_f64()) {
            (Some(g), Some(n)) => {
                let bound = if rule.kind == Kind::Rel {
                    rule.value * g.abs().max(rule.floor)
                } else {
                    rule.value
                };
                if (n - g).abs() <= bound {
                    Ok(())
                } else {
                    Err(format!(
                        "{g:e} -> {n:e} (off by {:.3e}, allowed {bound:.3e}: {:?} {:e}, {})",
                        (n - g).abs(),
                        rule.kind,
                        rule.value,
                        rule.reason
                    ))
                }
            }
            // Non-numbers (null, strings, booleans) under a numeric rule
            // must agree exactly.
            _ if gold == new => Ok(()),
            _ => Err(format!("{gold} -> {new} (not numbers: must agree)")),
        },
    }
}

fn check_case(name: &str) {
    let case = cases()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no case {name} in tests/regression/cases.toml"));
    let rules = tolerances();
    let new = run_case(&case);
    let gold_path = root().join(format!("tests/regression/gold/{name}.json"));
    if std::env::var_os("CPM_REGRESSION_BLESS").is_some() {
        let v = Value::Object(new.into_iter().collect());
        let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
        std::fs::write(&gold_path, text).unwrap();
        eprintln!("{name}: wrote {}", gold_path.display());
        return;
    }
    let gold_text = std::fs::read_to_string(&gold_path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (make it with CPM_REGRESSION_BLESS=1 cargo test --release --test regression)",
            gold_path.display()
        )
    });
    let gold: BTreeMap<String, Value> = serde_json::from_str(&gold_text).unwrap();
    let mut failures = Vec::new();
    let mut compared = 0;
    for (path, g) in &gold {
        let rule = rules
            .iter()
            .find(|r| glob(&r.path, path))
            .unwrap_or_else(|| panic!("no tolerance rule matches {path}"));
        if rule.kind == Kind::Ignore {
            continue;
        }
        match new.get(path) {
            None => failures.push(format!("  {path}: in the gold file, missing from the run")),
            Some(n) => {
                compared += 1;
                if let Err(e) = compare(rule, g, n) {
                    failures.push(format!("  {path}: {e}"));
                }
            }
        }
    }
    for path in new.keys() {
        if !gold.contains_key(path) {
            failures.push(format!("  {path}: new field, not in the gold file"));
        }
    }
    // A case must compare something beyond its status and step count.
    assert!(compared >= 5, "{name}: only {compared} fields compared");
    assert!(
        failures.is_empty(),
        "{name}: {} of {} fields differ from {} (if the change is meant, refresh with \
         CPM_REGRESSION_BLESS=1 cargo test --release --test regression and review the diff):\n{}",
        failures.len(),
        gold.len(),
        gold_path.display(),
        failures.join("\n")
    );
}

macro_rules! regression {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                check_case(stringify!($name));
            }
        )*
        /// The cases above are exactly those of cases.toml.
        const NAMES: &[&str] = &[$(stringify!($name)),*];
    };
}

regression!(
    kalthoff_winkler,
    kalthoff_winkler_elastic,
    kalthoff_winkler_full,
    kalthoff_winkler_full_50,
    kalthoff_winkler_high,
    kalthoff_winkler_impactor,
    kalthoff_winkler_full_projectile,
    zhou_single_notch,
    elastic_wave_strip,
    heat_sine_decay,
    jc_block_pull,
    plate_pull,
    preload_then_impact,
    shear_layer_adiabatic,
    shear_layer_diffusive,
    thick_cylinder_plastic,
    jc_uniaxial,
);

/// Every shipped problem file (all of problems/*.toml but the material
/// library) has a case, and every case a test above: a new scene cannot
/// land without its regression reference.
#[test]
fn every_shipped_problem_has_a_regression_case() {
    let cases = cases();
    let mut names: Vec<&str> = cases.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    let mut tests: Vec<&str> = NAMES.to_vec();
    tests.sort_unstable();
    assert_eq!(names, tests, "cases.toml and the regression! list differ");
    for entry in std::fs::read_dir(root().join("problems")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let file = format!("problems/{}", p.file_name().unwrap().to_string_lossy());
        if file == "problems/materials.toml" {
            continue;
        }
        assert!(
            cases.iter().any(|c| c.problem == file),
            "{file} has no case in tests/regression/cases.toml"
        );
    }
}

/// The comparison itself: a tolerance rule fails a value just outside it
/// and passes one just inside (a tripwire that cannot trip is a defect).
#[test]
fn tolerance_rules_trip() {
    let rules = tolerances();
    let rule = |p: &str| rules.iter().find(|r| glob(&r.path, p)).unwrap();
    let energy = rule("kinetic");
    assert_eq!(energy.kind, Kind::Rel);
    let g = Value::from(100.0);
    assert!(compare(energy, &g, &Value::from(100.0 * (1.0 + 0.5 * energy.value))).is_ok());
    assert!(compare(energy, &g, &Value::from(100.0 * (1.0 + 2.0 * energy.value))).is_err());
    let count = rule("fracture.cracks[0].mode_I_particles");
    assert_eq!(count.kind, Kind::Exact);
    assert!(compare(count, &Value::from(41), &Value::from(42)).is_err());
    assert_eq!(rule("scene.memory_bytes").kind, Kind::Ignore);
    assert!(compare(energy, &Value::Null, &Value::from(1.0)).is_err());
    assert!(glob("heat.arkode.*", "heat.arkode.steps"));
    assert!(glob(
        "*initiation_mode",
        "fracture.cracks[3].initiation_mode"
    ));
    assert!(!glob("scene.*_rows", "scene.rows_x"));
}
