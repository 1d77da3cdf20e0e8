//! Preload then impact (problems/preload_then_impact.toml): the explicit
//! phase must start in equilibrium with the quasi-static one. With zero
//! impact velocity, the Newton-converged state is an equilibrium of the
//! same discrete internal force, so the first explicit steps see only the
//! residual left by Newton's tolerance: the kinetic energy over the first
//! 100 explicit steps must stay below 1e-6 of the stored elastic energy.

use cpm::problem::schema::BoundaryKind;
use cpm::time::Explicit;

#[test]
fn explicit_phase_starts_in_equilibrium() {
    let mut p = cpm::problem::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/preload_then_impact.toml"
    )))
    .unwrap();
    for b in &mut p.boundary {
        if let BoundaryKind::Velocity { velocity, .. } = &mut b.kind {
            *velocity = [0.0, 0.0];
        }
    }
    let q = p.quasi_static.clone().expect("the scene has a preload");
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let pre = cpm::run::quasi_static_phase(&q, model, |_| {}).unwrap();
    let (model, u, hist, stats) = (pre.model, pre.u, pre.history, pre.stats);
    let iterations: Vec<usize> = stats.steps.iter().map(|s| s.iterations).collect();
    eprintln!("Newton iterations per load step: {iterations:?}");
    // Regression pin of the solver counters (russell/pmsim habit): a change
    // here means the tangent, the tolerance or the scene changed (re-pinned
    // for the cut-cell quadrature of the notch: [2, 2, 3, 4, 4] before).
    assert_eq!(iterations, vec![2, 2, 3, 3, 4]);
    let mut s = Explicit::from_state(
        model,
        info.dt,
        p.time.energy_tolerance,
        Some((u.clone(), hist)),
    )
    .unwrap();
    let stored = s.stored_energy();
    assert!(stored > 0.0);
    // The displacement carried over exactly.
    assert!(s.state.u.iter().zip(&u).all(|(a, b)| a == b));
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        s.step().unwrap();
        worst = worst.max(s.state.energies.kinetic);
    }
    eprintln!(
        "stored {stored:.4e} J/m, max kinetic over 100 steps {worst:.3e} J/m ({:.2e})",
        worst / stored
    );
    assert!(
        worst < 1e-6 * stored,
        "kinetic {worst:e} vs stored {stored:e}"
    );
}
