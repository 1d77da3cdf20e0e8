//! Constitutive models behind one trait.
//!
//! A material takes the deformation gradient (and, for path-dependent models,
//! the history of the previous step) and returns the first Piola–Kirchhoff
//! stress. State goes in and comes out explicitly: no hidden globals, so a
//! failed Newton step can roll history back and a checkpoint can save it.
//!
//! Plane strain: the in-plane F is 2×2 and F₃₃ = 1. Tensors are row-major
//! `[a11, a12, a21, a22]`.

pub mod driver;
pub mod elastic;
pub mod isothermal;
pub mod johnson_cook;
pub mod tensor3;

pub use elastic::{NeoHookean, SaintVenantKirchhoff};
pub use isothermal::Isothermal;
pub use johnson_cook::{JohnsonCook, JohnsonCookFlow};

/// In-plane 2×2 tensor, row-major `[a11, a12, a21, a22]`.
pub type Tensor2 = [f64; 4];

/// In-plane fourth-order tangent A = ∂P/∂F: `a[2i + j][2k + l] = ∂P_ij/∂F_kl`
/// (row-major index pairs, as in [`Tensor2`]).
pub type Tangent2 = [[f64; 4]; 4];

/// Relative step of the central finite-difference tangent
/// ([`fd_tangent`]): truncation ~h² ≈ 1e-12, round-off ~ε/h ≈ 1e-10 of the
/// stress scale.
pub const FD_TANGENT_STEP: f64 = 1e-6;

/// What a material point receives.
#[derive(Debug, Clone, Copy)]
pub struct PointInput {
    /// Deformation gradient F at the end of the step (in-plane; F₃₃ = 1).
    pub f: Tensor2,
    /// Time step [s] (rate-dependent models).
    pub dt: f64,
    /// Temperature [K], when the scene has a temperature field.
    pub temperature: Option<f64>,
}

/// What a material point returns.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct PointOutput {
    /// First Piola–Kirchhoff stress P (in-plane).
    pub p: Tensor2,
    /// Cauchy stress σ: `[σxx, σxy, σyx, σyy]` plus σzz in `sigma_zz`.
    pub cauchy: Tensor2,
    /// Out-of-plane Cauchy stress σzz (plane strain).
    pub sigma_zz: f64,
    /// Stored (elastic) energy density per reference volume [J/m³].
    pub energy_density: f64,
    /// Plastic work increment per reference volume over the step [J/m³].
    pub plastic_work: f64,
}

/// A material update failed (e.g. an inverted element: det F ≤ 0).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// det F ≤ 0: the material point is inverted.
    #[error("material point inverted (det F = {det_f:.3e})")]
    Inverted {
        /// The determinant found.
        det_f: f64,
    },
    /// A local (return-map) Newton iteration did not converge.
    #[error("{what}: no convergence after {iterations} iterations (residual {residual:.3e})")]
    NotConverged {
        /// Which model / loop.
        what: &'static str,
        /// Iterations spent.
        iterations: usize,
        /// Last residual (in the loop's own units).
        residual: f64,
    },
    /// An input the model cannot use (NaN temperature, negative dt, …).
    #[error("invalid material input: {what} = {value:.6e}")]
    InvalidInput {
        /// What was wrong.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
}

/// A constitutive model.
pub trait Material: Send + Sync + std::fmt::Debug {
    /// Reference density ρ₀ [kg/m³].
    fn density(&self) -> f64;
    /// Lamé constants (λ, μ) of the small-strain tangent at the reference
    /// state, used by the stable time step estimate.
    fn lame(&self) -> (f64, f64);
    /// Number of history variables per integration point (0 for elastic).
    fn history_len(&self) -> usize {
        0
    }
    /// False when [`Material::update`] never reports plastic work (elastic
    /// models): the explicit step then skips the plastic-work sum.
    fn dissipates(&self) -> bool {
        true
    }
    /// Initial history values.
    fn init_history(&self, _history: &mut [f64]) {}
    /// Stress update from F (and the previous history).
    fn update(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<PointOutput, MaterialError>;
    /// Short name for logs.
    fn name(&self) -> &'static str;
    /// The tangent the stability check reads (src/fracture/acoustic.rs):
    /// the consistent tangent of the update, except that rate-dependent
    /// models leave out their viscous term (∂σ_y/∂ε̄̇ᵖ)/Δt, which grows
    /// without bound as Δt → 0 and would keep every state elliptic
    /// (viscoplastic regularisation). Default: the consistent tangent.
    fn stability_tangent(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<Tangent2, MaterialError> {
        Ok(self.update_with_tangent(input, history_old, history_new)?.1)
    }
    /// Equivalent plastic strain ε̄ᵖ stored in a history (None for models
    /// without plasticity).
    fn equivalent_plastic_strain(&self, _history: &[f64]) -> Option<f64> {
        None
    }
    /// Stress update plus the consistent (algorithmic) tangent
    /// A = ∂P/∂F of *this* update (history_old fixed), in-plane block.
    ///
    /// The default calls [`Material::update`] once and adds the central
    /// finite-difference tangent [`fd_tangent`] (8 more updates, one scratch
    /// history allocation), so every model has a tangent; models with an
    /// analytical one override this.
    fn update_with_tangent(
        &self,
        input: &PointInput,
        history_old: &[f64],
        history_new: &mut [f64],
    ) -> Result<(PointOutput, Tangent2), MaterialError> {
        let out = self.update(input, history_old, history_new)?;
        let a = fd_tangent(self, input, history_old, FD_TANGENT_STEP)?;
        Ok((out, a))
    }
}

/// Central finite-difference tangent of a material's update,
/// `A[a][b] ≈ (P_a(F + h e_b) − P_a(F − h e_b)) / 2h`, h = `step`·max(1, |F|∞),
/// history_old held fixed (so it is the algorithmic tangent of the step).
pub fn fd_tangent<M: Material + ?Sized>(
    m: &M,
    input: &PointInput,
    history_old: &[f64],
    step: f64,
) -> Result<Tangent2, MaterialError> {
    let scale = input.f.iter().fold(1.0_f64, |a, x| a.max(x.abs()));
    let h = step * scale;
    let mut scratch = vec![0.0; m.history_len()];
    let mut a = [[0.0; 4]; 4];
    for b in 0..4 {
        let mut ip = *input;
        let mut im = *input;
        ip.f[b] += h;
        im.f[b] -= h;
        let pp = m.update(&ip, history_old, &mut scratch)?.p;
        let pm = m.update(&im, history_old, &mut scratch)?.p;
        for (r, row) in a.iter_mut().enumerate() {
            row[b] = (pp[r] - pm[r]) / (2.0 * h);
        }
    }
    Ok(a)
}

/// Runs `f` with a zeroed scratch of `len` history values for a trial
/// update (whose new history is discarded): on the stack for the handful
/// of values the models have, on the heap beyond 32.
pub fn with_history_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    let mut stack = [0.0; 32];
    if len <= stack.len() {
        f(&mut stack[..len])
    } else {
        f(&mut vec![0.0; len])
    }
}

/// Lamé constants from Young's modulus and Poisson's ratio:
/// λ = Eν / ((1 + ν)(1 − 2ν)), μ = E / (2(1 + ν)).
pub fn lame_from_young(e: f64, nu: f64) -> (f64, f64) {
    (
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        e / (2.0 * (1.0 + nu)),
    )
}

/// Plane-strain elastic wave speeds (c_d, c_s): c_d = √((λ + 2μ)/ρ), c_s = √(μ/ρ).
pub fn wave_speeds(m: &dyn Material) -> (f64, f64) {
    let (l, mu) = m.lame();
    let rho = m.density();
    (((l + 2.0 * mu) / rho).sqrt(), (mu / rho).sqrt())
}

/// Row-major `Tensor2` ↔ `Matrix2`.
#[inline]
fn m2(a: &Tensor2) -> nalgebra::Matrix2<f64> {
    nalgebra::Matrix2::new(a[0], a[1], a[2], a[3])
}

#[inline]
fn t2(m: &nalgebra::Matrix2<f64>) -> Tensor2 {
    [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]
}

/// det of a 2×2 tensor.
#[inline]
pub fn det2(a: &Tensor2) -> f64 {
    m2(a).determinant()
}

/// Product a·b of 2×2 tensors.
#[inline]
pub fn mul2(a: &Tensor2, b: &Tensor2) -> Tensor2 {
    t2(&(m2(a) * m2(b)))
}

/// Transpose.
#[inline]
pub fn transpose2(a: &Tensor2) -> Tensor2 {
    t2(&m2(a).transpose())
}

/// Cauchy stress σ = P Fᵀ / J.
#[inline]
pub fn cauchy_from_pk1(p: &Tensor2, f: &Tensor2) -> Tensor2 {
    let r = 1.0 / det2(f);
    let s = mul2(p, &transpose2(f));
    [s[0] * r, s[1] * r, s[2] * r, s[3] * r]
}
