//! Atomic file and directory writes: a reader sees the old content or the new, never half.
//!
//! The temp name is unique per host, process and call (`.NAME.tmp-HOST-PID-N`), so two threads
//! or two processes (on one machine or on a cluster's shared folder) writing the same file never
//! share a temp file; a killed writer leaves its temp
//! behind, which [`remove_stale_temps`] deletes on the next run.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Marker in the names of temp files and directories.
const TMP: &str = ".tmp-";
/// Marker of a directory moved aside while its replacement is renamed in.
const OLD: &str = ".old-";

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// This host's name, folder-safe: with the pid it keeps temp names unique across the machines
/// of a cluster writing into one shared folder (pids repeat from host to host).
fn host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let h = fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
        h.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-').take(32).collect()
    })
}

/// `dir/.NAME.tmp-HOST-PID-N` for `path = dir/NAME`.
fn temp_path(path: &Path, marker: &str) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}{marker}{}-{}-{n}", host(), std::process::id()))
}

/// The folder of `path` (`.` for a bare file name).
fn parent(path: &Path) -> &Path {
    path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Best effort: makes a rename durable on file systems that can fsync a directory.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to `path` atomically (creating its folder): temp file, fsync, rename, fsync
/// of the folder. The error names the file that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = parent(path);
    fs::create_dir_all(dir).map_err(|e| with_path(dir, e))?;
    let tmp = temp_path(path, TMP);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(with_path(path, e));
    }
    sync_dir(dir);
    Ok(())
}

/// Fills a fresh temp directory with `fill`, then renames it to `path` (replacing an old one),
/// so that `path` is always complete.
pub fn write_dir_atomic<E: From<io::Error>>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let dir = parent(path);
    fs::create_dir_all(dir).map_err(|e| with_path(dir, e))?;
    let tmp = temp_path(path, TMP);
    fs::create_dir_all(&tmp).map_err(|e| with_path(&tmp, e))?;
    if let Err(e) = fill(&tmp) {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    sync_dir(&tmp);
    let old = temp_path(path, OLD);
    if path.exists() {
        fs::rename(path, &old).map_err(|e| with_path(path, e))?;
    }
    fs::rename(&tmp, path).map_err(|e| with_path(path, e))?;
    let _ = fs::remove_dir_all(&old);
    sync_dir(dir);
    Ok(())
}

/// A temp name beside `path` for a file written piece by piece (a stream, another program's
/// output) and then renamed to `path`; a killed writer's is cleaned like the others.
pub fn temp_beside(path: &Path) -> PathBuf {
    temp_path(path, TMP)
}

/// Whether a file name is one of this module's temp names.
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && (name.contains(TMP) || name.contains(OLD))
}

/// The name a temp or moved-aside entry stands for: `.status.json.tmp-12-3` -> `status.json`.
fn original_name(temp: &str) -> Option<&str> {
    let body = temp.strip_prefix('.')?;
    let cut = body.rfind(TMP).or_else(|| body.rfind(OLD))?;
    Some(&body[..cut])
}

/// Deletes every temp file or directory under `dir` (recursively) that a killed writer left,
/// and puts back a directory that [`write_dir_atomic`] had moved aside when it was killed
/// before its replacement was renamed in (so the last complete checkpoint is never lost);
/// returns how many entries it handled. Call it only while no other process writes into
/// `dir` (under its lock).
pub fn remove_stale_temps(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    let Ok(entries) = fs::read_dir(dir) else {
        return Ok(0);
    };
    let mut entries: Vec<fs::DirEntry> = entries.collect::<Result<_, _>>()?;
    // Moved-aside directories first, so that one is restored before its sibling temps go.
    entries.sort_by_key(|e| !e.file_name().to_string_lossy().contains(OLD));
    for entry in entries {
        let path = entry.path();
        let kind = entry.file_type()?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.contains(OLD) && is_temp_name(&name) {
            if let Some(orig) = original_name(&name).map(|o| dir.join(o)) {
                if !orig.exists() {
                    fs::rename(&path, &orig)?;
                    removed += 1;
                    continue;
                }
            }
        }
        if is_temp_name(&name) {
            if kind.is_dir() {
                fs::remove_dir_all(&path)?;
            } else {
                fs::remove_file(&path)?;
            }
            removed += 1;
        } else if kind.is_dir() {
            removed += remove_stale_temps(&path)?;
        }
    }
    Ok(removed)
}

/// An I/O error that names the file.
fn with_path(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_are_unique_and_recognised() {
        let p = Path::new("a/status.json");
        let (t1, t2) = (temp_path(p, TMP), temp_path(p, TMP));
        assert_ne!(t1, t2);
        let n = t1.file_name().unwrap().to_string_lossy().into_owned();
        assert!(is_temp_name(&n) && !is_temp_name("status.json"), "{n}");
    }

    #[test]
    fn stale_temps_are_removed_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        let nested = d.path().join("nodes/x");
        write_atomic(&nested.join("status.json"), b"{}").unwrap();
        fs::write(nested.join(".status.json.tmp-123-0"), b"half").unwrap();
        fs::create_dir_all(d.path().join("nodes/.checkpoint.tmp-9-1/agent")).unwrap();
        assert_eq!(remove_stale_temps(d.path()).unwrap(), 2);
        let left: Vec<_> = fs::read_dir(&nested).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, ["status.json"]);
        assert!(!d.path().join("nodes/.checkpoint.tmp-9-1").exists());
    }

    #[test]
    fn a_directory_moved_aside_by_a_killed_writer_is_put_back() {
        let d = tempfile::tempdir().unwrap();
        // Killed between the two renames of write_dir_atomic: the old checkpoint is aside and
        // the new one not yet in place.
        fs::create_dir_all(d.path().join(".checkpoint.old-7-2")).unwrap();
        fs::write(d.path().join(".checkpoint.old-7-2/loop.json"), b"old").unwrap();
        fs::create_dir_all(d.path().join(".checkpoint.tmp-7-1")).unwrap();
        assert_eq!(remove_stale_temps(d.path()).unwrap(), 2);
        assert_eq!(fs::read(d.path().join("checkpoint/loop.json")).unwrap(), b"old");
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1);
        assert_eq!(original_name(".status.json.tmp-12-3"), Some("status.json"));
    }

    #[test]
    fn a_directory_is_replaced_whole() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("checkpoint");
        for content in [b"one".as_slice(), b"two"] {
            write_dir_atomic::<io::Error>(&target, |tmp| fs::write(tmp.join("f"), content))
                .unwrap();
        }
        assert_eq!(fs::read(target.join("f")).unwrap(), b"two");
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
