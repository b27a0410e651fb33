//! Draws a [`Figure`] into an RGB buffer with plotters and encodes it as PNG.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{Figure, Panel, Rgb, PALETTE};
use crate::font::{ensure_fonts, FAMILY};
use crate::PlotError;

/// Points per series above which lines are thinned (min/max per bucket) before drawing.
const MAX_POINTS_PER_SERIES: usize = 8000;
/// Series with more points than this are drawn with 1-pixel lines.
const DENSE_POINTS: usize = 400;

fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

/// Renders the figure to packed RGB bytes.
pub(crate) fn render(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    if fig.width == 0 || fig.height == 0 {
        return Err(PlotError::Invalid(format!(
            "size {}x{} has a zero side",
            fig.width, fig.height
        )));
    }
    if fig.panels.is_empty() {
        return Err(PlotError::Invalid("no panels".into()));
    }
    ensure_fonts()?;
    let mut buf = vec![255u8; fig.width as usize * fig.height as usize * 3];
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (fig.width, fig.height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let body = match &fig.title {
            Some(t) => root
                .titled(t, (FAMILY, 22).into_font().style(FontStyle::Bold))
                .map_err(draw_err)?,
            None => root.clone(),
        };
        let cols = fig.columns.max(1);
        let rows = fig.panels.len().div_ceil(cols);
        let areas = body.split_evenly((rows, cols));
        for (panel, area) in fig.panels.iter().zip(areas.iter()) {
            draw_panel(panel, area)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(buf)
}

/// Encodes packed RGB bytes as an 8-bit RGB PNG.
pub(crate) fn encode_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, PlotError> {
    let enc_err = |e: png::EncodingError| PlotError::Encode(e.to_string());
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(enc_err)?;
        writer.write_image_data(rgb).map_err(enc_err)?;
        writer.finish().map_err(enc_err)?;
    }
    Ok(out)
}

fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let pieces: Vec<Vec<Vec<(f64, f64)>>> = panel
        .series
        .iter()
        .map(|s| {
            split_finite(&s.points)
                .into_iter()
                .map(|p| thin(p, MAX_POINTS_PER_SERIES.min(4 * w as usize).max(16)))
                .collect()
        })
        .collect();
    let (x0, x1) = panel
        .x_range
        .map(ordered)
        .unwrap_or_else(|| fit_range(pieces.iter().flatten().flatten().map(|p| p.0), 0.0));
    let (y0, y1) = panel
        .y_range
        .map(ordered)
        .unwrap_or_else(|| fit_range(pieces.iter().flatten().flatten().map(|p| p.1), 0.05));

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 17))
        .margin(8)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw_err)?;
    let xfmt = |v: &f64| fmt_tick(*v, x1 - x0);
    let yfmt = |v: &f64| fmt_tick(*v, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 14))
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .max_light_lines(4)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(draw_err)?;

    for (i, (series, parts)) in panel.series.iter().zip(pieces).enumerate() {
        let Rgb(r, g, b) = series.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let color = RGBColor(r, g, b);
        // Thick plotters paths use miter joins, which spike at the sharp turns of
        // dense records: dense series are drawn one pixel wide.
        let npts: usize = parts.iter().map(Vec::len).sum();
        let width = if npts > DENSE_POINTS { 1 } else { 2 };
        let style = ShapeStyle::from(color).stroke_width(width);
        let drawn = chart
            .draw_series(parts.into_iter().map(move |p| PathElement::new(p, style)))
            .map_err(draw_err)?;
        if !series.name.is_empty() {
            drawn
                .label(series.name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        }
    }
    if panel.legend && panel.series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

fn ordered((a, b): (f64, f64)) -> (f64, f64) {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    widen(lo, hi)
}

/// Range of the values, widened by `margin` × span on each side; never empty.
fn fit_range(values: impl Iterator<Item = f64>, margin: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = (hi - lo) * margin;
    widen(lo - pad, hi + pad)
}

/// Makes a degenerate range usable (equal ends get a symmetric width).
fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// Splits a polyline at non-finite points into finite pieces.
fn split_finite(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Thins a long polyline to about `max` points, keeping each bucket's minimum and
/// maximum (in their original order) so peaks survive.
fn thin(points: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max {
        return points;
    }
    let buckets = (max / 2).max(1);
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in points.chunks(size) {
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    if out.last() != points.last() {
        out.push(*points.last().expect("non-empty"));
    }
    out
}

/// Tick label: fixed decimals suited to the axis span, scientific for extreme magnitudes.
fn fmt_tick(v: f64, span: f64) -> String {
    let mag = v.abs();
    if mag != 0.0 && (mag >= 1e5 || mag < 1e-3 && span < 1e-2) {
        return format!("{v:.2e}");
    }
    let step = (span / 6.0).abs().max(f64::MIN_POSITIVE);
    let decimals = (-step.log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_range_handles_empty_and_flat_data() {
        assert_eq!(fit_range(std::iter::empty(), 0.05), (0.0, 1.0));
        assert_eq!(fit_range([0.0, 0.0].into_iter(), 0.05), (-1.0, 1.0));
        let (lo, hi) = fit_range([2.0, 2.0].into_iter(), 0.0);
        assert!(lo < 2.0 && hi > 2.0);
    }

    #[test]
    fn split_breaks_at_nan() {
        let p = vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 4.0)];
        let parts = split_finite(&p);
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[1], vec![(2.0, 3.0), (3.0, 4.0)]);
    }

    #[test]
    fn thinning_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| {
                (
                    i as f64,
                    if i == 54_321 {
                        9.0
                    } else {
                        (i as f64 * 0.01).sin()
                    },
                )
            })
            .collect();
        let t = thin(pts, 1000);
        assert!(t.len() <= 1002);
        assert!(t.iter().any(|p| p.1 == 9.0));
        assert_eq!(t.first().unwrap().0, 0.0);
        assert_eq!(t.last().unwrap().0, 99_999.0);
    }

    #[test]
    fn tick_format() {
        assert_eq!(fmt_tick(0.5, 2.0), "0.5");
        assert_eq!(fmt_tick(-0.0, 2.0), "0.0");
        assert_eq!(fmt_tick(12.0, 100.0), "12");
        assert_eq!(fmt_tick(2.5e-5, 1e-4), "2.50e-5");
    }
}
