//! Essential boundary conditions by collocated multipliers: EFG shape
//! functions do not interpolate, yet the prescribed velocity holds exactly
//! at the constrained particles (Σ_I N_I(X_J) v_I = v̄_J), the displacement
//! follows without drift, and a condition acts only on its own segment.

use cpm::time::Explicit;

fn kalthoff(h: f64) -> cpm::problem::schema::Problem {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/kalthoff_winkler_elastic.toml"
    ))
    .unwrap()
    .replace("spacing = 1.0e-3", &format!("spacing = {h:e}"))
    .replace("end = 90.0e-6", "end = 4.0e-6");
    cpm::problem::parse(&text, "kalthoff").unwrap()
}

/// Regression: the impacted edge ends at the notch mouth (y = 25 mm); the
/// particle on the upper notch face at (0, 25.15 mm) lies within the
/// selection tolerance of the segment's end but across the notch, and must
/// not be driven (it was, and gave a 25 GPa spike).
#[test]
fn velocity_condition_stops_at_the_notch_mouth() {
    let p = kalthoff(1e-3);
    let (model, _) = cpm::scene::build(&p, false).unwrap();
    let driven: Vec<[f64; 2]> = model
        .constraints
        .rows()
        .iter()
        .filter(|r| r.source == 0)
        .map(|r| model.particles[r.particle])
        .collect();
    assert!(!driven.is_empty());
    for x in &driven {
        assert!(
            x[0].abs() < 1e-12 && x[1] <= 0.025 + 1e-12,
            "driven particle at {x:?}"
        );
    }
    // The symmetry roller acts on the whole bottom edge: y-direction rows at y = 0.
    let sym = model
        .constraints
        .rows()
        .iter()
        .filter(|r| r.source == 1)
        .count();
    assert!(sym >= 101, "symmetry rows {sym}");
}

/// The constraint holds to round-off at every step, and the displacement of
/// a driven particle equals ∫ v̄ dt of the ramp: v̄ t²/(2 t_r) for t ≤ t_r,
/// v̄ (t − t_r/2) after.
#[test]
fn prescribed_velocity_is_exact_at_the_particles() {
    let p = kalthoff(2e-3);
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let row = model
        .constraints
        .rows()
        .iter()
        .find(|r| r.source == 0)
        .unwrap()
        .clone();
    let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
    while s.state.step < info.steps {
        s.step().unwrap();
        let t_half = s.state.time - 0.5 * s.state.dt;
        // 1e-12 relative to 16.5 m/s: the dense multiplier solve leaves round-off only.
        let r = s.model.constraints.residual(&s.state.v, t_half);
        assert!(
            r < 1e-12 * 16.5,
            "constraint residual {r:e} at step {}",
            s.state.step
        );
    }
    let t = s.state.time;
    let tr = 1.0e-6;
    // The midpoint sum of the ramp is exact for a linear ramp except in the
    // step containing t_r: error ≤ v̄ Δt²/(8 t_r) (2.9e-7 m, 5e-3 of the
    // displacement at Δt = 3.78e-7 s; measured 1.5e-7 m). Plus 1e-9 of
    // the displacement for round-off.
    let exact = if t <= tr {
        16.5 * t * t / (2.0 * tr)
    } else {
        16.5 * (t - tr / 2.0)
    };
    let bound = 16.5 * s.state.dt * s.state.dt / (8.0 * tr) + 1e-9 * exact;
    let ux = s.model.nodal.interpolate(row.particle, &s.state.u)[0];
    assert!(
        (ux - exact).abs() < bound,
        "u_x = {ux:e}, exact {exact:e}, bound {bound:e}"
    );
}
