//! Ball text files: `x y z r [vx vy vz wx wy wz]` (3D) or `x y r [vx vy w]` (2D) per line, `#` comments.
//!
//! Every data line of a file must have the same number of columns: the short
//! form (position and radius) or the long form (with velocity and spin).
//! Units are the file's (talus: m, m/s, rad/s).

use crate::atomic::AtomicFile;
use crate::error::{read_text, Location, ReadError, WriteError};
use crate::text::{data_lines, fmt_f64, parse_f64};
use std::io::Write;
use std::path::Path;

/// Balls read from (or written to) a ball text file, as parallel arrays.
///
/// `V` is the vector type (`[f64; 3]` or `[f64; 2]`) and `W` the spin type
/// (`[f64; 3]` in 3D, a scalar `f64` about z in 2D).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BallRecords<V, W> {
    /// Centres.
    pub pos: Vec<V>,
    /// Radii (positive).
    pub radius: Vec<f64>,
    /// Translational velocities, when the file has them.
    pub vel: Option<Vec<V>>,
    /// Angular velocities, when the file has them.
    pub spin: Option<Vec<W>>,
}

/// 3D balls: `x y z r [vx vy vz wx wy wz]`.
pub type BallRecords3 = BallRecords<[f64; 3], [f64; 3]>;
/// 2D balls: `x y r [vx vy w]`.
pub type BallRecords2 = BallRecords<[f64; 2], f64>;

impl<V, W> BallRecords<V, W> {
    /// Number of balls.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// Whether there are no balls.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// Reads a 3D ball file (4 or 10 columns).
pub fn read_balls_3d(path: impl AsRef<Path>) -> Result<BallRecords3, ReadError> {
    let path = path.as_ref();
    parse_balls_3d(&read_text(path)?, path)
}

/// Reads a 2D ball file (3 or 6 columns).
pub fn read_balls_2d(path: impl AsRef<Path>) -> Result<BallRecords2, ReadError> {
    let path = path.as_ref();
    parse_balls_2d(&read_text(path)?, path)
}

/// Parses 3D ball text; `name` is used in errors.
pub fn parse_balls_3d(text: &str, name: impl AsRef<Path>) -> Result<BallRecords3, ReadError> {
    parse_generic::<4, 10>(
        text,
        name.as_ref(),
        &["x", "y", "z", "r", "vx", "vy", "vz", "wx", "wy", "wz"],
    )
    .map(|(rows, long)| {
        let mut b = BallRecords3 {
            pos: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
            radius: rows.iter().map(|r| r[3]).collect(),
            ..Default::default()
        };
        if long {
            b.vel = Some(rows.iter().map(|r| [r[4], r[5], r[6]]).collect());
            b.spin = Some(rows.iter().map(|r| [r[7], r[8], r[9]]).collect());
        }
        b
    })
}

/// Parses 2D ball text; `name` is used in errors.
pub fn parse_balls_2d(text: &str, name: impl AsRef<Path>) -> Result<BallRecords2, ReadError> {
    parse_generic::<3, 6>(text, name.as_ref(), &["x", "y", "r", "vx", "vy", "w"]).map(
        |(rows, long)| {
            let mut b = BallRecords2 {
                pos: rows.iter().map(|r| [r[0], r[1]]).collect(),
                radius: rows.iter().map(|r| r[2]).collect(),
                ..Default::default()
            };
            if long {
                b.vel = Some(rows.iter().map(|r| [r[3], r[4]]).collect());
                b.spin = Some(rows.iter().map(|r| r[5]).collect());
            }
            b
        },
    )
}

/// Rows of `LONG` numbers (short rows padded with zeros) and whether the file uses the long form.
fn parse_generic<const SHORT: usize, const LONG: usize>(
    text: &str,
    name: &Path,
    cols: &[&str; LONG],
) -> Result<(Vec<[f64; LONG]>, bool), ReadError> {
    let mut rows = Vec::new();
    let mut width: Option<(usize, usize)> = None; // (columns, line that set them)
    for (line, l) in data_lines(text, '#') {
        let toks: Vec<&str> = l.split_whitespace().collect();
        let n = toks.len();
        match width {
            None if n == SHORT || n == LONG => width = Some((n, line)),
            None => {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    format!(
                        "{SHORT} columns `{}` or {LONG} columns `{}`",
                        cols[..SHORT].join(" "),
                        cols.join(" ")
                    ),
                    format!("{n} columns"),
                ))
            }
            Some((w, first)) if w != n => {
                return Err(ReadError::syntax(
                    name,
                    Location::Line(line),
                    format!("{w} columns, as on line {first}"),
                    format!("{n} columns"),
                ))
            }
            Some(_) => {}
        }
        let mut row = [0.0; LONG];
        for (k, t) in toks.iter().enumerate() {
            // The column's description is formatted only for an error, not for every number.
            row[k] = match t.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => parse_f64(name, line, t, &format!("column {} ({})", k + 1, cols[k]))?,
            };
        }
        let r = row[SHORT - 1];
        if r <= 0.0 {
            return Err(ReadError::syntax(
                name,
                Location::Line(line),
                format!("a positive radius in column {SHORT}"),
                toks[SHORT - 1],
            ));
        }
        rows.push(row);
    }
    Ok((rows, width.is_some_and(|(w, _)| w == LONG)))
}

fn check_lengths(
    path: &Path,
    n: usize,
    vel: Option<usize>,
    spin: Option<usize>,
    radius: usize,
) -> Result<bool, WriteError> {
    if radius != n {
        return Err(WriteError::invalid(
            path,
            format!("{radius} radii for {n} balls"),
        ));
    }
    match (vel, spin) {
        (None, None) => Ok(false),
        (Some(v), Some(s)) if v == n && s == n => Ok(true),
        (Some(v), Some(s)) => Err(WriteError::invalid(
            path,
            format!("{v} velocities and {s} spins for {n} balls"),
        )),
        _ => Err(WriteError::invalid(
            path,
            "velocity and spin must both be given or both absent",
        )),
    }
}

/// Writes a 3D ball file atomically (values parse back exactly); `comment` lines go first, prefixed by `# `.
pub fn write_balls_3d(
    path: impl AsRef<Path>,
    b: &BallRecords3,
    comment: &str,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let long = check_lengths(
        path,
        b.pos.len(),
        b.vel.as_ref().map(Vec::len),
        b.spin.as_ref().map(Vec::len),
        b.radius.len(),
    )?;
    write_rows(
        path,
        comment,
        "x y z r",
        "vx vy vz wx wy wz",
        long,
        b.pos.len(),
        |i, row| {
            row.extend(b.pos[i]);
            row.push(b.radius[i]);
            if let (Some(v), Some(w)) = (&b.vel, &b.spin) {
                row.extend(v[i]);
                row.extend(w[i]);
            }
        },
    )
}

/// Writes a 2D ball file atomically (values parse back exactly); `comment` lines go first, prefixed by `# `.
pub fn write_balls_2d(
    path: impl AsRef<Path>,
    b: &BallRecords2,
    comment: &str,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    let long = check_lengths(
        path,
        b.pos.len(),
        b.vel.as_ref().map(Vec::len),
        b.spin.as_ref().map(Vec::len),
        b.radius.len(),
    )?;
    write_rows(
        path,
        comment,
        "x y r",
        "vx vy w",
        long,
        b.pos.len(),
        |i, row| {
            row.extend(b.pos[i]);
            row.push(b.radius[i]);
            if let (Some(v), Some(w)) = (&b.vel, &b.spin) {
                row.extend(v[i]);
                row.push(w[i]);
            }
        },
    )
}

fn write_rows(
    path: &Path,
    comment: &str,
    short: &str,
    extra: &str,
    long: bool,
    n: usize,
    fill: impl Fn(usize, &mut Vec<f64>),
) -> Result<(), WriteError> {
    let mut f = AtomicFile::create(path)?;
    let io = |e| WriteError::io(path, e);
    for c in comment.lines() {
        writeln!(f, "# {c}").map_err(io)?;
    }
    if long {
        writeln!(f, "# {short} {extra}").map_err(io)?;
    } else {
        writeln!(f, "# {short}").map_err(io)?;
    }
    let mut row = Vec::with_capacity(10);
    let mut line = String::new();
    for i in 0..n {
        row.clear();
        fill(i, &mut row);
        line.clear();
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                line.push(' ');
            }
            line.push_str(&fmt_f64(*v));
        }
        line.push('\n');
        f.write_all(line.as_bytes()).map_err(io)?;
    }
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::temp_dir;

    #[test]
    fn short_and_long_forms() {
        let b = parse_balls_3d("# x y z r\n0 0 0 0.5\n1 2 3 0.25 # note\n", "b.xyz").unwrap();
        assert_eq!(b.len(), 2);
        assert_eq!(b.pos[1], [1.0, 2.0, 3.0]);
        assert_eq!(b.radius, vec![0.5, 0.25]);
        assert!(b.vel.is_none() && b.spin.is_none());
        let b = parse_balls_3d("1 2 3 0.1 4 5 6 7 8 9\n", "b.xyz").unwrap();
        assert_eq!(b.vel.unwrap()[0], [4.0, 5.0, 6.0]);
        assert_eq!(b.spin.unwrap()[0], [7.0, 8.0, 9.0]);
        let b = parse_balls_2d("1 2 0.1 4 5 6\n", "b.xy").unwrap();
        assert_eq!(
            (b.pos[0], b.vel.unwrap()[0], b.spin.unwrap()[0]),
            ([1.0, 2.0], [4.0, 5.0], 6.0)
        );
        assert!(parse_balls_2d("", "e.xy").unwrap().is_empty());
    }

    #[test]
    fn errors_name_line_and_columns() {
        let e = parse_balls_3d("0 0 0 1\n0 0 0 1 2\n", "b.xyz").unwrap_err();
        assert_eq!(e.location(), Some(Location::Line(2)));
        assert!(
            e.to_string().contains("4 columns, as on line 1")
                && e.to_string().contains("5 columns"),
            "{e}"
        );
        let e = parse_balls_2d("# c\n1 2 3 4\n", "b.xy").unwrap_err();
        assert!(
            e.to_string()
                .contains("line 2: expected 3 columns `x y r` or 6 columns"),
            "{e}"
        );
        let e = parse_balls_3d("0 0 0 1\n0 0 q 1\n", "b.xyz").unwrap_err();
        assert!(e.to_string().contains("column 3 (z)"), "{e}");
        let e = parse_balls_3d("0 0 0 -1\n", "b.xyz").unwrap_err();
        assert!(e.to_string().contains("positive radius"), "{e}");
    }

    #[test]
    fn writers_roundtrip_exactly() {
        let d = temp_dir("balls");
        let b3 = BallRecords3 {
            pos: vec![[0.1, -2e-7, 1e30], [1.0 / 3.0, 2.0, 3.0]],
            radius: vec![0.005, 0.01],
            vel: Some(vec![[1.0, 2.0, 3.0], [0.0, -0.0, 5.5]]),
            spin: Some(vec![[0.0; 3], [9.0, 8.0, 7.0]]),
        };
        write_balls_3d(d.join("b.xyz"), &b3, "two balls\nfor a test").unwrap();
        assert_eq!(read_balls_3d(d.join("b.xyz")).unwrap(), b3);
        let b2 = BallRecords2 {
            pos: vec![[0.5, 0.25]],
            radius: vec![0.125],
            vel: None,
            spin: None,
        };
        write_balls_2d(d.join("b.xy"), &b2, "").unwrap();
        assert_eq!(read_balls_2d(d.join("b.xy")).unwrap(), b2);
        let bad = BallRecords2 {
            radius: vec![],
            ..b2
        };
        assert!(write_balls_2d(d.join("c.xy"), &bad, "").is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn garbage_never_panics() {
        let src = b"0 0 0 0.5\n1 2 3 0.25 1 2 3 4 5 6\n";
        for n in 0..src.len() {
            let t = String::from_utf8_lossy(&src[..n]);
            let _ = parse_balls_3d(&t, "t.xyz");
            let _ = parse_balls_2d(&t, "t.xy");
        }
    }
}
