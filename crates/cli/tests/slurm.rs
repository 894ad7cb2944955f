//! On a real Slurm (scripts/slurm-up.sh starts one on this machine; `make test-slurm` runs
//! these with TB_SLURM=1): `transfer-bench slurm` as 4 array tasks gives bitwise the results of
//! one `run`; a task sent SIGTERM mid-phase requeues itself, resumes, and the results are
//! still bitwise equal. Without TB_SLURM=1 these tests say so and pass (`make test` runs where
//! Slurm cannot be installed).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::bin;

/// The two tests share one small cluster; one at a time.
static CLUSTER: Mutex<()> = Mutex::new(());

fn enabled() -> bool {
    let on = std::env::var("TB_SLURM").is_ok_and(|v| v == "1");
    if !on {
        eprintln!("skipped: set TB_SLURM=1 with a running Slurm (make test-slurm)");
    }
    on
}

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("slurm", name)
}

fn spec(dir: &Path) -> PathBuf {
    common::fig4a_two_seeds(dir)
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}\n{}", String::from_utf8_lossy(&o.stdout));
    err
}

/// `export` and metrics.csv of a folder.
fn results(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    let csv = dir.join("export.csv");
    ok(&bin().arg("export").arg(dir).arg("-o").arg(&csv).output().unwrap());
    (std::fs::read(csv).unwrap(), std::fs::read(dir.join("metrics.csv")).unwrap())
}

/// One `run` of the spec at `scale`, with its report.
fn single(spec: &Path, dir: &Path, scale: &str) -> (Vec<u8>, Vec<u8>) {
    let out = dir.join("single");
    let o = bin()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(&out)
        .args(["--scale", scale, "--quiet"])
        .output();
    ok(&o.unwrap());
    results(&out)
}

/// Submits the sweep; returns (array job id, report job id).
fn submit(spec: &Path, out: &Path, scale: &str) -> (String, String) {
    let o = bin()
        .arg("slurm")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--scale", scale, "--shards", "4"])
        .output()
        .unwrap();
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    // `array job 12 (4 tasks), report job 13`
    let words: Vec<&str> = text.split_whitespace().collect();
    let after = |w: &str| words.iter().position(|x| *x == w).map(|i| words[i + 1]);
    let array = after("job").expect("array job id").to_string();
    let report = words.last().expect("report job id").to_string();
    assert!(array.parse::<u64>().is_ok() && report.parse::<u64>().is_ok(), "{text}");
    (array, report)
}

/// Whether any job of `ids` is still known to squeue.
fn queued(ids: &[&str]) -> bool {
    let o = Command::new("squeue").args(["-h", "-o", "%i %T", "-j", &ids.join(",")]).output();
    o.is_ok_and(|o| !String::from_utf8_lossy(&o.stdout).trim().is_empty())
}

fn wait_for(ids: &[&str], out: &Path, limit: Duration) {
    let start = Instant::now();
    while queued(ids) {
        assert!(
            start.elapsed() < limit,
            "jobs {ids:?} not done after {limit:?}; logs in {}",
            out.join("slurm/logs").display()
        );
        std::thread::sleep(Duration::from_secs(1));
    }
}

fn logs(out: &Path) -> String {
    let mut s = String::new();
    for e in std::fs::read_dir(out.join("slurm/logs")).unwrap() {
        s += &std::fs::read_to_string(e.unwrap().path()).unwrap_or_default();
    }
    s
}

#[test]
fn an_array_of_four_tasks_equals_one_run() {
    if !enabled() {
        return;
    }
    let _one = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("array");
    let spec = spec(&dir);
    let out = dir.join("out");
    let (array, report) = submit(&spec, &out, "0.01");
    let reference = single(&spec, &dir, "0.01");
    wait_for(&[&array, &report], &out, Duration::from_secs(600));
    let log = logs(&out);
    for i in 0..4 {
        assert!(log.contains(&format!("shard {i}/4: 4 of 4 phases done")), "{log}");
    }
    assert!(out.join("report.html").exists(), "the report job wrote no report:\n{log}");
    assert_eq!(results(&out), reference, "the array's results differ from one run:\n{log}");
}

#[test]
fn a_task_sent_sigterm_mid_phase_requeues_and_resumes_bitwise() {
    if !enabled() {
        return;
    }
    let _one = CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("requeue");
    let spec = spec(&dir);
    let out = dir.join("out");
    let (array, report) = submit(&spec, &out, "0.05");
    // Find a task that has checkpointed mid-phase, and the Slurm job running it.
    let start = Instant::now();
    let job = loop {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no task got mid-phase:\n{}",
            logs(&out)
        );
        let o = bin().arg("status").arg(&out).arg("--json").output().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
        let running = v["running"].as_array().cloned().unwrap_or_default();
        let mid = running.iter().find(|r| {
            r["phase_step"].as_u64().is_some_and(|s| s > 0 && s < r["steps"].as_u64().unwrap())
        });
        let job = mid.and_then(|r| {
            v["shards"].as_array()?.iter().find(|s| s["shard"] == r["shard"])?["slurm_job"]
                .as_str()
                .map(String::from)
        });
        if let Some(j) = job {
            break j;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    // Slurm may answer that the job "can not be altered now" while it still signals the step;
    // what matters is the requeue below.
    // `--full` signals the batch script as well as the step, as a preemption with a grace
    // time and the time limit do: the script must pass it on and requeue, not die.
    let _ = Command::new("scancel").args(["--signal=TERM", "--full", &job]).status();
    let reference = single(&spec, &dir, "0.05");
    wait_for(&[&array, &report], &out, Duration::from_secs(900));
    let log = logs(&out);
    assert!(log.contains("SIGTERM: stopping"), "{log}");
    assert!(log.contains(&format!("requeueing job {job}")), "{log}");
    assert_eq!(results(&out), reference, "results after the requeue differ from one run:\n{log}");
}
