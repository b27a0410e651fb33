//! Outputs: CSV tables (written atomically) and check figures (PNG via talus-plot).

use std::fmt::Write as _;
use std::path::Path;

use talus_plot::{write_atomic, Figure, Panel};

use crate::error::{Result, SeismicError};
use crate::newmark::NewmarkResult;
use crate::process::ProcessedMotion;
use crate::units::G0;

fn write_err(path: &Path, e: impl std::fmt::Display) -> SeismicError {
    SeismicError::Write {
        file: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// CSV text of a processed motion: `time_s` then, per axis, acceleration [m/s²],
/// velocity [m/s] and displacement [m].
pub fn motion_csv(pm: &ProcessedMotion) -> String {
    let mut s = String::from("time_s");
    for c in &pm.channels {
        let a = c.axis.label();
        let _ = write!(s, ",acc_{a}_m_s2,vel_{a}_m_s,disp_{a}_m");
    }
    s.push('\n');
    for (i, t) in pm.time.iter().enumerate() {
        let _ = write!(s, "{t:.6}");
        for c in &pm.channels {
            let _ = write!(s, ",{:.9e},{:.9e},{:.9e}", c.acc[i], c.vel[i], c.disp[i]);
        }
        s.push('\n');
    }
    s
}

/// Writes [`motion_csv`] to `path` atomically (temporary file, then rename).
pub fn write_motion_csv(pm: &ProcessedMotion, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    write_atomic(path, motion_csv(pm).as_bytes()).map_err(|e| write_err(path, e))
}

/// Check figure of a processed motion: one row per axis, columns acceleration,
/// velocity, displacement.
pub fn motion_figure(pm: &ProcessedMotion) -> Figure {
    let rows = pm.channels.len().max(1) as u32;
    let mut fig = Figure::new(1500, 60 + 300 * rows)
        .columns(3)
        .title(format!("processed motion: {}", short(&pm.name)));
    for c in &pm.channels {
        let a = c.axis.label();
        let series = |y: &[f64]| {
            pm.time
                .iter()
                .copied()
                .zip(y.iter().copied())
                .collect::<Vec<_>>()
        };
        fig.push(
            Panel::new(format!("{a}: acceleration"))
                .x_label("time [s]")
                .y_label("acceleration [m/s²]")
                .line(a, series(&c.acc))
                .legend(false),
        );
        fig.push(
            Panel::new(format!("{a}: velocity"))
                .x_label("time [s]")
                .y_label("velocity [m/s]")
                .line(a, series(&c.vel))
                .legend(false),
        );
        fig.push(
            Panel::new(format!("{a}: displacement"))
                .x_label("time [s]")
                .y_label("displacement [m]")
                .line(a, series(&c.disp))
                .legend(false),
        );
    }
    fig
}

/// Writes [`motion_figure`] as a PNG atomically.
pub fn write_motion_png(pm: &ProcessedMotion, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    motion_figure(pm)
        .save_png(path)
        .map_err(|e| write_err(path, e))
}

/// CSV text of a Newmark analysis: time, record acceleration [g], then sliding
/// velocity [m/s] and displacement [m] for both polarities.
pub fn newmark_csv(acc: &[f64], res: &NewmarkResult) -> String {
    let mut s = String::from("time_s,acc_g,vel_pos_m_s,disp_pos_m,vel_neg_m_s,disp_neg_m\n");
    for (i, a) in acc.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:.6},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            i as f64 * res.dt,
            a / G0,
            res.positive.velocity[i],
            res.positive.displacement[i],
            res.negative.velocity[i],
            res.negative.displacement[i]
        );
    }
    s
}

/// Writes [`newmark_csv`] atomically.
pub fn write_newmark_csv(acc: &[f64], res: &NewmarkResult, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    write_atomic(path, newmark_csv(acc, res).as_bytes()).map_err(|e| write_err(path, e))
}

/// Newmark figure: record with ±a_c, sliding velocity, sliding displacement.
pub fn newmark_figure(acc: &[f64], res: &NewmarkResult, title: &str) -> Figure {
    let t = |i: usize| i as f64 * res.dt;
    let pts = |y: &[f64], k: f64| {
        y.iter()
            .enumerate()
            .map(|(i, v)| (t(i), v * k))
            .collect::<Vec<_>>()
    };
    let t_end = t(acc.len().saturating_sub(1));
    let ac = res.yield_acceleration / G0;
    let mut fig = Figure::new(1100, 1000).title(format!("Newmark: {}", short(title)));
    fig.push(
        Panel::new(format!("record, yield acceleration ±{ac:.4} g"))
            .x_label("time [s]")
            .y_label("acceleration [g]")
            .line("record", pts(acc, 1.0 / G0))
            .line("+a_c", vec![(0.0, ac), (t_end, ac)])
            .line("−a_c", vec![(0.0, -ac), (t_end, -ac)]),
    )
    .push(
        Panel::new("sliding velocity")
            .x_label("time [s]")
            .y_label("velocity [m/s]")
            .line("positive", pts(&res.positive.velocity, 1.0))
            .line("negative", pts(&res.negative.velocity, 1.0)),
    )
    .push(
        Panel::new(format!(
            "sliding displacement: positive {:.4} m, negative {:.4} m",
            res.positive.total, res.negative.total
        ))
        .x_label("time [s]")
        .y_label("displacement [m]")
        .line("positive", pts(&res.positive.displacement, 1.0))
        .line("negative", pts(&res.negative.displacement, 1.0)),
    );
    fig
}

/// Writes [`newmark_figure`] as a PNG atomically.
pub fn write_newmark_png(
    acc: &[f64],
    res: &NewmarkResult,
    title: &str,
    path: impl AsRef<Path>,
) -> Result<()> {
    let path = path.as_ref();
    newmark_figure(acc, res, title)
        .save_png(path)
        .map_err(|e| write_err(path, e))
}

/// Shortens long names for titles.
fn short(s: &str) -> String {
    const MAX: usize = 90;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        s.chars()
            .take(MAX - 1)
            .chain(std::iter::once('…'))
            .collect()
    }
}
