//! Newton–Raphson on a plastic notched plate: quadratic convergence with the
//! consistent tangent (the property that makes the exact Johnson–Cook
//! tangent worth having; Simo & Taylor 1985, "Consistent tangent operators
//! for rate-independent elastoplasticity"), and the iteration counts pinned
//! as a regression (as russell/pmsim pin their solver counters).

use cpm::material::{JohnsonCook, JohnsonCookFlow, PointInput, Tangent2};
use cpm::model::Model;
use cpm::physics::momentum::{deformation_gradient, internal_force, PointStates};
use cpm::solver::newton::{Newton, NewtonParams};
use cpm::solver::tangent::Tangent;

/// 20 × 20 mm plate, 4 mm edge notch (0.5 mm wide) at mid-height, clamped
/// at the bottom, top edge pulled by `pull` [m] in y (x free).
fn notched_plate(h: f64, pull: f64) -> Model {
    notched_plate_with(h, pull, "")
}

/// [`notched_plate`] with `discretization` as the `[discretization]` lines.
fn notched_plate_with(h: f64, pull: f64, discretization: &str) -> Model {
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.02, 0.02] }}
notches = [ {{ start = [0.0, 0.01], direction = [1.0, 0.0], length = 0.004, width = 0.0005 }} ]
[particles]
spacing = {h:e}
arrangement = "regular"
[discretization]
{discretization}
[material]
model = "neo_hookean"
density = 7800.0
youngs_modulus = 200.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "fixed"
segment = [[0.0, 0.0], [0.02, 0.0]]
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.02], [0.02, 0.02]]
velocity = [0.0, {pull:e}]
components = "y"
[time]
end = 1.0e-6
"#
    );
    let p = cpm::problem::parse(&text, "notched_plate.toml").expect("valid scene");
    let (mut model, _) = cpm::scene::build(&p, false).expect("scene builds");
    model.material = Box::new(steel());
    model
}

/// Elastic–linear-hardening J2 (JC with n = 1, C = 0, room temperature):
/// A = 300 MPa, B = 1 GPa. n = 1 keeps the hardening slope finite at first
/// yield, so the return map is smooth on each branch.
fn steel() -> JohnsonCook {
    JohnsonCook::new(
        7800.0,
        200.0e9,
        0.3,
        JohnsonCookFlow {
            a: 300.0e6,
            b: 1.0e9,
            n: 1.0,
            c: 0.0,
            m: 1.0,
            ref_rate: 1.0,
            t_room: 293.0,
            t_melt: 1800.0,
        },
    )
    .expect("valid parameters")
}

fn observed_orders(r: &[f64]) -> Vec<f64> {
    (1..r.len().saturating_sub(1))
        .map(|k| (r[k + 1] / r[k]).ln() / (r[k] / r[k - 1]).ln())
        .collect()
}

/// The pinned regression: Newton iterations (solves) of each of the four
/// load steps of the notched plate at the default tolerance, no cut-backs.
/// The top-edge pull of the four-step runs (46 µm: with the cut-cell
/// quadrature 40 µm left the first step just elastic, 0 of 8352 points
/// yielding, where the stair-cased rule, which integrated a ragged notch,
/// had 2; at 46 µm 13 yield and Cholesky and LU take the same iterations).
const PULL: f64 = 4.6e-5;

const ITERATIONS: [usize; 4] = [3, 5, 8, 8];

/// Newton on the notched plate (h = 0.5 mm, pull 46 µm) in four load steps
/// at the default tolerance: the set-up shared by the regression tests.
fn four_step_newton() -> Newton<cpm::model::Model> {
    let model = notched_plate(0.5e-3, PULL);
    let n = model.n();
    let params = NewtonParams {
        load_steps: 4,
        ..Default::default()
    };
    Newton::new(model, vec![[0.0; 2]; n], params).expect("set-up")
}

#[test]
fn notched_plate_converges_quadratically() {
    let mut s = four_step_newton();
    let mut plastic = Vec::new();
    s.solve_with(|s| {
        let np = s.model.rule.len();
        plastic.push(
            (0..np)
                .filter(|&g| JohnsonCook::eqps(&s.history()[5 * g..5 * g + 5]) > 0.0)
                .count(),
        );
    })
    .expect("converges");
    let st = &s.stats;
    for rec in &st.iterations {
        eprintln!(
            "step {} attempt {} λ {:.3} k {} r {:.3e} scale {:.3e} |du| {:.3e}",
            rec.step, rec.attempt, rec.load, rec.iteration, rec.residual, rec.scale, rec.increment
        );
    }
    eprintln!(
        "plastic points per step {plastic:?} of {}",
        s.model.rule.len()
    );
    let counts: Vec<usize> = st.steps.iter().map(|r| r.iterations).collect();
    eprintln!("iterations per step {counts:?}");
    // Observed orders from the residuals above the round-off floor: a
    // residual below 1e-11 of the force scale (≈ 1e5 ε for sums of ~10⁴
    // terms of size |f|) measures round-off, not the iteration, so it is
    // left out of the order estimate (it is still counted as an iteration).
    let floor = |k: usize| {
        1e-11
            * st.iterations
                .iter()
                .filter(|r| r.step == k)
                .map(|r| r.scale)
                .fold(0.0f64, f64::max)
    };
    let all_orders: Vec<Vec<f64>> = (1..=4).map(|k| observed_orders(&st.residuals(k))).collect();
    let orders: Vec<Vec<f64>> = (1..=4)
        .map(|k| {
            let r: Vec<f64> = st
                .residuals(k)
                .into_iter()
                .filter(|&x| x > floor(k))
                .collect();
            observed_orders(&r)
        })
        .collect();
    for (k, o) in all_orders.iter().enumerate() {
        eprintln!("step {}: observed orders (all residuals) {o:?}", k + 1);
        eprintln!(
            "step {}: observed orders above the floor {:?}",
            k + 1,
            orders[k]
        );
    }
    // Every step is plastic and the plastic zone grows: this is the
    // plastic regime the test is about.
    assert!(plastic[0] > 0 && plastic.windows(2).all(|w| w[1] > w[0]));
    // Regression: exact counts (any change to the tangent, the return map,
    // the convergence test or the quadrature shows here first; re-pinned
    // for the cut-cell quadrature, [3, 5, 7, 8] at 40 µm before).
    assert_eq!(counts, ITERATIONS);
    assert_eq!(st.cutbacks, 0);
    assert_eq!(st.numeric_factorisations, ITERATIONS.iter().sum::<usize>());
    assert_eq!(st.symbolic_factorisations, 1);
    // ≤ 8 iterations per step at rtol = 1e-8.
    assert!(counts.iter().all(|&k| k <= 8));
    // Quadratic convergence: the last observed order above the round-off
    // floor, log(r_{k+1}/r_k)/log(r_k/r_{k−1}), is ≥ 1.8 in every plastic
    // step (2 in theory; 0.2 slack for the constant in e_{k+1} ≈ C e_k²,
    // which the three-point estimate does not remove). Measured: 2.62,
    // 2.67, 3.58, 4.29 (at 46 µm with the cut-cell quadrature; 2.06, 1.96,
    // 3.90, 4.16 at 40 µm with the stair-cased one). A last residual below
    // the floor (3e-13 of the scale) would read as a low order: the
    // round-off talking, hence the floor.
    for (k, o) in orders.iter().enumerate() {
        let last = *o.last().expect("at least three residuals above the floor");
        assert!(last >= 1.8, "step {}: orders {o:?}", k + 1);
    }
    // Exact essential conditions: the top edge moved by the full pull.
    let top: Vec<usize> = (0..s.model.n())
        .filter(|&i| s.model.particles[i][1] > 0.02 - 1e-9)
        .collect();
    for &i in &top {
        let uy = s.model.nodal.interpolate(i, &s.u)[1];
        // Round-off of the LU solve: 1e-12 of the pull.
        assert!((uy - PULL).abs() < 1e-12 * PULL + 1e-18, "{uy}");
    }
}

/// K v against central differences of f_int at a plastic state, history
/// fixed: (f_int(u + εv) − f_int(u − εv)) / 2ε = K v + O(ε²).
#[test]
fn tangent_matches_central_differences() {
    let rel = tangent_fd_error(notched_plate(1.0e-3, 2.0e-5));
    // 1e-6: 400× the measured 2.3e-9 (round-off and O(ε²) truncation); a
    // wrong index pair or a missing geometric term in K gives O(1e-2..1).
    assert!(rel < 1e-6, "{rel}");
}

/// The same with the variationally consistent correction (Chen, Hillman &
/// Rüter 2013; non-zero at the notch's cut cells and the boundary): f_int
/// gathers the corrected test gradients, so K_(I,J) = Σ_g w_g ∇̃N_I A ∇N_J
/// is unsymmetric. Measured 2.5e-9; with the plain gradient on K's rows it
/// misses by 7.8e-2.
#[test]
fn chen_hillman_ruter_2013_corrected_tangent_matches_central_differences() {
    let model = notched_plate_with(1.0e-3, 2.0e-5, "correction = \"variational\"");
    assert!(model.transpose.correction.is_some());
    let rel = tangent_fd_error(model);
    // As above: round-off and O(ε²) truncation.
    assert!(rel < 1e-6, "{rel}");
}

/// ‖K v − FD‖/‖K v‖ at a plastic state of the notched plate (see
/// [`tangent_matches_central_differences`]).
fn tangent_fd_error(model: Model) -> f64 {
    let n = model.n();
    let params = NewtonParams {
        load_steps: 2,
        ..Default::default()
    };
    let mut s = Newton::new(model, vec![[0.0; 2]; n], params).expect("set-up");
    s.solve().expect("converges");
    // Step 3: load beyond the committed state without committing, so the
    // points are on the plastic branch of the update (history_old fixed).
    let m = &s.model;
    let u: Vec<[f64; 2]> = s.u.iter().map(|x| [1.2 * x[0], 1.2 * x[1]]).collect();
    let hist = s.history().to_vec();
    let np = m.rule.len();
    let mut scratch = vec![0.0; 5];
    let mut tangents: Vec<Tangent2> = Vec::with_capacity(np);
    let mut yielding = 0;
    for g in 0..np {
        let input = PointInput {
            f: deformation_gradient(&m.rule.shapes, g, &u),
            dt: 0.0,
            temperature: None,
        };
        let (_, a) = m
            .material
            .update_with_tangent(&input, &hist[5 * g..5 * g + 5], &mut scratch)
            .expect("update");
        if scratch[4] > hist[5 * g + 4] {
            yielding += 1;
        }
        tangents.push(a);
    }
    assert!(
        yielding > 10,
        "the state is plastic: {yielding} points yield"
    );
    let mut k = Tangent::new(&m.rule, &m.transpose);
    k.assemble(&m.rule, &m.transpose, &tangents);
    // A smooth direction (a bending-like field) scaled to 1e-3 of |u|.
    let umax = u.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    let v: Vec<[f64; 2]> = m
        .particles
        .iter()
        .map(|x| [(300.0 * x[1]).sin(), (200.0 * x[0]).cos()])
        .collect();
    // ε = 1e-5 |u|: measured ‖K v − FD‖/‖K v‖ = 4.4e-3, 6.5e-4, 1.8e-8, 4.3e-9,
    // 4.3e-8 for ε/|u| = 1e-2 … 1e-6 — the large steps carry points across
    // the yield surface (the return map has a kink there, O(ε) error), the
    // smallest is round-off (ε_mach/ε); 1e-5 sits at the minimum.
    let eps = 1e-5 * umax;
    let force = |sign: f64| {
        let up: Vec<[f64; 2]> = u
            .iter()
            .zip(&v)
            .map(|(a, b)| [a[0] + sign * eps * b[0], a[1] + sign * eps * b[1]])
            .collect();
        let mut hn = hist.clone();
        let mut st = PointStates::default();
        let mut f = vec![[0.0; 2]; n];
        internal_force(
            &m.rule,
            &m.transpose,
            m.material.as_ref(),
            &up,
            0.0,
            None,
            None,
            &hist,
            &mut hn,
            &mut st,
            &mut f,
        )
        .expect("update");
        f
    };
    let (fp, fm) = (force(1.0), force(-1.0));
    let km = k.matrix();
    let (cp, ri, val) = (km.symbolic().col_ptr(), km.symbolic().row_idx(), km.val());
    let mut kv = vec![0.0; 2 * n];
    for c in 0..2 * n {
        for q in cp[c]..cp[c + 1] {
            kv[ri[q]] += val[q] * v[c / 2][c % 2];
        }
    }
    let (mut num, mut den) = (0.0, 0.0);
    for d in 0..2 * n {
        let fd = (fp[d / 2][d % 2] - fm[d / 2][d % 2]) / (2.0 * eps);
        num += (fd - kv[d]).powi(2);
        den += kv[d] * kv[d];
    }
    let rel = (num / den).sqrt();
    eprintln!("relative ‖K v − FD‖ / ‖K v‖ = {rel:.3e} ({yielding} yielding points)");
    rel
}

/// Cut-back: the whole pull in one increment with at most 6 iterations per
/// attempt fails, is rolled back and halved until it converges; the result
/// matches the 4-step run (plasticity is path dependent, but the load is
/// proportional and monotone, so only the discrete path differs).
#[test]
fn cut_back_recovers_a_failed_increment() {
    let model = notched_plate(0.5e-3, PULL);
    let n = model.n();
    let params = NewtonParams {
        load_steps: 1,
        max_iterations: 6,
        ..Default::default()
    };
    let mut s = Newton::new(model, vec![[0.0; 2]; n], params).expect("set-up");
    s.solve().expect("converges after cut-backs");
    let st = &s.stats;
    let subs: Vec<(f64, usize)> = st.steps.iter().map(|r| (r.load, r.iterations)).collect();
    eprintln!("cut-backs {}, sub-increments {subs:?}", st.cutbacks);
    assert!(st.cutbacks > 0);
    assert!((s.load - 1.0).abs() < 1e-14);
    // Regression: rejected attempts pinned.
    assert_eq!(st.cutbacks, CUTBACKS);
    assert_eq!(subs.iter().map(|x| x.1).collect::<Vec<_>>(), SUB_ITERATIONS);
    // Against the default 4-step run: top reaction within 1% (the
    // difference is that of two load paths through a plastic zone;
    // measured 0.09%: 5.685e6 vs 5.679e6 N/m at 46 µm).
    // Top-edge reaction: the y force of rows from boundary[1] is −μ_r (the
    // row sums Σ_I N_I = 1 by the partition of unity).
    let reaction = |s: &Newton<cpm::model::Model>| -> f64 {
        s.model
            .constraints
            .rows()
            .iter()
            .zip(&s.mu)
            .filter(|(r, _)| r.source == 1)
            .map(|(_, m)| -m)
            .sum()
    };
    let mut r4 = four_step_newton();
    r4.solve().expect("converges");
    let (a, b) = (reaction(&s), reaction(&r4));
    eprintln!("reaction: cut-back run {a:.6e} N/m, 4 steps {b:.6e} N/m");
    assert!((a - b).abs() < 0.01 * b.abs(), "{a} vs {b}");
}

/// Rejected attempts of `cut_back_recovers_a_failed_increment`, re-pinned
/// with the cut-cell quadrature and the 46 µm pull (8 with the stair-cased
/// rule at 40 µm; with the saddle-point LU it had been 6: the
/// Cholesky–Uzawa solve turns borderline attempts, converged in exactly the
/// permitted 6 iterations with LU, into 7-iteration failures).
const CUTBACKS: usize = 6;

/// Iterations of its nineteen converged sub-increments (λ = 0.5, 0.625,
/// 0.6875, 0.71875, …, 1: the increment is not enlarged again after a
/// cut-back). Five of them fell from 6 to 5 with the plane-strain
/// Johnson–Cook path, whose tangent keeps the rate-free and rate slopes
/// apart (the 3D core's H − H_rate lost digits near first yield). Two more
/// (the 17th and 18th) fell from 6 to 5 with the faster plane-strain
/// update of 2026-12-18 (issue 17: log strains without eigenvalues, a
/// closed-form first guess): stress and tangent agree with the 3D core to
/// 1.3e-11 / 8.8e-13 (tests/jc_plane_fast.rs), so the difference is which
/// side of the yield surface the last bits put a point at the first
/// iteration (see `ITERATIONS_FINE` in tests/verification_thick_cylinder.rs).
const SUB_ITERATIONS: [usize; 19] = [5, 6, 6, 6, 6, 6, 6, 6, 5, 5, 5, 6, 6, 6, 6, 5, 5, 5, 5];

/// The two linear-solver routes (Cholesky of K + αBᵀB with Uzawa, and LU
/// of the saddle matrix) solve the same Newton iterations: same iteration
/// counts and the same converged displacement to 1e-8 of its size: each
/// step stops at a relative residual ≤ rtol = 1e-8, which determines the
/// converged state only to that order (measured 4.8e-10; both linear
/// solves are accurate to ~1e-14).
#[test]
fn cholesky_uzawa_and_lu_give_the_same_newton_solution() {
    let run = |lu: bool| {
        let mut s = four_step_newton();
        if lu {
            s.force_lu();
        }
        s.solve().expect("converges");
        assert_eq!(s.uses_cholesky(), !lu);
        let counts: Vec<usize> = s.stats.steps.iter().map(|r| r.iterations).collect();
        (s.u.clone(), counts)
    };
    let (uc, kc) = run(false);
    let (ul, kl) = run(true);
    assert_eq!(kc, kl);
    assert_eq!(kc, ITERATIONS.to_vec());
    let norm = uc
        .iter()
        .map(|x| x[0] * x[0] + x[1] * x[1])
        .sum::<f64>()
        .sqrt();
    let diff = uc
        .iter()
        .zip(&ul)
        .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
        .sum::<f64>()
        .sqrt();
    eprintln!("‖u_Cholesky − u_LU‖ / ‖u‖ = {:.2e}", diff / norm);
    assert!(diff < 1e-8 * norm, "{:.3e}", diff / norm);
}

/// The corrected (unsymmetric) tangent's FGMRES solve against LU on the
/// notched plate (the linear-hardening steel, h = 1 mm, the 20 µm pull in
/// one load step): the same displacements and the same Newton iterations
/// on both routes (measured 4 each, the displacements 5e-14 of |u| apart),
/// so the preconditioned Krylov solve is as exact as the direct one for
/// Newton's purposes.
#[test]
fn corrected_tangent_fgmres_matches_lu() {
    let run = |lu: bool| {
        let model = notched_plate_with(1.0e-3, 2.0e-5, "correction = \"variational\"");
        let n = model.n();
        let params = NewtonParams {
            load_steps: 1,
            ..Default::default()
        };
        let mut s = Newton::new(model, vec![[0.0; 2]; n], params).expect("set-up");
        if lu {
            s.force_lu();
        }
        let iterations: Vec<usize> = s
            .solve()
            .expect("converges")
            .steps
            .iter()
            .map(|r| r.iterations)
            .collect();
        (s.u.clone(), iterations)
    };
    let (ug, ig) = run(false);
    let (ul, il) = run(true);
    let umax = ul.iter().map(|x| x[0].hypot(x[1])).fold(0.0, f64::max);
    let diff = ug
        .iter()
        .zip(&ul)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    eprintln!(
        "FGMRES {ig:?} / LU {il:?} iterations; max |u_FGMRES − u_LU| / max |u| = {:.3e}",
        diff / umax
    );
    assert_eq!(ig, il, "iterations FGMRES {ig:?}, LU {il:?}");
    assert!(ig.iter().all(|&k| k <= 6), "{ig:?}");
    // Both stop at Newton's tolerance (1e-8 of the force scale) from the
    // same iterates up to the linear solves' round-off: 1e-8 of |u|.
    assert!(diff < 1e-8 * umax, "{:.3e}", diff / umax);
}
