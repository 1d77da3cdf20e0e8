//! The elastic impactor against the one-dimensional impact of two bars
//! (St-Venant's elastic impact; e.g. Graff, *Wave Motion in Elastic
//! Solids*, §2.4, or Kolsky's split-bar analysis): a bar of impedance
//! Z_b = ρ_b c_b, c_b = √(E_b/ρ_b), length L, striking at v₀ a long body of
//! impedance Z_t = ρ c_d moves its face at
//!
//! ```text
//! v_i = v₀ Z_b / (Z_b + Z_t)
//! ```
//!
//! until the release wave from its free end returns after T = 2L/c_b; for
//! Z_b < Z_t it then leaves with the uniform velocity 2 v_i − v₀ < 0 and
//! no stress, having delivered the impulse 2M (v₀ − v_i). The body is the uniaxial-strain strip of
//! problems/elastic_wave_strip.toml (200 × 8 mm, rollers on the long
//! sides, c_d = √((λ + 2μ)/ρ)), 1 mm, lumped mass.

use cpm::time::Explicit;

const V0: f64 = 20.0;
const E_B: f64 = 150.0e9;
const RHO_B: f64 = 7800.0;
const L: f64 = 0.02;
const W: f64 = 0.008;

fn strip(end: f64) -> cpm::problem::schema::Problem {
    let mass = RHO_B * W * L;
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.2, {W}] }}
[particles]
spacing = 1.0e-3
arrangement = "regular"
[discretization]
mass = "lumped"
[material]
model = "saint_venant_kirchhoff"
density = 7800.0
youngs_modulus = 200.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "roller"
segment = [[0.0, 0.0], [0.2, 0.0]]
[[boundary]]
kind = "roller"
segment = [[0.0, {W}], [0.2, {W}]]
[impactor]
face = [[0.0, 0.0], [0.0, {W}]]
velocity = [{V0}, 0.0]
mass = {mass:e}
elastic = {{ youngs_modulus = {E_B:e}, density = {RHO_B} }}
[time]
end = {end:e}
safety = 0.8
"#
    );
    cpm::problem::parse(&text, "impactor_strip.toml").expect("valid scene")
}

#[test]
fn two_bar_impact_face_velocity_and_rebound() {
    let (e, nu, rho): (f64, f64, f64) = (200.0e9, 0.3, 7800.0);
    let c_d = (e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu)) / rho).sqrt();
    let c_b = (E_B / RHO_B).sqrt();
    let (z_t, z_b) = (rho * c_d, RHO_B * c_b);
    let v_i = V0 * z_b / (z_b + z_t);
    let t_contact = 2.0 * L / c_b;
    let p = strip(1.6 * t_contact);
    let (model, info) = cpm::scene::build(&p, false).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
    let m_strip = match &s.model.mass {
        cpm::solver::mass::Mass::Lumped { m } => m.clone(),
        _ => panic!("the scene is lumped"),
    };
    let bar_mass = RHO_B * W * L;
    let p0 = bar_mass * V0;
    let e0 = 0.5 * bar_mass * V0 * V0;
    let (mut sum, mut count, mut worst_momentum, mut worst_energy) = (0.0, 0usize, 0.0f64, 0.0f64);
    let mut worst_at = 0.0;
    let mut last_contact = 0.0;
    while s.state.step < info.steps {
        s.step().unwrap();
        let t = s.state.time;
        let imp = s.model.impactor.as_ref().unwrap();
        let st = s.state.impactor.as_ref().unwrap();
        if (0.2 * t_contact..0.8 * t_contact).contains(&t) {
            sum += st.v_now;
            count += 1;
        }
        if st.force != 0.0 {
            last_contact = t;
        }
        let strip: f64 = m_strip
            .iter()
            .zip(&s.state.v_now)
            .map(|(m, v)| m * v[0])
            .sum();
        worst_momentum = worst_momentum.max((strip + imp.momentum(st) - p0).abs() / p0);
        let en = &s.state.energies;
        let total = en.kinetic + en.internal + imp.energy(st) + st.penalty_energy;
        if (total - e0).abs() / e0 > worst_energy {
            worst_energy = (total - e0).abs() / e0;
            worst_at = t / t_contact;
        }
    }
    let imp = s.model.impactor.as_ref().unwrap();
    let st = s.state.impactor.as_ref().unwrap();
    let en = &s.state.energies;
    let final_energy =
        ((en.kinetic + en.internal + imp.energy(st) + st.penalty_energy) - e0).abs() / e0;
    let face = sum / count as f64;
    let rebound = imp.momentum(st) / bar_mass;
    eprintln!(
        "c_d {c_d:.1}, c_b {c_b:.1} m/s; bar of {} nodes; face velocity {face:.4} m/s (exact {v_i:.4}, {:+.2}%); last contact at {:.3} T; rebound {rebound:.4} m/s (exact {:.4}, {:+.2}%); momentum error {worst_momentum:.2e}, energy error {worst_energy:.2e} at {worst_at:.3} T, {final_energy:.2e} at the end",
        imp.bar.as_ref().unwrap().masses.len(),
        100.0 * (face / v_i - 1.0),
        last_contact / t_contact,
        2.0 * v_i - V0,
        100.0 * (rebound / (2.0 * v_i - V0) - 1.0),
    );
    // 3%: the penalty contact's compliance (the face runs into the strip
    // over a few steps) and the dispersion of the discrete chain and of
    // the EFG strip ring around the plateau; the mean over 0.2–0.8 T
    // averages the ringing.
    assert!((face / v_i - 1.0).abs() < 0.03, "face {face} vs {v_i}");
    // The release wave ends the contact at T; the penalty spring then
    // unloads its depth F/K_c (~6 µm here) while the faces separate, and
    // the discrete release front is spread over a few nodes: measured
    // 1.22 T, asserted within [1, 1.3] T.
    assert!(
        (1.0..1.3).contains(&(last_contact / t_contact)),
        "last contact at {:.3} T",
        last_contact / t_contact
    );
    // The impulse the bar delivered, M (v₀ − v_end), against 2 M (v₀ − v_i):
    // 5% (measured +3.7%: the contact's tail above and the plateau's +0.8%).
    // The rebound velocity 2 v_i − v₀ itself is a difference of two nearly
    // equal terms and moves by 29% with that (printed, not asserted).
    let impulse = V0 - rebound;
    let exact = 2.0 * (V0 - v_i);
    assert!(
        (impulse / exact - 1.0).abs() < 0.05,
        "impulse {impulse} vs {exact}"
    );
    // Momentum: the penalty forces act in equal and opposite pairs and the
    // rollers only along y, so bar + strip keep p₀ to round-off (sums of
    // ~2000 terms of size p₀: 1e-12, with margin 1e-10).
    assert!(worst_momentum < 1e-10, "{worst_momentum:e}");
    // Energy of the pair (strip kinetic + internal, bar kinetic + spring,
    // penalty), read at tⁿ: central differences conserve a nearby
    // (shadow) energy, and the reading differs from it by O((ωΔt)²) of the
    // high-frequency content the first contact excites (ωΔt up to 1.6 in
    // the chain): measured 2.0% at 0.08 T, asserted 3%; at the end 1%.
    assert!(worst_energy < 0.03, "{worst_energy:e}");
    assert!(final_energy < 0.01, "{final_energy:e}");
}
