//! Plate with a circular hole under remote uniaxial tension S along x:
//! Kirsch (1898) for the infinite plate (σ_θθ = 3S at the hole top, σ_rr = 0
//! on the edge), with the finite-width correction of Howland (1930).
//!
//! Geometry: hole radius a = 5 mm, plate 2W × 2L = 40 × 80 mm across × along
//! the load (d/W = 0.25, the loaded ends 8a = 2W from the hole); quarter model
//! (symmetry rollers on x = 0 and y = 0), traction S on x = L; E = 200 GPa,
//! ν = 0.3, S = 1 MPa (a linear response: ε ~ 10⁻⁵), one Newton load step.
//!
//! **Reference.** Howland's gross-section factor for an infinitely long strip,
//! in the fit of Peterson's chart 4.1 (Pilkey & Pilkey, *Peterson's Stress
//! Concentration Factors*, 3rd ed., eq. 4.57):
//! K_tn = 3.0039 − 3.753 λ + 7.9735 λ² − 9.2659 λ³ + 1.8145 λ⁴ + 2.9684 λ⁵,
//! K_tg = K_tn/(1 − λ), λ = d/W = 0.25: K_tg = 3.239 (the fit reproduces
//! Howland's table to about 0.5%; the loaded ends at 2W change it by less
//! than that, St-Venant decay). A fine SCNI run (h = a/40 = 0.125 mm, 50 412
//! particles) gives 3.271 and still rising by ~0.05 per halving, consistent.
//!
//! σ_xx/S and σ_yy/S are read at the boundary particle at the hole top
//! (0, a) (a corner of the quarter model, so always a particle): σ_yy there is
//! the radial stress, zero exactly. The radial stress is also reported as the
//! largest |σ_rr| over the boundary particles on the arc.

use std::f64::consts::FRAC_PI_2;

const A: f64 = 5.0e-3;
/// Half-width (across the load) and half-length (along it).
const HW: f64 = 20.0e-3;
const HL: f64 = 40.0e-3;
const S: f64 = 1.0e6;
const E: f64 = 200.0e9;
const NU: f64 = 0.3;
/// Spacings a/5, a/10, a/20.
const SPACINGS: [f64; 3] = [1.0e-3, 0.5e-3, 0.25e-3];

/// Howland's K_tg at d/W = 0.25 from the Peterson fit (see the module docs).
fn reference() -> f64 {
    let l: f64 = 2.0 * A / (2.0 * HW);
    let ktn = 3.0039 - 3.753 * l + 7.9735 * l * l - 9.2659 * l.powi(3)
        + 1.8145 * l.powi(4)
        + 2.9684 * l.powi(5);
    ktn / (1.0 - l)
}

#[derive(Debug, Clone, Copy)]
struct Measure {
    /// σ_xx/S at the hole top.
    kt: f64,
    /// σ_rr/S (= σ_yy/S) at the hole top.
    radial_top: f64,
    /// max |σ_rr|/S over the boundary particles on the arc.
    radial_max: f64,
    /// σ_yy/S at (0, W) on the straight traction-free edge.
    edge_normal: f64,

    particles: usize,
}

/// Quarter model: the hole's quarter arc with `chords` chords.
fn quarter(chords: usize) -> Vec<[f64; 2]> {
    let mut v = vec![[A, 0.0], [HL, 0.0], [HL, HW], [0.0, HW], [0.0, A]];
    for k in 1..chords {
        let t = FRAC_PI_2 * (1.0 - k as f64 / chords as f64);
        v.push([A * t.cos(), A * t.sin()]);
    }
    v
}

fn polygon(v: &[[f64; 2]]) -> String {
    v.iter()
        .map(|p| format!("[{:.17e}, {:.17e}]", p[0], p[1]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The problem text with `geometry` the `[geometry]` body, solved
/// quasi-statically; the stresses at the particles from `cpm::run::snapshot`
/// (Gauss: the material at F(X_J) from the nodal gradients; SCNI: at the
/// smoothed gradient).
fn solve(
    geometry: &str,
    boundary: &str,
    h: f64,
    integration: &str,
    order: usize,
    arr: &str,
) -> Measure {
    solve_with(geometry, boundary, h, integration, order, arr, "")
}

/// [`solve`] with `extra` lines appended to `[discretization]`.
fn solve_with(
    geometry: &str,
    boundary: &str,
    h: f64,
    integration: &str,
    order: usize,
    arr: &str,
    extra: &str,
) -> Measure {
    // A quadratic basis can give a particle a negative row-sum (lumped)
    // mass; `extra` then names the mass.
    let mass = if extra.contains("mass =") {
        ""
    } else {
        "mass = \"lumped\""
    };
    let text = format!(
        r#"
[geometry]
{geometry}
[particles]
spacing = {h:e}
arrangement = "{arr}"
seed = 7
[discretization]
integration = "{integration}"
gauss_order = {order}
{mass}
{extra}
[material]
model = "saint_venant_kirchhoff"
density = 7800.0
youngs_modulus = {E:e}
poisson_ratio = {NU}
{boundary}
[quasi_static]
load_steps = 1
only = true
[time]
end = 1.0e-6
"#
    );
    let p = cpm::problem::parse(&text, "plate_hole.toml").expect("valid scene");
    assert!(
        cpm::scene::boundary_warnings(&p)
            .expect("particles")
            .is_empty(),
        "no degenerate boundary arrangement"
    );
    let q = p.quasi_static.clone().unwrap();
    let (model, _) = cpm::scene::build(&p, false).expect("scene builds");
    let pre = cpm::run::quasi_static_phase(&q, model, |_| {}).expect("converges");
    let m = &pre.model;
    let n = m.n();
    let snap = cpm::run::snapshot(
        m,
        &pre.u,
        &vec![[0.0; 2]; n],
        cpm::run::CrackDofs::default(),
        &[],
    );
    let sig = |j: usize| {
        let s = &snap.stress[9 * j..9 * j + 9];
        [s[0], s[4], s[1]]
    };
    let nearest = |x: [f64; 2]| {
        (0..n)
            .min_by(|&i, &j| {
                let d = |k: usize| (m.particles[k][0] - x[0]).hypot(m.particles[k][1] - x[1]);
                d(i).total_cmp(&d(j))
            })
            .unwrap()
    };
    let top = nearest([0.0, A]);
    let edge = nearest([0.0, HW]);
    let mut radial_max: f64 = 0.0;
    for j in 0..n {
        let x = m.particles[j];
        let r = x[0].hypot(x[1]);
        if m.on_boundary[j] && (r - A).abs() < 1e-3 * A {
            let (c, s) = (x[0] / r, x[1] / r);
            let t = sig(j);
            let srr = c * c * t[0] + s * s * t[1] + 2.0 * c * s * t[2];
            radial_max = radial_max.max(srr.abs() / S);
        }
    }
    Measure {
        kt: sig(top)[0] / S,
        radial_top: sig(top)[1] / S,
        radial_max,
        edge_normal: sig(edge)[1] / S,
        particles: n,
    }
}

fn quarter_plate(h: f64, integration: &str, order: usize, arr: &str, chords: usize) -> Measure {
    quarter_plate_with(h, integration, order, arr, chords, "")
}

/// [`quarter_plate`] with `extra` lines in `[discretization]`.
fn quarter_plate_with(
    h: f64,
    integration: &str,
    order: usize,
    arr: &str,
    chords: usize,
    extra: &str,
) -> Measure {
    let geometry = format!(
        "shape = {{ kind = \"polygon\", vertices = [{}] }}\nsymmetry = [ {{ point = [0.0, 0.0], normal = [0.0, -1.0] }}, {{ point = [0.0, 0.0], normal = [-1.0, 0.0] }} ]",
        polygon(&quarter(chords))
    );
    let boundary = format!(
        "[[boundary]]\nkind = \"traction\"\nsegment = [[{HL:e}, 0.0], [{HL:e}, {HW:e}]]\ntraction = [{S:e}, 0.0]"
    );
    solve_with(&geometry, &boundary, h, integration, order, arr, extra)
}

/// Observed orders log(e_k/e_{k+1})/log 2 of a sequence at halved spacings.
fn orders(e: &[f64]) -> Vec<f64> {
    e.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// Runs the three spacings (quarter arc with chords about h, as the domain
/// discretises a circle) and prints the figures.
fn study(integration: &str, order: usize, arr: &str) -> Vec<Measure> {
    let kref = reference();
    let ms: Vec<Measure> = SPACINGS
        .iter()
        .map(|&h| {
            let chords = (FRAC_PI_2 * A / h).ceil() as usize;
            let m = quarter_plate(h, integration, order, arr, chords);
            eprintln!(
                "{integration} {order}x{order} {arr}: h = {h:.2e} ({} particles): σ_xx/S = {:.4} ({:+.2}% of {kref:.3}), σ_rr/S at the top {:+.4}, max |σ_rr|/S on the arc {:.4}, σ_yy/S at the free edge {:+.4}",
                m.particles,
                m.kt,
                100.0 * (m.kt / kref - 1.0),
                m.radial_top,
                m.radial_max,
                m.edge_normal
            );
            m
        })
        .collect();
    let ek: Vec<f64> = ms.iter().map(|m| (m.kt / kref - 1.0).abs()).collect();
    let er: Vec<f64> = ms.iter().map(|m| m.radial_top.abs()).collect();
    eprintln!(
        "{integration} {order}x{order} {arr}: observed orders, concentration {:?}, radial stress at the top {:?}",
        orders(&ek),
        orders(&er)
    );
    ms
}

/// Gauss 2×2, regular particles. Measured (h = 1, 0.5, 0.25 mm):
/// σ_xx/S = 3.249, 3.301, 3.254 (+0.3%, +1.9%, +0.5% of 3.239); σ_rr/S at
/// the top 0.315, 0.161, 0.077 (orders 0.97, 1.07). Before the cut-cell
/// quadrature (stair-cased boundary cells) it was 3.53, 4.03, 3.05 with
/// σ_rr/S 0.41, 0.26, 0.03 and 0.36 elsewhere on the arc: no convergence.
#[test]
fn kirsch_howland_plate_with_hole_gauss_2x2() {
    let ms = study("gauss", 2, "regular");
    let kref = reference();
    // 2%: the brief's band; the scatter at the coarser spacings (≤ 1.9%) is
    // that of a stress read at one boundary particle.
    for m in &ms {
        assert!((m.kt / kref - 1.0).abs() < 0.02, "{m:?}");
    }
    // The radial stress at the edge is the error of the normal derivative of
    // a linear-basis MLS field at a boundary point, O(h): first order
    // asserted (≥ 0.9: the measured 0.97, 1.07 less a margin for the
    // particle arrangement).
    let er: Vec<f64> = ms.iter().map(|m| m.radial_top.abs()).collect();
    for o in orders(&er) {
        assert!(o >= 0.9, "radial stress orders {:?}", orders(&er));
    }
    // 10% of S at h = a/20 (measured 7.7%): see docs/verification.md for
    // the 2% the brief asks, not reached.
    assert!(er[2] < 0.10, "{er:?}");
}

/// Gauss 3×3, regular particles. Measured: σ_xx/S = 3.203, 3.242, 3.232
/// (−1.1%, +0.1%, −0.2%); σ_rr/S at the top 0.300, 0.157, 0.079 (orders
/// 0.93, 0.99).
#[test]
fn kirsch_howland_plate_with_hole_gauss_3x3() {
    let ms = study("gauss", 3, "regular");
    let kref = reference();
    for m in &ms {
        assert!((m.kt / kref - 1.0).abs() < 0.02, "{m:?}");
    }
    let er: Vec<f64> = ms.iter().map(|m| m.radial_top.abs()).collect();
    for o in orders(&er) {
        assert!(o >= 0.9, "radial stress orders {:?}", orders(&er));
    }
    assert!(er[2] < 0.10, "{er:?}");
}

/// Gauss 2×2 and 3×3, unstructured (Poisson-disk) particles. Measured
/// σ_xx/S = 3.242, 3.306, 3.361 (2×2) and 3.182, 3.213, 3.314 (3×3): within
/// 4% of the reference (the brief's 2% is not reached: +3.8% and +2.3% at
/// h = a/20), no monotone convergence of this one-particle value.
#[test]
fn kirsch_howland_plate_with_hole_gauss_unstructured() {
    let kref = reference();
    for order in [2, 3] {
        let ms = study("gauss", order, "unstructured");
        for m in &ms {
            // 4%: the measured scatter (≤ 3.8%) of the stress at one
            // unstructured boundary particle; the divergent behaviour before
            // the cut-cell quadrature was off by up to 25%.
            assert!((m.kt / kref - 1.0).abs() < 0.04, "{order}: {m:?}");
            assert!(m.radial_max < 0.5, "{order}: {m:?}");
        }
    }
}

/// SCNI, regular and unstructured particles. Measured σ_xx/S = 2.949,
/// 3.000, 3.113 (regular; 3.271 at h = 0.125 mm) and 2.999, 3.120, 3.177
/// (unstructured): converging from below (the smoothed strain is an average
/// over a cell of size h in a gradient of 7S/a); σ_rr/S at the top 0.108,
/// 0.038, 0.005 (regular).
#[test]
fn kirsch_howland_plate_with_hole_scni() {
    let kref = reference();
    for arr in ["regular", "unstructured"] {
        let ms = study("nodal", 2, arr);
        let ek: Vec<f64> = ms.iter().map(|m| (m.kt / kref - 1.0).abs()).collect();
        // Errors fall with h (measured 9.0, 7.4, 3.9% regular; 7.4, 3.7,
        // 1.9% unstructured); 5% at the finest spacing.
        assert!(ek[2] < ek[0] && ek[2] < 0.05, "{arr}: {ek:?}");
        assert!(ms[2].radial_top.abs() < 0.05, "{arr}: {:?}", ms[2]);
    }
}

/// A polygonal quarter arc whose vertices are much denser than the spacing
/// (48 chords: 0.16 h at h = 1 mm) or just over it (7 chords: 1.12 h), and a
/// full plate with a polygonal hole of 192 vertices against the native
/// `circle` hole: the same concentration within 2%. Before the vertex
/// merging, the 48-chord arc gave σ_xx/S = −215 at the hole top (Gauss 2×2)
/// and max |σ_rr|/S = 183.
#[test]
fn dense_polygon_hole_matches_native_circle() {
    let h = 0.5e-3;
    let native = quarter_plate(h, "gauss", 2, "regular", 16);
    for chords in [96, 14] {
        let m = quarter_plate(h, "gauss", 2, "regular", chords);
        eprintln!(
            "quarter arc, {chords} chords at h = {h:e}: σ_xx/S = {:.4} (chords about h: {:.4})",
            m.kt, native.kt
        );
        assert!((m.kt / native.kt - 1.0).abs() < 0.02, "{m:?} vs {native:?}");
    }
    // Full plate, hole given as a native circle and as a 192-gon.
    let h = 1.0e-3;
    let outer = format!(
        "shape = {{ kind = \"rectangle\", origin = [{:e}, {:e}], size = [{:e}, {:e}] }}",
        -HL,
        -HW,
        2.0 * HL,
        2.0 * HW
    );
    let sym = "symmetry = [ { point = [0.0, 0.0], normal = [0.0, -1.0] }, { point = [0.0, 0.0], normal = [-1.0, 0.0] } ]";
    let boundary = format!(
        "[[boundary]]\nkind = \"traction\"\nsegment = [[{HL:e}, {:e}], [{HL:e}, {HW:e}]]\ntraction = [{S:e}, 0.0]\n[[boundary]]\nkind = \"traction\"\nsegment = [[{:e}, {:e}], [{:e}, {HW:e}]]\ntraction = [{:e}, 0.0]",
        -HW, -HL, -HW, -HL, -S
    );
    let circle = solve(
        &format!("{outer}\nholes = [ {{ kind = \"circle\", center = [0.0, 0.0], radius = {A:e} }} ]\n{sym}"),
        &boundary,
        h,
        "gauss",
        2,
        "regular",
    );
    let verts: Vec<[f64; 2]> = (0..192)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 192.0;
            [A * t.cos(), A * t.sin()]
        })
        .collect();
    let poly = solve(
        &format!(
            "{outer}\nholes = [ {{ kind = \"polygon\", vertices = [{}] }} ]\n{sym}",
            polygon(&verts)
        ),
        &boundary,
        h,
        "gauss",
        2,
        "regular",
    );
    eprintln!(
        "full plate, h = {h:e}: native circle σ_xx/S = {:.4}, 192-gon {:.4}",
        circle.kt, poly.kt
    );
    assert!(
        (poly.kt / circle.kt - 1.0).abs() < 0.02,
        "{poly:?} vs {circle:?}"
    );
}

/// The straight traction-free edge y = W: σ_yy at (0, W) is zero exactly
/// (Gauss 2×2, regular particles). Measured σ_yy/S = −0.0135, −0.0102,
/// −0.0084 at h = 1, 0.5, 0.25 mm: within 2% of S and falling, slowly
/// (orders 0.4, 0.3: the point is the corner of the free edge and the
/// symmetry line, where the MLS support is one-sided in both directions).
#[test]
fn traction_free_straight_edge_gauss_2x2() {
    let e: Vec<f64> = SPACINGS
        .iter()
        .map(|&h| {
            let m = quarter_plate(
                h,
                "gauss",
                2,
                "regular",
                (FRAC_PI_2 * A / h).ceil() as usize,
            );
            eprintln!("h = {h:e}: σ_yy/S at (0, W) = {:+.5}", m.edge_normal);
            m.edge_normal.abs()
        })
        .collect();
    eprintln!("observed orders {:?}", orders(&e));
    // 2% of S: the brief's band.
    assert!(e.iter().all(|&x| x < 0.02), "{e:?}");
    assert!(e[2] < e[1] && e[1] < e[0], "{e:?}");
}

/// A boundary feature smaller than the spacing — a slot hole of width 0.2 h
/// with square corners — is reported by `check`/`info` (the corners are
/// kept, so visible particles 0.2 h apart); a dense polygonal arc is not.
#[test]
fn degenerate_boundary_arrangement_is_reported() {
    let h = 1.0e-3;
    let text = |holes: &str| {
        format!(
            r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.04, 0.02] }}
holes = [ {holes} ]
[particles]
spacing = {h:e}
arrangement = "regular"
[material]
model = "neo_hookean"
density = 7800.0
youngs_modulus = 2.0e11
poisson_ratio = 0.3
[time]
end = 1.0e-6
"#
        )
    };
    let slot = "{ kind = \"polygon\", vertices = [[0.01, 0.01], [0.02, 0.01], [0.02, 0.0102], [0.01, 0.0102]] }";
    let p = cpm::problem::parse(&text(slot), "slot.toml").unwrap();
    let w = cpm::scene::boundary_warnings(&p).unwrap();
    eprintln!("{w:?}");
    assert_eq!(w.len(), 1);
    assert!(w[0].contains("particles.spacing"), "{}", w[0]);
    let dense: Vec<[f64; 2]> = (0..400)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 400.0;
            [0.02 + 0.005 * t.cos(), 0.01 + 0.005 * t.sin()]
        })
        .collect();
    let p = cpm::problem::parse(
        &text(&format!(
            "{{ kind = \"polygon\", vertices = [{}] }}",
            polygon(&dense)
        )),
        "dense.toml",
    )
    .unwrap();
    assert!(cpm::scene::boundary_warnings(&p).unwrap().is_empty());
}

/// Double-edge U-notched strip (quarter model): 40 × 20 mm (across ×
/// along the load), notches 4 mm deep with tip radius ρ = 1 mm, traction S
/// on y = 10 mm; symmetry on y = 0 and a roller on x = 20 mm (the centre
/// line). Returns (σ_yy/S, σ_xx/S) at the apex particle (4 mm, 0), where
/// σ_xx is the normal stress of the traction-free tip.
fn notched_strip(h: f64, integration: &str, order: usize) -> (f64, f64, usize) {
    let geometry = "shape = { kind = \"rectangle\", origin = [0.0, -0.01], size = [0.02, 0.02] }\nnotches = [ { start = [0.0, 0.0], direction = [1.0, 0.0], length = 0.004, width = 0.002 } ]\nsymmetry = [ { point = [0.0, 0.0], normal = [0.0, -1.0] } ]";
    let boundary = format!(
        "[[boundary]]\nkind = \"roller\"\nsegment = [[0.02, -0.01], [0.02, 0.01]]\n[[boundary]]\nkind = \"traction\"\nsegment = [[0.0, 0.01], [0.02, 0.01]]\ntraction = [0.0, {S:e}]\n[[boundary]]\nkind = \"traction\"\nsegment = [[0.0, -0.01], [0.02, -0.01]]\ntraction = [0.0, -{S:e}]"
    );
    let text = format!(
        r#"
[geometry]
{geometry}
[particles]
spacing = {h:e}
arrangement = "regular"
[discretization]
integration = "{integration}"
gauss_order = {order}
mass = "lumped"
[material]
model = "saint_venant_kirchhoff"
density = 7800.0
youngs_modulus = {E:e}
poisson_ratio = {NU}
{boundary}
[quasi_static]
load_steps = 1
only = true
[time]
end = 1.0e-6
"#
    );
    let p = cpm::problem::parse(&text, "notch.toml").expect("valid scene");
    let q = p.quasi_static.clone().unwrap();
    let (model, _) = cpm::scene::build(&p, false).expect("scene builds");
    let pre = cpm::run::quasi_static_phase(&q, model, |_| {}).expect("converges");
    let m = &pre.model;
    let n = m.n();
    let snap = cpm::run::snapshot(
        m,
        &pre.u,
        &vec![[0.0; 2]; n],
        cpm::run::CrackDofs::default(),
        &[],
    );
    let apex = (0..n)
        .min_by(|&i, &j| {
            let d = |k: usize| (m.particles[k][0] - 0.004).hypot(m.particles[k][1]);
            d(i).total_cmp(&d(j))
        })
        .unwrap();
    assert!((m.particles[apex][0] - 0.004).hypot(m.particles[apex][1]) < 1e-12);
    let s = &snap.stress[9 * apex..9 * apex + 9];
    (s[4] / S, s[0] / S, n)
}

/// Converged reference for [`notched_strip`]: Gauss 2×2 at h = ρ/16 =
/// 62.5 µm (101 159 particles, 41 s, so not run here) gives σ_yy/S = 7.2039
/// at the apex, 0.06% from h = ρ/8; SCNI at ρ/2 … ρ/16 gives 5.664, 6.278,
/// 6.594, 6.792, whose Richardson extrapolation (observed order 0.7–1) is
/// 7.0–7.13: the reference is good to about 1%.
const NOTCH_REFERENCE: f64 = 7.2039;

/// The stress at a round notch tip against the converged reference, Gauss
/// 2×2, regular particles, h = ρ/2, ρ/4, ρ/8. Measured σ_yy/S = 7.414,
/// 7.278, 7.208 (+2.9%, +1.0%, +0.06%; orders 1.5, 4.2); the normal stress of
/// the traction-free tip σ_xx/S = 1.62, 0.87, 0.52 (orders 0.89, 0.76; 0.28
/// at ρ/16): first order, the same normal-derivative error as on the hole
/// edge (docs/verification.md).
#[test]
fn notch_tip_against_converged_reference_gauss_2x2() {
    let mut ek = Vec::new();
    let mut en = Vec::new();
    for h in [0.5e-3, 0.25e-3, 0.125e-3] {
        let (k, normal, n) = notched_strip(h, "gauss", 2);
        eprintln!(
            "notch tip, h = {h:e} ({n} particles): σ_yy/S = {k:.4} ({:+.2}% of {NOTCH_REFERENCE}), σ_xx/S = {normal:+.4}",
            100.0 * (k / NOTCH_REFERENCE - 1.0)
        );
        ek.push((k / NOTCH_REFERENCE - 1.0).abs());
        en.push(normal.abs());
    }
    eprintln!(
        "observed orders: concentration {:?}, tip normal stress {:?}",
        orders(&ek),
        orders(&en)
    );
    // 1%: the uncertainty of the reference itself (see NOTCH_REFERENCE).
    assert!(ek[2] < 0.01, "{ek:?}");
    for o in orders(&ek) {
        assert!(o >= 1.0, "concentration orders {:?}", orders(&ek));
    }
    // First order, less a margin for the arrangement (measured 0.89, 0.76).
    for o in orders(&en) {
        assert!(o >= 0.7, "tip normal stress orders {:?}", orders(&en));
    }
}

/// The accurate boundary configuration (docs/verification.md, "Boundaries:
/// the three causes"): quadratic basis, dilation 3, integrated
/// constraints, no visibility cut along the hole's arc.
const ACCURATE: &str = "basis = \"quadratic\"\ndilation = 3.0\nconstraints = \"integrated\"\nvisibility = \"cracks\"\nmass = \"consistent\"";

/// The quarter plate in the accurate configuration at h = a/5 … a/40.
fn accurate_study(order: usize, arr: &str) -> Vec<Measure> {
    accurate_study_with(order, arr, ACCURATE)
}

/// [`accurate_study`] with the `[discretization]` lines `config`.
fn accurate_study_with(order: usize, arr: &str, config: &str) -> Vec<Measure> {
    let kref = reference();
    [1.0e-3, 0.5e-3, 0.25e-3, 0.125e-3]
        .iter()
        .map(|&h| {
            let chords = (FRAC_PI_2 * A / h).ceil() as usize;
            let m = quarter_plate_with(h, "gauss", order, arr, chords, config);
            eprintln!(
                "{config:?} {order}x{order} {arr}: h = {h:.3e} ({} particles): σ_xx/S = {:.4} ({:+.2}% of {kref:.3}), σ_rr/S at the top {:+.4}, max |σ_rr|/S on the arc {:.4}, σ_yy/S at the free edge {:+.4}",
                m.particles,
                m.kt,
                100.0 * (m.kt / kref - 1.0),
                m.radial_top,
                m.radial_max,
                m.edge_normal
            );
            m
        })
        .collect()
}

/// The accurate configuration's assertions: at the two finest spacings
/// the concentration within 2% of Howland's 3.239 (whose fit holds to
/// about 0.5%); the largest radial stress on the arc below 2% of S at the
/// finest and falling at an observed order ≥ 1 over every halving.
fn assert_accurate(ms: &[Measure]) {
    let kref = reference();
    let arc: Vec<f64> = ms.iter().map(|m| m.radial_max).collect();
    let ek: Vec<f64> = ms.iter().map(|m| (m.kt / kref - 1.0).abs()).collect();
    eprintln!(
        "observed orders: max |σ_rr| on the arc {:?}, concentration against 3.239 {:?}",
        orders(&arc),
        orders(&ek)
    );
    for m in &ms[2..] {
        assert!((m.kt / kref - 1.0).abs() < 0.02, "{m:?}");
    }
    assert!(arc[3] < 0.02, "{arc:?}");
    for o in orders(&arc) {
        assert!(o >= 1.0, "orders {:?} of {arc:?}", orders(&arc));
    }
}

/// Quadratic basis, integrated constraints, no visibility cut, Gauss 3×3,
/// regular particles, h = a/5 … a/40. Measured: σ_xx/S = 3.321, 3.298,
/// 3.270, 3.259 (+2.5, +1.8, +0.9, +0.6% of 3.239); max |σ_rr|/S on the
/// arc 0.174, 0.074, 0.018, 0.0065 (orders 1.2, 2.1, 1.4), at the top
/// 0.025, 0.034, 0.010, 0.0038. The default configuration gives 0.134 on
/// the arc at a/20 (first order).
#[test]
fn kirsch_howland_plate_with_hole_quadratic_integrated_3x3_regular() {
    assert_accurate(&accurate_study(3, "regular"));
}

/// As above on unstructured particles. Measured: σ_xx/S = 3.118, 3.196,
/// 3.245, 3.267 (−3.8, −1.3, +0.2, +0.9%); max |σ_rr|/S on the arc 0.193,
/// 0.076, 0.032, 0.0093 (orders 1.3, 1.2, 1.8).
#[test]
fn kirsch_howland_plate_with_hole_quadratic_integrated_3x3_unstructured() {
    assert_accurate(&accurate_study(3, "unstructured"));
}

/// Linear patch with an essential line that ends at a free edge
/// (Belytschko, Lu & Gu 1994, Lagrange multipliers interpolated along the
/// boundary): the quarter of a 80 × 40 mm strip under uniform tension S,
/// symmetry rollers on x = 0 and y = 0, traction on x = L. The exact
/// field is uniform (σ_xx = S, σ_yy = 0), linear in X, so a consistent
/// Galerkin method reproduces it. Read at the particle (0, W), where the
/// roller line x = 0 meets the free edge y = W.
///
/// Collocated rows (one per boundary particle, N_I(X_J)) cannot carry the
/// uniform reaction: Σ_J μ_J N_I(X_J) would have to equal ∫ N_I ds for
/// every I whose support reaches the line, more conditions than rows. The
/// error sits where the line ends and does not fall with h (measured
/// σ_yy/S = −0.0074 at h = 1, 0.5, 0.25 mm, dilation 2; −0.072 at
/// dilation 3; 2×2, 6×6 or 8×8 Gauss and SCNI give the same, so it is not
/// the quadrature). Integrated rows (c_JI = ∫ψ_J N_I ds / ∫ψ_J ds) do:
/// measured −1e-5.
#[test]
fn belytschko_lu_gu_1994_integrated_multipliers_pass_the_patch_test_at_a_free_corner() {
    let geometry = format!(
        "shape = {{ kind = \"polygon\", vertices = [[0.0, 0.0], [{HL:e}, 0.0], [{HL:e}, {HW:e}], [0.0, {HW:e}]] }}\nsymmetry = [ {{ point = [0.0, 0.0], normal = [0.0, -1.0] }}, {{ point = [0.0, 0.0], normal = [-1.0, 0.0] }} ]"
    );
    let boundary = format!(
        "[[boundary]]\nkind = \"traction\"\nsegment = [[{HL:e}, 0.0], [{HL:e}, {HW:e}]]\ntraction = [{S:e}, 0.0]"
    );
    let mut collocated = Vec::new();
    for h in [1.0e-3, 0.5e-3] {
        let c = solve_with(&geometry, &boundary, h, "gauss", 3, "regular", "");
        let i = solve_with(
            &geometry,
            &boundary,
            h,
            "gauss",
            3,
            "regular",
            "constraints = \"integrated\"",
        );
        eprintln!(
            "patch at the free corner, h = {h:e}: σ_yy/S collocated {:+.3e}, integrated {:+.3e}; σ_xx/S there {:.6} / {:.6}",
            c.edge_normal, i.edge_normal, c.kt, i.kt
        );
        // 1e-4 of S: the rest is the quadrature of the MLS functions (3×3
        // Gauss; the traction's two-point rule) near the loaded end, which a
        // consistent method keeps at this size (measured 1e-5).
        assert!(i.edge_normal.abs() < 1e-4, "integrated: {i:?}");
        assert!((i.kt - 1.0).abs() < 1e-3, "integrated: {i:?}");
        collocated.push(c.edge_normal.abs());
    }
    // The defect the integrated rows remove: present (> 0.3% of S) and not
    // falling with h (ratio > 0.8), so the test fails if the integrated
    // rows fell back to collocation.
    assert!(collocated.iter().all(|&e| e > 3e-3), "{collocated:?}");
    assert!(collocated[1] > 0.8 * collocated[0], "{collocated:?}");
}

/// The accurate configuration with the variationally consistent
/// correction instead of the 3×3 rule.
const ACCURATE_VCI_2X2: &str = "basis = \"quadratic\"\ndilation = 3.0\nconstraints = \"integrated\"\nvisibility = \"cracks\"\nmass = \"consistent\"\ncorrection = \"variational\"";

/// Quadratic basis with variationally consistent integration (Chen,
/// Hillman & Rüter 2013) on Gauss 2×2, regular particles, h = a/5 … a/40.
/// Without the correction 2×2 does not converge (3.331, 3.368, 3.227,
/// 3.298 and 2.9% on the arc at a/40; refused since). Measured: σ_xx/S =
/// 3.308, 3.304, 3.265, 3.262 (+2.1, +2.0, +0.8, +0.7%); max |σ_rr|/S on
/// the arc 0.181, 0.072, 0.022, 0.0069 (orders 1.3, 1.7, 1.7).
#[test]
fn kirsch_howland_plate_with_hole_quadratic_vci_2x2_regular() {
    assert_accurate(&accurate_study_with(2, "regular", ACCURATE_VCI_2X2));
}

/// As above on unstructured particles (without the correction: 8.1% on
/// the arc at a/40). Measured: σ_xx/S = 3.107, 3.207, 3.228, 3.254 (−4.1,
/// −1.0, −0.4, +0.5%); max |σ_rr|/S on the arc 0.224, 0.070, 0.032,
/// 0.0090 (orders 1.7, 1.1, 1.8).
#[test]
fn kirsch_howland_plate_with_hole_quadratic_vci_2x2_unstructured() {
    assert_accurate(&accurate_study_with(2, "unstructured", ACCURATE_VCI_2X2));
}

/// The linear patch of
/// `belytschko_lu_gu_1994_integrated_multipliers_pass_the_patch_test_at_a_free_corner`
/// (uniform tension S on the quarter strip, integrated constraints) with
/// Gauss 2×2: variationally consistent integration (Chen, Hillman & Rüter
/// 2013, IJNME 95:387) makes the rule satisfy Σ_g ∇̃N_I w_g = Σ_b N_I n w_b
/// for every particle, so the exact uniform field is the discrete
/// solution. Measured at h = 1 mm, σ_xx/S − 1 at (0, a) and σ_yy/S at the
/// free corner: linear basis uncorrected −3.8e-3 / 1.9e-4 (regular) and
/// −3.4e-2 / −1.6e-3 (unstructured); corrected 1.3e-6 / 2.0e-5 and
/// 3.3e-6 / −3.4e-7; quadratic basis (dilation 3) corrected −5.3e-6 /
/// 1.9e-4 and 4.5e-5 / 5.7e-6.
#[test]
fn chen_hillman_ruter_2013_vci_passes_the_patch_test_with_gauss_2x2() {
    let geometry = format!(
        "shape = {{ kind = \"polygon\", vertices = [[0.0, 0.0], [{HL:e}, 0.0], [{HL:e}, {HW:e}], [0.0, {HW:e}]] }}\nsymmetry = [ {{ point = [0.0, 0.0], normal = [0.0, -1.0] }}, {{ point = [0.0, 0.0], normal = [-1.0, 0.0] }} ]"
    );
    let boundary = format!(
        "[[boundary]]\nkind = \"traction\"\nsegment = [[{HL:e}, 0.0], [{HL:e}, {HW:e}]]\ntraction = [{S:e}, 0.0]"
    );
    let integrated = "constraints = \"integrated\"";
    let corrected = "constraints = \"integrated\"\ncorrection = \"variational\"";
    let quadratic = "basis = \"quadratic\"\ndilation = 3.0\nconstraints = \"integrated\"\nmass = \"consistent\"\ncorrection = \"variational\"";
    for arr in ["regular", "unstructured"] {
        let plain = solve_with(&geometry, &boundary, 1.0e-3, "gauss", 2, arr, integrated);
        eprintln!(
            "patch, 2x2 {arr}, linear uncorrected: σ_xx/S − 1 = {:+.2e}, σ_yy/S at the free corner {:+.2e}",
            plain.kt - 1.0,
            plain.edge_normal
        );
        for (name, config) in [("linear", corrected), ("quadratic", quadratic)] {
            let m = solve_with(&geometry, &boundary, 1.0e-3, "gauss", 2, arr, config);
            eprintln!(
                "patch, 2x2 {arr}, {name} corrected: σ_xx/S − 1 = {:+.2e}, σ_yy/S at the free corner {:+.2e}",
                m.kt - 1.0,
                m.edge_normal
            );
            // The identity holds to round-off for the domain and boundary
            // sums the correction uses; what is left is the difference of
            // two boundary rules of the same order on the roller lines
            // (the integrated rows integrate between particle pairs, the
            // correction along whole edges): measured 1e-6 … 2e-4, against
            // 4e-3 … 3e-2 uncorrected.
            assert!((m.kt - 1.0).abs() < 1e-4, "{name} {arr}: {m:?}");
            assert!(m.edge_normal.abs() < 5e-4, "{name} {arr}: {m:?}");
        }
        // The defect the correction removes is there without it (> 0.2%).
        assert!((plain.kt - 1.0).abs() > 2e-3, "{arr}: {plain:?}");
    }
}
