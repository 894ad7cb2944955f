#!/usr/bin/env python3
"""One-thread PyTorch SAC train step as CleanRL's sac_continuous_action.py (its networks and
update: twin Q with targets, tanh-Gaussian actor, autotuned alpha, policy_frequency 2 with the
compensating inner loop); prints iterations per wall second and per CPU second.

Usage: tools/.venv-torch/bin/python tools/torch_sac_bench.py --obs 11 --act 3 \
           --hidden 256 --batch 256 [--seconds 2]
--hidden 400 means 400-300 (the paper's sizes), anything else H-H.
"""
import argparse

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from torch_bench import measure  # the same timing as the TD3 reference

torch.set_num_threads(1)
LOG_STD_MAX, LOG_STD_MIN = 2, -5


class SoftQNetwork(nn.Module):
    def __init__(self, s, a, h1, h2):
        super().__init__()
        self.fc1, self.fc2, self.fc3 = nn.Linear(s + a, h1), nn.Linear(h1, h2), nn.Linear(h2, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class Actor(nn.Module):
    def __init__(self, s, a, h1, h2):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(s, h1), nn.Linear(h1, h2)
        self.fc_mean, self.fc_logstd = nn.Linear(h2, a), nn.Linear(h2, a)
        self.register_buffer("action_scale", torch.ones(a))
        self.register_buffer("action_bias", torch.zeros(a))

    def forward(self, x):
        x = F.relu(self.fc2(F.relu(self.fc1(x))))
        mean, log_std = self.fc_mean(x), torch.tanh(self.fc_logstd(x))
        return mean, LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)

    def get_action(self, x):
        mean, log_std = self(x)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = normal.rsample()
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob -= torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        return action, log_prob.sum(1, keepdim=True)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--obs", type=int, default=11)
    p.add_argument("--act", type=int, default=3)
    p.add_argument("--hidden", type=int, default=256)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--seconds", type=float, default=2.0)
    args = p.parse_args()
    h1, h2 = (400, 300) if args.hidden == 400 else (args.hidden, args.hidden)
    actor = Actor(args.obs, args.act, h1, h2)
    qf1, qf2 = SoftQNetwork(args.obs, args.act, h1, h2), SoftQNetwork(args.obs, args.act, h1, h2)
    qf1_t, qf2_t = SoftQNetwork(args.obs, args.act, h1, h2), SoftQNetwork(args.obs, args.act, h1, h2)
    qf1_t.load_state_dict(qf1.state_dict())
    qf2_t.load_state_dict(qf2.state_dict())
    q_opt = torch.optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=1e-3)
    a_opt = torch.optim.Adam(list(actor.parameters()), lr=3e-4)
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha = log_alpha.exp().item()
    al_opt = torch.optim.Adam([log_alpha], lr=1e-3)
    target_entropy = -float(args.act)
    n = 20000
    S, A = torch.randn(n, args.obs), torch.rand(n, args.act) * 2 - 1
    R, S2, D = torch.randn(n), torch.randn(n, args.obs), torch.zeros(n)
    step_no = 0

    def step():
        nonlocal step_no, alpha
        step_no += 1
        ind = np.random.randint(0, n, size=args.batch)
        s, a, r, s2, d = S[ind], A[ind], R[ind], S2[ind], D[ind]
        with torch.no_grad():
            na, nlp = actor.get_action(s2)
            m = torch.min(qf1_t(s2, na), qf2_t(s2, na)) - alpha * nlp
            y = r + (1 - d) * 0.99 * m.view(-1)
        loss = F.mse_loss(qf1(s, a).view(-1), y) + F.mse_loss(qf2(s, a).view(-1), y)
        q_opt.zero_grad()
        loss.backward()
        q_opt.step()
        if step_no % 2 == 0:
            for _ in range(2):
                pi, lp = actor.get_action(s)
                actor_loss = ((alpha * lp) - torch.min(qf1(s, pi), qf2(s, pi))).mean()
                a_opt.zero_grad()
                actor_loss.backward()
                a_opt.step()
                with torch.no_grad():
                    _, lp = actor.get_action(s)
                alpha_loss = (-log_alpha.exp() * (lp + target_entropy)).mean()
                al_opt.zero_grad()
                alpha_loss.backward()
                al_opt.step()
                alpha = log_alpha.exp().item()
        for net, tgt in ((qf1, qf1_t), (qf2, qf2_t)):
            for pp, tp in zip(net.parameters(), tgt.parameters()):
                tp.data.copy_(0.005 * pp.data + (1 - 0.005) * tp.data)

    measure(step, args.seconds)


if __name__ == "__main__":
    main()
