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
    let text = std::fs::read_to_string(root().join("problems/kalthoff_winkler_elastic.toml"))
        .unwrap()
        .replace(
            "compression = \"lz4\"",
            "compression = \"lz4\"\ncheckpoint_every = 25",
        );
    let f = dir.join("kw.toml");
    std::fs::write(&f, text).unwrap();
    f
}

fn cpm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cpm"))
}

fn wait_for_checkpoint(out: &Path, child: &mut std::process::Child) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(120) {
        if !cpm::checkpoint::list(out).is_empty() {
            return true;
        }
        if let Ok(Some(_)) = child.try_wait() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

/// Starts `cpm run FILE --out OUT -q` and waits for its first checkpoint.
fn start_until_checkpoint(file: &Path, out: &Path, stderr: Stdio) -> std::process::Child {
    let mut child = cpm()
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ])
        .stderr(stderr)
        .spawn()
        .unwrap();
    assert!(
        wait_for_checkpoint(out, &mut child),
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
    let (oa, ob) = (outputs(a), outputs(b));
    let names = |o: &[(String, Vec<u8>)]| o.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&oa), names(&ob));
    for ((n, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(x == y, "{n} differs");
    }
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
    let mut child = start_until_checkpoint(file, &b, Stdio::null());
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
    let child = start_until_checkpoint(&file, &out, Stdio::piped());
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
    let mut child = start_until_checkpoint(&file, &out, Stdio::null());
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
