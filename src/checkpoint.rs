//! Checkpoints: the complete state of an explicit run, so that a restarted
//! run continues bit for bit.
//!
//! File layout (little-endian):
//! ```text
//! "CPMCKPT\0"          8 bytes magic
//! version              u32 (FORMAT_VERSION)
//! problem hash         u64 (FNV-1a of the problem's canonical JSON, with the
//!                           `--set` overrides applied: a checkpoint only
//!                           restarts the problem that wrote it)
//! payload length       u64
//! payload              the serialised state (postcard: the serde data model
//!                      in a compact, stable binary form; f64 as their bits)
//! checksum             u32 (CRC-32 of the payload, crc32fast)
//! ```
//! The payload is one serde value (the driver's `Checkpoint`: the solver's
//! [`crate::time::State`], what crack growth changed in the model
//! ([`crate::time::ModelState`]), the heat stage's state and the driver's
//! output state). Nothing is recomputed on restart, so the continuation is
//! identical. Files are written to a temporary name and renamed; the last
//! two are kept.

use std::path::{Path, PathBuf};

/// Version of the checkpoint format: 2 added the plastic work and the
/// adiabatic temperatures, 3 the adaptive step's smallest stretch, 4 the
/// hashes of the histories written so far, 5 the serde-serialised state
/// (postcard, CRC-32) with grown cracks and the impactor (older
/// checkpoints are refused with their version), 6 the elastic
/// impactor's chain.
pub const FORMAT_VERSION: u32 = 6;
const MAGIC: &[u8; 8] = b"CPMCKPT\0";

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// I/O failure.
    #[error("{}: {error}", .path.display())]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        error: std::io::Error,
    },
    /// Not a cpm checkpoint, a different version, truncated or corrupted.
    #[error("{}: not a usable checkpoint: {reason}", .path.display())]
    Invalid {
        /// File.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Writing a checkpoint failed (disk full, permissions): an output
    /// failure.
    #[error("{}: writing the checkpoint failed: {reason}", .path.display())]
    Write {
        /// File or folder.
        path: PathBuf,
        /// Cause.
        reason: String,
    },
    /// No checkpoint in the folder.
    #[error("{}: no checkpoint to restart from (checkpoints/ckpt_*.bin)", .dir.display())]
    None {
        /// Folder searched.
        dir: PathBuf,
    },
}

/// FNV-1a 64-bit hash.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Serialises a checkpoint payload.
pub fn encode<T: serde::Serialize>(value: &T, path: &Path) -> Result<Vec<u8>, CheckpointError> {
    postcard::to_stdvec(value).map_err(|e| CheckpointError::Write {
        path: path.to_path_buf(),
        reason: format!("the state could not be serialised: {e}"),
    })
}

/// Reads a verified payload back.
pub fn decode<T: serde::de::DeserializeOwned>(
    payload: &[u8],
    path: &Path,
) -> Result<T, CheckpointError> {
    postcard::from_bytes(payload).map_err(|e| CheckpointError::Invalid {
        path: path.to_path_buf(),
        reason: format!(
            "the state does not decode ({e}): a different cpm wrote it, or it is damaged"
        ),
    })
}

/// The hash identifying a problem (canonical JSON of the parsed problem).
pub fn problem_hash(p: &crate::problem::schema::Problem) -> u64 {
    fnv1a(serde_json::to_string(p).unwrap_or_default().as_bytes())
}

/// The folder of a run's checkpoints.
pub fn dir(out: &Path) -> PathBuf {
    out.join("checkpoints")
}

/// The file name of the explicit phase's checkpoint at `step`.
pub fn explicit_name(step: usize) -> String {
    format!("ckpt_{step:09}.bin")
}

/// The file name of the quasi-static phase's checkpoint after load step
/// `step`: it sorts before every explicit one (which start at step 1).
pub fn quasi_static_name(step: usize) -> String {
    format!("ckpt_000000000-qs{step:04}.bin")
}

/// Writes checkpoint `name` (atomically) and deletes all but the newest two.
pub fn write(
    out: &Path,
    name: &str,
    problem: u64,
    payload: &[u8],
) -> Result<PathBuf, CheckpointError> {
    let d = dir(out);
    std::fs::create_dir_all(&d).map_err(|error| CheckpointError::Write {
        path: d.clone(),
        reason: error.to_string(),
    })?;
    let mut bytes = Vec::with_capacity(payload.len() + 32);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&problem.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(payload);
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    let path = d.join(name);
    crate::output::atomic_write(&path, &bytes).map_err(|e| CheckpointError::Write {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    let list = list(out);
    if list.len() > 2 {
        for old in &list[..list.len() - 2] {
            let _ = std::fs::remove_file(old);
        }
    }
    Ok(path)
}

/// The checkpoints of a run, oldest first.
pub fn list(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir(out))
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("ckpt_") && n.ends_with(".bin"))
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Reads and verifies a checkpoint file: magic, version, problem, length,
/// checksum. Returns the payload.
pub fn read(path: &Path, problem: u64) -> Result<Vec<u8>, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|error| CheckpointError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let bad = |reason: &str| CheckpointError::Invalid {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    if bytes.len() < 32 || &bytes[..8] != MAGIC {
        return Err(bad("not a cpm checkpoint (no CPMCKPT header)"));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or([0; 4]));
    if version != FORMAT_VERSION {
        return Err(bad(&format!(
            "format version {version}, this cpm reads {FORMAT_VERSION}"
        )));
    }
    let hash = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or([0; 8]));
    if hash != problem {
        return Err(bad(
            "written by a different problem file (the problem changed since)",
        ));
    }
    let len = u64::from_le_bytes(bytes[20..28].try_into().unwrap_or([0; 8])) as usize;
    if bytes.len() as u64 != 28 + len as u64 + 4 {
        return Err(bad(&format!(
            "truncated or padded: {} bytes, the header announces {}",
            bytes.len(),
            28 + len as u64 + 4
        )));
    }
    let payload = &bytes[28..28 + len];
    let sum = u32::from_le_bytes(bytes[28 + len..].try_into().unwrap_or([0; 4]));
    if crc32fast::hash(payload) != sum {
        return Err(bad("checksum mismatch: the file is corrupted"));
    }
    Ok(payload.to_vec())
}
