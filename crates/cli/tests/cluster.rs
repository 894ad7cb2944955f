//! Sweeps split over processes, as a cluster runs them (without a scheduler; the real Slurm
//! is crates/cli/tests/slurm.rs): shards running at once into one folder give bitwise the
//! results of one runner; SIGTERM and SIGUSR1 stop at a checkpoint with exit status 75 and a
//! rerun resumes bitwise; folders run apart merge into the same report; the shard comes from
//! Slurm's environment; status counts what is done.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::bin;

fn tmp(name: &str) -> PathBuf {
    common::tmp_dir("cluster", name)
}

fn spec(dir: &Path) -> PathBuf {
    common::fig4a_two_seeds(dir)
}

fn run(spec: &Path, out: &Path, scale: &str, extra: &[&str]) -> Output {
    bin()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--scale", scale, "--quiet"])
        .args(extra)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

/// `export` of a folder: every evaluation of every run, as one CSV.
fn export(dir: &Path) -> Vec<u8> {
    let out = dir.join("export.csv");
    ok(&bin().arg("export").arg(dir).arg("-o").arg(&out).output().unwrap());
    std::fs::read(out).unwrap()
}

/// The results a comparison looks at: the export and metrics.csv.
fn results(dir: &Path) -> (Vec<u8>, Vec<u8>) {
    ok(&bin().arg("report").arg(dir).output().unwrap());
    (export(dir), std::fs::read(dir.join("metrics.csv")).unwrap())
}

/// Runs every shard of `shards` as its own process, all at once, into `out` (scale 0.01).
fn run_shards_at_once(spec: &Path, out: &Path, shards: &[String]) {
    let children: Vec<_> = shards
        .iter()
        .map(|s| {
            bin()
                .arg("run")
                .arg(spec)
                .arg("--out")
                .arg(out)
                .args(["--scale", "0.01", "--quiet", "--jobs", "1", "--shard", s])
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        ok(&c.wait_with_output().unwrap());
    }
}

/// One runner, one folder: what every split must reproduce (scale 0.01).
fn reference() -> &'static (Vec<u8>, Vec<u8>) {
    static R: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    R.get_or_init(|| {
        let dir = tmp("reference");
        let out = dir.join("out");
        ok(&run(&spec(&dir), &out, "0.01", &["--jobs", "2"]));
        results(&out)
    })
}

#[test]
fn four_shards_at_once_into_one_folder_equal_one_runner() {
    let dir = tmp("four");
    let (spec, out) = (spec(&dir), dir.join("out"));
    let plan = bin().arg("plan").arg(&spec).args(["--scale", "0.01", "--shards", "4"]).output();
    let text = String::from_utf8_lossy(&plan.unwrap().stdout).into_owned();
    assert!(text.contains("largest useful number of shards is 4"), "{text}");
    assert_eq!(text.matches("  shard ").count(), 4, "{text}");
    let shards: Vec<String> = (0..4).map(|i| format!("{i}/4")).collect();
    run_shards_at_once(&spec, &out, &shards);
    assert_eq!(&results(&out), reference(), "4 shards differ from one runner");
    let status = bin().arg("status").arg(&out).arg("--json").output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(v["shards"].as_array().unwrap().len(), 4, "{v}");
    assert_eq!(v["steps_done"], v["steps_total"]);
    for s in v["shards"].as_array().unwrap() {
        assert_eq!(s["phases"]["done"], 4, "{s}");
    }
}

#[test]
fn two_splits_of_one_folder_at_once_still_equal_one_runner() {
    let dir = tmp("splits");
    let (spec, out) = (spec(&dir), dir.join("out"));
    let shards = ["0/2", "1/2", "0/4", "1/4", "2/4", "3/4"].map(String::from);
    run_shards_at_once(&spec, &out, &shards);
    // Whatever ran first, a rerun of either split finds everything done.
    let again = ok(&run(&spec, &out, "0.01", &["--jobs", "1", "--shard", "0/2"]));
    assert!(again.contains("8 of 8 phases done"), "{again}");
    assert_eq!(&results(&out), reference(), "two splits at once differ from one runner");
}

#[test]
fn folders_run_apart_merge_into_the_same_results_and_other_plans_are_refused() {
    let dir = tmp("merge");
    let spec = spec(&dir);
    let (a, b, merged) = (dir.join("a"), dir.join("b"), dir.join("merged"));
    for (i, out) in [(0, &a), (1, &a), (2, &b), (3, &b)] {
        ok(&run(&spec, out, "0.01", &["--jobs", "2", "--shard", &format!("{i}/4")]));
    }
    let err = ok(&bin().arg("merge").arg(&merged).arg(&a).arg(&b).output().unwrap());
    assert!(err.contains("16 of 16 phases"), "{err}");
    assert_eq!(&results(&merged), reference(), "merged folders differ from one runner");
    // A folder of another scale is another plan.
    let other = dir.join("other");
    ok(&run(&spec, &other, "0.005", &["--jobs", "2", "--shard", "0/4"]));
    let o = bin().arg("merge").arg(dir.join("m2")).arg(&a).arg(&other).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("same spec and scale"), "{err}");
    // The merged folder resumes like any other: nothing is left to train.
    let again = ok(&run(&spec, &merged, "0.01", &["--jobs", "2"]));
    assert!(again.contains("16 of 16 phases done"), "{again}");
}

#[test]
fn the_shard_comes_from_slurms_array_environment() {
    let dir = tmp("env");
    let (spec, out) = (spec(&dir), dir.join("out"));
    let o = bin()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--scale", "0.01", "--quiet", "--jobs", "2"])
        .env("SLURM_ARRAY_TASK_ID", "5")
        .env("SLURM_ARRAY_TASK_MIN", "4")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .output()
        .unwrap();
    let err = ok(&o);
    assert!(err.contains("shard 1/4 from SLURM_ARRAY_TASK_ID=5"), "{err}");
    assert!(err.contains("4 of 4 phases done"), "{err}");
    assert!(err.contains("other shards are not done"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(
        &bin().arg("status").arg(&out).arg("--json").output().unwrap().stdout,
    )
    .unwrap();
    let done: Vec<u64> = v["shards"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["phases"]["done"].as_u64().unwrap())
        .collect();
    assert_eq!(done, [0, 4, 0, 0], "{v}");
    // Kubernetes gives the index only: the count must come with it.
    let o = bin()
        .arg("run")
        .arg(&spec)
        .args(["--out", "/nonexistent", "--scale", "0.01"])
        .env("JOB_COMPLETION_INDEX", "0")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--shards"), "{err}");
}

/// Waits until a node of `out` has checkpointed mid-phase since now (or `child` ended), so
/// that the child's signal handlers are in place.
fn wait_mid_phase(out: &Path, child: &mut std::process::Child) {
    let start = Instant::now();
    let since = std::time::SystemTime::now();
    while start.elapsed() < Duration::from_secs(60) && child.try_wait().unwrap().is_none() {
        let mid = std::fs::read_dir(out.join("nodes")).into_iter().flatten().any(|e| {
            let path = e.unwrap().path().join("status.json");
            let fresh =
                std::fs::metadata(&path).and_then(|m| m.modified()).is_ok_and(|t| t > since);
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_default())
                    .unwrap_or_default();
            fresh && v["status"] == "running" && v["phase_step"].as_u64().is_some_and(|n| n > 0)
        });
        if mid {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigterm_and_sigusr1_stop_at_a_checkpoint_with_status_75_and_a_rerun_resumes_bitwise() {
    let dir = tmp("signals");
    let (spec, a, b) = (spec(&dir), dir.join("a"), dir.join("b"));
    ok(&run(&spec, &a, "0.02", &["--jobs", "2", "--shard", "2/4"]));
    let mut stopped = 0;
    for sig in ["-TERM", "-USR1"] {
        let mut child = bin()
            .arg("run")
            .arg(&spec)
            .arg("--out")
            .arg(&b)
            .args(["--scale", "0.02", "--quiet", "--jobs", "2", "--shard", "2/4"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_mid_phase(&b, &mut child);
        if child.try_wait().unwrap().is_none() {
            Command::new("kill").arg(sig).arg(child.id().to_string()).status().unwrap();
            let o = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(75), "{sig}: {err}");
            assert!(err.contains("writes a checkpoint") && err.contains("rerun"), "{err}");
            stopped += 1;
        }
    }
    assert!(stopped >= 1, "the runs finished before a signal reached them");
    ok(&run(&spec, &b, "0.02", &["--jobs", "2", "--shard", "2/4"]));
    assert_eq!(results(&a), results(&b), "a run stopped by signals differs");
}

#[test]
fn every_paper_preset_is_one_slurm_command_with_one_task_per_tree() {
    let dir = tmp("presets");
    for (preset, trees) in [("fig2a", 12), ("fig2b", 12), ("fig3", 9), ("fig4a", 2), ("fig4b", 2)] {
        let out = dir.join(preset);
        let spec = common::root().join(format!("experiments/paper/{preset}.toml"));
        let o =
            bin().arg("slurm").arg(&spec).arg("--out").arg(&out).arg("--dry-run").output().unwrap();
        ok(&o);
        let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
        assert!(array.contains(&format!("#SBATCH --array=0-{}", trees - 1)), "{preset}:\n{array}");
        assert!(array.contains(&format!("--shard \"$SLURM_ARRAY_TASK_ID/{trees}\"")), "{preset}");
        assert!(out.join("slurm/report.sbatch").exists() && out.join("plan.json").exists());
    }
}

#[test]
fn slurm_dry_run_writes_plain_scripts_and_bad_options_are_refused() {
    let dir = tmp("sbatch");
    let (spec, out) = (spec(&dir), dir.join("out"));
    let o = bin()
        .arg("slurm")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--scale", "0.01", "--cpus-per-task", "2", "--partition", "cpu", "--mem", "4G"])
        .args(["--account", "lab", "--extra", "--qos=long --constraint=avx2", "--dry-run"])
        .output()
        .unwrap();
    ok(&o);
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --partition=cpu",
        "#SBATCH --mem=4G",
        "#SBATCH --account=lab",
        "#SBATCH --qos=long",
        "#SBATCH --constraint=avx2",
        "#SBATCH --requeue",
        "#SBATCH --signal=B:USR1@120",
        "trap 'kill -TERM \"$pid\" 2>/dev/null' TERM",
        "--shard \"$SLURM_ARRAY_TASK_ID/4\"",
        "scontrol requeue \"$SLURM_JOB_ID\"",
    ] {
        assert!(array.contains(line), "{line} missing:\n{array}");
    }
    // Not under srun, which turns a SIGTERM it gets into SIGKILL for its step.
    assert!(!array.lines().any(|l| l.starts_with("srun")), "{array}");
    let syntax = Command::new("bash").arg("-n").arg(out.join("slurm/array.sbatch")).status();
    assert!(syntax.unwrap().success(), "bash -n:\n{array}");
    let report = std::fs::read_to_string(out.join("slurm/report.sbatch")).unwrap();
    assert!(report.contains("report ") && report.contains("--partition=cpu"), "{report}");
    assert!(out.join("plan.json").exists(), "the folder gets the plan before submission");
    let o = bin()
        .arg("slurm")
        .arg(&spec)
        .arg("--out")
        .arg(dir.join("x"))
        .args(["--time", "4h", "--dry-run"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--time `4h`") && err.contains("H:M:S"), "{err}");
    // Another plan in the folder is refused before anything is submitted.
    let o = bin()
        .arg("slurm")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--scale", "0.02", "--dry-run"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("different spec or scale"), "{err}");
}
