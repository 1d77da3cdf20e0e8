//! The command line as a user meets it: `check` on good and broken files,
//! `info`, and `run` whose output VTK's own reader (Python `vtk`) reads back.

use std::path::{Path, PathBuf};
use std::process::Command;

fn cpm(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_cpm"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cpm-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn check_accepts_the_shipped_problems() {
    for f in [
        "problems/kalthoff_winkler_elastic.toml",
        "problems/elastic_wave_strip.toml",
        "problems/kalthoff_winkler.toml",
        "problems/kalthoff_winkler_high.toml",
        "problems/kalthoff_winkler_impactor.toml",
        "problems/zhou_single_notch.toml",
    ] {
        let (code, out, err) = cpm(&["check", root().join(f).to_str().unwrap()]);
        assert_eq!(code, Some(0), "{f}: {err}");
        assert!(out.contains(": ok"), "{out}");
    }
}

/// Every broken file of the corpus: nonzero exit (2), its expected message,
/// the file name in the message, and no panic.
#[test]
fn check_rejects_every_broken_file_with_its_message() {
    let dir = root().join("tests/bad_problems");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read(&path).unwrap();
        let expects: Vec<String> = String::from_utf8_lossy(&text)
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: ").map(|s| s.trim().to_string()))
            .collect();
        let (code, _, err) = cpm(&["check", path.to_str().unwrap()]);
        assert_eq!(code, Some(2), "{}: {err}", path.display());
        assert!(!err.contains("panicked"), "{}: {err}", path.display());
        assert!(
            err.contains(path.file_name().unwrap().to_str().unwrap()),
            "{}: {err}",
            path.display()
        );
        for e in &expects {
            assert!(
                err.contains(e.as_str()),
                "{}: expected `{e}` in\n{err}",
                path.display()
            );
        }
        n += 1;
    }
    assert!(n >= 20, "only {n} broken files");
}

#[test]
fn missing_file_is_a_clear_error() {
    let (code, _, err) = cpm(&["check", "no/such/file.toml"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("no/such/file.toml") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn info_reports_what_the_scene_computes() {
    let (code, out, err) = cpm(&[
        "info",
        root()
            .join("problems/kalthoff_winkler_elastic.toml")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    for key in [
        "particles:",
        "neighbours/particle:",
        "stable step:",
        "steps:",
        "memory:",
        "heat: off",
        "fracture: off",
        "row-sum lumped",
    ] {
        assert!(out.contains(key), "missing `{key}` in\n{out}");
    }
}

/// A Gauss point beside the notch-cap corner of the 50 m/s Kalthoff scene
/// at 0.7 mm with particle seed 13 saw two particles (docs/validation.md,
/// "Seed 13 at 0.7 mm"): the visibility criterion hid the others behind a
/// 2 µm dip of the polygonised cap's corner, and the build stopped with
/// exit 2. The grazing fallback (src/discretization/mls.rs, `shape_row`)
/// now evaluates that point again with segments allowed to clip a corner
/// by 1% of the arc resolution: the scene builds. (Before the fallback
/// this test failed with "MLS moment matrix singular at (4.987241e-2,
/// 2.514792e-2) with 2 particles in the support".)
#[test]
fn seed_13_beside_the_notch_cap_corner_builds() {
    let (code, out, err) = cpm(&[
        "info",
        root()
            .join("problems/kalthoff_winkler_high.toml")
            .to_str()
            .unwrap(),
        "--set",
        "particles.spacing=0.7e-3",
        "--set",
        "particles.seed=13",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("visibility criterion"), "{out}");
}

/// `fracture.averaging_radius` below two spacings is warned about by
/// `check` (exit 0): at 2 mm the full Kalthoff model's R = 2 mm holds a
/// handful of particles and 2 of 5 seeds crack in mode I at 50 m/s
/// (docs/validation.md); at its shipped 1 mm (R = 2h) no warning.
#[test]
fn check_warns_when_the_averaging_radius_is_under_resolved() {
    let file = root().join("problems/kalthoff_winkler_full.toml");
    let file = file.to_str().unwrap();
    let (code, _, err) = cpm(&["check", file, "--set", "particles.spacing=2e-3"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning: ")
            && err.contains("fracture.averaging_radius = 2e-3 is below two spacings")
            && err.contains("refine the spacing to at most 1e-3"),
        "{err}"
    );
    let (code, _, err) = cpm(&["check", file]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("averaging_radius"), "{err}");
}

/// The file of the last entry of a .pvd collection.
fn last_snapshot(pvd: &str) -> String {
    pvd.rsplit("file=\"")
        .next()
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .to_string()
}

fn read_vtk(args: &[&str]) -> serde_json::Value {
    let script = root().join("tests/read_vtu.py");
    let o = Command::new("python3")
        .arg(&script)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("python3: {e}; install it and `pip install vtk`"));
    let err = String::from_utf8_lossy(&o.stderr);
    match o.status.code() {
        Some(0) => {}
        Some(2) => panic!("python3 has no vtk module: `pip install vtk`\n{err}"),
        _ => panic!("VTK could not read {args:?}: {err}"),
    }
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A run's output read back by VTK's own XML reader: point count, field
/// names and components, and one value (the displacement of a constrained
/// particle of the impacted edge equals ∫ v dt of its prescribed velocity).
#[test]
fn run_output_is_read_by_vtk() {
    let dir = scratch("vtk");
    let text = std::fs::read_to_string(root().join("problems/elastic_wave_strip.toml"))
        .unwrap()
        .replace("end = 30.0e-6", "end = 4.0e-6");
    let file = dir.join("strip.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, _, err) = cpm(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
    // Refuses to overwrite without --force.
    let (code2, _, err2) = cpm(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code2, Some(2), "{err2}");
    assert!(err2.contains("--force"), "{err2}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    let n = summary["scene"]["particles"].as_u64().unwrap();
    let pvd = out.join("particles.pvd");
    let pvd_text = std::fs::read_to_string(&pvd).unwrap();
    let last = last_snapshot(&pvd_text);
    let vtu = out.join(&last);
    let json = read_vtk(&[
        vtu.to_str().unwrap(),
        "--points",
        &n.to_string(),
        "--fields",
        "displacement,velocity,stress,strain",
        "--pvd",
        pvd.to_str().unwrap(),
    ]);
    assert_eq!(json["points"].as_u64(), Some(n));
    assert_eq!(
        json["point_arrays"]["displacement"]["components"].as_u64(),
        Some(3)
    );
    assert_eq!(
        json["point_arrays"]["stress"]["components"].as_u64(),
        Some(9)
    );
    assert!(json["pvd"].as_array().unwrap().len() >= 3);
    // The first particle is the corner (0, 0) on the pulsed edge: the
    // constraint acts on its velocity, so its x-displacement is
    // ∫₀ᵗ V sin²(πs/T) ds = V (t/2 − T sin(2πt/T)/(4π)).
    let t_end = summary["time"].as_f64().unwrap();
    let (v, tp) = (0.1, 8.0e-6);
    let ux = json["point_arrays"]["displacement"]["first"][0]
        .as_f64()
        .unwrap();
    let exact = v
        * (t_end / 2.0
            - tp * (2.0 * std::f64::consts::PI * t_end / tp).sin() / (4.0 * std::f64::consts::PI));
    // Relative 1e-3: the midpoint sum of the pulse over ~40 steps integrates
    // sin² with an O(Δt²) error of about 1e-4.
    assert!(
        (ux - exact).abs() < 1e-3 * exact,
        "u_x = {ux:e}, exact {exact:e}"
    );
    let _ = std::fs::remove_dir_all(Path::new(&dir));
}

/// A conduction run through the CLI: exit 0, ARKODE's counters in the
/// summary and the log, the temperature field read back by VTK's own reader
/// and equal to the exact decaying mode within the scheme's error.
#[test]
fn heat_run_writes_temperature_and_arkode_statistics() {
    let dir = scratch("heat");
    let out = dir.join("out");
    let (code, _, err) = cpm(&[
        "run",
        root()
            .join("problems/heat_sine_decay.toml")
            .to_str()
            .unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("ARKODE"),
        "the log names ARKODE's counters: {err}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    let ark = &summary["heat"]["arkode"];
    for key in [
        "steps",
        "attempts",
        "rhs_explicit",
        "rhs_implicit",
        "linear_solves",
        "mass_solves",
    ] {
        assert!(ark[key].as_u64().unwrap() > 0, "{key}: {ark}");
    }
    let n = summary["scene"]["particles"].as_u64().unwrap();
    let pvd = out.join("particles.pvd");
    let last = last_snapshot(&std::fs::read_to_string(&pvd).unwrap());
    let json = read_vtk(&[
        out.join(&last).to_str().unwrap(),
        "--points",
        &n.to_string(),
        "--fields",
        "temperature",
        "--pvd",
        pvd.to_str().unwrap(),
    ]);
    assert_eq!(
        json["point_arrays"]["temperature"]["components"].as_u64(),
        Some(1)
    );
    assert_eq!(json["pvd"].as_array().unwrap().len(), 11);
    // heat.csv: the maximum temperature at t = 1 s against the exact mode
    // amplitude 10 K · exp(−α π² t / L²) (α = 25.5 / (8000 · 450)); the
    // particles nearest x = L/2 sit at the crest, the spatial error is 3e-5.
    let csv = std::fs::read_to_string(out.join("heat.csv")).unwrap();
    let last_row: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let alpha = 25.5 / (8000.0 * 450.0);
    let exact = 293.15 + 10.0 * (-alpha * (std::f64::consts::PI / 0.01).powi(2)).exp();
    assert!(
        (last_row[3] - exact).abs() < 1e-3 * 10.0,
        "max temperature {} against {exact}",
        last_row[3]
    );
}

/// `--set key.path=value` overrides a problem key and is checked exactly
/// like the file: a good override changes the scene, a bad one is reported
/// with its key path and value (exit 2), an impossible path says why.
#[test]
fn set_overrides_are_type_checked_like_the_file() {
    let file = root().join("problems/elastic_wave_strip.toml");
    let f = file.to_str().unwrap();
    // A good override: the step follows the safety factor.
    let (code, out, err) = cpm(&["info", f, "--json", "--set", "time.safety=0.4"]);
    assert_eq!(code, Some(0), "{err}");
    let info: serde_json::Value = serde_json::from_str(&out).unwrap();
    let ratio = info["dt"].as_f64().unwrap() / info["dt_critical"].as_f64().unwrap();
    assert!((ratio - 0.4).abs() < 1e-12, "dt / dt_critical = {ratio}");
    // Impossible value: the same message as in a file.
    let (code, _, err) = cpm(&["check", f, "--set", "time.safety=-1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("time.safety") && err.contains("-1"), "{err}");
    // Wrong type, unknown key, index out of range, no '='.
    for (spec, expect) in [
        ("time.safety=\"fast\"", "time.safety"),
        ("time.sefety=0.5", "unknown key `sefety`"),
        ("boundary[7].velocity=[1.0, 0.0]", "index 7 is out of range"),
        ("time.safety", "expected key.path=value"),
    ] {
        let (code, _, err) = cpm(&["check", f, "--set", spec]);
        assert_eq!(code, Some(2), "{spec}: {err}");
        assert!(err.contains(expect), "{spec}: {err}");
    }
    // A section that the file lacks is created; a bare word is a string.
    let (code, _, err) = cpm(&[
        "check",
        f,
        "--set",
        "heat.mode=adiabatic",
        "--set",
        "heat.specific_heat=450",
    ]);
    assert_eq!(code, Some(0), "{err}");
}

/// `cpm study`: a grid through child runs, study.csv with one row per run
/// and the error against the reference, and two charts (SVG and PNG); a broken study
/// file is refused with its name (exit 2), a failing run names its overrides
/// (exit 3).
#[test]
fn study_runs_the_grid_and_writes_csv_and_charts() {
    let dir = scratch("study");
    let out = dir.join("out");
    let problem = root().join("problems/heat_sine_decay.toml");
    let (code, stdout, err) = cpm(&[
        "study",
        problem.to_str().unwrap(),
        "--vary",
        "particles.spacing=5e-4,2.5e-4",
        "--quantity",
        "heat.max_temperature",
        "--reference",
        "last",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(stdout.lines().count(), 3, "{stdout}");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(rows[0].starts_with("particles.spacing,wall_seconds"));
    // The last run is the reference: its error is exactly zero; the
    // coarser one's is positive.
    let col = rows[0].split(',').position(|c| c == "error").unwrap();
    let err_of = |r: &str| r.split(',').nth(col).unwrap().parse::<f64>().unwrap();
    assert_eq!(err_of(rows[2]), 0.0);
    assert!(err_of(rows[1]) > 0.0);
    for png in ["error.png", "cost.png"] {
        let b = std::fs::read(out.join(png)).unwrap();
        assert_eq!(&b[..4], &[0x89, b'P', b'N', b'G'], "{png}");
    }
    // The SVG twins keep their labels as text.
    for svg in ["error.svg", "cost.svg"] {
        let s = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(
            s.starts_with("<svg") && s.contains("\nerror of heat.max_temperature\n"),
            "{svg}: {s}"
        );
    }
    // A study file given to `cpm check` says what it is.
    let (code, _, err) = cpm(&[
        "check",
        root()
            .join("problems/studies/heat_spacing.toml")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("study file") && err.contains("cpm study"),
        "{err}"
    );
    // A study file with an unknown key.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[study]\nproblem = \"x.toml\"\nquantity = \"q\"\nreference = \"last\"\nout = \"o\"\nvary = []\nspeed = 1\n").unwrap();
    let (code, _, err) = cpm(&["study", bad.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("bad.toml") && err.contains("speed"), "{err}");
    // A run that fails (an impossible value) names its overrides.
    let (code, _, err) = cpm(&[
        "study",
        problem.to_str().unwrap(),
        "--vary",
        "heat.rtol=2.0",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("heat.rtol=2.0") && err.contains("must be in (0, 1)"),
        "{err}"
    );
}

/// A stability-map study (`failures = "record"`): a run that stops
/// (exit 3) and one whose input is refused (exit 2) become rows with their
/// causes, the study goes on and succeeds, and the error column holds the
/// quantity of the completed runs only.
#[test]
fn a_stability_map_study_records_stops_and_refusals() {
    let dir = scratch("study_map");
    let problem = root().join("problems/elastic_wave_strip.toml");
    let out = dir.join("out");
    let file = dir.join("map.toml");
    std::fs::write(
        &file,
        format!(
            "[study]\nproblem = \"{}\"\nquantity = \"max_energy_excess\"\nreference = 0.0\noffset = -1.0\nout = \"{}\"\nfailures = \"record\"\n[[study.vary]]\nkey = \"time.safety\"\nvalues = [0.8, 1.5, -1.0]\n",
            problem.display(),
            out.display()
        ),
    )
    .unwrap();
    let (code, stdout, err) = cpm(&["study", file.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(stdout.lines().count(), 4, "{stdout}");
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[0].ends_with(",max_energy_excess,outcome"), "{csv}");
    assert!(rows[1].ends_with(",\"completed\""), "{csv}");
    assert!(
        rows[2].contains("\"stopped: numerical failure at step")
            && rows[2].contains("energy blow-up"),
        "{csv}"
    );
    assert!(
        rows[3].contains("\"refused: ") && rows[3].contains("time.safety"),
        "{csv}"
    );
    // The completed run's error is its energy excess (reference 0, offset
    // −1), below the scene's tolerance; the stopped and the refused run
    // have none.
    let col = rows[0].split(',').position(|c| c == "error").unwrap();
    let err_of = |r: &str| r.split(',').nth(col).unwrap().parse::<f64>().unwrap();
    let e = err_of(rows[1]);
    assert!(e > 0.0 && e < 0.05, "{csv}");
    assert!(err_of(rows[2]).is_nan(), "{csv}");
    assert!(err_of(rows[3]).is_nan(), "{csv}");
}

/// The crack outputs of a run with growth (the Kalthoff scene at 2 mm, to
/// 45 µs): `cracks.csv` with one row per growth event and a length that
/// never decreases, the summary's per-crack block consistent with the CSV,
/// and the crack segments as VTK line cells (type 3) with their cell data
/// in the last snapshot, read back by VTK.
#[test]
fn crack_outputs_csv_summary_and_vtk_lines() {
    let dir = scratch("cracks");
    let out = dir.join("out");
    let file = root().join("problems/kalthoff_winkler.toml");
    let (code, _, err) = cpm(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "particles.spacing=2e-3",
        "--set",
        "time.end=45e-6",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let csv = std::fs::read_to_string(out.join("cracks.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("time,crack,tip_x,tip_y,length,speed"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(!rows.is_empty(), "no growth event");
    for w in rows.windows(2) {
        assert!(w[1][0] >= w[0][0] && w[1][4] >= w[0][4], "{w:?}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let crack = &summary["fracture"]["cracks"][0];
    let cracked = summary["fracture"]["cracked_particles"].as_u64().unwrap();
    assert_eq!(crack["particles"].as_u64(), Some(rows.len() as u64));
    // The CSV prints 10 significant digits: 1e-9 relative.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    assert!(close(
        crack["initiation_time"].as_f64().unwrap(),
        rows[0][0]
    ));
    assert!(close(
        crack["length"].as_f64().unwrap(),
        rows.last().unwrap()[4]
    ));
    assert_eq!(crack["initiation_mode"], "I");
    // Two datasets: the particles (vertex cells only, every point a
    // particle) and the crack segments (line cells only), in two series
    // listed at the same times.
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    let crack_pvd = std::fs::read_to_string(out.join("cracks.pvd")).unwrap();
    let times = |text: &str| -> Vec<String> {
        text.split("timestep=\"")
            .skip(1)
            .map(|s| s.split('"').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        times(&pvd),
        times(&crack_pvd),
        "the two series share their times"
    );
    assert!(times(&pvd).len() > 2);
    let n = summary["scene"]["particles"].as_u64().unwrap();
    let cell_types = |json: &serde_json::Value| -> Vec<u64> {
        json["cell_types"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_u64().unwrap())
            .collect()
    };
    let particles = read_vtk(&[out.join(last_snapshot(&pvd)).to_str().unwrap()]);
    assert_eq!(particles["points"].as_u64(), Some(n));
    assert_eq!(particles["cells"].as_u64(), Some(n));
    assert_eq!(cell_types(&particles), vec![1], "vertex cells only");
    assert!(
        particles["cell_arrays"]["crack"].is_null(),
        "no crack data on particles"
    );
    let cracks_vtu = out.join(last_snapshot(&crack_pvd));
    let cracks = read_vtk(&[cracks_vtu.to_str().unwrap()]);
    assert_eq!(cracks["points"].as_u64(), Some(2 * cracked));
    assert_eq!(cracks["cells"].as_u64(), Some(cracked));
    assert_eq!(cell_types(&cracks), vec![3], "line cells only");
    for f in ["crack", "crack_mode", "crack_opening"] {
        assert_eq!(
            cracks["cell_arrays"][f]["tuples"].as_u64(),
            Some(cracked),
            "{f}"
        );
    }
    assert_eq!(
        cracks["point_arrays"]["displacement"]["tuples"].as_u64(),
        Some(2 * cracked)
    );
    // Before the crack starts, the crack file is an empty dataset.
    let first = crack_pvd
        .split("file=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    let empty = read_vtk(&[out.join(first).to_str().unwrap()]);
    assert_eq!(empty["points"].as_u64(), Some(0));
}

/// Issue 16, failure 5: `check` said ok for files that `run` rejected once
/// it built the scene (a boundary segment that selects no particle, a
/// spacing larger than the body, an impossible memory demand), and `run`
/// left an empty output folder. Now `check` refuses them (the corpus test
/// above asserts the messages), and `run` refuses them with the same
/// `FILE: key: …` message before it creates anything.
#[test]
fn run_refuses_what_check_refuses_before_writing() {
    let dir = scratch("preflight");
    for name in [
        "boundary_selects_nothing",
        "spacing_larger_than_body",
        "memory_too_large",
    ] {
        let file = root().join(format!("tests/bad_problems/{name}.toml"));
        let (code, _, check_err) = cpm(&["check", file.to_str().unwrap()]);
        assert_eq!(code, Some(2), "{name}: {check_err}");
        let out = dir.join(name);
        let (code, _, err) = cpm(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(err.contains(&format!("{name}.toml: ")), "{name}: {err}");
        // The same message; the memory refusal quotes the memory available
        // at that moment, which other processes change between the two
        // calls: its figures are compared as "#".
        let figures = |t: &str| -> String {
            t.chars()
                .map(|c| if c.is_ascii_digit() { '#' } else { c })
                .collect()
        };
        assert_eq!(
            figures(&err),
            figures(&check_err),
            "{name}: run and check say the same"
        );
        assert!(!out.exists(), "{name}: run created {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `cpm bench` options are clap value enums: a bad value is refused before
/// anything is measured, with exit 2 and a message naming the value and
/// the allowed ones.
#[test]
fn bench_refuses_unknown_option_values_by_name() {
    for (flag, bad, allowed) in [
        ("--mass", "lumpy", "lumped, consistent"),
        ("--integration", "gauss,nodl", "gauss, nodal"),
        ("--material", "steel", "neo_hookean, johnson_cook"),
    ] {
        let (code, out, err) = cpm(&["bench", flag, bad, "--particles", "100"]);
        assert_eq!(code, Some(2), "{flag} {bad}: {out}{err}");
        let value = bad.rsplit(',').next().unwrap();
        assert!(
            err.contains(&format!("invalid value '{value}' for '{flag}")),
            "{err}"
        );
        assert!(err.contains(allowed), "{err}");
        assert!(out.is_empty(), "nothing measured: {out}");
    }
}
