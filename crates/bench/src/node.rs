//! Carrying out one training node: build env and agent, start fresh, fork from the parent
//! (layer transfer), or resume from the node's own checkpoint; then train and record.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use tb_agents::checkpoint::{load_agent, REPLAY_FILE};
use tb_agents::{transfer_layers, Agent};
use tb_envs::{make, Change};
use tb_results::json::read_json;
use tb_results::plan::{BufferMode, EnvRef, Node, TransferSpec, Watch};
use tb_results::train_log::TrainRow;
use tb_results::{Status, Store};

use crate::plan::Compiled;
use crate::progress::Job;
use crate::train::{max_action, AlarmTransfer, Eval, LoopState, Observer, Outcome, Trainer};
use crate::watch::Watcher;
use crate::{checkpoint, BenchError};

/// The changes of a stored env, parsed (they were written in canonical form).
pub(crate) fn changes(env: &EnvRef) -> Result<Vec<Change>, BenchError> {
    env.changes
        .iter()
        .map(|c| {
            c.parse::<Change>()
                .map_err(|e| BenchError::invalid(format!("env {}: change `{c}`: {e}", env.id)))
        })
        .collect()
}

/// A fresh agent of `node`'s algorithm for an env of `obs_dim` and `max`.
fn agent_for(
    c: &Compiled,
    node: &Node,
    obs_dim: usize,
    max: &[f64],
) -> Result<Box<dyn Agent>, BenchError> {
    Ok(c.agent(&node.algo)?.build(obs_dim, max, node.seed)?)
}

/// The transfer of `t` from an agent into a fresh one of `node`'s algorithm.
fn transfer_into(
    c: &Compiled,
    node: &Node,
    source: &dyn Agent,
    t: &TransferSpec,
    obs_dim: usize,
    max: &[f64],
) -> Result<Box<dyn Agent>, BenchError> {
    let mut agent = agent_for(c, node, obs_dim, max)?;
    transfer_layers(source, agent.as_mut(), &crate::transfer::options(t))?;
    Ok(agent)
}

/// A node's training and evaluation envs (its env with its changes), and the sizes its agent
/// is built for.
struct NodeEnvs {
    env: Box<dyn tb_envs::Env>,
    eval_env: Box<dyn tb_envs::Env>,
    max: Vec<f64>,
    obs_dim: usize,
}

impl NodeEnvs {
    fn of(node: &Node) -> Result<Self, BenchError> {
        let ch = changes(&node.env)?;
        let env = make(&node.env.id, &ch)?;
        let eval_env = make(&node.env.id, &ch)?;
        let max = max_action(env.as_ref())?;
        let obs_dim = env.observation_space().dim();
        Ok(Self { env, eval_env, max, obs_dim })
    }
}

/// A trainer for watched `node`: it continues the parent's final state (unless the node has a
/// checkpoint of its own, which [`run_node`] restores), with the parent's detector state, or a
/// new detector fitted on the parent's buffer when the watch starts here.
fn watched_trainer(
    c: &Compiled,
    store: &Store,
    node: &Node,
    w: &Watch,
) -> Result<Trainer, BenchError> {
    let NodeEnvs { env, eval_env, max, obs_dim } = NodeEnvs::of(node)?;
    let agent = agent_for(c, node, obs_dim, &max)?;
    let mut trainer = Trainer::new(env, eval_env, agent, node.seed, c.plan.loop_config.clone())?;
    let own = store.checkpoint_dir(&node.id);
    let parent_id = node.parent.as_ref().ok_or_else(|| {
        BenchError::invalid(format!("plan: watched node `{}` has no parent", node.id))
    })?;
    let parent = store.checkpoint_dir(parent_id);
    if own.join("loop.json").exists() {
        let state = read_json(&own.join(checkpoint::WATCH_FILE))?;
        trainer.watcher = Some(Watcher::resume(w.clone(), state, node.seed, false)?);
    } else {
        checkpoint::continue_from(&mut trainer, &parent)?;
        let saved = parent.join(checkpoint::WATCH_FILE);
        trainer.watcher = Some(if saved.exists() {
            Watcher::resume(w.clone(), read_json(&saved)?, node.seed, true)?
        } else {
            Watcher::start(w.clone(), &trainer.buffer, node.seed)?
        });
    }
    if let Some(t) = &w.on_alarm {
        let (c, node, t2) = (c.clone(), node.clone(), t.clone());
        trainer.alarm_transfer = Some(AlarmTransfer {
            make: Box::new(move |source| transfer_into(&c, &node, source, &t2, obs_dim, &max)),
            clear_buffer: t.buffer == BufferMode::Clear,
        });
    }
    Ok(trainer)
}

/// A fresh trainer for `node` (new env, new agent, empty buffer), with the parent's layers
/// copied in when the node has a parent.
fn fresh_trainer(c: &Compiled, store: &Store, node: &Node) -> Result<Trainer, BenchError> {
    if let Some(w) = &node.watch {
        return watched_trainer(c, store, node, w);
    }
    let NodeEnvs { env, eval_env, max, obs_dim } = NodeEnvs::of(node)?;
    let mut kept_buffer = None;
    // A node with a transfer builds its agent by the transfer, the others from scratch.
    let agent = if let (Some(parent_id), Some(t)) = (&node.parent, &node.transfer_in) {
        let parent = c
            .plan
            .node(parent_id)
            .ok_or_else(|| BenchError::invalid(format!("plan: no node `{parent_id}`")))?;
        let penv = make(&parent.env.id, &changes(&parent.env)?)?;
        let mut source =
            agent_for(c, parent, penv.observation_space().dim(), &max_action(penv.as_ref())?)?;
        let ckpt = store.checkpoint_dir(parent_id).join("agent");
        load_agent(source.as_mut(), &ckpt)?;
        let agent = transfer_into(c, node, source.as_ref(), t, obs_dim, &max)?;
        if t.buffer == BufferMode::Keep {
            let b = tb_agents::ReplayBuffer::load(&ckpt.join(REPLAY_FILE))?;
            if (b.obs_dim(), b.act_dim()) != (agent.obs_dim(), agent.act_dim()) {
                return Err(BenchError::invalid(format!(
                    "buffer = \"keep\": the kept transitions are {}/{} wide (obs/action), {} needs {}/{}; use \"clear\"",
                    b.obs_dim(),
                    b.act_dim(),
                    node.env.id,
                    agent.obs_dim(),
                    agent.act_dim()
                )));
            }
            kept_buffer = Some(b);
        }
        agent
    } else {
        agent_for(c, node, obs_dim, &max)?
    };
    let mut trainer = Trainer::new(env, eval_env, agent, node.seed, c.plan.loop_config.clone())?;
    if let Some(b) = kept_buffer {
        trainer.buffer = b;
    }
    Ok(trainer)
}

/// Records a node's progress in the store as it trains.
struct NodeObserver<'a> {
    compiled: &'a Compiled,
    store: &'a Store,
    node: &'a Node,
    evals: Vec<Eval>,
    train_rows: Vec<TrainRow>,
    stop: Arc<AtomicBool>,
    job: Option<Job>,
}

impl NodeObserver<'_> {
    /// Rewrites the logs of every run that includes this node.
    fn sync_runs(&self) -> Result<(), BenchError> {
        let tb = self.compiled.plan.loop_config.tensorboard;
        for run in self.compiled.plan.runs.iter().filter(|r| self.node.runs.contains(&r.id)) {
            self.store.write_run_logs(run, tb)?;
        }
        Ok(())
    }
}

impl Observer for NodeObserver<'_> {
    fn on_step(&mut self, phase_step: u64, _state: &LoopState) {
        if let Some(job) = &mut self.job {
            job.step(phase_step);
        }
    }

    fn on_eval(&mut self, eval: &Eval) -> Result<(), BenchError> {
        self.evals.push(eval.clone());
        if let Some(job) = &mut self.job {
            job.eval(eval.mean_return());
        }
        self.store.set_node_evals(&self.node.id, &self.evals)?;
        self.sync_runs()
    }

    fn on_train_row(&mut self, row: &TrainRow) -> Result<(), BenchError> {
        self.train_rows.push(row.clone());
        Ok(self.store.set_node_train_rows(&self.node.id, &self.train_rows)?)
    }

    fn checkpoint(&mut self, trainer: &Trainer) -> Result<(), BenchError> {
        checkpoint::save(trainer, &self.store.checkpoint_dir(&self.node.id))?;
        if let Some(w) = &trainer.watcher {
            self.store.set_node_detection(&self.node.id, &w.state.record)?;
        }
        let mut s = self.store.node_status(&self.node.id)?;
        s.phase_step = trainer.state.phase_step;
        self.store.set_node_status(&self.node.id, &s)?;
        Ok(())
    }

    fn should_stop(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Trains `node` to its end (or until stopped), resuming from its checkpoint if it has one.
/// Divergence is an outcome (recorded as the node's status), not an error.
pub fn run_node(
    compiled: &Compiled,
    store: &Store,
    node: &Node,
    stop: Arc<AtomicBool>,
    job: Option<Job>,
) -> Result<Outcome, BenchError> {
    let mut status = store.node_status(&node.id)?;
    let mut trainer = fresh_trainer(compiled, store, node)?;
    let ckpt = store.checkpoint_dir(&node.id);
    if ckpt.join("loop.json").exists() {
        checkpoint::restore(&mut trainer, &ckpt)?;
    }
    // The checkpoint is authoritative: evaluations and rows recorded after it are redone.
    store.set_node_evals(&node.id, &trainer.state.evals)?;
    store.set_node_train_rows(&node.id, &trainer.state.train_rows)?;
    status.status = Status::Running;
    status.phase_step = trainer.state.phase_step;
    store.set_node_status(&node.id, &status)?;
    let started = Instant::now();
    let mut obs = NodeObserver {
        compiled,
        store,
        node,
        evals: trainer.state.evals.clone(),
        train_rows: trainer.state.train_rows.clone(),
        stop,
        job,
    };
    if let (Some(job), Some(e)) = (&mut obs.job, trainer.state.evals.last()) {
        job.eval(e.mean_return());
    }
    obs.sync_runs()?;
    let outcome = trainer.run(node.steps, &mut obs)?;
    obs.sync_runs()?;
    if let Some(job) = &obs.job {
        job.finish();
    }
    let mut status = store.node_status(&node.id)?;
    status.wall_s += started.elapsed().as_secs_f64();
    status.phase_step = trainer.state.phase_step;
    match &outcome {
        Outcome::Done => status.status = Status::Done,
        Outcome::Diverged { phase_step, what } => {
            status.status = Status::Diverged;
            status.error = Some(format!("diverged at step {phase_step}: {what}"));
        }
        Outcome::Stopped => status.status = Status::Running,
    }
    // An ended node's files are sealed in the same write that says it ended.
    if !matches!(outcome, Outcome::Stopped) {
        status.files = Some(tb_results::complete::checksums(&store.node_dir(&node.id))?);
    }
    store.set_node_status(&node.id, &status)?;
    Ok(outcome)
}
