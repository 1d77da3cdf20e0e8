//! `cpm bench` and `cpm info` formatting: measured costs, never asserted in tests.

use std::time::Instant;

use crate::problem::schema::{self as ps};
use crate::scene::SceneInfo;
use crate::time::Explicit;

/// Human-readable `cpm info`.
pub fn format_info(i: &SceneInfo, end: f64) -> String {
    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(s, "title:                 {}", i.title);
    let _ = writeln!(
        s,
        "particles:             {} ({} on the boundary)",
        i.particles, i.boundary_particles
    );
    let _ = writeln!(s, "integration points:    {}", i.integration_points);
    let _ = writeln!(s, "neighbours/particle:   {:.1}", i.neighbours_per_particle);
    let _ = writeln!(s, "neighbours/point:      {:.1}", i.neighbours_per_point);
    let _ = writeln!(s, "area:                  {:.6e} m^2", i.area);
    let _ = writeln!(
        s,
        "wave speeds:           c_d = {:.1} m/s, c_s = {:.1} m/s",
        i.wave_speeds.0, i.wave_speeds.1
    );
    let _ = writeln!(
        s,
        "stable step:           {:.4e} s (power iteration, {} iterations, last change {:.1e})",
        i.dt_critical, i.power_iterations, i.power_change
    );
    let _ = writeln!(s, "time step:             {:.4e} s", i.dt);
    let _ = writeln!(s, "steps:                 {} to t = {:.4e} s", i.steps, end);
    let _ = writeln!(
        s,
        "memory:                {:.1} MiB held (estimate before allocation {:.1} MiB)",
        i.memory_bytes as f64 / 1048576.0,
        i.memory_estimate as f64 / 1048576.0
    );
    let _ = writeln!(
        s,
        "constraint rows:       {} ({} redundant dropped)",
        i.constraint_rows, i.redundant_rows
    );
    let _ = writeln!(s, "computes:");
    for c in &i.computes {
        let _ = writeln!(s, "  - {c}");
    }
    s
}

/// A mass matrix `cpm bench --mass` measures (the command line's names of
/// [`ps::MassKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchMass {
    /// Row-sum lumped (diagonal).
    Lumped,
    /// Consistent, solved by its sparse Cholesky factor.
    Consistent,
}

impl From<BenchMass> for ps::MassKind {
    fn from(m: BenchMass) -> Self {
        match m {
            BenchMass::Lumped => ps::MassKind::Lumped,
            BenchMass::Consistent => ps::MassKind::Consistent,
        }
    }
}

/// An integration scheme `cpm bench --integration` measures (the command
/// line's names of [`ps::Integration`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchIntegration {
    /// Gauss points on background cells.
    Gauss,
    /// Stabilised conforming nodal integration (the particles).
    Nodal,
}

impl From<BenchIntegration> for ps::Integration {
    fn from(i: BenchIntegration) -> Self {
        match i {
            BenchIntegration::Gauss => ps::Integration::Gauss,
            BenchIntegration::Nodal => ps::Integration::Nodal,
        }
    }
}

/// The material of the `cpm bench` plate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchMaterial {
    /// Neo-Hookean (elastic), the plate fixed on the left with an initial
    /// velocity of (1, 0.5) m/s.
    #[value(name = "neo_hookean", alias = "neo-hookean")]
    NeoHookean,
    /// Johnson–Cook (the `jc_illustrative` constants of
    /// problems/materials.toml, heat off), the plate stretched at
    /// ε̇ = 1000 /s: both x edges pulled apart at ±50 m/s and the initial
    /// velocity the matching linear profile v_x = ε̇(x − 0.05) (in 50
    /// strips), so every point strains plastically once the elastic strain
    /// is used up; the timing starts when at least half of the points are
    /// yielding (see [`explicit_step`]).
    #[value(name = "johnson_cook", alias = "johnson-cook")]
    JohnsonCook,
}

impl BenchMaterial {
    fn label(self) -> &'static str {
        match self {
            BenchMaterial::NeoHookean => "neo_hookean",
            BenchMaterial::JohnsonCook => "johnson_cook",
        }
    }
}

/// Most warm-up steps of the Johnson–Cook bench before the timing starts.
pub const JC_MAX_WARMUP: usize = 5000;

/// Pull speed of the Johnson–Cook bench plate's x edges [m/s].
const JC_PULL: f64 = 50.0;
/// Strips of the Johnson–Cook bench plate's linear initial velocity.
const JC_STRIPS: usize = 50;

/// A square plate of side 0.1 m with the given spacing, for timing the
/// explicit step: neo-Hookean fixed on the left with an initial velocity,
/// or Johnson–Cook in uniform plastic stretching ([`BenchMaterial`]).
pub fn bench_problem(
    spacing: f64,
    integration: ps::Integration,
    mass: ps::MassKind,
    material: BenchMaterial,
) -> ps::Problem {
    let loading = match material {
        BenchMaterial::NeoHookean => r#"
[material]
model = "neo_hookean"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "fixed"
segment = [[0.0, 0.0], [0.0, 0.1]]
[[initial_velocity]]
velocity = [1.0, 0.5]
"#
        .to_string(),
        BenchMaterial::JohnsonCook => {
            let mut t = format!(
                r#"
[material]
model = "johnson_cook"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
a = 1.5e9
b = 0.5e9
n = 0.3
c = 0.015
m = 1.0
reference_rate = 1.0
room_temperature = 293.0
melting_temperature = 1800.0
source = "illustrative constants (jc_illustrative), not fitted to any steel"
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.0], [0.0, 0.1]]
velocity = [{m:e}, 0.0]
components = "x"
[[boundary]]
kind = "velocity"
segment = [[0.1, 0.0], [0.1, 0.1]]
velocity = [{p:e}, 0.0]
components = "x"
"#,
                m = -JC_PULL,
                p = JC_PULL
            );
            // v_x = ε̇ (x − 0.05), ε̇ = 2 v/0.1, piecewise constant at the
            // strip centres (strips overlap by nothing: [x0, x1) boxes,
            // the last one closed by its margin).
            use std::fmt::Write;
            let w = 0.1 / JC_STRIPS as f64;
            for i in 0..JC_STRIPS {
                let (x0, x1) = (i as f64 * w, (i + 1) as f64 * w);
                let xc = 0.5 * (x0 + x1);
                let v = 2.0 * JC_PULL / 0.1 * (xc - 0.05);
                let (lo, hi) = (
                    if i == 0 { -1.0 } else { x0 },
                    if i + 1 == JC_STRIPS { 1.0 } else { x1 - 1e-12 },
                );
                let _ = write!(
                    t,
                    "[[initial_velocity]]\nregion = [[{lo:e}, -1.0], [{hi:e}, 1.0]]\nvelocity = [{v:e}, 0.0]\n"
                );
            }
            t
        }
    };
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.1, 0.1] }}
[particles]
spacing = {spacing:e}
arrangement = "regular"
[discretization]
integration = "{}"
mass = "{}"
{loading}
[time]
end = 1.0
"#,
        match integration {
            ps::Integration::Gauss => "gauss",
            ps::Integration::Nodal => "nodal",
        },
        match mass {
            ps::MassKind::Lumped => "lumped",
            ps::MassKind::Consistent => "consistent",
        }
    );
    crate::problem::parse(&text, "bench").expect("the bench problem is valid")
}

/// Fraction of the integration points whose ε̄ᵖ grew from `before` to
/// `after` (committed histories of `hl` values per point; NaN without a
/// plastic history).
fn plastic_fraction(model: &crate::model::Model, before: &[f64], after: &[f64]) -> f64 {
    let hl = model.material.history_len();
    if hl == 0 || before.len() != after.len() {
        return f64::NAN;
    }
    let (mut yielding, mut points) = (0usize, 0usize);
    for (b, a) in before.chunks_exact(hl).zip(after.chunks_exact(hl)) {
        points += 1;
        let (eb, ea) = (
            model.material.equivalent_plastic_strain(b),
            model.material.equivalent_plastic_strain(a),
        );
        if let (Some(eb), Some(ea)) = (eb, ea) {
            if ea > eb {
                yielding += 1;
            }
        }
    }
    yielding as f64 / points.max(1) as f64
}

/// Measured memory bandwidth of the machine, STREAM style, on arrays of
/// 2²⁴ doubles (128 MiB each, far beyond any cache).
#[derive(Debug, Clone, Copy)]
pub struct Bandwidth {
    /// Threads used.
    pub threads: usize,
    /// Read-only kernel s += a_i, 8 B per element [bytes/s].
    pub read: f64,
    /// Copy a_i = b_i [bytes/s], counted as 24 B per element: the 8 B read,
    /// and the 8 B written twice (a written cache line is first read:
    /// write-allocate).
    pub copy: f64,
    /// Triad a_i = b_i + s c_i [bytes/s], 32 B per element by the same count.
    pub triad: f64,
}

/// Measures [`Bandwidth`] with `threads` threads (best of five passes of
/// each kernel; the arrays are touched once before timing).
pub fn memory_bandwidth(threads: usize) -> Bandwidth {
    use rayon::prelude::*;
    const N: usize = 1 << 24;
    const CH: usize = 1 << 16;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut a = vec![1.0_f64; N];
        let b = vec![2.0_f64; N];
        let c = vec![0.5_f64; N];
        let best = |f: &mut dyn FnMut()| {
            (0..5)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut sink = 0.0;
        let t_read = best(&mut || {
            sink += a
                .par_chunks(CH)
                .map(|x| {
                    // Eight independent sums, so the adds do not wait on
                    // each other and the loop runs at memory speed.
                    let mut acc = [0.0; 8];
                    for w in x.chunks_exact(8) {
                        for (a, v) in acc.iter_mut().zip(w) {
                            *a += v;
                        }
                    }
                    acc.iter().sum::<f64>()
                })
                .collect::<Vec<_>>()
                .iter()
                .sum::<f64>();
        });
        let t_copy = best(&mut || {
            a.par_chunks_mut(CH)
                .zip(b.par_chunks(CH))
                .for_each(|(x, y)| x.copy_from_slice(y));
        });
        let t_triad = best(&mut || {
            a.par_chunks_mut(CH)
                .zip(b.par_chunks(CH).zip(c.par_chunks(CH)))
                .for_each(|(x, (y, z))| {
                    for k in 0..x.len() {
                        x[k] = y[k] + 3.0 * z[k];
                    }
                });
        });
        std::hint::black_box((sink, &a));
        let n = N as f64;
        Bandwidth {
            threads,
            read: 8.0 * n / t_read,
            copy: 24.0 * n / t_copy,
            triad: 32.0 * n / t_triad,
        }
    })
}

/// The memory traffic of one explicit step [bytes], counted as the
/// arrays the step streams: reads once, writes twice (write-allocate, as in
/// [`Bandwidth`]). Gauss or nodal rule, lumped mass, no heat, no cracks:
///
/// - the deformation gradients read the shape table (u32 index + ∇N per
///   entry) and u, and write F and the point output per point (plus the
///   history, read and written);
/// - the gather reads the transpose (u32 point + w∇N per entry) and P of
///   every point, and writes f_int;
/// - the three particle passes of the step (over a, v, vⁿ, f_ext, f_int,
///   their previous values, m, u, u_prev) count 152 + 168 + 96 bytes per
///   particle by that convention.
///
/// Random access to u and to the point outputs is assumed to hit the cache
/// (each is reused by ~12 neighbours), so this is a lower bound.
pub fn step_traffic(model: &crate::model::Model) -> f64 {
    let points = model.rule.len() as f64;
    let entries = model.rule.shapes.index.len() as f64;
    let tr = model.transpose.point.len() as f64;
    let n = model.n() as f64;
    let hl = model.material.history_len() as f64;
    let out = std::mem::size_of::<crate::material::PointOutput>() as f64;
    let gradients = entries * 20.0 + n * 16.0 + points * (2.0 * (out + 32.0) + 3.0 * hl * 8.0);
    let gather = tr * 20.0 + points * 32.0 + n * 2.0 * 16.0;
    // pass 1: reads v, f_ext, f_int, m (56 B), writes a, v, vⁿ (48 B);
    // balance pass: reads vⁿ, v, u, u_prev, f_int, f_int_prev, f_ext,
    // f_ext_prev, m (136 B), writes vⁿ (16 B); update: reads u, v (32 B),
    // writes u, u_prev (32 B).
    let passes = n * ((56.0 + 2.0 * 48.0) + (136.0 + 2.0 * 16.0) + (32.0 + 2.0 * 32.0));
    gradients + gather + passes
}

/// Times the explicit step at the given particle counts and thread counts,
/// for the given integration schemes and mass matrices, and prints a
/// Markdown table: the best of three runs of `steps` steps after three
/// warm-up steps (the minimum is the least disturbed by the machine).
///
/// Johnson–Cook: the warm-up runs on (one thread) until at least half of
/// the integration points yield within a step (at most
/// [`JC_MAX_WARMUP`] steps), and the table reports the fraction of
/// points that yielded over the last timed step ("yielding").
pub fn explicit_step(
    particles: &[usize],
    threads: &[usize],
    steps: usize,
    schemes: &[ps::Integration],
    masses: &[ps::MassKind],
    material: BenchMaterial,
) -> Result<(), crate::run::RunError> {
    println!("Memory bandwidth (STREAM-style, 128 MiB arrays, best of 5; writes counted twice):\n");
    println!("| threads | read [GB/s] | copy [GB/s] | triad [GB/s] |");
    println!("|---|---|---|---|");
    let bandwidth: Vec<Bandwidth> = threads.iter().map(|&t| memory_bandwidth(t)).collect();
    for b in &bandwidth {
        println!(
            "| {} | {:.1} | {:.1} | {:.1} |",
            b.threads,
            b.read / 1e9,
            b.copy / 1e9,
            b.triad / 1e9
        );
    }
    println!();
    println!("| material | particles | integration | mass | threads | points | neighbours/point | set-up [s] | bytes/particle | warm-up steps | yielding | ns per particle-step | ns per point-step | traffic [B/particle-step] | bandwidth bound [ns/particle-step] | of the bound |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &n in particles {
        let spacing = 0.1 / (n as f64).sqrt();
        for &integration in schemes {
            for &mass in masses {
                let p = bench_problem(spacing, integration, mass, material);
                let t0 = Instant::now();
                let (model, info) =
                    crate::scene::build(&p, true).map_err(crate::run::RunError::Build)?;
                let setup = t0.elapsed().as_secs_f64();
                let mut solver = Explicit::new(model, info.dt, 1e9)
                    .map_err(|e| crate::run::RunError::Numerical(e, "bench".into()))?;
                let traffic = step_traffic(&solver.model) / info.particles as f64;
                // Johnson–Cook: step until half of the points yield.
                let mut warmup = 0;
                if material == BenchMaterial::JohnsonCook {
                    let mut before = solver.history().to_vec();
                    while warmup < JC_MAX_WARMUP {
                        solver
                            .step()
                            .map_err(|e| crate::run::RunError::Numerical(e, "bench".into()))?;
                        warmup += 1;
                        let after = solver.history();
                        if plastic_fraction(&solver.model, &before, after) >= 0.5 {
                            break;
                        }
                        before.clear();
                        before.extend_from_slice(after);
                    }
                }
                for (&t, bw) in threads.iter().zip(&bandwidth) {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(t)
                        .build()
                        .expect("thread pool");
                    let mut last = Vec::new();
                    let secs = pool.install(|| {
                        for _ in 0..3 {
                            let _ = solver.step();
                        }
                        (0..3)
                            .map(|_| {
                                let t0 = Instant::now();
                                for k in 0..steps {
                                    if k + 1 == steps {
                                        last.clear();
                                        last.extend_from_slice(solver.history());
                                    }
                                    let _ = solver.step();
                                }
                                t0.elapsed().as_secs_f64()
                            })
                            .fold(f64::INFINITY, f64::min)
                    });
                    let yielding = plastic_fraction(&solver.model, &last, solver.history());
                    let per = secs * 1e9 / (steps as f64 * info.particles as f64);
                    let per_pt = secs * 1e9 / (steps as f64 * info.integration_points as f64);
                    // The bound: the traffic at the copy kernel's rate
                    // (counted for a lumped mass only; NaN, printed as
                    // such, for the consistent mass's solves).
                    let bound = if matches!(mass, ps::MassKind::Lumped) {
                        traffic / bw.copy * 1e9
                    } else {
                        f64::NAN
                    };
                    println!(
                        "| {} | {} | {:?} | {:?} | {} | {} | {:.1} | {:.2} | {:.0} | {} | {:.2} | {:.1} | {:.1} | {:.0} | {:.1} | {:.2} |",
                        material.label(),
                        info.particles,
                        integration,
                        mass,
                        t,
                        info.integration_points,
                        info.neighbours_per_point,
                        setup,
                        info.memory_bytes as f64 / info.particles as f64,
                        warmup,
                        yielding,
                        per,
                        per_pt,
                        traffic,
                        bound,
                        bound / per
                    );
                }
            }
        }
    }
    Ok(())
}
