//! Linear patch test (Belytschko, Lu & Gu 1994; for nodal integration Chen,
//! Wu, Yoon & You 2001), built by `cpm::verification::patch`: a linear
//! displacement u = a + B X on an unstructured arrangement gives the constant
//! stress P(I + B) at every integration point, for both schemes. With SCNI
//! the integration constraint also holds, so the internal force vanishes at
//! every particle whose support does not reach the boundary; with Gauss
//! quadrature it does not, but falls with the quadrature order.

use cpm::verification::patch;

fn constant_stress(disc: &str, arrangement: &str) -> f64 {
    let r = patch(disc, arrangement);
    eprintln!(
        "{disc} / {arrangement}: {} points, stress error {:.3e}, interior residual {:.3e} of |P| h",
        r.points, r.stress_error, r.residual
    );
    // 1e-8 (the requirement): F is reproduced to ~1e-13 (MLS consistency,
    // see verification_mls) and P amplifies it by E/|P| ~ 1e3 at most.
    assert!(
        r.stress_error < 1e-8,
        "{disc}/{arrangement}: stress not constant: {:.3e}",
        r.stress_error
    );
    r.residual
}

#[test]
fn chen_2001_patch_test_nodal_unstructured() {
    let res = constant_stress("integration = \"nodal\"", "unstructured");
    // SCNI satisfies the integration constraint exactly: round-off of sums
    // of ~50 edge terms of size |P| h: 1e-12.
    assert!(
        res < 1e-12,
        "SCNI integration constraint violated: {res:.3e}"
    );
}

#[test]
fn chen_2001_patch_test_nodal_jittered() {
    let res = constant_stress("integration = \"nodal\"", "jittered");
    assert!(
        res < 1e-12,
        "SCNI integration constraint violated: {res:.3e}"
    );
}

#[test]
fn belytschko_1994_patch_test_gauss_unstructured() {
    constant_stress("integration = \"gauss\"", "unstructured");
}

#[test]
fn belytschko_1994_patch_test_gauss_regular() {
    let res = constant_stress("integration = \"gauss\"", "regular");
    // On a lattice aligned with the cells the MLS functions are symmetric
    // and the residual cancels to round-off.
    assert!(res < 1e-12, "{res:.3e}");
}

/// Gauss quadrature does not satisfy the integration constraint on an
/// unstructured set (Dolbow & Belytschko 1999): the interior residual must
/// fall with the order, by at least 50× from 2×2 to 6×6 (measured 170×).
#[test]
fn dolbow_1999_gauss_integration_error_falls_with_order() {
    let r: Vec<f64> = [2, 3, 4, 6]
        .iter()
        .map(|o| patch(&format!("gauss_order = {o}"), "unstructured").residual)
        .collect();
    eprintln!("Gauss 2x2, 3x3, 4x4, 6x6 residuals: {r:?}");
    assert!(r.windows(2).all(|w| w[1] < w[0]), "{r:?}");
    assert!(r[3] < r[0] / 50.0, "{r:?}");
}

/// Variationally consistent integration (Chen, Hillman & Rüter 2013,
/// IJNME 95:387; `discretization.correction = "variational"`): the
/// corrected test gradients satisfy Σ_g ∇̃N_I w_g = Σ_b N_I n w_b for every
/// particle, so on the same unstructured patch the interior residual of
/// Gauss 2×2 falls from about 10% of |P| h to round-off, as SCNI's.
#[test]
fn chen_hillman_ruter_2013_patch_test_gauss_2x2_corrected_unstructured() {
    let plain = constant_stress("integration = \"gauss\"", "unstructured");
    let res = constant_stress(
        "integration = \"gauss\"\ncorrection = \"variational\"",
        "unstructured",
    );
    eprintln!("Gauss 2x2 interior residual: plain {plain:.3e}, corrected {res:.3e} of |P| h");
    // Round-off of sums of ~50 terms of size |P| h (with the correction's
    // own 1×1 solves): 1e-12, as SCNI's bound.
    assert!(res < 1e-12, "corrected residual {res:.3e}");
    // The defect is there without the correction (measured 1.0e-1).
    assert!(plain > 1e-2, "plain residual {plain:.3e}");
}
