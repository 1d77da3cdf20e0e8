//! ParaView collection files (`.pvd`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{atomic_write, OutputError};

/// Formats `t` like C's `printf("%.9e")`, e.g. `1.000000000e-03`, `-2.500000000e+01`
/// (Rust's `{:.9e}` would give `1.000000000e-3`). `t` must be finite.
pub fn format_timestep(t: f64) -> String {
    let s = format!("{t:.9e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let (sign, digits) = match exp.strip_prefix('-') {
                Some(d) => ('-', d),
                None => ('+', exp),
            };
            format!("{mantissa}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

/// A ParaView collection (`.pvd`) listing each step with its time.
///
/// Steps are `dir/basename_000000.vtu`, `dir/basename_000001.vtu`, ... (see
/// [`PvdSeries::next_path`]); the index is `dir/basename.pvd`. The `.pvd` is rewritten
/// atomically after each [`PvdSeries::push`], so the file on disk is always valid XML and lists
/// only `.vtu` files that were complete when pushed. File names in the `.pvd` are relative to
/// `dir`, so the output directory can be moved as a whole.
#[derive(Clone, Debug)]
pub struct PvdSeries {
    dir: PathBuf,
    basename: String,
    entries: Vec<(f64, String)>,
    next_index: usize,
}

impl PvdSeries {
    /// A new, empty series. Nothing is written until the first [`PvdSeries::push`].
    pub fn new(dir: &Path, basename: &str) -> Self {
        Self::from_entries(dir, basename, Vec::new())
    }

    /// A series continuing from `entries` (time, file name relative to `dir`), e.g. on restart.
    /// The next step index is `entries.len()`, so after dropping the entries later than the
    /// restart time, the later `.vtu` files are overwritten in order. Entries are taken as given
    /// (not checked); the `.pvd` is rewritten at the next push.
    pub fn from_entries(dir: &Path, basename: &str, entries: Vec<(f64, String)>) -> Self {
        let next_index = entries.len();
        PvdSeries {
            dir: dir.to_path_buf(),
            basename: basename.to_string(),
            entries,
            next_index,
        }
    }

    /// Path of the collection file, `dir/basename.pvd`.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.basename))
    }

    /// Path for the next step's `.vtu`: `dir/basename_NNNNNN.vtu` with a zero-padded step
    /// counter (wider than 6 digits past 999999 steps; names stay unique).
    pub fn next_path(&self) -> PathBuf {
        self.dir
            .join(format!("{}_{:06}.vtu", self.basename, self.next_index))
    }

    /// Lists `vtu_path` (already written, e.g. by [`super::write_vtu`] to
    /// [`PvdSeries::next_path`]) at `time` and rewrites the `.pvd` atomically.
    ///
    /// Refused (nothing changes): non-finite `time`, `time` not strictly greater than the last
    /// listed time (also after rounding both to the 10 significant digits written), a `vtu_path` that is not an existing file, or one that is not inside `dir`.
    /// If rewriting the `.pvd` fails, the entry is not kept either.
    pub fn push(&mut self, time: f64, vtu_path: &Path) -> Result<(), OutputError> {
        let pvd = self.pvd_path();
        if !time.is_finite() {
            return Err(OutputError::NonFinite {
                path: pvd,
                field: "time".to_string(),
                index: self.entries.len(),
                value: time,
            });
        }
        if let Some(&(previous, _)) = self.entries.last() {
            // Compare also as written (10 significant digits), so ParaView never sees two
            // steps with the same or decreasing time.
            let as_written = |t: f64| format_timestep(t).parse::<f64>().unwrap_or(t);
            if time <= previous || as_written(time) <= as_written(previous) {
                return Err(OutputError::TimeNotIncreasing {
                    path: pvd,
                    time,
                    previous,
                });
            }
        }
        let bad = |reason| OutputError::BadSeriesMember {
            path: self.pvd_path(),
            member: vtu_path.to_path_buf(),
            reason,
        };
        if !vtu_path.is_file() {
            return Err(bad("file does not exist"));
        }
        let rel = relative_name(&self.dir, vtu_path)
            .ok_or_else(|| bad("file is not inside the series directory"))?;
        self.entries.push((time, rel));
        if let Err(e) = atomic_write(&pvd, self.to_xml().as_bytes()) {
            self.entries.pop();
            return Err(e);
        }
        self.next_index += 1;
        Ok(())
    }

    /// The listed steps: (time, file name relative to the series directory).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Drops all entries with time greater than `time` (for a restart from an earlier state) and
    /// resets the step counter to the number of remaining entries. The `.pvd` on disk is
    /// rewritten at the next push; the dropped `.vtu` files are not deleted.
    pub fn truncate_after(&mut self, time: f64) {
        self.entries.retain(|&(t, _)| t <= time);
        self.next_index = self.entries.len();
    }

    /// Rewrites the `.pvd` for the current entries (atomically), e.g. after
    /// [`PvdSeries::truncate_after`].
    pub fn rewrite(&self) -> Result<(), OutputError> {
        atomic_write(&self.pvd_path(), self.to_xml().as_bytes())
    }

    /// The `.pvd` document for the current entries.
    pub fn to_xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  \
             <Collection>\n",
        );
        for (t, file) in &self.entries {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                format_timestep(*t),
                xml_escape(file)
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}

/// `file` relative to `dir` as a `/`-separated string, if it lies inside `dir` (compared
/// lexically, after making both absolute against the current directory).
fn relative_name(dir: &Path, file: &Path) -> Option<String> {
    let abs = |p: &Path| {
        if p.is_absolute() {
            Some(p.to_path_buf())
        } else {
            std::env::current_dir().ok().map(|c| c.join(p))
        }
    };
    let (dir, file) = (abs(dir)?, abs(file)?);
    let norm = |p: &Path| -> PathBuf {
        p.components()
            .filter(|c| !matches!(c, std::path::Component::CurDir))
            .collect()
    };
    let rel = norm(&file).strip_prefix(norm(&dir)).ok()?.to_path_buf();
    let parts: Vec<String> = rel
        .components()
        .map(|c| match c {
            std::path::Component::Normal(s) => s.to_str().map(str::to_string),
            _ => None,
        })
        .collect::<Option<_>>()?;
    if parts.is_empty() {
        None
    } else {
        Some(parts.join("/"))
    }
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_style_exponent() {
        assert_eq!(format_timestep(1e-3), "1.000000000e-03");
        assert_eq!(format_timestep(0.0), "0.000000000e+00");
        assert_eq!(format_timestep(-25.0), "-2.500000000e+01");
        assert_eq!(format_timestep(1.5e-300), "1.500000000e-300");
    }

    #[test]
    fn relative_names() {
        let d = Path::new("/a/b");
        assert_eq!(
            relative_name(d, Path::new("/a/b/x.vtu")).as_deref(),
            Some("x.vtu")
        );
        assert_eq!(
            relative_name(d, Path::new("/a/b/./s/x.vtu")).as_deref(),
            Some("s/x.vtu")
        );
        assert_eq!(relative_name(d, Path::new("/a/c/x.vtu")), None);
        assert_eq!(relative_name(d, Path::new("/a/b/../c/x.vtu")), None);
    }
}
