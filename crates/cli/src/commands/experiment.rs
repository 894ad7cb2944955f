//! `transfer-bench run`, `plan` and `export`: experiments from a spec.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use anyhow::bail;
use tb_bench::estimate::{fmt_duration, wall_seconds};
use tb_bench::plan::{self, Compiled};
use tb_bench::runner::{self, RunOptions};
use tb_bench::shard::{self, Shard};
use tb_results::{Plan, Status, Store};

use super::signals::stop_flag;

/// Exit status of a run stopped before its end (a signal): rerun to resume (EX_TEMPFAIL).
pub const EXIT_UNFINISHED: i32 = 75;

/// clap's parser of a count of at least 1 (`--shards`, `--cpus-per-task`).
pub fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{s}`: give a whole number of at least 1")),
    }
}

/// One training job per core.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run the experiments of a spec (resumes what is unfinished).
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench run experiments/paper/fig4a.toml --scale 0.1
  transfer-bench run my_spec.toml --out results/my_spec --jobs 2
Rerunning the same command resumes: finished phases are skipped, unfinished ones continue from
their last checkpoint. Ctrl-C, SIGTERM or SIGUSR1 stop after writing a checkpoint (exit status
75: rerun to resume).
On a cluster: `--shard I/N` runs shard I (0-based) of N; in a Slurm array task the shard comes
from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (see `transfer-bench slurm`, docs/cluster.md).")]
pub struct RunArgs {
    /// The spec (TOML), see docs/spec.md.
    spec: PathBuf,
    /// Results folder (default results/<spec name>, with -x<scale> when scaled).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Parallel jobs, one single-threaded training each (default: number of cores; more than
    /// the phases to run are not started).
    #[arg(long, value_parser = at_least_one)]
    jobs: Option<usize>,
    /// Multiply every step count (and evaluation/checkpoint interval, random start steps).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Run even if the folder holds results of another spec (unchanged finished phases are kept).
    #[arg(long)]
    force: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Run only shard I of N (0-based): whole independent trees of the plan, balanced by cost.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// The number of shards when the index comes from the environment (Kubernetes'
    /// JOB_COMPLETION_INDEX; Slurm's array count is read from SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "N", conflicts_with = "shard", value_parser = at_least_one)]
    shards: Option<usize>,
    /// Also log every done run to this Weights & Biases project once the report is written
    /// (as the spec's `[report] wandb`; through Python: docs/python.md, "W&B").
    #[arg(long, value_name = "PROJECT")]
    wandb: Option<String>,
}

/// Print the runs and phases of a spec, the training steps and a wall-time estimate.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  transfer-bench plan experiments/paper/fig2a.toml --scale 0.1")]
pub struct PlanArgs {
    /// The spec (TOML).
    spec: PathBuf,
    /// Multiply every step count.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Parallel jobs assumed by the estimate.
    #[arg(long, value_parser = at_least_one)]
    jobs: Option<usize>,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
    /// Print how the plan splits into N shards (`run --shard I/N`), with each one's estimate.
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    shards: Option<usize>,
    /// Estimate at the reference speed of docs/benchmarks.md, without first measuring this
    /// machine (a 1-3 s training run).
    #[arg(long)]
    no_calibrate: bool,
}

/// This machine's speed against the estimate's reference table, and the sentence that says
/// where it comes from.
fn machine_speed(skip: bool) -> anyhow::Result<(f64, String)> {
    if skip {
        return Ok((1.0, "at docs/benchmarks.md's reference speed (--no-calibrate)".into()));
    }
    let (measured, factor) = tb_bench::estimate::calibrate()?;
    let (env, steps) = tb_bench::estimate::CALIBRATION;
    Ok((
        factor,
        format!(
            "this machine trains TD3 on {env} at {measured:.0} steps/s, measured just now over {steps} steps, {factor:.2}x docs/benchmarks.md's reference"
        ),
    ))
}

/// Write report.html, report.md, metrics.csv and plots/ for a results folder.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench report results/fig4a-x0.1\nThe report reads only the results folder, so it can be redrawn from old or merged results."
)]
pub struct ReportArgs {
    /// Results folder.
    dir: PathBuf,
    /// Report even if some finished phases' results are damaged (their runs count as not done).
    #[arg(long)]
    allow_damaged: bool,
    /// Also log every done run to this Weights & Biases project (as the spec's `[report] wandb`).
    #[arg(long, value_name = "PROJECT")]
    wandb: Option<String>,
}

/// Draws the report's clips when the spec asks for them (`[report] videos = true`); a
/// failure is said and the report written without them.
fn clips(dir: &Path) {
    match tb_bench::clips::write_clips(dir) {
        Ok(w) if w.drawn + w.kept + w.skipped > 0 => {
            let why = if w.skipped > 0 { " (the report says why)" } else { "" };
            eprintln!(
                "clips: {} drawn, {} unchanged, {} runs without one{why}",
                w.drawn, w.kept, w.skipped
            )
        }
        Ok(_) => {}
        Err(e) => eprintln!("could not draw the report's clips: {e}"),
    }
}

/// Logs the folder's done runs to W&B when a project is named (here or in the spec), through
/// Python's `transfer_bench.integrations.wandb`; a failure is said, not fatal.
fn wandb(dir: &Path, project: Option<&str>) {
    let spec_project = Store::new(dir).plan().ok().and_then(|p| p.report.wandb);
    let Some(project) = project.map(str::to_string).or(spec_project) else { return };
    let python = std::env::var("TRANSFER_BENCH_WANDB_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = std::process::Command::new(&python)
        .args(["-m", "transfer_bench.integrations.wandb"])
        .arg(dir)
        .args(["--project", &project])
        .output();
    match out {
        Ok(o) if o.status.success() => eprint!("{}", String::from_utf8_lossy(&o.stdout)),
        Ok(o) => {
            let err = String::from_utf8_lossy(&o.stderr);
            let tail: Vec<&str> = err.lines().rev().take(3).collect();
            eprintln!(
                "could not log to W&B with {python} ({}): {}\nW&B logging needs a Python with transfer_bench and wandb (pip install transfer_bench-*.whl wandb); set TRANSFER_BENCH_WANDB_PYTHON to it, then rerun `transfer-bench report {} --wandb {project}`",
                o.status,
                tail.into_iter().rev().collect::<Vec<_>>().join(" | "),
                dir.display()
            );
        }
        Err(e) => eprintln!(
            "could not log to W&B: cannot start {python} ({e}); set TRANSFER_BENCH_WANDB_PYTHON to a Python with transfer_bench and wandb"
        ),
    }
}

pub fn report(a: ReportArgs) -> anyhow::Result<()> {
    warn_unknown_nodes(&Store::new(&a.dir))?;
    clips(&a.dir);
    let r = tb_report::write_report_with(&a.dir, a.allow_damaged)?;
    eprintln!("report of {} runs ({} not done): {}", r.runs, r.unfinished, r.html.display());
    wandb(&a.dir, a.wandb.as_deref());
    Ok(())
}

/// Write one tidy CSV of every evaluation in a results folder.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench export results/fig4a -o fig4a.csv\n  python -c \"import pandas; print(pandas.read_csv('fig4a.csv').head())\""
)]
pub struct ExportArgs {
    /// Results folder.
    dir: PathBuf,
    /// Output file (default DIR/all_evals.csv).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Export even if some finished phases' results are damaged (their rows are left out).
    #[arg(long)]
    allow_damaged: bool,
}

/// Warns of node folders that the folder's plan does not list (a plan.json swapped in, or
/// phases of a plan run there before with `--force`): the report covers the plan's alone.
fn warn_unknown_nodes(store: &Store) -> anyhow::Result<()> {
    let plan = store.plan()?;
    let Ok(entries) = std::fs::read_dir(store.dir.join("nodes")) else {
        return Ok(());
    };
    let mut unknown: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !tb_util::fs::is_temp_name(n) && plan.node(n).is_none())
        .collect();
    if !unknown.is_empty() {
        unknown.sort();
        eprintln!(
            "note: nodes/ holds {} phase folder(s) that plan.json (plan {} of `{}`) does not list, e.g. {}; they are not in the report (was plan.json replaced, or another spec run here with --force?)",
            unknown.len(),
            plan.hash,
            plan.name,
            unknown[0]
        );
    }
    Ok(())
}

/// Whether `path` is one of `names` inside `dir` (compared as canonical paths).
fn same_file_in(path: &Path, dir: &Path, names: &[&str]) -> bool {
    let Ok(target) = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .canonicalize()
    else {
        return false;
    };
    let target = target.join(path.file_name().unwrap_or_default());
    names.iter().any(|n| dir.join(n).canonicalize().is_ok_and(|p| p == target))
}

pub fn load_plan(spec: &Path, scale: f64) -> anyhow::Result<(Compiled, String)> {
    if !spec.exists() && tb_bench::presets::text(&spec.to_string_lossy()).is_some() {
        eprintln!("note: {} is not a file here: the built-in preset of that name", spec.display());
    }
    let (spec, text) = tb_bench::presets::read_spec(spec)?;
    let compiled = plan::compile(&spec, scale)?;
    for w in compiled.warnings() {
        eprintln!("warning: {w}");
    }
    Ok((compiled, text))
}

pub fn default_out(plan: &Plan) -> PathBuf {
    if plan.scale == 1.0 {
        PathBuf::from("results").join(&plan.name)
    } else {
        PathBuf::from("results").join(format!("{}-x{}", plan.name, plan.scale))
    }
}

/// Runs a plan (or one shard of it) into `out`, printing a summary; the error lists failed
/// phases. Exits with [`EXIT_UNFINISHED`] when a signal stopped it before the end.
/// How `execute` runs a plan.
pub struct Execution<'a> {
    /// Parallel jobs.
    pub jobs: usize,
    /// Run even if the folder holds results of another spec.
    pub force: bool,
    /// Progress bars.
    pub progress: bool,
    /// Only this shard.
    pub shard: Option<Shard>,
    /// Log the done runs to this W&B project after the report.
    pub wandb: Option<&'a str>,
}

pub fn execute(
    compiled: &Compiled,
    spec_text: &str,
    out: &Path,
    how: &Execution,
) -> anyhow::Result<()> {
    let Execution { jobs, force, progress, shard, wandb: wandb_project } = *how;
    let plan = &compiled.plan;
    let store = Store::new(out);
    let only = shard.map(|s| shard::work(plan, s).nodes);
    let _lock = runner::lock(out, shard)?;
    runner::prepare(&store, plan, spec_text, force, only.as_ref())?;
    if let Some(s) = shard {
        shard::record(&store, s, jobs)?;
        let n = only.as_ref().map_or(0, |o| o.len());
        eprintln!("shard {s}: {n} of {} phases", plan.nodes.len());
    }
    let stop = stop_flag();
    // A job per phase at most: more would only sit idle.
    let phases = only.as_ref().map_or(plan.nodes.len(), BTreeSet::len);
    let opts = RunOptions { jobs: jobs.min(phases.max(1)), progress, stop: stop.clone(), only };
    let s = runner::run(compiled, &store, &opts)?;
    let label = shard.map_or(plan.name.clone(), |sh| format!("{} shard {sh}", plan.name));
    if shard.is_some() && s.elsewhere + s.external == plan.nodes.len() {
        eprintln!("this shard has nothing to do (more shards than the plan's independent trees)");
    }
    eprintln!(
        "{label}: {} of {} phases done, {} diverged, {} blocked, {} failed, {} unfinished, in {}; results in {}",
        s.done,
        plan.nodes.len() - s.elsewhere - s.external,
        s.diverged,
        s.blocked,
        s.failed.len(),
        s.unfinished,
        fmt_duration(s.wall_s),
        out.display()
    );
    for (node, e) in &s.failed {
        eprintln!("  failed: {node}: {e}");
    }
    if s.external > 0 {
        eprintln!(
            "{} phases of external algorithms ({}) are not run here: their own code records them (transfer_bench.Recorder, docs/python.md)",
            s.external,
            plan.external.join(", ")
        );
    }
    if s.unfinished > 0 {
        eprintln!("unfinished: rerun the same command to resume");
    }
    // A shard writes the report only once every shard has finished (the last one does).
    let all_ended = shard.is_none() || all_nodes_ended(&store, plan)?;
    if all_ended {
        clips(out);
        match tb_report::write_report(out) {
            Ok(r) => eprintln!("report: {}", r.html.display()),
            Err(e) => eprintln!("could not write the report: {e}"),
        }
        wandb(out, wandb_project);
    } else {
        eprintln!(
            "other shards are not done: `transfer-bench report {}` once they are",
            out.display()
        );
    }
    // Stopped with work left: 75 first, so that a scheduler requeues (failed phases are
    // retried by the rerun too).
    if s.unfinished > 0 && stop.load(Ordering::Relaxed) {
        std::process::exit(EXIT_UNFINISHED);
    }
    if !s.failed.is_empty() {
        bail!("{} phase(s) failed", s.failed.len());
    }
    Ok(())
}

/// Whether every node of the plan's built-in algorithms is done or diverged (an external
/// algorithm's nodes are recorded by its own code, whenever it runs).
fn all_nodes_ended(store: &Store, plan: &Plan) -> anyhow::Result<bool> {
    for n in plan.nodes.iter().filter(|n| !plan.is_external(&n.algo)) {
        if !matches!(store.node_status(&n.id)?.status, Status::Done | Status::Diverged) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The shard to run: `--shard`, else the scheduler's environment (with a line saying so).
fn shard_of(a: &RunArgs) -> anyhow::Result<Option<Shard>> {
    if let Some(s) = a.shard {
        return Ok(Some(s));
    }
    let found = shard::from_env(|k| std::env::var(k).ok(), a.shards)?;
    if let Some((s, source)) = &found {
        eprintln!("shard {s} from {source}");
    } else if let Some(n) = a.shards {
        bail!("--shards {n} needs the shard index from JOB_COMPLETION_INDEX or SLURM_ARRAY_TASK_ID; neither is set (use --shard I/{n})");
    }
    Ok(found.map(|(s, _)| s))
}

/// `transfer-bench run`.
pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let shard = shard_of(&a)?;
    let (compiled, text) = load_plan(&a.spec, a.scale)?;
    let out = a.out.unwrap_or_else(|| default_out(&compiled.plan));
    let jobs = a.jobs.unwrap_or_else(default_jobs);
    let how =
        Execution { jobs, force: a.force, progress: !a.quiet, shard, wandb: a.wandb.as_deref() };
    execute(&compiled, &text, &out, &how)
}

/// Prints how `plan` splits into `n` shards, estimated on a machine `speed` times the
/// reference's.
fn print_shards(plan: &Plan, n: usize, jobs: usize, (speed, why): &(f64, String)) {
    let trees = shard::trees(plan).len();
    println!(
        "{} shards of {} independent trees (the largest useful number of shards is {trees}); estimates: {why}",
        n.max(1),
        trees
    );
    for (i, ts) in shard::assign(plan, n).iter().enumerate() {
        let cost: f64 = ts.iter().map(|t| t.cost_s).sum::<f64>() / speed;
        let nodes: usize = ts.iter().map(|t| t.nodes.len()).sum();
        let runs: Vec<&str> = ts.iter().flat_map(|t| t.runs.iter().map(String::as_str)).collect();
        println!(
            "  shard {i}/{n}: {} runs, {nodes} phases, estimated {} on one core ({} with {jobs} jobs)",
            runs.len(),
            fmt_duration(cost),
            fmt_duration(cost / jobs.max(1) as f64),
        );
        for r in runs {
            println!("    {r}");
        }
    }
}

/// `transfer-bench plan`.
pub fn plan(a: PlanArgs) -> anyhow::Result<()> {
    let (compiled, _) = load_plan(&a.spec, a.scale)?;
    let plan = &compiled.plan;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(());
    }
    let jobs = a.jobs.unwrap_or_else(default_jobs);
    let speed = machine_speed(a.no_calibrate)?;
    if let Some(n) = a.shards {
        print_shards(plan, n, jobs, &speed);
        return Ok(());
    }
    println!(
        "{} (plan {}, scale {}): {} runs, {} training phases",
        plan.name,
        plan.hash,
        plan.scale,
        plan.runs.len(),
        plan.nodes.len()
    );
    println!(
        "evaluation every {} steps over {} episodes; checkpoints every {} steps",
        plan.loop_config.eval_every,
        plan.loop_config.eval_episodes,
        plan.loop_config.checkpoint_every
    );
    for r in &plan.runs {
        let phases: Vec<String> = r
            .phases
            .iter()
            .map(|p| {
                let t = p
                    .transfer_in
                    .as_ref()
                    .map_or(String::new(), |t| format!("--[{}]--> ", t.layers));
                format!("{t}{} {} {}", p.name, p.env.label(), p.steps)
            })
            .collect();
        println!("  {:<48} {}", r.id, phases.join(" "));
    }
    let (shared, unshared) = plan.total_steps();
    println!(
        "training steps: {shared} with sharing, {unshared} without ({} saved)",
        unshared - shared
    );
    println!(
        "estimated wall time with {jobs} job(s): {} ({})",
        fmt_duration(wall_seconds(plan, jobs, speed.0)),
        speed.1
    );
    Ok(())
}

pub fn export(a: ExportArgs) -> anyhow::Result<()> {
    let store = Store::new(&a.dir);
    let plan = store.plan()?;
    let damaged = store.damaged(&plan)?;
    if !damaged.is_empty() && !a.allow_damaged {
        return Err(tb_results::complete::damage_error(&a.dir, &plan, &damaged).into());
    }
    let out = a.output.unwrap_or_else(|| a.dir.join("all_evals.csv"));
    let protected = ["plan.json", "spec.toml", "metrics.csv", "report.md", "report.html"];
    if same_file_in(&out, &a.dir, &protected) {
        bail!(
            "{}: export would overwrite a file of the results folder; write to another file (default DIR/all_evals.csv)",
            out.display()
        );
    }
    let skip: Vec<String> = damaged.into_iter().map(|d| d.node).collect();
    let rows = store.export_rows(&plan, &skip)?;
    tb_results::evals::write_export(&out, &rows)?;
    let repeats = rows.iter().filter(|r| r.2).count();
    eprintln!(
        "{} rows from {} runs, {repeats} of them marked `duplicate` (a shared phase listed again under a later run) -> {}",
        rows.len(),
        plan.runs.len(),
        out.display()
    );
    Ok(())
}
