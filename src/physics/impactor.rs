//! A flat-faced impactor in penalty contact with the body: rigid, or an
//! elastic bar.
//!
//! The face is the line through its end points moved by s ν, with ν the
//! unit face normal pointing at the body (the direction of motion). A
//! contact particle I (a boundary particle in front of the face) penetrates
//! by d_I = s − (X_I − P₀)·ν − u_I·ν; while d_I > 0 it is pushed with
//! f_I = k_I d_I ν and the impactor is held back by −Σ k_I d_I:
//! ```text
//! M s̈ = −Σ_I k_I ⟨d_I⟩₊,   f_ext,I += k_I ⟨d_I⟩₊ ν,   k_I = κ m_I / Δt²
//! ```
//! u_I is the displacement coefficient of I (as the lumped mass is the
//! coefficient's, the contact acts on the coefficient). κ = 0.25 gives the
//! contact spring ω Δt = 0.5, inside the central-difference limit of 2
//! together with the body's own stiffness. The impactor is advanced by the
//! same central differences as the body; the contact force is part of the
//! body's external work, and the impactor's kinetic energy plus the penalty
//! energy ½ Σ k d² close the balance of the pair.
//!
//! **Elastic impactor** (`impactor.elastic`): the projectile is a bar of
//! width w (the face length) along ν, density ρ_b, modulus E_b and length
//! L = M/(ρ_b w), whose axial (plane) waves travel at c_b = √(E_b/ρ_b). It
//! is a chain of n + 1 nodes at spacing Δx = L/n, node 0 the face, lumped
//! masses ρ_b w Δx (half at the two ends) and springs k = E_b w/Δx:
//! ```text
//! m_0 ü_0 = −Σ_I k_I ⟨d_I⟩₊ + k (u_1 − u_0),
//! m_j ü_j = k (u_{j+1} − 2u_j + u_{j−1}),   m_n ü_n = k (u_{n−1} − u_n),
//! ```
//! advanced by the body's central differences (s = u_0). n is the largest
//! with c_b Δt/Δx ≤ [`COURANT`] = 0.8 (the chain's highest frequency
//! 2c_b/Δx then gives ω Δt ≤ 1.6) and with the face node, whose half mass
//! also carries the contact springs, inside the explicit limit with a 10%
//! margin (Gershgorin; [`Bar::new`]); a bar too short for one such element
//! is refused. Central differences on a uniform chain have no dispersion at
//! c Δt = Δx and little near it: a coarser chain smears the release wave. On contact with a body of
//! impedance Z_t = ρ c the face moves at v₀ Z_b/(Z_b + Z_t), Z_b = ρ_b c_b,
//! until the release wave from the bar's free end returns after 2L/c_b
//! (the one-dimensional impact of two bars; tests/impactor.rs). The body's
//! balance is unchanged (the contact force is its external work); the
//! bar's own energy is its kinetic plus spring energy.

/// The impactor as the scene defines it.
#[derive(Debug, Clone)]
pub struct Impactor {
    /// Face end points at t = 0 [m].
    pub face: [[f64; 2]; 2],
    /// Unit normal of the face, pointing at the body.
    pub normal: [f64; 2],
    /// Mass per unit thickness [kg/m].
    pub mass: f64,
    /// Initial speed along the normal [m/s].
    pub speed: f64,
    /// Contact particles and their penalty stiffness [N/m per m].
    pub contacts: Vec<(u32, f64)>,
    /// The elastic bar (None: rigid).
    pub bar: Option<Bar>,
}

/// The Courant number c_b Δt/Δx the chain of an elastic impactor is
/// sized for (module docs).
pub const COURANT: f64 = 0.8;

/// The chain of an elastic impactor (module docs).
#[derive(Debug, Clone)]
pub struct Bar {
    /// Node masses m_0 … m_n [kg/m] (node 0 the face).
    pub masses: Vec<f64>,
    /// Spring stiffness k = E_b w/Δx [N/m per m].
    pub k: f64,
    /// Node spacing Δx [m].
    pub dx: f64,
    /// Bar length L [m].
    pub length: f64,
    /// Axial wave speed c_b = √(E_b/ρ_b) [m/s].
    pub wave_speed: f64,
}

impl Bar {
    /// The chain of a bar of mass `mass` [kg/m], width `width`, modulus
    /// `e` and density `rho` for the time step `dt`, its face in contact
    /// through springs of total stiffness `contact` (Σ k_I): the largest
    /// number of elements n (Δx = L/n) with c_b Δt/Δx ≤ [`COURANT`] and
    /// the face node inside the explicit limit with the contact springs,
    /// by Gershgorin on its row of M⁻¹K:
    ///
    /// ```text
    /// (2k + Σ k_I) Δt² / m_0 = 4 (c_b Δt/Δx)² + 2 Σk_I Δt²/(ρ_b w Δx) ≤ 4 · 0.9²
    /// ```
    ///
    /// (m_0 = ρ_b w Δx/2, k = E_b w/Δx; a quadratic in 1/Δx). An error
    /// when even one element breaks either bound (a bar too short, light
    /// or soft for the step and the contact).
    pub fn new(
        mass: f64,
        width: f64,
        e: f64,
        rho: f64,
        dt: f64,
        contact: f64,
    ) -> Result<Self, String> {
        let length = mass / (rho * width);
        let wave_speed = (e / rho).sqrt();
        let a = wave_speed * dt;
        let b = 2.0 * contact * dt * dt / (rho * width);
        let limit = 4.0 * 0.81;
        // Largest 1/Δx with 4a²y² + b y ≤ limit, and with a y ≤ COURANT.
        let y_face = (-b + (b * b + 16.0 * a * a * limit).sqrt()) / (8.0 * a * a);
        let y = y_face.min(COURANT / a);
        let n = (length * y).floor() as usize;
        if n == 0 {
            return Err(format!(
                "the elastic bar ({length:.3e} m long: mass / (density × face length)) is shorter than one element the step allows ({:.3e} m at the time step {dt:.3e} s, wave speed {wave_speed:.0} m/s, with its contact springs): raise impactor.mass, or use a rigid impactor",
                1.0 / y
            ));
        }
        let dx = length / n as f64;
        let m = rho * width * dx;
        let mut masses = vec![m; n + 1];
        masses[0] = 0.5 * m;
        masses[n] = 0.5 * m;
        Ok(Bar {
            masses,
            k: e * width / dx,
            dx,
            length,
            wave_speed,
        })
    }

    /// Advances the chain by one central-difference velocity update:
    /// v_j += dtn · f_j/m_j with the spring forces at `u` and the contact
    /// force `contact` on node 0; `v_now` gets the nodes' velocity at tⁿ
    /// by the weights of `mid`.
    pub fn kick(
        &self,
        u: &[f64],
        v: &mut [f64],
        v_now: &mut [f64],
        contact: f64,
        dtn: f64,
        mid: impl Fn(f64, f64) -> f64,
    ) {
        let n = self.masses.len() - 1;
        for j in 0..=n {
            let left = if j > 0 {
                self.k * (u[j - 1] - u[j])
            } else {
                contact
            };
            let right = if j < n {
                self.k * (u[j + 1] - u[j])
            } else {
                0.0
            };
            let old = v[j];
            v[j] += dtn * (left + right) / self.masses[j];
            v_now[j] = mid(old, v[j]);
        }
    }

    /// Kinetic and spring energy of the chain at (u, v) [J/m].
    pub fn energy(&self, u: &[f64], v: &[f64]) -> f64 {
        let kinetic: f64 = self
            .masses
            .iter()
            .zip(v)
            .map(|(m, v)| 0.5 * m * v * v)
            .sum();
        let spring: f64 = u
            .windows(2)
            .map(|w| 0.5 * self.k * (w[1] - w[0]).powi(2))
            .sum();
        kinetic + spring
    }
}

/// The impactor's state.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpactorState {
    /// Displacement along the normal at tⁿ [m].
    pub s: f64,
    /// Velocity at t^{n−½} [m/s].
    pub v: f64,
    /// Velocity at tⁿ [m/s].
    pub v_now: f64,
    /// Contact force on the impactor at tⁿ (along the normal; ≤ 0) [N/m].
    pub force: f64,
    /// Penalty energy ½ Σ k d² at tⁿ [J/m].
    pub penalty_energy: f64,
    /// An elastic bar's node displacements u_0 … u_n at tⁿ (u_0 = s; empty
    /// for a rigid impactor) [m].
    pub bar_u: Vec<f64>,
    /// Its node velocities at t^{n−½} (v_0 = v) [m/s].
    pub bar_v: Vec<f64>,
    /// Its node velocities at tⁿ [m/s].
    pub bar_v_now: Vec<f64>,
}

impl Impactor {
    /// The impactor of `face`, moving with `velocity` (its component along
    /// the face normal that points into the body, which holds the point
    /// `inside`), in contact with the `on_boundary` particles within `tol`
    /// of the face's line and between its end points (before 2026-12-18
    /// evening: within `tol` beyond them too, which on the Kalthoff plate
    /// struck the corner above the notch mouth); `lumped` masses, time step
    /// dt, penalty fraction κ.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        face: [[f64; 2]; 2],
        velocity: [f64; 2],
        mass: f64,
        kappa: f64,
        particles: &[[f64; 2]],
        on_boundary: &[bool],
        lumped: &[f64],
        dt: f64,
        tol: f64,
    ) -> Self {
        let d = [face[1][0] - face[0][0], face[1][1] - face[0][1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let t = [d[0] / l, d[1] / l];
        let mut normal = [-t[1], t[0]];
        if normal[0] * velocity[0] + normal[1] * velocity[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let speed = normal[0] * velocity[0] + normal[1] * velocity[1];
        let mut contacts = Vec::new();
        for (i, x) in particles.iter().enumerate() {
            if !on_boundary[i] {
                continue;
            }
            let r = [x[0] - face[0][0], x[1] - face[0][1]];
            let along = r[0] * t[0] + r[1] * t[1];
            let ahead = r[0] * normal[0] + r[1] * normal[1];
            // Between the face's end points (to round-off), as a boundary
            // condition's segment selects: a particle just past an end, e.g.
            // the corner across a notch mouth, is not struck by the face.
            let ext = 1e-9 * l;
            if along >= -ext && along <= l + ext && ahead.abs() <= tol {
                contacts.push((i as u32, kappa * lumped[i] / (dt * dt)));
            }
        }
        Impactor {
            face,
            normal,
            mass,
            speed,
            contacts,
            bar: None,
        }
    }

    /// The state at t = 0: at rest in its place, moving at the speed (every
    /// node of a bar).
    pub fn initial_state(&self) -> ImpactorState {
        let nodes = self.bar.as_ref().map_or(0, |b| b.masses.len());
        ImpactorState {
            v: self.speed,
            v_now: self.speed,
            bar_u: vec![0.0; nodes],
            bar_v: vec![self.speed; nodes],
            bar_v_now: vec![self.speed; nodes],
            ..Default::default()
        }
    }

    /// The velocity update of the impactor at tⁿ (the contact force in
    /// `state.force`): M s̈ = force (rigid), the chain's equations (bar).
    pub fn kick(&self, state: &mut ImpactorState, dtn: f64, mid: impl Fn(f64, f64) -> f64) {
        match &self.bar {
            None => {
                let v_old = state.v;
                state.v += dtn * state.force / self.mass;
                state.v_now = mid(v_old, state.v);
            }
            Some(bar) => {
                bar.kick(
                    &state.bar_u,
                    &mut state.bar_v,
                    &mut state.bar_v_now,
                    state.force,
                    dtn,
                    mid,
                );
                state.v = state.bar_v[0];
                state.v_now = state.bar_v_now[0];
            }
        }
    }

    /// The displacement update over dt: s += dt v (every node of a bar).
    pub fn drift(&self, state: &mut ImpactorState, dt: f64) {
        if self.bar.is_none() {
            state.s += dt * state.v;
            return;
        }
        for (u, v) in state.bar_u.iter_mut().zip(&state.bar_v) {
            *u += dt * v;
        }
        state.s = state.bar_u[0];
    }

    /// Adds the contact forces at (u, state.s) to `f_ext`, and sets the
    /// impactor's force and the penalty energy in `state`.
    pub fn contact(
        &self,
        u: &[[f64; 2]],
        particles: &[[f64; 2]],
        state: &mut ImpactorState,
        f_ext: &mut [[f64; 2]],
    ) {
        let n = self.normal;
        let (mut force, mut energy) = (0.0, 0.0);
        for &(i, k) in &self.contacts {
            let i = i as usize;
            let x = particles[i];
            let base = (x[0] - self.face[0][0]) * n[0] + (x[1] - self.face[0][1]) * n[1];
            let d = state.s - base - (u[i][0] * n[0] + u[i][1] * n[1]);
            if d > 0.0 {
                let f = k * d;
                f_ext[i][0] += f * n[0];
                f_ext[i][1] += f * n[1];
                force -= f;
                energy += 0.5 * k * d * d;
            }
        }
        state.force = force;
        state.penalty_energy = energy;
    }

    /// Kinetic energy ½ M v² at velocity v (rigid).
    pub fn kinetic(&self, v: f64) -> f64 {
        0.5 * self.mass * v * v
    }

    /// The impactor's own energy at tⁿ [J/m]: ½ M v² (rigid), the chain's
    /// kinetic plus spring energy (bar).
    pub fn energy(&self, state: &ImpactorState) -> f64 {
        match &self.bar {
            None => self.kinetic(state.v_now),
            Some(b) => b.energy(&state.bar_u, &state.bar_v_now),
        }
    }

    /// Momentum along the normal at tⁿ [kg m/s per m].
    pub fn momentum(&self, state: &ImpactorState) -> f64 {
        match &self.bar {
            None => self.mass * state.v_now,
            Some(b) => b
                .masses
                .iter()
                .zip(&state.bar_v_now)
                .map(|(m, v)| m * v)
                .sum(),
        }
    }
}
