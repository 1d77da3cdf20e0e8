//! The stability map, fast cases (issue 6): every case either runs to its
//! end with the energy balanced (and every field finite), or stops with a
//! failure that names its cause — never NaN in a field, never a hang. The
//! outcome of each case is printed as a table row (docs/tradeoffs.md) and
//! the expected outcome is asserted.

use cpm::problem::schema::Problem;
use cpm::time::{Explicit, FailureCause};

#[derive(Debug, Clone, PartialEq)]
enum Outcome {
    /// Ran to the end; the largest energy excess over the input after the
    /// monitor's start-up allowance (a step load's one-off offset).
    Completed { excess: f64 },
    /// Stopped with a named cause.
    Stopped { cause: String, step: usize },
}

/// Runs a scene to its end with the same monitor as `cpm run`.
fn outcome(p: &Problem) -> Outcome {
    let (model, info) = cpm::scene::build(p, false).unwrap_or_else(|e| panic!("{e}"));
    let mut s = match Explicit::new(model, info.dt, p.time.energy_tolerance) {
        Ok(s) => s,
        Err(e) => {
            return Outcome::Stopped {
                cause: e.to_string(),
                step: 0,
            }
        }
    };
    let mut excess: f64 = 0.0;
    while s.state.step < info.steps {
        if let Err(e) = s.step() {
            // The failure names its cause, and the last good state is finite.
            assert!(s.state.u_prev.iter().flatten().all(|x| x.is_finite()));
            let cause = match &e.cause {
                FailureCause::EnergyBlowUp { .. } => "energy blow-up".to_string(),
                FailureCause::NonFinite => "non-finite field".to_string(),
                FailureCause::Material(m) => format!("material: {}", m.error),
                FailureCause::Heat(h) => format!("heat: {}", h.name),
                FailureCause::HeatSetup(_) => "heat set-up".to_string(),
                FailureCause::StepCollapse { .. } => "adaptive step collapse".to_string(),
            };
            assert!(e.to_string().contains("step"), "{e}");
            return Outcome::Stopped {
                cause,
                step: e.step,
            };
        }
        if s.energy_scale() > 0.0 && s.state.step > cpm::time::central_difference::STARTUP_STEPS {
            excess = excess.max(s.state.energies.balance() / s.energy_scale());
        }
    }
    if let Err(e) = s.sync_heat() {
        return Outcome::Stopped {
            cause: format!("heat: {e}"),
            step: s.state.step,
        };
    }
    assert!(
        s.state.u.iter().flatten().all(|x| x.is_finite()),
        "finite displacement"
    );
    assert!(
        s.state.v.iter().flatten().all(|x| x.is_finite()),
        "finite velocity"
    );
    if let Some(t) = s.thermal.point_temperatures() {
        assert!(t.iter().all(|x| x.is_finite()), "finite temperature");
    }
    Outcome::Completed { excess }
}

/// A 20 × 10 mm plate, fixed on the left, its right edge pushed at `speed`.
fn plate(material: &str, speed: f64, spacing: f64, safety: f64, end: f64) -> Problem {
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.02, 0.01] }}
[particles]
spacing = {spacing:e}
arrangement = "regular"
[discretization]
mass = "lumped"
[material]
{material}
[[boundary]]
kind = "fixed"
segment = [[0.0, 0.0], [0.0, 0.01]]
[[boundary]]
kind = "velocity"
segment = [[0.02, 0.0], [0.02, 0.01]]
velocity = [{v:e}, 0.0]
components = "x"
ramp_time = 1.0e-7
[time]
end = {end:e}
safety = {safety}
"#,
        v = -speed
    );
    cpm::problem::parse(&text, "extremes.toml").unwrap_or_else(|e| panic!("{e}"))
}

const NEO_HOOKEAN: &str =
    "model = \"neo_hookean\"\ndensity = 8000.0\nyoungs_modulus = 190.0e9\npoisson_ratio = 0.3";

fn johnson_cook(temperature: f64) -> String {
    format!(
        "model = \"johnson_cook\"\ndensity = 8000.0\nyoungs_modulus = 190.0e9\npoisson_ratio = 0.3\n\
         a = 1.5e9\nb = 0.5e9\nn = 0.3\nc = 0.015\nm = 1.0\nreference_rate = 1.0\n\
         room_temperature = 293.0\nmelting_temperature = 1800.0\ntemperature = {temperature}"
    )
}

fn row(case: &str, o: &Outcome) {
    match o {
        Outcome::Completed { excess } => {
            eprintln!("| {case} | completed | max energy excess {excess:.2e} |")
        }
        Outcome::Stopped { cause, step } => {
            eprintln!("| {case} | stopped at step {step} | {cause} |")
        }
    }
}

#[test]
fn time_step_safety_from_0_1_to_1_2() {
    // The power iteration bounds ω_max from below, so 2/ω_est ≥ 2/ω_max:
    // up to 0.9 the run must be stable; at 1.2 the monitor must stop it.
    for safety in [0.1, 0.5, 0.9, 1.0, 1.1, 1.2] {
        let o = outcome(&plate(NEO_HOOKEAN, 1.0, 1e-3, safety, 20e-6));
        row(&format!("safety {safety}"), &o);
        if safety <= 0.9 {
            match o {
                Outcome::Completed { excess } => {
                    assert!(excess < 0.01, "safety {safety}: {excess}")
                }
                other => panic!("safety {safety}: {other:?}"),
            }
        }
        if safety >= 1.2 {
            assert!(
                matches!(&o, Outcome::Stopped { cause, .. } if cause == "energy blow-up"),
                "safety {safety}: {o:?}"
            );
        }
    }
}

#[test]
fn impact_speed_from_1_to_200_metres_per_second() {
    // Elastic and Johnson–Cook plates: at 200 m/s the JC plate yields
    // (ρ c v ≈ 9 GPa > A) and must still balance its energy.
    for speed in [1.0, 10.0, 100.0, 200.0] {
        for (name, m) in [
            ("neo-Hookean", NEO_HOOKEAN.to_string()),
            ("Johnson–Cook", johnson_cook(293.0)),
        ] {
            let o = outcome(&plate(&m, speed, 1e-3, 0.8, 10e-6));
            row(&format!("{name}, {speed} m/s"), &o);
            match o {
                Outcome::Completed { excess } => assert!(excess < 0.02, "{name} {speed}: {excess}"),
                Outcome::Stopped { cause, .. } => {
                    // Only a named material failure (an inverted point) may stop it.
                    assert!(cause.starts_with("material"), "{name} {speed}: {cause}")
                }
            }
        }
    }
}

#[test]
fn temperature_up_to_the_melting_point() {
    // At and above T_melt the flow stress is zero (T* clipped to 1): the
    // deviatoric stress vanishes; the run must stay finite and balanced.
    for t in [293.0, 1000.0, 1799.0, 1800.0] {
        let o = outcome(&plate(&johnson_cook(t), 20.0, 1e-3, 0.8, 10e-6));
        row(&format!("Johnson–Cook at {t} K, 20 m/s"), &o);
        assert!(
            matches!(o, Outcome::Completed { excess } if excess < 0.02),
            "{t} K: {o:?}"
        );
    }
    // Above the melting point an isothermal temperature is refused as input.
    let text = "[geometry]\nshape = { kind = \"rectangle\", size = [0.02, 0.01] }\n[particles]\nspacing = 1e-3\n[material]\n"
        .to_string()
        + &johnson_cook(2500.0)
        + "\n[time]\nend = 1e-6\n";
    let err = cpm::problem::parse(&text, "hot.toml")
        .unwrap_err()
        .to_string();
    eprintln!("| Johnson–Cook at 2500 K | refused | {err} |");
    assert!(
        err.contains("material.temperature") && err.contains("2500"),
        "{err}"
    );
}

#[test]
fn poisson_ratio_up_to_0_499() {
    for nu in [0.3, 0.45, 0.49, 0.499] {
        let m = format!(
            "model = \"neo_hookean\"\ndensity = 8000.0\nyoungs_modulus = 190.0e9\npoisson_ratio = {nu}"
        );
        let o = outcome(&plate(&m, 1.0, 1e-3, 0.8, 10e-6));
        row(&format!("neo-Hookean ν = {nu}"), &o);
        assert!(
            matches!(o, Outcome::Completed { excess } if excess < 0.01),
            "ν = {nu}: {o:?}"
        );
    }
}

#[test]
fn one_hundred_particles() {
    // 10 × 10 particles on a 9 × 9 mm plate: the smallest scene that is
    // still a body (4 particles across is the validated minimum).
    let mut p = plate(NEO_HOOKEAN, 1.0, 1e-3, 0.8, 10e-6);
    p.geometry.shape = cpm::problem::schema::Shape::Rectangle {
        origin: [0.0, 0.0],
        size: [0.009, 0.009],
    };
    for b in &mut p.boundary {
        b.segment = [
            [b.segment[0][0].min(0.009), b.segment[0][1].min(0.009)],
            [b.segment[1][0].min(0.009), b.segment[1][1].min(0.009)],
        ];
    }
    let (model, _) = cpm::scene::build(&p, false).unwrap();
    assert_eq!(model.n(), 100);
    let o = outcome(&p);
    row("100 particles", &o);
    assert!(
        matches!(o, Outcome::Completed { excess } if excess < 0.01),
        "{o:?}"
    );
}

#[test]
fn material_point_at_strain_rates_up_to_1e6() {
    // `cpm material` at 1e6 /s: the rate term ln(1e6) = 13.8 raises the
    // flow stress by C ln ε̇* = 21 %; the return map must converge.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/jc_uniaxial.toml"
    ))
    .unwrap();
    for rate in ["1.0e5", "1.0e6"] {
        let t = regex_free_replace(&text, "strain_rate", rate);
        let dir = std::env::temp_dir().join(format!("cpm-extremes-{}-{rate}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("jc.toml");
        std::fs::write(&f, t).unwrap();
        // The scene names its material from the library beside it.
        std::fs::copy(
            concat!(env!("CARGO_MANIFEST_DIR"), "/problems/materials.toml"),
            dir.join("materials.toml"),
        )
        .unwrap();
        let out = dir.join("mp.csv");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpm"))
            .args([
                "material",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(&out).unwrap();
        assert!(!csv.contains("NaN") && !csv.contains("inf"));
        eprintln!(
            "| material point at {rate} /s | completed | {} rows |",
            csv.lines().count() - 1
        );
    }
}

/// Replaces the value of `key = …` on its line.
fn regex_free_replace(text: &str, key: &str, value: &str) -> String {
    text.lines()
        .map(|l| {
            if l.trim_start().starts_with(&format!("{key} "))
                || l.trim_start().starts_with(&format!("{key}="))
            {
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// σ_min of F = R(θ) diag(a, b) is min(a, b, 1) for any rotation: the
/// closed form of `min_stretch` against the construction, to a few ulps
/// (1e-15 relative); F = I gives exactly 1.
#[test]
fn min_stretch_is_the_smallest_principal_stretch() {
    use cpm::time::central_difference::min_stretch;
    assert_eq!(min_stretch(&[1.0, 0.0, 0.0, 1.0]), 1.0);
    for (a, b, th) in [
        (0.5, 1.3, 0.3),
        (1.2, 0.9, 2.0),
        (0.1, 0.1, -1.0),
        (1.5, 2.0, 0.7),
        (1e-3, 4.0, 1.1),
    ] {
        let (c, s) = (f64::cos(th), f64::sin(th));
        // F = R diag(a, b) Q with Q a second rotation (0.4 rad).
        let (cq, sq) = (f64::cos(0.4), f64::sin(0.4));
        let rd = [c * a, -s * b, s * a, c * b];
        let f = [
            rd[0] * cq + rd[1] * sq,
            -rd[0] * sq + rd[1] * cq,
            rd[2] * cq + rd[3] * sq,
            -rd[2] * sq + rd[3] * cq,
        ];
        let expect = f64::min(f64::min(a, b), 1.0);
        let got = min_stretch(&f);
        assert!(
            (got - expect).abs() <= 1e-15 * 4.0 / expect.min(1.0) * expect,
            "a {a} b {b}: {got} vs {expect}"
        );
    }
}

/// `cpm run problems/jc_block_pull.toml` into `out` with the pulled edge at
/// `speed` and `time.adaptive` as given.
fn pull_block(out: &std::path::Path, speed: f64, adaptive: bool) -> std::process::Output {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/jc_block_pull.toml");
    std::process::Command::new(env!("CARGO_BIN_EXE_cpm"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args([
            "-q",
            "--set",
            &format!("boundary[1].velocity=[{speed:?}, 0.0]"),
        ])
        .args(["--set", &format!("time.adaptive={adaptive}")])
        .output()
        .unwrap()
}

/// The stability map's 1e6 /s case (problems/jc_block_pull.toml pulled at
/// 200 m/s, docs/tradeoffs.md): with the reference step for the whole run,
/// the block compressed at its fixed edge outgrows the step and the monitor
/// stops it (energy blow-up); with `time.adaptive` the step follows the
/// smallest principal stretch and the run reaches its end balanced.
#[test]
fn adaptive_step_carries_the_1e6_per_second_block_to_its_end() {
    let dir = std::env::temp_dir().join(format!("cpm_extremes_adaptive_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |name: &str, adaptive: bool| {
        let out = dir.join(name);
        (pull_block(&out, 200.0, adaptive), out)
    };
    let (fixed, _) = run("fixed", false);
    let err = String::from_utf8_lossy(&fixed.stderr);
    assert_eq!(fixed.status.code(), Some(3), "{err}");
    assert!(err.contains("energy blow-up"), "{err}");
    eprintln!(
        "| 1e6 /s block, reference step | stopped | {} |",
        err.trim()
    );
    let (adaptive, out) = run("adaptive", true);
    let err = String::from_utf8_lossy(&adaptive.stderr);
    assert!(adaptive.status.success(), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "completed");
    // The last step lands on the end time (round-off of the sum of steps).
    let t = s["time"].as_f64().unwrap();
    assert!((t - 1e-6).abs() < 1e-12 * 1e-6 * 1e3, "end time {t}");
    // Balanced: below the 1e5 /s run's 9e-3 plus margin, well inside the
    // 5e-2 tolerance that stopped the fixed step.
    let excess = s["max_energy_excess"].as_f64().unwrap();
    assert!(excess < 0.02, "excess {excess}");
    // The control did cut the step, by exactly the smallest stretch seen:
    // Δt = s Δt_crit,0 min σ_min = scene.dt · min_stretch (a few ulps).
    let (dt0, dt1) = (
        s["scene"]["dt"].as_f64().unwrap(),
        s["dt_final"].as_f64().unwrap(),
    );
    let smin = s["min_stretch"].as_f64().unwrap();
    assert!(smin < 0.5, "min stretch {smin}");
    assert!((dt1 / dt0 - smin).abs() < 1e-14, "{dt1} / {dt0} vs {smin}");
    eprintln!(
        "| 1e6 /s block, time.adaptive | completed | {} steps, max energy excess {excess:.2e}, min stretch {smin:.3}, final step {:.3} of the first |",
        s["steps"], dt1 / dt0
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Beyond the map: the block pulled at 20 km/s (nominal 1e8 /s) crushes a
/// point; the adaptive step would shrink without end (time would all but
/// stop: never a hang), so below `MIN_STEP_RATIO` of the first step the run
/// stops, names the cause with the ratio and the stretch, and writes the
/// last good state.
#[test]
fn adaptive_step_collapse_stops_with_its_cause() {
    let out = std::env::temp_dir().join(format!("cpm_extremes_collapse_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = pull_block(&out, 20000.0, true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("adaptive step collapse") && err.contains("last good state"),
        "{err}"
    );
    eprintln!("| 1e8 /s block, time.adaptive | stopped | {} |", err.trim());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "failed");
    let smin = s["min_stretch"].as_f64().unwrap();
    assert!(
        smin < cpm::time::central_difference::MIN_STEP_RATIO,
        "{smin}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
