//! Wavefront OBJ reader: `v` and `f` statements into a welded [`TriMesh`].
//!
//! Faces may use `i`, `i/t`, `i//n` or `i/t/n` corners and negative (relative)
//! indices; polygons are fan-triangulated from their first corner. Texture
//! coordinates, normals, groups, materials, lines and other statements are
//! ignored. Vertices with identical coordinates are welded, unused vertices dropped.

use crate::error::{read_text, Location, ReadError};
use crate::mesh::{MeshBuilder, TriMesh};
use crate::text::parse_f64;
use std::path::Path;

/// Reads an OBJ file into a welded [`TriMesh`].
pub fn read_obj(path: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let path = path.as_ref();
    parse_obj(&read_text(path)?, path)
}

/// Parses OBJ text; `name` is used in errors.
pub fn parse_obj(text: &str, name: impl AsRef<Path>) -> Result<TriMesh, ReadError> {
    let name = name.as_ref();
    let mut verts: Vec<[f64; 3]> = Vec::new();
    // Faces are resolved after all vertices are read, since a positive index may
    // refer to a vertex defined later; negative ones are relative to this point.
    let mut faces: Vec<(usize, usize, Vec<i64>)> = Vec::new();
    for (line, l) in crate::text::data_lines(text, '#') {
        let mut it = l.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for (k, x) in p.iter_mut().enumerate() {
                    let t = it.next().ok_or_else(|| {
                        ReadError::syntax(name, Location::Line(line), "3 vertex coordinates", l)
                    })?;
                    *x = parse_f64(name, line, t, ["x", "y", "z"][k])?;
                }
                verts.push(p);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for corner in it {
                    let first = corner.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| {
                        ReadError::syntax(
                            name,
                            Location::Line(line),
                            "a face corner `i`, `i/t`, `i//n` or `i/t/n` with integer i",
                            corner,
                        )
                    })?;
                    if i == 0 {
                        return Err(ReadError::syntax(
                            name,
                            Location::Line(line),
                            "a non-zero vertex index (OBJ counts from 1)",
                            corner,
                        ));
                    }
                    idx.push(i);
                }
                if idx.len() < 3 {
                    return Err(ReadError::syntax(
                        name,
                        Location::Line(line),
                        "a face with at least 3 corners",
                        l,
                    ));
                }
                faces.push((line, verts.len(), idx));
            }
            _ => {}
        }
    }
    let n = verts.len();
    let mut b = MeshBuilder::new();
    for (line, seen, idx) in faces {
        let resolve = |i: i64| -> Result<[f64; 3], ReadError> {
            let k = if i > 0 { i - 1 } else { seen as i64 + i };
            if k < 0 || k as usize >= n {
                let range = if i > 0 {
                    format!("a vertex index in 1..={n}")
                } else {
                    format!("a relative vertex index in -{seen}..=-1")
                };
                return Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    range,
                    i.to_string(),
                ));
            }
            Ok(verts[k as usize])
        };
        let p0 = resolve(idx[0])?;
        for w in idx[1..].windows(2) {
            b.triangle([p0, resolve(w[0])?, resolve(w[1])?]);
        }
    }
    Ok(b.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE_TOP: &str = "# a quad and a triangle\no top\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvt 0 0\nvn 0 0 1\nusemtl rock\nf 1/1/1 2/1/1 3/1/1 4/1/1\nv 0.5 0.5 2.0\nf -4//1 -3//1 -1//1\n";

    #[test]
    fn quads_are_fanned_and_relative_indices_resolved() {
        let m = parse_obj(CUBE_TOP, "c.obj").unwrap();
        assert_eq!(m.vertices.len(), 5);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [1, 2, 4]]);
        assert_eq!(m.vertices[4], [0.5, 0.5, 2.0]);
    }

    #[test]
    fn duplicate_vertices_are_welded() {
        let m = parse_obj(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 4 5 3\n",
            "d.obj",
        )
        .unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles[1][0], m.triangles[0][1]);
    }

    #[test]
    fn errors_name_line() {
        let e = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "e.obj").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(4)), "{e}");
        assert!(e.to_string().contains("1..=3"), "{e}");
        let e = parse_obj("v 0 0\n", "e.obj").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = parse_obj("v 0 0 0\nv 0 x 0\n", "e.obj").unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("for y"),
            "{e}"
        );
        let e = parse_obj("v 0 0 0\nf 1 1\n", "e.obj").unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        let e = parse_obj("v 0 0 0\nf 0 1 1\n", "e.obj").unwrap_err();
        assert!(e.to_string().contains("non-zero"), "{e}");
        let e = parse_obj("v 0 0 0\nf -2 1 1\n", "e.obj").unwrap_err();
        assert!(e.to_string().contains("-1..=-1"), "{e}");
    }

    #[test]
    fn truncated_and_garbled_input_never_panics() {
        let src = CUBE_TOP.as_bytes();
        for n in 0..src.len() {
            let _ = parse_obj(&String::from_utf8_lossy(&src[..n]), "t.obj");
        }
        let mut s = 12345u64;
        for _ in 0..300 {
            let mut v = src.to_vec();
            for _ in 0..3 {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let i = ((s >> 33) % v.len() as u64) as usize;
                v[i] = (s >> 24) as u8;
            }
            let _ = parse_obj(&String::from_utf8_lossy(&v), "g.obj");
        }
    }
}
