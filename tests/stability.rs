//! Stability at the edge: central differences are stable for Δt < 2/ω_max.
//! With the power-iteration estimate of ω_max, safety 0.9 must run to the end
//! with the energy balanced, and 1.5 must blow up and be stopped with a
//! message naming the step and time — never a NaN-filled output.

use std::process::Command;

use cpm::time::{Explicit, FailureCause};

fn wave_strip(safety: f64) -> cpm::problem::schema::Problem {
    let left = "[[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, 0.008]]\nvelocity = [1.0, 0.0]\ncomponents = \"x\"\npulse = 4.0e-6\n";
    cpm::verification::strip(1e-3, 0.1, 0.008, 15e-6, safety, "mass = \"lumped\"", left)
}

#[test]
fn safety_0_9_is_stable_and_balanced() {
    for disc in [
        "mass = \"lumped\"",
        "mass = \"consistent\"",
        "integration = \"nodal\"\nmass = \"lumped\"",
    ] {
        let left = "[[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, 0.008]]\nvelocity = [1.0, 0.0]\ncomponents = \"x\"\npulse = 4.0e-6\n";
        let p = cpm::verification::strip(1e-3, 0.1, 0.008, 15e-6, 0.9, disc, left);
        let (model, info) = cpm::scene::build(&p, false).unwrap();
        let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
        while s.state.step < info.steps {
            s.step().unwrap_or_else(|e| panic!("{disc}: {e}"));
        }
        let e = s.state.energies;
        let rel = e.balance().abs() / s.energy_scale();
        eprintln!(
            "{disc}: {} steps, final balance {rel:.3e} of the input",
            info.steps
        );
        // 1%: a stable leapfrog run balances to O((ωΔt)²) of the energy in the
        // highest excited modes; the smooth pulse puts little there.
        assert!(rel < 1e-2, "{disc}: balance {rel:.3e}");
    }
}

#[test]
fn safety_1_5_blows_up_and_is_stopped() {
    let p = wave_strip(1.5);
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
    let mut failure = None;
    while s.state.step < info.steps {
        if let Err(e) = s.step() {
            failure = Some(e);
            break;
        }
    }
    let f = failure.expect("safety 1.5 must be detected as unstable");
    eprintln!("{f}");
    assert!(matches!(
        f.cause,
        FailureCause::EnergyBlowUp { .. } | FailureCause::NonFinite
    ));
    // Detected early: the unstable mode grows by ~7× per step at 1.5.
    assert!(
        f.step < info.steps / 2,
        "detected late, at step {} of {}",
        f.step,
        info.steps
    );
    // The last good state is finite.
    assert!(s
        .state
        .u_prev
        .iter()
        .all(|u| u[0].is_finite() && u[1].is_finite()));
    let msg = f.to_string();
    assert!(
        msg.contains(&format!("step {}", f.step)) && msg.contains("t = "),
        "{msg}"
    );
}

#[test]
fn cli_reports_blow_up_with_step_time_and_a_valid_last_state() {
    let dir = std::env::temp_dir().join(format!("cpm-stability-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("unstable.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/elastic_wave_strip.toml"
    ))
    .unwrap()
    .replace("safety = 0.8", "safety = 1.5");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_cpm"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("numerical failure at step")
            && stderr.contains("t = ")
            && stderr.contains("energy blow-up"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"failed\""), "{summary}");
    assert!(out.join("energies.csv").exists() && out.join("particles.pvd").exists());
    // Every listed snapshot is readable by VTK (the writer refuses NaN).
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert!(pvd.matches("<DataSet").count() >= 2, "{pvd}");
    let _ = std::fs::remove_dir_all(&dir);
}
