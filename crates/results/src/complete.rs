//! Whether a phase that says it ended really has all its results: the evaluations the plan
//! schedules (step 0, every `eval_every` steps and the last step, each with `eval_episodes`
//! episodes), and files whose SHA-256 matches the one recorded in `status.json` when the phase
//! ended (in folders from before that record, a `train.csv` that reaches the phase's end).
//! `run` retrains a damaged phase; `report`, `export`, `status` and `merge` name it and stop
//! unless told to go on.

use std::collections::BTreeMap;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::plan::{Node, Plan};
use crate::store::{Status, Store};
use crate::ResultsError;

/// The files of a node folder whose checksums `status.json` records when the node ends.
pub const SEALED: [&str; 3] = ["evals.json", "train.csv", "detection.json"];

/// How many evaluations a phase of `steps` steps has (step 0, every `eval_every` steps and
/// the last step), counted without listing them.
pub fn eval_count(steps: u64, eval_every: u64) -> u64 {
    let every = eval_every.max(1);
    steps / every + 1 + u64::from(!steps.is_multiple_of(every))
}

/// SHA-256 (hex) of each [`SEALED`] file that exists in `dir`.
pub fn checksums(dir: &Path) -> Result<BTreeMap<String, String>, ResultsError> {
    let mut out = BTreeMap::new();
    for name in SEALED {
        let path = dir.join(name);
        match std::fs::read(&path) {
            Ok(bytes) => {
                let digest = Sha256::digest(&bytes);
                out.insert(name.to_string(), digest.iter().map(|b| format!("{b:02x}")).collect());
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(ResultsError::io(&path, e)),
        }
    }
    Ok(out)
}

/// A damaged phase: its node and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Damage {
    /// Node id.
    pub node: String,
    /// What is wrong, in a sentence.
    pub what: String,
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "nodes/{}: {}", self.node, self.what)
    }
}

/// "steps 0, 500, ... 5000" for a message, eliding the middle of long lists.
fn list(steps: &[u64]) -> String {
    let s: Vec<String> = steps.iter().map(u64::to_string).collect();
    if s.len() <= 6 {
        s.join(", ")
    } else {
        format!("{}, ... {}", s[..3].join(", "), s[s.len() - 2..].join(", "))
    }
}

/// The `count` steps `at(0)`, `at(1)`, ... for a message, eliding the middle.
fn schedule(count: u64, at: impl Fn(u64) -> u64) -> String {
    let shown: Vec<u64> = if count <= 6 {
        (0..count).map(&at).collect()
    } else {
        [0, 1, 2, count - 2, count - 1].into_iter().map(&at).collect()
    };
    if count <= 6 {
        list(&shown)
    } else {
        format!("{}, {}, {}, ... {}, {}", shown[0], shown[1], shown[2], shown[3], shown[4])
    }
}

impl Store {
    /// What is wrong with node `node` of `plan` if it says it ended (done or diverged) but its
    /// results do not match the plan or its recorded checksums; `None` when it is whole or has
    /// not ended (an unfinished phase is resumed, not judged).
    pub fn damage(&self, plan: &Plan, node: &Node) -> Result<Option<Damage>, ResultsError> {
        let status = self.node_status(&node.id)?;
        let done = match status.status {
            Status::Done => true,
            Status::Diverged => false,
            _ => return Ok(None),
        };
        let bad = |what: String| Ok(Some(Damage { node: node.id.clone(), what }));
        let dir = self.node_dir(&node.id);
        if let Some(recorded) = &status.files {
            let now = checksums(&dir)?;
            for (name, sum) in recorded {
                match now.get(name) {
                    None => return bad(format!("{name} is missing")),
                    Some(s) if s != sum => {
                        return bad(format!(
                        "{name} changed after the phase ended (SHA-256 differs from status.json's)"
                    ))
                    }
                    Some(_) => {}
                }
            }
        }
        let evals = match self.node_evals(&node.id) {
            Ok(e) => e,
            Err(e) => return bad(format!("evals.json is unreadable ({e})")),
        };
        let every = plan.loop_config.eval_every.max(1);
        let got: Vec<u64> = evals.iter().map(|e| e.phase_step).collect();
        let count = eval_count(node.steps, every);
        let at = |i: u64| (i * every).min(node.steps);
        let in_order = got.iter().enumerate().all(|(i, &s)| s == at(i as u64));
        let whole =
            in_order && if done { got.len() as u64 == count } else { got.len() as u64 <= count };
        if !whole {
            return bad(format!(
                "evals.json has {} evaluations at steps {}; the plan has {count} at steps {}",
                got.len(),
                list(&got),
                schedule(count, at)
            ));
        }
        let episodes = plan.loop_config.eval_episodes;
        if let Some(e) =
            evals.iter().find(|e| e.returns.len() != episodes || e.lengths.len() != episodes)
        {
            return bad(format!(
                "evals.json's evaluation at step {} has {} episodes; the plan has {episodes}",
                e.phase_step,
                e.returns.len()
            ));
        }
        // External algorithms' code may not log training diagnostics. A sealed train.csv is
        // covered by its checksum; an unsealed one (a folder from before the seal) must at
        // least reach the phase's end. `log_every` is not checked: it is a diagnostics setting
        // that a finished phase may have been trained with another value of.
        if done && status.files.is_none() && !plan.is_external(&node.algo) {
            let rows = match self.node_train_rows(&node.id) {
                Ok(r) => r,
                Err(e) => return bad(format!("train.csv is unreadable ({e})")),
            };
            let got: Vec<u64> = rows.iter().map(|r| r.phase_step).collect();
            let increasing = got.windows(2).all(|w| w[0] < w[1]);
            if !increasing || got.last() != Some(&node.steps) {
                return bad(format!(
                    "train.csv has {} rows at steps {}; the last must be at the phase's end, step {}",
                    got.len(),
                    list(&got),
                    node.steps
                ));
            }
        }
        Ok(None)
    }

    /// Every damaged phase of `plan` in this folder, in the plan's order.
    pub fn damaged(&self, plan: &Plan) -> Result<Vec<Damage>, ResultsError> {
        let mut out = Vec::new();
        for n in &plan.nodes {
            if let Some(d) = self.damage(plan, n)? {
                out.push(d);
            }
        }
        Ok(out)
    }

    /// [`damage_error`] when a phase of `plan` in this folder is damaged.
    pub fn check_undamaged(&self, plan: &Plan) -> Result<(), ResultsError> {
        let damaged = self.damaged(plan)?;
        if damaged.is_empty() {
            Ok(())
        } else {
            Err(damage_error(&self.dir, plan, &damaged))
        }
    }
}

/// The error `report`, `export`, `status` and `merge` give for damaged phases of `plan` in
/// `dir`, with the command that redoes them.
pub fn damage_error(dir: &Path, plan: &Plan, damaged: &[Damage]) -> ResultsError {
    let list: Vec<String> = damaged.iter().map(|d| format!("  {d}")).collect();
    let scale = if plan.scale == 1.0 { String::new() } else { format!(" --scale {}", plan.scale) };
    ResultsError::invalid(format!(
        "{} has {} damaged phase(s) (ended, but results are missing or changed):\n{}\nrerun `transfer-bench run {}/spec.toml --out {}{scale}` to redo them (it checks every finished phase), or pass --allow-damaged to go on without them",
        dir.display(),
        damaged.len(),
        list.join("\n"),
        dir.display(),
        dir.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::EnvRef;
    use crate::train_log::TrainRow;
    use crate::{Eval, LoopConfig, NodeStatus};

    fn row(phase_step: u64) -> TrainRow {
        TrainRow { phase_step, ..TrainRow::default() }
    }

    /// A folder with one finished node of 100 steps (evaluations every 50, one episode).
    fn folder(dir: &Path, rows: &[u64], sealed: bool) -> (Store, Plan) {
        let store = Store::new(dir);
        let evals: Vec<Eval> = [0, 50, 100]
            .iter()
            .map(|&s| Eval { phase_step: s, returns: vec![1.0], lengths: vec![1] })
            .collect();
        store.set_node_evals("n", &evals).unwrap();
        let rows: Vec<TrainRow> = rows.iter().map(|&s| row(s)).collect();
        store.set_node_train_rows("n", &rows).unwrap();
        let files = sealed.then(|| checksums(&store.node_dir("n")).unwrap());
        let status =
            NodeStatus { status: Status::Done, phase_step: 100, files, ..Default::default() };
        store.set_node_status("n", &status).unwrap();
        let node = Node {
            id: "n".into(),
            parent: None,
            algo: "td3".into(),
            seed: 0,
            agent: serde_json::json!({}),
            env: EnvRef { id: "E-v0".into(), changes: vec![] },
            steps: 100,
            transfer_in: None,
            runs: vec![],
            watch: None,
        };
        let plan = Plan {
            name: "p".into(),
            hash: "0".into(),
            scale: 1.0,
            loop_config: LoopConfig {
                eval_every: 50,
                eval_episodes: 1,
                log_every: 10,
                ..Default::default()
            },
            report: Default::default(),
            claims: Vec::new(),
            agent_defaults: Default::default(),
            external: vec![],
            runs: vec![],
            nodes: vec![node],
        };
        (store, plan)
    }

    #[test]
    fn a_whole_node_passes_and_each_damage_is_named() {
        let d = tempfile::tempdir().unwrap();
        // Sealed, with train rows of another log_every (a diagnostics setting): whole.
        let (store, plan) = folder(d.path(), &[25, 50, 75, 100], true);
        assert_eq!(store.damaged(&plan).unwrap(), vec![]);
        // The evaluations lose their last entry: the checksum and the schedule both see it.
        let mut e = store.node_evals("n").unwrap();
        e.pop();
        store.set_node_evals("n", &e).unwrap();
        let what = &store.damaged(&plan).unwrap()[0].what;
        assert!(what.contains("evals.json changed after the phase ended"), "{what}");
        // Unsealed (a folder from before the checksums): the schedule alone.
        let d = tempfile::tempdir().unwrap();
        let (store, plan) = folder(d.path(), &[25, 50], false);
        let what = &store.damaged(&plan).unwrap()[0].what;
        assert!(what.contains("train.csv has 2 rows at steps 25, 50; the last must be at the phase's end, step 100"), "{what}");
        store.set_node_evals("n", &e).unwrap();
        let what = &store.damaged(&plan).unwrap()[0].what;
        assert!(
            what.contains(
                "evals.json has 2 evaluations at steps 0, 50; the plan has 3 at steps 0, 50, 100"
            ),
            "{what}"
        );
    }

    #[test]
    fn schedules_include_step_zero_the_interval_and_the_end() {
        // 0, 500, ... 5000; 0, 500, 1000, 1200; 0; 0, 7; 0, 1.
        for (steps, every, n) in
            [(5000, 500, 11), (1200, 500, 4), (0, 7, 1), (7, 7, 2), (1, 1000, 2)]
        {
            assert_eq!(eval_count(steps, every), n, "{steps} steps, every {every}");
        }
    }
}
