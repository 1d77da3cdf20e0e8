//! Energy conservation in elastic free vibration: the fundamental
//! longitudinal mode of a fixed–fixed uniaxial-strain bar (period 2L/c_d),
//! started from the velocity field V sin(πx/L), run for 10 periods.
//! The fixed ends do no work (their velocity is zero), so K + W_int must stay
//! at K⁰; central differences conserve it to O((ωΔt)²) without drift.

use cpm::time::Explicit;

const L: f64 = 0.1;
const H: f64 = 0.01;

fn run(mass: &str, integration: &str) -> (f64, usize) {
    let period = cpm::analytical::fixed_fixed_period(L, cpm::verification::strip_speed());
    let ends = format!(
        "[[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, {H:e}]]\nvelocity = [0.0, 0.0]\ncomponents = \"x\"\n\
         [[boundary]]\nkind = \"velocity\"\nsegment = [[{L:e}, 0.0], [{L:e}, {H:e}]]\nvelocity = [0.0, 0.0]\ncomponents = \"x\"\n"
    );
    let p = cpm::verification::strip(
        2.5e-3,
        L,
        H,
        10.0 * period,
        0.8,
        &format!("mass = \"{mass}\"\nintegration = \"{integration}\""),
        &ends,
    );
    let (mut model, info) = cpm::scene::build(&p, false).unwrap();
    for (v, x) in model.initial_velocity.iter_mut().zip(&model.particles) {
        *v = [(std::f64::consts::PI * x[0] / L).sin(), 0.0];
    }
    let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
    let e0 = s.state.energies.initial;
    let mut worst: f64 = 0.0;
    while s.state.step < info.steps {
        s.step().unwrap();
        if s.state.step > 1 {
            let e = s.state.energies;
            worst = worst.max((e.total() - e0).abs() / e0);
        }
    }
    (worst, info.steps)
}

fn check(mass: &str, integration: &str) {
    let (worst, steps) = run(mass, integration);
    eprintln!("{mass}/{integration}: {steps} steps over 10 periods, max |E − E0|/E0 = {worst:.3e}");
    // 0.5%: the requirement. Leapfrog keeps a shadow energy within about
    // (ωΔt)²/8 of the true one for each excited mode (ωΔt ≈ 0.08 for the
    // fundamental here: 1e-3) and does not drift; 0.5% leaves room for the
    // higher modes the coefficient initial condition excites, not for drift.
    assert!(
        worst < 5e-3,
        "{mass}/{integration}: energy drift {worst:.3e}"
    );
}

#[test]
fn free_vibration_energy_lumped_gauss() {
    check("lumped", "gauss");
}

#[test]
fn free_vibration_energy_consistent_gauss() {
    check("consistent", "gauss");
}

#[test]
fn free_vibration_energy_lumped_nodal() {
    check("lumped", "nodal");
}
