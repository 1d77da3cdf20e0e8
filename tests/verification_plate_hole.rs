//! Plate with a circular hole under remote uniaxial tension (scratch harness).

use std::f64::consts::FRAC_PI_2;

const A: f64 = 5.0e-3;
/// Half-width (across the load) and half-length (along it).
const HW: f64 = 20.0e-3;
const HL: f64 = 40.0e-3;
const S: f64 = 1.0e6;
const E: f64 = 200.0e9;
const NU: f64 = 0.3;

struct Result {
    kt: f64,
    radial_top: f64,
    radial_max: f64,
    n: usize,
}

fn quarter(arc_chords: usize) -> Vec<[f64; 2]> {
    let mut v = vec![[A, 0.0], [HL, 0.0], [HL, HW], [0.0, HW], [0.0, A]];
    for k in 1..arc_chords {
        let t = FRAC_PI_2 * (1.0 - k as f64 / arc_chords as f64);
        v.push([A * t.cos(), A * t.sin()]);
    }
    v
}

fn run(h: f64, integration: &str, order: usize, arrangement: &str, arc_chords: usize) -> Result {
    let cf: f64 = std::env::var("CF")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.0);
    let verts: Vec<String> = quarter(arc_chords)
        .iter()
        .map(|p| format!("[{:.17e}, {:.17e}]", p[0], p[1]))
        .collect();
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "polygon", vertices = [{}] }}
symmetry = [ {{ point = [0.0, 0.0], normal = [0.0, -1.0] }}, {{ point = [0.0, 0.0], normal = [-1.0, 0.0] }} ]
[particles]
spacing = {h:e}
arrangement = "{arrangement}"
seed = 7
[discretization]
integration = "{integration}"
gauss_order = {order}
cell_factor = {cf}
mass = "lumped"
[material]
model = "saint_venant_kirchhoff"
density = 7800.0
youngs_modulus = {E:e}
poisson_ratio = {NU}
[[boundary]]
kind = "traction"
segment = [[{HL:e}, 0.0], [{HL:e}, {HW:e}]]
traction = [{S:e}, 0.0]
[quasi_static]
load_steps = 1
only = true
[time]
end = 1.0e-6
"#,
        verts.join(", ")
    );
    let p = cpm::problem::parse(&text, "plate_hole.toml").expect("valid scene");
    let q = p.quasi_static.clone().unwrap();
    let (model, _) = cpm::scene::build(&p, false).expect("scene builds");
    let pre = cpm::run::quasi_static_phase(&q, model, |_| {}).expect("converges");
    let m = &pre.model;
    let n = m.n();
    let v = vec![[0.0; 2]; n];
    let snap = cpm::run::snapshot(m, &pre.u, &v, &[]);
    let sig = |j: usize| {
        let s = &snap.stress[9 * j..9 * j + 9];
        [s[0], s[4], s[1]]
    };
    let top = (0..n)
        .min_by(|&i, &j| {
            let d = |k: usize| (m.particles[k][0]).abs() + (m.particles[k][1] - A).abs();
            d(i).total_cmp(&d(j))
        })
        .unwrap();
    let s = sig(top);
    let mut radial_max: f64 = 0.0;
    for j in 0..n {
        let x = m.particles[j];
        let r = x[0].hypot(x[1]);
        if (r - A).abs() < 1e-3 * A {
            let (c, sn) = (x[0] / r, x[1] / r);
            let s = sig(j);
            let srr = c * c * s[0] + sn * sn * s[1] + 2.0 * c * sn * s[2];
            radial_max = radial_max.max(srr.abs() / S);
        }
    }
    Result {
        kt: s[0] / S,
        radial_top: s[1] / S,
        radial_max,
        n,
    }
}

#[test]
#[ignore]
fn scratch() {
    let integ = std::env::var("INTEG").unwrap_or("gauss".into());
    let order: usize = std::env::var("ORDER")
        .map(|s| s.parse().unwrap())
        .unwrap_or(2);
    let arr = std::env::var("ARR").unwrap_or("regular".into());
    let hs: Vec<f64> = std::env::var("HS")
        .unwrap_or("1e-3,5e-4,2.5e-4".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    for h in hs {
        let chords: usize = std::env::var("CHORDS")
            .map(|s| s.parse().unwrap())
            .unwrap_or(((FRAC_PI_2 * A / h).ceil() as usize).max(2));
        let t = std::time::Instant::now();
        let r = run(h, &integ, order, &arr, chords);
        eprintln!(
            "{integ} {order} {arr} h={h:e} chords={chords} n={} kt={:.4} srr_top={:.4} srr_max={:.4} ({:.1}s)",
            r.n,
            r.kt,
            r.radial_top,
            r.radial_max,
            t.elapsed().as_secs_f64()
        );
    }
}
