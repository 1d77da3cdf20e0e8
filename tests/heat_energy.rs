//! The heat balance of plastic heating, and what heat changes.
//!
//! With insulated boundaries every joule of β Wᵖ must end up as heat:
//! ∫ ρ c_p (T − T₀) dV = β Wᵖ. Adiabatic mode adds ΔT = β Δwᵖ / (ρ c_p) at
//! the points where Wᵖ is counted; diffusive mode spreads it by conduction,
//! and the balance holds through 1ᵀK = 0 and the linear-invariant
//! preservation of Runge–Kutta methods (docs/thermal.md). The issue asks
//! for 0.5%; both modes are exact to round-off, so the test asserts 0.5%
//! and prints the figure.

use cpm::problem::schema::{HeatMode, Problem};
use cpm::time::Explicit;
use cpm::verification::run_to_end as run;

/// problems/shear_layer_<mode>.toml, coarsened (h = 20 µm, 3 µs) for a test.
fn layer(mode: &str) -> Problem {
    let mut p = cpm::problem::load(std::path::Path::new(&format!(
        "{}/problems/shear_layer_{mode}.toml",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap();
    p.particles.spacing = 20e-6;
    p.time.end = 3e-6;
    p
}

#[test]
fn heat_content_equals_beta_times_plastic_work() {
    for mode in ["adiabatic", "diffusive"] {
        let p = layer(mode);
        let s = run(&p);
        let beta = p.heat.taylor_quinney;
        let q = s.thermal.heat_content(&s.model.rule);
        let wp = s.state.plastic_work;
        let rel = (q - beta * wp).abs() / (beta * wp);
        eprintln!(
            "{mode}: Wp = {wp:.6e} J/m, heat = {q:.6e} J/m, |heat − β Wp| / β Wp = {rel:.2e}, ARKODE {:?}",
            s.thermal.stats()
        );
        assert!(wp > 0.0, "the layer must yield");
        assert!(rel < 5e-3, "{mode}: heat balance off by {rel:.3e}");
    }
}

#[test]
fn heat_off_stores_no_temperature() {
    let mut p = layer("adiabatic");
    p.heat = Default::default();
    let (model, _) = cpm::scene::build(&p, false).unwrap();
    assert!(model.heat.is_none());
    let s = Explicit::new(model, 1e-12, 0.05).unwrap();
    assert!(s.thermal.point_temperatures().is_none());
}

#[test]
fn thermal_softening_acts_through_the_current_temperature() {
    // β = 0: the temperature never changes, so the run must equal the
    // isothermal one at T₀ bit for bit (the temperature path is the only
    // difference). β = 0.9: the heated band is softer, so less shear force
    // is needed at the top: the internal work is lower.
    let mut cold = layer("adiabatic");
    cold.heat.taylor_quinney = 0.0;
    cold.heat.initial.clear();
    let mut off = cold.clone();
    off.heat = Default::default();
    let a = run(&cold);
    let b = run(&off);
    assert_eq!(
        a.state.u, b.state.u,
        "β = 0 must reproduce the isothermal run exactly"
    );
    let mut hot = cold.clone();
    hot.heat.taylor_quinney = 0.9;
    let c = run(&hot);
    eprintln!(
        "internal work: β = 0 {:.6e}, β = 0.9 {:.6e} J/m",
        a.state.energies.internal, c.state.energies.internal
    );
    assert!(c.state.energies.internal < a.state.energies.internal);
    assert_eq!(hot.heat.mode, HeatMode::Adiabatic);
}
