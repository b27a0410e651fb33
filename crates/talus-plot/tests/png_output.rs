//! Renders real figures to disk and checks the files are valid PNGs of the requested size.

use std::path::PathBuf;

use talus_plot::{Figure, Panel, Rgb};

fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Decodes a PNG file and returns (width, height, bytes per pixel, pixel data).
fn decode(path: &std::path::Path) -> (u32, u32, usize, Vec<u8>) {
    let file = std::fs::File::open(path).expect("png exists");
    let dec = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = dec.read_info().expect("valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("valid PNG data");
    buf.truncate(info.buffer_size());
    (info.width, info.height, info.color_type.samples(), buf)
}

fn sine(n: usize, f: f64) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.01;
            (t, (2.0 * std::f64::consts::PI * f * t).sin())
        })
        .collect()
}

#[test]
fn stacked_figure_is_valid_png_of_requested_size() {
    let dir = out_dir("stacked");
    let path = dir.join("sub").join("check.png");
    let mut fig = Figure::new(800, 900).title("check figure");
    fig.push(
        Panel::new("acceleration")
            .x_label("time [s]")
            .y_label("a [m/s²]")
            .line("EW", sine(2000, 1.0))
            .line("NS", sine(2000, 1.5)),
    )
    .push(
        Panel::new("velocity")
            .x_label("time [s]")
            .y_label("v [m/s]")
            .line_colored("EW", sine(2000, 0.5), Rgb(0, 0, 0)),
    )
    .push(Panel::new("empty panel").x_label("x [m]").y_label("y [m]"));
    fig.save_png(&path).expect("saved");

    assert!(path.exists());
    assert!(
        !dir.join("sub").join("check.png.tmp").exists(),
        "temp file renamed away"
    );
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let (w, h, spp, data) = decode(&path);
    assert_eq!((w, h, spp), (800, 900, 3));
    // Something beyond the white background was drawn: lines, axes and text.
    let dark = data
        .chunks(3)
        .filter(|p| p.iter().all(|&c| c < 100))
        .count();
    assert!(dark > 2000, "only {dark} dark pixels");
}

#[test]
fn text_is_rendered_with_embedded_font() {
    // Same figure with and without labels: the labelled one must differ, which
    // proves glyphs were rasterised (no system font is consulted: the font is
    // registered from bytes compiled into the crate).
    let base = Panel::new("").line("", sine(100, 1.0)).legend(false);
    let plain = Figure::new(400, 300).with_panel(base.clone());
    let labelled = Figure::new(400, 300)
        .title("Title Text")
        .with_panel(base.x_label("time [s]").y_label("speed [m/s]"));
    let a = plain.render_rgb().unwrap();
    let b = labelled.render_rgb().unwrap();
    assert_eq!(a.len(), 400 * 300 * 3);
    let differing = a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count();
    assert!(differing > 300, "labels changed only {differing} pixels");
}

#[test]
fn grid_layout_and_huge_series() {
    let dir = out_dir("grid");
    let path = dir.join("grid.png");
    let n = 300_000;
    let big: Vec<(f64, f64)> = (0..n)
        .map(|i| (i as f64 * 1e-4, (i as f64 * 1e-3).sin()))
        .collect();
    let mut fig = Figure::new(640, 480).columns(2);
    for k in 0..3 {
        fig.push(Panel::new(format!("panel {k}")).line("big", big.clone()));
    }
    fig.save_png(&path).unwrap();
    let (w, h, _, _) = decode(&path);
    assert_eq!((w, h), (640, 480));
}

#[test]
fn invalid_figures_are_errors() {
    assert!(Figure::new(0, 10)
        .with_panel(Panel::new("x"))
        .render_rgb()
        .is_err());
    assert!(Figure::new(10, 10).render_rgb().is_err());
}
