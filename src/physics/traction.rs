//! Natural boundary conditions: prescribed tractions on boundary segments.
//!
//! ```text
//! f_ext,I(t) = ramp(t) ∫_Γ N_I(X) t̄ dΓ
//! ```
//! integrated with a 2-point Gauss rule on pieces of length ≤ h/2 along the
//! segment (exact for the linear part of N; the rest converges as O(h⁴)).

use crate::discretization::quadrature::segment_quadrature;
use crate::discretization::{shape_row, CellGrid, MlsError, MlsParams, Visibility};

/// A traction load at full value, assembled once.
#[derive(Debug, Clone)]
pub struct TractionLoad {
    /// Nodal force per particle at full value [N per unit thickness].
    pub force: Vec<(u32, [f64; 2])>,
    /// Ramp time [s].
    pub ramp: f64,
}

/// Assembles ∫_Γ N_I t̄ dΓ along the segment a–b.
pub fn assemble_traction(
    seg: [[f64; 2]; 2],
    traction: [f64; 2],
    spacing: f64,
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
) -> Result<Vec<(u32, [f64; 2])>, MlsError> {
    let mut acc: std::collections::BTreeMap<u32, [f64; 2]> = Default::default();
    let mut row = Vec::new();
    for (x, w) in segment_quadrature(seg, spacing) {
        shape_row(x, particles, grid, params, vis, &mut row)?;
        for &(k, n, _) in &row {
            let e = acc.entry(k).or_insert([0.0; 2]);
            e[0] += w * n * traction[0];
            e[1] += w * n * traction[1];
        }
    }
    Ok(acc.into_iter().collect())
}
