//! Scaling a record to a target peak ground acceleration.

use std::fmt;

use crate::error::{Result, SeismicError};
use crate::record::Record;

/// What scaling did to one record.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleReport {
    /// Record name.
    pub label: String,
    /// Factor applied.
    pub factor: f64,
    /// Peak acceleration before / after [m/s²].
    pub pga: (f64, f64),
}

impl fmt::Display for ScaleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "scale {}: x{:.6}, PGA {:.4} -> {:.4} m/s2",
            self.label, self.factor, self.pga.0, self.pga.1
        )
    }
}

/// Multiplies the record so that its peak absolute acceleration is `target` [m/s²].
pub fn scale_to_pga(rec: &mut Record, target: f64) -> Result<ScaleReport> {
    if !(target.is_finite() && target > 0.0) {
        return Err(SeismicError::Invalid(format!(
            "target PGA {target} m/s2 is not positive"
        )));
    }
    let before = rec.pga();
    if before == 0.0 {
        return Err(SeismicError::Invalid(format!(
            "record '{}' is all zero: cannot scale it to a PGA",
            rec.name
        )));
    }
    let factor = target / before;
    rec.acc.iter_mut().for_each(|a| *a *= factor);
    Ok(ScaleReport {
        label: rec.name.clone(),
        factor,
        pga: (before, rec.pga()),
    })
}
