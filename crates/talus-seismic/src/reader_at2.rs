//! Reader for PEER NGA `.AT2` acceleration files.
//!
//! Layout: a title line, an event/station line, a line naming the quantity and
//! its unit (`ACCELERATION TIME HISTORY IN UNITS OF G`), a line with the point
//! count and the interval, then the samples, several per line. The count line
//! comes in two styles, both accepted:
//! `NPTS=  4096, DT=   .0100 SEC` (NGA-West2) and `4096    0.0100    NPTS, DT`
//! (older NGA).

use std::path::Path;

use crate::error::{parse_err, read_text, Result};
use crate::record::Record;
use crate::units::Unit;
use crate::values::parse_values;

/// Header lines searched for the unit and the count line.
const HEADER_LINES: usize = 8;

/// Reads an AT2 file; samples are converted to m/s².
pub fn read_at2(path: impl AsRef<Path>) -> Result<Record> {
    let path = path.as_ref();
    parse_at2(&read_text(path)?, path)
}

/// Parses AT2 text; `file` names the source in error messages.
pub fn parse_at2(text: &str, file: impl AsRef<Path>) -> Result<Record> {
    let file = file.as_ref();
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return Err(parse_err(file, 1, "empty file: expected an AT2 header"));
    }
    // Find the count line in the header.
    let mut count_line = None;
    for (i, l) in lines.iter().enumerate().take(HEADER_LINES) {
        if let Some(nd) = parse_count_line(l).map_err(|m| parse_err(file, i + 1, m))? {
            count_line = Some((i, nd));
            break;
        }
    }
    let Some((ci, (npts, dt))) = count_line else {
        return Err(parse_err(
            file,
            lines.len().min(4),
            "expected a line 'NPTS= <n>, DT= <s> SEC' or '<n> <dt> NPTS, DT' within the first 8 lines",
        ));
    };
    let unit = header_unit(&lines[..ci]).map_err(|(l, m)| parse_err(file, l, m))?;
    if npts == 0 {
        return Err(parse_err(
            file,
            ci + 1,
            "NPTS is 0: expected a positive point count",
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(parse_err(
            file,
            ci + 1,
            format!("DT = {dt}: expected a positive interval in s"),
        ));
    }
    let acc = parse_values(&lines, ci + 1, npts, file)?;
    let name = lines
        .get(1)
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty() && ci >= 2)
        .unwrap_or_else(|| file.display().to_string());
    let k = unit.to_si();
    Ok(Record::new(
        name,
        dt,
        acc.into_iter().map(|a| a * k).collect(),
        unit,
    ))
}

/// Recognises a count line; `Ok(None)` if the line is not one, `Err` if it is
/// one but its numbers cannot be read.
fn parse_count_line(line: &str) -> std::result::Result<Option<(usize, f64)>, String> {
    let up = line.to_ascii_uppercase();
    if !up.contains("NPTS") {
        return Ok(None);
    }
    let bad = || {
        format!(
            "cannot read point count and interval from '{}'",
            line.trim()
        )
    };
    if up.contains("NPTS=") || up.contains("NPTS =") {
        let npts = value_after(&up, "NPTS").ok_or_else(bad)?;
        let dt = value_after(&up, "DT").ok_or_else(bad)?;
        let n = npts.parse::<usize>().map_err(|_| bad())?;
        let d = dt.parse::<f64>().map_err(|_| bad())?;
        return Ok(Some((n, d)));
    }
    // Older style: "<npts> <dt> NPTS, DT".
    let toks: Vec<&str> = up
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .collect();
    if toks.len() >= 2 {
        if let (Ok(n), Ok(d)) = (toks[0].parse::<usize>(), toks[1].parse::<f64>()) {
            return Ok(Some((n, d)));
        }
    }
    Err(bad())
}

/// The token after `KEY=` (or `KEY =`), stripped of commas and the word SEC.
fn value_after<'a>(up: &'a str, key: &str) -> Option<&'a str> {
    let start = up.find(key)? + key.len();
    let rest = up[start..].trim_start();
    let rest = rest.strip_prefix('=')?.trim_start();
    let end = rest
        .find(|c: char| c.is_whitespace() || c == ',' || c.is_ascii_alphabetic() && c != 'E')
        .unwrap_or(rest.len());
    let tok = &rest[..end];
    (!tok.is_empty()).then_some(tok)
}

/// Reads the unit from the header line that names it; G when none does.
fn header_unit(header: &[&str]) -> std::result::Result<Unit, (usize, String)> {
    for (i, l) in header.iter().enumerate() {
        let up = l.to_ascii_uppercase();
        if up.contains("VELOCITY") || up.contains("DISPLACEMENT") {
            return Err((
                i + 1,
                format!("this is not an acceleration record: '{}'", l.trim()),
            ));
        }
        if let Some(p) = up.find("UNITS OF") {
            let word = up[p + 8..].split_whitespace().next().unwrap_or("");
            return word.parse::<Unit>().map_err(|_| {
                (
                    i + 1,
                    format!("unknown unit '{word}': expected G, CM/S/S, CM/S2 or M/S2"),
                )
            });
        }
    }
    Ok(Unit::G)
}

#[cfg(test)]
mod tests {
    use super::*;

    const OLD: &str = "PEER NGA STRONG MOTION DATABASE RECORD\nEVENT X, STATION Y, 090\nACCELERATION TIME HISTORY IN UNITS OF G\n5    0.0100    NPTS, DT\n 0.1 0.2 -0.3\n 0.4 0.5\n";

    #[test]
    fn old_style_header() {
        let r = parse_at2(OLD, "old.AT2").unwrap();
        assert_eq!(r.len(), 5);
        assert_eq!(r.dt, 0.01);
        assert_eq!(r.unit_in, Unit::G);
        assert_eq!(r.name, "EVENT X, STATION Y, 090");
        assert!((r.acc[4] - 0.5 * 9.80665).abs() < 1e-12);
    }

    #[test]
    fn new_style_headers() {
        for count in [
            "NPTS=  4, DT=   .0050 SEC",
            "NPTS= 4, DT= .0050 SEC,",
            "NPTS=4,DT=0.005SEC",
        ] {
            let t = format!("PEER NGA\nE\nACCELERATION TIME SERIES IN UNITS OF G\n{count}\n  .1E-01 -.2E-01\n 3.0E-2 4e-2\n");
            let r = parse_at2(&t, "new.AT2").unwrap();
            assert_eq!((r.len(), r.dt), (4, 0.005), "{count}");
            assert!((r.acc[1] + 0.02 * 9.80665).abs() < 1e-12);
        }
    }

    #[test]
    fn unit_from_header() {
        let t = "T\nE\nACCELERATION TIME HISTORY IN UNITS OF CM/S/S\nNPTS= 2, DT= .01 SEC\n1 2\n";
        let r = parse_at2(t, "x.AT2").unwrap();
        assert_eq!(r.unit_in, Unit::CmPerS2);
        assert!((r.acc[1] - 0.02).abs() < 1e-15);
    }

    #[test]
    fn errors_name_the_line() {
        let short = OLD.replace(" 0.4 0.5\n", " 0.4\n");
        let e = parse_at2(&short, "short.AT2").unwrap_err().to_string();
        assert!(
            e.contains("short.AT2:6") && e.contains("expected 5 values"),
            "{e}"
        );

        let bad = OLD.replace("-0.3", "-0.x3");
        let e = parse_at2(&bad, "bad.AT2").unwrap_err().to_string();
        assert!(e.contains("bad.AT2:5") && e.contains("0.x3"), "{e}");

        let hdr = OLD.replace("5    0.0100    NPTS, DT", "five 0.01 NPTS, DT");
        let e = parse_at2(&hdr, "hdr.AT2").unwrap_err().to_string();
        assert!(e.contains("hdr.AT2:4") && e.contains("point count"), "{e}");

        let none = "A\nB\nC\nD\n1 2 3\n";
        let e = parse_at2(none, "none.AT2").unwrap_err().to_string();
        assert!(e.contains("none.AT2:4") && e.contains("NPTS"), "{e}");

        let vel = OLD.replace("ACCELERATION", "VELOCITY");
        let e = parse_at2(&vel, "v.AT2").unwrap_err().to_string();
        assert!(
            e.contains("v.AT2:3") && e.contains("not an acceleration"),
            "{e}"
        );

        let extra = format!("{OLD} 0.6\n");
        let e = parse_at2(&extra, "x.AT2").unwrap_err().to_string();
        assert!(e.contains("x.AT2:7") && e.contains("more than"), "{e}");

        assert!(parse_at2("", "e.AT2")
            .unwrap_err()
            .to_string()
            .contains("e.AT2:1"));
    }
}
