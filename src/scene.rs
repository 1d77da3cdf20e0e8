//! From a validated problem to a discrete [`Model`]: set-up.
//!
//! The order is the program's: geometry → particles → neighbour grid →
//! shape functions → integration rule → material → mass → boundary
//! conditions → stable time step. Nothing is allocated that the scene does
//! not ask for: the consistent mass is factored only when `mass =
//! "consistent"`, smoothing cells exist only for nodal integration, and the
//! visibility test runs only where a notch, a hole or a re-entrant corner
//! can block a support.

use crate::discretization::{
    build_table, gauss_rule, nodal_rule, quadrature::CellBoundary, shape_row, Basis, CellGrid,
    MlsError, MlsParams, Region, SupportShape, Unobstructed, Visibility,
};
use crate::geometry::{self, Domain, GeometryError};
use crate::material::johnson_cook::ParameterError;
use crate::material::{
    lame_from_young, Isothermal, JohnsonCook, JohnsonCookFlow, Material, NeoHookean,
    SaintVenantKirchhoff,
};
use crate::model::Model;
use crate::physics::constraints::{ConstraintRow, Constraints, Profile, Redundant};
use crate::physics::momentum::Transpose;
use crate::physics::traction::{assemble_traction, TractionLoad};
use crate::problem::schema::{self as ps, Problem};
use crate::solver::cholesky::FactorError;
use crate::solver::mass::{Mass, MassError};
use crate::time::{stable_step, StableStep};

impl Region for Domain {
    fn contains(&self, x: [f64; 2]) -> bool {
        Domain::contains(self, x)
    }
    fn distance_to_boundary(&self, x: [f64; 2]) -> f64 {
        Domain::distance_to_boundary(self, x)
    }
    fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        Domain::bounding_box(self)
    }
    fn boundary_edges_in_box(
        &self,
        lo: [f64; 2],
        hi: [f64; 2],
        out: &mut Vec<([f64; 2], [f64; 2])>,
    ) {
        Domain::edges_in_box(self, lo, hi, out)
    }
}

impl Visibility for Domain {
    fn near_boundary(&self, x: [f64; 2], radius: f64) -> bool {
        Domain::near_boundary(self, x, radius)
    }
    fn visible(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.segment_visible(a, b)
    }
    fn visible_grazing(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.segment_visible_grazing(a, b)
    }
}

/// Why a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The geometry is inconsistent; `key` is the problem-file key.
    #[error("{key}: {error}")]
    Geometry {
        /// Key path in the problem file.
        key: String,
        /// What the geometry module found.
        error: GeometryError,
    },
    /// Shape functions could not be built.
    #[error("{0}")]
    Mls(MlsError),
    /// The integration correction could not be built.
    #[error("discretization.correction: {0}")]
    Correction(crate::discretization::CorrectionError),
    /// The mass matrix failed.
    #[error("{0}")]
    Mass(MassError),
    /// A factorisation failed.
    #[error("{0}")]
    Factor(FactorError),
    /// A boundary condition selects no particle.
    #[error(
        "{key}: selects no boundary particle (is the segment on the boundary? raise its tolerance)"
    )]
    EmptyBoundary {
        /// Key path.
        key: String,
    },
    /// The material constants are inconsistent.
    #[error("material: {0}")]
    Material(String),
    /// The heat system could not be set up.
    #[error("heat: {0}")]
    Heat(String),
    /// The elastic impactor cannot be resolved stably in the step.
    #[error("impactor: {0}")]
    Impactor(String),
    /// The scene would need more memory than is available.
    #[error(
        "the scene needs about {:.2} GiB but only {:.2} GiB are available: coarsen particles.spacing{}",
        gib(*estimate),
        gib(*available),
        lumped_hint(*lumped)
    )]
    Memory {
        /// Estimated bytes.
        estimate: u64,
        /// Available bytes.
        available: u64,
        /// The scene already uses lumped mass (the message then does not
        /// suggest it).
        lumped: bool,
    },
}

/// Bytes in GiB.
fn gib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 30) as f64
}

/// The memory refusal's second remedy, unless the scene already uses it.
fn lumped_hint(lumped: bool) -> &'static str {
    if lumped {
        ""
    } else {
        " or use discretization.mass = \"lumped\""
    }
}

/// What `cpm info` reports and the run summary records.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SceneInfo {
    /// Title from the problem file.
    pub title: String,
    /// Number of particles.
    pub particles: usize,
    /// Particles on the boundary.
    pub boundary_particles: usize,
    /// Integration points.
    pub integration_points: usize,
    /// Mean particles per support at the particles.
    pub neighbours_per_particle: f64,
    /// Mean particles per integration point.
    pub neighbours_per_point: f64,
    /// Body area from the integration rule [m²].
    pub area: f64,
    /// Critical time step 2/ω_max [s].
    pub dt_critical: f64,
    /// Power iterations used and their last relative change.
    pub power_iterations: usize,
    /// Last relative change of the Rayleigh quotient.
    pub power_change: f64,
    /// Time step used [s].
    pub dt: f64,
    /// Number of steps to the end time.
    pub steps: usize,
    /// Bytes held by the model.
    pub memory_bytes: usize,
    /// Estimated bytes before allocation.
    pub memory_estimate: u64,
    /// Constraint rows.
    pub constraint_rows: usize,
    /// Dropped (redundant) constraint rows.
    pub redundant_rows: usize,
    /// Dilatational and shear wave speeds [m/s].
    pub wave_speeds: (f64, f64),
    /// What the scene computes.
    pub computes: Vec<String>,
}

/// The domain of a problem (geometry checks with key paths).
pub fn domain(p: &Problem) -> Result<Domain, BuildError> {
    let outer = match &p.geometry.shape {
        ps::Shape::Rectangle { origin, size } => vec![
            *origin,
            [origin[0] + size[0], origin[1]],
            [origin[0] + size[0], origin[1] + size[1]],
            [origin[0], origin[1] + size[1]],
        ],
        ps::Shape::Polygon { vertices } => vertices.clone(),
    };
    let notches = p
        .geometry
        .notches
        .iter()
        .map(|n| geometry::Notch::new(n.start, n.direction, n.length, n.width))
        .collect();
    let holes = p
        .geometry
        .holes
        .iter()
        .map(|h| match h {
            ps::HoleSpec::Circle { center, radius } => geometry::Hole::Circle {
                center: *center,
                radius: *radius,
            },
            ps::HoleSpec::Polygon { vertices } => geometry::Hole::Polygon {
                vertices: vertices.clone(),
            },
        })
        .collect();
    Domain::new(outer, notches, holes, p.particles.spacing).map_err(|error| {
        use geometry::{GeometryError as G, Item};
        let key = match &error {
            G::InvalidNotch { index, .. } | G::NotchOutside { index, .. } => {
                format!("geometry.notches[{index}]")
            }
            G::InvalidHole { index, .. } | G::HoleOutside { index, .. } => {
                format!("geometry.holes[{index}]")
            }
            G::HolesOverlap { second, .. } => format!("geometry.holes[{second}]"),
            G::TooFewVertices { item, .. }
            | G::DegenerateArea { item, .. }
            | G::SelfIntersecting { item, .. }
            | G::NonFinite { item } => match item {
                Item::Notch(i) => format!("geometry.notches[{i}]"),
                Item::Hole(i) => format!("geometry.holes[{i}]"),
                Item::Outer => "geometry.shape".to_string(),
            },
            _ => "geometry".to_string(),
        };
        BuildError::Geometry { key, error }
    })
}

/// Memory estimate [bytes] from the problem alone, before anything is allocated:
/// per particle the nodal row, the integration rows (order² points per
/// particle for Gauss, one for nodal) and their transpose, each entry
/// ≈ 28 B (index, N, ∇N) + 24 B (transpose); π d² entries per row for a
/// circular support of dilation d (4 d² rectangular); the consistent mass
/// about 4π d² entries per column, its factor about 4× that; with a
/// quasi-static phase the tangent, its saddle system and their factor.
pub fn memory_estimate(p: &Problem, area: f64) -> u64 {
    let h = p.particles.spacing;
    let n = area / (h * h);
    let d = p.discretization.dilation;
    let row = match p.discretization.support {
        ps::Support::Circular => std::f64::consts::PI * d * d,
        ps::Support::Rectangular => 4.0 * d * d,
    };
    let q = match p.discretization.integration {
        ps::Integration::Gauss => {
            (p.discretization.gauss_order * p.discretization.gauss_order) as f64
                / (p.discretization.cell_factor * p.discretization.cell_factor)
        }
        ps::Integration::Nodal => 1.0 + 0.3 * 8.0, // nodal row + ~8 edge points merged
    };
    let mut bytes = n * (row * 28.0 + q * row * (28.0 + 24.0) + q * 200.0 + 300.0);
    if p.discretization.mass == ps::MassKind::Consistent {
        bytes += n * (4.0 * row) * 16.0 * 5.0;
    }
    if p.quasi_static.is_some() {
        // The tangent K couples particles within two supports: 4 entries
        // (2×2 dofs) per neighbour pair, 16 B each (value and index); its
        // saddle copy, factor and workspace come to about 10× K on the
        // Cholesky + Uzawa route (with or without the correction's FGMRES),
        // measured on the Kirsch plate (docs/performance.md): 29–33 kB per
        // particle at dilation 2 for 50k–200k particles, 61 kB at dilation
        // 3. (A fall-back to LU, where K + αBᵀB is not positive definite,
        // takes about 3× that: not estimated.)
        let pairs = match p.discretization.support {
            ps::Support::Circular => std::f64::consts::PI * (2.0 * d) * (2.0 * d),
            ps::Support::Rectangular => (4.0 * d) * (4.0 * d),
        };
        bytes += n * 4.0 * pairs * 16.0 * 10.0;
    }
    bytes as u64
}

/// Available memory from /proc/meminfo (`MemAvailable`), if readable.
pub fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The material of a problem. A Johnson–Cook material runs at the
/// problem's temperature (heat is off: isothermal).
pub fn material(p: &Problem) -> Result<Box<dyn Material>, BuildError> {
    // With heat on, Johnson–Cook heats adiabatically inside each step
    // (κ = β/(ρ₀ c_p)): σ_y is evaluated at Tₙ + κ Δwᵖ, and thermal
    // softening enters the consistent tangent (what the stability check
    // needs to see an adiabatic shear band). The heat added to the field is
    // still β Δwᵖ, once, by `time::heat`.
    let heating =
        (p.heat.mode != ps::HeatMode::Off).then_some((p.heat.taylor_quinney, p.heat.specific_heat));
    material_with_heating(&p.material, heating)
}

/// The model of a material block (isothermal updates).
pub fn material_from(m: &ps::Material) -> Result<Box<dyn Material>, BuildError> {
    material_with_heating(m, None)
}

/// The model of a material block; `heating` = (β, c_p) makes Johnson–Cook
/// heat adiabatically inside each step, κ = β/(ρ₀ c_p).
fn material_with_heating(
    m: &ps::Material,
    heating: Option<(f64, f64)>,
) -> Result<Box<dyn Material>, BuildError> {
    Ok(match m {
        ps::Material::NeoHookean {
            density,
            youngs_modulus,
            poisson_ratio,
        } => {
            let (lambda, mu) = lame_from_young(*youngs_modulus, *poisson_ratio);
            Box::new(NeoHookean {
                density: *density,
                lambda,
                mu,
            })
        }
        ps::Material::SaintVenantKirchhoff {
            density,
            youngs_modulus,
            poisson_ratio,
        } => {
            let (lambda, mu) = lame_from_young(*youngs_modulus, *poisson_ratio);
            Box::new(SaintVenantKirchhoff {
                density: *density,
                lambda,
                mu,
            })
        }
        ps::Material::JohnsonCook { .. } => {
            let (mut jc, temperature) = johnson_cook(m)
                .unwrap_or_else(|| unreachable!("a johnson_cook block"))
                .map_err(|e| BuildError::Material(e.to_string()))?;
            if let Some((beta, cp)) = heating {
                jc.heating = beta / (jc.density * cp);
            }
            Box::new(Isothermal { inner: jc, temperature })
        }
        ps::Material::Library { name, .. } => {
            return Err(BuildError::Material(format!(
                "material library entry `{name}` was not resolved (load the problem with problem::load)"
            )))
        }
    })
}

/// The Johnson–Cook model of a `johnson_cook` block and the temperature it
/// runs at (heat off); `None` for other models.
pub fn johnson_cook(m: &ps::Material) -> Option<Result<(JohnsonCook, f64), ParameterError>> {
    let ps::Material::JohnsonCook {
        density,
        youngs_modulus,
        poisson_ratio,
        a,
        b,
        n,
        c,
        m,
        reference_rate,
        room_temperature,
        melting_temperature,
        temperature,
        ..
    } = m
    else {
        return None;
    };
    let flow = JohnsonCookFlow {
        a: *a,
        b: *b,
        n: *n,
        c: *c,
        m: *m,
        ref_rate: *reference_rate,
        t_room: *room_temperature,
        t_melt: *melting_temperature,
    };
    Some(
        JohnsonCook::new(*density, *youngs_modulus, *poisson_ratio, flow)
            .map(|jc| (jc, temperature.unwrap_or(*room_temperature))),
    )
}

/// The unit normal of a boundary segment that points out of the material:
/// of the two normals, the one whose side of the midpoint (probed at 1e-6 of
/// the segment length) is not inside the body.
fn outward_normal(dom: &Domain, seg: [[f64; 2]; 2]) -> [f64; 2] {
    let t = [seg[1][0] - seg[0][0], seg[1][1] - seg[0][1]];
    let l = (t[0] * t[0] + t[1] * t[1]).sqrt();
    let n = [t[1] / l, -t[0] / l];
    let mid = [0.5 * (seg[0][0] + seg[1][0]), 0.5 * (seg[0][1] + seg[1][1])];
    let eps = 1e-6 * l;
    if dom.contains([mid[0] + eps * n[0], mid[1] + eps * n[1]]) {
        [-n[0], -n[1]]
    } else {
        n
    }
}

/// Which phase a set of constraint rows is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Quasi-static (Newton): rows constrain displacement coefficients; a
    /// `displacement` condition gives its value at full load; `velocity`
    /// conditions (the impact) do not act.
    QuasiStatic,
    /// Explicit: rows constrain velocities; a `displacement` condition is
    /// held (zero velocity).
    Explicit,
}

/// The collocated constraint rows of a problem's essential conditions
/// (boundary conditions and symmetry planes) for a phase, in the order
/// listed (the first listed wins where two act in one direction).
pub fn constraint_rows(
    p: &Problem,
    particles: &[[f64; 2]],
    on_boundary: &[bool],
    h: f64,
    phase: Phase,
) -> Result<Vec<ConstraintRow>, BuildError> {
    let mut rows = Vec::new();
    let comps = |c: &ps::Components, v: [f64; 2]| match c {
        ps::Components::X => vec![([1.0, 0.0], v[0])],
        ps::Components::Y => vec![([0.0, 1.0], v[1])],
        ps::Components::Xy => vec![([1.0, 0.0], v[0]), ([0.0, 1.0], v[1])],
    };
    for (b, bc) in p.boundary.iter().enumerate() {
        let seg = bc.segment;
        let tangent = unit([seg[1][0] - seg[0][0], seg[1][1] - seg[0][1]]);
        let normal = [tangent[1], -tangent[0]];
        let dirs: Vec<([f64; 2], f64)> = match (&bc.kind, phase) {
            (ps::BoundaryKind::Traction { .. } | ps::BoundaryKind::Pressure { .. }, _) => continue,
            (ps::BoundaryKind::Velocity { .. }, Phase::QuasiStatic) => continue,
            (ps::BoundaryKind::Fixed, _) => vec![([1.0, 0.0], 0.0), ([0.0, 1.0], 0.0)],
            (
                ps::BoundaryKind::Velocity {
                    velocity,
                    components,
                    ..
                },
                Phase::Explicit,
            ) => comps(components, *velocity),
            (ps::BoundaryKind::Roller, _) => vec![(normal, 0.0)],
            (
                ps::BoundaryKind::Displacement {
                    displacement,
                    components,
                },
                Phase::QuasiStatic,
            ) => comps(components, *displacement),
            (ps::BoundaryKind::Displacement { components, .. }, Phase::Explicit) => {
                comps(components, [0.0, 0.0])
            }
        };
        let chosen: Vec<usize> = (0..particles.len())
            .filter(|&i| {
                on_boundary[i] && on_segment(particles[i], seg[0], seg[1], bc.tolerance * h)
            })
            .collect();
        if chosen.is_empty() {
            return Err(BuildError::EmptyBoundary {
                key: format!("boundary[{b}]"),
            });
        }
        let profile = match &bc.kind {
            ps::BoundaryKind::Velocity { pulse: Some(t), .. } => Profile::Pulse(*t),
            _ => Profile::Ramp(bc.ramp_time),
        };
        let linear = match (&bc.kind, phase) {
            (
                ps::BoundaryKind::Velocity {
                    velocity,
                    velocity_end: Some(ve),
                    components,
                    ..
                },
                Phase::Explicit,
            ) => Some((*velocity, *ve, components)),
            _ => None,
        };
        for &i in &chosen {
            let along = match linear {
                Some((v0, v1, c)) => comps(c, along_segment(seg, v0, v1, particles[i])),
                None => dirs.clone(),
            };
            for &(dir, value) in &along {
                rows.push(ConstraintRow {
                    particle: i,
                    dir,
                    value,
                    profile,
                    source: b,
                    weights: None,
                });
            }
        }
    }
    for (s, sym) in p.geometry.symmetry.iter().enumerate() {
        let nrm = unit(sym.normal);
        let chosen: Vec<usize> = (0..particles.len())
            .filter(|&i| {
                on_boundary[i]
                    && ((particles[i][0] - sym.point[0]) * nrm[0]
                        + (particles[i][1] - sym.point[1]) * nrm[1])
                        .abs()
                        <= 0.25 * h
            })
            .collect();
        if chosen.is_empty() {
            return Err(BuildError::EmptyBoundary {
                key: format!("geometry.symmetry[{s}]"),
            });
        }
        for i in chosen {
            rows.push(ConstraintRow {
                particle: i,
                dir: nrm,
                value: 0.0,
                profile: Profile::Ramp(0.0),
                source: p.boundary.len() + s,
                weights: None,
            });
        }
    }
    Ok(rows)
}

/// Drops rows parallel to a direction already constrained at the same
/// particle, and third directions (the rule of [`Constraints::new`]).
fn dedupe_rows(rows: Vec<ConstraintRow>) -> Vec<ConstraintRow> {
    let mut kept: Vec<ConstraintRow> = Vec::new();
    let mut per: std::collections::BTreeMap<usize, Vec<([f64; 2], usize)>> = Default::default();
    for r in rows {
        let at = per.entry(r.particle).or_default();
        if crate::physics::constraints::is_redundant(at, &r) {
            continue;
        }
        at.push((r.dir, r.source));
        kept.push(r);
    }
    kept
}

/// A value linear along the segment `seg`, v(s) = v₀ + s (v₁ − v₀), at
/// the point x (s its projection on the segment, clamped to [0, 1]).
fn along_segment(seg: [[f64; 2]; 2], v0: [f64; 2], v1: [f64; 2], x: [f64; 2]) -> [f64; 2] {
    let d = [seg[1][0] - seg[0][0], seg[1][1] - seg[0][1]];
    let r = [x[0] - seg[0][0], x[1] - seg[0][1]];
    let s = ((r[0] * d[0] + r[1] * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
    [v0[0] + s * (v1[0] - v0[0]), v0[1] + s * (v1[1] - v0[1])]
}

/// Is x on the segment a–b: perpendicular distance ≤ `tol` and its
/// projection between the end points (not beyond them: a particle just past
/// the end of a loaded edge, e.g. across a notch mouth, is not selected).
fn on_segment(x: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    let t = [b[0] - a[0], b[1] - a[1]];
    let l2 = t[0] * t[0] + t[1] * t[1];
    if l2 == 0.0 {
        return false;
    }
    let s = ((x[0] - a[0]) * t[0] + (x[1] - a[1]) * t[1]) / l2;
    let eps = 1e-9;
    if !(-eps..=1.0 + eps).contains(&s) {
        return false;
    }
    let d = ((x[0] - a[0] - s * t[0]).powi(2) + (x[1] - a[1] - s * t[1]).powi(2)).sqrt();
    d <= tol
}

/// Is the polygon convex (all turns of one sign)?
fn is_convex(poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut sign = 0.0f64;
    for i in 0..n {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() > 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    true
}

fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    [v[0] / n, v[1] / n]
}

/// The growth settings of the scene: the notch tips are the initiation sites.
fn growth_settings(p: &Problem, h: f64) -> crate::fracture::GrowthSettings {
    let f = &p.fracture;
    let sites = p
        .geometry
        .notches
        .iter()
        .map(|n| {
            let l = (n.direction[0].powi(2) + n.direction[1].powi(2)).sqrt();
            let axis = [n.direction[0] / l, n.direction[1] / l];
            crate::fracture::Site {
                point: [
                    n.start[0] + n.length * axis[0],
                    n.start[1] + n.length * axis[1],
                ],
                axis,
            }
        })
        .collect();
    crate::fracture::GrowthSettings {
        every: f.growth_every,
        threshold: f.stability_threshold,
        tensile_strength: f.tensile_strength,
        averaging_radius: f.averaging_radius.unwrap_or(2.0 * h),
        band_strain: f.band_strain,
        band_onset_strain: f.band_onset_strain,
        band_strain_nonlocal: f.band_strain_nonlocal,
        radius: f.front_radius * h,
        notch_radius: f.notch_radius.unwrap_or(f.front_radius) * h,
        max_kink: f.max_kink.to_radians(),
        law: match (f.cohesion, f.cohesive_strength, f.fracture_energy) {
            (true, Some(t), Some(g)) => Some(crate::fracture::CohesiveLaw::from_energy(t, g)),
            _ => None,
        },
        speed_window: f.speed_window,
        sites,
        // Traction-free cracks cut the shape functions (visibility); the
        // cohesive law needs the opening carried by q alone (docs/fracture.md).
        cut: !f.cohesion
            && p.discretization.integration != ps::Integration::Nodal
            && f.enrichment == ps::CrackEnrichment::Particle,
        band: f.enrichment != ps::CrackEnrichment::Particle,
        band_shear: f.enrichment == ps::CrackEnrichment::Band,
        hoop: f.direction == ps::CrackDirection::Hoop,
    }
}

/// Builds the model, its stable step and the summary of what it computes.
/// `check_memory`: refuse before allocating when the estimate exceeds the
/// available memory.
pub fn build(p: &Problem, check_memory: bool) -> Result<(Model, SceneInfo), BuildError> {
    build_prepared(p, particles_of(p, check_memory)?)
}

/// What [`preflight`] made: the domain, the memory estimate and the
/// particles, for [`build_prepared`] (so a run that was checked does not
/// generate its particles twice).
pub struct Prepared {
    domain: Domain,
    estimate: u64,
    particles: geometry::ParticleSet,
    /// The arrangement's warnings ([`boundary_warnings`]), one line each.
    pub warnings: Vec<String>,
}

/// [`build`] from a [`preflight`]'s result.
pub fn build_prepared(p: &Problem, prepared: Prepared) -> Result<(Model, SceneInfo), BuildError> {
    let Prepared {
        domain,
        estimate,
        particles,
        ..
    } = prepared;
    let h = p.particles.spacing;
    build_on(
        p,
        domain,
        estimate,
        particles.positions,
        particles.on_boundary,
        h,
    )
}

/// What [`build`] checks before it allocates anything large, without
/// building the model: the geometry, the memory estimate against the
/// available memory, the particle arrangement (a spacing larger than the
/// body), and that every boundary condition and symmetry plane selects
/// particles in each phase, and the arrangement next to the boundary
/// (two particles closer than [`CLOSE_ERROR`] h are an error, closer than
/// [`CLOSE_WARNING`] h a warning in [`Prepared::warnings`]). `cpm check`,
/// `cpm info` and `cpm run` (before it touches
/// the output folder) call it, so a file `check` accepts does not fail in
/// `run`'s set-up for these reasons.
pub fn preflight(p: &Problem) -> Result<Prepared, BuildError> {
    let mut prepared = particles_of(p, true)?;
    let h = p.particles.spacing;
    let set = &prepared.particles;
    constraint_rows(p, &set.positions, &set.on_boundary, h, Phase::Explicit)?;
    if p.quasi_static.is_some() {
        constraint_rows(p, &set.positions, &set.on_boundary, h, Phase::QuasiStatic)?;
    }
    prepared.warnings = close_pair_warnings(&prepared, h)?;
    prepared.warnings.extend(averaging_warning(p));
    Ok(prepared)
}

/// A warning when `fracture.averaging_radius` is below two spacings: the
/// non-local means over R then hold a handful of particles, and which
/// criterion starts a crack at a notch depends on the arrangement
/// (measured: the 50 m/s full Kalthoff model at 2 mm, R = 2 mm, grows a
/// band on 3 of 5 particle seeds and a mode-I crack on the other 2;
/// docs/validation.md). Absent R is two spacings by definition.
fn averaging_warning(p: &Problem) -> Option<String> {
    let f = &p.fracture;
    let r = f.averaging_radius?;
    let h = p.particles.spacing;
    (f.growth && r < 2.0 * h).then(|| {
        format!(
            "fracture.averaging_radius = {r:e} is below two spacings (particles.spacing = {h:e}): the non-local means over it hold only a few particles, so the failure mode at a notch depends on the particle arrangement; refine the spacing to at most {:e}",
            r / 2.0
        )
    })
}

/// The domain, the memory estimate (refused when `check_memory` and it
/// exceeds the available memory) and the particles.
fn particles_of(p: &Problem, check_memory: bool) -> Result<Prepared, BuildError> {
    let dom = domain(p)?;
    let estimate = memory_estimate(p, dom.area());
    if check_memory {
        if let Some(available) = available_memory() {
            if estimate > available {
                return Err(BuildError::Memory {
                    estimate,
                    available,
                    lumped: p.discretization.mass == ps::MassKind::Lumped,
                });
            }
        }
    }
    let h = p.particles.spacing;
    let arrangement = match p.particles.arrangement {
        ps::Arrangement::Regular => geometry::Arrangement::Regular,
        ps::Arrangement::Jittered => geometry::Arrangement::Jittered {
            amplitude: p.particles.jitter,
            seed: p.particles.seed,
        },
        ps::Arrangement::Unstructured => geometry::Arrangement::Unstructured {
            seed: p.particles.seed,
        },
    };
    let set = geometry::generate_particles(&dom, h, &arrangement).map_err(|error| {
        BuildError::Geometry {
            key: "particles".into(),
            error,
        }
    })?;
    Ok(Prepared {
        domain: dom,
        estimate,
        particles: set,
        warnings: Vec::new(),
    })
}

/// [`build`] from the particles on: the phases below, in the program's
/// order (each reads what the earlier ones built).
fn build_on(
    p: &Problem,
    dom: Domain,
    estimate: u64,
    particles: Vec<[f64; 2]>,
    on_boundary: Vec<bool>,
    h: f64,
) -> Result<(Model, SceneInfo), BuildError> {
    let (mls, grid) = support(p, &particles, h);
    // Visibility matters only where the body is not convex; the other
    // particles do not see across a pre-crack (src/fracture/cracks.rs).
    let obstructed = obstructed(p, &dom);
    let body_vis: &dyn Visibility = if obstructed { &dom } else { &Unobstructed };
    let cracks = initial_cracks(p, &particles, h);
    let crack_vis = cracks
        .as_ref()
        .map(|c| crate::fracture::CrackVisibility::new(body_vis, c, &particles));
    let vis: &dyn Visibility = match &crack_vis {
        Some(cv) => cv,
        None => body_vis,
    };
    let sees_cracks = cracks.as_ref().is_some_and(|c| !c.segments.is_empty());
    let shapes = Shapes {
        particles: &particles,
        grid: &grid,
        mls,
        vis,
        h,
    };
    let Quadrature {
        nodal,
        rule,
        nodal_integration,
        transpose,
    } = quadrature(p, &dom, &shapes)?;
    let (material, mut mass) = material_and_mass(p, &rule, &transpose)?;
    let Loads {
        tractions,
        constraints,
        redundant,
        quasi_static_rows,
    } = loads(p, &dom, &shapes, &on_boundary, &nodal, &mut mass)?;
    let initial_velocity = initial_velocity(p, &particles);
    let heat = heat_model(p, material.as_ref(), &rule, &transpose, &shapes, &dom)?;
    let lumped = lumped_mass(p, cracks.is_some(), &rule, &transpose, material.as_ref())?;
    let Fracture {
        cracks,
        growth,
        stability_every,
    } = fracture(p, cracks, &lumped, h);
    let steps = time_steps(p, &rule, &transpose, &mut mass, material.as_ref());
    let impactor = impactor(p, &particles, &on_boundary, &lumped, steps.dt, h)?;
    let model = Model {
        on_boundary,
        spacing: h,
        mls,
        grid,
        nodal,
        rule,
        nodal_integration,
        transpose,
        material,
        mass,
        constraints,
        tractions,
        initial_velocity,
        quasi_static_rows,
        particles,
        heat,
        cracks,
        stability_every,
        growth,
        impactor,
        body: obstructed.then_some(dom),
    };
    let info = scene_info(
        p,
        &model,
        &steps,
        estimate,
        redundant.len(),
        obstructed || sees_cracks,
    );
    Ok((model, info))
}

/// What evaluating MLS shape functions anywhere in the body needs: the
/// particles, their neighbour grid, the MLS parameters, the visibility
/// criterion (body and pre-cracks) and the spacing h.
struct Shapes<'a> {
    particles: &'a [[f64; 2]],
    grid: &'a CellGrid,
    mls: MlsParams,
    vis: &'a dyn Visibility,
    h: f64,
}

/// The MLS parameters (support shape from `discretization.support`, radius
/// `discretization.dilation` × `particles.spacing`) and the neighbour grid
/// over the particles with cells of that radius.
fn support(p: &Problem, particles: &[[f64; 2]], h: f64) -> (MlsParams, CellGrid) {
    let d = &p.discretization;
    let mls = MlsParams {
        shape: match d.support {
            ps::Support::Circular => SupportShape::Circular,
            ps::Support::Rectangular => SupportShape::Rectangular,
        },
        rho: d.dilation * h,
        basis: match d.basis {
            ps::MlsBasis::Linear => Basis::Linear,
            ps::MlsBasis::Quadratic => Basis::Quadratic,
        },
    };
    let grid = CellGrid::new(particles, mls.rho);
    (mls, grid)
}

/// Whether the body can block a support (so the visibility test runs):
/// `geometry.notches` or `geometry.holes` are present, or the outer
/// boundary is not convex; never with `discretization.visibility =
/// "cracks"`.
fn obstructed(p: &Problem, dom: &Domain) -> bool {
    if p.discretization.visibility == ps::VisibilityKind::Cracks {
        return false;
    }
    !p.geometry.notches.is_empty() || !p.geometry.holes.is_empty() || !is_convex(dom.outer())
}

/// The crack set of `fracture.initial_cracks` (their particles are
/// cracked), or an empty one when `fracture.growth` is on without
/// pre-cracks; None when the scene has no fracture.
fn initial_cracks(
    p: &Problem,
    particles: &[[f64; 2]],
    h: f64,
) -> Option<crate::fracture::CrackSet> {
    let f = &p.fracture;
    if f.is_empty() || (f.initial_cracks.is_empty() && !f.growth) {
        return None;
    }
    let segments: Vec<[[f64; 2]; 2]> = f.initial_cracks.iter().map(|c| c.segment).collect();
    Some(crate::fracture::CrackSet::from_segments(
        particles, &segments, h,
    ))
}

/// The shape tables and the integration rule of [`quadrature`].
struct Quadrature {
    nodal: crate::discretization::ShapeTable,
    rule: crate::discretization::IntegrationRule,
    nodal_integration: bool,
    transpose: Transpose,
}

/// The nodal shape table (shape functions at the particles), the
/// integration rule with its shape table and the particle → point
/// transpose: smoothing cells (SCNI) when `discretization.integration` is
/// nodal, else `discretization.gauss_order` Gauss points per background
/// cell of `discretization.cell_factor` × h.
fn quadrature(p: &Problem, dom: &Domain, s: &Shapes) -> Result<Quadrature, BuildError> {
    let d = &p.discretization;
    let nodal =
        build_table(s.particles, s.particles, s.grid, s.mls, s.vis).map_err(BuildError::Mls)?;
    let nodal_integration = d.integration == ps::Integration::Nodal;
    let rule = if nodal_integration {
        let cells = geometry::smoothing_cells(dom, s.particles, s.h).map_err(|error| {
            BuildError::Geometry {
                key: "discretization.integration".into(),
                error,
            }
        })?;
        let bounds: Vec<CellBoundary> = cells
            .iter()
            .map(|c| CellBoundary {
                area: c.area,
                edges: &c.edges,
            })
            .collect();
        nodal_rule(&bounds, s.particles, &nodal, s.grid, s.mls, s.vis).map_err(BuildError::Mls)?
    } else {
        gauss_rule(
            dom,
            s.particles,
            s.grid,
            s.mls,
            s.vis,
            d.cell_factor * s.h,
            d.gauss_order,
        )
        .map_err(BuildError::Mls)?
    };
    let correction = if d.correction == ps::IntegrationCorrection::Variational {
        let order = match d.basis {
            ps::MlsBasis::Linear => crate::discretization::CorrectionOrder::Linear,
            ps::MlsBasis::Quadratic => crate::discretization::CorrectionOrder::Quadratic,
        };
        Some(
            crate::discretization::variational_correction(
                &rule,
                s.particles,
                dom.boundary_loops(),
                s.grid,
                s.mls,
                s.vis,
                s.h,
                order,
            )
            .map_err(BuildError::Correction)?,
        )
    } else {
        None
    };
    let transpose = Transpose::new_corrected(&rule, s.particles.len(), correction);
    Ok(Quadrature {
        nodal,
        rule,
        nodal_integration,
        transpose,
    })
}

/// The bulk material (`material`, with `heat`) and its mass matrix over
/// the rule: factored when `discretization.mass` is consistent, row-sum
/// lumped otherwise.
fn material_and_mass(
    p: &Problem,
    rule: &crate::discretization::IntegrationRule,
    transpose: &Transpose,
) -> Result<(Box<dyn Material>, Mass), BuildError> {
    let material = material(p)?;
    let mass = Mass::new(
        rule,
        transpose,
        material.density(),
        p.discretization.mass == ps::MassKind::Consistent,
    )
    .map_err(BuildError::Mass)?;
    Ok((material, mass))
}

/// The loads and essential conditions of [`loads`].
struct Loads {
    tractions: Vec<TractionLoad>,
    constraints: Constraints,
    redundant: Vec<Redundant>,
    quasi_static_rows: Option<Vec<ConstraintRow>>,
}

/// The traction loads of the `boundary` entries with a traction or a
/// pressure (along the outward normal), the collocated constraints of the
/// explicit phase (`boundary`, `symmetry`; redundant rows dropped, `mass`
/// augmented) and, with `quasi_static`, that phase's deduplicated rows.
fn loads(
    p: &Problem,
    dom: &Domain,
    s: &Shapes,
    on_boundary: &[bool],
    nodal: &crate::discretization::ShapeTable,
    mass: &mut Mass,
) -> Result<Loads, BuildError> {
    let mut tractions = Vec::new();
    for bc in &p.boundary {
        let traction = match &bc.kind {
            ps::BoundaryKind::Traction { traction } => *traction,
            ps::BoundaryKind::Pressure { pressure } => {
                let n = outward_normal(dom, bc.segment);
                [-pressure * n[0], -pressure * n[1]]
            }
            _ => continue,
        };
        let force = assemble_traction(bc.segment, traction, s.h, s.particles, s.grid, s.mls, s.vis)
            .map_err(BuildError::Mls)?;
        tractions.push(TractionLoad {
            force,
            ramp: bc.ramp_time,
        });
    }
    // Integrated rows get their weights before the redundant ones are
    // dropped (the rule differs for them: `is_redundant`).
    let integrate = |rows: Vec<ConstraintRow>| match p.discretization.constraints {
        ps::ConstraintKind::Collocated => Ok(rows),
        ps::ConstraintKind::Integrated => integrate_rows(p, rows, s),
    };
    let rows = integrate(constraint_rows(
        p,
        s.particles,
        on_boundary,
        s.h,
        Phase::Explicit,
    )?)?;
    let quasi_static_rows = match &p.quasi_static {
        Some(_) => Some(dedupe_rows(integrate(constraint_rows(
            p,
            s.particles,
            on_boundary,
            s.h,
            Phase::QuasiStatic,
        )?)?)),
        None => None,
    };
    let (constraints, redundant) =
        Constraints::new(rows, nodal, mass).map_err(BuildError::Factor)?;
    Ok(Loads {
        tractions,
        constraints,
        redundant,
        quasi_static_rows,
    })
}

/// Integrated constraint rows (`discretization.constraints =
/// "integrated"`): the rows of each condition's particles, ordered along
/// its line (the segment of a `boundary` entry, the plane of a `symmetry`
/// entry), get the coefficients
///
/// ```text
/// c_JI = ∫ ψ_J N_I ds / ∫ ψ_J ds,
/// ```
///
/// ψ_J the piecewise-linear hat on the line's particles (1 at X_J, 0 at its
/// neighbours), so the row says that the ψ_J-weighted mean of a · v along
/// the line is the prescribed value. This is the Lagrange-multiplier method
/// with the multiplier interpolated along the boundary (Belytschko, Lu &
/// Gu 1994): the multiplier space holds the constants, so a uniform
/// reaction is represented exactly and the discrete solution of a linear
/// patch reproduces it, which collocation (c_JI = N_I(X_J)) does not where
/// a constrained line ends at a free edge. Two particles of a line farther
/// apart than 2h are not neighbours (a hole or notch interrupts the line);
/// a particle with no neighbour keeps its collocation row. The integrals
/// use the traction loads' rule (two Gauss points per piece of at most h/2).
/// A value that varies linearly along the line (`velocity_end`) is read at
/// the hat's centroid, which is its hat mean. Two particles are neighbours
/// only when the chord between them stays in the material.
fn integrate_rows(
    p: &Problem,
    mut rows: Vec<ConstraintRow>,
    s: &Shapes,
) -> Result<Vec<ConstraintRow>, BuildError> {
    use crate::discretization::quadrature::segment_quadrature;
    let tangent = |source: usize| -> [f64; 2] {
        if source < p.boundary.len() {
            let seg = p.boundary[source].segment;
            unit([seg[1][0] - seg[0][0], seg[1][1] - seg[0][1]])
        } else {
            let n = unit(p.geometry.symmetry[source - p.boundary.len()].normal);
            [-n[1], n[0]]
        }
    };
    let mut sources: Vec<usize> = rows.iter().map(|r| r.source).collect();
    sources.sort_unstable();
    sources.dedup();
    type Hat = (Vec<(u32, f64)>, [f64; 2]);
    let mut weights: std::collections::BTreeMap<(usize, usize), Hat> = Default::default();
    let mut row = Vec::new();
    for src in sources {
        let t = tangent(src);
        let mut on: Vec<usize> = rows
            .iter()
            .filter(|r| r.source == src)
            .map(|r| r.particle)
            .collect();
        let x = |i: usize| s.particles[i];
        let along = |i: usize| x(i)[0] * t[0] + x(i)[1] * t[1];
        on.sort_by(|&a, &b| along(a).total_cmp(&along(b)));
        on.dedup();
        for (k, &j) in on.iter().enumerate() {
            // Neighbours along the line: within 2h and with the chord between
            // them inside the material (not across a notch mouth or a hole).
            let near = |o: Option<&usize>| {
                o.copied().filter(|&i| {
                    geometry::dist(x(i), x(j)) <= 2.0 * s.h && s.vis.visible(x(j), x(i))
                })
            };
            let prev = if k > 0 { near(on.get(k - 1)) } else { None };
            let next = near(on.get(k + 1));
            if prev.is_none() && next.is_none() {
                continue;
            }
            let mut acc: std::collections::BTreeMap<u32, f64> = Default::default();
            let (mut total, mut centroid) = (0.0, [0.0; 2]);
            for o in [prev, next].into_iter().flatten() {
                // ψ_J falls from 1 at X_J to 0 at X_o along the piece.
                let (a, b) = (x(j), x(o));
                let len = geometry::dist(a, b);
                for (q, w) in segment_quadrature([a, b], s.h) {
                    let psi = 1.0 - geometry::dist(q, a) / len;
                    shape_row(q, s.particles, s.grid, s.mls, s.vis, &mut row)
                        .map_err(BuildError::Mls)?;
                    for &(i, n, _) in &row {
                        *acc.entry(i).or_insert(0.0) += w * psi * n;
                    }
                    total += w * psi;
                    centroid[0] += w * psi * q[0];
                    centroid[1] += w * psi * q[1];
                }
            }
            weights.insert(
                (src, j),
                (
                    acc.into_iter().map(|(i, c)| (i, c / total)).collect(),
                    [centroid[0] / total, centroid[1] / total],
                ),
            );
        }
    }
    for r in &mut rows {
        if let Some((w, c)) = weights.get(&(r.source, r.particle)) {
            r.weights = Some(w.clone());
            // A value linear along the segment (`velocity_end`): its hat
            // mean is its value at the hat's centroid.
            if let Some(bc) = p.boundary.get(r.source) {
                if let ps::BoundaryKind::Velocity {
                    velocity,
                    velocity_end: Some(ve),
                    ..
                } = &bc.kind
                {
                    let v = along_segment(bc.segment, *velocity, *ve, *c);
                    r.value = r.dir[0] * v[0] + r.dir[1] * v[1];
                }
            }
        }
    }
    Ok(rows)
}

/// The initial velocity coefficients from `initial_velocity`: v_I = v0 for
/// the particles in each entry's region (exact for a uniform field by the
/// partition of unity; a later entry wins), zero elsewhere.
fn initial_velocity(p: &Problem, particles: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut initial_velocity = vec![[0.0; 2]; particles.len()];
    for iv in &p.initial_velocity {
        for (i, x) in particles.iter().enumerate() {
            let inside = match iv.region {
                None => true,
                Some([lo, hi]) => x[0] >= lo[0] && x[0] <= hi[0] && x[1] >= lo[1] && x[1] <= hi[1],
            };
            if inside {
                initial_velocity[i] = iv.velocity;
            }
        }
    }
    initial_velocity
}

/// The row-sum lumped mass of each particle, m_J (S² = 1), which the
/// enriched unknowns of cracked particles and the impactor's contacts use;
/// empty when the scene has neither (`fracture`, `impactor`).
fn lumped_mass(
    p: &Problem,
    cracked: bool,
    rule: &crate::discretization::IntegrationRule,
    transpose: &Transpose,
    material: &dyn Material,
) -> Result<Vec<f64>, BuildError> {
    if cracked || p.impactor.is_some() {
        crate::solver::mass::lumped(rule, transpose, material.density()).map_err(BuildError::Mass)
    } else {
        Ok(Vec::new())
    }
}

/// The fracture part of the model, from [`fracture`].
struct Fracture {
    cracks: Option<crate::fracture::CrackSet>,
    growth: Option<crate::fracture::GrowthSettings>,
    stability_every: usize,
}

/// The crack set with the lumped mass of its enriched unknowns, the growth
/// settings when `fracture.growth` is on ([`growth_settings`]) and the
/// steps between material-stability checks (`fracture.stability_every`).
fn fracture(
    p: &Problem,
    cracks: Option<crate::fracture::CrackSet>,
    lumped: &[f64],
    h: f64,
) -> Fracture {
    Fracture {
        cracks: cracks.map(|mut c| {
            c.mass = c.particles.iter().map(|&i| lumped[i]).collect();
            c
        }),
        growth: p.fracture.growth.then(|| growth_settings(p, h)),
        stability_every: p.fracture.stability_every,
    }
}

/// The stable step and the step count of [`time_steps`].
struct Steps {
    stable: StableStep,
    dt: f64,
    steps: usize,
}

/// The critical step (power iteration on the mass and stiffness), the step
/// used (`time.safety` × critical) and the steps to `time.end`.
fn time_steps(
    p: &Problem,
    rule: &crate::discretization::IntegrationRule,
    transpose: &Transpose,
    mass: &mut Mass,
    material: &dyn Material,
) -> Steps {
    let stable = stable_step(rule, transpose, mass, material.lame(), 1e-4, 400);
    let dt = p.time.safety * stable.dt_critical;
    let steps = (p.time.end / dt).ceil() as usize;
    Steps { stable, dt, steps }
}

/// The impactor of `impactor` (face, velocity, mass, penalty; an elastic
/// bar with `elastic`, its chain sized for dt) in contact with the
/// boundary particles within h/2 of its face, each with the penalty
/// stiffness κ m_J/dt² (so it follows the step); None without one.
fn impactor(
    p: &Problem,
    particles: &[[f64; 2]],
    on_boundary: &[bool],
    lumped: &[f64],
    dt: f64,
    h: f64,
) -> Result<Option<crate::physics::impactor::Impactor>, BuildError> {
    p.impactor
        .as_ref()
        .map(|i| {
            let mut imp = crate::physics::impactor::Impactor::new(
                i.face,
                i.velocity,
                i.mass,
                i.penalty,
                particles,
                on_boundary,
                lumped,
                dt,
                0.5 * h,
            );
            if let Some(e) = &i.elastic {
                let width = geometry::dist(i.face[0], i.face[1]);
                let contact: f64 = imp.contacts.iter().map(|c| c.1).sum();
                imp.bar = Some(
                    crate::physics::impactor::Bar::new(
                        i.mass,
                        width,
                        e.youngs_modulus,
                        e.density,
                        dt,
                        contact,
                    )
                    .map_err(BuildError::Impactor)?,
                );
            }
            Ok(imp)
        })
        .transpose()
}

/// The summary of the built model: `meta.title`, counts, the stable step,
/// memory and what it computes ([`computes`]).
fn scene_info(
    p: &Problem,
    model: &Model,
    steps: &Steps,
    estimate: u64,
    redundant: usize,
    visibility: bool,
) -> SceneInfo {
    SceneInfo {
        title: p.meta.title.clone(),
        particles: model.n(),
        boundary_particles: model.on_boundary.iter().filter(|&&b| b).count(),
        integration_points: model.rule.len(),
        neighbours_per_particle: model.nodal.mean_row_len(),
        neighbours_per_point: model.rule.shapes.mean_row_len(),
        area: model.rule.area(),
        dt_critical: steps.stable.dt_critical,
        power_iterations: steps.stable.iterations,
        power_change: steps.stable.last_change,
        dt: steps.dt,
        steps: steps.steps,
        memory_bytes: model.bytes(),
        memory_estimate: estimate,
        constraint_rows: model.constraints.len(),
        redundant_rows: redundant,
        wave_speeds: crate::material::wave_speeds(model.material.as_ref()),
        computes: computes(p, model, visibility),
    }
}

/// What the model computes, one line per part (momentum, integration,
/// material, heat, fracture, impactor, visibility when `visibility`,
/// constraints, adaptive step with `time.adaptive`).
fn computes(p: &Problem, model: &Model, visibility: bool) -> Vec<String> {
    let d = &p.discretization;
    let mut computes = vec![
        format!(
            "momentum: explicit central differences, {} mass",
            if d.mass == ps::MassKind::Consistent {
                "consistent (sparse Cholesky, factored once)"
            } else {
                "row-sum lumped"
            }
        ),
        format!(
            "integration: {}",
            if model.nodal_integration {
                "stabilised conforming nodal (SCNI)".to_string()
            } else {
                // The default (linear basis, no correction) keeps its
                // line; the options say themselves.
                let basis = match d.basis {
                    ps::MlsBasis::Linear => "",
                    ps::MlsBasis::Quadratic => ", quadratic basis",
                };
                let correction = match &model.transpose.correction {
                    None => String::new(),
                    Some(c) => format!(
                        ", variationally consistent test gradients (largest correction {:.2e} / h)",
                        c.largest()
                    ),
                };
                format!(
                    "Gauss {}x{} per background cell{basis}{correction}",
                    d.gauss_order, d.gauss_order
                )
            }
        ),
        format!("material: {}", model.material.name()),
        heat_line(model.heat.as_ref()),
        fracture_line(model.cracks.as_ref(), model.growth.as_ref()),
        match &model.impactor {
            None => "impactor: none".to_string(),
            Some(i) => match &i.bar {
                None => format!(
                    "impactor: rigid, {:.3e} kg/m at {:.3} m/s, penalty contact with {} particles",
                    i.mass,
                    i.speed,
                    i.contacts.len()
                ),
                Some(b) => format!(
                    "impactor: elastic bar, {:.3e} kg/m, {:.4} m long, wave speed {:.0} m/s ({} nodes, contact time 2L/c = {:.3e} s), at {:.3} m/s, penalty contact with {} particles",
                    i.mass,
                    b.length,
                    b.wave_speed,
                    b.masses.len(),
                    2.0 * b.length / b.wave_speed,
                    i.speed,
                    i.contacts.len()
                ),
            },
        },
        "implicit solver: none".to_string(),
    ];
    if visibility {
        computes.push("visibility criterion near notches/holes".into());
    }
    computes.push(format!(
        "constraints: {} rows (collocated multipliers)",
        model.constraints.len()
    ));
    if p.time.adaptive {
        computes.push(
            "adaptive time step: dt = min(dt, safety x dt_critical x min principal stretch) before every step"
                .into(),
        );
    }
    computes
}

/// The heat line of [`computes`].
fn heat_line(heat: Option<&crate::model::HeatModel>) -> String {
    match heat {
        None => "heat: off (no temperature storage)".to_string(),
        Some(hm) if hm.mode == ps::HeatMode::Adiabatic => {
            "heat: adiabatic (ΔT = β Δwᵖ/(ρ c_p) at integration points, no global system)"
                .to_string()
        }
        Some(hm) => format!(
            "heat: diffusive (ARKODE adaptive IMEX, rtol {:.1e}, faer Cholesky of C + γK; {})",
            hm.settings.rtol,
            if hm.only {
                "conduction alone, no momentum".to_string()
            } else {
                format!("staggered every {} explicit steps", hm.coupling_steps)
            }
        ),
    }
}

/// The fracture line of [`computes`].
fn fracture_line(
    cracks: Option<&crate::fracture::CrackSet>,
    growth: Option<&crate::fracture::GrowthSettings>,
) -> String {
    match (cracks, growth) {
        (None, _) => "fracture: off (no enrichment)".to_string(),
        (Some(c), None) => format!(
            "fracture: {} cracked particles (step enrichment, lumped enriched mass, crack visibility)",
            c.len()
        ),
        (Some(c), Some(g)) => {
            let strain = if g.band_strain_nonlocal { "the non-local " } else { "" };
            format!(
            "fracture: cracking particles, growth checked every {} steps at {} notch tips by {}; {}; {} pre-cracked particles",
            g.every,
            g.sites.len(),
            match (g.tensile_strength, g.band_strain) {
                (Some(sc), _) => format!(
                    "loss of stability{} or non-local σ₁ ≥ {sc:.3e} Pa (radius {:.3e} m)",
                    g.band_strain
                        .map_or(String::new(), |e| format!(" (mode II where {strain}ε̄ᵖ ≥ {e})")),
                    g.averaging_radius
                ),
                (None, Some(e)) => format!("loss of stability (mode II where {strain}ε̄ᵖ ≥ {e})"),
                (None, None) => "loss of stability".to_string(),
            } + &g.band_onset_strain.map_or(String::new(), |e| {
                format!(", a band starting at a notch where the non-local ε̄ᵖ ≥ {e}")
            }) + if g.hoop && g.tensile_strength.is_some() {
                ", stress cracks along the maximum non-local hoop stress"
            } else {
                ""
            } + match (g.band, g.band_shear) {
                (true, true) => ", band enrichment",
                (true, false) => ", mode-I cracks band-enriched, shear bands on their own particles",
                _ => "",
            },
            match &g.law {
                Some(l) => format!("cohesive t_max {:.3e} Pa, G {:.3e} J/m²", l.strength, l.energy()),
                None if g.cut => {
                    "traction-free, mode-I particles cut their neighbours' shape functions".to_string()
                }
                None => "traction-free (contact only)".to_string(),
            },
            c.len()
        )
        }
    }
}

/// Distance, in spacings, below which two mutually visible particles next to the
/// boundary make `check`, `info` and `run` warn.
pub const CLOSE_WARNING: f64 = 0.4;
/// Distance, in spacings, below which they are an error: the MLS moment matrix of a
/// pair closer than 10⁻³ h is singular to about six digits.
pub const CLOSE_ERROR: f64 = 1e-3;

/// Warnings about the particle arrangement near the boundary (see
/// [`geometry::close_boundary_pairs`]), one line each, naming the key
/// `particles.spacing`, the value and the place; an error when two visible
/// particles (nearly) coincide.
pub fn boundary_warnings(p: &Problem) -> Result<Vec<String>, BuildError> {
    let dom = domain(p)?;
    // A scene that cannot be built is refused by `build` with its reason
    // (memory); the particles are not generated here for it.
    if let Some(available) = available_memory() {
        if memory_estimate(p, dom.area()) > available {
            return Ok(Vec::new());
        }
    }
    close_pair_warnings(&particles_of(p, false)?, p.particles.spacing)
}

/// [`boundary_warnings`] for particles already made.
fn close_pair_warnings(prepared: &Prepared, h: f64) -> Result<Vec<String>, BuildError> {
    let (dom, set) = (&prepared.domain, &prepared.particles);
    let pairs = geometry::close_boundary_pairs(dom, set, h, CLOSE_WARNING);
    let Some(&(i, j, d)) = pairs.first() else {
        return Ok(Vec::new());
    };
    let (a, b) = (set.positions[i], set.positions[j]);
    if d < CLOSE_ERROR * h {
        return Err(BuildError::Geometry {
            key: "particles.spacing".into(),
            error: GeometryError::InvalidParticles {
                index: j,
                detail: format!(
                    "boundary particles at {a:?} and {b:?} are {d:.3e} m apart ({:.1e} of the spacing {h:e} m): a boundary feature is far smaller than the spacing",
                    d / h
                ),
            },
        });
    }
    Ok(vec![format!(
        "particles.spacing = {h:e}: {} pairs of particles near the boundary are closer than {CLOSE_WARNING} h; the closest, {d:.3e} m ({:.2} h) apart, at {a:?} and {b:?}: a boundary feature (corners closer than the spacing, a short edge between corners, a notch cap) is smaller than the spacing, so the integration near it is under-resolved and the stress there is not reliable; refine the spacing or simplify the boundary",
        pairs.len(),
        d / h
    )])
}

/// The initial temperature T₀ + Σ perturbations at X [K].
pub fn initial_temperature(heat: &ps::Heat, t0: f64, x: [f64; 2]) -> f64 {
    let coord = |a: ps::Axis| match a {
        ps::Axis::X => x[0],
        ps::Axis::Y => x[1],
    };
    heat.initial.iter().fold(t0, |t, d| {
        t + match d {
            ps::TemperaturePerturbation::Sine {
                amplitude,
                wavelength,
                axis,
                origin,
            } => {
                amplitude
                    * (2.0 * std::f64::consts::PI * (coord(*axis) - origin) / wavelength).sin()
            }
            ps::TemperaturePerturbation::Gaussian {
                amplitude,
                center,
                width,
                axis,
            } => amplitude * (-((coord(*axis) - center) / width).powi(2)).exp(),
        }
    })
}

/// The uniform initial temperature T₀ of a problem [K]: `heat.initial_temperature`,
/// else the Johnson–Cook room temperature, else 293.15 K.
pub fn base_temperature(p: &Problem) -> f64 {
    p.heat.initial_temperature.unwrap_or(match &p.material {
        ps::Material::JohnsonCook {
            room_temperature, ..
        } => *room_temperature,
        _ => 293.15,
    })
}

/// The heat part of the model from `heat` (None when `heat.mode` is off):
/// the thermal constants, the initial temperature at the integration
/// points and, when diffusive, the assembled capacity and conduction
/// system with `heat.boundary` (Nitsche factor `heat.nitsche`) and the
/// IMEX settings.
fn heat_model(
    p: &Problem,
    material: &dyn Material,
    rule: &crate::discretization::IntegrationRule,
    tr: &Transpose,
    s: &Shapes,
    dom: &Domain,
) -> Result<Option<crate::model::HeatModel>, BuildError> {
    use crate::physics::heat::{self, ShapeContext, ThermalBoundary, ThermalConstants};
    let hp = &p.heat;
    if hp.mode == ps::HeatMode::Off {
        return Ok(None);
    }
    let constants = ThermalConstants {
        density: material.density(),
        specific_heat: hp.specific_heat,
        conductivity: hp.conductivity,
        taylor_quinney: hp.taylor_quinney,
    };
    let t0 = base_temperature(p);
    let initial_points: Vec<f64> = rule
        .points
        .iter()
        .map(|&x| initial_temperature(hp, t0, x))
        .collect();
    let system = if hp.mode == ps::HeatMode::Diffusive {
        let boundary: Vec<ThermalBoundary> = hp
            .boundary
            .iter()
            .map(|b| match *b {
                ps::HeatBoundary::Temperature {
                    segment,
                    temperature,
                } => ThermalBoundary::Temperature {
                    segment,
                    value: temperature,
                },
                ps::HeatBoundary::Flux { segment, flux } => ThermalBoundary::Flux {
                    segment,
                    value: flux,
                },
                ps::HeatBoundary::Convection {
                    segment,
                    coefficient,
                    ambient,
                } => ThermalBoundary::Convection {
                    segment,
                    coefficient,
                    ambient,
                },
            })
            .collect();
        let inside = |x: [f64; 2]| dom.contains(x);
        let ctx = ShapeContext {
            particles: s.particles,
            grid: s.grid,
            mls: s.mls,
            vis: s.vis,
            spacing: s.h,
            body: &inside,
        };
        Some(
            heat::assemble(rule, tr, constants, &boundary, hp.nitsche, &ctx)
                .map_err(BuildError::Mls)?,
        )
    } else {
        None
    };
    Ok(Some(crate::model::HeatModel {
        mode: hp.mode,
        constants,
        system,
        initial_points,
        settings: crate::time::arkode::ImexSettings {
            rtol: hp.rtol,
            atol: hp.atol,
            max_steps: hp.max_steps,
        },
        coupling_steps: hp.coupling_steps,
        only: hp.only,
    }))
}

/// Loads, validates and checks the geometry of a problem file, all without
/// building the model: what `cpm check` does. Geometry mistakes (a notch
/// outside the plate, overlapping holes) are reported with their key like
/// every other mistake.
pub fn check(path: &std::path::Path) -> Result<Problem, crate::problem::ProblemError> {
    check_with(path, &[])
}

/// [`check`] with `--set key.path=value` overrides.
pub fn check_with(
    path: &std::path::Path,
    overrides: &[String],
) -> Result<Problem, crate::problem::ProblemError> {
    check_prepared(path, overrides).map(|(p, _)| p)
}

/// [`check_with`], handing back the particles it generated for
/// [`build_prepared`].
pub fn check_prepared(
    path: &std::path::Path,
    overrides: &[String],
) -> Result<(Problem, Prepared), crate::problem::ProblemError> {
    let p = crate::problem::load_with(path, overrides)?;
    let diagnostic = |key: String, message: String| {
        crate::problem::ProblemError::new(
            path.display().to_string(),
            vec![crate::problem::Diagnostic::new(key, message, None)],
        )
    };
    match preflight(&p) {
        Ok(prepared) => Ok((p, prepared)),
        Err(BuildError::Geometry { key, error }) => Err(diagnostic(key, error.to_string())),
        // The message already starts with its key.
        Err(BuildError::EmptyBoundary { key }) => Err(diagnostic(
            key,
            "selects no boundary particle (is the segment on the boundary? raise its tolerance)"
                .into(),
        )),
        Err(e @ BuildError::Memory { .. }) => {
            Err(diagnostic("particles.spacing".into(), e.to_string()))
        }
        Err(e) => Err(diagnostic("geometry".into(), e.to_string())),
    }
}
