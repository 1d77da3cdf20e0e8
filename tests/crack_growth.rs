//! Crack initiation and growth (src/fracture/growth.rs, src/time/cracking.rs)
//! on the shipped Kalthoff–Winkler scene, and the rigid impactor
//! (src/physics/impactor.rs).
//!
//! The scenes run coarse (1–2 mm) and short (40–45 µs: the crack initiates
//! at about 25 µs) so the file runs in a few seconds in release mode,
//! except the high-speed band (1 mm, the whole 90 µs, about 6 s: its
//! arrest is the point); the full runs and the spacing study are in
//! docs/validation.md.

use cpm::problem::schema::{Impactor, Problem};
use cpm::time::Explicit;

/// A shipped problem file, loaded as `cpm run` would.
fn shipped(file: &str) -> Problem {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(file);
    cpm::problem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn kalthoff(spacing: f64, end: f64, strength: f64) -> Problem {
    let mut p = shipped("kalthoff_winkler.toml");
    p.particles.spacing = spacing;
    p.time.end = end;
    p.fracture.tensile_strength = Some(strength);
    p
}

fn cracked(s: &Explicit) -> usize {
    s.model.cracks.as_ref().map_or(0, |c| c.len())
}

/// Runs `p` to its end; returns the solver and the worst |balance| over the
/// input from 10 µs on (before, the input is the ramp's first few joules
/// and the ratio is noise).
fn run_with_balance(p: &Problem) -> (Explicit, f64) {
    let (model, info) = cpm::scene::build(p, false).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
    let mut worst = 0.0f64;
    while s.state.step < info.steps {
        s.step().unwrap();
        if s.state.time > 10.0e-6 {
            worst = worst.max(s.state.energies.balance().abs() / s.energy_scale());
        }
    }
    (s, worst)
}

/// The one crack of a one-notch scene and its angle at 10 mm [deg], logged.
fn the_crack(s: &Explicit) -> (&cpm::fracture::Crack, f64) {
    assert_eq!(s.state.grown.len(), 1, "one crack from the one notch");
    let c = &s.state.grown[0];
    let angle = c.angle(10.0e-3);
    eprintln!(
        "crack: t0 {:.2} us, angle {angle:.1} deg, length {:.1} mm, max speed {:.0} m/s, I/II {:?}, rows {:?}",
        c.initiated * 1e6,
        c.length * 1e3,
        c.max_speed,
        c.modes,
        s.state.rebuilt
    );
    (c, angle)
}

/// Rabczuk & Belytschko 2004 (cracking rules): the stress wave of the
/// impact, with the tensile strength 5 GPa (seven times the 0.7 GPa at
/// which the same scene cracks; the elastic material never loses
/// stability), cracks no particle anywhere. The control run at 0.7 GPa
/// shows the check can fail: it cracks particles, all of them near the
/// notch-tip site and none elsewhere.
#[test]
fn rabczuk_belytschko_2004_no_spurious_cracks_below_the_threshold() {
    let quiet = cpm::verification::run_to_end(&kalthoff(2.0e-3, 40.0e-6, 5.0e9));
    assert_eq!(
        cracked(&quiet),
        0,
        "a wave below the threshold cracked particles"
    );
    assert!(quiet.state.grown.is_empty());
    let loud = cpm::verification::run_to_end(&kalthoff(2.0e-3, 40.0e-6, 0.7e9));
    assert!(cracked(&loud) > 0, "the control run cracks nothing");
    // Every cracked particle belongs to the crack grown from the notch tip
    // (50 mm, 25 mm): within its path length of the tip.
    let c = &loud.state.grown[0];
    let set = loud.model.cracks.as_ref().unwrap();
    for &j in &set.particles {
        let x = loud.model.particles[j];
        let r = ((x[0] - 0.05).powi(2) + (x[1] - 0.025).powi(2)).sqrt();
        assert!(
            r <= c.length + 2.0e-3,
            "particle {j} at {x:?} is off the crack"
        );
    }
}

/// Kalthoff & Winkler 1987: at low impact speed the crack leaves the notch
/// tip in mode I at about 70° to the notch axis (experiment; simulations
/// 58–70°, shared/reference/README.md), the band of the issue is ±7°, and
/// runs across the plate. At 1 mm spacing over the whole 90 µs run: the
/// crack initiates after the 20 µs the waves take to load the tip, every
/// cracked particle is mode I, the angle at 10 mm is in the band, the crack
/// grows to at least 50 mm (the straight path to the top edge is
/// 75 mm / sin 70° ≈ 80 mm; two thirds of it), the windowed tip speed (4 µs
/// regression window, defined once a whole window has passed since
/// initiation) stays below the Rayleigh speed 2800 m/s, and the energy
/// balance, with the energy the cuts release, stays within 2% of the input
/// from 10 µs on (before, the input is a few joules and the ratio noise).
#[test]
fn kalthoff_winkler_1987_low_speed_mode_i_crack_at_70_degrees() {
    let (s, worst) = run_with_balance(&kalthoff(1.0e-3, 90.0e-6, 0.7e9));
    let (c, angle) = the_crack(&s);
    eprintln!("worst balance {worst:.2e}");
    assert!(
        c.length >= 50.0e-3,
        "the crack is {:.1} mm long",
        c.length * 1e3
    );
    assert!((angle - 70.0).abs() <= 7.0, "angle {angle:.1} deg");
    assert!(
        c.initiated > 20.0e-6,
        "initiation at {:.1} us",
        c.initiated * 1e6
    );
    assert_eq!(c.modes[1], 0, "mode II particles in a brittle crack");
    assert!(
        c.max_speed > 0.0 && c.max_speed < 2800.0,
        "max speed {:.0} m/s",
        c.max_speed
    );
    assert!(worst <= 0.02, "energy balance {worst:.3e} of the input");
    // The shipped scene's band enrichment removes no material (issue 13):
    // no shape row rebuilt, no integration point dropped.
    assert_eq!(
        (s.state.rebuilt.rows, s.state.rebuilt.dropped),
        (0, 0),
        "rows rebuilt / points dropped"
    );
}

/// The energy balance with cohesive cracks (Wang 2015, the source paper's
/// cohesive law t = t_max (1 − δ/δ_max), G = 22.1 kJ/m²): the work against
/// the crack faces (cohesion and contact) is counted, and the balance
/// K + U + W_faces − W_ext stays within 2% of the input over the run.
#[test]
fn wang_2015_energy_balance_with_cohesive_dissipation() {
    let mut p = kalthoff(1.0e-3, 40.0e-6, 0.7e9);
    p.fracture.cohesion = true;
    p.fracture.cohesive_strength = Some(0.7e9);
    p.fracture.fracture_energy = Some(22.1e3);
    let (s, worst) = run_with_balance(&p);
    assert!(cracked(&s) > 0);
    let faces = s.state.energies.cohesive;
    eprintln!("crack-face work {faces:.3e} J/m, worst balance {worst:.2e}");
    // The faces dissipate: cohesion takes energy out of the body.
    assert!(faces > 0.0, "crack-face work {faces}");
    assert!(worst <= 0.02, "energy balance {worst:.3e} of the input");
}

/// The rigid impactor (penalty contact) on the Kalthoff plate: x-momentum of
/// impactor + plate is conserved (the plate has no x-constraint, the contact
/// forces are equal and opposite), to the rounding of ~1e5 force sums
/// (1e-9 relative); the energy balance including the impactor's kinetic
/// and penalty energies holds within 2%.
#[test]
fn rigid_impactor_conserves_momentum() {
    let mut p = kalthoff(2.0e-3, 40.0e-6, 5.0e9);
    p.boundary.clear();
    p.impactor = Some(Impactor {
        face: [[0.0, 0.0], [0.0, 0.025]],
        velocity: [33.0, 0.0],
        mass: 41.0,
        penalty: 0.25,
        elastic: None,
    });
    let (model, info) = cpm::scene::build(&p, false).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance).unwrap();
    let m_plate = match &s.model.mass {
        cpm::solver::mass::Mass::Lumped { m } => m.clone(),
        _ => panic!("the scene is lumped"),
    };
    let p0 = 41.0 * 33.0;
    let mut worst = 0.0f64;
    while s.state.step < info.steps {
        s.step().unwrap();
        let plate: f64 = m_plate.iter().zip(&s.state.v).map(|(m, v)| m * v[0]).sum();
        let imp = s.state.impactor.as_ref().unwrap();
        worst = worst.max(((plate + 41.0 * imp.v) - p0).abs() / p0);
    }
    let imp = s.state.impactor.as_ref().unwrap();
    eprintln!(
        "impactor v {:.2} m/s, momentum error {worst:.2e}, balance {:.2e}",
        imp.v_now,
        s.state.energies.balance() / s.energy_scale()
    );
    assert!(imp.v_now < 33.0, "the impactor was not slowed");
    assert!(worst <= 1e-9, "momentum error {worst:.3e}");
    assert!((s.state.energies.balance() / s.energy_scale()).abs() <= 0.02);
}

/// The shape rows a grown crack rebuilds stay MLS shape functions of a
/// linear basis (Belytschko, Lu & Gu 1994: linear consistency): every
/// integration point's row reproduces 1 and X, Σ N_I = 1 and
/// Σ N_I X_I = x_g (to 1e-12 relative to ρ, the rounding of sums of ~20
/// terms of a 3×3 inverse), or is dropped whole (all zero), and the
/// dropped count is the one the solver reports. A particle hidden behind
/// the path keeps its slot with N = 0.
#[test]
fn belytschko_1994_rebuilt_rows_keep_linear_consistency() {
    // The cracked-particle representation, whose traction-free cracks cut.
    let mut p = kalthoff(2.0e-3, 60.0e-6, 0.7e9);
    p.fracture.enrichment = cpm::problem::schema::CrackEnrichment::Particle;
    let s = cpm::verification::run_to_end(&p);
    assert!(s.state.rebuilt.rows > 0, "no row was rebuilt");
    let m = &s.model;
    let t = &m.rule.shapes;
    let rho = m.mls.rho;
    let (mut dropped, mut zeros) = (0, 0);
    for g in 0..t.rows() {
        let r = t.range(g);
        if r.clone().all(|e| t.n[e] == 0.0 && t.grad[e] == [0.0, 0.0]) {
            dropped += 1;
            continue;
        }
        let (mut s0, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for e in r.clone() {
            let x = m.particles[t.index[e] as usize];
            s0 += t.n[e];
            sx += t.n[e] * x[0];
            sy += t.n[e] * x[1];
            zeros += usize::from(t.n[e] == 0.0);
        }
        let xg = m.rule.points[g];
        assert!((s0 - 1.0).abs() < 1e-12, "row {g}: sum N = {s0}");
        assert!(
            (sx - xg[0]).abs() < 1e-12 * rho && (sy - xg[1]).abs() < 1e-12 * rho,
            "row {g}: sum N X = ({sx}, {sy}) at {xg:?}"
        );
    }
    assert_eq!(dropped, s.state.rebuilt.dropped, "dropped rows");
    assert!(zeros > 0, "no particle was hidden by the crack");
}

/// Kalthoff & Winkler 1987 at high impact speed (the seed paper, Wang
/// 2015): the notch tip fails by a shear band, a mode-II failure along the
/// notch axis, that arrests inside the plate. problems/kalthoff_winkler_high.toml
/// (50 m/s, provisional C300 Johnson–Cook, adiabatic heating, cohesive
/// growth by loss of stability where ε̄ᵖ ≥ `band_strain`) at 1 mm, the whole
/// 90 µs: the band starts at the notch tip after the waves load it
/// (> 5 µs), every band particle is mode II (45° cut-off of the acoustic
/// tensor), its direction at 10 mm is within the 15° of the notch
/// axis, it arrests (no growth in the last 10 µs; the tip at least 10 mm
/// from the far edge), its speed stays below the shear wave speed
/// c_s = √(μ/ρ) at every growth event, and the energy balance with heating
/// and cohesion holds within 2%. The check can fail: with loss of
/// stability alone (`band_strain` absent) the band crosses the plate at up
/// to 3 230 m/s (docs/validation.md).
#[test]
fn kalthoff_winkler_1987_high_speed_mode_ii_band_along_the_notch_axis_arrests() {
    let p = shipped("kalthoff_winkler_high.toml");
    assert_eq!(p.particles.spacing, 1.0e-3);
    let (s, worst) = run_with_balance(&p);
    let (c, angle) = the_crack(&s);
    // The balance with plastic heating (adiabatic: the plastic work is in
    // the internal work) and the band's cohesive work, within 2%.
    assert!(worst <= 0.02, "energy balance {worst:.3e} of the input");
    assert!(s.state.plastic_work > 0.0);
    assert!(
        c.length >= 10.0e-3,
        "the band is {:.1} mm long",
        c.length * 1e3
    );
    assert!(angle.abs() <= 15.0, "angle {angle:.1} deg");
    assert!(c.initiated > 5.0e-6);
    assert_eq!(c.modes[0], 0, "mode I particles in the band");
    assert_eq!(c.mode, cpm::fracture::Mode::II);
    let last = c.history.last().expect("a grown band has events").0;
    assert!(
        last < s.state.time - 10.0e-6,
        "the band still grew at {:.1} us of {:.1}",
        last * 1e6,
        s.state.time * 1e6
    );
    assert!(c.tip[0] < 0.09, "tip at x = {:.1} mm", c.tip[0] * 1e3);
    let (_, mu) = s.model.material.lame();
    let cs = (mu / s.model.material.density()).sqrt();
    for h in &c.history {
        let v = c.speed(h.0, p.fracture.speed_window);
        assert!(
            v.is_nan() || v < cs,
            "band speed {v:.0} m/s at {:.1} us, above c_s = {cs:.0} m/s",
            h.0 * 1e6
        );
    }
}

/// The source paper's central claim (Wang 2015, after Kalthoff & Winkler
/// 1987): one model gives a brittle mode-I crack at low impact speed and a
/// ductile mode-II band at high speed, with no switch on the failure mode.
/// problems/kalthoff_winkler_full.toml (provisional C300 Johnson–Cook,
/// adiabatic heating, the cohesive law, loss of stability and one
/// non-local tensile criterion, the hoop-stress crack path) run as shipped
/// (16.5 m/s, the whole 120 µs) at 0.5 mm and with only the edge velocity
/// raised to 50 m/s (90 µs) at 1 mm. The check can fail on the path rule:
/// with the shipped spacing of 1 mm the seed-7 crack leaves at 76.9°.
///
/// At 16.5 m/s: a crack started by the stress criterion, every particle
/// mode I, at 70° ± 5° at 10 mm (the experiment's angle), reaching the top
/// edge (y ≥ 99 of 100 mm: across the plate), below the Rayleigh speed at
/// every growth event, no integration point dropped. At 50 m/s: a band
/// started by loss of stability, every particle mode II, within 15° of
/// the notch axis, arrested (no growth in the last 10 µs), below c_s. The
/// energy balance with heating and cohesion holds within 2% in both. The
/// check can fail: without `band_onset_strain` (the local band strain at
/// the notch too) the 50 m/s plate cracks in mode I, the stress criterion
/// being met first (docs/validation.md, "The paper's full model").
#[test]
fn wang_2015_one_kalthoff_model_cracks_at_low_speed_and_bands_at_high_speed() {
    let mut p = shipped("kalthoff_winkler_full.toml");
    assert_eq!(p.particles.spacing, 1.0e-3);
    let edge_speed = |p: &mut Problem, v: Option<f64>| -> f64 {
        match &mut p.boundary[0].kind {
            cpm::problem::schema::BoundaryKind::Velocity { velocity, .. } => {
                if let Some(v) = v {
                    *velocity = [v, 0.0];
                }
                velocity[0]
            }
            k => panic!("the impacted edge is {k:?}"),
        }
    };
    assert_eq!(edge_speed(&mut p, None), 16.5);
    // The low-speed crack at 0.5 mm: with the hoop-stress path its angle at
    // 10 mm varies with the particle seed by 1.9 deg (sd over seeds 7-11)
    // there, against 8.5 deg at 1 mm (docs/validation.md), so the 70 +- 5
    // band is a statement about the model, not about one arrangement.
    p.particles.spacing = 0.5e-3;
    assert_brittle_across(&p, "16.5 m/s");
    edge_speed(&mut p, Some(50.0));
    p.particles.spacing = 1.0e-3;
    p.time.end = 90.0e-6;
    assert_arrested_band(&p, "50 m/s");
}

/// Runs `p` and asserts the low-speed outcome of the full model: one crack,
/// started by the stress criterion, every particle mode I, 70 ± 5° at
/// 10 mm, its tip at the top edge (y ≥ 99 mm), no dropped point, below c_R
/// at every event, energy within 2% from 10 µs on.
fn assert_brittle_across(p: &Problem, label: &str) {
    let (s, worst) = run_with_balance(p);
    let (c, angle) = the_crack(&s);
    assert!(
        worst <= 0.02,
        "{label}: energy balance {worst:.3e} of the input"
    );
    assert!(c.by_stress, "{label}: started by loss of stability");
    assert_eq!(c.mode, cpm::fracture::Mode::I);
    assert_eq!(c.modes[1], 0, "{label}: mode II particles in the crack");
    assert!((angle - 70.0).abs() <= 5.0, "{label}: angle {angle:.1} deg");
    assert!(
        c.tip[1] >= 0.099,
        "{label}: the crack stopped at y = {:.1} mm",
        c.tip[1] * 1e3
    );
    assert_eq!(s.state.rebuilt.dropped, 0, "dropped integration points");
    let (_, cr) = wave_speeds(&s);
    for h in &c.history {
        let v = c.speed(h.0, p.fracture.speed_window);
        assert!(
            v.is_nan() || v < cr,
            "{label}: crack speed {v:.0} m/s above c_R"
        );
    }
}

/// Runs `p` and asserts the high-speed outcome: one mode-II band, started
/// by loss of stability, within 15° of the notch axis, arrested (no growth
/// in the last 10 µs), below c_s at every event, energy within 2%.
fn assert_arrested_band(p: &Problem, label: &str) {
    let (s, worst) = run_with_balance(p);
    let (c, angle) = the_crack(&s);
    assert!(
        worst <= 0.02,
        "{label}: energy balance {worst:.3e} of the input"
    );
    assert!(!c.by_stress, "{label}: started by the stress criterion");
    assert_eq!(c.mode, cpm::fracture::Mode::II);
    assert_eq!(c.modes[0], 0, "{label}: mode I particles in the band");
    assert!(angle.abs() <= 15.0, "{label}: angle {angle:.1} deg");
    let last = c.history.last().expect("a grown band has events").0;
    assert!(
        last < s.state.time - 10.0e-6,
        "{label}: the band still grew at {:.1} us",
        last * 1e6
    );
    let (cs, _) = wave_speeds(&s);
    for h in &c.history {
        let v = c.speed(h.0, p.fracture.speed_window);
        assert!(
            v.is_nan() || v < cs,
            "{label}: band speed {v:.0} m/s above c_s"
        );
    }
}

/// The shear and Rayleigh wave speeds of the model's material (Viktorov's
/// approximation of c_R, within 0.5% for 0 ≤ ν ≤ 0.5).
fn wave_speeds(s: &Explicit) -> (f64, f64) {
    let (lambda, mu) = s.model.material.lame();
    let rho = s.model.material.density();
    let nu = lambda / (2.0 * (lambda + mu));
    let cs = (mu / rho).sqrt();
    (cs, cs * (0.862 + 1.14 * nu) / (1.0 + nu))
}

/// The full model struck by the explicit elastic projectile
/// (problems/kalthoff_winkler_full_projectile.toml, 1 mm): at the
/// experiment's 33 m/s a mode-I crack at 70 ± 5° across the plate, and with
/// only the speed raised to 100 m/s an arrested mode-II band (Kalthoff &
/// Winkler 1987's transition with the impactor the source paper models).
/// It can fail: before the impactor's contact stopped at the face's end
/// points, the 33 m/s crack arrested at 10.6 mm (docs/validation.md).
#[test]
fn kalthoff_winkler_1987_elastic_projectile_cracks_at_33_and_bands_at_100() {
    let mut p = shipped("kalthoff_winkler_full_projectile.toml");
    assert_eq!(p.particles.spacing, 1.0e-3);
    let imp = p.impactor.as_mut().expect("the scene has an impactor");
    assert!(imp.elastic.is_some(), "the projectile is elastic");
    assert_eq!(imp.velocity, [33.0, 0.0]);
    assert_brittle_across(&p, "33 m/s");
    p.impactor.as_mut().unwrap().velocity = [100.0, 0.0];
    p.time.end = 90.0e-6;
    assert_arrested_band(&p, "100 m/s");
}

/// A crack that leaves the plate has no tip inside it any more: every
/// support its path crosses must carry the step, also those ahead of the
/// last segment's direction (src/time/cracking.rs, `enrich_band`). Found on
/// the full-model Kalthoff plate (problems/kalthoff_winkler_full.toml) at
/// 0.5 mm, seed 11: the crack reaches the top edge at 95.4 µs with its last
/// segment turned back towards the impacted side; the edge particles left
/// of the exit were never enriched, the 1 mm opening was smeared over their
/// supports (the shear F_xy of the integration points at the exit grew to
/// 2.4) and the run blew up at 120.4 µs (energy check, 2.2e4 of the
/// input). With them enriched it holds to 135 µs with a worst excess of
/// 2.4e-3. The check runs to 125 µs and asserts the 2% of the issue.
#[test]
fn kalthoff_full_model_stays_balanced_after_the_crack_leaves_the_plate() {
    let mut p = shipped("kalthoff_winkler_full.toml");
    p.particles.spacing = 0.5e-3;
    p.particles.seed = 11;
    p.time.end = 125.0e-6;
    let (s, worst) = run_with_balance(&p);
    let (c, _) = the_crack(&s);
    assert!(
        c.tip[1] >= 0.1,
        "the crack did not leave the plate: tip at ({:.2}, {:.2}) mm",
        c.tip[0] * 1e3,
        c.tip[1] * 1e3
    );
    assert!(
        worst <= 0.02,
        "energy balance {worst:.3e} of the input after the crack left the plate"
    );
}
