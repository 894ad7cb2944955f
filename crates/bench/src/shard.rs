//! Splitting a plan into shards for many machines (Slurm array tasks, Kubernetes Indexed Jobs).
//!
//! A shard is a set of whole *trees*: a root node, every node forked from it, and every node
//! that shares a run with them. Trees never wait for each other, so N shards run without any
//! coordination and never train the same node twice. Trees go to shards longest first, each to
//! the shard with the least estimated work so far (ties to the lower index), which makes the
//! assignment deterministic: every array task computes the same split from the same plan.

use std::collections::BTreeSet;
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use tb_results::{Plan, Store};

use crate::estimate::steps_per_s;
use crate::BenchError;

/// Shard `index` of `count` (0-based, as Slurm array and Kubernetes completion indices are).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index, below `count`.
    pub index: usize,
    /// Number of shards, at least 1.
    pub count: usize,
}

impl Shard {
    /// A checked shard.
    pub fn new(index: usize, count: usize) -> Result<Self, BenchError> {
        if count == 0 || index >= count {
            return Err(BenchError::invalid(format!(
                "shard {index}/{count}: the index must be 0 to {} (shards are numbered from 0, as Slurm array tasks are)",
                count.saturating_sub(1)
            )));
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = BenchError;

    fn from_str(s: &str) -> Result<Self, BenchError> {
        let bad = || {
            BenchError::invalid(format!(
                "--shard `{s}`: expected I/N with 0 <= I < N, e.g. 0/4 for the first of 4 shards"
            ))
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        Shard::new(i, n)
    }
}

/// The shard a scheduler assigned to this process, from its environment: Slurm's
/// `SLURM_ARRAY_TASK_ID` (minus `SLURM_ARRAY_TASK_MIN`) of `SLURM_ARRAY_TASK_COUNT`, or
/// Kubernetes' `JOB_COMPLETION_INDEX` of `count` (Kubernetes does not export the count).
/// Returns the shard and where it came from; `None` when neither is set.
pub fn from_env(
    var: impl Fn(&str) -> Option<String>,
    count: Option<usize>,
) -> Result<Option<(Shard, String)>, BenchError> {
    let num = |name: &str| -> Result<Option<usize>, BenchError> {
        var(name)
            .map(|v| {
                v.trim().parse().map_err(|_| {
                    BenchError::invalid(format!("{name}=`{v}` is not a non-negative integer"))
                })
            })
            .transpose()
    };
    if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let n =
            match (count, num("SLURM_ARRAY_TASK_COUNT")?) {
                (Some(n), _) | (None, Some(n)) => n,
                (None, None) => return Err(BenchError::invalid(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; give --shards N",
                )),
            };
        let index = id.checked_sub(min).ok_or_else(|| {
            BenchError::invalid(format!(
                "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
            ))
        })?;
        let shard = Shard::new(index, n)?;
        return Ok(Some((shard, format!("SLURM_ARRAY_TASK_ID={id} of {n} array tasks"))));
    }
    if let Some(index) = num("JOB_COMPLETION_INDEX")? {
        let n = count.ok_or_else(|| {
            BenchError::invalid(
                "JOB_COMPLETION_INDEX is set: give the number of completions with --shards N",
            )
        })?;
        let shard = Shard::new(index, n)?;
        return Ok(Some((shard, format!("JOB_COMPLETION_INDEX={index} of {n}"))));
    }
    Ok(None)
}

/// Independent trees of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Node ids, in plan order (parents first).
    pub nodes: Vec<String>,
    /// Run ids, in plan order.
    pub runs: Vec<String>,
    /// Estimated single-job seconds (every node one after the other).
    pub cost_s: f64,
}

/// Estimated single-core seconds of training `steps` of `algo` on `env`.
fn node_cost(algo: &str, env: &str, steps: u64) -> f64 {
    steps as f64 / steps_per_s(algo, env)
}

/// The plan's independent trees (of its built-in algorithms), in the order of their first node.
pub fn trees(plan: &Plan) -> Vec<Tree> {
    // An external algorithm's nodes are recorded by its own code, never by a shard.
    components(plan, |n| !plan.is_external(&n.algo))
}

/// Every independent tree of the plan, external algorithms' included.
pub fn all_trees(plan: &Plan) -> Vec<Tree> {
    components(plan, |_| true)
}

/// The trees of the nodes `keep` accepts.
fn components(plan: &Plan, keep: impl Fn(&tb_results::Node) -> bool) -> Vec<Tree> {
    let index = |id: &str| plan.nodes.iter().position(|n| n.id == id);
    // Union-find over nodes: joined by a parent link or by a run they share.
    let mut root: Vec<usize> = (0..plan.nodes.len()).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    let join = |root: &mut Vec<usize>, a: usize, b: usize| {
        let (ra, rb) = (find(root, a), find(root, b));
        root[ra.max(rb)] = ra.min(rb);
    };
    for (i, n) in plan.nodes.iter().enumerate() {
        if let Some(p) = n.parent.as_deref().and_then(index) {
            join(&mut root, i, p);
        }
    }
    for r in &plan.runs {
        let ids: Vec<usize> = r.phases.iter().filter_map(|p| index(&p.node)).collect();
        for w in ids.windows(2) {
            join(&mut root, w[0], w[1]);
        }
    }
    let mut out: Vec<(usize, Tree)> = Vec::new();
    for (i, n) in plan.nodes.iter().enumerate() {
        if !keep(n) {
            continue;
        }
        let r = find(&mut root, i);
        let at = match out.iter().position(|(k, _)| *k == r) {
            Some(at) => at,
            None => {
                out.push((r, Tree { nodes: vec![], runs: vec![], cost_s: 0.0 }));
                out.len() - 1
            }
        };
        let t = &mut out[at].1;
        t.nodes.push(n.id.clone());
        t.cost_s += node_cost(&n.algo, &n.env.id, n.steps);
    }
    for r in &plan.runs {
        let first = r.phases.first().and_then(|p| index(&p.node)).filter(|&i| keep(&plan.nodes[i]));
        if let Some(i) = first {
            let k = find(&mut root, i);
            if let Some((_, t)) = out.iter_mut().find(|(key, _)| *key == k) {
                t.runs.push(r.id.clone());
            }
        }
    }
    out.into_iter().map(|(_, t)| t).collect()
}

/// The trees of each of `count` shards (longest tree first to the least loaded shard).
pub fn assign(plan: &Plan, count: usize) -> Vec<Vec<Tree>> {
    let mut trees = trees(plan);
    // Stable sort: equal costs keep plan order, so the split is deterministic.
    trees.sort_by(|a, b| b.cost_s.total_cmp(&a.cost_s));
    let mut shards: Vec<Vec<Tree>> = vec![Vec::new(); count.max(1)];
    let mut load = vec![0.0_f64; count.max(1)];
    for t in trees {
        let (i, _) =
            load.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).expect("at least one shard");
        load[i] += t.cost_s;
        shards[i].push(t);
    }
    shards
}

/// What one shard runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShardWork {
    /// Node ids.
    pub nodes: BTreeSet<String>,
    /// Run ids.
    pub runs: BTreeSet<String>,
    /// Estimated single-job seconds.
    pub cost_s: f64,
}

/// The nodes and runs of `shard`.
pub fn work(plan: &Plan, shard: Shard) -> ShardWork {
    let mut w = ShardWork::default();
    for t in assign(plan, shard.count).into_iter().nth(shard.index).unwrap_or_default() {
        w.nodes.extend(t.nodes);
        w.runs.extend(t.runs);
        w.cost_s += t.cost_s;
    }
    w
}

/// `DIR/shards/I-of-N.json`: which shard split a folder is run with, by whom, with how many
/// jobs (read by `transfer-bench status`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// Shard index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
    /// Parallel jobs of its runner.
    pub jobs: usize,
    /// Host name of its last runner.
    pub host: String,
    /// Process id of its last runner.
    pub pid: u32,
    /// Slurm job id (`SLURM_JOB_ID`) of its last runner, if any.
    pub slurm_job: Option<String>,
    /// When its last runner started, Unix seconds.
    pub started: u64,
}

/// The file of `shard`'s record.
pub fn record_path(store: &Store, shard: Shard) -> PathBuf {
    store.dir.join("shards").join(format!("{}-of-{}.json", shard.index, shard.count))
}

/// Records that this process runs `shard` of the folder with `jobs` jobs.
pub fn record(store: &Store, shard: Shard, jobs: usize) -> Result<(), BenchError> {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_default();
    let rec = ShardRecord {
        index: shard.index,
        count: shard.count,
        jobs,
        host,
        pid: std::process::id(),
        slurm_job: std::env::var("SLURM_JOB_ID").ok(),
        started: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    };
    let path = record_path(store, shard);
    let bytes = serde_json::to_vec_pretty(&rec).map_err(|e| BenchError::io(&path, e))?;
    tb_util::fs::write_atomic(&path, &bytes).map_err(|e| BenchError::io(&path, e))
}

/// Every shard record in the folder.
pub fn records(store: &Store) -> Vec<ShardRecord> {
    let Ok(entries) = std::fs::read_dir(store.dir.join("shards")) else {
        return vec![];
    };
    let mut v: Vec<ShardRecord> = entries
        .filter_map(|e| std::fs::read(e.ok()?.path()).ok())
        .filter_map(|b| serde_json::from_slice(&b).ok())
        .collect();
    v.sort_by_key(|r| (r.count, r.index));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parses_checks_and_comes_from_the_environment() {
        assert_eq!("1/4".parse::<Shard>().unwrap(), Shard { index: 1, count: 4 });
        for bad in ["4/4", "1", "a/4", "0/0", "-1/2"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("0/4") || e.contains("index must be"), "{bad}: {e}");
        }
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
        };
        let s =
            from_env(env(&[("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")]), None)
                .unwrap()
                .unwrap();
        assert_eq!(s.0, Shard { index: 3, count: 4 });
        assert!(s.1.contains("SLURM_ARRAY_TASK_ID=3"));
        // An array numbered 1-4.
        let s = from_env(
            env(&[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
            None,
        )
        .unwrap()
        .unwrap();
        assert_eq!(s.0, Shard { index: 0, count: 4 });
        let k = from_env(env(&[("JOB_COMPLETION_INDEX", "2")]), Some(3)).unwrap().unwrap();
        assert_eq!(k.0, Shard { index: 2, count: 3 });
        let e = from_env(env(&[("JOB_COMPLETION_INDEX", "2")]), None).unwrap_err();
        assert!(e.to_string().contains("--shards"), "{e}");
        assert!(from_env(env(&[]), Some(2)).unwrap().is_none());
    }
}
