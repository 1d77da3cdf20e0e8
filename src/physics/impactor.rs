//! A rigid flat-faced impactor in penalty contact with the body.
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
}

/// The impactor's state.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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
}

impl Impactor {
    /// The impactor of `face`, moving with `velocity` (its component along
    /// the face normal that points into the body, which holds the point
    /// `inside`), in contact with the `on_boundary` particles in front of
    /// the face within `tol` of its extent; `lumped` masses, time step dt,
    /// penalty fraction κ.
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
            if along >= -tol && along <= l + tol && ahead.abs() <= tol {
                contacts.push((i as u32, kappa * lumped[i] / (dt * dt)));
            }
        }
        Impactor {
            face,
            normal,
            mass,
            speed,
            contacts,
        }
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

    /// Kinetic energy ½ M v² at velocity v.
    pub fn kinetic(&self, v: f64) -> f64 {
        0.5 * self.mass * v * v
    }
}
