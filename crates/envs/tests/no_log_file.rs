//! MuJoCo's warnings go to the application's `log` logger or to stderr, never to
//! `MUJOCO_LOG.TXT` in the working directory (MuJoCo's default handler writes that file).
//!
//! Its own test binary: the tests change the working directory and install a global logger.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use tb_envs::make;

const LOG_FILE: &str = "MUJOCO_LOG.TXT";
/// Set to a folder, it makes `child_steps_a_nan_state` run, with that folder as working directory.
const CHILD_DIR: &str = "TB_ENVS_NO_LOG_FILE_CHILD_DIR";
/// MuJoCo's warning for a bad state, as in "Nan, Inf or huge value in QACC at DOF 0".
const WARNING: &str = "Nan, Inf or huge value in";

/// A fresh, empty folder under the system temp folder.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tb-envs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Makes an env and steps it from a NaN velocity, which makes MuJoCo warn (and reset the data).
fn step_a_nan_state() {
    let mut env = make("InvertedPendulum-v5", &[]).unwrap();
    env.reset(Some(0)).unwrap();
    env.joints().unwrap().set_qpos_qvel(&[0.0, 0.0], &[f64::NAN, 0.0]).unwrap();
    env.step(&[0.0]).unwrap();
}

fn assert_no_log_file(dir: &Path) {
    let files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(
        !dir.join(LOG_FILE).exists(),
        "MuJoCo wrote {LOG_FILE} in {} (files there: {files:?})",
        dir.display()
    );
}

/// The `log` records with a `mujoco` target.
static RECORDS: Mutex<Vec<String>> = Mutex::new(Vec::new());

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.target().starts_with("mujoco")
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            RECORDS.lock().unwrap().push(format!("{} {}: {}", r.level(), r.target(), r.args()));
        }
    }
    fn flush(&self) {}
}

/// With a logger installed, the warning reaches it, and no file appears in the working directory.
#[test]
fn warning_goes_to_the_logger_not_to_a_file() {
    let dir = fresh_dir("logger");
    std::env::set_current_dir(&dir).unwrap();
    static LOGGER: Capture = Capture;
    log::set_logger(&LOGGER).unwrap();
    log::set_max_level(log::LevelFilter::Warn);

    step_a_nan_state();

    assert_no_log_file(&dir);
    let records = RECORDS.lock().unwrap().clone();
    assert!(
        records.iter().any(|r| r.starts_with("WARN mujoco: ") && r.contains(WARNING)),
        "no MuJoCo warning reached the logger: {records:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// With no logger (a plain test, bench or program), the warning goes to stderr as
/// `mujoco: ...`, and no file appears. Runs `child_steps_a_nan_state` in a child process, whose
/// stderr it reads.
#[test]
fn warning_goes_to_stderr_without_a_logger() {
    let dir = fresh_dir("stderr");
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "child_steps_a_nan_state", "--nocapture"])
        .env(CHILD_DIR, &dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "child failed:\n{stdout}\n{stderr}");
    assert_no_log_file(&dir);
    assert!(
        stderr.lines().any(|l| l.starts_with("mujoco: ") && l.contains(WARNING)),
        "no `mujoco: {WARNING} ...` line on the child's stderr:\n{stderr}"
    );
    assert!(!stdout.contains(WARNING), "MuJoCo's warning on stdout:\n{stdout}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The child of `warning_goes_to_stderr_without_a_logger`; does nothing unless `CHILD_DIR` is set.
#[test]
fn child_steps_a_nan_state() {
    let Some(dir) = std::env::var_os(CHILD_DIR) else {
        return;
    };
    std::env::set_current_dir(dir).unwrap();
    step_a_nan_state();
}
