//! `transfer-bench status`: where a results folder stands, per shard, while it runs or after.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::Serialize;
use tb_bench::estimate::{fmt_duration, steps_per_s};
use tb_bench::runner::node_busy;
use tb_bench::shard::{self, Shard, ShardRecord};
use tb_results::{Node, Plan, Status, Store};

/// Print phases done/running/pending/diverged/failed per shard, steps done, the running phases
/// with the time they last wrote, and an ETA.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench status results/fig4a
  watch -n 30 transfer-bench status /scratch/fig4a
  transfer-bench status results/fig4a --json | jq .eta_s
A phase is `running` while a process holds its lock, `interrupted` when it was stopped or killed
mid-phase (a rerun resumes it). Shards are those the folder was run with (DIR/shards/).")]
pub struct Args {
    /// Results folder.
    dir: PathBuf,
    /// Group by this many shards (default: the split the folder was last run with).
    #[arg(long, value_name = "N", value_parser = super::experiment::at_least_one)]
    shards: Option<usize>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Exit 0 even if some finished phases' results are damaged (they are listed).
    #[arg(long)]
    allow_damaged: bool,
}

/// Where a phase stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
enum State {
    Done,
    Running,
    Interrupted,
    Pending,
    Diverged,
    Failed,
    Blocked,
}

const STATES: [State; 7] = [
    State::Done,
    State::Running,
    State::Interrupted,
    State::Pending,
    State::Diverged,
    State::Failed,
    State::Blocked,
];

#[derive(Debug, Serialize)]
struct ShardStatus {
    shard: String,
    phases: BTreeMap<State, usize>,
    steps_done: u64,
    steps_total: u64,
    /// Seconds to go at the folder's measured speed; `None` when nothing is left or running.
    eta_s: Option<f64>,
    host: Option<String>,
    slurm_job: Option<String>,
}

#[derive(Debug, Serialize)]
struct Running {
    node: String,
    shard: String,
    run: String,
    phase: String,
    env: String,
    phase_step: u64,
    steps: u64,
    /// Seconds since the phase last wrote a file.
    last_write_s: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Report {
    spec: String,
    plan: String,
    steps_done: u64,
    steps_total: u64,
    eta_s: Option<f64>,
    /// Env steps per second of one job, measured on this folder's finished phases (or the
    /// built-in estimate when none has finished).
    steps_per_s: f64,
    shards: Vec<ShardStatus>,
    running: Vec<Running>,
}

/// Seconds since the newest file in `dir` (one level, and its checkpoint) was written.
fn last_write(dir: &Path) -> Option<f64> {
    let newest = |d: &Path| -> Option<SystemTime> {
        std::fs::read_dir(d).ok()?.filter_map(|e| e.ok()?.metadata().ok()?.modified().ok()).max()
    };
    let t = newest(dir).into_iter().chain(newest(&dir.join("checkpoint"))).max()?;
    Some(SystemTime::now().duration_since(t).map_or(0.0, |d| d.as_secs_f64()))
}

fn state_of(store: &Store, n: &Node) -> anyhow::Result<(State, u64)> {
    let s = store.node_status(&n.id)?;
    let busy = node_busy(store, &n.id);
    let state = match s.status {
        Status::Done => State::Done,
        Status::Diverged => State::Diverged,
        Status::Failed => State::Failed,
        Status::Blocked => State::Blocked,
        _ if busy => State::Running,
        Status::Running => State::Interrupted,
        Status::Pending => State::Pending,
    };
    Ok((state, s.phase_step.min(n.steps)))
}

/// The split to group by: `--shards`, else the newest record's.
fn split(records: &[ShardRecord], shards: Option<usize>) -> Option<usize> {
    shards.or_else(|| records.iter().max_by_key(|r| r.started).map(|r| r.count))
}

/// Each node's shard label under a split into `count` (none: "all"), and every label in
/// order ("external" last, for the phases trained from Python).
fn shard_labels(plan: &Plan, count: Option<usize>) -> (BTreeMap<String, String>, Vec<String>) {
    let mut shard_of: BTreeMap<String, String> = BTreeMap::new();
    let mut labels: Vec<String> = match count {
        Some(n) => {
            for (i, trees) in shard::assign(plan, n).iter().enumerate() {
                for t in trees {
                    for id in &t.nodes {
                        shard_of.insert(id.clone(), format!("{}", Shard { index: i, count: n }));
                    }
                }
            }
            (0..n).map(|i| format!("{}", Shard { index: i, count: n })).collect()
        }
        None => vec!["all".into()],
    };
    if !plan.external.is_empty() {
        labels.push("external".into());
    }
    (shard_of, labels)
}

/// A zero count per label, with the host and Slurm job of the shard's newest record.
fn empty_stats(labels: &[String], records: &[ShardRecord]) -> BTreeMap<String, ShardStatus> {
    let mut stats: BTreeMap<String, ShardStatus> = BTreeMap::new();
    for l in labels {
        let rec = l
            .parse::<Shard>()
            .ok()
            .and_then(|s| records.iter().find(|r| (r.index, r.count) == (s.index, s.count)));
        stats.insert(
            l.clone(),
            ShardStatus {
                shard: l.clone(),
                phases: STATES.iter().map(|s| (*s, 0)).collect(),
                steps_done: 0,
                steps_total: 0,
                eta_s: None,
                host: rec.map(|r| r.host.clone()),
                slurm_job: rec.and_then(|r| r.slurm_job.clone()),
            },
        );
    }
    stats
}

/// What `status` shows of running node `n`: its first run and phase, its step, its last write.
fn running_node(store: &Store, plan: &Plan, n: &Node, shard: String, step: u64) -> Running {
    let run = n.runs.first().and_then(|r| plan.run(r));
    Running {
        node: n.id.clone(),
        shard,
        run: run.map_or(String::new(), |r| r.id.clone()),
        phase: run
            .and_then(|r| r.phases.iter().find(|p| p.node == n.id))
            .map_or(String::new(), |p| p.name.clone()),
        env: n.env.label(),
        phase_step: step,
        steps: n.steps,
        last_write_s: last_write(&store.node_dir(&n.id)),
    }
}

fn build(store: &Store, plan: &Plan, shards: Option<usize>) -> anyhow::Result<Report> {
    let records = shard::records(store);
    let (shard_of, labels) = shard_labels(plan, split(&records, shards));
    let label = |n: &Node| {
        if plan.is_external(&n.algo) {
            "external".to_string()
        } else {
            shard_of.get(&n.id).cloned().unwrap_or_else(|| "all".into())
        }
    };
    let mut stats = empty_stats(&labels, &records);
    let (mut done_steps, mut done_wall) = (0u64, 0.0f64);
    let mut running = Vec::new();
    let mut active: BTreeMap<String, usize> = BTreeMap::new();
    for n in &plan.nodes {
        let (state, step) = state_of(store, n)?;
        let l = label(n);
        let st = stats.get_mut(&l).expect("every shard has an entry");
        *st.phases.get_mut(&state).expect("every state") += 1;
        // Diverged and blocked phases will not train further: their steps count as done.
        let ended = matches!(state, State::Done | State::Diverged | State::Blocked);
        st.steps_done += if ended { n.steps } else { step };
        st.steps_total += n.steps;
        if state == State::Done && !plan.is_external(&n.algo) {
            let s = store.node_status(&n.id)?;
            done_steps += n.steps;
            done_wall += s.wall_s;
        }
        if state == State::Running {
            *active.entry(l.clone()).or_default() += 1;
            running.push(running_node(store, plan, n, l, step));
        }
    }
    let speed = if done_wall > 0.0 {
        done_steps as f64 / done_wall
    } else {
        let n = plan.nodes.first();
        n.map_or(200.0, |n| steps_per_s(&n.algo, &n.env.id))
    };
    for st in stats.values_mut() {
        let left = st.steps_total - st.steps_done;
        let jobs = active.get(&st.shard).copied().unwrap_or(0);
        if left > 0 && jobs > 0 {
            st.eta_s = Some(left as f64 / (speed * jobs as f64));
        }
    }
    let stats: Vec<ShardStatus> = stats.into_values().collect();
    let eta_s = stats.iter().filter_map(|s| s.eta_s).reduce(f64::max);
    Ok(Report {
        spec: plan.name.clone(),
        plan: plan.hash.clone(),
        steps_done: stats.iter().map(|s| s.steps_done).sum(),
        steps_total: stats.iter().map(|s| s.steps_total).sum(),
        eta_s,
        steps_per_s: speed,
        shards: stats,
        running,
    })
}

/// `transfer-bench status`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let store = Store::new(&a.dir);
    let plan = store.plan()?;
    let r = build(&store, &plan, a.shards)?;
    let damaged = store.damaged(&plan)?;
    let checked = || -> anyhow::Result<()> {
        if damaged.is_empty() || a.allow_damaged {
            for d in &damaged {
                eprintln!("damaged: {d}");
            }
            Ok(())
        } else {
            Err(tb_results::complete::damage_error(&a.dir, &plan, &damaged).into())
        }
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return checked();
    }
    let pct = |d: u64, t: u64| if t == 0 { 100.0 } else { 100.0 * d as f64 / t as f64 };
    println!(
        "{} (plan {}): {}/{} steps ({:.0}%), ETA {}",
        r.spec,
        r.plan,
        r.steps_done,
        r.steps_total,
        pct(r.steps_done, r.steps_total),
        r.eta_s.map_or("-".into(), fmt_duration)
    );
    let head: Vec<String> = STATES.iter().map(|s| format!("{s:?}").to_lowercase()).collect();
    println!("  {:<8} {}  {:>21}  {:>8}  host", "shard", head.join(" "), "steps", "ETA");
    for s in &r.shards {
        let counts: Vec<String> = STATES
            .iter()
            .zip(&head)
            .map(|(st, h)| format!("{:>w$}", s.phases[st], w = h.len()))
            .collect();
        let host = match (&s.host, &s.slurm_job) {
            (Some(h), Some(j)) => format!("{h} (job {j})"),
            (Some(h), None) => h.clone(),
            _ => String::new(),
        };
        println!(
            "  {:<8} {}  {:>21}  {:>8}  {host}",
            s.shard,
            counts.join(" "),
            format!("{}/{}", s.steps_done, s.steps_total),
            s.eta_s.map_or("-".into(), fmt_duration)
        );
    }
    for run in &r.running {
        println!(
            "  running: shard {} {} {} {} step {}/{}, last wrote {} ago",
            run.shard,
            run.run,
            run.phase,
            run.env,
            run.phase_step,
            run.steps,
            run.last_write_s.map_or("?".into(), fmt_duration)
        );
    }
    println!(
        "ETA at {:.0} steps/s per job (this folder's finished phases, or the built-in estimate)",
        r.steps_per_s
    );
    checked()
}
