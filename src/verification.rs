//! Verification scenes shared by the tests and the benchmarks, so the
//! accuracy a test asserts and the trade a benchmark reports come from the
//! same code.

use crate::analytical::{dilatational_speed, sine_squared_pulse};
use crate::problem::schema::Problem;
use crate::time::{Explicit, NumericalFailure};

/// A uniaxial-strain strip [0, length] × [0, height] of steel (E = 190 GPa,
/// ν = 0.3, ρ = 8000 kg/m³): rollers on the long sides, so a wave entering at
/// x = 0 travels at the plane-strain dilatational speed. `discretization` is
/// the body of the `[discretization]` table, `left` the TOML of the left-end
/// condition (or empty).
pub fn strip(
    h: f64,
    length: f64,
    height: f64,
    end: f64,
    safety: f64,
    discretization: &str,
    left: &str,
) -> Problem {
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [{length:e}, {height:e}] }}
[particles]
spacing = {h:e}
arrangement = "regular"
[discretization]
{discretization}
[material]
model = "neo_hookean"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "roller"
segment = [[0.0, 0.0], [{length:e}, 0.0]]
[[boundary]]
kind = "roller"
segment = [[0.0, {height:e}], [{length:e}, {height:e}]]
{left}
[time]
end = {end:e}
safety = {safety}
"#
    );
    crate::problem::parse(&text, "strip.toml")
        .unwrap_or_else(|e| panic!("the verification strip is valid: {e}"))
}

/// Dilatational speed of the strip's steel.
pub fn strip_speed() -> f64 {
    dilatational_speed(190.0e9, 0.3, 8000.0)
}

/// The d'Alembert wave scene: length, height, pulse duration, end time, amplitude.
pub const WAVE: (f64, f64, f64, f64, f64) = (0.2, 0.008, 8.0e-6, 30.0e-6, 0.1);

/// Result of one wave-strip run.
#[derive(Debug, Clone, Copy)]
pub struct WaveResult {
    /// Spacing [m].
    pub h: f64,
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: usize,
    /// Relative L2 error of v_x over the particles at the end.
    pub l2: f64,
    /// Wave speed from the peak arrival time at x = 0.1 m [m/s].
    pub probe_speed: f64,
    /// Wall time of the time loop [s].
    pub seconds: f64,
}

/// d'Alembert travelling wave: the smooth pulse V sin²(πt/T) enters at
/// x = 0; exact v(x, t) = v₀(t − x/c_d) until the front reaches the far end.
pub fn wave_strip(h: f64, discretization: &str) -> Result<WaveResult, NumericalFailure> {
    let (length, height, pulse, end, v) = WAVE;
    let left = format!(
        "[[boundary]]\nkind = \"velocity\"\nsegment = [[0.0, 0.0], [0.0, {height:e}]]\nvelocity = [{v}, 0.0]\ncomponents = \"x\"\npulse = {pulse:e}\n"
    );
    let p = strip(h, length, height, end, 0.8, discretization, &left);
    let (model, info) = crate::scene::build(&p, false).unwrap_or_else(|e| panic!("{e}"));
    let probe_x = 0.5 * length;
    let probe = (0..model.n())
        .min_by(|&a, &b| {
            let da = (model.particles[a][0] - probe_x).abs() + model.particles[a][1];
            let db = (model.particles[b][0] - probe_x).abs() + model.particles[b][1];
            da.total_cmp(&db)
        })
        .unwrap_or(0);
    let xp = model.particles[probe][0];
    let particles = model.n();
    let mut s = Explicit::new(model, info.dt, 0.05)?;
    let mut history = Vec::with_capacity(info.steps);
    let t0 = std::time::Instant::now();
    while s.state.time < end - 0.5 * s.state.dt {
        s.step()?;
        history.push((
            s.state.time - 0.5 * s.state.dt,
            s.model.nodal.interpolate(probe, &s.state.v)[0],
        ));
    }
    let seconds = t0.elapsed().as_secs_f64();
    // Peak time by a parabola through the samples around the maximum.
    let k = (1..history.len() - 1)
        .max_by(|&a, &b| history[a].1.total_cmp(&history[b].1))
        .unwrap_or(1);
    let ((t0, y0), (t1, y1), (_, y2)) = (history[k - 1], history[k], history[k + 1]);
    let t_peak = t1 + 0.5 * (t1 - t0) * (y0 - y2) / (y0 - 2.0 * y1 + y2);
    let c = strip_speed();
    let t_half = s.state.time - 0.5 * s.state.dt;
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..s.model.n() {
        let exact = sine_squared_pulse(t_half - s.model.particles[j][0] / c, v, pulse);
        num += (s.model.nodal.interpolate(j, &s.state.v)[0] - exact).powi(2);
        den += exact * exact;
    }
    Ok(WaveResult {
        h,
        particles,
        steps: s.state.step,
        l2: (num / den).sqrt(),
        probe_speed: xp / (t_peak - 0.5 * pulse),
        seconds,
    })
}

/// Result of the linear patch test.
#[derive(Debug, Clone, Copy)]
pub struct PatchResult {
    /// Integration points.
    pub points: usize,
    /// Largest |P_g − P(I + B)| over |P| at the integration points.
    pub stress_error: f64,
    /// Largest interior internal force over |P| h (particles whose support
    /// stays inside): the integration consistency.
    pub residual: f64,
}

/// Linear patch test (Belytschko, Lu & Gu 1994; Chen et al. 2001): the
/// field u = a + B X on a 20 × 15 mm patch (h = 1 mm, `arrangement`) must
/// give the constant stress P(I + B) at every integration point; exact
/// integration would also give a zero internal force at interior particles:
/// SCNI does to round-off, Gauss quadrature of the rational MLS functions
/// leaves a residual that shrinks with the order.
pub fn patch(discretization: &str, arrangement: &str) -> PatchResult {
    let text = format!(
        r#"
[geometry]
shape = {{ kind = "rectangle", origin = [0.0, 0.0], size = [0.02, 0.015] }}
[particles]
spacing = 1.0e-3
arrangement = "{arrangement}"
seed = 4
[discretization]
{discretization}
mass = "lumped"
[material]
model = "neo_hookean"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[time]
end = 1.0e-6
"#
    );
    let p = crate::problem::parse(&text, "patch").unwrap_or_else(|e| panic!("{e}"));
    let (model, _) = crate::scene::build(&p, false).unwrap_or_else(|e| panic!("{e}"));
    let b = [2.0e-3, -1.0e-3, 0.5e-3, 1.5e-3];
    let a = [1.0e-4, -2.0e-4];
    let u: Vec<[f64; 2]> = model
        .particles
        .iter()
        .map(|x| {
            [
                a[0] + b[0] * x[0] + b[1] * x[1],
                a[1] + b[2] * x[0] + b[3] * x[1],
            ]
        })
        .collect();
    let f = [1.0 + b[0], b[1], b[2], 1.0 + b[3]];
    let input = crate::material::PointInput {
        f,
        dt: 0.0,
        temperature: None,
    };
    let exact = model
        .material
        .update(&input, &[], &mut [])
        .unwrap_or_default()
        .p;
    let scale = exact.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut states = crate::physics::momentum::PointStates::default();
    let mut fint = vec![[0.0; 2]; model.n()];
    if crate::physics::momentum::internal_force(
        &model.rule,
        &model.transpose,
        model.material.as_ref(),
        &u,
        0.0,
        None,
        None,
        &[],
        &mut [],
        &mut states,
        &mut fint,
    )
    .is_err()
    {
        return PatchResult {
            points: model.rule.len(),
            stress_error: f64::NAN,
            residual: f64::NAN,
        };
    }
    let stress_error = states
        .out
        .iter()
        .map(|o| {
            o.p.iter()
                .zip(&exact)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
                / scale
        })
        .fold(0.0f64, f64::max);
    let r = 2.0 * model.mls.rho;
    let residual = model
        .particles
        .iter()
        .zip(&fint)
        .filter(|(x, _)| x[0] > r && x[0] < 0.02 - r && x[1] > r && x[1] < 0.015 - r)
        .map(|(_, f)| (f[0] * f[0] + f[1] * f[1]).sqrt() / (scale * model.spacing))
        .fold(0.0, f64::max);
    PatchResult {
        points: model.rule.len(),
        stress_error,
        residual,
    }
}

/// The result of one sine-decay run ([`sine_decay`]).
#[derive(Debug, Clone)]
pub struct SineDecay {
    /// ‖T_h − T_exact‖_L2 / ‖T_exact − T₀‖_L2 at the end time, over the
    /// integration points.
    pub l2_error: f64,
    /// Temperatures at the integration points at the end time [K].
    pub points: Vec<f64>,
    /// Integration weights.
    pub weights: Vec<f64>,
    /// ARKODE's counters.
    pub stats: crate::time::arkode::ImexStats,
    /// Number of particles.
    pub particles: usize,
}

/// Runs problems/heat_sine_decay.toml (given as `p`, e.g. loaded from the
/// file) with spacing `h`, ARKODE tolerance `rtol` (atol = rtol K) and end
/// time `t_end`, and compares with the exact decaying mode
/// T = T₀ + A sin(πx/L) exp(−α π² t / L²), α = k / (ρ c_p).
pub fn sine_decay(
    p: &Problem,
    h: f64,
    rtol: f64,
    t_end: f64,
) -> Result<SineDecay, crate::time::FailureCause> {
    use crate::problem::schema::{Shape, TemperaturePerturbation};
    let mut p = p.clone();
    p.particles.spacing = h;
    p.heat.rtol = rtol;
    p.heat.atol = rtol;
    let (model, _) = crate::scene::build(&p, false)
        .unwrap_or_else(|e| panic!("the sine-decay scene builds: {e}"));
    let mut th = crate::time::central_difference::initial_thermal(&model, 0.0)?;
    th.sync(&model.rule, &model.transpose, t_end)
        .map_err(crate::time::FailureCause::Heat)?;
    let Shape::Rectangle { size, .. } = p.geometry.shape else {
        panic!("the sine-decay scene is a rectangle")
    };
    let l = size[0];
    let Some(TemperaturePerturbation::Sine { amplitude, .. }) = p.heat.initial.first() else {
        panic!("the sine-decay scene has a sine perturbation")
    };
    let alpha = p.heat.conductivity / (model.material.density() * p.heat.specific_heat);
    let t0 = crate::scene::base_temperature(&p);
    let decay = (-alpha * (std::f64::consts::PI / l).powi(2) * t_end).exp();
    let points = th.point_temperatures().unwrap_or(&[]).to_vec();
    let exact = |x: [f64; 2]| t0 + amplitude * (std::f64::consts::PI * x[0] / l).sin() * decay;
    Ok(SineDecay {
        l2_error: relative_l2(&model.rule, &points, &exact, t0),
        points,
        weights: model.rule.weights.clone(),
        stats: th.stats().unwrap_or_default(),
        particles: model.n(),
    })
}

/// ‖T_h − T_exact‖ / ‖T_exact − T_ref‖ in the L2 norm of the integration
/// rule, T_h given at the rule's points.
pub fn relative_l2(
    rule: &crate::discretization::IntegrationRule,
    at_points: &[f64],
    exact: &dyn Fn([f64; 2]) -> f64,
    reference: f64,
) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for ((x, w), t) in rule.points.iter().zip(&rule.weights).zip(at_points) {
        let e = exact(*x);
        num += w * (t - e).powi(2);
        den += w * (e - reference).powi(2);
    }
    (num / den).sqrt()
}

/// Builds `p` and runs its explicit phase to the end time (heat brought up
/// to date), for tests and benchmarks; panics on failure (verification
/// scenes are known to run).
pub fn run_to_end(p: &Problem) -> Explicit {
    let (model, info) = crate::scene::build(p, false)
        .unwrap_or_else(|e| panic!("the verification scene builds: {e}"));
    let mut s = Explicit::new(model, info.dt, p.time.energy_tolerance)
        .unwrap_or_else(|e| panic!("the verification scene starts: {e}"));
    while s.state.step < info.steps {
        s.step()
            .unwrap_or_else(|e| panic!("the verification scene runs: {e}"));
    }
    s.sync_heat()
        .unwrap_or_else(|e| panic!("the verification scene's heat advances: {e}"));
    s
}
