//! The temperature state of a run and its coupling with the momentum
//! steps.
//!
//! * `off`: nothing is stored; materials see the problem's fixed temperature.
//! * `adiabatic`: T_g at each integration point, raised after every
//!   mechanical step by ΔT_g = β Δwᵖ_g / (ρ₀ c_p); no global system.
//! * `diffusive`: EFG coefficients T_I advanced by ARKODE IMEX ([`Imex`]).
//!   Staggered (Lie) splitting: the mechanical steps n … n + k (k =
//!   `heat.coupling_steps`) use the temperature at their start, T_g = Σ_I
//!   N_I(X_g) T_I; the plastic work of those steps is accumulated per point,
//!   and then the heat system is advanced over the interval with the
//!   constant source Q_I = Σ_g w_g N_I(X_g) β Δwᵖ_g / (k Δt). The splitting
//!   error is first order in the coupling interval k Δt (the temperature the
//!   material sees lags by at most one interval); the heat balance is exact
//!   for any k: with insulated boundaries 1ᵀK = 0 (Σ_I ∇N_I = 0), so
//!   d/dt 1ᵀ C T = 1ᵀ Q = Σ_g w_g β Δwᵖ_g / (k Δt), and Runge–Kutta methods
//!   preserve linear invariants.
//!
//! In both modes the heat content is ∫ ρ₀ c_p (T − T_init) dV (T_init the initial field), evaluated with the
//! same rule as the plastic work, so the balance against β Wᵖ is a check of
//! the implementation, not of the discretisation.

use crate::discretization::{IntegrationRule, ShapeTable};
use crate::material::PointOutput;
use crate::physics::heat::{interpolate, nodal_source, HeatSystem};
use crate::physics::momentum::Transpose;
use crate::solver::cholesky::{FactorError, SparseCholesky};
use crate::time::arkode::{ArkodeError, Imex, ImexSettings, ImexStats};

/// Adiabatic heating at the integration points.
#[derive(Debug, Clone)]
pub struct Adiabatic {
    /// T_g [K].
    pub points: Vec<f64>,
    /// Initial T_g [K].
    pub initial: Vec<f64>,
    /// ρ₀ c_p [J/(m³ K)].
    pub rho_cp: f64,
    /// β.
    pub beta: f64,
}

/// Conduction through ARKODE, staggered with the momentum steps.
#[derive(Debug)]
pub struct Diffusive {
    /// The integrator (holds T_I and the heat system).
    pub imex: Imex,
    /// T_g at the integration points, from the last advance [K].
    pub points: Vec<f64>,
    /// Initial coefficients T_I (for the heat content).
    pub initial: Vec<f64>,
    /// β Δwᵖ accumulated per point since the last advance [J/m³].
    pending: Vec<f64>,
    /// Scratch: the nodal source.
    source: Vec<f64>,
    /// Start of the current coupling interval [s].
    interval_start: f64,
    /// Mechanical steps in the current interval.
    steps: usize,
    /// Steps per interval.
    pub coupling_steps: usize,
    /// β.
    pub beta: f64,
}

/// The temperature state.
#[derive(Debug)]
pub enum Thermal {
    /// Isothermal.
    Off,
    /// Point-wise adiabatic heating.
    Adiabatic(Adiabatic),
    /// Conduction (ARKODE IMEX).
    Diffusive(Box<Diffusive>),
}

/// L2 projection of a temperature field onto the EFG coefficients:
/// C T = ∫ ρ c_p N_I T₀(X) dV (exact for a constant T₀ by the partition of
/// unity, so a uniform start has no projection error at all).
pub fn project(
    system: &HeatSystem,
    rule: &IntegrationRule,
    tr: &Transpose,
    rho_cp: f64,
    at_points: &[f64],
) -> Result<Vec<f64>, FactorError> {
    let q: Vec<f64> = at_points.iter().map(|t| rho_cp * t).collect();
    let mut rhs = vec![0.0; system.n()];
    nodal_source(rule, tr, &q, &mut rhs);
    let mut c = SparseCholesky::new(&system.capacity, 1, "heat capacity")?;
    c.solve_in_place(&mut rhs);
    Ok(rhs)
}

impl Diffusive {
    /// Starts from coefficients `t_init` at time `t0`.
    pub fn new(
        system: HeatSystem,
        shapes: &ShapeTable,
        t_init: Vec<f64>,
        t0: f64,
        settings: ImexSettings,
        coupling_steps: usize,
        beta: f64,
    ) -> Result<Self, ArkodeError> {
        let n = system.n();
        let imex = Imex::new(system, t0, &t_init, settings)?;
        let mut points = vec![0.0; shapes.rows()];
        interpolate(shapes, &t_init, &mut points);
        Ok(Diffusive {
            imex,
            pending: vec![0.0; points.len()],
            points,
            initial: t_init,
            source: vec![0.0; n],
            interval_start: t0,
            steps: 0,
            coupling_steps,
            beta,
        })
    }

    /// Advances the heat system to `time` with the heating pending since the
    /// last advance, and refreshes T_g.
    pub fn flush(
        &mut self,
        rule: &IntegrationRule,
        tr: &Transpose,
        time: f64,
    ) -> Result<(), ArkodeError> {
        let dt = time - self.interval_start;
        if dt <= 0.0 {
            return Ok(());
        }
        for q in self.pending.iter_mut() {
            *q /= dt;
        }
        nodal_source(rule, tr, &self.pending, &mut self.source);
        self.imex.advance(time, &self.source)?;
        self.pending.iter_mut().for_each(|q| *q = 0.0);
        interpolate(&rule.shapes, self.imex.temperature(), &mut self.points);
        self.interval_start = time;
        self.steps = 0;
        Ok(())
    }
}

/// What a checkpoint keeps of the heat stage.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum HeatState {
    /// No heat.
    Off,
    /// The adiabatic temperatures T_g [K].
    Adiabatic(Vec<f64>),
    /// Conduction: the integrator at the checkpoint's time (the coupling
    /// interval is closed there: nothing is pending) and T_g from it.
    Diffusive {
        /// The integrator.
        imex: crate::time::arkode::ImexCheckpoint,
        /// T_g [K].
        points: Vec<f64>,
    },
}

impl Thermal {
    /// The heat stage's part of a checkpoint at `time`. Conduction closes
    /// its coupling interval there (advances ARKODE to `time` with the
    /// heating pending) and restarts the integrator from that state
    /// ([`crate::time::arkode::Imex::restarted`]): ARKODE's internal
    /// history cannot be saved, so the run that writes a checkpoint starts
    /// a fresh integrator from exactly what the checkpoint holds, as the
    /// run that resumes from it does.
    pub fn checkpoint(
        &mut self,
        rule: &IntegrationRule,
        tr: &Transpose,
        time: f64,
    ) -> Result<HeatState, ArkodeError> {
        Ok(match self {
            Thermal::Off => HeatState::Off,
            Thermal::Adiabatic(a) => HeatState::Adiabatic(a.points.clone()),
            Thermal::Diffusive(d) => {
                d.flush(rule, tr, time)?;
                d.interval_start = time;
                d.steps = 0;
                d.imex = d.imex.restarted()?;
                HeatState::Diffusive {
                    imex: d.imex.checkpoint(),
                    points: d.points.clone(),
                }
            }
        })
    }

    /// Puts a checkpoint's heat state into the stage built for the same
    /// problem (sizes checked; the message names what differs).
    pub fn restore(&mut self, state: HeatState) -> Result<(), String> {
        match (self, state) {
            (Thermal::Off, HeatState::Off) => Ok(()),
            (Thermal::Adiabatic(a), HeatState::Adiabatic(t)) if t.len() == a.points.len() => {
                a.points = t;
                Ok(())
            }
            (Thermal::Diffusive(d), HeatState::Diffusive { imex, points })
                if points.len() == d.points.len()
                    && imex.temperature.len() == d.imex.system().n() =>
            {
                d.imex = crate::time::arkode::Imex::from_checkpoint(
                    d.imex.system().clone(),
                    d.imex.settings(),
                    &imex,
                )
                .map_err(|e| e.to_string())?;
                d.points = points;
                d.interval_start = imex.time;
                d.steps = 0;
                d.pending.iter_mut().for_each(|q| *q = 0.0);
                Ok(())
            }
            _ => Err("the checkpoint's heat state does not match the scene's heat".into()),
        }
    }

    /// Temperatures at the integration points (None when off).
    pub fn point_temperatures(&self) -> Option<&[f64]> {
        match self {
            Thermal::Off => None,
            Thermal::Adiabatic(a) => Some(&a.points),
            Thermal::Diffusive(d) => Some(&d.points),
        }
    }

    /// After a mechanical step that ended at `time` with the point outputs
    /// `out` (their `plastic_work` is the step's increment): heats.
    pub fn after_step(
        &mut self,
        rule: &IntegrationRule,
        tr: &Transpose,
        out: &[PointOutput],
        time: f64,
    ) -> Result<(), ArkodeError> {
        match self {
            Thermal::Off => Ok(()),
            Thermal::Adiabatic(a) => {
                let c = a.beta / a.rho_cp;
                for (t, o) in a.points.iter_mut().zip(out) {
                    *t += c * o.plastic_work;
                }
                Ok(())
            }
            Thermal::Diffusive(d) => {
                for (q, o) in d.pending.iter_mut().zip(out) {
                    *q += d.beta * o.plastic_work;
                }
                d.steps += 1;
                if d.steps >= d.coupling_steps {
                    d.flush(rule, tr, time)?;
                }
                Ok(())
            }
        }
    }

    /// Brings the temperature up to `time` (diffusive: advances the pending
    /// interval), before output or at the end.
    pub fn sync(
        &mut self,
        rule: &IntegrationRule,
        tr: &Transpose,
        time: f64,
    ) -> Result<(), ArkodeError> {
        match self {
            Thermal::Diffusive(d) => d.flush(rule, tr, time),
            _ => Ok(()),
        }
    }

    /// Heat content ∫ ρ₀ c_p (T − T_init) dV, T_init the initial field [J per unit thickness] (diffusive:
    /// 1ᵀ C (T − T_init), plus the heating not yet advanced).
    pub fn heat_content(&self, rule: &IntegrationRule) -> f64 {
        match self {
            Thermal::Off => 0.0,
            Thermal::Adiabatic(a) => a
                .points
                .iter()
                .zip(&a.initial)
                .zip(&rule.weights)
                .map(|((t, t0), w)| w * a.rho_cp * (t - t0))
                .sum(),
            Thermal::Diffusive(d) => {
                d.imex
                    .system()
                    .heat_content(d.imex.temperature(), &d.initial)
                    + d.pending
                        .iter()
                        .zip(&rule.weights)
                        .map(|(q, w)| w * q)
                        .sum::<f64>()
            }
        }
    }

    /// ARKODE's counters (diffusive only).
    pub fn stats(&self) -> Option<ImexStats> {
        match self {
            Thermal::Diffusive(d) => Some(d.imex.stats()),
            _ => None,
        }
    }

    /// Particle temperatures T(X_J): diffusive Σ_I N_I(X_J) T_I; adiabatic
    /// the row-sum lumped L2 projection of T_g (or T_g itself with nodal
    /// integration).
    pub fn particle_temperatures(
        &self,
        nodal: &ShapeTable,
        rule: &IntegrationRule,
        tr: &Transpose,
        nodal_integration: bool,
    ) -> Option<Vec<f64>> {
        match self {
            Thermal::Off => None,
            Thermal::Diffusive(d) => {
                let mut out = vec![0.0; nodal.rows()];
                interpolate(nodal, d.imex.temperature(), &mut out);
                Some(out)
            }
            Thermal::Adiabatic(a) => {
                if nodal_integration {
                    return Some(a.points.clone());
                }
                Some(project_lumped(rule, tr, &a.points))
            }
        }
    }
}

/// s_J = Σ_g w_g N_J(X_g) s_g / Σ_g w_g N_J(X_g): the row-sum lumped L2
/// projection of a point field onto the particles.
pub fn project_lumped(rule: &IntegrationRule, tr: &Transpose, s: &[f64]) -> Vec<f64> {
    (0..tr.start.len() - 1)
        .map(|j| tr.lumped_average(rule, j, |g| [s[g]]).map_or(0.0, |[v]| v))
        .collect()
}

/// The fixed-step explicit baseline of the conduction benchmark: forward
/// Euler on the same semi-discrete system,
/// T^{k+1} = T^k + Δt C⁻¹ (−K T^k + b), with the consistent capacity
/// factored once (so the two integrators differ in time only). Stable for
/// Δt ≤ 2 / λ_max(C⁻¹K); [`explicit_stable_step`] estimates that limit.
pub fn explicit_euler(
    system: &HeatSystem,
    t: &mut [f64],
    dt: f64,
    steps: usize,
) -> Result<(), FactorError> {
    let mut c = SparseCholesky::new(&system.capacity, 1, "heat capacity")?;
    let mut r = vec![0.0; t.len()];
    for _ in 0..steps {
        system.implicit_rhs(t, &mut r);
        c.solve_in_place(&mut r);
        for (x, d) in t.iter_mut().zip(&r) {
            *x += dt * d;
        }
    }
    Ok(())
}

/// 2 / λ_max(C⁻¹K) by power iteration (100 iterations, from a
/// checkerboard-like start that holds the highest modes).
pub fn explicit_stable_step(system: &HeatSystem) -> Result<f64, FactorError> {
    let n = system.n();
    let mut c = SparseCholesky::new(&system.capacity, 1, "heat capacity")?;
    let mut x: Vec<f64> = (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let mut y = vec![0.0; n];
    let zero = HeatSystem {
        load: vec![0.0; n],
        ..system.clone()
    };
    let mut lambda = 0.0;
    for _ in 0..100 {
        zero.implicit_rhs(&x, &mut y); // y = −K x
        c.solve_in_place(&mut y);
        let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        lambda = norm / xn;
        for (a, b) in x.iter_mut().zip(&y) {
            *a = -b / norm;
        }
    }
    Ok(2.0 / lambda)
}

/// The heat stage after a force evaluation: the plastic work of the step
/// just evaluated, Wᵖ += Σ_g w_g Δwᵖ_g, and its heating
/// ([`Thermal::after_step`]).
pub fn heat_stage(
    m: &crate::model::Model,
    state: &mut crate::time::State,
    thermal: &mut Thermal,
) -> Result<(), crate::time::NumericalFailure> {
    if m.material.dissipates() {
        state.plastic_work += state
            .points
            .out
            .iter()
            .zip(&m.rule.weights)
            .map(|(o, w)| w * o.plastic_work)
            .sum::<f64>();
    }
    thermal
        .after_step(&m.rule, &m.transpose, &state.points.out, state.time)
        .map_err(|e| crate::time::NumericalFailure {
            step: state.step,
            time: state.time,
            cause: crate::time::FailureCause::Heat(e),
        })
}
