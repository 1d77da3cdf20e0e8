//! Broken problem files: every mistake is reported with its key path and the
//! value got, and nothing panics, whatever the input.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use cpm::problem::schema::{BoundaryKind, Components, Problem, Shape};
use cpm::problem::{load, parse, validate, ProblemError};

const GOOD: &str = "tests/good_problems/kalthoff_winkler_elastic.toml";

fn corpus() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_problems");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad_problems exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// The `# expect: …` lines at the top of a corpus file.
fn expectations(bytes: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(bytes)
        .lines()
        .map_while(|l| l.strip_prefix("# expect: ").map(str::to_string))
        .collect()
}

fn load_no_panic(path: &Path) -> Result<Problem, ProblemError> {
    catch_unwind(|| load(path)).unwrap_or_else(|_| panic!("{}: load panicked", path.display()))
}

/// What `cpm check` reports: the file's validation, then the scene's
/// preflight (geometry, particles, boundary selection, memory).
fn error_text(path: &Path) -> String {
    let checked = catch_unwind(|| cpm::scene::check(path))
        .unwrap_or_else(|_| panic!("{}: check panicked", path.display()));
    match checked {
        Ok(_) => panic!("{}: loaded without error", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn corpus_reports_the_expected_messages() {
    let files = corpus();
    assert!(files.len() >= 20, "only {} bad problem files", files.len());
    let mut failures = Vec::new();
    for path in &files {
        let bytes = std::fs::read(path).expect("readable corpus file");
        let expected = expectations(&bytes);
        assert!(
            !expected.is_empty(),
            "{}: no `# expect:` line",
            path.display()
        );
        let text = error_text(path);
        for e in &expected {
            if !text.contains(e.as_str()) {
                failures.push(format!(
                    "{}:\n  expected: {e}\n  got:\n{text}",
                    path.display()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/bad_problems")
        .join(format!("{name}.toml"))
}

#[test]
fn required_cases_are_in_the_corpus() {
    for name in [
        "missing_key",
        "unknown_key_top_level",
        "unknown_key_nested",
        "negative_density",
        "zero_spacing",
        "notch_outside",
        "negative_end_time",
        "malformed_toml",
        "wrong_type",
        "unknown_enum_value",
        "poisson_half",
        "several_mistakes",
        "empty",
        "binary_garbage",
        "gauss_order_out_of_range",
        "hole_outside",
    ] {
        assert!(bad(name).is_file(), "{name}.toml is missing");
    }
}

#[test]
fn several_mistakes_are_all_reported() {
    let e = load_no_panic(&bad("several_mistakes")).expect_err("broken file");
    let keys: Vec<&str> = e.diagnostics.iter().map(|d| d.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "geometry.shape.size[1]",
            "time.end",
            "output.colour",
            "outptu",
            "particles.spacing",
            "discretization.gauss_order",
            "material.density",
        ]
    );
    // One line per diagnostic, each prefixed by the file name.
    let text = e.to_string();
    assert_eq!(text.lines().count(), keys.len());
    assert!(text
        .lines()
        .all(|l| l.starts_with(&bad("several_mistakes").display().to_string())));
}

#[test]
fn display_format() {
    let text = "[particles]\nspacing = 0\n";
    let e = parse(text, "scene.toml").expect_err("broken");
    let lines: Vec<String> = e.to_string().lines().map(str::to_string).collect();
    assert!(lines.contains(&"scene.toml: particles.spacing: must be positive (got 0)".to_string()));
    // No "(got …)" when there is no value.
    assert!(
        lines.contains(&"scene.toml: geometry: missing required section `[geometry]`".to_string())
    );
    let e = parse("a = [1,", "scene.toml").expect_err("malformed");
    assert_eq!(e.diagnostics.len(), 1);
    assert!(
        e.to_string().starts_with("scene.toml: line 1, column "),
        "{e}"
    );
}

#[test]
fn unreadable_file_is_an_io_error() {
    let e = load(Path::new("tests/bad_problems/does_not_exist.toml")).expect_err("no file");
    assert!(e.io.is_some());
    assert!(e.diagnostics.is_empty());
    assert!(e
        .to_string()
        .starts_with("tests/bad_problems/does_not_exist.toml: cannot read the file: "));
    assert!(std::error::Error::source(&e).is_some());
}

#[test]
fn good_file_parses_and_validates_clean() {
    let p = load(Path::new(GOOD)).unwrap_or_else(|e| panic!("{e}"));
    assert!(validate(&p).is_empty(), "{:?}", validate(&p));
    assert_eq!(p.meta.title, "Kalthoff-Winkler half plate, elastic");
    assert_eq!(
        p.geometry.shape,
        Shape::Rectangle {
            origin: [0.0, 0.0],
            size: [0.1, 0.1]
        }
    );
    assert_eq!(p.geometry.notches.len(), 1);
    assert_eq!(p.particles.seed, 7);
    assert_eq!(p.particles.jitter, 0.25);
    assert_eq!(p.discretization.gauss_order, 2);
    assert_eq!(p.boundary.len(), 1);
    let b = &p.boundary[0];
    assert_eq!(
        b.kind,
        BoundaryKind::Velocity {
            velocity: [16.5, 0.0],
            components: Components::X,
            pulse: None,
            velocity_end: None,
        }
    );
    assert_eq!(b.segment, [[0.0, 0.0], [0.0, 0.025]]);
    assert_eq!(b.tolerance, 0.25);
    assert_eq!(b.ramp_time, 1.0e-6);
    assert_eq!(p.time.end, 90.0e-6);
    assert_eq!(p.time.energy_tolerance, 0.05);
    assert_eq!(p.output.history_every, 10);
}

#[test]
fn good_file_also_deserialises_with_plain_serde_and_round_trips() {
    let text = std::fs::read_to_string(GOOD).expect("good file");
    let direct: Problem = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let loaded = parse(&text, "good").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(direct, loaded);
    let written = toml::to_string(&loaded).expect("serialisable");
    let again = parse(&written, "written").unwrap_or_else(|e| panic!("{e}\n{written}"));
    assert_eq!(again, loaded);
}

#[test]
fn plain_serde_rejects_unknown_boundary_keys() {
    let text = std::fs::read_to_string(GOOD)
        .expect("good file")
        .replace("components = \"x\"", "components = \"x\"\nspeed = 1.0");
    let err = toml::from_str::<Problem>(&text).expect_err("unknown key");
    assert!(err.to_string().contains("unknown field `speed`"), "{err}");
}

#[test]
fn every_boundary_kind_parses() {
    let base = std::fs::read_to_string(GOOD).expect("good file");
    for (kind, extra) in [
        ("fixed", ""),
        ("roller", "tolerance = 0.5\n"),
        ("traction", "traction = [0.0, -1.0e6]\n"),
        ("velocity", "velocity = [0.0, 1.0]\n"),
    ] {
        let text = format!(
            "{base}\n[[boundary]]\nkind = \"{kind}\"\nsegment = [[0.1, 0.0], [0.1, 0.1]]\n{extra}"
        );
        let p = parse(&text, "t").unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(p.boundary.len(), 2);
    }
    // Keys of another kind are rejected.
    let text = format!("{base}\n[[boundary]]\nkind = \"fixed\"\nsegment = [[0.1, 0.0], [0.1, 0.1]]\nvelocity = [1.0, 0.0]\n");
    let e = parse(&text, "t").expect_err("velocity on fixed");
    assert!(
        e.to_string()
            .contains("boundary[1].velocity: unknown key `velocity`"),
        "{e}"
    );
}

#[test]
fn safety_above_one_is_allowed() {
    let text = std::fs::read_to_string(GOOD)
        .expect("good file")
        .replace("safety = 0.8", "safety = 1.5");
    assert!(parse(&text, "t").is_ok());
}

/// SplitMix64: a small seeded PRNG.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// One random edit: delete a byte, duplicate a line, or flip a character.
fn mutate(bytes: &mut Vec<u8>, rng: &mut Rng) {
    const CHARS: &[u8] = b"[]{}=,.\"'#-+eE0123456789 \n\tabcxyz_\\";
    match rng.below(3) {
        0 if !bytes.is_empty() => {
            let i = rng.below(bytes.len());
            bytes.remove(i);
        }
        1 => {
            let text = String::from_utf8_lossy(bytes).into_owned();
            let mut lines: Vec<&str> = text.split('\n').collect();
            let i = rng.below(lines.len());
            let line = lines[i];
            lines.insert(i, line);
            *bytes = lines.join("\n").into_bytes();
        }
        _ if !bytes.is_empty() => {
            let i = rng.below(bytes.len());
            bytes[i] = if rng.below(4) == 0 {
                (rng.next() & 0xff) as u8
            } else {
                CHARS[rng.below(CHARS.len())]
            };
        }
        _ => bytes.push(CHARS[rng.below(CHARS.len())]),
    }
}

#[test]
fn random_mutations_never_panic() {
    let good = std::fs::read(GOOD).expect("good file");
    let mut rng = Rng(0x00C0_FFEE);
    let mut rejected = 0;
    for case in 0..2000 {
        let mut bytes = good.clone();
        for _ in 0..=rng.below(4) {
            mutate(&mut bytes, &mut rng);
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let outcome = catch_unwind(AssertUnwindSafe(|| match parse(&text, "mutant.toml") {
            Ok(p) => {
                let _ = validate(&p);
                true
            }
            Err(e) => {
                assert!(!e.diagnostics.is_empty());
                let _ = e.to_string();
                false
            }
        }));
        match outcome {
            Ok(ok) => rejected += usize::from(!ok),
            Err(_) => panic!("case {case}: parse panicked on\n{text}"),
        }
    }
    // The mutations must actually exercise the error paths.
    assert!(rejected > 500, "only {rejected} of 2000 mutants rejected");
}

#[test]
fn hostile_inputs_never_panic() {
    let deep = format!("a = {}{}", "[".repeat(10_000), "]".repeat(10_000));
    let deep_tables = format!("a = {}1{}", "{b = ".repeat(5_000), "}".repeat(5_000));
    let long_key = format!("[particles]\n{} = 1\n", "k".repeat(100_000));
    let many_vertices = format!(
        "[geometry]\nshape = {{ kind = \"polygon\", vertices = [{}] }}\n",
        (0..5000)
            .map(|i| format!("[{i}.0, {}.0]", i % 7))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let inputs = [
        String::new(),
        "\u{feff}".to_string(),
        "\0\0\0".to_string(),
        "[geometry]\nshape = 1e400\n".to_string(),
        "[time]\nend = 1e308\nsafety = -0.0\n".to_string(),
        "[geometry]\nshape = { kind = \"rectangle\", origin = [1e308, 1e308], size = [1e308, 1e308] }\nnotches = [{ start = [0, 0], direction = [1e-320, 0], length = 1e308, width = 1e-320 }]\nholes = [{ kind = \"circle\", center = [nan, 0], radius = inf }]\n".to_string(),
        "[[boundary]]\n[[boundary]]\nkind = \"velocity\"\n[[initial_velocity]]\nregion = [[nan, nan], [nan, nan]]\nvelocity = [inf, -inf]\n".to_string(),
        "[particles]\nspacing = 1\nseed = 9223372036854775807\n[discretization]\ngauss_order = 9223372036854775807\n".to_string(),
        deep,
        deep_tables,
        long_key,
        many_vertices,
    ];
    for (i, text) in inputs.iter().enumerate() {
        let r = catch_unwind(|| {
            parse(text, "hostile.toml")
                .map(|_| ())
                .map_err(|e| e.to_string())
        });
        assert!(r.is_ok(), "input {i} panicked");
    }
}

#[test]
fn documented_example_is_the_good_file() {
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/problem-format.md"),
    )
    .expect("docs/problem-format.md");
    let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let len = doc[start..].find("```").expect("closed block");
    let example = parse(&doc[start..start + len], "doc").unwrap_or_else(|e| panic!("{e}"));
    let good = load(Path::new(GOOD)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(example, good);
}
