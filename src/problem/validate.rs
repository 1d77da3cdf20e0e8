//! Semantic checks of a well-formed problem: finite numbers, signs, ranges
//! and geometry. Every mistake gives one [`Diagnostic`] with the key path and
//! the value got; the checks never stop at the first mistake.

use std::collections::HashMap;

use super::schema::{
    Boundary, BoundaryKind, Discretization, Geometry, HoleSpec, InitialVelocity, Material,
    NotchSpec, Output, Particles, Problem, Shape, Time, Vec2,
};
use super::Diagnostic;

/// Every semantic mistake of `p`, in schema order (empty when `p` is sound).
pub fn validate(p: &Problem) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    check_geometry(&p.geometry, &mut out);
    check_particles(&p.particles, &mut out);
    check_discretization(&p.discretization, &mut out);
    check_visibility(
        &p.geometry,
        &p.discretization,
        Some(p.particles.spacing),
        &mut out,
    );
    check_correction(&p.discretization, &p.fracture, &mut out);
    check_material(&p.material, &mut out);
    for (i, b) in p.boundary.iter().enumerate() {
        check_boundary(i, b, &mut out);
    }
    for (i, v) in p.initial_velocity.iter().enumerate() {
        check_initial_velocity(i, v, &mut out);
    }
    check_time(&p.time, &mut out);
    check_output(&p.output, &mut out);
    out
}

// ---------------------------------------------------------------------------
// Formatting and small checks

/// A number as it would be written in a problem file, short.
pub(super) fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if x == 0.0 || (1e-3..1e7).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn fmt_vec(v: Vec2) -> String {
    format!("[{}, {}]", fmt_num(v[0]), fmt_num(v[1]))
}

fn fmt_seg(s: [Vec2; 2]) -> String {
    format!("[{}, {}]", fmt_vec(s[0]), fmt_vec(s[1]))
}

fn push(out: &mut Vec<Diagnostic>, key: &str, message: &str, got: String) {
    out.push(Diagnostic::new(key, message, Some(got)));
}

/// Reports a non-finite `x`; true when `x` is finite.
fn finite(out: &mut Vec<Diagnostic>, key: &str, x: f64) -> bool {
    if x.is_finite() {
        true
    } else {
        push(out, key, "must be a finite number", fmt_num(x));
        false
    }
}

/// Reports a non-finite component of `v`; true when both are finite.
fn finite_vec(out: &mut Vec<Diagnostic>, key: &str, v: Vec2) -> bool {
    if v.iter().all(|c| c.is_finite()) {
        true
    } else {
        push(out, key, "must be finite numbers", fmt_vec(v));
        false
    }
}

/// Reports `x` unless it is finite and > 0; true when it is.
fn positive(out: &mut Vec<Diagnostic>, key: &str, x: f64) -> bool {
    if !finite(out, key, x) {
        return false;
    }
    if x > 0.0 {
        true
    } else {
        push(out, key, "must be positive", fmt_num(x));
        false
    }
}

/// Reports `x` unless it is finite and ≥ 0.
fn non_negative(out: &mut Vec<Diagnostic>, key: &str, x: f64, why: &str) {
    if finite(out, key, x) && x < 0.0 {
        push(out, key, &format!("must not be negative{why}"), fmt_num(x));
    }
}

fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(o: Vec2, a: Vec2, b: Vec2) -> f64 {
    let (u, v) = (sub(a, o), sub(b, o));
    u[0] * v[1] - u[1] * v[0]
}

fn norm(a: Vec2) -> f64 {
    a[0].hypot(a[1])
}

// ---------------------------------------------------------------------------
// Plane geometry

/// The closed polygon `[v0, v1, …]` (last edge back to `v0`), with ≥ 3 vertices.
struct Outline {
    vertices: Vec<Vec2>,
    /// Distance below which a point counts as on the boundary.
    eps: f64,
}

impl Outline {
    fn new(vertices: Vec<Vec2>) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for v in &vertices {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let diag = norm(sub(hi, lo));
        Self {
            vertices,
            eps: 1e-12 * diag,
        }
    }

    fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        let n = self.vertices.len();
        (0..n).filter_map(move |i| {
            let a = *self.vertices.get(i)?;
            let b = *self.vertices.get((i + 1) % n)?;
            Some((a, b))
        })
    }

    /// Even-odd rule; points on the boundary may go either way.
    fn contains(&self, p: Vec2) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the nearest edge.
    fn boundary_distance(&self, p: Vec2) -> f64 {
        self.edges()
            .map(|(a, b)| segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Inside and not on the boundary.
    fn strictly_contains(&self, p: Vec2) -> bool {
        self.contains(p) && self.boundary_distance(p) > self.eps
    }

    /// Twice the signed area.
    fn double_area(&self) -> f64 {
        self.edges().map(|(a, b)| a[0] * b[1] - b[0] * a[1]).sum()
    }
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let d = sub(b, a);
    let l2 = dot(d, d);
    let t = if l2 > 0.0 {
        (dot(sub(p, a), d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + t * d[0], a[1] + t * d[1]]))
}

/// Whether the closed segments `p1p2` and `q1q2` share a point.
fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: Vec2, b: Vec2, p: Vec2| {
        p[0] >= a[0].min(b[0])
            && p[0] <= a[0].max(b[0])
            && p[1] >= a[1].min(b[1])
            && p[1] <= a[1].max(b[1])
    };
    (d1 == 0.0 && on(q1, q2, p1))
        || (d2 == 0.0 && on(q1, q2, p2))
        || (d3 == 0.0 && on(p1, p2, q1))
        || (d4 == 0.0 && on(p1, p2, q2))
}

/// Largest polygon checked for self-intersection (the check is quadratic).
const MAX_SIMPLE_CHECK: usize = 2000;

/// Checks a polygon's vertices at `key` (`…vertices`); the outline when sound.
fn check_polygon(out: &mut Vec<Diagnostic>, key: &str, vertices: &[Vec2]) -> Option<Outline> {
    let n = vertices.len();
    if n < 3 {
        push(
            out,
            key,
            "a polygon needs at least 3 vertices",
            format!("{n} vertices"),
        );
        return None;
    }
    let mut ok = true;
    for (i, v) in vertices.iter().enumerate() {
        ok &= finite_vec(out, &format!("{key}[{i}]"), *v);
    }
    if !ok {
        return None;
    }
    if vertices.first() == vertices.last() {
        push(
            out,
            &format!("{key}[{}]", n - 1),
            "must not repeat the first vertex (the polygon closes by itself)",
            vertices.last().copied().map(fmt_vec).unwrap_or_default(),
        );
        return None;
    }
    if n <= MAX_SIMPLE_CHECK {
        let edges: Vec<(Vec2, Vec2)> = Outline::new(vertices.to_vec()).edges().collect();
        for i in 0..n {
            for j in (i + 2)..n {
                if i == 0 && j == n - 1 {
                    continue;
                }
                let (Some(a), Some(b)) = (edges.get(i), edges.get(j)) else {
                    continue;
                };
                if segments_intersect(a.0, a.1, b.0, b.1) {
                    push(
                        out,
                        key,
                        &format!(
                            "the polygon must be simple, but edges {i} and {j} touch or cross"
                        ),
                        format!("{n} vertices"),
                    );
                    return None;
                }
            }
        }
    }
    let outline = Outline::new(vertices.to_vec());
    let scale = outline.eps / 1e-12;
    if outline.double_area().abs() <= 1e-12 * scale * scale || !outline.double_area().is_finite() {
        push(
            out,
            key,
            "the polygon has zero area (its vertices are collinear)",
            format!("{n} vertices"),
        );
        return None;
    }
    Some(outline)
}

// ---------------------------------------------------------------------------
// Sections

/// Checks the `geometry` section.
pub(super) fn check_geometry(g: &Geometry, out: &mut Vec<Diagnostic>) {
    let outline = match &g.shape {
        Shape::Rectangle { origin, size } => {
            let ok_o = finite_vec(out, "geometry.shape.origin", *origin);
            let ok_s = finite_vec(out, "geometry.shape.size", *size);
            if ok_s && !(size[0] > 0.0 && size[1] > 0.0) {
                push(
                    out,
                    "geometry.shape.size",
                    "width and height must be positive",
                    fmt_vec(*size),
                );
            }
            if ok_o && ok_s && size[0] > 0.0 && size[1] > 0.0 {
                let [x, y] = *origin;
                let [w, h] = *size;
                Some(Outline::new(vec![
                    [x, y],
                    [x + w, y],
                    [x + w, y + h],
                    [x, y + h],
                ]))
            } else {
                None
            }
        }
        Shape::Polygon { vertices } => check_polygon(out, "geometry.shape.vertices", vertices),
    };
    for (i, n) in g.notches.iter().enumerate() {
        check_notch(i, n, outline.as_ref(), out);
    }
    for (i, h) in g.holes.iter().enumerate() {
        check_hole(i, h, outline.as_ref(), out);
    }
    for (i, s) in g.symmetry.iter().enumerate() {
        let key = format!("geometry.symmetry[{i}]");
        finite_vec(out, &format!("{key}.point"), s.point);
        if finite_vec(out, &format!("{key}.normal"), s.normal) && norm(s.normal) == 0.0 {
            push(
                out,
                &format!("{key}.normal"),
                "must not be zero (it gives the orientation of the symmetry line)",
                fmt_vec(s.normal),
            );
        }
    }
}

fn check_notch(i: usize, n: &NotchSpec, outline: Option<&Outline>, out: &mut Vec<Diagnostic>) {
    let key = format!("geometry.notches[{i}]");
    let ok_start = finite_vec(out, &format!("{key}.start"), n.start);
    let mut ok_dir = finite_vec(out, &format!("{key}.direction"), n.direction);
    if ok_dir && norm(n.direction) == 0.0 {
        push(
            out,
            &format!("{key}.direction"),
            "must not be zero (it points from `start` into the body)",
            fmt_vec(n.direction),
        );
        ok_dir = false;
    }
    let ok_len = positive(out, &format!("{key}.length"), n.length);
    let ok_width = positive(out, &format!("{key}.width"), n.width);
    if ok_len && ok_width && n.width >= n.length {
        push(
            out,
            &format!("{key}.width"),
            "must be smaller than `length` (the round tip alone has radius width/2)",
            format!("width {}, length {}", fmt_num(n.width), fmt_num(n.length)),
        );
    }
    let Some(outline) = outline else { return };
    if !(ok_start && ok_dir && ok_len && ok_width) {
        return;
    }
    if !outline.contains(n.start) && outline.boundary_distance(n.start) > n.width {
        push(
            out,
            &format!("{key}.start"),
            "notch outside the plate: `start` must lie inside the outer shape or within `width` of its boundary",
            fmt_vec(n.start),
        );
    }
    let d = norm(n.direction);
    let apex = [
        n.start[0] + n.length * n.direction[0] / d,
        n.start[1] + n.length * n.direction[1] / d,
    ];
    if !outline.strictly_contains(apex) {
        push(
            out,
            &key,
            "notch outside the plate: its apex (start + length·direction/|direction|) must lie strictly inside the outer shape",
            format!("apex {}", fmt_vec(apex)),
        );
    }
}

fn check_hole(i: usize, h: &HoleSpec, outline: Option<&Outline>, out: &mut Vec<Diagnostic>) {
    let key = format!("geometry.holes[{i}]");
    match h {
        HoleSpec::Circle { center, radius } => {
            let ok_c = finite_vec(out, &format!("{key}.center"), *center);
            let ok_r = positive(out, &format!("{key}.radius"), *radius);
            if let (Some(o), true, true) = (outline, ok_c, ok_r) {
                if !(o.contains(*center) && o.boundary_distance(*center) > *radius) {
                    push(
                        out,
                        &key,
                        "hole outside the plate: the circle must lie strictly inside the outer shape",
                        format!("center {}, radius {}", fmt_vec(*center), fmt_num(*radius)),
                    );
                }
            }
        }
        HoleSpec::Polygon { vertices } => {
            let hole = check_polygon(out, &format!("{key}.vertices"), vertices);
            if let (Some(o), Some(hole)) = (outline, hole) {
                let all_inside = hole.vertices.iter().all(|v| o.strictly_contains(*v));
                let small = hole.vertices.len().saturating_mul(o.vertices.len()) <= 4_000_000;
                let crosses = small
                    && hole
                        .edges()
                        .any(|(a, b)| o.edges().any(|(c, d)| segments_intersect(a, b, c, d)));
                if !all_inside || crosses {
                    push(
                        out,
                        &key,
                        "hole outside the plate: the polygon must lie strictly inside the outer shape",
                        format!("{} vertices", hole.vertices.len()),
                    );
                }
            }
        }
    }
}

/// Checks the `particles` section.
pub(super) fn check_particles(p: &Particles, out: &mut Vec<Diagnostic>) {
    positive(out, "particles.spacing", p.spacing);
    if finite(out, "particles.jitter", p.jitter) && !(0.0..0.5).contains(&p.jitter) {
        push(
            out,
            "particles.jitter",
            "must be in [0, 0.5) (a fraction of the spacing; 0.5 or more lets neighbouring particles merge)",
            fmt_num(p.jitter),
        );
    }
}

/// `discretization.visibility = "cracks"` is refused with notches, and
/// with a hole narrower than a support: a circle of radius below
/// ρ = dilation × spacing, a polygon whose 2·area/perimeter (the radius
/// for a circle, a small fraction of the length for a slit) is below ρ.
/// Particles across such a void would share supports. (A slit cut into
/// the outer polygon is not detected.)
pub(super) fn check_visibility(
    g: &Geometry,
    d: &Discretization,
    spacing: Option<f64>,
    out: &mut Vec<Diagnostic>,
) {
    if d.visibility != super::schema::VisibilityKind::Cracks {
        return;
    }
    if !g.notches.is_empty() {
        push(
            out,
            "discretization.visibility",
            "\"cracks\" cannot be used with geometry.notches: a notch slot narrower than the support would couple its faces",
            "\"cracks\"".to_string(),
        );
    }
    let Some(h) = spacing.filter(|h| h.is_finite() && *h > 0.0) else {
        return;
    };
    let rho = d.dilation * h;
    for (i, hole) in g.holes.iter().enumerate() {
        let width = match hole {
            super::schema::HoleSpec::Circle { radius, .. } => *radius,
            super::schema::HoleSpec::Polygon { vertices } => {
                let outline = Outline::new(vertices.clone());
                let perimeter: f64 = outline.edges().map(|(a, b)| norm(sub(b, a))).sum();
                if perimeter > 0.0 {
                    outline.double_area().abs() / perimeter
                } else {
                    0.0
                }
            }
        };
        if width.is_finite() && width < rho {
            push(
                out,
                "discretization.visibility",
                &format!(
                    "\"cracks\" cannot be used with geometry.holes[{i}], whose radius (2·area/perimeter for a polygon) {} is below the support radius dilation × spacing = {}: particles across it would share supports",
                    fmt_num(width),
                    fmt_num(rho)
                ),
                "\"cracks\"".to_string(),
            );
        }
    }
}

/// `discretization.correction = "variational"` with
/// `fracture.initial_cracks`: refused (a pre-crack cuts the supports at
/// build, so the divergence identity the correction enforces would need
/// the crack faces as boundaries; cracks that grow later are handled, see
/// src/discretization/consistency.rs).
pub(super) fn check_correction(
    d: &Discretization,
    f: &super::schema::Fracture,
    out: &mut Vec<Diagnostic>,
) {
    if d.correction == super::schema::IntegrationCorrection::Variational
        && !f.initial_cracks.is_empty()
    {
        push(
            out,
            "discretization.correction",
            "\"variational\" cannot be used with fracture.initial_cracks: a pre-crack cuts the supports at build, and the crack faces would be boundaries of the divergence identity the correction enforces (cracks grown from notches are allowed)",
            "\"variational\"".to_string(),
        );
    }
}

/// Checks the `discretization` section.
pub(super) fn check_discretization(d: &Discretization, out: &mut Vec<Diagnostic>) {
    if d.basis == super::schema::MlsBasis::Quadratic && d.dilation.is_finite() && d.dilation < 2.5 {
        push(
            out,
            "discretization.dilation",
            "must be at least 2.5 with basis = \"quadratic\": the quadratic basis needs six particles not on one conic in every support, boundary supports included",
            fmt_num(d.dilation),
        );
    }
    if d.basis == super::schema::MlsBasis::Quadratic {
        if d.integration != super::schema::Integration::Gauss {
            push(
                out,
                "discretization.basis",
                "\"quadratic\" needs integration = \"gauss\": the smoothed strain of nodal integration is consistent to linear fields only, so the quadratic basis gains nothing there",
                "\"quadratic\"".to_string(),
            );
        } else if d.gauss_order < 3
            && d.correction != super::schema::IntegrationCorrection::Variational
        {
            push(
                out,
                "discretization.gauss_order",
                "must be at least 3 with basis = \"quadratic\" (or set correction = \"variational\"): with 2×2 points the quadrature error of the quadratic shape functions does not fall with the spacing (1.3% on a uniform patch; docs/verification.md)",
                d.gauss_order.to_string(),
            );
        }
    }
    if d.correction == super::schema::IntegrationCorrection::Variational
        && d.integration != super::schema::Integration::Gauss
    {
        push(
            out,
            "discretization.correction",
            "\"variational\" needs integration = \"gauss\": nodal integration (SCNI) satisfies the integration constraint by construction",
            "\"variational\"".to_string(),
        );
    }
    if finite(out, "discretization.dilation", d.dilation)
        && !(d.dilation > 1.0 && d.dilation <= 6.0)
    {
        push(
            out,
            "discretization.dilation",
            "must be in (1, 6]: a linear basis needs at least 3 non-collinear neighbours in every support, which a dilation of 1 or less does not guarantee, and above 6 the supports grow needlessly wide",
            fmt_num(d.dilation),
        );
    }
    if !(1..=8).contains(&d.gauss_order) {
        push(
            out,
            "discretization.gauss_order",
            "must be between 1 and 8 (Gauss points per direction and cell)",
            d.gauss_order.to_string(),
        );
    }
    if finite(out, "discretization.cell_factor", d.cell_factor)
        && !(d.cell_factor > 0.0 && d.cell_factor <= 4.0)
    {
        push(
            out,
            "discretization.cell_factor",
            "must be in (0, 4] (background cell size as a multiple of the spacing)",
            fmt_num(d.cell_factor),
        );
    }
}

/// Checks the `material` section.
/// Checks the material block (also used for library entries).
pub(crate) fn check_material(m: &Material, out: &mut Vec<Diagnostic>) {
    let (density, youngs_modulus, poisson_ratio) = match m {
        Material::NeoHookean {
            density,
            youngs_modulus,
            poisson_ratio,
        }
        | Material::SaintVenantKirchhoff {
            density,
            youngs_modulus,
            poisson_ratio,
        }
        | Material::JohnsonCook {
            density,
            youngs_modulus,
            poisson_ratio,
            ..
        } => (*density, *youngs_modulus, *poisson_ratio),
        Material::Library { name, file } => {
            if name.trim().is_empty() {
                push(
                    out,
                    "material.name",
                    "must name a library entry",
                    format!("{name:?}"),
                );
            }
            if file.trim().is_empty() {
                push(
                    out,
                    "material.file",
                    "must not be empty",
                    format!("{file:?}"),
                );
            }
            return;
        }
    };
    positive(out, "material.density", density);
    positive(out, "material.youngs_modulus", youngs_modulus);
    let key = "material.poisson_ratio";
    if finite(out, key, poisson_ratio) {
        if poisson_ratio >= 0.5 {
            push(
                out,
                key,
                "must be below 0.5 (incompressible limit)",
                fmt_num(poisson_ratio),
            );
        } else if poisson_ratio <= -1.0 {
            push(
                out,
                key,
                "must be above -1 (an isotropic solid is unstable at or below -1)",
                fmt_num(poisson_ratio),
            );
        }
    }
    if let Material::JohnsonCook {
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
    {
        positive(out, "material.a", *a);
        non_negative(out, "material.b", *b, "");
        positive(out, "material.n", *n);
        non_negative(out, "material.c", *c, "");
        positive(out, "material.m", *m);
        positive(out, "material.reference_rate", *reference_rate);
        positive(out, "material.room_temperature", *room_temperature);
        if finite(out, "material.melting_temperature", *melting_temperature)
            && *melting_temperature <= *room_temperature
        {
            push(
                out,
                "material.melting_temperature",
                "must be above material.room_temperature",
                fmt_num(*melting_temperature),
            );
        }
        if let Some(t) = temperature {
            if finite(out, "material.temperature", *t) && (*t <= 0.0 || *t > *melting_temperature) {
                push(
                    out,
                    "material.temperature",
                    "must be positive and at most material.melting_temperature",
                    fmt_num(*t),
                );
            }
        }
    }
}

/// Checks the `[quasi_static]` phase.
pub(super) fn check_quasi_static(q: &super::schema::QuasiStatic, out: &mut Vec<Diagnostic>) {
    if q.load_steps == 0 {
        push(
            out,
            "quasi_static.load_steps",
            "must be at least 1",
            "0".into(),
        );
    }
    if q.max_iterations == 0 {
        push(
            out,
            "quasi_static.max_iterations",
            "must be at least 1",
            "0".into(),
        );
    }
    if finite(out, "quasi_static.tolerance", q.tolerance)
        && !(q.tolerance > 0.0 && q.tolerance < 1.0)
    {
        push(
            out,
            "quasi_static.tolerance",
            "must be in (0, 1) (a relative residual)",
            fmt_num(q.tolerance),
        );
    }
}

/// Checks the `[heat]` section, and what it needs of the rest of the
/// problem (`material`, `output.fields`).
pub(super) fn check_heat(
    h: &super::schema::Heat,
    material: Option<&Material>,
    output: Option<&Output>,
    out: &mut Vec<Diagnostic>,
) {
    let fields = output.map(|o| o.fields.as_slice());
    use super::schema::{FieldName, HeatBoundary, HeatMode, TemperaturePerturbation};
    let on = h.mode != HeatMode::Off;
    if !on {
        if fields.is_some_and(|f| f.contains(&FieldName::Temperature)) {
            push(
                out,
                "output.fields",
                "lists \"temperature\" but heat.mode is off (no temperature is computed)",
                "\"temperature\"".into(),
            );
        }
        return;
    }
    positive(out, "heat.specific_heat", h.specific_heat);
    // With adiabatic heating a conductivity is allowed and unused, so that
    // one file can be run both ways (`--set heat.mode=adiabatic`).
    if h.mode == HeatMode::Diffusive {
        positive(out, "heat.conductivity", h.conductivity);
    } else if h.conductivity != 0.0 {
        non_negative(out, "heat.conductivity", h.conductivity, "");
    }
    if finite(out, "heat.taylor_quinney", h.taylor_quinney)
        && !(0.0..=1.0).contains(&h.taylor_quinney)
    {
        push(
            out,
            "heat.taylor_quinney",
            "must be in [0, 1] (a fraction of the plastic work)",
            fmt_num(h.taylor_quinney),
        );
    }
    if let Some(t) = h.initial_temperature {
        positive(out, "heat.initial_temperature", t);
    }
    for (i, d) in h.initial.iter().enumerate() {
        let key = format!("heat.initial[{i}]");
        match d {
            TemperaturePerturbation::Sine {
                amplitude,
                wavelength,
                origin,
                ..
            } => {
                finite(out, &format!("{key}.amplitude"), *amplitude);
                positive(out, &format!("{key}.wavelength"), *wavelength);
                finite(out, &format!("{key}.origin"), *origin);
            }
            TemperaturePerturbation::Gaussian {
                amplitude,
                center,
                width,
                ..
            } => {
                finite(out, &format!("{key}.amplitude"), *amplitude);
                finite(out, &format!("{key}.center"), *center);
                positive(out, &format!("{key}.width"), *width);
            }
        }
    }
    for (i, b) in h.boundary.iter().enumerate() {
        let key = format!("heat.boundary[{i}]");
        if h.mode != HeatMode::Diffusive {
            push(
                out,
                &key,
                "thermal boundary conditions need heat.mode = \"diffusive\" (adiabatic has no conduction)",
                match b {
                    HeatBoundary::Temperature { .. } => "\"temperature\"",
                    HeatBoundary::Flux { .. } => "\"flux\"",
                    HeatBoundary::Convection { .. } => "\"convection\"",
                }
                .to_string(),
            );
        }
        let segment = match b {
            HeatBoundary::Temperature {
                segment,
                temperature,
            } => {
                positive(out, &format!("{key}.temperature"), *temperature);
                segment
            }
            HeatBoundary::Flux { segment, flux } => {
                finite(out, &format!("{key}.flux"), *flux);
                segment
            }
            HeatBoundary::Convection {
                segment,
                coefficient,
                ambient,
            } => {
                positive(out, &format!("{key}.coefficient"), *coefficient);
                positive(out, &format!("{key}.ambient"), *ambient);
                segment
            }
        };
        if finite_vec(out, &format!("{key}.segment"), segment[0])
            && finite_vec(out, &format!("{key}.segment"), segment[1])
            && norm(sub(segment[1], segment[0])) == 0.0
        {
            push(
                out,
                &format!("{key}.segment"),
                "must have two distinct end points",
                fmt_seg(*segment),
            );
        }
    }
    if finite(out, "heat.rtol", h.rtol) && !(h.rtol > 0.0 && h.rtol < 1.0) {
        push(out, "heat.rtol", "must be in (0, 1)", fmt_num(h.rtol));
    }
    positive(out, "heat.atol", h.atol);
    positive(out, "heat.nitsche", h.nitsche);
    if h.coupling_steps == 0 {
        push(out, "heat.coupling_steps", "must be at least 1", "0".into());
    }
    if h.max_steps == 0 {
        push(out, "heat.max_steps", "must be at least 1", "0".into());
    }
    if h.only && h.mode != HeatMode::Diffusive {
        push(
            out,
            "heat.only",
            "conduction alone needs heat.mode = \"diffusive\"",
            "true".into(),
        );
    }
    if let Some(Material::JohnsonCook {
        temperature: Some(t),
        ..
    }) = material
    {
        push(
            out,
            "material.temperature",
            "is the temperature of an isothermal run; with heat on, give heat.initial_temperature instead",
            fmt_num(*t),
        );
    }
}

/// Checks the `[fracture]` section.
pub(super) fn check_fracture(
    f: &super::schema::Fracture,
    quasi_static: bool,
    out: &mut Vec<Diagnostic>,
) {
    for (i, c) in f.initial_cracks.iter().enumerate() {
        let key = format!("fracture.initial_cracks[{i}].segment");
        if finite_vec(out, &key, c.segment[0])
            && finite_vec(out, &key, c.segment[1])
            && norm(sub(c.segment[1], c.segment[0])) == 0.0
        {
            push(
                out,
                &key,
                "must have two distinct end points",
                fmt_seg(c.segment),
            );
        }
    }
    if f.growth_every == 0 {
        push(
            out,
            "fracture.growth_every",
            "must be at least 1",
            "0".into(),
        );
    }
    if let Some(r) = f.averaging_radius {
        positive(out, "fracture.averaging_radius", r);
    }
    if let Some(t) = f.tensile_strength {
        positive(out, "fracture.tensile_strength", t);
    }
    if let Some(e) = f.band_strain {
        positive(out, "fracture.band_strain", e);
    }
    if let Some(e) = f.band_onset_strain {
        positive(out, "fracture.band_onset_strain", e);
    }
    if f.direction == crate::problem::schema::CrackDirection::Hoop && f.tensile_strength.is_none() {
        push(
            out,
            "fracture.direction",
            "\"hoop\" is the path of stress cracks and needs fracture.tensile_strength",
            "\"hoop\"".into(),
        );
    }
    if f.band_strain_nonlocal && f.band_strain.is_none() {
        push(
            out,
            "fracture.band_strain_nonlocal",
            "needs fracture.band_strain (the strain it reads non-locally)",
            "true".into(),
        );
    }
    if let Some(r) = f.notch_radius {
        if !(r.is_finite() && (0.5..=5.0).contains(&r)) {
            push(
                out,
                "fracture.notch_radius",
                "must be between 0.5 and 5 particle spacings",
                fmt_num(r),
            );
        }
    }
    if !(f.front_radius.is_finite() && (0.5..=5.0).contains(&f.front_radius)) {
        push(
            out,
            "fracture.front_radius",
            "must be between 0.5 and 5 particle spacings",
            fmt_num(f.front_radius),
        );
    }
    if !(f.max_kink.is_finite() && (0.0..=90.0).contains(&f.max_kink)) {
        push(
            out,
            "fracture.max_kink",
            "must be between 0 and 90 degrees",
            fmt_num(f.max_kink),
        );
    }
    if !(f.stability_threshold.is_finite() && (-1.0..1.0).contains(&f.stability_threshold)) {
        push(
            out,
            "fracture.stability_threshold",
            "must be a fraction of the elastic det Q in [-1, 1)",
            fmt_num(f.stability_threshold),
        );
    }
    positive(out, "fracture.speed_window", f.speed_window);
    for (key, v) in [
        ("fracture.cohesive_strength", f.cohesive_strength),
        ("fracture.fracture_energy", f.fracture_energy),
    ] {
        match v {
            Some(x) => {
                positive(out, key, x);
            }
            None if f.cohesion => push(
                out,
                key,
                "is required with fracture.cohesion = true",
                "absent".into(),
            ),
            None => {}
        }
    }
    if f.is_empty() {
        return;
    }
    if quasi_static {
        push(
            out,
            "fracture.initial_cracks",
            "a quasi-static phase with cracked particles is not supported yet",
            format!("{} cracks", f.initial_cracks.len()),
        );
    }
}

/// Checks the `[impactor]` section.
pub(super) fn check_impactor(i: &super::schema::Impactor, out: &mut Vec<Diagnostic>) {
    let key = "impactor.face";
    if finite_vec(out, key, i.face[0])
        && finite_vec(out, key, i.face[1])
        && norm(sub(i.face[1], i.face[0])) == 0.0
    {
        push(
            out,
            key,
            "must have two distinct end points",
            fmt_seg(i.face),
        );
    }
    finite_vec(out, "impactor.velocity", i.velocity);
    positive(out, "impactor.mass", i.mass);
    if !(i.penalty.is_finite() && i.penalty > 0.0 && i.penalty <= 1.0) {
        push(
            out,
            "impactor.penalty",
            "must be in (0, 1] (a fraction of m_I/Δt²; above 1 the contact spring is unstable)",
            fmt_num(i.penalty),
        );
    }
    if let Some(e) = &i.elastic {
        positive(out, "impactor.elastic.youngs_modulus", e.youngs_modulus);
        positive(out, "impactor.elastic.density", e.density);
    }
}

/// Checks the boundary condition `boundary[i]`.
pub(super) fn check_boundary(i: usize, b: &Boundary, out: &mut Vec<Diagnostic>) {
    let key = format!("boundary[{i}]");
    let seg_key = format!("{key}.segment");
    if finite_vec(out, &seg_key, b.segment[0])
        && finite_vec(out, &seg_key, b.segment[1])
        && norm(sub(b.segment[1], b.segment[0])) == 0.0
    {
        push(
            out,
            &seg_key,
            "the segment must have non-zero length",
            fmt_seg(b.segment),
        );
    }
    positive(out, &format!("{key}.tolerance"), b.tolerance);
    non_negative(
        out,
        &format!("{key}.ramp_time"),
        b.ramp_time,
        " (0 = applied at once)",
    );
    match &b.kind {
        BoundaryKind::Velocity {
            velocity,
            pulse,
            velocity_end,
            ..
        } => {
            finite_vec(out, &format!("{key}.velocity"), *velocity);
            if let Some(v) = velocity_end {
                finite_vec(out, &format!("{key}.velocity_end"), *v);
            }
            if let Some(t) = pulse {
                positive(out, &format!("{key}.pulse"), *t);
            }
        }
        BoundaryKind::Traction { traction } => {
            finite_vec(out, &format!("{key}.traction"), *traction);
        }
        BoundaryKind::Pressure { pressure } => {
            finite(out, &format!("{key}.pressure"), *pressure);
        }
        BoundaryKind::Displacement { displacement, .. } => {
            finite_vec(out, &format!("{key}.displacement"), *displacement);
        }
        BoundaryKind::Fixed | BoundaryKind::Roller => {}
    }
}

/// Checks the initial velocity region `initial_velocity[i]`.
pub(super) fn check_initial_velocity(i: usize, v: &InitialVelocity, out: &mut Vec<Diagnostic>) {
    let key = format!("initial_velocity[{i}]");
    finite_vec(out, &format!("{key}.velocity"), v.velocity);
    if let Some(r) = v.region {
        let rk = format!("{key}.region");
        if finite_vec(out, &rk, r[0])
            && finite_vec(out, &rk, r[1])
            && !(r[0][0] < r[1][0] && r[0][1] < r[1][1])
        {
            push(
                out,
                &rk,
                "the min corner must be below the max corner in both x and y ([[xmin, ymin], [xmax, ymax]])",
                fmt_seg(r),
            );
        }
    }
}

/// Checks the `time` section.
pub(super) fn check_time(t: &Time, out: &mut Vec<Diagnostic>) {
    if finite(out, "time.end", t.end) && t.end <= 0.0 {
        push(out, "time.end", "end time must be positive", fmt_num(t.end));
    }
    // Values above 1 are allowed: the stability study uses them on purpose.
    positive(out, "time.safety", t.safety);
    positive(out, "time.energy_tolerance", t.energy_tolerance);
}

/// Checks the `output` section.
pub(super) fn check_output(o: &Output, out: &mut Vec<Diagnostic>) {
    non_negative(
        out,
        "output.checkpoint_interval",
        o.checkpoint_interval,
        " (0 = no checkpoints by time)",
    );
    if o.dir.trim().is_empty() {
        push(
            out,
            "output.dir",
            "must not be empty",
            format!("{:?}", o.dir),
        );
    }
    non_negative(
        out,
        "output.interval",
        o.interval,
        " (0 = only the first and last snapshot)",
    );
    if o.history_every < 1 {
        push(
            out,
            "output.history_every",
            "must be at least 1",
            o.history_every.to_string(),
        );
    }
    let mut seen = HashMap::new();
    for (j, f) in o.fields.iter().enumerate() {
        if let Some(&first) = seen.get(f) {
            push(
                out,
                &format!("output.fields[{j}]"),
                &format!("duplicate field (already listed as output.fields[{first}])"),
                field_name(*f).to_string(),
            );
        } else {
            seen.insert(*f, j);
        }
    }
}

fn field_name(f: super::schema::FieldName) -> &'static str {
    use super::schema::FieldName::*;
    match f {
        Displacement => "\"displacement\"",
        Velocity => "\"velocity\"",
        Stress => "\"stress\"",
        Strain => "\"strain\"",
        Temperature => "\"temperature\"",
        PlasticStrain => "\"plastic_strain\"",
        Stability => "\"stability\"",
    }
}

// ---------------------------------------------------------------------------
// Normalisation after a successful check

/// Normalises what the schema says is normalised on reading: notch
/// directions and symmetry normals to unit length, polygon vertices (outer
/// shape and holes) to counter-clockwise order. Call only on a problem that
/// [`validate`] found sound (zero vectors are left alone).
pub(super) fn normalise(p: &mut Problem) {
    fn unit(v: &mut Vec2) {
        let n = norm(*v);
        if n > 0.0 && n.is_finite() {
            *v = [v[0] / n, v[1] / n];
        }
    }
    fn ccw(vs: &mut [Vec2]) {
        if vs.len() >= 3 && Outline::new(vs.to_vec()).double_area() < 0.0 {
            vs.reverse();
        }
    }
    if let Shape::Polygon { vertices } = &mut p.geometry.shape {
        ccw(vertices);
    }
    for n in &mut p.geometry.notches {
        unit(&mut n.direction);
    }
    for h in &mut p.geometry.holes {
        if let HoleSpec::Polygon { vertices } = h {
            ccw(vertices);
        }
    }
    for s in &mut p.geometry.symmetry {
        unit(&mut s.normal);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Outline {
        Outline::new(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    }

    #[test]
    fn point_in_polygon() {
        let s = square();
        assert!(s.contains([0.5, 0.5]));
        assert!(!s.contains([1.5, 0.5]));
        assert!(!s.contains([0.5, -0.1]));
        assert!(!s.strictly_contains([1.0, 0.5]));
        assert!(s.strictly_contains([0.999, 0.5]));
        // An L shape: the notch of the L is outside.
        let l = Outline::new(vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ]);
        assert!(l.contains([0.5, 1.5]));
        assert!(!l.contains([1.5, 1.5]));
    }

    #[test]
    fn distances() {
        let s = square();
        assert!((s.boundary_distance([0.5, 0.25]) - 0.25).abs() < 1e-15);
        assert!((s.boundary_distance([-1.0, 0.5]) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn intersections() {
        assert!(segments_intersect(
            [0.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [1.0, 0.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [1.0, 1.0]
        ));
        assert!(segments_intersect(
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0]
        ));
    }

    #[test]
    fn bow_tie_is_not_simple() {
        let mut out = Vec::new();
        let v = [[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 1.0]];
        assert!(check_polygon(&mut out, "k", &v).is_none());
        assert!(out[0].message.contains("simple"), "{:?}", out);
    }

    #[test]
    fn number_format() {
        assert_eq!(fmt_num(-8000.0), "-8000");
        assert_eq!(fmt_num(1e-6), "1e-6");
        assert_eq!(fmt_num(190e9), "1.9e11");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_num(f64::NAN), "nan");
    }
}
