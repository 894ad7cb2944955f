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
