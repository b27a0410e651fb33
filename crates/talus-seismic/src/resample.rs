//! Time-axis edits: linear-interpolation resampling and time windows.

use std::fmt;

use crate::error::{Result, SeismicError};
use crate::record::{peak_abs, Record};

/// What resampling did to one record.
#[derive(Debug, Clone, PartialEq)]
pub struct ResampleReport {
    /// Record name.
    pub label: String,
    /// Interval before / after [s].
    pub dt: (f64, f64),
    /// Sample count before / after.
    pub samples: (usize, usize),
    /// Peak acceleration before / after [m/s²] (interpolation can lower peaks).
    pub pga: (f64, f64),
    /// True when the new interval is longer than the old: content above the new
    /// Nyquist frequency aliases, since no anti-alias filter is applied.
    pub downsampled: bool,
}

impl fmt::Display for ResampleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "resample {}: dt {} -> {} s, {} -> {} samples, PGA {:.4} -> {:.4} m/s2{}",
            self.label,
            self.dt.0,
            self.dt.1,
            self.samples.0,
            self.samples.1,
            self.pga.0,
            self.pga.1,
            if self.downsampled {
                " (downsampled without anti-alias filter: low-pass first if the record has energy above the new Nyquist frequency)"
            } else {
                ""
            }
        )
    }
}

/// What a time window did to one record.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowReport {
    /// Record name.
    pub label: String,
    /// Requested window [s] in the record's time.
    pub window: (f64, f64),
    /// Time of the first kept sample [s] (becomes time 0).
    pub start: f64,
    /// Sample count before / after.
    pub samples: (usize, usize),
    /// Peak acceleration before / after [m/s²].
    pub pga: (f64, f64),
}

impl fmt::Display for WindowReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "window {}: [{}, {}] s, first kept sample at {} s becomes t = 0; {} -> {} samples, PGA {:.4} -> {:.4} m/s2",
            self.label, self.window.0, self.window.1, self.start, self.samples.0, self.samples.1, self.pga.0, self.pga.1
        )
    }
}

/// Linear interpolation of the record onto a grid of interval `dt` [s] over the
/// same duration (last new sample at or before the old last sample).
pub fn resample(rec: &Record, dt: f64) -> Result<(Record, ResampleReport)> {
    rec.validate()?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SeismicError::Invalid(format!(
            "resample interval {dt} s is not positive"
        )));
    }
    let dur = rec.duration();
    let n = ((dur / dt) * (1.0 + 1e-12) + 1e-9).floor() as usize + 1;
    let acc: Vec<f64> = (0..n)
        .map(|i| interp(&rec.acc, rec.dt, i as f64 * dt))
        .collect();
    let out = Record::new(rec.name.clone(), dt, acc, rec.unit_in);
    let report = ResampleReport {
        label: rec.name.clone(),
        dt: (rec.dt, dt),
        samples: (rec.len(), out.len()),
        pga: (rec.pga(), out.pga()),
        downsampled: dt > rec.dt * (1.0 + 1e-12),
    };
    Ok((out, report))
}

/// Value at time `t` [s] by linear interpolation (held constant past the ends).
pub fn interp(x: &[f64], dt: f64, t: f64) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let s = t / dt;
    if s <= 0.0 {
        return x[0];
    }
    let i = s.floor() as usize;
    if i + 1 >= x.len() {
        return x[x.len() - 1];
    }
    let w = s - i as f64;
    x[i] * (1.0 - w) + x[i + 1] * w
}

/// Keeps the samples with `t0 ≤ t ≤ t1` (to 1e-9 of a step); the first kept
/// sample becomes time 0.
pub fn window(rec: &Record, t0: f64, t1: f64) -> Result<(Record, WindowReport)> {
    rec.validate()?;
    if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
        return Err(SeismicError::Invalid(format!(
            "time window [{t0}, {t1}] s is empty"
        )));
    }
    let eps = 1e-9;
    let first = ((t0 / rec.dt) - eps).ceil().max(0.0) as usize;
    let last = (((t1 / rec.dt) + eps).floor() as usize).min(rec.len() - 1);
    if t0 > rec.duration() + rec.dt * eps || last < first + 1 {
        return Err(SeismicError::Invalid(format!(
            "time window [{t0}, {t1}] s keeps fewer than 2 samples of '{}' (0 to {} s)",
            rec.name,
            rec.duration()
        )));
    }
    let acc = rec.acc[first..=last].to_vec();
    let report = WindowReport {
        label: rec.name.clone(),
        window: (t0, t1),
        start: first as f64 * rec.dt,
        samples: (rec.len(), acc.len()),
        pga: (rec.pga(), peak_abs(&acc)),
    };
    Ok((
        Record::new(rec.name.clone(), rec.dt, acc, rec.unit_in),
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::Unit;

    fn ramp(n: usize, dt: f64) -> Record {
        Record::new(
            "r",
            dt,
            (0..n).map(|i| i as f64 * dt).collect(),
            Unit::MPerS2,
        )
    }

    #[test]
    fn resample_linear_is_exact_on_a_ramp() {
        let r = ramp(101, 0.01);
        let (o, rep) = resample(&r, 0.004).unwrap();
        assert_eq!(o.len(), 251);
        for (i, a) in o.acc.iter().enumerate() {
            assert!((a - i as f64 * 0.004).abs() < 1e-12);
        }
        assert!(!rep.downsampled);
        let (o, rep) = resample(&r, 0.03).unwrap();
        assert_eq!(o.len(), 34);
        assert!(rep.downsampled);
    }

    #[test]
    fn window_keeps_inclusive_range() {
        let r = ramp(101, 0.01);
        let (o, rep) = window(&r, 0.2, 0.5).unwrap();
        assert_eq!(o.len(), 31);
        assert!((o.acc[0] - 0.2).abs() < 1e-12 && (rep.start - 0.2).abs() < 1e-12);
        let (o, _) = window(&r, 0.5, 100.0).unwrap();
        assert_eq!(o.len(), 51);
        assert!(window(&r, 2.0, 3.0).is_err());
        assert!(window(&r, 0.5, 0.5).is_err());
    }
}
