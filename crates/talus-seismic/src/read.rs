//! Reads any supported record file, choosing the reader from the extension.

use std::path::Path;

use crate::columns::{read_columns, ColumnsOptions};
use crate::error::{Result, SeismicError};
use crate::reader_at2::read_at2;
use crate::reader_smc::read_smc;
use crate::record::Record;
use crate::units::Unit;

/// File formats of acceleration records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PEER NGA `.AT2` (one component).
    At2,
    /// USGS `.smc` (one component).
    Smc,
    /// Plain text columns (one to three components).
    Columns,
}

impl Format {
    /// `.AT2` → AT2, `.smc` → SMC (case-insensitive), anything else → columns.
    pub fn from_path(path: &Path) -> Format {
        match path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .as_deref()
        {
            Some("at2") => Format::At2,
            Some("smc") => Format::Smc,
            _ => Format::Columns,
        }
    }
}

/// Options for [`read_record_file`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadOptions {
    /// Unit of the values. For columns it is required (G if `None`); for AT2 and
    /// SMC it overrides the unit the header states.
    pub unit: Option<Unit>,
    /// Interval [s] for single-column files.
    pub dt: Option<f64>,
}

/// Reads a record file of any supported format; one record per component.
pub fn read_record_file(path: impl AsRef<Path>, opts: ReadOptions) -> Result<Vec<Record>> {
    let path = path.as_ref();
    let mut recs = match Format::from_path(path) {
        Format::At2 => vec![read_at2(path)?],
        Format::Smc => vec![read_smc(path)?],
        Format::Columns => {
            return read_columns(
                path,
                ColumnsOptions {
                    unit: opts.unit.unwrap_or(Unit::G),
                    dt: opts.dt,
                },
            )
        }
    };
    if let Some(u) = opts.unit {
        for r in &mut recs {
            let k = u.to_si() / r.unit_in.to_si();
            r.acc.iter_mut().for_each(|a| *a *= k);
            r.unit_in = u;
        }
    }
    Ok(recs)
}

/// Reads one component (1-based `component`) of a record file.
pub fn read_component(
    path: impl AsRef<Path>,
    opts: ReadOptions,
    component: usize,
) -> Result<Record> {
    let path = path.as_ref();
    let mut recs = read_record_file(path, opts)?;
    let n = recs.len();
    if component == 0 || component > n {
        return Err(SeismicError::Invalid(format!(
            "{}: component {component} requested, the file has {n} (numbered from 1)",
            path.display()
        )));
    }
    Ok(recs.swap_remove(component - 1))
}
