//! CSV output: whole tables written atomically, and appending history files flushed periodically.
//!
//! Numbers use the shortest text that parses back to the same `f64` (plain decimals
//! for moderate magnitudes, exponent notation such as `1.5e-7` otherwise); NaN and
//! infinities appear as `NaN`, `inf`, `-inf`. Header names are quoted only when they
//! contain a comma, a quote or a line break.

use crate::atomic::{write_atomic, AtomicFile};
use crate::error::WriteError;
use crate::text::fmt_f64;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn header_line(header: &[&str]) -> String {
    let cells: Vec<String> = header
        .iter()
        .map(|h| {
            if h.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", h.replace('"', "\"\""))
            } else {
                h.to_string()
            }
        })
        .collect();
    cells.join(",") + "\n"
}

fn row_line(row: &[f64], out: &mut String) {
    out.clear();
    for (k, v) in row.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        out.push_str(&fmt_f64(*v));
    }
    out.push('\n');
}

/// Writes a CSV table (header line, then one line per row) atomically.
/// Every row must have as many values as the header has names.
pub fn write_csv<R: AsRef<[f64]>>(
    path: impl AsRef<Path>,
    header: &[&str],
    rows: &[R],
) -> Result<(), WriteError> {
    let path = path.as_ref();
    if let Some((i, r)) = rows
        .iter()
        .enumerate()
        .find(|(_, r)| r.as_ref().len() != header.len())
    {
        return Err(WriteError::invalid(
            path,
            format!(
                "row {i} has {} values for {} columns",
                r.as_ref().len(),
                header.len()
            ),
        ));
    }
    let mut f = AtomicFile::create(path)?;
    let io = |e| WriteError::io(path, e);
    f.write_all(header_line(header).as_bytes()).map_err(io)?;
    let mut line = String::new();
    for r in rows {
        row_line(r.as_ref(), &mut line);
        f.write_all(line.as_bytes()).map_err(io)?;
    }
    f.commit()
}

/// An appending CSV writer for time histories of long runs.
///
/// The file (with its header) is created atomically; rows are then appended
/// through a buffer that is flushed to the operating system every
/// `flush_every` rows or `flush_interval` of wall time, whichever comes first, and
/// on [`HistoryWriter::flush`] and drop. A crash loses at most the rows since
/// the last flush; the file then ends with complete lines except possibly the last.
pub struct HistoryWriter {
    path: PathBuf,
    columns: usize,
    out: BufWriter<File>,
    line: String,
    pending: usize,
    last_flush: Instant,
    /// Flush after this many buffered rows (default 1000).
    pub flush_every: usize,
    /// Flush when this much time has passed since the last flush (default 10 s).
    pub flush_interval: Duration,
}

impl HistoryWriter {
    /// Creates (or replaces) the file with the header line and opens it for appending.
    pub fn create(path: impl AsRef<Path>, header: &[&str]) -> Result<Self, WriteError> {
        let path = path.as_ref();
        write_atomic(path, header_line(header).as_bytes())?;
        Self::open(path, header.len())
    }

    /// Continues an existing history (a resumed run) after checking that its first
    /// line is exactly `header`; creates the file if it does not exist.
    pub fn append(path: impl AsRef<Path>, header: &[&str]) -> Result<Self, WriteError> {
        let path = path.as_ref();
        let file = match File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Self::create(path, header)
            }
            Err(e) => return Err(WriteError::io(path, e)),
        };
        let mut first = String::new();
        BufReader::new(file)
            .read_line(&mut first)
            .map_err(|e| WriteError::io(path, e))?;
        let want = header_line(header);
        if first != want {
            return Err(WriteError::invalid(
                path,
                format!(
                    "existing header {:?} differs from {:?}",
                    first.trim_end(),
                    want.trim_end()
                ),
            ));
        }
        Self::open(path, header.len())
    }

    fn open(path: &Path, columns: usize) -> Result<Self, WriteError> {
        let f = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| WriteError::io(path, e))?;
        Ok(HistoryWriter {
            path: path.to_path_buf(),
            columns,
            out: BufWriter::with_capacity(1 << 16, f),
            line: String::new(),
            pending: 0,
            last_flush: Instant::now(),
            flush_every: 1000,
            flush_interval: Duration::from_secs(10),
        })
    }

    /// Appends one row; it must have one value per header column.
    pub fn push(&mut self, row: &[f64]) -> Result<(), WriteError> {
        if row.len() != self.columns {
            return Err(WriteError::invalid(
                &self.path,
                format!(
                    "history row has {} values for {} columns",
                    row.len(),
                    self.columns
                ),
            ));
        }
        row_line(row, &mut self.line);
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| WriteError::io(&self.path, e))?;
        self.pending += 1;
        if self.pending >= self.flush_every || self.last_flush.elapsed() >= self.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Hands buffered rows to the operating system.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.out
            .flush()
            .map_err(|e| WriteError::io(&self.path, e))?;
        self.pending = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Flushes and fsyncs, so the rows so far survive a power loss (for checkpoints).
    pub fn sync(&mut self) -> Result<(), WriteError> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_data()
            .map_err(|e| WriteError::io(&self.path, e))
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for HistoryWriter {
    fn drop(&mut self) {
        let _ = self.out.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::temp_dir;

    #[test]
    fn table_roundtrips_values() {
        let d = temp_dir("csv");
        let p = d.join("t.csv");
        let rows = vec![[0.0, 1.0 / 3.0, -2.5e-12], [1e20, f64::NAN, 7.0]];
        write_csv(&p, &["t_s", "x, m", "say \"hi\""], &rows).unwrap();
        let s = std::fs::read_to_string(&p).unwrap();
        let mut lines = s.lines();
        assert_eq!(lines.next().unwrap(), "t_s,\"x, m\",\"say \"\"hi\"\"\"");
        assert_eq!(lines.next().unwrap(), "0,0.3333333333333333,-2.5e-12");
        assert_eq!(lines.next().unwrap(), "1e20,NaN,7");
        assert!(write_csv(&p, &["a"], &[vec![1.0, 2.0]]).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn history_flushes_and_resumes() {
        let d = temp_dir("hist");
        let p = d.join("h.csv");
        {
            let mut h = HistoryWriter::create(&p, &["t", "e"]).unwrap();
            h.flush_every = 2;
            h.push(&[0.0, 1.0]).unwrap();
            assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,e\n");
            h.push(&[0.5, 2.0]).unwrap();
            assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,e\n0,1\n0.5,2\n");
            h.push(&[1.0, 3.0]).unwrap();
            assert!(h.push(&[1.0]).is_err());
        }
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "t,e\n0,1\n0.5,2\n1,3\n"
        );
        {
            let mut h = HistoryWriter::append(&p, &["t", "e"]).unwrap();
            h.push(&[1.5, 4.0]).unwrap();
            h.sync().unwrap();
        }
        assert!(std::fs::read_to_string(&p)
            .unwrap()
            .ends_with("1,3\n1.5,4\n"));
        assert!(HistoryWriter::append(&p, &["t", "x"]).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
