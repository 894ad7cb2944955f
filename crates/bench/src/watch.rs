//! A detector watching training (`detect_change`): it sees each transition and each episode's
//! return as the agent does, never the change step, and signals when its alarm asks for the
//! transfer. The oracle is the exception that proves the rule: it knows the change step, as
//! the paper's informed procedure does.

use serde::{Deserialize, Serialize};
use tb_agents::dynamics::{
    BufferRows, DynamicsConfig, Ensemble, EnsembleState, Outputs, Transitions,
};
use tb_agents::ReplayBuffer;
use tb_detect::{AnyRule, Rule, RuleConfig};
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
    /// `mbcd`'s fresh models: the current ones fitted to the last round's window alone (none
    /// until a round has ended since the watch began or the last alarm).
    #[serde(default)]
    pub fresh: Option<EnsembleState>,
    /// Env steps into the current round of tracking models, and rounds ended (seeds each).
    #[serde(default)]
    pub round: (u64, u64),
    /// Raw scores and disagreements of the round so far: the calibration when it ends (they
    /// were scored before the models trained on them).
    #[serde(default)]
    pub round_scores: (Vec<f64>, Vec<f64>),
    /// No alarm before this run step (the refractory period after an alarm).
    #[serde(default)]
    pub quiet_until: u64,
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
    fresh: Option<Ensemble>,
    model: Option<DynamicsConfig>,
    outputs: Outputs,
    seed: u64,
}

/// The watch's dynamics models, typed. plan.json keeps them as JSON: tb-results, which the
/// report reads alone, knows no agent types (as with a run's `agent` config).
pub(crate) fn dynamics_config(w: &Watch) -> Result<Option<DynamicsConfig>, BenchError> {
    w.model
        .clone()
        .map(serde_json::from_value)
        .transpose()
        .map_err(|e| BenchError::invalid(format!("plan: detector `{}` model: {e}", w.detector)))
}

fn model_config(w: &Watch) -> Result<(Option<DynamicsConfig>, Outputs), BenchError> {
    let model = dynamics_config(w)?;
    let outputs = match w.outputs.as_deref() {
        None => Outputs::Mean,
        Some(o) => Outputs::parse(o).ok_or_else(|| {
            BenchError::invalid(format!(
                "plan: detector `{}` outputs `{o}`; valid: {}",
                w.detector,
                Outputs::NAMES
            ))
        })?,
    };
    Ok((model, outputs))
}

/// The rule's statistic at which a change is suspected: half its alarm threshold. Models do
/// not learn from a round while it is suspected.
fn suspicion(rule: &RuleConfig) -> f64 {
    match *rule {
        RuleConfig::Cusum { h, .. } => h / 2.0,
        RuleConfig::PageHinkley { lambda, .. } => lambda / 2.0,
        RuleConfig::Bocpd { p, .. } => p / 2.0,
    }
}

impl Watcher {
    /// A watcher starting at the beginning of the watch: models (if it uses them) are fitted
    /// on `buffer`, the agent's replay data so far.
    pub fn start(config: Watch, buffer: &ReplayBuffer, seed: u64) -> Result<Self, BenchError> {
        let (model, outputs) = model_config(&config)?;
        let state = WatchState {
            rule: config.rule.as_ref().map(|r| r.build()),
            ensemble: None,
            refit: None,
            fits: 0,
            episode: (0.0, 0),
            reference: Vec::new(),
            frozen: config.frozen,
            record: NodeDetection::default(),
            fresh: None,
            round: (0, 0),
            round_scores: (Vec::new(), Vec::new()),
            quiet_until: 0,
        };
        let mut w = Self { config, state, ensemble: None, fresh: None, model, outputs, seed };
        if w.model.is_some() {
            let data = Transitions::from_buffer(buffer);
            if data.len() < 10 {
                return Err(BenchError::invalid(format!(
                    "detector `{}`: {} transitions before the watch are too few to fit the dynamics models; watch later (pre_steps)",
                    w.config.detector,
                    data.len()
                )));
            }
            w.fit(&data);
        }
        Ok(w)
    }

    /// Fits the current models on `data` (the fit's held-out tenth calibrates what they read).
    fn fit(&mut self, data: &Transitions) {
        let m = self.model.as_ref().expect("fitting needs models");
        let mut e = Ensemble::fit(data, m, self.seed.wrapping_add(self.state.fits));
        // Today's mean score is calibrated by the fit itself; other outputs and the gate's
        // reference are measured on the same held-out tenth.
        if self.outputs != Outputs::Mean || self.config.gate {
            let held = data.len() - data.len() / 10;
            let (di, d) = (data.in_dim, data.out_dim);
            let held = Transitions {
                inputs: data.inputs[held * di..].to_vec(),
                targets: data.targets[held * d..].to_vec(),
                in_dim: di,
                out_dim: d,
            };
            e.set_outputs(self.outputs, &held);
        }
        self.state.fits += 1;
        self.state.ensemble = Some(e.state().clone());
        self.ensemble = Some(e);
    }

    /// A watcher continuing from a saved state (its own checkpoint, or the parent node's final
    /// state with `fresh_record`).
    pub fn resume(
        config: Watch,
        mut state: WatchState,
        seed: u64,
        fresh_record: bool,
    ) -> Result<Self, BenchError> {
        let (model, outputs) = model_config(&config)?;
        if fresh_record {
            state.record = NodeDetection::default();
        }
        let ensemble = state.ensemble.clone().map(Ensemble::from_state);
        let fresh = state.fresh.clone().map(Ensemble::from_state);
        Ok(Self { config, state, ensemble, fresh, model, outputs, seed })
    }

    /// Replaces the state with one restored from this node's checkpoint.
    pub fn restore(&mut self, state: WatchState) {
        self.ensemble = state.ensemble.clone().map(Ensemble::from_state);
        self.fresh = state.fresh.clone().map(Ensemble::from_state);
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
        if run_step < self.state.quiet_until {
            return Signal::Continue;
        }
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
        self.state.quiet_until = run_step.saturating_add(self.config.refractory + 1);
        if self.config.track.is_some() {
            // Tracking models need no pause for a refit: they go on learning from the new
            // agent's data, and their round goes on. The fresh models know the newer data,
            // so they become current.
            if let Some(f) = self.fresh.take() {
                self.state.ensemble = Some(f.state().clone());
                self.ensemble = Some(f);
            }
            self.state.fresh = None;
            if let Some(r) = &mut self.state.rule {
                r.reset();
            }
        } else if self.ensemble.is_some() && self.config.refit_after > 0 {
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

    /// One transition at run step `run_step`; `buffer` is the agent's replay buffer with it
    /// (tracking models learn from it).
    pub fn transition(
        &mut self,
        obs: &[f64],
        action: &[f64],
        reward: f64,
        next_obs: &[f64],
        run_step: u64,
        buffer: &ReplayBuffer,
    ) -> Signal {
        if let Some(refit) = &mut self.state.refit {
            refit.push(obs, action, reward, next_obs);
            if refit.len() as u64 >= self.config.refit_after {
                let data = self.state.refit.take().expect("collecting for a refit");
                self.fit(&data);
                if let Some(r) = &mut self.state.rule {
                    r.reset();
                }
            }
            return Signal::Continue;
        }
        let Some(e) = &mut self.ensemble else { return Signal::Continue };
        let s = e.surprise(obs, action, reward, next_obs);
        let mut score = match (&mut self.fresh, self.config.fresh_models()) {
            // The log-likelihood ratio of the fresh models to the current ones.
            (Some(f), true) => Some(s.total - f.surprise(obs, action, reward, next_obs).total),
            (None, true) => None,
            (_, false) => Some(e.standardise(s.raw)),
        };
        if self.config.track.is_some() {
            self.state.round_scores.0.push(s.raw);
            self.state.round_scores.1.push(s.disagreement);
        }
        // Where the members disagree more than on their reference data, the state is new to
        // them: its evidence is discounted in proportion.
        let reference = e.state().disagreement;
        if self.config.gate && reference > 0.0 && s.disagreement > reference {
            score = score.map(|x| x * reference / s.disagreement);
        }
        if let Some(c) = self.config.clip {
            score = score.map(|x| x.clamp(-c, c));
        }
        let signal = match (score, self.config.score) {
            (None, _) => Signal::Continue,
            (Some(x), ScoreSource::Transitions) => self.judge(x, run_step),
            (Some(x), _) => {
                self.state.episode.0 += x;
                self.state.episode.1 += 1;
                Signal::Continue
            }
        };
        if signal == Signal::Continue {
            self.end_round_if_due(buffer);
        }
        signal
    }

    /// Ends a round of tracking when its window is full: the current models learn from the
    /// data so far unless a change is suspected, and `mbcd`'s fresh models are fitted anew to
    /// the window alone.
    fn end_round_if_due(&mut self, buffer: &ReplayBuffer) {
        let Some(track) = self.config.track else { return };
        self.state.round.0 += 1;
        if self.state.round.0 < track.window {
            return;
        }
        let (Some(e), Some(m)) = (&mut self.ensemble, &self.model) else { return };
        let seed = self.seed ^ (self.state.round.1 << 20) ^ 0x7ac0;
        let window = BufferRows::latest(buffer, track.window as usize);
        let suspected = match (&self.state.rule, &self.config.rule) {
            (Some(r), Some(c)) => r.statistic() > suspicion(c),
            _ => false,
        };
        let (raws, spread) = &mut self.state.round_scores;
        // The fresh models start from the current ones as they were before this round, so
        // both see the window as often (half of twice the iterations for the current ones):
        // what differs is only that the current ones also keep the older data.
        let before = self.config.fresh_models().then(|| e.clone());
        if !suspected {
            e.train(&window, Some(&BufferRows::all(buffer)), track.iterations, m.batch, m.lr, seed);
            // The fresh models' ratio needs no calibration; the gate's reference does.
            let raws: &[f64] = if self.config.fresh_models() { &[] } else { raws };
            e.recalibrate(raws, spread);
        }
        // Cleared, not taken: the next round reuses their allocation.
        raws.clear();
        spread.clear();
        if let Some(mut f) = before {
            f.train(&window, None, track.fresh_iterations, m.batch, m.lr, seed ^ 1);
            self.state.fresh = Some(f.state().clone());
            self.fresh = Some(f);
        }
        self.state.ensemble = Some(e.state().clone());
        self.state.round = (0, self.state.round.1 + 1);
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

#[cfg(test)]
mod tests {
    use tb_agents::dynamics::Normaliser;
    use tb_agents::rng::{seeded, standard_normal};
    use tb_results::plan::Track;

    use super::*;

    /// One member predicting the constant means `mu` and raw log-variance 0 for every input.
    fn constant(mu: [f32; 3]) -> Ensemble {
        let mut params = vec![0f32; 3 * 6];
        params.extend(mu);
        params.extend([0.0; 3]);
        let unit = Normaliser { mean: vec![0.0; 3], std: vec![1.0; 3] };
        Ensemble::from_state(EnsembleState {
            sizes: vec![3, 6],
            params: vec![params],
            inputs: unit.clone(),
            targets: unit,
            calibration: (0.0, 1.0),
            outputs: Outputs::Mean,
            disagreement: 0.0,
        })
    }

    fn mbcd(h: f64, clip: Option<f64>, track: Track, refractory: u64) -> Watch {
        Watch {
            detector: "mbcd".into(),
            score: ScoreSource::Transitions,
            rule: Some(RuleConfig::Cusum { k: 1.0, h }),
            model: Some(
                serde_json::to_value(DynamicsConfig {
                    members: 2,
                    hidden: vec![16],
                    iterations: 300,
                    batch: 32,
                    lr: 1e-3,
                })
                .unwrap(),
            ),
            clip,
            warmup_episodes: 0,
            refit_after: 0,
            track: Some(track),
            refractory,
            gate: false,
            outputs: None,
            on_alarm: None,
            frozen: false,
            change_here: false,
            run_step: 0,
        }
    }

    #[test]
    fn mbcd_sums_the_log_likelihood_ratio_by_hand() {
        // Current models predict 0, fresh ones exactly the target (1, 0, 2); both have raw
        // log-variance 0, bounded to lv = -0.474004 (dynamics' nll_by_hand). Per output the NLL
        // is 0.5 (e^2 e^-lv + lv), so the ratio is 0.5 (1 + 0 + 4) e^0.474004 = 4.01623.
        let llr = 2.5 * 0.474004f64.exp();
        let track = Track { window: 1000, iterations: 1, fresh_iterations: 1 };
        let buffer = ReplayBuffer::new(2, 1, None);
        let run = |clip: Option<f64>| {
            let mut w = Watcher::resume(
                mbcd(5.0, clip, track, 0),
                WatchState {
                    rule: Some(RuleConfig::Cusum { k: 1.0, h: 5.0 }.build()),
                    ensemble: None,
                    refit: None,
                    fits: 1,
                    episode: (0.0, 0),
                    reference: Vec::new(),
                    frozen: false,
                    record: NodeDetection::default(),
                    fresh: None,
                    round: (0, 0),
                    round_scores: (Vec::new(), Vec::new()),
                    quiet_until: 0,
                },
                0,
                false,
            )
            .unwrap();
            w.ensemble = Some(constant([0.0; 3]));
            w.fresh = Some(constant([1.0, 0.0, 2.0]));
            for step in 0..4 {
                w.transition(&[0.0, 0.0], &[0.3], 2.0, &[1.0, 0.0], step, &buffer);
            }
            w.state.record
        };
        // Unclipped: g = 3.01623, then 6.03246 > 5: an alarm at the second step. The fresh
        // models then become the current ones, and nothing is judged until a round has
        // fitted new fresh ones.
        let r = run(None);
        assert_eq!(r.scores.len(), 2);
        assert!(r.scores.iter().all(|s| (s - llr).abs() < 1e-5), "{:?}", r.scores);
        assert!((r.statistics[0] - (llr - 1.0)).abs() < 1e-5);
        assert_eq!(r.statistics[1], 0.0);
        assert_eq!(r.alarms, vec![1]);
        // Clipped at 3: g = 2, 4, 6 > 5: an alarm at the third step.
        let r = run(Some(3.0));
        assert_eq!(r.scores, vec![3.0; 3]);
        assert_eq!(r.statistics, vec![2.0, 4.0, 0.0]);
        assert_eq!(r.alarms, vec![2]);
    }

    /// `s' = s + gain (A s + b a) + noise`, `r = s_0`: `n` transitions into `buffer`.
    fn linear(buffer: &mut ReplayBuffer, n: usize, gain: f64, seed: u64) -> Vec<[f64; 6]> {
        let mut rng = seeded(seed);
        (0..n)
            .map(|_| {
                let s = [standard_normal(&mut rng), standard_normal(&mut rng)];
                let a = standard_normal(&mut rng);
                let next = [
                    s[0] + gain * (0.5 * s[1] + 0.3 * a) + 0.05 * standard_normal(&mut rng),
                    s[1] + gain * (-0.4 * s[0] + 0.8 * a) + 0.05 * standard_normal(&mut rng),
                ];
                buffer.add(&s, &[a], s[0], &next, false);
                [s[0], s[1], a, s[0], next[0], next[1]]
            })
            .collect()
    }

    /// Each transition enters the buffer before the watcher sees it, as in the training loop.
    fn feed(w: &mut Watcher, buffer: &mut ReplayBuffer, rows: &[[f64; 6]], from: u64) {
        for (i, r) in rows.iter().enumerate() {
            buffer.add(&r[..2], &r[2..3], r[3], &r[4..], false);
            w.transition(&r[..2], &r[2..3], r[3], &r[4..], from + i as u64, buffer);
        }
    }

    #[test]
    fn mbcd_learns_in_rounds_finds_a_change_and_resumes_from_its_state() {
        let track = Track { window: 100, iterations: 20, fresh_iterations: 60 };
        let mut buffer = ReplayBuffer::new(2, 1, None);
        linear(&mut buffer, 1000, 1.0, 1);
        let mut w = Watcher::start(mbcd(20.0, Some(3.0), track, 150), &buffer, 5).unwrap();
        let mut scratch = ReplayBuffer::new(2, 1, None);
        let same = linear(&mut scratch, 400, 1.0, 2);
        let changed = linear(&mut scratch, 400, 2.0, 3);
        feed(&mut w, &mut buffer, &same[..250], 0);
        // Saved mid-round and resumed, it goes on exactly as the uninterrupted watcher.
        let saved: WatchState =
            serde_json::from_str(&serde_json::to_string(&w.state).unwrap()).unwrap();
        let mut back = Watcher::resume(w.config.clone(), saved, 5, false).unwrap();
        let mut buffer2 = buffer.clone();
        feed(&mut w, &mut buffer, &same[250..], 250);
        feed(&mut w, &mut buffer, &changed, 400);
        feed(&mut back, &mut buffer2, &same[250..], 250);
        feed(&mut back, &mut buffer2, &changed, 400);
        assert_eq!(back.state, w.state);
        let r = &w.state.record;
        // Nothing is judged before the first round has fitted fresh models.
        assert_eq!(r.steps.first(), Some(&100));
        assert!(w.state.round.1 >= 4, "rounds ended: {:?}", w.state.round);
        assert!(
            r.alarms.iter().all(|&a| a >= 400),
            "false alarm before the change: {:?}",
            r.alarms
        );
        let first = r.alarms.first().copied();
        assert!(first.is_some_and(|a| a < 600), "the change at 400 found late or never: {r:?}");
        assert!(r.alarms.windows(2).all(|p| p[1] - p[0] > 150), "refractory: {:?}", r.alarms);
    }
}
