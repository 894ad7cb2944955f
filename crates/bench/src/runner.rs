//! The runner: carries out a plan's nodes in parallel (one single-threaded job per core by
//! default, parents before children), resumable, with one runner per results folder (lock).

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::fsutil::{write_atomic, write_json};
use crate::node::run_node;
use crate::plan::Plan;
use crate::store::{NodeStatus, Status, Store};
use crate::train::Outcome;
use crate::BenchError;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Parallel jobs (default: number of cores).
    pub jobs: usize,
    /// Run even if the folder holds results of a different plan.
    pub force: bool,
    /// Show progress bars.
    pub progress: bool,
    /// Set to stop every job after its next checkpoint (Ctrl-C).
    pub stop: Arc<AtomicBool>,
}

/// What a run of the runner achieved.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Nodes finished (including those done before).
    pub done: usize,
    /// Nodes that diverged.
    pub diverged: usize,
    /// Nodes that failed, with their errors.
    pub failed: Vec<(String, String)>,
    /// Nodes not run because a parent diverged or failed.
    pub blocked: usize,
    /// Nodes left unfinished (stopped).
    pub unfinished: usize,
    /// Wall time of this invocation, seconds.
    pub wall_s: f64,
}

/// Holds the folder's lock for as long as it lives.
pub struct FolderLock {
    _file: File,
}

/// Takes the exclusive lock of results folder `dir`; a second runner gets a clear error.
pub fn lock(dir: &Path) -> Result<FolderLock, BenchError> {
    std::fs::create_dir_all(dir).map_err(|e| BenchError::io(dir, e))?;
    let path = dir.join(".lock");
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| BenchError::io(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(FolderLock { _file: file }),
        Err(_) => Err(BenchError::invalid(format!(
            "{} is in use by another `transfer-bench run` (lock {}); wait for it to finish or use another --out",
            dir.display(),
            path.display()
        ))),
    }
}

/// Checks the folder against `plan` and records the spec and plan in it.
pub fn prepare(store: &Store, plan: &Plan, spec_text: &str, force: bool) -> Result<(), BenchError> {
    if let Some(old) = store.read_plan()? {
        if old.hash != plan.hash && !force {
            return Err(BenchError::invalid(format!(
                "{} holds results of a different spec or scale (plan {} there, {} now); use another --out, or --force to run this plan there (finished phases that are unchanged are kept)",
                store.dir.display(),
                old.hash,
                plan.hash
            )));
        }
    }
    write_atomic(&store.dir.join("spec.toml"), spec_text.as_bytes())?;
    write_json(&store.plan_path(), plan)
}

struct Sched {
    status: BTreeMap<String, Status>,
    running: HashSet<String>,
}

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .expect("valid template")
        .progress_chars("=> ")
}

/// `run-id phase env` of a node (its first run; shared nodes say how many runs share them).
fn job_label(plan: &Plan, node: &crate::plan::Node) -> String {
    let run = node
        .runs
        .first()
        .and_then(|id| plan.runs.iter().find(|r| &r.id == id));
    let phase = run
        .and_then(|r| r.phases.iter().find(|p| p.node == node.id))
        .map_or("", |p| p.name.as_str());
    let shared = if node.runs.len() > 1 {
        format!(" (+{} runs)", node.runs.len() - 1)
    } else {
        String::new()
    };
    format!(
        "{} {phase}{shared} {}",
        node.runs.first().map_or("", String::as_str),
        node.env.label()
    )
}

/// Runs every node of `plan` that is not done yet.
pub fn run(plan: &Plan, store: &Store, opts: &RunOptions) -> Result<RunSummary, BenchError> {
    let started = Instant::now();
    let mut sched = Sched {
        status: BTreeMap::new(),
        running: HashSet::new(),
    };
    for n in &plan.nodes {
        let mut s = store.node_status(&n.id);
        // A failure is retried on a rerun; divergence is a result.
        if s.status == Status::Failed || s.status == Status::Blocked {
            s = NodeStatus {
                status: Status::Pending,
                ..s
            };
            s.error = None;
            store.set_node_status(&n.id, &s)?;
        }
        sched.status.insert(n.id.clone(), s.status);
    }
    for run in &plan.runs {
        store.write_manifest(plan, run)?;
    }
    let multi = MultiProgress::with_draw_target(if opts.progress {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let total_steps: u64 = plan.nodes.iter().map(|n| n.steps).sum();
    let overall = multi.add(ProgressBar::new(total_steps));
    overall.set_style(style(
        "{prefix:.bold} [{elapsed_precise}] [{wide_bar}] {pos}/{len} steps  ETA {eta}  {msg}",
    ));
    overall.set_prefix(plan.name.clone());
    // Steps already done, finished nodes and the checkpointed part of unfinished ones.
    let done_steps: u64 = plan
        .nodes
        .iter()
        .map(|n| store.node_status(&n.id).phase_step.min(n.steps))
        .sum();
    overall.set_position(done_steps);
    let phases_done = Arc::new(std::sync::atomic::AtomicUsize::new(
        plan.nodes
            .iter()
            .filter(|n| sched.status[&n.id] == Status::Done)
            .count(),
    ));
    overall.set_message(format!(
        "{}/{} phases done",
        phases_done.load(Ordering::Relaxed),
        plan.nodes.len()
    ));
    let state = Arc::new((Mutex::new(sched), Condvar::new()));
    let failures: Arc<Mutex<Vec<(String, String)>>> = Arc::default();
    let jobs = opts.jobs.max(1);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let (state, failures, multi, overall, phases_done) = (
                state.clone(),
                failures.clone(),
                &multi,
                &overall,
                phases_done.clone(),
            );
            scope.spawn(move || loop {
                let node = {
                    let (lock, cvar) = &*state;
                    let mut s = lock.lock().unwrap();
                    loop {
                        if opts.stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let ready = plan.nodes.iter().find(|n| {
                            let st = s.status[&n.id];
                            !s.running.contains(&n.id)
                                && matches!(st, Status::Pending | Status::Running)
                                && n.parent
                                    .as_ref()
                                    .is_none_or(|p| s.status[p] == Status::Done)
                        });
                        if let Some(n) = ready {
                            s.running.insert(n.id.clone());
                            break n;
                        }
                        // Block children of nodes that cannot finish.
                        let mut changed = false;
                        for n in &plan.nodes {
                            if let Some(p) = &n.parent {
                                let ps = s.status[p];
                                if matches!(ps, Status::Diverged | Status::Failed | Status::Blocked)
                                    && s.status[&n.id] == Status::Pending
                                {
                                    s.status.insert(n.id.clone(), Status::Blocked);
                                    changed = true;
                                }
                            }
                        }
                        if changed {
                            cvar.notify_all();
                            continue;
                        }
                        if s.running.is_empty() {
                            return;
                        }
                        s = cvar.wait(s).unwrap();
                    }
                };
                let bar = multi.add(ProgressBar::new(node.steps));
                bar.set_style(style("  {prefix:<60!} [{bar:30}] {pos:>7}/{len:7} {msg}"));
                bar.set_prefix(job_label(plan, node));
                let result = run_node(
                    plan,
                    store,
                    node,
                    opts.stop.clone(),
                    Some(bar.clone()),
                    Some(overall.clone()),
                );
                if matches!(result, Ok(Outcome::Done)) {
                    let n = phases_done.fetch_add(1, Ordering::Relaxed) + 1;
                    overall.set_message(format!("{n}/{} phases done", plan.nodes.len()));
                }
                bar.finish_and_clear();
                let status = match result {
                    Ok(Outcome::Done) => Status::Done,
                    Ok(Outcome::Diverged { .. }) => Status::Diverged,
                    Ok(Outcome::Stopped) => Status::Running,
                    Err(e) => {
                        let msg = e.to_string();
                        let mut s = store.node_status(&node.id);
                        s.status = Status::Failed;
                        s.error = Some(msg.clone());
                        let _ = store.set_node_status(&node.id, &s);
                        failures.lock().unwrap().push((node.id.clone(), msg));
                        Status::Failed
                    }
                };
                for run in plan.runs.iter().filter(|r| node.runs.contains(&r.id)) {
                    let _ = store.write_manifest(plan, run);
                }
                let (lock, cvar) = &*state;
                let mut s = lock.lock().unwrap();
                s.running.remove(&node.id);
                s.status.insert(
                    node.id.clone(),
                    if status == Status::Running {
                        Status::Running
                    } else {
                        status
                    },
                );
                if status == Status::Running {
                    // Stopped: do not pick it up again in this invocation.
                    s.status.insert(node.id.clone(), Status::Blocked);
                }
                cvar.notify_all();
            });
        }
    });
    overall.finish_and_clear();
    let mut summary = RunSummary {
        wall_s: started.elapsed().as_secs_f64(),
        ..Default::default()
    };
    for n in &plan.nodes {
        let s = store.node_status(&n.id);
        match s.status {
            Status::Done => summary.done += 1,
            Status::Diverged => summary.diverged += 1,
            Status::Failed => {}
            Status::Pending => {
                let parent_bad = n.parent.as_ref().is_some_and(|p| {
                    matches!(
                        store.node_status(p).status,
                        Status::Diverged | Status::Failed | Status::Blocked
                    )
                });
                if parent_bad {
                    summary.blocked += 1;
                    store.set_node_status(
                        &n.id,
                        &NodeStatus {
                            status: Status::Blocked,
                            ..s
                        },
                    )?;
                } else {
                    summary.unfinished += 1;
                }
            }
            Status::Blocked => summary.blocked += 1,
            Status::Running => summary.unfinished += 1,
        }
    }
    summary.failed = failures.lock().unwrap().clone();
    for run in &plan.runs {
        store.write_run_evals(run)?;
        store.write_manifest(plan, run)?;
    }
    Ok(summary)
}
