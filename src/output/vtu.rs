//! One time step as a VTK XML unstructured grid (`.vtu`), written through vtkio 0.7.

use std::collections::HashSet;
use std::path::Path;

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};
use vtkio::xml::Compressor;

use super::{atomic_write, OutputError};

/// Compression of the binary data arrays in a `.vtu` file.
///
/// All three are read back exactly by VTK 9. LZ4 is the default: it writes as fast as no
/// compression and saves ~13 % on solver data; zlib saves ~20 % but takes ~3.7x as long
/// (200k points, 17 components: 0.37 s vs 1.36 s; see `NOTES.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Compression {
    /// Raw (base64 encoded) binary data.
    None,
    /// LZ4 block compression (`vtkLZ4DataCompressor`).
    #[default]
    Lz4,
    /// zlib compression (`vtkZLibDataCompressor`) at level [`Compression::ZLIB_LEVEL`].
    Zlib,
}

impl Compression {
    /// zlib level used by [`Compression::Zlib`] (1 = fastest ... 9 = smallest). Level 6 gave the
    /// same size on solver data (full-entropy mantissas) at 1.6x the time, hence 1.
    pub const ZLIB_LEVEL: u32 = 1;

    /// The vtkio compressor and level for this setting. vtkio treats level 0 as "no
    /// compression" and ignores the level for LZ4, which must still be non-zero.
    fn vtkio(self) -> (Compressor, u32) {
        match self {
            Compression::None => (Compressor::None, 0),
            Compression::Lz4 => (Compressor::LZ4, 1),
            Compression::Zlib => (Compressor::ZLib, Self::ZLIB_LEVEL),
        }
    }
}

/// A named data array: `data.len() == n * components`, where `n` is the number of points (point
/// data) or segments (cell data). `components` is 1 (scalar), 3 (vector) or 9 (tensor, row-major
/// 3x3), stored interleaved: `data[i * components + c]`.
#[derive(Clone, Copy, Debug)]
pub struct Field<'a> {
    /// Array name as shown in ParaView. Must be non-empty, unique within its section, and free
    /// of control characters and of `< > & " '`.
    pub name: &'a str,
    /// Number of components per point/cell: 1, 3 or 9.
    pub components: usize,
    /// The values, `n * components` of them, all finite.
    pub data: &'a [f64],
}

/// Optional line cells (crack segments): extra points appended after the particles, and
/// `VTK_LINE` cells connecting pairs of them.
#[derive(Clone, Copy, Debug)]
pub struct Lines<'a> {
    /// End points of the segments (z = 0); written after the particles, so point `k` here is
    /// point `n_particles + k` in the file. Point data of these points is written as zero.
    pub points: &'a [[f64; 2]],
    /// Each segment as two indices into `points` (not into the particle list).
    pub segments: &'a [[usize; 2]],
    /// Cell data of the segments, `segments.len() * components` values each. The particle
    /// (vertex) cells get zeros in these arrays.
    pub cell_fields: &'a [Field<'a>],
}

/// Writes one time step to `path` (atomically, see [`atomic_write`]).
///
/// The grid has `points.len()` particles, each a `VTK_VERTEX` cell, with point data `fields`
/// (each `points.len() * components` long). With `lines`, its points are appended and each
/// segment becomes a `VTK_LINE` cell after the vertex cells; the fields' values at line points
/// are zero, and `lines.cell_fields` become cell data (zero on the vertex cells). Coordinates are
/// 3D with z = 0. All arrays are binary Float64 (cell connectivity/offsets UInt64, types UInt8),
/// little endian, UInt64 headers, compressed per `compression`.
///
/// Inputs are validated before anything touches the disk: consistent lengths, components in
/// {1, 3, 9}, valid unique names, segment indices in range, and all values (coordinates
/// included) finite. On error nothing is written and no temporary file is left.
pub fn write_vtu(
    path: &Path,
    points: &[[f64; 2]],
    fields: &[Field],
    lines: Option<&Lines>,
    compression: Compression,
) -> Result<(), OutputError> {
    validate(path, points, fields, lines)?;
    encode(path, build_model(points, fields, lines), compression)
}

/// Writes a dataset of line cells only (crack segments) to `path`
/// (atomically): the points are `lines.points` (z = 0), each segment a
/// `VTK_LINE` cell with `lines.cell_fields` as cell data, and
/// `point_fields` (each `lines.points.len() * components` long) as point
/// data. No segments give a valid empty grid (a step before the first
/// crack). Validated like [`write_vtu`] before anything touches the disk.
pub fn write_lines_vtu(
    path: &Path,
    lines: &Lines,
    point_fields: &[Field],
    compression: Compression,
) -> Result<(), OutputError> {
    validate(path, &[], &[], Some(lines))?;
    check_fields(path, "point field", point_fields, lines.points.len())?;
    let vtk = build_model(&[], point_fields, Some(lines));
    encode_with(path, vtk, compression, |bytes| {
        // vtkio leaves the piece's counts out when they are zero, which
        // VTK's reader refuses; an empty dataset states them.
        if lines.points.is_empty() {
            let text = String::from_utf8_lossy(bytes).replacen(
                "<Piece>",
                "<Piece NumberOfPoints=\"0\" NumberOfCells=\"0\">",
                1,
            );
            *bytes = text.into_bytes();
        }
    })
}

fn encode(path: &Path, vtk: Vtk, compression: Compression) -> Result<(), OutputError> {
    encode_with(path, vtk, compression, |_| {})
}

fn encode_with(
    path: &Path,
    vtk: Vtk,
    compression: Compression,
    patch: impl FnOnce(&mut Vec<u8>),
) -> Result<(), OutputError> {
    let (compressor, level) = compression.vtkio();
    let file = vtk
        .try_into_xml_format(compressor, level)
        .map_err(|e| OutputError::Vtk {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut bytes = Vec::new();
    file.write(&mut bytes).map_err(|e| OutputError::Vtk {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    patch(&mut bytes);
    bytes.push(b'\n');
    atomic_write(path, &bytes)
}

fn validate(
    path: &Path,
    points: &[[f64; 2]],
    fields: &[Field],
    lines: Option<&Lines>,
) -> Result<(), OutputError> {
    check_points(path, "points", points)?;
    check_fields(path, "point field", fields, points.len())?;
    if let Some(l) = lines {
        check_points(path, "line points", l.points)?;
        let n = l.points.len();
        for (s, seg) in l.segments.iter().enumerate() {
            if let Some(&bad) = seg.iter().find(|&&i| i >= n) {
                return Err(OutputError::BadSegment {
                    path: path.to_path_buf(),
                    segment: s,
                    point: bad,
                    n_points: n,
                });
            }
        }
        check_fields(path, "cell field", l.cell_fields, l.segments.len())?;
    }
    Ok(())
}

fn check_points(path: &Path, what: &str, pts: &[[f64; 2]]) -> Result<(), OutputError> {
    if let Some((index, value)) = pts
        .iter()
        .flatten()
        .copied()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
    {
        return Err(OutputError::NonFinite {
            path: path.to_path_buf(),
            field: what.to_string(),
            index,
            value,
        });
    }
    Ok(())
}

fn check_fields(path: &Path, kind: &str, fields: &[Field], n: usize) -> Result<(), OutputError> {
    let mut seen = HashSet::new();
    for f in fields {
        check_name(path, f.name)?;
        if !seen.insert(f.name) {
            return Err(OutputError::BadName {
                path: path.to_path_buf(),
                name: f.name.to_string(),
                reason: "duplicate field name",
            });
        }
        if !matches!(f.components, 1 | 3 | 9) {
            return Err(OutputError::BadComponents {
                path: path.to_path_buf(),
                field: f.name.to_string(),
                components: f.components,
            });
        }
        let expected = n * f.components;
        if f.data.len() != expected {
            return Err(OutputError::LengthMismatch {
                path: path.to_path_buf(),
                what: format!("{kind} \"{}\"", f.name),
                expected,
                actual: f.data.len(),
            });
        }
        if let Some((index, &value)) = f.data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(OutputError::NonFinite {
                path: path.to_path_buf(),
                field: f.name.to_string(),
                index,
                value,
            });
        }
    }
    Ok(())
}

fn check_name(path: &Path, name: &str) -> Result<(), OutputError> {
    let reason = if name.is_empty() {
        Some("empty name")
    } else if name
        .chars()
        .any(|c| c.is_control() || matches!(c, '<' | '>' | '&' | '"' | '\''))
    {
        Some("contains a control character or one of < > & \" '")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(OutputError::BadName {
            path: path.to_path_buf(),
            name: name.to_string(),
            reason,
        }),
        None => Ok(()),
    }
}

/// Builds the vtkio model. Inputs are already validated.
fn build_model(points: &[[f64; 2]], fields: &[Field], lines: Option<&Lines>) -> Vtk {
    let n = points.len();
    let (line_pts, segments, cell_fields): (&[[f64; 2]], &[[usize; 2]], &[Field]) = match lines {
        Some(l) => (l.points, l.segments, l.cell_fields),
        None => (&[], &[], &[]),
    };
    let n_line = line_pts.len();
    let n_seg = segments.len();

    let mut coords = Vec::with_capacity(3 * (n + n_line));
    for p in points.iter().chain(line_pts) {
        coords.extend_from_slice(&[p[0], p[1], 0.0]);
    }

    let mut connectivity = Vec::with_capacity(n + 2 * n_seg);
    let mut offsets = Vec::with_capacity(n + n_seg);
    connectivity.extend((0..n).map(|i| i as u64));
    offsets.extend((1..=n).map(|i| i as u64));
    for seg in segments {
        connectivity.push((n + seg[0]) as u64);
        connectivity.push((n + seg[1]) as u64);
        offsets.push(connectivity.len() as u64);
    }
    let mut types = vec![CellType::Vertex; n];
    types.resize(n + n_seg, CellType::Line);

    // Point data over the particles, zero at the line points; with no
    // particles (a lines-only dataset) the fields are the line points' own.
    let zero_tuples = if n == 0 { 0 } else { n_line };
    let point = fields
        .iter()
        .map(|f| attribute(f, &[], f.data, zero_tuples))
        .collect();
    // Cell data exists only when there are line cells; the vertex cells come first (zeros).
    let cell = cell_fields
        .iter()
        .map(|f| attribute(f, &vec![0.0; n * f.components], f.data, 0))
        .collect();

    Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: coords.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types,
            },
            data: Attributes { point, cell },
        }),
    }
}

/// `prefix ++ data ++ zeros(n_zero_tuples * components)` as a vtkio attribute.
fn attribute(f: &Field, prefix: &[f64], data: &[f64], n_zero_tuples: usize) -> Attribute {
    let mut v = Vec::with_capacity(prefix.len() + data.len() + n_zero_tuples * f.components);
    v.extend_from_slice(prefix);
    v.extend_from_slice(data);
    v.resize(v.len() + n_zero_tuples * f.components, 0.0);
    let elem = match f.components {
        1 => ElementType::Scalars {
            num_comp: 1,
            lookup_table: None,
        },
        3 => ElementType::Vectors,
        9 => ElementType::Tensors,
        c => ElementType::Generic(c as u32),
    };
    Attribute::DataArray(DataArray {
        name: f.name.to_string(),
        elem,
        data: v.into(),
    })
}
