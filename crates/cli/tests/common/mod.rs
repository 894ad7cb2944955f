//! What the CLI's test files share: the binary, the repository root and fresh temp folders.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `transfer-bench` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_transfer-bench"))
}

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// An empty folder `tb-{file}-{pid}-{name}` under the temp dir (removed first if it exists).
pub fn tmp_dir(file: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tb-{file}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Figure 4a with 2 seeds, written into `dir`: 4 independent trees (2 algorithms x 2 seeds),
/// what the cluster tests split into shards.
pub fn fig4a_two_seeds(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/paper/fig4a.toml"))
        .unwrap()
        .replace("seeds = 1", "seeds = 2");
    let p = dir.join("fig4a.toml");
    std::fs::write(&p, text).unwrap();
    p
}
