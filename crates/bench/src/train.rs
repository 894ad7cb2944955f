//! The training loop of one phase: sfujim/TD3's `main.py` loop over a [`tb_envs::Env`] and a
//! [`tb_agents::Agent`], with evaluations, checkpoints and divergence handling.

use serde::{Deserialize, Serialize};
use tb_agents::rng::Rng;
use tb_agents::{Agent, AgentError, ReplayBuffer};
use tb_envs::Env;
use tb_results::train_log::TrainRow;
pub use tb_results::{Eval, LoopConfig, UpdateSchedule};

use crate::diagnostics::Window;
use crate::BenchError;

/// The loop's own state; with the agent, buffer and env state it is a full checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopState {
    /// Env steps done in this phase.
    pub phase_step: u64,
    /// Episodes finished in this phase.
    pub episodes: u64,
    /// Steps of the current episode.
    pub episode_steps: u64,
    /// Return of the current episode so far.
    pub episode_return: f64,
    /// The current observation.
    pub obs: Vec<f64>,
    /// Exploration and random-action generator.
    pub rng: Rng,
    /// Evaluations of this phase so far.
    pub evals: Vec<Eval>,
    /// `train.csv` rows of this phase so far (absent in checkpoints from before diagnostics).
    #[serde(default)]
    pub train_rows: Vec<TrainRow>,
    /// The diagnostics accumulated since the last row.
    #[serde(default)]
    pub window: Window,
}

/// How a call to [`Trainer::run`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The phase reached its step count.
    Done,
    /// A non-finite loss, Q value or weight; training stopped at `phase_step`.
    Diverged {
        /// Env step of the phase.
        phase_step: u64,
        /// What was not finite.
        what: String,
    },
    /// The observer asked to stop (Ctrl-C); a checkpoint was written.
    Stopped,
}

/// What the runner sees of a running phase.
pub trait Observer {
    /// After every env step (cheap; rate-limit display yourself).
    fn on_step(&mut self, _phase_step: u64, _state: &LoopState) {}
    /// After every evaluation.
    fn on_eval(&mut self, _eval: &Eval) -> Result<(), BenchError> {
        Ok(())
    }
    /// After every `train.csv` row (every `log_every` env steps).
    fn on_train_row(&mut self, _row: &TrainRow) -> Result<(), BenchError> {
        Ok(())
    }
    /// Asked to persist the trainer (every `checkpoint_every` steps, at the end, on stop).
    fn checkpoint(&mut self, _trainer: &Trainer) -> Result<(), BenchError> {
        Ok(())
    }
    /// Polled every step; `true` stops after a checkpoint.
    fn should_stop(&self) -> bool {
        false
    }
}

/// An observer that does nothing.
pub struct Silent;
impl Observer for Silent {}

/// An agent training on an env: one phase of a run.
pub struct Trainer {
    /// The training env.
    pub env: Box<dyn Env>,
    /// The evaluation env (same id and changes), reseeded at each evaluation.
    pub eval_env: Box<dyn Env>,
    /// The agent.
    pub agent: Box<dyn Agent>,
    /// The replay buffer.
    pub buffer: ReplayBuffer,
    /// Loop counters, RNG, evaluations.
    pub state: LoopState,
    /// Seed of the run.
    pub seed: u64,
    /// Loop options.
    pub config: LoopConfig,
}

/// The symmetric action bound that the agents need, or an error for an asymmetric env.
pub fn max_action(env: &dyn Env) -> Result<Vec<f64>, BenchError> {
    let a = env.action_space();
    if a.low.iter().zip(&a.high).any(|(l, h)| *l != -*h) {
        return Err(BenchError::invalid(format!(
            "{}: the agents need symmetric action bounds",
            env.id()
        )));
    }
    Ok(a.high.clone())
}

impl Trainer {
    /// Starts a phase: resets `env` with `seed`, with an empty buffer sized for the agent.
    pub fn new(
        mut env: Box<dyn Env>,
        eval_env: Box<dyn Env>,
        agent: Box<dyn Agent>,
        seed: u64,
        config: LoopConfig,
    ) -> Self {
        let obs = env.reset(Some(seed));
        let buffer = agent.new_replay_buffer();
        let state = LoopState {
            phase_step: 0,
            episodes: 0,
            episode_steps: 0,
            episode_return: 0.0,
            obs,
            rng: tb_agents::rng::seeded(seed ^ 0x005e_ed0f_e8b1_0a7e),
            evals: Vec::new(),
            train_rows: Vec::new(),
            window: Window::default(),
        };
        Self { env, eval_env, agent, buffer, state, seed, config }
    }

    /// Runs `eval_episodes` episodes of the deterministic policy on the evaluation env.
    pub fn evaluate(&mut self) -> Eval {
        let mut eval =
            Eval { phase_step: self.state.phase_step, returns: Vec::new(), lengths: Vec::new() };
        for i in 0..self.config.eval_episodes {
            let seed = (i == 0).then_some(self.seed + self.config.eval_seed_offset);
            let mut obs = self.eval_env.reset(seed);
            let (mut ret, mut len) = (0.0, 0u32);
            loop {
                let s = self.eval_env.step(&self.agent.select_action(&obs));
                ret += s.reward;
                len += 1;
                obs = s.obs;
                if s.terminated || s.truncated {
                    break;
                }
            }
            eval.returns.push(ret);
            eval.lengths.push(len);
        }
        eval
    }

    fn record_eval(&mut self, observer: &mut dyn Observer) -> Result<(), BenchError> {
        if self.state.evals.last().is_some_and(|e| e.phase_step == self.state.phase_step) {
            return Ok(());
        }
        let eval = self.evaluate();
        observer.on_eval(&eval)?;
        self.state.evals.push(eval);
        Ok(())
    }

    fn train_once(&mut self) -> Result<Option<Outcome>, BenchError> {
        match self.agent.train(&self.buffer) {
            Ok(stats) => {
                self.state.window.add_iteration(&stats);
                Ok(None)
            }
            Err(AgentError::Diverged { what, iteration, value }) => Ok(Some(Outcome::Diverged {
                phase_step: self.state.phase_step,
                what: format!("{what} = {value} at training iteration {iteration}"),
            })),
            Err(e) => Err(e.into()),
        }
    }

    /// One env step, its transition, and the training it triggers.
    fn step(&mut self) -> Result<Option<Outcome>, BenchError> {
        let s = &mut self.state;
        let action = self.agent.act(&s.obs, s.phase_step, &mut s.rng);
        let step = self.env.step(&action);
        self.buffer.add(&s.obs, &action, step.reward, &step.obs, step.terminated);
        s.episode_steps += 1;
        s.episode_return += step.reward;
        s.obs = step.obs;
        let trained_step = s.phase_step >= self.agent.start_steps();
        s.phase_step += 1;
        if self.config.updates == UpdateSchedule::PerStep && trained_step {
            if let Some(o) = self.train_once()? {
                return Ok(Some(o));
            }
        }
        if step.terminated || step.truncated {
            if self.config.updates == UpdateSchedule::EpisodeEnd {
                for _ in 0..self.state.episode_steps {
                    if let Some(o) = self.train_once()? {
                        return Ok(Some(o));
                    }
                }
            }
            let s = &mut self.state;
            s.window.add_episode(s.episode_return);
            s.episodes += 1;
            s.episode_steps = 0;
            s.episode_return = 0.0;
            s.obs = self.env.reset(None);
        }
        Ok(None)
    }

    fn log_row(&mut self, observer: &mut dyn Observer) -> Result<(), BenchError> {
        let row = self.state.window.row(self.state.phase_step);
        observer.on_train_row(&row)?;
        self.state.train_rows.push(row);
        Ok(())
    }

    /// Trains until the phase has `steps` env steps (continuing from a restored state),
    /// evaluating at step 0, every `eval_every` steps and at the end, and checkpointing every
    /// `checkpoint_every` steps and at the end (after that step's evaluation).
    pub fn run(&mut self, steps: u64, observer: &mut dyn Observer) -> Result<Outcome, BenchError> {
        let every = self.config.eval_every.max(1);
        let ckpt_every = self.config.checkpoint_every.max(1);
        let log_every = self.config.log_every.max(1);
        if self.state.phase_step == 0 {
            self.record_eval(observer)?;
        }
        self.state.window.start_clock(self.state.phase_step);
        while self.state.phase_step < steps {
            if observer.should_stop() {
                observer.checkpoint(self)?;
                return Ok(Outcome::Stopped);
            }
            if let Some(outcome) = self.step()? {
                // The last row shows what led to the divergence (Q growing before the NaN).
                self.log_row(observer)?;
                return Ok(outcome);
            }
            let k = self.state.phase_step;
            observer.on_step(k, &self.state);
            if k.is_multiple_of(log_every) || k == steps {
                self.log_row(observer)?;
            }
            if k.is_multiple_of(every) || k == steps {
                self.record_eval(observer)?;
            }
            if k.is_multiple_of(ckpt_every) || k == steps {
                observer.checkpoint(self)?;
            }
        }
        Ok(Outcome::Done)
    }
}
