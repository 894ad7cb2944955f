//! The training loop of one phase: sfujim/TD3's `main.py` loop over a [`tb_envs::Env`] and a
//! [`tb_agents::Agent`], with evaluations, checkpoints and divergence handling.

use serde::{Deserialize, Serialize};
use tb_agents::rng::Rng;
use tb_agents::{Agent, AgentError, ReplayBuffer};
use tb_envs::Env;
use tb_results::train_log::TrainRow;
pub use tb_results::{Eval, LoopConfig, UpdateSchedule};

use crate::diagnostics::Window;
use crate::watch::{Signal, Watcher};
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
    /// Env steps of the current agent when they differ from `phase_step` (a watched phase
    /// continues its parent's agent, and an alarm's transfer starts a new one); they count
    /// the agent's random start steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent_steps: Option<u64>,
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

/// Builds a new agent from the current one, with the transferred layers.
pub type MakeAgent = Box<dyn Fn(&dyn Agent) -> Result<Box<dyn Agent>, BenchError> + Send>;

/// The transfer an alarm makes: a new agent from the current one, and whether the buffer is
/// cleared.
pub struct AlarmTransfer {
    /// Builds the new agent with the transferred layers.
    pub make: MakeAgent,
    /// Start the new agent with an empty buffer (the paper).
    pub clear_buffer: bool,
}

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
    /// The detector watching this phase (`detect_change`).
    pub watcher: Option<Watcher>,
    /// What the watcher's alarm does.
    pub alarm_transfer: Option<AlarmTransfer>,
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

/// The RNG of a phase's exploration (random start actions, action noise), from its seed.
pub fn explore_rng(seed: u64) -> tb_agents::rng::Rng {
    tb_agents::rng::seeded(seed ^ 0x005e_ed0f_e8b1_0a7e)
}

/// `episodes` episodes of `agent`'s policy without exploration noise on `env`, as every
/// evaluation runs them: the first reset with `seed`, the others continuing its stream. Returns
/// each episode's return and length.
pub fn evaluate_policy(
    agent: &mut dyn Agent,
    env: &mut dyn Env,
    episodes: usize,
    seed: u64,
) -> Result<(Vec<f64>, Vec<u32>), tb_envs::EnvError> {
    let (mut returns, mut lengths) = (Vec::with_capacity(episodes), Vec::with_capacity(episodes));
    for i in 0..episodes {
        let mut obs = env.reset((i == 0).then_some(seed))?;
        let (mut ret, mut len) = (0.0, 0u32);
        loop {
            let s = env.step(&agent.select_action(&obs))?;
            ret += s.reward;
            len += 1;
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
        returns.push(ret);
        lengths.push(len);
    }
    Ok((returns, lengths))
}

impl Trainer {
    /// Starts a phase: resets `env` with `seed`, with an empty buffer sized for the agent.
    pub fn new(
        mut env: Box<dyn Env>,
        eval_env: Box<dyn Env>,
        agent: Box<dyn Agent>,
        seed: u64,
        config: LoopConfig,
    ) -> Result<Self, BenchError> {
        let obs = env.reset(Some(seed))?;
        let buffer = agent.new_replay_buffer();
        let state = LoopState {
            phase_step: 0,
            episodes: 0,
            episode_steps: 0,
            episode_return: 0.0,
            obs,
            rng: explore_rng(seed),
            evals: Vec::new(),
            train_rows: Vec::new(),
            window: Window::default(),
            agent_steps: None,
        };
        Ok(Self {
            env,
            eval_env,
            agent,
            buffer,
            state,
            seed,
            config,
            watcher: None,
            alarm_transfer: None,
        })
    }

    /// Runs `eval_episodes` episodes of the deterministic policy on the evaluation env.
    pub fn evaluate(&mut self) -> Result<Eval, BenchError> {
        let seed = self.seed + self.config.eval_seed_offset;
        let (returns, lengths) = evaluate_policy(
            self.agent.as_mut(),
            self.eval_env.as_mut(),
            self.config.eval_episodes,
            seed,
        )?;
        Ok(Eval { phase_step: self.state.phase_step, returns, lengths })
    }

    fn record_eval(&mut self, observer: &mut dyn Observer) -> Result<(), BenchError> {
        if self.state.evals.last().is_some_and(|e| e.phase_step == self.state.phase_step) {
            return Ok(());
        }
        let eval = self.evaluate()?;
        self.state.evals.push(eval);
        if !self.env.restores_exactly() {
            // Saved before it is published: a resumed run never redoes (and changes) an
            // evaluation already recorded, as an env that restarts its episode would.
            observer.checkpoint(self)?;
        }
        observer.on_eval(self.state.evals.last().expect("just pushed"))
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

    /// The run's env step of the phase's step `phase_step` (watched phases know their offset).
    fn run_step(&self) -> u64 {
        self.watcher.as_ref().map_or(0, |w| w.config.run_step) + self.state.phase_step
    }

    /// An alarm's transfer: a new agent with the transferred layers, the buffer cleared if so
    /// set, and the agent's step count restarted.
    fn transfer_on_alarm(&mut self) -> Result<(), BenchError> {
        let Some(t) = &self.alarm_transfer else { return Ok(()) };
        self.agent = (t.make)(self.agent.as_ref())?;
        if t.clear_buffer {
            self.buffer = self.agent.new_replay_buffer();
        }
        self.state.agent_steps = Some(0);
        Ok(())
    }

    /// One env step, its transition, and the training it triggers.
    fn step(&mut self) -> Result<Option<Outcome>, BenchError> {
        let run_step = self.run_step();
        let learning = self.watcher.as_ref().is_none_or(Watcher::learning);
        let s = &mut self.state;
        let agent_step = s.agent_steps.unwrap_or(s.phase_step);
        // A frozen policy acts as deployed: deterministic, without exploration.
        let action = if learning {
            self.agent.act(&s.obs, agent_step, &mut s.rng)
        } else {
            self.agent.select_action(&s.obs)
        };
        let step = self.env.step(&action)?;
        // Blown-up physics is the env's failure, not the agent's divergence.
        if let Some(what) = tb_envs::non_finite(&step.obs, step.reward) {
            return Err(tb_envs::EnvError::Unstable {
                env: self.env.id().to_string(),
                what,
                step: s.episode_steps + 1,
            }
            .into());
        }
        self.buffer.add(&s.obs, &action, step.reward, &step.obs, step.terminated);
        let mut signal = match &mut self.watcher {
            Some(w) => {
                w.transition(&s.obs, &action, step.reward, &step.obs, run_step, &self.buffer)
            }
            None => Signal::Continue,
        };
        s.episode_steps += 1;
        s.episode_return += step.reward;
        s.obs = step.obs;
        let trained_step = learning && agent_step >= self.agent.start_steps();
        s.phase_step += 1;
        if let Some(a) = &mut s.agent_steps {
            *a += 1;
        }
        if self.config.updates == UpdateSchedule::PerStep && trained_step {
            if let Some(o) = self.train_once()? {
                return Ok(Some(o));
            }
        }
        if step.terminated || step.truncated {
            if self.config.updates == UpdateSchedule::EpisodeEnd && learning {
                for _ in 0..self.state.episode_steps {
                    if let Some(o) = self.train_once()? {
                        return Ok(Some(o));
                    }
                }
            }
            let s = &mut self.state;
            if let Some(w) = &mut self.watcher {
                if w.episode_end(s.episode_return, run_step) == Signal::Transfer {
                    signal = Signal::Transfer;
                }
            }
            s.window.add_episode(s.episode_return);
            s.episodes += 1;
            s.episode_steps = 0;
            s.episode_return = 0.0;
            s.obs = self.env.reset(None)?;
        }
        if signal == Signal::Transfer {
            self.transfer_on_alarm()?;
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
            let run_step = self.run_step();
            if let Some(w) = &mut self.watcher {
                if w.at_start(run_step) == Signal::Transfer {
                    self.transfer_on_alarm()?;
                }
            }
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
            let eval_now = k.is_multiple_of(every) || k == steps;
            if eval_now {
                self.record_eval(observer)?;
            }
            // record_eval has just saved one where the env cannot resume exactly.
            let saved = eval_now && !self.env.restores_exactly();
            if (k.is_multiple_of(ckpt_every) || k == steps) && !saved {
                observer.checkpoint(self)?;
            }
        }
        Ok(Outcome::Done)
    }
}
