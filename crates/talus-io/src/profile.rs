//! 2D profile reader: one `x,y` point per line, optional header line, `#` comments.
//!
//! Fields may be separated by a comma, a semicolon, a tab or spaces. A first data
//! line that does not parse as two numbers is taken as a header; any later line
//! that does not is an error. At least two points are required.

use crate::error::{read_text, Location, ReadError};
use crate::text::{data_lines, parse_f64};
use std::path::Path;

/// Reads a profile CSV into points `[x, y]` (file units, metres for talus).
pub fn read_profile_csv(path: impl AsRef<Path>) -> Result<Vec<[f64; 2]>, ReadError> {
    let path = path.as_ref();
    parse_profile_csv(&read_text(path)?, path)
}

fn fields(line: &str) -> Vec<&str> {
    if line.contains([',', ';', '\t']) {
        line.split([',', ';', '\t']).map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Parses profile CSV text; `name` is used in errors.
pub fn parse_profile_csv(text: &str, name: impl AsRef<Path>) -> Result<Vec<[f64; 2]>, ReadError> {
    let name = name.as_ref();
    let mut pts = Vec::new();
    for (k, (line, l)) in data_lines(text, '#').enumerate() {
        let f = fields(l);
        if k == 0 && (f.len() != 2 || f.iter().any(|t| t.parse::<f64>().is_err())) {
            continue; // header
        }
        if f.len() != 2 {
            return Err(ReadError::syntax(
                name,
                Location::Line(line),
                format!("2 columns `x,y`, not {}", f.len()),
                l,
            ));
        }
        pts.push([
            parse_f64(name, line, f[0], "x")?,
            parse_f64(name, line, f[1], "y")?,
        ]);
    }
    if pts.len() < 2 {
        return Err(ReadError::syntax(
            name,
            Location::End,
            "at least 2 profile points",
            format!("{} points", pts.len()),
        ));
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_comments_and_separators() {
        let t = "# slope profile\nx_m, y_m\n0,10\n 5.5 ; 8 # inline\n\n1e1\t-2\n20 0\n";
        let p = parse_profile_csv(t, "p.csv").unwrap();
        assert_eq!(p, vec![[0.0, 10.0], [5.5, 8.0], [10.0, -2.0], [20.0, 0.0]]);
        assert_eq!(parse_profile_csv("0,0\n1,1\n", "p.csv").unwrap().len(), 2);
    }

    #[test]
    fn errors_name_line_and_columns() {
        let e = parse_profile_csv("x,y\n0,0\n1,2,3\n", "p.csv").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(3)));
        assert!(e.to_string().contains("2 columns"), "{e}");
        let e = parse_profile_csv("x,y\n0,0\n1,abc\n", "p.csv").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("for y"),
            "{e}"
        );
        let e = parse_profile_csv("x,y\n0,0\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("at least 2"), "{e}");
        let e = parse_profile_csv("0,0\n1,1\nx,y\n", "p.csv").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(3)));
    }

    #[test]
    fn garbage_never_panics() {
        let src = b"x,y\n0,10\n5.5;8\n1e1\t-2\n";
        for n in 0..src.len() {
            let _ = parse_profile_csv(&String::from_utf8_lossy(&src[..n]), "t.csv");
        }
        let _ = parse_profile_csv("\u{0}\u{ff}\u{1234},,,,\n;;;", "g.csv");
    }
}
