//! The import ladder (issue 18): every `crate::` path in src/ points down.
//!
//! A module of the crate may name only modules on a lower rung of
//! [`LADDER`] (or itself). Comments are not imports (a doc link to a
//! higher module is allowed); everything else that names `crate::x` is,
//! `use` lines and inline paths alike. The test fails with the file, the
//! line and the two rungs when a module imports upwards, and when a new
//! top-level module is not on the ladder.

use std::path::{Path, PathBuf};

/// The rungs, top first: the drivers, the scene (problem → model), the
/// problem format, the time integrator, the discrete model, the
/// quasi-static solver (which sees the model only through its
/// `QuasiStaticSystem` trait), the weak-form terms, then fracture, materials,
/// discretisation, geometry, and the helpers at the bottom.
const LADDER: &[&[&str]] = &[
    &["main", "lib", "error", "bench"],
    &["run", "matrices", "material_point", "verification"],
    &["study", "checkpoint"],
    &["scene"],
    &["problem"],
    &["time"],
    &["model"],
    &["solver"],
    &["physics"],
    &["fracture"],
    &["material", "discretization"],
    &["geometry"],
    &["linalg", "output", "analytical"],
];

fn rung(module: &str) -> Option<usize> {
    // `crate::Error` is src/lib.rs's re-export of `error::Error`.
    let module = if module == "Error" { "error" } else { module };
    LADDER.iter().position(|r| r.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()) {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level module a file of src/ belongs to.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The modules named by `crate::NAME` in `line` outside its comment.
fn imports(line: &str) -> Vec<String> {
    let code = match line.find("//") {
        Some(k) => &line[..k],
        None => line,
    };
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let after = &rest[k + "crate::".len()..];
        let name: String = after
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        // `crate::` preceded by an identifier character is another path
        // (e.g. `mycrate::`), not this crate.
        let before = rest[..k].chars().last();
        if !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') && !name.is_empty() {
            out.push(name);
        }
        rest = after;
    }
    out
}

#[test]
fn every_import_points_down_the_ladder() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut wrong = Vec::new();
    let mut seen = 0;
    for f in &files {
        let from = module_of(&src, f);
        let Some(r_from) = rung(&from) else {
            wrong.push(format!(
                "{}: module `{from}` is not on the ladder (add it to LADDER in tests/layers.rs)",
                f.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            for to in imports(line) {
                seen += 1;
                if to == from {
                    continue;
                }
                match rung(&to) {
                    None => wrong.push(format!(
                        "{}:{}: `crate::{to}` is not on the ladder",
                        f.display(),
                        n + 1
                    )),
                    Some(r_to) if r_to <= r_from => wrong.push(format!(
                        "{}:{}: `{from}` (rung {r_from}) imports `crate::{to}` (rung {r_to}): upwards or sideways",
                        f.display(),
                        n + 1
                    )),
                    _ => {}
                }
            }
        }
    }
    // The scan must see the crate's imports (a broken scan passes vacuously).
    assert!(seen > 200, "only {seen} crate:: paths found");
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The scanner itself: comments are skipped, other crates' paths too.
#[test]
fn the_scanner_reads_paths_not_comments() {
    assert_eq!(imports("use crate::solver::newton::Newton;"), ["solver"]);
    assert_eq!(
        imports("let m = crate::physics::mass::lumped(x); // crate::run"),
        ["physics"]
    );
    assert!(imports("/// see [`crate::scene::build`]").is_empty());
    assert!(imports("use othercrate::x;").is_empty());
}
