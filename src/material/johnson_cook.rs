//! Johnson–Cook thermo-viscoplasticity at finite strain: multiplicative
//! split F = Fᵉ Fᵖ, logarithmic (Hencky) elasticity, J2 flow with the
//! exponential-map return (Simo 1992; de Souza Neto, Perić & Owen 2008,
//! ch. 14), and its exact consistent tangent.
//!
//! # Model
//!
//! ```text
//! flow stress  σ_y(ε̄ᵖ, ε̄̇ᵖ, T) = (A + B ε̄ᵖⁿ) (1 + C ln max(ε̇*, 1)) (1 − T*ᵐ)
//!              ε̇* = ε̄̇ᵖ/ε̇₀,   T* = clip((T − T_room)/(T_melt − T_room), 0, 1)
//! elasticity   ε_e = ½ ln b_e,   τ = λ tr(ε_e) 1 + 2μ ε_e       (Kirchhoff)
//! yield        Φ = q(τ) − σ_y ≤ 0,   q = √(3/2 dev τ : dev τ)
//! flow         −½ L_v b_e · b_e⁻¹ = dᵖ = ε̄̇ᵖ √(3/2) dev τ / ‖dev τ‖
//! ```
//! The yield function is written in the Kirchhoff stress τ = J σ (the
//! standard choice that makes the return exactly the small-strain radial
//! return in logarithmic strain); in uniaxial stress q(τ) = J |σ_xx|.
//!
//! *Rate clipping.* The JC rate term is a fit above the reference rate ε̇₀;
//! below it ln ε̇* < 0 would lower the stress under the static curve and
//! diverge as ε̄̇ᵖ → 0 (at the onset of yield every step has ε̄̇ᵖ → 0).
//! With ln max(ε̇*, 1) the quasi-static limit is the rate-independent JC
//! model, σ_y ≥ its static value, and σ_y is continuous in ε̄̇ᵖ. Its slope
//! jumps at ε̇* = 1 (from 0 to C σ_s/ε̄̇ᵖ); the return-map Newton first
//! evaluates the residual at the kink Δε̄ᵖ = ε̇₀ Δt, which tells on which side
//! the root lies, and then iterates with the one-sided derivative of that
//! side only, so it converges quadratically on a smooth branch.
//!
//! *Hardening slope at ε̄ᵖ = 0.* For n < 1, d(Bε̄ᵖⁿ)/dε̄ᵖ = nBε̄ᵖⁿ⁻¹ is
//! infinite at ε̄ᵖ = 0. The *value* of σ_y is never altered; only the slope
//! is evaluated at max(ε̄ᵖ, [`EQPS_FLOOR`]) (10⁻³⁰), which keeps it finite.
//! Every plastic step ends at ε̄ᵖ = ε̄ᵖₙ + Δε̄ᵖ > 0 and the Newton never
//! evaluates Δγ = 0, so the slope is exact except below 10⁻³⁰; there
//! H ≥ nB·10^{30(1−n)} (≈ 10²⁹ Pa for the placeholder constants), and the
//! only place H enters the tangent, 6μ²/(3μ + H), is then < 10⁻⁶ Pa, i.e.
//! the floor changes nothing measurable. Just above first yield the root can
//! be tiny (Δγ ≈ 10⁻³⁸ for an overstress of 10⁻¹²; Δγ ∝ overstress^{1/n}):
//! the Newton handles this by geometric bracket reduction (below).
//!
//! *Rate in the step.* ε̄̇ᵖ = Δε̄ᵖ/Δt (backward Euler). Δt = 0 means
//! quasi-static (rate term off). Temperature is an input of the step
//! (held fixed during it); `None` means T_room.
//!
//! # History
//!
//! Instead of b_e,n and F_n, the history is the plastic metric
//! C_p⁻¹ = F⁻¹ b_e F⁻ᵀ (a reference-configuration tensor) and ε̄ᵖ. The
//! trial state is then b_e,tr = F C_p,n⁻¹ Fᵀ, identical to f b_e,n fᵀ with
//! f = F F_n⁻¹, but a function of F alone; superposed rotations leave the
//! history unchanged; det C_p⁻¹ = 1 is the plastic incompressibility
//! (checked by tests). Plane strain: `[C⁻¹_p,xx, C⁻¹_p,yy, C⁻¹_p,xy,
//! C⁻¹_p,zz, ε̄ᵖ]` (xz = yz = 0 is preserved because F is block-diagonal).
//!
//! # Algorithm (one step)
//!
//! 1. b_tr = F C_p,n⁻¹ Fᵀ = Σ λ_a n_a⊗n_a (Jacobi), ε_a = ½ ln λ_a.
//! 2. s_a = 2μ dev(ε)_a, q_tr = √(3/2)|s|, N̄ = s/|s|; elastic if
//!    q_tr ≤ σ_y(ε̄ᵖₙ, 0, T).
//! 3. Otherwise solve r(Δγ) = q_tr − 3μΔγ − σ_y(ε̄ᵖₙ + Δγ, Δγ/Δt, T) = 0
//!    (Δγ ≡ Δε̄ᵖ) by Newton, r′ = −3μ − H, H = ∂σ_y/∂ε̄ᵖ + ∂σ_y/∂ε̄̇ᵖ /Δt,
//!    safeguarded by the bracket [0, q_tr/3μ] (r(q_tr/3μ) = −σ_y ≤ 0),
//!    first split at the rate kink; a step leaving the bracket is replaced
//!    by a geometric (lo = 0: hi/1000; hi > 4 lo: √(lo·hi)) or arithmetic
//!    bisection. Converged at |r| ≤ 10⁻¹⁴ q_tr or a bracket of 4 ulps.
//! 4. a = 1 − 3μΔγ/q_tr; ε_e,a = ⅓ tr ε + a dev(ε)_a (exponential map:
//!    tr ε_e = tr ε_tr, so det b_e = det b_tr = J² det C_p,n⁻¹),
//!    τ_a = K tr ε + a s_a, b_e = Σ exp(2ε_e,a) n_a⊗n_a,
//!    C_p⁻¹ = F⁻¹ b_e F⁻ᵀ, P = τ F⁻ᵀ, σ = τ/J.
//! 5. Δwᵖ = Δγ σ_y = τ : Δγ √(3/2) N̄ — the Kirchhoff stress power of the
//!    plastic flow, i.e. plastic work per *reference* volume, backward
//!    Euler (end-of-step σ_y). Stored energy W = ½λ (tr ε_e)² + μ ε_e:ε_e
//!    per reference volume (plastic flow is isochoric).
//!
//! # Derivation
//!
//! Exact linearisation of steps 1–4 at fixed history, A = ∂P/∂F.
//!
//! (i) P = τ F⁻ᵀ ⇒ dP = dτ F⁻ᵀ − P dFᵀ F⁻ᵀ, i.e.
//! A_ijkl = (∂τ_im/∂F_kl) F⁻ᵀ_mj − P_il F⁻ᵀ_kj.
//!
//! (ii) b_tr = F C_p⁻¹ Fᵀ ⇒ db = dF M + (dF M)ᵀ with M = C_p⁻¹ Fᵀ. In the
//! eigenbasis Q (columns n_a), for dF = e_k⊗e_l:
//! d̂b_ab = Q_ka (MQ)_lb + Q_kb (MQ)_la.
//!
//! (iii) ε = ½ ln b is an isotropic tensor function. Differentiating
//! Σ_a ½ ln λ_a E_a with dλ_a = E_a : db and the eigenprojection derivative
//! dE_a = Σ_{b≠a} (E_a db E_b + E_b db E_a)/(λ_a − λ_b) gives, in the
//! eigenbasis (Daleckii–Krein form),
//! ```text
//! d̂ε_aa = d̂b_aa / (2λ_a),
//! d̂ε_ab = g_ab d̂b_ab,   g_ab = (ln λ_a − ln λ_b) / (2(λ_a − λ_b))   (a ≠ b).
//! ```
//! Repeated eigenvalues: with u = (λ_a − λ_b)/(λ_a + λ_b),
//! g_ab = atanh(u) / (u (λ_a + λ_b)), whose limit u → 0 is 1/(λ_a + λ_b) =
//! 1/(2λ) — the same as the diagonal entry. This is evaluated without
//! cancellation (series 1 + u²/3 for |u| < 10⁻⁸), so equal stretches need no
//! special case and any orthonormal Q of the degenerate eigenspace gives the
//! same A.
//!
//! (iv) τ = τ̂(ε_tr) is the small-strain return in logarithmic strain, an
//! isotropic function coaxial with ε_tr. Its principal (diagonal) block is
//! the classical consistent modulus (de Souza Neto et al. eq. 7.120):
//! ```text
//! D_ab = ∂τ_a/∂ε_b = K + 2μ a (δ_ab − ⅓) + 6μ² (Δγ/q_tr − 1/(3μ + H)) N̄_a N̄_b
//! ```
//! from dΔγ = √6 μ N̄·dε / (3μ + H) (linearised r = 0) and
//! dN̄ = 2μ/|s| (I − N̄⊗N̄) I_dev dε. H = dσ_y/dΔγ carries the hardening,
//! the rate term (∂σ_y/∂ε̄̇ᵖ)/Δt (one-sided: zero while ε̇* ≤ 1) and the
//! thermal softening factor (1 − T*ᵐ), which multiplies σ_y and both
//! slopes. The off-diagonal (shear) entries in the eigenbasis are
//! (τ_a − τ_b)/(ε_a − ε_b) = 2μ a, finite for every a, b. Elastic: Δγ = 0,
//! a = 1, last term absent.
//!
//! (v) d̂τ_aa = Σ_b D_ab d̂ε_bb, d̂τ_ab = 2μ a d̂ε_ab; dτ = Q d̂τ Qᵀ, and
//! (i) gives dP = Q (d̂τ (Qᵀ F⁻ᵀ)) − P_il F⁻ᵀ_kj for each of the nine
//! unit dF (≈ 60 multiplications each).
//!
//! Plane strain: the [`Material`] implementation uses a specialised path
//! (module `plane`: closed-form 2×2 eigen-decomposition plus z, the return
//! map with one ln/exp pair per residual, the tangent in 2×2 blocks; its
//! docs give the formulas) that computes the same update and the same
//! in-plane block A_ijkl, i, j, k, l ∈ {x, y}, as this 3D core with F₃₃ = 1.
//! The 3D route stays callable as the reference:
//! [`JohnsonCook::update_plane_via_3d`],
//! [`JohnsonCook::update_plane_with_tangent_via_3d`].

use nalgebra::{Matrix3, Vector3};

use super::tensor3::{arr, from_spectral, mat, sym, sym_eigen, Tangent3, I3, M3};
use super::{Material, MaterialError, PointInput, PointOutput, Tangent2, Tensor2};

mod plane;

/// Floor on ε̄ᵖ used only where the hardening *slope* nBε̄ᵖⁿ⁻¹ is evaluated
/// (it is infinite at 0 for n < 1). The flow stress itself is not floored.
pub const EQPS_FLOOR: f64 = 1e-30;

/// Return-map Newton: maximum iterations (bisection-guarded; typically 4–8).
const MAX_ITER: usize = 100;

/// The inputs every update checks before it computes: det F = J > 0 and
/// finite, Δt ≥ 0 and finite, a finite temperature (shared by the 3D core
/// and the plane-strain path).
pub(crate) fn check_step(j: f64, dt: f64, temperature: f64) -> Result<(), MaterialError> {
    if j.is_nan() || j <= 0.0 || !j.is_finite() {
        return Err(MaterialError::Inverted { det_f: j });
    }
    if dt.is_nan() || dt < 0.0 || dt.is_infinite() {
        return Err(MaterialError::InvalidInput {
            what: "dt",
            value: dt,
        });
    }
    if !temperature.is_finite() {
        return Err(MaterialError::InvalidInput {
            what: "temperature",
            value: temperature,
        });
    }
    Ok(())
}

/// Johnson–Cook flow-stress parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JohnsonCookFlow {
    /// Initial yield stress A [Pa].
    pub a: f64,
    /// Hardening modulus B [Pa].
    pub b: f64,
    /// Hardening exponent n [-] (> 0).
    pub n: f64,
    /// Rate sensitivity C [-] (≥ 0).
    pub c: f64,
    /// Thermal softening exponent m [-] (> 0).
    pub m: f64,
    /// Reference plastic strain rate ε̇₀ [1/s] (> 0).
    pub ref_rate: f64,
    /// Room (reference) temperature [K].
    pub t_room: f64,
    /// Melting temperature [K] (> T_room).
    pub t_melt: f64,
}

/// The flow stress and its one-sided partial derivatives at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowStress {
    /// σ_y [Pa].
    pub value: f64,
    /// ∂σ_y/∂ε̄ᵖ [Pa] (slope floored at [`EQPS_FLOOR`]).
    pub d_eqps: f64,
    /// ∂σ_y/∂ε̄̇ᵖ [Pa·s]; 0 while ε̇* ≤ 1 (the derivative from the side the
    /// point is on; at exactly ε̇* = 1, the left one).
    pub d_rate: f64,
    /// ∂σ_y/∂T [Pa/K]; 0 outside 0 < T* < 1 (where T* is clipped).
    pub d_temp: f64,
}

/// A model parameter outside its admissible range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("material parameter {name} = {value:e}: must be {requirement}")]
pub struct ParameterError {
    /// Parameter name.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// What is required.
    pub requirement: &'static str,
}

fn check(
    ok: bool,
    name: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), ParameterError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParameterError {
            name,
            value,
            requirement,
        })
    }
}

impl JohnsonCookFlow {
    /// Checks the admissible ranges (A ≥ 0, B ≥ 0, n > 0, C ≥ 0, m > 0,
    /// ε̇₀ > 0, 0 < T_room < T_melt, all finite).
    pub fn validate(&self) -> Result<(), ParameterError> {
        check(self.a >= 0.0, "A", self.a, "≥ 0")?;
        check(self.b >= 0.0, "B", self.b, "≥ 0")?;
        check(self.n > 0.0, "n", self.n, "> 0")?;
        check(self.c >= 0.0, "C", self.c, "≥ 0")?;
        check(self.m > 0.0, "m", self.m, "> 0")?;
        check(self.ref_rate > 0.0, "ref_rate", self.ref_rate, "> 0")?;
        check(self.t_room > 0.0, "t_room", self.t_room, "> 0")?;
        check(self.t_melt > self.t_room, "t_melt", self.t_melt, "> t_room")?;
        Ok(())
    }

    /// Homologous temperature T* = (T − T_room)/(T_melt − T_room) clipped to
    /// [0, 1] (no hardening below room temperature, no strength above melt).
    pub fn homologous_temperature(&self, t: f64) -> f64 {
        ((t - self.t_room) / (self.t_melt - self.t_room)).clamp(0.0, 1.0)
    }

    /// Thermal factor 1 − T*ᵐ ∈ [0, 1].
    pub fn thermal_factor(&self, t: f64) -> f64 {
        1.0 - self.homologous_temperature(t).powf(self.m)
    }

    /// Rate factor 1 + C ln max(ε̄̇ᵖ/ε̇₀, 1) ≥ 1.
    pub fn rate_factor(&self, rate: f64) -> f64 {
        let x = rate / self.ref_rate;
        if x > 1.0 {
            1.0 + self.c * x.ln()
        } else {
            1.0
        }
    }

    /// σ_y(ε̄ᵖ, ε̄̇ᵖ, T) (ε̄ᵖ < 0 is read as 0).
    pub fn flow_stress(&self, eqps: f64, rate: f64, t: f64) -> f64 {
        self.evaluate(eqps, rate, t).value
    }

    /// σ_y and its one-sided partial derivatives.
    pub fn evaluate(&self, eqps: f64, rate: f64, t: f64) -> FlowStress {
        let e = eqps.max(0.0);
        // One power serves both: εⁿ⁻¹ = εⁿ/ε (above the floor, where the
        // slope is read at the floor instead).
        let en = e.powf(self.n);
        let hard = self.a + self.b * en;
        let d_hard = if e > EQPS_FLOOR {
            self.n * self.b * en / e
        } else {
            self.n * self.b * EQPS_FLOOR.powf(self.n - 1.0)
        };
        let x = rate / self.ref_rate;
        let (rf, d_rf) = if x > 1.0 {
            (1.0 + self.c * x.ln(), self.c / rate)
        } else {
            (1.0, 0.0)
        };
        // 1 − T*ᵐ and its slope −m T*ᵐ⁻¹/(T_melt − T_room), with
        // T*ᵐ⁻¹ = T*ᵐ/T* inside (0, 1) (one power for both).
        let ts = (t - self.t_room) / (self.t_melt - self.t_room);
        let (th, d_th) = if ts > 0.0 && ts < 1.0 {
            let tm = ts.powf(self.m);
            (1.0 - tm, -self.m * tm / ts / (self.t_melt - self.t_room))
        } else if ts <= 0.0 {
            (1.0, 0.0)
        } else {
            // At or above the melting point (and NaN, which propagates).
            (self.thermal_factor(t), 0.0)
        };
        FlowStress {
            value: hard * rf * th,
            d_eqps: d_hard * rf * th,
            d_rate: hard * d_rf * th,
            d_temp: hard * rf * d_th,
        }
    }
}

/// Johnson–Cook finite-strain J2 thermo-viscoplastic solid (see the module
/// docs). Implements [`Material`] in plane strain; [`JohnsonCook::update3`]
/// is the full 3D core.
#[derive(Debug, Clone)]
pub struct JohnsonCook {
    /// Reference density [kg/m³].
    pub density: f64,
    /// Lamé λ [Pa].
    pub lambda: f64,
    /// Shear modulus μ [Pa].
    pub mu: f64,
    /// Flow-stress parameters.
    pub flow: JohnsonCookFlow,
    /// Adiabatic heating inside the step, κ = β/(ρ₀ c_p) [K m³/J]: the
    /// return map evaluates σ_y at T = Tₙ + κ Δwᵖ of the step itself, so
    /// thermal softening enters the consistent tangent (0: isothermal
    /// update at the given temperature; set by a scene with heat on).
    pub heating: f64,
}

/// 3D history: plastic metric C_p⁻¹ (symmetric, det = 1) and ε̄ᵖ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State3 {
    /// C_p⁻¹ = F⁻¹ b_e F⁻ᵀ.
    pub cp_inv: M3,
    /// Equivalent plastic strain ε̄ᵖ.
    pub eqps: f64,
}

impl Default for State3 {
    /// The virgin state C_p⁻¹ = I, ε̄ᵖ = 0.
    fn default() -> Self {
        State3 {
            cp_inv: I3,
            eqps: 0.0,
        }
    }
}

/// Result of a 3D update.
#[derive(Debug, Clone, Copy)]
pub struct Update3 {
    /// First Piola–Kirchhoff stress P.
    pub p: M3,
    /// Kirchhoff stress τ = J σ.
    pub kirchhoff: M3,
    /// Cauchy stress σ.
    pub cauchy: M3,
    /// Elastic left Cauchy–Green tensor b_e at the end of the step.
    pub be: M3,
    /// Logarithmic elastic strain ε_e = ½ ln b_e.
    pub elastic_strain: M3,
    /// New history.
    pub state: State3,
    /// Δε̄ᵖ of the step.
    pub delta_eqps: f64,
    /// σ_y at the end of the step (= q(τ) when plastic).
    pub flow_stress: f64,
    /// Δwᵖ = Δε̄ᵖ σ_y, plastic work per reference volume [J/m³].
    pub plastic_work: f64,
    /// Stored energy density per reference volume [J/m³].
    pub energy_density: f64,
    /// J = det F.
    pub j: f64,
}

impl JohnsonCook {
    /// From density, Young's modulus, Poisson's ratio and the flow
    /// parameters, validated.
    pub fn new(
        density: f64,
        young: f64,
        poisson: f64,
        flow: JohnsonCookFlow,
    ) -> Result<Self, ParameterError> {
        check(density > 0.0, "density", density, "> 0")?;
        check(young > 0.0, "E", young, "> 0")?;
        check(
            poisson > -1.0 && poisson < 0.5,
            "nu",
            poisson,
            "in (−1, 0.5)",
        )?;
        flow.validate()?;
        let (lambda, mu) = super::lame_from_young(young, poisson);
        Ok(JohnsonCook {
            density,
            lambda,
            mu,
            flow,
            heating: 0.0,
        })
    }

    /// Bulk modulus K = λ + ⅔μ.
    pub fn bulk(&self) -> f64 {
        self.lambda + 2.0 / 3.0 * self.mu
    }

    /// ε̄ᵖ from a plane-strain history slice.
    pub fn eqps(history: &[f64]) -> f64 {
        history.get(4).copied().unwrap_or(0.0)
    }

    /// The 3D state stored in a plane-strain history slice (length ≥ 5).
    pub fn state_from_history(history: &[f64]) -> Result<State3, MaterialError> {
        if history.len() < 5 {
            return Err(MaterialError::InvalidInput {
                what: "johnson_cook history length",
                value: history.len() as f64,
            });
        }
        let h = history;
        Ok(State3 {
            cp_inv: [[h[0], h[2], 0.0], [h[2], h[1], 0.0], [0.0, 0.0, h[3]]],
            eqps: h[4],
        })
    }

    /// b_e = F C_p⁻¹ Fᵀ for a plane-strain F and history (post-processing).
    pub fn elastic_left_cauchy_green(f: &Tensor2, history: &[f64]) -> Result<M3, MaterialError> {
        let s = Self::state_from_history(history)?;
        let f3 = mat(&f3_from_plane(f));
        Ok(arr(&sym(&(f3 * (mat(&s.cp_inv) * f3.transpose())))))
    }

    /// 3D update (history `old` fixed).
    pub fn update3(
        &self,
        f: &M3,
        dt: f64,
        temperature: f64,
        old: &State3,
    ) -> Result<Update3, MaterialError> {
        self.core(f, dt, temperature, old, None, false)
    }

    /// 3D update and its exact consistent tangent
    /// `a[3i + j][3k + l] = ∂P_ij/∂F_kl`.
    pub fn update3_with_tangent(
        &self,
        f: &M3,
        dt: f64,
        temperature: f64,
        old: &State3,
    ) -> Result<(Update3, Tangent3), MaterialError> {
        let mut a = [[0.0; 9]; 9];
        let u = self.core(f, dt, temperature, old, Some((&mut a, false)), false)?;
        Ok((u, a))
    }

    /// Scalar return map: Δγ solving q_tr − 3μΔγ − σ_y(ε̄ᵖₙ + Δγ, Δγ/Δt, T(Δγ))
    /// = 0, with T(Δγ) = T + κ Δγ (q_tr − 3μΔγ) (κ = `heating`; at the
    /// solution q_tr − 3μΔγ = σ_y, so this is T + κ Δwᵖ). Returns Δγ, σ_y and
    /// H = dσ_y/dΔγ along the residual (including −σ_T κ (q_tr − 6μΔγ)), and
    /// s_q = ∂σ_y/∂q_tr = σ_T κ Δγ (the temperature's dependence on q_tr).
    fn return_map(
        &self,
        q_tr: f64,
        eqps_n: f64,
        dt: f64,
        t: f64,
    ) -> Result<(f64, f64, f64, f64, f64), MaterialError> {
        let mu3 = 3.0 * self.mu;
        let kappa = self.heating;
        let eval = |x: f64| {
            let (rate, inv_dt) = if dt > 0.0 {
                (x / dt, 1.0 / dt)
            } else {
                (0.0, 0.0)
            };
            let tx = t + kappa * x * (q_tr - mu3 * x);
            let fl = self.flow.evaluate(eqps_n + x, rate, tx);
            let h = fl.d_eqps + fl.d_rate * inv_dt + fl.d_temp * kappa * (q_tr - 2.0 * mu3 * x);
            (
                q_tr - mu3 * x - fl.value,
                fl.value,
                h,
                fl.d_temp * kappa * x,
                fl.d_rate * inv_dt,
            )
        };
        let mut lo = 0.0;
        let mut hi = q_tr / mu3;
        // Locate the side of the rate kink ε̇* = 1 (Δγ = ε̇₀Δt) first, so the
        // Newton runs on one smooth branch with its one-sided slope.
        if dt > 0.0 {
            let xk = dt * self.flow.ref_rate;
            if xk > lo && xk < hi {
                let (rk, _, _, _, _) = eval(xk);
                if rk > 0.0 {
                    lo = xk;
                } else {
                    hi = xk;
                }
            }
        }
        // Start at the upper end: r is (for the JC form) convex decreasing
        // on each branch, so the first Newton step lands at or left of the
        // root and the iteration is then monotone.
        let mut x = hi;
        let tol = 1e-14 * q_tr;
        let mut last_r = f64::NAN;
        for _ in 0..MAX_ITER {
            let (r, sy, h, sq, hr) = eval(x);
            last_r = r;
            if r.abs() <= tol || hi - lo <= 4.0 * f64::EPSILON * hi {
                return Ok((x, sy, h, sq, hr));
            }
            if r > 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            // With strong thermal softening mu3 + h can fall to or below
            // zero; the bracket then takes over.
            let slope = mu3 + h;
            let mut xn = if slope > 0.0 { x + r / slope } else { f64::NAN };
            if !(xn > lo && xn < hi) {
                // Newton left the bracket (it overshoots to Δγ < 0 from the
                // right when the n < 1 power law dominates near Δγ = 0):
                // shrink the bracket geometrically while it spans decades
                // (roots as small as 1e-38 occur just above yield), then by
                // halving.
                xn = if lo == 0.0 {
                    1e-3 * hi
                } else if hi > 4.0 * lo {
                    (lo * hi).sqrt()
                } else {
                    0.5 * (lo + hi)
                };
            }
            x = xn;
        }
        Err(MaterialError::NotConverged {
            what: "johnson_cook return map",
            iterations: MAX_ITER,
            residual: last_r,
        })
    }

    fn core(
        &self,
        f: &M3,
        dt: f64,
        temperature: f64,
        old: &State3,
        tangent: Option<(&mut Tangent3, bool)>,
        rate_free: bool,
    ) -> Result<Update3, MaterialError> {
        let f = mat(f);
        let j = f.determinant();
        check_step(j, dt, temperature)?;
        let (lam_e, mu) = (self.lambda, self.mu);
        let k = self.bulk();
        let fit = f
            .try_inverse()
            .ok_or(MaterialError::Inverted { det_f: j })?
            .transpose();
        let cp_inv_old = mat(&old.cp_inv);
        let m = cp_inv_old * f.transpose(); // M = C_p⁻¹ Fᵀ
        let btr = sym(&(f * m));
        let (lam, q) = sym_eigen(&btr);
        if lam.iter().any(|&l| l.is_nan() || l <= 0.0) {
            return Err(MaterialError::Inverted { det_f: j });
        }
        let eps = lam.map(|l| 0.5 * l.ln());
        let tr = eps[0] + eps[1] + eps[2];
        let dev = eps.map(|e| e - tr / 3.0);
        let s_tr = dev.map(|d| 2.0 * mu * d);
        let s_norm = (s_tr[0] * s_tr[0] + s_tr[1] * s_tr[1] + s_tr[2] * s_tr[2]).sqrt();
        let q_tr = 1.5_f64.sqrt() * s_norm;
        let sy0 = self.flow.evaluate(old.eqps, 0.0, temperature).value;
        let (dgamma, sy, h, sq, h_rate) = if q_tr > sy0 {
            self.return_map(q_tr, old.eqps, dt, temperature)?
        } else {
            (0.0, sy0, 0.0, 0.0, 0.0)
        };
        let plastic = dgamma > 0.0;
        let a = if plastic {
            1.0 - 3.0 * mu * dgamma / q_tr
        } else {
            1.0
        };
        let eps_e = Vector3::from_fn(|i, _| tr / 3.0 + a * dev[i]);
        let tau_p = Vector3::from_fn(|i, _| k * tr + a * s_tr[i]);
        let tau = from_spectral(&q, &tau_p);
        let p = tau * fit;
        // Elastic step: C_p⁻¹ is unchanged exactly (copied, so no round-off
        // drift accumulates over elastic steps) and b_e = b_tr.
        let (be, cp_inv) = if plastic {
            let be = from_spectral(&q, &eps_e.map(|e| (2.0 * e).exp()));
            (be, arr(&sym(&(fit.transpose() * (be * fit)))))
        } else {
            (btr, old.cp_inv)
        };
        let cauchy = tau.map(|v| v / j);
        let energy = 0.5 * lam_e * tr * tr + mu * eps_e.norm_squared();

        // `in_plane`: only the columns k, l ∈ {x, y} (plane strain).
        if let Some((at, in_plane)) = tangent {
            // Principal consistent modulus D_ab and the eigenbasis shear
            // modulus 2μa (Derivation (iv)).
            let c1 = 2.0 * mu * a;
            // dΔγ/dq_tr from q_tr − 3μΔγ = σ_y(Δγ, q_tr): (1 − s_q)/(3μ + H)
            // (1/(3μ + H) for an isothermal update, s_q = 0).
            // `rate_free`: the stability tangent, without the viscous
            // term (∂σ_y/∂ε̄̇ᵖ)/Δt, which alone would keep every rate-dependent
            // state elliptic (src/fracture/acoustic.rs says why).
            let h = if rate_free { h - h_rate } else { h };
            let (c2, nb) = if plastic && s_norm > 0.0 {
                (
                    6.0 * mu * mu * (dgamma / q_tr - (1.0 - sq) / (3.0 * mu + h)),
                    s_tr / s_norm,
                )
            } else {
                (0.0, Vector3::zeros())
            };
            // Dg_ab = D_ab / (2λ_b): combines (iii) diagonal and (iv).
            let dg = Matrix3::from_fn(|ia, ib| {
                let delta = if ia == ib { 1.0 } else { 0.0 };
                let d = k + c1 * (delta - 1.0 / 3.0) + c2 * nb[ia] * nb[ib];
                d / (2.0 * lam[ib])
            });
            // Off-diagonal: G_ab = 2μa · g_ab (divided difference of ½ ln).
            let g = Matrix3::from_fn(|ia, ib| {
                if ia == ib {
                    0.0
                } else {
                    c1 * half_log_divided_difference(lam[ia], lam[ib])
                }
            });
            let mq = m * q;
            let qt_fit = q.transpose() * fit;
            let n_cols = if in_plane { 2 } else { 3 };
            for kk in 0..n_cols {
                for ll in 0..n_cols {
                    // d̂b = X + Xᵀ, X_ab = Q_ka (MQ)_lb  (Derivation (ii)).
                    // d̂τ_ab = G_ab d̂b_ab off the diagonal, d̂τ_aa = Σ_b Dg_ab d̂b_bb.
                    let mut dtau = Matrix3::from_fn(|ia, ib| {
                        let db = q[(kk, ia)] * mq[(ll, ib)] + q[(kk, ib)] * mq[(ll, ia)];
                        if ia == ib {
                            db
                        } else {
                            g[(ia, ib)] * db
                        }
                    });
                    dtau.set_diagonal(&(dg * dtau.diagonal()));
                    // dP = Q (d̂τ (Qᵀ F⁻ᵀ)) − P_il F⁻ᵀ_kj.
                    let dp = q * (dtau * qt_fit);
                    let col = 3 * kk + ll;
                    for i in 0..3 {
                        for jj in 0..3 {
                            at[3 * i + jj][col] = dp[(i, jj)] - p[(i, ll)] * fit[(kk, jj)];
                        }
                    }
                }
            }
        }

        let eps_e_t = from_spectral(&q, &eps_e);
        Ok(Update3 {
            p: arr(&p),
            kirchhoff: arr(&tau),
            cauchy: arr(&cauchy),
            be: arr(&be),
            elastic_strain: arr(&eps_e_t),
            state: State3 {
                cp_inv,
                eqps: old.eqps + dgamma,
            },
            delta_eqps: dgamma,
            flow_stress: sy,
            plastic_work: dgamma * sy,
            energy_density: energy,
            j,
        })
    }

    fn plane(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
        tangent: Option<&mut Tangent3>,
        rate_free: bool,
    ) -> Result<PointOutput, MaterialError> {
        let tangent = tangent.map(|a| (a, true));
        let old = Self::state_from_history(history_old)?;
        if history_new.len() < 5 {
            return Err(MaterialError::InvalidInput {
                what: "johnson_cook history length",
                value: history_new.len() as f64,
            });
        }
        let f3 = f3_from_plane(&input.f);
        let t = input.temperature.unwrap_or(self.flow.t_room);
        let u = self.core(&f3, input.dt, t, &old, tangent, rate_free)?;
        let c = &u.state.cp_inv;
        history_new[..5].copy_from_slice(&[c[0][0], c[1][1], c[0][1], c[2][2], u.state.eqps]);
        Ok(PointOutput {
            p: [u.p[0][0], u.p[0][1], u.p[1][0], u.p[1][1]],
            cauchy: [
                u.cauchy[0][0],
                u.cauchy[0][1],
                u.cauchy[1][0],
                u.cauchy[1][1],
            ],
            sigma_zz: u.cauchy[2][2],
            energy_density: u.energy_density,
            plastic_work: u.plastic_work,
        })
    }
}

/// (ln x − ln y) / (2(x − y)) for x, y > 0, with the limit 1/(2x) at x = y,
/// via atanh(u)/(u(x + y)), u = (x − y)/(x + y): no cancellation.
#[inline]
pub fn half_log_divided_difference(x: f64, y: f64) -> f64 {
    let s = x + y;
    let u = (x - y) / s;
    if u.abs() < 1e-8 {
        (1.0 + u * u / 3.0) / s
    } else {
        u.atanh() / (u * s)
    }
}

#[inline]
fn f3_from_plane(f: &Tensor2) -> M3 {
    [[f[0], f[1], 0.0], [f[2], f[3], 0.0], [0.0, 0.0, 1.0]]
}

impl Material for JohnsonCook {
    fn density(&self) -> f64 {
        self.density
    }
    fn lame(&self) -> (f64, f64) {
        (self.lambda, self.mu)
    }
    fn history_len(&self) -> usize {
        5
    }
    fn init_history(&self, history: &mut [f64]) {
        let v = [1.0, 1.0, 0.0, 1.0, 0.0];
        let n = history.len().min(5);
        history[..n].copy_from_slice(&v[..n]);
    }
    fn update(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<PointOutput, MaterialError> {
        self.plane_fast(input, history_old, history_new, None, false)
    }
    fn update_with_tangent(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<(PointOutput, Tangent2), MaterialError> {
        let mut a = [[0.0; 4]; 4];
        let out = self.plane_fast(input, history_old, history_new, Some(&mut a), false)?;
        Ok((out, a))
    }
    fn stability_tangent(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<Tangent2, MaterialError> {
        let mut a = [[0.0; 4]; 4];
        self.plane_fast(input, history_old, history_new, Some(&mut a), true)?;
        Ok(a)
    }
    fn name(&self) -> &'static str {
        "johnson_cook"
    }
    fn equivalent_plastic_strain(&self, history: &[f64]) -> Option<f64> {
        history.get(4).copied()
    }
}

impl JohnsonCook {
    /// The plane-strain update through the 3D core (F₃₃ = 1): the
    /// reference for the specialised path that [`Material::update`] uses
    /// (same results to round-off; slower).
    pub fn update_plane_via_3d(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<PointOutput, MaterialError> {
        self.plane(input, history_old, history_new, None, false)
    }

    /// The plane-strain update and its in-plane tangent block through the
    /// 3D core (`rate_free`: without the viscous term, as
    /// [`Material::stability_tangent`]): the reference for
    /// [`Material::update_with_tangent`].
    pub fn update_plane_with_tangent_via_3d(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
        rate_free: bool,
    ) -> Result<(PointOutput, Tangent2), MaterialError> {
        self.plane_tangent(input, history_old, history_new, rate_free)
    }

    /// The plane-strain update and its in-plane tangent block (`rate_free`:
    /// without the viscous term, for the stability check).
    fn plane_tangent(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
        rate_free: bool,
    ) -> Result<(PointOutput, Tangent2), MaterialError> {
        let mut a3 = [[0.0; 9]; 9];
        let out = self.plane(input, history_old, history_new, Some(&mut a3), rate_free)?;
        let mut a = [[0.0; 4]; 4];
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    for l in 0..2 {
                        a[2 * i + j][2 * k + l] = a3[3 * i + j][3 * k + l];
                    }
                }
            }
        }
        Ok((out, a))
    }
}
