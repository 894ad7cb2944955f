//! Carrying out one training node: build env and agent, start fresh, fork from the parent
//! (layer transfer), or resume from the node's own checkpoint; then train and record.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use indicatif::ProgressBar;
use tb_agents::checkpoint::{load_agent, load_replay, REPLAY_FILE};
use tb_agents::{transfer_layers, Agent, TransferOptions};
use tb_envs::make;

use crate::plan::{Node, Plan};
use crate::spec::{BufferMode, OptimizerMode};
use crate::store::{Status, Store};
use crate::train::{max_action, Eval, LoopState, Observer, Outcome, Trainer};
use crate::{checkpoint, BenchError};

fn agent_for(node: &Node, obs_dim: usize, max: &[f64]) -> Result<Box<dyn Agent>, BenchError> {
    node.algo.make_agent(&node.agent, obs_dim, max, node.seed)
}

/// A fresh trainer for `node` (new env, new agent, empty buffer), with the parent's layers
/// copied in when the node has a parent.
fn fresh_trainer(plan: &Plan, store: &Store, node: &Node) -> Result<Trainer, BenchError> {
    let env = make(&node.env.id, &node.env.changes)?;
    let eval_env = make(&node.env.id, &node.env.changes)?;
    let max = max_action(env.as_ref())?;
    let mut agent = agent_for(node, env.observation_space().dim(), &max)?;
    let mut kept_buffer = None;
    if let (Some(parent_id), Some(t)) = (&node.parent, &node.transfer_in) {
        let parent = plan.node(parent_id);
        let penv = make(&parent.env.id, &parent.env.changes)?;
        let mut source = agent_for(
            parent,
            penv.observation_space().dim(),
            &max_action(penv.as_ref())?,
        )?;
        let ckpt = store.checkpoint_dir(parent_id).join("agent");
        load_agent(source.as_mut(), &ckpt)?;
        let opts = TransferOptions {
            layers: t.layers.split(',').map(|s| s.trim().to_string()).collect(),
            targets: t.targets,
            reset_optimizer: t.optimizer == OptimizerMode::Reset,
        };
        transfer_layers(source.as_ref(), agent.as_mut(), &opts)?;
        if t.buffer == BufferMode::Keep {
            kept_buffer = Some(load_replay(&ckpt.join(REPLAY_FILE))?);
        }
    }
    let mut trainer = Trainer::new(env, eval_env, agent, node.seed, plan.loop_config.clone());
    if let Some(b) = kept_buffer {
        trainer.buffer = b;
    }
    Ok(trainer)
}

/// Records a node's progress in the store as it trains.
struct NodeObserver<'a> {
    plan: &'a Plan,
    store: &'a Store,
    node: &'a Node,
    evals: Vec<Eval>,
    stop: Arc<AtomicBool>,
    bar: Option<ProgressBar>,
    /// The runner's overall bar, advanced as steps are done.
    overall: Option<ProgressBar>,
    /// Phase step last added to the overall bar.
    reported: u64,
    last_return: Option<f64>,
    started: Instant,
    first_step: Option<u64>,
}

impl NodeObserver<'_> {
    fn sync_runs(&self) -> Result<(), BenchError> {
        for run in self
            .plan
            .runs
            .iter()
            .filter(|r| self.node.runs.contains(&r.id))
        {
            self.store.write_run_evals(run)?;
        }
        Ok(())
    }
}

impl Observer for NodeObserver<'_> {
    fn on_step(&mut self, phase_step: u64, _state: &LoopState) {
        let first = *self.first_step.get_or_insert(phase_step.saturating_sub(1));
        if let Some(bar) = &self.bar {
            if phase_step.is_multiple_of(250) || phase_step == self.node.steps {
                let rate =
                    (phase_step - first) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
                let ret = self
                    .last_return
                    .map_or("-".to_string(), |r| format!("{r:.1}"));
                bar.set_position(phase_step);
                bar.set_message(format!("{:>5.0} steps/s  last eval {ret}", rate));
                if let Some(o) = &self.overall {
                    o.inc(phase_step.saturating_sub(self.reported));
                    self.reported = phase_step;
                }
            }
        }
    }

    fn on_eval(&mut self, eval: &Eval) -> Result<(), BenchError> {
        self.evals.push(eval.clone());
        self.last_return = Some(eval.mean_return());
        self.store.set_node_evals(&self.node.id, &self.evals)?;
        self.sync_runs()
    }

    fn checkpoint(&mut self, trainer: &Trainer) -> Result<(), BenchError> {
        checkpoint::save(trainer, &self.store.checkpoint_dir(&self.node.id))?;
        let mut s = self.store.node_status(&self.node.id);
        s.phase_step = trainer.state.phase_step;
        self.store.set_node_status(&self.node.id, &s)
    }

    fn should_stop(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Trains `node` to its end (or until stopped), resuming from its checkpoint if it has one.
/// Divergence is an outcome (recorded as the node's status), not an error.
pub fn run_node(
    plan: &Plan,
    store: &Store,
    node: &Node,
    stop: Arc<AtomicBool>,
    bar: Option<ProgressBar>,
    overall: Option<ProgressBar>,
) -> Result<Outcome, BenchError> {
    let mut status = store.node_status(&node.id);
    let mut trainer = fresh_trainer(plan, store, node)?;
    let ckpt = store.checkpoint_dir(&node.id);
    if ckpt.join("loop.json").exists() {
        checkpoint::restore(&mut trainer, &ckpt)?;
    }
    // The checkpoint is authoritative: evaluations recorded after it are redone.
    store.set_node_evals(&node.id, &trainer.state.evals)?;
    status.status = Status::Running;
    status.phase_step = trainer.state.phase_step;
    store.set_node_status(&node.id, &status)?;
    let started = Instant::now();
    let mut obs = NodeObserver {
        plan,
        store,
        node,
        evals: trainer.state.evals.clone(),
        stop,
        bar,
        overall,
        reported: trainer.state.phase_step,
        last_return: trainer.state.evals.last().map(Eval::mean_return),
        started,
        first_step: None,
    };
    obs.sync_runs()?;
    let outcome = trainer.run(node.steps, &mut obs)?;
    let mut status = store.node_status(&node.id);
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
    store.set_node_status(&node.id, &status)?;
    Ok(outcome)
}
