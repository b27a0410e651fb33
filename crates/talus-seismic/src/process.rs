//! The processing chain, in fixed order: resample, window, scale, orient,
//! baseline, filter, integrate. Every step is optional except orienting and
//! integrating, and each reports what it did.

use std::fmt;

use crate::baseline::{detrend, BaselineReport};
use crate::error::{Result, SeismicError};
use crate::filter::{apply_zero_phase, Butterworth, FilterReport, Padding};
use crate::integrate::integrate_motion;
use crate::project::{orient, Axis, Orientation, OrientationReport};
use crate::record::{peak_abs, Component, Motion, Record};
use crate::resample::{resample, window, ResampleReport, WindowReport};
use crate::scale::{scale_to_pga, ScaleReport};

/// Which steps to run and with what parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessOptions {
    /// Resample every component to this interval [s] (linear interpolation).
    pub resample_dt: Option<f64>,
    /// Keep `[t0, t1]` [s]; the first kept sample becomes t = 0.
    pub window: Option<(f64, f64)>,
    /// Target PGA per recorded component `[EW, NS, UD]` [m/s²].
    pub target_pga: [Option<f64>; 3],
    /// From recorded components to model axes.
    pub orientation: Orientation,
    /// Remove a least-squares polynomial of this order from each model component.
    pub baseline_order: Option<usize>,
    /// Zero-phase Butterworth filter applied to each model component.
    pub filter: Option<Butterworth>,
    /// End padding for the filter (zeros kept by default: the output grows).
    pub filter_padding: Padding,
}

impl Default for ProcessOptions {
    fn default() -> Self {
        Self {
            resample_dt: None,
            window: None,
            target_pga: [None; 3],
            orientation: Orientation::AsRecorded,
            baseline_order: None,
            filter: None,
            filter_padding: Padding::ZeroKeep,
        }
    }
}

/// Acceleration, velocity and displacement of one model axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// The model axis.
    pub axis: Axis,
    /// Acceleration [m/s²].
    pub acc: Vec<f64>,
    /// Velocity [m/s], trapezoidal integral of `acc` from rest.
    pub vel: Vec<f64>,
    /// Displacement [m], trapezoidal integral of `vel` from 0.
    pub disp: Vec<f64>,
}

/// A processed motion on model axes, ready to drive walls.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessedMotion {
    /// Names of the source records.
    pub name: String,
    /// Interval [s].
    pub dt: f64,
    /// Sample times [s], starting at 0.
    pub time: Vec<f64>,
    /// Time [s] at which the (windowed) record's first sample sits: the length
    /// of the zero padding kept by the filter, else 0.
    pub record_start: f64,
    /// One channel per model axis present (x, y, z order).
    pub channels: Vec<Channel>,
    /// The orientation used.
    pub orientation: Orientation,
}

impl ProcessedMotion {
    /// The channel of one axis, if present.
    pub fn channel(&self, axis: Axis) -> Option<&Channel> {
        self.channels.iter().find(|c| c.axis == axis)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// Peaks and end values of one integrated channel.
#[derive(Debug, Clone, PartialEq)]
pub struct IntegrationReport {
    /// Axis.
    pub axis: Axis,
    /// Peak |acceleration| [m/s²], |velocity| [m/s], |displacement| [m].
    pub peaks: (f64, f64, f64),
    /// Velocity [m/s] and displacement [m] at the end.
    pub end: (f64, f64),
}

/// Everything the chain did, step by step.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessReport {
    /// Resampling, per recorded component.
    pub resample: Vec<ResampleReport>,
    /// Common length after resampling when components differed (samples).
    pub truncated_to: Option<usize>,
    /// Window, per recorded component.
    pub window: Vec<WindowReport>,
    /// Scaling, per recorded component.
    pub scale: Vec<ScaleReport>,
    /// Orientation.
    pub orientation: OrientationReport,
    /// Baseline correction, per model axis.
    pub baseline: Vec<BaselineReport>,
    /// Filtering, per model axis.
    pub filter: Vec<FilterReport>,
    /// Integration, per model axis.
    pub integration: Vec<IntegrationReport>,
}

impl fmt::Display for ProcessReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for r in &self.resample {
            writeln!(f, "{r}")?;
        }
        if let Some(n) = self.truncated_to {
            writeln!(f, "components cut to a common length of {n} samples")?;
        }
        for r in &self.window {
            writeln!(f, "{r}")?;
        }
        for r in &self.scale {
            writeln!(f, "{r}")?;
        }
        writeln!(f, "{}", self.orientation)?;
        for r in &self.baseline {
            writeln!(f, "{r}")?;
        }
        for r in &self.filter {
            writeln!(f, "{r}")?;
        }
        for r in &self.integration {
            writeln!(
                f,
                "integrate {}: peak a {:.4} m/s2, v {:.4} m/s, d {:.4} m; end v {:.4e} m/s, d {:.4e} m",
                r.axis.label(),
                r.peaks.0,
                r.peaks.1,
                r.peaks.2,
                r.end.0,
                r.end.1
            )?;
        }
        Ok(())
    }
}

/// Runs the chain on a motion.
pub fn process(motion: &Motion, opts: &ProcessOptions) -> Result<(ProcessedMotion, ProcessReport)> {
    let mut recs: Vec<(Component, Record)> =
        motion.present().map(|(c, r)| (c, r.clone())).collect();
    if recs.is_empty() {
        return Err(SeismicError::Invalid("motion has no components".into()));
    }
    for (_, r) in &recs {
        r.validate()?;
    }

    let mut resample_reports = Vec::new();
    if let Some(dt) = opts.resample_dt {
        for (_, r) in recs.iter_mut() {
            let (o, rep) = resample(r, dt)?;
            *r = o;
            resample_reports.push(rep);
        }
    }
    let dt = recs[0].1.dt;
    if let Some((_, r)) = recs.iter().find(|(_, r)| ((r.dt - dt) / dt).abs() > 1e-9) {
        return Err(SeismicError::Invalid(format!(
            "components have different intervals ({dt} s and {} s for '{}'): request resampling",
            r.dt, r.name
        )));
    }
    let n_min = recs.iter().map(|(_, r)| r.len()).min().unwrap_or(0);
    let truncated_to = recs.iter().any(|(_, r)| r.len() != n_min).then_some(n_min);
    for (_, r) in recs.iter_mut() {
        r.acc.truncate(n_min);
    }

    let mut window_reports = Vec::new();
    if let Some((t0, t1)) = opts.window {
        for (_, r) in recs.iter_mut() {
            let (o, rep) = window(r, t0, t1)?;
            *r = o;
            window_reports.push(rep);
        }
    }

    let mut scale_reports = Vec::new();
    for (c, r) in recs.iter_mut() {
        if let Some(target) = opts.target_pga[c.index()] {
            scale_reports.push(scale_to_pga(r, target)?);
        }
    }

    let n = recs[0].1.len();
    let get = |c: Component| {
        recs.iter()
            .find(|(k, _)| *k == c)
            .map(|(_, r)| r.acc.as_slice())
    };
    let (axes, orientation_report) = orient(
        get(Component::Ew),
        get(Component::Ns),
        get(Component::Ud),
        n,
        opts.orientation,
    );

    let mut baseline_reports = Vec::new();
    let mut filter_reports = Vec::new();
    let mut integration_reports = Vec::new();
    let mut channels = Vec::new();
    for (axis, mut acc) in axes {
        if let Some(order) = opts.baseline_order {
            baseline_reports.push(detrend(&mut acc, dt, order, axis.label())?);
        }
        if let Some(spec) = &opts.filter {
            filter_reports.push(apply_zero_phase(
                &mut acc,
                dt,
                spec,
                opts.filter_padding,
                axis.label(),
            )?);
        }
        let (vel, disp) = integrate_motion(&acc, dt);
        integration_reports.push(IntegrationReport {
            axis,
            peaks: (peak_abs(&acc), peak_abs(&vel), peak_abs(&disp)),
            end: (*vel.last().unwrap_or(&0.0), *disp.last().unwrap_or(&0.0)),
        });
        channels.push(Channel {
            axis,
            acc,
            vel,
            disp,
        });
    }

    let n = channels.first().map_or(n, |c| c.acc.len());
    let record_start = match filter_reports.first() {
        Some(r) if r.padding == Padding::ZeroKeep => r.pad as f64 * dt,
        _ => 0.0,
    };
    let name = recs
        .iter()
        .map(|(c, r)| format!("{}: {}", c.label(), r.name))
        .collect::<Vec<_>>()
        .join("; ");
    let pm = ProcessedMotion {
        name,
        dt,
        time: (0..n).map(|i| i as f64 * dt).collect(),
        record_start,
        channels,
        orientation: opts.orientation,
    };
    let report = ProcessReport {
        resample: resample_reports,
        truncated_to,
        window: window_reports,
        scale: scale_reports,
        orientation: orientation_report,
        baseline: baseline_reports,
        filter: filter_reports,
        integration: integration_reports,
    };
    Ok((pm, report))
}
