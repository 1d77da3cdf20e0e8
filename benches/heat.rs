//! Adaptive IMEX (ARKODE) against a fixed-step explicit baseline at equal
//! error, on the sine-decay scene (problems/heat_sine_decay.toml):
//! `cargo bench --bench heat`. Prints a Markdown table for
//! docs/performance.md.
//!
//! The baseline is forward Euler on the same semi-discrete system (same C,
//! K, b; consistent capacity factored once) at 0.9 of its stability limit
//! 2/λ_max(C⁻¹K): the largest step it can take. Its error is then set by the
//! spatial discretisation and the step; ARKODE's tolerance is lowered until
//! its error is no larger, and the step counts and wall times are compared.

use std::time::Instant;

use cpm::time::heat::{explicit_euler, explicit_stable_step, project, Thermal};
use cpm::verification::{relative_l2, run_to_end};

/// The staggered coupling interval (`heat.coupling_steps`): error of the
/// peak temperature against coupling every step, and cost, on the shear
/// layer coarsened to h = 20 µm.
fn coupling() {
    let mut p =
        cpm::problem::load(std::path::Path::new("problems/shear_layer_diffusive.toml")).unwrap();
    p.particles.spacing = 20e-6;
    println!();
    println!(
        "| coupling_steps | ARKODE steps | factorisations | peak T [K] | peak T error | wall [s] |"
    );
    println!("|---|---|---|---|---|---|");
    let mut reference = None;
    for k in [1usize, 10, 100, 1000] {
        p.heat.coupling_steps = k;
        let w = Instant::now();
        let s = run_to_end(&p);
        let wall = w.elapsed().as_secs_f64();
        let tmax = s
            .thermal
            .point_temperatures()
            .unwrap()
            .iter()
            .fold(0.0f64, |a, &b| a.max(b));
        let r = *reference.get_or_insert(tmax);
        let st = s.thermal.stats().unwrap();
        println!(
            "| {k} | {} | {} | {tmax:.2} | {:+.2e} | {wall:.2} |",
            st.steps,
            st.factorisations,
            (tmax - r) / (r - 313.15)
        );
    }
}

/// Cost of each heat mode on the coarse shear layer: ns per particle-step.
fn modes() {
    println!("| heat mode | wall [s] | ns per particle-step | ratio to off |");
    println!("|---|---|---|---|");
    let mut off_wall = None;
    for (mode, k) in [
        ("off", 10),
        ("adiabatic", 10),
        ("diffusive", 10),
        ("diffusive", 1),
    ] {
        let file = if mode == "diffusive" {
            "diffusive"
        } else {
            "adiabatic"
        };
        let mut p = cpm::problem::load(std::path::Path::new(&format!(
            "problems/shear_layer_{file}.toml"
        )))
        .unwrap();
        p.particles.spacing = 20e-6;
        p.heat.coupling_steps = k;
        if mode == "off" {
            p.heat = Default::default();
        }
        let w = Instant::now();
        let s = run_to_end(&p);
        let wall = w.elapsed().as_secs_f64();
        let (n, steps) = (s.model.n(), s.state.step);
        let base = *off_wall.get_or_insert(wall);
        let label = if mode == "diffusive" {
            format!("diffusive, coupling_steps = {k}")
        } else {
            mode.to_string()
        };
        println!(
            "| {label} | {wall:.2} | {:.0} | {:.2} |",
            wall * 1e9 / (n as f64 * steps as f64),
            wall / base
        );
    }
    println!();
}

fn main() {
    modes();
    coupling();
    let base = cpm::problem::load(std::path::Path::new("problems/heat_sine_decay.toml")).unwrap();
    let t_end = 0.5;
    println!("| h [mm] | particles | explicit: Δt [s] | steps | error | wall [s] | IMEX: rtol | steps | error | wall [s] | step ratio | time ratio |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for h in [0.5e-3, 0.25e-3, 0.125e-3] {
        let mut p = base.clone();
        p.particles.spacing = h;
        let (model, _) = cpm::scene::build(&p, false).unwrap();
        let hm = model.heat.as_ref().unwrap();
        let system = hm.system.clone().unwrap();
        let rho_cp = hm.constants.density * hm.constants.specific_heat;
        let alpha = hm.constants.conductivity / rho_cp;
        let l = 0.01;
        let decay = (-alpha * (std::f64::consts::PI / l).powi(2) * t_end).exp();
        let exact = |x: [f64; 2]| 293.15 + 10.0 * (std::f64::consts::PI * x[0] / l).sin() * decay;
        // Explicit baseline.
        let dt_max = explicit_stable_step(&system).unwrap();
        let steps = (t_end / (0.9 * dt_max)).ceil() as usize;
        let dt = t_end / steps as f64;
        let t_init = project(
            &system,
            &model.rule,
            &model.transpose,
            rho_cp,
            &hm.initial_points,
        )
        .unwrap();
        let mut t = t_init.clone();
        let w0 = Instant::now();
        explicit_euler(&system, &mut t, dt, steps).unwrap();
        let wall_e = w0.elapsed().as_secs_f64();
        let mut tp = vec![0.0; model.rule.len()];
        cpm::physics::heat::interpolate(&model.rule.shapes, &t, &mut tp);
        let err_e = relative_l2(&model.rule, &tp, &exact, 293.15);
        // IMEX: loosest tolerance (decades) whose error is no larger.
        let mut found = None;
        for k in 2..=12 {
            let rtol = 10f64.powi(-k);
            let mut q = p.clone();
            q.heat.rtol = rtol;
            q.heat.atol = rtol;
            let (m2, _) = cpm::scene::build(&q, false).unwrap();
            let w1 = Instant::now();
            let mut th = cpm::time::central_difference::initial_thermal(&m2, 0.0).unwrap();
            th.sync(&m2.rule, &m2.transpose, t_end).unwrap();
            let wall_i = w1.elapsed().as_secs_f64();
            let err_i = relative_l2(&m2.rule, th.point_temperatures().unwrap(), &exact, 293.15);
            if err_i <= err_e * 1.0001 {
                let st = th.stats().unwrap();
                found = Some((rtol, st.steps, err_i, wall_i));
                break;
            }
            drop(th as Thermal);
        }
        let (rtol, si, ei, wi) = found.expect("some tolerance reaches the explicit error");
        println!(
            "| {:.3} | {} | {:.2e} | {} | {:.3e} | {:.3} | {:.0e} | {} | {:.3e} | {:.4} | {:.0} | {:.0} |",
            h * 1e3,
            model.n(),
            dt,
            steps,
            err_e,
            wall_e,
            rtol,
            si,
            ei,
            wi,
            steps as f64 / si as f64,
            wall_e / wi
        );
    }
}
