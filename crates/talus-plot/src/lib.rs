//! Small PNG line-plot figures (stacked panels, legends) with an embedded font.
//!
//! A [`Figure`] holds one or more [`Panel`]s laid out on a grid (one column by
//! default, so panels stack top to bottom). Each panel has a title, axis labels
//! (put the unit in the label, e.g. `"time [s]"`) and any number of named line
//! [`Series`]. [`Figure::save_png`] renders with `plotters` into memory and writes
//! the PNG atomically (`<path>.tmp`, then rename).
//!
//! Text is drawn with DejaVu Sans embedded in the binary (from the `dejavu`
//! crate), so figures render identically on machines with no fonts installed.
//!
//! ```no_run
//! use talus_plot::{Figure, Panel};
//! let mut fig = Figure::new(900, 600).title("Kinetic energy");
//! fig.push(
//!     Panel::new("total")
//!         .x_label("time [s]")
//!         .y_label("energy [J]")
//!         .line("E_k", vec![(0.0, 0.0), (1.0, 2.0), (2.0, 1.5)]),
//! );
//! fig.save_png("talus-out/ke.png").unwrap();
//! ```

mod figure;
mod font;
mod output;
mod render;

pub use figure::{Figure, Panel, Rgb, Series, PALETTE};
pub use output::write_atomic;

/// Everything that can go wrong when rendering or writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure has zero width or height, or no panels.
    #[error("invalid figure: {0}")]
    Invalid(String),
    /// The embedded font could not be registered with the renderer.
    #[error("embedded font could not be loaded")]
    Font,
    /// The plotting backend failed while drawing.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    /// Writing the file failed.
    #[error("cannot write {path}: {cause}")]
    Io {
        /// The file being written.
        path: std::path::PathBuf,
        /// The underlying I/O error (shown in the message, so not a `source()`).
        cause: std::io::Error,
    },
}
