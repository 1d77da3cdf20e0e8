//! `cpm matrices`: the assembled operators of a scene, written in Matrix
//! Market coordinate format (readable by `scipy.io.mmread`, MATLAB's
//! `mmread`, Julia's MatrixMarket.jl, nalgebra-sparse's loader).
//!
//! The solver keeps its own storage (faer compressed sparse columns); the
//! matrices leave it here, converted at this boundary to
//! [`nalgebra_sparse::CsrMatrix`] and written with
//! [`nalgebra_sparse::io::save_to_matrix_market`] (into memory, then
//! [`crate::output::atomic_write`]: a temporary name and a rename, so a file
//! carrying its final name is complete).
//!
//! What is written (all of them on the scene's integration rule, reference
//! configuration, per unit thickness):
//!
//! | file | size | matrix |
//! |---|---|---|
//! | `mass.mtx` | 2N × 2N | consistent mass M ⊗ I₂, M_IJ = Σ_g ρ₀ w_g N_I N_J \[kg\] ([`crate::solver::mass::consistent_matrix`]) |
//! | `tangent.mtx` | 2N × 2N | quasi-static tangent K = ∂f_int/∂u at u = 0 with the initial history \[N/m\] ([`crate::solver::newton::Newton::new`]) |
//! | `heat_capacity.mtx` | N × N | C_IJ = Σ_g w_g ρ₀ c_p N_I N_J \[J/K\] |
//! | `conductivity.mtx` | N × N | K_IJ = Σ_g w_g k ∇N_I·∇N_J plus the convection and Nitsche boundary terms \[W/K\] ([`crate::physics::heat::assemble`]) |
//! | `particles.csv` | N rows | the particles' reference positions X_I \[m\] |
//! | `matrices.json` | | what was written and what was skipped, and why |
//!
//! The displacement unknowns are numbered as in the solver, dof (I, i) ↦
//! 2I + i (x then y of particle I; Matrix Market counts from 1, so that is
//! row 2I + i + 1 in the file); the temperature unknowns are the particles, I ↦ I. The
//! mass is written as M ⊗ I₂ (the solver stores only the scalar M, the same
//! for x and y) so that it pairs with the tangent: K φ = ω² M φ gives the
//! scene's small-amplitude vibration modes. The unknowns are MLS
//! coefficients, not nodal values (MLS does not interpolate), so the known
//! properties are those of the coefficients: Σ_I N_I = 1 makes the entries
//! of M (per displacement component) sum to ρ₀ × area and the rows of the
//! interior conductivity sum to zero (a uniform temperature carries no
//! flux), and the linear basis makes u_I = ε X_I a uniform strain ε, so
//! uᵀ K u = area × ε:A:ε (tests/matrices.rs checks each).
//!
//! Skipped, with the reason recorded: the heat matrices when heat is off
//! or adiabatic (no conduction system is assembled), the tangent when the
//! scene computes conduction alone (`heat.only`). The enriched unknowns of
//! cracked particles ([`crate::fracture::cracks`]) are not included: the
//! matrices act on the continuous displacement coefficients.

use std::path::{Path, PathBuf};

use faer::sparse::SparseColMat;
use nalgebra_sparse::{CooMatrix, CsrMatrix};

use crate::output::{atomic_write, OutputError};
use crate::problem::schema::{HeatMode, Problem};
use crate::scene::Prepared;
use crate::solver::newton::{external_force, Newton, NewtonError, NewtonParams};

/// Why `cpm matrices` failed after the scene was built.
#[derive(Debug, thiserror::Error)]
pub enum MatricesError {
    /// The output folder or a file in it could not be written.
    #[error("{0}")]
    Output(OutputError),
    /// The tangent could not be set up at the initial state (a material
    /// point failed at u = 0).
    #[error("tangent at the initial state: {0}")]
    Tangent(NewtonError),
    /// The scene could not be built.
    #[error("{0}")]
    Build(crate::scene::BuildError),
}

impl From<OutputError> for MatricesError {
    fn from(e: OutputError) -> Self {
        MatricesError::Output(e)
    }
}

/// One matrix written.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Written {
    /// Short name (`mass`, `tangent`, `heat_capacity`, `conductivity`).
    pub name: &'static str,
    /// File written.
    pub file: PathBuf,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Stored entries (explicit zeros of the pattern included).
    pub nnz: usize,
    /// What the matrix is, with units.
    pub what: &'static str,
}

/// One matrix not written, and why.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Skipped {
    /// Short name.
    pub name: &'static str,
    /// Why it was not written.
    pub reason: String,
}

/// What [`write()`] did (also written as `matrices.json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// The output folder.
    pub out: PathBuf,
    /// Particles N.
    pub particles: usize,
    /// How the unknowns are numbered.
    pub dofs: &'static str,
    /// Reference density ρ₀ \[kg/m³\].
    pub density: f64,
    /// Area of the body as the integration rule sees it, Σ_g w_g \[m²\].
    pub area: f64,
    /// The particle positions file.
    pub particles_file: PathBuf,
    /// Matrices written.
    pub written: Vec<Written>,
    /// Matrices skipped.
    pub skipped: Vec<Skipped>,
}

const DOFS: &str = "displacement dof (I, i) -> 2I + i (0-based; x then y of particle I); \
                    temperature unknown I -> I";

/// Builds the scene of `p` (already checked: `prepared` from
/// [`crate::scene::check_prepared`]) and writes its operators into `out`
/// (created if missing; existing files of the same names are replaced).
pub fn write(p: &Problem, prepared: Prepared, out: &Path) -> Result<Report, MatricesError> {
    // The folder first, so a bad --out fails before the (possibly long) build.
    std::fs::create_dir_all(out)
        .map_err(|e| MatricesError::Output(OutputError::io(out, "create output folder", e)))?;
    let (model, _info) = crate::scene::build_prepared(p, prepared).map_err(MatricesError::Build)?;
    let n = model.n();
    let rho = model.material.density();
    let area: f64 = model.rule.weights.iter().sum();
    let mut written = Vec::new();
    let mut skipped = Vec::new();

    let particles_file = out.join("particles.csv");
    let mut csv = String::from("particle,x,y\n");
    for (i, x) in model.particles.iter().enumerate() {
        // `{}` of an f64 is the shortest text that reads back to the same value.
        csv.push_str(&format!("{i},{},{}\n", x[0], x[1]));
    }
    atomic_write(&particles_file, csv.as_bytes()).map_err(MatricesError::Output)?;

    let mass = crate::solver::mass::consistent_matrix(
        &model.rule,
        &model.transpose,
        model.material.density(),
    );
    written.push(save(
        out,
        "mass",
        &kron_i2(&mass),
        "consistent mass M (x) I2, M_IJ = sum_g rho0 w_g N_I N_J [kg per unit thickness]",
    )?);
    drop(mass);

    match model.heat.as_ref() {
        None => {
            for name in ["heat_capacity", "conductivity"] {
                skipped.push(Skipped {
                    name,
                    reason: "heat.mode = \"off\": the scene has no temperature".into(),
                });
            }
        }
        Some(h) => match &h.system {
            Some(s) => {
                written.push(save(
                    out,
                    "heat_capacity",
                    &to_csr(&s.capacity),
                    "heat capacity C_IJ = sum_g w_g rho0 c_p N_I N_J [J/K per unit thickness]",
                )?);
                written.push(save(
                    out,
                    "conductivity",
                    &to_csr(&s.conductivity),
                    "conductivity K_IJ = sum_g w_g k grad N_I . grad N_J + convection + Nitsche terms [W/K per unit thickness]",
                )?);
            }
            None => {
                for name in ["heat_capacity", "conductivity"] {
                    skipped.push(Skipped {
                        name,
                        reason: format!(
                            "heat.mode = \"{}\": no conduction system is assembled",
                            if h.mode == HeatMode::Adiabatic {
                                "adiabatic"
                            } else {
                                "off"
                            }
                        ),
                    });
                }
            }
        },
    }

    if p.heat.only {
        skipped.push(Skipped {
            name: "tangent",
            reason: "heat.only = true: the scene computes conduction alone, no momentum".into(),
        });
    } else {
        // The solver's own set-up at λ = 0: history initialised, material
        // tangents at F = I, K assembled (Newton::new).
        let f_ext = external_force(&model);
        let newton =
            Newton::new(model, f_ext, NewtonParams::default()).map_err(MatricesError::Tangent)?;
        written.push(save(
            out,
            "tangent",
            &to_csr(newton.tangent().matrix()),
            "quasi-static tangent K = d f_int / d u at u = 0, initial history [N/m per unit thickness]",
        )?);
    }

    let report = Report {
        out: out.to_path_buf(),
        particles: n,
        dofs: DOFS,
        density: rho,
        area,
        particles_file,
        written,
        skipped,
    };
    let manifest = out.join("matrices.json");
    let value = serde_json::to_value(&report).map_err(|e| {
        MatricesError::Output(OutputError::Json {
            path: manifest.clone(),
            message: e.to_string(),
        })
    })?;
    crate::output::write_json_summary(&manifest, &value).map_err(MatricesError::Output)?;
    Ok(report)
}

/// A faer CSC matrix as a nalgebra-sparse CSR matrix (same entries,
/// explicit zeros of the pattern kept).
pub fn to_csr(a: &SparseColMat<usize, f64>) -> CsrMatrix<f64> {
    let sym = a.symbolic();
    let (ri, v) = (sym.row_idx(), a.val());
    let mut coo = CooMatrix::new(a.nrows(), a.ncols());
    for j in 0..a.ncols() {
        for k in sym.col_range(j) {
            coo.push(ri[k], j, v[k]);
        }
    }
    CsrMatrix::from(&coo)
}

/// The 2N × 2N matrix M ⊗ I₂ of a scalar N × N matrix M, in the solver's dof
/// numbering (I, i) ↦ 2I + i: entry (2I + i, 2J + i) = M_IJ.
pub fn kron_i2(a: &SparseColMat<usize, f64>) -> CsrMatrix<f64> {
    let sym = a.symbolic();
    let (ri, v) = (sym.row_idx(), a.val());
    let mut coo = CooMatrix::new(2 * a.nrows(), 2 * a.ncols());
    for j in 0..a.ncols() {
        for k in sym.col_range(j) {
            for c in 0..2 {
                coo.push(2 * ri[k] + c, 2 * j + c, v[k]);
            }
        }
    }
    CsrMatrix::from(&coo)
}

/// Writes `m` as `out/NAME.mtx`, a comment line saying what it is after
/// nalgebra-sparse's header.
fn save(
    out: &Path,
    name: &'static str,
    m: &CsrMatrix<f64>,
    what: &'static str,
) -> Result<Written, MatricesError> {
    let file = out.join(format!("{name}.mtx"));
    let mut bytes = Vec::with_capacity(32 * m.nnz() + 256);
    nalgebra_sparse::io::save_to_matrix_market(&mut bytes, m)
        .map_err(|e| OutputError::io(&file, "format Matrix Market", e))?;
    // nalgebra-sparse writes the banner in lower case; the format's
    // definition (NIST, Boisvert, Pozo & Remington 1996) spells it
    // `%%MatrixMarket`, and scipy.io.mmread (fast_matrix_market) accepts
    // only that spelling.
    const BANNER: &[u8] = b"%%MatrixMarket";
    if bytes.len() >= BANNER.len() && bytes[..BANNER.len()].eq_ignore_ascii_case(BANNER) {
        bytes[..BANNER.len()].copy_from_slice(BANNER);
    }
    // Matrix Market allows comment lines between the banner and the size
    // line: insert ours after the banner.
    let header_end = bytes.iter().position(|&b| b == b'\n').map_or(0, |k| k + 1);
    let comment = format!("% cpm: {name}: {what}\n% cpm: {DOFS}\n");
    bytes.splice(header_end..header_end, comment.into_bytes());
    atomic_write(&file, &bytes)?;
    Ok(Written {
        name,
        file,
        rows: m.nrows(),
        cols: m.ncols(),
        nnz: m.nnz(),
        what,
    })
}
