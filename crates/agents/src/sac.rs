//! SAC (Haarnoja et al. 2018b, "Soft Actor-Critic Algorithms and Applications"): twin soft Q
//! networks with Polyak targets, a tanh-squashed Gaussian policy with a state-dependent
//! log-std, the reparameterisation trick, and a learned entropy temperature. Reads as CleanRL's
//! `sac_continuous_action.py`, whose defaults it takes; it goes in through the registry like
//! any user's algorithm.
//!
//! Layers: `actor.l1`, `actor.l2` (the trunk), `actor.mean`, `actor.log_std` (the heads),
//! `critic1.l1..l3`, `critic2.*` and their targets, and the temperature `entropy.alpha` (its
//! `log` tensor). A transfer keeps the temperature only when `entropy.alpha` is among its
//! layers (default: the new agent starts again at `log_alpha = 0`).

use rand_core::RngCore;

use crate::agent::{finite, Agent, TrainStats};
use crate::config::{non_negative, CommonConfig};
use crate::error::{AgentError, Result};
use crate::nets::Critic;
use crate::nn::{Activation, Adam, Mlp};
use crate::off_policy::{Core, OffPolicy};
use crate::params::{
    mlp_params, mlp_params_mut, named_params, named_params_mut, Naming, OptimState, OptimStateMut,
    Param, ParamMut,
};
use crate::registry::Algorithm;
use crate::replay::Batch;
use crate::rng::standard_normal;
use crate::saturation::ActionStats;

crate::hyperparameters! {
    /// SAC's hyperparameters; defaults are CleanRL's `sac_continuous_action.py`.
    pub struct SacConfig {
        #[flatten]
        pub common: CommonConfig = CommonConfig {
            hidden: vec![256, 256],
            actor_lr: 3e-4,
            critic_lr: 1e-3,
            batch_size: 256,
            tau: 0.005,
            gamma: 0.99,
            expl_noise: 0.0,
            start_steps: 5000,
            buffer_capacity: Some(1_000_000),
            check_weights_every: 1000,
        },
        /// Actor and temperature updates every policy_freq iterations, policy_freq of them then.
        pub policy_freq: u64 = 2,
        /// Learn the temperature alpha towards the target entropy -|A| (else keep `alpha`).
        pub autotune: bool = true,
        /// The temperature when not learned (learned: it starts at exp(0) = 1, as CleanRL).
        pub alpha: f64 = 0.2,
        /// Adam learning rate of log alpha (CleanRL uses the critics' rate).
        pub alpha_lr: f64 = 1e-3,
        /// Lower bound of the policy's log-std (tanh-rescaled into [min, max]).
        pub log_std_min: f64 = -5.0,
        /// Upper bound of the policy's log-std.
        pub log_std_max: f64 = 2.0,
    }
}

impl SacConfig {
    /// The paper's sizes, to run SAC beside TD3 and DDPG on equal terms: 400-300 nets, batch
    /// 100, 1000 random start steps (the rest CleanRL's).
    pub fn paper_sizes() -> Self {
        let d = Self::default();
        SacConfig {
            common: CommonConfig {
                hidden: vec![400, 300],
                batch_size: 100,
                start_steps: 1000,
                ..d.common.clone()
            },
            ..d
        }
    }

    /// Every out-of-range value, reported together.
    pub fn validate(&self) -> Result<()> {
        let mut p = self.common.problems();
        if self.policy_freq == 0 {
            p.push("policy_freq must be >= 1".into());
        }
        non_negative(&mut p, "alpha", self.alpha);
        if !(self.alpha_lr > 0.0 && self.alpha_lr.is_finite()) {
            p.push(format!("alpha_lr must be positive, got {}", self.alpha_lr));
        }
        let ordered = self.log_std_min < self.log_std_max;
        if !ordered || self.log_std_min.is_nan() {
            p.push(format!(
                "log_std_min must be below log_std_max, got {} and {}",
                self.log_std_min, self.log_std_max
            ));
        }
        AgentError::from_list(p.into_iter().map(AgentError::Config).collect())
    }
}

/// The tanh-squashed Gaussian policy: a ReLU trunk, then a mean head and a log-std head.
#[derive(Clone)]
struct Policy {
    trunk: Mlp,
    mean: Mlp,
    log_std: Mlp,
    trunk_adam: Adam,
    mean_adam: Adam,
    log_std_adam: Adam,
}

/// The noise of one iteration (standard normals, f32): the next-state actions', then each
/// actor update's and each temperature update's, `[batch x act]` each.
pub struct Noise<'a> {
    /// For the critics' target, `a' ~ pi(s')`.
    pub next: &'a [f32],
    /// For each actor update.
    pub actor: &'a [&'a [f32]],
    /// For each temperature update (CleanRL samples `pi(s)` again).
    pub alpha: &'a [&'a [f32]],
}

/// What the policy computed for a batch, kept for its backward pass.
#[derive(Default)]
struct Sample {
    /// `tanh(x)`, the squashed sample.
    y: Vec<f32>,
    /// `log_std` after the tanh rescaling.
    log_std: Vec<f32>,
    /// `tanh` of the raw log-std head (for its gradient).
    t: Vec<f32>,
    /// The actions `max_action * y`.
    action: Vec<f32>,
    /// `log pi(a | s)` per row, with the tanh correction.
    log_prob: Vec<f32>,
    /// The actor pass's gradients: Q1's w.r.t. the action, the mean head's and the raw
    /// log-std head's outputs, and the trunk's output (kept here so that a step allocates
    /// nothing once they have their size).
    g1: Vec<f32>,
    /// `d(-mean min Q)/da`, Q1's and Q2's parts summed (what the saturation measure reads).
    dq: Vec<f32>,
    d_mu: Vec<f32>,
    d_raw: Vec<f32>,
    d_h: Vec<f32>,
}

/// A SAC agent.
pub struct Sac {
    config: SacConfig,
    policy: Policy,
    critics: [Critic; 2],
    critic_targets: [Critic; 2],
    critic_adams: [Adam; 2],
    log_alpha: Vec<f32>,
    alpha_adam: Adam,
    core: Core,
    noise: Vec<Vec<f32>>,
    target_q: Vec<f32>,
    scratch: Sample,
}

impl Sac {
    /// A new agent for observations of `obs_dim` and actions in `[-max_action, max_action]`:
    /// the actor's trunk and heads, then each critic, initialised from `seed` in that order.
    pub fn new(obs_dim: usize, max_action: &[f64], config: SacConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let mut core = Core::new(obs_dim, max_action, config.common.batch_size, seed)?;
        let (h, b, na) = (&config.common.hidden, config.common.batch_size, max_action.len());
        let rng = &mut core.rng;
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(h);
        let trunk = Mlp::new(&sizes, Activation::Relu, Activation::Relu, b, rng);
        let last = *h.last().expect("validated");
        let mean = Mlp::new(&[last, na], Activation::Identity, Activation::Identity, b, rng);
        let log_std = Mlp::new(&[last, na], Activation::Identity, Activation::Identity, b, rng);
        let lr = config.common.actor_lr;
        let policy = Policy {
            trunk_adam: Adam::new(lr, trunk.tensor_ranges()),
            mean_adam: Adam::new(lr, mean.tensor_ranges()),
            log_std_adam: Adam::new(lr, log_std.tensor_ranges()),
            trunk,
            mean,
            log_std,
        };
        let critics = [Critic::new(obs_dim, na, h, b, rng), Critic::new(obs_dim, na, h, b, rng)];
        let qlr = config.common.critic_lr;
        let critic_adams = [
            Adam::new(qlr, critics[0].net.tensor_ranges()),
            Adam::new(qlr, critics[1].net.tensor_ranges()),
        ];
        Ok(Sac {
            critic_targets: critics.clone(),
            critics,
            critic_adams,
            log_alpha: vec![0.0],
            alpha_adam: Adam::new(config.alpha_lr, std::iter::once(0..1).collect()),
            policy,
            core,
            noise: Vec::new(),
            target_q: vec![0.0; b],
            scratch: Sample::default(),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The temperature: `exp(log_alpha)` when learned, else the configured one.
    pub fn alpha(&self) -> f64 {
        if self.config.autotune {
            (self.log_alpha[0] as f64).exp()
        } else {
            self.config.alpha
        }
    }

    /// Mean and squashed log-std heads of `obs` (`[b x obs]`): fills `mu`, `log_std`, `t`.
    fn heads(&mut self, obs: &[f32], b: usize, mu: &mut Vec<f32>, s: &mut Sample) {
        let (lo, hi) = (self.config.log_std_min as f32, self.config.log_std_max as f32);
        let p = &mut self.policy;
        // The trunk's output stays feature by feature into the heads (no transposes).
        p.trunk.forward_to_cols(obs, b);
        let h = p.trunk.output_cols();
        mu.clear();
        mu.extend_from_slice(p.mean.forward_from_cols(h, b));
        let raw = p.log_std.forward_from_cols(h, b);
        s.t.clear();
        s.t.extend(raw.iter().map(|r| r.tanh()));
        s.log_std.clear();
        // CleanRL: LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        s.log_std.extend(s.t.iter().map(|t| lo + 0.5 * (hi - lo) * (t + 1.0)));
    }

    /// `pi(s)` with noise `eps` (reparameterised), its actions and log-probabilities.
    fn sample(&mut self, obs: &[f32], b: usize, eps: &[f32], s: &mut Sample) {
        let mut mu = Vec::new();
        self.heads(obs, b, &mut mu, s);
        let na = self.core.act_dim();
        s.y.clear();
        s.action.clear();
        s.log_prob.clear();
        // torch: math.log(math.sqrt(2 * math.pi)), a Python float rounded to f32.
        let half_log_2pi = (2.0 * std::f64::consts::PI).sqrt().ln() as f32;
        for i in 0..b {
            let mut lp = 0.0f32;
            for j in 0..na {
                let k = i * na + j;
                let std = s.log_std[k].exp();
                let x = mu[k] + eps[k] * std;
                let y = x.tanh();
                let scale = self.core.scale()[j];
                // torch: Normal(mu, std).log_prob(x) - log(scale * (1 - y^2) + 1e-6)
                let d = x - mu[k];
                let normal = -(d * d) / (2.0 * (std * std)) - std.ln() - half_log_2pi;
                lp += normal - (scale * (1.0 - y * y) + 1e-6).ln();
                s.y.push(y);
                s.action.push(y * scale);
            }
            s.log_prob.push(lp);
        }
    }

    /// One iteration (`it`, 1-based) on `batch` with the given noise (the goldens pass
    /// PyTorch's). Iterations 1, 1 + policy_freq, ... update the actor: with the loop's training
    /// from step `start_steps` on, that is CleanRL's `global_step % policy_frequency == 0` when
    /// `start_steps` is a multiple of `policy_freq` (as the defaults are).
    pub fn update_with_noise(
        &mut self,
        batch: &Batch,
        it: u64,
        noise: &Noise,
    ) -> Result<TrainStats> {
        if it == 0 || (self.config.autotune && noise.alpha.len() < noise.actor.len()) {
            return Err(AgentError::Dimension(
                "update_with_noise: iterations count from 1, and autotune needs a temperature noise per actor update".into(),
            ));
        }
        let b = batch.size;
        let na = self.core.act_dim();
        let Batch { obs: state, action, reward, next_obs: next_state, not_done, .. } = batch;
        let gamma = self.config.common.gamma as f32;
        let alpha = self.alpha() as f32;
        let mut s = std::mem::take(&mut self.scratch);

        // Target: y = r + not_done * gamma * (min(Q1', Q2')(s', a') - alpha * log pi(a'|s')).
        self.sample(next_state, b, noise.next, &mut s);
        let next_q1 = self.critic_targets[0].forward(next_state, &s.action, b).to_vec();
        let next_q2 = self.critic_targets[1].forward(next_state, &s.action, b);
        let mut target_abs = 0.0;
        for i in 0..b {
            let min_q = nan_min(next_q1[i], next_q2[i]) - alpha * s.log_prob[i];
            self.target_q[i] = reward[i] + not_done[i] * gamma * min_q;
            target_abs += self.target_q[i].abs() as f64;
        }
        // Critic loss mse(Q1, y) + mse(Q2, y), one Adam step for each.
        let [q1, q2] = &mut self.critics;
        let [a1, a2] = &mut self.critic_adams;
        let c1 = q1.mse_backward_step(state, action, &self.target_q, a1);
        let c2 = q2.mse_backward_step(state, action, &self.target_q, a2);
        let critic_loss = c1.loss + c2.loss;
        let critic_grad_sq = q1.net.grad_sq_norm() + q2.net.grad_sq_norm();
        finite(it, "critic_loss", critic_loss)?;
        finite(it, "q1", c1.q_mean)?;

        // Every policy_freq iterations, policy_freq actor (and temperature) updates.
        let (mut actor_loss, mut actor_grad, mut action) = (None, None, None);
        if (it - 1).is_multiple_of(self.config.policy_freq) {
            for (k, eps) in noise.actor.iter().enumerate() {
                let (loss, g, stats) = self.actor_step(state, b, eps, &mut s);
                finite(it, "actor_loss", loss)?;
                actor_loss = Some(loss);
                actor_grad = Some(g);
                action = Some(stats);
                if self.config.autotune {
                    self.sample(state, b, noise.alpha[k], &mut s);
                    let target_entropy = -(na as f32);
                    let mean: f32 =
                        s.log_prob.iter().map(|lp| lp + target_entropy).sum::<f32>() / b as f32;
                    // alpha_loss = (-exp(log_alpha) * (log_pi + target_entropy)).mean()
                    let grad = [-self.log_alpha[0].exp() * mean];
                    self.alpha_adam.step(&mut self.log_alpha, &grad);
                }
            }
        }
        // Polyak targets every iteration (CleanRL's target_network_frequency = 1).
        let tau = self.config.common.tau;
        for (t, q) in self.critic_targets.iter_mut().zip(&self.critics) {
            t.net.soft_update_from(&q.net, tau);
        }
        self.scratch = s;
        Ok(TrainStats {
            iteration: it,
            critic_loss,
            actor_loss,
            q_mean: c1.q_mean,
            q_max: c1.q_max,
            target_abs_mean: target_abs / b as f64,
            critic_grad_norm: critic_grad_sq.sqrt(),
            actor_grad_norm: actor_grad,
            action,
        })
    }

    /// The actor loss `(alpha * log pi - min(Q1, Q2)).mean()` on `obs` with noise `eps`, and its
    /// gradient for every actor tensor by name (nothing is stepped): what the finite-difference
    /// test checks.
    pub fn actor_loss_and_grad(
        &mut self,
        obs: &[f32],
        eps: &[f32],
    ) -> (f64, Vec<(String, Vec<f32>)>) {
        let b = obs.len() / self.core.obs_dim();
        let mut s = std::mem::take(&mut self.scratch);
        let (loss, _, _) = self.actor_pass(obs, b, eps, &mut s, false);
        self.scratch = s;
        let p = &self.policy;
        let mut out = Vec::new();
        for (name, naming, mlp) in [
            ("actor", Naming::Layers, &p.trunk),
            ("actor.mean", Naming::Head, &p.mean),
            ("actor.log_std", Naming::Head, &p.log_std),
        ] {
            for (t, _, r) in mlp.tensors() {
                out.push((naming.name(name, &t), mlp.grads()[r].to_vec()));
            }
        }
        (loss, out)
    }

    /// One actor step on `(alpha * log pi - min(Q1, Q2)).mean()`; returns the loss and the
    /// gradient norm.
    fn actor_step(
        &mut self,
        state: &[f32],
        b: usize,
        eps: &[f32],
        s: &mut Sample,
    ) -> (f64, f64, ActionStats) {
        self.actor_pass(state, b, eps, s, true)
    }

    /// The actor's forward and backward pass; with `step`, Adam steps every actor tensor.
    fn actor_pass(
        &mut self,
        state: &[f32],
        b: usize,
        eps: &[f32],
        s: &mut Sample,
        step: bool,
    ) -> (f64, f64, ActionStats) {
        let alpha = self.alpha() as f32;
        self.sample(state, b, eps, s);
        let [c1, c2] = &mut self.critics;
        let (q1, q2) =
            (c1.q_then_action_grad(state, &s.action), c2.q_then_action_grad(state, &s.action));
        let (loss, w1, w2) = min_q_loss(q1.q(), q2.q(), &s.log_prob, alpha, b);
        s.g1.clear();
        s.g1.extend_from_slice(q1.action_grad(&w1));
        let g2 = q2.action_grad(&w2);
        // The squashed action's saturation and d(-mean min Q)/da = g1 + g2 (the entropy term
        // is left out: dQ/da is what the actor learns from the critic).
        s.dq.clear();
        s.dq.extend(s.g1.iter().zip(g2).map(|(a, c)| a + c));
        let action_stats = ActionStats::measure(&s.action, self.core.scale(), &s.dq);
        let half_range = 0.5 * (self.config.log_std_max - self.config.log_std_min) as f32;
        squash_backward(s, (b, g2, eps), self.core.scale(), (alpha / b as f32, half_range));
        let grad_norm = self.policy.backward(s, b, step);
        (loss, grad_norm, action_stats)
    }

    fn net_params(&self) -> Vec<Param<'_>> {
        let p = &self.policy;
        let mut v = mlp_params("actor", &p.trunk, Some(&p.trunk_adam));
        v.extend(named_params("actor.mean", Naming::Head, &p.mean, Some(&p.mean_adam)));
        v.extend(named_params("actor.log_std", Naming::Head, &p.log_std, Some(&p.log_std_adam)));
        for (i, (q, a)) in self.critics.iter().zip(&self.critic_adams).enumerate() {
            v.extend(mlp_params(&format!("critic{}", i + 1), &q.net, Some(a)));
        }
        for (i, t) in self.critic_targets.iter().enumerate() {
            v.extend(mlp_params(&format!("critic{}_target", i + 1), &t.net, None));
        }
        v.push(Param {
            name: "entropy.alpha.log".into(),
            shape: vec![1],
            data: &self.log_alpha,
            optim: Some(OptimState {
                exp_avg: &self.alpha_adam.m,
                exp_avg_sq: &self.alpha_adam.v,
                step: self.alpha_adam.steps[0],
            }),
        });
        v
    }
}

/// The actor's loss, mean(alpha log pi - min(Q1, Q2)) over the `b` rows, and d loss / d Q_k
/// per row: -1/b to the smaller (split on a tie, as torch.min).
fn min_q_loss(
    q1: &[f32],
    q2: &[f32],
    log_prob: &[f32],
    alpha: f32,
    b: usize,
) -> (f64, Vec<f32>, Vec<f32>) {
    let n = b as f32;
    let mut loss = 0.0f64;
    let (mut w1, mut w2) = (vec![0.0f32; b], vec![0.0f32; b]);
    for i in 0..b {
        let (a, c) = (q1[i], q2[i]);
        loss += (alpha * log_prob[i] - nan_min(a, c)) as f64;
        let (x, y) = if a < c {
            (1.0, 0.0)
        } else if a > c {
            (0.0, 1.0)
        } else {
            (0.5, 0.5)
        };
        w1[i] = -x / n;
        w2[i] = -y / n;
    }
    (loss / b as f64, w1, w2)
}

/// The heads' output gradients (`s.d_mu`, `s.d_raw`) from the critics' action gradients
/// (`s.g1`, `g2`): back through a = scale * y, y = tanh(x), x = mu + std * eps,
/// std = exp(log_std), log_std = lo + 0.5 (hi - lo) (t + 1), t = tanh(raw); with log pi's own
/// terms, -log(std) and -log(scale (1 - y^2) + 1e-6) (the Gaussian term's gradient is 0).
/// `a_n` is alpha / b, `half_range` is 0.5 (hi - lo).
fn squash_backward(
    s: &mut Sample,
    (b, g2, eps): (usize, &[f32], &[f32]),
    scales: &[f32],
    (a_n, half_range): (f32, f32),
) {
    let na = scales.len();
    s.d_mu.resize(b * na, 0.0);
    s.d_raw.resize(b * na, 0.0);
    for i in 0..b {
        for (j, &scale) in scales.iter().enumerate() {
            let k = i * na + j;
            let y = s.y[k];
            let d_y = (s.g1[k] + g2[k]) * scale
                + a_n * (2.0 * y * scale) / (scale * (1.0 - y * y) + 1e-6);
            let d_x = d_y * (1.0 - y * y);
            let std = s.log_std[k].exp();
            let d_log_std = d_x * eps[k] * std - a_n;
            s.d_mu[k] = d_x;
            s.d_raw[k] = d_log_std * half_range * (1.0 - s.t[k] * s.t[k]);
        }
    }
}

impl Policy {
    /// Back from the heads' output gradients (`s.d_mu`, `s.d_raw`, `b` rows) through the
    /// trunk; with `step`, Adam steps every tensor. The gradient's norm.
    fn backward(&mut self, s: &mut Sample, b: usize, step: bool) -> f64 {
        let hdim = self.trunk.output_dim();
        let d_h = &mut s.d_h;
        d_h.clear();
        d_h.resize(b * hdim, 0.0);
        // dL/dh feature by feature, as the trunk's deltas hold it (the same sums as by rows).
        for (head, grad) in [(&mut self.mean, &s.d_mu), (&mut self.log_std, &s.d_raw)] {
            head.output_grad_mut().copy_from_slice(grad);
            head.backward_to_cols(true, 0..hdim);
            for (d, g) in d_h.iter_mut().zip(head.input_grad_cols(hdim)) {
                *d += g;
            }
        }
        let grad_sq = self.mean.grad_sq_norm() + self.log_std.grad_sq_norm();
        self.trunk.output_grad_cols_mut().copy_from_slice(d_h);
        if step {
            for (head, adam) in
                [(&mut self.mean, &mut self.mean_adam), (&mut self.log_std, &mut self.log_std_adam)]
            {
                let (params, grads) = head.params_and_grads();
                adam.step(params, grads);
            }
            self.trunk.backward_step_from_cols(&mut self.trunk_adam);
        } else {
            self.trunk.backward_from_cols(true);
        }
        (grad_sq + self.trunk.grad_sq_norm()).sqrt()
    }
}

impl Algorithm for Sac {
    type Config = SacConfig;
    const NAME: &'static str = "sac";
    const ABOUT: &'static str =
        "SAC (Haarnoja et al. 2018b): twin soft Q networks, tanh-Gaussian policy, learned temperature (CleanRL's defaults)";

    fn validate(config: &SacConfig) -> Result<()> {
        config.validate()
    }
    fn build(
        config: &SacConfig,
        obs_dim: usize,
        max_action: &[f64],
        seed: u64,
    ) -> Result<Box<dyn Agent>> {
        Ok(Box::new(Sac::new(obs_dim, max_action, config.clone(), seed)?))
    }
}

impl OffPolicy for Sac {
    fn config(&self) -> &SacConfig {
        &self.config
    }
    fn core(&self) -> &Core {
        &self.core
    }
    fn core_mut(&mut self) -> &mut Core {
        &mut self.core
    }
    fn policy_action(&mut self, obs: &[f64]) -> Vec<f64> {
        // The deterministic action: tanh(mean) * scale.
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let h = self.policy.trunk.forward(&x, 1);
        let mu = self.policy.mean.forward(h, 1);
        let a: Vec<f32> = mu.iter().zip(self.core.scale()).map(|(m, s)| m.tanh() * s).collect();
        self.core.clamp(&a)
    }
    fn exploring_action(&mut self, obs: &[f64], rng: &mut dyn RngCore) -> Vec<f64> {
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let eps: Vec<f32> = (0..self.core.act_dim()).map(|_| standard_normal(rng) as f32).collect();
        let mut s = std::mem::take(&mut self.scratch);
        self.sample(&x, 1, &eps, &mut s);
        let a = self.core.clamp(&s.action);
        self.scratch = s;
        a
    }
    fn tensors(&self) -> Vec<Param<'_>> {
        self.net_params()
    }
    fn tensors_mut(&mut self) -> Vec<ParamMut<'_>> {
        let p = &mut self.policy;
        let mut v = mlp_params_mut("actor", &mut p.trunk, Some(&mut p.trunk_adam));
        v.extend(named_params_mut("actor.mean", Naming::Head, &mut p.mean, Some(&mut p.mean_adam)));
        v.extend(named_params_mut(
            "actor.log_std",
            Naming::Head,
            &mut p.log_std,
            Some(&mut p.log_std_adam),
        ));
        let [q1, q2] = &mut self.critics;
        let [a1, a2] = &mut self.critic_adams;
        v.extend(mlp_params_mut("critic1", &mut q1.net, Some(a1)));
        v.extend(mlp_params_mut("critic2", &mut q2.net, Some(a2)));
        let [t1, t2] = &mut self.critic_targets;
        v.extend(mlp_params_mut("critic1_target", &mut t1.net, None));
        v.extend(mlp_params_mut("critic2_target", &mut t2.net, None));
        let a = &mut self.alpha_adam;
        v.push(ParamMut {
            name: "entropy.alpha.log".into(),
            shape: vec![1],
            data: &mut self.log_alpha,
            optim: Some(OptimStateMut {
                exp_avg: &mut a.m,
                exp_avg_sq: &mut a.v,
                step: &mut a.steps[0],
            }),
        });
        v
    }
    /// Draws the iteration's noise in CleanRL's order (a' ~ pi(s'), then per actor update
    /// pi(s) and the temperature's pi(s)), then [`Sac::update_with_noise`].
    fn update(&mut self, batch: &Batch, it: u64) -> Result<TrainStats> {
        let n = batch.size * self.core.act_dim();
        let updates = if (it - 1).is_multiple_of(self.config.policy_freq) {
            self.config.policy_freq as usize
        } else {
            0
        };
        let per_update = if self.config.autotune { 2 } else { 1 };
        let count = 1 + updates * per_update;
        let mut noise = std::mem::take(&mut self.noise);
        noise.resize_with(count, Vec::new);
        for v in noise.iter_mut().take(count) {
            v.clear();
            v.extend((0..n).map(|_| standard_normal(&mut self.core.rng) as f32));
        }
        let actor: Vec<&[f32]> =
            (0..updates).map(|k| noise[1 + k * per_update].as_slice()).collect();
        let alpha: Vec<&[f32]> = if self.config.autotune {
            (0..updates).map(|k| noise[2 + k * per_update].as_slice()).collect()
        } else {
            Vec::new()
        };
        let result = self.update_with_noise(
            batch,
            it,
            &Noise { next: &noise[0], actor: &actor, alpha: &alpha },
        );
        drop((actor, alpha));
        self.noise = noise;
        result
    }
}

/// `torch.min(a, b)`: NaN if either is NaN.
fn nan_min(a: f32, b: f32) -> f32 {
    if a.is_nan() || b.is_nan() {
        f32::NAN
    } else {
        a.min(b)
    }
}
