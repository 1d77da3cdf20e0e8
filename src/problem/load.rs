//! Reading a problem file so that **all** of its mistakes are reported at once.
//!
//! Serde stops at the first error, so the text is first parsed into a
//! [`toml::Table`] (malformed TOML gives one diagnostic with line and column,
//! and the key assigned on that line when there is one), then every
//! top-level section, and every element of the `boundary` and
//! `initial_velocity` arrays, is deserialised on its own. Each failing part
//! gives one structural diagnostic at the full key path of the offending key;
//! unknown sections are reported; and the semantic checks of
//! [`super::validate`] run on every part that did deserialise.
//!
//! The key path comes from [`serde_path_to_error`], wrapped around a strict
//! deserialiser over [`toml::Value`] (tables only for structs, strings only
//! for string enums, arrays of exactly the expected length). Serde reads an
//! internally tagged enum (shapes, holes, materials, boundaries, heat
//! boundaries and perturbations) through a buffer without a path, so an error
//! inside one arrives at the enum's table; [`diagnose`] then pins it to the
//! offending key by deserialising the section again with the table cut after
//! its first 1, 2, … keys. Serde's messages ("invalid type: string \"x\",
//! expected f64") are reworded in the terms of `docs/problem-format.md`
//! ("wrong type: expected a number (got string \"x\")"), with a
//! "did you mean" from the [`strsim`] edit distance.

use std::fmt;
use std::path::Path;

use serde::de::value::{Error as DeError, MapDeserializer, SeqDeserializer};
use serde::de::{self, DeserializeOwned, Deserializer, IntoDeserializer, Unexpected, Visitor};
use serde_path_to_error::Segment;
use toml::{Table, Value};

use super::schema::{
    Boundary, Discretization, Fracture, Geometry, Heat, Impactor, InitialVelocity, Material, Meta,
    Output, Particles, Problem, QuasiStatic, Time,
};
use super::{validate, Diagnostic, ProblemError};

/// The top-level sections, in schema order.
const SECTIONS: &[&str] = &[
    "meta",
    "geometry",
    "particles",
    "discretization",
    "material",
    "quasi_static",
    "heat",
    "fracture",
    "impactor",
    "boundary",
    "initial_velocity",
    "time",
    "output",
];

/// Reads and checks the problem file at `path`.
///
/// The file name in messages is `path` as given. An unreadable file gives a
/// [`ProblemError`] with `io` set; a file that is not UTF-8 gives one
/// diagnostic at the line and column of the first bad byte; otherwise see
/// [`parse`].
pub fn load(path: &Path) -> Result<Problem, ProblemError> {
    load_with(path, &[])
}

/// [`load`] with overrides `key.path=value` applied to the file's table
/// before any check (`cpm run FILE --set key.path=value`): an override is
/// type-checked and validated exactly like the file, and its mistakes are
/// reported with its key path.
pub fn load_with(path: &Path, overrides: &[String]) -> Result<Problem, ProblemError> {
    let file = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            return Err(ProblemError {
                file,
                diagnostics: Vec::new(),
                io: Some(e),
            })
        }
    };
    match std::str::from_utf8(&bytes) {
        Ok(text) => {
            let mut p = parse_with(text, &file, overrides)?;
            let dir = path.parent().unwrap_or_else(|| Path::new("."));
            super::library::resolve(&mut p, dir, &file)?;
            Ok(p)
        }
        Err(e) => {
            let good = &bytes[..e.valid_up_to()];
            // `good` is valid UTF-8 by construction.
            let prefix = std::str::from_utf8(good).unwrap_or("");
            let (line, column) = line_column(prefix, prefix.len());
            Err(ProblemError::new(
                file,
                vec![Diagnostic::new(
                    format!("line {line}, column {column}"),
                    "invalid UTF-8: a problem file must be UTF-8 text",
                    None,
                )],
            ))
        }
    }
}

/// Parses and checks the problem file `text`; `file` is used in messages only.
///
/// Returns the problem if it is free of structural and semantic mistakes,
/// otherwise every mistake found.
pub fn parse(text: &str, file: &str) -> Result<Problem, ProblemError> {
    parse_with(text, file, &[])
}

/// Sets `key.path=value` in a TOML table. The path is dot-separated keys,
/// with `[i]` indexing an array (`boundary[0].velocity`); missing tables
/// on the way are created, an index must exist. The value is TOML
/// (`0.5`, `[1.0, 0.0]`, `"lz4"`, `true`); a bare word that is not TOML is
/// taken as a string (`heat.mode=adiabatic`).
pub fn set_override(doc: &mut Table, spec: &str) -> Result<(), Diagnostic> {
    let bad = |msg: &str| Diagnostic::new(format!("--set {spec}"), msg.to_string(), None);
    let (key, value) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected key.path=value"))?;
    let key = key.trim();
    let value = value.trim();
    if key.is_empty() {
        return Err(bad("empty key path"));
    }
    let parsed = parse_value(value);
    // Split "a.b[2].c" into segments.
    let mut segs: Vec<(String, Option<usize>)> = Vec::new();
    for part in key.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => {
                let i = rest
                    .strip_suffix(']')
                    .and_then(|x| x.parse::<usize>().ok())
                    .ok_or_else(|| bad("an index is written [i] with i a non-negative integer"))?;
                (n, Some(i))
            }
            None => (part, None),
        };
        if name.is_empty() {
            return Err(bad("empty key in the path"));
        }
        segs.push((name.to_string(), index));
    }
    let mut table = doc;
    let last = segs.len() - 1;
    for (k, (name, index)) in segs.iter().enumerate() {
        let slot = if k == last && index.is_none() {
            table.insert(name.clone(), parsed);
            return Ok(());
        } else {
            table
                .entry(name.clone())
                .or_insert_with(|| Value::Table(Table::new()))
        };
        let slot = match index {
            Some(i) => match slot {
                Value::Array(a) => {
                    let len = a.len();
                    a.get_mut(*i).ok_or_else(|| {
                        bad(&format!(
                            "`{name}` has {len} entries: index {i} is out of range"
                        ))
                    })?
                }
                _ => return Err(bad(&format!("`{name}` is not an array"))),
            },
            None => slot,
        };
        if k == last {
            *slot = parsed;
            return Ok(());
        }
        table = match slot {
            Value::Table(t) => t,
            _ => return Err(bad(&format!("`{name}` is not a table"))),
        };
    }
    Ok(())
}

/// A command-line value as TOML (`0.5`, `[1.0, 0.0]`, `"lz4"`, `true`); a
/// bare word that is not TOML is taken as a string (`adiabatic`).
pub fn parse_value(text: &str) -> Value {
    match toml::from_str::<Table>(&format!("v = {text}")) {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(text.to_string())),
        Err(_) => Value::String(text.to_string()),
    }
}

/// [`parse`] with overrides (see [`set_override`]).
pub fn parse_with(text: &str, file: &str, overrides: &[String]) -> Result<Problem, ProblemError> {
    let doc: Table = match toml::from_str(text) {
        Ok(t) => t,
        Err(e) => {
            let start = e.span().map(|s| s.start).unwrap_or(0);
            let (line, column) = line_column(text, start);
            let mut msg = e.message().trim().replace('\n', "; ");
            // An integer beyond 64 bits: say so in words (the parser's own
            // message names an internal type).
            if let Some(v) = msg
                .strip_prefix("invalid type: integer `")
                .and_then(|r| r.split('`').next())
            {
                msg = format!(
                    "integer {v} is out of range (integers are 64-bit: at most {})",
                    i64::MAX
                );
            }
            let place = match key_at(text, line) {
                Some(key) => format!("line {line}, column {column}: {key}"),
                None => format!("line {line}, column {column}"),
            };
            return Err(ProblemError::new(
                file,
                vec![Diagnostic::new(place, msg, None)],
            ));
        }
    };
    if doc.contains_key("study") {
        return Err(ProblemError::new(
            file,
            vec![Diagnostic::new(
                "study",
                "this is a study file, not a problem file: run it with `cpm study FILE`",
                None,
            )],
        ));
    }
    let mut doc = doc;
    let mut diags = Vec::new();
    for o in overrides {
        if let Err(d) = set_override(&mut doc, o) {
            diags.push(d);
        }
    }
    let doc = doc;
    let mut semantic = Vec::new();

    let meta = optional_section::<Meta>(&doc, "meta", &mut diags);
    let geometry = required_section::<Geometry>(&doc, "geometry", &mut diags);
    let particles = required_section::<Particles>(&doc, "particles", &mut diags);
    let discretization = optional_section::<Discretization>(&doc, "discretization", &mut diags);
    let material = required_section::<Material>(&doc, "material", &mut diags);
    let boundary = array_section::<Boundary>(&doc, "boundary", &mut diags);
    let initial_velocity = array_section::<InitialVelocity>(&doc, "initial_velocity", &mut diags);
    let time = required_section::<Time>(&doc, "time", &mut diags);
    let output = optional_section::<Output>(&doc, "output", &mut diags);
    let quasi_static = if doc.contains_key("quasi_static") {
        optional_section::<QuasiStatic>(&doc, "quasi_static", &mut diags).map(Some)
    } else {
        Some(None)
    };

    for name in doc.keys() {
        if !SECTIONS.contains(&name.as_str()) {
            diags.push(Diagnostic::new(
                render_path(&[Seg::Key(name.clone())]),
                format!(
                    "unknown top-level key or section{}; allowed sections: {}",
                    suggestion(name, SECTIONS.iter().copied()),
                    SECTIONS.join(", ")
                ),
                None,
            ));
        }
    }

    if let Some(g) = &geometry {
        validate::check_geometry(g, &mut semantic);
    }
    if let Some(p) = &particles {
        validate::check_particles(p, &mut semantic);
    }
    if let Some(d) = &discretization {
        validate::check_discretization(d, &mut semantic);
        if let Some(g) = &geometry {
            let spacing = particles.as_ref().map(|p| p.spacing);
            validate::check_visibility(g, d, spacing, &mut semantic);
        }
    }
    if let Some(m) = &material {
        validate::check_material(m, &mut semantic);
    }
    for (i, b) in boundary.iter() {
        validate::check_boundary(*i, b, &mut semantic);
    }
    for (i, v) in initial_velocity.iter() {
        validate::check_initial_velocity(*i, v, &mut semantic);
    }
    if let Some(t) = &time {
        validate::check_time(t, &mut semantic);
    }
    if let Some(o) = &output {
        validate::check_output(o, &mut semantic);
    }
    if let Some(Some(q)) = &quasi_static {
        validate::check_quasi_static(q, &mut semantic);
    }
    let heat = optional_section::<Heat>(&doc, "heat", &mut diags);
    if let Some(h) = &heat {
        validate::check_heat(h, material.as_ref(), output.as_ref(), &mut semantic);
    }
    let fracture = optional_section::<Fracture>(&doc, "fracture", &mut diags);
    let impactor = match doc.get("impactor") {
        None => Some(None),
        Some(v) => {
            from_value::<Impactor>(v, vec![Seg::Key("impactor".into())], &mut diags).map(Some)
        }
    };
    if let Some(Some(i)) = &impactor {
        validate::check_impactor(i, &mut semantic);
    }
    if let (Some(d), Some(f)) = (&discretization, &fracture) {
        validate::check_correction(d, f, &mut semantic);
    }
    if let Some(f) = &fracture {
        validate::check_fracture(f, matches!(&quasi_static, Some(Some(_))), &mut semantic);
    }
    diags.extend(semantic);

    match (
        meta,
        geometry,
        particles,
        discretization,
        material,
        time,
        output,
        quasi_static,
        heat,
        fracture,
        impactor,
    ) {
        (
            Some(meta),
            Some(geometry),
            Some(particles),
            Some(discretization),
            Some(material),
            Some(time),
            Some(output),
            Some(quasi_static),
            Some(heat),
            Some(fracture),
            Some(impactor),
        ) if diags.is_empty() => {
            let mut p = Problem {
                meta,
                geometry,
                particles,
                discretization,
                material,
                boundary: boundary.into_iter().map(|(_, b)| b).collect(),
                initial_velocity: initial_velocity.into_iter().map(|(_, v)| v).collect(),
                time,
                output,
                quasi_static,
                heat,
                fracture,
                impactor,
            };
            validate::normalise(&mut p);
            Ok(p)
        }
        _ => Err(ProblemError::new(file, diags)),
    }
}

/// 1-based line and column (in characters) of byte offset `at` of `text`.
/// The dotted key assigned on line `line` (1-based) of a TOML text, from
/// the table headers above it (`[a.b]`, and `[[a]]` counted as `a[i]`) and
/// the left-hand side of its `=`; None when the line assigns nothing.
fn key_at(text: &str, line: usize) -> Option<String> {
    let mut prefix = String::new();
    let mut arrays: std::collections::HashMap<String, usize> = Default::default();
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if i + 1 == line {
            let (lhs, _) = t.split_once('=')?;
            let lhs = lhs.trim().trim_matches('"');
            if lhs.is_empty() || lhs.starts_with('#') {
                return None;
            }
            return Some(if prefix.is_empty() {
                lhs.to_string()
            } else {
                format!("{prefix}.{lhs}")
            });
        }
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let n = arrays.entry(name.clone()).or_insert(0);
            prefix = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = t
            .strip_prefix('[')
            .and_then(|r| r.split(']').next())
            .filter(|n| !n.contains(',') && !n.contains('"'))
        {
            // A table header (not a line of a multi-line array).
            prefix = name.trim().to_string();
        }
    }
    None
}

fn line_column(text: &str, at: usize) -> (usize, usize) {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// A required table section: missing → diagnostic.
fn required_section<T: DeserializeOwned>(
    doc: &Table,
    name: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<T> {
    match doc.get(name) {
        None => {
            diags.push(Diagnostic::new(
                name,
                format!("missing required section `[{name}]`"),
                None,
            ));
            None
        }
        Some(v) => from_value(v, vec![Seg::Key(name.to_string())], diags),
    }
}

/// An optional table section: missing → its default.
fn optional_section<T: DeserializeOwned + Default>(
    doc: &Table,
    name: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<T> {
    match doc.get(name) {
        None => Some(T::default()),
        Some(v) => from_value(v, vec![Seg::Key(name.to_string())], diags),
    }
}

/// An optional array of tables (`[[name]]`): each element on its own. Returns
/// the elements that deserialised, with their index in the file.
fn array_section<T: DeserializeOwned>(
    doc: &Table,
    name: &str,
    diags: &mut Vec<Diagnostic>,
) -> Vec<(usize, T)> {
    match doc.get(name) {
        None => Vec::new(),
        Some(Value::Array(items)) => items
            .iter()
            .enumerate()
            .filter_map(|(i, v)| {
                from_value(v, vec![Seg::Key(name.to_string()), Seg::Index(i)], diags)
                    .map(|t| (i, t))
            })
            .collect(),
        Some(other) => {
            diags.push(Diagnostic::new(
                name,
                format!("wrong type: expected an array of tables (write `[[{name}]]`)"),
                Some(describe_value(other).to_string()),
            ));
            Vec::new()
        }
    }
}

/// Deserialises `value` (found at `base` in the document) into `T`, turning
/// a failure into one diagnostic at the full key path.
///
/// The path comes from [`serde_path_to_error`]; serde's message is then
/// reworded by [`diagnose`].
fn from_value<T: DeserializeOwned>(
    value: &Value,
    base: Vec<Seg>,
    diags: &mut Vec<Diagnostic>,
) -> Option<T> {
    match serde_path_to_error::deserialize::<_, T>(Strict(value)) {
        Ok(t) => Some(t),
        Err(e) => {
            let mut path = base.clone();
            path.extend(e.path().iter().map(|s| match s {
                Segment::Seq { index } => Seg::Index(*index),
                Segment::Map { key } | Segment::Enum { variant: key } => Seg::Key(key.clone()),
                Segment::Unknown => Seg::Key("?".into()),
            }));
            let msg = e.into_inner().to_string();
            let retry = |v: &Value| T::deserialize(Strict(v)).err().map(|e| e.to_string());
            diags.push(diagnose(value, &base, path, &msg, &retry));
            None
        }
    }
}

// ---------------------------------------------------------------------------
// Key paths

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// `geometry.notches[0].width`; keys that are not bare TOML keys are quoted.
fn render_path(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                let bare = !k.is_empty()
                    && k.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                if bare {
                    s.push_str(k);
                } else {
                    s.push_str(&format!("{k:?}"));
                }
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

// ---------------------------------------------------------------------------
// A strict deserialiser over `toml::Value`. `toml::Value`'s own deserialiser
// takes an array for a struct (its fields in order), a one-key table for a
// string enum, a date-time for a string, and says only "fewer elements" of an
// array that is too long; none of that is meant in a problem file. The path
// is tracked by `serde_path_to_error`, which wraps this.

/// Deserialises a borrowed [`Value`] strictly (see above).
struct Strict<'a>(&'a Value);

impl<'de> IntoDeserializer<'de, DeError> for Strict<'_> {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

/// "one of the strings `a`, `b`" for a string enum given a non-string value.
struct ExpectedVariants(&'static [&'static str]);

impl de::Expected for ExpectedVariants {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<String> = self.0.iter().map(|v| format!("`{v}`")).collect();
        write!(f, "one of the strings {}", names.join(", "))
    }
}

impl<'de> Deserializer<'de> for Strict<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.0 {
            Value::String(s) => visitor.visit_str(s),
            Value::Integer(i) => visitor.visit_i64(*i),
            Value::Float(x) => visitor.visit_f64(*x),
            Value::Boolean(b) => visitor.visit_bool(*b),
            Value::Datetime(_) => Err(de::Error::invalid_type(unexpected(self.0), &visitor)),
            Value::Array(items) => {
                let mut seq = SeqDeserializer::new(items.iter().map(Strict));
                let v = visitor.visit_seq(&mut seq)?;
                seq.end().map(|()| v)
            }
            Value::Table(t) => {
                let mut map = MapDeserializer::new(t.iter().map(|(k, v)| (k.as_str(), Strict(v))));
                let v = visitor.visit_map(&mut map)?;
                map.end().map(|()| v)
            }
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        match self.0 {
            Value::String(s) => visitor.visit_enum(s.as_str().into_deserializer()),
            other => Err(de::Error::invalid_type(
                unexpected(other),
                &ExpectedVariants(variants),
            )),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        match self.0 {
            Value::Table(_) => self.deserialize_any(visitor),
            other => Err(de::Error::invalid_type(unexpected(other), &visitor)),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map
        identifier ignored_any
    }
}

/// Serde's description of a TOML value.
fn unexpected(v: &Value) -> Unexpected<'_> {
    match v {
        Value::String(s) => Unexpected::Str(s),
        Value::Integer(i) => Unexpected::Signed(*i),
        Value::Float(x) => Unexpected::Float(*x),
        Value::Boolean(b) => Unexpected::Bool(*b),
        Value::Datetime(_) => Unexpected::Other("a date-time"),
        Value::Array(_) => Unexpected::Seq,
        Value::Table(_) => Unexpected::Map,
    }
}

/// A short description of a TOML value's type.
fn describe_value(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date-time",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

// ---------------------------------------------------------------------------
// From serde's message to a diagnostic

/// The value at `rel` below `root`.
fn get<'a>(root: &'a Value, rel: &[Seg]) -> Option<&'a Value> {
    let mut v = root;
    for seg in rel {
        v = match (seg, v) {
            (Seg::Key(k), Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// The value at `rel` below `root`, mutably.
fn get_mut<'a>(root: &'a mut Value, rel: &[Seg]) -> Option<&'a mut Value> {
    let mut v = root;
    for seg in rel {
        v = match (seg, v) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// A copy of the section `root` with the table at `rel` cut to the keys
/// for which `keep` holds.
fn cut(root: &Value, rel: &[Seg], keep: &dyn Fn(&str) -> bool) -> Value {
    let mut copy = root.clone();
    if let Some(Value::Table(t)) = get_mut(&mut copy, rel) {
        t.retain(|k, _| keep(k));
    }
    copy
}

/// The table at `path` (below `base`, the path of `root`) if it is an
/// internally tagged enum, with its tag key: serde reads such an enum
/// through a buffer that has no path, so an error inside it arrives at the
/// table itself. It is one if its `kind` or `model` is a string and the
/// section without that key fails for the want of it.
fn tagged<'a>(
    root: &'a Value,
    base: &[Seg],
    path: &[Seg],
    retry: &dyn Fn(&Value) -> Option<String>,
) -> Option<(&'a Table, &'static str)> {
    let rel = path.get(base.len()..)?;
    let Some(Value::Table(t)) = get(root, rel) else {
        return None;
    };
    let tag = ["kind", "model"].into_iter().find(|k| {
        matches!(t.get(*k), Some(Value::String(_)))
            && retry(&cut(root, rel, &|key| key != *k)) == Some(format!("missing field `{k}`"))
    })?;
    Some((t, tag))
}

/// The text between the first pair of backticks after `prefix`.
fn backticked_after<'a>(msg: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = msg.strip_prefix(prefix)?.strip_prefix('`')?;
    rest.split('`').next()
}

/// Every backticked name after the last ", expected " of `msg`.
fn expected_names(msg: &str) -> Vec<&str> {
    let exp = msg.rfind(", expected ").map_or("", |i| &msg[i..]);
    exp.split('`').skip(1).step_by(2).collect()
}

/// Serde's "expected" phrase in the words of the format documentation.
fn humanize_expected(exp: &str) -> String {
    match exp {
        "f64" | "f32" => "a number".to_string(),
        "u64" | "usize" | "u32" | "u16" | "u8" => "a non-negative integer".to_string(),
        "i64" | "i32" | "isize" => "an integer".to_string(),
        "a sequence" => "an array".to_string(),
        e if e.starts_with("struct ")
            || e.starts_with("internally tagged enum")
            || e.starts_with("enum ")
            || e.starts_with("map") =>
        {
            "a table".to_string()
        }
        e => match e.strip_suffix(" elements in sequence") {
            Some(n) => format!("an array of {n} elements"),
            None => e.to_string(),
        },
    }
}

/// Serde's "unexpected" phrase as a short value description.
fn humanize_unexpected(unexp: &str) -> String {
    match unexp {
        "sequence" => "an array".to_string(),
        "map" => "a table".to_string(),
        u if u.starts_with("string ") => u.to_string(),
        u => u.replace("floating point", "float").replace('`', ""),
    }
}

/// Pre-order search below `v` (at `path`) for the first value satisfying `pred`.
fn find_value(v: &Value, path: &mut Vec<Seg>, pred: &dyn Fn(&Value) -> bool) -> bool {
    if pred(v) {
        return true;
    }
    let children: Vec<(Seg, &Value)> = match v {
        Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, x)| (Seg::Index(i), x))
            .collect(),
        Value::Table(t) => t.iter().map(|(k, x)| (Seg::Key(k.clone()), x)).collect(),
        _ => return false,
    };
    for (seg, x) in children {
        path.push(seg);
        if find_value(x, path, pred) {
            return true;
        }
        path.pop();
    }
    false
}

/// Narrows `path` (where the error was raised) to the first value below it
/// that fits serde's description: the offending value inside a tagged enum.
fn narrow(root: &Value, base: &[Seg], path: &mut Vec<Seg>, pred: &dyn Fn(&Value) -> bool) {
    if let Some(v) = path.get(base.len()..).and_then(|rel| get(root, rel)) {
        let mut found = path.clone();
        if find_value(v, &mut found, pred) {
            *path = found;
        }
    }
}

/// An error inside an internally tagged enum arrives at the enum's table.
/// Serde reads the entries in table order and fails on the first bad one,
/// so the table is cut after its first 1, 2, … keys (the tag kept) until the
/// same error appears: the last key kept is the offending one, and is
/// appended to `path`.
fn locate_in_tagged(
    root: &Value,
    base: &[Seg],
    path: &mut Vec<Seg>,
    msg: &str,
    retry: &dyn Fn(&Value) -> Option<String>,
) {
    let Some((table, tag)) = tagged(root, base, path, retry) else {
        return;
    };
    let rel = &path[base.len()..];
    let keys: Vec<&String> = table.keys().filter(|k| *k != tag).collect();
    for n in 0..keys.len() {
        let copy = cut(root, rel, &|k| {
            k == tag || keys[..=n].iter().any(|x| *x == k)
        });
        if retry(&copy).as_deref() == Some(msg) {
            path.push(Seg::Key(keys[n].clone()));
            return;
        }
    }
}

/// Appends `key` to `path` unless it already ends with it.
fn ensure_key(path: &mut Vec<Seg>, key: &str) {
    if path.last() != Some(&Seg::Key(key.to_string())) {
        path.push(Seg::Key(key.to_string()));
    }
}

/// " (did you mean `x`?)" for the closest allowed name within two edits.
fn suggestion<'a>(name: &str, allowed: impl Iterator<Item = &'a str>) -> String {
    if name.chars().count() > 64 {
        return String::new();
    }
    let best = allowed
        .map(|a| (strsim::levenshtein(name, a), a))
        .filter(|(d, a)| *d <= 2 && *d < a.len())
        .min_by_key(|(d, _)| *d);
    match best {
        Some((_, a)) => format!(" (did you mean `{a}`?)"),
        None => String::new(),
    }
}

/// Turns serde's message `msg`, raised at `path` inside the section `root`
/// (at `base`), into a diagnostic at the full key path of the offending key,
/// in the words of the format documentation.
///
/// `retry` deserialises a modified copy of the section and returns the error
/// message, if any; it pins down the offending key of a tagged enum.
fn diagnose(
    root: &Value,
    base: &[Seg],
    mut path: Vec<Seg>,
    msg: &str,
    retry: &dyn Fn(&Value) -> Option<String>,
) -> Diagnostic {
    let tag = tagged(root, base, &path, retry).map(|(_, tag)| tag);
    let diag = |path: &[Seg], msg: String, got: Option<String>| {
        Diagnostic::new(render_path(path), msg, got)
    };
    if let Some(field) = backticked_after(msg, "unknown field ") {
        ensure_key(&mut path, field);
        let mut allowed = expected_names(msg);
        if let Some(t) = tag.filter(|t| !allowed.contains(t)) {
            allowed.insert(0, t);
        }
        let list = if allowed.is_empty() {
            "none".to_string()
        } else {
            allowed.join(", ")
        };
        let hint = suggestion(field, allowed.iter().copied());
        return diag(
            &path,
            format!("unknown key `{field}`{hint}; allowed keys: {list}"),
            None,
        );
    }
    if let Some(field) = backticked_after(msg, "missing field ") {
        ensure_key(&mut path, field);
        return diag(&path, format!("missing required key `{field}`"), None);
    }
    if let Some(variant) = backticked_after(msg, "unknown variant ") {
        // The offending string is the tag, another direct child (a unit
        // enum inside a tagged one) or the value itself.
        if let Some(Value::Table(t)) = path.get(base.len()..).and_then(|r| get(root, r)) {
            let is_it = |v: &Value| matches!(v, Value::String(s) if s == variant);
            let hit = tag
                .filter(|k| t.get(*k).is_some_and(is_it))
                .map(str::to_string)
                .or_else(|| t.iter().find(|(_, v)| is_it(v)).map(|(k, _)| k.clone()));
            if let Some(k) = hit {
                path.push(Seg::Key(k));
            }
        }
        let allowed = expected_names(msg);
        let hint = suggestion(variant, allowed.iter().copied());
        let list: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
        return diag(
            &path,
            format!("unknown value{hint}; allowed values: {}", list.join(", ")),
            Some(format!("{variant:?}")),
        );
    }
    for (prefix, what) in [
        ("invalid type: ", "wrong type"),
        ("invalid value: ", "invalid value"),
        ("invalid length ", "wrong length"),
    ] {
        let Some(rest) = msg.strip_prefix(prefix) else {
            continue;
        };
        locate_in_tagged(root, base, &mut path, msg, retry);
        let (unexp, exp) = rest.rsplit_once(", expected ").unwrap_or((rest, ""));
        let got = if what == "wrong length" {
            let n = unexp.parse::<usize>().ok();
            narrow(
                root,
                base,
                &mut path,
                &|v| matches!(v, Value::Array(a) if Some(a.len()) == n),
            );
            format!("{unexp} element{}", if unexp == "1" { "" } else { "s" })
        } else {
            narrow(root, base, &mut path, &|v| {
                unexpected(v).to_string() == unexp
            });
            humanize_unexpected(unexp)
        };
        return diag(
            &path,
            format!("{what}: expected {}", humanize_expected(exp)),
            Some(got),
        );
    }
    diag(&path, msg.to_string(), None)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[geometry]
shape = { kind = "rectangle", origin = [0.0, 0.0], size = [0.1, 0.1] }
notches = [ { start = [0.0, 0.025], direction = [1.0, 0.0], length = 0.05, width = 0.0003 } ]
[particles]
spacing = 1.0e-3
[material]
model = "neo_hookean"
density = 8000.0
youngs_modulus = 190.0e9
poisson_ratio = 0.3
[[boundary]]
kind = "velocity"
segment = [[0.0, 0.0], [0.0, 0.025]]
velocity = [16.5, 0.0]
components = "x"
ramp_time = 1.0e-6
tolerance = 0.25
[time]
end = 90.0e-6
"#;

    fn errors(text: &str) -> Vec<Diagnostic> {
        match parse(text, "t.toml") {
            Ok(_) => Vec::new(),
            Err(e) => e.diagnostics,
        }
    }

    fn one(text: &str) -> Diagnostic {
        let d = errors(text);
        assert_eq!(d.len(), 1, "{d:#?}");
        d.into_iter()
            .next()
            .unwrap_or_else(|| Diagnostic::new("", "", None))
    }

    #[test]
    fn good_parses() {
        let p = parse(GOOD, "t.toml").map_err(|e| e.to_string()).unwrap();
        assert_eq!(p.boundary.len(), 1);
        assert_eq!(p.boundary[0].tolerance, 0.25);
        assert!(matches!(
            p.boundary[0].kind,
            super::super::schema::BoundaryKind::Velocity { .. }
        ));
    }

    #[test]
    fn unknown_key_nested() {
        let d = one(&GOOD.replace("density = 8000.0", "densty = 8000.0\ndensity = 8000.0"));
        assert_eq!(d.key, "material.densty");
        assert!(d.message.contains("unknown key `densty`"), "{}", d.message);
        assert!(
            d.message.contains("did you mean `density`"),
            "{}",
            d.message
        );
        assert!(d.message.contains("youngs_modulus"), "{}", d.message);
        assert!(d.message.contains("model"), "{}", d.message);
    }

    #[test]
    fn unknown_key_plain_struct() {
        let d = one(&GOOD.replace("spacing = 1.0e-3", "spacing = 1.0e-3\nspasing = 2"));
        assert_eq!(d.key, "particles.spasing");
        assert!(d
            .message
            .contains("allowed keys: spacing, arrangement, jitter, seed"));
    }

    #[test]
    fn unknown_key_in_boundary() {
        let d = one(&GOOD.replace("ramp_time = 1.0e-6", "ramp_time = 1.0e-6\nramp = 1"));
        assert_eq!(d.key, "boundary[0].ramp");
        assert!(d.message.contains("ramp_time"), "{}", d.message);
    }

    #[test]
    fn unknown_section() {
        let d = one(&format!("{GOOD}\n[materal]\nx = 1\n"));
        assert_eq!(d.key, "materal");
        assert!(d
            .message
            .contains("unknown top-level key or section (did you mean `material`?)"));
    }

    #[test]
    fn missing_key() {
        let d = one(&GOOD.replace("youngs_modulus = 190.0e9", ""));
        assert_eq!(d.key, "material.youngs_modulus");
        assert_eq!(d.message, "missing required key `youngs_modulus`");
        let d = one(&GOOD.replace("size = [0.1, 0.1]", "siz = [0.1, 0.1]"));
        assert_eq!(d.key, "geometry.shape.siz");
        let d = one(&GOOD.replace(", length = 0.05", ""));
        assert_eq!(d.key, "geometry.notches[0].length");
    }

    #[test]
    fn missing_section() {
        let d = one(&GOOD.replace("[time]\nend = 90.0e-6", ""));
        assert_eq!(d.key, "time");
        assert!(d.message.contains("missing required section"));
    }

    #[test]
    fn wrong_type() {
        let d = one(&GOOD.replace("spacing = 1.0e-3", "spacing = \"fine\""));
        assert_eq!(d.key, "particles.spacing");
        assert_eq!(d.message, "wrong type: expected a number");
        assert_eq!(d.got.as_deref(), Some("string \"fine\""));
    }

    #[test]
    fn wrong_type_inside_tagged_enum() {
        let d = one(&GOOD.replace("size = [0.1, 0.1]", "size = [0.1, \"x\"]"));
        assert_eq!(d.key, "geometry.shape.size[1]");
        let d = one(&GOOD.replace("density = 8000.0", "density = true"));
        assert_eq!(d.key, "material.density");
        assert_eq!(d.got.as_deref(), Some("boolean true"));
        let d = one(&GOOD.replace("velocity = [16.5, 0.0]", "velocity = 16.5"));
        assert_eq!(d.key, "boundary[0].velocity");
    }

    #[test]
    fn wrong_type_inside_tagged_enum_is_pinned_to_its_key() {
        // `segment` (a valid array) sorts before `velocity`.
        let d = one(&GOOD.replace("velocity = [16.5, 0.0]", "velocity = [[16.5, 0.0]]"));
        assert_eq!(d.key, "boundary[0].velocity");
        let d = one(&GOOD.replace("tolerance = 0.25", "tolerance = [0.25]"));
        assert_eq!(d.key, "boundary[0].tolerance");
        let d = one(&GOOD
            .replace("youngs_modulus = 190.0e9", "youngs_modulus = 8000.0\nx = 1")
            .replace("density = 8000.0", "density = \"8000\""));
        assert_eq!(d.key, "material.density");
    }

    #[test]
    fn every_tagged_enum_is_pinned_to_its_key() {
        // Heat boundaries and perturbations are tagged enums as well.
        let heat = "[heat]\nmode = \"diffusive\"\nboundary = [ { kind = \"temperature\", \
                    segment = [[0.0, 0.0], [0.0, 0.1]], temperature = 300.0 } ]\n";
        let d = one(&format!(
            "{GOOD}{}",
            heat.replace("temperature = 300.0", "temperature = [300.0]")
        ));
        assert_eq!(d.key, "heat.boundary[0].temperature");
        assert_eq!(d.message, "wrong type: expected a number");
        assert_eq!(d.got.as_deref(), Some("an array"));
        let d = one(&format!(
            "{GOOD}{}",
            heat.replace("kind =", "knd = 1, kind =")
        ));
        assert_eq!(d.key, "heat.boundary[0].knd");
        assert!(
            d.message
                .contains("(did you mean `kind`?); allowed keys: kind, segment, temperature"),
            "{}",
            d.message
        );
        // A too-long array inside a tagged enum says the expected length.
        let d = one(&GOOD.replace("size = [0.1, 0.1]", "size = [0.1, 0.1, 0.1]"));
        assert_eq!(d.key, "geometry.shape.size");
        assert_eq!(d.message, "wrong length: expected an array of 2 elements");
        assert_eq!(d.got.as_deref(), Some("3 elements"));
    }

    #[test]
    fn wrong_length() {
        let d = one(&GOOD.replace("direction = [1.0, 0.0]", "direction = [1.0, 0.0, 0.0]"));
        assert_eq!(d.key, "geometry.notches[0].direction");
        assert!(d.message.starts_with("wrong length"), "{}", d.message);
        let d = one(&GOOD.replace("size = [0.1, 0.1]", "size = [0.1]"));
        assert_eq!(d.key, "geometry.shape.size");
    }

    #[test]
    fn integer_for_float_is_fine() {
        assert!(errors(&GOOD.replace("density = 8000.0", "density = 8000")).is_empty());
    }

    #[test]
    fn negative_integer_for_unsigned() {
        let d = one(&GOOD.replace("spacing = 1.0e-3", "spacing = 1.0e-3\nseed = -3"));
        assert_eq!(d.key, "particles.seed");
        assert!(d.message.starts_with("invalid value"), "{}", d.message);
        assert_eq!(d.got.as_deref(), Some("integer -3"));
    }

    #[test]
    fn unknown_enum_values() {
        let d = one(&GOOD.replace(
            "spacing = 1.0e-3",
            "spacing = 1.0e-3\narrangement = \"hexagonal\"",
        ));
        assert_eq!(d.key, "particles.arrangement");
        assert!(d
            .message
            .contains("\"regular\", \"jittered\", \"unstructured\""));
        assert_eq!(d.got.as_deref(), Some("\"hexagonal\""));
        let d = one(&GOOD.replace("\"neo_hookean\"", "\"mooney_rivlin\""));
        assert_eq!(d.key, "material.model");
        let d = one(&GOOD.replace("components = \"x\"", "components = \"z\""));
        assert_eq!(d.key, "boundary[0].components");
        let d = one(&GOOD.replace("kind = \"velocity\"", "kind = \"velocty\""));
        assert_eq!(d.key, "boundary[0].kind");
        assert!(d.message.contains("did you mean `velocity`"));
        let d = one(&GOOD.replace("kind = \"rectangle\"", "kind = 3"));
        assert_eq!(d.key, "geometry.shape.kind");
    }

    #[test]
    fn string_enum_given_a_number() {
        let d = one(&GOOD.replace("spacing = 1.0e-3", "spacing = 1.0e-3\narrangement = 2"));
        assert_eq!(d.key, "particles.arrangement");
        assert!(d.message.contains("`regular`"), "{}", d.message);
    }

    #[test]
    fn struct_sections_must_be_tables() {
        let d = one(&GOOD.replace("[geometry]", "[[geometry]]"));
        assert_eq!(d.key, "geometry");
        assert_eq!(d.message, "wrong type: expected a table");
        assert_eq!(d.got.as_deref(), Some("an array"));
        let d = one(&format!("{GOOD}\n[[initial_velocity]]\nregion = [[0.0, 0.0], [1.0, 1.0]]\nvelocity = [[1.0, 0.0]]\n"));
        assert_eq!(d.key, "initial_velocity[0].velocity[0]");
    }

    #[test]
    fn directions_normals_and_polygons_are_normalised() {
        let text = GOOD
            .replace("direction = [1.0, 0.0]", "direction = [2.0, 0.0]")
            .replace(
                "shape = { kind = \"rectangle\", origin = [0.0, 0.0], size = [0.1, 0.1] }",
                "shape = { kind = \"polygon\", vertices = [[0.0, 0.0], [0.0, 0.1], [0.1, 0.1], [0.1, 0.0]] }",
            );
        let p = parse(&text, "t").map_err(|e| e.to_string()).unwrap();
        assert_eq!(p.geometry.notches[0].direction, [1.0, 0.0]);
        assert_eq!(
            p.geometry.shape,
            super::super::schema::Shape::Polygon {
                vertices: vec![[0.1, 0.0], [0.1, 0.1], [0.0, 0.1], [0.0, 0.0]]
            }
        );
    }

    #[test]
    fn boundary_not_an_array() {
        let text = GOOD.replace("[[boundary]]", "[boundary]");
        let d = one(&text);
        assert_eq!(d.key, "boundary");
        assert!(d.message.contains("[[boundary]]"));
    }

    #[test]
    fn malformed_toml_has_line_and_column() {
        let d = one("[particles]\nspacing = = 1\n");
        assert!(d.key.starts_with("line 2, column "), "{}", d.key);
        let e = parse("[particles]\nspacing = = 1\n", "f.toml").err();
        let text = e.map(|e| e.to_string()).unwrap_or_default();
        assert!(text.starts_with("f.toml: line 2, column"), "{text}");
    }

    #[test]
    fn all_structural_mistakes_reported() {
        let text = GOOD
            .replace("spacing = 1.0e-3", "spacing = \"x\"")
            .replace("density = 8000.0", "densty = 8000.0")
            .replace("end = 90.0e-6", "end = -1.0");
        let keys: Vec<String> = errors(&format!("{text}\n[foo]\n"))
            .into_iter()
            .map(|d| d.key)
            .collect();
        assert_eq!(
            keys,
            ["particles.spacing", "material.densty", "foo", "time.end"]
        );
    }

    #[test]
    fn quoted_keys_in_paths() {
        let d = one(&GOOD.replace("spacing = 1.0e-3", "spacing = 1.0e-3\n\"a b\" = 1"));
        assert_eq!(d.key, "particles.\"a b\"");
    }

    #[test]
    fn key_at_names_the_assigned_key() {
        let text = "a = 1\n[particles]\nseed = 9\n[[boundary]]\nkind = 1\n[[boundary]]\nsegment = [\n  [0.0, 1.0],\n]\nkind = 2\n";
        assert_eq!(key_at(text, 1).as_deref(), Some("a"));
        assert_eq!(key_at(text, 3).as_deref(), Some("particles.seed"));
        assert_eq!(key_at(text, 5).as_deref(), Some("boundary[0].kind"));
        // A line of a multi-line array is not a table header.
        assert_eq!(key_at(text, 10).as_deref(), Some("boundary[1].kind"));
        assert_eq!(key_at(text, 2), None);
        assert_eq!(key_at(text, 99), None);
    }

    #[test]
    fn line_column_counts_characters() {
        assert_eq!(line_column("ab\ncé d", 7), (2, 4));
        assert_eq!(line_column("", 5), (1, 1));
    }

    #[test]
    fn datetime_is_rejected() {
        let d = one(&GOOD.replace("end = 90.0e-6", "end = 1979-05-27"));
        assert_eq!(d.key, "time.end");
        assert_eq!(d.got.as_deref(), Some("a date-time"));
    }
}
