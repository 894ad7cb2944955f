#!/usr/bin/env python3
"""Write tests/data/sac_golden.json: one SAC iteration of CleanRL's sac_continuous_action.py
(https://github.com/vwxyzjn/cleanrl, its update written out here with the noise given), on tiny
networks with fixed weights, a fixed batch and fixed standard normals, in float32 PyTorch.

Run:  tools/.venv-torch/bin/python tools/sac_golden.py   (from crates/agents)

The Rust test (tests/sac.rs) loads the weights, runs Sac::update_with on the same batch and
noise, and compares the critic loss, the actor and temperature losses, log alpha and every
parameter after the iteration (1e-5 relative).
"""
import json
import math
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_num_threads(1)
OBS, ACT, H, B = 3, 2, [6, 5], 4
MAX = [2.0, 0.5]
GAMMA, TAU, POLICY_LR, Q_LR, POLICY_FREQ = 0.99, 0.1, 0.05, 0.05, 2
LOG_STD_MAX, LOG_STD_MIN = 2, -5


class SoftQNetwork(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OBS + ACT, H[0])
        self.fc2 = nn.Linear(H[0], H[1])
        self.fc3 = nn.Linear(H[1], 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return self.fc3(x)


class Actor(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OBS, H[0])
        self.fc2 = nn.Linear(H[0], H[1])
        self.fc_mean = nn.Linear(H[1], ACT)
        self.fc_logstd = nn.Linear(H[1], ACT)
        self.register_buffer("action_scale", torch.tensor(MAX, dtype=torch.float32))
        self.register_buffer("action_bias", torch.zeros(ACT, dtype=torch.float32))

    def forward(self, x):
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        mean = self.fc_mean(x)
        log_std = self.fc_logstd(x)
        log_std = torch.tanh(log_std)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return mean, log_std

    def get_action(self, x, eps):
        mean, log_std = self(x)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = mean + eps * std  # normal.rsample() with the given eps
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob -= torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        log_prob = log_prob.sum(1, keepdim=True)
        return action, log_prob


def init(module, rng):
    for p in module.parameters():
        p.data = torch.tensor(rng.uniform(-0.6, 0.6, size=tuple(p.shape)), dtype=torch.float32)


def dump(module):
    return {n: p.detach().numpy().astype(np.float64).tolist() for n, p in module.state_dict().items()
            if n not in ("action_scale", "action_bias")}


def main():
    rng = np.random.default_rng(7)
    actor, qf1, qf2 = Actor(), SoftQNetwork(), SoftQNetwork()
    for m in (actor, qf1, qf2):
        init(m, rng)
    qf1_target, qf2_target = SoftQNetwork(), SoftQNetwork()
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    start = {"actor": dump(actor), "qf1": dump(qf1), "qf2": dump(qf2)}
    q_optimizer = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=Q_LR)
    actor_optimizer = torch.optim.Adam(list(actor.parameters()), lr=POLICY_LR)
    target_entropy = -float(ACT)
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha = log_alpha.exp().item()
    a_optimizer = torch.optim.Adam([log_alpha], lr=Q_LR)

    f = lambda *s: torch.tensor(rng.uniform(-1, 1, size=s), dtype=torch.float32)
    obs, next_obs = f(B, OBS), f(B, OBS)
    actions = torch.tensor(rng.uniform(-1, 1, size=(B, ACT)) * np.array(MAX), dtype=torch.float32)
    rewards = f(B)
    dones = torch.tensor([0.0, 1.0, 0.0, 0.0], dtype=torch.float32)
    noise = lambda: torch.tensor(rng.standard_normal((B, ACT)), dtype=torch.float32)
    eps_next = noise()
    eps_actor, eps_alpha = [], []

    with torch.no_grad():
        next_state_actions, next_state_log_pi = actor.get_action(next_obs, eps_next)
        qf1_next_target = qf1_target(next_obs, next_state_actions)
        qf2_next_target = qf2_target(next_obs, next_state_actions)
        min_qf_next_target = torch.min(qf1_next_target, qf2_next_target) - alpha * next_state_log_pi
        next_q_value = rewards.flatten() + (1 - dones.flatten()) * GAMMA * (min_qf_next_target).view(-1)
    qf1_a_values = qf1(obs, actions).view(-1)
    qf2_a_values = qf2(obs, actions).view(-1)
    qf_loss = F.mse_loss(qf1_a_values, next_q_value) + F.mse_loss(qf2_a_values, next_q_value)
    q_optimizer.zero_grad()
    qf_loss.backward()
    q_optimizer.step()

    actor_losses, alpha_losses = [], []
    for _ in range(POLICY_FREQ):  # the first iteration updates the actor (global_step % 2 == 0)
        e = noise()
        eps_actor.append(e)
        pi, log_pi = actor.get_action(obs, e)
        qf1_pi, qf2_pi = qf1(obs, pi), qf2(obs, pi)
        min_qf_pi = torch.min(qf1_pi, qf2_pi)
        actor_loss = ((alpha * log_pi) - min_qf_pi).mean()
        actor_optimizer.zero_grad()
        actor_loss.backward()
        actor_optimizer.step()
        actor_losses.append(actor_loss.item())
        e = noise()
        eps_alpha.append(e)
        with torch.no_grad():
            _, log_pi = actor.get_action(obs, e)
        alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
        a_optimizer.zero_grad()
        alpha_loss.backward()
        a_optimizer.step()
        alpha = log_alpha.exp().item()
        alpha_losses.append(alpha_loss.item())

    for param, target_param in zip(qf1.parameters(), qf1_target.parameters()):
        target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)
    for param, target_param in zip(qf2.parameters(), qf2_target.parameters()):
        target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)

    t = lambda x: x.detach().numpy().astype(np.float64).tolist()
    doc = {
        "generator": "crates/agents/tools/sac_golden.py", "torch": torch.__version__,
        "obs_dim": OBS, "act_dim": ACT, "hidden": H, "batch": B, "max_action": MAX,
        "gamma": GAMMA, "tau": TAU, "policy_lr": POLICY_LR, "q_lr": Q_LR, "policy_freq": POLICY_FREQ,
        "start": start,
        "obs": t(obs), "action": t(actions), "reward": t(rewards), "next_obs": t(next_obs),
        "not_done": t(1 - dones),
        "eps_next": t(eps_next), "eps_actor": [t(e) for e in eps_actor], "eps_alpha": [t(e) for e in eps_alpha],
        "next_log_pi": t(next_state_log_pi.view(-1)), "target_q": t(next_q_value),
        "critic_loss": qf_loss.item(), "actor_losses": actor_losses, "alpha_losses": alpha_losses,
        "log_alpha": log_alpha.item(),
        "after": {"actor": dump(actor), "qf1": dump(qf1), "qf2": dump(qf2),
                  "qf1_target": dump(qf1_target), "qf2_target": dump(qf2_target)},
    }
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "sac_golden.json")
    with open(out, "w") as fh:
        json.dump(doc, fh)
    print(f"wrote {out}: critic loss {doc['critic_loss']:.6f}, actor {actor_losses}, alpha {alpha_losses}")


if __name__ == "__main__":
    main()
