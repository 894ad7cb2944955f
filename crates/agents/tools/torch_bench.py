#!/usr/bin/env python3
"""One-thread PyTorch TD3/DDPG train step, as sfujim's TD3.py / OurDDPG.py; prints iterations/s.

Usage: tools/.venv-torch/bin/python tools/torch_bench.py --algo td3 --obs 11 --act 3 \
           --hidden 400 --batch 100 [--seconds 2]
The first hidden layer has --hidden units and the second 300 (400-300) or --hidden (256-256).
Sampling from a replay buffer is included (numpy randint + tensor indexing, as sfujim's).
Prints iterations per wall second and per CPU second.
"""
import argparse
import copy
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

torch.set_num_threads(1)


def mlp(i, h1, h2, o):
    return nn.ModuleList([nn.Linear(i, h1), nn.Linear(h1, h2), nn.Linear(h2, o)])


class Actor(nn.Module):
    def __init__(self, s, a, h1, h2):
        super().__init__()
        self.l = mlp(s, h1, h2, a)

    def forward(self, x):
        return torch.tanh(self.l[2](F.relu(self.l[1](F.relu(self.l[0](x))))))


class Critic(nn.Module):
    def __init__(self, s, a, h1, h2, twin):
        super().__init__()
        self.q1 = mlp(s + a, h1, h2, 1)
        self.q2 = mlp(s + a, h1, h2, 1) if twin else None

    @staticmethod
    def run(l, sa):
        return l[2](F.relu(l[1](F.relu(l[0](sa)))))

    def forward(self, s, a):
        sa = torch.cat([s, a], 1)
        return self.run(self.q1, sa), (self.run(self.q2, sa) if self.q2 is not None else None)


def measure(step, seconds):
    """Warm up, run `step` for `seconds` (an even count), and print iterations per wall
    second, then per CPU second of this process (the Rust bench reads both)."""
    for _ in range(20):
        step()
    t0, c0 = time.perf_counter(), time.process_time()
    k = 0
    while time.perf_counter() - t0 < seconds or k % 2:
        step()
        k += 1
    print(f"{k / (time.perf_counter() - t0):.1f} {k / (time.process_time() - c0):.1f}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--algo", default="td3")
    p.add_argument("--obs", type=int, default=11)
    p.add_argument("--act", type=int, default=3)
    p.add_argument("--hidden", type=int, default=400)
    p.add_argument("--batch", type=int, default=100)
    p.add_argument("--seconds", type=float, default=2.0)
    args = p.parse_args()
    h1, h2 = (400, 300) if args.hidden == 400 else (args.hidden, args.hidden)
    td3 = args.algo == "td3"
    lr = 1e-3 if args.hidden == 400 else 3e-4
    actor = Actor(args.obs, args.act, h1, h2)
    actor_t = copy.deepcopy(actor)
    critic = Critic(args.obs, args.act, h1, h2, td3)
    critic_t = copy.deepcopy(critic)
    aopt = torch.optim.Adam(actor.parameters(), lr=lr)
    copt = torch.optim.Adam(critic.parameters(), lr=lr)
    n = 20000
    S = torch.randn(n, args.obs)
    A = torch.rand(n, args.act) * 2 - 1
    R = torch.randn(n, 1)
    S2 = torch.randn(n, args.obs)
    ND = torch.ones(n, 1)
    it = 0

    def step():
        nonlocal it
        it += 1
        ind = np.random.randint(0, n, size=args.batch)
        s, a, r, s2, nd = S[ind], A[ind], R[ind], S2[ind], ND[ind]
        with torch.no_grad():
            if td3:
                noise = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
                a2 = (actor_t(s2) + noise).clamp(-1, 1)
                t1, t2 = critic_t(s2, a2)
                tq = r + nd * 0.99 * torch.min(t1, t2)
            else:
                tq = r + nd * 0.99 * critic_t(s2, actor_t(s2))[0]
        q1, q2 = critic(s, a)
        loss = F.mse_loss(q1, tq) + (F.mse_loss(q2, tq) if td3 else 0)
        copt.zero_grad()
        loss.backward()
        copt.step()
        if not td3 or it % 2 == 0:
            al = -critic(s, actor(s))[0].mean()
            aopt.zero_grad()
            al.backward()
            aopt.step()
            with torch.no_grad():
                for net, tgt in ((critic, critic_t), (actor, actor_t)):
                    for pp, tp in zip(net.parameters(), tgt.parameters()):
                        tp.data.copy_(0.005 * pp.data + (1 - 0.005) * tp.data)

    measure(step, args.seconds)


if __name__ == "__main__":
    main()
