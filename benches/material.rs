//! Cost of one material update (return map), with and without the exact
//! consistent tangent: `cargo bench --bench material`. Prints Markdown
//! tables for docs/performance.md; the constants are the illustrative
//! Johnson–Cook set of problems/materials.toml.
//!
//! The plane-strain Johnson–Cook rows time the specialised path
//! (`Material::update`, what the solver runs) and the reference route
//! through the 3D core (`update_plane_via_3d`, the code `Material::update`
//! ran before the specialisation) in the same process, interleaved: five
//! rounds of (reference, fast), best of each, so both see the same machine.

use std::hint::black_box;
use std::time::Instant;

use cpm::material::johnson_cook::State3;
use cpm::material::{
    fd_tangent, JohnsonCook, JohnsonCookFlow, Material, NeoHookean, PointInput, FD_TANGENT_STEP,
};

const T_ROOM: f64 = 293.0;

/// ns per call of `f` over `n` calls.
fn ns(n: usize, f: &mut dyn FnMut()) -> f64 {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed().as_nanos() as f64 / n as f64
}

fn main() {
    let flow = JohnsonCookFlow {
        a: 1.5e9,
        b: 0.5e9,
        n: 0.3,
        c: 0.015,
        m: 1.0,
        ref_rate: 1.0,
        t_room: T_ROOM,
        t_melt: 1800.0,
    };
    let m = JohnsonCook::new(8000.0, 190e9, 0.3, flow).expect("valid constants");
    // With in-step heating (κ = β/(ρ c_p) of the Kalthoff scene) and m ≠ 1.
    let mut m_heat = m.clone();
    m_heat.heating = 0.9 / (8000.0 * 445.0);
    m_heat.flow.m = 0.8;
    let mut h0 = vec![0.0; 5];
    m.init_history(&mut h0);
    let pin = |f: [f64; 4], dt: f64, t: f64| PointInput {
        f,
        dt,
        temperature: Some(t),
    };
    // A prestrained point as in the yielding plate (benches/peers): a
    // uniaxial plane-strain pull to ε̄ᵖ ≈ 0.02 in steps of the plate's
    // Δt ≈ 1.4e-7 s at ~300 /s, then one more such step (Δε̄ᵖ ≈ 4e-5,
    // ε̇* ≈ 300, on the rate branch).
    let dt_plate = 1.4e-7;
    let de = 300.0 * dt_plate;
    let mut h_pre = h0.clone();
    let mut hn = vec![0.0; 5];
    let mut ex: f64 = 0.0;
    while JohnsonCook::eqps(&h_pre) < 0.02 {
        ex += de;
        let f = [ex.exp(), 0.0, 0.0, 1.0];
        m.update(&pin(f, dt_plate, T_ROOM), &h_pre, &mut hn)
            .expect("prestrain");
        h_pre.copy_from_slice(&hn);
    }
    let f_next = [(ex + de).exp(), 0.0, 0.0, 1.0];
    let (s, c) = 0.4_f64.sin_cos();
    let rot = |f: [f64; 4]| {
        [
            c * f[0] - s * f[2],
            c * f[1] - s * f[3],
            s * f[0] + c * f[2],
            s * f[1] + c * f[3],
        ]
    };
    let cases: Vec<(&str, &JohnsonCook, PointInput, Vec<f64>)> = vec![
        (
            "elastic",
            &m,
            pin([1.001, 0.0005, 0.0002, 0.9995], 1e-6, T_ROOM),
            h0.clone(),
        ),
        (
            "plastic from virgin (rate branch)",
            &m,
            pin([1.03, 0.02, 0.0, 0.975], 1e-6, T_ROOM),
            h0.clone(),
        ),
        (
            "plastic, prestrained ε̄ᵖ 0.02, plate step (rate branch), rotated",
            &m,
            pin(rot(f_next), dt_plate, T_ROOM),
            h_pre.clone(),
        ),
        (
            "plastic, prestrained, quasi-static (Δt = 0)",
            &m,
            pin(f_next, 0.0, T_ROOM),
            h_pre.clone(),
        ),
        (
            "plastic, prestrained, heating κ > 0, m = 0.8, 600 K",
            &m_heat,
            pin(f_next, dt_plate, 600.0),
            h_pre.clone(),
        ),
        (
            "elastic unloading, prestrained",
            &m,
            pin([ex.exp() - 1e-3, 0.0, 0.0, 1.0], dt_plate, T_ROOM),
            h_pre.clone(),
        ),
    ];
    let n = 200_000;
    println!("Plane-strain Johnson–Cook point update: reference (3D core, F₃₃ = 1) vs specialised path, interleaved, best of 5 rounds of {n} calls:\n");
    println!("| state | Δε̄ᵖ | reference [ns] | fast [ns] | ratio | reference + tangent [ns] | fast + tangent [ns] | ratio |");
    println!("|---|---|---|---|---|---|---|---|");
    for (label, mm, input, h) in &cases {
        let mut hn = vec![0.0; 5];
        mm.update(input, h, &mut hn).expect("the case runs");
        let dg = JohnsonCook::eqps(&hn) - JohnsonCook::eqps(h);
        let mut best = [f64::INFINITY; 4];
        let mut calls: [Box<dyn FnMut()>; 4] = [
            Box::new(|| {
                let mut hn = [0.0; 5];
                black_box(mm.update_plane_via_3d(black_box(input), h, &mut hn).ok());
            }),
            Box::new(|| {
                let mut hn = [0.0; 5];
                black_box(mm.update(black_box(input), h, &mut hn).ok());
            }),
            Box::new(|| {
                let mut hn = [0.0; 5];
                black_box(
                    mm.update_plane_with_tangent_via_3d(black_box(input), h, &mut hn, false)
                        .ok(),
                );
            }),
            Box::new(|| {
                let mut hn = [0.0; 5];
                black_box(mm.update_with_tangent(black_box(input), h, &mut hn).ok());
            }),
        ];
        for f in calls.iter_mut() {
            ns(1000, f.as_mut());
        }
        for _ in 0..5 {
            for (b, f) in best.iter_mut().zip(calls.iter_mut()) {
                *b = b.min(ns(n, f.as_mut()));
            }
        }
        println!(
            "| {label} | {dg:.2e} | {:.0} | {:.0} | {:.2} | {:.0} | {:.0} | {:.2} |",
            best[0],
            best[1],
            best[0] / best[1],
            best[2],
            best[3],
            best[2] / best[3]
        );
    }
    println!();

    let el = pin([1.001, 0.0005, 0.0002, 0.9995], 1e-6, T_ROOM);
    let pl = pin([1.03, 0.02, 0.0, 0.975], 1e-6, T_ROOM);
    println!("| call | ns per call (best of 3) |");
    println!("|---|---|");
    let time = |label: &str, f: &mut dyn FnMut()| {
        ns(1000, f);
        let best = (0..3).map(|_| ns(n, f)).fold(f64::INFINITY, f64::min);
        println!("| {label} | {best:.0} |");
    };
    time(
        "Johnson–Cook plane strain, plastic + finite-difference tangent",
        &mut || {
            black_box(fd_tangent(&m, black_box(&pl), &h0, FD_TANGENT_STEP).ok());
        },
    );
    let f3 = [
        [1.03, 0.02, 0.01],
        [0.015, 0.975, -0.01],
        [0.0, 0.005, 0.99],
    ];
    let s = State3::default();
    time("Johnson–Cook 3D, plastic", &mut || {
        black_box(m.update3(black_box(&f3), 1e-6, T_ROOM, &s).ok());
    });
    time("Johnson–Cook 3D, plastic + exact tangent", &mut || {
        black_box(
            m.update3_with_tangent(black_box(&f3), 1e-6, T_ROOM, &s)
                .ok(),
        );
    });
    let nh = NeoHookean {
        density: 8000.0,
        lambda: 1.1e11,
        mu: 7.3e10,
    };
    time("neo-Hookean", &mut || {
        black_box(nh.update(black_box(&el), &[], &mut []).ok());
    });
}
