//! A spec compiled into a [`Plan`]: runs (chains of phases) with their roles and pairings, and
//! a tree of training nodes. Runs that share a prefix (algorithm, seed, config and the same
//! phases so far) share its training: a node's id is the hash of everything that determines
//! it. Every check that needs the envs' sizes (can this layer transfer between these two
//! tasks?) is made here, before any training.

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use tb_agents::{check_transfer, AgentConfig};
use tb_results::plan::{
    DetectionPlan, EnvRef, Kind, Node, PhasePlan, Plan, Role, RunPlan, Track, TransferSpec, Watch,
};
use tb_results::{Comparison, LoopConfig};

use crate::limits;
use crate::spec::Spec;
use crate::train::max_action;
use crate::BenchError;

/// A plan with the typed agent config of each algorithm (what runs build agents from).
#[derive(Debug, Clone)]
pub struct Compiled {
    /// The plan, as stored in `plan.json`.
    pub plan: Plan,
    /// The config of each algorithm, scaled as the plan's nodes are.
    pub agents: Vec<AgentConfig>,
}

impl Compiled {
    /// The config of algorithm `algo`.
    pub fn agent(&self, algo: &str) -> Result<&AgentConfig, BenchError> {
        self.agents
            .iter()
            .find(|a| a.algorithm() == algo)
            .ok_or_else(|| BenchError::invalid(format!("the plan has no algorithm `{algo}`")))
    }

    /// What will run but is likely not what was meant, one line each: a phase no longer than
    /// its algorithm's `start_steps` acts at random throughout and trains nothing.
    pub fn warnings(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        // A watched phase continues its parent's agent and step count (no new start steps);
        // external algorithms (trained from Python) bring their own schedule.
        for n in self.plan.nodes.iter().filter(|n| n.watch.is_none()) {
            let Ok(agent) = self.agent(&n.algo) else { continue };
            let start = agent.common().start_steps;
            if n.steps <= start {
                let w = format!(
                    "a {} phase of {} steps on {} is no longer than its start_steps ({start}): it acts at random throughout and trains nothing (lower start_steps, or give it more steps)",
                    n.algo, n.steps, n.env.id
                );
                if !out.contains(&w) {
                    out.push(w);
                }
            }
        }
        out
    }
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

/// The SHA-256 of `v`'s JSON text, in hex.
pub(crate) fn hash(v: &Value) -> String {
    hex(&Sha256::digest(v.to_string().as_bytes()))
}

/// A folder-safe form of `s`, with a short hash when characters had to be replaced.
fn slug(s: &str) -> String {
    let readable =
        s.replace("*=", "_x").replace("+=", "_plus").replace('=', "_eq").replace(';', "__");
    let clean: String = readable
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' })
        .collect();
    if clean == readable {
        clean
    } else {
        format!("{clean}-{}", &hash(&json!(s))[..6])
    }
}

/// A phase to add, its steps unscaled.
#[derive(Debug, Clone)]
pub struct PhaseSpec {
    name: String,
    env: EnvRef,
    steps: u64,
    /// The transfer into this phase (none for a first phase or a continued agent).
    transfer_in: Option<TransferSpec>,
    /// The detector watching this phase.
    watch: Option<Watch>,
}

impl PhaseSpec {
    /// `steps` of training on `env`, continuing the previous phase's agent.
    pub fn new(name: &str, env: &EnvRef, steps: u64) -> Self {
        PhaseSpec { name: name.into(), env: env.clone(), steps, transfer_in: None, watch: None }
    }

    /// With transfer `t` into a fresh agent first.
    pub fn after(self, t: &TransferSpec) -> Self {
        PhaseSpec { transfer_in: Some(t.clone()), ..self }
    }

    /// Watched by `w`.
    pub fn watched(self, w: Watch) -> Self {
        PhaseSpec { watch: Some(w), ..self }
    }
}

/// A run to add to the experiment being compiled, for every algorithm and seed.
pub struct RunSpec {
    /// Its condition within the experiment (a label, part of the run id).
    pub condition: String,
    /// What it is for; the role's reference is filled from `reference`, and its
    /// `strong_offset` from the phases.
    pub role: Role,
    /// The condition of the same experiment this run is compared with (resolved to the run
    /// of the same algorithm and seed).
    pub reference: Option<String>,
    /// Its phases in order.
    pub phases: Vec<PhaseSpec>,
    /// A `detect_change` run's detection, completed from its phases: the watch starts at the
    /// second phase, and a change run's change comes at the last.
    pub detection: Option<DetectionPlan>,
}

/// The plan being built: the kinds add their experiments' runs to it.
pub struct Builder<'a> {
    spec: &'a Spec,
    scale: f64,
    loop_config: LoopConfig,
    agents: Vec<AgentConfig>,
    runs: Vec<RunPlan>,
    nodes: BTreeMap<String, Node>,
    order: Vec<String>,
    /// The experiment being compiled, and its kind.
    experiment: String,
    kind: Kind,
}

fn run_id(experiment: &str, condition: &str, algo: &str, seed: u64) -> String {
    format!("{}.{}.{algo}.s{seed}", slug(experiment), slug(condition))
}

impl Builder<'_> {
    /// The spec compiled.
    pub fn spec(&self) -> &Spec {
        self.spec
    }

    /// The name of the experiment being compiled.
    pub fn experiment(&self) -> &str {
        &self.experiment
    }

    /// `steps` at the plan's scale (as every phase's steps are).
    pub fn scaled(&self, steps: u64) -> u64 {
        scaled(steps, self.scale)
    }

    /// The loop settings at the plan's scale.
    pub fn loop_config(&self) -> &LoopConfig {
        &self.loop_config
    }

    /// Adds the runs of `r` for every algorithm and seed.
    pub fn run(&mut self, r: RunSpec) -> Result<(), BenchError> {
        let seeds = self.spec.seeds.clone();
        self.run_seeds(r, &seeds)
    }

    /// Adds the runs of `r` for every algorithm and each of `seeds`.
    pub fn run_seeds(&mut self, r: RunSpec, seeds: &[u64]) -> Result<(), BenchError> {
        // Built-in algorithms with their configs, then external ones (configs of their own).
        let mut algos: Vec<(String, Value)> =
            self.agents.iter().map(|a| (a.algorithm().to_string(), a.to_json())).collect();
        algos.extend(self.spec.external.iter().map(|n| (n.clone(), json!({"external": true}))));
        for (algo, config) in &algos {
            for &seed in seeds {
                let id = run_id(&self.experiment, &r.condition, algo, seed);
                let phases = self.phase_nodes(&r, algo, config, seed, &id);
                if self.runs.iter().any(|r| r.id == id) {
                    return Err(BenchError::invalid(format!(
                        "two runs would share the id `{id}`: rename an experiment"
                    )));
                }
                let run =
                    run_plan(&r, (&self.experiment, &self.kind), id, (algo, config, seed), phases);
                self.runs.push(run);
            }
        }
        Ok(())
    }

    /// The phases of run `id` (`algo`, `seed`), each on its node: a node is added when no
    /// earlier run has trained the same chain so far, and every node lists the runs it serves.
    fn phase_nodes(
        &mut self,
        r: &RunSpec,
        algo: &str,
        config: &Value,
        seed: u64,
        id: &str,
    ) -> Vec<PhasePlan> {
        // The loop's training settings only: diagnostics settings keep finished nodes.
        let mut key = vec![json!({
            "algo": algo, "seed": seed, "agent": config, "loop": self.loop_config.training_key(),
        })];
        let (mut parent, mut offset, mut planned) = (None::<String>, 0, Vec::new());
        for PhaseSpec { name, env, steps, transfer_in, watch } in &r.phases {
            let steps = scaled(*steps, self.scale);
            // The refit's step count scales as every other step count does.
            let watch = watch.clone().map(|w| Watch {
                run_step: offset,
                refit_after: scaled(w.refit_after, self.scale),
                refractory: scaled(w.refractory, self.scale),
                track: w.track.map(|t| Track { window: scaled(t.window, self.scale), ..t }),
                ..w
            });
            let mut k = json!({"env": env, "steps": steps, "transfer": transfer_in});
            // Only watched nodes carry the key, so other nodes keep their ids.
            if let Some(w) = &watch {
                k["watch"] = serde_json::to_value(w).expect("serialises");
            }
            key.push(k);
            let digest = hash(&Value::Array(key.clone()));
            let node_id = format!("{algo}-s{seed}-{}-{}", slug(&env.id), &digest[..12]);
            let node = self.nodes.entry(node_id.clone()).or_insert_with(|| Node {
                id: node_id.clone(),
                parent: parent.clone(),
                algo: algo.to_string(),
                seed,
                agent: config.clone(),
                env: env.clone(),
                steps,
                transfer_in: transfer_in.clone(),
                runs: Vec::new(),
                watch,
            });
            if node.runs.is_empty() {
                self.order.push(node_id.clone());
            }
            node.runs.push(id.to_string());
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
        planned
    }
}

/// Run `id` of `r` on its `phases`: its role's reference resolved to the run of the same
/// algorithm and seed, and a detection plan completed from the phases.
fn run_plan(
    r: &RunSpec,
    (experiment, kind): (&str, &Kind),
    id: String,
    (algo, config, seed): (&str, &Value, u64),
    phases: Vec<PhasePlan>,
) -> RunPlan {
    let mut role = r.role.clone();
    let reference = r.reference.as_ref().map(|c| run_id(experiment, c, algo, seed));
    match &mut role {
        Role::Transfer { reference: slot, phase, strong_offset }
        | Role::Change { reference: slot, phase, strong_offset, .. } => {
            *slot = reference;
            *strong_offset = phases[*phase].step_offset;
        }
        Role::Solo | Role::Reference => {}
    }
    let detection = r.detection.clone().map(|d| {
        let last = phases.last().expect("a run has phases");
        DetectionPlan {
            window_start: phases[1.min(phases.len() - 1)].step_offset,
            end: last.step_offset + last.steps,
            change_step: d.change_step.map(|_| last.step_offset),
            horizon: last.steps,
            ..d
        }
    });
    RunPlan {
        id,
        experiment: experiment.to_string(),
        kind: kind.clone(),
        condition: r.condition.clone(),
        role,
        algo: algo.to_string(),
        seed,
        agent: config.clone(),
        phases,
        detection,
    }
}

/// Compiles `spec` with every step count (and evaluation, checkpoint and log interval, and
/// the agents' random start steps) multiplied by `scale`.
pub fn compile(spec: &Spec, scale: f64) -> Result<Compiled, BenchError> {
    if !(scale > 0.0 && scale <= limits::MAX_SCALE) {
        let shown = if scale.abs() >= 1e6 { format!("{scale:e}") } else { scale.to_string() };
        return Err(BenchError::invalid(format!(
            "--scale {shown}: must be a number in (0, {}]",
            limits::MAX_SCALE
        )));
    }
    let mut loop_config = spec.loop_config.clone();
    loop_config.eval_every = scaled(loop_config.eval_every, scale);
    loop_config.checkpoint_every = scaled(loop_config.checkpoint_every, scale);
    loop_config.log_every = scaled(loop_config.log_every, scale);
    let mut agents = Vec::new();
    for a in &spec.agents {
        agents.push(a.map_common(|c| c.start_steps = scaled(c.start_steps, scale))?);
    }
    let mut b = Builder {
        spec,
        scale,
        loop_config,
        agents,
        runs: Vec::new(),
        nodes: BTreeMap::new(),
        order: Vec::new(),
        experiment: String::new(),
        kind: Kind::new(""),
    };
    for e in &spec.experiments {
        (b.experiment, b.kind) = (e.name.clone(), Kind::new(e.kind.name()));
        let first = b.runs.len();
        e.kind.compile(&mut b)?;
        let declared = e.kind.comparison();
        let given = Comparison::of(b.runs[first..].iter().map(|r| &r.role));
        if given != Some(declared) {
            let given = given.map_or("both transfer and change", Comparison::name);
            return Err(BenchError::invalid(format!(
                "experiment `{}`: kind `{}` compares `{}`, but the roles of its runs give {given}",
                e.name,
                e.kind.name(),
                declared.name()
            )));
        }
    }
    b.finish()
}

impl Builder<'_> {
    /// The plan of the runs added, its hash, and its checks.
    fn finish(self) -> Result<Compiled, BenchError> {
        let (spec, scale) = (self.spec, self.scale);
        let nodes: Vec<Node> = self.order.iter().map(|id| self.nodes[id].clone()).collect();
        check_bounds(&nodes, scale)?;
        check_claim_conditions(&spec.claims, &self.runs)?;
        let mut plan = Plan {
            name: spec.name.clone(),
            hash: String::new(),
            scale,
            loop_config: self.loop_config,
            report: spec.report.clone(),
            claims: spec.claims.clone(),
            agent_defaults: spec
                .agents
                .iter()
                .filter_map(|a| {
                    let entry = tb_agents::registry::find(a.algorithm()).ok()?;
                    Some((a.algorithm().to_string(), entry.default_config().to_json()))
                })
                .collect(),
            external: spec.external.clone(),
            runs: self.runs,
            nodes,
        };
        // The hash identifies what is trained: the report's settings, the claims, the agents'
        // defaults and the loop's diagnostics settings can change without refusing the folder.
        let mut identity = serde_json::to_value(&plan).expect("serialises");
        if let Some(o) = identity.as_object_mut() {
            o.remove("report");
            o.remove("claims");
            o.remove("agent_defaults");
            o.insert("loop_config".into(), plan.loop_config.training_key());
        }
        plan.hash = hash(&identity)[..16].to_string();
        let compiled = Compiled { plan, agents: self.agents };
        check_transfers(&compiled)?;
        Ok(compiled)
    }
}

/// Every claim's condition is one the plan has (the conditions are named by the plan, e.g.
/// `pole.mass*=3`); a claim without one needs an experiment with a single judged condition.
fn check_claim_conditions(
    claims: &[tb_results::Claim],
    runs: &[RunPlan],
) -> Result<(), BenchError> {
    let mut problems = Vec::new();
    for (i, claim) in claims.iter().enumerate() {
        let mut conditions: Vec<&str> = Vec::new();
        for r in
            runs.iter().filter(|r| r.experiment == claim.experiment && r.role != Role::Reference)
        {
            if !conditions.contains(&r.condition.as_str()) {
                conditions.push(&r.condition);
            }
        }
        let valid = conditions.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", ");
        match &claim.condition {
            Some(c) if !conditions.contains(&c.as_str()) => problems.push(format!(
                "`claim[{i}].condition`: `{c}` is not a condition of experiment `{}`; valid: {valid}",
                claim.experiment
            )),
            None if conditions.len() != 1 => problems.push(format!(
                "`claim[{i}].condition`: missing; experiment `{}` has these conditions: {valid}",
                claim.experiment
            )),
            _ => {}
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(BenchError::invalid(problems.join("\n")))
    }
}

/// Every scaled phase within [`limits::MAX_STEPS`], and the plan within
/// [`limits::MAX_NODES`] phases.
fn check_bounds(nodes: &[Node], scale: f64) -> Result<(), BenchError> {
    let mut problems = Vec::new();
    if nodes.len() > limits::MAX_NODES {
        problems.push(format!("{} training phases: at most {}", nodes.len(), limits::MAX_NODES));
    }
    if let Some(n) = nodes.iter().find(|n| n.steps > limits::MAX_STEPS) {
        problems.push(format!(
            "at --scale {scale} a phase of {} on {} has {} steps, over the limit of {} per phase",
            n.algo,
            n.env.label(),
            n.steps,
            limits::MAX_STEPS
        ));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(BenchError::invalid(problems.join("\n")))
    }
}

/// Observation width and action bounds of env `id` (sizes do not depend on changes).
fn env_sizes(id: &str) -> Result<(usize, Vec<f64>), BenchError> {
    let env = tb_envs::make(id, &[])?;
    Ok((env.observation_space().dim(), max_action(env.as_ref())?))
}

/// Every transfer of the plan, tried between freshly built agents of the real sizes: a
/// layer the source lacks or a shape mismatch is an error now, not after the source trained.
/// Hidden widths above this are checked on a narrower copy of the agent.
const WIDE: usize = 1024;

/// `config` with every hidden width above [`WIDE`] replaced by a small stand-in, so that
/// checking a transfer never allocates a huge network. Shapes then match exactly when they
/// match at full width: a stand-in equals no other width, no env size (`dims`: observation and
/// action widths) and no sum or double of them, as tensors' shapes are built from these. The
/// second value notes the stand-ins for an error message ("" when none).
fn narrow(config: &AgentConfig, dims: &[usize]) -> Result<(AgentConfig, String), BenchError> {
    let hidden = &config.common().hidden;
    if hidden.iter().all(|&w| w <= WIDE) {
        return Ok((config.clone(), String::new()));
    }
    let mut taken: Vec<usize> = hidden.iter().copied().filter(|&w| w <= WIDE).collect();
    for &a in dims {
        taken.extend([a, 2 * a, 1]);
        taken.extend(dims.iter().map(|&b| a + b));
    }
    let mut map: Vec<(usize, usize)> = Vec::new();
    let mut next = WIDE + 1;
    for &w in hidden.iter().filter(|&&w| w > WIDE) {
        if map.iter().any(|m| m.0 == w) {
            continue;
        }
        while taken.contains(&next) {
            next += 1;
        }
        map.push((w, next));
        taken.push(next);
    }
    let narrowed = config.map_common(|c| {
        for w in &mut c.hidden {
            if let Some(m) = map.iter().find(|m| m.0 == *w) {
                *w = m.1;
            }
        }
    })?;
    let note: Vec<String> = map.iter().map(|(w, n)| format!("{n} stands for {w}")).collect();
    Ok((narrowed, format!(" (checked with narrower hidden layers: {})", note.join(", "))))
}

fn check_transfers(c: &Compiled) -> Result<(), BenchError> {
    let mut sizes: BTreeMap<String, (usize, Vec<f64>)> = BTreeMap::new();
    let mut checked: Vec<(String, String, String, TransferSpec)> = Vec::new();
    let mut problems = Vec::new();
    for node in &c.plan.nodes {
        let (Some(parent), Some(t)) = (&node.parent, &node.transfer_in) else {
            continue;
        };
        // An external algorithm's layers are its own business.
        if c.plan.is_external(&node.algo) {
            continue;
        }
        let Some(src) = c.plan.node(parent) else {
            continue;
        };
        let key = (node.algo.clone(), src.env.id.clone(), node.env.id.clone(), t.clone());
        if checked.contains(&key) {
            continue;
        }
        checked.push(key);
        for id in [&src.env.id, &node.env.id] {
            if !sizes.contains_key(id) {
                sizes.insert(id.clone(), env_sizes(id)?);
            }
        }
        let (so, sm) = &sizes[&src.env.id];
        let (d_o, dm) = &sizes[&node.env.id];
        let (config, narrowed) = narrow(c.agent(&node.algo)?, &[*so, *d_o, sm.len(), dm.len()])?;
        let source = config.build(*so, sm, 0)?;
        let dest = config.build(*d_o, dm, 0)?;
        if let Err(e) = check_transfer(source.as_ref(), dest.as_ref(), &crate::transfer::options(t))
        {
            let run = node.runs.first().map_or("", String::as_str);
            problems.push(format!(
                "run `{run}`: transfer `{}` from {} to {} ({}): {e}{narrowed}",
                t.layers, src.env.id, node.env.id, node.algo
            ));
        }
        if t.buffer == tb_results::plan::BufferMode::Keep && (so != d_o || sm.len() != dm.len()) {
            problems.push(format!(
                "run `{}`: buffer = \"keep\" needs equal observation and action sizes ({} and {} differ); use \"clear\"",
                node.runs.first().map_or("", String::as_str),
                src.env.id,
                node.env.id
            ));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(BenchError::invalid(format!(
            "{}: {} transfer(s) cannot be made:\n  {}",
            c.plan.name,
            problems.len(),
            problems.join("\n  ")
        )))
    }
}
