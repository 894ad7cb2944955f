//! `transfer-bench run`, `plan` and `export`: experiments from a spec.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context};
use tb_bench::estimate::{fmt_duration, wall_seconds};
use tb_bench::plan::{self, Compiled};
use tb_bench::runner::{self, RunOptions};
use tb_bench::spec::Spec;
use tb_results::{Plan, Store};

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run the experiments of a spec (resumes what is unfinished).
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench run experiments/paper/fig4a.toml --scale 0.1
  transfer-bench run my_spec.toml --out results/my_spec --jobs 2
Rerunning the same command resumes: finished phases are skipped, unfinished ones continue from
their last checkpoint. Ctrl-C stops after writing a checkpoint.")]
pub struct RunArgs {
    /// The spec (TOML), see docs/spec.md.
    spec: PathBuf,
    /// Results folder (default results/<spec name>, with -x<scale> when scaled).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Parallel jobs, one single-threaded training each (default: number of cores).
    #[arg(long)]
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
    #[arg(long)]
    jobs: Option<usize>,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
}

/// Write report.html, report.md, metrics.csv and plots/ for a results folder.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  transfer-bench report results/fig4a-x0.1\nThe report reads only the results folder, so it can be redrawn from old or merged results."
)]
pub struct ReportArgs {
    /// Results folder.
    dir: PathBuf,
}

pub fn report(a: ReportArgs) -> anyhow::Result<()> {
    let r = tb_report::write_report(&a.dir)?;
    eprintln!("report of {} runs ({} not done): {}", r.runs, r.unfinished, r.html.display());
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
}

pub fn load_plan(spec: &Path, scale: f64) -> anyhow::Result<(Compiled, String)> {
    let text = std::fs::read_to_string(spec)
        .with_context(|| format!("cannot read spec {}", spec.display()))?;
    let spec = Spec::from_file(spec)?;
    Ok((plan::compile(&spec, scale)?, text))
}

pub fn default_out(plan: &Plan) -> PathBuf {
    if plan.scale == 1.0 {
        PathBuf::from("results").join(&plan.name)
    } else {
        PathBuf::from("results").join(format!("{}-x{}", plan.name, plan.scale))
    }
}

/// Installs the Ctrl-C handler: the first stops jobs after a checkpoint, the second exits.
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if s.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting without a checkpoint");
            std::process::exit(130);
        }
        eprintln!("\nstopping: each job writes a checkpoint; rerun the same command to resume");
    });
    stop
}

/// Runs a plan into `out`, printing a summary; the error lists failed phases.
pub fn execute(
    compiled: &Compiled,
    spec_text: &str,
    out: &Path,
    jobs: usize,
    force: bool,
    progress: bool,
) -> anyhow::Result<()> {
    let plan = &compiled.plan;
    let store = Store::new(out);
    let _lock = runner::lock(out)?;
    runner::prepare(&store, plan, spec_text, force)?;
    let opts = RunOptions { jobs, progress, stop: stop_flag() };
    let s = runner::run(compiled, &store, &opts)?;
    eprintln!(
        "{}: {} of {} phases done, {} diverged, {} blocked, {} failed, {} unfinished, in {}; results in {}",
        plan.name,
        s.done,
        plan.nodes.len(),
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
    if s.unfinished > 0 {
        eprintln!("unfinished: rerun the same command to resume");
    }
    match tb_report::write_report(out) {
        Ok(r) => eprintln!("report: {}", r.html.display()),
        Err(e) => eprintln!("could not write the report: {e}"),
    }
    if !s.failed.is_empty() {
        bail!("{} phase(s) failed", s.failed.len());
    }
    Ok(())
}

pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let (compiled, text) = load_plan(&a.spec, a.scale)?;
    let out = a.out.unwrap_or_else(|| default_out(&compiled.plan));
    execute(&compiled, &text, &out, a.jobs.unwrap_or_else(default_jobs), a.force, !a.quiet)
}

pub fn plan(a: PlanArgs) -> anyhow::Result<()> {
    let (compiled, _) = load_plan(&a.spec, a.scale)?;
    let plan = &compiled.plan;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(());
    }
    let jobs = a.jobs.unwrap_or_else(default_jobs);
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
        "estimated wall time with {jobs} job(s): {} (from measured speed, docs/benchmarks.md)",
        fmt_duration(wall_seconds(plan, jobs))
    );
    Ok(())
}

pub fn export(a: ExportArgs) -> anyhow::Result<()> {
    let store = Store::new(&a.dir);
    let plan = store.plan()?;
    let mut rows = Vec::new();
    for r in &plan.runs {
        rows.extend(store.run_rows(r)?);
    }
    let out = a.output.unwrap_or_else(|| a.dir.join("all_evals.csv"));
    tb_results::evals::write(&out, &rows)?;
    eprintln!("{} rows from {} runs -> {}", rows.len(), plan.runs.len(), out.display());
    Ok(())
}
