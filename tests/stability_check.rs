//! The material-stability check during a run (`fracture.stability_every`):
//! it must find the loss of ellipticity where the closed form puts it, and
//! nothing where there is none (no spurious cracks).

use cpm::problem::schema::Problem;
use cpm::time::Explicit;

fn parse(t: &str) -> Problem {
    cpm::problem::parse(t, "stability.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// A 10 × 10 mm Saint Venant–Kirchhoff block compressed in uniaxial strain:
/// the left edge is held in x, the right edge moves at −V, the top and
/// bottom edges follow the linear field v_x = −V x/L with v_y = 0, so the
/// deformation is homogeneous, F = diag(s, 1), s = 1 − ∫V dt / L (MLS
/// reproduces the linear field exactly).
fn block(v: f64, ramp: f64, end: f64) -> Problem {
    parse(&format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.01, 0.01] }}
[particles]
spacing = 1.0e-3
arrangement = "regular"
[discretization]
mass = "lumped"
[material]
model = "saint_venant_kirchhoff"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.0], [0.0, 0.01]]
velocity = [0.0, 0.0]
components = "x"
[[boundary]]
kind = "velocity"
segment = [[0.01, 0.0], [0.01, 0.01]]
velocity = [{nv:e}, 0.0]
components = "x"
ramp_time = {ramp:e}
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.0], [0.01, 0.0]]
velocity = [0.0, 0.0]
velocity_end = [{nv:e}, 0.0]
ramp_time = {ramp:e}
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.01], [0.01, 0.01]]
velocity = [0.0, 0.0]
velocity_end = [{nv:e}, 0.0]
ramp_time = {ramp:e}
[fracture]
stability_every = 1
[time]
end = {end:e}
safety = 0.8
"#,
        nv = -v
    ))
}

/// Ciarlet's closed-form loss of ellipticity of SVK in uniaxial-strain
/// compression, s* = 0.705620 (tests/verification_localisation.rs derives
/// it): the run's check must first report an unstable point when the
/// block's stretch passes s*.
#[test]
fn svk_block_loses_stability_at_the_closed_form_stretch() {
    let (v, ramp, l) = (50.0, 5e-6, 0.01);
    // Stretch at time t: s = 1 − (V/L)(t − ramp/2) after the linear ramp.
    let stretch = |t: f64| 1.0 - v / l * (t - 0.5 * ramp);
    let p = block(v, ramp, 70e-6);
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
    // The bulk: the time at which half the points are unstable (the first
    // ones are the boundary rows, where the driven edges disturb the
    // homogeneous state).
    let np = s.model.rule.len();
    while s.state.step < info.steps && 2 * s.state.unstable_points < np {
        s.step().unwrap();
    }
    let first = s
        .state
        .first_unstable
        .expect("the block must lose stability");
    assert!(
        2 * s.state.unstable_points >= np,
        "half the block never became unstable"
    );
    let t = s.state.time;
    let s_found = stretch(t);
    // One step of stretch: V Δt / L.
    let ds = v * info.dt / l;
    eprintln!(
        "half the points unstable at t = {t:.4e} s: stretch {s_found:.5} (closed form 0.70562, one step = {ds:.1e}), {} unstable points of {np}; the first point at stretch {:.5}",
        s.state.unstable_points,
        stretch(first)
    );
    // Within 2 steps plus 0.5% for the inertia of the driven block (the
    // stretch rate is 5e3 /s, 1e-3 of the wave transit rate).
    assert!(
        (s_found - 0.705620).abs() < 2.0 * ds + 5e-3,
        "stretch {s_found} against 0.705620"
    );
    // The first unstable points come before s* (a boundary effect), never
    // much before: within 2% of the stretch.
    assert!(stretch(first) - 0.705620 < 0.02);
}

/// No spurious instability: an elastic wave well below any failure
/// threshold (the d'Alembert strip, 0.1 m/s pulse, and a Johnson–Cook plate
/// struck at 5 m/s, far below yield) leaves every point stable, with
/// det Q at least half its elastic value everywhere at every check.
#[test]
fn elastic_waves_leave_every_point_stable() {
    let mut strip = cpm::verification::strip(
        1e-3,
        0.2,
        0.008,
        20e-6,
        0.8,
        "integration = \"gauss\"\nmass = \"lumped\"",
        "[[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, 0.008]]\nvelocity = [0.1, 0.0]\ncomponents = \"x\"\npulse = 8.0e-6",
    );
    strip.fracture.stability_every = 5;
    let mut jc = cpm::problem::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/preload_then_impact.toml"
    )))
    .unwrap();
    jc.quasi_static = None;
    jc.fracture.stability_every = 5;
    jc.time.end = 10e-6;
    for b in &mut jc.boundary {
        if let cpm::problem::schema::BoundaryKind::Velocity { velocity, .. } = &mut b.kind {
            *velocity = [-5.0, 0.0];
        }
    }
    for (name, p) in [("wave strip", strip), ("JC plate at 5 m/s", jc)] {
        let (model, info) = cpm::scene::build(&p, false).unwrap();
        let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
        let mut lowest = f64::INFINITY;
        while s.state.step < info.steps {
            s.step().unwrap();
            if s.state.step.is_multiple_of(5) {
                lowest = lowest.min(
                    s.state
                        .stability
                        .iter()
                        .cloned()
                        .fold(f64::INFINITY, f64::min),
                );
            }
        }
        eprintln!("{name}: lowest det Q / μ(λ+2μ) over the run {lowest:.4}");
        assert!(s.state.first_unstable.is_none(), "{name}");
        assert!(lowest > 0.5, "{name}: {lowest}");
    }
}

/// Thermal softening is what makes an adiabatic shear band detectable:
/// the shear layer (problems/shear_layer_adiabatic.toml coarsened to
/// h = 20 µm, 8 µs) loses material stability once the adiabatic heating of
/// each step is inside the return map and its tangent (measured: first
/// unstable at 3.2 µs, past the peak of the adiabatic τ–γ curve), while the
/// same layer without heat (positive hardening, isothermal) stays stable
/// (measured min det Q / μ(λ+2μ) = 9e-4 > 0).
#[test]
fn adiabatic_shear_layer_loses_stability_and_isothermal_does_not() {
    let mut p = cpm::problem::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/shear_layer_adiabatic.toml"
    )))
    .unwrap();
    p.particles.spacing = 20e-6;
    p.fracture.stability_every = 10;
    let mut cold = p.clone();
    cold.heat = Default::default();
    cold.output
        .fields
        .retain(|f| *f != cpm::problem::schema::FieldName::Temperature);
    let hot = cpm::verification::run_to_end(&p);
    let iso = cpm::verification::run_to_end(&cold);
    eprintln!(
        "adiabatic: first unstable at {:?} s, {} unstable points at the end; isothermal: {:?}",
        hot.state.first_unstable, hot.state.unstable_points, iso.state.first_unstable
    );
    let t = hot
        .state
        .first_unstable
        .expect("the adiabatic layer loses stability");
    assert!(t > 1e-6 && t < 6e-6, "{t}");
    assert!(iso.state.first_unstable.is_none());
    assert!(iso.state.stability.iter().all(|&x| x > 0.0));
}
