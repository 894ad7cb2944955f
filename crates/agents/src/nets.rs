//! The TD3 paper's networks: `Actor` (obs-400-300-act, ReLU, ReLU, `max_action * tanh`) and
//! `Critic` (concat(obs, act)-400-300-1, ReLU, ReLU, linear).

use crate::nn::{Activation, Adam, Mlp};
use crate::rng::Rng;

/// Deterministic policy `pi(s) = max_action * tanh(f(s))`.
#[derive(Clone, Debug)]
pub struct Actor {
    /// The underlying network (`tanh` output, before scaling).
    pub net: Mlp,
    scale: Vec<f32>,  // max_action rounded to f32: what tanh is scaled by
    action: Vec<f32>, // scaled output, [cap x act]
    grad: Vec<f32>,   // scratch for dLoss/d tanh-output
}

impl Actor {
    /// A freshly initialised actor (PyTorch default init).
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        max_action: &[f64],
        batch_capacity: usize,
        rng: &mut Rng,
    ) -> Self {
        let mut sizes = vec![obs_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(max_action.len());
        let net = Mlp::new(&sizes, Activation::Relu, Activation::Tanh, batch_capacity, rng);
        let cap = batch_capacity.max(1) * max_action.len();
        Actor {
            net,
            scale: max_action.iter().map(|&m| m as f32).collect(),
            action: vec![0.0; cap],
            grad: vec![0.0; cap],
        }
    }

    /// `max_action` per dimension rounded to f32: the scale of the `tanh` output.
    pub fn scale(&self) -> &[f32] {
        &self.scale
    }

    /// Actions for `batch` observations (`[batch x obs_dim]`), `[batch x act_dim]`.
    pub fn forward(&mut self, obs: &[f32], batch: usize) -> &[f32] {
        let na = self.scale.len();
        if self.action.len() < batch * na {
            self.action.resize(batch * na, 0.0);
            self.grad.resize(batch * na, 0.0);
        }
        let t = self.net.forward(obs, batch);
        for (a, (t, m)) in self.action.iter_mut().zip(t.iter().zip(self.scale.iter().cycle())) {
            *a = m * t;
        }
        &self.action[..batch * na]
    }

    /// The actions of the last [`Actor::forward`] of `batch` rows, `[batch x act_dim]`.
    pub fn last_actions(&self, batch: usize) -> &[f32] {
        &self.action[..batch * self.scale.len()]
    }

    /// Parameter gradients of a loss whose gradient w.r.t. the last forward's actions is
    /// `grad_action` (`[batch x act_dim]`).
    pub fn backward(&mut self, grad_action: &[f32]) {
        self.seed(grad_action);
        self.net.backward(true, None);
    }

    /// As [`Actor::backward`], with `adam` stepping each layer during the pass (the same
    /// numbers as stepping after it).
    pub fn backward_step(&mut self, grad_action: &[f32], adam: &mut Adam) {
        self.seed(grad_action);
        self.net.backward_step(adam);
    }

    fn seed(&mut self, grad_action: &[f32]) {
        let g = self.net.output_grad_mut();
        assert_eq!(g.len(), grad_action.len(), "actor backward: gradient length");
        for (g, (d, m)) in g.iter_mut().zip(grad_action.iter().zip(self.scale.iter().cycle())) {
            *g = d * m;
        }
    }
}

/// Action-value function `Q(s, a)` with the action entering at the first layer.
#[derive(Clone, Debug)]
pub struct Critic {
    /// The underlying network on `concat(obs, act)`.
    pub net: Mlp,
    obs_dim: usize,
    act_dim: usize,
}

impl Critic {
    /// A freshly initialised critic (PyTorch default init).
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        batch_capacity: usize,
        rng: &mut Rng,
    ) -> Self {
        let mut sizes = vec![obs_dim + act_dim];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let net = Mlp::new(&sizes, Activation::Relu, Activation::Identity, batch_capacity, rng);
        Critic { net, obs_dim, act_dim }
    }

    /// `Q(s, a)` for `batch` rows, `[batch]`.
    pub fn forward(&mut self, obs: &[f32], act: &[f32], batch: usize) -> &[f32] {
        let (o, a) = (self.obs_dim, self.act_dim);
        assert!(obs.len() == batch * o && act.len() == batch * a, "critic forward: input length");
        self.net.forward_concat(&[obs, act], batch)
    }

    /// Forward, then the gradients of `F.mse_loss(Q(s, a), target)`.
    pub fn mse_backward(&mut self, obs: &[f32], act: &[f32], target: &[f32]) -> CriticLoss {
        let q = self.mse_seed(obs, act, target);
        self.net.backward(true, None);
        q
    }

    /// As [`Critic::mse_backward`], with `adam` stepping each layer during the pass (the same
    /// numbers as stepping after it).
    pub fn mse_backward_step(
        &mut self,
        obs: &[f32],
        act: &[f32],
        target: &[f32],
        adam: &mut Adam,
    ) -> CriticLoss {
        let q = self.mse_seed(obs, act, target);
        self.net.backward_step(adam);
        q
    }

    fn mse_seed(&mut self, obs: &[f32], act: &[f32], target: &[f32]) -> CriticLoss {
        let batch = target.len();
        self.forward(obs, act, batch);
        let out = self.net.output();
        let q_mean = out.iter().map(|&q| q as f64).sum::<f64>() / batch as f64;
        let q_max = out.iter().fold(f64::NEG_INFINITY, |m, &q| nan_max(m, q as f64));
        let loss = self.net.with_output_grad(|q, g| crate::nn::mse_loss(q, target, g));
        CriticLoss { loss, q_mean, q_max }
    }

    /// `Q(s, a)` for `batch` rows, then a closure that gives the gradient of
    /// `sum_i weight_i * Q(s_i, a_i)` w.r.t. the actions from those same activations (the
    /// critic's own parameter gradients untouched): SAC weighs each row by which critic is the
    /// smaller, so it needs the values before the gradient.
    pub fn q_then_action_grad(&mut self, obs: &[f32], act: &[f32]) -> QThenGrad<'_> {
        let batch = act.len() / self.act_dim;
        self.forward(obs, act, batch);
        QThenGrad { critic: self }
    }

    /// `-Q(s, a).mean()` and its gradient w.r.t. the actions `act` (`[batch x act_dim]`),
    /// leaving the critic's own parameter gradients untouched (the actor loss of TD3 and DDPG).
    pub fn neg_mean_action_grad(&mut self, obs: &[f32], act: &[f32]) -> (f64, &[f32]) {
        let (o, a) = (self.obs_dim, self.act_dim);
        self.forward(obs, act, act.len() / a);
        let loss = self.net.with_output_grad(|q, g| {
            let n = q.len() as f32;
            g.fill(-1.0 / n);
            -q.iter().map(|&v| v as f64).sum::<f64>() / q.len() as f64
        });
        self.net.backward(false, Some(o..o + a));
        (loss, self.net.input_grad(a))
    }
}

/// What a critic's MSE step reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CriticLoss {
    /// `F.mse_loss(Q(s, a), target)`.
    pub loss: f64,
    /// Mean of `Q(s, a)` over the batch.
    pub q_mean: f64,
    /// Largest `Q(s, a)` of the batch (NaN if any is NaN).
    pub q_max: f64,
}

/// `max` that keeps NaN (so that a diverged batch shows as NaN, not as its largest number).
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// A critic after a forward pass (see [`Critic::q_then_action_grad`]).
pub struct QThenGrad<'a> {
    critic: &'a mut Critic,
}

impl<'a> QThenGrad<'a> {
    /// `Q(s, a)` of the forward pass, `[batch]`.
    pub fn q(&self) -> &[f32] {
        self.critic.net.output()
    }

    /// The gradient of `sum_i weight_i * Q(s_i, a_i)` w.r.t. the actions, `[batch x act_dim]`.
    pub fn action_grad(self, weight: &[f32]) -> &'a [f32] {
        let critic = self.critic;
        let (o, a) = (critic.obs_dim, critic.act_dim);
        critic.net.with_output_grad(|_, g| g.copy_from_slice(weight));
        critic.net.backward(false, Some(o..o + a));
        critic.net.input_grad(a)
    }
}
