//! `cpm material FILE`: one material point driven along a prescribed strain
//! path, written as CSV, for calibration and verification.
//!
//! A material-point file has a `[material]` block exactly as a problem file
//! (a library entry included), a `[path]` and an optional `[output]`:
//! ```toml
//! [material]
//! model = "library"
//! name = "c300"
//! [path]
//! kind = "uniaxial_stress"    # or "simple_shear"
//! strain_rate = 1.0e3         # 1/s (true strain rate; shear_rate for simple shear)
//! temperature = 293.0         # K (default: the material's temperature)
//! final_strain = 0.3          # true strain (final_shear for simple shear)
//! steps = 600
//! [output]
//! file = "out/jc_uniaxial.csv"
//! ```
//! The CSV has the driver's columns plus `analytic_flow_stress`, the
//! Johnson–Cook σ_y(ε̄ᵖ, ε̄̇ᵖ, T) evaluated in closed form at the point's
//! state, so the return map can be checked against it line by line.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::material::driver::{simple_shear, uniaxial_stress};
use crate::material::{JohnsonCook, MaterialError};
use crate::output::CsvSeries;
use crate::problem::schema::{self as ps, Meta};
use crate::problem::{Diagnostic, ProblemError};

/// A material-point file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialPointFile {
    /// Free-form description.
    #[serde(default)]
    pub meta: Meta,
    /// The material (as in problem files).
    pub material: ps::Material,
    /// The strain path.
    pub path: StrainPath,
    /// Where the CSV goes.
    #[serde(default)]
    pub output: MaterialPointOutput,
}

/// A prescribed strain path.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum StrainPath {
    /// Uniaxial stress (lateral stresses zero) at a constant true strain rate.
    UniaxialStress {
        /// True strain rate [1/s].
        strain_rate: f64,
        /// Temperature [K]; default the material's.
        #[serde(default)]
        temperature: Option<f64>,
        /// Final true strain.
        final_strain: f64,
        /// Steps.
        steps: usize,
    },
    /// Plane-strain simple shear F = [[1, γ], [0, 1]] at constant γ̇.
    SimpleShear {
        /// Shear rate γ̇ [1/s].
        shear_rate: f64,
        /// Temperature [K]; default the material's.
        #[serde(default)]
        temperature: Option<f64>,
        /// Final amount of shear γ.
        final_shear: f64,
        /// Steps.
        steps: usize,
    },
}

/// Output of a material-point run.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialPointOutput {
    /// CSV file (relative to the working directory); `--out` overrides it.
    #[serde(default = "default_csv")]
    pub file: String,
}

fn default_csv() -> String {
    "out/material_point.csv".into()
}

impl Default for MaterialPointOutput {
    fn default() -> Self {
        Self {
            file: default_csv(),
        }
    }
}

/// Reads a material-point file (resolving a library material).
pub fn load(path: &Path) -> Result<MaterialPointFile, ProblemError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ProblemError {
        file: file.clone(),
        diagnostics: Vec::new(),
        io: Some(e),
    })?;
    let mut mp: MaterialPointFile = toml::from_str(&text).map_err(|e| {
        let key = e
            .span()
            .map(|s| {
                let (l, c) = line_col(&text, s.start);
                format!("line {l}, column {c}")
            })
            .unwrap_or_else(|| "file".into());
        ProblemError::new(
            file.clone(),
            vec![Diagnostic::new(key, e.message().to_string(), None)],
        )
    })?;
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    crate::problem::library::resolve_material(&mut mp.material, dir, &file)?;
    let mut diags = Vec::new();
    crate::problem::validate::check_material(&mp.material, &mut diags);
    let (steps, rate) = match &mp.path {
        StrainPath::UniaxialStress {
            steps, strain_rate, ..
        } => (*steps, *strain_rate),
        StrainPath::SimpleShear {
            steps, shear_rate, ..
        } => (*steps, *shear_rate),
    };
    if steps == 0 {
        diags.push(Diagnostic::new(
            "path.steps",
            "must be at least 1",
            Some("0".into()),
        ));
    }
    if !(rate > 0.0 && rate.is_finite()) {
        diags.push(Diagnostic::new(
            "path.strain_rate",
            "must be positive",
            Some(format!("{rate}")),
        ));
    }
    if !diags.is_empty() {
        return Err(ProblemError::new(file, diags));
    }
    Ok(mp)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

/// A material-point run failed.
#[derive(Debug, thiserror::Error)]
pub enum MaterialPointError {
    /// The path needs a Johnson–Cook material (uniaxial stress uses its 3D core).
    #[error("path.kind = \"uniaxial_stress\" needs a johnson_cook material")]
    NeedsJohnsonCook,
    /// The model failed.
    #[error("{0}")]
    Material(MaterialError),
    /// The scene's material could not be built.
    #[error("{0}")]
    Build(crate::scene::BuildError),
    /// Writing the CSV failed.
    #[error("{0}")]
    Output(crate::output::OutputError),
}

/// The Johnson–Cook model and its temperature, if the material is one
/// (and its constants are valid).
pub fn johnson_cook(m: &ps::Material) -> Option<(JohnsonCook, f64)> {
    crate::scene::johnson_cook(m).and_then(|r| r.ok())
}

/// CSV columns of a material-point run.
pub const COLUMNS: [&str; 9] = [
    "time",
    "strain",
    "stress",
    "kirchhoff_mises",
    "eqps",
    "eqps_rate",
    "flow_stress",
    "analytic_flow_stress",
    "plastic_work",
];

/// Runs the path and returns the rows (columns as [`COLUMNS`]).
pub fn run(mp: &MaterialPointFile) -> Result<Vec<[f64; 9]>, MaterialPointError> {
    match &mp.path {
        StrainPath::UniaxialStress {
            strain_rate,
            temperature,
            final_strain,
            steps,
        } => {
            let (jc, t0) =
                johnson_cook(&mp.material).ok_or(MaterialPointError::NeedsJohnsonCook)?;
            let t = temperature.unwrap_or(t0);
            let rows = uniaxial_stress(&jc, *strain_rate, t, *final_strain, *steps)
                .map_err(MaterialPointError::Material)?;
            Ok(rows
                .iter()
                .map(|r| {
                    let analytic = if r.eqps > 0.0 {
                        jc.flow.flow_stress(r.eqps, r.eqps_rate, t)
                    } else {
                        0.0
                    };
                    [
                        r.time,
                        r.strain,
                        r.cauchy_xx,
                        r.kirchhoff_mises,
                        r.eqps,
                        r.eqps_rate,
                        r.flow_stress,
                        analytic,
                        r.plastic_work,
                    ]
                })
                .collect())
        }
        StrainPath::SimpleShear {
            shear_rate,
            temperature,
            final_shear,
            steps,
        } => {
            let model =
                crate::scene::material_from(&mp.material).map_err(MaterialPointError::Build)?;
            let jc = johnson_cook(&mp.material);
            let t = temperature.unwrap_or(jc.as_ref().map(|x| x.1).unwrap_or(293.15));
            let rows = simple_shear(model.as_ref(), *shear_rate, t, *final_shear, *steps)
                .map_err(MaterialPointError::Material)?;
            let mut prev_eqps = 0.0;
            let mut prev_t = 0.0;
            Ok(rows
                .iter()
                .map(|r| {
                    let eqps = if jc.is_some() {
                        crate::material::JohnsonCook::eqps(&r.history)
                    } else {
                        0.0
                    };
                    let rate = if r.time > prev_t {
                        (eqps - prev_eqps) / (r.time - prev_t)
                    } else {
                        0.0
                    };
                    prev_eqps = eqps;
                    prev_t = r.time;
                    let c = r.cauchy;
                    let mises = (0.5
                        * ((c[0] - c[3]).powi(2)
                            + (c[3] - r.sigma_zz).powi(2)
                            + (r.sigma_zz - c[0]).powi(2))
                        + 3.0 * c[1] * c[1])
                        .sqrt();
                    let analytic = match &jc {
                        Some((m, _)) if eqps > 0.0 => m.flow.flow_stress(eqps, rate, t),
                        _ => 0.0,
                    };
                    [
                        r.time,
                        r.shear,
                        c[1],
                        mises,
                        eqps,
                        rate,
                        0.0,
                        analytic,
                        r.plastic_work,
                    ]
                })
                .collect())
        }
    }
}

/// Runs and writes the CSV (atomically: `.partial` until complete).
pub fn run_to_csv(
    mp: &MaterialPointFile,
    out: Option<PathBuf>,
) -> Result<(PathBuf, usize), MaterialPointError> {
    let rows = run(mp)?;
    let path = out.unwrap_or_else(|| PathBuf::from(&mp.output.file));
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| {
                MaterialPointError::Output(crate::output::OutputError::io(
                    dir,
                    "create the output folder",
                    e,
                ))
            })?;
        }
    }
    let mut csv = CsvSeries::create(&path, &COLUMNS).map_err(MaterialPointError::Output)?;
    for r in &rows {
        csv.row(r).map_err(MaterialPointError::Output)?;
    }
    let done = csv.finish().map_err(MaterialPointError::Output)?;
    Ok((done, rows.len()))
}
