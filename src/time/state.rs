//! The run state of the explicit phase, and its scratch workspace.
//!
//! The explicit solver [`super::Explicit`] is three things:
//!
//! | part | what | on restart |
//! |---|---|---|
//! | the discretisation (`Explicit::model`) | particles, shape tables, quadrature, constraints, mass | rebuilt from the problem; for grown cracks the crack set and the rebuilt shape values come from the checkpoint ([`ModelState`]) |
//! | the [`State`] (`Explicit::state`) | everything a step reads that an earlier step wrote | read from the checkpoint |
//! | the [`Workspace`] (`Explicit::ws`) | scratch buffers, masks | made anew (its contents never outlive a step) |
//!
//! A checkpoint is the serialised [`State`], [`ModelState`] and the heat
//! stage's state (src/checkpoint.rs), so a restarted run continues bit for
//! bit: nothing a step reads is recomputed.

use serde::{Deserialize, Serialize};

use super::central_difference::{CrackState, Energies};
use crate::physics::momentum::PointStates;

/// Everything a step of the explicit phase reads that an earlier step
/// wrote (serialisable: the checkpoint is this value).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct State {
    /// Time step Δt [s].
    pub dt: f64,
    /// Current time tⁿ.
    pub time: f64,
    /// Step counter n.
    pub step: usize,
    /// Displacement coefficients uⁿ.
    pub u: Vec<[f64; 2]>,
    /// Velocity coefficients v^{n−½} (v⁰ before the first step).
    pub v: Vec<[f64; 2]>,
    /// Velocity coefficients at tⁿ (average of the half steps), for output.
    pub v_now: Vec<[f64; 2]>,
    /// The state of the previous step: u^{n−1}.
    pub u_prev: Vec<[f64; 2]>,
    /// Integration point states at uⁿ.
    pub points: PointStates,
    /// Energies at the last completed balance.
    pub energies: Energies,
    /// Plastic work Wᵖ = Σ_steps Σ_g w_g Δwᵖ_g [J per unit thickness].
    pub plastic_work: f64,
    /// Enriched unknowns of the cracked particles: q_J, their velocity
    /// (half step), velocity at tⁿ, previous q, forces (empty without cracks).
    pub crack_state: CrackState,
    /// Material stability at every integration point from the last check:
    /// min_N det Q(N) / (μ(λ+2μ)) (empty unless `stability_every` > 0).
    pub stability: Vec<f64>,
    /// Time of the first check that found an unstable point.
    pub first_unstable: Option<f64>,
    /// Unstable points at the last check.
    pub unstable_points: usize,
    /// The cracks grown during the run (with their growth histories).
    pub grown: Vec<crate::fracture::Crack>,
    /// Initiation sites already used.
    pub site_used: Vec<bool>,
    /// What the shape-row rebuilds after crack growth did, summed.
    pub rebuilt: crate::discretization::mls::Rebuilt,
    /// The impactor's state (None without an impactor).
    pub impactor: Option<crate::physics::impactor::ImpactorState>,
    /// Tolerance of the energy balance (`time.energy_tolerance`).
    pub energy_tolerance: f64,
    /// Largest energy seen (the scale of the balance check).
    pub energy_scale: f64,
    /// f_int(uⁿ) and f_int(uⁿ⁻¹).
    pub f_int: Vec<[f64; 2]>,
    /// f_int(uⁿ⁻¹).
    pub f_int_prev: Vec<[f64; 2]>,
    /// f_ext(tⁿ).
    pub f_ext: Vec<[f64; 2]>,
    /// f_ext(tⁿ⁻¹).
    pub f_ext_prev: Vec<[f64; 2]>,
    /// Work of the tractions so far [J per unit thickness].
    pub traction_work: f64,
    /// Work of the constraint reactions so far [J per unit thickness].
    pub reaction_work: f64,
    /// Material history at tⁿ (committed).
    pub hist_old: Vec<f64>,
    /// Material history of the step in progress.
    pub hist_new: Vec<f64>,
    /// Δt^{n−½}: the step of the last displacement update (equal to `dt`
    /// unless the step is adaptive).
    pub dt_prev: f64,
    /// Smallest in-plane principal stretch min_g σ_min(F_g) seen by the
    /// adaptive step control (1 when it is off).
    pub min_stretch: f64,
    /// The adaptive control's step before the cut that lands the last step
    /// on the end time (equal to `dt` when the step is fixed).
    pub dt_control: f64,
}

/// Scratch buffers of the explicit step: allocated once, their contents
/// never carried from one step to the next (a restart makes them anew).
#[derive(Debug, Default)]
pub struct Workspace {
    /// Accelerations.
    pub acc: Vec<[f64; 2]>,
    /// Constraint impulses.
    pub impulse: Vec<[f64; 2]>,
    /// One particle-sized scratch vector.
    pub scratch: Vec<[f64; 2]>,
    /// Partial sums of the balance, one per chunk of particles.
    pub partials: Vec<[f64; 3]>,
    /// The shape-row rebuild after a crack grows: the rows the new
    /// obstacle cuts, and one row buffer.
    pub rebuild: (Vec<usize>, crate::discretization::mls::ShapeRow),
    /// The integration points whose rows hold a cracked particle and the
    /// cracked particles' S_J(X_g) per shape-table entry, extended as
    /// particles crack and re-evaluated where a crack's geometry changed;
    /// emptied after a restore.
    pub enrichment: crate::physics::momentum::EnrichmentCache,
}

/// What crack growth changes in the discretisation: the crack set (cracked
/// particles, their enrichment and the visibility segments) and, when rows
/// were rebuilt (`growth.cut`), the values of both shape tables. The
/// sparsity of the tables never changes (a rebuilt row is a subset of the
/// old one, zeros kept), so their values are enough.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ModelState {
    /// The crack set (None: the scene has none).
    pub cracks: Option<crate::fracture::CrackSet>,
    /// (N, ∇N) of the integration points' table and of the particles' own
    /// table, when any row was rebuilt (None: the tables are as built).
    pub shapes: Option<ShapeValues>,
}

/// The values of the two shape tables.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ShapeValues {
    /// N_I(x_g) of the integration points' table.
    pub rule_n: Vec<f64>,
    /// ∇N_I(x_g) of the integration points' table.
    pub rule_grad: Vec<[f64; 2]>,
    /// N_I(X_J) of the particles' own table.
    pub nodal_n: Vec<f64>,
    /// ∇N_I(X_J) of the particles' own table.
    pub nodal_grad: Vec<[f64; 2]>,
}
