//! Free-format numeric data blocks: whitespace-separated values, including
//! Fortran-style fields run together (`-0.12E-01-0.34E-01`).

use std::path::Path;

use crate::error::{parse_err, Result};

/// Reads exactly `n` values from `lines[first..]` (0-based index), several per
/// line; errors name the offending 1-based line.
pub(crate) fn parse_values(
    lines: &[&str],
    first: usize,
    n: usize,
    file: &Path,
) -> Result<Vec<f64>> {
    let mut out = Vec::with_capacity(n);
    let mut last_line = first;
    for (i, line) in lines.iter().enumerate().skip(first) {
        let lineno = i + 1;
        for tok in line.split_whitespace() {
            for piece in split_fused(tok) {
                let v: f64 = piece.parse().map_err(|_| {
                    parse_err(file, lineno, format!("expected a number, found '{piece}'"))
                })?;
                if out.len() == n {
                    return Err(parse_err(
                        file,
                        lineno,
                        format!("more than the {n} values announced in the header"),
                    ));
                }
                out.push(v);
            }
        }
        if !line.trim().is_empty() {
            last_line = lineno;
        }
    }
    if out.len() < n {
        return Err(parse_err(
            file,
            last_line.max(1),
            format!(
                "expected {n} values as the header says, found only {} before the end of the file",
                out.len()
            ),
        ));
    }
    Ok(out)
}

/// Splits a token such as `-0.12E-01-0.34E-01` at signs that do not follow an
/// exponent letter; a normal token comes back whole.
pub(crate) fn split_fused(tok: &str) -> Vec<&str> {
    let b = tok.as_bytes();
    let mut parts = Vec::new();
    let mut start = 0;
    for i in 1..b.len() {
        if (b[i] == b'-' || b[i] == b'+') && !matches!(b[i - 1], b'e' | b'E' | b'd' | b'D') {
            parts.push(&tok[start..i]);
            start = i;
        }
    }
    parts.push(&tok[start..]);
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fused_fields() {
        assert_eq!(
            split_fused("-0.12E-01-0.34E+01"),
            vec!["-0.12E-01", "-0.34E+01"]
        );
        assert_eq!(split_fused("1.5"), vec!["1.5"]);
        assert_eq!(split_fused("2.3E-2-1.6E-2"), vec!["2.3E-2", "-1.6E-2"]);
    }
}
