//! CSV time series that is only called `.csv` once complete.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::atomic::sync_parent_dir;
use super::OutputError;

/// Digits after the decimal point in CSV numbers: `{:.16e}`, i.e. 17 significant digits, the
/// smallest fixed count that round-trips every f64 bit-exactly (Rust formatting and parsing are
/// both correctly rounded). `{:.12e}` would lose up to ~4 digits; `{:.17e}` only adds a digit.
pub const CSV_FLOAT_PRECISION: usize = 16;

/// A CSV time series: one header line, then rows of f64 with the same number of columns.
///
/// While open the data go to `<path>.partial` (e.g. `energy.csv.partial`), buffered and flushed
/// every `flush_every` rows (default 1: a crash loses at most the row being written).
/// [`CsvSeries::finish`] fsyncs it and renames it to `path`, so a file named `.csv` is always
/// complete. If the run dies (or the series is dropped without `finish`), the `.partial` stays
/// behind with every flushed row. Numbers are written with [`CSV_FLOAT_PRECISION`], comma
/// separated, `\n` line ends, independent of locale. Non-finite values are refused.
#[derive(Debug)]
pub struct CsvSeries {
    path: PathBuf,
    partial: PathBuf,
    writer: BufWriter<File>,
    columns: usize,
    rows: usize,
    flush_every: usize,
    line: String,
}

impl CsvSeries {
    /// Creates `<path>.partial` (truncating any old one), writes the header and flushes it.
    /// Column names must be non-empty and contain no comma, quote or line break.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, OutputError> {
        Self::create_with_flush_every(path, header, 1)
    }

    /// As [`CsvSeries::create`], but flushes only every `flush_every` rows (0 is taken as 1).
    pub fn create_with_flush_every(
        path: &Path,
        header: &[&str],
        flush_every: usize,
    ) -> Result<Self, OutputError> {
        let name = path.file_name().ok_or_else(|| OutputError::InvalidPath {
            path: path.to_path_buf(),
        })?;
        if header.is_empty() {
            return Err(OutputError::BadName {
                path: path.to_path_buf(),
                name: String::new(),
                reason: "CSV header has no columns",
            });
        }
        for h in header {
            if h.is_empty() || h.chars().any(|c| matches!(c, ',' | '"' | '\n' | '\r')) {
                return Err(OutputError::BadName {
                    path: path.to_path_buf(),
                    name: h.to_string(),
                    reason: "CSV column names must be non-empty, without comma, quote or newline",
                });
            }
        }
        let mut partial_name = name.to_os_string();
        partial_name.push(".partial");
        let partial = path.with_file_name(partial_name);
        let file =
            File::create(&partial).map_err(|e| OutputError::io(path, "create .partial file", e))?;
        let mut s = CsvSeries {
            path: path.to_path_buf(),
            partial,
            writer: BufWriter::new(file),
            columns: header.len(),
            rows: 0,
            flush_every: flush_every.max(1),
            line: header.join(","),
        };
        s.line.push('\n');
        s.write_line()?;
        s.flush()?;
        Ok(s)
    }

    /// Reopens the `.partial` of an interrupted series to continue it after a
    /// restart: truncated to `byte_len` (the flushed length recorded by the
    /// checkpoint, so rows written after it are dropped), then appended to.
    pub fn resume(
        path: &Path,
        columns: usize,
        rows: usize,
        byte_len: u64,
    ) -> Result<Self, OutputError> {
        let name = path.file_name().ok_or_else(|| OutputError::InvalidPath {
            path: path.to_path_buf(),
        })?;
        let mut partial_name = name.to_os_string();
        partial_name.push(".partial");
        let partial = path.with_file_name(partial_name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&partial)
            .map_err(|e| OutputError::io(path, "reopen .partial file", e))?;
        file.set_len(byte_len)
            .map_err(|e| OutputError::io(path, "truncate .partial file", e))?;
        let mut file = file;
        use std::io::Seek as _;
        file.seek(std::io::SeekFrom::End(0))
            .map_err(|e| OutputError::io(path, "seek .partial file", e))?;
        Ok(CsvSeries {
            path: path.to_path_buf(),
            partial,
            writer: BufWriter::new(file),
            columns,
            rows,
            flush_every: 1,
            line: String::new(),
        })
    }

    /// Flushes and returns the length of the `.partial` file (for a checkpoint).
    pub fn flushed_len(&mut self) -> Result<u64, OutputError> {
        self.flush()?;
        self.writer
            .get_ref()
            .metadata()
            .map(|m| m.len())
            .map_err(|e| OutputError::io(&self.path, "stat .partial file", e))
    }

    /// Appends one row; `values.len()` must equal the number of header columns and all values
    /// must be finite (otherwise nothing is written).
    pub fn row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        use std::fmt::Write as _;
        if values.len() != self.columns {
            return Err(OutputError::LengthMismatch {
                path: self.path.clone(),
                what: format!("csv row {}", self.rows),
                expected: self.columns,
                actual: values.len(),
            });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OutputError::NonFinite {
                path: self.path.clone(),
                field: format!("csv row {}", self.rows),
                index,
                value,
            });
        }
        self.line.clear();
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            let _ = write!(self.line, "{v:.prec$e}", prec = CSV_FLOAT_PRECISION);
        }
        self.line.push('\n');
        self.write_line()?;
        self.rows += 1;
        if self.rows.is_multiple_of(self.flush_every) {
            self.flush()?;
        }
        Ok(())
    }

    /// Number of data rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The final path (`name.csv`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path written while the series is open (`name.csv.partial`).
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Flushes buffered rows to the `.partial` file (no fsync).
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.writer
            .flush()
            .map_err(|e| OutputError::io(&self.path, "flush .partial file", e))
    }

    /// Flushes, fsyncs and renames `name.csv.partial` to `name.csv` (replacing an old one);
    /// returns the final path. On error the `.partial` file stays as it is.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.flush()?;
        self.writer
            .get_ref()
            .sync_all()
            .map_err(|e| OutputError::io(&self.path, "fsync .partial file", e))?;
        fs::rename(&self.partial, &self.path)
            .map_err(|e| OutputError::io(&self.path, "rename .partial file", e))?;
        sync_parent_dir(&self.path);
        Ok(self.path.clone())
    }

    fn write_line(&mut self) -> Result<(), OutputError> {
        self.writer
            .write_all(self.line.as_bytes())
            .map_err(|e| OutputError::io(&self.path, "write .partial file", e))
    }
}
