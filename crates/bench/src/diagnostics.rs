//! The training diagnostics between two `train.csv` rows: a few adds per training iteration
//! and per episode, no allocation; a row is their means.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};
use tb_agents::TrainStats;
use tb_results::train_log::TrainRow;

/// Sums since the last row. Serialised in checkpoints (so a resumed phase writes the same
/// rows), non-finite values included ([`tb_results::num`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Window {
    episodes: u64,
    #[serde(with = "tb_results::num::float")]
    return_sum: f64,
    iterations: u64,
    #[serde(with = "tb_results::num::float")]
    critic_loss_sum: f64,
    #[serde(with = "tb_results::num::float")]
    q_mean_sum: f64,
    #[serde(with = "tb_results::num::option", default)]
    q_max: Option<f64>,
    #[serde(with = "tb_results::num::float")]
    target_abs_sum: f64,
    #[serde(with = "tb_results::num::float")]
    critic_grad_sum: f64,
    actor_updates: u64,
    #[serde(with = "tb_results::num::float")]
    actor_loss_sum: f64,
    #[serde(with = "tb_results::num::float")]
    actor_grad_sum: f64,
    /// Actor updates that measured their actions (absent in checkpoints from before).
    #[serde(default)]
    action_updates: u64,
    #[serde(with = "tb_results::num::float", default)]
    saturated_sum: f64,
    #[serde(with = "tb_results::num::float", default)]
    action_abs_sum: f64,
    #[serde(with = "tb_results::num::float", default)]
    dq_da_sum: f64,
    /// When and at which phase step the window opened (not saved: speed after a resume
    /// counts from the resume).
    #[serde(skip)]
    opened: Option<(Instant, u64)>,
}

impl Window {
    /// Adds one training iteration.
    pub fn add_iteration(&mut self, s: &TrainStats) {
        self.iterations += 1;
        self.critic_loss_sum += s.critic_loss;
        self.q_mean_sum += s.q_mean;
        // NaN wins, so that a diverging batch shows.
        self.q_max = Some(match self.q_max {
            Some(m) if m.is_nan() || s.q_max.is_nan() => f64::NAN,
            Some(m) => m.max(s.q_max),
            None => s.q_max,
        });
        self.target_abs_sum += s.target_abs_mean;
        self.critic_grad_sum += s.critic_grad_norm;
        if let (Some(l), Some(g)) = (s.actor_loss, s.actor_grad_norm) {
            self.actor_updates += 1;
            self.actor_loss_sum += l;
            self.actor_grad_sum += g;
        }
        if let Some(a) = s.action {
            self.action_updates += 1;
            self.saturated_sum += a.saturated;
            self.action_abs_sum += a.action_abs;
            self.dq_da_sum += a.dq_da_norm;
        }
    }

    /// Adds one finished training episode.
    pub fn add_episode(&mut self, ret: f64) {
        self.episodes += 1;
        self.return_sum += ret;
    }

    /// Starts timing at `phase_step` unless already timing.
    pub fn start_clock(&mut self, phase_step: u64) {
        self.opened.get_or_insert((Instant::now(), phase_step));
    }

    /// The row at `phase_step` of what was added since the last row; starts a new window.
    pub fn row(&mut self, phase_step: u64) -> TrainRow {
        let mean = |sum: f64, n: u64| (n > 0).then(|| sum / n as f64);
        let it = self.iterations;
        let steps_per_s = self.opened.map_or(0.0, |(t, s)| {
            phase_step.saturating_sub(s) as f64 / t.elapsed().as_secs_f64().max(1e-9)
        });
        let row = TrainRow {
            phase_step,
            wall_time: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            episodes: self.episodes,
            episode_return: mean(self.return_sum, self.episodes),
            iterations: it,
            critic_loss: mean(self.critic_loss_sum, it),
            actor_loss: mean(self.actor_loss_sum, self.actor_updates),
            q_mean: mean(self.q_mean_sum, it),
            q_max: self.q_max,
            target_abs: mean(self.target_abs_sum, it),
            critic_grad_norm: mean(self.critic_grad_sum, it),
            actor_grad_norm: mean(self.actor_grad_sum, self.actor_updates),
            steps_per_s,
            action_saturated: mean(self.saturated_sum, self.action_updates),
            action_abs: mean(self.action_abs_sum, self.action_updates),
            dq_da_norm: mean(self.dq_da_sum, self.action_updates),
        };
        *self = Window { opened: Some((Instant::now(), phase_step)), ..Window::default() };
        row
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(q: f64, actor: bool) -> TrainStats {
        TrainStats {
            iteration: 1,
            critic_loss: 2.0 * q,
            actor_loss: actor.then_some(-q),
            q_mean: q,
            q_max: 10.0 * q,
            target_abs_mean: q,
            critic_grad_norm: 1.0,
            actor_grad_norm: actor.then_some(3.0),
            action: actor.then_some(tb_agents::saturation::ActionStats {
                saturated: 0.25,
                action_abs: 0.5,
                dq_da_norm: 2.0 * q,
            }),
        }
    }

    #[test]
    fn a_row_holds_the_means_since_the_last_and_resets() {
        let mut w = Window::default();
        w.add_iteration(&stats(1.0, false));
        w.add_iteration(&stats(3.0, true));
        w.add_episode(10.0);
        w.add_episode(20.0);
        let r = w.row(1000);
        // critic loss (2 + 6) / 2 = 4; actor loss only from the one actor update: -3.
        assert_eq!((r.iterations, r.critic_loss, r.actor_loss), (2, Some(4.0), Some(-3.0)));
        assert_eq!((r.q_mean, r.q_max, r.actor_grad_norm), (Some(2.0), Some(30.0), Some(3.0)));
        assert_eq!((r.episodes, r.episode_return), (2, Some(15.0)));
        assert_eq!(
            (r.action_saturated, r.action_abs, r.dq_da_norm),
            (Some(0.25), Some(0.5), Some(6.0))
        );
        let empty = w.row(2000);
        assert_eq!(empty.action_saturated, None);
        assert_eq!((empty.iterations, empty.critic_loss, empty.q_max), (0, None, None));
    }

    #[test]
    fn non_finite_sums_survive_a_checkpoint() {
        let mut w = Window::default();
        w.add_iteration(&stats(f64::INFINITY, true));
        let json = serde_json::to_string(&w).unwrap();
        let back: Window = serde_json::from_str(&json).unwrap();
        assert_eq!(
            (back.critic_loss_sum, back.q_max, back.iterations),
            (f64::INFINITY, Some(f64::INFINITY), 1)
        );
        let row = back.clone().row(10);
        let json = serde_json::to_string(&row).unwrap();
        let back: TrainRow = serde_json::from_str(&json).unwrap();
        assert_eq!(back.critic_loss, Some(f64::INFINITY), "{json}");
    }
}
