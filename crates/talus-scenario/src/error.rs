//! Scenario errors: file, line, column, what was expected, and a suggestion.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error in a scenario or in a file it refers to.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file at fault (the scenario, or a terrain/source file it names).
    pub file: PathBuf,
    /// 1-based line, 0 when unknown.
    pub line: usize,
    /// 1-based column, 0 when unknown.
    pub col: usize,
    /// What is wrong and what was expected.
    pub message: String,
    /// A suggestion (e.g. the nearest valid key).
    pub hint: Option<String>,
    /// The offending source line, for display.
    pub snippet: Option<String>,
}

impl ScenarioError {
    /// An error with no location inside the file.
    pub fn new(file: impl AsRef<Path>, message: impl Into<String>) -> Self {
        ScenarioError {
            file: file.as_ref().to_path_buf(),
            line: 0,
            col: 0,
            message: message.into(),
            hint: None,
            snippet: None,
        }
    }
    /// Adds a suggestion.
    pub fn hint(mut self, h: impl Into<String>) -> Self {
        self.hint = Some(h.into());
        self
    }
    /// Places the error at byte offset `pos` of `text`.
    pub fn at(mut self, text: &str, pos: usize) -> Self {
        let pos = pos.min(text.len());
        let before = &text[..pos];
        self.line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |k| k + 1);
        self.col = text[line_start..pos].chars().count() + 1;
        let line_end = text[pos..].find('\n').map_or(text.len(), |k| pos + k);
        self.snippet = Some(
            text[line_start..line_end]
                .trim_end_matches('\r')
                .to_string(),
        );
        self
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.col)?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(s) = &self.snippet {
            let w = self.line.to_string().len();
            write!(
                f,
                "\n {:w$} |\n {} | {}\n {:w$} | {}^",
                "",
                self.line,
                s,
                "",
                " ".repeat(self.col.saturating_sub(1))
            )?;
        }
        if let Some(h) = &self.hint {
            write!(f, "\n  = help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ScenarioError {}

/// Any failure of building or running a scenario.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scenario or an input file is invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The simulation became unphysical.
    #[error("simulation stopped: {0}")]
    Step(#[from] talus_core::StepError),
    /// Reading an output-folder file (checkpoint, copy of the scenario) failed.
    #[error("{0}")]
    Io(String),
    /// Writing an output failed.
    #[error("{0}")]
    Write(#[from] talus_io::WriteError),
    /// Rendering a figure failed.
    #[error("figure: {0}")]
    Plot(#[from] talus_plot::PlotError),
}

/// Result with the crate's error.
pub type Result<T> = std::result::Result<T, Error>;

/// The key among `candidates` nearest to `key` by edit distance, if near enough to be a
/// plausible typo (at most 2 edits, or a third of the key's length).
pub fn nearest<'a>(key: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (key.chars().count() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| (strsim::levenshtein(key, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_and_display() {
        let text = "a = 1\nbb = 2\n";
        let e = ScenarioError::new("s.toml", "bad")
            .at(text, 7)
            .hint("try x");
        assert_eq!((e.line, e.col), (2, 2));
        let s = e.to_string();
        assert!(s.starts_with("s.toml:2:2: bad"), "{s}");
        assert!(s.contains("bb = 2") && s.contains("help: try x"), "{s}");
    }

    #[test]
    fn nearest_key() {
        assert_eq!(
            nearest("densty", ["density", "description"]),
            Some("density")
        );
        assert_eq!(nearest("zzzzzz", ["density", "description"]), None);
    }
}
