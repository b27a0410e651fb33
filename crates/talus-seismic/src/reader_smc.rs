//! Reader for USGS SMC (strong-motion CD) acceleration files.
//!
//! Layout, as in USGS corrected accelerograms:
//! 1. 11 text lines; line 1 starts with the data type code and name
//!    (`2 CORRECTED ACCELEROGRAM`).
//! 2. 48 integers, 8 per line in 10-character fields (6 lines). Entry 16 (1-based)
//!    is the number of comment lines, entry 17 the number of samples.
//!    `-32768` means "no value".
//! 3. 50 reals, 5 per line in 15-character fields (10 lines). Entry 2 is the
//!    sampling rate [samples/s]. `1.7E+38` means "no value".
//! 4. The comment lines (each usually starts with `|`).
//! 5. The samples, 8 per line in 10-character fields, in cm/s².

use std::path::Path;

use crate::error::{parse_err, read_text, Result};
use crate::record::Record;
use crate::units::Unit;

const TEXT_LINES: usize = 11;
const INT_COUNT: usize = 48;
const INT_PER_LINE: usize = 8;
const INT_WIDTH: usize = 10;
const REAL_COUNT: usize = 50;
const REAL_PER_LINE: usize = 5;
const REAL_WIDTH: usize = 15;
const DATA_WIDTH: usize = 10;
const NO_INT: i64 = -32768;
/// Reals at or above this are the "no value" flag (1.7E+38).
const NO_REAL: f64 = 1.0e38;

/// Reads an SMC file; samples are converted from cm/s² to m/s².
pub fn read_smc(path: impl AsRef<Path>) -> Result<Record> {
    let path = path.as_ref();
    parse_smc(&read_text(path)?, path)
}

/// Parses SMC text; `file` names the source in error messages.
pub fn parse_smc(text: &str, file: impl AsRef<Path>) -> Result<Record> {
    let file = file.as_ref();
    let lines: Vec<&str> = text.lines().collect();
    let int_lines = INT_COUNT / INT_PER_LINE;
    let real_lines = REAL_COUNT / REAL_PER_LINE;
    let header_end = TEXT_LINES + int_lines + real_lines;
    if lines.len() < header_end {
        return Err(parse_err(
            file,
            lines.len().max(1),
            format!(
                "file ends inside the header: expected {TEXT_LINES} text, {int_lines} integer and {real_lines} real header lines"
            ),
        ));
    }
    check_type(lines[0]).map_err(|m| parse_err(file, 1, m))?;

    let ints = fixed_block::<i64>(
        &lines,
        TEXT_LINES,
        int_lines,
        INT_PER_LINE,
        INT_WIDTH,
        file,
        "integer",
    )?;
    let reals = fixed_block::<f64>(
        &lines,
        TEXT_LINES + int_lines,
        real_lines,
        REAL_PER_LINE,
        REAL_WIDTH,
        file,
        "real",
    )?;
    let int_line = |k: usize| TEXT_LINES + k / INT_PER_LINE + 1;
    let n_comments = ints[15];
    let npts = ints[16];
    if n_comments == NO_INT || n_comments < 0 {
        return Err(parse_err(
            file,
            int_line(15),
            "integer header entry 16 (comment line count) is missing",
        ));
    }
    if npts == NO_INT || npts <= 0 {
        return Err(parse_err(
            file,
            int_line(16),
            "integer header entry 17 (number of samples) is missing or not positive",
        ));
    }
    let sps = reals[1];
    if !(sps.is_finite() && sps > 0.0 && sps < NO_REAL) {
        let l = TEXT_LINES + int_lines + 1;
        return Err(parse_err(
            file,
            l,
            "real header entry 2 (samples per second) is missing or not positive",
        ));
    }

    let data_start = header_end + n_comments as usize;
    let npts = npts as usize;
    let mut acc = Vec::with_capacity(npts);
    let mut last = data_start;
    for (i, line) in lines.iter().enumerate().skip(data_start) {
        if acc.len() == npts {
            if line.trim().is_empty() {
                continue;
            }
            return Err(parse_err(
                file,
                i + 1,
                format!("more than the {npts} samples announced in the header"),
            ));
        }
        if line.trim().is_empty() {
            continue;
        }
        last = i + 1;
        for field in fields(line, DATA_WIDTH) {
            let f = field.trim();
            if f.is_empty() {
                continue;
            }
            let v: f64 = f.parse().map_err(|_| {
                parse_err(
                    file,
                    i + 1,
                    format!("expected a sample in a {DATA_WIDTH}-character field, found '{f}'"),
                )
            })?;
            if acc.len() == npts {
                return Err(parse_err(
                    file,
                    i + 1,
                    format!("more than the {npts} samples announced in the header"),
                ));
            }
            acc.push(v * Unit::CmPerS2.to_si());
        }
    }
    if acc.len() < npts {
        return Err(parse_err(
            file,
            last.max(1),
            format!("expected {npts} samples as the header says, found only {} before the end of the file", acc.len()),
        ));
    }
    Ok(Record::new(
        describe(&lines, file),
        1.0 / sps,
        acc,
        Unit::CmPerS2,
    ))
}

/// Accepts acceleration data types (code 0, 1 or 2); refuses velocity,
/// displacement and spectra.
fn check_type(first: &str) -> std::result::Result<(), String> {
    let up = first.to_ascii_uppercase();
    let code = up
        .split_whitespace()
        .next()
        .and_then(|t| t.parse::<u32>().ok());
    match code {
        Some(0..=2) if up.contains("ACCELEROGRAM") => Ok(()),
        _ => Err(format!(
            "expected an SMC acceleration header such as '2 CORRECTED ACCELEROGRAM', found '{}'",
            first.trim()
        )),
    }
}

/// Reads `count_lines` lines of `per_line` fixed-width fields.
fn fixed_block<T: std::str::FromStr>(
    lines: &[&str],
    start: usize,
    count_lines: usize,
    per_line: usize,
    width: usize,
    file: &Path,
    what: &str,
) -> Result<Vec<T>> {
    let mut out = Vec::with_capacity(count_lines * per_line);
    for (i, line) in lines.iter().enumerate().skip(start).take(count_lines) {
        let fs: Vec<&str> = fields(line, width).collect();
        if fs.len() < per_line {
            return Err(parse_err(
                file,
                i + 1,
                format!(
                    "expected {per_line} {what} header fields of {width} characters, found {}",
                    fs.len()
                ),
            ));
        }
        for f in fs.into_iter().take(per_line) {
            let f = f.trim();
            out.push(f.parse::<T>().map_err(|_| {
                parse_err(
                    file,
                    i + 1,
                    format!("expected an {what} header value, found '{f}'"),
                )
            })?);
        }
    }
    Ok(out)
}

/// Splits a line into fields of `width` bytes (the last may be shorter).
fn fields(line: &str, width: usize) -> impl Iterator<Item = &str> {
    let line = line.trim_end_matches(['\r', '\n']);
    let n = line.len();
    (0..n.div_ceil(width)).filter_map(move |k| line.get(k * width..((k + 1) * width).min(n)))
}

/// `"<event line>, <station line>"` from the text header, or the file name.
fn describe(lines: &[&str], file: &Path) -> String {
    let parts: Vec<&str> = [lines.get(3), lines.get(5)]
        .into_iter()
        .flatten()
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .collect();
    if parts.is_empty() {
        file.display().to_string()
    } else {
        parts.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny well-formed SMC text with `n` samples announced and `data` lines.
    fn smc(n: i64, sps: &str, data: &[&str]) -> String {
        let mut s = String::from("2 CORRECTED ACCELEROGRAM\n");
        for _ in 1..TEXT_LINES {
            s.push_str("*\n");
        }
        let mut ints = vec![NO_INT; INT_COUNT];
        ints[15] = 1;
        ints[16] = n;
        for row in ints.chunks(INT_PER_LINE) {
            for v in row {
                s.push_str(&format!("{v:>10}"));
            }
            s.push('\n');
        }
        let mut reals = vec!["  1.7000000E+38".to_string(); REAL_COUNT];
        reals[1] = format!("{sps:>15}");
        for row in reals.chunks(REAL_PER_LINE) {
            s.push_str(&row.concat());
            s.push('\n');
        }
        s.push_str("| comment\n");
        for d in data {
            s.push_str(d);
            s.push('\n');
        }
        s
    }

    #[test]
    fn parses_fixed_width_fused_fields() {
        let t = smc(3, "2.0000000E+02", &[" 1.0000E+0-2.0000E+0 3.0000E-1"]);
        let r = parse_smc(&t, "t.smc").unwrap();
        assert_eq!(r.len(), 3);
        assert!((r.dt - 0.005).abs() < 1e-15);
        assert_eq!(r.acc, vec![0.01, -0.02, 0.003]);
        assert_eq!(r.unit_in, Unit::CmPerS2);
    }

    #[test]
    fn errors_name_the_line() {
        let t = smc(4, "2.0000000E+02", &[" 1.0000E+0-2.0000E+0 3.0000E-1"]);
        let e = parse_smc(&t, "short.smc").unwrap_err().to_string();
        assert!(
            e.contains("short.smc:29") && e.contains("expected 4 samples"),
            "{e}"
        );

        let t = smc(3, "2.0000000E+02", &[" 1.0000E+0-2.00x0E+0 3.0000E-1"]);
        let e = parse_smc(&t, "bad.smc").unwrap_err().to_string();
        assert!(e.contains("bad.smc:29") && e.contains("-2.00x0E+0"), "{e}");

        let t = smc(3, "  1.7000000E+38", &[" 1.0000E+0-2.0000E+0 3.0000E-1"]);
        let e = parse_smc(&t, "nosps.smc").unwrap_err().to_string();
        assert!(
            e.contains("nosps.smc:18") && e.contains("samples per second"),
            "{e}"
        );

        let t = smc(-32768, "2.0000000E+02", &[]);
        let e = parse_smc(&t, "non.smc").unwrap_err().to_string();
        assert!(
            e.contains("non.smc:14") && e.contains("number of samples"),
            "{e}"
        );

        let t = smc(3, "2.0", &[]).replace("2 CORRECTED ACCELEROGRAM", "3 VELOCITY");
        let e = parse_smc(&t, "v.smc").unwrap_err().to_string();
        assert!(e.contains("v.smc:1") && e.contains("ACCELEROGRAM"), "{e}");

        let t: String = smc(3, "2.0", &[])
            .lines()
            .take(15)
            .map(|l| format!("{l}\n"))
            .collect();
        let e = parse_smc(&t, "cut.smc").unwrap_err().to_string();
        assert!(
            e.contains("cut.smc:15") && e.contains("inside the header"),
            "{e}"
        );

        let t = smc(3, "2.0", &[]).replacen("    -32768", "     abcde", 1);
        let e = parse_smc(&t, "int.smc").unwrap_err().to_string();
        assert!(e.contains("int.smc:12") && e.contains("abcde"), "{e}");
    }
}
