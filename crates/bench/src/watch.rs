//! A detector watching training (`detect_change`): it sees each transition and each episode's
//! return as the agent does, never the change step, and signals when its alarm asks for the
//! transfer. The oracle is the exception that proves the rule: it knows the change step, as
//! the paper's informed procedure does.

use serde::{Deserialize, Serialize};
use tb_agents::dynamics::{DynamicsConfig, Ensemble, EnsembleState, Transitions};
use tb_agents::ReplayBuffer;
use tb_detect::{AnyRule, Rule};
use tb_results::detection::NodeDetection;
use tb_results::plan::{ScoreSource, Watch};

use crate::BenchError;

/// What a watcher carries from step to step and node to node (checkpointed as `watch.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WatchState {
    /// The rule and its statistic (none for the oracle).
    pub rule: Option<AnyRule>,
    /// The fitted models (model scores only).
    pub ensemble: Option<EnsembleState>,
    /// Collected transitions while the rule is paused after an alarm, before a refit.
    pub refit: Option<Transitions>,
    /// How many times the models were fitted (seeds each fit).
    pub fits: u64,
    /// Sum and count of the current episode's scores (per-episode scores).
    pub episode: (f64, u64),
    /// Returns of the episodes that standardise later returns (Page-Hinkley).
    pub reference: Vec<f64>,
    /// The policy is not learning (frozen training until an alarm's transfer).
    pub frozen: bool,
    /// This node's scores and alarms.
    pub record: NodeDetection,
}

/// What the training loop must do after an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// Nothing.
    Continue,
    /// An alarm asks for the transfer.
    Transfer,
}

/// A detector with its state.
#[derive(Debug)]
pub struct Watcher {
    /// Its settings, from the plan.
    pub config: Watch,
    /// Its state.
    pub state: WatchState,
    ensemble: Option<Ensemble>,
    model: Option<DynamicsConfig>,
    seed: u64,
}

fn model_config(w: &Watch) -> Result<Option<DynamicsConfig>, BenchError> {
    w.model
        .clone()
        .map(serde_json::from_value)
        .transpose()
        .map_err(|e| BenchError::invalid(format!("plan: detector `{}` model: {e}", w.detector)))
}

impl Watcher {
    /// A watcher starting at the beginning of the watch: models (if it uses them) are fitted
    /// on `buffer`, the agent's replay data so far.
    pub fn start(config: Watch, buffer: &ReplayBuffer, seed: u64) -> Result<Self, BenchError> {
        let model = model_config(&config)?;
        let mut state = WatchState {
            rule: config.rule.as_ref().map(|r| r.build()),
            ensemble: None,
            refit: None,
            fits: 0,
            episode: (0.0, 0),
            reference: Vec::new(),
            frozen: config.frozen,
            record: NodeDetection::default(),
        };
        let mut ensemble = None;
        if let Some(m) = &model {
            let data = Transitions::from_buffer(buffer);
            if data.len() < 10 {
                return Err(BenchError::invalid(format!(
                    "detector `{}`: {} transitions before the watch are too few to fit the dynamics models; watch later (pre_steps)",
                    config.detector,
                    data.len()
                )));
            }
            let e = Ensemble::fit(&data, m, seed);
            state.ensemble = Some(e.state().clone());
            state.fits = 1;
            ensemble = Some(e);
        }
        Ok(Self { config, state, ensemble, model, seed })
    }

    /// A watcher continuing from a saved state (its own checkpoint, or the parent node's final
    /// state with `fresh_record`).
    pub fn resume(
        config: Watch,
        mut state: WatchState,
        seed: u64,
        fresh_record: bool,
    ) -> Result<Self, BenchError> {
        let model = model_config(&config)?;
        if fresh_record {
            state.record = NodeDetection::default();
        }
        let ensemble = state.ensemble.clone().map(Ensemble::from_state);
        Ok(Self { config, state, ensemble, model, seed })
    }

    /// Replaces the state with one restored from this node's checkpoint.
    pub fn restore(&mut self, state: WatchState) {
        self.ensemble = state.ensemble.clone().map(Ensemble::from_state);
        self.state = state;
    }

    /// Whether the policy may learn now.
    pub fn learning(&self) -> bool {
        !self.state.frozen
    }

    /// Called before the node's first step: the oracle alarms at the change.
    pub fn at_start(&mut self, run_step: u64) -> Signal {
        if self.config.score == ScoreSource::None && self.config.change_here {
            return self.alarm(run_step);
        }
        Signal::Continue
    }

    fn judge(&mut self, x: f64, run_step: u64) -> Signal {
        let Some(rule) = &mut self.state.rule else { return Signal::Continue };
        let fired = rule.update(x);
        let stat = rule.statistic();
        let r = &mut self.state.record;
        r.steps.push(run_step);
        r.scores.push(x);
        r.statistics.push(stat);
        if fired {
            self.alarm(run_step)
        } else {
            Signal::Continue
        }
    }

    fn alarm(&mut self, run_step: u64) -> Signal {
        self.state.record.alarms.push(run_step);
        if self.ensemble.is_some() && self.config.refit_after > 0 {
            self.state.refit = Some(Transitions::default());
        }
        self.state.reference.clear();
        self.state.episode = (0.0, 0);
        if self.config.on_alarm.is_some() {
            self.state.frozen = false;
            Signal::Transfer
        } else {
            Signal::Continue
        }
    }

    /// One transition at run step `run_step`.
    pub fn transition(
        &mut self,
        obs: &[f64],
        action: &[f64],
        reward: f64,
        next_obs: &[f64],
        run_step: u64,
    ) -> Signal {
        if let Some(refit) = &mut self.state.refit {
            refit.push(obs, action, reward, next_obs);
            if refit.len() as u64 >= self.config.refit_after {
                let data = self.state.refit.take().expect("collecting for a refit");
                let m = self.model.as_ref().expect("a refit needs models");
                let e = Ensemble::fit(&data, m, self.seed.wrapping_add(self.state.fits));
                self.state.fits += 1;
                self.state.ensemble = Some(e.state().clone());
                self.ensemble = Some(e);
                if let Some(r) = &mut self.state.rule {
                    r.reset();
                }
            }
            return Signal::Continue;
        }
        let Some(e) = &mut self.ensemble else { return Signal::Continue };
        let mut score = e.score(obs, action, reward, next_obs);
        if let Some(c) = self.config.clip {
            score = score.clamp(-c, c);
        }
        match self.config.score {
            ScoreSource::Transitions => self.judge(score, run_step),
            _ => {
                self.state.episode.0 += score;
                self.state.episode.1 += 1;
                Signal::Continue
            }
        }
    }

    /// The end of an episode with return `ret`, at run step `run_step`.
    pub fn episode_end(&mut self, ret: f64, run_step: u64) -> Signal {
        if self.state.refit.is_some() {
            return Signal::Continue;
        }
        match self.config.score {
            ScoreSource::Episodes => {
                let (sum, n) = std::mem::take(&mut self.state.episode);
                if n == 0 {
                    return Signal::Continue;
                }
                self.judge(sum / n as f64, run_step)
            }
            ScoreSource::Returns => {
                let reference = &mut self.state.reference;
                if (reference.len() as u64) < self.config.warmup_episodes {
                    reference.push(ret);
                    return Signal::Continue;
                }
                let n = reference.len() as f64;
                let mean = reference.iter().sum::<f64>() / n;
                let sd = (reference.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
                // Returns that never vary (a balanced pendulum scores 1000 every time) get a
                // spread of 1% of their size, so that a drop still counts in proportion.
                let sd = sd.max(0.01 * mean.abs()).max(1e-6);
                self.judge((ret - mean) / sd, run_step)
            }
            ScoreSource::Transitions | ScoreSource::None => Signal::Continue,
        }
    }
}
