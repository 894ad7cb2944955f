//! The runner: carries out a plan's nodes in parallel (one single-threaded job per core by
//! default, parents before children), resumable. One runner per results folder, or one per
//! shard of it ([`crate::shard`]); each node is locked while it trains.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

use tb_results::{Node, NodeStatus, Plan, RunPlan, Status, Store};

use crate::node::run_node;
use crate::plan::Compiled;
use crate::progress::Progress;
use crate::shard::Shard;
use crate::train::Outcome;
use crate::BenchError;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Parallel jobs (default: number of cores).
    pub jobs: usize,
    /// Show progress (bars on a terminal, plain lines otherwise).
    pub progress: bool,
    /// Set to stop every job after its next checkpoint (Ctrl-C, SIGTERM, SIGUSR1).
    pub stop: Arc<AtomicBool>,
    /// The nodes to run (a shard's), all when `None`; their runs' manifests and logs are
    /// written, the others' left to their own runners.
    pub only: Option<BTreeSet<String>>,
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
    /// Nodes left unfinished (stopped, or not reached).
    pub unfinished: usize,
    /// Nodes left to other shards.
    pub elsewhere: usize,
    /// Nodes of external algorithms (recorded from Python, never run here).
    pub external: usize,
    /// Wall time of this invocation, seconds.
    pub wall_s: f64,
}

/// Holds a results folder's locks for as long as it lives.
pub struct FolderLock {
    _files: Vec<File>,
}

fn open_lock(path: &Path) -> Result<File, BenchError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| BenchError::io(dir, e))?;
    }
    File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(|e| BenchError::io(path, e))
}

fn in_use(dir: &Path, holder: &str, path: &Path) -> BenchError {
    BenchError::invalid(format!(
        "{} is in use by {holder} (lock {}); wait for it to finish, or use another folder",
        dir.display(),
        path.display()
    ))
}

/// Tries a lock: `Ok(true)` taken, `Ok(false)` held by another process; any other failure
/// (a file system without `flock`, e.g. NFS without lockd) is an error, never "busy".
fn try_take(file: &File, path: &Path, shared: bool) -> Result<bool, BenchError> {
    let r = if shared { file.try_lock_shared() } else { file.try_lock() };
    match r {
        Ok(()) => Ok(true),
        Err(std::fs::TryLockError::WouldBlock) => Ok(false),
        Err(std::fs::TryLockError::Error(e)) => Err(BenchError::io(
            path,
            format!("cannot lock ({e}); the results folder must be on a file system with flock (on Lustre mount with -o flock)"),
        )),
    }
}

/// Takes the lock of results folder `dir`: exclusive for a whole-plan runner; for a runner of
/// `shard`, the folder shared with the other shards and the shard exclusive. A second runner
/// of the same folder (or shard) gets a clear error.
pub fn lock(dir: &Path, shard: Option<Shard>) -> Result<FolderLock, BenchError> {
    match shard {
        None => {
            let path = dir.join(".lock");
            let folder = open_lock(&path)?;
            if try_take(&folder, &path, false)? {
                Ok(FolderLock { _files: vec![folder] })
            } else {
                Err(in_use(
                    dir,
                    "another transfer-bench process (a runner, a shard or a Python Recorder)",
                    &path,
                ))
            }
        }
        Some(s) => {
            lock_part(dir, &format!("shard-{}-of-{}", s.index, s.count), &format!("shard {s}"))
        }
    }
}

/// Takes the folder shared with other parts (shards, recorders of external algorithms) and
/// part `name` exclusive (`DIR/.lock-NAME`); `what` names the part in the error.
pub fn lock_part(dir: &Path, name: &str, what: &str) -> Result<FolderLock, BenchError> {
    let path = dir.join(".lock");
    let folder = open_lock(&path)?;
    if !try_take(&folder, &path, true)? {
        return Err(in_use(dir, "a transfer-bench run of the whole plan", &path));
    }
    let path = dir.join(format!(".lock-{name}"));
    let own = open_lock(&path)?;
    if try_take(&own, &path, false)? {
        Ok(FolderLock { _files: vec![folder, own] })
    } else {
        Err(in_use(dir, &format!("another transfer-bench process on {what}"), &path))
    }
}

/// Whether node `id` is being trained by some process now (its lock is held).
pub fn node_busy(store: &Store, id: &str) -> bool {
    let path = store.node_dir(id).join(".lock");
    match File::options().write(true).open(&path) {
        Ok(f) => matches!(f.try_lock_shared(), Err(std::fs::TryLockError::WouldBlock)),
        Err(_) => false,
    }
}

/// Node `id`'s lock if it is free now (no retry).
fn lock_node_now(store: &Store, id: &str) -> Result<Option<File>, BenchError> {
    let path = store.node_dir(id).join(".lock");
    let f = open_lock(&path)?;
    Ok(try_take(&f, &path, false)?.then_some(f))
}

/// Takes node `id`'s lock for as long as its training runs; `None` when another process
/// holds it. Retries briefly: `transfer-bench status` holds each node's lock for an instant
/// to see whether it is busy.
pub fn lock_node(store: &Store, id: &str) -> Result<Option<File>, BenchError> {
    let path = store.node_dir(id).join(".lock");
    let f = open_lock(&path)?;
    for _ in 0..20 {
        if try_take(&f, &path, false)? {
            return Ok(Some(f));
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    Ok(None)
}

/// Checks the folder against `plan`, removes the temp files a killed run left, and records
/// the spec and plan in it. Call it holding the folder's [`lock`]. With `only` (a shard's
/// nodes) it cleans only those nodes' folders that no other process holds, since other shards
/// may be writing into theirs, and writes the plan only when the folder has none or another.
pub fn prepare(
    store: &Store,
    plan: &Plan,
    spec_text: &str,
    force: bool,
    only: Option<&BTreeSet<String>>,
) -> Result<(), BenchError> {
    // Runners of several shards may start at once on an empty folder: one at a time checks
    // it and writes the plan, so none sees another's half-written folder as foreign.
    let path = store.dir.join(".lock-prepare");
    let guard = open_lock(&path)?;
    guard.lock().map_err(|e| BenchError::io(&path, format!("cannot lock ({e})")))?;
    let old = store.read_plan()?;
    if old.is_none() {
        refuse_foreign(&store.dir)?;
    }
    if let Some(old) = old {
        if old.hash != plan.hash && !force {
            let hint = if old.external.is_empty() || !plan.external.is_empty() {
                String::new()
            } else {
                format!(
                    "; it holds external algorithms ({}) recorded from Python: run its own spec, {}",
                    old.external.join(", "),
                    store.dir.join("spec.toml").display()
                )
            };
            return Err(BenchError::invalid(format!(
                "{} holds results of a different spec or scale (plan {} there, {} now); use another --out, or --force to run this plan there (finished phases that are unchanged are kept){hint}",
                store.dir.display(),
                old.hash,
                plan.hash
            )));
        }
    }
    let Some(only) = only else {
        tb_util::fs::remove_stale_temps(&store.dir)?;
        return Ok(store.write_plan(plan, spec_text)?);
    };
    // Another split of the same folder may be writing into a node: clean only those whose
    // lock this process can take.
    for id in only {
        if let Some(_held) = lock_node_now(store, id)? {
            tb_util::fs::remove_stale_temps(&store.node_dir(id))?;
        }
    }
    // Run folders are left alone: a runner of another split may be writing a run's logs, and
    // a stale temp there is harmless (a whole-plan runner cleans it).
    let same = store.read_plan()?.is_some_and(|old| old == *plan)
        && std::fs::read_to_string(store.dir.join("spec.toml")).is_ok_and(|t| t == spec_text);
    if !same {
        store.write_plan(plan, spec_text)?;
    }
    Ok(())
}

/// An error unless `dir` holds nothing but lock files: a folder without `plan.json` that
/// holds anything else is not a results folder, and a run would overwrite its files.
pub fn refuse_foreign(dir: &Path) -> Result<(), BenchError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(BenchError::io(dir, e)),
    };
    let mut foreign: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| !name.starts_with(".lock"))
        .collect();
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    foreign.truncate(5);
    Err(BenchError::invalid(format!(
        "{} is not empty ({}) and holds no plan.json, so it is not a results folder; give --out a new or empty folder",
        dir.display(),
        foreign.join(", ")
    )))
}

/// Makes a damaged node train again: its results files go, and it resumes from its
/// checkpoint (the final state, which holds every evaluation, so the files come back as they
/// were) or, without one, trains from its start. Either way the same numbers come back: a
/// node's training depends only on the plan and its parent's final state.
fn reopen(store: &Store, d: &tb_results::Damage) -> Result<(), BenchError> {
    let dir = store.node_dir(&d.node);
    let resumable = store.checkpoint_dir(&d.node).join("loop.json").exists();
    eprintln!(
        "{d}; {}",
        if resumable { "rewriting it from its checkpoint" } else { "training it again" }
    );
    for name in tb_results::complete::SEALED {
        match std::fs::remove_file(dir.join(name)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(BenchError::io(dir.join(name), e)),
        }
    }
    let mut s = store.node_status(&d.node)?;
    s.status = if resumable { Status::Running } else { Status::Pending };
    s.files = None;
    s.error = None;
    if !resumable {
        s.phase_step = 0;
    }
    Ok(store.set_node_status(&d.node, &s)?)
}

/// Where a node stands in this invocation's schedule. Unlike the stored [`Status`], it knows
/// the jobs of this process, the other shards' nodes and external algorithms' nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Turn {
    /// To be trained (not started, or resumable from its checkpoint).
    Waiting,
    /// Being trained by a job.
    Running,
    /// Finished (now or before).
    Done,
    /// Ended by divergence (a result).
    Diverged,
    /// Ended by an error.
    Failed,
    /// Not to be run: an ancestor diverged or failed.
    Blocked,
    /// Stopped after a checkpoint (Ctrl-C), or being trained by another process; resumes on
    /// the next invocation.
    Stopped,
    /// Another shard's.
    Elsewhere,
    /// An external algorithm's: recorded by its own code, never run here.
    External,
}

/// What a job should do next.
enum Next<'a> {
    /// Train this node.
    Run(&'a Node),
    /// Nothing is ready; wait for a running job to finish.
    Wait,
    /// Nothing is left to start.
    Finished,
}

/// Which node runs when: parents before children, children of nodes that cannot finish
/// blocked, nothing new once stopping.
struct Scheduler<'a> {
    plan: &'a Plan,
    state: BTreeMap<&'a str, Turn>,
}

impl<'a> Scheduler<'a> {
    /// The states from the stored statuses (a failure or block is retried on a rerun;
    /// divergence is a result).
    fn new(
        plan: &'a Plan,
        store: &Store,
        only: Option<&BTreeSet<String>>,
    ) -> Result<Self, BenchError> {
        let mut state = BTreeMap::new();
        for n in &plan.nodes {
            if only.is_some_and(|o| !o.contains(&n.id)) {
                state.insert(n.id.as_str(), Turn::Elsewhere);
                continue;
            }
            if plan.is_external(&n.algo) {
                state.insert(n.id.as_str(), Turn::External);
                continue;
            }
            if let Some(d) = store.damage(plan, n)? {
                reopen(store, &d)?;
            }
            let s = match store.node_status(&n.id)?.status {
                Status::Done => Turn::Done,
                Status::Diverged => Turn::Diverged,
                Status::Pending | Status::Running | Status::Failed | Status::Blocked => {
                    Turn::Waiting
                }
            };
            state.insert(n.id.as_str(), s);
        }
        let mut s = Scheduler { plan, state };
        s.block_descendants();
        Ok(s)
    }

    /// Marks every waiting node below a diverged, failed or blocked one as blocked.
    fn block_descendants(&mut self) {
        // Nodes are ordered parents first, so one pass reaches every descendant.
        for n in &self.plan.nodes {
            if let Some(p) = &n.parent {
                let bad =
                    matches!(self.state[p.as_str()], Turn::Diverged | Turn::Failed | Turn::Blocked);
                if bad && self.state[n.id.as_str()] == Turn::Waiting {
                    self.state.insert(&n.id, Turn::Blocked);
                }
            }
        }
    }

    fn next(&mut self, stopping: bool) -> Next<'a> {
        if !stopping {
            let ready = self.plan.nodes.iter().find(|n| {
                self.state[n.id.as_str()] == Turn::Waiting
                    && n.parent.as_ref().is_none_or(|p| self.state[p.as_str()] == Turn::Done)
            });
            if let Some(n) = ready {
                self.state.insert(&n.id, Turn::Running);
                return Next::Run(n);
            }
        }
        if self.state.values().any(|s| *s == Turn::Running) {
            Next::Wait
        } else {
            Next::Finished
        }
    }

    fn finish(&mut self, id: &'a str, state: Turn) {
        self.state.insert(id, state);
        self.block_descendants();
    }
}

/// `run-id phase env` of a node (its first run; shared nodes say how many runs share them).
fn job_label(plan: &Plan, node: &Node) -> String {
    let run = node.runs.first().and_then(|id| plan.run(id));
    let phase = run
        .and_then(|r| r.phases.iter().find(|p| p.node == node.id))
        .map_or("", |p| p.name.as_str());
    let shared = if node.runs.len() > 1 {
        format!(" (+{} runs)", node.runs.len() - 1)
    } else {
        String::new()
    };
    format!("{} {phase}{shared} {}", node.runs.first().map_or("", String::as_str), node.env.label())
}

/// Runs every node of the plan that is not done yet.
pub fn run(
    compiled: &Compiled,
    store: &Store,
    opts: &RunOptions,
) -> Result<RunSummary, BenchError> {
    let plan = &compiled.plan;
    let started = Instant::now();
    let only = opts.only.as_ref();
    let sched = Scheduler::new(plan, store, only)?;
    let mine = |id: &str| {
        only.is_none_or(|o| o.contains(id))
            && plan.node(id).is_some_and(|n| !plan.is_external(&n.algo))
    };
    let runs: Vec<&RunPlan> =
        plan.runs.iter().filter(|r| r.phases.iter().all(|p| mine(&p.node))).collect();
    for run in &runs {
        store.write_manifest(plan, run)?;
    }
    let nodes: Vec<&Node> = plan.nodes.iter().filter(|n| mine(&n.id)).collect();
    let total_steps: u64 = nodes.iter().map(|n| n.steps).sum();
    // Steps already done: finished nodes and the checkpointed part of unfinished ones.
    let mut done_steps = 0;
    for n in &nodes {
        done_steps += store.node_status(&n.id)?.phase_step.min(n.steps);
    }
    let jobs = Jobs {
        compiled,
        store,
        opts,
        progress: Progress::new(opts.progress, &plan.name, total_steps, done_steps),
        phases_done: AtomicUsize::new(sched.state.values().filter(|s| **s == Turn::Done).count()),
        phases: nodes.len(),
        shared: (Mutex::new(sched), Condvar::new()),
        failures: Mutex::default(),
    };
    jobs.count_done(0);
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            scope.spawn(|| jobs.work());
        }
    });
    jobs.progress.finish();
    let sched = jobs.shared.0.into_inner().unwrap_or_else(|e| e.into_inner());
    let failed = jobs.failures.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut summary =
        RunSummary { wall_s: started.elapsed().as_secs_f64(), failed, ..Default::default() };
    for n in &plan.nodes {
        match sched.state[n.id.as_str()] {
            Turn::Done => summary.done += 1,
            Turn::Diverged => summary.diverged += 1,
            Turn::Failed => {}
            Turn::Blocked => {
                summary.blocked += 1;
                let s = store.node_status(&n.id)?;
                store.set_node_status(&n.id, &NodeStatus { status: Status::Blocked, ..s })?;
            }
            Turn::Waiting | Turn::Running | Turn::Stopped => summary.unfinished += 1,
            Turn::Elsewhere => summary.elsewhere += 1,
            Turn::External => summary.external += 1,
        }
    }
    for run in &runs {
        store.write_run_logs(run, plan.loop_config.tensorboard)?;
        store.write_manifest(plan, run)?;
    }
    Ok(summary)
}

/// What the jobs of one [`run`] share: the scheduler, the progress display and the failures.
struct Jobs<'a> {
    compiled: &'a Compiled,
    store: &'a Store,
    opts: &'a RunOptions,
    progress: Progress,
    /// Phases done, and of how many.
    phases_done: AtomicUsize,
    phases: usize,
    shared: (Mutex<Scheduler<'a>>, Condvar),
    failures: Mutex<Vec<(String, String)>>,
}

impl<'a> Jobs<'a> {
    /// One job: takes the next node the scheduler gives until none is left.
    fn work(&self) {
        while let Some(node) = self.next() {
            self.attempt(node);
        }
    }

    /// The next node to train, waiting while only running nodes are left; `None` at the end.
    fn next(&self) -> Option<&'a Node> {
        let (lock, cvar) = &self.shared;
        let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            match s.next(self.opts.stop.load(Ordering::Relaxed)) {
                Next::Run(n) => return Some(n),
                Next::Wait => s = cvar.wait(s).unwrap_or_else(|e| e.into_inner()),
                Next::Finished => return None,
            }
        }
    }

    fn finish(&self, id: &'a str, state: Turn) {
        let (lock, cvar) = &self.shared;
        lock.lock().unwrap_or_else(|e| e.into_inner()).finish(id, state);
        cvar.notify_all();
    }

    fn count_done(&self, more: usize) {
        let n = self.phases_done.fetch_add(more, Ordering::Relaxed) + more;
        self.progress.set_message(format!("{n}/{} phases done", self.phases));
    }

    /// Trains `node` under its lock, unless another process has it or has ended it since it
    /// was read, and records how it ended (its status, its runs' manifests, the scheduler).
    fn attempt(&self, node: &'a Node) {
        let (plan, store) = (&self.compiled.plan, self.store);
        let node_lock = lock_node(store, &node.id);
        let result = match &node_lock {
            Ok(None) => {
                // Another process (a shard of another split) trains it; leave it.
                let label = job_label(plan, node);
                self.progress
                    .println(format!("{label}: being trained by another process; skipped"));
                return self.finish(&node.id, Turn::Stopped);
            }
            Err(e) => Err(BenchError::invalid(e.to_string())),
            Ok(Some(_)) => {
                // Another split of this folder may have ended it since it was read.
                match store.node_status(&node.id).map(|s| s.status) {
                    Ok(Status::Done) => return self.finish(&node.id, Turn::Done),
                    Ok(Status::Diverged) => return self.finish(&node.id, Turn::Diverged),
                    _ => {}
                }
                self.train(node)
            }
        };
        let state = match result {
            Ok(Outcome::Done) => {
                self.count_done(1);
                Turn::Done
            }
            Ok(Outcome::Diverged { .. }) => Turn::Diverged,
            Ok(Outcome::Stopped) => Turn::Stopped,
            Err(e) => {
                let msg = e.to_string();
                if let Ok(mut s) = store.node_status(&node.id) {
                    s.status = Status::Failed;
                    s.error = Some(msg.clone());
                    let _ = store.set_node_status(&node.id, &s);
                }
                self.failures
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push((node.id.clone(), msg));
                Turn::Failed
            }
        };
        for run in plan.runs.iter().filter(|r| node.runs.contains(&r.id)) {
            let _ = store.write_manifest(plan, run);
        }
        self.finish(&node.id, state);
    }

    /// [`run_node`] with a progress bar; a panic in it is an error, so that it ends the node
    /// as failed instead of leaving it running forever (the other jobs would wait for it).
    fn train(&self, node: &Node) -> Result<Outcome, BenchError> {
        let status = self.store.node_status(&node.id).map_or(0, |s| s.phase_step);
        let job = self.progress.job(job_label(&self.compiled.plan, node), node.steps, status);
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_node(self.compiled, self.store, node, self.opts.stop.clone(), Some(job))
        }))
        .unwrap_or_else(|p| {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(BenchError::invalid(format!("internal error (panic): {what}")))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tb_results::plan::EnvRef;

    fn node(id: &str, parent: Option<&str>) -> Node {
        Node {
            id: id.into(),
            parent: parent.map(String::from),
            algo: "td3".into(),
            seed: 0,
            agent: serde_json::json!({}),
            env: EnvRef { id: "Hopper-v5".into(), changes: vec![] },
            steps: 10,
            transfer_in: None,
            runs: vec![],
            watch: None,
        }
    }

    fn plan(nodes: Vec<Node>) -> Plan {
        Plan {
            name: "t".into(),
            hash: String::new(),
            scale: 1.0,
            loop_config: Default::default(),
            report: Default::default(),
            claims: Vec::new(),
            agent_defaults: Default::default(),
            external: vec![],
            runs: vec![],
            nodes,
        }
    }

    #[test]
    fn shards_share_the_folder_but_not_a_shard_and_a_whole_runner_excludes_them() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (Shard::new(0, 2).unwrap(), Shard::new(1, 2).unwrap());
        let first = lock(dir.path(), Some(a)).unwrap();
        let other = lock(dir.path(), Some(b)).unwrap();
        let e = lock(dir.path(), Some(a)).err().unwrap().to_string();
        assert!(e.contains("in use") && e.contains("shard 0/2"), "{e}");
        let e = lock(dir.path(), None).err().unwrap().to_string();
        assert!(e.contains("in use"), "{e}");
        drop((first, other));
        let whole = lock(dir.path(), None).unwrap();
        let e = lock(dir.path(), Some(a)).err().unwrap().to_string();
        assert!(e.contains("run of the whole plan"), "{e}");
        drop(whole);
        // A node lock: held, the node is busy and cannot be taken twice.
        let store = Store::new(dir.path());
        let held = lock_node(&store, "n").unwrap().unwrap();
        assert!(node_busy(&store, "n") && lock_node(&store, "n").unwrap().is_none());
        drop(held);
        assert!(!node_busy(&store, "n"));
    }

    #[test]
    fn parents_first_children_of_a_divergence_blocked_nothing_new_when_stopping() {
        // a -> b -> c, d alone.
        let p = plan(vec![
            node("a", None),
            node("b", Some("a")),
            node("c", Some("b")),
            node("d", None),
        ]);
        let mut s = Scheduler {
            plan: &p,
            state: p.nodes.iter().map(|n| (n.id.as_str(), Turn::Waiting)).collect(),
        };
        let Next::Run(first) = s.next(false) else { panic!() };
        assert_eq!(first.id, "a");
        let Next::Run(second) = s.next(false) else { panic!() };
        assert_eq!(second.id, "d", "b waits for a");
        assert!(matches!(s.next(false), Next::Wait));
        s.finish("a", Turn::Diverged);
        assert_eq!((s.state["b"], s.state["c"]), (Turn::Blocked, Turn::Blocked));
        s.finish("d", Turn::Stopped);
        assert!(matches!(s.next(false), Next::Finished));
        // Stopping: nothing new starts even if something is ready.
        let mut s = Scheduler {
            plan: &p,
            state: p.nodes.iter().map(|n| (n.id.as_str(), Turn::Waiting)).collect(),
        };
        assert!(matches!(s.next(true), Next::Finished));
    }
}
