//! Typed errors for reading (file + line or byte offset + what was expected) and writing.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in a file a read error was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number in a text file.
    Line(usize),
    /// 0-based byte offset in a binary file.
    Byte(u64),
    /// The end of the file (input ended early).
    End,
    /// The file as a whole (for example an empty file).
    File,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::End => write!(f, "end of file"),
            Location::File => write!(f, "file"),
        }
    }
}

/// An error from any reader in this crate.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The content does not match the format.
    #[error("{}: {location}: expected {expected}, found {found}", path.display())]
    Syntax {
        /// The file (or the name given to a `parse_*` function).
        path: PathBuf,
        /// Where the problem is.
        location: Location,
        /// What the reader expected there.
        expected: String,
        /// What it found (shortened to a few dozen characters).
        found: String,
    },
}

impl ReadError {
    /// Builds a [`ReadError::Syntax`]; `found` is shortened to keep messages readable.
    pub fn syntax(
        path: &Path,
        location: Location,
        expected: impl Into<String>,
        found: impl AsRef<str>,
    ) -> Self {
        ReadError::Syntax {
            path: path.to_path_buf(),
            location,
            expected: expected.into(),
            found: shorten(found.as_ref()),
        }
    }

    /// The location of a syntax error, `None` for I/O errors.
    pub fn location(&self) -> Option<Location> {
        match self {
            ReadError::Io { .. } => None,
            ReadError::Syntax { location, .. } => Some(*location),
        }
    }
}

/// An error from any writer in this crate.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Creating, writing, syncing or renaming the file failed.
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        /// The destination file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The data handed to the writer is inconsistent (for example array lengths differ).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The destination file.
        path: PathBuf,
        /// What is wrong with the data.
        message: String,
    },
}

impl WriteError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        WriteError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> Self {
        WriteError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Quotes `s` for an error message, cut to 40 characters.
fn shorten(s: &str) -> String {
    const MAX: usize = 40;
    if s.is_empty() {
        return "nothing".to_string();
    }
    let mut out: String = s.chars().take(MAX).collect();
    if s.chars().count() > MAX {
        out.push('…');
    }
    format!("{out:?}")
}

pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, ReadError> {
    std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })
}

pub(crate) fn read_text(path: &Path) -> Result<String, ReadError> {
    let bytes = read_bytes(path)?;
    Ok(match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_names_file_line_and_expectation() {
        let e = ReadError::syntax(Path::new("a.obj"), Location::Line(7), "a number", "abc");
        assert_eq!(
            e.to_string(),
            "a.obj: line 7: expected a number, found \"abc\""
        );
        assert_eq!(e.location(), Some(Location::Line(7)));
    }

    #[test]
    fn long_found_text_is_shortened() {
        let long = "x".repeat(1000);
        let e = ReadError::syntax(Path::new("f"), Location::Byte(3), "y", &long);
        assert!(e.to_string().len() < 120);
        assert!(e.to_string().contains("byte 3"));
    }
}
