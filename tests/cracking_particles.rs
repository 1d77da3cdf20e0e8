//! The cracked-particle enrichment (src/fracture/cracks.rs): a strip with a
//! pre-crack across its middle, pulled apart from both ends. Without the
//! crack the two tension waves from the ends meet in the middle and double
//! the stress there; with it the crack faces are free, each half is pulled
//! on its own, and the stress next to the crack stays near zero: a crack
//! without cohesion transmits no traction.

use cpm::problem::schema::Problem;

fn strip(cracked: bool) -> Problem {
    let crack = if cracked {
        "[fracture]\ninitial_cracks = [{ segment = [[0.02, -0.001], [0.02, 0.011]] }]\n"
    } else {
        ""
    };
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.04, 0.01] }}
[particles]
spacing = 1.0e-3
arrangement = "regular"
[discretization]
mass = "lumped"
[material]
model = "neo_hookean"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.0], [0.0, 0.01]]
velocity = [-1.0, 0.0]
components = "x"
ramp_time = 1.0e-6
[[boundary]]
kind = "velocity"
segment = [[0.04, 0.0], [0.04, 0.01]]
velocity = [1.0, 0.0]
components = "x"
ramp_time = 1.0e-6
{crack}
[time]
end = 7.0e-6
safety = 0.8
"#
    );
    cpm::problem::parse(&text, "strip.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// The mean σ_xx over the band |x − 20 mm| < 1 mm (the force carried
/// across the middle per unit height, Σ w σ_xx / Σ w), and the largest
/// |σ_xx| in the band.
fn stress_near_middle(s: &cpm::time::Explicit) -> (f64, f64) {
    let (mut f, mut a, mut max) = (0.0, 0.0, 0.0f64);
    for ((x, w), o) in s
        .model
        .rule
        .points
        .iter()
        .zip(&s.model.rule.weights)
        .zip(&s.state.points.out)
    {
        if (x[0] - 0.02).abs() < 1e-3 {
            f += w * o.cauchy[0];
            a += w;
            max = max.max(o.cauchy[0].abs());
        }
    }
    (f / a, max)
}

#[test]
fn pre_cracked_strip_pulled_apart_carries_no_traction_across_the_crack() {
    let intact = cpm::verification::run_to_end(&strip(false));
    let cracked = cpm::verification::run_to_end(&strip(true));
    let nc = cracked.model.cracks.as_ref().map_or(0, |c| c.len());
    let ((si, mi), (sc, mc)) = (stress_near_middle(&intact), stress_near_middle(&cracked));
    let balance = |s: &cpm::time::Explicit| s.state.energies.balance() / s.energy_scale();
    eprintln!(
        "{nc} cracked particles; mean σxx within 1 mm of the middle: intact {si:.3e} Pa, cracked {sc:.3e} Pa (max |σxx| {mi:.3e}, {mc:.3e}); energy balance intact {:.2e}, cracked {:.2e}",
        balance(&intact),
        balance(&cracked)
    );
    assert_eq!(nc, 11, "one column of particles on the crack");
    // ρ c v = 45 MPa per wave; two meet in the intact middle.
    assert!(si > 7e7, "the intact strip is loaded in the middle: {si:e}");
    // The crack carries no traction: what is left is the dispersive tail of
    // the unloading wave reflected by the free faces (a few % of ρ c v).
    // Measured 1.1% of the intact value (max |σxx| in the band 7% of the
    // intact one); asserted 5%.
    assert!(sc.abs() < 0.05 * si, "cracked {sc:e} against intact {si:e}");
    // The lumped enriched mass keeps the energy balanced (1% band, as the
    // intact run's).
    assert!(balance(&cracked).abs() < 0.01);
    assert!(
        cracked.state.crack_state.q.iter().all(|q| q[0] > 0.0),
        "the crack opens"
    );
}
