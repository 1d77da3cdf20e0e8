//! Speed against accuracy of the integration scheme and the mass matrix on
//! the d'Alembert wave strip (`cpm::verification::wave_strip`): relative L2
//! error of the velocity, wave-speed error, loop wall time and cost per
//! particle-step, at three spacings. Run with
//! `cargo bench --bench tradeoff`; the table goes into docs/performance.md.

use cpm::verification::{strip_speed, wave_strip};

fn main() {
    println!("Integration consistency (interior force of a linear field, over |P| h):\n");
    println!("| integration | residual |");
    println!("|---|---|");
    for (name, d) in [
        ("Gauss 1x1", "gauss_order = 1"),
        ("Gauss 2x2", "gauss_order = 2"),
        ("Gauss 3x3", "gauss_order = 3"),
        ("Gauss 4x4", "gauss_order = 4"),
        ("Gauss 6x6", "gauss_order = 6"),
        ("Gauss 2x2, corrected", "correction = \"variational\""),
        ("nodal (SCNI)", "integration = \"nodal\""),
    ] {
        println!(
            "| {name} | {:.2e} |",
            cpm::verification::patch(d, "unstructured").residual
        );
    }
    println!();
    let schemes = [
        ("Gauss 2x2", "integration = \"gauss\"\ngauss_order = 2"),
        ("Gauss 3x3", "integration = \"gauss\"\ngauss_order = 3"),
        (
            "Gauss 2x2, corrected",
            "integration = \"gauss\"\ngauss_order = 2\ncorrection = \"variational\"",
        ),
        ("nodal (SCNI)", "integration = \"nodal\""),
    ];
    let c = strip_speed();
    println!("| integration | mass | h [mm] | particles | steps | L2 error | speed error | loop [s] | ns per particle-step |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, integ) in schemes {
        for mass in ["lumped", "consistent"] {
            for h in [2.0e-3, 1.0e-3, 0.5e-3] {
                let disc = format!("{integ}\nmass = \"{mass}\"");
                match wave_strip(h, &disc) {
                    Ok(r) => println!(
                        "| {name} | {mass} | {:.1} | {} | {} | {:.3e} | {:+.3}% | {:.3} | {:.0} |",
                        h * 1e3,
                        r.particles,
                        r.steps,
                        r.l2,
                        100.0 * (r.probe_speed / c - 1.0),
                        r.seconds,
                        r.seconds * 1e9 / (r.steps as f64 * r.particles as f64)
                    ),
                    Err(e) => println!(
                        "| {name} | {mass} | {:.1} | – | – | failed: {e} | | | |",
                        h * 1e3
                    ),
                }
            }
        }
    }
}
