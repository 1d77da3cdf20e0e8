//! Reliability of runs: kill and restart gives the same bits, SIGINT stops
//! cleanly with a checkpoint, damaged checkpoints are refused, thread count
//! does not change results, and an impossible memory demand is refused
//! before anything is allocated.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cpm-rel-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Kalthoff elastic scene with checkpoints every 25 steps (≈ 500 steps in all).
fn kalthoff_file(dir: &Path) -> PathBuf {
    elastic(dir, 25)
}

/// The elastic Kalthoff scene (1 mm, about 500 steps, a second or two)
/// with checkpoints every `every` steps (0: none).
fn elastic(dir: &Path, every: usize) -> PathBuf {
    let text = std::fs::read_to_string(root().join("problems/kalthoff_winkler_elastic.toml"))
        .unwrap()
        .replace(
            "compression = \"lz4\"",
            &format!("compression = \"lz4\"\ncheckpoint_every = {every}"),
        );
    let f = dir.join("kw.toml");
    std::fs::write(&f, text).unwrap();
    f
}

fn cpm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cpm"))
}

/// Waits until `ready()` or the child ends (false then).
fn wait_until(child: &mut std::process::Child, ready: impl Fn() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(120) {
        if ready() {
            return true;
        }
        if let Ok(Some(_)) = child.try_wait() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

/// Starts `cpm run FILE --out OUT -q ARGS` and waits for its first checkpoint.
fn start_until_checkpoint(
    file: &Path,
    out: &Path,
    stderr: Stdio,
    args: &[&str],
) -> std::process::Child {
    let mut child = cpm()
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .args(args)
        .stderr(stderr)
        .spawn()
        .unwrap();
    assert!(
        wait_until(&mut child, || !cpm::checkpoint::list(out).is_empty()),
        "no checkpoint appeared before the run ended"
    );
    child
}

/// Resumes the run of `out` (verbose: it says where it resumes from).
fn restart(file: &Path, out: &Path) -> std::process::Output {
    cpm()
        .args([
            "run",
            file.to_str().unwrap(),
            "--restart",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap()
}

/// Every file of a result folder except timing.json and the checkpoints.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .filter(|(n, _)| n != "timing.json")
        .collect();
    v.sort();
    v
}

fn assert_same(a: &Path, b: &Path) {
    assert_same_in(a, b, "");
}

/// [`assert_same`], with `ctx` (e.g. the kill seed) in every message.
fn assert_same_in(a: &Path, b: &Path, ctx: &str) {
    let (oa, ob) = (outputs(a), outputs(b));
    let names = |o: &[(String, Vec<u8>)]| o.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&oa), names(&ob), "{ctx}");
    for ((n, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(x == y, "{ctx}: {n} differs");
    }
}

/// `cpm run FILE (--out OUT | --restart OUT) -q ARGS`.
fn run_into(file: &Path, out: &Path, restart: bool, args: &[&str]) -> Command {
    let mut c = cpm();
    c.args(["run", file.to_str().unwrap()])
        .args(if restart {
            ["--restart", out.to_str().unwrap()]
        } else {
            ["--out", out.to_str().unwrap()]
        })
        .arg("-q")
        .args(args)
        .stderr(Stdio::piped());
    c
}

/// The step of the newest explicit-phase checkpoint of `out` (0: none, or
/// a quasi-static one).
fn newest_explicit_step(out: &Path) -> usize {
    cpm::checkpoint::list(out)
        .last()
        .and_then(|p| {
            p.file_stem()?
                .to_str()?
                .strip_prefix("ckpt_")?
                .parse::<usize>()
                .ok()
        })
        .unwrap_or(0)
}

/// Runs `file` uninterrupted into DIR/a, and again into DIR/b killed with
/// SIGKILL after its first checkpoint (the output named `marker` must not
/// exist yet: the killed run must not look complete), resumes DIR/b with
/// `--restart`, and asserts that every output file is bit-identical.
fn kill_restart_matches(dir: &Path, file: &Path, marker: &str) {
    let (a, b) = (dir.join("a"), dir.join("b"));
    let st = cpm()
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            a.to_str().unwrap(),
            "-q",
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let mut child = start_until_checkpoint(file, &b, Stdio::null(), &[]);
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
    assert!(
        !b.join(marker).exists(),
        "the killed run must not look complete"
    );
    let o = restart(file, &b);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("resuming from"), "{err}");
    assert_same(&a, &b);
    assert!(a.join(marker).exists());
}

/// The seed of the kill steps: `CPM_KILL_SEED` when set (to repeat a
/// failure), else drawn from the clock; printed with every failure.
fn kill_seed() -> u64 {
    std::env::var("CPM_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        })
}

/// Three kill steps in [lo, hi), sorted, from `seed` (SplitMix64).
fn kill_steps(seed: u64, lo: usize, hi: usize) -> Vec<usize> {
    let mut x = seed;
    let mut next = || {
        x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = x;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut v: Vec<usize> = (0..3)
        .map(|_| lo + (next() % (hi - lo) as u64) as usize)
        .collect();
    v.sort_unstable();
    v
}

/// Runs `file ARGS` uninterrupted into DIR/a; then into DIR/b, killed with
/// SIGKILL as soon as a checkpoint of step ≥ k exists, for each of three
/// kill steps k drawn from a seed in [1, `last`) (`last`: the step of the
/// run's last periodic checkpoint), each time resumed with `--restart`;
/// asserts that every output file of DIR/b is bit-identical to DIR/a's.
fn three_kills_match(dir: &Path, file: &Path, args: &[&str], last: usize) {
    let seed = kill_seed();
    let steps = kill_steps(seed, 1, last);
    let ctx = format!("kill steps {steps:?} (CPM_KILL_SEED={seed})");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let o = run_into(file, &a, false, args).output().unwrap();
    assert!(
        o.status.success(),
        "{ctx}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    for (i, &k) in steps.iter().enumerate() {
        let mut child = run_into(file, &b, i > 0, args)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        assert!(
            wait_until(&mut child, || newest_explicit_step(&b) >= k),
            "{ctx}: the run ended before a checkpoint of step {k}"
        );
        child.kill().unwrap(); // SIGKILL
        let _ = child.wait();
        assert!(
            !b.join("summary.json").exists(),
            "{ctx}: the killed run must not look complete"
        );
    }
    let o = run_into(file, &b, true, args).output().unwrap();
    assert!(
        o.status.success(),
        "{ctx}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_same_in(&a, &b, &ctx);
}

/// Conduction (ARKODE): a checkpoint closes the coupling interval and
/// restarts the integrator from what it saves, in the run that writes it
/// as in the run that resumes (checkpoint_every = 37 is not a multiple of
/// the 10 coupling steps: the interval is cut there). 807 steps.
#[test]
fn diffusive_heat_restarts_bit_identically_after_three_kills() {
    let dir = scratch("kill3-diff");
    let file = edited_problem(&dir, "shear_layer_diffusive.toml", &[], "layer.toml");
    let args = [
        "--set",
        "particles.spacing=20e-6",
        "--set",
        "time.end=3e-6",
        "--set",
        "output.checkpoint_every=37",
    ];
    three_kills_match(&dir, &file, &args, 777);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The preload scene killed once in the quasi-static phase (after a
/// seeded load step: its checkpoint is Newton's committed state) and once
/// in the explicit phase, resumed each time: every output, newton.csv
/// included, is bit-identical to the uninterrupted run.
#[test]
fn preload_then_impact_restarts_bit_identically_killed_in_both_phases() {
    let dir = scratch("kill-preload");
    let file = edited_problem(&dir, "preload_then_impact.toml", &[], "pre.toml");
    let seed = kill_seed();
    let k = kill_steps(seed, 2, 16);
    let (qs_step, explicit_step) = (k[0], 1 + k[2] * 5);
    let ctx = format!("load step {qs_step}, explicit step {explicit_step} (CPM_KILL_SEED={seed})");
    let args = [
        "--set",
        "quasi_static.load_steps=20",
        "--set",
        "output.checkpoint_every=25",
    ];
    let (a, b) = (dir.join("a"), dir.join("b"));
    let run = |out: &Path, restart: bool| {
        let mut c = run_into(&file, out, restart, &args);
        c.stderr(Stdio::null());
        c
    };
    assert!(run(&a, false).status().unwrap().success(), "{ctx}");
    let names = |out: &Path| -> Vec<String> {
        cpm::checkpoint::list(out)
            .iter()
            .filter_map(|p| Some(p.file_name()?.to_str()?.to_string()))
            .collect()
    };
    // In the quasi-static phase.
    let mut child = run(&b, false).spawn().unwrap();
    let qs = cpm::checkpoint::quasi_static_name(qs_step);
    assert!(wait_until(&mut child, || names(&b).contains(&qs)), "{ctx}");
    child.kill().unwrap();
    let _ = child.wait();
    assert!(
        names(&b).last().is_some_and(|n| n.contains("-qs")),
        "{ctx}: killed in the quasi-static phase: {:?}",
        names(&b)
    );
    // In the explicit phase.
    let mut child = run(&b, true).spawn().unwrap();
    assert!(
        wait_until(&mut child, || newest_explicit_step(&b) >= explicit_step),
        "{ctx}"
    );
    child.kill().unwrap();
    let _ = child.wait();
    assert!(!b.join("summary.json").exists(), "{ctx}");
    assert!(run(&b, true).status().unwrap().success(), "{ctx}");
    assert!(a.join("newton.csv").is_file(), "{ctx}");
    assert_same_in(&a, &b, &ctx);
    let _ = std::fs::remove_dir_all(&dir);
}

/// [`three_kills_match`] on a shipped scene at 2 mm with a checkpoint
/// every 30 steps and `extra` values (`--set` each), in scratch folder
/// `tag`.
fn three_kills_at_2mm(tag: &str, scene: &str, extra: &[&str], last: usize) {
    let dir = scratch(tag);
    let file = root().join(scene);
    let mut args = vec![
        "--set",
        "particles.spacing=2e-3",
        "--set",
        "output.checkpoint_every=30",
    ];
    for e in extra {
        args.push("--set");
        args.push(e);
    }
    three_kills_match(&dir, &file, &args, last);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 16: the growth scene (band enrichment, traction-free), killed
/// three times and resumed, is bit-identical (2 mm: 239 steps).
#[test]
fn kalthoff_growth_restarts_bit_identically_after_three_kills() {
    three_kills_at_2mm("kill3-kw", "problems/kalthoff_winkler.toml", &[], 210);
}

/// The particle representation with cut rows (`growth.cut`): the rebuilt
/// and dropped shape rows are part of the checkpoint (its ModelState).
#[test]
fn kalthoff_particle_cracks_with_cut_rows_restart_bit_identically() {
    three_kills_at_2mm(
        "kill3-kwp",
        "problems/kalthoff_winkler.toml",
        &["fracture.enrichment=\"particle\""],
        210,
    );
}

/// The variationally consistent correction with crack growth in the
/// particle representation (whose cuts rebuild shape rows): the particles
/// whose functions a rebuild changed lose their correction in the run,
/// and the resumed run finds the same particles by comparing the
/// checkpoint's tables with the scene's as built.
#[test]
fn kalthoff_growth_with_the_corrected_rule_restarts_bit_identically() {
    three_kills_at_2mm(
        "kill3-kwv",
        "problems/kalthoff_winkler.toml",
        &[
            "discretization.correction=\"variational\"",
            "fracture.enrichment=\"particle\"",
        ],
        210,
    );
}

/// The explicit impactor's state (position, velocity, contact force) is
/// part of the checkpoint.
#[test]
fn kalthoff_impactor_restarts_bit_identically_after_three_kills() {
    three_kills_at_2mm(
        "kill3-imp",
        "problems/kalthoff_winkler_impactor.toml",
        &[],
        210,
    );
}

/// The elastic projectile: the bar's chain (node displacements and
/// velocities) is part of the checkpoint.
#[test]
fn kalthoff_elastic_projectile_restarts_bit_identically_after_three_kills() {
    three_kills_at_2mm(
        "kill3-proj",
        "problems/kalthoff_winkler_full_projectile.toml",
        &[],
        210,
    );
}

/// The high-speed scene: Johnson–Cook, adiabatic heat, the stability map
/// and a shear band grown by loss of stability, with cohesion.
#[test]
fn kalthoff_high_speed_band_restarts_bit_identically_after_three_kills() {
    three_kills_at_2mm(
        "kill3-high",
        "problems/kalthoff_winkler_high.toml",
        &[],
        210,
    );
}

/// The Zhou–Ravichandran–Rosakis plate (2 mm: 280 steps).
#[test]
fn zhou_band_restarts_bit_identically_after_three_kills() {
    three_kills_at_2mm("kill3-zhou", "problems/zhou_single_notch.toml", &[], 270);
}

#[test]
fn sigkill_then_restart_is_bit_identical() {
    let dir = scratch("kill");
    let file = kalthoff_file(&dir);
    kill_restart_matches(&dir, &file, "energies.csv");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_writes_a_checkpoint_and_says_how_to_resume() {
    let dir = scratch("int");
    let file = kalthoff_file(&dir);
    let out = dir.join("out");
    let child = start_until_checkpoint(&file, &out, Stdio::piped(), &[]);
    let before = cpm::checkpoint::list(&out);
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted at step") && err.contains("--restart"),
        "{err}"
    );
    // A checkpoint newer than the last periodic one, and a valid .pvd.
    let after = cpm::checkpoint::list(&out);
    assert!(after.last() > before.last(), "{before:?} {after:?}");
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert!(
        pvd.trim_end().ends_with("</VTKFile>") && pvd.contains("<DataSet"),
        "{pvd}"
    );
    for f in pvd.split("file=\"").skip(1) {
        let name = f.split('"').next().unwrap();
        assert!(out.join(name).exists(), "{name} listed but missing");
    }
    // Resumes to completion.
    let o = restart(&file, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("energies.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn damaged_checkpoints_are_refused() {
    let dir = scratch("bad");
    let file = kalthoff_file(&dir);
    let out = dir.join("out");
    let mut child = start_until_checkpoint(&file, &out, Stdio::null(), &[]);
    child.kill().unwrap();
    let _ = child.wait();
    let list = cpm::checkpoint::list(&out);
    // Keep one checkpoint, damage it two ways.
    for extra in &list[..list.len() - 1] {
        std::fs::remove_file(extra).unwrap();
    }
    let ck = list.last().unwrap().clone();
    let good = std::fs::read(&ck).unwrap();
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    for (bytes, expect) in [
        (flipped, "checksum mismatch"),
        (good[..good.len() - 100].to_vec(), "truncated"),
        (
            b"not a checkpoint at all, just text".to_vec(),
            "not a cpm checkpoint",
        ),
    ] {
        std::fs::write(&ck, &bytes).unwrap();
        let o = cpm()
            .args([
                "run",
                file.to_str().unwrap(),
                "--restart",
                out.to_str().unwrap(),
                "-q",
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(expect) && err.contains("ckpt_"),
            "expected `{expect}` in {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_and_two_threads_write_identical_files() {
    let dir = scratch("threads");
    let text = std::fs::read_to_string(root().join("problems/kalthoff_winkler_elastic.toml"))
        .unwrap()
        .replace("end = 90.0e-6", "end = 20.0e-6");
    let file = dir.join("kw.toml");
    std::fs::write(&file, text).unwrap();
    for (t, name) in [("1", "one"), ("2", "two")] {
        let st = cpm()
            .env("RAYON_NUM_THREADS", t)
            .args([
                "run",
                file.to_str().unwrap(),
                "--out",
                dir.join(name).to_str().unwrap(),
                "-q",
            ])
            .status()
            .unwrap();
        assert!(st.success());
    }
    assert_same(&dir.join("one"), &dir.join("two"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn impossible_memory_demand_is_refused_before_allocation() {
    let dir = scratch("mem");
    let text = std::fs::read_to_string(root().join("problems/kalthoff_winkler_elastic.toml"))
        .unwrap()
        .replace("spacing = 1.0e-3", "spacing = 1.0e-6");
    let file = dir.join("huge.toml");
    std::fs::write(&file, text).unwrap();
    let t0 = Instant::now();
    let o = cpm()
        .args(["info", file.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("GiB") && err.contains("available"), "{err}");
    // Refused from the estimate alone: no particle was generated (10^10 of them would take minutes).
    assert!(t0.elapsed() < Duration::from_secs(20));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A shipped problem with text edits (each must match), written to
/// `dir/name` beside a copy of the material library.
fn edited_problem(dir: &Path, problem: &str, edits: &[(&str, &str)], name: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("problems").join(problem)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{problem}: no `{from}`");
        text = text.replace(from, to);
    }
    std::fs::copy(
        root().join("problems/materials.toml"),
        dir.join("materials.toml"),
    )
    .unwrap();
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    file
}

/// An adiabatic Johnson–Cook run (the shear layer, coarsened) killed after
/// a checkpoint and resumed gives every output bit-identical to the
/// uninterrupted run: the temperatures at the integration points, the
/// plastic work and heat.csv are part of the checkpoint (since format 2).
#[test]
fn adiabatic_heat_run_restarts_bit_identically() {
    let dir = scratch("heat");
    let file = edited_problem(
        &dir,
        "shear_layer_adiabatic.toml",
        &[
            ("spacing = 10.0e-6         # m", "spacing = 20.0e-6"),
            ("end = 8.0e-6              # s", "end = 3.0e-6"),
            (
                "compression = \"lz4\"",
                "compression = \"lz4\"\ncheckpoint_every = 300",
            ),
        ],
        "layer.toml",
    );
    kill_restart_matches(&dir, &file, "heat.csv");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An adaptive-step run (`time.adaptive`: the 1e6 /s Johnson–Cook block,
/// whose step falls to a tenth) killed after a checkpoint and resumed gives
/// every output bit-identical: the checkpoint carries the current step, and
/// the control only ever lowers it from there.
#[test]
fn adaptive_step_run_restarts_bit_identically() {
    let dir = scratch("adaptive");
    let file = edited_problem(
        &dir,
        "jc_block_pull.toml",
        &[
            (
                "velocity = [20.0, 0.0]    # m/s: 1e5 /s",
                "velocity = [200.0, 0.0]",
            ),
            ("safety = 0.8", "safety = 0.8\nadaptive = true"),
            (
                "compression = \"lz4\"",
                "compression = \"lz4\"\ncheckpoint_every = 200",
            ),
        ],
        "block.toml",
    );
    kill_restart_matches(&dir, &file, "energies.csv");
    let _ = std::fs::remove_dir_all(&dir);
}

// The output folder as a user meets it when things go wrong (issue 16's
// list): an interrupt on a scene that cannot restart, restarts into a
// folder that does not match the checkpoint, two runs into one folder, a
// checkpoint that cannot be written, restarts of finished folders and of
// files, the last snapshot after a numerical failure, and the resume hint.
// Each asserts the exit code and the message.

fn run(args: &[&str]) -> (Option<i32>, String) {
    let o = cpm().args(args).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

/// `cpm run FILE --restart PATH -q`: exit code and stderr.
fn restart_quiet(file: &Path, path: &Path) -> (Option<i32>, String) {
    run(&[
        "run",
        file.to_str().unwrap(),
        "--restart",
        path.to_str().unwrap(),
        "-q",
    ])
}

fn sigint(child: &std::process::Child) {
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

fn killed_after_checkpoint(file: &Path, out: &Path) {
    let mut child = start_until_checkpoint(file, out, Stdio::null(), &[]);
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
}

/// Failure 1: SIGINT on a growth run stopped with a checkpoint and a
/// resume hint that `--restart` then refused. Now: exit 130 with a
/// checkpoint, and the printed resume command completes the run with
/// every output bit-identical to an uninterrupted one.
#[test]
fn sigint_on_a_growth_run_resumes_bit_identically() {
    let dir = scratch("growth-int");
    let (a, out) = (dir.join("a"), dir.join("out"));
    let file = root().join("problems/kalthoff_winkler.toml");
    let coarse = ["--set", "particles.spacing=2e-3"];
    let run_a = |out: &Path| {
        let mut c = cpm();
        c.args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .args(coarse);
        c
    };
    assert!(run_a(&a).status().unwrap().success());
    let mut child = run_a(&out).stderr(Stdio::piped()).spawn().unwrap();
    assert!(wait_until(&mut child, || {
        std::fs::read_to_string(out.join("particles.pvd"))
            .is_ok_and(|t| t.matches("<DataSet").count() >= 4)
    }));
    sigint(&child);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("resume with"), "{err}");
    assert!(!cpm::checkpoint::list(&out).is_empty(), "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_cpm"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--restart",
            out.to_str().unwrap(),
        ])
        .args(coarse)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_same(&a, &out);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 2a: a restart with energies.csv.partial truncated completed
/// with NUL bytes in energies.csv. Now: exit 2, the file named.
#[test]
fn restart_refuses_a_truncated_history() {
    let dir = scratch("trunc");
    let file = elastic(&dir, 25);
    let out = dir.join("out");
    killed_after_checkpoint(&file, &out);
    let partial = out.join("energies.csv.partial");
    let len = std::fs::metadata(&partial).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&partial)
        .unwrap()
        .set_len(len / 3)
        .unwrap();
    let (code, err) = restart_quiet(&file, &out);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("cannot restart")
            && err.contains("energies.csv.partial")
            && err.contains("truncated"),
        "{err}"
    );
    assert!(!out.join("energies.csv").exists(), "nothing looks complete");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 2b: a checkpoint of the same problem copied from another run
/// folder completed with .pvd entries whose files do not exist. Now: exit
/// 2, what is missing named.
#[test]
fn restart_refuses_a_checkpoint_from_another_folder() {
    let dir = scratch("copied");
    let file = elastic(&dir, 25);
    let (a, b) = (dir.join("a"), dir.join("b"));
    killed_after_checkpoint(&file, &a);
    // b: the checkpoints of a, and a shorter history of its own.
    std::fs::create_dir_all(b.join("checkpoints")).unwrap();
    for ck in cpm::checkpoint::list(&a) {
        std::fs::copy(&ck, b.join("checkpoints").join(ck.file_name().unwrap())).unwrap();
    }
    std::fs::write(
        b.join("energies.csv.partial"),
        "time,kinetic,internal,external,total,balance\n",
    )
    .unwrap();
    let (code, err) = restart_quiet(&file, &b);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("cannot restart") && err.contains("energies.csv.partial"),
        "{err}"
    );
    // The same history bytes but no snapshots: the listed .vtu is named.
    std::fs::copy(
        a.join("energies.csv.partial"),
        b.join("energies.csv.partial"),
    )
    .unwrap();
    let (code, err) = restart_quiet(&file, &b);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("particles_000000.vtu") && err.contains("missing"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 3: two runs into one folder mixed their files; --force into a
/// running folder deleted its files. Now the second is refused (exit 2,
/// the lock named) and the first completes untouched.
#[test]
fn a_running_folder_is_locked() {
    let dir = scratch("lock");
    let file = elastic(&dir, 0);
    let out = dir.join("out");
    let mut first = cpm()
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(wait_until(&mut first, || out
        .join("particles.pvd")
        .exists()));
    for extra in [&[][..], &["--force"][..]] {
        let mut args = vec![
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ];
        args.extend_from_slice(extra);
        let (code, err) = run(&args);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(
            err.contains("another cpm run is writing to this output folder")
                && err.contains(".cpm.lock"),
            "{extra:?}: {err}"
        );
    }
    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"completed\""));
    // Every listed snapshot exists (nothing was deleted under the run).
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    for f in pvd.split("file=\"").skip(1) {
        let name = f.split('"').next().unwrap();
        assert!(out.join(name).exists(), "{name} listed but missing");
    }
    // Once it has ended the folder is free again (--force works).
    let (code, err) = run(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--force",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 4a: a checkpoint that cannot be written exited 2 ("not a
/// usable checkpoint"). It is an output failure: exit 4, named. (Where
/// the checkpoint folder should be there is a file: the write fails as on
/// a full disk, through the same error path.)
#[test]
fn a_checkpoint_that_cannot_be_written_is_an_output_failure() {
    let dir = scratch("ckwrite");
    let file = elastic(&dir, 25);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoints"), "in the way").unwrap();
    let (code, err) = run(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, Some(4), "{err}");
    assert!(
        err.contains("writing the checkpoint failed") && err.contains("checkpoints"),
        "{err}"
    );
    assert!(!err.contains("not a usable checkpoint"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 4b: --restart on a completed folder or on a regular file exited
/// 4. Now exit 2 with what is wrong.
#[test]
fn restart_of_a_finished_folder_or_a_file_is_refused() {
    let dir = scratch("done");
    let file = elastic(&dir, 100);
    let out = dir.join("out");
    let (code, err) = run(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (code, err) = restart_quiet(&file, &out);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("already ended") && err.contains("completed"),
        "{err}"
    );
    let (code, err) = restart_quiet(&file, &file);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is a file, not an output folder"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 6: after a numerical failure the last .pvd entry was the state
/// the monitor flagged. Now it is the last good state (the step before
/// the failure), and no unlisted snapshot is left.
#[test]
fn after_a_blow_up_the_last_snapshot_is_the_last_good_state() {
    let dir = scratch("blowup");
    let out = dir.join("out");
    let file = root().join("problems/kalthoff_winkler_elastic.toml");
    let (code, err) = run(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--set",
        "time.safety=1.5",
        "--set",
        "output.interval=1e-7",
    ]);
    assert_eq!(code, Some(3), "{err}");
    // "numerical failure at step N (t = T s)"
    let t_fail: f64 = err
        .split("(t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no failure time in {err}"));
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    let entries: Vec<(f64, String)> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| {
            let t = s.split('"').next().unwrap().parse().unwrap();
            let f = s
                .split("file=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .to_string();
            (t, f)
        })
        .collect();
    let last = entries.last().unwrap().0;
    // The pvd prints 10 significant digits: 1e-9 relative.
    assert!(
        last < t_fail * (1.0 - 1e-9),
        "last snapshot at {last:e}, failure at {t_fail:e}"
    );
    let listed: Vec<&str> = entries.iter().map(|e| e.1.as_str()).collect();
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if name.starts_with("particles_") {
            assert!(
                listed.contains(&name.as_str()),
                "{name} written but not listed"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Failure 7: the resume hint left out the `--set` overrides, which are
/// part of the problem hash, so following it was refused as "a different
/// problem file". Now the hint is the whole command, and it works.
#[test]
fn the_resume_hint_repeats_the_overrides_and_works() {
    let dir = scratch("hint");
    let file = elastic(&dir, 25);
    let out = dir.join("out");
    let child = start_until_checkpoint(
        &file,
        &out,
        Stdio::piped(),
        &["--set", "time.safety=0.7", "--set", "meta.title=\"a b\""],
    );
    sigint(&child);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let hint = err
        .split("resume with: ")
        .nth(1)
        .unwrap_or_else(|| panic!("no hint in {err}"))
        .lines()
        .next()
        .unwrap();
    assert!(
        hint.contains("--set time.safety=0.7") && hint.contains("--restart"),
        "{hint}"
    );
    // Run the hint through a shell, as a user would paste it.
    let exe = env!("CARGO_BIN_EXE_cpm");
    let cmd = hint.replacen("cpm ", &format!("{exe} "), 1);
    let o = Command::new("sh").args(["-c", &cmd]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{cmd}: {err}");
    assert!(out.join("energies.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
