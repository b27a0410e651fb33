//! Reader for plain-text column files: `time a1 [a2 [a3]]`, or one column of
//! accelerations with a given interval.
//!
//! Values may be separated by spaces, tabs, commas or semicolons. `#` starts a
//! comment (whole line or trailing). The first non-comment line may be a header
//! of column names (no numeric field at all); it is skipped. With two or more
//! columns the first is time [s], which must be uniformly spaced (to 1e-6 of the
//! interval); with one column the interval must be given.

use std::path::Path;

use crate::error::{parse_err, read_text, Result, SeismicError};
use crate::record::Record;
use crate::units::Unit;

/// Relative tolerance on the spacing of the time column.
const DT_TOL: f64 = 1e-6;

/// How to read a column file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnsOptions {
    /// Unit of the acceleration columns.
    pub unit: Unit,
    /// Interval [s] for a single-column file; with a time column, if given, it
    /// must agree with the time column.
    pub dt: Option<f64>,
}

/// Reads a column file: one record per acceleration column, in m/s².
pub fn read_columns(path: impl AsRef<Path>, opts: ColumnsOptions) -> Result<Vec<Record>> {
    let path = path.as_ref();
    parse_columns(&read_text(path)?, path, opts)
}

/// Parses column text; `file` names the source in error messages.
pub fn parse_columns(
    text: &str,
    file: impl AsRef<Path>,
    opts: ColumnsOptions,
) -> Result<Vec<Record>> {
    let file = file.as_ref();
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut ncol = None;
    let mut seen_content = false;
    for (i, raw) in text.lines().enumerate() {
        let lineno = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let toks: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
            .filter(|t| !t.is_empty())
            .collect();
        let parsed: Vec<Option<f64>> = toks.iter().map(|t| t.parse::<f64>().ok()).collect();
        if !seen_content && parsed.iter().all(|p| p.is_none()) {
            seen_content = true; // a header of column names
            continue;
        }
        seen_content = true;
        let mut vals = Vec::with_capacity(toks.len());
        for (t, p) in toks.iter().zip(&parsed) {
            match p {
                Some(v) if v.is_finite() => vals.push(*v),
                _ => {
                    return Err(parse_err(
                        file,
                        lineno,
                        format!("expected a number, found '{t}'"),
                    ))
                }
            }
        }
        match ncol {
            None => {
                if vals.len() > 4 {
                    return Err(parse_err(
                        file,
                        lineno,
                        format!(
                            "expected 1 to 4 columns (time + up to 3 components), found {}",
                            vals.len()
                        ),
                    ));
                }
                ncol = Some(vals.len());
            }
            Some(n) if n != vals.len() => {
                return Err(parse_err(
                    file,
                    lineno,
                    format!(
                        "expected {n} columns like the first data line, found {}",
                        vals.len()
                    ),
                ))
            }
            _ => {}
        }
        rows.push((lineno, vals));
    }
    let Some(ncol) = ncol else {
        return Err(parse_err(
            file,
            text.lines().count().max(1),
            "no data lines found",
        ));
    };
    if rows.len() < 2 {
        return Err(parse_err(file, rows[0].0, "expected at least 2 data lines"));
    }
    let k = opts.unit.to_si();
    let name = file
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    if ncol == 1 {
        let dt = opts.dt.ok_or_else(|| {
            SeismicError::Invalid(format!(
                "{}: a single-column file needs the time step (dt) to be given",
                file.display()
            ))
        })?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SeismicError::Invalid(format!(
                "time step {dt} s is not positive"
            )));
        }
        let acc = rows.iter().map(|(_, v)| v[0] * k).collect();
        return Ok(vec![Record::new(name, dt, acc, opts.unit)]);
    }
    let dt = check_time(&rows, file)?;
    if let Some(given) = opts.dt {
        if ((given - dt) / dt).abs() > DT_TOL * 1e3 {
            return Err(SeismicError::Invalid(format!(
                "{}: given dt {given} s disagrees with the time column ({dt} s)",
                file.display()
            )));
        }
    }
    Ok((1..ncol)
        .map(|c| {
            let acc = rows.iter().map(|(_, v)| v[c] * k).collect();
            Record::new(format!("{name} column {}", c + 1), dt, acc, opts.unit)
        })
        .collect())
}

/// Interval of the time column; errors name the first line off the uniform grid.
fn check_time(rows: &[(usize, Vec<f64>)], file: &Path) -> Result<f64> {
    let t0 = rows[0].1[0];
    let n = rows.len();
    let dt = (rows[n - 1].1[0] - t0) / (n - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(parse_err(file, rows[n - 1].0, "time column must increase"));
    }
    for (k, (lineno, v)) in rows.iter().enumerate() {
        let expect = t0 + k as f64 * dt;
        if (v[0] - expect).abs() > DT_TOL * dt.max(1e-300) + 1e-12 * expect.abs() {
            return Err(parse_err(
                file,
                *lineno,
                format!(
                    "expected time {expect} s (uniform step {dt} s), found {}",
                    v[0]
                ),
            ));
        }
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: ColumnsOptions = ColumnsOptions {
        unit: Unit::G,
        dt: None,
    };

    #[test]
    fn time_and_three_components() {
        let t = "# a test\ntime ew ns ud\n0.00, 0.1, 0.2, 0.3\n0.01, 0.4, 0.5, 0.6 # trailing\n\n0.02 0.7 0.8 0.9\n";
        let r = parse_columns(t, "m.txt", G).unwrap();
        assert_eq!(r.len(), 3);
        assert!((r[0].dt - 0.01).abs() < 1e-15);
        assert!((r[2].acc[2] - 0.9 * 9.80665).abs() < 1e-12);
    }

    #[test]
    fn single_column_needs_dt() {
        let t = "1\n2\n3\n";
        assert!(parse_columns(t, "s.txt", G)
            .unwrap_err()
            .to_string()
            .contains("dt"));
        let o = ColumnsOptions {
            unit: Unit::MPerS2,
            dt: Some(0.02),
        };
        let r = parse_columns(t, "s.txt", o).unwrap();
        assert_eq!(r[0].acc, vec![1.0, 2.0, 3.0]);
        assert_eq!(r[0].dt, 0.02);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_columns("0 1\n0.01 2\n0.02 x\n", "a.txt", G)
            .unwrap_err()
            .to_string();
        assert!(e.contains("a.txt:3") && e.contains("'x'"), "{e}");
        let e = parse_columns("0 1\n0.01 2 3\n", "b.txt", G)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("b.txt:2") && e.contains("expected 2 columns"),
            "{e}"
        );
        let e = parse_columns("0 1\n0.01 2\n0.025 3\n0.03 4\n", "c.txt", G)
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.txt:3") && e.contains("uniform"), "{e}");
        let e = parse_columns("# only\n", "d.txt", G)
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.txt:1") && e.contains("no data"), "{e}");
    }
}
