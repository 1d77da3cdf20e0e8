//! The specialised plane-strain Johnson–Cook update (what
//! `Material::update` / `update_with_tangent` / `stability_tangent` run)
//! against the 3D core with F₃₃ = 1 (`update_plane_via_3d`,
//! `update_plane_with_tangent_via_3d`), the reference implementation:
//! random F, temperatures, rates, elastic and plastic states, histories
//! from plastic paths, the rate kink, repeated eigenvalues (F = I, pure
//! rotations, equal stretches), with and without in-step heating, m = 1
//! and m ≠ 1.
//!
//! # Tolerances (why they are what they are)
//!
//! The two routes differ in the eigen-decomposition (closed form vs
//! Jacobi), in how εⁿ, ln ε̇* and T*ᵐ are evaluated (exp/ln vs `powf`) and
//! in the Newton iterates. Each route stops its return map at
//! |r| ≤ 10⁻¹⁴ q_tr, so the two roots differ by at most
//! δΔγ ≤ 2·10⁻¹⁴ q_tr/(3μ + H) ≤ 2·10⁻¹⁴ q_tr/3μ. Then:
//!
//! * stresses (P, σ, σ_zz): 3μ δΔγ ≤ 2·10⁻¹⁴ q_tr from the return map plus
//!   the eigenvalue round-off of the two routes (λ_a to a few ulps of |b|,
//!   i.e. principal strains to a few ε *absolutely*, mapped to stress by
//!   at most λ + 2μ: this dominates at small strain, where it is ~10⁻¹²
//!   of the stress); tolerance 10⁻¹² S + 64 ε (λ + 2μ)|b| with
//!   S = max(|P|, |σ|, q_tr): a 50× margin over the Newton bound.
//! * energy: |τ|·|δε| ≤ S·10⁻¹⁴; tolerance 10⁻¹² S (same units, J/m³ = Pa).
//! * ε̄ᵖ: δΔγ, where q_tr too is known only to the eigenvalue floor above
//!   (δΔγ += δq_tr/3μ); tolerance (10⁻¹² q_tr + floor)/3μ (50× the Newton
//!   bound) plus 4 ulps of ε̄ᵖ.
//! * Δwᵖ = Δγσ_y: σ_y δΔγ + Δγ δσ_y; tolerance 10⁻¹² (q_tr²/3μ + Δwᵖ)
//!   + q_tr δΔγ.
//! * C_p⁻¹ (in-plane, zz): ∂C_p⁻¹/∂Δγ ~ 2√(3/2) |C_p⁻¹| per unit Δγ:
//!   tolerance 10⁻¹² |C_p⁻¹|(1 + q_tr/3μ·…) taken as 10⁻¹² max|C_p⁻¹|
//!   (q_tr/3μ < 0.03 here, so the Newton part is ≤ 10⁻¹⁵); elastic steps
//!   copy the history, bit for bit in both routes, checked exactly.
//! * tangent A: 10⁻¹² |A| for round-off plus the root's sensitivity. A
//!   depends on where each route's Newton stopped only through
//!   c₂ = 6μ²(Δγ/q_tr − (1 − s_q)/(3μ + H(Δγ))) (a = 1 − 3μΔγ/q_tr moves
//!   A by ≤ 6μ² δΔγ/q_tr ≈ 10⁻¹³ μ, inside the 10⁻¹²): the test evaluates
//!   c₂ at both routes' Δγ from the public flow-stress derivatives and
//!   allows |Δc₂| times a bound G on |∂A/∂c₂|. Near first yield (Δγ ~
//!   10⁻³⁰, H ~ nBΔγⁿ⁻¹) the two roots may differ *relatively* by a lot
//!   while both meet |r| ≤ 10⁻¹⁴ q_tr; this is where that term matters.
//!
//! A point at the yield surface may be elastic in one route and barely
//! plastic in the other (q_tr = σ_y to round-off); there Δγ must be below
//! the Newton resolution 10⁻¹² q_tr/3μ, and the other checks still apply.

use cpm::material::tensor3::von_mises;
use cpm::material::{JohnsonCook, JohnsonCookFlow, Material, PointInput, PointOutput, Tangent2};

const T_ROOM: f64 = 293.0;

/// splitmix64: a reproducible stream without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[((self.next() * v.len() as f64) as usize).min(v.len() - 1)]
    }
}

fn model(m: f64, heating: f64) -> JohnsonCook {
    let flow = JohnsonCookFlow {
        a: 1.5e9,
        b: 0.5e9,
        n: 0.3,
        c: 0.015,
        m,
        ref_rate: 1.0,
        t_room: T_ROOM,
        t_melt: 1800.0,
    };
    let mut jc = JohnsonCook::new(8000.0, 190e9, 0.3, flow).unwrap();
    // β/(ρ c_p) of the Kalthoff scene: 0.9/(8000 · 445) K m³/J.
    jc.heating = heating;
    jc
}

fn rot(theta: f64, f: [f64; 4]) -> [f64; 4] {
    let (s, c) = theta.sin_cos();
    [
        c * f[0] - s * f[2],
        c * f[1] - s * f[3],
        s * f[0] + c * f[2],
        s * f[1] + c * f[3],
    ]
}

/// R U with U symmetric, eigenvalues exp(e1), exp(e2) along angle phi.
fn stretch(theta: f64, phi: f64, e1: f64, e2: f64) -> [f64; 4] {
    let (s, c) = phi.sin_cos();
    let (l1, l2) = (e1.exp(), e2.exp());
    let u = [
        c * c * l1 + s * s * l2,
        c * s * (l1 - l2),
        c * s * (l1 - l2),
        s * s * l1 + c * c * l2,
    ];
    rot(theta, u)
}

fn inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, x| a.max(x.abs()))
}

struct Worst {
    stress: f64,
    tangent: f64,
    cases: usize,
    plastic: usize,
    rate_branch: usize,
    mixed: usize,
    kink_sides: usize,
}

/// Compares the two routes at one input (counts into `w`).
fn compare(jc: &JohnsonCook, input: &PointInput, h: &[f64], what: &str, w: &mut Worst) {
    let mut h_ref = [0.0; 5];
    let mut h_fast = [0.0; 5];
    let r = jc.update_plane_via_3d(input, h, &mut h_ref);
    let o = jc.update(input, h, &mut h_fast);
    let (r, o): (PointOutput, PointOutput) = match (r, o) {
        (Ok(r), Ok(o)) => (r, o),
        (Err(a), Err(b)) => {
            assert_eq!(a, b, "{what}: the same error");
            return;
        }
        (a, b) => panic!("{what}: one route failed: {a:?} vs {b:?}"),
    };
    w.cases += 1;
    let mu = jc.mu;
    let c3 = [
        [r.cauchy[0], r.cauchy[1], 0.0],
        [r.cauchy[2], r.cauchy[3], 0.0],
        [0.0, 0.0, r.sigma_zz],
    ];
    let j = input.f[0] * input.f[3] - input.f[1] * input.f[2];
    let dg_ref = h_ref[4] - h[4];
    let dg_fast = h_fast[4] - h[4];
    // q_tr = q(τ) + 3μΔγ (at the root q(τ) = q_tr − 3μΔγ).
    let q_tr = von_mises(&c3) * j + 3.0 * mu * dg_ref;
    let s = inf(&r.p).max(inf(&r.cauchy)).max(q_tr);
    // Plus the eigenvalue round-off floor: each route gets λ_a to a few ulps
    // of |b| ≤ |F|²|C_p⁻¹|, i.e. strains to a few ε absolutely, which the
    // largest modulus λ + 2μ maps to stress; 64 ε (λ + 2μ)|b| covers it.
    let bmax = inf(&input.f).powi(2) * inf(&h[..4]).max(1.0);
    let floor = 64.0 * f64::EPSILON * (jc.lambda + 2.0 * mu) * bmax;
    let tol_s = 1e-12 * s + floor;
    // The root's uncertainty: the two Newton stops, and q_tr itself known
    // to the same eigenvalue floor (δΔγ = δq_tr/(3μ + H)).
    let dx = (2e-14 * q_tr + floor) / (3.0 * mu);
    let ds = inf(&[
        o.p[0] - r.p[0],
        o.p[1] - r.p[1],
        o.p[2] - r.p[2],
        o.p[3] - r.p[3],
        o.cauchy[0] - r.cauchy[0],
        o.cauchy[1] - r.cauchy[1],
        o.cauchy[2] - r.cauchy[2],
        o.cauchy[3] - r.cauchy[3],
        o.sigma_zz - r.sigma_zz,
    ]);
    assert!(ds <= tol_s, "{what}: stress differs by {ds:e} > {tol_s:e}");
    w.stress = w.stress.max(ds / s);
    assert!(
        (o.energy_density - r.energy_density).abs() <= 1e-12 * s,
        "{what}: energy {} vs {}",
        o.energy_density,
        r.energy_density
    );
    let tol_w = 1e-12 * (q_tr * q_tr / (3.0 * mu) + r.plastic_work.abs()) + q_tr * dx;
    assert!(
        (o.plastic_work - r.plastic_work).abs() <= tol_w,
        "{what}: plastic work {} vs {}",
        o.plastic_work,
        r.plastic_work
    );
    let resolution = (1e-12 * q_tr + floor) / (3.0 * mu);
    assert!(
        (h_fast[4] - h_ref[4]).abs() <= resolution + 4.0 * f64::EPSILON * h_ref[4],
        "{what}: eqps {} vs {} (ε̄ᵖₙ {}, q_tr {q_tr:e}, Δt {:e}, T {:?})",
        h_fast[4],
        h_ref[4],
        h[4],
        input.dt,
        input.temperature
    );
    let cmax = inf(&h_ref[..4]);
    for k in 0..4 {
        assert!(
            (h_fast[k] - h_ref[k]).abs() <= 1e-12 * cmax,
            "{what}: history[{k}] {} vs {}",
            h_fast[k],
            h_ref[k]
        );
    }
    if dg_ref == 0.0 && dg_fast == 0.0 {
        assert_eq!(h_fast, h_ref, "{what}: elastic steps copy the history");
        assert_eq!(o.plastic_work, 0.0);
    } else if dg_ref == 0.0 || dg_fast == 0.0 {
        // At the yield surface to round-off only.
        assert!(
            dg_ref.max(dg_fast) <= resolution,
            "{what}: elastic in one route, Δγ {dg_ref:e} / {dg_fast:e} in the other"
        );
        // The tangent jumps between the elastic and the plastic branch
        // (a finite jump at the yield surface): not comparable here.
        w.mixed += 1;
        return;
    } else {
        w.plastic += 1;
        if input.dt > 0.0 && dg_ref > input.dt * jc.flow.ref_rate {
            w.rate_branch += 1;
        }
    }

    // Tangents: consistent and rate-free (stability), against the 3D core.
    for rate_free in [false, true] {
        let mut h1 = [0.0; 5];
        let mut h2 = [0.0; 5];
        let (_, ar): (PointOutput, Tangent2) = jc
            .update_plane_with_tangent_via_3d(input, h, &mut h1, rate_free)
            .unwrap();
        let af = if rate_free {
            jc.stability_tangent(input, h, &mut h2).unwrap()
        } else {
            let (of, af) = jc.update_with_tangent(input, h, &mut h2).unwrap();
            // The update with the tangent is the update without it.
            assert_eq!(of.p, o.p, "{what}");
            assert_eq!(h2, h_fast, "{what}");
            af
        };
        let amax = ar.iter().flatten().fold(0.0_f64, |a, x| a.max(x.abs()));
        let plastic = dg_ref > 0.0 && dg_fast > 0.0;
        // The root's uncertainty enters A only through
        // c₂ = 6μ²(Δγ/q_tr − (1 − s_q)/(3μ + H)), each route at its own Δγ;
        // the c₂ term of A is bounded by |c₂|·G (G below).
        let sens = if plastic {
            let t = input.temperature.unwrap_or(T_ROOM);
            let c2 = |dg: f64| {
                let (hh, sq, h_free) = slope(jc, h[4], dg, input.dt, t, q_tr);
                let hh = if rate_free { h_free } else { hh };
                6.0 * mu * mu * (dg / q_tr - (1.0 - sq) / (3.0 * mu + hh))
            };
            (c2(dg_ref) - c2(dg_fast)).abs() * geometric_factor(&input.f, h)
        } else {
            0.0
        };
        let tol_a = 1e-12 * amax + sens;
        let dist = |b: &Tangent2| {
            let mut da = 0.0_f64;
            for i in 0..4 {
                for k in 0..4 {
                    da = da.max((af[i][k] - b[i][k]).abs());
                }
            }
            da
        };
        let mut da = dist(&ar);
        // Root on the rate kink (Δγ = ε̇₀Δt to within the root's
        // uncertainty): which one-sided slope each route takes depends on
        // the round-off sign of r(x_k), and the tangent jumps there. Accept
        // either side's reference, obtained by moving the kink by ±p Δt,
        // p = 10× the root's relative uncertainty dx/x_k (dx ≤ (2e-14 q_tr +
        // floor)/(3μ + H_left)), so each moved kink is on a definite side.
        // Moving it changes the slopes H by ≤ 2p relative, hence c₂ by
        // ≤ 6μ²H/(3μ + H)²·2p ≤ min(μ/2, 6μ²/H_left)·2p, times G in A.
        let xk = input.dt * jc.flow.ref_rate;
        let mut tol_side = tol_a;
        if da > tol_a && plastic && input.dt > 0.0 {
            let t = input.temperature.unwrap_or(T_ROOM);
            let h_left = slope(jc, h[4], xk, input.dt, t, q_tr).2;
            let p = 10.0 * (2e-14 * q_tr + floor) / ((3.0 * mu + h_left) * xk);
            if (dg_ref - xk).abs() <= p * xk && p < 1e-3 {
                tol_side = tol_a
                    + (0.5 * mu).min(6.0 * mu * mu / h_left)
                        * 2.0
                        * p
                        * geometric_factor(&input.f, h);
                for sgn in [1.0, -1.0] {
                    let moved = PointInput {
                        dt: input.dt * (1.0 + sgn * p),
                        ..*input
                    };
                    let (_, a_side) = jc
                        .update_plane_with_tangent_via_3d(&moved, h, &mut h1, rate_free)
                        .unwrap();
                    da = da.min(dist(&a_side));
                }
                w.kink_sides += 1;
            }
        }
        assert!(
            da <= tol_side,
            "{what} (rate_free {rate_free}): tangent differs by {da:e} > {tol_side:e} (|A| {amax:e})"
        );
        w.tangent = w.tangent.max(da / amax);
    }
}

/// H = dσ_y/dΔγ along the residual, s_q = ∂σ_y/∂q_tr and H without its
/// viscous part at the end of a step Δγ = `dg` (the 3D core's return-map
/// formulas, from the public flow-stress derivatives).
fn slope(jc: &JohnsonCook, eqps_n: f64, dg: f64, dt: f64, t: f64, q_tr: f64) -> (f64, f64, f64) {
    let k = jc.heating;
    let mu3 = 3.0 * jc.mu;
    let (rate, inv_dt) = if dt > 0.0 {
        (dg / dt, 1.0 / dt)
    } else {
        (0.0, 0.0)
    };
    let fl = jc
        .flow
        .evaluate(eqps_n + dg, rate, t + k * dg * (q_tr - mu3 * dg));
    let h_free = fl.d_eqps + fl.d_temp * k * (q_tr - 2.0 * mu3 * dg);
    (h_free + fl.d_rate * inv_dt, fl.d_temp * k * dg, h_free)
}

/// Bound on |∂A/∂c₂|: the c₂ term is c₂ N̄_a N̄_b d̂ε_bb, with
/// |d̂ε_bb| ≤ |d̂b|/2λ_min ≤ 2|C_p⁻¹||F|/λ_min (2×2 sums) and dP = Q d̂τ Qᵀ
/// F⁻ᵀ adding |F⁻¹|; 16|C_p⁻¹|∞|F|∞|F⁻¹|∞/λ_min covers the index sums.
fn geometric_factor(f: &[f64; 4], h: &[f64]) -> f64 {
    let c = [[h[0], h[2]], [h[2], h[1]]];
    // b = F C Fᵀ (in-plane)
    let fm = [[f[0], f[1]], [f[2], f[3]]];
    let mut b = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            for k in 0..2 {
                for l in 0..2 {
                    b[i][j] += fm[i][k] * c[k][l] * fm[j][l];
                }
            }
        }
    }
    let mean = 0.5 * (b[0][0] + b[1][1]);
    let rad = (0.25 * (b[0][0] - b[1][1]).powi(2) + b[0][1] * b[0][1]).sqrt();
    let lmin = (mean - rad).min(h[3]);
    let j = f[0] * f[3] - f[1] * f[2];
    16.0 * inf(&h[..4]) * inf(f) * (inf(f) / j) / lmin
}

/// A history after a few random plane-strain plastic steps (3D core).
fn plastic_history(jc: &JohnsonCook, rng: &mut Rng) -> [f64; 5] {
    let mut h = [0.0; 5];
    jc.init_history(&mut h);
    let steps = 1 + (rng.next() * 4.0) as usize;
    let mut acc = [0.0_f64; 3];
    for _ in 0..steps {
        acc[0] += rng.range(-0.03, 0.03);
        acc[1] += rng.range(-0.03, 0.03);
        acc[2] += rng.range(-0.5, 0.5);
        let f = stretch(rng.range(-3.0, 3.0), acc[2], acc[0], acc[1]);
        let input = PointInput {
            f,
            dt: 1e-6,
            temperature: Some(rng.range(T_ROOM, 900.0)),
        };
        let mut hn = [0.0; 5];
        jc.update_plane_via_3d(&input, &h, &mut hn).unwrap();
        h = hn;
    }
    h
}

#[test]
fn plane_fast_path_agrees_with_the_3d_core() {
    let mut rng = Rng(0x005e_ed17);
    let mut w = Worst {
        stress: 0.0,
        tangent: 0.0,
        cases: 0,
        plastic: 0,
        rate_branch: 0,
        mixed: 0,
        kink_sides: 0,
    };
    let temps = [
        None,
        Some(T_ROOM),
        Some(250.0),
        Some(600.0),
        Some(1200.0),
        Some(1799.0),
        Some(2000.0),
    ];
    let dts = [0.0, 1e-9, 1e-8, 1e-7, 1e-6, 1e-4, 1.0];
    for (m_exp, heating) in [(1.0, 0.0), (0.8, 0.0), (1.0, 2.5e-7), (1.3, 2.5e-7)] {
        let jc = model(m_exp, heating);
        let mut virgin = [0.0; 5];
        jc.init_history(&mut virgin);
        // Random states: virgin and pre-strained histories, F from elastic
        // (1e-4) to strongly plastic (0.1) principal log-stretches.
        for i in 0..400 {
            let h = if i % 3 == 0 {
                virgin
            } else {
                plastic_history(&jc, &mut rng)
            };
            let mag = rng.pick(&[1e-4, 3e-3, 8e-3, 2e-2, 0.1]);
            let f = stretch(
                rng.range(-3.2, 3.2),
                rng.range(-3.2, 3.2),
                rng.range(-mag, mag),
                rng.range(-mag, mag),
            );
            let input = PointInput {
                f,
                dt: rng.pick(&dts),
                temperature: rng.pick(&temps),
            };
            compare(
                &jc,
                &input,
                &h,
                &format!("random {i} (m {m_exp}, κ {heating})"),
                &mut w,
            );
        }
        // Repeated eigenvalues: F = I, pure rotations, equal in-plane
        // stretches (also equal to the out-of-plane one when C_p⁻¹ = I),
        // with virgin and plastic histories.
        let h_pl = plastic_history(&jc, &mut rng);
        for h in [virgin, h_pl] {
            for theta in [0.0, 0.7, -2.9, std::f64::consts::FRAC_PI_2] {
                for l in [0.0_f64, 1e-3, 0.01, -0.01, 0.05] {
                    for dt in [0.0, 1e-6] {
                        let f = rot(theta, [l.exp(), 0.0, 0.0, l.exp()]);
                        let input = PointInput {
                            f,
                            dt,
                            temperature: Some(600.0),
                        };
                        compare(
                            &jc,
                            &input,
                            &h,
                            &format!("equal stretch {l} rot {theta}"),
                            &mut w,
                        );
                    }
                }
            }
        }
        // The rate kink: the root exactly at Δγ = ε̇₀Δt and just either side.
        for &delta in &[1e-12, 1e-6, 1e-2, 0.3] {
            // q_tr = 2√3 μ l for ε = (l, −l, 0): overstress δ at the virgin state.
            let l = 1.5e9 * (1.0 + delta) / (2.0 * 3f64.sqrt() * jc.mu);
            let f = [l.exp(), 0.0, 0.0, (-l).exp()];
            let input0 = PointInput {
                f,
                dt: 0.0,
                temperature: Some(T_ROOM),
            };
            let mut hn = [0.0; 5];
            jc.update_plane_via_3d(&input0, &virgin, &mut hn).unwrap();
            let g_ri = hn[4];
            assert!(g_ri > 0.0);
            for dt in [g_ri, g_ri * (1.0 + 1e-9), g_ri * (1.0 - 1e-9), g_ri * 2.0] {
                let input = PointInput { dt, ..input0 };
                compare(
                    &jc,
                    &input,
                    &virgin,
                    &format!("kink δ {delta} dt {dt:e}"),
                    &mut w,
                );
            }
        }
    }
    println!(
        "{} cases ({} plastic, {} on the rate branch, {} at the yield surface, {} tangents on the kink): worst stress {:.2e} of S, worst tangent {:.2e} of |A|",
        w.cases, w.plastic, w.rate_branch, w.mixed, w.kink_sides, w.stress, w.tangent
    );
    // The sample must exercise both branches and elastic states.
    assert!(w.plastic > 300 && w.rate_branch > 100 && w.cases - w.plastic > 200);
}

/// Invalid inputs give the same typed errors in both routes.
#[test]
fn plane_fast_path_errors_match() {
    let jc = model(1.0, 0.0);
    let mut h = [0.0; 5];
    jc.init_history(&mut h);
    let ok = [1.01, 0.0, 0.0, 0.99];
    for (f, dt, t) in [
        ([1.0, 0.0, 0.0, -1.0], 1e-6, Some(T_ROOM)),
        ([0.0, 0.0, 0.0, 0.0], 1e-6, Some(T_ROOM)),
        ([f64::NAN, 0.0, 0.0, 1.0], 1e-6, Some(T_ROOM)),
        (ok, -1.0, Some(T_ROOM)),
        (ok, f64::NAN, Some(T_ROOM)),
        (ok, 1e-6, Some(f64::INFINITY)),
    ] {
        let input = PointInput {
            f,
            dt,
            temperature: t,
        };
        let mut h1 = [0.0; 5];
        let mut h2 = [0.0; 5];
        let a = jc.update_plane_via_3d(&input, &h, &mut h1).unwrap_err();
        let b = jc.update(&input, &h, &mut h2).unwrap_err();
        // NaN payloads compare unequal: compare the rendered messages.
        assert_eq!(a.to_string(), b.to_string());
    }
    let mut short = [0.0; 4];
    assert!(jc
        .update(
            &PointInput {
                f: ok,
                dt: 1e-6,
                temperature: None
            },
            &h,
            &mut short
        )
        .is_err());
    assert!(jc
        .update(
            &PointInput {
                f: ok,
                dt: 1e-6,
                temperature: None
            },
            &h[..4],
            &mut [0.0; 5]
        )
        .is_err());
}
