//! ESRI ASCII grid (`.asc`) rasters: reader, writer and triangulation of cell centres into a terrain mesh.

use crate::atomic::AtomicFile;
use crate::error::{read_text, Location, ReadError, WriteError};
use crate::mesh::TriMesh;
use crate::text::fmt_f64;
use std::io::Write;
use std::path::Path;

/// A regular grid of cell values (elevations in metres for terrain).
///
/// `values` is row-major **from the south**: `values[row * ncols + col]` is the cell
/// whose centre is at `x = x0 + col·cellsize`, `y = y0 + row·cellsize`, so row 0 is
/// the southern edge. (An `.asc` file lists the northern row first; the reader
/// flips the rows.)
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Number of columns (west → east).
    pub ncols: usize,
    /// Number of rows (south → north).
    pub nrows: usize,
    /// x of the lower-left (south-west) cell's centre.
    pub x0: f64,
    /// y of the lower-left (south-west) cell's centre.
    pub y0: f64,
    /// Cell size, the same in x and y.
    pub cellsize: f64,
    /// `ncols · nrows` values, row-major from the south.
    pub values: Vec<f64>,
    /// The value marking missing cells, if any. NaN values are missing as well.
    pub nodata: Option<f64>,
}

impl Raster {
    /// The value at (`col`, `row`), `row` counted from the south; `None` when missing or out of range.
    pub fn get(&self, col: usize, row: usize) -> Option<f64> {
        if col >= self.ncols || row >= self.nrows {
            return None;
        }
        let v = self.values[row * self.ncols + col];
        (!self.is_nodata(v)).then_some(v)
    }

    /// Whether `v` marks a missing cell (equal to `nodata`, or NaN).
    pub fn is_nodata(&self, v: f64) -> bool {
        v.is_nan() || self.nodata == Some(v)
    }

    /// Centre `[x, y]` of cell (`col`, `row`).
    pub fn cell_centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.x0 + col as f64 * self.cellsize,
            self.y0 + row as f64 * self.cellsize,
        ]
    }

    /// Smallest and largest valid value, `None` if every cell is missing.
    pub fn value_range(&self) -> Option<(f64, f64)> {
        self.values
            .iter()
            .filter(|v| !self.is_nodata(**v))
            .fold(None, |acc, &v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((v.min(lo), v.max(hi))),
            })
    }

    /// Triangulates the cell centres into a welded mesh with vertices `[x, y, value]`.
    ///
    /// Each quad of four neighbouring centres with valid values gives two
    /// triangles split along the south-west → north-east diagonal, wound
    /// counter-clockwise seen from above (normals point up, +z). Quads touching a
    /// missing cell are skipped; vertices used by no triangle are left out.
    /// Vertices are numbered row by row from the south-west.
    pub fn to_trimesh(&self) -> TriMesh {
        let (nc, nr) = (self.ncols, self.nrows);
        let ok = |c: usize, r: usize| !self.is_nodata(self.values[r * nc + c]);
        let mut used = vec![false; nc * nr];
        let mut quads = Vec::new();
        for r in 0..nr.saturating_sub(1) {
            for c in 0..nc.saturating_sub(1) {
                if ok(c, r) && ok(c + 1, r) && ok(c + 1, r + 1) && ok(c, r + 1) {
                    quads.push((c, r));
                    for k in [
                        r * nc + c,
                        r * nc + c + 1,
                        (r + 1) * nc + c,
                        (r + 1) * nc + c + 1,
                    ] {
                        used[k] = true;
                    }
                }
            }
        }
        let mut index = vec![u32::MAX; nc * nr];
        let mut mesh = TriMesh::default();
        for (k, _) in used.iter().enumerate().filter(|(_, u)| **u) {
            index[k] = mesh.vertices.len() as u32;
            let [x, y] = self.cell_centre(k % nc, k / nc);
            mesh.vertices.push([x, y, self.values[k]]);
        }
        mesh.triangles.reserve(2 * quads.len());
        for (c, r) in quads {
            let a = index[r * nc + c];
            let b = index[r * nc + c + 1];
            let cc = index[(r + 1) * nc + c + 1];
            let d = index[(r + 1) * nc + c];
            mesh.triangles.push([a, b, cc]);
            mesh.triangles.push([a, cc, d]);
        }
        mesh
    }
}

/// Reads an ESRI ASCII grid.
pub fn read_esri_ascii(path: impl AsRef<Path>) -> Result<Raster, ReadError> {
    let path = path.as_ref();
    parse_esri_ascii(&read_text(path)?, path)
}

/// Parses ESRI ASCII grid text; `name` is used in errors.
///
/// Header keys (case-insensitive, any order): `ncols`, `nrows`, `xllcorner` or
/// `xllcenter`, `yllcorner` or `yllcenter`, `cellsize`, optional `NODATA_value`.
/// Values follow, whitespace-separated, the northern row first; line breaks
/// between values are not significant.
pub fn parse_esri_ascii(text: &str, name: impl AsRef<Path>) -> Result<Raster, ReadError> {
    let name = name.as_ref();
    let mut lines = text.lines().enumerate().peekable();
    let (mut ncols, mut nrows, mut cellsize, mut nodata) = (None, None, None, None);
    let (mut x, mut y) = (None, None); // (value, is_corner)
    let keys = "ncols, nrows, xllcorner, xllcenter, yllcorner, yllcenter, cellsize or NODATA_value";
    while let Some((i, l)) = lines.peek().copied() {
        let l = l.trim();
        let Some(key) = l.split_whitespace().next() else {
            lines.next();
            continue;
        };
        if !key.starts_with(|c: char| c.is_ascii_alphabetic()) || is_number(key) {
            break;
        }
        lines.next();
        let line = i + 1;
        let mut parts = l.split_whitespace();
        let key = parts.next().unwrap_or_default().to_ascii_lowercase();
        let val = parts.next().ok_or_else(|| {
            ReadError::syntax(
                name,
                Location::Line(line),
                format!("a value after `{key}`"),
                l,
            )
        })?;
        let num = |what: &str| -> Result<f64, ReadError> {
            match val.parse::<f64>() {
                Ok(v) if !v.is_nan() => Ok(v),
                _ => Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    what.to_string(),
                    val,
                )),
            }
        };
        let count = |what: &str| -> Result<usize, ReadError> {
            match val.parse::<usize>() {
                Ok(v) if v > 0 => Ok(v),
                _ => Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    what.to_string(),
                    val,
                )),
            }
        };
        match key.as_str() {
            "ncols" => ncols = Some(count("a positive integer column count")?),
            "nrows" => nrows = Some(count("a positive integer row count")?),
            "xllcorner" | "xllcenter" | "xllcentre" => {
                x = Some((num("a finite x coordinate")?, key.ends_with("corner")))
            }
            "yllcorner" | "yllcenter" | "yllcentre" => {
                y = Some((num("a finite y coordinate")?, key.ends_with("corner")))
            }
            "cellsize" => {
                let c = num("a positive cell size")?;
                if !(c > 0.0 && c.is_finite()) {
                    return Err(ReadError::syntax(
                        name,
                        Location::Line(line),
                        "a positive cell size",
                        val,
                    ));
                }
                cellsize = Some(c);
            }
            "nodata_value" => nodata = Some(num("a number for NODATA_value")?),
            _ => {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    format!("a header key ({keys})"),
                    l,
                ))
            }
        }
    }
    let header_line = lines
        .peek()
        .map_or(Location::End, |(i, _)| Location::Line(i + 1));
    let missing = |what: &str| {
        ReadError::syntax(
            name,
            header_line,
            format!("a `{what}` header line before the values"),
            "none",
        )
    };
    let ncols = ncols.ok_or_else(|| missing("ncols"))?;
    let nrows = nrows.ok_or_else(|| missing("nrows"))?;
    let cellsize = cellsize.ok_or_else(|| missing("cellsize"))?;
    let (x, xc) = x.ok_or_else(|| missing("xllcorner"))?;
    let (y, yc) = y.ok_or_else(|| missing("yllcorner"))?;
    let half = 0.5 * cellsize;
    let x0 = if xc { x + half } else { x };
    let y0 = if yc { y + half } else { y };
    let n = ncols.checked_mul(nrows).ok_or_else(|| {
        ReadError::syntax(
            name,
            Location::File,
            "a grid size that fits in memory",
            format!("{ncols} × {nrows}"),
        )
    })?;
    // Values in file order (northern row first); capacity bounded by the text so a
    // bogus header cannot trigger a huge allocation.
    let mut file_order = Vec::with_capacity(n.min(text.len() / 2 + 1));
    for (i, l) in lines {
        for tok in l.split_whitespace() {
            if file_order.len() == n {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(i + 1),
                    format!("no more than {ncols} × {nrows} = {n} values"),
                    tok,
                ));
            }
            match tok.parse::<f64>() {
                Ok(v) if v.is_finite() || v.is_nan() => file_order.push(v),
                _ => {
                    return Err(ReadError::syntax(
                        name,
                        Location::Line(i + 1),
                        format!("a number (value {} of {n})", file_order.len() + 1),
                        tok,
                    ))
                }
            }
        }
    }
    let k = file_order.len();
    if k < n {
        return Err(ReadError::syntax(
            name,
            Location::End,
            format!("{ncols} × {nrows} = {n} values"),
            format!("{k} values"),
        ));
    }
    let values: Vec<f64> = file_order
        .chunks_exact(ncols)
        .rev()
        .flatten()
        .copied()
        .collect();
    Ok(Raster {
        ncols,
        nrows,
        x0,
        y0,
        cellsize,
        values,
        nodata,
    })
}

fn is_number(t: &str) -> bool {
    t.parse::<f64>().is_ok()
}

/// Writes a raster as ESRI ASCII grid (corner-registered header, northern row first), atomically.
/// Missing cells are written as the raster's `nodata` value, or `-9999` if it has none.
pub fn write_esri_ascii(path: impl AsRef<Path>, r: &Raster) -> Result<(), WriteError> {
    let path = path.as_ref();
    if r.values.len() != r.ncols * r.nrows {
        return Err(WriteError::invalid(
            path,
            format!(
                "{} values for {} × {} cells",
                r.values.len(),
                r.ncols,
                r.nrows
            ),
        ));
    }
    let nodata = r.nodata.unwrap_or(-9999.0);
    let mut f = AtomicFile::create(path)?;
    let io = |e| WriteError::io(path, e);
    let half = 0.5 * r.cellsize;
    write!(
        f,
        "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\nNODATA_value {}\n",
        r.ncols,
        r.nrows,
        fmt_f64(r.x0 - half),
        fmt_f64(r.y0 - half),
        fmt_f64(r.cellsize),
        fmt_f64(nodata)
    )
    .map_err(io)?;
    for row in (0..r.nrows).rev() {
        let vals = &r.values[row * r.ncols..(row + 1) * r.ncols];
        let line: Vec<String> = vals
            .iter()
            .map(|&v| fmt_f64(if r.is_nodata(v) { nodata } else { v }))
            .collect();
        writeln!(f, "{}", line.join(" ")).map_err(io)?;
    }
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::temp_dir;

    const SMALL: &str = "NCOLS 3\nnrows 2\nxllcorner 100\nyllcenter 200\ncellsize 10\nNODATA_value -9999\n1 2 3\n4 5 -9999\n";

    #[test]
    fn rows_are_flipped_to_south_first() {
        let r = parse_esri_ascii(SMALL, "s.asc").unwrap();
        assert_eq!((r.ncols, r.nrows), (3, 2));
        assert_eq!((r.x0, r.y0), (105.0, 200.0));
        assert_eq!(r.values, vec![4.0, 5.0, -9999.0, 1.0, 2.0, 3.0]);
        assert_eq!(r.get(0, 0), Some(4.0));
        assert_eq!(r.get(2, 0), None);
        assert_eq!(r.get(2, 1), Some(3.0));
        assert_eq!(r.cell_centre(2, 1), [125.0, 210.0]);
        assert_eq!(r.value_range(), Some((1.0, 5.0)));
    }

    #[test]
    fn trimesh_skips_quads_touching_nodata() {
        let r = parse_esri_ascii(SMALL, "s.asc").unwrap();
        let m = r.to_trimesh();
        // Only the western quad is complete: 4 vertices, 2 triangles, normals up.
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.vertices[0], [105.0, 200.0, 4.0]);
        for t in &m.triangles {
            assert!(m.normal(t)[2] > 0.0);
        }
        let w = m.welded();
        assert_eq!((w.vertices.len(), w.triangles.len()), (4, 2));
    }

    #[test]
    fn header_and_count_errors() {
        let e = parse_esri_ascii(&SMALL.replace("4 5 -9999\n", "4 5\n"), "s.asc").unwrap_err();
        assert_eq!(e.location(), Some(Location::End));
        assert!(e.to_string().contains("3 × 2 = 6 values"), "{e}");
        let e = parse_esri_ascii(&SMALL.replace("4 5 -9999\n", "4 5 6 7\n"), "s.asc").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(8)), "{e}");
        let e = parse_esri_ascii(&SMALL.replace("5 -9999", "five -9999"), "s.asc").unwrap_err();
        assert!(
            e.to_string().contains("line 8") && e.to_string().contains("value 5 of 6"),
            "{e}"
        );
        let e = parse_esri_ascii(&SMALL.replace("cellsize 10\n", ""), "s.asc").unwrap_err();
        assert!(e.to_string().contains("cellsize"), "{e}");
        let e = parse_esri_ascii(&SMALL.replace("nrows 2", "nrows -2"), "s.asc").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = parse_esri_ascii(&SMALL.replace("cellsize", "cellsise"), "s.asc").unwrap_err();
        assert!(e.to_string().contains("header key"), "{e}");
    }

    #[test]
    fn writer_roundtrips() {
        let d = temp_dir("grid");
        let r = parse_esri_ascii(SMALL, "s.asc").unwrap();
        write_esri_ascii(d.join("o.asc"), &r).unwrap();
        assert_eq!(read_esri_ascii(d.join("o.asc")).unwrap(), r);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn truncated_and_garbled_input_never_panics() {
        let src = SMALL.as_bytes();
        for n in 0..src.len() {
            let _ = parse_esri_ascii(&String::from_utf8_lossy(&src[..n]), "t.asc");
        }
        let mut s = 99u64;
        for _ in 0..500 {
            let mut v = src.to_vec();
            for _ in 0..2 {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let i = ((s >> 33) % v.len() as u64) as usize;
                v[i] = b"0123456789 -.\nex"[((s >> 20) & 15) as usize];
            }
            let _ = parse_esri_ascii(&String::from_utf8_lossy(&v), "g.asc");
        }
        // A huge declared size must not allocate before failing.
        let _ = parse_esri_ascii(
            "ncols 99999999999\nnrows 99999999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n1\n",
            "h.asc",
        );
    }
}
