//! Figure, panel and series description (data only; drawing lives in `render`).

use std::path::Path;

use crate::PlotError;

/// An RGB colour, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// Colours given to series without an explicit colour, in order (cycled).
pub const PALETTE: [Rgb; 8] = [
    Rgb(31, 119, 180),
    Rgb(214, 39, 40),
    Rgb(44, 160, 44),
    Rgb(255, 127, 14),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(23, 190, 207),
];

/// One named line. Non-finite points break the line into separate pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points `(x, y)` in data units, drawn in the given order.
    pub points: Vec<(f64, f64)>,
    /// Colour; `None` takes the next colour of [`PALETTE`].
    pub color: Option<Rgb>,
}

/// One set of axes with a title, axis labels and line series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Caption above the axes.
    pub title: String,
    /// Horizontal axis label; include the unit, e.g. `"time [s]"`.
    pub x_label: String,
    /// Vertical axis label; include the unit, e.g. `"velocity [m/s]"`.
    pub y_label: String,
    /// The lines, drawn in order.
    pub series: Vec<Series>,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Whether to draw the legend box (only drawn when there are series).
    pub legend: bool,
}

impl Panel {
    /// A panel with a title, no labels and no series; legend on.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            legend: true,
            ..Self::default()
        }
    }

    /// Sets the x-axis label (with unit).
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Sets the y-axis label (with unit).
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }

    /// Adds a line series with an automatic colour.
    pub fn line(mut self, name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        self.series.push(Series {
            name: name.into(),
            points,
            color: None,
        });
        self
    }

    /// Adds a line series with a chosen colour.
    pub fn line_colored(
        mut self,
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        color: Rgb,
    ) -> Self {
        self.series.push(Series {
            name: name.into(),
            points,
            color: Some(color),
        });
        self
    }

    /// Fixes the x range instead of fitting it to the data.
    pub fn x_range(mut self, min: f64, max: f64) -> Self {
        self.x_range = Some((min, max));
        self
    }

    /// Fixes the y range instead of fitting it to the data.
    pub fn y_range(mut self, min: f64, max: f64) -> Self {
        self.y_range = Some((min, max));
        self
    }

    /// Turns the legend box on or off.
    pub fn legend(mut self, on: bool) -> Self {
        self.legend = on;
        self
    }
}

/// A picture of `width` × `height` pixels holding panels on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Optional title across the top.
    pub title: Option<String>,
    /// Number of panel columns (panels fill rows left to right); 1 stacks them.
    pub columns: usize,
    /// The panels, in reading order.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// An empty figure of the given pixel size, one panel column.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            title: None,
            columns: 1,
            panels: Vec::new(),
        }
    }

    /// Sets the figure title.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    /// Sets the number of panel columns (at least 1).
    pub fn columns(mut self, columns: usize) -> Self {
        self.columns = columns.max(1);
        self
    }

    /// Adds a panel; returns `self` for chaining.
    pub fn push(&mut self, panel: Panel) -> &mut Self {
        self.panels.push(panel);
        self
    }

    /// Adds a panel (builder style).
    pub fn with_panel(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }

    /// Renders to a packed RGB buffer of `width * height * 3` bytes, row by row.
    pub fn render_rgb(&self) -> Result<Vec<u8>, PlotError> {
        crate::render::render(self)
    }

    /// Renders and encodes as PNG bytes (8-bit RGB).
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, PlotError> {
        let rgb = self.render_rgb()?;
        crate::render::encode_png(self.width, self.height, &rgb)
    }

    /// Renders and writes a PNG to `path` atomically (via `<path>.tmp` and a
    /// rename), creating missing parent directories.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), PlotError> {
        let bytes = self.to_png_bytes()?;
        crate::output::write_atomic(path, &bytes)
    }
}
