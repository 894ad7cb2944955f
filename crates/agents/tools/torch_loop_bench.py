#!/usr/bin/env python3
"""Full training-loop speed of sfujim's TD3 / OurDDPG in PyTorch on a Gymnasium env (one
thread): env.step plus one train iteration per step, after 1000 untimed random steps.
Reference for `transfer-bench bench-loop`. Needs torch and gymnasium[mujoco]==1.2.2 in one venv:
  crates/agents/tools/.venv-torch/bin/pip install "gymnasium[mujoco]==1.2.2" mujoco==3.17.0
Prints steps per wall second.
"""
import argparse
import copy
import os
import sys
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(__file__))
from torch_bench import Actor, Critic  # noqa: E402

torch.set_num_threads(1)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--algo", default="td3")
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=3000)
    args = p.parse_args()
    td3 = args.algo == "td3"
    env = gym.make(args.env)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    max_a = float(env.action_space.high[0])
    actor = Actor(obs_dim, act_dim, 400, 300)
    actor_t = copy.deepcopy(actor)
    critic = Critic(obs_dim, act_dim, 400, 300, td3)
    critic_t = copy.deepcopy(critic)
    aopt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    copt = torch.optim.Adam(critic.parameters(), lr=1e-3)
    cap = 1000 + args.steps
    S, A, R, S2, ND = (np.zeros((cap, d), np.float32) for d in (obs_dim, act_dim, 1, obs_dim, 1))
    size, it = 0, 0

    def train():
        nonlocal it
        it += 1
        ind = np.random.randint(0, size, size=100)
        s, a, r, s2, nd = (torch.from_numpy(x[ind]) for x in (S, A, R, S2, ND))
        with torch.no_grad():
            if td3:
                noise = (torch.randn_like(a) * 0.2 * max_a).clamp(-0.5 * max_a, 0.5 * max_a)
                a2 = (max_a * actor_t(s2) + noise).clamp(-max_a, max_a)
                t1, t2 = critic_t(s2, a2)
                tq = r + nd * 0.99 * torch.min(t1, t2)
            else:
                tq = r + nd * 0.99 * critic_t(s2, max_a * actor_t(s2))[0]
        q1, q2 = critic(s, a)
        loss = F.mse_loss(q1, tq) + (F.mse_loss(q2, tq) if td3 else 0)
        copt.zero_grad()
        loss.backward()
        copt.step()
        if not td3 or it % 2 == 0:
            al = -critic(s, max_a * actor(s))[0].mean()
            aopt.zero_grad()
            al.backward()
            aopt.step()
            with torch.no_grad():
                for net, tgt in ((critic, critic_t), (actor, actor_t)):
                    for pp, tp in zip(net.parameters(), tgt.parameters()):
                        tp.data.copy_(0.005 * pp.data + (1 - 0.005) * tp.data)

    state, _ = env.reset(seed=0)
    t0 = None
    for t in range(1000 + args.steps):
        if t == 1000:
            t0 = time.perf_counter()
        if t < 1000:
            action = env.action_space.sample()
        else:
            with torch.no_grad():
                a = max_a * actor(torch.as_tensor(state, dtype=torch.float32).reshape(1, -1)).numpy()[0]
            action = (a + np.random.normal(0, 0.1 * max_a, size=act_dim)).clip(-max_a, max_a)
        nxt, reward, term, trunc, _ = env.step(action)
        S[size], A[size], R[size], S2[size], ND[size] = state, action, reward, nxt, 1.0 - float(term)
        size += 1
        state = nxt
        if t >= 1000:
            train()
        if term or trunc:
            state, _ = env.reset()
    print(f"{args.steps / (time.perf_counter() - t0):.1f}")


if __name__ == "__main__":
    main()
