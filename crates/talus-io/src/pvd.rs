//! ParaView `.pvd` collections: a time series index rewritten atomically after each new entry.

use crate::atomic::write_atomic;
use crate::error::WriteError;
use crate::text::fmt_f64;
use crate::vtk::xml_escape;
use std::path::{Path, PathBuf};

/// One data set of a collection.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// Simulation time (s).
    pub time: f64,
    /// Part number, to show several files (balls, walls) at one time step; 0 by default.
    pub part: u32,
    /// The data file, relative to the `.pvd` file's directory (use `/` separators).
    pub file: String,
}

/// Keeps the entries of a `.pvd` file and rewrites it atomically on every [`PvdWriter::add`],
/// so ParaView can open the series at any moment of a run.
#[derive(Debug, Clone)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl PvdWriter {
    /// A collection at `path` with no entries; nothing is written until the first `add`.
    pub fn new(path: impl AsRef<Path>) -> Self {
        Self::with_entries(path, Vec::new())
    }

    /// A collection that continues from earlier entries (for a resumed run).
    pub fn with_entries(path: impl AsRef<Path>, entries: Vec<PvdEntry>) -> Self {
        PvdWriter {
            path: path.as_ref().to_path_buf(),
            entries,
        }
    }

    /// The `.pvd` path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The entries so far, in the order added.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Appends `(time, file)` as part 0 and rewrites the index.
    pub fn add(&mut self, time: f64, file: impl Into<String>) -> Result<(), WriteError> {
        self.add_part(time, 0, file)
    }

    /// Appends `(time, part, file)` and rewrites the index.
    pub fn add_part(
        &mut self,
        time: f64,
        part: u32,
        file: impl Into<String>,
    ) -> Result<(), WriteError> {
        if !time.is_finite() {
            return Err(WriteError::invalid(
                &self.path,
                format!("time step {time} is not finite"),
            ));
        }
        self.entries.push(PvdEntry {
            time,
            part,
            file: file.into(),
        });
        let r = self.write();
        if r.is_err() {
            self.entries.pop();
        }
        r
    }

    /// Writes the index with the current entries.
    pub fn write(&self) -> Result<(), WriteError> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for e in &self.entries {
            s.push_str(&format!(
                "    <DataSet timestep=\"{}\" group=\"\" part=\"{}\" file=\"{}\"/>\n",
                fmt_f64(e.time),
                e.part,
                xml_escape(&e.file)
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(&self.path, s.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::tests::temp_dir;

    #[test]
    fn each_add_rewrites_the_index() {
        let d = temp_dir("pvd");
        let p = d.join("balls.pvd");
        let mut w = PvdWriter::new(&p);
        w.add(0.0, "balls_0000.vtu").unwrap();
        let one = std::fs::read_to_string(&p).unwrap();
        assert_eq!(one.matches("<DataSet").count(), 1);
        w.add(0.25, "balls_0001.vtu").unwrap();
        w.add_part(0.25, 1, "walls & co_0001.vtp").unwrap();
        let s = std::fs::read_to_string(&p).unwrap();
        assert_eq!(s.matches("<DataSet").count(), 3);
        assert!(
            s.contains("timestep=\"0.25\" group=\"\" part=\"1\" file=\"walls &amp; co_0001.vtp\"")
        );
        assert!(w.add(f64::NAN, "x").is_err());
        assert_eq!(w.entries().len(), 3);
        let w2 = PvdWriter::with_entries(&p, w.entries().to_vec());
        w2.write().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), s);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
