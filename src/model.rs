//! The discrete model of a scene: particles, shape functions, integration
//! rule, material, mass, boundary conditions. Built once by
//! [`crate::scene::build`]; holds only what the scene asks for (no
//! temperature, no enrichment, no implicit matrices in an explicit elastic
//! run; no mass factor when the mass is lumped).

use crate::discretization::{CellGrid, IntegrationRule, MlsParams, ShapeTable};
use crate::material::Material;
use crate::physics::constraints::{ConstraintRow, Constraints};
use crate::physics::heat::HeatMode;
use crate::physics::heat::{HeatSystem, ThermalConstants};
use crate::physics::mass::Mass;
use crate::physics::momentum::Transpose;
use crate::physics::traction::TractionLoad;

/// The heat part of a model (only when the scene has heat on).
#[derive(Debug, Clone)]
pub struct HeatModel {
    /// Adiabatic or diffusive.
    pub mode: HeatMode,
    /// ρ₀, c_p, k, β.
    pub constants: ThermalConstants,
    /// C, K, b (diffusive only).
    pub system: Option<HeatSystem>,
    /// Initial temperature at the integration points [K].
    pub initial_points: Vec<f64>,
    /// ARKODE settings.
    pub settings: ImexSettings,
    /// Mechanical steps per heat advance.
    pub coupling_steps: usize,
    /// Conduction alone (no momentum).
    pub only: bool,
}

/// The assembled discrete model.
#[derive(Debug)]
pub struct Model {
    /// Particle positions X_I (reference configuration) [m].
    pub particles: Vec<[f64; 2]>,
    /// Particles placed on the boundary.
    pub on_boundary: Vec<bool>,
    /// Particle spacing h [m].
    pub spacing: f64,
    /// MLS parameters.
    pub mls: MlsParams,
    /// Neighbour grid over the particles.
    pub grid: CellGrid,
    /// Shape functions and gradients at the particles (boundary collocation, output).
    pub nodal: ShapeTable,
    /// Integration rule of the weak form.
    pub rule: IntegrationRule,
    /// True when the integration points are the particles (SCNI).
    pub nodal_integration: bool,
    /// Particle → integration point gather map.
    pub transpose: Transpose,
    /// Bulk material.
    pub material: Box<dyn Material>,
    /// Mass matrix and solver.
    pub mass: Mass,
    /// Essential boundary conditions.
    pub constraints: Constraints,
    /// Traction loads.
    pub tractions: Vec<TractionLoad>,
    /// Initial velocity coefficients.
    pub initial_velocity: Vec<[f64; 2]>,
    /// Constraint rows of the quasi-static phase (only when the scene has one).
    pub quasi_static_rows: Option<Vec<ConstraintRow>>,
    /// Heat (None when heat is off: no temperature storage at all).
    pub heat: Option<HeatModel>,
    /// Cracked particles (None when the scene has no fracture).
    pub cracks: Option<crate::fracture::CrackSet>,
    /// Steps between two material-stability checks (0 = never).
    pub stability_every: usize,
    /// Crack initiation and growth during the run (None: cracks do not grow).
    pub growth: Option<crate::fracture::GrowthSettings>,
    /// The impactor, rigid or elastic (None: none).
    pub impactor: Option<crate::physics::impactor::Impactor>,
    /// The body's domain for the visibility criterion (None: convex, no
    /// notch or hole); grown cracks rebuild shape rows with it.
    pub body: Option<crate::geometry::Domain>,
}

impl Model {
    /// Number of particles.
    pub fn n(&self) -> usize {
        self.particles.len()
    }

    /// Bytes held by the discrete model (tables, mass, constraints).
    pub fn bytes(&self) -> usize {
        self.nodal.bytes()
            + self.rule.shapes.bytes()
            + self.rule.points.len() * 24
            + self.transpose.bytes()
            + self.mass.bytes()
            + self.particles.len() * 40
            + self.heat.as_ref().map_or(0, |h| {
                h.initial_points.len() * 16 + h.system.as_ref().map_or(0, |s| s.bytes())
            })
    }
}

/// Settings of the heat integrator (ARKODE, src/time/arkode.rs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImexSettings {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance [K].
    pub atol: f64,
    /// Step limit per [`Imex::advance`] call.
    pub max_steps: usize,
}

impl crate::solver::newton::QuasiStaticSystem for Model {
    fn n(&self) -> usize {
        Model::n(self)
    }

    fn rule(&self) -> &crate::discretization::IntegrationRule {
        &self.rule
    }

    fn transpose(&self) -> &crate::physics::momentum::Transpose {
        &self.transpose
    }

    fn material(&self) -> &dyn crate::material::Material {
        self.material.as_ref()
    }

    /// The rows of B from the model's collocated constraints: the
    /// quasi-static rows when the scene has a preload phase, else the
    /// scene's rows (their values read as displacements at λ = 1); a row
    /// of particle J in direction a is (2I + i, c_I a_i) with
    /// c_I = N_I(X_J) over J's nodal shape row (collocation) or the row's
    /// integrated weights.
    fn constraint_rows(&self) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
        let nodal = &self.nodal;
        let rows = self
            .quasi_static_rows
            .as_deref()
            .unwrap_or(self.constraints.rows());
        let mut b_rows = Vec::with_capacity(rows.len());
        let mut g_bar = Vec::with_capacity(rows.len());
        for r in rows {
            let mut row = Vec::new();
            for (i, n) in r.entries(nodal) {
                for (c, &a) in r.dir.iter().enumerate() {
                    if a != 0.0 {
                        row.push((2 * i as usize + c, n * a));
                    }
                }
            }
            b_rows.push(row);
            g_bar.push(r.value);
        }
        (b_rows, g_bar)
    }

    /// Σ of the model's traction loads at full value.
    fn external_force(&self) -> Vec<[f64; 2]> {
        let mut f = vec![[0.0; 2]; self.n()];
        for t in &self.tractions {
            for &(i, v) in &t.force {
                f[i as usize][0] += v[0];
                f[i as usize][1] += v[1];
            }
        }
        f
    }
}
