//! STL meshes: ASCII and binary reader with autodetection and vertex welding, and writers for both.
//!
//! Detection: a file whose size is exactly `84 + 50·n` bytes, where `n` is the
//! facet count stored at byte 80, is binary (even if its header starts with
//! `solid`, as some exporters write); otherwise a file starting with `solid` is
//! parsed as ASCII (unless that fails and the file holds NUL bytes: then it is
//! a damaged binary file and the binary error is reported); anything else is
//! treated as binary and fails with the size the header implies.

use crate::atomic::AtomicFile;
use crate::error::{read_bytes, Location, ReadError, WriteError};
use crate::mesh::{MeshBuilder, TriMesh};
use crate::text::fmt_f64;
use std::io::Write;
use std::path::Path;

/// Reads an ASCII or binary STL file into a welded [`TriMesh`].
pub fn read_stl(path: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let path = path.as_ref();
    parse_stl(&read_bytes(path)?, path)
}

/// Parses STL content (ASCII or binary, detected); `name` is used in errors.
pub fn parse_stl(bytes: &[u8], name: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let name = name.as_ref();
    if binary_size_matches(bytes) {
        return parse_stl_binary(bytes, name);
    }
    let head = &bytes[..bytes.len().min(512)];
    let start = head
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(head.len());
    if head[start..].len() >= 5 && head[start..start + 5].eq_ignore_ascii_case(b"solid") {
        let ascii = parse_stl_ascii(&String::from_utf8_lossy(bytes), name);
        // A damaged binary file whose header happens to start with `solid`: report
        // the binary problem rather than an ASCII syntax error.
        if ascii.is_err() && bytes.len() >= 84 && bytes[84..].contains(&0) {
            return parse_stl_binary(bytes, name);
        }
        return ascii;
    }
    parse_stl_binary(bytes, name)
}

fn binary_size_matches(bytes: &[u8]) -> bool {
    bytes.len() >= 84 && {
        let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as u64;
        bytes.len() as u64 == 84 + 50 * n
    }
}

/// Parses binary STL (80-byte header, `u32` facet count, 50 bytes per facet).
pub fn parse_stl_binary(bytes: &[u8], name: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let name = name.as_ref();
    if bytes.len() < 84 {
        return Err(ReadError::syntax(
            name,
            Location::Byte(bytes.len() as u64),
            "a binary STL header of 84 bytes (or an ASCII STL starting with `solid`)",
            format!("{} bytes", bytes.len()),
        ));
    }
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as u64;
    let expected = 84 + 50 * n;
    if bytes.len() as u64 != expected {
        return Err(ReadError::syntax(
            name,
            Location::Byte(80),
            format!(
                "a file of 84 + 50·{n} = {expected} bytes for the {n} facets the header counts"
            ),
            format!("{} bytes", bytes.len()),
        ));
    }
    let mut b = MeshBuilder::new();
    for f in 0..n as usize {
        let base = 84 + 50 * f;
        let mut corners = [[0.0f64; 3]; 3];
        for (k, corner) in corners.iter_mut().enumerate() {
            for (c, x) in corner.iter_mut().enumerate() {
                // Skip the 12-byte facet normal: it is recomputed from the corners.
                let off = base + 12 + 12 * k + 4 * c;
                let v = f32::from_le_bytes(bytes[off..off + 4].try_into().unwrap());
                if !v.is_finite() {
                    return Err(ReadError::syntax(
                        name,
                        Location::Byte(off as u64),
                        format!("a finite coordinate (facet {f})"),
                        format!("{v}"),
                    ));
                }
                *x = v as f64;
            }
        }
        b.triangle(corners);
    }
    Ok(b.finish())
}

/// Parses ASCII STL (`solid … facet normal … outer loop vertex ×3 endloop endfacet … endsolid`).
///
/// Keywords are case-insensitive; several `solid` blocks are merged into one mesh.
pub fn parse_stl_ascii(text: &str, name: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let name = name.as_ref();
    let mut toks = Tokens::new(text, name);
    let mut b = MeshBuilder::new();
    let mut solids = 0;
    while let Some((line, tok)) = toks.next() {
        if !tok.eq_ignore_ascii_case("solid") {
            let what = if solids == 0 {
                "`solid`"
            } else {
                "`solid` or end of file"
            };
            return Err(ReadError::syntax(name, Location::Line(line), what, tok));
        }
        solids += 1;
        // The rest of the `solid` line is the solid's name.
        toks.skip_line(line);
        loop {
            let (line, tok) = toks.expect_any("`facet` or `endsolid`")?;
            if tok.eq_ignore_ascii_case("endsolid") {
                toks.skip_line(line);
                break;
            }
            if !tok.eq_ignore_ascii_case("facet") {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    "`facet` or `endsolid`",
                    tok,
                ));
            }
            toks.keyword("normal")?;
            for _ in 0..3 {
                toks.number("a facet normal component")?;
            }
            toks.keyword("outer")?;
            toks.keyword("loop")?;
            let mut corners = [[0.0; 3]; 3];
            for corner in &mut corners {
                toks.keyword("vertex")?;
                for x in corner.iter_mut() {
                    *x = toks.number("a vertex coordinate")?;
                }
            }
            toks.keyword("endloop")?;
            toks.keyword("endfacet")?;
            b.triangle(corners);
        }
    }
    if solids == 0 {
        return Err(ReadError::syntax(name, Location::File, "`solid`", ""));
    }
    Ok(b.finish())
}

/// Whitespace tokens with their 1-based line numbers.
struct Tokens<'a> {
    name: &'a Path,
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    line: usize,
    rest: std::str::SplitWhitespace<'a>,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, name: &'a Path) -> Self {
        Tokens {
            name,
            lines: text.lines().enumerate(),
            line: 0,
            rest: "".split_whitespace(),
        }
    }
    fn next(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(t) = self.rest.next() {
                return Some((self.line, t));
            }
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            self.rest = l.split_whitespace();
        }
    }
    fn skip_line(&mut self, line: usize) {
        if self.line == line {
            self.rest = "".split_whitespace();
        }
    }
    fn expect_any(&mut self, what: &str) -> Result<(usize, &'a str), ReadError> {
        self.next()
            .ok_or_else(|| ReadError::syntax(self.name, Location::End, what, ""))
    }
    fn keyword(&mut self, kw: &str) -> Result<(), ReadError> {
        let what = format!("`{kw}`");
        let (line, t) = self.expect_any(&what)?;
        if t.eq_ignore_ascii_case(kw) {
            Ok(())
        } else {
            Err(ReadError::syntax(self.name, Location::Line(line), what, t))
        }
    }
    fn number(&mut self, what: &str) -> Result<f64, ReadError> {
        let (line, t) = self.expect_any(what)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(ReadError::syntax(
                self.name,
                Location::Line(line),
                format!("{what} (a finite number)"),
                t,
            )),
        }
    }
}

/// Encodes a mesh as binary STL (`f32` coordinates, normals recomputed by the right-hand rule).
pub fn stl_binary_bytes(mesh: &TriMesh) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut header = [b' '; 80];
    let tag = b"talus binary STL";
    header[..tag.len()].copy_from_slice(tag);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        for x in mesh.normal(t) {
            out.extend_from_slice(&(x as f32).to_le_bytes());
        }
        for p in mesh.corners(t) {
            for x in p {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&0u16.to_le_bytes());
    }
    out
}

/// Writes a mesh as binary STL, atomically. Coordinates are rounded to `f32`.
/// Fails if the mesh has more than `u32::MAX` triangles or an index out of range.
pub fn write_stl_binary(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), WriteError> {
    let path = path.as_ref();
    check_mesh(path, mesh)?;
    crate::atomic::write_atomic(path, &stl_binary_bytes(mesh))
}

/// Writes a mesh as ASCII STL, atomically, with coordinates that parse back exactly.
pub fn write_stl_ascii(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    solid_name: &str,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    check_mesh(path, mesh)?;
    let solid_name: String = solid_name
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    let mut f = AtomicFile::create(path)?;
    let io = |e| WriteError::io(path, e);
    writeln!(f, "solid {solid_name}").map_err(io)?;
    for t in &mesh.triangles {
        let n = mesh.normal(t).map(fmt_f64);
        writeln!(f, "  facet normal {} {} {}", n[0], n[1], n[2]).map_err(io)?;
        writeln!(f, "    outer loop").map_err(io)?;
        for p in mesh.corners(t) {
            let p = p.map(fmt_f64);
            writeln!(f, "      vertex {} {} {}", p[0], p[1], p[2]).map_err(io)?;
        }
        writeln!(f, "    endloop").map_err(io)?;
        writeln!(f, "  endfacet").map_err(io)?;
    }
    writeln!(f, "endsolid {solid_name}").map_err(io)?;
    f.commit()
}

fn check_mesh(path: &Path, mesh: &TriMesh) -> Result<(), WriteError> {
    if mesh.triangles.len() > u32::MAX as usize {
        return Err(WriteError::invalid(path, "more than 2³² − 1 triangles"));
    }
    let nv = mesh.vertices.len();
    if let Some((i, t)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&k| k as usize >= nv))
    {
        return Err(WriteError::invalid(
            path,
            format!("triangle {i} = {t:?} indexes past the {nv} vertices"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::temp_dir;

    /// Two triangles of a unit square plus one standing up, sharing an edge.
    fn sample() -> TriMesh {
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.5, 0.5, 0.75],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [1, 2, 4]],
        }
    }

    const ASCII: &str = "solid square\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 1 1 0\n  endloop\n endfacet\n FACET NORMAL 0 0 1\n  OUTER LOOP\n   VERTEX 0 0 0\n   VERTEX 1 1 0\n   VERTEX 0 1 0\n  ENDLOOP\n ENDFACET\nendsolid square\n";

    #[test]
    fn ascii_is_welded() {
        let m = parse_stl(ASCII.as_bytes(), "sq.stl").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn binary_roundtrip_welds() {
        let m = sample();
        let bytes = stl_binary_bytes(&m);
        assert_eq!(bytes.len(), 84 + 50 * 3);
        let back = parse_stl(&bytes, "b.stl").unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn binary_header_starting_with_solid_is_still_binary() {
        let mut bytes = stl_binary_bytes(&sample());
        bytes[..5].copy_from_slice(b"solid");
        assert_eq!(parse_stl(&bytes, "b.stl").unwrap(), sample());
    }

    #[test]
    fn files_roundtrip_through_writers() {
        let d = temp_dir("stl");
        let m = sample();
        write_stl_ascii(d.join("a.stl"), &m, "my part").unwrap();
        write_stl_binary(d.join("b.stl"), &m).unwrap();
        assert_eq!(read_stl(d.join("a.stl")).unwrap(), m);
        assert_eq!(read_stl(d.join("b.stl")).unwrap(), m);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn ascii_errors_name_line_and_expectation() {
        let bad = ASCII.replace("vertex 1 0 0", "vertex 1 zero 0");
        let e = parse_stl(bad.as_bytes(), "bad.stl").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(5)), "{e}");
        assert!(e.to_string().contains("vertex coordinate"), "{e}");
        assert!(e.to_string().contains("bad.stl"), "{e}");

        let bad = ASCII.replace("endloop\n endfacet\n FACET", "endloop\n FACET");
        let e = parse_stl(bad.as_bytes(), "bad.stl").unwrap_err();
        assert!(e.to_string().contains("`endfacet`"), "{e}");
    }

    #[test]
    fn binary_size_mismatch_is_reported_at_the_count() {
        let mut bytes = stl_binary_bytes(&sample());
        bytes.pop();
        let e = parse_stl(&bytes, "t.stl").unwrap_err();
        assert_eq!(e.location(), Some(Location::Byte(80)), "{e}");
        assert!(e.to_string().contains("233 bytes"), "{e}");
    }

    #[test]
    fn damaged_binary_with_solid_header_reports_binary_error() {
        let mut bytes = stl_binary_bytes(&sample());
        bytes[..5].copy_from_slice(b"solid");
        bytes.truncate(200);
        let e = parse_stl(&bytes, "d.stl").unwrap_err();
        assert_eq!(e.location(), Some(Location::Byte(80)), "{e}");
    }

    #[test]
    fn nan_coordinate_is_reported_at_its_offset() {
        let mut bytes = stl_binary_bytes(&sample());
        bytes[84 + 50 + 12 + 4..84 + 50 + 16 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = parse_stl(&bytes, "n.stl").unwrap_err();
        assert_eq!(e.location(), Some(Location::Byte(84 + 50 + 16)), "{e}");
    }

    #[test]
    fn truncated_and_garbled_input_never_panics() {
        let bin = stl_binary_bytes(&sample());
        let asc = ASCII.as_bytes().to_vec();
        for src in [&bin, &asc] {
            for n in 0..src.len() {
                let _ = parse_stl(&src[..n], "t.stl");
            }
            let mut s = 0x9e3779b97f4a7c15u64;
            for _ in 0..300 {
                let mut v = src.clone();
                for _ in 0..4 {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    let i = (s % v.len() as u64) as usize;
                    v[i] = (s >> 32) as u8;
                }
                let _ = parse_stl(&v, "g.stl");
            }
        }
        assert!(parse_stl(&asc[..asc.len() - 20], "t.stl").is_err());
    }

    #[test]
    fn writer_rejects_bad_indices() {
        let d = temp_dir("stl-bad");
        let m = TriMesh {
            vertices: vec![[0.0; 3]],
            triangles: vec![[0, 1, 2]],
        };
        assert!(write_stl_binary(d.join("x.stl"), &m).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
