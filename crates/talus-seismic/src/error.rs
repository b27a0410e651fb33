//! The error type of this crate: every failure names the file, the line and what was expected.

use std::path::PathBuf;

/// Errors from reading and processing records and from Newmark analysis.
#[derive(Debug, thiserror::Error)]
pub enum SeismicError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error (shown in the message, so not a `source()`).
        cause: std::io::Error,
    },
    /// The content does not follow the format; `line` is 1-based.
    #[error("{file}:{line}: {msg}")]
    Parse {
        /// The file (or a label for in-memory text).
        file: PathBuf,
        /// 1-based line number where the problem was found.
        line: usize,
        /// What was expected and what was found.
        msg: String,
    },
    /// An argument or a combination of arguments is not usable.
    #[error("{0}")]
    Invalid(String),
    /// Writing an output failed.
    #[error("cannot write {file}: {msg}")]
    Write {
        /// The output file.
        file: PathBuf,
        /// What went wrong.
        msg: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, SeismicError>;

/// Builds a [`SeismicError::Parse`].
pub(crate) fn parse_err(
    file: &std::path::Path,
    line: usize,
    msg: impl Into<String>,
) -> SeismicError {
    SeismicError::Parse {
        file: file.to_path_buf(),
        line,
        msg: msg.into(),
    }
}

/// Reads a whole file as text (lossy for stray non-UTF-8 bytes in headers).
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|cause| SeismicError::Io {
        file: path.to_path_buf(),
        cause,
    })?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}
