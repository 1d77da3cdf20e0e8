//! The driver: set-up → time loop → output, with failure handling.
//!
//! Output folder layout:
//! ```text
//! DIR/particles_000000.vtu …   one snapshot per output time (vertex cells)
//! DIR/particles.pvd            ParaView collection, rewritten after each snapshot
//! DIR/cracks_000000.vtu …      fracture scenes: the crack segments of each snapshot (line cells)
//! DIR/cracks.pvd               their collection, at the particle series' times
//! DIR/energies.csv             time series of energies (".partial" while running)
//! DIR/summary.json             scene info, status, wall time (written last)
//! DIR/.cpm.lock                held (exclusive advisory lock) for the whole run
//! ```
//! Before anything is written, [`scene::preflight`] checks the particles,
//! the boundary selection and the memory estimate. On a numerical failure
//! the last good state is the last snapshot of the series, the summary
//! says `"status": "failed"` with the cause, and the error is returned
//! (main turns it into a nonzero exit). A restart verifies the folder
//! against its checkpoint before it continues it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::material::{PointInput, PointOutput, Tensor2};
use crate::model::Model;
use crate::output::{self, Compression, CsvSeries, Field, PvdSeries};
use crate::physics::momentum::deformation_gradient;
use crate::problem::schema::{CompressionKind, FieldName, Problem};
use crate::scene::{self, SceneInfo};
use crate::time::heat::Thermal;
use crate::time::{Explicit, NumericalFailure};

/// How a run went wrong.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene could not be built.
    #[error("{0}")]
    Build(scene::BuildError),
    /// Output failed.
    #[error("{0}")]
    Output(#[from] output::OutputError),
    /// The output folder already holds a result and `--force` was not given.
    #[error("{}: output folder already holds a result (particles.pvd); pass --force to overwrite or choose --out", .0.display())]
    OutputExists(PathBuf),
    /// Another cpm run holds the output folder's lock.
    #[error("{}: another cpm run is writing to this output folder (it holds {}); wait for it to end or choose another --out", .0.display(), .0.join(LOCK_FILE).display())]
    Locked(PathBuf),
    /// `--restart` cannot resume from this folder: it is not an output
    /// folder, its run is complete, or its files do not match the
    /// checkpoint.
    #[error("{}: cannot restart: {reason}", dir.display())]
    RestartRefused {
        /// The folder (or path) given.
        dir: PathBuf,
        /// Why.
        reason: String,
    },
    /// The run became unstable or a material point failed; the last good
    /// state was written.
    #[error("{}; last good state written to {}", .0, .1.display())]
    Numerical(NumericalFailure, PathBuf),
    /// A checkpoint could not be written or read.
    #[error("{0}")]
    Checkpoint(crate::checkpoint::CheckpointError),
    /// SIGINT or SIGTERM: stopped at a step boundary after writing a checkpoint.
    #[error("{}", interrupted_message(*step, *time, checkpoint.as_deref(), out, resume))]
    Interrupted {
        /// Step reached.
        step: usize,
        /// Time reached [s].
        time: f64,
        /// The checkpoint written (None: the scene cannot be restarted, so
        /// none was written).
        checkpoint: Option<PathBuf>,
        /// The output folder (to pass to --restart).
        out: PathBuf,
        /// How to resume: the command line (with the run's `--set`
        /// overrides), or why the scene cannot be resumed.
        resume: String,
    },
    /// The quasi-static phase failed (Newton divergence after all
    /// cut-backs, a factorisation or a material failure); the converged load
    /// steps were written.
    #[error("quasi-static phase: {}; the converged load steps are in {}", .0, .1.display())]
    Newton(crate::solver::newton::NewtonError, PathBuf),
}

/// The message of an interrupted run: where it stopped, the checkpoint
/// written and the command that resumes it.
fn interrupted_message(
    step: usize,
    time: f64,
    checkpoint: Option<&Path>,
    out: &Path,
    resume: &str,
) -> String {
    match checkpoint {
        Some(c) => format!(
            "interrupted at step {step} (t = {time:.6e} s); checkpoint {} written, the .pvd lists every snapshot so far; resume with: {resume}",
            c.display(),
        ),
        None => format!(
            "interrupted at step {step} (t = {time:.6e} s); no checkpoint written: {resume}; {} lists every snapshot so far",
            out.join("particles.pvd").display()
        ),
    }
}

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder (overrides the problem's `output.dir`).
    pub out: Option<PathBuf>,
    /// Overwrite an existing result.
    pub force: bool,
    /// Draw a progress bar (only on a terminal).
    pub progress: bool,
    /// Print log lines.
    pub verbose: bool,
    /// Resume from the newest checkpoint in the output folder.
    pub restart: bool,
    /// The command that resumes this run from its output folder, as the
    /// interrupt message prints it (main.rs builds it from the file, the
    /// `--set` overrides, which are part of the problem hash, and the
    /// folder; empty: a generic hint).
    pub resume_command: String,
}

/// The output folder's lock file: held (an exclusive advisory lock) for
/// the whole run, and by `--force` while it clears an old result.
pub const LOCK_FILE: &str = ".cpm.lock";

/// Takes the exclusive lock of `out` (created if missing); the lock lasts
/// while the returned file is open, and the operating system releases it
/// if the process dies.
fn lock_output(out: &Path) -> Result<std::fs::File, RunError> {
    let path = out.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| RunError::Output(output::OutputError::io(&path, "open the lock file", e)))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(RunError::Locked(out.to_path_buf())),
        Err(std::fs::TryLockError::Error(e)) => Err(RunError::Output(output::OutputError::io(
            &path,
            "lock the output folder",
            e,
        ))),
    }
}

/// The folder given to `--restart` must be an output folder whose run has
/// not completed.
fn check_restart_target(out: &Path) -> Result<(), RunError> {
    let refuse = |reason: String| RunError::RestartRefused {
        dir: out.to_path_buf(),
        reason,
    };
    if out.is_file() {
        return Err(refuse("this is a file, not an output folder".into()));
    }
    if !out.is_dir() {
        return Err(refuse("no such output folder".into()));
    }
    let summary = out.join("summary.json");
    if !out.join("energies.csv.partial").exists() && summary.is_file() {
        let status = std::fs::read_to_string(&summary)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["status"].as_str().map(str::to_string));
        if let Some(status) = status {
            return Err(refuse(format!(
                "its run has already ended (summary.json: \"{status}\"); nothing to resume (run again with --force to start over)"
            )));
        }
    }
    Ok(())
}

/// FNV-1a of the first `len` bytes of `path` (None: shorter or unreadable).
fn prefix_hash(path: &Path, len: u64) -> Option<u64> {
    let bytes = std::fs::read(path).ok()?;
    (bytes.len() as u64 >= len).then(|| crate::checkpoint::fnv1a(&bytes[..len as usize]))
}

/// A restart's folder must hold what the checkpoint was written with: the
/// `.partial` histories up to the checkpointed length with the same bytes
/// (FNV-1a), and every snapshot the series lists (and its crack file).
fn verify_folder(out: &Path, d: &DriverState, cracks: bool) -> Result<(), RunError> {
    let refuse = |reason: String| RunError::RestartRefused {
        dir: out.to_path_buf(),
        reason,
    };
    let histories = [
        ("energies.csv.partial", d.csv_len, d.csv_hash, true),
        ("heat.csv.partial", d.heat_len, d.heat_hash, d.heat_len > 0),
    ];
    for (name, len, hash, needed) in histories {
        if !needed {
            continue;
        }
        let path = out.join(name);
        let size = std::fs::metadata(&path).map(|m| m.len()).ok();
        match size {
            None => return Err(refuse(format!("{name} is missing (the checkpoint continues it)"))),
            Some(n) if n < len => {
                return Err(refuse(format!(
                    "{name} holds {n} bytes, the checkpoint was written after {len}: the history was truncated"
                )))
            }
            _ => {}
        }
        if prefix_hash(&path, len) != Some(hash) {
            return Err(refuse(format!(
                "{name} does not hold the rows the checkpoint was written with (a damaged file, or a checkpoint copied from another run folder)"
            )));
        }
    }
    verify_entries(out, &d.entries, cracks)
}

/// Every snapshot a checkpoint's series lists (and its crack file) must
/// be in the folder.
fn verify_entries(out: &Path, entries: &[(f64, String)], cracks: bool) -> Result<(), RunError> {
    for (_, file) in entries {
        let mut names = vec![file.clone()];
        if cracks {
            names.push(crack_name(file));
        }
        for name in names {
            if !out.join(&name).is_file() {
                return Err(RunError::RestartRefused {
                    dir: out.to_path_buf(),
                    reason: format!(
                        "{name}, listed by the checkpoint's series, is missing (a checkpoint copied from another run folder?)"
                    ),
                });
            }
        }
    }
    Ok(())
}

/// What a finished run reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunReport {
    /// Scene information.
    pub scene: SceneInfo,
    /// Steps taken.
    pub steps: usize,
    /// Final time [s].
    pub time: f64,
    /// Final energies.
    pub kinetic: f64,
    /// Internal work [J/m].
    pub internal: f64,
    /// External work [J/m].
    pub external: f64,
    /// Largest excess K + W_int − W_ext − K⁰ over the energy put in (K⁰ + max |W_ext|):
    /// the stability monitor's figure (a deficit early on is the mid-step
    /// kinetic energy under-estimating high-frequency content).
    pub max_energy_excess: f64,
    /// Final (K + W_int − W_ext − K⁰) / input.
    pub final_balance: f64,
    /// The explicit step at the end of the run [s]: `scene.dt`, or with
    /// `time.adaptive` the smallest step the control chose (the cut of the
    /// last step onto the end time aside).
    pub dt_final: f64,
    /// Smallest in-plane principal stretch seen by the adaptive step (1
    /// when `time.adaptive` is off).
    pub min_stretch: f64,
    /// Wall time of the set-up [s].
    pub setup_seconds: f64,
    /// Wall time of the time loop [s].
    pub loop_seconds: f64,
    /// Cost per particle per step [ns].
    pub ns_per_particle_step: f64,
    /// Snapshots written.
    pub snapshots: usize,
    /// Output folder.
    pub out: PathBuf,
    /// Quasi-static phase counters (load steps, iterations per step, cut-backs), if any.
    pub quasi_static: Option<serde_json::Value>,
    /// Heat: mode, heat content, plastic work, ARKODE's counters (heat on only).
    pub heat: Option<serde_json::Value>,
    /// Fracture: cracked particles, stability checks (when the scene has them).
    pub fracture: Option<serde_json::Value>,
}

fn fracture_summary(s: &Explicit) -> Option<serde_json::Value> {
    let m = &s.model;
    if m.cracks.is_none() && m.stability_every == 0 {
        return None;
    }
    let mut v = serde_json::json!({
        "cracked_particles": m.cracks.as_ref().map_or(0, |c| c.len()),
        "stability_every": m.stability_every,
        "unstable_points": s.state.unstable_points,
        "first_unstable_time": s.state.first_unstable,
        // null when no stability check ran (not the empty minimum).
        "min_stability": (m.stability_every > 0 && !s.state.stability.is_empty())
            .then(|| s.state.stability.iter().cloned().fold(f64::INFINITY, f64::min)),
        "crack_face_work": s.state.energies.cohesive,
    });
    if let Some(g) = &m.growth {
        // The crack angle is the chord from the notch tip to the tip when the
        // crack is ANGLE_REACH long (the initial direction, before the crack
        // meets the plate's far boundaries; a fixed length so that runs at
        // different spacings compare).
        let reach = ANGLE_REACH;
        let cracks: Vec<serde_json::Value> = s
            .state.grown
            .iter()
            .enumerate()
            .map(|(k, c)| {
                serde_json::json!({
                    "crack": k,
                    "site": c.site,
                    "origin": c.origin,
                    "initiation_time": c.initiated,
                    "initiation_mode": match c.mode { crate::fracture::Mode::I => "I", crate::fracture::Mode::II => "II" },
                    "angle_deg": c.angle(reach),
                    "angle_reach": reach,
                    "final_angle_deg": c.angle_to(c.tip),
                    "length": c.length,
                    "tip": c.tip,
                    "max_speed": c.max_speed,
                    "particles": c.particles.len(),
                    "mode_I_particles": c.modes[0],
                    "mode_II_particles": c.modes[1],
                })
            })
            .collect();
        // Scalars for studies (0 without a crack): the longest crack and
        // the largest tip speed of any crack.
        v["longest_crack"] = s
            .state
            .grown
            .iter()
            .map(|c| c.length)
            .fold(0.0, f64::max)
            .into();
        v["max_crack_speed"] = s
            .state
            .grown
            .iter()
            .map(|c| c.max_speed)
            .fold(0.0, f64::max)
            .into();
        v["speed_window"] = g.speed_window.into();
        v["visibility_cut"] = g.cut.into();
        v["shape_rows_rebuilt"] = s.state.rebuilt.rows.into();
        v["integration_points_dropped"] = s.state.rebuilt.dropped.into();
        v["cracks"] = cracks.into();
    }
    Some(v)
}

/// Crack length at which a crack's angle is measured [m].
const ANGLE_REACH: f64 = 10.0e-3;

/// Columns of `heat.csv`.
const HEAT_COLUMNS: [&str; 6] = [
    "time",
    "plastic_work",
    "beta_plastic_work",
    "heat_content",
    "max_temperature",
    "arkode_steps",
];

fn heat_row(s: &Explicit) -> [f64; 6] {
    let m = &s.model;
    let beta = m.heat.as_ref().map_or(0.0, |h| h.constants.taylor_quinney);
    let tmax = s.thermal.point_temperatures().map_or(f64::NAN, |t| {
        t.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
    });
    [
        s.state.time,
        s.state.plastic_work,
        beta * s.state.plastic_work,
        s.thermal.heat_content(&m.rule),
        tmax,
        s.thermal.stats().map_or(0.0, |st| st.steps as f64),
    ]
}

fn heat_summary(s: &Explicit) -> Option<serde_json::Value> {
    let h = s.model.heat.as_ref()?;
    let r = heat_row(s);
    Some(serde_json::json!({
        "mode": format!("{:?}", h.mode).to_lowercase(),
        "plastic_work": r[1],
        "beta_plastic_work": r[2],
        "heat_content": r[3],
        "max_temperature": r[4],
        "arkode": s.thermal.stats(),
    }))
}

/// Particle fields at the current state.
pub struct Snapshot {
    /// Displacement u(X_J) (3 components).
    pub displacement: Vec<f64>,
    /// Velocity (3 components).
    pub velocity: Vec<f64>,
    /// Cauchy stress (9 components).
    pub stress: Vec<f64>,
    /// Green–Lagrange strain (9 components).
    pub strain: Vec<f64>,
}

/// The enriched unknowns of the cracked particles at a snapshot's time:
/// q (displacement jump coefficients) and q̇ (empty slices: no crack).
#[derive(Debug, Clone, Copy, Default)]
pub struct CrackDofs<'a> {
    /// q_J.
    pub q: &'a [[f64; 2]],
    /// q̇_J.
    pub qdot: &'a [[f64; 2]],
}

/// Evaluates the output fields at the particles, from what the solver
/// computes (docs/fracture.md, "Fields near cracks"):
///
/// - u(X_K) = Σ_I N_I(X_K) u_I + Σ_J S_J(X_K) N_J(X_K) q_J (the cracked
///   particles' step enrichment included), v likewise with q̇;
/// - Gauss integration, at a particle K whose support holds a cracked
///   particle, or for a material with history: the stress is the
///   solver's Cauchy stress at the integration points, and the strain the
///   Green–Lagrange strain of the solver's
///   F_g = I + Σ_I u_I ⊗ ∇N_I(X_g) + Σ_J S_J(X_g) q_J ⊗ ∇N_J(X_g), both
///   projected to K with the non-negative lumped weights of
///   [`crate::physics::momentum::Transpose::lumped_average`] (a convex
///   combination of the points K sees: never larger than the largest
///   point value, never mixed across a cut crack). Before the first force
///   evaluation (no point stresses) a material without history is
///   evaluated at each F_g; one with history writes zero stress.
/// - Gauss integration elsewhere (no crack in K's support, a material
///   without history): the material's response to F(X_K) =
///   I + Σ_I u_I ⊗ ∇N_I(X_K), the solver's field at the particle itself.
///   The projection would smooth a stress concentration over the support
///   (measured on the Kirsch plate: −17 %, −8.5 %, −4.4 % at the hole top
///   at h = a/5, a/10, a/20; −34 % to −12 % at a notch tip), while the
///   field is smooth there and its value at X_K converges.
/// - SCNI: the integration points are the particles; their values are
///   written as they are.
///
/// Evaluating F at the particles beside a crack, as earlier versions did,
/// differentiates the displacement *at* the discontinuity (a cracked
/// particle's segment passes through it), which wrote von Mises stresses
/// of 30–60 GPa beside the crack, 3.6 times the largest stress at any
/// integration point.
pub fn snapshot(
    model: &Model,
    u: &[[f64; 2]],
    v: &[[f64; 2]],
    cracks: CrackDofs,
    points: &[PointOutput],
) -> Snapshot {
    use crate::physics::momentum::Enrichment;
    let n = model.n();
    let mut s = Snapshot {
        displacement: vec![0.0; 3 * n],
        velocity: vec![0.0; 3 * n],
        stress: vec![0.0; 9 * n],
        strain: vec![0.0; 9 * n],
    };
    let enrichment = model
        .cracks
        .as_ref()
        .filter(|c| !c.is_empty() && cracks.q.len() >= c.len())
        .map(|set| Enrichment {
            set,
            q: cracks.q,
            particles: &model.particles,
            points: None,
            sides: None,
        });
    let rule = &model.rule;
    // F at integration point g, as the solver forms it.
    let point_f = |g: usize| {
        let mut f = deformation_gradient(&rule.shapes, g, u);
        if let Some(en) = &enrichment {
            en.add_to(&rule.shapes, g, rule.points[g], &mut f);
        }
        f
    };
    // The point stresses [σxx, σxy, σyx, σyy, σzz]: the solver's, or (none
    // yet) the material at F_g when it has no history.
    // The material without history at F: [σxx, σxy, σyx, σyy, σzz].
    let elastic_at = |f: Tensor2| {
        let input = PointInput {
            f,
            dt: 0.0,
            temperature: None,
        };
        model
            .material
            .update(&input, &[], &mut [])
            .ok()
            .map(|o| cauchy5(&o))
    };
    // The point values, computed on first use (a scene without cracks and
    // without history writes the particle values alone): the solver's
    // stresses, or (none yet) the material at F_g when it has no history.
    let stress_at = std::cell::OnceCell::new();
    let stress_at = || {
        stress_at.get_or_init(|| -> Option<Vec<[f64; 5]>> {
            if points.len() == rule.len() {
                Some(points.iter().map(cauchy5).collect())
            } else if model.material.history_len() == 0 {
                (0..rule.len()).map(|g| elastic_at(point_f(g))).collect()
            } else {
                None
            }
        })
    };
    let strain_at = std::cell::OnceCell::new();
    let strain_at = || {
        strain_at.get_or_init(|| -> Vec<[f64; 4]> {
            (0..rule.len())
                .map(|g| crate::material::elastic::green_lagrange(&point_f(g)))
                .collect()
        })
    };
    for j in 0..n {
        let mut uj = model.nodal.interpolate(j, u);
        let mut vj = model.nodal.interpolate(j, v);
        if let Some(en) = &enrichment {
            let x = model.particles[j];
            let du = en.value_at(&model.nodal, j, x, cracks.q);
            uj = [uj[0] + du[0], uj[1] + du[1]];
            if cracks.qdot.len() >= cracks.q.len() {
                let dv = en.value_at(&model.nodal, j, x, cracks.qdot);
                vj = [vj[0] + dv[0], vj[1] + dv[1]];
            }
        }
        s.displacement[3 * j..3 * j + 2].copy_from_slice(&uj);
        s.velocity[3 * j..3 * j + 2].copy_from_slice(&vj);
        // A crack in K's support: the field is discontinuous there, and
        // only the points' values are the solver's.
        let near_crack = enrichment.as_ref().is_some_and(|en| {
            model
                .nodal
                .range(j)
                .any(|e| en.set.crack_of[model.nodal.index[e] as usize] != u32::MAX)
        });
        let (c, e) = if model.nodal_integration {
            (stress_at().as_ref().map(|st| st[j]), Some(strain_at()[j]))
        } else if !near_crack && model.material.history_len() == 0 {
            // A smooth field and a material without history: the
            // material's response to F(X_K) itself (no smoothing of peaks).
            let f = deformation_gradient(&model.nodal, j, u);
            (
                elastic_at(f),
                Some(crate::material::elastic::green_lagrange(&f)),
            )
        } else {
            let strain = strain_at();
            // A band-enriched particle: its support straddles the crack,
            // and only its own side's points are its neighbourhood.
            let x = model.particles[j];
            let band = enrichment.as_ref().and_then(|en| {
                let c = en.set.crack_of[j] as usize;
                (en.set.crack_of[j] != u32::MAX && !en.set.path[c].is_empty())
                    .then(|| (en, c, en.set.side(c, x, x)))
            });
            let own_side = |g: usize| {
                band.is_none_or(|(en, c, mine)| en.set.side(c, x, rule.points[g]) == mine)
            };
            (
                stress_at().as_ref().and_then(|st| {
                    model
                        .transpose
                        .lumped_average_where(rule, j, own_side, |g| st[g])
                }),
                model
                    .transpose
                    .lumped_average_where(rule, j, own_side, |g| strain[g]),
            )
        };
        if let Some(c) = c {
            s.stress[9 * j..9 * j + 9]
                .copy_from_slice(&[c[0], c[1], 0.0, c[2], c[3], 0.0, 0.0, 0.0, c[4]]);
        }
        if let Some(e) = e {
            s.strain[9 * j..9 * j + 9]
                .copy_from_slice(&[e[0], e[1], 0.0, e[2], e[3], 0.0, 0.0, 0.0, 0.0]);
        }
    }
    s
}

/// [σxx, σxy, σyx, σyy, σzz] of a point output.
fn cauchy5(o: &PointOutput) -> [f64; 5] {
    [
        o.cauchy[0],
        o.cauchy[1],
        o.cauchy[2],
        o.cauchy[3],
        o.sigma_zz,
    ]
}

fn compression(c: CompressionKind) -> Compression {
    match c {
        CompressionKind::None => Compression::None,
        CompressionKind::Lz4 => Compression::Lz4,
        CompressionKind::Zlib => Compression::Zlib,
    }
}

/// Particle fields beyond the kinematics: temperature and plastic strain.
#[derive(Debug, Clone, Default)]
pub struct Extras {
    /// T(X_J) [K] (heat on).
    pub temperature: Option<Vec<f64>>,
    /// ε̄ᵖ(X_J) (plastic models).
    pub plastic_strain: Option<Vec<f64>>,
    /// Material stability at the particles: the minimum over the
    /// integration points in each support (when checked).
    pub stability: Option<Vec<f64>>,
}

/// The temperature (from `thermal`, or the initial field when the state
/// has none yet, e.g. during a preload) and the plastic strain (from the
/// committed history `hist`) at the particles.
pub fn extras(model: &Model, thermal: Option<&Thermal>, hist: &[f64], stability: &[f64]) -> Extras {
    use crate::time::heat::project_lumped;
    let (rule, tr) = (&model.rule, &model.transpose);
    let temperature = match (thermal, &model.heat) {
        (Some(t), _) => t.particle_temperatures(&model.nodal, rule, tr, model.nodal_integration),
        (None, Some(h)) => Some(project_lumped(rule, tr, &h.initial_points)),
        (None, None) => None,
    };
    let hl = model.material.history_len();
    let plastic_strain = if hl > 0 && hist.len() == hl * rule.len() {
        let at_points: Option<Vec<f64>> = hist
            .chunks(hl)
            .map(|h| model.material.equivalent_plastic_strain(h))
            .collect();
        at_points.map(|e| {
            if model.nodal_integration {
                e
            } else {
                project_lumped(rule, tr, &e)
            }
        })
    } else {
        None
    };
    let stability = (stability.len() == rule.len()).then(|| {
        (0..model.n())
            .map(|j| {
                (tr.start[j]..tr.start[j + 1])
                    .map(|k| stability[tr.point[k] as usize])
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    });
    Extras {
        temperature,
        plastic_strain,
        stability,
    }
}

/// Writes one snapshot and adds it to the series.
#[allow(clippy::too_many_arguments)]
fn write_snapshot(
    p: &Problem,
    model: &Model,
    series: &mut PvdSeries,
    time: f64,
    u: &[[f64; 2]],
    v: &[[f64; 2]],
    points: &[PointOutput],
    extra: &Extras,
    cracks: CrackDofs,
) -> Result<(), output::OutputError> {
    let s = snapshot(model, u, v, cracks, points);
    let mut fields = Vec::new();
    for f in &p.output.fields {
        fields.push(match f {
            FieldName::Displacement => Field {
                name: "displacement",
                components: 3,
                data: &s.displacement,
            },
            FieldName::Velocity => Field {
                name: "velocity",
                components: 3,
                data: &s.velocity,
            },
            FieldName::Stress => Field {
                name: "stress",
                components: 9,
                data: &s.stress,
            },
            FieldName::Strain => Field {
                name: "strain",
                components: 9,
                data: &s.strain,
            },
            FieldName::Temperature | FieldName::PlasticStrain | FieldName::Stability => {
                let (name, data) = match f {
                    FieldName::Temperature => ("temperature", &extra.temperature),
                    FieldName::PlasticStrain => ("plastic_strain", &extra.plastic_strain),
                    _ => ("stability", &extra.stability),
                };
                match data {
                    Some(d) => Field {
                        name,
                        components: 1,
                        data: d,
                    },
                    None => continue,
                }
            }
        });
    }
    let path = series.next_path();
    output::write_vtu(
        &path,
        &model.particles,
        &fields,
        None,
        compression(p.output.compression),
    )?;
    // A fracture scene's crack segments: their own dataset, one file per
    // particle snapshot (empty while nothing is cracked), listed in
    // cracks.pvd at the same times, so ParaView opens both series and
    // steps them together.
    if model.cracks.is_some() {
        let crack_path = crack_file(&path);
        let lines = CrackLines::new(model, cracks.q, &s.displacement);
        let cell_fields = lines.fields();
        let vertex_displacement = [Field {
            name: "displacement",
            components: 3,
            data: &lines.displacement,
        }];
        output::write_lines_vtu(
            &crack_path,
            &output::Lines {
                points: &lines.points,
                segments: &lines.segments,
                cell_fields: &cell_fields,
            },
            &vertex_displacement,
            compression(p.output.compression),
        )?;
    }
    series.push(time, &path)?;
    if model.cracks.is_some() {
        write_crack_pvd(series)?;
    }
    Ok(())
}

/// The solver's enriched unknowns at tⁿ (q and q̇ⁿ).
fn crack_dofs(s: &Explicit) -> CrackDofs<'_> {
    CrackDofs {
        q: &s.state.crack_state.q,
        qdot: &s.state.crack_state.v_now,
    }
}

/// `particles_NNNNNN.vtu` → `cracks_NNNNNN.vtu`: a snapshot's crack file.
fn crack_name(particle_file: &str) -> String {
    particle_file.replacen("particles_", "cracks_", 1)
}

/// `DIR/particles_NNNNNN.vtu` → `DIR/cracks_NNNNNN.vtu`.
fn crack_file(particle_file: &Path) -> PathBuf {
    let name = particle_file
        .file_name()
        .map(|n| crack_name(&n.to_string_lossy()))
        .unwrap_or_default();
    particle_file.with_file_name(name)
}

/// cracks.pvd: the crack files of every listed particle snapshot, at the
/// same times (regenerated from the particle series, so a restart that
/// truncates one truncates both).
fn write_crack_pvd(series: &PvdSeries) -> Result<(), output::OutputError> {
    let dir = series
        .pvd_path()
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let entries = series
        .entries()
        .iter()
        .map(|(t, f)| (*t, crack_name(f)))
        .collect();
    let cracks = PvdSeries::from_entries(&dir, "cracks", entries);
    output::atomic_write(&cracks.pvd_path(), cracks.to_xml().as_bytes())
}

/// The crack segments of a snapshot, as VTK line cells of their own
/// dataset (`cracks_NNNNNN.vtu`): every cracked particle J draws its
/// segment X_J ± (h/2) t_J (t_J = (−n₂, n₁), reference configuration),
/// with cell data `crack` (the grown crack's number from 0, −1 for a
/// pre-crack), `crack_mode` (1 or 2) and `crack_opening` |δ| = 2 |q_J| [m],
/// and point data `displacement` (both vertices carry u(X_J) of the
/// particle, so *Warp By Vector* moves the segments with the particles).
struct CrackLines {
    points: Vec<[f64; 2]>,
    segments: Vec<[usize; 2]>,
    displacement: Vec<f64>,
    crack: Vec<f64>,
    mode: Vec<f64>,
    opening: Vec<f64>,
}

impl CrackLines {
    /// `displacement` is the particle field (3 components per particle).
    fn new(model: &Model, q: &[[f64; 2]], displacement: &[f64]) -> Self {
        let none = crate::fracture::CrackSet::default();
        let set = model.cracks.as_ref().unwrap_or(&none);
        let half = 0.5 * model.spacing;
        let mut l = CrackLines {
            points: Vec::with_capacity(2 * set.len()),
            segments: Vec::with_capacity(set.len()),
            displacement: Vec::with_capacity(6 * set.len()),
            crack: Vec::with_capacity(set.len()),
            mode: Vec::with_capacity(set.len()),
            opening: Vec::with_capacity(set.len()),
        };
        for (c, &j) in set.particles.iter().enumerate() {
            // The segment through the nearest point of the crack: the
            // particle itself for its own segment, the path for band
            // enrichment.
            let x = set.anchor[c];
            let n = set.normal[c];
            let t = [-n[1], n[0]];
            let k = l.points.len();
            l.points.push([x[0] - half * t[0], x[1] - half * t[1]]);
            l.points.push([x[0] + half * t[0], x[1] + half * t[1]]);
            l.segments.push([k, k + 1]);
            for _ in 0..2 {
                l.displacement
                    .extend_from_slice(&displacement[3 * j..3 * j + 3]);
            }
            l.crack.push(if set.crack[c] == u32::MAX {
                -1.0
            } else {
                set.crack[c] as f64
            });
            l.mode.push(match set.mode[c] {
                crate::fracture::Mode::I => 1.0,
                crate::fracture::Mode::II => 2.0,
            });
            let qc = q.get(c).copied().unwrap_or([0.0, 0.0]);
            l.opening.push(2.0 * (qc[0] * qc[0] + qc[1] * qc[1]).sqrt());
        }
        l
    }

    fn fields(&self) -> [Field<'_>; 3] {
        [
            Field {
                name: "crack",
                components: 1,
                data: &self.crack,
            },
            Field {
                name: "crack_mode",
                components: 1,
                data: &self.mode,
            },
            Field {
                name: "crack_opening",
                components: 1,
                data: &self.opening,
            },
        ]
    }
}

/// Columns of `cracks.csv`: one row per growth event of each grown crack.
const CRACK_COLUMNS: [&str; 6] = ["time", "crack", "tip_x", "tip_y", "length", "speed"];

/// Writes `cracks.csv` (atomically): for every grown crack, every growth
/// event (time, crack number, tip point, path length, windowed tip speed
/// over the window τ = `fracture.speed_window`, [`crate::fracture::Crack::speed`];
/// `nan` until a whole window has passed since initiation).
fn write_cracks_csv(out: &Path, s: &Explicit) -> Result<(), output::OutputError> {
    let Some(g) = &s.model.growth else {
        return Ok(());
    };
    let mut text = CRACK_COLUMNS.join(",");
    text.push('\n');
    for (k, c) in s.state.grown.iter().enumerate() {
        for h in &c.history {
            text.push_str(&format!(
                "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e}\n",
                h.0,
                k,
                h.2[0],
                h.2[1],
                h.1,
                c.speed(h.0, g.speed_window)
            ));
        }
    }
    output::atomic_write(&out.join("cracks.csv"), text.as_bytes())?;
    if s.state.grown.is_empty() {
        return Ok(());
    }
    // crack_speed.svg/.png: every crack's tip speed against time, with the
    // Rayleigh speed c_R ≈ c_s (0.862 + 1.14 ν)/(1 + ν) (Viktorov's
    // approximation, within 0.5% for 0 ≤ ν ≤ 0.5) as the brittle bound.
    let m = &s.model;
    let (lambda, mu) = m.material.lame();
    let nu = lambda / (2.0 * (lambda + mu));
    let c_r = (mu / m.material.density()).sqrt() * (0.862 + 1.14 * nu) / (1.0 + nu);
    let series: Vec<output::chart::Series> = s
        .state
        .grown
        .iter()
        .enumerate()
        .map(|(k, c)| output::chart::Series {
            label: format!("crack {k}"),
            points: c
                .history
                .iter()
                .map(|h| (h.0 * 1e6, c.speed(h.0, g.speed_window)))
                .filter(|p| p.1.is_finite())
                .collect(),
        })
        .filter(|s: &output::chart::Series| !s.points.is_empty())
        .collect();
    let chart = output::chart::Chart {
        title: "crack tip speed".into(),
        x_label: "time [µs]".into(),
        y_label: "tip speed [m/s]".into(),
        log_x: false,
        log_y: false,
        series,
        lines: vec![output::chart::RefLine {
            label: format!("Rayleigh speed c_R = {c_r:.0} m/s (Viktorov)"),
            value: c_r,
        }],
        x_span: Some((0.0, s.state.time * 1e6)),
        x_names: Vec::new(),
    };
    chart.write(&out.join("crack_speed"))
}

/// Set by the SIGINT/SIGTERM handler (installed by main): the time loop
/// stops at the next step boundary, writes a checkpoint and returns
/// [`RunError::Interrupted`].
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// The driver's own state that a checkpoint must carry besides the solver's.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct DriverState {
    next_out: f64,
    next_checkpoint_time: f64,
    max_balance: f64,
    csv_rows: usize,
    csv_len: u64,
    heat_rows: usize,
    heat_len: u64,
    /// FNV-1a of energies.csv.partial's first `csv_len` bytes (and of
    /// heat.csv.partial's first `heat_len`), for the restart's check.
    csv_hash: u64,
    heat_hash: u64,
    entries: Vec<(f64, String)>,
    /// The quasi-static phase's summary (JSON text: the checkpoint's binary
    /// format has no self-describing values).
    quasi_static: Option<String>,
}

/// A checkpoint's payload: one serde value.
#[derive(serde::Serialize, serde::Deserialize)]
enum Payload {
    /// After a converged load step of the quasi-static phase: Newton's
    /// committed state and the snapshots written so far.
    QuasiStatic {
        newton: Box<crate::solver::newton::NewtonState>,
        entries: Vec<(f64, String)>,
    },
    /// During the explicit phase.
    Explicit(Box<Checkpoint>),
}

/// The explicit phase's checkpoint.
#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    /// The explicit solver's run state.
    state: crate::time::State,
    /// What crack growth changed in the model.
    model: crate::time::ModelState,
    /// The heat stage's state.
    heat: crate::time::heat::HeatState,
    /// The driver's output state.
    driver: DriverState,
}

/// Serialises the run (solver, model changes, heat, driver) into
/// checkpoint `step` of `out`.
fn save_checkpoint(
    out: &Path,
    hash: u64,
    solver: &mut Explicit,
    d: &DriverState,
) -> Result<PathBuf, RunError> {
    // Borrowing twins of `Payload` and `Checkpoint` (same variants and
    // fields in the same order: the same bytes).
    #[derive(serde::Serialize)]
    struct View<'a> {
        state: &'a crate::time::State,
        model: crate::time::ModelState,
        heat: crate::time::heat::HeatState,
        driver: &'a DriverState,
    }
    #[derive(serde::Serialize)]
    #[allow(clippy::large_enum_variant)]
    enum PayloadRef<'a> {
        #[allow(dead_code)]
        QuasiStatic,
        Explicit(View<'a>),
    }
    let heat = solver
        .heat_checkpoint()
        .map_err(|e| RunError::Numerical(e, out.to_path_buf()))?;
    let view = PayloadRef::Explicit(View {
        state: &solver.state,
        model: solver.model_state(),
        heat,
        driver: d,
    });
    let dir = crate::checkpoint::dir(out);
    let payload = crate::checkpoint::encode(&view, &dir).map_err(RunError::Checkpoint)?;
    let name = crate::checkpoint::explicit_name(solver.state.step);
    crate::checkpoint::write(out, &name, hash, &payload).map_err(RunError::Checkpoint)
}

/// The newest checkpoint of `out` that verifies and decodes; older ones
/// are tried when the newest is damaged (the reasons are reported if none
/// is usable).
fn read_checkpoint(out: &Path, hash: u64, verbose: bool) -> Result<(Payload, PathBuf), RunError> {
    let list = crate::checkpoint::list(out);
    if list.is_empty() {
        return Err(RunError::Checkpoint(
            crate::checkpoint::CheckpointError::None {
                dir: out.to_path_buf(),
            },
        ));
    }
    let mut first_error = None;
    for path in list.iter().rev() {
        let attempt = crate::checkpoint::read(path, hash)
            .and_then(|payload| crate::checkpoint::decode::<Payload>(&payload, path));
        match attempt {
            Ok(c) => return Ok((c, path.clone())),
            Err(e) => {
                if verbose {
                    eprintln!("cpm: skipping checkpoint: {e}");
                }
                first_error.get_or_insert(e);
            }
        }
    }
    Err(RunError::Checkpoint(first_error.unwrap_or(
        crate::checkpoint::CheckpointError::None {
            dir: out.to_path_buf(),
        },
    )))
}

/// Removes the files a previous run left in `out` (with `--force`): its
/// snapshots, series, histories, summaries and checkpoints, so that nothing
/// of an older, longer run can be mistaken for part of the new one. Other
/// files are left alone.
fn clear_result(out: &Path) {
    let Ok(rd) = std::fs::read_dir(out) else {
        return;
    };
    for e in rd.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().to_string();
        let ours = ((name.starts_with("particles_") || name.starts_with("cracks_"))
            && name.ends_with(".vtu"))
            || matches!(
                name.as_str(),
                "particles.pvd"
                    | "cracks.pvd"
                    | "energies.csv"
                    | "cracks.csv"
                    | "crack_speed.png"
                    | "crack_speed.svg"
                    | "energies.csv.partial"
                    | "summary.json"
                    | "timing.json"
                    | "newton.csv"
                    | "heat.csv"
                    | "heat.csv.partial"
            );
        if ours {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let _ = std::fs::remove_dir_all(crate::checkpoint::dir(out));
}

/// Runs a problem to its end time, or resumes it from its newest checkpoint
/// (`opts.restart`).
pub fn run(p: &Problem, opts: &RunOptions) -> Result<RunReport, RunError> {
    let prepared = scene::preflight(p).map_err(RunError::Build)?;
    run_prepared(p, prepared, opts)
}

/// [`run`] with the scene's particles already made (and checked) by
/// [`scene::preflight`] or [`scene::check_prepared`]: nothing is written
/// before those checks have passed.
pub fn run_prepared(
    p: &Problem,
    prepared: scene::Prepared,
    opts: &RunOptions,
) -> Result<RunReport, RunError> {
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(&p.output.dir));
    // Held until `run` returns: a second run into the same folder, or a
    // --force into a folder whose run is going, is refused.
    let _lock = open_output(&out, opts)?;
    let hash = crate::checkpoint::problem_hash(p);
    let t0 = Instant::now();
    let (model, info) = scene::build_prepared(p, prepared).map_err(RunError::Build)?;
    if opts.verbose {
        eprintln!(
            "cpm: {} particles, {} integration points, dt = {:.4e} s ({} x critical {:.4e} s), {} steps",
            info.particles, info.integration_points, info.dt, p.time.safety, info.dt_critical, info.steps
        );
    }
    if model.heat.as_ref().is_some_and(|h| h.only) {
        return run_conduction(p, opts, model, info, &out, t0);
    }
    let resume = if opts.restart {
        Some(read_checkpoint(&out, hash, opts.verbose)?)
    } else {
        None
    };
    let mut run = match resume {
        Some((Payload::Explicit(c), path)) => {
            resume_explicit(p, &out, model, &info, *c, &path, opts)?
        }
        Some((Payload::QuasiStatic { newton, entries }, path)) => start(
            p,
            &out,
            hash,
            model,
            &info,
            Some((*newton, entries, path)),
            opts,
        )?,
        None => start(p, &out, hash, model, &info, None, opts)?,
    };
    let setup_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let start_step = run.solver.state.step;
    let failure = time_loop(p, opts, &out, hash, &info, &mut run)?;
    let timing = Timing {
        setup_seconds,
        loop_seconds: t1.elapsed().as_secs_f64(),
        steps: (run.solver.state.step - start_step).max(1),
    };
    finish(p, &out, &info, run, failure, timing)
}

/// The columns of energies.csv.
const COLUMNS: [&str; 6] = [
    "time", "kinetic", "internal", "external", "total", "balance",
];

/// A run in its explicit phase: the solver, the series and histories it
/// writes, and the driver's state.
struct Running {
    solver: Explicit,
    series: PvdSeries,
    csv: CsvSeries,
    heat_csv: Option<CsvSeries>,
    d: DriverState,
}

/// Wall times of a run (for timing.json).
struct Timing {
    setup_seconds: f64,
    loop_seconds: f64,
    /// Steps taken in this process.
    steps: usize,
}

/// Phase 1: the output folder. A restart's folder must be one whose run
/// has not ended; a fresh run refuses an existing result unless `--force`
/// (whose old files are then removed). Returns the folder's lock.
fn open_output(out: &Path, opts: &RunOptions) -> Result<std::fs::File, RunError> {
    if opts.restart {
        check_restart_target(out)?;
    }
    std::fs::create_dir_all(out).map_err(|e| {
        RunError::Output(output::OutputError::io(out, "create the output folder", e))
    })?;
    let lock = lock_output(out)?;
    if !opts.restart && out.join("particles.pvd").exists() && !opts.force {
        return Err(RunError::OutputExists(out.to_path_buf()));
    }
    if !opts.restart {
        clear_result(out);
    }
    Ok(lock)
}

/// Phase 2a: resume the explicit phase from a checkpoint. A preloaded
/// scene restarts in its explicit phase: the solver is set up as after a
/// preload (tractions at full value), then every value comes from the
/// checkpoint; the folder is verified against it first.
fn resume_explicit(
    p: &Problem,
    out: &Path,
    model: Model,
    info: &SceneInfo,
    c: Checkpoint,
    path: &Path,
    opts: &RunOptions,
) -> Result<Running, RunError> {
    let preloaded = p.quasi_static.as_ref().map(|_| (Vec::new(), Vec::new()));
    let mut solver = Explicit::from_state(model, info.dt, p.time.energy_tolerance, preloaded)
        .map_err(|e| RunError::Numerical(e, out.to_path_buf()))?;
    solver.restore(c.state, c.model, c.heat).map_err(|reason| {
        RunError::Checkpoint(crate::checkpoint::CheckpointError::Invalid {
            path: path.to_path_buf(),
            reason,
        })
    })?;
    let d = c.driver;
    verify_folder(out, &d, solver.model.cracks.is_some())?;
    if opts.verbose {
        eprintln!(
            "cpm: resuming from {} (step {}, t = {:.4e} s)",
            path.display(),
            solver.state.step,
            solver.state.time
        );
    }
    let series = PvdSeries::from_entries(out, "particles", d.entries.clone());
    let csv = CsvSeries::resume(
        &out.join("energies.csv"),
        COLUMNS.len(),
        d.csv_rows,
        d.csv_len,
    )?;
    let heat_csv = match &solver.model.heat {
        None => None,
        Some(_) => Some(CsvSeries::resume(
            &out.join("heat.csv"),
            HEAT_COLUMNS.len(),
            d.heat_rows,
            d.heat_len,
        )?),
    };
    Ok(Running {
        solver,
        series,
        csv,
        heat_csv,
        d,
    })
}

/// A quasi-static checkpoint: Newton's committed state, the snapshots
/// written so far, and the file it came from.
type QuasiStaticResume = (
    crate::solver::newton::NewtonState,
    Vec<(f64, String)>,
    PathBuf,
);

/// Phase 2b: start the run: the quasi-static phase if the scene has one
/// (continued from its checkpoint's load step when `resume` holds one,
/// with the snapshots written so far), then the explicit phase at t = 0
/// with its first snapshot and histories.
fn start(
    p: &Problem,
    out: &Path,
    hash: u64,
    model: Model,
    info: &SceneInfo,
    resume: Option<QuasiStaticResume>,
    opts: &RunOptions,
) -> Result<Running, RunError> {
    let (mut series, newton) = match resume {
        Some((newton, entries, path)) => {
            verify_entries(out, &entries, false)?;
            if opts.verbose {
                eprintln!(
                    "cpm: resuming from {} (quasi-static load step {})",
                    path.display(),
                    newton.step
                );
            }
            (
                PvdSeries::from_entries(out, "particles", entries),
                Some((newton, path)),
            )
        }
        None => (PvdSeries::new(out, "particles"), None),
    };
    let checkpoints =
        (p.output.checkpoint_every > 0 || p.output.checkpoint_interval > 0.0).then_some(hash);
    let (model, state, quasi_static) = match &p.quasi_static {
        Some(q) => {
            let (pre, summary) = preload(
                p,
                q,
                model,
                &mut series,
                out,
                opts.verbose,
                checkpoints,
                newton,
            )?;
            (pre.model, Some((pre.u, pre.history)), Some(summary))
        }
        None => (model, None, None),
    };
    let solver = Explicit::from_state(model, info.dt, p.time.energy_tolerance, state)
        .map_err(|e| RunError::Numerical(e, out.to_path_buf()))?;
    let csv = CsvSeries::create(&out.join("energies.csv"), &COLUMNS)?;
    // After a preload, its last load step (λ = 1, t = 0) is the t = 0 snapshot.
    if quasi_static.is_none() {
        snapshot_now(p, &solver, &mut series)?;
    }
    let heat_csv = match &solver.model.heat {
        None => None,
        Some(_) => Some(CsvSeries::create(&out.join("heat.csv"), &HEAT_COLUMNS)?),
    };
    let first = |interval: f64| {
        if interval > 0.0 {
            interval
        } else {
            f64::INFINITY
        }
    };
    let d = DriverState {
        next_out: first(p.output.interval),
        next_checkpoint_time: first(p.output.checkpoint_interval),
        max_balance: 0.0,
        csv_rows: 0,
        csv_len: 0,
        heat_rows: 0,
        heat_len: 0,
        csv_hash: 0,
        heat_hash: 0,
        entries: Vec::new(),
        quasi_static: quasi_static.map(|v| v.to_string()),
    };
    Ok(Running {
        solver,
        series,
        csv,
        heat_csv,
        d,
    })
}

/// The snapshot of the solver's current state at its time.
fn snapshot_now(p: &Problem, solver: &Explicit, series: &mut PvdSeries) -> Result<(), RunError> {
    write_snapshot(
        p,
        &solver.model,
        series,
        solver.state.time,
        &solver.state.u,
        &solver.state.v,
        &solver.state.points.out,
        &extras(
            &solver.model,
            Some(&solver.thermal),
            solver.history(),
            &solver.state.stability,
        ),
        crack_dofs(solver),
    )?;
    Ok(())
}

/// Phase 3: the explicit time loop, with the histories, snapshots,
/// checkpoints and the interrupt. Returns the numerical failure that
/// stopped it, if one did.
fn time_loop(
    p: &Problem,
    opts: &RunOptions,
    out: &Path,
    hash: u64,
    info: &SceneInfo,
    run: &mut Running,
) -> Result<Option<NumericalFailure>, RunError> {
    let Running {
        solver,
        series,
        csv,
        heat_csv,
        d,
    } = run;
    let bar = if opts.progress {
        Some(progress_bar(info.steps))
    } else {
        None
    };
    let log_every = (info.steps / 10).max(1);
    // A static scene (`quasi_static.only`) has no explicit phase.
    let explicit_steps = if p.quasi_static.as_ref().is_some_and(|q| q.only) {
        0
    } else {
        info.steps
    };
    if p.time.adaptive {
        solver.set_adaptive(crate::time::central_difference::AdaptiveStep {
            dt_critical: info.dt_critical,
            safety: p.time.safety,
            end: p.time.end,
        });
    }
    // A fixed step runs its step count; an adaptive one runs to the end time
    // (its last step is cut to land on it).
    let finished = |s: &Explicit| {
        if s.is_adaptive() && explicit_steps > 0 {
            s.state.time >= p.time.end * (1.0 - 1e-12)
        } else {
            s.state.step >= explicit_steps
        }
    };
    while !finished(solver) {
        if let Err(e) = solver.step() {
            return Ok(Some(e));
        }
        record_histories(p, solver, csv, heat_csv, d)?;
        if solver.state.time >= d.next_out - 0.5 * solver.state.dt && !finished(solver) {
            if let Err(e) = solver.sync_heat() {
                return Ok(Some(e));
            }
            snapshot_now(p, solver, series)?;
            d.next_out += p.output.interval;
        }
        let by_steps =
            p.output.checkpoint_every > 0 && solver.state.step % p.output.checkpoint_every == 0;
        let by_time = solver.state.time >= d.next_checkpoint_time - 0.5 * solver.state.dt;
        if by_time {
            d.next_checkpoint_time += p.output.checkpoint_interval;
        }
        let stop = interrupted();
        if (by_steps || by_time || stop) && !finished(solver) {
            let path = checkpoint_now(out, hash, solver, series, csv, heat_csv, d)?;
            if stop {
                if let Some(b) = &bar {
                    b.abandon();
                }
                let resume = if opts.resume_command.is_empty() {
                    format!("cpm run FILE --restart {}", out.display())
                } else {
                    opts.resume_command.clone()
                };
                return Err(RunError::Interrupted {
                    step: solver.state.step,
                    time: solver.state.time,
                    checkpoint: Some(path),
                    out: out.to_path_buf(),
                    resume,
                });
            }
        }
        if let Some(b) = &bar {
            b.set_position(solver.state.step as u64);
            b.set_message(format!("t = {:.3e} s", solver.state.time));
        } else if opts.verbose && solver.state.step % log_every == 0 {
            eprintln!(
                "cpm: step {}/{} t = {:.4e} s",
                solver.state.step, info.steps, solver.state.time
            );
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(None)
}

/// Writes a checkpoint: the histories flushed and their lengths and bytes
/// hashes recorded (a restart verifies the folder against them), the
/// series' entries, then the solver's state.
fn checkpoint_now(
    out: &Path,
    hash: u64,
    solver: &mut Explicit,
    series: &PvdSeries,
    csv: &mut CsvSeries,
    heat_csv: &mut Option<CsvSeries>,
    d: &mut DriverState,
) -> Result<PathBuf, RunError> {
    d.csv_rows = csv.rows();
    d.csv_len = csv.flushed_len()?;
    d.csv_hash = prefix_hash(&out.join("energies.csv.partial"), d.csv_len).unwrap_or(0);
    if let Some(h) = heat_csv.as_mut() {
        d.heat_rows = h.rows();
        d.heat_len = h.flushed_len()?;
        d.heat_hash = prefix_hash(&out.join("heat.csv.partial"), d.heat_len).unwrap_or(0);
    }
    d.entries = series.entries().to_vec();
    save_checkpoint(out, hash, solver, d)
}

/// After a step: the balance monitor's maximum, and the rows of
/// energies.csv and heat.csv every `output.history_every` steps.
fn record_histories(
    p: &Problem,
    solver: &Explicit,
    csv: &mut CsvSeries,
    heat_csv: &mut Option<CsvSeries>,
    d: &mut DriverState,
) -> Result<(), RunError> {
    let e = solver.state.energies;
    let step = solver.state.step;
    if step > 1 && solver.energy_scale() > 0.0 {
        d.max_balance = d.max_balance.max(e.balance() / solver.energy_scale());
    }
    if step.is_multiple_of(p.output.history_every) && step > 1 {
        csv.row(&[
            e.time,
            e.kinetic,
            e.internal,
            e.external,
            e.total(),
            e.balance(),
        ])?;
    }
    if let Some(h) = heat_csv.as_mut() {
        if step.is_multiple_of(p.output.history_every) {
            h.row(&heat_row(solver))?;
        }
    }
    Ok(())
}

/// Phase 4: the end of a run: the heat brought up to the end time, the
/// last snapshot (after a failure: the last good state, and no snapshot
/// after it), the histories closed, cracks.csv and the summary.
fn finish(
    p: &Problem,
    out: &Path,
    info: &SceneInfo,
    run: Running,
    mut failure: Option<NumericalFailure>,
    timing: Timing,
) -> Result<RunReport, RunError> {
    let Running {
        mut solver,
        mut series,
        csv,
        mut heat_csv,
        d,
    } = run;
    if failure.is_none() {
        if let Err(e) = solver.sync_heat() {
            failure = Some(e);
        }
    }
    if let Some(mut h) = heat_csv.take() {
        h.row(&heat_row(&solver))?;
        h.finish()?;
    }
    let report = |solver: &Explicit, snapshots: usize| RunReport {
        scene: info.clone(),
        steps: solver.state.step,
        time: solver.state.time,
        kinetic: solver.state.energies.kinetic,
        internal: solver.state.energies.internal,
        external: solver.state.energies.external,
        max_energy_excess: d.max_balance,
        final_balance: if solver.energy_scale() > 0.0 {
            solver.state.energies.balance() / solver.energy_scale()
        } else {
            0.0
        },
        dt_final: solver.state.dt_control,
        min_stretch: solver.state.min_stretch,
        setup_seconds: timing.setup_seconds,
        loop_seconds: timing.loop_seconds,
        ns_per_particle_step: timing.loop_seconds * 1e9
            / (timing.steps as f64 * info.particles as f64),
        snapshots,
        out: out.to_path_buf(),
        quasi_static: d
            .quasi_static
            .as_ref()
            .and_then(|t| serde_json::from_str(t).ok()),
        heat: heat_summary(solver),
        fracture: fracture_summary(solver),
    };
    match failure {
        None => {
            // The final state (unless it is already the last snapshot: a
            // static scene ends at its last load step).
            if solver.state.step > 0 || series.entries().is_empty() {
                snapshot_now(p, &solver, &mut series)?;
            }
            csv.finish()?;
            write_cracks_csv(out, &solver)?;
            let r = report(&solver, series.entries().len());
            write_summary(out, &r, "completed", None)?;
            Ok(r)
        }
        Some(failure) => {
            last_good_snapshot(p, out, &solver, &mut series)?;
            csv.finish()?;
            write_cracks_csv(out, &solver)?;
            let r = report(&solver, series.entries().len());
            write_summary(out, &r, "failed", Some(&failure.to_string()))?;
            Err(RunError::Numerical(failure, out.to_path_buf()))
        }
    }
}

/// After a numerical failure, the series ends at the last good state: the
/// step before the failure (dt_prev: the step that led to u_prev, which an
/// adaptive control may already have replaced in dt). Snapshots written
/// after it (the monitor flags a state one step after it was written) are
/// unlisted and removed; the last good state is written unless it is
/// already the last entry.
fn last_good_snapshot(
    p: &Problem,
    out: &Path,
    solver: &Explicit,
    series: &mut PvdSeries,
) -> Result<(), RunError> {
    let t_good = solver.state.time
        - if solver.state.step > 0 {
            solver.dt_prev()
        } else {
            0.0
        };
    // Snapshots written after the last good state (the monitor flags
    // a state one step after it was written) are not part of the
    // result: unlisted and removed.
    let late: Vec<String> = series
        .entries()
        .iter()
        .filter(|e| e.0 > t_good * (1.0 + 1e-12))
        .map(|e| e.1.clone())
        .collect();
    if !late.is_empty() {
        series.truncate_after(t_good * (1.0 + 1e-12));
        series.rewrite()?;
        for f in &late {
            let _ = std::fs::remove_file(out.join(f));
            let _ = std::fs::remove_file(out.join(crack_name(f)));
        }
        if solver.model.cracks.is_some() {
            write_crack_pvd(series)?;
        }
    }
    let listed = series
        .entries()
        .last()
        .map(|e| e.0 >= t_good * (1.0 - 1e-12))
        .unwrap_or(false);
    if !listed {
        let u_good = solver.state.u_prev.clone();
        let v_good = solver.state.v_now.clone();
        let ex = extras(
            &solver.model,
            Some(&solver.thermal),
            solver.history(),
            &solver.state.stability,
        );
        write_snapshot(
            p,
            &solver.model,
            series,
            t_good,
            &u_good,
            &v_good,
            &[],
            &ex,
            CrackDofs {
                q: &solver.state.crack_state.q_prev,
                qdot: &solver.state.crack_state.v_now,
            },
        )?;
    }
    Ok(())
}

/// Conduction alone (`heat.only`): ARKODE advances C Ṫ = −K T + b from
/// one output time to the next; no momentum, no time-step limit other than
/// ARKODE's accuracy. Writes the temperature series, `heat.csv` (time, heat
/// content, extreme temperatures, ARKODE's steps) and the summary.
fn run_conduction(
    p: &Problem,
    opts: &RunOptions,
    model: Model,
    info: SceneInfo,
    out: &Path,
    t0: Instant,
) -> Result<RunReport, RunError> {
    let numerical = |time: f64, cause| {
        RunError::Numerical(
            NumericalFailure {
                step: 0,
                time,
                cause,
            },
            out.to_path_buf(),
        )
    };
    let mut thermal = crate::time::central_difference::initial_thermal(&model, 0.0)
        .map_err(|c| numerical(0.0, c))?;
    let mut series = PvdSeries::new(out, "particles");
    let zero = vec![[0.0; 2]; model.n()];
    let columns = [
        "time",
        "heat_content",
        "min_temperature",
        "max_temperature",
        "arkode_steps",
    ];
    let mut csv = CsvSeries::create(&out.join("heat.csv"), &columns)?;
    let snapshot_at = |thermal: &Thermal, series: &mut PvdSeries, csv: &mut CsvSeries, t: f64| {
        let ex = extras(&model, Some(thermal), &[], &[]);
        write_snapshot(
            p,
            &model,
            series,
            t,
            &zero,
            &zero,
            &[],
            &ex,
            CrackDofs::default(),
        )?;
        let temps = ex.temperature.unwrap_or_default();
        let (lo, hi) = temps
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        csv.row(&[
            t,
            thermal.heat_content(&model.rule),
            lo,
            hi,
            thermal.stats().map_or(0.0, |s| s.steps as f64),
        ])?;
        Ok::<(), RunError>(())
    };
    snapshot_at(&thermal, &mut series, &mut csv, 0.0)?;
    let setup_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let end = p.time.end;
    let interval = if p.output.interval > 0.0 {
        p.output.interval
    } else {
        end
    };
    let mut k = 1usize;
    let mut time = 0.0;
    let mut failure = None;
    while time < end * (1.0 - 1e-12) {
        let next = (k as f64 * interval).min(end);
        if let Err(e) = thermal.sync(&model.rule, &model.transpose, next) {
            failure = Some(e);
            break;
        }
        time = next;
        k += 1;
        snapshot_at(&thermal, &mut series, &mut csv, time)?;
        if opts.verbose {
            eprintln!("cpm: conduction t = {time:.4e} s");
        }
        if interrupted() {
            break;
        }
    }
    csv.finish()?;
    let stats = thermal.stats();
    let loop_seconds = t1.elapsed().as_secs_f64();
    let r = RunReport {
        scene: info.clone(),
        steps: stats.map_or(0, |s| s.steps as usize),
        time,
        kinetic: 0.0,
        internal: 0.0,
        external: 0.0,
        max_energy_excess: 0.0,
        final_balance: 0.0,
        dt_final: 0.0,
        min_stretch: 1.0,
        setup_seconds,
        loop_seconds,
        ns_per_particle_step: 0.0,
        snapshots: series.entries().len(),
        out: out.to_path_buf(),
        quasi_static: None,
        fracture: None,
        heat: Some(serde_json::json!({
            "mode": "diffusive",
            "conduction_only": true,
            "heat_content": thermal.heat_content(&model.rule),
            "max_temperature": thermal
                .particle_temperatures(&model.nodal, &model.rule, &model.transpose, model.nodal_integration)
                .map(|t| t.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))),
            "arkode": stats,
        })),
    };
    match failure {
        None => {
            write_summary(out, &r, "completed", None)?;
            Ok(r)
        }
        Some(e) => {
            let failure = NumericalFailure {
                step: stats.map_or(0, |s| s.steps as usize),
                time: e.time,
                cause: crate::time::FailureCause::Heat(e),
            };
            write_summary(out, &r, "failed", Some(&failure.to_string()))?;
            Err(RunError::Numerical(failure, out.to_path_buf()))
        }
    }
}

/// Runs the quasi-static phase of a problem: Newton from λ = 0 to 1 with
/// the problem's `[quasi_static]` parameters, calling `on_step` after each
/// converged load step. Returns the model, the converged displacement
/// coefficients and committed history (what the explicit phase starts
/// from), and Newton's counters.
pub fn quasi_static_phase(
    q: &crate::problem::schema::QuasiStatic,
    model: Model,
    on_step: impl FnMut(&crate::solver::newton::Newton<Model>),
) -> Result<Preloaded, crate::solver::newton::NewtonError> {
    let newton = quasi_static_solver(q, model)?;
    complete_quasi_static(newton, 1, on_step)
}

/// The Newton solver of a problem's quasi-static phase, set up at λ = 0
/// with the problem's `[quasi_static]` parameters (a restart then puts a
/// checkpoint's committed state into it).
pub fn quasi_static_solver(
    q: &crate::problem::schema::QuasiStatic,
    model: Model,
) -> Result<crate::solver::newton::Newton<Model>, crate::solver::newton::NewtonError> {
    use crate::solver::newton::{external_force, Newton, NewtonParams};
    let params = NewtonParams {
        load_steps: q.load_steps,
        rtol: q.tolerance,
        max_iterations: q.max_iterations,
        max_cutbacks: q.max_cutbacks,
        ..NewtonParams::default()
    };
    let f_ext = external_force(&model);
    Newton::new(model, f_ext, params)
}

/// Solves the nominal load steps `first..=load_steps` (1 from the start;
/// the step after a checkpoint's on a restart), calling `on_step` after
/// each, and hands back what the explicit phase starts from.
pub fn complete_quasi_static(
    mut newton: crate::solver::newton::Newton<Model>,
    first: usize,
    on_step: impl FnMut(&crate::solver::newton::Newton<Model>),
) -> Result<Preloaded, crate::solver::newton::NewtonError> {
    let result = newton.solve_from(first, on_step);
    let stats = newton.stats.clone();
    result?;
    let u = newton.u.clone();
    let history = newton.history().to_vec();
    Ok(Preloaded {
        model: newton.model,
        u,
        history,
        stats,
    })
}

/// The state at the end of a quasi-static phase.
#[derive(Debug)]
pub struct Preloaded {
    /// The model (handed back by the Newton solver).
    pub model: Model,
    /// Converged displacement coefficients.
    pub u: Vec<[f64; 2]>,
    /// Committed history at the integration points.
    pub history: Vec<f64>,
    /// Newton's counters.
    pub stats: crate::solver::newton::NewtonStats,
}

/// The preload phase of a run: [`quasi_static_phase`] with a snapshot per
/// converged load step at the pseudo-time t = (λ − 1) · time.end (so the
/// `.pvd` series runs through both phases in order) and Newton's
/// per-iteration record in `newton.csv`.
#[allow(clippy::too_many_arguments)]
fn preload(
    p: &Problem,
    q: &crate::problem::schema::QuasiStatic,
    model: Model,
    series: &mut PvdSeries,
    out: &Path,
    verbose: bool,
    checkpoints: Option<u64>,
    resume: Option<(crate::solver::newton::NewtonState, PathBuf)>,
) -> Result<(Preloaded, serde_json::Value), RunError> {
    let zero = vec![[0.0; 2]; model.n()];
    let mut write_error = None;
    let newton_failed = |e| RunError::Newton(e, out.to_path_buf());
    let mut newton = quasi_static_solver(q, model).map_err(newton_failed)?;
    let first = match resume {
        Some((st, path)) => {
            let first = st.step + 1;
            newton.restore(st).map_err(|reason| {
                RunError::Checkpoint(crate::checkpoint::CheckpointError::Invalid { path, reason })
            })?;
            first
        }
        None => 1,
    };
    let result = complete_quasi_static(newton, first, |n| {
        if write_error.is_some() {
            return;
        }
        let t = (n.load - 1.0) * p.time.end;
        let ex = extras(&n.model, None, n.history(), &[]);
        if let Err(e) = write_snapshot(
            p,
            &n.model,
            series,
            t,
            &n.u,
            &zero,
            &n.points,
            &ex,
            CrackDofs::default(),
        ) {
            write_error = Some(RunError::Output(e));
            return;
        }
        // A checkpoint after every converged load step (when the run
        // writes checkpoints at all).
        if let Some(hash) = checkpoints {
            let step = n.stats.steps.last().map_or(0, |s| s.step);
            let c = Payload::QuasiStatic {
                newton: Box::new(n.state(step)),
                entries: series.entries().to_vec(),
            };
            let written =
                crate::checkpoint::encode(&c, &crate::checkpoint::dir(out)).and_then(|payload| {
                    crate::checkpoint::write(
                        out,
                        &crate::checkpoint::quasi_static_name(step),
                        hash,
                        &payload,
                    )
                });
            if let Err(e) = written {
                write_error = Some(RunError::Checkpoint(e));
                return;
            }
        }
        if verbose {
            let last = n.stats.steps.last();
            eprintln!(
                "cpm: quasi-static load {:.3}: {} iterations",
                n.load,
                last.map(|s| s.iterations).unwrap_or(0)
            );
        }
    });
    if let Some(e) = write_error {
        return Err(e);
    }
    let pre = result.map_err(newton_failed)?;
    let stats = &pre.stats;
    output::atomic_write(&out.join("newton.csv"), stats.to_csv().as_bytes())?;
    // The result of the phase, for regression and studies: the largest
    // displacement magnitude |u(X_J)| = |Σ_I N_I(X_J) u_I| over the
    // particles at λ = 1.
    let max_displacement = (0..pre.model.n())
        .map(|j| {
            let u = pre.model.nodal.interpolate(j, &pre.u);
            u[0].hypot(u[1])
        })
        .fold(0.0, f64::max);
    let summary = serde_json::json!({
        "load_steps": stats.steps.len(),
        "iterations": stats.steps.iter().map(|s| s.iterations).collect::<Vec<_>>(),
        "cutbacks": stats.steps.iter().map(|s| s.cutbacks).sum::<usize>(),
        "numeric_factorisations": stats.numeric_factorisations,
        "final_load": stats.steps.last().map_or(0.0, |s| s.load),
        "max_displacement": max_displacement,
    });
    Ok((pre, summary))
}

fn write_summary(
    out: &Path,
    r: &RunReport,
    status: &str,
    error: Option<&str>,
) -> Result<(), output::OutputError> {
    let mut v = serde_json::to_value(r).unwrap_or(serde_json::Value::Null);
    let mut timing = serde_json::Map::new();
    if let serde_json::Value::Object(m) = &mut v {
        // Wall times go to timing.json: summary.json is then a deterministic
        // function of the input (restarted and uninterrupted runs agree bit for bit).
        for key in [
            "setup_seconds",
            "loop_seconds",
            "ns_per_particle_step",
            "out",
        ] {
            if let Some(x) = m.remove(key) {
                timing.insert(key.into(), x);
            }
        }
        timing.insert(
            "peak_rss_bytes".into(),
            crate::study::peak_rss_bytes().into(),
        );
        m.insert("status".into(), status.into());
        if let Some(e) = error {
            m.insert("error".into(), e.into());
        }
    }
    output::write_json_summary(&out.join("timing.json"), &serde_json::Value::Object(timing))?;
    output::write_json_summary(&out.join("summary.json"), &v)
}

fn progress_bar(steps: usize) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(steps as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} step {pos}/{len} {msg} elapsed {elapsed_precise} ETA {eta_precise}",
    ) {
        b.set_style(style);
    }
    b
}
