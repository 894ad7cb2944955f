#!/usr/bin/env python3
"""Golden values from PyTorch for the tb-agents MLP engine (tests/torch_golden.rs reads them).

Run:  tools/.venv-torch/bin/python tools/torch_golden.py   (writes tests/data/torch_golden.json)

Small fixed networks, weights and inputs given here by formula (and written to the JSON, which
the Rust test reads, so the formula need not be repeated there):
  actor  3-5-4-2, ReLU, ReLU, tanh, output scaled by max_action = [2.0, 0.5]
  critic concat(obs 3, act 2) = 5-6-4-1, ReLU, ReLU, identity
For each: outputs, gradients of F.mse_loss w.r.t. every parameter, and every parameter after
each of three torch.optim.Adam steps on that loss (same batch each step). Also the gradient of
the TD3 actor loss -critic(s, actor(s)).mean() w.r.t. the actor's parameters.

Then whole training iterations, written as sfujim's TD3.py / OurDDPG.py (one Adam over both
critics, as his Critic module): TD3 and DDPG, two iterations each on one fixed batch, every
network's parameters after each. noise_clip = 0 makes the target policy noise exactly zero, so
no random numbers need to be shared; everything else (clipped double Q, delayed actor update,
soft updates) runs as in the paper.
"""
import copy
import json
import math
import os

import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_num_threads(1)
torch.set_default_dtype(torch.float32)


def fill(t, salt):
    n = t.numel()
    vals = [0.6 * math.sin(1.37 * i + salt) for i in range(n)]
    with torch.no_grad():
        t.copy_(torch.tensor(vals, dtype=torch.float32).reshape(t.shape))


class Actor(nn.Module):
    def __init__(self, sizes, max_action):
        super().__init__()
        self.l1 = nn.Linear(sizes[0], sizes[1])
        self.l2 = nn.Linear(sizes[1], sizes[2])
        self.l3 = nn.Linear(sizes[2], sizes[3])
        self.max_action = max_action

    def forward(self, s):
        a = F.relu(self.l1(s))
        a = F.relu(self.l2(a))
        return self.max_action * torch.tanh(self.l3(a))


class Critic(nn.Module):
    def __init__(self, sizes):
        super().__init__()
        self.l1 = nn.Linear(sizes[0], sizes[1])
        self.l2 = nn.Linear(sizes[1], sizes[2])
        self.l3 = nn.Linear(sizes[2], sizes[3])

    def forward(self, s, a):
        q = F.relu(self.l1(torch.cat([s, a], 1)))
        q = F.relu(self.l2(q))
        return self.l3(q)


def init(net, base):
    for k, (name, p) in enumerate(net.named_parameters()):
        fill(p, base + 0.5 * k)


def tensors(net):
    return {n: p.detach().tolist() for n, p in net.named_parameters()}


def grads(net):
    return {n: p.grad.detach().tolist() for n, p in net.named_parameters()}


def adam_steps(net, loss_fn, lr):
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    after = []
    for _ in range(3):
        opt.zero_grad()
        loss_fn().backward()
        opt.step()
        after.append(tensors(net))
    return after


def grid(rows, cols, salt):
    return torch.tensor([[math.cos(0.9 * (r * cols + c) + salt) for c in range(cols)] for r in range(rows)],
                        dtype=torch.float32)


def train_case(td3):
    obs, act, batch = 3, 2, 4
    max_action = torch.tensor([2.0, 0.5])
    lr, tau, gamma, policy_freq = 0.05, 0.1, 0.99, 2
    actor = Actor([obs, 6, 5, act], max_action)
    init(actor, 1.0)
    critics = [Critic([obs + act, 6, 5, 1]) for _ in range(2 if td3 else 1)]
    for k, c in enumerate(critics):
        init(c, 5.0 + 2.0 * k)
    actor_t = copy.deepcopy(actor)
    critics_t = [copy.deepcopy(c) for c in critics]
    actor_opt = torch.optim.Adam(actor.parameters(), lr=lr)
    critic_opt = torch.optim.Adam([p for c in critics for p in c.parameters()], lr=lr)
    s, a = grid(batch, obs, 0.5), 0.9 * grid(batch, act, 0.6)
    r, s2 = grid(batch, 1, 0.7), grid(batch, obs, 0.8)
    nd = torch.tensor([[1.0], [0.0], [1.0], [1.0]])
    nets = lambda: dict([("actor", actor)] + [(f"critic{k + 1}", c) for k, c in enumerate(critics)]
                        + [("actor_target", actor_t)]
                        + [(f"critic{k + 1}_target", c) for k, c in enumerate(critics_t)])
    start = {n: tensors(m) for n, m in nets().items()}
    after = []
    for total_it in (1, 2):
        with torch.no_grad():
            noise = (torch.randn_like(a) * 0.2 * max_action).clamp(-0.0, 0.0)
            next_action = torch.max(torch.min(actor_t(s2) + noise, max_action), -max_action)
            target_q = torch.min(*[c(s2, next_action) for c in critics_t]) if td3 else critics_t[0](s2, next_action)
            target_q = r + nd * gamma * target_q
        critic_loss = sum(F.mse_loss(c(s, a), target_q) for c in critics)
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        actor_loss = None
        if not td3 or total_it % policy_freq == 0:
            actor_loss = -critics[0](s, actor(s)).mean()
            actor_opt.zero_grad()
            actor_loss.backward()
            actor_opt.step()
            with torch.no_grad():
                for net, tgt in list(zip(critics, critics_t)) + [(actor, actor_t)]:
                    for p, tp in zip(net.parameters(), tgt.parameters()):
                        tp.data.copy_(tau * p.data + (1 - tau) * tp.data)
        after.append(dict(critic_loss=critic_loss.item(),
                          actor_loss=None if actor_loss is None else actor_loss.item(),
                          params={n: tensors(m) for n, m in nets().items()}))
    return dict(obs_dim=obs, max_action=max_action.tolist(), hidden=[6, 5], batch=batch, lr=lr, tau=tau,
                gamma=gamma, policy_freq=policy_freq, obs=s.tolist(), action=a.tolist(),
                reward=r.squeeze(1).tolist(), next_obs=s2.tolist(), not_done=nd.squeeze(1).tolist(),
                start=start, after=after)


def main():
    batch, obs, act = 4, 3, 2
    max_action = torch.tensor([2.0, 0.5])
    s = grid(batch, obs, 0.1)
    a = grid(batch, act, 0.2)
    y_actor = 0.8 * grid(batch, act, 0.3)
    y_critic = 2.0 * grid(batch, 1, 0.4)
    lr = 0.01

    actor = Actor([obs, 5, 4, act], max_action)
    init(actor, 0.0)
    actor_w0 = tensors(actor)
    out = actor(s)
    loss = F.mse_loss(out, y_actor)
    actor.zero_grad()
    loss.backward()
    actor_case = dict(sizes=[obs, 5, 4, act], max_action=max_action.tolist(), weights=actor_w0,
                      input=s.tolist(), target=y_actor.tolist(), output=out.detach().tolist(),
                      loss=loss.item(), grads=grads(actor), lr=lr,
                      adam=adam_steps(actor, lambda: F.mse_loss(actor(s), y_actor), lr))

    critic = Critic([obs + act, 6, 4, 1])
    init(critic, 3.0)
    critic_w0 = tensors(critic)
    q = critic(s, a)
    loss = F.mse_loss(q, y_critic)
    critic.zero_grad()
    loss.backward()
    critic_case = dict(sizes=[obs + act, 6, 4, 1], weights=critic_w0, obs=s.tolist(), act=a.tolist(),
                       target=y_critic.tolist(), output=q.detach().tolist(), loss=loss.item(),
                       grads=grads(critic), lr=lr,
                       adam=adam_steps(critic, lambda: F.mse_loss(critic(s, a), y_critic), lr))

    # TD3 actor loss through a fixed critic (fresh copies of the initial weights).
    actor2 = Actor([obs, 5, 4, act], max_action)
    actor2.load_state_dict({k: torch.tensor(v) for k, v in actor_w0.items()})
    critic2 = Critic([obs + act, 6, 4, 1])
    critic2.load_state_dict({k: torch.tensor(v) for k, v in critic_w0.items()})
    actor_loss = -critic2(s, actor2(s)).mean()
    actor_loss.backward()
    policy_case = dict(actor_loss=actor_loss.item(), actor_grads=grads(actor2))

    doc = dict(generator="tools/torch_golden.py", torch_version=torch.__version__, actor=actor_case,
               critic=critic_case, policy_gradient=policy_case,
               td3_iterations=train_case(True), ddpg_iterations=train_case(False))
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "tests", "data", "torch_golden.json")
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
    print("wrote", os.path.normpath(path))


if __name__ == "__main__":
    main()
