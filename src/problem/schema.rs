//! The problem file schema: what a `.toml` scene may say, with SI units.
//!
//! Every struct denies unknown fields, so a misspelt key is an error, never
//! silently ignored. Defaults are chosen for accuracy first (the users of cpm
//! trade speed for accuracy on purpose); each default says why it is what it
//! is. Semantic checks (signs, ranges, geometry) live in `validate.rs`.

use serde::{Deserialize, Serialize};

/// A 2D point or vector `[x, y]` in metres (or m/s, Pa, depending on the key).
pub type Vec2 = [f64; 2];

/// The whole problem file.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Problem {
    /// Free-form description (title, source, what the scene shows).
    #[serde(default)]
    pub meta: Meta,
    /// The reference (undeformed) shape of the body.
    pub geometry: Geometry,
    /// How particles are placed.
    pub particles: Particles,
    /// Shape functions, integration and mass matrix.
    #[serde(default)]
    pub discretization: Discretization,
    /// The bulk material.
    pub material: Material,
    /// Essential and natural boundary conditions, applied in order.
    #[serde(default)]
    pub boundary: Vec<Boundary>,
    /// Initial velocity regions (zero velocity elsewhere).
    #[serde(default)]
    pub initial_velocity: Vec<InitialVelocity>,
    /// Time integration.
    pub time: Time,
    /// What is written and where.
    #[serde(default)]
    pub output: Output,
    /// A quasi-static preload phase before the explicit one (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quasi_static: Option<QuasiStatic>,
    /// Heat: temperature field, plastic heating, conduction (absent: off).
    #[serde(default, skip_serializing_if = "Heat::is_off")]
    pub heat: Heat,
    /// Fracture: cracked particles (absent: none).
    #[serde(default, skip_serializing_if = "Fracture::is_empty")]
    pub fracture: Fracture,
    /// A rigid impactor striking the body with penalty contact (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impactor: Option<Impactor>,
}

/// The `[impactor]` section: a rigid flat-faced body of mass M moving with
/// velocity V along the face normal, in penalty contact with the boundary
/// particles that lie in front of its face.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Impactor {
    /// The impactor's contact face at t = 0, `[[x0, y0], [x1, y1]]` [m].
    pub face: [Vec2; 2],
    /// Initial velocity [m/s]; the impactor moves along the face normal
    /// pointing at the body, so only that component counts.
    pub velocity: Vec2,
    /// Mass per unit thickness [kg/m].
    pub mass: f64,
    /// Penalty stiffness of each contact particle as a fraction of
    /// m_I / Δt² (m_I the particle's lumped mass): 0.25 keeps the
    /// contact spring's ω Δt at 0.5, inside the explicit stability limit.
    #[serde(default = "penalty")]
    pub penalty: f64,
    /// An elastic projectile instead of a rigid one (absent: rigid): a bar
    /// along the face normal, as wide as the face and as long as `mass`
    /// makes it at this density, whose axial waves (speed √(E/ρ)) are
    /// resolved in the step (src/physics/impactor.rs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elastic: Option<ElasticImpactor>,
}

/// The material of an elastic impactor.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ElasticImpactor {
    /// Young's modulus of the bar [Pa].
    pub youngs_modulus: f64,
    /// Density [kg/m³]; with `mass` and the face length it sets the length.
    pub density: f64,
}

fn penalty() -> f64 {
    0.25
}

fn one() -> usize {
    1
}

/// The `[fracture]` section (cracking particles).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fracture {
    /// Pre-cracks: straight segments whose particles are cracked from the
    /// start (within a quarter spacing of the segment).
    #[serde(default)]
    pub initial_cracks: Vec<InitialCrack>,
    /// Steps between two material-stability checks (the acoustic tensor of
    /// the consistent tangent at every integration point; 0 = never). A
    /// check costs about two material updates per point; the result is the
    /// `stability` output field and the `fracture` block of the summary.
    #[serde(default)]
    pub stability_every: usize,
    /// Cracks initiate and grow during the run (the cracking particles
    /// method): new cracks start at the notch tips, grow from their tips
    /// by the cracking rules (docs/fracture.md).
    #[serde(default)]
    pub growth: bool,
    /// Steps between two growth checks at the crack fronts.
    #[serde(default = "one")]
    pub growth_every: usize,
    /// det Q / (μ(λ+2μ)) at or below which a point has lost stability
    /// (0: exact loss of ellipticity).
    #[serde(default)]
    pub stability_threshold: f64,
    /// Maximum principal (Cauchy) stress at which a point cracks in mode I
    /// as well [Pa] (absent: the stability criterion alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensile_strength: Option<f64>,
    /// Radius of the non-local stress average of the principal-stress
    /// criterion [m] (absent: two spacings, so it shrinks with the spacing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub averaging_radius: Option<f64>,
    /// Equivalent plastic strain a point must have reached for its loss of
    /// stability to advance a mode-II crack (a shear band) there (absent:
    /// loss of stability alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band_strain: Option<f64>,
    /// Non-local equivalent plastic strain (averaged over
    /// `averaging_radius`) at which a loss of stability at a notch tip
    /// starts a shear band (absent: the local `band_strain`, as for growth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band_onset_strain: Option<f64>,
    /// `band_strain` is read on the non-local equivalent plastic strain of
    /// the candidate particle (the mean over `averaging_radius`, as for
    /// `band_onset_strain`) instead of at its integration points.
    #[serde(default)]
    pub band_strain_nonlocal: bool,
    /// Radius of the crack front, in particle spacings: the uncracked
    /// particles within it of a tip (or a notch tip) are the candidates.
    #[serde(default = "front_radius")]
    pub front_radius: f64,
    /// Radius of the front at a notch tip, in particle spacings (absent:
    /// `front_radius`): the candidates for a crack's first particle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notch_radius: Option<f64>,
    /// Largest turn of a new segment against the tip segment it grows
    /// from [degrees] (orientation continuity).
    #[serde(default = "max_kink")]
    pub max_kink: f64,
    /// The cohesive law along the crack segments (false: traction-free
    /// cracks with contact only).
    #[serde(default)]
    pub cohesion: bool,
    /// Cohesive strength t_max [Pa] (with `cohesion`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesive_strength: Option<f64>,
    /// Fracture energy G = t_max δ_max / 2 [J/m²] (with `cohesion`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture_energy: Option<f64>,
    /// Time window τ of the crack-speed estimate [s]: the least-squares slope
    /// of the crack length over the growth events in [t − τ, t].
    #[serde(default = "speed_window")]
    pub speed_window: f64,
    /// How a grown crack is represented (docs/fracture.md): "particle"
    /// (each cracked particle enriched with its own segment; traction-free
    /// mode-I cracks also cut their neighbours' shape functions) or "band"
    /// (every particle whose support the crack path crosses is enriched
    /// with the step across the path; nothing is cut, no point dropped).
    #[serde(default)]
    pub enrichment: CrackEnrichment,
    /// How a crack the principal-stress criterion grows picks its path
    /// (docs/fracture.md, rule 4): "stress" (the candidate with the
    /// largest non-local σ₁, its segment normal to σ₁) or "hoop" (the
    /// direction of the largest non-local hoop stress at the averaging
    /// radius around the tip, through the candidate nearest to that ray).
    #[serde(default)]
    pub direction: CrackDirection,
}

/// The path rule of cracks grown by the principal-stress criterion.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CrackDirection {
    /// The candidate with the largest non-local σ₁; the segment normal to
    /// its σ₁ direction.
    #[default]
    Stress,
    /// The maximum hoop stress of the non-local field at the averaging
    /// radius around the tip; the candidate nearest to that ray.
    Hoop,
}

/// The representation of grown cracks.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CrackEnrichment {
    /// The cracked particles alone, each with its own segment.
    #[default]
    Particle,
    /// Every particle whose support the crack path crosses.
    Band,
    /// Opening (mode-I) cracks as `Band`, shear bands (mode-II cracks) as
    /// `Particle` (docs/fracture.md, *Mixed representation*).
    Mixed,
}

fn front_radius() -> f64 {
    1.5
}
fn max_kink() -> f64 {
    30.0
}
fn speed_window() -> f64 {
    4.0e-6
}

impl Default for Fracture {
    fn default() -> Self {
        Fracture {
            initial_cracks: Vec::new(),
            stability_every: 0,
            growth: false,
            growth_every: 1,
            stability_threshold: 0.0,
            tensile_strength: None,
            averaging_radius: None,
            band_strain: None,
            band_onset_strain: None,
            band_strain_nonlocal: false,
            front_radius: front_radius(),
            notch_radius: None,
            max_kink: max_kink(),
            cohesion: false,
            cohesive_strength: None,
            fracture_energy: None,
            speed_window: speed_window(),
            enrichment: CrackEnrichment::default(),
            direction: CrackDirection::default(),
        }
    }
}

impl Fracture {
    /// True when the section says nothing.
    pub fn is_empty(&self) -> bool {
        self.initial_cracks.is_empty() && self.stability_every == 0 && !self.growth
    }
}

/// A pre-crack.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialCrack {
    /// The crack segment `[[x0, y0], [x1, y1]]` [m].
    pub segment: [Vec2; 2],
}

/// How the temperature evolves (defined beside the heat physics, which
/// the model and the time integrator read it from).
pub use crate::physics::heat::HeatMode;

/// The `[heat]` section.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Heat {
    /// off | adiabatic | diffusive. Default off.
    #[serde(default)]
    pub mode: HeatMode,
    /// Specific heat c_p [J/(kg K)].
    #[serde(default)]
    pub specific_heat: f64,
    /// Thermal conductivity k [W/(m K)] (diffusive mode).
    #[serde(default)]
    pub conductivity: f64,
    /// Taylor–Quinney coefficient β: the fraction of plastic work turned
    /// into heat. Default 0.9, the classical value for metals (Taylor &
    /// Quinney 1934).
    #[serde(default = "default_taylor_quinney")]
    pub taylor_quinney: f64,
    /// Uniform initial temperature T₀ [K]. Default: the Johnson–Cook room
    /// temperature (no thermal softening at the start), else 293.15 K.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_temperature: Option<f64>,
    /// Perturbations added to T₀ (sine modes, Gaussian bands).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub initial: Vec<TemperaturePerturbation>,
    /// Thermal boundary conditions (diffusive mode). Default: insulated.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub boundary: Vec<HeatBoundary>,
    /// ARKODE relative tolerance. Default 1e-6: the temperature error of the
    /// time integration stays far below the spatial error of any
    /// practical particle spacing (docs/thermal.md measures it).
    #[serde(default = "default_heat_rtol")]
    pub rtol: f64,
    /// ARKODE absolute tolerance [K]. Default 1e-6 K (with temperatures of
    /// hundreds of kelvin, the relative tolerance governs).
    #[serde(default = "default_heat_atol")]
    pub atol: f64,
    /// Explicit momentum steps per heat advance (staggered coupling,
    /// diffusive mode). Default 10: conduction over ten mechanical steps
    /// moves heat by far less than one particle spacing, while the
    /// factorisation of C + γK is amortised (docs/thermal.md measures the
    /// splitting error).
    #[serde(default = "default_coupling_steps")]
    pub coupling_steps: usize,
    /// ARKODE's step limit per heat advance. Default 100 000.
    #[serde(default = "default_heat_max_steps")]
    pub max_steps: usize,
    /// Nitsche penalty factor β_N of prescribed temperatures (the penalty
    /// is β_N k / h). Default 100: large enough for coercivity with cubic
    /// spline supports of dilation up to 3, small enough to keep C + γK
    /// well conditioned.
    #[serde(default = "default_nitsche")]
    pub nitsche: f64,
    /// Conduction alone, no mechanics (heat verification scenes; diffusive
    /// mode only). Default false.
    #[serde(default)]
    pub only: bool,
}

impl Heat {
    /// True when heat is off (the section is then not written back).
    pub fn is_off(&self) -> bool {
        self.mode == HeatMode::Off
    }
}

impl Default for Heat {
    fn default() -> Self {
        Self {
            mode: HeatMode::Off,
            specific_heat: 0.0,
            conductivity: 0.0,
            taylor_quinney: default_taylor_quinney(),
            initial_temperature: None,
            initial: Vec::new(),
            boundary: Vec::new(),
            rtol: default_heat_rtol(),
            atol: default_heat_atol(),
            coupling_steps: default_coupling_steps(),
            max_steps: default_heat_max_steps(),
            nitsche: default_nitsche(),
            only: false,
        }
    }
}

fn default_taylor_quinney() -> f64 {
    0.9
}
fn default_heat_rtol() -> f64 {
    1e-6
}
fn default_heat_atol() -> f64 {
    1e-6
}
fn default_coupling_steps() -> usize {
    10
}
fn default_heat_max_steps() -> usize {
    100_000
}
fn default_nitsche() -> f64 {
    100.0
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x.
    #[default]
    X,
    /// y.
    Y,
}

/// A perturbation of the initial temperature.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TemperaturePerturbation {
    /// ΔT = A sin(2π (x_axis − origin) / wavelength).
    Sine {
        /// Amplitude A [K].
        amplitude: f64,
        /// Wavelength [m].
        wavelength: f64,
        /// Along which coordinate. Default x.
        #[serde(default)]
        axis: Axis,
        /// Where the sine is zero [m]. Default 0.
        #[serde(default)]
        origin: f64,
    },
    /// ΔT = A exp(−((x_axis − center) / width)²): a band across the other axis.
    Gaussian {
        /// Amplitude A [K].
        amplitude: f64,
        /// Centre of the band [m].
        center: f64,
        /// Half width (1/e) [m].
        width: f64,
        /// Along which coordinate. Default y (a horizontal band).
        #[serde(default = "axis_y")]
        axis: Axis,
    },
}

fn axis_y() -> Axis {
    Axis::Y
}

/// A thermal boundary condition on a boundary segment (diffusive mode).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HeatBoundary {
    /// Prescribed temperature T̄ [K], imposed weakly by Nitsche's method.
    Temperature {
        /// The segment `[[x0, y0], [x1, y1]]` [m].
        segment: [Vec2; 2],
        /// T̄ [K].
        temperature: f64,
    },
    /// Prescribed heat flux into the body q̄ [W/m²].
    Flux {
        /// The segment [m].
        segment: [Vec2; 2],
        /// q̄ [W/m²] (positive: heat flows in).
        flux: f64,
    },
    /// Convection q = h (T_∞ − T).
    Convection {
        /// The segment [m].
        segment: [Vec2; 2],
        /// Film coefficient h [W/(m² K)].
        coefficient: f64,
        /// Ambient temperature T_∞ [K].
        ambient: f64,
    },
}

/// The quasi-static phase: Newton–Raphson on the EFG residual with the
/// consistent tangent, load factor λ from 0 to 1 on prescribed displacements
/// and tractions.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QuasiStatic {
    /// Load increments. Default 10: small enough that Newton converges in a
    /// few iterations from a plastic state; cut back automatically if not.
    #[serde(default = "default_load_steps")]
    pub load_steps: usize,
    /// Relative residual tolerance. Default 1e-8: well below any stress
    /// the explicit phase resolves, far above round-off.
    #[serde(default = "default_newton_tolerance")]
    pub tolerance: f64,
    /// Newton iterations per attempt before a cut-back. Default 12.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Halvings of a failed load increment before giving up. Default 8 (1/256 of a step).
    #[serde(default = "default_max_cutbacks")]
    pub max_cutbacks: usize,
    /// Run the quasi-static phase alone, with no explicit phase after it
    /// (static verification scenes). Default false: preload then explicit.
    #[serde(default)]
    pub only: bool,
}

impl Default for QuasiStatic {
    fn default() -> Self {
        Self {
            load_steps: default_load_steps(),
            tolerance: default_newton_tolerance(),
            max_iterations: default_max_iterations(),
            max_cutbacks: default_max_cutbacks(),
            only: false,
        }
    }
}

fn default_load_steps() -> usize {
    10
}
fn default_newton_tolerance() -> f64 {
    1e-8
}
fn default_max_iterations() -> usize {
    12
}
fn default_max_cutbacks() -> usize {
    8
}

/// Free-form description of a scene.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Short title, shown by `cpm info` and in the run summary.
    #[serde(default)]
    pub title: String,
    /// Longer description: source of the scene, loading convention, expected result.
    #[serde(default)]
    pub description: String,
}

/// The reference geometry: an outer shape minus notches and holes.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// The outer shape.
    pub shape: Shape,
    /// Slits cut into the body (round tip).
    #[serde(default)]
    pub notches: Vec<NotchSpec>,
    /// Holes cut out of the body.
    #[serde(default)]
    pub holes: Vec<HoleSpec>,
    /// Symmetry planes of a reduced model: particles on each line get a
    /// symmetry roller (zero normal velocity), exactly as a `roller` boundary.
    #[serde(default)]
    pub symmetry: Vec<SymmetryPlane>,
}

/// The outer shape of the body.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// Axis-aligned rectangle.
    Rectangle {
        /// Lower-left corner [m].
        #[serde(default)]
        origin: Vec2,
        /// Width and height [m].
        size: Vec2,
    },
    /// Simple polygon (either orientation; stored counter-clockwise).
    Polygon {
        /// Vertices [m], at least 3, not repeating the first.
        vertices: Vec<Vec2>,
    },
}

/// A slit: the points within `width/2` of the segment from `start` along
/// `direction`, with a round tip whose apex lies `length` from `start`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NotchSpec {
    /// Where the slit begins, on (or just outside) the outer boundary [m].
    pub start: Vec2,
    /// Direction into the body (normalised on reading; must not be zero).
    pub direction: Vec2,
    /// Distance from `start` to the apex of the round tip [m].
    pub length: f64,
    /// Width of the slit; the tip radius is `width/2` [m].
    pub width: f64,
}

/// A hole cut out of the body.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HoleSpec {
    /// Circular hole.
    Circle {
        /// Centre [m].
        center: Vec2,
        /// Radius [m].
        radius: f64,
    },
    /// Polygonal hole.
    Polygon {
        /// Vertices [m], at least 3.
        vertices: Vec<Vec2>,
    },
}

/// A symmetry line of a reduced model.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SymmetryPlane {
    /// A point on the line [m].
    pub point: Vec2,
    /// Normal of the line (normalised on reading; must not be zero).
    pub normal: Vec2,
}

/// Particle placement.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    /// Target particle distance h [m].
    pub spacing: f64,
    /// Arrangement of the interior particles (boundary particles are always
    /// placed along the boundary at about `spacing`).
    #[serde(default)]
    pub arrangement: Arrangement,
    /// Jitter amplitude as a fraction of the spacing, for `jittered` (0 ≤ a < 0.5).
    /// Default 0.25: enough to break the lattice symmetry, far from merging particles.
    #[serde(default = "default_jitter")]
    pub jitter: f64,
    /// Seed of the random arrangements (`jittered`, `unstructured`); the same
    /// seed gives the same particles.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_jitter() -> f64 {
    0.25
}
fn default_seed() -> u64 {
    1
}

/// How the interior particles are placed.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Arrangement {
    /// Square lattice of pitch `spacing`.
    Regular,
    /// Lattice with seeded random offsets.
    Jittered,
    /// Near-uniform spacing without lattice alignment (Poisson-disk sampling):
    /// the source paper's arrangement, and the default for that reason.
    #[default]
    Unstructured,
}

/// Shape functions, integration and mass.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Discretization {
    /// Support radius (or half-width) as a multiple of the spacing. Default 2.0:
    /// with a linear basis a support must cover at least 3 non-collinear
    /// particles everywhere; 2.0 gives about 12 neighbours on a lattice and a
    /// well-conditioned moment matrix on unstructured sets.
    #[serde(default = "default_dilation")]
    pub dilation: f64,
    /// Support shape.
    #[serde(default)]
    pub support: Support,
    /// Polynomial basis of the MLS approximation.
    #[serde(default)]
    pub basis: MlsBasis,
    /// How essential conditions (boundary velocities, displacements,
    /// rollers, fixed edges, symmetry planes) act on the non-interpolating
    /// MLS field.
    #[serde(default)]
    pub constraints: ConstraintKind,
    /// What the visibility criterion lets block a support.
    #[serde(default)]
    pub visibility: VisibilityKind,
    /// Integration scheme.
    #[serde(default)]
    pub integration: Integration,
    /// Correction of the test-function gradients at the Gauss points.
    #[serde(default)]
    pub correction: IntegrationCorrection,
    /// Gauss points per direction in each background cell (`gauss` only, 1..=8).
    /// Default 2: exact for the bilinear part and ≈4 points per particle.
    #[serde(default = "default_gauss_order")]
    pub gauss_order: usize,
    /// Background cell size as a multiple of the spacing (`gauss` only).
    /// Default 1.0: one cell per particle.
    #[serde(default = "default_cell_factor")]
    pub cell_factor: f64,
    /// Mass matrix.
    #[serde(default)]
    pub mass: MassKind,
}

fn default_library() -> String {
    "materials.toml".to_string()
}

fn default_dilation() -> f64 {
    2.0
}
fn default_gauss_order() -> usize {
    2
}
fn default_cell_factor() -> f64 {
    1.0
}

impl Default for Discretization {
    fn default() -> Self {
        Self {
            dilation: default_dilation(),
            support: Support::default(),
            basis: MlsBasis::default(),
            constraints: ConstraintKind::default(),
            visibility: VisibilityKind::default(),
            integration: Integration::default(),
            correction: IntegrationCorrection::default(),
            gauss_order: default_gauss_order(),
            cell_factor: default_cell_factor(),
            mass: MassKind::default(),
        }
    }
}

/// Support (domain of influence) shape.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Support {
    /// Disc of radius `dilation × spacing`.
    #[default]
    Circular,
    /// Square of half-width `dilation × spacing` (tensor-product weight).
    Rectangular,
}

/// Polynomial basis of the MLS shape functions.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MlsBasis {
    /// [1, x, y]: the paper's basis; stresses first-order accurate at a
    /// boundary.
    #[default]
    Linear,
    /// [1, x, y, x², xy, y²]: reproduces quadratic fields, so the stress
    /// at a traction-free edge converges one order faster; needs
    /// `dilation` ≥ 2.5 (3 recommended) and Gauss 3×3 or more, and costs
    /// 3.3–3.6× the default's solve on the Kirsch plate (docs/tradeoffs.md).
    Quadratic,
}

/// How an essential condition is imposed (src/physics/constraints.rs).
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// One row per boundary particle: the condition holds exactly at the
    /// particles. Fails the patch test where a constrained line ends at a
    /// free edge (an error of 0.7% of the stress at dilation 2, 7% at 3,
    /// that does not fall with the spacing; docs/verification.md).
    #[default]
    Collocated,
    /// One row per boundary particle J: the hat-weighted mean
    /// ∫ ψ_J (v − v̄) ds / ∫ ψ_J ds = 0 along the line, ψ_J the piecewise
    /// linear hat on the line's particles (Lagrange multipliers
    /// interpolated along the boundary, Belytschko, Lu & Gu 1994): passes
    /// the patch test.
    Integrated,
}

/// What blocks a support (the EFG visibility criterion).
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum VisibilityKind {
    /// The body's boundary, wherever the body is not convex (holes,
    /// notches, concave edges), and the cracks.
    #[default]
    Body,
    /// The cracks only: holes and concave edges do not cut supports. The
    /// criterion hides the neighbours along a concave arc from each other
    /// (the chord between two of them passes through the void), which cuts
    /// the shape functions there; where every void is wide compared with
    /// the support nothing across it is in a support anyway. Refused with
    /// `geometry.notches` (a slot narrower than the support would couple
    /// its faces) and with a hole narrower than a support
    /// (src/problem/validate.rs, `check_visibility`).
    Cracks,
}

/// Integration scheme of the weak form.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Integration {
    /// Background-cell Gauss quadrature: the accurate default.
    #[default]
    Gauss,
    /// Stabilised conforming nodal integration (Chen et al. 2001): the fast option.
    Nodal,
}

/// Correction of the quadrature (src/discretization/consistency.rs).
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegrationCorrection {
    /// The Gauss rule as it is.
    #[default]
    None,
    /// Variationally consistent integration (Chen, Hillman & Rüter 2013):
    /// the test gradients at the Gauss points are corrected so the rule
    /// satisfies the divergence identity of the basis's order, which makes
    /// the patch test pass to round-off with any `gauss_order` (quadratic
    /// basis: 2×2 allowed). Gauss integration only; refused with
    /// `fracture.initial_cracks`. Computed for the uncracked body: the enriched unknowns of cracks are not corrected,
    /// and a particle whose shape function a crack's row rebuild changes
    /// (the particle representation's cuts) loses its correction. The
    /// quasi-static tangent is then not symmetric (FGMRES preconditioned
    /// by the Cholesky route).
    Variational,
}

/// Mass matrix kind.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MassKind {
    /// Row-sum lumped: diagonal, cheapest.
    Lumped,
    /// Consistent M = ∫ ρ N_I N_J, factored once (sparse Cholesky): the
    /// accurate default (less dispersion).
    #[default]
    Consistent,
}

/// The bulk material. Tagged by `model`; Johnson–Cook joins this enum.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum Material {
    /// Compressible neo-Hookean (hyperelastic, robust in compression).
    NeoHookean {
        /// Reference density ρ₀ [kg/m³].
        density: f64,
        /// Young's modulus E [Pa].
        youngs_modulus: f64,
        /// Poisson's ratio ν (−1 < ν < 0.5).
        poisson_ratio: f64,
    },
    /// Saint Venant–Kirchhoff (linear in Green–Lagrange strain).
    SaintVenantKirchhoff {
        /// Reference density ρ₀ [kg/m³].
        density: f64,
        /// Young's modulus E [Pa].
        youngs_modulus: f64,
        /// Poisson's ratio ν (−1 < ν < 0.5).
        poisson_ratio: f64,
    },
    /// Johnson–Cook thermo-viscoplasticity (finite-strain J2, logarithmic
    /// elastic strain): σ_y = (A + B ε̄ᵖⁿ)(1 + C ln max(ε̇*, 1))(1 − T*ᵐ).
    JohnsonCook {
        /// Reference density ρ₀ [kg/m³].
        density: f64,
        /// Young's modulus E [Pa].
        youngs_modulus: f64,
        /// Poisson's ratio ν (−1 < ν < 0.5).
        poisson_ratio: f64,
        /// Initial yield stress A [Pa].
        a: f64,
        /// Hardening modulus B [Pa].
        b: f64,
        /// Hardening exponent n (> 0).
        n: f64,
        /// Rate sensitivity C (≥ 0).
        c: f64,
        /// Thermal softening exponent m (> 0).
        m: f64,
        /// Reference plastic strain rate ε̇₀ [1/s].
        reference_rate: f64,
        /// Room (reference) temperature [K].
        room_temperature: f64,
        /// Melting temperature [K] (> room temperature).
        melting_temperature: f64,
        /// Temperature of the body [K] while heat is off (isothermal).
        /// Default: the room temperature, where thermal softening vanishes.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        temperature: Option<f64>,
        /// Where the constants come from (a citation, kept with the numbers).
        #[serde(default, skip_serializing_if = "String::is_empty")]
        source: String,
    },
    /// A named entry of a material library file (TOML whose tables are
    /// materials of this same form), e.g. `problems/materials.toml`.
    Library {
        /// Entry name, e.g. "c300".
        name: String,
        /// Library file, relative to the problem file's folder. Default
        /// "materials.toml": one library beside the problems that use it.
        #[serde(default = "default_library")]
        file: String,
    },
}

/// One boundary condition on a boundary segment.
///
/// In the file the keys of the kind and the shared keys stand side by side
/// (`kind = "velocity"`, `velocity = [..]`, `segment = [..]`, …). Serde cannot
/// combine `flatten` with `deny_unknown_fields`, so (de)serialisation goes
/// through a private internally tagged enum whose variants carry the shared
/// keys (`BoundaryRepr`); the Rust type is unchanged.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(from = "BoundaryRepr", into = "BoundaryRepr")]
pub struct Boundary {
    /// What is prescribed (the `kind` key and its own keys).
    pub kind: BoundaryKind,
    /// The boundary segment `[[x0, y0], [x1, y1]]` [m]. Constraints act on the
    /// boundary particles within `tolerance` of it; tractions are integrated
    /// along it.
    pub segment: [Vec2; 2],
    /// Distance from the segment within which particles are selected, as a
    /// multiple of the spacing. Default 0.25: picks the boundary row only.
    pub tolerance: f64,
    /// Linear ramp from zero to full value over this time [s] (0 = step).
    pub ramp_time: f64,
}

/// The file form of a [`Boundary`]: one variant per kind, each carrying the
/// shared keys, so that unknown keys are rejected.
#[derive(Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum BoundaryRepr {
    Fixed {
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
    Velocity {
        velocity: Vec2,
        #[serde(default)]
        components: Components,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pulse: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_end: Option<Vec2>,
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
    Roller {
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
    Traction {
        traction: Vec2,
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
    Displacement {
        displacement: Vec2,
        #[serde(default)]
        components: Components,
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
    Pressure {
        pressure: f64,
        segment: [Vec2; 2],
        #[serde(default = "default_bc_tolerance")]
        tolerance: f64,
        #[serde(default)]
        ramp_time: f64,
    },
}

impl From<BoundaryRepr> for Boundary {
    fn from(r: BoundaryRepr) -> Self {
        let (kind, segment, tolerance, ramp_time) = match r {
            BoundaryRepr::Fixed {
                segment,
                tolerance,
                ramp_time,
            } => (BoundaryKind::Fixed, segment, tolerance, ramp_time),
            BoundaryRepr::Velocity {
                velocity,
                components,
                pulse,
                velocity_end,
                segment,
                tolerance,
                ramp_time,
            } => (
                BoundaryKind::Velocity {
                    velocity,
                    components,
                    pulse,
                    velocity_end,
                },
                segment,
                tolerance,
                ramp_time,
            ),
            BoundaryRepr::Roller {
                segment,
                tolerance,
                ramp_time,
            } => (BoundaryKind::Roller, segment, tolerance, ramp_time),
            BoundaryRepr::Traction {
                traction,
                segment,
                tolerance,
                ramp_time,
            } => (
                BoundaryKind::Traction { traction },
                segment,
                tolerance,
                ramp_time,
            ),
            BoundaryRepr::Pressure {
                pressure,
                segment,
                tolerance,
                ramp_time,
            } => (
                BoundaryKind::Pressure { pressure },
                segment,
                tolerance,
                ramp_time,
            ),
            BoundaryRepr::Displacement {
                displacement,
                components,
                segment,
                tolerance,
                ramp_time,
            } => (
                BoundaryKind::Displacement {
                    displacement,
                    components,
                },
                segment,
                tolerance,
                ramp_time,
            ),
        };
        Self {
            kind,
            segment,
            tolerance,
            ramp_time,
        }
    }
}

impl From<Boundary> for BoundaryRepr {
    fn from(b: Boundary) -> Self {
        let Boundary {
            kind,
            segment,
            tolerance,
            ramp_time,
        } = b;
        match kind {
            BoundaryKind::Fixed => Self::Fixed {
                segment,
                tolerance,
                ramp_time,
            },
            BoundaryKind::Velocity {
                velocity,
                components,
                pulse,
                velocity_end,
            } => Self::Velocity {
                velocity,
                components,
                pulse,
                velocity_end,
                segment,
                tolerance,
                ramp_time,
            },
            BoundaryKind::Roller => Self::Roller {
                segment,
                tolerance,
                ramp_time,
            },
            BoundaryKind::Traction { traction } => Self::Traction {
                traction,
                segment,
                tolerance,
                ramp_time,
            },
            BoundaryKind::Pressure { pressure } => Self::Pressure {
                pressure,
                segment,
                tolerance,
                ramp_time,
            },
            BoundaryKind::Displacement {
                displacement,
                components,
            } => Self::Displacement {
                displacement,
                components,
                segment,
                tolerance,
                ramp_time,
            },
        }
    }
}

fn default_bc_tolerance() -> f64 {
    0.25
}

/// The kind of a boundary condition.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BoundaryKind {
    /// Zero displacement in both directions.
    Fixed,
    /// Prescribed velocity [m/s] on the chosen components.
    Velocity {
        /// Velocity [vx, vy] at full ramp [m/s].
        velocity: Vec2,
        /// Which components are prescribed: "x", "y" or "xy".
        #[serde(default)]
        components: Components,
        /// Pulse duration T [s]: when given, the velocity is the smooth pulse
        /// v(t) = velocity · sin²(π t / T) for t < T and zero after (ramp_time
        /// is then ignored). Used by the elastic wave verification.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pulse: Option<f64>,
        /// Velocity at the segment's second end point [m/s]: when given, the
        /// prescribed velocity varies linearly along the segment from
        /// `velocity` (first point) to this (a simple-shear end, say).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_end: Option<Vec2>,
    },
    /// Symmetry roller: zero velocity normal to the segment, free tangentially.
    Roller,
    /// Prescribed traction [Pa] (force per reference length per unit thickness).
    Traction {
        /// Traction [tx, ty] at full ramp [Pa].
        traction: Vec2,
    },
    /// Pressure [Pa]: a dead-load traction −p n on the segment, n its
    /// outward normal (found from the body: the side without material).
    Pressure {
        /// Pressure at full value [Pa] (positive pushes into the body).
        pressure: f64,
    },
    /// Prescribed displacement [m]: reached by the quasi-static phase at
    /// full load (u = λ ū), then held in the explicit phase (zero velocity
    /// on those components).
    Displacement {
        /// Displacement [ux, uy] at full load [m].
        displacement: Vec2,
        /// Which components are prescribed: "x", "y" or "xy".
        #[serde(default)]
        components: Components,
    },
}

/// Prescribed components of a velocity condition.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Components {
    /// x only.
    X,
    /// y only.
    Y,
    /// Both.
    #[default]
    Xy,
}

/// An initial velocity region.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InitialVelocity {
    /// Box `[[xmin, ymin], [xmax, ymax]]` [m]; the whole body when absent.
    #[serde(default)]
    pub region: Option<[Vec2; 2]>,
    /// Velocity [m/s].
    pub velocity: Vec2,
}

/// Time integration (explicit central difference).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// End time [s].
    pub end: f64,
    /// Safety factor on the computed stable step (0 < s). Default 0.8: the
    /// stable step is estimated by power iteration (a lower bound on the
    /// largest eigenvalue), and finite strain stiffens the highest mode.
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Relative energy-balance error above which the run stops as unstable.
    /// Default 0.05: a stable run stays below 0.5%; an unstable one grows
    /// without bound, so the exact band matters little.
    #[serde(default = "default_energy_tolerance")]
    pub energy_tolerance: f64,
    /// Adaptive step: before every step Δt = min(Δt, safety · Δt_crit,0 ·
    /// min_g σ_min(F_g)), the reference stable step scaled by the smallest
    /// principal stretch (the current spacing of compressed particles); the
    /// step never grows. Default false: the step of the reference
    /// configuration is kept for the whole run (enough below strains of
    /// about 0.2; docs/tradeoffs.md, the stability map).
    #[serde(default)]
    pub adaptive: bool,
}

fn default_safety() -> f64 {
    0.8
}
fn default_energy_tolerance() -> f64 {
    0.05
}

/// What is written and where.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Output folder (relative to the working directory); `--out` overrides it.
    #[serde(default = "default_out_dir")]
    pub dir: String,
    /// Simulated time between two `.vtu` snapshots [s]; 0 = only first and last.
    #[serde(default)]
    pub interval: f64,
    /// Steps between two rows of the energy CSV. Default 10: fine enough to
    /// see the energy exchange of the fastest mode that matters.
    #[serde(default = "default_history_every")]
    pub history_every: usize,
    /// Point fields in each `.vtu`.
    #[serde(default = "default_fields")]
    pub fields: Vec<FieldName>,
    /// Compression of the `.vtu` binary arrays.
    #[serde(default)]
    pub compression: CompressionKind,
    /// Steps between two checkpoints (0 = none by step count). A restart
    /// (`cpm run FILE --restart DIR`) continues from the newest one, bit for bit.
    #[serde(default)]
    pub checkpoint_every: usize,
    /// Simulated time between two checkpoints [s] (0 = none by time).
    #[serde(default)]
    pub checkpoint_interval: f64,
}

fn default_out_dir() -> String {
    "out".to_string()
}
fn default_history_every() -> usize {
    10
}
fn default_fields() -> Vec<FieldName> {
    vec![
        FieldName::Displacement,
        FieldName::Velocity,
        FieldName::Stress,
        FieldName::Strain,
    ]
}

impl Default for Output {
    fn default() -> Self {
        Self {
            dir: default_out_dir(),
            interval: 0.0,
            history_every: default_history_every(),
            fields: default_fields(),
            compression: CompressionKind::default(),
            checkpoint_every: 0,
            checkpoint_interval: 0.0,
        }
    }
}

/// A point field that can be written.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FieldName {
    /// Displacement u [m] (3 components, z = 0).
    Displacement,
    /// Velocity v [m/s].
    Velocity,
    /// Cauchy stress σ [Pa] (3×3, plane strain σ_zz included).
    Stress,
    /// Green–Lagrange strain E (3×3).
    Strain,
    /// Temperature T [K] (only when heat is on).
    Temperature,
    /// Equivalent plastic strain ε̄ᵖ (Johnson–Cook only).
    PlasticStrain,
    /// Material stability: min over the integration points in a particle's
    /// support of min_N det Q(N) / (μ(λ+2μ)) (≤ 0: unstable; needs
    /// `fracture.stability_every`).
    Stability,
}

/// Compression of binary arrays in `.vtu` files.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CompressionKind {
    /// No compression (largest files).
    None,
    /// LZ4: fast, about 3× smaller than raw; the default.
    #[default]
    Lz4,
    /// zlib: smaller, about 20× slower to write than LZ4.
    Zlib,
}
