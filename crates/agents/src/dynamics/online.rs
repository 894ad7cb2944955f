//! An ensemble that keeps learning while it watches: more Adam iterations on new rows, a
//! calibration refreshed from the scores of data it had not yet trained on, and the
//! measurements the detectors read besides the standardised score (the whole transition's
//! NLL for a likelihood ratio, the members' disagreement for epistemic gating, the score of
//! one output or of the worst one).

use serde::{Deserialize, Serialize};

use super::{bounded_logvar, gaussian_nll, Ensemble, Rows};
use crate::nn::Adam;
use crate::rng::{below, seeded};

/// Which outputs a transition's raw score reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outputs {
    /// The mean NLL over all outputs (the state deltas and the reward).
    #[default]
    Mean,
    /// The largest NLL of one output: a change that moves a few outputs (a foot's contacts)
    /// is not averaged away by the others.
    Max,
    /// The reward output's NLL alone.
    Reward,
}

impl Outputs {
    /// Every choice, as the spec spells it.
    pub const NAMES: &'static str = "mean, max, reward";

    /// The choice named `s`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "mean" => Some(Self::Mean),
            "max" => Some(Self::Max),
            "reward" => Some(Self::Reward),
            _ => None,
        }
    }
}

/// What the ensemble makes of one transition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surprise {
    /// The raw score the ensemble's [`Outputs`] read (members' mean NLL, normalised units).
    pub raw: f64,
    /// The members' mean NLL of the whole transition, summed over outputs: minus its
    /// log-likelihood (without the constant), the term of a likelihood ratio.
    pub total: f64,
    /// The variance of the members' predicted means, averaged over outputs: epistemic
    /// uncertainty, large where the members have seen little data.
    pub disagreement: f64,
}

impl Ensemble {
    /// The raw score, the whole NLL and the disagreement of one transition. With
    /// [`Outputs::Mean`] `raw` is exactly what [`Ensemble::score`] standardises.
    pub fn surprise(&mut self, obs: &[f64], action: &[f64], reward: f64, next: &[f64]) -> Surprise {
        self.on_normalised(obs, action, reward, next, Self::surprise_normalised)
    }

    fn surprise_normalised(&mut self, x: &[f32], y: &[f32]) -> Surprise {
        let d = y.len();
        let m = self.members.len() as f64;
        self.per_output.clear();
        self.per_output.resize(d, 0.0);
        self.means.clear();
        self.means.resize(2 * d, 0.0);
        let mut mean_nll = 0.0;
        for member in &mut self.members {
            let out = member.forward(x, 1);
            mean_nll += gaussian_nll(out, y, d, None);
            for j in 0..d {
                let (lv, _) = bounded_logvar(out[d + j]);
                let e = y[j] - out[j];
                self.per_output[j] += 0.5 * (e * e * (-lv).exp() + lv) as f64 / m;
                self.means[j] += out[j] as f64;
                self.means[d + j] += (out[j] as f64).powi(2);
            }
        }
        let mean_nll = mean_nll / m;
        let disagreement = (0..d)
            .map(|j| (self.means[d + j] / m - (self.means[j] / m).powi(2)).max(0.0))
            .sum::<f64>()
            / d as f64;
        let raw = match self.state.outputs {
            Outputs::Mean => mean_nll,
            Outputs::Max => self.per_output.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Outputs::Reward => self.per_output[d - 1],
        };
        Surprise { raw, total: mean_nll * d as f64, disagreement }
    }

    /// `raw` standardised by the calibration: about 0 (spread 1) on data like the reference.
    pub fn standardise(&self, raw: f64) -> f64 {
        let (m, s) = self.state.calibration;
        (raw - m) / s
    }

    /// Reads `outputs` from now on, calibrated on `held` (rows the members did not train on).
    pub fn set_outputs(&mut self, outputs: Outputs, held: &dyn Rows) {
        self.state.outputs = outputs;
        let (di, d) = (self.state.inputs.mean.len(), self.state.targets.mean.len());
        let (mut rx, mut ry) = (vec![0f32; di], vec![0f32; d]);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let (mut raws, mut spread) = (Vec::new(), Vec::new());
        for i in 0..held.len() {
            held.row(i, &mut rx, &mut ry);
            self.state.inputs.apply(&rx, &mut x);
            self.state.targets.apply(&ry, &mut y);
            let s = self.surprise_normalised(&x, &y);
            raws.push(s.raw);
            spread.push(s.disagreement);
        }
        self.recalibrate(&raws, &spread);
    }

    /// Sets the calibration from raw scores (and the disagreement reference from
    /// disagreements) of transitions the members had not trained on when they were scored.
    /// Fewer than 2 scores leave it as it is.
    pub fn recalibrate(&mut self, raws: &[f64], disagreements: &[f64]) {
        if raws.len() >= 2 {
            let n = raws.len() as f64;
            let m = raws.iter().sum::<f64>() / n;
            let s = (raws.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
            self.state.calibration = (m, if s > 1e-9 { s } else { 1.0 });
        }
        if !disagreements.is_empty() {
            self.state.disagreement =
                disagreements.iter().sum::<f64>() / disagreements.len() as f64;
        }
    }

    /// Trains every member `iterations` more Adam mini-batches of `batch` rows (a fresh
    /// optimizer, the normalisation kept): each row from `rows`, or, with `mix`, every other
    /// row from `mix`. Deterministic for a given `seed`. Does nothing when `rows` is empty.
    pub fn train(
        &mut self,
        rows: &dyn Rows,
        mix: Option<&dyn Rows>,
        iterations: usize,
        batch: usize,
        lr: f64,
        seed: u64,
    ) {
        let mix = mix.filter(|m| !m.is_empty());
        if rows.is_empty() || iterations == 0 || batch == 0 {
            return;
        }
        let (di, d) = (self.state.inputs.mean.len(), self.state.targets.mean.len());
        let mut rng = seeded(seed ^ 0x0a11_7e5e_1ea2);
        let (mut rx, mut ry) = (vec![0f32; di], vec![0f32; d]);
        let (mut bx, mut by) = (vec![0f32; batch * di], vec![0f32; batch * d]);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let mut grad = vec![0f32; batch * 2 * d];
        for (k, member) in self.members.iter_mut().enumerate() {
            member.reserve_batch(batch);
            let mut adam = Adam::new(lr, member.tensor_ranges());
            for _ in 0..iterations {
                for r in 0..batch {
                    let source = match mix {
                        Some(m) if r % 2 == 1 => m,
                        _ => rows,
                    };
                    source.row(below(&mut rng, source.len()), &mut rx, &mut ry);
                    self.state.inputs.apply(&rx, &mut x);
                    self.state.targets.apply(&ry, &mut y);
                    bx[r * di..(r + 1) * di].copy_from_slice(&x);
                    by[r * d..(r + 1) * d].copy_from_slice(&y);
                }
                let out = member.forward(&bx, batch);
                gaussian_nll(out, &by, d, Some(&mut grad));
                member.output_grad_mut().copy_from_slice(&grad);
                member.backward_step(&mut adam);
            }
            self.state.params[k].copy_from_slice(member.params());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::linear_data;
    use super::super::{DynamicsConfig, Transitions};
    use super::*;

    fn config() -> DynamicsConfig {
        DynamicsConfig { members: 3, hidden: vec![32, 32], iterations: 600, batch: 64, lr: 1e-3 }
    }

    fn mean_total(e: &mut Ensemble, t: &Transitions) -> f64 {
        let (mut x, mut y) = (vec![0f32; 3], vec![0f32; 3]);
        (0..t.len())
            .map(|i| {
                t.row(i, &mut x, &mut y);
                let s = [x[0] as f64, x[1] as f64];
                let next = [s[0] + y[0] as f64, s[1] + y[1] as f64];
                e.surprise(&s, &[x[2] as f64], y[2] as f64, &next).total
            })
            .sum::<f64>()
            / t.len() as f64
    }

    #[test]
    fn the_mean_surprise_is_the_score_and_the_total_is_its_sum_over_outputs() {
        let mut e = Ensemble::fit(&linear_data(500, 1.0, 1), &config(), 3);
        let (s, a, next) = ([0.3, -0.2], [0.5], [0.4, 0.1]);
        let score = e.score(&s, &a, 0.3, &next);
        let got = e.surprise(&s, &a, 0.3, &next);
        assert_eq!(e.standardise(got.raw), score);
        assert!((got.total - 3.0 * got.raw).abs() < 1e-9 * got.total.abs().max(1.0));
        assert!(got.disagreement > 0.0, "three members never agree exactly");
    }

    #[test]
    fn training_on_changed_data_makes_it_likelier_and_recalibrates() {
        let mut e = Ensemble::fit(&linear_data(2000, 1.0, 1), &config(), 3);
        let changed = linear_data(1000, 1.5, 2);
        let unseen = linear_data(300, 1.5, 3);
        let before = mean_total(&mut e, &unseen);
        let mut fresh = e.clone();
        fresh.train(&changed, None, 300, 64, 1e-3, 9);
        let after = mean_total(&mut fresh, &unseen);
        // The log-likelihood ratio of the changed data favours the model that learnt it.
        assert!(before - after > 1.0, "NLL {before} before, {after} after");
        // Training is deterministic for a seed, and keeps the saved state in step.
        let mut again = e.clone();
        again.train(&changed, None, 300, 64, 1e-3, 9);
        assert_eq!(again.state(), fresh.state());
        assert_eq!(Ensemble::from_state(fresh.state().clone()).state(), fresh.state());
        // Mixed rows: half from each source still learns the changed half.
        let mut mixed = e.clone();
        mixed.train(&changed, Some(&linear_data(1000, 1.0, 4)), 300, 64, 1e-3, 9);
        assert!(mean_total(&mut mixed, &unseen) < before);
        // Recalibration by hand: raws 1, 3 have mean 2 and spread 1.
        e.recalibrate(&[1.0, 3.0], &[0.5, 1.5]);
        assert_eq!(e.state().calibration, (2.0, 1.0));
        assert_eq!(e.state().disagreement, 1.0);
        assert_eq!(e.standardise(4.0), 2.0);
    }

    #[test]
    fn outputs_pick_the_worst_or_the_reward() {
        let mut e = Ensemble::fit(&linear_data(500, 1.0, 1), &config(), 3);
        let held = linear_data(100, 1.0, 5);
        let (s, a, next) = ([0.3, -0.2], [0.5], [2.4, 0.1]);
        let mean = e.surprise(&s, &a, 0.3, &next).raw;
        let per_output = e.per_output.clone();
        e.set_outputs(Outputs::Max, &held);
        let max = e.surprise(&s, &a, 0.3, &next).raw;
        e.set_outputs(Outputs::Reward, &held);
        let reward = e.surprise(&s, &a, 0.3, &next).raw;
        assert!((mean - per_output.iter().sum::<f64>() / 3.0).abs() < 1e-6);
        assert_eq!(max, per_output.iter().copied().fold(f64::MIN, f64::max));
        assert_eq!(reward, per_output[2]);
        assert!(max > mean, "the first output is off by 2: the worst exceeds the mean");
        assert_eq!(Outputs::parse("max"), Some(Outputs::Max));
        assert_eq!(Outputs::parse("sum"), None);
    }
}
