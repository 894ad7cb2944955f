//! A spec compiled into runs (chains of phases) and a tree of training nodes: runs that share
//! a prefix (algorithm, seed, config and the same phases so far) share its training.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::spec::{changes_text, ChainPhase, EnvRef, ExperimentKind, Spec, TransferSpec};
use crate::train::LoopConfig;
use crate::{Algo, BenchError};

/// One train phase of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhasePlan {
    /// Phase name (`source`, `target`, `pre`, `post`, `train`, ...).
    pub name: String,
    /// The env.
    pub env: EnvRef,
    /// Env steps.
    pub steps: u64,
    /// Transfer applied before this phase (none for the first).
    pub transfer_in: Option<TransferSpec>,
    /// The training node that carries out this phase.
    pub node: String,
    /// Env steps of the run before this phase (strong transfer's x-offset).
    pub step_offset: u64,
}

/// One run: an algorithm and seed through a chain of phases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunPlan {
    /// Unique id, also its folder name under `runs/`.
    pub id: String,
    /// Experiment name.
    pub experiment: String,
    /// `baseline`, `multi_task`, `dynamics_change` or `chain`.
    pub kind: String,
    /// Condition within the experiment.
    pub condition: String,
    /// Algorithm.
    pub algo: Algo,
    /// Seed.
    pub seed: u64,
    /// The full agent config (defaults, spec overrides, scaling).
    pub agent: Value,
    /// Phases in order.
    pub phases: Vec<PhasePlan>,
    /// For dynamics changes: the threshold is the mean of this many last pre-change evaluations.
    pub threshold_k: Option<usize>,
}

/// One unit of training: a phase of one or more runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Content id (hash of everything that determines its training).
    pub id: String,
    /// The node whose final state this one starts from.
    pub parent: Option<String>,
    /// Algorithm.
    pub algo: Algo,
    /// Seed.
    pub seed: u64,
    /// Full agent config.
    pub agent: Value,
    /// The env.
    pub env: EnvRef,
    /// Env steps.
    pub steps: u64,
    /// Transfer from the parent.
    pub transfer_in: Option<TransferSpec>,
    /// The runs that include this node.
    pub runs: Vec<String>,
}

/// The compiled spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Spec name.
    pub name: String,
    /// Hash of this plan's content; a results folder records it.
    pub hash: String,
    /// Step scale applied.
    pub scale: f64,
    /// Loop options (scaled).
    pub loop_config: LoopConfig,
    /// Runs.
    pub runs: Vec<RunPlan>,
    /// Nodes, parents before children.
    pub nodes: Vec<Node>,
}

fn scaled(steps: u64, scale: f64) -> u64 {
    if steps == 0 {
        0
    } else {
        ((steps as f64 * scale).round() as u64).max(1)
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn hash(v: &Value) -> String {
    hex(&Sha256::digest(v.to_string().as_bytes()))
}

/// A folder-safe form of `s`, with a short hash when characters had to be replaced.
fn slug(s: &str) -> String {
    let readable = s
        .replace("*=", "_x")
        .replace("+=", "_plus")
        .replace('=', "_eq")
        .replace(';', "__");
    let clean: String = readable
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if clean == readable {
        clean
    } else {
        format!("{clean}-{}", &hash(&json!(s))[..6])
    }
}

struct Builder<'a> {
    spec: &'a Spec,
    scale: f64,
    loop_config: LoopConfig,
    runs: Vec<RunPlan>,
    nodes: BTreeMap<String, Node>,
    order: Vec<String>,
}

impl Builder<'_> {
    fn agent(&self, algo: Algo) -> Result<Value, BenchError> {
        let overrides = Value::Object(self.spec.agent.get(&algo).cloned().unwrap_or_default());
        let mut cfg = algo.config(&overrides)?;
        if let Some(s) = cfg.get("start_steps").and_then(Value::as_u64) {
            cfg["start_steps"] = json!(scaled(s, self.scale));
        }
        Ok(cfg)
    }

    /// Adds a run: `phases` are (name, env, unscaled steps, transfer in).
    fn run(
        &mut self,
        experiment: &str,
        kind: &str,
        condition: &str,
        threshold_k: Option<usize>,
        phases: Vec<(String, EnvRef, u64, Option<TransferSpec>)>,
    ) -> Result<(), BenchError> {
        for &algo in &self.spec.algorithms {
            let agent = self.agent(algo)?;
            for &seed in &self.spec.seeds {
                let id = format!(
                    "{}.{}.{}.s{seed}",
                    slug(experiment),
                    slug(condition),
                    algo.name()
                );
                let mut key = vec![
                    json!({"algo": algo, "seed": seed, "agent": agent, "loop": self.loop_config}),
                ];
                let (mut parent, mut offset, mut planned) = (None::<String>, 0, Vec::new());
                for (name, env, steps, transfer_in) in &phases {
                    let steps = scaled(*steps, self.scale);
                    key.push(json!({"env": env, "steps": steps, "transfer": transfer_in}));
                    let digest = hash(&Value::Array(key.clone()));
                    let node_id = format!(
                        "{}-s{seed}-{}-{}",
                        algo.name(),
                        slug(&env.id),
                        &digest[..12]
                    );
                    let node = self.nodes.entry(node_id.clone()).or_insert_with(|| Node {
                        id: node_id.clone(),
                        parent: parent.clone(),
                        algo,
                        seed,
                        agent: agent.clone(),
                        env: env.clone(),
                        steps,
                        transfer_in: transfer_in.clone(),
                        runs: Vec::new(),
                    });
                    if node.runs.is_empty() {
                        self.order.push(node_id.clone());
                    }
                    node.runs.push(id.clone());
                    planned.push(PhasePlan {
                        name: name.clone(),
                        env: env.clone(),
                        steps,
                        transfer_in: transfer_in.clone(),
                        node: node_id.clone(),
                        step_offset: offset,
                    });
                    offset += steps;
                    parent = Some(node_id);
                }
                if self.runs.iter().any(|r| r.id == id) {
                    return Err(BenchError::invalid(format!(
                        "two runs would share the id `{id}`: rename an experiment"
                    )));
                }
                self.runs.push(RunPlan {
                    id,
                    experiment: experiment.to_string(),
                    kind: kind.to_string(),
                    condition: condition.to_string(),
                    algo,
                    seed,
                    agent: agent.clone(),
                    phases: planned,
                    threshold_k,
                });
            }
        }
        Ok(())
    }
}

impl Plan {
    /// Compiles `spec` with every step count (and evaluation and checkpoint interval, and the
    /// agents' random start steps) multiplied by `scale`.
    pub fn new(spec: &Spec, scale: f64) -> Result<Self, BenchError> {
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(BenchError::invalid(format!(
                "--scale {scale}: must be a positive number"
            )));
        }
        let mut loop_config = spec.loop_config.clone();
        loop_config.eval_every = scaled(loop_config.eval_every, scale);
        loop_config.checkpoint_every = scaled(loop_config.checkpoint_every, scale);
        let mut b = Builder {
            spec,
            scale,
            loop_config,
            runs: Vec::new(),
            nodes: BTreeMap::new(),
            order: Vec::new(),
        };
        for e in &spec.experiments {
            let n = e.name.as_str();
            match &e.kind {
                ExperimentKind::Baseline { env, steps } => {
                    b.run(
                        n,
                        "baseline",
                        "baseline",
                        None,
                        vec![("train".into(), env.clone(), *steps, None)],
                    )?;
                }
                ExperimentKind::MultiTask {
                    source,
                    target,
                    source_steps,
                    target_steps,
                    transfer,
                    baseline_steps,
                } => {
                    b.run(
                        n,
                        "multi_task",
                        "transfer",
                        None,
                        vec![
                            ("source".into(), source.clone(), *source_steps, None),
                            (
                                "target".into(),
                                target.clone(),
                                *target_steps,
                                Some(transfer.clone()),
                            ),
                        ],
                    )?;
                    if *baseline_steps > 0 {
                        b.run(
                            n,
                            "multi_task",
                            "baseline",
                            None,
                            vec![("baseline".into(), target.clone(), *baseline_steps, None)],
                        )?;
                    }
                }
                ExperimentKind::DynamicsChange {
                    env,
                    alternatives,
                    pre_steps,
                    post_steps,
                    transfer,
                    threshold_k,
                    baseline,
                } => {
                    for alt in alternatives {
                        let mut changed = env.clone();
                        changed.changes.extend(alt.iter().cloned());
                        let cond = changes_text(alt);
                        b.run(
                            n,
                            "dynamics_change",
                            &cond,
                            Some(*threshold_k),
                            vec![
                                ("pre".into(), env.clone(), *pre_steps, None),
                                (
                                    "post".into(),
                                    changed.clone(),
                                    *post_steps,
                                    Some(transfer.clone()),
                                ),
                            ],
                        )?;
                        if *baseline {
                            b.run(
                                n,
                                "dynamics_change",
                                &format!("scratch:{cond}"),
                                None,
                                vec![("scratch".into(), changed, *post_steps, None)],
                            )?;
                        }
                    }
                }
                ExperimentKind::Chain { phases } => {
                    let mut out = Vec::new();
                    let mut pending = None;
                    for p in phases {
                        match p {
                            ChainPhase::Train { name, env, steps } => {
                                out.push((name.clone(), env.clone(), *steps, pending.take()))
                            }
                            ChainPhase::Transfer(t) => pending = Some(t.clone()),
                        }
                    }
                    b.run(n, "chain", "chain", None, out)?;
                }
            }
        }
        let nodes: Vec<Node> = b.order.iter().map(|id| b.nodes[id].clone()).collect();
        let mut plan = Plan {
            name: spec.name.clone(),
            hash: String::new(),
            scale,
            loop_config: b.loop_config,
            runs: b.runs,
            nodes,
        };
        plan.hash = hash(&serde_json::to_value(&plan).expect("serialises"))[..16].to_string();
        Ok(plan)
    }

    /// The node with id `id`.
    pub fn node(&self, id: &str) -> &Node {
        self.nodes
            .iter()
            .find(|n| n.id == id)
            .expect("node of the plan")
    }

    /// Training steps with sharing (each node once) and without (each run's phases).
    pub fn total_steps(&self) -> (u64, u64) {
        let shared = self.nodes.iter().map(|n| n.steps).sum();
        let unshared = self
            .runs
            .iter()
            .flat_map(|r| &r.phases)
            .map(|p| p.steps)
            .sum();
        (shared, unshared)
    }
}
