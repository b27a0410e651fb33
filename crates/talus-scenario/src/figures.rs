//! PNG figures: kinetic energy, speeds with the stage boundaries, monitor speed and
//! displacement, the deposit profile over the initial one (line plots via talus-plot), and
//! snapshots of the balls coloured by speed (drawn here with plotters: 2D directly, 3D as a
//! plan view beside a section along the sliding direction).

use crate::error::{Error, Result};
use crate::monitors::stride;
use crate::observe::{across, along, col};
use crate::stages::Stage;
use crate::state::RunState;
use plotters::prelude::*;
use std::path::Path;
use talus_core::{Dim, Vector, World};
use talus_plot::{Figure, Panel, Rgb};

const GREY: Rgb = Rgb(150, 150, 150);

fn stage_lines(mut p: Panel, stages: &[Stage], ymax: f64) -> Panel {
    for s in stages.iter().skip(1) {
        p = p.line_colored(
            format!("{} from {:.1} s", s.name.replace('_', " "), s.start_s),
            vec![(s.start_s, 0.0), (s.start_s, ymax)],
            GREY,
        );
    }
    p
}

/// ke.png, speed.png and monitors.png.
pub fn line_figures(
    out: &Path,
    name: &str,
    st: &RunState,
    stages: &[Stage],
    dim: usize,
) -> Result<()> {
    let h = &st.history;
    if h.len() < 2 {
        return Ok(());
    }
    let series = |c: usize| h.iter().map(|r| (r[col::T], r[c])).collect::<Vec<_>>();
    let kmax = h.iter().map(|r| r[col::KE]).fold(0.0, f64::max);
    let ke = Panel::new("kinetic energy")
        .x_label("time [s]")
        .y_label("kinetic energy [J]")
        .line("E_k", series(col::KE));
    Figure::new(1000, 500)
        .title(format!("{name}: kinetic energy"))
        .with_panel(stage_lines(ke, stages, kmax))
        .save_png(out.join("ke.png"))?;
    let vmax = h.iter().map(|r| r[col::MAX_V]).fold(0.0, f64::max);
    let sp = Panel::new("speed of the balls")
        .x_label("time [s]")
        .y_label("speed [m/s]")
        .line("mean", series(col::MEAN_V))
        .line("maximum", series(col::MAX_V));
    Figure::new(1000, 500)
        .title(format!("{name}: speeds and stages"))
        .with_panel(stage_lines(sp, stages, vmax))
        .save_png(out.join("speed.png"))?;
    if !st.monitors.is_empty() && st.monitor_rows.len() >= 2 {
        let k = stride(dim);
        let mut ps = Panel::new("monitored balls: speed")
            .x_label("time [s]")
            .y_label("speed [m/s]");
        let mut pd = Panel::new("monitored balls: displacement")
            .x_label("time [s]")
            .y_label("displacement [m]");
        for (m, mon) in st.monitors.iter().enumerate() {
            let base = 1 + m * k;
            ps = ps.line(
                mon.name.clone(),
                st.monitor_rows
                    .iter()
                    .map(|r| (r[0], r[base + 2 * dim]))
                    .collect(),
            );
            pd = pd.line(
                mon.name.clone(),
                st.monitor_rows
                    .iter()
                    .map(|r| (r[0], r[base + 2 * dim + 1]))
                    .collect(),
            );
        }
        Figure::new(1000, 900)
            .title(format!("{name}: monitors"))
            .with_panel(ps)
            .with_panel(pd)
            .save_png(out.join("monitors.png"))?;
    }
    Ok(())
}

/// deposit.png: terrain, initial and final top surface along the section.
pub fn deposit_figure(
    out: &Path,
    name: &str,
    x_label: &str,
    terrain: Vec<(f64, f64)>,
    initial: Vec<(f64, f64)>,
    fin: Vec<(f64, f64)>,
    t: f64,
) -> Result<()> {
    let p = Panel::new("deposit profile over the initial profile")
        .x_label(x_label)
        .y_label("elevation [m]")
        .line_colored("terrain", terrain, Rgb(90, 60, 30))
        .line_colored("initial surface", initial, Rgb(31, 119, 180))
        .line_colored(format!("surface at {t:.1} s"), fin, Rgb(214, 39, 40));
    Figure::new(1200, 500)
        .title(format!("{name}: deposit"))
        .with_panel(p)
        .save_png(out.join("deposit.png"))?;
    Ok(())
}

/// Viridis-like colour for u in [0, 1].
fn colour(u: f64) -> RGBColor {
    const C: [(f64, f64, f64); 5] = [
        (68., 1., 84.),
        (59., 82., 139.),
        (33., 145., 140.),
        (94., 201., 98.),
        (253., 231., 37.),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let k = (u.floor() as usize).min(3);
    let f = u - k as f64;
    let l = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        l(C[k].0, C[k + 1].0),
        l(C[k].1, C[k + 1].1),
        l(C[k].2, C[k + 1].2),
    )
}

fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

fn draw_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Io(format!("drawing a snapshot failed: {e:?}"))
}

/// One panel of discs: points (a, b) with radius r and colour value u, equal scale on both axes.
fn disc_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xl: &str,
    yl: &str,
    discs: &[(f64, f64, f64, f64)],
    ground: &[(f64, f64)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (lm, bm, top, rm) = (70.0, 50.0, 40.0, 15.0);
    let (pw, ph) = (
        (w as f64 - lm - rm).max(10.0),
        (h as f64 - bm - top).max(10.0),
    );
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for &(a, b, r, _) in discs {
        lo = [lo[0].min(a - r), lo[1].min(b - r)];
        hi = [hi[0].max(a + r), hi[1].max(b + r)];
    }
    for &(a, b) in ground {
        lo = [lo[0].min(a), lo[1].min(b)];
        hi = [hi[0].max(a), hi[1].max(b)];
    }
    if !lo[0].is_finite() {
        return Ok(());
    }
    // Equal metres per pixel on both axes.
    let scale = ((hi[0] - lo[0]) / pw).max((hi[1] - lo[1]) / ph).max(1e-9) * 1.04;
    let (cx, cy) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let (xr, yr) = (
        cx - 0.5 * pw * scale..cx + 0.5 * pw * scale,
        cy - 0.5 * ph * scale..cy + 0.5 * ph * scale,
    );
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin_right(rm as u32)
        .x_label_area_size(bm as u32)
        .y_label_area_size(lm as u32)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(xl)
        .y_desc(yl)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(draw_err)?;
    if ground.len() >= 2 {
        chart
            .draw_series(LineSeries::new(
                ground.iter().copied(),
                RGBColor(90, 60, 30).stroke_width(2),
            ))
            .map_err(draw_err)?;
    }
    chart
        .draw_series(discs.iter().map(|&(a, b, r, u)| {
            Circle::new(
                (a, b),
                ((r / scale).round() as i32).max(1),
                colour(u).filled(),
            )
        }))
        .map_err(draw_err)?;
    Ok(())
}

/// A snapshot of the balls coloured by speed, with a colour bar. `ground` is the terrain
/// profile (2D) or section (3D).
pub fn snapshot<D: Dim>(
    path: &Path,
    title: &str,
    w: &World<D>,
    dir: [f64; 2],
    through: [f64; 3],
    ground: &[(f64, f64)],
) -> Result<()> {
    fonts();
    let (wpx, hpx) = (1400u32, if D::N == 3 { 620 } else { 640 });
    let mut buf = vec![255u8; (wpx * hpx * 3) as usize];
    let b = &w.balls;
    let speed: Vec<f64> = b.vel.iter().map(|v| v.norm()).collect();
    let vmax = speed.iter().cloned().fold(0.0, f64::max).max(1.0);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (wpx, hpx)).into_drawing_area();
        let (main, bar) = root.split_horizontally(wpx - 110);
        let pos: Vec<[f64; 3]> = b.pos.iter().map(|p| p.to3()).collect();
        if D::N == 2 {
            let discs: Vec<_> = (0..b.len())
                .map(|i| (pos[i][0], pos[i][1], b.radius[i], speed[i] / vmax))
                .collect();
            disc_panel(&main, title, "x [m]", "y [m]", &discs, ground)?;
        } else {
            let (plan, sec) = main.split_horizontally((wpx - 110) / 2);
            let mut order: Vec<usize> = (0..b.len()).collect();
            order.sort_by(|&i, &j| pos[i][2].total_cmp(&pos[j][2]));
            let discs: Vec<_> = order
                .iter()
                .map(|&i| (pos[i][0], pos[i][1], b.radius[i], speed[i] / vmax))
                .collect();
            disc_panel(
                &plan,
                &format!("{title}: plan view"),
                "x [m]",
                "y [m]",
                &discs,
                &[],
            )?;
            let rmax = b.radius.iter().cloned().fold(0.0, f64::max);
            let t0 = across(through, dir, true);
            let discs: Vec<_> = (0..b.len())
                .filter(|&i| (across(pos[i], dir, true) - t0).abs() <= 2.0 * rmax)
                .map(|i| {
                    (
                        along(pos[i], dir, true),
                        pos[i][2],
                        b.radius[i],
                        speed[i] / vmax,
                    )
                })
                .collect();
            disc_panel(
                &sec,
                "section along the sliding direction",
                "distance along the sliding direction [m]",
                "z [m]",
                &discs,
                ground,
            )?;
        }
        // Colour bar.
        let (bw, bh) = bar.dim_in_pixel();
        let (x0, y0, y1) = (20i32, 60i32, bh as i32 - 60);
        for k in 0..(y1 - y0) {
            let u = 1.0 - k as f64 / (y1 - y0) as f64;
            bar.draw(&Rectangle::new(
                [(x0, y0 + k), (x0 + 22, y0 + k + 1)],
                colour(u).filled(),
            ))
            .map_err(draw_err)?;
        }
        let style = ("sans-serif", 13).into_font().color(&BLACK);
        bar.draw(&Text::new(
            format!("{vmax:.1}"),
            (x0 + 28, y0 - 6),
            style.clone(),
        ))
        .map_err(draw_err)?;
        bar.draw(&Text::new("0", (x0 + 28, y1 - 6), style.clone()))
            .map_err(draw_err)?;
        bar.draw(&Text::new("speed [m/s]", (2, y0 - 35), style))
            .map_err(draw_err)?;
        let _ = bw;
        root.present().map_err(draw_err)?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, wpx, hpx);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| Error::Io(format!("PNG: {e}")))?;
        wr.write_image_data(&buf)
            .map_err(|e| Error::Io(format!("PNG: {e}")))?;
    }
    talus_io::write_atomic(path, &png_bytes)?;
    Ok(())
}
