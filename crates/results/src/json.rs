//! JSON files, written atomically and read with errors that name the file.

use std::path::Path;

use crate::ResultsError;

/// Writes `bytes` to `path` atomically (temp, fsync, rename; see [`tb_util::fs`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ResultsError> {
    tb_util::fs::write_atomic(path, bytes).map_err(|e| ResultsError::io(path, e))
}

/// Serialises `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), ResultsError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| ResultsError::io(path, e))?;
    write_atomic(path, text.as_bytes())
}

/// Reads JSON from `path`; an unreadable or malformed file is an error naming it.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ResultsError> {
    let text = std::fs::read_to_string(path).map_err(|e| ResultsError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        ResultsError::io(path, format!("unreadable ({e}); delete it and rerun `transfer-bench run` on this folder (its spec.toml, at its scale) to redo that part"))
    })
}

/// As [`read_json`], `None` when the file does not exist.
pub fn read_json_if_exists<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<Option<T>, ResultsError> {
    if path.exists() {
        read_json(path).map(Some)
    } else {
        Ok(None)
    }
}
