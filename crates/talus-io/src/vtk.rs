//! VTK XML writers with appended raw binary data: `.vtu` point clouds (balls) and `.vtp` polydata (walls, meshes, bonds).
//!
//! Files use `header_type="UInt64"` and little-endian data in one
//! `<AppendedData encoding="raw">` block: each array is a `u64` byte count followed
//! by its bytes, and each `DataArray`'s `offset` counts bytes from the `_` marker's
//! next byte. Point coordinates and `f64` fields are written as `Float64`,
//! connectivity and offsets as `Int64`. 2D points and vectors are padded with `z = 0`.

use crate::atomic::AtomicFile;
use crate::error::WriteError;
use crate::mesh::TriMesh;
use std::io::{self, Write};
use std::path::Path;

/// A point that VTK can store: 3D, or 2D padded with `z = 0`.
pub trait VtkPoint: Copy {
    /// The point as `[x, y, z]`.
    fn xyz(&self) -> [f64; 3];
}
impl VtkPoint for [f64; 3] {
    fn xyz(&self) -> [f64; 3] {
        *self
    }
}
impl VtkPoint for [f64; 2] {
    fn xyz(&self) -> [f64; 3] {
        [self[0], self[1], 0.0]
    }
}

/// The values of one data array, one tuple per point (or cell).
#[derive(Debug, Clone, Copy)]
pub enum FieldData<'a> {
    /// Scalars written as `Float64`.
    F64(&'a [f64]),
    /// 3-vectors written as `Float64` × 3.
    Vec3(&'a [[f64; 3]]),
    /// 2-vectors written as `Float64` × 3 with `z = 0` (so ParaView can draw glyphs).
    Vec2(&'a [[f64; 2]]),
    /// Scalars written as `Int32`.
    I32(&'a [i32]),
    /// Scalars written as `UInt32`.
    U32(&'a [u32]),
}

/// A named data array attached to points or cells.
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// The array name shown in ParaView (for example `"radius"`); must be unique within its section.
    pub name: &'a str,
    /// The values.
    pub data: FieldData<'a>,
}

impl<'a> Field<'a> {
    /// An `f64` scalar field.
    pub fn scalar(name: &'a str, v: &'a [f64]) -> Self {
        Field {
            name,
            data: FieldData::F64(v),
        }
    }
    /// An `f64` 3-vector field.
    pub fn vector(name: &'a str, v: &'a [[f64; 3]]) -> Self {
        Field {
            name,
            data: FieldData::Vec3(v),
        }
    }
    /// An `f64` 2-vector field (written with `z = 0`).
    pub fn vector2(name: &'a str, v: &'a [[f64; 2]]) -> Self {
        Field {
            name,
            data: FieldData::Vec2(v),
        }
    }
    /// An `i32` scalar field.
    pub fn i32(name: &'a str, v: &'a [i32]) -> Self {
        Field {
            name,
            data: FieldData::I32(v),
        }
    }
    /// A `u32` scalar field (ids, groups, counts).
    pub fn u32(name: &'a str, v: &'a [u32]) -> Self {
        Field {
            name,
            data: FieldData::U32(v),
        }
    }
    /// Number of tuples.
    pub fn len(&self) -> usize {
        match self.data {
            FieldData::F64(v) => v.len(),
            FieldData::Vec3(v) => v.len(),
            FieldData::Vec2(v) => v.len(),
            FieldData::I32(v) => v.len(),
            FieldData::U32(v) => v.len(),
        }
    }
    /// Whether the field has no tuples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Polygonal data for a `.vtp` file: points with line segments and/or triangles.
///
/// Cell data has one tuple per cell, **segments first, then triangles** (VTK's
/// cell order is vertices, lines, strips, polygons).
#[derive(Debug, Clone, Copy)]
pub struct PolyData<'a, P: VtkPoint> {
    /// Point coordinates.
    pub points: &'a [P],
    /// Line segments as pairs of point indices (walls in 2D, bonds, cracks).
    pub segments: &'a [[u32; 2]],
    /// Triangles as point-index triples (walls and terrain in 3D).
    pub triangles: &'a [[u32; 3]],
    /// Per-point fields.
    pub point_data: &'a [Field<'a>],
    /// Per-cell fields (segments first, then triangles).
    pub cell_data: &'a [Field<'a>],
}

impl<P: VtkPoint> Default for PolyData<'_, P> {
    fn default() -> Self {
        PolyData {
            points: &[],
            segments: &[],
            triangles: &[],
            point_data: &[],
            cell_data: &[],
        }
    }
}

/// Writes balls or any point cloud as a `.vtu` UnstructuredGrid of `VTK_VERTEX` cells, atomically.
///
/// Every field must have one tuple per point.
pub fn write_vtu_points<P: VtkPoint>(
    path: impl AsRef<Path>,
    points: &[P],
    point_data: &[Field<'_>],
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let n = points.len();
    check_fields(path, "point", point_data, n)?;
    let mut doc = Doc::default();
    doc.open(&format!(
        "<UnstructuredGrid>\n<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
    ));
    doc.fields("PointData", point_data);
    doc.points(points);
    doc.open("<Cells>");
    doc.array("Int64", "connectivity", 1, n, Body::Range(0, 1));
    doc.array("Int64", "offsets", 1, n, Body::Range(1, 1));
    doc.array("UInt8", "types", 1, n, Body::Byte(1)); // VTK_VERTEX
    doc.close("</Cells>\n</Piece>\n</UnstructuredGrid>");
    doc.write(path, "UnstructuredGrid")
}

/// Writes segments and/or triangles as a `.vtp` PolyData file, atomically.
pub fn write_vtp<P: VtkPoint>(
    path: impl AsRef<Path>,
    d: &PolyData<'_, P>,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let n = d.points.len();
    let (ns, nt) = (d.segments.len(), d.triangles.len());
    check_fields(path, "point", d.point_data, n)?;
    check_fields(path, "cell", d.cell_data, ns + nt)?;
    check_indices(path, "segment", d.segments.iter().map(|s| &s[..]), n)?;
    check_indices(path, "triangle", d.triangles.iter().map(|t| &t[..]), n)?;
    let mut doc = Doc::default();
    doc.open(&format!(
        "<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{ns}\" NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\">"
    ));
    doc.fields("PointData", d.point_data);
    doc.fields("CellData", d.cell_data);
    doc.points(d.points);
    if ns > 0 {
        doc.open("<Lines>");
        doc.array(
            "Int64",
            "connectivity",
            1,
            2 * ns,
            Body::Indices(d.segments.as_flattened()),
        );
        doc.array("Int64", "offsets", 1, ns, Body::Range(2, 2));
        doc.close("</Lines>");
    }
    if nt > 0 {
        doc.open("<Polys>");
        doc.array(
            "Int64",
            "connectivity",
            1,
            3 * nt,
            Body::Indices(d.triangles.as_flattened()),
        );
        doc.array("Int64", "offsets", 1, nt, Body::Range(3, 3));
        doc.close("</Polys>");
    }
    doc.close("</Piece>\n</PolyData>");
    doc.write(path, "PolyData")
}

/// Writes a triangle mesh as `.vtp` (no fields), atomically.
pub fn write_vtp_mesh(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), WriteError> {
    write_vtp(
        path,
        &PolyData {
            points: &mesh.vertices,
            triangles: &mesh.triangles,
            ..Default::default()
        },
    )
}

/// Writes line segments with per-segment fields (bonds, cracks, 2D walls) as `.vtp`, atomically.
pub fn write_vtp_segments<P: VtkPoint>(
    path: impl AsRef<Path>,
    points: &[P],
    segments: &[[u32; 2]],
    cell_data: &[Field<'_>],
) -> Result<(), WriteError> {
    write_vtp(
        path,
        &PolyData {
            points,
            segments,
            cell_data,
            ..Default::default()
        },
    )
}

fn check_fields(path: &Path, kind: &str, fields: &[Field<'_>], n: usize) -> Result<(), WriteError> {
    for (i, f) in fields.iter().enumerate() {
        if f.name.is_empty() {
            return Err(WriteError::invalid(
                path,
                format!("{kind} field {i} has an empty name"),
            ));
        }
        if fields[..i].iter().any(|g| g.name == f.name) {
            return Err(WriteError::invalid(
                path,
                format!("two {kind} fields named {:?}", f.name),
            ));
        }
        if f.len() != n {
            return Err(WriteError::invalid(
                path,
                format!(
                    "{kind} field {:?} has {} values for {n} {kind}s",
                    f.name,
                    f.len()
                ),
            ));
        }
    }
    Ok(())
}

fn check_indices<'a>(
    path: &Path,
    kind: &str,
    cells: impl Iterator<Item = &'a [u32]>,
    n: usize,
) -> Result<(), WriteError> {
    for (i, c) in cells.enumerate() {
        if c.iter().any(|&k| k as usize >= n) {
            return Err(WriteError::invalid(
                path,
                format!("{kind} {i} = {c:?} indexes past the {n} points"),
            ));
        }
    }
    Ok(())
}

/// Pushes the components of tuple `i` onto the vector.
type TupleFill<'a> = Box<dyn Fn(usize, &mut Vec<f64>) + 'a>;

/// What one appended array holds.
enum Body<'a> {
    /// `f64` values produced by a closure per tuple.
    F64(TupleFill<'a>),
    I32(&'a [i32]),
    U32(&'a [u32]),
    /// Indices widened to `i64`.
    Indices(&'a [u32]),
    /// `first, first + step, …` as `i64`.
    Range(i64, i64),
    /// One repeated byte.
    Byte(u8),
}

struct Array<'a> {
    tuples: usize,
    ncomp: usize,
    body: Body<'a>,
}

impl Array<'_> {
    fn nbytes(&self) -> u64 {
        let width = match self.body {
            Body::F64(_) | Body::Indices(_) | Body::Range(..) => 8,
            Body::I32(_) | Body::U32(_) => 4,
            Body::Byte(_) => 1,
        };
        (self.tuples * self.ncomp * width) as u64
    }

    fn write_to(&self, w: &mut impl Write) -> io::Result<()> {
        w.write_all(&self.nbytes().to_le_bytes())?;
        let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
        let mut flush = |buf: &mut Vec<u8>, force: bool| -> io::Result<()> {
            if force || buf.len() >= (1 << 16) - 64 {
                w.write_all(buf)?;
                buf.clear();
            }
            Ok(())
        };
        match &self.body {
            Body::F64(fill) => {
                let mut t = Vec::with_capacity(3);
                for i in 0..self.tuples {
                    t.clear();
                    fill(i, &mut t);
                    for x in &t {
                        buf.extend_from_slice(&x.to_le_bytes());
                    }
                    flush(&mut buf, false)?;
                }
            }
            Body::I32(v) => v.iter().try_for_each(|x| {
                buf.extend_from_slice(&x.to_le_bytes());
                flush(&mut buf, false)
            })?,
            Body::U32(v) => v.iter().try_for_each(|x| {
                buf.extend_from_slice(&x.to_le_bytes());
                flush(&mut buf, false)
            })?,
            Body::Indices(v) => v.iter().try_for_each(|&x| {
                buf.extend_from_slice(&(x as i64).to_le_bytes());
                flush(&mut buf, false)
            })?,
            Body::Range(first, step) => (0..self.tuples as i64).try_for_each(|i| {
                buf.extend_from_slice(&(first + i * step).to_le_bytes());
                flush(&mut buf, false)
            })?,
            Body::Byte(b) => (0..self.tuples).try_for_each(|_| {
                buf.push(*b);
                flush(&mut buf, false)
            })?,
        }
        flush(&mut buf, true)
    }
}

/// An XML skeleton plus the appended arrays it refers to.
///
/// The arrays are stored in the appended block in *reverse* order of their
/// `DataArray` tags. VTK finds each array by its offset, so the order does not
/// matter to it; but meshio's raw-appended reader rewrites offsets in place and
/// looks each raw offset up by value in tag order, which can pick the wrong
/// array when a rewritten offset equals a raw one still to come. With the
/// reversed layout the still-unprocessed tags always come first, so it finds
/// the right one.
#[derive(Default)]
struct Doc<'a> {
    xml: String,
    arrays: Vec<Array<'a>>,
    /// Byte positions in `xml` where each array's offset value goes.
    slots: Vec<usize>,
}

impl<'a> Doc<'a> {
    fn open(&mut self, tags: &str) {
        self.xml.push_str(tags);
        self.xml.push('\n');
    }
    fn close(&mut self, tags: &str) {
        self.open(tags);
    }

    fn array(&mut self, ty: &str, name: &str, ncomp: usize, tuples: usize, body: Body<'a>) {
        self.xml.push_str(&format!(
            "<DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{ncomp}\" format=\"appended\" offset=\"",
            xml_escape(name),
        ));
        self.slots.push(self.xml.len());
        self.xml.push_str("\"/>\n");
        self.arrays.push(Array {
            tuples,
            ncomp,
            body,
        });
    }

    fn points<P: VtkPoint>(&mut self, p: &'a [P]) {
        self.open("<Points>");
        let fill = Box::new(move |i: usize, t: &mut Vec<f64>| t.extend(p[i].xyz()));
        self.array("Float64", "Points", 3, p.len(), Body::F64(fill));
        self.close("</Points>");
    }

    fn fields(&mut self, section: &str, fields: &[Field<'a>]) {
        if fields.is_empty() {
            return;
        }
        self.open(&format!("<{section}>"));
        for f in fields {
            let n = f.len();
            match f.data {
                FieldData::F64(v) => {
                    let fill = Box::new(move |i: usize, t: &mut Vec<f64>| t.push(v[i]));
                    self.array("Float64", f.name, 1, n, Body::F64(fill))
                }
                FieldData::Vec3(v) => {
                    let fill = Box::new(move |i: usize, t: &mut Vec<f64>| t.extend(v[i]));
                    self.array("Float64", f.name, 3, n, Body::F64(fill))
                }
                FieldData::Vec2(v) => {
                    let fill = Box::new(move |i: usize, t: &mut Vec<f64>| t.extend(v[i].xyz()));
                    self.array("Float64", f.name, 3, n, Body::F64(fill))
                }
                FieldData::I32(v) => self.array("Int32", f.name, 1, n, Body::I32(v)),
                FieldData::U32(v) => self.array("UInt32", f.name, 1, n, Body::U32(v)),
            }
        }
        self.close(&format!("</{section}>"));
    }

    fn write(self, path: &Path, kind: &str) -> Result<(), WriteError> {
        let io = |e| WriteError::io(path, e);
        let mut offsets = vec![0u64; self.arrays.len()];
        let mut next = 0;
        for (k, a) in self.arrays.iter().enumerate().rev() {
            offsets[k] = next;
            next += 8 + a.nbytes();
        }
        let mut xml = String::with_capacity(self.xml.len() + 12 * offsets.len());
        let mut from = 0;
        for (slot, off) in self.slots.iter().zip(&offsets) {
            xml.push_str(&self.xml[from..*slot]);
            xml.push_str(&off.to_string());
            from = *slot;
        }
        xml.push_str(&self.xml[from..]);
        let mut f = AtomicFile::create(path)?;
        write!(
            f,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n{}<AppendedData encoding=\"raw\">\n_",
            xml
        )
        .map_err(io)?;
        for a in self.arrays.iter().rev() {
            a.write_to(&mut f).map_err(io)?;
        }
        f.write_all(b"\n</AppendedData>\n</VTKFile>\n")
            .map_err(io)?;
        f.commit()
    }
}

/// Escapes text for an XML attribute value.
pub(crate) fn xml_escape(s: &str) -> String {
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
    use crate::atomic::tests::temp_dir;

    #[test]
    fn escape() {
        assert_eq!(xml_escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
    }

    #[test]
    fn offsets_count_headers_and_bytes() {
        let d = temp_dir("vtk-off");
        let p = d.join("b.vtu");
        let pts = [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]];
        write_vtu_points(&p, &pts, &[Field::scalar("r", &[0.5, 0.25])]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        // Stored in reverse tag order: types 8 + 2, offsets 8 + 16, connectivity 8 + 16,
        // Points 8 + 48, r 8 + 16.
        let tag = |name: &str| {
            let t = &text[text.find(&format!("Name=\"{name}\"")).unwrap()..];
            let t = &t[t.find("offset=\"").unwrap() + 8..];
            t[..t.find('"').unwrap()].parse::<usize>().unwrap()
        };
        let offs = ["types", "offsets", "connectivity", "Points", "r"].map(tag);
        assert_eq!(offs, [0, 10, 34, 58, 114]);
        let start = text.find("\n_").unwrap() + 2;
        assert_eq!(&bytes[start..start + 10], &[2, 0, 0, 0, 0, 0, 0, 0, 1, 1]);
        let r = start + 114;
        assert_eq!(&bytes[r..r + 8], &16u64.to_le_bytes());
        assert_eq!(&bytes[r + 8..r + 16], &0.5f64.to_le_bytes());
        assert!(text.ends_with("\n</AppendedData>\n</VTKFile>\n"));
        assert_eq!(
            bytes.len() - start - "\n</AppendedData>\n</VTKFile>\n".len(),
            114 + 8 + 16
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn inconsistent_input_is_rejected() {
        let d = temp_dir("vtk-bad");
        let p = d.join("x.vtp");
        let pts = [[0.0, 0.0], [1.0, 0.0]];
        let e = write_vtu_points(&p, &pts, &[Field::scalar("r", &[1.0])]).unwrap_err();
        assert!(e.to_string().contains("1 values for 2 points"), "{e}");
        let e = write_vtp_segments(&p, &pts, &[[0, 2]], &[]).unwrap_err();
        assert!(e.to_string().contains("segment 0"), "{e}");
        let e = write_vtp_segments(
            &p,
            &pts,
            &[[0, 1]],
            &[Field::scalar("f", &[]), Field::scalar("f", &[])],
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("1 cells") || e.to_string().contains("named"),
            "{e}"
        );
        assert!(!p.exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
