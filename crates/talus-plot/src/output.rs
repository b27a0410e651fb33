//! Atomic file writing: write `<path>.tmp`, flush to disk, then rename over `<path>`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::PlotError;

/// Writes `bytes` to `path` atomically: a reader sees either the old file or the
/// complete new one, never a partial write. Creates missing parent directories.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), PlotError> {
    let path = path.as_ref();
    let io = |cause| PlotError::Io {
        path: path.to_path_buf(),
        cause,
    };
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
    }
    let tmp = tmp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// `<path>.tmp`, the temporary name used by [`write_atomic`].
fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".tmp");
    PathBuf::from(name)
}
