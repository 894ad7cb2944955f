//! The compiled plan as stored in `plan.json`: runs (chains of phases) with their roles and
//! pairings as data, the tree of training nodes, and the loop and report settings. The report
//! reads nothing else.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::settings::{LoopConfig, MetricsConfig};
use crate::Convention;

/// An env with dynamics changes (canonical text, e.g. `pole.mass*=3`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct EnvRef {
    /// Env id.
    pub id: String,
    /// Changes in canonical form, in order.
    pub changes: Vec<String>,
}

impl EnvRef {
    /// `Hopper-v5` or `Hopper-v5[foot.length*=0.5]`.
    pub fn label(&self) -> String {
        if self.changes.is_empty() {
            self.id.clone()
        } else {
            format!("{}[{}]", self.id, self.changes_text())
        }
    }

    /// The changes joined with `;` (as in `evals.csv`).
    pub fn changes_text(&self) -> String {
        self.changes.join(";")
    }
}

/// What happens to the replay buffer at a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BufferMode {
    /// Start the new phase with an empty buffer (the paper).
    Clear,
    /// Keep the transitions (needs equal observation and action sizes).
    Keep,
}

/// What happens to the optimizer state at a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerMode {
    /// Fresh Adam moments and step counts (the paper).
    Reset,
    /// Copied tensors keep the source's Adam state.
    Keep,
}

/// A transfer's layer patterns (`l2`, `l1,l2`, `actor.l3`), split once. Files hold the text
/// as the spec gave it, so that node ids, which hash it, stay what they were.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Layers {
    text: String,
    patterns: Vec<String>,
}

impl Layers {
    /// The patterns of comma-separated `text` (blanks around them ignored).
    pub fn parse(text: &str) -> Self {
        Layers { text: text.to_string(), patterns: tb_util::list::split(text) }
    }

    /// The patterns in order.
    pub fn patterns(&self) -> &[String] {
        &self.patterns
    }

    /// The text as given.
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

impl std::fmt::Display for Layers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

impl Serialize for Layers {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

impl<'de> Deserialize<'de> for Layers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Layers::parse(&String::deserialize(d)?))
    }
}

/// A layer transfer into a fresh agent.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TransferSpec {
    /// The layers copied.
    pub layers: Layers,
    /// Whether target networks receive the copy too.
    pub targets: bool,
    /// Replay buffer handling.
    pub buffer: BufferMode,
    /// Optimizer handling.
    pub optimizer: OptimizerMode,
}

/// An experiment kind's name, as the spec's `kind` gives it (`multi_task`). Kinds are
/// plug-ins (`tb_bench::kinds`), so the name is open; what the report measures follows from
/// the roles of the runs (see [`Comparison`]).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Kind(Cow<'static, str>);

impl Kind {
    /// The kind named `name`.
    pub const fn new(name: &'static str) -> Self {
        Kind(Cow::Borrowed(name))
    }

    /// The spec's name of the kind (`multi_task`).
    pub fn name(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// What the report measures in an experiment, decided by the roles of its runs: every kind
/// that gives its runs these roles gets these tables, figures and claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Comparison {
    /// A transferred run against a from-scratch reference: some run has [`Role::Transfer`].
    Transfer,
    /// Runs after a change against the performance before it: some run has [`Role::Change`].
    Change,
    /// Each run's own learning curve: every run is [`Role::Solo`] or [`Role::Reference`].
    Curves,
}

impl Comparison {
    /// The comparison of an experiment whose runs have `roles`; `None` when they mix
    /// transfer and change runs, which no table reads.
    pub fn of<'a>(roles: impl IntoIterator<Item = &'a Role>) -> Option<Self> {
        let mut out = Comparison::Curves;
        for role in roles {
            let this = match role {
                Role::Transfer { .. } => Comparison::Transfer,
                Role::Change { .. } => Comparison::Change,
                Role::Solo | Role::Reference => continue,
            };
            if out != Comparison::Curves && out != this {
                return None;
            }
            out = this;
        }
        Some(out)
    }

    /// Its name in messages (`transfer`).
    pub fn name(self) -> &'static str {
        match self {
            Comparison::Transfer => "transfer",
            Comparison::Change => "change",
            Comparison::Curves => "curves",
        }
    }

    /// The metrics a claim may name.
    pub fn metrics(self) -> &'static [&'static str] {
        match self {
            Comparison::Transfer => {
                &["jumpstart", "asymptotic", "time_to_threshold", "area", "transfer_ratio"]
            }
            Comparison::Change => &[
                "jumpstart",
                "asymptotic",
                "time_to_threshold",
                "area",
                "transfer_ratio",
                "jumpstart_paper",
                "asymptotic_paper",
                "time_to_threshold_paper",
            ],
            Comparison::Curves => &["jumpstart", "asymptotic", "area"],
        }
    }

    /// The conventions its metrics come in.
    pub fn conventions(self) -> &'static [Convention] {
        match self {
            Comparison::Transfer | Comparison::Change => &[Convention::Weak, Convention::Strong],
            Comparison::Curves => &[Convention::Final],
        }
    }
}

/// What a run is for in its experiment, and what it is compared with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "role", rename_all = "snake_case")]
pub enum Role {
    /// Its own learning curve is the result (baseline experiments, chains).
    Solo,
    /// Trained from scratch as the reference of other runs (the multi-task baseline, the
    /// dynamics-change scratch run).
    Reference,
    /// Multi-task transfer: phase `phase` (the target task) against run `reference`'s last
    /// phase; strong transfer shifts it by `strong_offset` steps (the source's).
    Transfer {
        /// Index of the evaluated phase.
        phase: usize,
        /// Id of the from-scratch baseline run, if any.
        reference: Option<String>,
        /// Env steps before the evaluated phase.
        strong_offset: u64,
    },
    /// Dynamics change: phase `phase` (after the change) against the threshold, the mean of
    /// the last `threshold_k` evaluations of phase `threshold_phase`, and against run
    /// `reference` (from scratch on the changed env) when there is one.
    Change {
        /// Index of the evaluated phase.
        phase: usize,
        /// Index of the phase whose last evaluations make the threshold.
        threshold_phase: usize,
        /// Evaluations averaged for the threshold.
        threshold_k: usize,
        /// Id of the from-scratch run on the changed env, if any.
        reference: Option<String>,
        /// Env steps before the evaluated phase.
        strong_offset: u64,
    },
}

impl Role {
    /// The run this one is compared with, if any.
    pub fn reference(&self) -> Option<&str> {
        match self {
            Role::Transfer { reference, .. } | Role::Change { reference, .. } => {
                reference.as_deref()
            }
            Role::Solo | Role::Reference => None,
        }
    }
}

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
    /// The experiment's kind.
    pub kind: Kind,
    /// Condition within the experiment (a label: `transfer`, `baseline`, `pole.mass*=3`,
    /// `scratch:pole.mass*=3`); pairings are in `role`.
    pub condition: String,
    /// What the run is for and what it is compared with.
    pub role: Role,
    /// Algorithm (registry name).
    pub algo: String,
    /// Seed.
    pub seed: u64,
    /// The full agent config (defaults, spec overrides, scaling).
    pub agent: serde_json::Value,
    /// Phases in order.
    pub phases: Vec<PhasePlan>,
    /// What a `detect_change` run's detection is judged by.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detection: Option<DetectionPlan>,
}

/// The facts a `detect_change` run's detection is judged by (run env steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionPlan {
    /// Detector name.
    pub detector: String,
    /// The change, in canonical text (empty for a control run).
    pub change: String,
    /// The step at which the physics changes (drawn per seed), `None` on a control run.
    pub change_step: Option<u64>,
    /// The first watched step (the models are fitted on what came before).
    pub window_start: u64,
    /// The step after the last one watched.
    pub end: u64,
    /// An alarm counts as a detection at most this many steps after the change.
    pub horizon: u64,
}

impl RunPlan {
    /// The phase the run's result is read from (the evaluated phase, or the last one).
    pub fn evaluated_phase(&self) -> &PhasePlan {
        let i = match self.role {
            Role::Transfer { phase, .. } | Role::Change { phase, .. } => phase,
            Role::Solo | Role::Reference => self.phases.len() - 1,
        };
        &self.phases[i.min(self.phases.len() - 1)]
    }
}

/// What a detector reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreSource {
    /// Nothing: the oracle, which knows the change step.
    None,
    /// The dynamics models' standardised NLL of every transition.
    Transitions,
    /// The mean of that over each episode.
    Episodes,
    /// Each episode's return, standardised by the first episodes of the watch.
    Returns,
}

/// A detector watching a node's training (`detect_change` experiments). A node with a watch
/// continues its parent's training exactly: the same agent, optimizer, buffer, loop and env
/// state (in this node's env, so a change of physics takes effect mid-episode), with the
/// parent's detector state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Watch {
    /// Detector name (`oracle`, `cusum`, `bocpd`, `page_hinkley`).
    pub detector: String,
    /// What the rule reads.
    pub score: ScoreSource,
    /// The decision rule (none for the oracle).
    pub rule: Option<tb_detect::RuleConfig>,
    /// The dynamics models' settings (for model scores; `tb_agents::dynamics::DynamicsConfig`).
    pub model: Option<serde_json::Value>,
    /// Model scores are clipped to `[-clip, clip]` before the rule reads them: the NLL of a
    /// rare transition has a heavy tail, and one outlier must not raise an alarm alone.
    pub clip: Option<f64>,
    /// Episodes of the watch that standardise the returns (Page-Hinkley), scored but not
    /// judged.
    pub warmup_episodes: u64,
    /// After an alarm, env steps collected with the rule paused before the models are refit
    /// on them (0: no refit).
    pub refit_after: u64,
    /// The transfer made at an alarm (`None`: detection only, training goes on unchanged).
    pub on_alarm: Option<TransferSpec>,
    /// The policy does not learn from the start of the watch until an alarm's transfer.
    pub frozen: bool,
    /// Models that keep learning while they watch (`mbcd` always; none: fitted, then frozen
    /// until a refit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<Track>,
    /// Env steps after an alarm in which no other alarm is raised (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub refractory: u64,
    /// Model scores are discounted where the members disagree more than on their reference
    /// data (epistemic gating).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub gate: bool,
    /// Which outputs the model score reads (`tb_agents::dynamics::Outputs`; none: the mean).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs: Option<String>,
    /// The true change happens at this node's first step (the oracle alarms there).
    pub change_here: bool,
    /// Env steps of the run before this node (alarm steps are recorded in run steps).
    pub run_step: u64,
}

impl Watch {
    /// Whether the detector compares fresh models with the current ones (`mbcd`).
    pub fn fresh_models(&self) -> bool {
        self.track.as_ref().is_some_and(|t| t.fresh_iterations > 0)
    }
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// How a detector's models follow the agent: in rounds of `window` env steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Env steps per round.
    pub window: u64,
    /// Adam iterations per member each round on the data so far, half of each batch from
    /// the round's window (skipped while the rule suspects a change). At twice
    /// `fresh_iterations` both see the window as often.
    pub iterations: usize,
    /// Adam iterations per member fitting a copy of the current models to the round's
    /// window alone (`mbcd`'s fresh models; 0: none).
    pub fresh_iterations: usize,
}

/// One unit of training: a phase of one or more runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Content id (hash of everything that determines its training).
    pub id: String,
    /// The node whose final state this one starts from.
    pub parent: Option<String>,
    /// Algorithm (registry name).
    pub algo: String,
    /// Seed.
    pub seed: u64,
    /// Full agent config.
    pub agent: serde_json::Value,
    /// The env.
    pub env: EnvRef,
    /// Env steps.
    pub steps: u64,
    /// Transfer from the parent.
    pub transfer_in: Option<TransferSpec>,
    /// The runs that include this node.
    pub runs: Vec<String>,
    /// The detector watching this node, which then continues its parent's training.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub watch: Option<Watch>,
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
    /// Metric options of the report (the spec's `[report]`; defaults in folders from before
    /// they were stored here).
    #[serde(default)]
    pub report: MetricsConfig,
    /// The claims the report judges (the spec's `[[claim]]`s).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub claims: Vec<crate::Claim>,
    /// Each algorithm's default config (so the report can show what a spec changed).
    #[serde(default)]
    pub agent_defaults: std::collections::BTreeMap<String, serde_json::Value>,
    /// Algorithms trained outside transfer-bench (their nodes are recorded, not run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub external: Vec<String>,
    /// Runs.
    pub runs: Vec<RunPlan>,
    /// Nodes, parents before children.
    pub nodes: Vec<Node>,
}

impl Plan {
    /// Whether `algo` is trained outside transfer-bench (its nodes are recorded, not run).
    pub fn is_external(&self, algo: &str) -> bool {
        self.external.iter().any(|a| a == algo)
    }

    /// Every inconsistency a hand-made or foreign plan may have (a run without phases, a role
    /// pointing at a phase or run that does not exist, a phase whose node is missing), so that
    /// the report never indexes out of bounds.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        for r in &self.runs {
            if r.phases.is_empty() {
                p.push(format!("run `{}` has no phases", r.id));
                continue;
            }
            let n = r.phases.len();
            let phases: Vec<usize> = match &r.role {
                Role::Transfer { phase, .. } => vec![*phase],
                Role::Change { phase, threshold_phase, .. } => vec![*phase, *threshold_phase],
                Role::Solo | Role::Reference => vec![],
            };
            for i in phases.into_iter().filter(|i| *i >= n) {
                p.push(format!("run `{}`: its role names phase {i}, it has {n}", r.id));
            }
            if let Some(reference) = r.role.reference() {
                if self.run(reference).is_none() {
                    p.push(format!(
                        "run `{}`: reference `{reference}` is not a run of the plan",
                        r.id
                    ));
                }
            }
            for ph in &r.phases {
                if self.node(&ph.node).is_none() {
                    p.push(format!(
                        "run `{}`: phase `{}` names node `{}`, not in the plan",
                        r.id, ph.name, ph.node
                    ));
                }
            }
        }
        p
    }

    /// The node with id `id`.
    pub fn node(&self, id: &str) -> Option<&Node> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// The run with id `id`.
    pub fn run(&self, id: &str) -> Option<&RunPlan> {
        self.runs.iter().find(|r| r.id == id)
    }

    /// Training steps with sharing (each node once) and without (each run's phases).
    pub fn total_steps(&self) -> (u64, u64) {
        let shared = self.nodes.iter().map(|n| n.steps).sum();
        let unshared = self.runs.iter().flat_map(|r| &r.phases).map(|p| p.steps).sum();
        (shared, unshared)
    }
}

/// Fills in what a `plan.json` written before roles were stored lacks: each run's `role`,
/// derived from its kind and condition; drops the `report` key `stuck_tolerance`.
pub fn migrate(plan: &mut serde_json::Value) {
    // `stuck_tolerance`, the stuck rule before `stuck_evals`, is no longer read.
    if let Some(r) = plan.get_mut("report").and_then(|r| r.as_object_mut()) {
        r.remove("stuck_tolerance");
    }
    let Some(runs) = plan.get_mut("runs").and_then(|r| r.as_array_mut()) else { return };
    let ids: Vec<(String, String, String, u64, String)> = runs
        .iter()
        .map(|r| {
            let s = |k: &str| r.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
            (
                s("experiment"),
                s("condition"),
                s("algo"),
                r.get("seed").and_then(|v| v.as_u64()).unwrap_or(0),
                s("id"),
            )
        })
        .collect();
    let find = |e: &str, c: &str, a: &str, seed: u64| {
        ids.iter().find(|i| i.0 == e && i.1 == c && i.2 == a && i.3 == seed).map(|i| i.4.clone())
    };
    for r in runs.iter_mut() {
        if r.get("role").is_some() {
            continue;
        }
        let s = |k: &str| r.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
        let (kind, cond, exp, algo) = (s("kind"), s("condition"), s("experiment"), s("algo"));
        let seed = r.get("seed").and_then(|v| v.as_u64()).unwrap_or(0);
        let offset = r.pointer("/phases/1/step_offset").and_then(|v| v.as_u64()).unwrap_or(0);
        let role = match (kind.as_str(), cond.as_str()) {
            ("multi_task", "transfer") => serde_json::json!({
                "role": "transfer", "phase": 1, "strong_offset": offset,
                "reference": find(&exp, "baseline", &algo, seed),
            }),
            ("multi_task", _) => serde_json::json!({"role": "reference"}),
            ("dynamics_change", c) if c.starts_with("scratch:") => {
                serde_json::json!({"role": "reference"})
            }
            ("dynamics_change", c) => serde_json::json!({
                "role": "change", "phase": 1, "threshold_phase": 0, "strong_offset": offset,
                "threshold_k": r.get("threshold_k").and_then(|v| v.as_u64()).unwrap_or(3),
                "reference": find(&exp, &format!("scratch:{c}"), &algo, seed),
            }),
            _ => serde_json::json!({"role": "solo"}),
        };
        r["role"] = role;
    }
}
