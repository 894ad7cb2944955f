//! Atomic file and directory writes: temp, fsync, rename. A reader sees the old content or
//! the new, never half of it.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::BenchError;

fn tmp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

fn sync_dir(dir: &Path) {
    // Best effort: makes the rename durable on filesystems that support directory fsync.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), BenchError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(|e| BenchError::io(dir, e))?;
    let tmp = tmp_name(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(BenchError::io(path, e));
    }
    sync_dir(dir);
    Ok(())
}

/// Fills a fresh temporary directory with `fill`, then renames it to `path` (replacing an
/// old one), so that `path` is always complete.
pub fn write_dir_atomic(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), BenchError>,
) -> Result<(), BenchError> {
    let parent = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(|e| BenchError::io(parent, e))?;
    let tmp = tmp_name(path);
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(|e| BenchError::io(&tmp, e))?;
    if let Err(e) = fill(&tmp) {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    sync_dir(&tmp);
    let old = path.with_file_name(format!(
        ".{}.old-{}",
        path.file_name().unwrap().to_string_lossy(),
        std::process::id()
    ));
    if path.exists() {
        fs::rename(path, &old).map_err(|e| BenchError::io(path, e))?;
    }
    fs::rename(&tmp, path).map_err(|e| BenchError::io(path, e))?;
    let _ = fs::remove_dir_all(&old);
    sync_dir(parent);
    Ok(())
}

/// Serialises `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), BenchError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| BenchError::io(path, e))?;
    write_atomic(path, text.as_bytes())
}

/// Reads JSON from `path`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, BenchError> {
    let text = fs::read_to_string(path).map_err(|e| BenchError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| BenchError::io(path, e))
}
