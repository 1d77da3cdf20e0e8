//! Hyperelastic models in plane strain (F₃₃ = 1).

use super::{
    cauchy_from_pk1, det2, mul2, transpose2, Material, MaterialError, PointInput, PointOutput,
    Tangent2,
};

/// Compressible neo-Hookean solid.
///
/// ```text
/// W(F) = μ/2 (I₁ − 3) − μ ln J + λ/2 (ln J)²,   I₁ = tr(FᵀF) + 1 (plane strain)
/// P    = μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ
/// σ_zz = λ ln J / J     (F₃₃ = 1, P₃₃ = μ(1 − 1) + λ ln J)
/// ```
/// At F = I its tangent is the linear elastic one with the same λ, μ.
#[derive(Debug, Clone)]
pub struct NeoHookean {
    /// Reference density [kg/m³].
    pub density: f64,
    /// Lamé λ [Pa].
    pub lambda: f64,
    /// Shear modulus μ [Pa].
    pub mu: f64,
}

impl Material for NeoHookean {
    fn dissipates(&self) -> bool {
        false
    }
    fn density(&self) -> f64 {
        self.density
    }
    fn lame(&self) -> (f64, f64) {
        (self.lambda, self.mu)
    }
    fn name(&self) -> &'static str {
        "neo_hookean"
    }
    fn update(
        &self,
        input: &PointInput,
        _h: &[f64],
        _hn: &mut [f64],
    ) -> Result<PointOutput, MaterialError> {
        let f = input.f;
        let j = det2(&f);
        if j.is_nan() || j <= 0.0 {
            return Err(MaterialError::Inverted { det_f: j });
        }
        let lnj = j.ln();
        // F⁻ᵀ = (1/J) [F22, −F21; −F12, F11]
        let fit = inverse_transpose(&f, j);
        let (l, mu) = (self.lambda, self.mu);
        let p = [
            mu * (f[0] - fit[0]) + l * lnj * fit[0],
            mu * (f[1] - fit[1]) + l * lnj * fit[1],
            mu * (f[2] - fit[2]) + l * lnj * fit[2],
            mu * (f[3] - fit[3]) + l * lnj * fit[3],
        ];
        let i1 = f.iter().map(|x| x * x).sum::<f64>() + 1.0;
        Ok(PointOutput {
            p,
            cauchy: cauchy_from_pk1(&p, &f),
            sigma_zz: l * lnj / j,
            energy_density: 0.5 * mu * (i1 - 3.0) - mu * lnj + 0.5 * l * lnj * lnj,
            plastic_work: 0.0,
        })
    }
    /// Exact tangent (in-plane block; F₃₃ = 1 fixed):
    /// ```text
    /// A_ijkl = μ δ_ik δ_jl + (μ − λ ln J) F⁻ᵀ_il F⁻ᵀ_kj + λ F⁻ᵀ_ij F⁻ᵀ_kl
    /// ```
    /// from dF⁻ᵀ = −F⁻ᵀ dFᵀ F⁻ᵀ and d ln J = F⁻ᵀ : dF.
    fn update_with_tangent(
        &self,
        input: &PointInput,
        h: &[f64],
        hn: &mut [f64],
    ) -> Result<(PointOutput, Tangent2), MaterialError> {
        let out = self.update(input, h, hn)?;
        let f = input.f;
        let j = det2(&f);
        let lnj = j.ln();
        let fit = inverse_transpose(&f, j);
        let (l, mu) = (self.lambda, self.mu);
        let mut a = [[0.0; 4]; 4];
        for i in 0..2 {
            for jj in 0..2 {
                for k in 0..2 {
                    for ll in 0..2 {
                        let d = if i == k && jj == ll { mu } else { 0.0 };
                        a[2 * i + jj][2 * k + ll] = d
                            + (mu - l * lnj) * fit[2 * i + ll] * fit[2 * k + jj]
                            + l * fit[2 * i + jj] * fit[2 * k + ll];
                    }
                }
            }
        }
        Ok((out, a))
    }
}

/// F⁻ᵀ = (1/J) [F22, −F21; −F12, F11] of the in-plane block (one division).
#[inline]
fn inverse_transpose(f: &[f64; 4], j: f64) -> [f64; 4] {
    let r = 1.0 / j;
    [f[3] * r, -f[2] * r, -f[1] * r, f[0] * r]
}

/// Saint Venant–Kirchhoff solid (linear in the Green–Lagrange strain).
///
/// ```text
/// E = ½ (FᵀF − I),  S = λ tr(E) I + 2μ E,  P = F S,  W = λ/2 (tr E)² + μ E:E
/// σ_zz = λ tr(E) / J     (E₃₃ = 0)
/// ```
/// Not robust under strong compression (W does not blow up as J → 0).
#[derive(Debug, Clone)]
pub struct SaintVenantKirchhoff {
    /// Reference density [kg/m³].
    pub density: f64,
    /// Lamé λ [Pa].
    pub lambda: f64,
    /// Shear modulus μ [Pa].
    pub mu: f64,
}

/// Green–Lagrange strain E = ½ (FᵀF − I) (in-plane part; E₃₃ = 0 in plane strain).
#[inline]
pub fn green_lagrange(f: &[f64; 4]) -> [f64; 4] {
    let c = mul2(&transpose2(f), f);
    [
        0.5 * (c[0] - 1.0),
        0.5 * c[1],
        0.5 * c[2],
        0.5 * (c[3] - 1.0),
    ]
}

impl Material for SaintVenantKirchhoff {
    fn dissipates(&self) -> bool {
        false
    }
    fn density(&self) -> f64 {
        self.density
    }
    fn lame(&self) -> (f64, f64) {
        (self.lambda, self.mu)
    }
    fn name(&self) -> &'static str {
        "saint_venant_kirchhoff"
    }
    fn update(
        &self,
        input: &PointInput,
        _h: &[f64],
        _hn: &mut [f64],
    ) -> Result<PointOutput, MaterialError> {
        let f = input.f;
        let j = det2(&f);
        if j.is_nan() || j <= 0.0 {
            return Err(MaterialError::Inverted { det_f: j });
        }
        let e = green_lagrange(&f);
        let tr = e[0] + e[3];
        let (l, mu) = (self.lambda, self.mu);
        let s = [
            l * tr + 2.0 * mu * e[0],
            2.0 * mu * e[1],
            2.0 * mu * e[2],
            l * tr + 2.0 * mu * e[3],
        ];
        let p = mul2(&f, &s);
        let ee: f64 = e.iter().map(|x| x * x).sum();
        Ok(PointOutput {
            p,
            cauchy: cauchy_from_pk1(&p, &f),
            sigma_zz: l * tr / j,
            energy_density: 0.5 * l * tr * tr + mu * ee,
            plastic_work: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P = ∂W/∂F checked by central differences (step 1e-6: truncation 1e-12,
    /// round-off 1e-10 relative to μ); both models.
    #[test]
    fn stress_is_the_energy_derivative() {
        let models: Vec<Box<dyn Material>> = vec![
            Box::new(NeoHookean {
                density: 1.0,
                lambda: 1.3,
                mu: 0.7,
            }),
            Box::new(SaintVenantKirchhoff {
                density: 1.0,
                lambda: 1.3,
                mu: 0.7,
            }),
        ];
        let f = [1.1, 0.2, -0.05, 0.93];
        for m in &models {
            let out = m
                .update(
                    &PointInput {
                        f,
                        dt: 0.0,
                        temperature: None,
                    },
                    &[],
                    &mut [],
                )
                .unwrap();
            for k in 0..4 {
                let h = 1e-6;
                let mut fp = f;
                let mut fm = f;
                fp[k] += h;
                fm[k] -= h;
                let wp = m
                    .update(
                        &PointInput {
                            f: fp,
                            dt: 0.0,
                            temperature: None,
                        },
                        &[],
                        &mut [],
                    )
                    .unwrap()
                    .energy_density;
                let wm = m
                    .update(
                        &PointInput {
                            f: fm,
                            dt: 0.0,
                            temperature: None,
                        },
                        &[],
                        &mut [],
                    )
                    .unwrap()
                    .energy_density;
                let fd = (wp - wm) / (2.0 * h);
                assert!(
                    (fd - out.p[k]).abs() < 1e-8,
                    "{} k={k}: {fd} vs {}",
                    m.name(),
                    out.p[k]
                );
            }
        }
    }
}
