//! An ensemble of probabilistic dynamics models (Gaussian MLPs, as in PETS, Chua et al. 2018,
//! and MBCD, Alegre et al. 2021), for scoring how surprising a transition is.
//!
//! Each member maps a normalised `(s, a)` to the mean and log-variance of the normalised
//! `(s' - s, r)`, trained by Adam on the Gaussian negative log-likelihood. The log-variance is
//! kept within `[MIN_LOGVAR, MAX_LOGVAR]` by PETS' soft bounds, so that no member can claim
//! certainty it does not have. A transition's score is the members' mean NLL per output,
//! standardised by its mean and spread on held-out transitions (the most recent tenth of the
//! data the ensemble was fitted on): about 0 on data like the training data, large after a
//! change of dynamics.

use serde::{Deserialize, Serialize};

use crate::nn::{Activation, Adam, Mlp};
use crate::replay::ReplayBuffer;
use crate::rng::{below, seeded, Rng};

mod online;
mod rows;

pub use online::{Outputs, Surprise};
pub use rows::{BufferRows, Rows};

/// Soft upper bound of a member's log-variance (normalised units).
pub const MAX_LOGVAR: f32 = 0.5;
/// Soft lower bound of a member's log-variance.
pub const MIN_LOGVAR: f32 = -10.0;

tb_util::settings! {
    /// How the ensemble is built and fitted.
    pub struct DynamicsConfig {
        /// Number of members.
        pub members: usize = 5,
        /// Hidden layer widths of each member (ReLU).
        pub hidden: Vec<usize> = vec![200, 200],
        /// Adam iterations of each member.
        pub iterations: usize = 2000,
        /// Mini-batch size.
        pub batch: usize = 256,
        /// Adam learning rate.
        pub lr: f64 = 1e-3,
    }
}

impl DynamicsConfig {
    /// Problems with the settings, each naming its field.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in
            [("members", self.members), ("iterations", self.iterations), ("batch", self.batch)]
        {
            if v == 0 {
                out.push(format!("`{name}` must be at least 1"));
            }
        }
        if self.hidden.contains(&0) {
            out.push("`hidden` widths must be at least 1".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            out.push(format!("`lr` must be a positive number, not {}", self.lr));
        }
        out
    }
}

/// Transitions as rows: inputs `(s, a)` and targets `(s' - s, r)`, f32.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transitions {
    /// `[n x (obs + act)]`.
    pub inputs: Vec<f32>,
    /// `[n x (obs + 1)]`.
    pub targets: Vec<f32>,
    /// Input width.
    pub in_dim: usize,
    /// Target width.
    pub out_dim: usize,
}

impl Transitions {
    /// Empty, for `obs_dim` observations and `act_dim` actions.
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        Self {
            inputs: Vec::new(),
            targets: Vec::new(),
            in_dim: obs_dim + act_dim,
            out_dim: obs_dim + 1,
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.targets.len() / self.out_dim.max(1)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Appends one transition (an empty, default set takes its widths from it).
    pub fn push(&mut self, obs: &[f64], action: &[f64], reward: f64, next_obs: &[f64]) {
        (self.in_dim, self.out_dim) = (obs.len() + action.len(), obs.len() + 1);
        self.inputs.extend(obs.iter().chain(action).map(|&x| x as f32));
        self.targets.extend(next_obs.iter().zip(obs).map(|(n, o)| (n - o) as f32));
        self.targets.push(reward as f32);
    }

    /// The buffer's transitions, oldest first (a full ring starts at its write position).
    pub fn from_buffer(b: &ReplayBuffer) -> Self {
        let (o, a, n) = (b.obs_dim(), b.act_dim(), b.len());
        let mut t = Self::new(o, a);
        let start = if b.capacity() == Some(n) { b.write_position() } else { 0 };
        for k in 0..n {
            let i = (start + k) % n;
            t.inputs.extend_from_slice(&b.obs[i * o..(i + 1) * o]);
            t.inputs.extend_from_slice(&b.action[i * a..(i + 1) * a]);
            t.targets.extend(
                b.next_obs[i * o..(i + 1) * o]
                    .iter()
                    .zip(&b.obs[i * o..(i + 1) * o])
                    .map(|(n, o)| n - o),
            );
            t.targets.push(b.reward[i]);
        }
        t
    }
}

/// Per-column mean and standard deviation (1 where a column is constant).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// Column means.
    pub mean: Vec<f32>,
    /// Column standard deviations.
    pub std: Vec<f32>,
}

impl Normaliser {
    fn fit(rows: &[f32], width: usize) -> Self {
        let n = (rows.len() / width).max(1) as f64;
        let mut mean = vec![0f64; width];
        let mut sq = vec![0f64; width];
        for row in rows.chunks(width) {
            for (j, &x) in row.iter().enumerate() {
                mean[j] += x as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n);
        for row in rows.chunks(width) {
            for (j, &x) in row.iter().enumerate() {
                sq[j] += (x as f64 - mean[j]).powi(2);
            }
        }
        let std = sq
            .iter()
            .map(|s| (s / n).sqrt())
            .map(|s| if s < 1e-6 { 1.0 } else { s as f32 })
            .collect();
        Self { mean: mean.iter().map(|&m| m as f32).collect(), std }
    }

    fn apply(&self, rows: &[f32], out: &mut Vec<f32>) {
        out.clear();
        let w = self.mean.len();
        for row in rows.chunks(w) {
            out.extend(row.iter().zip(&self.mean).zip(&self.std).map(|((x, m), s)| (x - m) / s));
        }
    }
}

fn softplus(x: f32) -> f32 {
    if x > 20.0 {
        x
    } else {
        x.exp().ln_1p()
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// PETS' soft bounds on a raw log-variance, and its derivative.
fn bounded_logvar(raw: f32) -> (f32, f32) {
    let upper = MAX_LOGVAR - softplus(MAX_LOGVAR - raw);
    let lv = MIN_LOGVAR + softplus(upper - MIN_LOGVAR);
    (lv, sigmoid(MAX_LOGVAR - raw) * sigmoid(upper - MIN_LOGVAR))
}

/// Mean Gaussian NLL per output (without the `ln 2π / 2` constant) of `out` (`[n x 2d]`: means
/// then raw log-variances) for `targets` (`[n x d]`), averaged over rows; with `grad`,
/// dLoss/dOut (same layout as `out`) is written there.
pub fn gaussian_nll(out: &[f32], targets: &[f32], d: usize, grad: Option<&mut [f32]>) -> f64 {
    let n = targets.len() / d;
    let scale = 1.0 / (n * d) as f32;
    let mut sum = 0f64;
    let mut grad = grad;
    for r in 0..n {
        for j in 0..d {
            let mu = out[r * 2 * d + j];
            let (lv, dlv) = bounded_logvar(out[r * 2 * d + d + j]);
            let e = targets[r * d + j] - mu;
            let inv = (-lv).exp();
            sum += 0.5 * (e * e * inv + lv) as f64;
            if let Some(g) = grad.as_deref_mut() {
                g[r * 2 * d + j] = -e * inv * scale;
                g[r * 2 * d + d + j] = 0.5 * (1.0 - e * e * inv) * dlv * scale;
            }
        }
    }
    sum / (n * d) as f64
}

/// The fitted ensemble's state, for checkpoints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnsembleState {
    /// Layer sizes of each member.
    pub sizes: Vec<usize>,
    /// Each member's flat parameters.
    pub params: Vec<Vec<f32>>,
    /// Input normalisation.
    pub inputs: Normaliser,
    /// Target normalisation.
    pub targets: Normaliser,
    /// Mean and standard deviation of the raw score on the held-out transitions.
    pub calibration: (f64, f64),
    /// What the raw score reads (states from before it existed read the mean).
    #[serde(default)]
    pub outputs: Outputs,
    /// The members' mean disagreement on the held-out transitions (0: not measured), the
    /// reference of epistemic gating.
    #[serde(default)]
    pub disagreement: f64,
}

/// A fitted ensemble of Gaussian dynamics models.
#[derive(Clone, Debug)]
pub struct Ensemble {
    members: Vec<Mlp>,
    state: EnsembleState,
    /// One transition, raw then normalised: buffers kept between scores.
    row: Transitions,
    x: Vec<f32>,
    y: Vec<f32>,
    /// Per-output NLL and mean prediction of the last transition measured.
    per_output: Vec<f64>,
    means: Vec<f64>,
}

impl Ensemble {
    /// Fits an ensemble on `data` (oldest first): the first nine tenths train each member on
    /// its own bootstrap stream of mini-batches, the last tenth calibrates the score.
    /// Deterministic for a given `seed`. Needs at least 10 transitions.
    pub fn fit(data: &Transitions, config: &DynamicsConfig, seed: u64) -> Self {
        assert!(data.len() >= 10, "fitting a dynamics model needs at least 10 transitions");
        let (di, d) = (data.in_dim, data.out_dim);
        let n_train = data.len() - data.len() / 10;
        let inputs = Normaliser::fit(&data.inputs[..n_train * di], di);
        let targets = Normaliser::fit(&data.targets[..n_train * d], d);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        inputs.apply(&data.inputs, &mut xs);
        targets.apply(&data.targets, &mut ys);
        let mut sizes = vec![di];
        sizes.extend(&config.hidden);
        sizes.push(2 * d);
        let mut rng: Rng = seeded(seed ^ 0xd1a3_0de1_5eed);
        let mut members = Vec::with_capacity(config.members);
        let (mut bx, mut by) = (vec![0f32; config.batch * di], vec![0f32; config.batch * d]);
        let mut grad = vec![0f32; config.batch * 2 * d];
        for _ in 0..config.members {
            let mut net =
                Mlp::new(&sizes, Activation::Relu, Activation::Identity, config.batch, &mut rng);
            let mut adam = Adam::new(config.lr, net.tensor_ranges());
            for _ in 0..config.iterations {
                for r in 0..config.batch {
                    let i = below(&mut rng, n_train);
                    bx[r * di..(r + 1) * di].copy_from_slice(&xs[i * di..(i + 1) * di]);
                    by[r * d..(r + 1) * d].copy_from_slice(&ys[i * d..(i + 1) * d]);
                }
                let out = net.forward(&bx, config.batch);
                gaussian_nll(out, &by, d, Some(&mut grad));
                net.output_grad_mut().copy_from_slice(&grad);
                net.backward_step(&mut adam);
            }
            members.push(net);
        }
        let state = EnsembleState {
            sizes,
            params: members.iter().map(|m| m.params().to_vec()).collect(),
            inputs,
            targets,
            calibration: (0.0, 1.0),
            outputs: Outputs::Mean,
            disagreement: 0.0,
        };
        let mut e = Self::assemble(members, state);
        let held: Vec<f64> = (n_train..data.len())
            .map(|i| e.raw_nll(&xs[i * di..(i + 1) * di], &ys[i * d..(i + 1) * d]))
            .collect();
        let m = held.iter().sum::<f64>() / held.len() as f64;
        let s = (held.iter().map(|x| (x - m).powi(2)).sum::<f64>() / held.len() as f64).sqrt();
        e.state.calibration = (m, if s > 1e-9 { s } else { 1.0 });
        e
    }

    /// The ensemble from a saved state.
    pub fn from_state(state: EnsembleState) -> Self {
        let members = state
            .params
            .iter()
            .map(|p| {
                let mut m = Mlp::zeros(&state.sizes, Activation::Relu, Activation::Identity, 1);
                m.params_mut().copy_from_slice(p);
                m
            })
            .collect();
        Self::assemble(members, state)
    }

    fn assemble(members: Vec<Mlp>, state: EnsembleState) -> Self {
        Self {
            members,
            state,
            row: Transitions::default(),
            x: Vec::new(),
            y: Vec::new(),
            per_output: Vec::new(),
            means: Vec::new(),
        }
    }

    /// The state to save.
    pub fn state(&self) -> &EnsembleState {
        &self.state
    }

    fn raw_nll(&mut self, x: &[f32], y: &[f32]) -> f64 {
        let d = y.len();
        let total: f64 =
            self.members.iter_mut().map(|m| gaussian_nll(m.forward(x, 1), y, d, None)).sum();
        total / self.members.len() as f64
    }

    /// The standardised score of one transition: about 0 (spread 1) on data like the fitted
    /// data, large when the dynamics differ.
    /// Called on every transition of a watched phase, so it normalises into buffers kept
    /// between calls and allocates nothing once they are sized.
    pub fn score(&mut self, obs: &[f64], action: &[f64], reward: f64, next_obs: &[f64]) -> f64 {
        let raw = self.on_normalised(obs, action, reward, next_obs, Self::raw_nll);
        let (m, s) = self.state.calibration;
        (raw - m) / s
    }

    /// `f` of one transition normalised as the members read it, into the buffers kept
    /// between calls.
    fn on_normalised<R>(
        &mut self,
        obs: &[f64],
        action: &[f64],
        reward: f64,
        next_obs: &[f64],
        f: impl FnOnce(&mut Self, &[f32], &[f32]) -> R,
    ) -> R {
        self.row.inputs.clear();
        self.row.targets.clear();
        self.row.push(obs, action, reward, next_obs);
        let (mut x, mut y) = (std::mem::take(&mut self.x), std::mem::take(&mut self.y));
        self.state.inputs.apply(&self.row.inputs, &mut x);
        self.state.targets.apply(&self.row.targets, &mut y);
        let r = f(self, &x, &y);
        (self.x, self.y) = (x, y);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::standard_normal;

    #[test]
    fn nll_by_hand() {
        // One row, d = 1: mean 1, raw log-variance 0, bounded to u = 0.5 - ln(1 + e^0.5)
        // = -0.474077 above, then -10 + ln(1 + e^(u + 10)) = -0.474004; target 3:
        // 0.5 (4 e^0.474004 - 0.474004).
        let (lv, _) = bounded_logvar(0.0);
        let u = 0.5f64 - (1.0 + 0.5f64.exp()).ln();
        let want_lv = (-10.0 + (1.0 + (u + 10.0).exp()).ln()) as f32;
        assert!((lv - want_lv).abs() < 1e-6, "{lv} vs {want_lv}");
        let got = gaussian_nll(&[1.0, 0.0], &[3.0], 1, None);
        let want = 0.5 * (4.0 * (-want_lv as f64).exp() + want_lv as f64);
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    }

    #[test]
    fn nll_gradient_matches_finite_differences() {
        let out = [0.3f32, -1.2, 0.7, -0.4, 2.5, -3.0, 0.1, 0.9];
        let tg = [0.5f32, -1.0, 1.5, 0.2];
        let mut g = [0f32; 8];
        gaussian_nll(&out, &tg, 2, Some(&mut g));
        for k in 0..out.len() {
            let h = 1e-3f32;
            let (mut a, mut b) = (out, out);
            a[k] += h;
            b[k] -= h;
            let fd = (gaussian_nll(&a, &tg, 2, None) - gaussian_nll(&b, &tg, 2, None))
                / (2.0 * h as f64);
            assert!(
                (fd - g[k] as f64).abs() < 2e-3,
                "output {k}: {} vs finite difference {fd}",
                g[k]
            );
        }
    }

    /// `s' = s + A (s, a) + noise`, `r = s_0`, with `A` scaled by `gain`.
    pub(super) fn linear_data(n: usize, gain: f64, seed: u64) -> Transitions {
        let mut rng = seeded(seed);
        let mut t = Transitions::new(2, 1);
        for _ in 0..n {
            let s = [standard_normal(&mut rng), standard_normal(&mut rng)];
            let a = [standard_normal(&mut rng)];
            let next = [
                s[0] + gain * (0.5 * s[1] + 0.3 * a[0]) + 0.05 * standard_normal(&mut rng),
                s[1] + gain * (-0.4 * s[0] + 0.8 * a[0]) + 0.05 * standard_normal(&mut rng),
            ];
            t.push(&s, &a, s[0], &next);
        }
        t
    }

    #[test]
    fn scores_near_zero_in_control_and_large_after_a_change() {
        let config = DynamicsConfig {
            members: 3,
            hidden: vec![32, 32],
            iterations: 1500,
            batch: 64,
            lr: 1e-3,
        };
        let mut e = Ensemble::fit(&linear_data(4000, 1.0, 1), &config, 7);
        let mean_score = |e: &mut Ensemble, t: &Transitions| {
            (0..t.len())
                .map(|i| {
                    let x = &t.inputs[i * 3..i * 3 + 3];
                    let y = &t.targets[i * 3..i * 3 + 3];
                    let (s, a) =
                        (x[..2].iter().map(|&v| v as f64).collect::<Vec<_>>(), [x[2] as f64]);
                    let next: Vec<f64> = s.iter().zip(y).map(|(s, d)| s + *d as f64).collect();
                    e.score(&s, &a, y[2] as f64, &next)
                })
                .sum::<f64>()
                / t.len() as f64
        };
        let same = mean_score(&mut e, &linear_data(500, 1.0, 2));
        let changed = mean_score(&mut e, &linear_data(500, 1.5, 3));
        assert!(same.abs() < 0.5, "in-control mean score {same}");
        assert!(changed > 5.0, "changed-dynamics mean score {changed}");
        // A saved and restored ensemble scores the same.
        let mut back = Ensemble::from_state(e.state().clone());
        let t = linear_data(3, 1.5, 4);
        assert_eq!(mean_score(&mut back, &t), mean_score(&mut e, &t));
    }
}
