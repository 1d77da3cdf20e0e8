//! Plane-strain thick-walled cylinder under internal pressure, elastic–
//! perfectly plastic von Mises: de Souza Neto, Perić & Owen (2008), §7.5.1
//! (Hill 1950), the example pmsim's `tests/test_spo_751_pres_cylin.rs`
//! reproduces: a = 100, b = 200 (here mm → m), E = 210 GPa, ν = 0.3,
//! σ_y = 240 MPa, pressures 0.10, 0.14, 0.18, 0.19 GPa
//! (p₀ = 103.9 MPa, p_lim = 192.1 MPa).
//!
//! Quarter annulus with symmetry rollers on x = 0 and y = 0; the material is
//! `JohnsonCook` with B = 0, C = 0 at room temperature (perfect plasticity;
//! finite strain, but u_b/b < 2·10⁻³, so the small-strain closed form applies
//! to ~10⁻³). The pressure is applied from this test as a dead-load
//! traction p n_in on each chord of the polygonal inner arc (n_in the chord
//! normal pointing into the body), assembled with
//! [`cpm::physics::traction::assemble_traction`] — no `pressure` boundary
//! kind is added to the problem format.

use cpm::analytical::PressurisedCylinder;
use cpm::material::{JohnsonCook, JohnsonCookFlow};
use cpm::physics::traction::assemble_traction;
use cpm::solver::newton::{Newton, NewtonParams};

const A: f64 = 0.1;
const B: f64 = 0.2;
const E: f64 = 210.0e9;
const NU: f64 = 0.3;
const SIGMA_Y: f64 = 240.0e6;
/// Largest pressure (SPO's last point, 99% of p_lim) and the load steps of 10 MPa.
const P_MAX: f64 = 0.19e9;
const STEPS: usize = 19;

fn exact() -> PressurisedCylinder {
    PressurisedCylinder {
        a: A,
        b: B,
        young: E,
        poisson: NU,
        yield_stress: SIGMA_Y,
    }
}

/// Quarter-annulus vertices: outer arc (b, 0) → (0, b) and inner arc
/// (0, a) → (a, 0), vertices at about the spacing h.
fn quarter_annulus(h: f64) -> (Vec<[f64; 2]>, Vec<[[f64; 2]; 2]>) {
    let arc = |r: f64| ((std::f64::consts::FRAC_PI_2 * r / h).ceil() as usize).max(2);
    let (no, ni) = (arc(B), arc(A));
    let mut v = Vec::new();
    for k in 0..=no {
        let t = std::f64::consts::FRAC_PI_2 * k as f64 / no as f64;
        v.push([B * t.cos(), B * t.sin()]);
    }
    let mut inner = Vec::new();
    for k in (0..=ni).rev() {
        let t = std::f64::consts::FRAC_PI_2 * k as f64 / ni as f64;
        inner.push([A * t.cos(), A * t.sin()]);
    }
    // Exact axis points (no round-off off the symmetry lines).
    v[0] = [B, 0.0];
    v[no] = [0.0, B];
    inner[0] = [0.0, A];
    inner[ni] = [A, 0.0];
    let chords = inner.windows(2).map(|w| [w[0], w[1]]).collect();
    v.extend(inner);
    (v, chords)
}

/// (pressure, u_b, plastic integration points) per load step, the number
/// of particles and the Newton iterations per step.
#[allow(clippy::type_complexity)]
fn run(h: f64) -> (Vec<(f64, f64, usize)>, usize, Vec<usize>) {
    let (vertices, chords) = quarter_annulus(h);
    let verts: Vec<String> = vertices
        .iter()
        .map(|p| format!("[{:.17e}, {:.17e}]", p[0], p[1]))
        .collect();
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "polygon", vertices = [{}] }}
symmetry = [ {{ point = [0.0, 0.0], normal = [0.0, -1.0] }}, {{ point = [0.0, 0.0], normal = [-1.0, 0.0] }} ]
[particles]
spacing = {h:e}
arrangement = "regular"
[material]
model = "neo_hookean"
density = 7800.0
youngs_modulus = {E:e}
poisson_ratio = {NU}
[time]
end = 1.0e-6
"#,
        verts.join(", ")
    );
    let p = cpm::problem::parse(&text, "cylinder.toml").expect("valid scene");
    let dom = cpm::scene::domain(&p).expect("geometry");
    let (mut model, _) = cpm::scene::build(&p, false).expect("scene builds");
    model.material = Box::new(
        JohnsonCook::new(
            7800.0,
            E,
            NU,
            JohnsonCookFlow {
                a: SIGMA_Y,
                b: 0.0,
                n: 1.0,
                c: 0.0,
                m: 1.0,
                ref_rate: 1.0,
                t_room: 293.0,
                t_melt: 1800.0,
            },
        )
        .expect("parameters"),
    );
    let n = model.n();
    let mut f_ext = vec![[0.0; 2]; n];
    for c in &chords {
        let t = [c[1][0] - c[0][0], c[1][1] - c[0][1]];
        let l = (t[0] * t[0] + t[1] * t[1]).sqrt();
        // Inner arc runs clockwise (from (0, a) to (a, 0)); the normal
        // (t_y, −t_x)/l then points away from the origin, into the body.
        let nin = [-t[1] / l, t[0] / l];
        let mid = [0.5 * (c[0][0] + c[1][0]), 0.5 * (c[0][1] + c[1][1])];
        let nin = if nin[0] * mid[0] + nin[1] * mid[1] > 0.0 {
            nin
        } else {
            [-nin[0], -nin[1]]
        };
        let force = assemble_traction(
            *c,
            [P_MAX * nin[0], P_MAX * nin[1]],
            h,
            &model.particles,
            &model.grid,
            model.mls,
            &dom,
        )
        .expect("traction");
        for (i, fv) in force {
            f_ext[i as usize][0] += fv[0];
            f_ext[i as usize][1] += fv[1];
        }
    }
    let probe = (0..n)
        .min_by(|&i, &j| {
            let d = |k: usize| (model.particles[k][0] - B).abs() + model.particles[k][1].abs();
            d(i).total_cmp(&d(j))
        })
        .expect("particles");
    let params = NewtonParams {
        load_steps: STEPS,
        ..Default::default()
    };
    let mut s = Newton::new(model, f_ext, params).expect("set-up");
    let mut curve = Vec::new();
    s.solve_with(|s| {
        let plastic = s
            .history()
            .chunks(5)
            .filter(|h| JohnsonCook::eqps(h) > 0.0)
            .count();
        curve.push((
            s.load * P_MAX,
            s.model.nodal.interpolate(probe, &s.u)[0],
            plastic,
        ));
    })
    .expect("converges");
    let counts = s.stats.steps.iter().map(|r| r.iterations).collect();
    (curve, n, counts)
}

/// Newton iterations per load step (10 MPa each) at h = 5 mm: the pinned
/// regression. Elastic steps take 2 (one solve, then a residual at
/// round-off: the JC update of an elastic step is exactly linear in its
/// log strain only to O(ε²), hence not 1); the plastic steps 4–6 (re-pinned
/// with the cut-cell quadrature; the stair-cased one took 3–8). Re-pinned
/// again with the plane-strain Johnson–Cook path (three steps +1): at the
/// first iteration of a load step every point that yielded in the last one
/// sits on the yield surface to round-off (F is unchanged), so whether its
/// tangent is elastic or elasto-plastic is decided by the last bits; the
/// fast path and the 3D core agree to 4e-13 in stress and tangent on this
/// material (checked over 400 states), and both converge quadratically.
/// Re-pinned with the faster plane-strain update of 2026-12-18 (issue 17):
/// the 15th step −1, the 19th +1, for the same reason.
const ITERATIONS_FINE: [usize; STEPS] = [2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 4, 5, 4, 5, 4, 5, 5, 6, 7];

#[test]
fn spo_751_pressurised_cylinder_outer_displacement() {
    let ex = exact();
    eprintln!(
        "p0 = {:.4e} Pa, p_lim = {:.4e} Pa",
        ex.elastic_limit(),
        ex.limit_load()
    );
    let checks = [0.10e9, 0.14e9, 0.18e9, 0.19e9];
    let mut errors = Vec::new();
    let mut values = Vec::new();
    let mut fine_counts = Vec::new();
    for h in [0.01, 0.005, 0.0025] {
        let (curve, n, counts) = run(h);
        eprintln!("h = {h}: {n} particles, iterations per step {counts:?}");
        let first_plastic = curve.iter().find(|c| c.2 > 0).map(|c| c.0);
        eprintln!("  first load step with plastic points: {first_plastic:?}");
        // Elastic limit p₀ = 103.9 MPa: the first load step with a yielded
        // integration point is the one at 100 or 110 MPa, the steps that
        // bracket p₀ within the 10 MPa resolution of the load stepping
        // (the Gauss points nearest the inner radius overshoot σ by ~4%).
        let p_first = first_plastic.expect("the cylinder yields");
        assert!(
            (p_first - ex.elastic_limit()).abs() < 0.01e9,
            "first yield at {p_first:.3e} Pa"
        );
        let mut e = Vec::new();
        let mut v = Vec::new();
        for &pc in &checks {
            let &(p, u, _) = curve
                .iter()
                .find(|(p, _, _)| (p - pc).abs() < 1e-3 * pc)
                .expect("pressure reached");
            let ue = ex.outer_displacement(p).expect("below p_lim");
            let rel = (u - ue) / ue;
            eprintln!("  p = {p:.3e}: u_b = {u:.6e}, exact {ue:.6e}, rel. error {rel:+.3e}");
            e.push(rel.abs());
            v.push(u);
        }
        errors.push(e);
        values.push(v);
        if h == 0.005 {
            fine_counts = counts;
        }
    }
    // Self-convergence over h = 10, 5, 2.5 mm: the change of u_b from 5 to
    // 2.5 mm against the change from 10 to 5 mm. The closed form is not the
    // limit of the discretisation here: it is small-strain and takes
    // σ_zz = (σ_r + σ_θ)/2 in the plastic zone (exact for ν = ½ only), and
    // near p_lim u_b ∝ c² amplifies that (du_b/dp · p/u_b ≈ 7). Measured
    // with the cut-cell quadrature: errors −0.01, +0.06, +0.08% at 0.10
    // GPa; +0.15, +0.16, +0.17% at 0.14; +0.69, +0.62, +0.66% at 0.18;
    // +1.39, +2.23, +2.81% at 0.19 (the stair-cased quadrature gave +0.14,
    // +0.03, +0.18% / … / +10.6, +0.30, +4.78%: not convergent, its
    // agreement at 5 mm was a cancellation). Elastic and moderately plastic
    // loads: the increments at least halve (measured ratios 0.22, 0.14);
    // near the limit load they shrink (measured 0.62 at 0.18, 0.70 at 0.19 GPa).
    for k in 0..checks.len() {
        let d1 = (values[1][k] - values[0][k]).abs();
        let d2 = (values[2][k] - values[1][k]).abs();
        let ratio = d2 / d1;
        eprintln!(
            "p = {:.2e}: increment ratio {ratio:.3} (observed order {:.2})",
            checks[k],
            -ratio.log2()
        );
        let bound = if checks[k] < 0.15e9 { 0.5 } else { 0.8 };
        assert!(
            ratio < bound,
            "p = {}: increments {d1:e}, {d2:e}",
            checks[k]
        );
    }
    let fine = &errors[1];
    // Band at h = 5 mm: 1% of u_b up to 0.18 GPa (94% of p_lim; measured
    // ≤ 0.62%), 3% at 0.19 GPa (measured 2.23%, converging towards the
    // ~3% modelling difference of the closed form described above).
    for k in 0..3 {
        assert!(fine[k] < 0.01, "p = {}: {:.3e}", checks[k], fine[k]);
    }
    assert!(fine[3] < 0.03, "p = 0.19 GPa: {:.3e}", fine[3]);
    assert_eq!(fine_counts, ITERATIONS_FINE);
}

/// The shipped scene (problems/thick_cylinder_plastic.toml: the same
/// cylinder as a problem file, pressure as a `pressure` boundary condition on
/// each inner chord, 19 load steps, quasi-static only) reproduces Hill's
/// outer-radius displacement at the same band as the h = 5 mm study above:
/// < 1% up to 0.18 GPa, < 3% at 0.19 GPa.
#[test]
fn hill_1950_shipped_problem_file() {
    let p = cpm::problem::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/thick_cylinder_plastic.toml"
    )))
    .unwrap();
    let q = p.quasi_static.clone().unwrap();
    assert!(q.only);
    let (model, _) = cpm::scene::build(&p, false).unwrap();
    let corner = (0..model.n())
        .find(|&i| (model.particles[i][0] - B).abs() < 1e-12 && model.particles[i][1].abs() < 1e-12)
        .expect("a particle at (b, 0)");
    let mut rows = Vec::new();
    let pre = cpm::run::quasi_static_phase(&q, model, |n| {
        let ub = n.model.nodal.interpolate(corner, &n.u)[0];
        rows.push((n.load * P_MAX, ub));
    })
    .unwrap();
    assert_eq!(pre.stats.steps.len(), STEPS);
    for (pr, ub) in rows {
        let exact = exact().outer_displacement(pr).unwrap();
        let err = (ub / exact - 1.0).abs();
        eprintln!(
            "p = {:.3} GPa: u_b = {ub:.6e}, exact {exact:.6e} ({:+.3}%)",
            pr / 1e9,
            100.0 * (ub / exact - 1.0)
        );
        // 3% at 0.19 GPa: see the study above (measured 2.23%).
        let band = if pr > 0.185e9 { 0.03 } else { 0.01 };
        assert!(err < band, "p = {pr:e}: error {err:.3e}");
    }
}
