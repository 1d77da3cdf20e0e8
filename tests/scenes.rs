//! Whole-scene checks of the problem features: tractions, initial velocity
//! regions, polygons and holes.

use cpm::time::Explicit;

fn parse(text: &str) -> cpm::problem::schema::Problem {
    cpm::problem::parse(text, "scene").unwrap_or_else(|e| panic!("{e}"))
}

const MATERIAL: &str = "[material]\nmodel = \"neo_hookean\"\ndensity = 8000.0\nyoungs_modulus = 190.0e9\npoisson_ratio = 0.3\n";

/// Newton's second law for the whole body: with no constraints, Σ_I f_int,I = 0
/// (Σ ∇N_I = 0), so the momentum Σ_IJ M_IJ v_J grows as the applied force
/// F = t̄ · L: p(t^{n+½}) = F t^{n+½} for a step load. Exact up to round-off
/// (the 2-point rule integrates Σ N_I = 1 exactly on the segment).
#[test]
fn traction_gives_the_momentum_of_newtons_law() {
    for mass in ["lumped", "consistent"] {
        let text = format!(
            "[geometry]\nshape = {{ kind = \"rectangle\", size = [0.02, 0.01] }}\n[particles]\nspacing = 1.0e-3\narrangement = \"unstructured\"\n\
             [discretization]\nmass = \"{mass}\"\n{MATERIAL}\
             [[boundary]]\nkind = \"traction\"\nsegment = [[0.02, 0.0], [0.02, 0.01]]\ntraction = [1.0e6, -5.0e5]\n[time]\nend = 2.0e-6\n"
        );
        let p = parse(&text);
        let (model, info) = cpm::scene::build(&p, false).unwrap();
        let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
        let mut mv = vec![[0.0; 2]; s.model.n()];
        while s.state.step < info.steps {
            s.step().unwrap();
        }
        s.model.mass.apply(&s.state.v, &mut mv);
        let p_sum = mv.iter().fold([0.0; 2], |a, b| [a[0] + b[0], a[1] + b[1]]);
        let t_half = s.state.time - 0.5 * s.state.dt;
        let exact = [1.0e6 * 0.01 * t_half, -5.0e5 * 0.01 * t_half];
        for k in 0..2 {
            // 1e-10 relative: sums of ~10³ terms of round-off.
            assert!(
                (p_sum[k] - exact[k]).abs() < 1e-10 * exact[k].abs(),
                "{mass} {k}: {} vs {}",
                p_sum[k],
                exact[k]
            );
        }
    }
}

/// A uniform initial velocity over the whole free body is a rigid
/// translation: by the partition of unity the particles move as u = v t
/// exactly and the energy stays K⁰.
#[test]
fn uniform_initial_velocity_is_a_rigid_translation() {
    let text = format!(
        "[geometry]\nshape = {{ kind = \"rectangle\", size = [0.02, 0.01] }}\n[particles]\nspacing = 1.0e-3\narrangement = \"jittered\"\n{MATERIAL}\
         [[initial_velocity]]\nvelocity = [3.0, -1.0]\n[time]\nend = 2.0e-6\n"
    );
    let p = parse(&text);
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
    while s.state.step < info.steps {
        s.step().unwrap();
    }
    for j in 0..s.model.n() {
        let u = s.model.nodal.interpolate(j, &s.state.u);
        // 1e-12 relative: F = I exactly, so no internal force arises; round-off only.
        assert!(
            (u[0] - 3.0 * s.state.time).abs() < 1e-12 * 3.0 * s.state.time
                && (u[1] + s.state.time).abs() < 1e-12 * s.state.time
        );
    }
    assert!((s.state.energies.total() / s.state.energies.initial - 1.0).abs() < 1e-12);
}

/// A polygonal plate with a circular and a polygonal hole: SCNI cells tile it
/// exactly (area to 1e-10, the cells' round-off), Gauss cells approximate the
/// curved boundary (area within 1%: points inside a 2×2-split boundary cell),
/// and both run. Regression: SCNI cells at the corners of a polygonal hole
/// kept clipping chords through the hole, where MLS is undefined.
#[test]
fn polygon_with_holes_builds_and_runs() {
    for integration in ["nodal", "gauss"] {
        let text = format!(
            "[geometry]\nshape = {{ kind = \"polygon\", vertices = [[0.0, 0.0], [0.04, 0.0], [0.05, 0.03], [0.0, 0.03]] }}\n\
             holes = [ {{ kind = \"circle\", center = [0.015, 0.015], radius = 0.005 }}, {{ kind = \"polygon\", vertices = [[0.03, 0.01], [0.036, 0.01], [0.036, 0.02], [0.03, 0.02]] }} ]\n\
             [particles]\nspacing = 1.0e-3\narrangement = \"unstructured\"\n[discretization]\nintegration = \"{integration}\"\nmass = \"lumped\"\n{MATERIAL}\
             [[boundary]]\nkind = \"fixed\"\nsegment = [[0.0, 0.0], [0.04, 0.0]]\n[[initial_velocity]]\nvelocity = [0.0, 1.0]\n[time]\nend = 2.0e-6\n"
        );
        let p = parse(&text);
        let dom = cpm::scene::domain(&p).unwrap();
        let (model, info) = cpm::scene::build(&p, false).unwrap();
        let exact = dom.area();
        let rel = (info.area / exact - 1.0).abs();
        eprintln!(
            "{integration}: {} particles, rule area {:.6e} vs {exact:.6e} ({rel:.2e})",
            info.particles, info.area
        );
        if integration == "nodal" {
            assert!(rel < 1e-10, "{rel:e}");
        } else {
            assert!(rel < 1e-2, "{rel:e}");
        }
        // The polygonal area is the trapezoid minus the square hole minus the
        // circle's inscribed polygon: 0.00135 − 0.00006 − ≈π 0.005².
        assert!((exact - (0.00135 - 0.00006 - std::f64::consts::PI * 2.5e-5)).abs() < 1e-3 * exact);
        let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
        while s.state.step < info.steps {
            s.step().unwrap();
        }
    }
}

/// A problem that takes its material from the library (problems/materials.toml)
/// gets exactly the entry's constants, and a missing entry is a clear error
/// naming the key and the entries the library has.
#[test]
fn library_materials_resolve_by_name() {
    let dir = std::env::temp_dir().join(format!("cpm-lib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let lib = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/materials.toml");
    let problem = |name: &str| {
        format!(
            "[geometry]\nshape = {{ kind = \"rectangle\", size = [0.01, 0.01] }}\n[particles]\nspacing = 1.0e-3\n\
             [material]\nmodel = \"library\"\nname = \"{name}\"\nfile = \"{lib}\"\n[time]\nend = 1.0e-6\n"
        )
    };
    let f = dir.join("good.toml");
    std::fs::write(&f, problem("jc_illustrative")).unwrap();
    let p = cpm::problem::load(&f).unwrap();
    match &p.material {
        cpm::problem::schema::Material::JohnsonCook { a, n, .. } => {
            assert!(*a == 1.5e9 && *n == 0.3)
        }
        m => panic!("{m:?}"),
    }
    let (model, _) = cpm::scene::build(&p, false).unwrap();
    assert_eq!(model.material.history_len(), 5);
    let f = dir.join("bad.toml");
    std::fs::write(&f, problem("c301")).unwrap();
    let e = cpm::problem::load(&f).unwrap_err().to_string();
    assert!(
        e.contains("material.name")
            && e.contains("no material `c301`")
            && e.contains("maraging_elastic"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A Johnson–Cook plate impacted hard enough to yield runs the explicit
/// loop with history: energy stays balanced (plastic work is part of W_int).
#[test]
fn johnson_cook_plate_under_impact_stays_balanced() {
    let text =
        "[geometry]\nshape = { kind = \"rectangle\", size = [0.02, 0.01] }\n[particles]\nspacing = 1.0e-3\narrangement = \"unstructured\"\n\
         [discretization]\nmass = \"lumped\"\n\
         [material]\nmodel = \"johnson_cook\"\ndensity = 8000.0\nyoungs_modulus = 190.0e9\npoisson_ratio = 0.3\na = 1.5e9\nb = 0.5e9\nn = 0.3\nc = 0.015\nm = 1.0\n\
         reference_rate = 1.0\nroom_temperature = 293.0\nmelting_temperature = 1800.0\n\
         [[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, 0.01]]\nvelocity = [100.0, 0.0]\ncomponents = \"x\"\nramp_time = 2.0e-7\n[time]\nend = 3.0e-6\n";
    let p = parse(text);
    let (model, info) = cpm::scene::build(&p, false).unwrap();
    let mut s = Explicit::new(model, info.dt, 0.05).unwrap();
    while s.state.step < info.steps {
        s.step().unwrap();
    }
    // ρ c v = 8000 × 5654 × 100 = 4.5 GPa > A: the impacted end yields.
    let yielded = s
        .state
        .points
        .out
        .iter()
        .filter(|o| o.plastic_work > 0.0)
        .count();
    assert!(yielded > 0, "no plastic point");
    let rel = s.state.energies.balance() / s.energy_scale();
    // 1%: as for the elastic stability runs.
    assert!(rel.abs() < 1e-2, "balance {rel:.3e}");
}

/// Regression (found by the fuzzer): a library `file` naming a device would
/// be read without end; it is refused as not a regular file.
#[test]
fn library_file_must_be_a_regular_file() {
    let dir = std::env::temp_dir().join(format!("cpm-libdev-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("dev.toml");
    std::fs::write(
        &f,
        "[geometry]\nshape = { kind = \"rectangle\", size = [0.01, 0.01] }\n[particles]\nspacing = 1.0e-3\n\
         [material]\nmodel = \"library\"\nname = \"x\"\nfile = \"/dev/zero\"\n[time]\nend = 1.0e-6\n",
    )
    .unwrap();
    let e = cpm::problem::load(&f).unwrap_err().to_string();
    assert!(
        e.contains("material.file") && e.contains("not a regular file"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
