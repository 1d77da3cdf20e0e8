//! The growth stage of the explicit run: the cracking rules of
//! [`crate::fracture::growth`] applied at the crack fronts after a force
//! evaluation (same F, Δt, temperature and committed history as that
//! evaluation), and the acoustic-tensor stability check. [`Growth`]
//! borrows the parts of the run it reads and changes: the model (its crack
//! set and, for cut cracks, its shape tables), the run state, the
//! temperatures and the workspace; the integrator calls it after each
//! force evaluation (`Explicit::stages`).

use super::{FailureCause, NumericalFailure, State, Workspace};
use crate::discretization::Visibility;
use crate::fracture::growth::segment_direction;
use crate::fracture::{Crack, Mode};
use crate::model::Model;
use crate::physics::momentum::PointFailure;
use crate::time::heat::Thermal;

/// A place where a crack may advance: a crack tip or an unused notch tip.
struct Front {
    point: [f64; 2],
    /// (crack index, its tip direction, its last cracked particle's position).
    crack: Option<(usize, [f64; 2], [f64; 2])>,
    /// The site, for a notch tip.
    site: Option<usize>,
}

/// A particle that meets the criterion.
struct Candidate {
    particle: usize,
    score: f64,
    normal: [f64; 2],
    mode: Mode,
    /// Met the principal-stress criterion (else loss of stability).
    by_stress: bool,
}

/// Half-width of the fan of directions a stress crack may leave a notch
/// apex in, about the notch axis [degrees]: the whole half plane ahead,
/// short of the notch faces.
const NOTCH_HOOP_RANGE: f64 = 85.0;

fn unit(v: [f64; 2]) -> [f64; 2] {
    let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if l > 0.0 {
        [v[0] / l, v[1] / l]
    } else {
        v
    }
}

/// The growth stage over the parts of a run.
pub struct Growth<'a> {
    /// The model: its crack set grows; with `growth.cut` its shape rows are
    /// rebuilt.
    pub model: &'a mut Model,
    /// The run state: enriched unknowns, grown cracks, stability map.
    pub state: &'a mut State,
    /// The temperatures the criteria read.
    pub thermal: &'a Thermal,
    /// The rebuild buffers.
    pub ws: &'a mut Workspace,
}

impl Growth<'_> {
    /// Loss of material stability at integration point g: None while
    /// stable, else the score 10 + (threshold − indicator) (so that
    /// stability-critical candidates outrank the stress criterion), the
    /// critical reference normal N and the mode by the 45° cut-off. Of
    /// several critical normals (conjugate shear bands), the one whose band
    /// runs closest to `reference` (the front's direction).
    fn stability_loss(
        &self,
        g: usize,
        reference: [f64; 2],
    ) -> Result<Option<(f64, [f64; 2], Mode)>, NumericalFailure> {
        let m = &self.model;
        let Some(gs) = &m.growth else { return Ok(None) };
        let (l, mu) = m.material.lame();
        let scale = mu * (l + 2.0 * mu);
        let hl = m.material.history_len();
        let input = crate::material::PointInput {
            f: self.state.points.f[g],
            dt: self.state.dt,
            temperature: self.thermal.point_temperatures().map(|t| t[g]),
        };
        let a = crate::material::with_history_scratch(hl, |scratch| {
            m.material.stability_tangent(
                &input,
                &self.state.hist_old[g * hl..(g + 1) * hl],
                scratch,
            )
        })
        .map_err(|error| NumericalFailure {
            step: self.state.step,
            time: self.state.time,
            cause: FailureCause::Material(PointFailure::new(&m.rule, g, error)),
        })?;
        let st = crate::fracture::stability_towards(&a, gs.threshold * scale, reference);
        let indicator = st.det_min / scale;
        Ok((indicator <= gs.threshold).then_some((
            10.0 + gs.threshold - indicator,
            st.normal,
            st.mode,
        )))
    }

    /// The history the criteria read: the step's (`hist_new`), or the
    /// committed one where the step has not written it.
    fn step_history(&self) -> &[f64] {
        let hl = self.model.material.history_len();
        if self.state.hist_new.len() == hl * self.model.rule.len() {
            &self.state.hist_new
        } else {
            &self.state.hist_old
        }
    }

    /// The non-local equivalent plastic strain ε̄ᵖ(X_i) (the average of
    /// [`Self::nonlocal`]; None for a material without one).
    fn nonlocal_plastic_strain(&self, i: usize) -> Option<f64> {
        let m = &self.model;
        let hl = m.material.history_len();
        if hl == 0 {
            return None;
        }
        let hist = self.step_history();
        let e = self.nonlocal(i, |g| {
            [m.material
                .equivalent_plastic_strain(&hist[g * hl..(g + 1) * hl])
                .unwrap_or(0.0)]
        })?;
        Some(e[0])
    }

    /// The non-local average v̄(X_i) = Σ_k ω_k v_k / Σ_k ω_k of a point
    /// field over the particles k within the averaging radius R of X_i,
    /// v_k the lumped projection of the point values on k and
    /// ω_k = exp(−2|X_k − X_i|²/R²). None where no particle contributes.
    fn nonlocal<const K: usize>(
        &self,
        i: usize,
        value: impl Fn(usize) -> [f64; K],
    ) -> Option<[f64; K]> {
        self.nonlocal_at(self.model.particles[i], value)
    }

    /// [`Self::nonlocal`] at a point X of the body.
    fn nonlocal_at<const K: usize>(
        &self,
        x: [f64; 2],
        value: impl Fn(usize) -> [f64; K],
    ) -> Option<[f64; K]> {
        let m = &self.model;
        let r = m.growth.as_ref()?.averaging_radius;
        let (mut acc, mut wsum) = ([0.0; K], 0.0);
        let body = m.body.as_ref().filter(|b| b.near_boundary(x, r));
        m.grid.for_each_candidate(x, r, |k| {
            let y = m.particles[k];
            let d2 = (y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2);
            if d2 > r * r {
                return;
            }
            // Only material X_i sees: not across a notch or a hole.
            if body.is_some_and(|b| !b.visible(x, y)) {
                return;
            }
            if let Some(v) = m.transpose.lumped_average(&m.rule, k, &value) {
                let w = (-2.0 * d2 / (r * r)).exp();
                for c in 0..K {
                    acc[c] += w * v[c];
                }
                wsum += w;
            }
        });
        (wsum > 0.0).then(|| acc.map(|a| a / wsum))
    }

    /// The principal-stress criterion at particle i, on the non-local stress
    /// σ̄(X_i) = Σ_k ω_k s_k / Σ_k ω_k over the particles k within the
    /// averaging radius R (`fracture.averaging_radius`, default 2h), s_k
    /// the lumped projection of the point stresses on k and
    /// ω_k = exp(−2|X_k − X_i|²/R²) (the averaging of Belytschko et al.
    /// 2003). A fixed R makes the stress the criterion reads, and so the
    /// initiation time, independent of the spacing once h ≪ R; the default
    /// 2h shrinks with h, so the notch-tip stress it reads grows as h
    /// shrinks. None below σ_c; else σ̄₁/σ_c, the reference
    /// normal N ∝ F̄ᵀ e₁ of the plane σ̄₁ opens, and mode I.
    fn tensile(&self, i: usize) -> Option<(f64, [f64; 2], Mode)> {
        let sc = self.model.growth.as_ref()?.tensile_strength?;
        let (s1, n) = self.principal_at(self.model.particles[i])?;
        (s1 >= sc).then_some((s1 / sc, n, Mode::I))
    }

    /// The direction of the largest non-local hoop stress around x0
    /// ([`crate::fracture::growth::max_hoop_direction`] on σ̄ of
    /// [`Self::nonlocal_at`], points outside the body skipped): the
    /// maximum-hoop-stress criterion read on the averaged field at a fixed
    /// radius r (the averaging radius R) instead of on the singular field
    /// at r → 0, so that the field it reads, and the direction, do not
    /// change with the spacing once h ≪ R. Cauchy stress and reference
    /// directions are mixed (the rotation at a brittle tip is of the order
    /// of the strain, ~1e-2 rad). Samples every range/18 (1.7° at the 30°
    /// kink limit, 4.7° at a notch).
    fn hoop_direction(
        &self,
        x0: [f64; 2],
        reference: [f64; 2],
        range: f64,
        r: f64,
    ) -> Option<[f64; 2]> {
        crate::fracture::growth::max_hoop_direction(x0, reference, range, r, |p| {
            if self.model.body.as_ref().is_some_and(|b| !b.contains(p)) {
                return None;
            }
            self.nonlocal_at(p, |g| {
                let s = self.state.points.out[g].cauchy;
                [s[0], 0.5 * (s[1] + s[2]), s[3]]
            })
        })
    }

    /// σ̄₁ at X and the reference normal N ∝ F̄ᵀ e₁ of the plane it opens
    /// (see [`Self::tensile`]).
    fn principal_at(&self, x: [f64; 2]) -> Option<(f64, [f64; 2])> {
        let [sxx, sxy, syy, f0, f1, f2, f3] = self.nonlocal_at(x, |g| {
            let s = self.state.points.out[g].cauchy;
            let f = self.state.points.f[g];
            [s[0], 0.5 * (s[1] + s[2]), s[3], f[0], f[1], f[2], f[3]]
        })?;

        // σ̄₁ and its direction e₁ (current configuration).
        let c = 0.5 * (sxx + syy);
        let rr = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
        let s1 = c + rr;
        let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let e = [phi.cos(), phi.sin()];
        let n = unit([f0 * e[0] + f2 * e[1], f1 * e[0] + f3 * e[1]]);
        Some((s1, n))
    }

    /// One growth check. Every front first may crack one particle by any
    /// criterion ([`Self::advance`]); then each front keeps walking, one
    /// particle per pass on the same (frozen) state, while its next
    /// candidate has lost stability: the tip of a stability-driven crack
    /// (a shear band) is the far end of the connected run of particles that
    /// meet the criterion, wherever the last check left it. Its speed is
    /// therefore set by how fast the material ahead loses stability, not by
    /// the check frequency (one particle per check caps it at
    /// h/(`growth_every`·Δt), ≈ 5 500 m/s on the 1 mm Kalthoff plate). The
    /// principal-stress criterion advances one particle per check: the
    /// stress ahead of a tip is relieved only when the opening the new
    /// segment allows reaches it, which the next step computes; walking on
    /// the frozen stress field would run the crack through the whole
    /// over-stressed zone at once.
    pub(super) fn grow_cracks(&mut self) -> Result<(), NumericalFailure> {
        let mut walk = false;
        // Each pass cracks at least one particle or ends the walk; a
        // particle cracks once, so the particle count bounds the passes.
        for _ in 0..=self.model.particles.len() {
            if self.advance(walk)? == 0 {
                break;
            }
            walk = true;
        }
        Ok(())
    }

    /// One pass: every front may crack one particle; with `walk`, only by
    /// loss of stability. Returns the number of particles cracked.
    fn advance(&mut self, walk: bool) -> Result<usize, NumericalFailure> {
        let Some(gs) = self.model.growth.clone() else {
            return Ok(0);
        };
        let m = &self.model;
        let h = m.spacing;
        let Some(set) = m.cracks.as_ref() else {
            return Ok(0);
        };
        let mut fronts = Vec::new();
        for (c, crack) in self.state.grown.iter().enumerate() {
            let last = m.particles[*crack.particles.last().expect("a crack has a particle")];
            fronts.push(Front {
                point: crack.tip,
                crack: Some((c, crack.direction, last)),
                site: None,
            });
        }
        for (s, site) in gs.sites.iter().enumerate() {
            if !self.state.site_used[s] {
                fronts.push(Front {
                    point: site.point,
                    crack: None,
                    site: Some(s),
                });
            }
        }
        let mut chosen: Vec<(usize, Candidate)> = Vec::new();
        let near = 0.75 * h;
        for (k, front) in fronts.iter().enumerate() {
            let mut best: Option<Candidate> = None;
            let mut notch_candidates: Vec<usize> = Vec::new();
            // The maximum-hoop-stress direction at a stress-grown tip (not
            // on a walk pass: a stress crack cracks nothing there). The
            // candidate nearest to the line through the tip along it wins,
            // among those ahead of the last cracked particle by more than
            // h/4 (so possibly up to h/4 short of the tip point, which sits
            // h/2 past that particle). Where no sample point has a stress
            // (never on the shipped scenes) the front falls back to the
            // largest σ̄₁.
            let hoop_ray = match front.crack {
                Some((ci, dir, _)) if gs.hoop && !walk && self.state.grown[ci].by_stress => self
                    .hoop_direction(front.point, dir, gs.max_kink, gs.averaging_radius)
                    .map(|t| (t, [t[1], -t[0]])),
                _ => None,
            };
            // The non-local strain a mode-II hit must reach (None: the
            // point's own ε̄ᵖ against `band_strain`, `band_formed`).
            let nonlocal_band = gs.band_strain.filter(|_| gs.band_strain_nonlocal);
            let onset = match front.crack {
                None => gs.band_onset_strain.or(nonlocal_band),
                Some(_) => nonlocal_band,
            };
            let mut candidates = Vec::new();
            let radius = if front.crack.is_some() {
                gs.radius
            } else {
                gs.notch_radius
            };
            m.grid
                .for_each_candidate(front.point, radius, |i| candidates.push(i));
            // A crack grows by the criterion that started it (rule 5).
            let by_stress = front.crack.map(|(ci, _, _)| self.state.grown[ci].by_stress);
            for i in candidates {
                let x = m.particles[i];
                let d = [x[0] - front.point[0], x[1] - front.point[1]];
                // With band enrichment a particle ahead of the tip may be
                // enriched already; only the path's own particles are out.
                let taken = if gs.band {
                    self.state.grown.iter().any(|c| c.particles.contains(&i))
                } else {
                    set.crack_of[i] != u32::MAX
                };
                if taken
                    || d[0] * d[0] + d[1] * d[1] > radius * radius
                    || chosen.iter().any(|(_, c)| c.particle == i)
                {
                    continue;
                }
                let ahead = match (front.crack, front.site) {
                    (Some((_, dir, last)), _) => {
                        (x[0] - last[0]) * dir[0] + (x[1] - last[1]) * dir[1] > 0.25 * h
                    }
                    (None, Some(s)) => {
                        let a = gs.sites[s].axis;
                        d[0] * a[0] + d[1] * a[1] >= -0.5 * h
                    }
                    _ => false,
                };
                if !ahead {
                    continue;
                }
                if gs.hoop && front.crack.is_none() {
                    notch_candidates.push(i);
                }
                let front_dir = match (front.crack, front.site) {
                    (Some((_, dir, _)), _) => dir,
                    (None, Some(s)) => gs.sites[s].axis,
                    _ => [1.0, 0.0],
                };
                // Stability at the candidate's integration points within
                // 0.75 h, then the (non-local) principal stress.
                let tr = &m.transpose;
                let mut found = None;
                // At a notch tip, with an onset strain, a mode-II loss of
                // stability starts a band where the non-local ε̄ᵖ has
                // reached it (read once per candidate); elsewhere where the
                // point's own ε̄ᵖ has reached the band strain, or with
                // `band_strain_nonlocal` the candidate's non-local ε̄ᵖ.
                let mut onset_met = None;
                // A crack the stress criterion started reads no stability.
                let points = if by_stress == Some(true) {
                    0..0
                } else {
                    tr.start[i]..tr.start[i + 1]
                };
                for e in points {
                    let g = tr.point[e] as usize;
                    let xg = m.rule.points[g];
                    if (xg[0] - x[0]).powi(2) + (xg[1] - x[1]).powi(2) > near * near {
                        continue;
                    }
                    if let Some(hit) = self.stability_loss(g, front_dir)? {
                        if hit.2 == Mode::II {
                            let formed = match onset {
                                Some(eo) => *onset_met.get_or_insert_with(|| {
                                    self.nonlocal_plastic_strain(i).is_some_and(|e| e >= eo)
                                }),
                                None => self.band_formed(g),
                            };
                            if !formed {
                                continue;
                            }
                        }
                        if found.is_none_or(|f: (f64, [f64; 2], Mode)| hit.0 > f.0) {
                            found = Some(hit);
                        }
                    }
                }
                let hit = if walk || by_stress == Some(false) {
                    found.map(|f| (f, false))
                } else {
                    found
                        .map(|f| (f, false))
                        .or_else(|| self.tensile(i).map(|f| (f, true)))
                };
                if let Some(((mut score, mut normal, mode), stress)) = hit {
                    // Along the hoop ray: the candidate nearest to it.
                    if let (true, Some((t, n))) = (stress, hoop_ray) {
                        normal = n;
                        score = -(d[0] * t[1] - d[1] * t[0]).abs();
                    }
                    if best.as_ref().is_none_or(|b| score > b.score) {
                        best = Some(Candidate {
                            particle: i,
                            score,
                            normal,
                            mode,
                            by_stress: stress,
                        });
                    }
                }
            }
            // A crack the stress criterion starts at a notch leaves along
            // the hoop direction at the apex, through the candidate nearest
            // to that ray.
            if let (Some(b), Some(s), true) = (best.as_mut(), front.site, gs.hoop) {
                let site = gs.sites[s];
                if b.by_stress {
                    if let Some(t) = self.hoop_direction(
                        site.point,
                        site.axis,
                        NOTCH_HOOP_RANGE.to_radians(),
                        gs.averaging_radius,
                    ) {
                        let along = |i: usize| {
                            let x = m.particles[i];
                            let d = [x[0] - site.point[0], x[1] - site.point[1]];
                            (d[0] * t[0] + d[1] * t[1], (d[0] * t[1] - d[1] * t[0]).abs())
                        };
                        let nearest = notch_candidates
                            .iter()
                            .map(|&i| (i, along(i)))
                            .filter(|(_, (ahead, _))| *ahead > 0.0)
                            .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
                        if let Some((i, _)) = nearest {
                            b.particle = i;
                            b.normal = [t[1], -t[0]];
                        }
                    }
                }
            }
            if let Some(b) = best {
                chosen.push((k, b));
            }
        }
        let cracked = chosen.len();
        for (k, c) in chosen {
            let front = &fronts[k];
            let x = self.model.particles[c.particle];
            let t = match (front.crack, front.site) {
                (Some((_, dir, _)), _) => segment_direction(c.normal, dir, gs.max_kink, true),
                (None, Some(s)) => {
                    let site = gs.sites[s];
                    let d = [x[0] - site.point[0], x[1] - site.point[1]];
                    // A crack leaves the notch towards its first particle; a
                    // shear band forward, along the notch axis (its first
                    // particle may sit beside or just behind the apex).
                    let reference =
                        if c.mode == Mode::I && (d[0] * d[0] + d[1] * d[1]).sqrt() > 0.25 * h {
                            unit(d)
                        } else {
                            site.axis
                        };
                    segment_direction(c.normal, reference, gs.max_kink, false)
                }
                _ => continue,
            };
            let normal = [t[1], -t[0]];
            let crack_index = match (front.crack, front.site) {
                (Some((ci, _, _)), _) => ci,
                (None, Some(s)) => {
                    self.state.site_used[s] = true;
                    let site = gs.sites[s];
                    self.state.grown.push(Crack {
                        site: s,
                        origin: site.point,
                        axis: site.axis,
                        particles: Vec::new(),
                        tip: site.point,
                        direction: t,
                        length: 0.0,
                        initiated: self.state.time,
                        mode: c.mode,
                        modes: [0, 0],
                        history: Vec::new(),
                        max_speed: 0.0,
                        by_stress: c.by_stress,
                    });
                    self.state.grown.len() - 1
                }
                _ => continue,
            };
            let mass = lumped_mass(self.model, c.particle);
            // The piece of the crack path this particle adds: from the
            // crack's last cracked particle (or its notch tip) to X.
            let prev = self.state.grown[crack_index]
                .particles
                .last()
                .map_or(self.state.grown[crack_index].origin, |&j| {
                    self.model.particles[j]
                });
            // Only opening (mode I) particles cut: a shear band's faces stay
            // pressed together, and without contact on q they would
            // interpenetrate (the 50 m/s Kalthoff run blows up).
            let cuts = gs.cut && c.mode == Mode::I;
            let obstacle = [prev, x];
            let band = if self.state.grown[crack_index].mode == Mode::I {
                gs.band
            } else {
                gs.band_shear
            };
            if band {
                // Band enrichment: the particle is a vertex of the crack
                // path; the particles whose supports the path now crosses
                // are enriched (`enrich_band`), none is cut.
                let crack = &mut self.state.grown[crack_index];
                crack.modes[if c.mode == Mode::I { 0 } else { 1 }] += 1;
                crack.grow(c.particle, x, t, h, self.state.time, gs.speed_window);
                self.enrich_band(crack_index, c.mode);
                continue;
            }
            let set = self.model.cracks.as_mut().expect("growth has a crack set");
            set.push(
                c.particle,
                normal,
                mass,
                crack_index as u32,
                c.mode,
                self.state.time,
                cuts.then_some(obstacle),
                crate::fracture::cracks::Own {
                    path: Vec::new(),
                    anchor: x,
                    length: h,
                    coupling: 0.0,
                    provisional: false,
                },
            );
            // The new unknown starts at q = 0 (so the rebuild's energy check
            // sees the enrichment as it is); its force is taken with the
            // rebuilt rows.
            self.state.crack_state.push([0.0; 2]);
            if cuts {
                self.rebuild_shapes(&obstacle);
            }
            let set = self.model.cracks.as_ref().expect("growth has a crack set");
            let ci = set.len() - 1;
            let f = crate::physics::momentum::enriched_force(
                &self.model.rule,
                &self.model.transpose,
                &self.state.points.out,
                set,
                ci,
                &self.model.particles,
                None,
            );
            self.state.crack_state.f[ci] = f;
            let crack = &mut self.state.grown[crack_index];
            crack.modes[if c.mode == Mode::I { 0 } else { 1 }] += 1;
            crack.grow(c.particle, x, t, h, self.state.time, gs.speed_window);
        }
        Ok(cracked)
    }

    /// Whether integration point g carries a formed shear band: its
    /// equivalent plastic strain ε̄ᵖ (the step's, `hist_new`) has reached
    /// `fracture.band_strain` ε_c (always, when the scene sets none). Loss
    /// of stability alone marks the onset of localisation, which the
    /// thermally softening Johnson–Cook plate reaches at ε̄ᵖ ≈ 0.01 over the
    /// whole plastic zone ahead of the notch; the band itself is where the
    /// localised flow has accumulated (the critical-strain band criterion
    /// of the shear-band literature, docs/fracture.md).
    fn band_formed(&self, g: usize) -> bool {
        let m = &self.model;
        let Some(ec) = m.growth.as_ref().and_then(|gs| gs.band_strain) else {
            return true;
        };
        let hl = m.material.history_len();
        let hist = self.step_history();
        hl > 0
            && m.material
                .equivalent_plastic_strain(&hist[g * hl..(g + 1) * hl])
                .is_some_and(|e| e >= ec)
    }
}

impl Growth<'_> {
    /// Band enrichment of grown crack `ci` after its path gained a vertex
    /// (src/fracture/cracks.rs). The path is the notch axis up to the
    /// apex, the crack's particles and the tip point. Every particle I not
    /// yet enriched that lies behind the tip ((X_I − tip)·t ≤ 0) and whose
    /// support (the square |X − X_I|_∞ < ρ) the path crosses is enriched
    /// with the step across the path, S_I(X) =
    /// [`crate::fracture::cracks::polyline_side`] of the path near it.
    /// While the tip is inside I's support the step is *provisional*: the
    /// path there is continued straight beyond the tip (a ray), so the
    /// discontinuity reaches the tip; when the tip leaves the support the
    /// step is re-drawn along the path actually grown and frozen from
    /// then on. (Enriching only once the tip has left — no provisional
    /// step — lags the discontinuity up to ρ√2 behind the tip: the 1 mm
    /// Kalthoff crack then leaves at 56° instead of 73°; freezing the
    /// provisional step for good leaves the faces of a pulled plate with
    /// 40% of the intact stress, against 21%.) Re-drawing changes the step
    /// only between the ray and the grown path, at fixed unknowns; its
    /// energy change is not booked separately (the Kalthoff balances stay
    /// within 1%, docs/fracture.md). With q_I = 0 at insertion the field is
    /// unchanged; the shape functions stay whole, so no point loses
    /// neighbours; and once every particle around a stretch of the path is
    /// enriched its two sides can separate completely (the
    /// partition-of-unity argument of XFEM: u_I = 0, q_I = ±a on the cut
    /// supports, u_I = ±a on the rest). Each unknown's cohesive length is
    /// ∫ N_I dΓ over its path ([`band_step`]). Once the tip has left the
    /// body (the crack reached a free edge) there is no tip inside it:
    /// every particle near the tip whose support the path crosses is
    /// enriched with a final step, ahead of the last segment's direction
    /// too (docs/fracture.md, "A crack that has left the body").
    fn enrich_band(&mut self, ci: usize, mode: Mode) {
        let m = &self.model;
        let h = m.spacing;
        let rho = m.mls.rho;
        let crack = &self.state.grown[ci];
        let t = crack.direction;
        let reach = 2.0 * rho * std::f64::consts::SQRT_2;
        // The path: the notch axis behind the apex, the apex, the crack's
        // particles, the tip.
        let mut verts = vec![
            [
                crack.origin[0] - reach * crack.axis[0],
                crack.origin[1] - reach * crack.axis[1],
            ],
            crack.origin,
        ];
        verts.extend(crack.particles.iter().map(|&j| m.particles[j]));
        verts.push(crack.tip);
        let ray_end = [crack.tip[0] + reach * t[0], crack.tip[1] + reach * t[1]];
        let tip = crack.tip;
        let set = m.cracks.as_ref().expect("growth has a crack set");
        // A crack whose tip has left the body (past its outer edge, or
        // into a hole or a notch slot) has no tip inside it: every support
        // its path crosses is cut for good, ahead of the last segment's
        // direction or not. (The path then still ends with the ray beyond
        // the tip, outside the body; the cohesive lengths of the exit
        // particles include the piece of it inside their supports.)
        let exited = m.body.as_ref().is_some_and(|b| !b.contains(tip));
        let mut new = Vec::new();
        let mut refreeze = Vec::new();
        m.grid.for_each_candidate(tip, reach + 2.0 * h, |i| {
            let x = m.particles[i];
            let tip_inside = !exited && (x[0] - tip[0]).abs() < rho && (x[1] - tip[1]).abs() < rho;
            let c = set.crack_of[i];
            if c != u32::MAX {
                // A provisional step (along the tip's continuation) takes
                // the grown path once the tip has left the support.
                if set.provisional[c as usize] && !tip_inside {
                    refreeze.push(c as usize);
                }
                return;
            }
            // Behind the tip, with the tip outside the support: the path
            // inside the support is final (a step frozen along the tip's
            // straight continuation would later disagree with the path
            // actually grown, and the supports would bridge the crack).
            if !exited && (x[0] - tip[0]) * t[0] + (x[1] - tip[1]) * t[1] > 0.0 {
                return;
            }
            let path_hits = verts[1..]
                .windows(2)
                .any(|w| segment_hits_square(w[0], w[1], x, rho));
            if !tip_inside {
                if path_hits {
                    new.push((i, false));
                }
            } else if path_hits || segment_hits_square(tip, ray_end, x, rho) {
                new.push((i, true));
            }
        });
        new.sort_unstable();
        refreeze.sort_unstable();
        let body: &dyn crate::discretization::Visibility = match &m.body {
            Some(d) => d,
            None => &crate::discretization::Unobstructed,
        };
        let mut all = verts.clone();
        all.push(ray_end);
        let mut owns = Vec::with_capacity(new.len());
        for &(i, provisional) in &new {
            let (path, anchor, normal, length) = band_step(m, body, &all, i);
            // The side-lumped masses m⁺, m⁻ of the support.
            let tr = &m.transpose;
            let rho_m = m.material.density();
            let (mut mp, mut mm) = (0.0, 0.0);
            for k in tr.start[i]..tr.start[i + 1] {
                let g = tr.point[k] as usize;
                let dm = rho_m * m.rule.weights[g] * m.rule.shapes.n[tr.entry[k] as usize];
                if crate::fracture::cracks::polyline_side(&path, m.rule.points[g]) > 0.0 {
                    mp += dm;
                } else {
                    mm += dm;
                }
            }
            // A support the path does not cut at any of its points needs
            // no step. Where it barely cuts, the minor side's field u ∓ q
            // would carry almost no mass: a stiff, light mode the explicit
            // step cannot follow. Its mass is floored at θ m_J (θ =
            // `BAND_MIN_SIDE`): |d| ≤ (1 − 2θ) m_J.
            if mp.min(mm) <= 0.0 {
                continue;
            }
            let cap = (1.0 - 2.0 * BAND_MIN_SIDE) * (mp + mm);
            let coupling = (mp - mm).clamp(-cap, cap);
            owns.push((
                i,
                normal,
                crate::fracture::cracks::Own {
                    path,
                    anchor,
                    length,
                    coupling,
                    provisional,
                },
            ));
        }
        let refrozen: Vec<_> = refreeze
            .iter()
            .map(|&c| (c, band_step(m, body, &all, set.particles[c])))
            .collect();
        let set = self.model.cracks.as_mut().expect("growth has a crack set");
        for (c, (path, anchor, normal, length)) in refrozen {
            set.path[c] = path;
            set.anchor[c] = anchor;
            set.normal[c] = normal;
            set.length[c] = length;
            set.provisional[c] = false;
        }
        for (i, normal, own) in owns {
            let mass = lumped_mass(self.model, i);
            let set = self.model.cracks.as_mut().expect("growth has a crack set");
            set.push(i, normal, mass, ci as u32, mode, self.state.time, None, own);
            self.state.crack_state.push([0.0; 2]);
            let set = self.model.cracks.as_ref().expect("growth has a crack set");
            let c = set.len() - 1;
            self.state.crack_state.f[c] = crate::physics::momentum::enriched_force(
                &self.model.rule,
                &self.model.transpose,
                &self.state.points.out,
                set,
                c,
                &self.model.particles,
                None,
            );
        }
    }

    /// The visibility of a grown crack: the shape rows of the integration
    /// points and of the particles within the support extent (ρ√2, the
    /// corner of a rectangular support) of the new obstacle are evaluated
    /// again with the body's visibility plus every crack segment, so
    /// uncracked particles no longer bridge the crack (src/fracture/cracks.rs,
    /// [`crate::discretization::mls::rebuild_rows`]). Lumped masses are kept
    /// (the cut changes Σ_g ρ w_g N_I(X_g) only near the crack). Only for
    /// traction-free cracks with Gauss integration (`GrowthSettings::cut`):
    /// a cohesive crack needs its opening carried by q alone, and the
    /// smoothed gradients of nodal integration are not rebuilt. A cut may
    /// only release energy: a rebuilt point whose stored energy density at
    /// the current u would rise by more than [`ENERGY_RISE`] is dropped (at
    /// safety 0.4 such points made the 1 mm Kalthoff run create energy and
    /// fail at 78 µs).
    fn rebuild_shapes(&mut self, obstacle: &[[f64; 2]; 2]) {
        let m = &mut self.model;
        if !m.growth.as_ref().is_some_and(|g| g.cut) {
            return;
        }
        let Some(set) = m.cracks.as_ref() else { return };
        let reach = m.mls.rho * std::f64::consts::SQRT_2;
        let body: &dyn crate::discretization::Visibility = match &m.body {
            Some(d) => d,
            None => &crate::discretization::Unobstructed,
        };
        let vis = crate::fracture::CrackVisibility::new(body, set, &m.particles);
        let (rows, buf) = &mut self.ws.rebuild;
        // The points within reach of the obstacle, found through the
        // particle grid and the transpose table (not a scan over every
        // point): such a point's row holds a particle within ρ√2 of it,
        // hence within reach + ρ√2 of the obstacle; the points of those
        // particles' supports, filtered, sorted and deduplicated, are the
        // same list in the same order as the scan's.
        rows.clear();
        particles_near(m, obstacle, 2.0 * reach, |i| {
            let t = &m.transpose;
            rows.extend(
                t.point[t.start[i]..t.start[i + 1]]
                    .iter()
                    .map(|&g| g as usize),
            );
        });
        rows.retain(|&g| {
            crate::fracture::cracks::distance_to_segment(m.rule.points[g], obstacle) <= reach
        });
        rows.sort_unstable();
        rows.dedup();
        // With the variationally consistent correction: the entries before
        // the rebuild, so the particles whose functions it changes lose
        // their correction (src/discretization/consistency.rs).
        let before: Vec<(usize, f64, [f64; 2])> = if m.transpose.correction.is_some() {
            let t = &m.rule.shapes;
            rows.iter()
                .flat_map(|&g| t.range(g))
                .map(|e| (e, t.n[e], t.grad[e]))
                .collect()
        } else {
            Vec::new()
        };
        let a = crate::discretization::mls::rebuild_rows(
            &mut m.rule.shapes,
            rows,
            &m.rule.points,
            &m.particles,
            &m.grid,
            m.mls,
            &vis,
            buf,
            true,
        );
        // A cut may only release stored energy: a rebuilt point whose
        // stored energy at the current u would rise (its new row
        // interpolates a strain across the opened crack) is dropped too.
        let hl = m.material.history_len();
        let mu = m.material.lame().1;
        let enrichment = crate::physics::momentum::Enrichment {
            set,
            q: &self.state.crack_state.q,
            particles: &m.particles,
            points: None,
            sides: None,
        };
        let mut raised = 0;
        for &g in rows.iter() {
            let t = &m.rule.shapes;
            if t.range(g).all(|e| t.n[e] == 0.0) {
                continue;
            }
            let mut f = crate::physics::momentum::deformation_gradient(t, g, &self.state.u);
            enrichment.add_to(t, g, m.rule.points[g], &mut f);
            let input = crate::material::PointInput {
                f,
                dt: self.state.dt,
                temperature: self.thermal.point_temperatures().map(|tp| tp[g]),
            };
            let w_old = self.state.points.out[g].energy_density;
            let keep = crate::material::with_history_scratch(hl, |scratch| {
                m.material
                    .update(&input, &self.state.hist_old[g * hl..(g + 1) * hl], scratch)
            })
            .is_ok_and(|o| o.energy_density <= (1.0 + ENERGY_RISE) * w_old + 1e-12 * mu);
            if !keep {
                m.rule.shapes.zero_row(g);
                raised += 1;
            }
        }
        m.transpose
            .drop_correction_where_changed(&m.rule, before.into_iter());
        m.transpose.refresh(&m.rule, rows);
        rows.clear();
        particles_near(m, obstacle, reach, |i| rows.push(i));
        rows.sort_unstable();
        let b = crate::discretization::mls::rebuild_rows(
            &mut m.nodal,
            rows,
            &m.particles,
            &m.particles,
            &m.grid,
            m.mls,
            &vis,
            buf,
            false,
        );
        let r = &mut self.state.rebuilt;
        r.rows += a.rows + b.rows;
        r.dropped += a.dropped + b.dropped + raised;
    }

    /// The acoustic-tensor check at every integration point with the
    /// algorithmic tangent of the step just evaluated (same F, dt,
    /// temperature and committed history as the force evaluation; a scratch
    /// history takes the update's output).
    pub(super) fn check_stability(&mut self) -> Result<(), NumericalFailure> {
        use rayon::prelude::*;
        let m = &self.model;
        let (l, mu) = m.material.lame();
        let scale = mu * (l + 2.0 * mu);
        let hl = m.material.history_len();
        let temps = self.thermal.point_temperatures();
        let np = m.rule.len();
        self.state.stability.resize(np, 0.0);
        let (f, hist_old, dt) = (&self.state.points.f, &self.state.hist_old, self.state.dt);
        let failure = self
            .state
            .stability
            .par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .try_for_each(|(g, s)| {
                let input = crate::material::PointInput {
                    f: f[g],
                    dt,
                    temperature: temps.map(|t| t[g]),
                };
                let a = crate::material::with_history_scratch(hl, |hn| {
                    m.material
                        .stability_tangent(&input, &hist_old[g * hl..(g + 1) * hl], hn)
                })
                .map_err(|error| PointFailure::new(&m.rule, g, error))?;
                *s = crate::fracture::stability(&a).det_min / scale;
                Ok(())
            });
        if let Err(p) = failure {
            return Err(NumericalFailure {
                step: self.state.step,
                time: self.state.time,
                cause: FailureCause::Material(p),
            });
        }
        self.state.unstable_points = self.state.stability.iter().filter(|&&x| x <= 0.0).count();
        if self.state.unstable_points > 0 && self.state.first_unstable.is_none() {
            self.state.first_unstable = Some(self.state.time);
        }
        Ok(())
    }
}

/// Calls `f` once for every particle within `radius` of the segment
/// `seg`, through the particle grid (cells of the support radius).
fn particles_near(
    m: &crate::model::Model,
    seg: &[[f64; 2]; 2],
    radius: f64,
    mut f: impl FnMut(usize),
) {
    let mid = [0.5 * (seg[0][0] + seg[1][0]), 0.5 * (seg[0][1] + seg[1][1])];
    let half = 0.5 * (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1]);
    m.grid.for_each_candidate(mid, half + radius, |i| {
        if crate::fracture::cracks::distance_to_segment(m.particles[i], seg) <= radius {
            f(i);
        }
    });
}

/// The step of band particle `i` along the polyline `all` (the path and
/// the ray beyond its tip): the vertices near it (a contiguous run, one
/// more on each side), the nearest point of the crack (not the notch) and
/// that piece's normal, and its cohesive length ∫ N_i dΓ (3-point Gauss on
/// each crack piece's part inside the support square).
fn band_step(
    m: &crate::model::Model,
    body: &dyn crate::discretization::Visibility,
    all: &[[f64; 2]],
    i: usize,
) -> (Vec<[f64; 2]>, [f64; 2], [f64; 2], f64) {
    let x = m.particles[i];
    let rho = m.mls.rho;
    let reach = 2.0 * rho * std::f64::consts::SQRT_2;
    let near: Vec<usize> = (0..all.len() - 1)
        .filter(|&k| {
            crate::fracture::cracks::distance_to_segment(x, &[all[k], all[k + 1]]) <= reach
        })
        .collect();
    // (Never empty for a particle whose support the path crosses; the
    // whole path otherwise.)
    let (lo, hi) = match (near.first(), near.last()) {
        (Some(&a), Some(&b)) => (a, b + 1),
        _ => (0, all.len() - 1),
    };
    let path: Vec<[f64; 2]> = all[lo..=hi].to_vec();
    let (gp, gw) = crate::discretization::quadrature::gauss_legendre(3);
    let mut row = Vec::new();
    let (mut best, mut anchor, mut normal) = (f64::INFINITY, x, [0.0, 1.0]);
    let mut length = 0.0;
    for k in lo.max(1)..hi {
        let (a, b) = (all[k], all[k + 1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let l = d[0].hypot(d[1]);
        if l <= 0.0 {
            continue;
        }
        let s = (((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1]) / (l * l)).clamp(0.0, 1.0);
        let q = [a[0] + s * d[0], a[1] + s * d[1]];
        let dist = (x[0] - q[0]).hypot(x[1] - q[1]);
        if dist < best {
            best = dist;
            anchor = q;
            normal = [d[1] / l, -d[0] / l];
        }
        if let Some((s0, s1)) = clip_to_square(a, b, x, rho) {
            for (xi, wi) in gp.iter().zip(&gw) {
                let s = s0 + 0.5 * (xi + 1.0) * (s1 - s0);
                let y = [a[0] + s * d[0], a[1] + s * d[1]];
                if crate::discretization::mls::shape_row_strict(
                    y,
                    &m.particles,
                    &m.grid,
                    m.mls,
                    body,
                    &mut row,
                )
                .is_ok()
                {
                    if let Some(&(_, n, _)) = row.iter().find(|e| e.0 as usize == i) {
                        length += 0.5 * wi * (s1 - s0) * l * n;
                    }
                }
            }
        }
    }
    (path, anchor, normal, length)
}

/// The smallest mass of a band particle's minor side, as a fraction θ of
/// its lumped mass: |d| ≤ (1 − 2θ) m_J. Measured on the Kalthoff scene
/// (2 mm, 1 mm; docs/fracture.md): θ = 0.05 lost 6.8% of the energy to
/// modes near the step's limit (the half-step average of their velocity
/// reads as no kinetic energy), θ = 0.15 up to 1.4%, θ = 0.25 at most 0.7%.
const BAND_MIN_SIDE: f64 = 0.25;

/// The parameter interval [s0, s1] ⊂ [0, 1] of the segment a + s (b − a)
/// inside the open square |X − c|_∞ < r (Liang–Barsky clipping), if any.
fn clip_to_square(a: [f64; 2], b: [f64; 2], c: [f64; 2], r: f64) -> Option<(f64, f64)> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut s0, mut s1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let lo = c[k] - r - a[k];
        let hi = c[k] + r - a[k];
        if d[k] == 0.0 {
            if lo >= 0.0 || hi <= 0.0 {
                return None;
            }
        } else {
            let (t0, t1) = (lo / d[k], hi / d[k]);
            let (t0, t1) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
            s0 = s0.max(t0);
            s1 = s1.min(t1);
        }
    }
    (s1 > s0).then_some((s0, s1))
}

/// True when the segment a–b passes through the open square |X − c|_∞ < r.
fn segment_hits_square(a: [f64; 2], b: [f64; 2], c: [f64; 2], r: f64) -> bool {
    clip_to_square(a, b, c, r).is_some()
}

/// Relative rise of a rebuilt point's stored energy density beyond which
/// the point is dropped (1%: the rebuild itself changes N by rounding only
/// where nothing is cut).
const ENERGY_RISE: f64 = 0.01;

/// The lumped mass m_J = Σ_g ρ w_g N_J(X_g) of particle j.
fn lumped_mass(m: &crate::model::Model, j: usize) -> f64 {
    crate::solver::mass::lumped_one(&m.rule, &m.transpose, m.material.density(), j)
}
