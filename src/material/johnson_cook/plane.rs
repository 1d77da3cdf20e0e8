//! The plane-strain Johnson–Cook point update, specialised.
//!
//! Same model, same algorithm and the same exact consistent tangent as the
//! 3D core ([`JohnsonCook::update3`], which stays the reference; the
//! module docs of `johnson_cook` hold the full derivation). What changes is
//! only how the numbers are computed, using the structure of plane strain
//! and of the Johnson–Cook form:
//!
//! # 1. Closed-form spectral decomposition
//!
//! F is block-diagonal with F₃₃ = 1 and the history keeps C_p⁻¹ block
//! diagonal, so b_tr = F C_p,n⁻¹ Fᵀ is
//! ```text
//! b_tr = [ b_xx b_xy 0 ; b_xy b_yy 0 ; 0 0 b_zz ],   b_zz = C⁻¹_p,zz,
//! ```
//! and z is a principal direction (n₃ = e_z, λ₃ = b_zz). The in-plane block
//! has, with m = ½(b_xx + b_yy), h = ½(b_xx − b_yy), ρ = √(h² + b_xy²),
//! ```text
//! λ₁ = m + ρ,  λ₂ = m − ρ,  n₁ = (c, s),  n₂ = (−s, c),
//! cos 2θ = h/ρ,  sin 2θ = b_xy/ρ,
//! h ≥ 0:  c = √(½(1 + h/ρ)),  s = b_xy/(2ρc)     (c ≥ 1/√2, no cancellation)
//! h < 0:  s = √(½(1 − h/ρ)),  c = b_xy/(2ρs)     (s ≥ 1/√2)
//! ρ = 0:  c = 1, s = 0 (any basis of the repeated eigenvalue).
//! ```
//! Every output is an isotropic function of b_tr evaluated through
//! Q diag(·) Qᵀ, so the choice of basis at ρ = 0 (or the swap of λ₁, λ₂)
//! changes nothing but round-off.
//!
//! The update itself needs neither ρ nor Q (no square root, one ln fewer):
//! with u = ρ/m (u² = (h² + b_xy²)/m², 0 ≤ u < 1) and ε_a = ½ ln λ_a,
//! ```text
//! ε₁ − ε₂ = ½ ln((1 + u)/(1 − u)) = atanh u,   ln λ₁ + ln λ₂ = ln det B,
//! tr ε = ½(ln det B + ln b_zz),   δ = ε₃ − ½(ε₁ + ε₂) = ½ ln b_zz − ¼ ln det B,
//! dev ε = (½(ε₁ − ε₂) − δ/3, −½(ε₁ − ε₂) − δ/3, ⅔δ),
//! Σ dev² = ½(ε₁ − ε₂)² + ⅔δ²,   q_tr² = 6μ² Σ dev²,
//! ```
//! where atanh(u)/u = Σ u²ᵏ/(2k + 1) is a series in u² (libm beyond
//! u² = 1/64), so (ε₁ − ε₂)² = u²(atanh(u)/u)² needs no root, ln b_zz = 0
//! for b_zz = 1 (a virgin point) and q_tr = √(q_tr²) is taken only past the
//! elastic screen. Any in-plane isotropic function with principal values
//! g₁, g₂ is ½(g₁ + g₂) I + (g₁ − g₂)/(2ρ) (B − m I) (since
//! Q diag(1, −1) Qᵀ = (B − m I)/ρ), and the divided differences needed are
//! ρ-free: (ε₁ − ε₂)/ρ = (atanh(u)/u)/m, the tangent's
//! g₁₂ = (ln λ₁ − ln λ₂)/(2(λ₁ − λ₂)) = (atanh(u)/u)/(2m) (limit 1/(2λ) at
//! u = 0, no cancellation). ρ, λ₁,₂ = m ± ρ and (c, s) above are formed only
//! for the tangent.
//!
//! # 2. The return map with few transcendental calls
//!
//! Per update: two ln for the log strains (one at b_zz = 1), one exp/ln
//! pair for ε̄ᵖₙⁿ (only past the elastic screen and only at ε̄ᵖₙ > 0), and on
//! the rate branch of a hardened point one exp and one ln for the predicted
//! start (below); everything else is arithmetic (series exact to
//! round-off), with one division per residual (1/ε and 1/Δγ from
//! w = 1/(εΔγ)) and the reciprocals 1/ε̄ᵖₙ, 1/(T_m − T_r), 1/q_tr hoisted.
//!
//! The residual is the 3D core's, r(Δγ) = q_tr − 3μΔγ − σ_y(ε̄ᵖₙ + Δγ,
//! Δγ/Δt, T(Δγ)), with the same bracket [0, q_tr/3μ], the same split at the
//! rate kink x_k = ε̇₀Δt, the same bisection fallbacks and the same stopping
//! rule (|r| ≤ 10⁻¹⁴ q_tr or a bracket of 4 ulps, or a last step whose
//! error bound puts the residual after it below tol/10, below); the
//! evaluation, the start points and the iteration variable on the rate
//! branch differ:
//!
//! * εⁿ at ε = ε̄ᵖₙ + Δγ: ε̄ᵖₙⁿ is one exp/ln pair per update (instead of
//!   a `powf` per residual), and then εⁿ = ε̄ᵖₙⁿ (1 + t)ⁿ, t = Δγ/ε̄ᵖₙ, by
//!   the binomial series Σ C(n, k) tᵏ while t ≤ 1/64 (summed until a term
//!   is ≤ 2⁻⁵⁶ of the sum; successive terms shrink ≥ 16-fold for n ≤ 4, so
//!   the remainder is below round-off) — the usual explicit step (t ~ 10⁻³)
//!   then needs no transcendental call for the hardening at all; larger t:
//!   exp(n ln ε). The slope n B εⁿ⁻¹ = n B εⁿ/ε (no second power). At
//!   ε̄ᵖₙ = 0, ε = Δγ and εⁿ = exp(n ln Δγ) with ln Δγ = ln x_k + z known.
//! * On the rate branch (Δγ > x_k) the unknown is z = ln(Δγ/x_k): the rate
//!   factor 1 + C ln(ε̇*) = 1 + C z is free, and Δγ ← Δγ e^{dz} with e^{dz}
//!   by its Taylor series while |dz| ≤ 1/64 (the converging steps), libm
//!   `exp` for the first, large ones. With r_z = −Δγ S, S = 3μ + H
//!   (dr/dz = Δγ dr/dΔγ), and, with the temperature held,
//!   r_zz = −Δγ S − Δγ² dH/dΔγ, where
//!   dH/dΔγ = (1 − T*ᵐ)[σ_h″(1 + C z) + 2σ_h′ C/Δγ − σ_h C/Δγ²]
//!   (σ_h = A + Bεⁿ, σ_h″ = σ_h′(n − 1)/ε, no further transcendental), the
//!   step is Halley's, dz = 2 r S/(2Δγ S² + r(S + Δγ dH/dΔγ)) (cubic
//!   convergence), falling back to Newton's r/(Δγ S) when that denominator
//!   is not positive or with heating. From the kink z = 0 (the start where
//!   the predicted one below does not apply or hands over) this takes ~3
//!   residuals where Newton in Δγ from the right end takes ~6: r is nearly
//!   linear in z while the rate term dominates (σ_y C z).
//! * The kink evaluation is reused: its value with rate factor 1 is the
//!   first rate-branch iterate (z = 0) and, with the rate slope
//!   C σ_y/x_k removed, the start of the rate-free branch.
//! * The thermal factor 1 − T*ᵐ and its slope are computed once per update
//!   when the temperature is held (`heating = 0`); with `heating > 0`
//!   T = Tₙ + κΔγ(q_tr − 3μΔγ) changes with every iterate and the factor is
//!   re-evaluated (T*ᵐ = exp(m ln T*), or T* itself when m = 1).
//! * Elastic screening without any transcendental or root: σ_y(ε̄ᵖₙ, 0, T)
//!   ≥ A(1 − T*ᵐ), so q_tr² ≤ (A(1 − T*ᵐ))² is elastic; past it the yield
//!   test q_tr > σ_y(ε̄ᵖₙ, 0, T) = σ₀ (monotone r with the temperature held:
//!   r(0) ≤ 0 is elastic).
//! * **Predicted start on the rate branch** (ε̄ᵖₙ > 0, C > 0). With the
//!   hardening linear in Δγ about ε̄ᵖₙ (σ₀ = (A + Bε̄ᵖₙⁿ)(1 − T*ᵐ),
//!   H₀ = nBε̄ᵖₙⁿ⁻¹(1 − T*ᵐ), plus σ_h d(1 − T*ᵐ)/dT κ q_tr with heating) and
//!   its cross term with the rate factor dropped, r = 0 on the rate branch
//!   (Δγ = x_k e^z) is b z + S₀x_k e^z = a, a = q_tr − σ₀, b = σ₀C,
//!   S₀ = 3μ + H₀, whose root is z = a/b − W(X), X = (S₀x_k/b) e^{a/b}
//!   (Lambert's W: v = W(X) solves v + ln v = ln X; a Padé or asymptotic
//!   start within 8% and one Halley step give 4.3·10⁻⁵). One Newton step on
//!   the model with the cross term H₀Δγ C z restored follows (closed
//!   form). The model's error is then the curvature of the hardening,
//!   ½σ_h″Δγ²: on the plate step z is off by ~10⁻⁶ and one residual ends
//!   the iteration, against four from the kink. Δγ = x_k e^z is formed
//!   from the W step's own logarithm (x_k e^z = (b v₀/S₀) e^g,
//!   g = z − (a/b − v₀ + f(v₀)), a series when |g| ≤ 1/64), so Δγ and z agree
//!   to round-off. Halley steps in z on the true residual follow (Newton's
//!   with heating); any step outside (x_k, hi) or beyond the series range
//!   hands over to the kink-started, bracketed iteration, so a root found
//!   here lies in (x_k, hi) where r is monotone (temperature held): it is
//!   the root.
//! * **Predicted start on the rate-free branch** (Δt = 0 or the root below
//!   the kink; temperature held, ε̄ᵖₙ > 0): Newton in Δγ from
//!   Δγ₀ = (q_tr − σ₀)/(3μ + H₀) instead of q_tr/3μ (where Δγ/ε̄ᵖₙ is large
//!   and εⁿ costs an exp/ln pair).
//! * **Last step taken without its residual**, only where its error bound
//!   puts the residual after it ≤ tol/10 (so the stopping rule holds with a
//!   10× margin): Newton in Δγ (rate-free, held): error (r″/2r′)dΔγ², so the
//!   residual after is ≈ ½|H′|dΔγ², H′ = σ_h′(n − 1)/ε (1 − T*ᵐ), taken when
//!   |H′|dΔγ² ≤ tol/10 and |dΔγ| ≤ 10⁻³ε; Halley in z (rate branch, held):
//!   error ≤ K|dz|³, K ≤ ρ₂²/4 + ρ₃/6 with ρ₂ = 1 + |n − 1| + 2C ≥
//!   |r_zz/r_z| and ρ₃ = 1 + 3|n − 1| + |(n − 1)(n − 2)| + 3C(1 + |n − 1|)
//!   ≥ |r_zzz/r_z| (every z-derivative of 3μx_k e^z equals the first,
//!   σ_h″Δγ² = σ_h′Δγ (n − 1)Δγ/ε, σ_h‴Δγ³ = σ_h′Δγ (n − 1)(n − 2)(Δγ/ε)²,
//!   Δγ/ε ≤ 1, z > 0), taken when 2KΔγS|dz|³ ≤ tol/10 and |dz| ≤ 10⁻³.
//!   σ_y there is q_tr − 3μΔγ (the residual is below the tolerance); H,
//!   s_q are evaluated at the accepted Δγ only when the tangent is formed,
//!   so update and update-with-tangent return the same Δγ, bit for bit.
//!
//! # 3. Update and tangent in 2×2 blocks
//!
//! With a = 1 − 3μΔγ/q_tr and ε_a = ½ ln λ_a (a = 1, 2, 3):
//! ```text
//! ε_e,a = ⅓ tr ε + a dev(ε)_a,   τ_a = K tr ε + 2μ a dev(ε)_a,
//! Σ ε_e,a² = (tr ε)²/3 + a² Σ dev²,
//! τ (in-plane) = ½(τ₁ + τ₂) I + g (B − m I),   τ_zz = τ₃ = K tr ε + ⁴⁄₃μaδ,
//! ½(τ₁ + τ₂) = K tr ε − ⅔μaδ,   g = (τ₁ − τ₂)/(2ρ) = μa (atanh(u)/u)/m,
//! P = τ F⁻ᵀ (2×2),  σ = τ/J,
//! b_e,a = exp(2ε_e,a) = λ_a exp(−2(1 − a) dev(ε)_a) = λ_a e^ᾱ e^{±β},
//!        ᾱ = ⅔(1 − a)δ,  β = −(1 − a)(ε₁ − ε₂)   (a = 1, 2),
//! ½(b_e,1 + b_e,2) = m e^ᾱ (cosh β − (1 − a) u² (atanh(u)/u) shc β),
//! (b_e,1 − b_e,2)/(2ρ) = e^ᾱ (cosh β − (1 − a)(atanh(u)/u) shc β),
//!        shc β = sinh β/β; e^ᾱ, cosh β, shc β by their series (β² =
//!        (1 − a)²(ε₁ − ε₂)², 1 − a = 3μΔγ/q_tr is small in a step),
//! b_e,3 = λ₃ e^{−2ᾱ}  (det b_e = det b_tr: the exponential map is
//!        isochoric),
//! C_p⁻¹ = F⁻¹ b_e F⁻ᵀ (in-plane block),  C⁻¹_p,zz = b_e,3.
//! ```
//! (With λ₁ = m + ρ: b_e,1 − b_e,2 = ρ(e₁ + e₂) + m(e₁ − e₂), e₁,₂ = e^{ᾱ±β},
//! and m(e₁ − e₂)/(2ρ) = m e^ᾱ sinh β/ρ = −(1 − a) e^ᾱ (atanh(u)/u) shc β;
//! ρβ = −(1 − a) m u² atanh(u)/u.)
//! Tangent: Derivation (ii)–(v) of the 3D core for the four in-plane unit
//! dF = e_k⊗e_l. Because Q₃ₖ = 0 and M_l3 = (C_p⁻¹Fᵀ)_l3 = 0 for in-plane
//! k, l, d̂b_a3 = d̂b_33 = 0: only the 2×2 block of d̂b is non-zero, and
//! dP_ij = dτ_im F⁻ᵀ_mj (i, j in-plane) reads only the in-plane dτ, since
//! F⁻ᵀ_3j = 0. Hence, for each (k, l),
//! ```text
//! d̂b_ab = Q_ka (MQ)_lb + Q_kb (MQ)_la                    (a, b ∈ {1, 2})
//! d̂τ_aa = Σ_{b=1,2} D_ab d̂b_bb / (2λ_b),   d̂τ_12 = 2μa g₁₂ d̂b_12,
//! D_ab = K + 2μa(δ_ab − ⅓) + 6μ²(Δγ/q_tr − (1 − s_q)/(3μ + H)) N̄_a N̄_b,
//! dP = Q d̂τ (Qᵀ F⁻ᵀ) − P_il F⁻ᵀ_kj,
//! ```
//! with N̄ the unit 3-vector of principal deviatoric trial stress (its third
//! component enters only through the norm) and g₁₂ the half-log divided
//! difference. This is the 3D tangent's in-plane block term by term (the
//! 3D sums over the third eigen-index vanish identically), so it is exact
//! in the same sense; `tests/jc_plane_fast.rs` checks it against the 3D
//! core and the finite-difference tests check both.

use super::{JohnsonCook, EQPS_FLOOR, MAX_ITER};
use crate::material::{MaterialError, PointInput, PointOutput, Tangent2};

/// What the return map hands back: Δγ, σ_y, H = dσ_y/dΔγ along the
/// residual, s_q = ∂σ_y/∂q_tr (heating) and H without its viscous part.
type ReturnMap = (f64, f64, f64, f64, f64);

/// One residual evaluation: r, σ_y, H, s_q, H_rate.
#[derive(Clone, Copy)]
struct Eval {
    r: f64,
    sy: f64,
    /// H = h_free + the viscous slope.
    h: f64,
    /// H without the viscous slope (kept apart: that slope can exceed it by
    /// far more than 1/ε near first yield, so h − h_rate would cancel).
    h_free: f64,
    sq: f64,
    /// dH/dΔγ on the rate branch with the temperature held (for the Halley
    /// step); NaN otherwise.
    dh: f64,
}

/// Per-update constants of the flow stress, hoisted out of the Newton loop
/// (reciprocals included, so that an evaluation divides once).
struct Flow {
    a: f64,
    b: f64,
    n: f64,
    c: f64,
    mu3: f64,
    kappa: f64,
    q_tr: f64,
    /// 1/q_tr (set with q_tr, past the elastic screen).
    inv_q: f64,
    eqps_n: f64,
    /// 1/ε̄ᵖₙ (0 at ε̄ᵖₙ = 0): the binomial series' t = Δγ/ε̄ᵖₙ without a
    /// division per residual.
    inv_eqps: f64,
    t: f64,
    t_room: f64,
    /// 1/(T_m − T_r).
    inv_span: f64,
    m: f64,
    /// 1 − T*ᵐ and d(1 − T*ᵐ)/dT at the held temperature.
    th0: f64,
    dth0: f64,
    /// ε̄ᵖₙⁿ (one exp/ln pair per update, set by the return map once the
    /// cheap elastic screen has failed; 0 at ε̄ᵖₙ = 0).
    en_n: f64,
    /// T*, 1/T* and T*ᵐ at the step's start temperature when 0 < T* < 1
    /// (else 0): the base of the heating series in [`Flow::thermal`].
    ts0: f64,
    inv_ts0: f64,
    tm0: f64,
}

/// Largest argument for which [`exp_small`] and [`binomial_small`] sum
/// their series instead of calling libm: 1/64, so that successive terms
/// shrink at least 16-fold.
const SERIES_MAX: f64 = 1.0 / 64.0;

/// 1/k for the series terms (no division in the loops).
const RECIP: [f64; 24] = {
    let mut r = [0.0; 24];
    let mut k = 1;
    while k < 24 {
        r[k] = 1.0 / k as f64;
        k += 1;
    }
    r
};

/// eᵈ. For |d| ≤ [`SERIES_MAX`] the Taylor series Σ dᵏ/k!, summed until a
/// term is ≤ 2⁻⁵⁶ of the sum: the remainder is then below |term|·|d|/(k+1)
/// /(1 − |d|) < 2⁻⁶² of the sum, i.e. the result is exact to round-off (at
/// most 9 terms at |d| = 1/64, 3 at |d| = 10⁻⁶). Otherwise libm `exp`.
#[inline]
fn exp_small(d: f64) -> f64 {
    if d.abs() <= SERIES_MAX {
        let (mut term, mut sum) = (1.0, 1.0);
        for r in RECIP.iter().skip(1) {
            term *= d * r;
            sum += term;
            if term.abs() <= TAIL * sum {
                break;
            }
        }
        sum
    } else {
        d.exp()
    }
}

/// ⅓ (multiplied, not divided by 3).
const THIRD: f64 = 1.0 / 3.0;

/// atanh(u)/u from p = u² (0 ≤ u < 1): the series Σ pᵏ/(2k + 1) while
/// p ≤ 1/64 (successive terms shrink ≥ 64-fold; summed until a term is
/// ≤ 2⁻⁵⁶ of the sum, the remainder below 2⁻⁶² of it: exact to round-off,
/// ≤ 10 terms, 3 at u = 10⁻³), else libm `atanh(√p)/√p`. 1 at p = 0.
#[inline]
fn atanh_over(p: f64) -> f64 {
    if p <= SERIES_MAX {
        let (mut pk, mut sum) = (1.0, 1.0);
        for r in RECIP.iter().skip(3).step_by(2) {
            pk *= p;
            let term = pk * r;
            sum += term;
            if term <= TAIL * sum {
                break;
            }
        }
        sum
    } else {
        let u = p.sqrt();
        u.atanh() / u
    }
}

/// (cosh β, sinh β/β) from b = β² ≥ 0: the series Σ bᵏ/(2k)! and
/// Σ bᵏ/(2k + 1)! while b ≤ 1/64 (term ratios ≤ 1/128; summed until the
/// cosh term is ≤ 2⁻⁵⁶ of its sum — the other term is smaller and both
/// sums lie in [1, 1.01] — so exact to round-off; one term at the usual
/// b ~ 10⁻¹⁶), else libm. (1, 1) at b = 0.
#[inline]
fn cosh_sinhc(b: f64) -> (f64, f64) {
    if b <= SERIES_MAX {
        let (mut tc, mut ts, mut ch, mut sh) = (1.0, 1.0, 1.0, 1.0);
        let mut k = 1;
        while k + 2 < RECIP.len() {
            // tc_k = b^k/(2k)!, ts_k = b^k/(2k + 1)!.
            tc *= b * RECIP[2 * k - 1] * RECIP[2 * k];
            ts *= b * RECIP[2 * k] * RECIP[2 * k + 1];
            ch += tc;
            sh += ts;
            if tc <= TAIL * ch {
                break;
            }
            k += 1;
        }
        (ch, sh)
    } else {
        let beta = b.sqrt();
        (beta.cosh(), beta.sinh() / beta)
    }
}

/// Relative size of the last series term kept: 2⁻⁵⁶.
const TAIL: f64 = 1.0 / 72_057_594_037_927_936.0;

/// (1 + t)ⁿ for 0 ≤ t ≤ [`SERIES_MAX`] and 0 < n ≤ 4 by the binomial
/// series Σ C(n, k) tᵏ, summed until a term is ≤ 2⁻⁵⁶ of the sum: the
/// ratio of successive terms is |n − k| t/(k + 1) ≤ 4t ≤ 1/16, so the
/// remainder is below |term|/15, exact to round-off (≤ 12 terms; at
/// t = 10⁻³, 6). None outside that range (the caller uses exp/ln).
#[inline]
fn binomial_small(t: f64, n: f64) -> Option<f64> {
    if !(0.0..=SERIES_MAX).contains(&t) || n > 4.0 {
        return None;
    }
    let (mut term, mut sum, mut k) = (1.0, 1.0, 0.0);
    for r in RECIP.iter().skip(1) {
        term *= (n - k) * r * t;
        sum += term;
        k += 1.0;
        if term.abs() <= TAIL * sum {
            return Some(sum);
        }
    }
    None
}

impl Flow {
    /// 1 − T*ᵐ and its slope at temperature `t` (as
    /// [`super::JohnsonCookFlow::evaluate`]: (1, 0) at or below room
    /// temperature, (0, 0) at or above melt). T* = (T − T_r)/(T_m − T_r)
    /// by the hoisted reciprocal; the slope −m T*ᵐ/(T* (T_m − T_r)) is
    /// −1/(T_m − T_r) at m = 1 (no division).
    #[inline]
    fn thermal(&self, t: f64) -> (f64, f64) {
        let ts = (t - self.t_room) * self.inv_span;
        if ts > 0.0 && ts < 1.0 {
            if self.m == 1.0 {
                return (1.0 - ts, -self.inv_span);
            }
            let tm = if let Some(g) = (self.ts0 > 0.0 && ts >= self.ts0)
                .then(|| binomial_small((ts - self.ts0) * self.inv_ts0, self.m))
                .flatten()
            {
                // In-step heating: T*ᵐ = T*₀ᵐ (1 + (T* − T*₀)/T*₀)ᵐ, the
                // series while the rise is ≤ T*₀/64.
                self.tm0 * g
            } else {
                (self.m * ts.ln()).exp()
            };
            (1.0 - tm, -self.m * tm * self.inv_span / ts)
        } else if ts <= 0.0 {
            (1.0, 0.0)
        } else {
            (0.0, 0.0)
        }
    }

    /// n B EQPS_FLOOR^{n−1}: the slope at or below the floor (rare: only
    /// Δγ ≤ 10⁻³⁰ from the virgin state). Out of line: inlined, the
    /// optimiser hoists its `powf` out of the branch into every update.
    #[cold]
    #[inline(never)]
    fn d_hard_floor(&self) -> f64 {
        self.n * self.b * EQPS_FLOOR.powf(self.n - 1.0)
    }

    /// εⁿ at ε = ε̄ᵖₙ + x (x ≥ 0): ε̄ᵖₙⁿ (1 + x/ε̄ᵖₙ)ⁿ by the binomial series
    /// while x ≤ ε̄ᵖₙ/64 (the usual explicit step: no transcendental call),
    /// else exp(n ln ε); `ln_x` = ln x when known (used at ε̄ᵖₙ = 0, ε = x).
    #[inline]
    fn pow_n(&self, x: f64, ln_x: Option<f64>) -> f64 {
        if self.eqps_n > 0.0 {
            if let Some(g) = binomial_small(x * self.inv_eqps, self.n) {
                return self.en_n * g;
            }
            (self.n * (self.eqps_n + x).ln()).exp()
        } else if x > 0.0 {
            (self.n * ln_x.unwrap_or_else(|| x.ln())).exp()
        } else {
            0.0
        }
    }

    /// The residual at Δγ = x with εⁿ = `en` (ε = ε̄ᵖₙ + x). `rate`:
    /// Some(z = ln(x/x_k)) on the rate branch (factor 1 + C z, viscous
    /// slope C σ/x), None on the rate-free one.
    ///
    /// One division: 1/ε on the rate-free branch; on the rate branch
    /// w = 1/(εx), then 1/ε = x w and 1/x = ε w (two divisions only where
    /// εx is outside [10⁻²⁹⁰, 10²⁹⁰], so that w neither overflows nor
    /// loses precision).
    #[inline]
    fn eval(&self, x: f64, en: f64, rate: Option<f64>) -> Eval {
        let e = self.eqps_n + x;
        let (inv_e, inv_x) = if rate.is_some() {
            let p = e * x;
            if p > 1e-290 && p < 1e290 {
                let w = 1.0 / p;
                (x * w, e * w)
            } else {
                (1.0 / e, 1.0 / x)
            }
        } else {
            (1.0 / e, 0.0)
        };
        // A + B εⁿ and its slope n B εⁿ/ε (floored).
        let hard = self.a + self.b * en;
        let d_hard = if e > EQPS_FLOOR {
            self.n * self.b * en * inv_e
        } else {
            self.d_hard_floor()
        };
        let (th, dth) = if self.kappa == 0.0 {
            (self.th0, self.dth0)
        } else {
            self.thermal(self.t + self.kappa * x * (self.q_tr - self.mu3 * x))
        };
        let (rf, h_rate) = match rate {
            Some(z) => (1.0 + self.c * z, hard * th * self.c * inv_x),
            None => (1.0, 0.0),
        };
        let sy = hard * rf * th;
        let d_temp = hard * rf * dth;
        let h_free = d_hard * rf * th + d_temp * self.kappa * (self.q_tr - 2.0 * self.mu3 * x);
        // dH/dΔγ = (1 − T*ᵐ)[σ_h″ (1 + C z) + 2σ_h′ C/Δγ − σ_h C/Δγ²],
        // σ_h = A + Bεⁿ, σ_h″ = σ_h′ (n − 1)/ε (temperature held).
        let dh = match rate {
            Some(_) if self.kappa == 0.0 => {
                let d2 = if e > EQPS_FLOOR {
                    d_hard * (self.n - 1.0) * inv_e
                } else {
                    0.0
                };
                let cx = self.c * inv_x;
                th * (d2 * rf + cx * (2.0 * d_hard - hard * inv_x))
            }
            _ => f64::NAN,
        };
        Eval {
            r: self.q_tr - self.mu3 * x - sy,
            sy,
            h: h_free + h_rate,
            h_free,
            sq: d_temp * self.kappa * x,
            dh,
        }
    }
}

/// The bracket fallback of the 3D core: geometric while the bracket spans
/// decades, then halving.
#[inline]
fn fallback(lo: f64, hi: f64) -> f64 {
    if lo == 0.0 {
        1e-3 * hi
    } else if hi > 4.0 * lo {
        (lo * hi).sqrt()
    } else {
        0.5 * (lo + hi)
    }
}

fn not_converged(r: f64) -> MaterialError {
    MaterialError::NotConverged {
        what: "johnson_cook return map",
        iterations: MAX_ITER,
        residual: r,
    }
}

impl JohnsonCook {
    /// The plane-strain update (module docs): `tangent` receives the
    /// in-plane consistent tangent (`rate_free`: without the viscous term).
    pub(super) fn plane_fast(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
        tangent: Option<&mut Tangent2>,
        rate_free: bool,
    ) -> Result<PointOutput, MaterialError> {
        if history_old.len() < 5 || history_new.len() < 5 {
            return Err(MaterialError::InvalidInput {
                what: "johnson_cook history length",
                value: history_old.len().min(history_new.len()) as f64,
            });
        }
        let f = &input.f;
        let dt = input.dt;
        let temperature = input.temperature.unwrap_or(self.flow.t_room);
        let j = f[0] * f[3] - f[1] * f[2];
        super::check_step(j, dt, temperature)?;
        let h = history_old;
        let (cxx, cyy, cxy, czz, eqps_n) = (h[0], h[1], h[2], h[3], h[4]);
        let mu = self.mu;
        let k = self.bulk();
        // M = C_p⁻¹ Fᵀ (in-plane), b = F M.
        let m = [
            cxx * f[0] + cxy * f[1],
            cxx * f[2] + cxy * f[3],
            cxy * f[0] + cyy * f[1],
            cxy * f[2] + cyy * f[3],
        ];
        let bxx = f[0] * m[0] + f[1] * m[2];
        let byy = f[2] * m[1] + f[3] * m[3];
        let bxy = 0.5 * ((f[0] * m[1] + f[1] * m[3]) + (f[2] * m[0] + f[3] * m[2]));
        // Principal log strains without the eigenvalues (module docs, 1):
        // λ₁λ₂ = det B, u² = ρ²/m², ε₁ − ε₂ = atanh(u), no square root.
        let mean = 0.5 * (bxx + byy);
        let hd = 0.5 * (bxx - byy);
        let det = bxx * byy - bxy * bxy;
        if !(det > 0.0 && mean > 0.0 && czz > 0.0) {
            return Err(MaterialError::Inverted { det_f: j });
        }
        let inv_mean = 1.0 / mean;
        let u2 = (hd * hd + bxy * bxy) * (inv_mean * inv_mean);
        // atanh(u)/u: (ε₁ − ε₂)² = u²(atanh(u)/u)², and
        // (ε₁ − ε₂)/ρ = (atanh(u)/u)/m (no division by ρ).
        let ath = atanh_over(u2);
        let d12_sq = u2 * ath * ath;
        let ln_det = det.ln();
        let ln3 = if czz == 1.0 { 0.0 } else { czz.ln() };
        let tr = 0.5 * (ln_det + ln3);
        // δ = ε₃ − ½(ε₁ + ε₂); dev = (½d₁₂ − δ/3, −½d₁₂ − δ/3, ⅔δ).
        let delta = 0.5 * ln3 - 0.25 * ln_det;
        let dev_sq = 0.5 * d12_sq + 2.0 * THIRD * delta * delta;
        // q_tr² = (3/2)|s|² = 6μ² Σ dev²; q_tr itself only past the screen.
        let q2 = 6.0 * mu * mu * dev_sq;

        let fl = &self.flow;
        let mut flow = Flow {
            a: fl.a,
            b: fl.b,
            n: fl.n,
            c: fl.c,
            mu3: 3.0 * mu,
            kappa: self.heating,
            q_tr: 0.0,
            inv_q: 0.0,
            eqps_n,
            inv_eqps: 0.0,
            t: temperature,
            t_room: fl.t_room,
            inv_span: 1.0 / (fl.t_melt - fl.t_room),
            m: fl.m,
            th0: 1.0,
            dth0: 0.0,
            en_n: 0.0,
            ts0: 0.0,
            inv_ts0: 0.0,
            tm0: 0.0,
        };
        (flow.th0, flow.dth0) = flow.thermal(temperature);
        if flow.kappa != 0.0 && flow.m != 1.0 {
            let ts0 = (temperature - flow.t_room) * flow.inv_span;
            if ts0 > 0.0 && ts0 < 1.0 {
                (flow.ts0, flow.inv_ts0, flow.tm0) = (ts0, 1.0 / ts0, 1.0 - flow.th0);
            }
        }
        let (dgamma, sy, hh, sq, h_free) =
            self.return_map_fast(&mut flow, q2, dt, tangent.is_some())?;
        let plastic = dgamma > 0.0;
        // 1 − a = 3μΔγ/q_tr, kept as such (b_e below needs it unrounded).
        let one_minus_a = if plastic {
            3.0 * mu * dgamma * flow.inv_q
        } else {
            0.0
        };
        let a = 1.0 - one_minus_a;
        // Σ ε_e,a² = (tr ε)²/3 + a² Σ dev² (Σ dev = 0).
        let ee = tr * tr * THIRD + a * a * dev_sq;
        let energy = 0.5 * self.lambda * tr * tr + mu * ee;
        // τ_a = K tr ε + 2μa dev_a; in-plane τ = ½(τ₁ + τ₂) I + g (B − m I)
        // with ½(τ₁ + τ₂) = K tr ε − ⅔μaδ and g = (τ₁ − τ₂)/(2ρ)
        // = μa(ε₁ − ε₂)/ρ = μa (atanh(u)/u)/m.
        let ktr = k * tr;
        let tmid = ktr - 2.0 * THIRD * mu * a * delta;
        let tau_zz = ktr + 4.0 * THIRD * mu * a * delta;
        let g = mu * a * ath * inv_mean;
        let tau = [tmid + g * hd, g * bxy, tmid - g * hd]; // xx, xy, yy
        let ij = 1.0 / j;
        let fit = [f[3] * ij, -f[2] * ij, -f[1] * ij, f[0] * ij];
        let p = [
            tau[0] * fit[0] + tau[1] * fit[2],
            tau[0] * fit[1] + tau[1] * fit[3],
            tau[1] * fit[0] + tau[2] * fit[2],
            tau[1] * fit[1] + tau[2] * fit[3],
        ];
        if plastic {
            // b_e,a = λ_a exp(−2(1 − a) dev_a) = λ_a e^ᾱ e^{±β} with
            // ᾱ = ⅔(1 − a)δ, β = −(1 − a)(ε₁ − ε₂); then (module docs, 3)
            // b_e = ½(b_e,1 + b_e,2) I + (b_e,1 − b_e,2)/(2ρ) (B − m I),
            // ½(b_e,1 + b_e,2) = m e^ᾱ (cosh β − (1 − a) u² (atanh(u)/u) shc β),
            // (b_e,1 − b_e,2)/(2ρ) = e^ᾱ (cosh β − (1 − a)(atanh(u)/u) shc β),
            // shc β = sinh β/β, b_e,3 = λ₃ e^{−2ᾱ} (det b_e = det b_tr).
            let abar = 2.0 * THIRD * one_minus_a * delta;
            let ea = exp_small(abar);
            let (ch, shc) = cosh_sinhc(one_minus_a * one_minus_a * d12_sq);
            let w = one_minus_a * ath * shc;
            let bm = ea * mean * (ch - u2 * w);
            let gb = ea * (ch - w);
            let be3 = czz * exp_small(-2.0 * abar);
            let be = [bm + gb * hd, gb * bxy, bm - gb * hd];
            // C_p⁻¹ = F⁻ᵀᵀ b_e F⁻ᵀ: first X = b_e F⁻ᵀ, then F⁻ᵀᵀ X.
            let x = [
                be[0] * fit[0] + be[1] * fit[2],
                be[0] * fit[1] + be[1] * fit[3],
                be[1] * fit[0] + be[2] * fit[2],
                be[1] * fit[1] + be[2] * fit[3],
            ];
            let pxx = fit[0] * x[0] + fit[2] * x[2];
            let pyy = fit[1] * x[1] + fit[3] * x[3];
            let pxy = 0.5 * ((fit[0] * x[1] + fit[2] * x[3]) + (fit[1] * x[0] + fit[3] * x[2]));
            history_new[..5].copy_from_slice(&[pxx, pyy, pxy, be3, eqps_n + dgamma]);
        } else {
            // Elastic: the history is copied (bit for bit).
            history_new[..5].copy_from_slice(&h[..5]);
        }

        if let Some(at) = tangent {
            // The eigenvalues λ₁,₂ = m ± ρ and eigenvectors n₁ = (c, s),
            // n₂ = (−s, c) (module docs, 1); N̄ = s_tr/|s_tr|.
            let rad = (hd * hd + bxy * bxy).sqrt();
            let lam = [mean + rad, mean - rad];
            let (c, s) = if rad == 0.0 {
                (1.0, 0.0)
            } else if hd >= 0.0 {
                let c = (0.5 * (1.0 + hd / rad)).sqrt();
                (c, bxy / (2.0 * rad * c))
            } else {
                let s = (0.5 * (1.0 - hd / rad)).sqrt();
                (bxy / (2.0 * rad * s), s)
            };
            let c1 = 2.0 * mu * a;
            // `rate_free`: H without the viscous slope, as computed (not
            // H − H_rate, which cancels when the viscous slope dominates).
            let hh = if rate_free { h_free } else { hh };
            let (c2, nb) = if plastic {
                // ε₁ − ε₂ = u atanh(u)/u, N̄_a = dev_a/√(Σ dev²).
                let d12 = rad * inv_mean * ath;
                // 1/√(Σ dev²) = √6 μ/q_tr.
                let inv_norm = 6.0_f64.sqrt() * mu * flow.inv_q;
                (
                    6.0 * mu * mu * (dgamma * flow.inv_q - (1.0 - sq) / (3.0 * mu + hh)),
                    [
                        (0.5 * d12 - delta * THIRD) * inv_norm,
                        (-0.5 * d12 - delta * THIRD) * inv_norm,
                    ],
                )
            } else {
                (0.0, [0.0; 2])
            };
            // dg[a][b] = D_ab/(2λ_b), a, b ∈ {1, 2} (two divisions).
            let half_inv = [0.5 / lam[0], 0.5 / lam[1]];
            let mut dg = [[0.0; 2]; 2];
            for (ia, row) in dg.iter_mut().enumerate() {
                for (ib, v) in row.iter_mut().enumerate() {
                    let kron = if ia == ib { 1.0 } else { 0.0 };
                    *v = (k + c1 * (kron - THIRD) + c2 * nb[ia] * nb[ib]) * half_inv[ib];
                }
            }
            // (ln λ₁ − ln λ₂)/(2(λ₁ − λ₂)) = (ε₁ − ε₂)/(2ρ) = (atanh(u)/u)/(2m).
            let g12 = c1 * 0.5 * ath * inv_mean;
            // Q = [[c, −s], [s, c]] (columns n₁, n₂), row-major.
            let q = [c, -s, s, c];
            // MQ and Qᵀ F⁻ᵀ.
            let mq = [
                m[0] * q[0] + m[1] * q[2],
                m[0] * q[1] + m[1] * q[3],
                m[2] * q[0] + m[3] * q[2],
                m[2] * q[1] + m[3] * q[3],
            ];
            let qt_fit = [
                q[0] * fit[0] + q[2] * fit[2],
                q[0] * fit[1] + q[2] * fit[3],
                q[1] * fit[0] + q[3] * fit[2],
                q[1] * fit[1] + q[3] * fit[3],
            ];
            for kk in 0..2 {
                for ll in 0..2 {
                    let (qk, ml) = ([q[2 * kk], q[2 * kk + 1]], [mq[2 * ll], mq[2 * ll + 1]]);
                    let db11 = 2.0 * qk[0] * ml[0];
                    let db22 = 2.0 * qk[1] * ml[1];
                    let db12 = qk[0] * ml[1] + qk[1] * ml[0];
                    let t11 = dg[0][0] * db11 + dg[0][1] * db22;
                    let t22 = dg[1][0] * db11 + dg[1][1] * db22;
                    let t12 = g12 * db12;
                    // Y = d̂τ (Qᵀ F⁻ᵀ), dP = Q Y.
                    let y = [
                        t11 * qt_fit[0] + t12 * qt_fit[2],
                        t11 * qt_fit[1] + t12 * qt_fit[3],
                        t12 * qt_fit[0] + t22 * qt_fit[2],
                        t12 * qt_fit[1] + t22 * qt_fit[3],
                    ];
                    let col = 2 * kk + ll;
                    for i in 0..2 {
                        for jj in 0..2 {
                            let dp = q[2 * i] * y[jj] + q[2 * i + 1] * y[2 + jj];
                            at[2 * i + jj][col] = dp - p[2 * i + ll] * fit[2 * kk + jj];
                        }
                    }
                }
            }
        }

        Ok(PointOutput {
            p,
            cauchy: [tau[0] * ij, tau[1] * ij, tau[1] * ij, tau[2] * ij],
            sigma_zz: tau_zz * ij,
            energy_density: energy,
            plastic_work: dgamma * sy,
        })
    }

    /// The return map of the 3D core ([`JohnsonCook`]'s `return_map`),
    /// evaluated as in the module docs (2). Elastic: (0, σ_y0, 0, 0, 0).
    /// `need_h`: the caller forms the tangent, so H (and s_q) must be those
    /// at the returned Δγ (after a predicted last step, one more
    /// evaluation; without the tangent they are NaN there).
    fn return_map_fast(
        &self,
        fl: &mut Flow,
        q2: f64,
        dt: f64,
        need_h: bool,
    ) -> Result<ReturnMap, MaterialError> {
        // σ_y(ε̄ᵖₙ, 0, T) ≥ A(1 − T*ᵐ) (B εⁿ ≥ 0): elastic without a
        // transcendental call or a square root (q_tr² ≤ (A(1 − T*ᵐ))²);
        // at ε̄ᵖₙ = 0 this is the whole yield test.
        let sy_floor = fl.a * fl.th0;
        if q2 <= sy_floor * sy_floor {
            return Ok((0.0, sy_floor, 0.0, 0.0, 0.0));
        }
        let q_tr = q2.sqrt();
        fl.q_tr = q_tr;
        fl.inv_q = 1.0 / q_tr;
        if fl.eqps_n > 0.0 {
            fl.en_n = (fl.n * fl.eqps_n.ln()).exp();
            fl.inv_eqps = 1.0 / fl.eqps_n;
        }
        let fl = &*fl;
        // σ_y(ε̄ᵖₙ, 0, T) = (A + B ε̄ᵖₙⁿ)(1 − T*ᵐ) < q_tr.
        let yields = || q_tr > (fl.a + fl.b * fl.en_n) * fl.th0;
        let mut lo = 0.0;
        let mut hi = q_tr / fl.mu3;
        let xk = dt * self.flow.ref_rate;
        let held = fl.kappa == 0.0;
        // With heating the temperature of the step depends on Δγ and σ_y
        // need not grow with Δγ: test the yield first, as the 3D core.
        if !held && !yields() {
            return Ok((0.0, sy_floor, 0.0, 0.0, 0.0));
        }
        if held && !yields() {
            return Ok((0.0, sy_floor, 0.0, 0.0, 0.0));
        }
        // Hardened point: start the rate branch at the predicted root
        // instead of the kink (module docs, 2).
        if dt > 0.0 && xk > lo && xk < hi && fl.eqps_n > EQPS_FLOOR && fl.c > 0.0 {
            if let Some(res) = predicted_rate_root(fl, xk, hi, need_h) {
                return Ok(res);
            }
        }
        let mut start: Option<Eval> = None;
        if dt > 0.0 && xk > lo && xk < hi {
            // ln ε = ln Δγ is needed only at ε̄ᵖₙ = 0.
            let ln_xk = if fl.eqps_n == 0.0 {
                Some(xk.ln())
            } else {
                None
            };
            let en_k = fl.pow_n(xk, ln_xk);
            let ek = fl.eval(xk, en_k, Some(0.0));
            if ek.r > 0.0 {
                // Plastic (held temperature: r(0) ≥ r(x_k) > 0), root on
                // the rate branch.
                return self.rate_branch(fl, xk, ln_xk.unwrap_or(0.0), hi, ek, en_k, need_h);
            }
            if held && !yields() {
                return Ok((0.0, sy_floor, 0.0, 0.0, 0.0));
            }
            hi = xk;
            // The same point on the rate-free branch: no viscous slope.
            start = Some(Eval {
                h: ek.h_free,
                dh: f64::NAN,
                ..ek
            });
        } else if held && !yields() {
            return Ok((0.0, sy_floor, 0.0, 0.0, 0.0));
        }
        // Rate-free branch (below the kink, or Δt = 0, or the kink beyond
        // the bracket): Newton in Δγ from the upper end, as the 3D core, or
        // (temperature held, hardened point) from the root of the model
        // linear in Δγ, q_tr − σ₀ − (3μ + H₀)Δγ = 0 (σ₀, H₀ at Δγ = 0):
        // one or two residuals fewer, and none at the far end, where
        // Δγ/ε̄ᵖₙ is large and εⁿ needs an exp/ln pair.
        let tol = 1e-14 * q_tr;
        let mut x = hi;
        let predicted = if held && fl.eqps_n > EQPS_FLOOR {
            let h0 = fl.n * fl.b * fl.en_n * fl.inv_eqps * fl.th0;
            let x0 = (q_tr - (fl.a + fl.b * fl.en_n) * fl.th0) / (fl.mu3 + h0);
            (x0 > lo && x0 < hi).then_some(x0)
        } else {
            None
        };
        let mut ev = match (predicted, start) {
            (Some(x0), _) => {
                x = x0;
                fl.eval(x, fl.pow_n(x, None), None)
            }
            (None, Some(e)) => e,
            (None, None) => fl.eval(x, fl.pow_n(x, None), None),
        };
        for _ in 0..MAX_ITER {
            if ev.r.abs() <= tol || hi - lo <= 4.0 * f64::EPSILON * hi {
                return Ok((x, ev.sy, ev.h, ev.sq, ev.h_free));
            }
            if ev.r > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let slope = fl.mu3 + ev.h;
            let mut xn = if slope > 0.0 {
                x + ev.r / slope
            } else {
                f64::NAN
            };
            if !(xn > lo && xn < hi) {
                xn = fallback(lo, hi);
            } else if held && newton_done(fl, x, xn - x, ev.h_free, tol) {
                // Predicted last step (module docs, 2).
                return Ok(accept(fl, xn, None, None, need_h));
            }
            x = xn;
            ev = fl.eval(x, fl.pow_n(x, None), None);
        }
        Err(not_converged(ev.r))
    }

    /// Newton in z = ln(Δγ/x_k) on the rate branch (Δγ ∈ (x_k, hi)),
    /// starting from the kink evaluation `ek` (z = 0, εⁿ = `en_k`);
    /// `ln_xk` = ln x_k (read only at ε̄ᵖₙ = 0).
    #[allow(clippy::too_many_arguments)]
    fn rate_branch(
        &self,
        fl: &Flow,
        xk: f64,
        ln_xk: f64,
        mut hi: f64,
        ek: Eval,
        en_k: f64,
        need_h: bool,
    ) -> Result<ReturnMap, MaterialError> {
        let tol = 1e-14 * fl.q_tr;
        let mut lo = xk;
        // Temperature held: σ_y(Δγ) ≥ σ_y(x_k) on the branch, so
        // r(Δγ) ≤ r_k − 3μ(Δγ − x_k) and the root is ≤ x_k + r_k/3μ. Where
        // 3μΔγ dominates (large Δγ) the z-step from the kink overshoots far
        // beyond it; the iteration then starts at this bound instead.
        let bound = fl.kappa == 0.0 && xk + ek.r / fl.mu3 < hi;
        if bound {
            hi = xk + ek.r / fl.mu3;
        }
        let mut first = true;
        let (mut x, mut z, mut ev, mut en) = (xk, 0.0, ek, en_k);
        for _ in 0..MAX_ITER {
            if ev.r.abs() <= tol || hi - lo <= 4.0 * f64::EPSILON * hi {
                return Ok((x, ev.sy, ev.h, ev.sq, ev.h_free));
            }
            if ev.r > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let slope = fl.mu3 + ev.h;
            // Halley in z (cubic convergence: one residual fewer than
            // Newton in the usual plate step) with r_z = −Δγ S and
            // r_zz = −Δγ S − Δγ² dH/dΔγ, S = 3μ + H:
            // dz = 2 r S / (2 Δγ S² + r (S + Δγ dH/dΔγ)); Newton's
            // dz = r/(Δγ S) when the Halley denominator is not positive
            // (or with heating, where dH/dΔγ is not formed).
            let mut halley = false;
            let dz = if slope > 0.0 {
                let den = 2.0 * x * slope * slope + ev.r * (slope + x * ev.dh);
                if den > 0.0 {
                    halley = true;
                    2.0 * ev.r * slope / den
                } else {
                    ev.r / (x * slope)
                }
            } else {
                f64::NAN
            };
            // With heating (no Halley, no bound): where 3μ + H without
            // the viscous slope dominates, r is nearly linear in Δγ, not in
            // z, and Newton in z from far right of the root would crawl
            // (~1 per step); there the step is Newton's in Δγ (the 3D
            // core's) and z follows from one ln. Otherwise Δγ = x e^{dz}:
            // the series once the steps are small (the last, converging
            // ones), libm for the first, large ones.
            let (mut xn, mut zn) =
                if fl.kappa != 0.0 && slope > 0.0 && fl.mu3 + ev.h_free >= ev.h - ev.h_free {
                    halley = false;
                    let xn = x + ev.r / slope;
                    (xn, if xn > 0.0 { (xn / xk).ln() } else { f64::NAN })
                } else if dz.abs() <= SERIES_MAX {
                    (x * exp_small(dz), z + dz)
                } else {
                    (xk * (z + dz).exp(), z + dz)
                };
            let mut en_next = None;
            if first && bound && xn >= hi {
                xn = hi;
                zn = (xn / xk).ln();
            } else if !(xn > lo && xn < hi) {
                xn = fallback(lo, hi);
                zn = (xn / xk).ln();
            } else if halley && halley_done(fl, x, dz, slope, tol) {
                // Predicted last step (module docs, 2).
                return Ok(accept(fl, xn, Some(zn), Some(ln_xk + zn), need_h));
            } else if fl.eqps_n == 0.0 && (fl.n * (zn - z)).abs() <= SERIES_MAX {
                // ε = Δγ: εⁿ = εⁿ_prev e^{n dz}.
                en_next = Some(en * exp_small(fl.n * (zn - z)));
            }
            first = false;
            x = xn;
            z = zn;
            // ln x = ln x_k + z (read only at ε̄ᵖₙ = 0, where ε = x).
            en = en_next.unwrap_or_else(|| fl.pow_n(x, Some(ln_xk + z)));
            ev = fl.eval(x, en, Some(z));
        }
        Err(not_converged(ev.r))
    }
}

/// Whether the Newton step dx from x (rate-free branch, temperature held)
/// may be the last: its error is (r″/2r′) dx² + O(dx³), so the residual
/// after it is ≈ ½|r″| dx² = ½|H′| dx², H′ = σ_h′(n − 1)/ε (1 − T*ᵐ); taken
/// when twice that is ≤ tol/10 (and |dx| ≤ 10⁻³ ε, where the quadratic
/// model holds): the accepted Δγ meets the stopping rule with a 10× margin
/// (module docs, 2). `h_free` = σ_h′(1 − T*ᵐ) at x.
#[inline]
fn newton_done(fl: &Flow, x: f64, dx: f64, h_free: f64, tol: f64) -> bool {
    let e = fl.eqps_n + x;
    dx.abs() <= 1e-3 * e && (fl.n - 1.0).abs() * h_free.abs() * dx * dx <= 0.1 * tol * e
}

/// Whether the Halley step dz from z (rate branch, temperature held) may
/// be the last: its error is ≤ K|dz|³ + O(dz⁴) with
/// K = max|r_zz/(2r_z)|² + max|r_zzz/(6r_z)| ≤ ρ₂²/4 + ρ₃/6, where (every
/// z-derivative of 3μx_k e^z equals the first; σ_h″x² = σ_h′x (n − 1)x/ε,
/// σ_h‴x³ = σ_h′x (n − 1)(n − 2)x²/ε², x/ε ≤ 1, z > 0)
/// ρ₂ = 1 + |n − 1| + 2C and ρ₃ = 1 + 3|n − 1| + |(n − 1)(n − 2)| +
/// 3C(1 + |n − 1|) bound |r_zz/r_z| and |r_zzz/r_z|. The residual after the
/// step is then ≈ Δγ S · K|dz|³; taken when twice that is ≤ tol/10 (and
/// |dz| ≤ 10⁻³): the accepted Δγ meets the stopping rule with a 10× margin
/// (module docs, 2).
#[inline]
fn halley_done(fl: &Flow, x: f64, dz: f64, slope: f64, tol: f64) -> bool {
    let d = dz.abs();
    if d > 1e-3 {
        return false;
    }
    let n1 = (fl.n - 1.0).abs();
    let rho2 = 1.0 + n1 + 2.0 * fl.c;
    let rho3 = 1.0 + 3.0 * n1 + (n1 * (fl.n - 2.0)).abs() + 3.0 * fl.c * (1.0 + n1);
    let k = 0.25 * rho2 * rho2 + rho3 / 6.0;
    2.0 * k * d * d * d * x * slope <= 0.1 * tol
}

/// W(X), X = r eᵃ (Lambert's W, i.e. the root v > 0 of v + ln v = l,
/// l = ln X = a + ln r), to a relative 5·10⁻⁵: the start is the Padé form
/// X(1 + 4X/3)/(1 + 7X/3 + 5X²/6) for X ≤ e (l ≤ 1) or v₀ = l − ln l +
/// ln l/l beyond, both within 8%, then one Halley step on v + ln v − l
/// (cubic: 8% → 4.3·10⁻⁵ at worst over l ∈ [−8, 15], checked against a
/// converged W). For X ≤ e this takes one exp and one ln (f = v₀ +
/// ln(v₀/X)), beyond it three ln. Returns (v₁, v₀, f(v₀)); NaN if X is
/// not finite and positive.
#[inline]
fn lambert_w_exp(a: f64, r: f64) -> (f64, f64, f64) {
    let x = if a < 700.0 {
        r * a.exp()
    } else {
        f64::INFINITY
    };
    let (v0, f) = if x <= std::f64::consts::E {
        let v0 = x * (1.0 + 4.0 * THIRD * x) / (1.0 + 7.0 * THIRD * x + 5.0 / 6.0 * x * x);
        (v0, v0 + (v0 / x).ln())
    } else {
        let l = a + r.ln();
        let ll = l.ln();
        let v0 = l - ll + ll / l;
        (v0, v0 + v0.ln() - l)
    };
    // f = v + ln v − l, f′ = (1 + v)/v, f″ = −1/v²:
    // dv = −2 f f′/(2f′² − f f″) = −2 f v (1 + v)/(2(1 + v)² + f).
    let vp = 1.0 + v0;
    (v0 - 2.0 * f * v0 * vp / (2.0 * vp * vp + f), v0, f)
}

/// The rate-branch root from a predicted start (ε̄ᵖₙ > 0, C > 0; module
/// docs, 2), or None (then the caller runs the
/// kink-started iteration, which brackets). With the hardening linear in
/// Δγ and its cross term with the rate factor dropped, r = 0 reads
/// a − b z − c(e^z − 1)… = 0 with a = q_tr − σ₀, b = σ₀C, S₀ = 3μ + H₀,
/// c = S₀x_k (σ₀, H₀ = σ_y and its hardening slope at Δγ = 0 and ε̇₀):
/// b z + S₀x_k e^z = a, i.e. z = a/b − W(e^l), l = a/b + ln(S₀x_k/b), and
/// one Newton step on the model with the cross term restored. From there
/// (x = x_k e^z exactly) Halley steps on the true residual, each
/// accepted only inside (x_k, hi) and below the series range of e^{dz};
/// the root lies in (x_k, hi), where (temperature held) r is monotone, so
/// it is the root. With heating H₀ includes the thermal slope at Δγ = 0,
/// the steps are Newton's in z and only |r| ≤ tol ends them.
fn predicted_rate_root(fl: &Flow, xk: f64, hi: f64, need_h: bool) -> Option<ReturnMap> {
    let tol = 1e-14 * fl.q_tr;
    let held = fl.kappa == 0.0;
    let sh0 = fl.a + fl.b * fl.en_n;
    let sigma0 = sh0 * fl.th0;
    // With heating, T = Tₙ + κΔγ(q_tr − 3μΔγ): the thermal slope
    // σ_h (d(1 − T*ᵐ)/dT) κ q_tr at Δγ = 0 joins the hardening slope.
    let h0 = fl.n * fl.b * fl.en_n * fl.inv_eqps * fl.th0 + sh0 * fl.dth0 * fl.kappa * fl.q_tr;
    let s0 = fl.mu3 + h0;
    if s0.is_nan() || s0 <= 0.0 {
        return None;
    }
    let inv_s0 = 1.0 / s0;
    let b = sigma0 * fl.c;
    let inv_b = 1.0 / b;
    let ab = (fl.q_tr - sigma0) * inv_b;
    let (v, v0, f0) = lambert_w_exp(ab, s0 * xk * inv_b);
    // One Newton step on the model with the cross term H₀x C z restored:
    // F = −H₀x C z at z_W (x_W = x_k e^{z_W} = b v/S₀), −F′ = b + S₀x +
    // H₀C x (1 + z).
    let zw = ab - v;
    let xw = b * v * inv_s0;
    let corr = -h0 * xw * fl.c * zw / (b + s0 * xw + h0 * fl.c * xw * (1.0 + zw));
    let mut z = zw + corr;
    if !(z > 0.0 && z < 700.0) {
        return None;
    }
    // x = x_k e^z without a libm exp when the W start was close: since
    // ln v₀ = f₀ − v₀ + l (f₀ = v₀ + ln v₀ − l, from the W step) and
    // l = a/b + ln(S₀x_k/b), x_k e^z = (b v₀/S₀) e^g with
    // g = z − (a/b − v₀ + f₀) = corr − f₀ − (v − v₀): x and z agree to
    // round-off.
    let g = corr - f0 - (v - v0);
    let eg = if g.abs() <= SERIES_MAX {
        exp_small(g)
    } else {
        g.exp()
    };
    let mut x = b * v0 * inv_s0 * eg;
    if !(x > xk && x < hi) {
        return None;
    }
    for _ in 0..6 {
        let ev = fl.eval(x, fl.pow_n(x, None), Some(z));
        if ev.r.abs() <= tol {
            return Some((x, ev.sy, ev.h, ev.sq, ev.h_free));
        }
        let slope = fl.mu3 + ev.h;
        if slope.is_nan() || slope <= 0.0 {
            return None;
        }
        // Halley in z with the temperature held; Newton's r/(Δγ S) with
        // heating (no dH/dΔγ there, and no early acceptance).
        let dz = if held {
            let den = 2.0 * x * slope * slope + ev.r * (slope + x * ev.dh);
            if den.is_nan() || den <= 0.0 {
                return None;
            }
            2.0 * ev.r * slope / den
        } else {
            ev.r / (x * slope)
        };
        if dz.abs() > SERIES_MAX {
            return None;
        }
        let xn = x * exp_small(dz);
        if !(xn > xk && xn < hi) {
            return None;
        }
        if held && halley_done(fl, x, dz, slope, tol) {
            return Some(accept(fl, xn, Some(z + dz), None, need_h));
        }
        x = xn;
        z += dz;
    }
    None
}

/// The return map's result at a predicted last iterate x: σ_y = q_tr − 3μx
/// (the residual there is below round-off), H, s_q and H without the
/// viscous slope from one more evaluation when the tangent needs them
/// (`rate`: Some(z) on the rate branch; `ln_x` as for [`Flow::pow_n`]).
#[inline]
fn accept(fl: &Flow, x: f64, rate: Option<f64>, ln_x: Option<f64>, need_h: bool) -> ReturnMap {
    let sy = fl.q_tr - fl.mu3 * x;
    if need_h {
        let ev = fl.eval(x, fl.pow_n(x, ln_x), rate);
        (x, sy, ev.h, ev.sq, ev.h_free)
    } else {
        (x, sy, f64::NAN, f64::NAN, f64::NAN)
    }
}
