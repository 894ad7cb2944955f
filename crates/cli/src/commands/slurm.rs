//! `transfer-bench slurm`: a spec as a Slurm job array (one task per shard) and a report job
//! that runs once every task has ended. The scripts are plain sbatch files a user can read,
//! edit and submit by hand.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};
use tb_bench::estimate::fmt_duration;
use tb_bench::runner;
use tb_bench::shard;
use tb_results::Plan;

use super::experiment::{at_least_one, load_plan, EXIT_UNFINISHED};

/// Write DIR/slurm/array.sbatch and report.sbatch for a spec and submit them with sbatch.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench slurm experiments/paper/fig4a.toml --out /scratch/$USER/fig4a --partition cpu
  transfer-bench slurm experiments/paper/fig2a.toml --out /scratch/fig2a --shards 6 --time 4:00:00 --dry-run
Each array task runs one shard (`run --shard I/N`); on SIGTERM (preemption, the time limit,
`scancel --signal=TERM --full`) or SIGUSR1 (sent two minutes before the time limit) it writes a
checkpoint, requeues itself and resumes there. A plain `scancel` cancels the task. The report job waits for the whole array (afterany). See docs/cluster.md.")]
pub struct Args {
    /// The spec (TOML).
    spec: PathBuf,
    /// Results folder, on a file system every node of the cluster sees.
    #[arg(long)]
    out: PathBuf,
    /// Multiply every step count.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Array tasks (default: the plan's independent trees, the largest useful number).
    #[arg(long, value_parser = at_least_one)]
    shards: Option<usize>,
    /// Slurm partition (default: the cluster's default).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task, in a form sbatch takes (default: twice the largest shard's
    /// estimate, at least 15 minutes; a task that reaches it requeues and resumes).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task; each task runs that many training jobs at once.
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    cpus_per_task: usize,
    /// Memory per task (sbatch's --mem, e.g. 4G).
    #[arg(long)]
    mem: Option<String>,
    /// Slurm account.
    #[arg(long)]
    account: Option<String>,
    /// More sbatch options, e.g. "--qos=long --constraint=avx2".
    #[arg(long, allow_hyphen_values = true)]
    extra: Option<String>,
    /// Write the scripts without submitting them.
    #[arg(long)]
    dry_run: bool,
}

/// sbatch's `--time`: minutes, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`.
fn check_time(t: &str) -> anyhow::Result<()> {
    let ok = !t.is_empty()
        && t.chars().all(|c| c.is_ascii_digit() || c == ':' || c == '-')
        && t.matches('-').count() <= 1
        && t.split(['-', ':']).all(|p| !p.is_empty())
        && t.matches(':').count() <= 2;
    if !ok {
        bail!(
            "--time `{t}`: expected minutes, H:M:S or D-H:M:S (as sbatch takes it), e.g. 4:00:00"
        );
    }
    Ok(())
}

/// `H:MM:SS` (or `D-HH:MM:SS`) for seconds `s`.
fn slurm_time(s: f64) -> String {
    let s = s.ceil() as u64;
    let (d, h, m, sec) = (s / 86400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{sec:02}")
    } else {
        format!("{h}:{m:02}:{sec:02}")
    }
}

/// `'s'` quoted for bash.
fn quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn absolute(p: &Path) -> anyhow::Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("cannot resolve {}", p.display()))
}

/// The `#SBATCH` lines every job of the sweep shares.
fn common_lines(a: &Args) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(p) = &a.partition {
        v.push(format!("#SBATCH --partition={p}"));
    }
    if let Some(acc) = &a.account {
        v.push(format!("#SBATCH --account={acc}"));
    }
    if let Some(e) = &a.extra {
        v.extend(e.split_whitespace().map(|o| format!("#SBATCH {o}")));
    }
    v
}

/// Submits `script` with sbatch and returns the job id.
fn sbatch(script: &Path, dependency: Option<&str>) -> anyhow::Result<String> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if let Some(d) = dependency {
        cmd.arg(format!("--dependency=afterany:{d}"));
    }
    let out = cmd.arg(script).output().map_err(|e| {
        anyhow::anyhow!(
            "cannot run sbatch ({e}): is this a Slurm login node? The scripts are written; submit them by hand, or use --dry-run"
        )
    })?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // --parsable prints `id` or `id;cluster`.
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() {
        bail!("sbatch {} printed no job id", script.display());
    }
    Ok(id)
}

/// `transfer-bench slurm`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(t) = &a.time {
        check_time(t)?;
    }
    let (compiled, text) = load_plan(&a.spec, a.scale)?;
    let plan = &compiled.plan;
    let trees = shard::trees(plan).len();
    let n = a.shards.unwrap_or(trees).max(1);
    if n > trees {
        eprintln!(
            "note: {n} shards of {trees} independent trees: {} array tasks will have nothing to do",
            n - trees
        );
    }
    let out = absolute(&a.out)?;
    // The folder gets the plan now, so a task never races to write it and a folder of another
    // plan is refused before anything is submitted.
    {
        let _lock = runner::lock(&out, None)?;
        runner::prepare(&tb_results::Store::new(&out), plan, &text, false, None)?;
    }
    let largest = shard::assign(plan, n)
        .iter()
        .map(|ts| ts.iter().map(|t| t.cost_s).sum::<f64>())
        .fold(0.0, f64::max);
    let time = a
        .time
        .clone()
        .unwrap_or_else(|| slurm_time((2.0 * largest / a.cpus_per_task as f64).max(900.0)));
    let bin = std::env::current_exe().context("cannot find the transfer-bench binary")?;
    let dir = out.join("slurm");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let paths = Paths {
        bin: quote(&bin.to_string_lossy()),
        out: quote(&out.to_string_lossy()),
        spec: quote(&out.join("spec.toml").to_string_lossy()),
        array: dir.join("array.sbatch"),
        report: dir.join("report.sbatch"),
        logs,
    };
    let (array_path, report_path) = (&paths.array, &paths.report);
    let array = array_script(&a, plan, n, &time, &paths);
    let report = report_script(&a, plan, &paths);
    for (path, lines) in [(array_path, &array), (report_path, &report)] {
        let body = lines.join("\n") + "\n";
        tb_util::fs::write_atomic(path, body.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    eprintln!(
        "{}: {n} array tasks, the largest about {} of training on {} CPU(s), time limit {time}",
        plan.name,
        fmt_duration(largest / a.cpus_per_task as f64),
        a.cpus_per_task
    );
    eprintln!("wrote {} and {}", array_path.display(), report_path.display());
    if a.dry_run {
        eprintln!(
            "dry run: submit with\n  sbatch {}\n  sbatch --dependency=afterany:<array job id> {}",
            array_path.display(),
            report_path.display()
        );
        return Ok(());
    }
    let array_id = sbatch(array_path, None)?;
    let report_id = sbatch(report_path, Some(&array_id))?;
    println!("array job {array_id} ({n} tasks), report job {report_id}");
    eprintln!(
        "watch with:\n  squeue -j {array_id},{report_id}\n  sacct -j {array_id},{report_id}\n  {} status {}",
        bin.display(),
        out.display()
    );
    Ok(())
}

/// What both scripts name: the binary, the results folder and its spec (quoted for bash),
/// the scripts themselves and the log folder.
struct Paths {
    bin: String,
    out: String,
    spec: String,
    array: PathBuf,
    report: PathBuf,
    logs: PathBuf,
}

/// The array job's script: task I runs shard I/n, requeueing itself when stopped at a
/// checkpoint.
fn array_script(a: &Args, plan: &Plan, n: usize, time: &str, p: &Paths) -> Vec<String> {
    let (b, o, spec, logs) = (&p.bin, &p.out, &p.spec, &p.logs);
    let mut array = vec![
        "#!/bin/bash".to_string(),
        format!(
            "# transfer-bench: {} (plan {}, scale {}) as {n} array tasks, one per shard.",
            plan.name, plan.hash, plan.scale
        ),
        format!(
            "# Written by `transfer-bench slurm`; edit freely and submit with `sbatch {}`.",
            p.array.display()
        ),
        format!(
            "# Array task I runs shard I/{n} (`transfer-bench plan SPEC --shards {n}` lists them);"
        ),
        "# resubmit one task with `sbatch --array=I` on this file.".into(),
        format!("#SBATCH --job-name=tb-{}", plan.name),
        format!("#SBATCH --array=0-{}", n - 1),
        format!("#SBATCH --cpus-per-task={}", a.cpus_per_task),
        format!("#SBATCH --time={time}"),
    ];
    if let Some(m) = &a.mem {
        array.push(format!("#SBATCH --mem={m}"));
    }
    array.extend(common_lines(a));
    array.extend([
        format!("#SBATCH --output={}/%A_%a.out", logs.display()),
        "#SBATCH --open-mode=append".into(),
        "# Requeued when preempted; SIGUSR1 to this script two minutes before the time limit.".into(),
        "#SBATCH --requeue".into(),
        "#SBATCH --signal=B:USR1@120".into(),
        String::new(),
        "# On SIGTERM (preemption, the time limit, `scancel --signal=TERM --full`) or SIGUSR1".into(),
        format!("# transfer-bench writes a checkpoint and exits with status {EXIT_UNFINISHED}; the task then requeues"),
        "# itself and resumes from there. It runs in the batch step, not under srun, which turns".into(),
        "# a SIGTERM it gets into SIGKILL for its step. This script passes on the signals that".into(),
        "# only it gets and waits for the checkpoint instead of dying.".into(),
        "trap 'kill -TERM \"$pid\" 2>/dev/null' TERM".into(),
        "trap 'kill -USR1 \"$pid\" 2>/dev/null' USR1".into(),
        "trap 'kill -INT \"$pid\" 2>/dev/null' INT".into(),
        format!("{b} run {spec} --out {o} --scale {} \\", plan.scale),
        format!("    --shard \"$SLURM_ARRAY_TASK_ID/{n}\" --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" &"),
        "pid=$!".into(),
        "# `wait` returns early when a trapped signal arrives: wait again until the run has ended.".into(),
        "while :; do".into(),
        "    wait \"$pid\"".into(),
        "    status=$?".into(),
        "    kill -0 \"$pid\" 2>/dev/null || break".into(),
        "done".into(),
        format!("if [ \"$status\" -eq {EXIT_UNFINISHED} ]; then"),
        "    echo \"transfer-bench: stopped at a checkpoint; requeueing job $SLURM_JOB_ID\"".into(),
        "    scontrol requeue \"$SLURM_JOB_ID\"".into(),
        "fi".into(),
        "exit \"$status\"".into(),
    ]);
    array
}

/// The report job's script, run once every array task has ended.
fn report_script(a: &Args, plan: &Plan, p: &Paths) -> Vec<String> {
    let (b, o, logs) = (&p.bin, &p.out, &p.logs);
    let mut report = vec![
        "#!/bin/bash".to_string(),
        format!("# transfer-bench: the report of {} once every array task has ended.", plan.name),
        "# `transfer-bench slurm` submits it with --dependency=afterany:<array job>; by hand:"
            .into(),
        format!("#   sbatch --dependency=afterany:JOBID {}", p.report.display()),
        format!("#SBATCH --job-name=tb-{}-report", plan.name),
        "#SBATCH --cpus-per-task=1".into(),
        "#SBATCH --time=0:30:00".into(),
    ];
    report.extend(common_lines(a));
    report.extend([
        format!("#SBATCH --output={}/report_%j.out", logs.display()),
        String::new(),
        format!("{b} status {o}"),
        format!("{b} report {o}"),
    ]);
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_checked_and_formatted_as_sbatch_takes_them() {
        for ok in ["30", "4:00:00", "1-12", "2-04:00:00", "90:00"] {
            check_time(ok).unwrap();
        }
        for bad in ["", "1h", "4::00", "1-2-3", "1:2:3:4"] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
        assert_eq!(slurm_time(900.0), "0:15:00");
        assert_eq!(slurm_time(90061.0), "1-01:01:01");
        assert_eq!(quote("/a b/it's"), r"'/a b/it'\''s'");
        assert_eq!(quote("/scratch/x-1"), "/scratch/x-1");
    }
}
