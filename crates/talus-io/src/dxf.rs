//! ASCII DXF reader for 2D profiles: LWPOLYLINE and POLYLINE/VERTEX/SEQEND entities of the ENTITIES section.
//!
//! Only the `x, y` coordinates (group codes 10 and 20) are kept: elevations,
//! bulges (arc segments become straight chords), widths and extrusion
//! directions are ignored. Polyface and polygon meshes (POLYLINE flags 16 and
//! 64) and entities inside BLOCKS are skipped. Binary DXF is not supported.

use crate::error::{read_text, Location, ReadError};
use std::path::Path;

/// A 2D polyline read from a DXF file.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline2 {
    /// The entity's layer (group code 8), `"0"` when absent.
    pub layer: String,
    /// Vertices `[x, y]` in drawing units, in file order.
    pub points: Vec<[f64; 2]>,
    /// Whether the last vertex connects back to the first (flag bit 1 of group 70).
    pub closed: bool,
}

/// Reads the polylines of a DXF file's ENTITIES section.
pub fn read_dxf_polylines(path: impl AsRef<Path>) -> Result<Vec<Polyline2>, ReadError> {
    let path = path.as_ref();
    parse_dxf_polylines(&read_text(path)?, path)
}

/// One group-code/value pair with the line number of its code.
struct Pair<'a> {
    line: usize,
    code: i32,
    value: &'a str,
}

fn pairs<'a>(text: &'a str, name: &Path) -> Result<Vec<Pair<'a>>, ReadError> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((i, code)) = lines.next() {
        let code = code.trim();
        if code.is_empty() && out.is_empty() {
            continue;
        }
        let c: i32 = code.parse().map_err(|_| {
            ReadError::syntax(
                name,
                Location::Line(i + 1),
                "an integer DXF group code",
                code,
            )
        })?;
        let Some((_, value)) = lines.next() else {
            return Err(ReadError::syntax(
                name,
                Location::End,
                format!("a value line after group code {c} on line {}", i + 1),
                "",
            ));
        };
        out.push(Pair {
            line: i + 1,
            code: c,
            value: value.trim(),
        });
    }
    Ok(out)
}

/// Parses ASCII DXF text and returns its LWPOLYLINE and POLYLINE entities in file order.
pub fn parse_dxf_polylines(
    text: &str,
    name: impl AsRef<Path>,
) -> Result<Vec<Polyline2>, ReadError> {
    let name = name.as_ref();
    if text.starts_with("AutoCAD Binary DXF") {
        return Err(ReadError::syntax(
            name,
            Location::Byte(0),
            "an ASCII DXF file",
            "a binary DXF",
        ));
    }
    let pairs = pairs(text, name)?;
    let mut out = Vec::new();
    let mut found_entities = false;
    let mut i = 0;
    while i < pairs.len() {
        let p = &pairs[i];
        if p.code == 0 && p.value == "EOF" {
            break;
        }
        if p.code == 0 && p.value == "SECTION" {
            let sec = pairs.get(i + 1).filter(|q| q.code == 2).ok_or_else(|| {
                let (loc, found) = at(&pairs, i + 1);
                ReadError::syntax(name, loc, "a section name (group code 2)", found)
            })?;
            i += 2;
            if sec.value == "ENTITIES" {
                found_entities = true;
                i = entities(&pairs, i, name, &mut out)?;
            } else {
                while i < pairs.len() && !(pairs[i].code == 0 && pairs[i].value == "ENDSEC") {
                    i += 1;
                }
                if i == pairs.len() {
                    return Err(ReadError::syntax(
                        name,
                        Location::End,
                        format!("ENDSEC closing section {} (line {})", sec.value, sec.line),
                        "",
                    ));
                }
            }
        }
        i += 1;
    }
    if !found_entities {
        return Err(ReadError::syntax(
            name,
            Location::File,
            "an ENTITIES section",
            "none",
        ));
    }
    Ok(out)
}

fn at(pairs: &[Pair], i: usize) -> (Location, String) {
    match pairs.get(i) {
        Some(p) => (Location::Line(p.line), format!("{} {}", p.code, p.value)),
        None => (Location::End, String::new()),
    }
}

/// Parses entities from `i` to the ENDSEC; returns the index of the ENDSEC pair.
fn entities(
    pairs: &[Pair],
    mut i: usize,
    name: &Path,
    out: &mut Vec<Polyline2>,
) -> Result<usize, ReadError> {
    loop {
        let Some(p) = pairs.get(i) else {
            return Err(ReadError::syntax(
                name,
                Location::End,
                "ENDSEC closing ENTITIES",
                "",
            ));
        };
        if p.code != 0 {
            return Err(ReadError::syntax(
                name,
                Location::Line(p.line),
                "an entity start (group code 0)",
                format!("{} {}", p.code, p.value),
            ));
        }
        let end = entity_end(pairs, i + 1);
        let body = &pairs[i + 1..end];
        match p.value {
            "ENDSEC" => return Ok(i),
            "LWPOLYLINE" => out.push(lwpolyline(body, p, name)?),
            "POLYLINE" => {
                let (pl, next) = polyline(pairs, i, end, name)?;
                out.extend(pl);
                i = next;
                continue;
            }
            _ => {}
        }
        i = end;
    }
}

fn entity_end(pairs: &[Pair], mut i: usize) -> usize {
    while i < pairs.len() && pairs[i].code != 0 {
        i += 1;
    }
    i
}

fn coord(p: &Pair, name: &Path) -> Result<f64, ReadError> {
    match p.value.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ReadError::syntax(
            name,
            Location::Line(p.line + 1),
            format!("a finite number for group code {}", p.code),
            p.value,
        )),
    }
}

fn int(p: &Pair, name: &Path) -> Result<i64, ReadError> {
    p.value.parse::<i64>().map_err(|_| {
        ReadError::syntax(
            name,
            Location::Line(p.line + 1),
            format!("an integer for group code {}", p.code),
            p.value,
        )
    })
}

/// Collects `x` (10) / `y` (20) pairs into points; errors on a 20 without a preceding 10.
fn push_xy(
    pts: &mut Vec<[f64; 2]>,
    have_y: &mut bool,
    p: &Pair,
    name: &Path,
) -> Result<(), ReadError> {
    match p.code {
        10 => {
            if !*have_y && !pts.is_empty() {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(p.line),
                    "group code 20 (y) after the previous 10 (x)",
                    format!("{} {}", p.code, p.value),
                ));
            }
            pts.push([coord(p, name)?, 0.0]);
            *have_y = false;
        }
        20 => {
            if *have_y || pts.is_empty() {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(p.line),
                    "group code 10 (x) before 20 (y)",
                    format!("{} {}", p.code, p.value),
                ));
            }
            pts.last_mut().unwrap()[1] = coord(p, name)?;
            *have_y = true;
        }
        _ => {}
    }
    Ok(())
}

fn lwpolyline(body: &[Pair], head: &Pair, name: &Path) -> Result<Polyline2, ReadError> {
    let mut pl = Polyline2 {
        layer: "0".into(),
        points: Vec::new(),
        closed: false,
    };
    let mut count = None;
    let mut have_y = true;
    for p in body {
        match p.code {
            8 => pl.layer = p.value.to_string(),
            70 => pl.closed = int(p, name)? & 1 != 0,
            90 => count = Some(int(p, name)?),
            10 | 20 => push_xy(&mut pl.points, &mut have_y, p, name)?,
            _ => {}
        }
    }
    if !have_y {
        return Err(ReadError::syntax(
            name,
            Location::Line(head.line),
            "a y (group code 20) for every x (10) of this LWPOLYLINE",
            "an x without y",
        ));
    }
    if let Some(n) = count {
        if n != pl.points.len() as i64 {
            return Err(ReadError::syntax(
                name,
                Location::Line(head.line),
                format!("{n} vertices as group code 90 of this LWPOLYLINE says"),
                format!("{} vertices", pl.points.len()),
            ));
        }
    }
    Ok(pl)
}

/// Parses POLYLINE at `i` (header ends at `end`) with its VERTEX entities up to SEQEND.
/// Returns the polyline (`None` for skipped mesh kinds) and the index after SEQEND.
fn polyline(
    pairs: &[Pair],
    i: usize,
    end: usize,
    name: &Path,
) -> Result<(Option<Polyline2>, usize), ReadError> {
    let head = &pairs[i];
    let mut layer = "0".to_string();
    let mut flags = 0;
    for p in &pairs[i + 1..end] {
        match p.code {
            8 => layer = p.value.to_string(),
            70 => flags = int(p, name)?,
            _ => {}
        }
    }
    let mut points = Vec::new();
    let mut j = end;
    loop {
        let Some(p) = pairs.get(j) else {
            return Err(ReadError::syntax(
                name,
                Location::End,
                format!("SEQEND closing the POLYLINE of line {}", head.line),
                "",
            ));
        };
        let vend = entity_end(pairs, j + 1);
        match p.value {
            "VERTEX" => {
                let mut pts = Vec::new();
                let mut have_y = true;
                let mut vflags = 0;
                for q in &pairs[j + 1..vend] {
                    match q.code {
                        10 | 20 => push_xy(&mut pts, &mut have_y, q, name)?,
                        70 => vflags = int(q, name)?,
                        _ => {}
                    }
                }
                if pts.len() != 1 || !have_y {
                    return Err(ReadError::syntax(
                        name,
                        Location::Line(p.line),
                        "one x (10) and one y (20) in this VERTEX",
                        format!("{} coordinates", pts.len()),
                    ));
                }
                // Flag 16: spline frame control point, not part of the drawn line.
                if vflags & 16 == 0 {
                    points.push(pts[0]);
                }
            }
            "SEQEND" => {
                let pl = (flags & (16 | 64) == 0).then_some(Polyline2 {
                    layer,
                    points,
                    closed: flags & 1 != 0,
                });
                return Ok((pl, vend));
            }
            other => {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(p.line),
                    format!("VERTEX or SEQEND after the POLYLINE of line {}", head.line),
                    other,
                ))
            }
        }
        j = vend;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dxf(body: &[(&str, &str)]) -> String {
        let mut s = String::new();
        for (c, v) in body {
            s.push_str(&format!("{c:>3}\r\n{v}\r\n"));
        }
        s
    }

    fn sample() -> String {
        dxf(&[
            ("999", "made by hand"),
            ("0", "SECTION"),
            ("2", "HEADER"),
            ("9", "$ACADVER"),
            ("1", "AC1015"),
            ("0", "ENDSEC"),
            ("0", "SECTION"),
            ("2", "BLOCKS"),
            ("0", "LWPOLYLINE"),
            ("90", "1"),
            ("10", "9"),
            ("20", "9"),
            ("0", "ENDSEC"),
            ("0", "SECTION"),
            ("2", "ENTITIES"),
            ("0", "LINE"),
            ("8", "misc"),
            ("10", "0"),
            ("20", "0"),
            ("11", "1"),
            ("21", "1"),
            ("0", "LWPOLYLINE"),
            ("5", "2A"),
            ("100", "AcDbEntity"),
            ("8", "ground"),
            ("100", "AcDbPolyline"),
            ("90", "3"),
            ("70", "0"),
            ("43", "0.0"),
            ("10", "0.0"),
            ("20", "10.5"),
            ("10", "50.0"),
            ("20", "5.25"),
            ("42", "0.3"),
            ("10", "100.0"),
            ("20", "-1e1"),
            ("0", "POLYLINE"),
            ("8", "block"),
            ("66", "1"),
            ("10", "0"),
            ("20", "0"),
            ("30", "0"),
            ("70", "1"),
            ("0", "VERTEX"),
            ("8", "block"),
            ("10", "1"),
            ("20", "2"),
            ("30", "0"),
            ("0", "VERTEX"),
            ("10", "3"),
            ("20", "4"),
            ("0", "VERTEX"),
            ("10", "5"),
            ("20", "2"),
            ("0", "SEQEND"),
            ("0", "ENDSEC"),
            ("0", "EOF"),
        ])
    }

    #[test]
    fn reads_both_polyline_kinds() {
        let v = parse_dxf_polylines(&sample(), "p.dxf").unwrap();
        assert_eq!(
            v,
            vec![
                Polyline2 {
                    layer: "ground".into(),
                    points: vec![[0.0, 10.5], [50.0, 5.25], [100.0, -10.0]],
                    closed: false
                },
                Polyline2 {
                    layer: "block".into(),
                    points: vec![[1.0, 2.0], [3.0, 4.0], [5.0, 2.0]],
                    closed: true
                },
            ]
        );
    }

    #[test]
    fn errors_name_line() {
        let bad = sample().replace("50.0", "fifty");
        let e = parse_dxf_polylines(&bad, "p.dxf").unwrap_err();
        // Pair 32 (1-based) holds `10 fifty`: code on line 63, value on line 64.
        assert_eq!(e.location(), Some(Location::Line(64)), "{e}");
        assert!(e.to_string().contains("group code 10"), "{e}");

        let bad = sample().replace("90\r\n3\r\n", "90\r\n4\r\n");
        let e = parse_dxf_polylines(&bad, "p.dxf").unwrap_err();
        assert!(e.to_string().contains("4 vertices"), "{e}");

        let bad = sample().replace("SEQEND", "SEQENDX");
        let e = parse_dxf_polylines(&bad, "p.dxf").unwrap_err();
        assert!(e.to_string().contains("VERTEX or SEQEND"), "{e}");

        let e = parse_dxf_polylines(
            "  0\nSECTION\n  2\nHEADER\n  0\nENDSEC\n  0\nEOF\n",
            "p.dxf",
        )
        .unwrap_err();
        assert!(e.to_string().contains("ENTITIES"), "{e}");
    }

    #[test]
    fn truncated_and_garbled_input_never_panics() {
        let src = sample().into_bytes();
        let mut errors = 0;
        for n in 0..src.len() {
            errors +=
                parse_dxf_polylines(&String::from_utf8_lossy(&src[..n]), "t.dxf").is_err() as usize;
        }
        assert!(errors > src.len() / 2);
        let mut s = 777u64;
        for _ in 0..500 {
            let mut v = src.clone();
            for _ in 0..3 {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let i = ((s >> 33) % v.len() as u64) as usize;
                v[i] = b"0123456789 -.\nEX"[((s >> 20) & 15) as usize];
            }
            let _ = parse_dxf_polylines(&String::from_utf8_lossy(&v), "g.dxf");
        }
    }
}
