//! Explicit central differences (leapfrog) for M ü = f_ext − f_int(u).
//!
//! One step, as in Belytschko, Liu & Moran (2000), Box 6.1:
//! ```text
//! a*        = M⁻¹ (f_ext(tⁿ) − f_int(uⁿ))
//! v*        = v^{n−½} + Δtₙ a*                 (Δt₀ = Δt/2, else Δt)
//! v^{n+½}   = v* − M⁻¹ Bᵀλ                      (constraints at t^{n+½})
//! u^{n+1}   = uⁿ + Δt v^{n+½}
//! ```
//! Energies at tⁿ (reported one step late, since the reaction at tⁿ is known
//! only after the projection of that step):
//! ```text
//! Kⁿ      = ½ vⁿ·M vⁿ,   vⁿ = ½ (v^{n−½} + v^{n+½})
//! W_intⁿ  = W_int^{n−1} + ½ Δu·(f_int^{n−1} + f_intⁿ)
//! W_extⁿ  = Σ_{k<n} cᵏ·vᵏ + ½ cⁿ·vⁿ + Σ ½ Δu·(f_ext^{k−1} + f_extᵏ)
//! balance = Kⁿ + W_intⁿ − W_extⁿ − K⁰
//! ```
//! where cᵏ = M(v^{k+½} − v*) = −Bᵀλ is the reaction impulse of step k; its
//! work c·vᵏ is exactly what it adds to the kinetic energy, so the first
//! (half) step carries no start-up error. The internal work uses the
//! trapezoidal rule in u, which matches the stored energy only while the
//! scheme is stable: that is what makes the balance a stability monitor.
//! A run stops as unstable when the balance shows more energy than was put
//! in (K⁰ + max |W_ext|) by more than `energy_tolerance` of that input (ten
//! times that during the first 20 steps: the start-up offset of a step
//! load, see `check_energy`), or when any energy is not finite.

use crate::model::Model;
use crate::physics::constraints::ramp;
use crate::physics::momentum::{internal_force, Enrichment, PointFailure, PointStates};
use crate::solver::mass::Mass;
use crate::time::cracking::Growth;
use crate::time::heat::heat_stage;
use crate::time::heat::{Adiabatic, Diffusive, HeatState, Thermal};
pub use crate::time::state::{ModelState, ShapeValues, State, Workspace};
use rayon::prelude::*;

/// The temperature state a model starts with.
pub fn initial_thermal(model: &Model, t0: f64) -> Result<Thermal, FailureCause> {
    use crate::physics::heat::HeatMode;
    let Some(h) = &model.heat else {
        return Ok(Thermal::Off);
    };
    let rho_cp = h.constants.density * h.constants.specific_heat;
    match (&h.system, h.mode) {
        (Some(system), HeatMode::Diffusive) => {
            let t_init = crate::time::heat::project(
                system,
                &model.rule,
                &model.transpose,
                rho_cp,
                &h.initial_points,
            )
            .map_err(FailureCause::HeatSetup)?;
            Ok(Thermal::Diffusive(Box::new(
                Diffusive::new(
                    system.clone(),
                    &model.rule.shapes,
                    t_init,
                    t0,
                    h.settings,
                    h.coupling_steps,
                    h.constants.taylor_quinney,
                )
                .map_err(FailureCause::Heat)?,
            )))
        }
        _ => Ok(Thermal::Adiabatic(Adiabatic {
            points: h.initial_points.clone(),
            initial: h.initial_points.clone(),
            rho_cp,
            beta: h.constants.taylor_quinney,
        })),
    }
}

/// Steps of the start-up allowance of the stability monitor.
pub const STARTUP_STEPS: usize = 20;
/// Factor on `time.energy_tolerance` during the start-up allowance.
pub const STARTUP_FACTOR: f64 = 10.0;

/// Energies at one time [J per unit thickness].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Time tⁿ [s].
    pub time: f64,
    /// Kinetic energy.
    pub kinetic: f64,
    /// Internal work (stored elastic energy for elastic materials).
    pub internal: f64,
    /// External work (tractions and reactions).
    pub external: f64,
    /// Kinetic energy at t = 0.
    pub initial: f64,
    /// Work done against the crack faces' cohesion and contact (dissipated
    /// plus the recoverable secant energy) [J per unit thickness].
    pub cohesive: f64,
}

impl Energies {
    /// Kⁿ + W_int − W_ext − K⁰ (zero for an exact balance).
    pub fn balance(&self) -> f64 {
        self.kinetic + self.internal + self.cohesive - self.external - self.initial
    }
    /// Total energy K + W_int.
    pub fn total(&self) -> f64 {
        self.kinetic + self.internal
    }
}

/// Why a run stopped early.
#[derive(Debug, Clone)]
pub enum FailureCause {
    /// The energy balance error exceeded the tolerance: the step is unstable.
    EnergyBlowUp {
        /// |balance| / largest energy.
        relative_error: f64,
        /// The limit that was exceeded.
        tolerance: f64,
        /// True in the start-up allowance (the limit is then
        /// `STARTUP_FACTOR` × `time.energy_tolerance`).
        startup: bool,
    },
    /// An energy or a field became NaN or infinite.
    NonFinite,
    /// A material point failed (e.g. inverted).
    Material(PointFailure),
    /// ARKODE failed to advance the heat system.
    Heat(crate::time::arkode::ArkodeError),
    /// The initial temperature could not be projected (capacity not positive definite).
    HeatSetup(crate::solver::cholesky::FactorError),
    /// The adaptive step fell below [`MIN_STEP_RATIO`] of the first step (a
    /// point crushed to a vanishing stretch; time would stop advancing).
    StepCollapse {
        /// Δt / Δt₀ reached.
        ratio: f64,
        /// The smallest principal stretch that set it.
        min_stretch: f64,
    },
}

/// The adaptive step may fall to this fraction of the first step; below it
/// the run stops with [`FailureCause::StepCollapse`].
pub const MIN_STEP_RATIO: f64 = 1e-3;

/// A numerical failure with where and when.
#[derive(Debug, Clone)]
pub struct NumericalFailure {
    /// Step at which it was detected.
    pub step: usize,
    /// Time at that step [s].
    pub time: f64,
    /// Cause.
    pub cause: FailureCause,
}

impl std::fmt::Display for NumericalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "numerical failure at step {} (t = {:.6e} s): ",
            self.step, self.time
        )?;
        match &self.cause {
            FailureCause::EnergyBlowUp { relative_error, tolerance, startup } => write!(
                f,
                "energy blow-up: the energy balance shows an excess of {relative_error:.3e} of the energy put in, above {}; the time step is unstable (lower time.safety, or set time.adaptive = true if the material is strongly deformed)",
                if *startup {
                    format!("{tolerance:.3e} ({STARTUP_FACTOR} × time.energy_tolerance in the first {STARTUP_STEPS} steps)")
                } else {
                    format!("time.energy_tolerance = {tolerance:.3e}")
                }
            ),
            FailureCause::NonFinite => write!(f, "a field became NaN or infinite (lower time.safety)"),
            FailureCause::StepCollapse { ratio, min_stretch } => write!(
                f,
                "adaptive step collapse: the step fell to {ratio:.3e} of the first (smallest principal stretch {min_stretch:.3e}): a point is crushed; refine or regularise the loading"
            ),
            FailureCause::Material(p) => write!(
                f,
                "{} at integration point {} ({:.6e}, {:.6e})",
                p.error, p.point, p.at[0], p.at[1]
            ),
            FailureCause::Heat(e) => write!(f, "heat: {e}"),
            FailureCause::HeatSetup(e) => write!(f, "heat: {e}"),
        }
    }
}

impl std::error::Error for NumericalFailure {}

/// The enriched unknowns of the cracked particles and their workspaces.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct CrackState {
    /// q_J at tⁿ.
    pub q: Vec<[f64; 2]>,
    /// q̇ at t^{n−½} (then the new half step).
    pub v: Vec<[f64; 2]>,
    /// q̇ at tⁿ (average of the half steps).
    pub v_now: Vec<[f64; 2]>,
    /// q^{n−1}.
    pub q_prev: Vec<[f64; 2]>,
    /// f_q at tⁿ and at tⁿ⁻¹.
    pub f: Vec<[f64; 2]>,
    /// Previous f_q.
    pub f_prev: Vec<[f64; 2]>,
    /// Largest normal and tangential opening δ_h of each segment.
    pub delta_h: Vec<[f64; 2]>,
}

impl CrackState {
    /// Appends a new enriched unknown at rest with force `f`.
    pub fn push(&mut self, f: [f64; 2]) {
        self.q.push([0.0; 2]);
        self.v.push([0.0; 2]);
        self.v_now.push([0.0; 2]);
        self.q_prev.push([0.0; 2]);
        self.f.push(f);
        self.f_prev.push([0.0; 2]);
        self.delta_h.push([0.0; 2]);
    }
}

/// The accelerations (a_u, a_q) of a band-enriched pair under the forces
/// (f_u, f_q), with the side-lumped mass [[m_u, d], [d, m_q]]
/// (src/fracture/cracks.rs `Own::coupling`): the 2×2 solve
/// a_u = (m_q f_u − d f_q)/(m_u m_q − d²), a_q = (m_u f_q − d f_u)/(m_u m_q − d²).
fn pair_accelerations(
    mu: f64,
    mq: f64,
    d: f64,
    fu: [f64; 2],
    fq: [f64; 2],
) -> ([f64; 2], [f64; 2]) {
    let det = mu * mq - d * d;
    let au = [
        (mq * fu[0] - d * fq[0]) / det,
        (mq * fu[1] - d * fq[1]) / det,
    ];
    let aq = [
        (mu * fq[0] - d * fu[0]) / det,
        (mu * fq[1] - d * fu[1]) / det,
    ];
    (au, aq)
}

/// Particles per chunk of the step's parallel passes. The balance sums are
/// formed per chunk and the chunks added in index order, so they do not
/// depend on the number of threads (1024 particles, 16 KiB per array: a
/// chunk's working set stays in L2).
const CHUNK: usize = 1024;

/// Solver state and workspaces (allocated once).
#[derive(Debug)]
pub struct Explicit {
    /// The model (the discretisation; grown cracks change its crack set
    /// and, with `growth.cut`, its shape values: see [`ModelState`]).
    pub model: Model,
    /// The run state: everything a step reads that an earlier step wrote.
    pub state: State,
    /// Temperature state (Off when the scene has no heat).
    pub thermal: Thermal,
    /// Adaptive step control (None: Δt fixed for the run).
    adaptive: Option<AdaptiveStep>,
    /// Scratch buffers.
    ws: Workspace,
}

/// Adaptive time step (`time.adaptive`): before every step
///
/// ```text
/// Δt^{n+½} = min(Δt^{n−½}, s · Δt_crit,0 · min_g σ_min(F_g)),   σ_min ≤ 1
/// ```
///
/// with Δt_crit,0 the power-iteration step of the reference configuration
/// and σ_min(F_g) the smallest in-plane principal stretch at point g. In a
/// total-Lagrangian step the tangent A = ∂P/∂F acts on reference gradients:
/// with the spatial moduli a, A ≈ J F⁻¹ a F⁻ᵀ, so its largest eigenvalue grows
/// like 1/σ_min² where the material is compressed (the current spacing of
/// the particles shrinks by σ_min), and the critical step
/// Δt_crit = 2/ω_max shrinks like σ_min — the CFL condition on the current
/// spacing. The step only decreases (plastic softening, which would allow a
/// larger one, is not credited), and the last step is cut to land on the
/// end time. The central differences use the variable-step form
/// v^{n+½} = v^{n−½} + ½(Δt^{n−½} + Δt^{n+½}) aⁿ, u^{n+1} = uⁿ + Δt^{n+½} v^{n+½}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveStep {
    /// Δt_crit,0 [s].
    pub dt_critical: f64,
    /// The safety factor s (`time.safety`).
    pub safety: f64,
    /// End time of the run [s].
    pub end: f64,
}

/// Weights (a, b) of vⁿ = a v^{n−½} + b v^{n+½} for unequal steps:
/// a = Δt^{n+½}/(Δt^{n−½} + Δt^{n+½}), b = Δt^{n−½}/(…); None for equal
/// steps and at n = 0, where the plain average ½(v⁻ + v⁺) is used (so a
/// fixed step is bit-identical to the form without weights).
#[inline]
fn vn_weights(n: usize, dt_prev: f64, dt: f64) -> Option<(f64, f64)> {
    if n == 0 || dt_prev == dt {
        None
    } else {
        let s = dt_prev + dt;
        Some((dt / s, dt_prev / s))
    }
}

/// One component of vⁿ from the half-step values with [`vn_weights`].
#[inline]
fn mid(w: Option<(f64, f64)>, vm: f64, vp: f64) -> f64 {
    match w {
        Some((a, b)) => a * vm + b * vp,
        None => 0.5 * (vm + vp),
    }
}

/// Smallest principal stretch of the in-plane block of F, capped at 1:
/// σ_min = |det F| / σ_max with σ_max² = (|F|² + √(|F|⁴ − 4 det²F))/2 (the
/// form without cancellation near F = I).
#[inline]
pub fn min_stretch(f: &[f64; 4]) -> f64 {
    let a = f.iter().map(|x| x * x).sum::<f64>();
    let d = (f[0] * f[3] - f[1] * f[2]).abs();
    let smax = (0.5 * (a + (a * a - 4.0 * d * d).max(0.0).sqrt())).sqrt();
    if smax > 0.0 {
        (d / smax).min(1.0)
    } else {
        0.0
    }
}

impl Explicit {
    /// Sets up t = 0: initial velocity projected on the constraints, forces at u = 0.
    pub fn new(model: Model, dt: f64, energy_tolerance: f64) -> Result<Self, NumericalFailure> {
        Self::from_state(model, dt, energy_tolerance, None)
    }

    /// Stored energy Σ_g w_g W(F_g) of the current state [J per unit thickness].
    pub fn stored_energy(&self) -> f64 {
        self.state
            .points
            .out
            .iter()
            .zip(&self.model.rule.weights)
            .map(|(o, w)| w * o.energy_density)
            .sum()
    }

    /// Sets up t = 0 from a given state (u, committed history), e.g. the end
    /// of a quasi-static preload: the explicit phase continues from exactly
    /// that displacement and history; tractions stay at their full value
    /// (the preload reached it), and the stored energy of the state joins
    /// the energy scale of the stability monitor.
    pub fn from_state(
        mut model: Model,
        dt: f64,
        energy_tolerance: f64,
        state: Option<(Vec<[f64; 2]>, Vec<f64>)>,
    ) -> Result<Self, NumericalFailure> {
        let n = model.n();
        let preloaded = state.is_some();
        if preloaded {
            for t in &mut model.tractions {
                t.ramp = 0.0;
            }
        }
        let mut v = model.initial_velocity.clone();
        let mut impulse = vec![[0.0; 2]; n];
        model
            .constraints
            .project(&mut v, 0.0, &mut model.mass, &mut impulse);
        let hl = model.material.history_len();
        let np = model.rule.len();
        let mut hist_old = vec![0.0; hl * np];
        for h in hist_old
            .chunks_mut(hl.max(1))
            .take(if hl > 0 { np } else { 0 })
        {
            model.material.init_history(h);
        }
        let mut u0 = vec![[0.0; 2]; n];
        if let Some((u, h)) = state {
            if u.len() == n {
                u0 = u;
            }
            if h.len() == hist_old.len() {
                hist_old = h;
            }
        }
        let thermal = initial_thermal(&model, 0.0).map_err(|cause| NumericalFailure {
            step: 0,
            time: 0.0,
            cause,
        })?;
        let nc = model.cracks.as_ref().map_or(0, |c| c.len());
        let zeros = vec![[0.0; 2]; nc];
        let crack_state = CrackState {
            q: zeros.clone(),
            v: zeros.clone(),
            v_now: zeros.clone(),
            q_prev: zeros.clone(),
            f: zeros.clone(),
            f_prev: zeros.clone(),
            delta_h: zeros,
        };
        let site_used = vec![false; model.growth.as_ref().map_or(0, |g| g.sites.len())];
        let impactor = model.impactor.as_ref().map(|i| i.initial_state());
        let mut s = Explicit {
            thermal,
            adaptive: None,
            ws: Workspace {
                acc: vec![[0.0; 2]; n],
                impulse,
                scratch: vec![[0.0; 2]; n],
                partials: vec![[0.0; 3]; n.div_ceil(CHUNK)],
                rebuild: (Vec::new(), Vec::new()),
                enrichment: Default::default(),
            },
            state: State {
                plastic_work: 0.0,
                crack_state,
                stability: Vec::new(),
                first_unstable: None,
                unstable_points: 0,
                grown: Vec::new(),
                site_used,
                rebuilt: Default::default(),
                impactor,
                dt,
                time: 0.0,
                step: 0,
                u_prev: u0.clone(),
                u: u0,
                v_now: v.clone(),
                v,
                points: PointStates::default(),
                energies: Energies::default(),
                energy_tolerance,
                energy_scale: 0.0,
                f_int: vec![[0.0; 2]; n],
                f_int_prev: vec![[0.0; 2]; n],
                f_ext: vec![[0.0; 2]; n],
                f_ext_prev: vec![[0.0; 2]; n],
                traction_work: 0.0,
                reaction_work: 0.0,
                hist_new: hist_old.clone(),
                hist_old,
                dt_prev: dt,
                min_stretch: 1.0,
                dt_control: dt,
            },
            model,
        };
        let k0 = s.model.mass.kinetic_energy(&s.state.v, &mut s.ws.scratch);
        s.state.energies = Energies {
            time: 0.0,
            kinetic: k0,
            internal: 0.0,
            external: 0.0,
            initial: k0,
            cohesive: 0.0,
        };
        s.forces()?;
        if preloaded {
            s.state.energy_scale = s.stored_energy().abs();
        }
        Ok(s)
    }

    /// f_int(uⁿ) and f_ext(tⁿ).
    fn forces(&mut self) -> Result<(), NumericalFailure> {
        let m = &self.model;
        if let Some(set) = &m.cracks {
            self.ws
                .enrichment
                .update(&m.rule, &m.transpose, set, &m.particles);
        }
        let enrichment = m.cracks.as_ref().map(|set| Enrichment {
            set,
            q: &self.state.crack_state.q,
            particles: &m.particles,
            points: Some(&self.ws.enrichment.points),
            sides: Some(&self.ws.enrichment.sides),
        });
        internal_force(
            &m.rule,
            &m.transpose,
            m.material.as_ref(),
            &self.state.u,
            self.state.dt,
            self.thermal.point_temperatures(),
            enrichment.as_ref(),
            &self.state.hist_old,
            &mut self.state.hist_new,
            &mut self.state.points,
            &mut self.state.f_int,
        )
        .map_err(|p| NumericalFailure {
            step: self.state.step,
            time: self.state.time,
            cause: FailureCause::Material(p),
        })?;
        if let Some(en) = &enrichment {
            en.gather(
                &m.rule,
                &m.transpose,
                &self.state.points.out,
                &mut self.state.crack_state.f,
            );
        }
        // Without loads f_ext stays zero: no pass over it.
        if !m.tractions.is_empty() || m.impactor.is_some() {
            self.state.f_ext.iter_mut().for_each(|x| *x = [0.0; 2]);
        }
        for load in &m.tractions {
            let r = ramp(self.state.time, load.ramp);
            for &(i, f) in &load.force {
                self.state.f_ext[i as usize][0] += r * f[0];
                self.state.f_ext[i as usize][1] += r * f[1];
            }
        }
        if let (Some(imp), Some(state)) = (&m.impactor, self.state.impactor.as_mut()) {
            imp.contact(&self.state.u, &m.particles, state, &mut self.state.f_ext);
        }
        Ok(())
    }

    /// Advances one step; on failure the state of the previous step is in
    /// `u_prev` (time `time − dt_prev()`).
    pub fn step(&mut self) -> Result<(), NumericalFailure> {
        let n = self.state.step;
        if let Some(a) = self.adaptive {
            self.adapt(a)?;
        }
        // ½(Δt^{n−½} + Δt^{n+½}) (exactly Δt for a fixed step); ½Δt at n = 0.
        let dtn = if n == 0 {
            0.5 * self.state.dt
        } else {
            0.5 * (self.state.dt_prev + self.state.dt)
        };
        // With unequal steps (adaptive), vⁿ interpolates linearly between
        // the half steps: (Δt^{n+½} v^{n−½} + Δt^{n−½} v^{n+½})/(Δt^{n−½} +
        // Δt^{n+½}); with equal ones this is the plain average.
        let w = vn_weights(n, self.state.dt_prev, self.state.dt);
        // a = M⁻¹ (f_ext − f_int); v_now keeps v^{n−½} for the average; v
        // becomes v* = v^{n−½} + Δt a. With a lumped mass this is one
        // parallel pass (element-wise, so independent of the thread count).
        match &self.model.mass {
            Mass::Lumped { m } => (
                self.ws.acc.par_chunks_mut(CHUNK),
                self.state.v.par_chunks_mut(CHUNK),
                self.state.v_now.par_chunks_mut(CHUNK),
                self.state.f_ext.par_chunks(CHUNK),
                self.state.f_int.par_chunks(CHUNK),
                m.par_chunks(CHUNK),
            )
                .into_par_iter()
                .for_each(|(a, v, vn, fe, fi, m)| {
                    for k in 0..a.len() {
                        a[k] = [fe[k][0] - fi[k][0], fe[k][1] - fi[k][1]];
                        a[k][0] /= m[k];
                        a[k][1] /= m[k];
                        vn[k] = v[k];
                        v[k][0] += dtn * a[k][0];
                        v[k][1] += dtn * a[k][1];
                    }
                }),
            Mass::Consistent { .. } => {
                for ((a, fe), fi) in self
                    .ws
                    .acc
                    .iter_mut()
                    .zip(&self.state.f_ext)
                    .zip(&self.state.f_int)
                {
                    *a = [fe[0] - fi[0], fe[1] - fi[1]];
                }
                self.model.mass.solve_in_place(&mut self.ws.acc);
                self.state.v_now.copy_from_slice(&self.state.v);
                for (v, a) in self.state.v.iter_mut().zip(&self.ws.acc) {
                    v[0] += dtn * a[0];
                    v[1] += dtn * a[1];
                }
            }
        }
        // Band enrichment couples u_J and q_J through the side-lumped mass
        // [[m, d], [d, m]] (src/fracture/cracks.rs, `Own::coupling`): the
        // pair's accelerations solve that 2×2 system, a_u = (m f_u − d f_q)
        // / (m² − d²), a_q = (m f_q − d f_u) / (m² − d²).
        if let (Some(set), Mass::Lumped { m }) = (&self.model.cracks, &self.model.mass) {
            for (c, &d) in set.coupling.iter().enumerate() {
                if d == 0.0 {
                    continue;
                }
                let j = set.particles[c];
                let fu = [
                    self.state.f_ext[j][0] - self.state.f_int[j][0],
                    self.state.f_ext[j][1] - self.state.f_int[j][1],
                ];
                let fq = [
                    -self.state.crack_state.f[c][0],
                    -self.state.crack_state.f[c][1],
                ];
                let (au, _) = pair_accelerations(m[j], set.mass[c], d, fu, fq);
                self.ws.acc[j] = au;
                self.state.v[j] = [
                    self.state.v_now[j][0] + dtn * au[0],
                    self.state.v_now[j][1] + dtn * au[1],
                ];
            }
        }
        let t_half = self.state.time + 0.5 * self.state.dt;
        self.model.constraints.project(
            &mut self.state.v,
            t_half,
            &mut self.model.mass,
            &mut self.ws.impulse,
        );
        // The enriched unknowns: lumped mass, no external force, no
        // constraint (cracks stay away from constrained edges).
        let mut cohesive_work = 0.0;
        if let Some(set) = &self.model.cracks {
            let law = self.model.growth.as_ref().and_then(|g| g.law.as_ref());
            let cut = self.model.growth.as_ref().is_some_and(|g| g.cut);
            let cs = &mut self.state.crack_state;
            let lumped_u = match &self.model.mass {
                Mass::Lumped { m } => Some(m.as_slice()),
                Mass::Consistent { .. } => None,
            };
            for (c, &mq) in set.mass.iter().enumerate() {
                // The pair's 2×2 mass with band enrichment (above); the
                // impulses of cohesion and contact on q act through the
                // effective mass m_eff = (m_u m_q − d²)/m_u of q with u free,
                // and move u_J by −(d/m_u) of q's velocity change.
                let d = if lumped_u.is_some() {
                    set.coupling[c]
                } else {
                    0.0
                };
                let j = set.particles[c];
                let mu = lumped_u.map_or(mq, |m| m[j]);
                let m = mq - d * d / mu;
                let fq = [-cs.f[c][0], -cs.f[c][1]];
                let a = if d == 0.0 {
                    [fq[0] / mq, fq[1] / mq]
                } else {
                    let fu = [
                        self.state.f_ext[j][0] - self.state.f_int[j][0],
                        self.state.f_ext[j][1] - self.state.f_int[j][1],
                    ];
                    pair_accelerations(mu, mq, d, fu, fq).1
                };
                let v_old = cs.v[c];
                cs.v[c][0] += dtn * a[0];
                cs.v[c][1] += dtn * a[1];
                // Cohesion and contact of the segment (module
                // fracture::growth): backward Euler on the cohesive force.
                let n = set.normal[c];
                let t = [-n[1], n[0]];
                let p = [
                    cs.q[c][0] + self.state.dt * cs.v[c][0],
                    cs.q[c][1] + self.state.dt * cs.v[c][1],
                ];
                let (pn, pt) = (p[0] * n[0] + p[1] * n[1], p[0] * t[0] + p[1] * t[1]);
                let cc = 2.0 * set.length[c] * self.state.dt * dtn / m;
                let dh = cs.delta_h[c];
                // Grown mode-I particles that cut the shape functions separate
                // their faces through visibility: 2q is then not the opening,
                // and q carries no contact (the faces may interpenetrate).
                let contact =
                    !(cut && set.crack[c] != u32::MAX && set.mode[c] == crate::fracture::Mode::I);
                let (qn, hn) =
                    crate::fracture::growth::cohesive_component(pn, cc, law, dh[0], contact);
                let (qt, ht) =
                    crate::fracture::growth::cohesive_component(pt, cc, law, dh[1], false);
                cs.delta_h[c] = [hn, ht];
                if qn != pn || qt != pt {
                    let q_new = [qn * n[0] + qt * t[0], qn * n[1] + qt * t[1]];
                    let v_free = cs.v[c];
                    cs.v[c] = [
                        (q_new[0] - cs.q[c][0]) / self.state.dt,
                        (q_new[1] - cs.q[c][1]) / self.state.dt,
                    ];
                    // Work done against the faces: −impulse · v̄ (the
                    // impulse m (v − v_free) acts over the step).
                    let vbar = [0.5 * (v_old[0] + cs.v[c][0]), 0.5 * (v_old[1] + cs.v[c][1])];
                    cohesive_work -= m
                        * ((cs.v[c][0] - v_free[0]) * vbar[0] + (cs.v[c][1] - v_free[1]) * vbar[1]);
                    if d != 0.0 {
                        for (k, vf) in v_free.iter().enumerate() {
                            self.state.v[j][k] -= d / mu * (cs.v[c][k] - vf);
                        }
                    }
                }
                cs.v_now[c] = [mid(w, v_old[0], cs.v[c][0]), mid(w, v_old[1], cs.v[c][1])];
            }
        }
        self.state.energies.cohesive += cohesive_work;
        // The impactor: M s̈ = contact force, the same central differences.
        if let (Some(imp), Some(st)) = (&self.model.impactor, self.state.impactor.as_mut()) {
            imp.kick(st, dtn, |a, b| mid(w, a, b));
        }
        // vⁿ (weights `w` above; v⁰ itself at n = 0), and in the same
        // parallel pass the work increments of the balance: Δu·(f_int^{n−1} +
        // f_int^n), Δu·(f_ext^{n−1} + f_ext^n) and, with a lumped mass,
        // Σ m |vⁿ|². Each chunk of CHUNK particles sums in its own order and
        // the chunks are added in index order: the sums do not depend on the
        // thread count.
        let lumped = match &self.model.mass {
            Mass::Lumped { m } => Some(m.as_slice()),
            Mass::Consistent { .. } => None,
        };
        (
            self.state.v_now.par_chunks_mut(CHUNK),
            self.state.v.par_chunks(CHUNK),
            self.state.u.par_chunks(CHUNK),
            self.state.u_prev.par_chunks(CHUNK),
            self.state.f_int.par_chunks(CHUNK),
            self.state.f_int_prev.par_chunks(CHUNK),
            self.state.f_ext.par_chunks(CHUNK),
            self.state.f_ext_prev.par_chunks(CHUNK),
            self.ws.partials.par_iter_mut(),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (vn, v, u, up, fi, fip, fe, fep, part))| {
                let mut s = [0.0; 3];
                for k in 0..vn.len() {
                    vn[k] = [mid(w, vn[k][0], v[k][0]), mid(w, vn[k][1], v[k][1])];
                    let du = [u[k][0] - up[k][0], u[k][1] - up[k][1]];
                    s[0] += du[0] * (fip[k][0] + fi[k][0]) + du[1] * (fip[k][1] + fi[k][1]);
                    s[1] += du[0] * (fep[k][0] + fe[k][0]) + du[1] * (fep[k][1] + fe[k][1]);
                    if let Some(m) = lumped {
                        s[2] += m[c * CHUNK + k] * (vn[k][0] * vn[k][0] + vn[k][1] * vn[k][1]);
                    }
                }
                *part = s;
            });
        let sums = self
            .ws
            .partials
            .iter()
            .fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
        // The work of the reaction impulse c = M Δv_constraint over this
        // step, c · vⁿ (c is zero off the constrained particles).
        let reaction_work: f64 = self
            .model
            .constraints
            .touched()
            .iter()
            .map(|&i| {
                let (c, v) = (self.ws.impulse[i as usize], self.state.v_now[i as usize]);
                c[0] * v[0] + c[1] * v[1]
            })
            .sum();
        if n > 0 {
            let mut wi = sums[0];
            let we = sums[1];
            let cs = &self.state.crack_state;
            for c in 0..cs.q.len() {
                let dq = [cs.q[c][0] - cs.q_prev[c][0], cs.q[c][1] - cs.q_prev[c][1]];
                wi +=
                    dq[0] * (cs.f_prev[c][0] + cs.f[c][0]) + dq[1] * (cs.f_prev[c][1] + cs.f[c][1]);
            }
            self.state.energies.internal += 0.5 * wi;
            self.state.traction_work += 0.5 * we;
            self.state.energies.external =
                self.state.traction_work + self.state.reaction_work + 0.5 * reaction_work;
            let kinetic = match lumped {
                Some(_) => 0.5 * sums[2],
                None => self
                    .model
                    .mass
                    .kinetic_energy(&self.state.v_now, &mut self.ws.scratch),
            };
            self.state.energies.kinetic = kinetic
                + self.model.cracks.as_ref().map_or(0.0, |set| {
                    0.5 * set
                        .mass
                        .iter()
                        .zip(&self.state.crack_state.v_now)
                        .map(|(m, v)| m * (v[0] * v[0] + v[1] * v[1]))
                        .sum::<f64>()
                        + match lumped {
                            // The u–q coupling of band enrichment, d u̇·q̇.
                            Some(_) => set
                                .coupling
                                .iter()
                                .zip(&set.particles)
                                .zip(&self.state.crack_state.v_now)
                                .map(|((d, &j), vq)| {
                                    let vu = self.state.v_now[j];
                                    2.0 * d * (vu[0] * vq[0] + vu[1] * vq[1])
                                })
                                .sum::<f64>(),
                            None => 0.0,
                        }
                });
            self.state.energies.time = self.state.time;
            self.check_energy()?;
        }
        self.state.reaction_work += reaction_work;
        std::mem::swap(&mut self.state.f_ext_prev, &mut self.state.f_ext);
        std::mem::swap(&mut self.state.f_int_prev, &mut self.state.f_int);
        let dt = self.state.dt;
        (
            self.state.u.par_chunks_mut(CHUNK),
            self.state.u_prev.par_chunks_mut(CHUNK),
            self.state.v.par_chunks(CHUNK),
        )
            .into_par_iter()
            .for_each(|(u, up, v)| {
                up.copy_from_slice(u);
                for (u, v) in u.iter_mut().zip(v) {
                    u[0] += dt * v[0];
                    u[1] += dt * v[1];
                }
            });
        {
            let cs = &mut self.state.crack_state;
            std::mem::swap(&mut cs.f_prev, &mut cs.f);
            cs.q_prev.copy_from_slice(&cs.q);
            for (q, v) in cs.q.iter_mut().zip(&cs.v) {
                q[0] += self.state.dt * v[0];
                q[1] += self.state.dt * v[1];
            }
        }
        if let (Some(imp), Some(st)) = (&self.model.impactor, self.state.impactor.as_mut()) {
            imp.drift(st, self.state.dt);
        }
        self.state.time += self.state.dt;
        self.state.dt_prev = self.state.dt;
        self.state.step += 1;
        self.forces()?;
        self.stages()?;
        std::mem::swap(&mut self.state.hist_old, &mut self.state.hist_new);
        Ok(())
    }

    /// The stages after a force evaluation, in order: crack growth
    /// (`fracture.growth.every`), the stability check (`stability_every`),
    /// then heating. Each is a function of its own module that borrows
    /// the parts of the run it reads and changes ([`Growth`],
    /// [`heat_stage`]), not a method of the integrator; they see the same
    /// F, Δt, temperature and committed history as the force evaluation
    /// (the history swap follows them).
    fn stages(&mut self) -> Result<(), NumericalFailure> {
        let step = self.state.step;
        let grow = self
            .model
            .growth
            .as_ref()
            .is_some_and(|g| step.is_multiple_of(g.every));
        let every = self.model.stability_every;
        let check = every > 0 && step.is_multiple_of(every);
        let mut growth = Growth {
            model: &mut self.model,
            state: &mut self.state,
            thermal: &self.thermal,
            ws: &mut self.ws,
        };
        if grow {
            growth.grow_cracks()?;
        }
        if check {
            growth.check_stability()?;
        }
        heat_stage(&self.model, &mut self.state, &mut self.thermal)
    }

    /// Switches on the adaptive step ([`AdaptiveStep`]).
    pub fn set_adaptive(&mut self, a: AdaptiveStep) {
        self.adaptive = Some(a);
    }

    /// Δt^{n−½}: the step of the last displacement update (the state in
    /// `u_prev` is at `time − dt_prev()` after a failure).
    pub fn dt_prev(&self) -> f64 {
        self.state.dt_prev
    }

    /// True when the step is adaptive.
    pub fn is_adaptive(&self) -> bool {
        self.adaptive.is_some()
    }

    /// Chooses Δt^{n+½} ([`AdaptiveStep`]) from F at uⁿ (the minimum is
    /// exact in any order, so the step does not depend on the thread count).
    fn adapt(&mut self, a: AdaptiveStep) -> Result<(), NumericalFailure> {
        let smin = self
            .state
            .points
            .f
            .par_iter()
            .with_min_len(CHUNK)
            .map(min_stretch)
            .reduce(|| 1.0, f64::min);
        self.state.min_stretch = self.state.min_stretch.min(smin);
        self.state.dt_control = self.state.dt_control.min(a.safety * a.dt_critical * smin);
        let ratio = self.state.dt_control / (a.safety * a.dt_critical);
        if ratio.is_nan() || ratio < MIN_STEP_RATIO {
            return Err(NumericalFailure {
                step: self.state.step,
                time: self.state.time,
                cause: FailureCause::StepCollapse {
                    ratio,
                    min_stretch: self.state.min_stretch,
                },
            });
        }
        let rest = a.end - self.state.time;
        self.state.dt = if rest > 0.0 && rest < self.state.dt_control {
            rest
        } else {
            self.state.dt_control
        };
        Ok(())
    }

    /// Brings the temperature up to the current time (before output).
    pub fn sync_heat(&mut self) -> Result<(), NumericalFailure> {
        let m = &self.model;
        self.thermal
            .sync(&m.rule, &m.transpose, self.state.time)
            .map_err(|e| NumericalFailure {
                step: self.state.step,
                time: self.state.time,
                cause: FailureCause::Heat(e),
            })
    }

    fn check_energy(&mut self) -> Result<(), NumericalFailure> {
        let e = &self.state.energies;
        let fail = |cause| NumericalFailure {
            step: self.state.step,
            time: self.state.time,
            cause,
        };
        if !(e.kinetic.is_finite() && e.internal.is_finite() && e.external.is_finite()) {
            return Err(fail(FailureCause::NonFinite));
        }
        // Energy put in so far: K⁰ plus the largest external work seen. A
        // stable run can never hold more than that; an unstable mode grows
        // exponentially past it. Only an excess counts: averaging the
        // half-step velocities makes Kⁿ under-estimate the energy of
        // high-frequency content, so a stable run shows a deficit early on.
        self.state.energy_scale = self.state.energy_scale.max(e.initial + e.external.abs());
        if self.state.energy_scale > 0.0 {
            let rel = e.balance() / self.state.energy_scale;
            // Start-up: a load applied within a step or two (a velocity
            // step, `ramp_time` = 0 or below Δt) excites the highest modes,
            // where the half-step average misstates the kinetic energy: the
            // balance carries a one-off offset that is O(1) of the still
            // tiny input and then stays constant while the input grows
            // (measured: 9 % at step 1, 0.25 % at step 21 on a step-loaded
            // plate at safety 0.8). An unstable mode instead grows by a
            // factor per step. So the first STARTUP_STEPS steps are held
            // to STARTUP_FACTOR × the tolerance.
            let tolerance = if self.state.step <= STARTUP_STEPS {
                STARTUP_FACTOR * self.state.energy_tolerance
            } else {
                self.state.energy_tolerance
            };
            if rel > tolerance {
                return Err(fail(FailureCause::EnergyBlowUp {
                    relative_error: rel,
                    tolerance,
                    startup: self.state.step <= STARTUP_STEPS,
                }));
            }
        }
        Ok(())
    }

    /// The committed history at the integration points (state at tⁿ).
    pub fn history(&self) -> &[f64] {
        &self.state.hist_old
    }

    /// Largest energy seen (the scale of the balance check).
    pub fn energy_scale(&self) -> f64 {
        self.state.energy_scale
    }
}

impl Explicit {
    /// What crack growth changed in the model: the crack set, and the
    /// shape values when any row was rebuilt (a copy: the checkpoint's).
    pub fn model_state(&self) -> ModelState {
        let m = &self.model;
        ModelState {
            cracks: m.cracks.clone(),
            shapes: (self.state.rebuilt.rows > 0 || self.state.rebuilt.dropped > 0).then(|| {
                ShapeValues {
                    rule_n: m.rule.shapes.n.clone(),
                    rule_grad: m.rule.shapes.grad.clone(),
                    nodal_n: m.nodal.n.clone(),
                    nodal_grad: m.nodal.grad.clone(),
                }
            }),
        }
    }

    /// The heat stage's part of a checkpoint (conduction closes its
    /// coupling interval and restarts ARKODE here: [`Thermal::checkpoint`]).
    pub fn heat_checkpoint(&mut self) -> Result<HeatState, NumericalFailure> {
        let m = &self.model;
        self.thermal
            .checkpoint(&m.rule, &m.transpose, self.state.time)
            .map_err(|e| NumericalFailure {
                step: self.state.step,
                time: self.state.time,
                cause: FailureCause::Heat(e),
            })
    }

    /// Puts a checkpoint's state into a solver built for the same problem:
    /// the run state, what growth changed in the model (the crack set, the
    /// rebuilt shape values, then the transpose table's weighted gradients
    /// from them) and the adiabatic temperatures. Every length is checked
    /// against the model first, so a mismatch changes nothing and says
    /// which array differs.
    pub fn restore(
        &mut self,
        state: State,
        model: ModelState,
        heat: HeatState,
    ) -> Result<(), String> {
        let m = &self.model;
        let n = m.n();
        let np = m.rule.len();
        let hl = m.material.history_len() * np;
        let nc = model.cracks.as_ref().map_or(0, |c| c.len());
        let checks = [
            ("u", state.u.len(), n),
            ("v", state.v.len(), n),
            ("v_now", state.v_now.len(), n),
            ("u_prev", state.u_prev.len(), n),
            ("f_int", state.f_int.len(), n),
            ("f_int_prev", state.f_int_prev.len(), n),
            ("f_ext", state.f_ext.len(), n),
            ("f_ext_prev", state.f_ext_prev.len(), n),
            ("integration points", state.points.out.len(), np),
            ("deformation gradients", state.points.f.len(), np),
            ("history", state.hist_old.len(), hl),
            ("history (new)", state.hist_new.len(), hl),
            ("enriched unknowns", state.crack_state.q.len(), nc),
            (
                "initiation sites",
                state.site_used.len(),
                self.state.site_used.len(),
            ),
        ];
        for (what, got, want) in checks {
            if got != want {
                return Err(format!(
                    "{what} has {got} entries, the model {want}: a different discretisation"
                ));
            }
        }
        if model.cracks.is_some() != m.cracks.is_some() {
            return Err("the checkpoint's crack set does not match the scene's".into());
        }
        let nodes = |i: &crate::physics::impactor::Impactor| i.bar.as_ref().map(|b| b.masses.len());
        if state.impactor.is_some() != m.impactor.is_some()
            || state
                .impactor
                .as_ref()
                .zip(m.impactor.as_ref())
                .is_some_and(|(s, i)| nodes(i).unwrap_or(0) != s.bar_u.len())
        {
            return Err("the checkpoint's impactor does not match the scene's".into());
        }
        if let Some(v) = &model.shapes {
            if v.rule_n.len() != m.rule.shapes.n.len()
                || v.rule_grad.len() != m.rule.shapes.grad.len()
                || v.nodal_n.len() != m.nodal.n.len()
                || v.nodal_grad.len() != m.nodal.grad.len()
            {
                return Err(
                    "the checkpoint's shape tables have other sizes than the scene's".into(),
                );
            }
        }
        self.state = state;
        let m = &mut self.model;
        m.cracks = model.cracks;
        if let Some(v) = model.shapes {
            // The particles a crack's rebuild changed lost their correction
            // in the run: those with an entry that differs from the
            // scene's table as built.
            m.transpose.drop_correction_where_changed(
                &m.rule,
                (0..v.rule_n.len()).map(|e| (e, v.rule_n[e], v.rule_grad[e])),
            );
            m.rule.shapes.n = v.rule_n;
            m.rule.shapes.grad = v.rule_grad;
            m.nodal.n = v.nodal_n;
            m.nodal.grad = v.nodal_grad;
            let all: Vec<usize> = (0..np).collect();
            m.transpose.refresh(&m.rule, &all);
        }
        self.thermal.restore(heat)?;
        // The enriched points and sides are rebuilt at the next force evaluation.
        self.ws.enrichment = Default::default();
        Ok(())
    }
}
