//! The settings a plan stores besides the agents' configs: the training loop's ([`LoopConfig`])
//! and the report's ([`MetricsConfig`], the spec's `[report]` table).

use serde::{Deserialize, Serialize};
pub use tb_util::settings::Settings;

/// When the agent trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum UpdateSchedule {
    /// One training iteration per env step once `start_steps` have passed (today's sfujim/TD3).
    #[default]
    PerStep,
    /// At each episode end, one iteration per step of that episode, random phase included
    /// (the TD3 paper's code).
    EpisodeEnd,
}

tb_util::settings! {
    /// Options of the training loop (the agent's hyperparameters live in its own config).
    #[serde(deny_unknown_fields)]
    pub struct LoopConfig {
        /// Evaluate every this many env steps of a phase (and at step 0 and at the phase end).
        pub eval_every: u64 = 5000,
        /// Episodes per evaluation, without exploration noise.
        pub eval_episodes: usize = 10,
        /// When the agent trains: `per_step` (sfujim/TD3 today) or `episode_end` (the TD3 paper's code).
        pub updates: UpdateSchedule = UpdateSchedule::PerStep,
        /// Checkpoint every this many env steps (and at every phase end).
        pub checkpoint_every: u64 = 10_000,
        /// The evaluation env is reset with seed `seed + eval_seed_offset` at every evaluation.
        pub eval_seed_offset: u64 = 100,
        /// A `train.csv` row (losses, Q values, gradient norms, episode returns) every this many env steps.
        ///
        /// Diagnostics only: changing it never changes the training.
        pub log_every: u64 = 1000,
        /// Also write TensorBoard event files (`runs/<run>/tensorboard/`); diagnostics only.
        pub tensorboard: bool = true,
    }
}

/// Fields of [`LoopConfig`] that only change what is recorded, never what is trained.
const DIAGNOSTICS: [&str; 2] = ["log_every", "tensorboard"];

impl LoopConfig {
    /// Every out-of-range value (an interval of 0 steps, no evaluation episode).
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        for (name, v) in [
            ("eval_every", self.eval_every),
            ("checkpoint_every", self.checkpoint_every),
            ("log_every", self.log_every),
            ("eval_episodes", self.eval_episodes as u64),
        ] {
            if v == 0 {
                p.push(format!("{name} must be >= 1"));
            }
        }
        if self.eval_episodes > MAX_EVAL_EPISODES {
            p.push(format!(
                "eval_episodes = {} is over the limit of {MAX_EVAL_EPISODES}",
                self.eval_episodes
            ));
        }
        p
    }

    /// The settings that determine the training, as JSON (what a node's id hashes): changing a
    /// diagnostics setting keeps finished phases.
    pub fn training_key(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("serialises");
        if let Some(o) = v.as_object_mut() {
            for k in DIAGNOSTICS {
                o.remove(k);
            }
        }
        v
    }
}

tb_util::settings! {
    /// Options of the metrics (spec table `[report]`).
    #[serde(deny_unknown_fields)]
    pub struct MetricsConfig {
        /// Asymptotic performance (and a dynamics change's threshold) is the mean of the last k evaluations.
        pub asymptote_k: usize = 3,
        /// Time to threshold reads a trailing moving average over this many evaluations.
        pub smoothing: usize = 1,
        /// Multi-task threshold as an absolute return (none: `threshold_fraction`).
        pub threshold: Option<f64> = None,
        /// Multi-task threshold as a fraction of the baseline's asymptotic performance, when `threshold` is not set.
        pub threshold_fraction: f64 = 0.9,
        /// Repetitions of the stratified bootstrap (IQM intervals, probability of improvement).
        pub bootstrap_reps: usize = 2000,
        /// Seed of that bootstrap.
        pub bootstrap_seed: u64 = 0,
        /// A phase is stuck when over its last this many evaluations the actor's gradient is exactly 0, or the evaluations are identical (docs/metrics.md).
        pub stuck_evals: usize = 3,
        /// Clips of the policies in the report, drawn from the checkpoints ("Watching what was trained" below).
        ///
        /// Off: plan.json then reads as before.
        #[serde(skip_serializing_if = "is_false")]
        pub videos: bool = false,
        /// Each clip's length in seconds at most (0 to 600).
        #[serde(skip_serializing_if = "is_default_video_seconds")]
        pub video_seconds: f64 = VIDEO_SECONDS,
        /// Width and height of one panel of a clip, pixels (16 to 480).
        #[serde(skip_serializing_if = "is_default_video_size")]
        pub video_size: u32 = VIDEO_SIZE,
        /// A Weights & Biases project: `report` and `run` log every done run there, through Python (docs/python.md, "W&B"); `--wandb PROJECT` does the same for one command.
        #[serde(skip_serializing_if = "Option::is_none")]
        pub wandb: Option<String> = None,
    }
}

/// Default of [`MetricsConfig::video_seconds`].
pub const VIDEO_SECONDS: f64 = 10.0;
/// Default of [`MetricsConfig::video_size`].
pub const VIDEO_SIZE: u32 = 200;

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_default_video_seconds(s: &f64) -> bool {
    *s == VIDEO_SECONDS
}

fn is_default_video_size(s: &u32) -> bool {
    *s == VIDEO_SIZE
}

impl MetricsConfig {
    /// Every out-of-range value.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        for (name, v) in [
            ("asymptote_k", self.asymptote_k),
            ("smoothing", self.smoothing),
            ("bootstrap_reps", self.bootstrap_reps),
        ] {
            if v == 0 {
                p.push(format!("{name} must be >= 1"));
            }
        }
        if !(self.threshold_fraction >= 0.0 && self.threshold_fraction.is_finite()) {
            p.push(format!(
                "threshold_fraction must be a number >= 0 (a fraction of the baseline's asymptote), got {}",
                self.threshold_fraction
            ));
        }
        if self.threshold.is_some_and(|t| !t.is_finite()) {
            p.push("threshold must be a finite return".into());
        }
        if self.stuck_evals < 2 {
            p.push(format!(
                "stuck_evals must be >= 2 (identical evaluations in a row), got {}",
                self.stuck_evals
            ));
        }
        if !(self.video_seconds > 0.0 && self.video_seconds <= 600.0) {
            p.push(format!("video_seconds must be in (0, 600], got {}", self.video_seconds));
        }
        if self.wandb.as_deref().is_some_and(|p| p.trim().is_empty() || p.contains('/')) {
            p.push("wandb must be a W&B project name (no `/`; the entity comes from your W&B settings)".into());
        }
        if !(16..=480).contains(&self.video_size) {
            p.push(format!("video_size must be 16 to 480 pixels, got {}", self.video_size));
        }
        p
    }
}

/// The most episodes one evaluation may have.
pub const MAX_EVAL_EPISODES: usize = 10_000;

/// What a spec that sets the `[report]` key `stuck_tolerance` (the rule before `stuck_evals`)
/// is told.
pub const STUCK_TOLERANCE_GONE: &str = "stuck_tolerance is no longer used: a phase is stuck when its last `stuck_evals` evaluations are identical or its actor's gradient is exactly 0 over them (docs/metrics.md); set stuck_evals instead";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_settings_leave_the_training_key_alone() {
        let a = LoopConfig::default();
        let b = LoopConfig { log_every: 7, tensorboard: false, ..a.clone() };
        assert_eq!(a.training_key(), b.training_key());
        let c = LoopConfig { eval_every: 7, ..a.clone() };
        assert_ne!(a.training_key(), c.training_key());
    }
}
