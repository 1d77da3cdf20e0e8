//! The heat equation weak form, with the same EFG approximation
//! T^h(X, t) = Σ_I N_I(X) T_I(t) as the displacement.
//!
//! ```text
//! ∫Ω₀ ρ₀ c_p δT Ṫ dV + ∫Ω₀ k ∇δT·∇T dV = ∫Ω₀ δT q_p dV + ∫Γq δT q̄ dΓ + ∫Γh δT h (T_∞ − T) dΓ
//!                                         + Nitsche terms on Γ_T (T = T̄)
//! C Ṫ = −K T + b + Q
//! C_IJ = Σ_g w_g ρ₀ c_p N_I N_J                               (capacity)
//! K_IJ = Σ_g w_g k ∇N_I·∇N_J + Σ_Γh w_b h N_I N_J             (conductivity, convection)
//!      + Σ_ΓT w_b [ −N_I k∇N_J·n − k∇N_I·n N_J + (β_N k/ℓ) N_I N_J ]   (symmetric Nitsche)
//! b_I  = Σ_Γq w_b N_I q̄ + Σ_Γh w_b h T_∞ N_I
//!      + Σ_ΓT w_b [ −k∇N_I·n + (β_N k/ℓ) N_I ] T̄
//! Q_I  = Σ_g w_g N_I(X_g) q_g,   q_g = β Δwᵖ_g / Δt          (plastic heating)
//! ```
//! Moving least squares shape functions do not interpolate (T_I is not
//! the temperature at particle I), so a prescribed temperature cannot be
//! set on coefficients. Nitsche's method imposes it weakly and consistently
//! (the exact solution satisfies the discrete equations), keeps K
//! symmetric, and converges at the optimal rate; ℓ is the particle spacing
//! and β_N the penalty factor (`heat.nitsche`), large enough for K to be
//! positive definite (Griebel & Schweitzer 2003; Fernández-Méndez & Huerta
//! 2004 for meshfree methods).
//!
//! C and K are stored on one sparsity pattern (the union of the interior and
//! boundary couplings), so ARKODE's M − γJ = C + γK keeps that pattern and
//! one symbolic Cholesky factorisation serves every step.

use faer::sparse::{SparseColMat, SymbolicSparseColMat, Triplet};
use rayon::prelude::*;

use crate::discretization::quadrature::segment_quadrature;
use crate::discretization::{
    shape_row, CellGrid, IntegrationRule, MlsError, MlsParams, Visibility,
};
use crate::physics::mass::assemble_scalar;
use crate::physics::momentum::Transpose;

/// How the temperature evolves.
#[derive(Debug, Clone, Copy, Default, serde::Deserialize, serde::Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum HeatMode {
    /// Isothermal: no temperature storage at all (the default: a scene
    /// computes only the physics it asks for).
    #[default]
    Off,
    /// ΔT = β Δwᵖ / (ρ c_p) at each integration point; no conduction, no
    /// global system.
    Adiabatic,
    /// C Ṫ = −K T + Q_plastic + boundary terms, advanced by SUNDIALS ARKODE
    /// adaptive IMEX (conduction implicit, plastic heating explicit).
    Diffusive,
}

/// Thermal constants of the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalConstants {
    /// Reference density ρ₀ [kg/m³].
    pub density: f64,
    /// Specific heat c_p [J/(kg K)].
    pub specific_heat: f64,
    /// Conductivity k [W/(m K)].
    pub conductivity: f64,
    /// Taylor–Quinney coefficient β.
    pub taylor_quinney: f64,
}

/// A thermal boundary condition, ready to integrate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThermalBoundary {
    /// T = T̄ (Nitsche).
    Temperature {
        /// Segment [m].
        segment: [[f64; 2]; 2],
        /// T̄ [K].
        value: f64,
    },
    /// Inward flux q̄ [W/m²].
    Flux {
        /// Segment [m].
        segment: [[f64; 2]; 2],
        /// q̄.
        value: f64,
    },
    /// q = h (T_∞ − T).
    Convection {
        /// Segment [m].
        segment: [[f64; 2]; 2],
        /// h [W/(m² K)].
        coefficient: f64,
        /// T_∞ [K].
        ambient: f64,
    },
}

/// The semi-discrete heat system C Ṫ = −K T + b + Q (without Q).
#[derive(Debug, Clone)]
pub struct HeatSystem {
    /// Capacity C (symmetric positive definite).
    pub capacity: SparseColMat<usize, f64>,
    /// Conductivity K with the convection and Nitsche terms (symmetric,
    /// on the pattern of `capacity`).
    pub conductivity: SparseColMat<usize, f64>,
    /// Boundary load b [W per unit thickness].
    pub load: Vec<f64>,
}

impl HeatSystem {
    /// Number of temperature unknowns.
    pub fn n(&self) -> usize {
        self.load.len()
    }

    /// out ← −K T + b (the implicit right-hand side). K is symmetric, so
    /// row I of K T is column I · T.
    pub fn implicit_rhs(&self, t: &[f64], out: &mut [f64]) {
        let k = &self.conductivity;
        let cp = k.symbolic().col_ptr();
        let ri = k.symbolic().row_idx();
        let v = k.val();
        out.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, o)| {
                let mut s = 0.0;
                for e in cp[i]..cp[i + 1] {
                    s += v[e] * t[ri[e]];
                }
                *o = self.load[i] - s;
            });
    }

    /// 1ᵀ C (T − T₀) = ∫ ρ c_p (T^h − T₀^h) dV (by Σ_I N_I = 1): the heat
    /// content relative to the coefficients `t0` (no allocation).
    pub fn heat_content(&self, t: &[f64], t0: &[f64]) -> f64 {
        let c = &self.capacity;
        let cp = c.symbolic().col_ptr();
        let v = c.val();
        (0..self.n())
            .map(|j| (cp[j]..cp[j + 1]).map(|e| v[e]).sum::<f64>() * (t[j] - t0[j]))
            .sum::<f64>()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.capacity.val().len() * 24 + self.load.len() * 8
    }
}

/// Where the body is, to orient boundary normals outwards.
pub trait Inside {
    /// True when x is inside the body.
    fn inside(&self, x: [f64; 2]) -> bool;
}

impl<F: Fn([f64; 2]) -> bool> Inside for F {
    fn inside(&self, x: [f64; 2]) -> bool {
        self(x)
    }
}

/// Outward unit normal of a boundary segment: the perpendicular whose side
/// a point just off the segment's middle is outside the body.
pub fn outward_normal(seg: [[f64; 2]; 2], spacing: f64, body: &dyn Inside) -> [f64; 2] {
    let d = [seg[1][0] - seg[0][0], seg[1][1] - seg[0][1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let n = [d[1] / l, -d[0] / l];
    let m = [0.5 * (seg[0][0] + seg[1][0]), 0.5 * (seg[0][1] + seg[1][1])];
    let eps = 0.05 * spacing;
    if body.inside([m[0] + eps * n[0], m[1] + eps * n[1]]) {
        [-n[0], -n[1]]
    } else {
        n
    }
}

/// Everything the assembly needs to evaluate shape functions on boundaries.
pub struct ShapeContext<'a> {
    /// Particle positions.
    pub particles: &'a [[f64; 2]],
    /// Neighbour grid.
    pub grid: &'a CellGrid,
    /// MLS parameters.
    pub mls: MlsParams,
    /// Visibility.
    pub vis: &'a dyn Visibility,
    /// Particle spacing ℓ [m].
    pub spacing: f64,
    /// The body (for normals).
    pub body: &'a dyn Inside,
}

/// Assembles C, K and b.
pub fn assemble(
    rule: &IntegrationRule,
    tr: &Transpose,
    constants: ThermalConstants,
    boundary: &[ThermalBoundary],
    nitsche: f64,
    ctx: &ShapeContext,
) -> Result<HeatSystem, MlsError> {
    let n = tr.start.len() - 1;
    let t = &rule.shapes;
    let rc = constants.density * constants.specific_heat;
    let k = constants.conductivity;
    let capacity = assemble_scalar(rule, tr, |g, ei, ej| {
        rc * rule.weights[g] * t.n[ei] * t.n[ej]
    });
    let interior = assemble_scalar(rule, tr, |g, ei, ej| {
        let (a, b) = (t.grad[ei], t.grad[ej]);
        k * rule.weights[g] * (a[0] * b[0] + a[1] * b[1])
    });
    let mut load = vec![0.0; n];
    let mut triplets = Vec::new();
    let mut row = Vec::new();
    let penalty = nitsche * k / ctx.spacing;
    for bc in boundary {
        let seg = match bc {
            ThermalBoundary::Temperature { segment, .. }
            | ThermalBoundary::Flux { segment, .. }
            | ThermalBoundary::Convection { segment, .. } => *segment,
        };
        let normal = outward_normal(seg, ctx.spacing, ctx.body);
        for (x, w) in segment_quadrature(seg, ctx.spacing) {
            shape_row(x, ctx.particles, ctx.grid, ctx.mls, ctx.vis, &mut row)?;
            match *bc {
                ThermalBoundary::Flux { value, .. } => {
                    for &(i, ni, _) in &row {
                        load[i as usize] += w * ni * value;
                    }
                }
                ThermalBoundary::Convection {
                    coefficient,
                    ambient,
                    ..
                } => {
                    for &(i, ni, _) in &row {
                        load[i as usize] += w * coefficient * ambient * ni;
                        for &(j, nj, _) in &row {
                            triplets.push(Triplet::new(
                                j as usize,
                                i as usize,
                                w * coefficient * ni * nj,
                            ));
                        }
                    }
                }
                ThermalBoundary::Temperature { value, .. } => {
                    for &(i, ni, gi) in &row {
                        let dni = k * (gi[0] * normal[0] + gi[1] * normal[1]);
                        load[i as usize] += w * (penalty * ni - dni) * value;
                        for &(j, nj, gj) in &row {
                            let dnj = k * (gj[0] * normal[0] + gj[1] * normal[1]);
                            triplets.push(Triplet::new(
                                j as usize,
                                i as usize,
                                w * (penalty * ni * nj - ni * dnj - dni * nj),
                            ));
                        }
                    }
                }
            }
        }
    }
    let conductivity = if triplets.is_empty() {
        interior
    } else {
        add(&interior, &from_triplets(n, triplets))
    };
    let capacity = on_pattern(&capacity, &conductivity);
    Ok(HeatSystem {
        capacity,
        conductivity,
        load,
    })
}

/// An n × n CSC matrix from (row, col, value) triplets, duplicates summed.
fn from_triplets(n: usize, mut t: Vec<Triplet<usize, usize, f64>>) -> SparseColMat<usize, f64> {
    t.sort_unstable_by_key(|x| (x.col, x.row));
    let mut cp = vec![0usize; n + 1];
    let mut ri: Vec<usize> = Vec::with_capacity(t.len());
    let mut v: Vec<f64> = Vec::with_capacity(t.len());
    let mut last = None;
    for x in &t {
        if last == Some((x.col, x.row)) {
            *v.last_mut().unwrap_or(&mut 0.0) += x.val;
        } else {
            ri.push(x.row);
            v.push(x.val);
            cp[x.col + 1] += 1;
            last = Some((x.col, x.row));
        }
    }
    for j in 0..n {
        cp[j + 1] += cp[j];
    }
    let sym = SymbolicSparseColMat::new_checked(n, n, cp, None, ri);
    SparseColMat::new(sym, v)
}

/// A + B on the union of their patterns (both sorted CSC).
pub fn add(a: &SparseColMat<usize, f64>, b: &SparseColMat<usize, f64>) -> SparseColMat<usize, f64> {
    let n = a.ncols();
    let (ap, ai, av) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let (bp, bi, bv) = (b.symbolic().col_ptr(), b.symbolic().row_idx(), b.val());
    let mut cp = Vec::with_capacity(n + 1);
    let mut ci = Vec::with_capacity(ai.len() + bi.len());
    let mut cv = Vec::with_capacity(ai.len() + bi.len());
    cp.push(0);
    for j in 0..n {
        let (mut p, mut q) = (ap[j], bp[j]);
        while p < ap[j + 1] || q < bp[j + 1] {
            let ra = if p < ap[j + 1] { ai[p] } else { usize::MAX };
            let rb = if q < bp[j + 1] { bi[q] } else { usize::MAX };
            if ra == rb {
                ci.push(ra);
                cv.push(av[p] + bv[q]);
                p += 1;
                q += 1;
            } else if ra < rb {
                ci.push(ra);
                cv.push(av[p]);
                p += 1;
            } else {
                ci.push(rb);
                cv.push(bv[q]);
                q += 1;
            }
        }
        cp.push(ci.len());
    }
    let sym = SymbolicSparseColMat::new_checked(a.nrows(), n, cp, None, ci);
    SparseColMat::new(sym, cv)
}

/// `a` stored on the pattern of `like` (which must contain a's pattern).
pub fn on_pattern(
    a: &SparseColMat<usize, f64>,
    like: &SparseColMat<usize, f64>,
) -> SparseColMat<usize, f64> {
    let zero = SparseColMat::new(
        like.symbolic()
            .to_owned()
            .unwrap_or_else(|_| unreachable!()),
        vec![0.0; like.val().len()],
    );
    add(&zero, a)
}

/// Q_I = Σ_g w_g N_I(X_g) q_g, gathered in the fixed order of the transpose.
pub fn nodal_source(rule: &IntegrationRule, tr: &Transpose, q: &[f64], out: &mut [f64]) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(512)
        .for_each(|(i, o)| {
            let mut s = 0.0;
            for k in tr.start[i]..tr.start[i + 1] {
                let g = tr.point[k] as usize;
                s += rule.weights[g] * rule.shapes.n[tr.entry[k] as usize] * q[g];
            }
            *o = s;
        });
}

/// T_g = Σ_I N_I(X_g) T_I at every row of a shape table.
pub fn interpolate(shapes: &crate::discretization::ShapeTable, t: &[f64], out: &mut [f64]) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(512)
        .for_each(|(g, o)| {
            *o = shapes
                .range(g)
                .map(|e| shapes.n[e] * t[shapes.index[e] as usize])
                .sum();
        });
}
