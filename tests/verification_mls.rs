//! MLS consistency (Belytschko, Lu & Gu 1994, EFG): with a linear basis the
//! shape functions reproduce linear fields exactly, so at any point
//! Σ N_I = 1, Σ N_I X_I = X, Σ ∇N_I = 0, Σ X_I ⊗ ∇N_I = I — also next to a
//! notch, where the visibility criterion removes particles from supports.

mod common;

use cpm::discretization::{build_table, CellGrid, MlsParams, SupportShape};
use cpm::geometry::{generate_particles, Arrangement, Domain, Notch};

fn plate() -> Domain {
    Domain::new(
        vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]],
        vec![Notch::new([0.0, 0.025], [1.0, 0.0], 0.05, 0.0003)],
        vec![],
        1e-3,
    )
    .unwrap()
}

/// Evaluation points: all particles plus an offset lattice (notch faces
/// and tip included).
fn evaluation_points(dom: &Domain, particles: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts = particles.to_vec();
    for i in 0..97 {
        for j in 0..97 {
            let x = [0.0007 + i as f64 * 0.00102, 0.0004 + j as f64 * 0.00103];
            if dom.contains(x) {
                pts.push(x);
            }
        }
    }
    pts
}

fn check(arrangement: Arrangement, shape: SupportShape) {
    let dom = plate();
    let h = 1e-3;
    let set = generate_particles(&dom, h, &arrangement).unwrap();
    let params = MlsParams {
        shape,
        rho: 2.0 * h,
        basis: Default::default(),
    };
    let grid = CellGrid::new(&set.positions, params.rho);
    let pts = evaluation_points(&dom, &set.positions);
    let t = build_table(&pts, &set.positions, &grid, params, &dom).unwrap();
    let mut worst = [0.0f64; 4];
    for (g, x) in pts.iter().enumerate() {
        let (mut s, mut sx, mut sg, mut sxg) = (0.0, [0.0; 2], [0.0; 2], [[0.0; 2]; 2]);
        for e in t.range(g) {
            let xi = set.positions[t.index[e] as usize];
            let (n, dn) = (t.n[e], t.grad[e]);
            s += n;
            sx[0] += n * xi[0];
            sx[1] += n * xi[1];
            sg[0] += dn[0];
            sg[1] += dn[1];
            for a in 0..2 {
                for b in 0..2 {
                    sxg[a][b] += xi[a] * dn[b];
                }
            }
        }
        worst[0] = worst[0].max((s - 1.0).abs());
        // Relative to the plate size (0.1 m): the origin is a particle.
        worst[1] = worst[1].max(common::norm([sx[0] - x[0], sx[1] - x[1]]) / 0.1);
        // Gradients scale as 1/ρ: Σ∇N relative to 1/ρ.
        worst[2] = worst[2].max(common::norm(sg) * params.rho);
        let id = (sxg[0][0] - 1.0)
            .abs()
            .max(sxg[0][1].abs())
            .max(sxg[1][0].abs())
            .max((sxg[1][1] - 1.0).abs());
        worst[3] = worst[3].max(id);
    }
    eprintln!(
        "{arrangement:?} {shape:?}: {} points, worst errors {worst:?}",
        pts.len()
    );
    // 1e-12: the moment matrix is solved in shifted, ρ-scaled coordinates with
    // condition number ~1e2, and sums run over ~10 terms: round-off ~1e-14.
    assert!(worst[0] < 1e-12, "partition of unity {:.3e}", worst[0]);
    assert!(worst[1] < 1e-12, "linear reproduction {:.3e}", worst[1]);
    // Derivatives lose one more factor of the condition number: 1e-11.
    assert!(worst[2] < 1e-11, "Σ∇N = 0 violated by {:.3e}", worst[2]);
    assert!(
        worst[3] < 1e-11,
        "Σ X ⊗ ∇N = I violated by {:.3e}",
        worst[3]
    );
}

#[test]
fn belytschko_1994_linear_consistency_regular() {
    check(Arrangement::Regular, SupportShape::Circular);
}

#[test]
fn belytschko_1994_linear_consistency_unstructured() {
    check(
        Arrangement::Unstructured { seed: 3 },
        SupportShape::Circular,
    );
}

#[test]
fn belytschko_1994_linear_consistency_rectangular_supports() {
    check(
        Arrangement::Jittered {
            amplitude: 0.3,
            seed: 5,
        },
        SupportShape::Rectangular,
    );
}

#[test]
fn gradients_match_finite_differences_of_the_values() {
    // ∇N against central differences of N (step 1e-7 ρ; truncation 1e-14 ρ⁻¹,
    // round-off 1e-16/1e-7 relative): agreement to 1e-6 of 1/ρ, away from the
    // notch so that no support changes within the step.
    let dom = Domain::new(
        vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]],
        vec![],
        vec![],
        1e-3,
    )
    .unwrap();
    let set = generate_particles(&dom, 1e-3, &Arrangement::Unstructured { seed: 11 }).unwrap();
    let params = MlsParams {
        shape: SupportShape::Circular,
        rho: 2.2e-3,
        basis: Default::default(),
    };
    let grid = CellGrid::new(&set.positions, params.rho);
    let x = [0.0043, 0.0057];
    let d = 1e-7 * params.rho;
    let pts = vec![
        x,
        [x[0] + d, x[1]],
        [x[0] - d, x[1]],
        [x[0], x[1] + d],
        [x[0], x[1] - d],
    ];
    let t = build_table(
        &pts,
        &set.positions,
        &grid,
        params,
        &cpm::discretization::Unobstructed,
    )
    .unwrap();
    let value = |g: usize, k: u32| {
        t.range(g)
            .find(|&e| t.index[e] == k)
            .map(|e| t.n[e])
            .unwrap_or(0.0)
    };
    for e in t.range(0) {
        let k = t.index[e];
        let fd = [
            (value(1, k) - value(2, k)) / (2.0 * d),
            (value(3, k) - value(4, k)) / (2.0 * d),
        ];
        for a in 0..2 {
            assert!(
                (fd[a] - t.grad[e][a]).abs() * params.rho < 1e-6,
                "particle {k}: {fd:?} vs {:?}",
                t.grad[e]
            );
        }
    }
}

/// Quadratic basis: Σ N_I f(X_I) = f(x) and Σ ∇N_I f(X_I) = ∇f(x) for
/// f = 1, x, y, x², xy, y² (in plate-scaled coordinates), at every particle
/// and an offset lattice of an unstructured set, next to the notch too.
#[test]
fn belytschko_1994_quadratic_consistency_unstructured() {
    let dom = plate();
    let h = 1e-3;
    let set = generate_particles(&dom, h, &Arrangement::Unstructured { seed: 3 }).unwrap();
    let params = MlsParams {
        shape: SupportShape::Circular,
        rho: 3.0 * h,
        basis: cpm::discretization::Basis::Quadratic,
    };
    let grid = CellGrid::new(&set.positions, params.rho);
    let pts = evaluation_points(&dom, &set.positions);
    let t = build_table(&pts, &set.positions, &grid, params, &dom).unwrap();
    // f and ∇f in coordinates scaled by the plate size L = 0.1 m.
    let l = 0.1;
    let fs = |x: [f64; 2]| -> [(f64, [f64; 2]); 6] {
        let (u, v) = (x[0] / l, x[1] / l);
        [
            (1.0, [0.0, 0.0]),
            (u, [1.0 / l, 0.0]),
            (v, [0.0, 1.0 / l]),
            (u * u, [2.0 * u / l, 0.0]),
            (u * v, [v / l, u / l]),
            (v * v, [0.0, 2.0 * v / l]),
        ]
    };
    let (mut ev, mut eg) = (0.0f64, 0.0f64);
    for (g, x) in pts.iter().enumerate() {
        let exact = fs(*x);
        for (k, ex) in exact.iter().enumerate() {
            let (mut s, mut sg) = (0.0, [0.0; 2]);
            for e in t.range(g) {
                let fi = fs(set.positions[t.index[e] as usize])[k].0;
                s += t.n[e] * fi;
                sg[0] += t.grad[e][0] * fi;
                sg[1] += t.grad[e][1] * fi;
            }
            ev = ev.max((s - ex.0).abs());
            eg = eg.max(common::norm([sg[0] - ex.1[0], sg[1] - ex.1[1]]) * l);
        }
    }
    eprintln!(
        "quadratic: {} points, worst value {ev:.3e}, gradient {eg:.3e}",
        pts.len()
    );
    // 1e-9: the 6×6 moment matrix in shifted, ρ-scaled coordinates has a
    // condition number ~1e4 (its quadratic rows are of size (h/ρ)² ~ 0.1),
    // sums of ~30 terms: measured 3e-15 (values) and 7e-13 (gradients).
    assert!(ev < 1e-9 && eg < 1e-9, "{ev:e} {eg:e}");
}
