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

/// Whether some node of results folder `out` is running with at least `steps` phase steps.
pub fn some_node_mid_phase(out: &Path, steps: u64) -> bool {
    let Ok(nodes) = std::fs::read_dir(out.join("nodes")) else {
        return false;
    };
    nodes.filter_map(|e| std::fs::read_to_string(e.ok()?.path().join("status.json")).ok()).any(
        |s| {
            let v: serde_json::Value = serde_json::from_str(&s).unwrap_or_default();
            v["status"] == "running" && v["phase_step"].as_u64().is_some_and(|n| n >= steps)
        },
    )
}

/// Starts `transfer-bench run SPEC --out OUT` and kills it (SIGKILL) once some node is mid
/// phase; whether it was killed before finishing.
pub fn run_and_kill_mid_phase(spec: &Path, out: &Path, steps: u64) -> bool {
    let mut child = bin()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--jobs", "2"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !some_node_mid_phase(out, steps) && start.elapsed() < std::time::Duration::from_secs(60) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(150));
    let killed = child.try_wait().unwrap().is_none();
    if killed {
        child.kill().unwrap();
    }
    child.wait().unwrap();
    killed
}
