//! The `cpm` command line: parses arguments, calls the library, and turns
//! errors into messages and exit codes (2 bad input, 3 numerical failure,
//! 4 output). Nothing else lives here.
#![deny(unsafe_code)]

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// cpm: meshfree (EFG) dynamic fracture — run, check and inspect scenes.
#[derive(Parser)]
#[command(name = "cpm", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a problem file to its end time.
    Run {
        /// Problem file (.toml).
        file: PathBuf,
        /// Output folder (overrides output.dir).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing result in the output folder.
        #[arg(long)]
        force: bool,
        /// Resume the run whose output folder is DIR from its newest complete checkpoint.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "force"])]
        restart: Option<PathBuf>,
        /// No log lines.
        #[arg(long, short)]
        quiet: bool,
        /// Override a problem key: `--set time.safety=0.5`, `--set boundary[0].velocity=[20.0, 0.0]`,
        /// `--set heat.mode=adiabatic` (checked like the file; repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run a grid of a problem with keys varied: a study file (`[study]`,
    /// docs/tradeoffs.md) or a problem with `--vary`; writes study.csv,
    /// error.svg/.png and cost.svg/.png.
    Study {
        /// Study file (.toml with a [study] table) or problem file with --vary.
        file: PathBuf,
        /// With a problem file: `key.path=v1,v2,...` (repeatable; the grid is the product).
        #[arg(long, value_name = "KEY=V1,V2,...")]
        vary: Vec<String>,
        /// With a problem file: dotted path of the compared number in summary.json.
        #[arg(long, default_value = "final_balance")]
        quantity: String,
        /// With a problem file: a reference value, or "last" (the last run).
        #[arg(long, default_value = "last")]
        reference: String,
        /// With a problem file: output folder.
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
        /// Runs at once (default: the study file's, else 1).
        #[arg(long)]
        jobs: Option<usize>,
        /// No log lines.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a problem file without running it.
    Check {
        /// Problem file (.toml).
        file: PathBuf,
        /// Override a problem key (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Build the scene and report particles, neighbours, stable step, steps, memory and what it computes.
    Info {
        /// Problem file (.toml).
        file: PathBuf,
        /// Override a problem key (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Drive one material point along a strain path (uniaxial stress, simple shear) and write a CSV.
    Material {
        /// Material-point file (.toml): [material], [path], [output].
        file: PathBuf,
        /// CSV file (overrides output.file).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Build the scene and write its mass, quasi-static tangent, heat
    /// capacity and conductivity in Matrix Market format (.mtx), with the
    /// particle positions and a matrices.json saying what was written.
    Matrices {
        /// Problem file (.toml).
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Override a problem key (as for `run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Measure the explicit step cost (ns per particle per step).
    Bench {
        /// Particle counts to measure (approximate).
        #[arg(long, value_delimiter = ',', default_value = "10000,100000")]
        particles: Vec<usize>,
        /// Thread counts.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Steps per measurement.
        #[arg(long, default_value_t = 50)]
        steps: usize,
        /// Mass matrices to measure.
        #[arg(long, value_enum, value_delimiter = ',',
              default_values_t = [cpm::bench::BenchMass::Lumped, cpm::bench::BenchMass::Consistent])]
        mass: Vec<cpm::bench::BenchMass>,
        /// Integration schemes to measure.
        #[arg(long, value_enum, value_delimiter = ',',
              default_values_t = [cpm::bench::BenchIntegration::Gauss, cpm::bench::BenchIntegration::Nodal])]
        integration: Vec<cpm::bench::BenchIntegration>,
        /// Material of the plate: neo_hookean (elastic) or johnson_cook
        /// (timed while at least half of the points yield).
        #[arg(long, value_enum, default_value_t = cpm::bench::BenchMaterial::NeoHookean)]
        material: cpm::bench::BenchMaterial,
    },
}

/// `cpm run FILE [--set K=V]... --restart DIR`, each argument quoted for a
/// POSIX shell where it needs it (the overrides are part of the problem
/// hash, so a resume must repeat them).
fn resume_command(file: &std::path::Path, set: &[String], dir: &std::path::Path) -> String {
    fn quote(a: &str) -> String {
        let plain = !a.is_empty()
            && a.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
        if plain {
            a.to_string()
        } else {
            format!("'{}'", a.replace('\'', "'\\''"))
        }
    }
    let mut parts = vec![
        "cpm".to_string(),
        "run".to_string(),
        quote(&file.to_string_lossy()),
    ];
    for s in set {
        parts.push("--set".into());
        parts.push(quote(s));
    }
    parts.push("--restart".into());
    parts.push(quote(&dir.to_string_lossy()));
    parts.join(" ")
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The whole command runs inside the thread pool (RAYON_NUM_THREADS
    // threads, default one per core): the parallel loops of every step are
    // then split from a worker, which takes its share itself, instead of
    // being injected from the main thread and waited for (a futex wake-up
    // and a sleep per loop, 8% of a one-thread run of the Kalthoff plate).
    let result = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| dispatch(cli.command)),
        Err(_) => dispatch(cli.command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cpm: error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

fn dispatch(cmd: Command) -> Result<(), cpm::Error> {
    match cmd {
        Command::Study {
            file,
            vary,
            quantity,
            reference,
            out,
            jobs,
            quiet,
        } => {
            let (study, problem) = if vary.is_empty() {
                cpm::study::load(&file)?
            } else {
                cpm::study::from_command_line(&file, &vary, quantity, &reference, &out)?
            };
            let exe = std::env::current_exe().map_err(|e| cpm::study::StudyError::Input {
                file: "cpm".into(),
                message: format!("cannot find the cpm executable: {e}"),
            })?;
            let rows = cpm::study::run(&study, &problem, &exe, jobs, !quiet)?;
            print!("{}", cpm::study::table(&study, &rows));
            if !quiet {
                eprintln!(
                    "cpm study: results in {}/study.csv, error.svg/.png, cost.svg/.png",
                    study.out
                );
            }
            Ok(())
        }
        Command::Check { file, set } => {
            let (p, prepared) = cpm::scene::check_prepared(&file, &set)?;
            for w in &prepared.warnings {
                eprintln!("warning: {}: {w}", file.display());
            }
            println!(
                "{}: ok ({})",
                file.display(),
                if p.meta.title.is_empty() {
                    "untitled"
                } else {
                    &p.meta.title
                }
            );
            Ok(())
        }
        Command::Info { file, json, set } => {
            let (p, prepared) = cpm::scene::check_prepared(&file, &set)?;
            for w in &prepared.warnings {
                eprintln!("warning: {}: {w}", file.display());
            }
            let (_, info) = cpm::scene::build_prepared(&p, prepared)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&info).unwrap_or_default()
                );
            } else {
                print!("{}", cpm::bench::format_info(&info, p.time.end));
            }
            Ok(())
        }
        Command::Run {
            file,
            out,
            force,
            quiet,
            restart,
            set,
        } => {
            // SIGINT / SIGTERM stop the run at the next step boundary with a checkpoint.
            // A second one aborts at once (e.g. during a long quasi-static
            // phase, which is not checkpointed).
            let _ = ctrlc::set_handler(|| {
                use std::sync::atomic::Ordering;
                if cpm::run::INTERRUPTED.swap(true, Ordering::Relaxed) {
                    eprintln!("cpm: interrupted twice: aborting without a checkpoint");
                    std::process::exit(130);
                }
                eprintln!("cpm: stopping at the next explicit step with a checkpoint (again to abort now)");
            });
            let (p, prepared) = cpm::scene::check_prepared(&file, &set)?;
            if !quiet {
                for w in &prepared.warnings {
                    eprintln!("warning: {}: {w}", file.display());
                }
            }
            let dir = restart
                .clone()
                .or_else(|| out.clone())
                .unwrap_or_else(|| PathBuf::from(&p.output.dir));
            let resume_command = resume_command(&file, &set, &dir);
            let opts = cpm::run::RunOptions {
                restart: restart.is_some(),
                resume_command,
                out: restart.or(out),
                force,
                progress: !quiet && std::io::stderr().is_terminal(),
                verbose: !quiet,
            };
            let r = cpm::run::run_prepared(&p, prepared, &opts)?;
            if !quiet {
                eprintln!(
                    "cpm: done: {} steps to t = {:.4e} s in {:.2} s ({:.1} ns per particle-step), energy balance: max excess {:.2e}, final {:+.2e} of the input; results in {}",
                    r.steps,
                    r.time,
                    r.loop_seconds,
                    r.ns_per_particle_step,
                    r.max_energy_excess,
                    r.final_balance,
                    r.out.display()
                );
                if let Some(h) = &r.heat {
                    eprintln!(
                        "cpm: heat ({}): heat content {:.6e} J/m{}; ARKODE {}",
                        h["mode"].as_str().unwrap_or("?"),
                        h["heat_content"].as_f64().unwrap_or(f64::NAN),
                        h["beta_plastic_work"]
                            .as_f64()
                            .map(|w| format!(", β·plastic work {w:.6e} J/m"))
                            .unwrap_or_default(),
                        if h["arkode"].is_null() {
                            "not used".to_string()
                        } else {
                            h["arkode"].to_string()
                        }
                    );
                }
            }
            Ok(())
        }
        Command::Matrices { file, out, set } => {
            let (p, prepared) = cpm::scene::check_prepared(&file, &set)?;
            for w in &prepared.warnings {
                eprintln!("warning: {}: {w}", file.display());
            }
            let report = cpm::matrices::write(&p, prepared, &out)?;
            for w in &report.written {
                println!(
                    "{}: {} x {}, {} entries: {}",
                    w.file.display(),
                    w.rows,
                    w.cols,
                    w.nnz,
                    w.what
                );
            }
            for s in &report.skipped {
                println!("{}: skipped: {}", s.name, s.reason);
            }
            println!(
                "{}: {} particles; {}; particle positions in {}",
                file.display(),
                report.particles,
                report.dofs,
                report.particles_file.display()
            );
            Ok(())
        }
        Command::Material { file, out } => {
            let mp = cpm::material_point::load(&file)?;
            let (path, rows) = cpm::material_point::run_to_csv(&mp, out)?;
            println!(
                "{}: {rows} rows written to {}",
                file.display(),
                path.display()
            );
            Ok(())
        }
        Command::Bench {
            particles,
            threads,
            steps,
            mass,
            integration,
            material,
        } => {
            let masses: Vec<_> = mass.into_iter().map(Into::into).collect();
            let schemes: Vec<_> = integration.into_iter().map(Into::into).collect();
            cpm::bench::explicit_step(&particles, &threads, steps, &schemes, &masses, material)?;
            Ok(())
        }
    }
}
