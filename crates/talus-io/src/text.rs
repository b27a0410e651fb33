//! Small shared helpers for line-oriented text parsing.

use crate::error::{Location, ReadError};
use std::path::Path;

/// Lines of `text` with 1-based numbers, comments after `comment` removed and whitespace trimmed;
/// blank lines are skipped.
pub(crate) fn data_lines<'a>(
    text: &'a str,
    comment: char,
) -> impl Iterator<Item = (usize, &'a str)> + 'a {
    text.lines().enumerate().filter_map(move |(i, line)| {
        let line = match line.find(comment) {
            Some(k) => &line[..k],
            None => line,
        };
        let line = line.trim();
        (!line.is_empty()).then_some((i + 1, line))
    })
}

/// Parses a finite `f64`, or names what was expected.
pub(crate) fn parse_f64(
    path: &Path,
    line: usize,
    token: &str,
    what: &str,
) -> Result<f64, ReadError> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ReadError::syntax(
            path,
            Location::Line(line),
            format!("a finite number for {what}"),
            token,
        )),
    }
}

/// Formats an `f64` so that it parses back to the same value, in the shortest form:
/// plain decimals for moderate magnitudes, exponent notation otherwise.
pub(crate) fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmt_roundtrips() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -2.5e-300,
            1e300,
            123456.789,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0 / 3.0,
        ] {
            let s = fmt_f64(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
            assert!(s.len() < 30, "{s}");
        }
        assert_eq!(fmt_f64(f64::NAN), "NaN");
    }

    #[test]
    fn data_lines_strips_comments() {
        let v: Vec<_> = data_lines("a # c\n\n  # only\n b \n", '#').collect();
        assert_eq!(v, vec![(1, "a"), (4, "b")]);
    }
}
