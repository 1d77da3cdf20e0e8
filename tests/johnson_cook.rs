//! Johnson–Cook finite-strain J2: flow stress, return map, consistent
//! tangent, drivers. Constants are placeholders (not any particular steel).
// Index loops mirror the tensor index notation of the checks.
#![allow(clippy::needless_range_loop)]

use cpm::material::driver::{simple_shear, uniaxial_stress};
use cpm::material::johnson_cook::{half_log_divided_difference, State3, EQPS_FLOOR};
use cpm::material::tensor3::{arr, mat, von_mises, Tangent3, M3};
use cpm::material::{
    fd_tangent, JohnsonCook, JohnsonCookFlow, Material, NeoHookean, PointInput,
    SaintVenantKirchhoff, Tangent2, FD_TANGENT_STEP,
};

const T_ROOM: f64 = 293.0;

/// a·b, a·bᵀ, aᵀ·b and det a of row-major 3×3 arrays (via nalgebra).
fn mul(a: &M3, b: &M3) -> M3 {
    arr(&(mat(a) * mat(b)))
}
fn mul_nt(a: &M3, b: &M3) -> M3 {
    arr(&(mat(a) * mat(b).transpose()))
}
fn mul_tn(a: &M3, b: &M3) -> M3 {
    arr(&(mat(a).transpose() * mat(b)))
}
fn det(a: &M3) -> f64 {
    mat(a).determinant()
}

fn flow() -> JohnsonCookFlow {
    JohnsonCookFlow {
        a: 1.5e9,
        b: 0.5e9,
        n: 0.3,
        c: 0.015,
        m: 1.0,
        ref_rate: 1.0,
        t_room: T_ROOM,
        t_melt: 1800.0,
    }
}

fn model() -> JohnsonCook {
    JohnsonCook::new(8000.0, 190e9, 0.3, flow()).unwrap()
}

/// Rotation by `angle` about the unit axis along `axis` (Rodrigues).
fn rotation(axis: [f64; 3], angle: f64) -> M3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|v| v / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

/// Fourth-order central differences of the 3D return map, history fixed:
/// (−P(F+2h) + 8P(F+h) − 8P(F−h) + P(F−2h)) / 12h, truncation O(h⁴).
/// (Second order is not enough right after first yield: σ_y‴ ∝ ε̄ᵖⁿ⁻³ is
/// ~1e19 Pa at ε̄ᵖ ~ 1e-4, giving an h²-error of ~1e-6 of the modulus.)
fn fd3(m: &JohnsonCook, f: &M3, dt: f64, t: f64, s: &State3, h: f64) -> Tangent3 {
    let mut a = [[0.0; 9]; 9];
    let p_at = |k: usize, l: usize, d: f64| {
        let mut g = *f;
        g[k][l] += d;
        m.update3(&g, dt, t, s).unwrap().p
    };
    for k in 0..3 {
        for l in 0..3 {
            let (p2, p1, m1, m2) = (
                p_at(k, l, 2.0 * h),
                p_at(k, l, h),
                p_at(k, l, -h),
                p_at(k, l, -2.0 * h),
            );
            for i in 0..3 {
                for j in 0..3 {
                    a[3 * i + j][3 * k + l] =
                        (-p2[i][j] + 8.0 * p1[i][j] - 8.0 * m1[i][j] + m2[i][j]) / (12.0 * h);
                }
            }
        }
    }
    a
}

/// max |a − b| / max |b| over all entries.
fn rel_err<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> f64 {
    let mut num = 0.0_f64;
    let mut den = 0.0_f64;
    for i in 0..N {
        for j in 0..N {
            num = num.max((a[i][j] - b[i][j]).abs());
            den = den.max(b[i][j].abs());
        }
    }
    num / den
}

fn m3_rel(a: &M3, b: &M3) -> f64 {
    rel_err(a, b)
}

/// A 3D path from the virgin state to ε̄ᵖ ≈ 0.5 (stretch + shear), returning
/// the last F and the state before the last step.
fn large_strain_state(m: &JohnsonCook) -> (M3, State3) {
    let mut s = State3::default();
    let mut f = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let steps = 200;
    let mut prev = s;
    for i in 1..=steps {
        let x = i as f64 / steps as f64;
        f = [
            [1.0 + 0.4 * x, 0.55 * x, 0.05 * x],
            [0.02 * x, 1.0 / (1.0 + 0.4 * x), 0.0],
            [0.03 * x, 0.0, 1.0 - 0.02 * x],
        ];
        prev = s;
        s = m.update3(&f, 1e-6, 600.0, &s).unwrap().state;
    }
    assert!(s.eqps > 0.4 && s.eqps < 0.7, "eqps {}", s.eqps);
    (f, prev)
}

// ---------------------------------------------------------------- flow

/// Rate clipping, continuity at ε̇* = 1, T* clipping, finite slope at 0.
/// Tolerances: 1e-15 relative = a few ulps (closed-form expressions).
#[test]
fn flow_stress_properties() {
    let fl = flow();
    let s_static = fl.flow_stress(0.1, 0.0, T_ROOM);
    assert!((s_static - (1.5e9 + 0.5e9 * 0.1_f64.powf(0.3))).abs() < 1e-15 * s_static * 4.0);
    // Below the reference rate: the static curve exactly.
    assert_eq!(fl.flow_stress(0.1, 1e-6, T_ROOM), s_static);
    assert_eq!(fl.flow_stress(0.1, 1.0, T_ROOM), s_static);
    // Continuous through ε̇* = 1: the jump over a 1e-12 step is
    // C ln(1 + 1e-12) = 1.5e-14 relative, plus round-off: bound 1e-13.
    let above = fl.flow_stress(0.1, 1.0 + 1e-12, T_ROOM);
    assert!((above - s_static).abs() <= 1e-13 * s_static);
    // Above: the JC factor.
    let s5 = fl.flow_stress(0.1, 1e5, T_ROOM);
    assert!((s5 / s_static - (1.0 + 0.015 * 1e5_f64.ln())).abs() < 1e-15 * 4.0);
    // Temperature: clipped to [0, 1].
    assert_eq!(fl.flow_stress(0.1, 0.0, 100.0), s_static);
    assert_eq!(fl.flow_stress(0.1, 0.0, 5000.0), 0.0);
    let t600 = 1.0 - (600.0 - 293.0) / (1800.0 - 293.0);
    assert!((fl.flow_stress(0.1, 0.0, 600.0) / s_static - t600).abs() < 1e-15 * 4.0);
    // Slope at ε̄ᵖ = 0 is finite (floored), the value is not floored.
    let e0 = fl.evaluate(0.0, 0.0, T_ROOM);
    assert_eq!(e0.value, 1.5e9);
    assert!(e0.d_eqps.is_finite() && e0.d_eqps > 1e15);
    let ef = fl.evaluate(EQPS_FLOOR, 0.0, T_ROOM);
    assert_eq!(e0.d_eqps, ef.d_eqps);
    // Above the floor the slope is the exact one (1e-15: a few ulps).
    let e1 = fl.evaluate(1e-20, 0.0, T_ROOM);
    let exact = 0.3 * 0.5e9 * 1e-20_f64.powf(-0.7);
    assert!((e1.d_eqps - exact).abs() < 1e-15 * 4.0 * exact);
    // Rate slope: one-sided (0 below, C σ_s/ε̄̇ᵖ above).
    assert_eq!(fl.evaluate(0.1, 0.5, T_ROOM).d_rate, 0.0);
    let d = fl.evaluate(0.1, 10.0, T_ROOM).d_rate;
    assert!((d - 0.015 * s_static / 10.0).abs() < 1e-15 * 4.0 * d);
}

/// The divided difference of ½ ln equals its closed form away from
/// coincidence and its limit 1/(2x) at it (1e-15: a few ulps; at u = 1e-8 the
/// neglected series term u⁴/5 is 1e-33).
#[test]
fn half_log_divided_difference_limit() {
    let (x, y) = (1.3_f64, 0.7_f64);
    let g = half_log_divided_difference(x, y);
    assert!((g - (x.ln() - y.ln()) / (2.0 * (x - y))).abs() < 1e-15);
    assert_eq!(half_log_divided_difference(1.1, 1.1), 1.0 / 2.2);
    let g = half_log_divided_difference(1.1 * (1.0 + 2e-8), 1.1);
    assert!((g - 1.0 / 2.2 / (1.0 + 1e-8)).abs() < 1e-15);
}

// ---------------------------------------------------------------- uniaxial

/// Uniaxial stress at four rates and two temperatures.
///
/// The model's yield condition is q(τ) = σ_y(ε̄ᵖ, ε̄̇ᵖ, T) in the Kirchhoff
/// stress τ = Jσ; in uniaxial stress τ = diag(τ_xx, 0, 0) so q(τ) = J σ_xx.
/// J = J_e = exp(tr ε_e) = exp(τ_xx/3K) ≈ 1 + 0.4 % here (plastic flow is
/// isochoric, the elastic volume change is not), so the Cauchy σ_xx itself
/// differs from σ_y by ≈ σ_y/3K ≈ 0.4 %: the comparison is J σ_xx vs σ_y.
///
/// (a) J σ_xx = σ_y(ε̄ᵖ, ε̄̇ᵖ_step, T) at every plastic step to 1e-10: only
///     the return-map (1e-14) and lateral-Newton (1e-12) tolerances enter.
/// (b) J σ_xx = σ_y(ε̄ᵖ, ε̇_applied, T) within 0.1 % once ε̄ᵖ ≥ 0.01: the
///     plastic rate differs from the applied one by the elastic part,
///     ε̄̇ᵖ ≈ ε̇/(1 + H/E), which changes σ_y by ≈ C·H/E (≤ 4e-4 at ε̄ᵖ ≥ 0.01,
///     H = nBε̄ᵖⁿ⁻¹ ≤ 5 GPa); before ε̄ᵖ = 0.01 the elastic-plastic transition
///     (the rate term building up) is not the JC steady state.
#[test]
fn uniaxial_matches_jc_flow_stress() {
    let m = model();
    let fl = flow();
    for &rate in &[1e-3, 1.0, 1e3, 1e5] {
        for &temp in &[T_ROOM, 600.0] {
            let rows = uniaxial_stress(&m, rate, temp, 0.4, 800).unwrap();
            let (mut ea, mut eb, mut ec, mut elat) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
            for r in rows.iter().filter(|r| r.eqps > 0.0) {
                let tau = r.j * r.cauchy_xx;
                let sy = fl.flow_stress(r.eqps, r.eqps_rate, temp);
                ea = ea.max((tau - sy).abs() / sy);
                ea = ea.max((r.kirchhoff_mises - sy).abs() / sy);
                elat = elat.max(r.cauchy[1][1].abs().max(r.cauchy[2][2].abs()) / sy);
                if r.eqps >= 0.01 {
                    let sy_nom = fl.flow_stress(r.eqps, rate, temp);
                    eb = eb.max((tau - sy_nom).abs() / sy_nom);
                    ec = ec.max((r.cauchy_xx - sy_nom).abs() / sy_nom);
                }
            }
            let last = rows.last().unwrap();
            println!(
                "rate {rate:8.0e} T {temp:5.0}: eqps_end {:.4} σ_xx_end {:.4e} | \
                 |Jσ−σy(ε̇p)| {ea:.2e}  |Jσ−σy(ε̇)| {eb:.2e}  (Cauchy σ vs σy(ε̇): {ec:.2e})  \
                 lateral σ {elat:.1e}  Wp {:.4e}",
                last.eqps, last.cauchy_xx, last.plastic_work
            );
            assert!(last.eqps > 0.35, "plastic flow along the path");
            assert!(ea < 1e-10, "consistency {ea}");
            assert!(elat < 1e-10, "lateral stress {elat}");
            assert!(eb < 1e-3, "JC flow stress at the applied rate {eb}");
            // Plastic work: ∫σ_y dε̄ᵖ (trapezoid over the rows agrees to
            // O(Δε̄ᵖ² σ_y'') ≪ 1e-3 of Wᵖ, the model uses end-of-step σ_y).
            let mut w = 0.0;
            for p in rows.windows(2) {
                w += 0.5 * (p[0].kirchhoff_mises + p[1].kirchhoff_mises) * (p[1].eqps - p[0].eqps);
            }
            assert!((w - last.plastic_work).abs() < 1e-3 * last.plastic_work);
        }
    }
}

// ---------------------------------------------------------------- tangent

/// 3D consistent tangent vs fourth-order central differences of the return
/// map (h = 2e-6 on F ~ 1: round-off ε|P|/h and, at the onset case with
/// ε̄ᵖ ~ 1e-4, truncation h⁴·P⁽⁵⁾ are both ≈ 1e-10 of the tangent's largest
/// entry ~ λ + 2μ — with h = 1e-5 the onset error is 4e-8, shrinking as h⁴,
/// i.e. it is the FD's, not the tangent's; every perturbed trial state stays
/// on one side of yield and of the rate kink), tolerance 1e-6 of max |A|.
#[test]
fn tangent_3d_matches_fd() {
    let m = model();
    let r1 = rotation([0.3, -0.5, 0.8], 0.7);
    let cp_pl = {
        // A det-1 plastic metric, not aligned with the axes.
        let d = [
            [1.06, 0.0, 0.0],
            [0.0, 1.0 / 1.06 / 0.98, 0.0],
            [0.0, 0.0, 0.98],
        ];
        let r = rotation([1.0, 1.0, 0.2], 0.4);
        mul_nt(&mul(&r, &d), &r)
    };
    let f_pl = [
        [1.04, 0.02, 0.01],
        [0.015, 0.975, -0.01],
        [0.0, 0.005, 0.99],
    ];
    let (f_large, s_large) = large_strain_state(&m);
    let cases: Vec<(&str, M3, f64, f64, State3)> = vec![
        (
            "elastic",
            mul(
                &r1,
                &[
                    [1.001, 0.0005, 0.0002],
                    [0.0003, 0.9995, 0.0001],
                    [0.0002, -0.0001, 1.0004],
                ],
            ),
            1e-3,
            T_ROOM,
            State3::default(),
        ),
        (
            "elastic, triple eigenvalue",
            [[1.001, 0.0, 0.0], [0.0, 1.001, 0.0], [0.0, 0.0, 1.001]],
            1e-3,
            T_ROOM,
            State3::default(),
        ),
        (
            "plastic onset from virgin state (Δε̄ᵖ ~ 1e-4, n < 1 slope large)",
            [
                [1.00707, 0.0, 0.0005],
                [0.0, 0.99648, 0.0],
                [0.0005, 0.0, 0.99648],
            ],
            1.0,
            T_ROOM,
            State3::default(),
        ),
        (
            "plastic, double eigenvalue",
            [[1.03, 0.0, 0.0], [0.0, 0.985, 0.0], [0.0, 0.0, 0.985]],
            1.0,
            T_ROOM,
            State3::default(),
        ),
        (
            "plastic, rate-independent",
            f_pl,
            1.0,
            T_ROOM,
            State3 {
                cp_inv: cp_pl,
                eqps: 0.05,
            },
        ),
        (
            "plastic, rate-dependent (ε̇* ~ 1e4), 600 K",
            mul(&r1, &f_pl),
            1e-6,
            600.0,
            State3 {
                cp_inv: cp_pl,
                eqps: 0.05,
            },
        ),
        (
            "large strain (ε̄ᵖ ~ 0.5), rotated, rate-dependent, 600 K",
            mul(&r1, &f_large),
            1e-6,
            600.0,
            s_large,
        ),
    ];
    for (name, f, dt, t, s) in cases {
        let (u, a) = m.update3_with_tangent(&f, dt, t, &s).unwrap();
        let fd = fd3(&m, &f, dt, t, &s, 2e-6);
        let e = rel_err(&a, &fd);
        println!(
            "3D {name}: Δε̄ᵖ {:.3e} (ε̇* {:.2e}), ε̄ᵖ {:.3}, rel err {e:.2e}",
            u.delta_eqps,
            u.delta_eqps / dt,
            u.state.eqps
        );
        if name.starts_with("elastic") {
            assert_eq!(u.delta_eqps, 0.0, "{name}");
        } else {
            assert!(u.delta_eqps > 0.0, "{name}");
        }
        if name.contains("rate-dependent") {
            assert!(u.delta_eqps / dt > 100.0, "{name}: ε̇* ≫ 1");
        }
        assert!(e < 1e-6, "{name}: {e}");
    }
}

/// With adiabatic heating inside the step (κ = β/(ρc_p) = 0.9/(8000·450)),
/// thermal softening enters the return map and its consistent tangent
/// through dΔγ/dq_tr = (1 − s_q)/(3μ + H): checked against finite
/// differences of the same update at large plastic increments (where the
/// temperature rise of the step is tens of kelvin), and the update heats by
/// exactly κ Δwᵖ (the temperature it used is Tₙ + κ Δwᵖ).
#[test]
fn adiabatic_tangent_matches_fd() {
    let mut m = model();
    m.heating = 0.9 / (8000.0 * 450.0);
    let (f_large, s_large) = large_strain_state(&model());
    let cases: Vec<(&str, M3, f64, f64, State3)> = vec![
        (
            "plastic, rate-dependent, 600 K, adiabatic",
            [
                [1.04, 0.02, 0.01],
                [0.015, 0.975, -0.01],
                [0.0, 0.005, 0.99],
            ],
            1e-6,
            600.0,
            State3::default(),
        ),
        (
            "large strain, rotated, 900 K, adiabatic",
            mul(&rotation([0.3, -0.5, 0.8], 0.7), &f_large),
            1e-6,
            900.0,
            s_large,
        ),
    ];
    for (name, f, dt, t, s) in cases {
        let (u, a) = m.update3_with_tangent(&f, dt, t, &s).unwrap();
        let fd = fd3(&m, &f, dt, t, &s, 2e-6);
        let e = rel_err(&a, &fd);
        let rise = m.heating * u.plastic_work;
        // The flow stress is the JC stress at the heated temperature.
        let sy = m
            .flow
            .flow_stress(u.state.eqps, u.delta_eqps / dt, t + rise);
        println!(
            "3D {name}: Δε̄ᵖ {:.3e}, ΔT in the step {rise:.2} K, rel err {e:.2e}",
            u.delta_eqps
        );
        assert!(u.delta_eqps > 0.0 && rise > 1.0, "{name}: the step heats");
        assert!(
            (u.flow_stress - sy).abs() < 1e-10 * sy,
            "{name}: σ_y at Tₙ + κΔwᵖ"
        );
        assert!(e < 1e-6, "{name}: {e}");
    }
}

/// (name, F, Δt, T, history).
type PlaneCase = (&'static str, [f64; 4], f64, f64, Vec<f64>);

fn pin(f: [f64; 4], dt: f64, t: f64) -> PointInput {
    PointInput {
        f,
        dt,
        temperature: Some(t),
    }
}

/// Plane-strain tangent (trait `update_with_tangent`) vs the trait's own
/// central-difference `fd_tangent` (h = 1e-6, same error budget as in 3D),
/// tolerance 1e-6 of max |A|; plus neo-Hookean exact vs FD and the SVK
/// default.
#[test]
fn tangent_plane_strain_matches_fd() {
    let m = model();
    let mut h0 = vec![0.0; m.history_len()];
    m.init_history(&mut h0);
    // History at large shear: simple shear to γ = 1 at 1e3 /s.
    let rows = simple_shear(&m, 1e3, 600.0, 1.0, 200).unwrap();
    let h_large = rows[rows.len() - 2].history.clone();
    let (s, c) = 0.6_f64.sin_cos();
    let rot = |f: [f64; 4]| {
        [
            c * f[0] - s * f[2],
            c * f[1] - s * f[3],
            s * f[0] + c * f[2],
            s * f[1] + c * f[3],
        ]
    };
    let cases: Vec<PlaneCase> = vec![
        (
            "elastic",
            rot([1.001, 0.0008, -0.0003, 0.9996]),
            1e-3,
            T_ROOM,
            h0.clone(),
        ),
        (
            "elastic, equal in-plane stretches",
            [1.001, 0.0, 0.0, 1.001],
            1e-3,
            T_ROOM,
            h0.clone(),
        ),
        (
            "plastic",
            rot([1.03, 0.02, 0.0, 0.975]),
            1.0,
            T_ROOM,
            h0.clone(),
        ),
        (
            "plastic, rate-dependent",
            rot([1.03, 0.02, 0.0, 0.975]),
            1e-6,
            600.0,
            h0.clone(),
        ),
        (
            "large shear, rotated",
            rot([1.0, 1.0, 0.0, 1.0]),
            1e-3,
            600.0,
            h_large,
        ),
    ];
    let mut hn = vec![0.0; 5];
    for (name, f, dt, t, h) in cases {
        let input = pin(f, dt, t);
        let (_, a) = m.update_with_tangent(&input, &h, &mut hn).unwrap();
        let dg = JohnsonCook::eqps(&hn) - JohnsonCook::eqps(&h);
        let fd = fd_tangent(&m, &input, &h, FD_TANGENT_STEP).unwrap();
        let e = rel_err(&a, &fd);
        println!(
            "plane strain {name}: Δε̄ᵖ {dg:.3e}, ε̄ᵖ {:.3}, rel err {e:.2e}",
            JohnsonCook::eqps(&hn)
        );
        if name.starts_with("elastic") {
            assert_eq!(dg, 0.0);
        } else {
            assert!(dg > 0.0);
        }
        assert!(e < 1e-6, "{name}: {e}");
    }
    // Neo-Hookean exact tangent and the SVK default (FD) tangent.
    let nh = NeoHookean {
        density: 1.0,
        lambda: 1.3,
        mu: 0.7,
    };
    let svk = SaintVenantKirchhoff {
        density: 1.0,
        lambda: 1.3,
        mu: 0.7,
    };
    let input = pin([1.1, 0.2, -0.05, 0.93], 0.0, T_ROOM);
    let (_, a) = nh.update_with_tangent(&input, &[], &mut []).unwrap();
    let fd: Tangent2 = fd_tangent(&nh, &input, &[], FD_TANGENT_STEP).unwrap();
    let e = rel_err(&a, &fd);
    println!("neo-Hookean exact vs FD: {e:.2e}");
    assert!(e < 1e-6);
    // SVK at F: A_ijkl = δ_ik S_jl + F_im C_mjnl F_kn; check one entry by hand
    // (A_1111 = S_11 + (λ + 2μ) F11² + μ(F12²) … ) is tedious: instead check
    // symmetry A_ab = A_ba (hyperelastic ⇒ major symmetry), 1e-8 relative
    // (FD round-off).
    let (_, a) = svk.update_with_tangent(&input, &[], &mut []).unwrap();
    for i in 0..4 {
        for j in 0..4 {
            assert!((a[i][j] - a[j][i]).abs() < 1e-8 * 3.0);
        }
    }
}

/// Return-map robustness: from the virgin state (ε̄ᵖₙ = 0, infinite
/// hardening slope for n < 1), overstress δ = q_tr/σ_y0 − 1 from 1e-12 to 1,
/// and Δt from 0 (quasi-static) through the value that puts the root exactly
/// on the rate kink ε̇* = 1, to 1e-9 s (ε̇* ≫ 1). Always converges, and the
/// Kirchhoff von Mises stress equals σ_y(Δε̄ᵖ, Δε̄ᵖ/Δt, T) to 1e-12
/// (tolerance 1e-14 of q_tr plus round-off of the spectral reassembly).
#[test]
fn return_map_robustness() {
    let m = model();
    let fl = flow();
    let s0 = State3::default();
    for &delta in &[1e-12, 1e-8, 1e-4, 1e-2, 0.3, 1.0] {
        let l = 1.5e9 * (1.0 + delta) / (3.0 * m.mu);
        let f = [
            [l.exp(), 0.0, 0.0],
            [0.0, (-0.5 * l).exp(), 0.0],
            [0.0, 0.0, (-0.5 * l).exp()],
        ];
        let g_ri = m.update3(&f, 0.0, T_ROOM, &s0).unwrap().delta_eqps;
        for &dt in &[
            0.0,
            1.0,
            g_ri,
            g_ri * (1.0 + 1e-9),
            g_ri * (1.0 - 1e-9),
            1e-6,
            1e-9,
        ] {
            let u = m.update3(&f, dt, T_ROOM, &s0).unwrap();
            assert!(u.delta_eqps > 0.0, "δ {delta} dt {dt}");
            let rate = if dt > 0.0 { u.delta_eqps / dt } else { 0.0 };
            let sy = fl.flow_stress(u.delta_eqps, rate, T_ROOM);
            let q = von_mises(&u.kirchhoff);
            assert!(
                (q - sy).abs() < 1e-12 * sy,
                "δ {delta} dt {dt}: q {q} σy {sy}"
            );
            assert!((u.flow_stress - sy).abs() < 1e-12 * sy);
        }
    }
}

// ---------------------------------------------------------------- invariance

/// Superposed rotation: P(RF) = R P(F), σ(RF) = R σ Rᵀ, identical history
/// (C_p⁻¹ is a reference tensor). Tolerance 1e-13 relative: round-off of
/// the eigen-decomposition and a few 3×3 products.
#[test]
fn objectivity() {
    let m = model();
    let (f, s) = large_strain_state(&m);
    for (axis, ang) in [
        ([0.0, 0.0, 1.0], 0.9),
        ([1.0, -2.0, 0.5], 2.5),
        ([0.3, 0.1, -1.0], -1.2),
    ] {
        let r = rotation(axis, ang);
        let u0 = m.update3(&f, 1e-6, 600.0, &s).unwrap();
        let u1 = m.update3(&mul(&r, &f), 1e-6, 600.0, &s).unwrap();
        assert!(m3_rel(&u1.p, &mul(&r, &u0.p)) < 1e-13);
        assert!(m3_rel(&u1.cauchy, &mul_nt(&mul(&r, &u0.cauchy), &r)) < 1e-13);
        assert!(m3_rel(&u1.state.cp_inv, &u0.state.cp_inv) < 1e-13);
        assert!((u1.state.eqps - u0.state.eqps).abs() < 1e-13 * u0.state.eqps);
        assert!((u1.plastic_work - u0.plastic_work).abs() < 1e-12 * u0.plastic_work);
    }
    // Plane strain: in-plane rotation.
    let rows = simple_shear(&m, 1e3, T_ROOM, 0.5, 50).unwrap();
    let h = rows[rows.len() - 2].history.clone();
    let f = [1.0, 0.51, 0.0, 1.0];
    let (s, c) = 0.8_f64.sin_cos();
    let r = [c, -s, s, c];
    let rf = cpm::material::mul2(&r, &f);
    let mut h1 = vec![0.0; 5];
    let mut h2 = vec![0.0; 5];
    let o1 = m.update(&pin(f, 1e-5, T_ROOM), &h, &mut h1).unwrap();
    let o2 = m.update(&pin(rf, 1e-5, T_ROOM), &h, &mut h2).unwrap();
    let rp = cpm::material::mul2(&r, &o1.p);
    for k in 0..4 {
        assert!((o2.p[k] - rp[k]).abs() < 1e-13 * 3e9);
    }
    for k in 0..5 {
        assert!((h1[k] - h2[k]).abs() < 1e-13);
    }
    assert!((o1.sigma_zz - o2.sigma_zz).abs() < 1e-13 * 3e9);
}

/// Independent plane-strain Hencky: b = FFᵀ (2×2, closed-form eigen),
/// ε = ½ ln b, τ = λ tr ε 1 + 2μ ε, P = τ F⁻ᵀ, σ_zz = λ tr ε / J.
fn hencky_plane(l: f64, mu: f64, f: [f64; 4]) -> ([f64; 4], f64, f64) {
    let b = [
        f[0] * f[0] + f[1] * f[1],
        f[0] * f[2] + f[1] * f[3],
        f[2] * f[2] + f[3] * f[3],
    ];
    let mean = 0.5 * (b[0] + b[2]);
    let rad = (0.25 * (b[0] - b[2]).powi(2) + b[1] * b[1]).sqrt();
    let (l1, l2) = (mean + rad, mean - rad);
    // eigenvector of l1
    let th = 0.5 * (2.0 * b[1]).atan2(b[0] - b[2]);
    let (s, c) = th.sin_cos();
    let (e1, e2) = (0.5 * l1.ln(), 0.5 * l2.ln());
    let exx = c * c * e1 + s * s * e2;
    let eyy = s * s * e1 + c * c * e2;
    let exy = c * s * (e1 - e2);
    let tr = e1 + e2;
    let tau = [
        l * tr + 2.0 * mu * exx,
        2.0 * mu * exy,
        2.0 * mu * exy,
        l * tr + 2.0 * mu * eyy,
    ];
    let j = f[0] * f[3] - f[1] * f[2];
    let fit = [f[3] / j, -f[2] / j, -f[1] / j, f[0] / j];
    let p = cpm::material::mul2(&tau, &fit);
    let w = 0.5 * l * tr * tr + mu * (e1 * e1 + e2 * e2);
    (p, l * tr / j, w)
}

/// Below yield the model is Hencky elasticity: equal to the independent
/// implementation to 1e-12 of |P| (round-off of two different eigen
/// routes), no plastic work, history unchanged (bit for bit: an elastic step
/// copies C_p⁻¹).
#[test]
fn elastic_limit_is_hencky() {
    let m = model();
    let mut h0 = vec![0.0; 5];
    m.init_history(&mut h0);
    let mut hn = vec![0.0; 5];
    for f in [
        [1.004, 0.003, -0.002, 0.997],
        [0.9, 0.7, -0.6, 0.5],
        [1.0, 0.0, 0.0, 1.0 - 4e-3],
    ] {
        // second case: a large rotation of a small strain
        let f = if f[1] == 0.7 {
            let (s, c) = 0.9_f64.atan2(0.1).sin_cos();
            let u = [1.003, 0.001, 0.001, 0.998];
            [
                c * u[0] - s * u[2],
                c * u[1] - s * u[3],
                s * u[0] + c * u[2],
                s * u[1] + c * u[3],
            ]
        } else {
            f
        };
        let out = m.update(&pin(f, 1e-3, T_ROOM), &h0, &mut hn).unwrap();
        let (p, szz, w) = hencky_plane(m.lambda, m.mu, f);
        let pn = p.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        for k in 0..4 {
            assert!(
                (out.p[k] - p[k]).abs() < 1e-12 * pn,
                "{k}: {} vs {}",
                out.p[k],
                p[k]
            );
        }
        assert!((out.sigma_zz - szz).abs() < 1e-12 * pn);
        assert!((out.energy_density - w).abs() < 1e-12 * w);
        assert_eq!(out.plastic_work, 0.0);
        assert_eq!(hn, h0);
    }
}

/// Plastic incompressibility along a 3D large-strain path: det C_p⁻¹ = 1 and
/// ln det b_e = 2 ln J (= 2 tr ε_e), i.e. det b_e changes only by the elastic
/// volume change. Tolerance 1e-12: accumulated round-off over 200 steps
/// (≈ 200 · few ε); a non-isochoric update (e.g. a linearised return) would
/// drift by O(Δε̄ᵖ²) ≈ 1e-5 per step.
#[test]
fn isochoric_plastic_flow() {
    let m = model();
    let mut s = State3::default();
    let steps = 200;
    for i in 1..=steps {
        let x = i as f64 / steps as f64;
        let f = [
            [1.0 + 0.4 * x, 0.55 * x, 0.05 * x],
            [0.02 * x, 1.0 / (1.0 + 0.4 * x), 0.0],
            [0.03 * x, 0.0, 1.0 - 0.02 * x],
        ];
        let btr = mul(&f, &mul_nt(&s.cp_inv, &f));
        let u = m.update3(&f, 1e-6, T_ROOM, &s).unwrap();
        let tr_e = u.elastic_strain[0][0] + u.elastic_strain[1][1] + u.elastic_strain[2][2];
        assert!(
            (det(&u.state.cp_inv) - 1.0).abs() < 1e-12,
            "det Cp⁻¹ {}",
            det(&u.state.cp_inv)
        );
        assert!((det(&u.be).ln() - 2.0 * u.j.ln()).abs() < 1e-12);
        assert!((det(&u.be) / det(&btr) - 1.0).abs() < 1e-12);
        assert!((tr_e - u.j.ln()).abs() < 1e-12);
        // b_e = F C_p⁻¹ Fᵀ consistently stored
        let be2 = mul(&f, &mul_nt(&u.state.cp_inv, &f));
        assert!(m3_rel(&be2, &u.be) < 1e-12);
        s = u.state;
    }
    assert!(s.eqps > 0.3);
    let _ = mul_tn(&s.cp_inv, &s.cp_inv);
}

/// Simple shear (plane strain, J = 1 so τ = σ): q(σ) = σ_y(ε̄ᵖ, ε̄̇ᵖ, T) at
/// every plastic step to 1e-10 (return-map tolerance); J2 ⇒ ε̄ᵖ ≈ γ/√3 at
/// large γ (5 % : elastic part and the finite-strain rotation of the axes).
#[test]
fn simple_shear_consistency() {
    let m = model();
    let fl = flow();
    let rows = simple_shear(&m, 1e3, 600.0, 1.0, 400).unwrap();
    let mut worst = 0.0_f64;
    for w in rows.windows(2) {
        let r = &w[1];
        let eq = JohnsonCook::eqps(&r.history);
        let deq = eq - JohnsonCook::eqps(&w[0].history);
        if deq > 0.0 {
            let c = r.cauchy;
            let s3 = [[c[0], c[1], 0.0], [c[2], c[3], 0.0], [0.0, 0.0, r.sigma_zz]];
            let sy = fl.flow_stress(eq, deq / (r.time - w[0].time), 600.0);
            worst = worst.max((von_mises(&s3) - sy).abs() / sy);
        }
    }
    let last = rows.last().unwrap();
    let eq = JohnsonCook::eqps(&last.history);
    println!(
        "simple shear: worst |q−σy|/σy {worst:.2e}, ε̄ᵖ(γ=1) {eq:.4}, Wp {:.4e}",
        last.plastic_work
    );
    assert!(worst < 1e-10);
    assert!((eq - 1.0 / 3f64.sqrt()).abs() < 0.05 * eq);
}
