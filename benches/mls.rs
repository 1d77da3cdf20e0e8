//! Cost of one MLS shape-function row (neighbour walk, weights, the 3×3
//! moment matrix and its inverse — 6×6 and its Cholesky factor with the
//! quadratic basis — N and ∇N): `cargo bench --bench mls`.
//! One thread, `shape_row` called for every point of a 2×2 Gauss rule on a
//! regular 200 × 200 particle grid, best of five rounds; the set-up cost
//! that `build_table` spreads over the threads.

use std::hint::black_box;
use std::time::Instant;

use cpm::discretization::mls::ShapeRow;
use cpm::discretization::{shape_row, Basis, CellGrid, MlsParams, SupportShape, Unobstructed};

fn main() {
    let n = 200;
    let h = 1e-3;
    let particles: Vec<[f64; 2]> = (0..n * n)
        .map(|k| [(k % n) as f64 * h, (k / n) as f64 * h])
        .collect();
    // 2×2 Gauss points in every cell between particles.
    let g = 0.5 / 3f64.sqrt();
    let mut points = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            for (a, b) in [(-g, -g), (g, -g), (-g, g), (g, g)] {
                points.push([(i as f64 + 0.5 + a) * h, (j as f64 + 0.5 + b) * h]);
            }
        }
    }
    println!(
        "| support | basis | ρ / h | points | mean entries per row | ns per row (best of 5) |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, shape, dil, basis) in [
        ("circular", SupportShape::Circular, 1.6, Basis::Linear),
        ("circular", SupportShape::Circular, 2.0, Basis::Linear),
        ("circular", SupportShape::Circular, 2.5, Basis::Linear),
        ("circular", SupportShape::Circular, 3.0, Basis::Linear),
        ("circular", SupportShape::Circular, 3.0, Basis::Quadratic),
        ("rectangular", SupportShape::Rectangular, 1.6, Basis::Linear),
    ] {
        let params = MlsParams {
            shape,
            rho: dil * h,
            basis,
        };
        let grid = CellGrid::new(&particles, params.rho);
        let mut row = ShapeRow::new();
        let mut best = f64::INFINITY;
        let mut entries = 0usize;
        for _ in 0..5 {
            entries = 0;
            let t0 = Instant::now();
            for &x in &points {
                shape_row(
                    black_box(x),
                    &particles,
                    &grid,
                    params,
                    &Unobstructed,
                    &mut row,
                )
                .expect("regular grid");
                entries += row.len();
                black_box(&row);
            }
            best = best.min(t0.elapsed().as_nanos() as f64 / points.len() as f64);
        }
        println!(
            "| {name} | {basis:?} | {dil} | {} | {:.1} | {best:.1} |",
            points.len(),
            entries as f64 / points.len() as f64
        );
    }
}
