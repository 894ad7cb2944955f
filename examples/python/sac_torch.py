"""A researcher's own PyTorch SAC (CleanRL-style, written for this example) through figure
4a's procedure with transfer_bench, then TD3 and DDPG trained by `transfer-bench run` in the
same folder, and one report comparing the three.

    pip install torch target/wheels/transfer_bench-*.whl
    python examples/python/sac_torch.py --out results/fig4a-sac --scale 0.1

Needs torch (not in CI: docs/python.md shows the report it made). The loop is the one every
agent follows: for each node of the algorithm, parents first, start fresh or from the parent's
saved networks (copying the plan's layers, resetting the rest, an empty buffer), train
`node.steps` steps, and evaluate at `plan.eval_steps(node)`.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

import transfer_bench as tb
from transfer_bench.torch_layers import copy_layers

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class SoftQ(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 256) -> None:
        super().__init__()
        self.fc1 = nn.Linear(obs_dim + act_dim, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc3 = nn.Linear(hidden, 1)

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        x = F.relu(self.fc1(torch.cat([obs, act], 1)))
        return self.fc3(F.relu(self.fc2(x)))


class Actor(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, high: np.ndarray, hidden: int = 256) -> None:
        super().__init__()
        self.fc1 = nn.Linear(obs_dim, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc_mean = nn.Linear(hidden, act_dim)
        self.fc_logstd = nn.Linear(hidden, act_dim)
        self.register_buffer("scale", torch.tensor(high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor):
        x = F.relu(self.fc2(F.relu(self.fc1(obs))))
        mean = self.fc_mean(x)
        log_std = torch.tanh(self.fc_logstd(x))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return mean, log_std

    def sample(self, obs: torch.Tensor):
        mean, log_std = self(obs)
        normal = torch.distributions.Normal(mean, log_std.exp())
        u = normal.rsample()
        y = torch.tanh(u)
        log_prob = normal.log_prob(u) - torch.log(self.scale * (1 - y.pow(2)) + 1e-6)
        return y * self.scale, log_prob.sum(1, keepdim=True), torch.tanh(mean) * self.scale


class SAC:
    """CleanRL's defaults: 256-256, policy lr 3e-4, Q lr 1e-3, batch 256, gamma 0.99,
    tau 0.005, policy every 2 steps (twice), alpha autotuned towards -|A|."""

    def __init__(self, obs_dim: int, act_dim: int, high: np.ndarray, seed: int) -> None:
        torch.manual_seed(seed)
        self.actor = Actor(obs_dim, act_dim, high)
        self.q1, self.q2 = SoftQ(obs_dim, act_dim), SoftQ(obs_dim, act_dim)
        self.q1_t, self.q2_t = SoftQ(obs_dim, act_dim), SoftQ(obs_dim, act_dim)
        self.q1_t.load_state_dict(self.q1.state_dict())
        self.q2_t.load_state_dict(self.q2.state_dict())
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.target_entropy = -float(act_dim)
        self.reset_optimizers()

    def reset_optimizers(self) -> None:
        self.q_opt = torch.optim.Adam(list(self.q1.parameters()) + list(self.q2.parameters()), lr=1e-3)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=3e-4)
        self.a_opt = torch.optim.Adam([self.log_alpha], lr=1e-3)

    def act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        with torch.no_grad():
            a, _, mean = self.actor.sample(torch.as_tensor(obs, dtype=torch.float32)[None])
        return (mean if deterministic else a)[0].numpy().astype(np.float64)

    def update(self, b: dict[str, torch.Tensor], step: int, gamma: float = 0.99, tau: float = 0.005) -> None:
        alpha = self.log_alpha.exp().item()
        with torch.no_grad():
            a2, logp2, _ = self.actor.sample(b["obs2"])
            q_t = torch.min(self.q1_t(b["obs2"], a2), self.q2_t(b["obs2"], a2)) - alpha * logp2
            y = b["rew"] + (1 - b["done"]) * gamma * q_t
        q_loss = F.mse_loss(self.q1(b["obs"], b["act"]), y) + F.mse_loss(self.q2(b["obs"], b["act"]), y)
        self.q_opt.zero_grad()
        q_loss.backward()
        self.q_opt.step()
        if step % 2 == 0:
            for _ in range(2):
                a, logp, _ = self.actor.sample(b["obs"])
                pi_loss = (self.log_alpha.exp().detach() * logp - torch.min(self.q1(b["obs"], a), self.q2(b["obs"], a))).mean()
                self.pi_opt.zero_grad()
                pi_loss.backward()
                self.pi_opt.step()
                with torch.no_grad():
                    _, logp, _ = self.actor.sample(b["obs"])
                a_loss = (-self.log_alpha.exp() * (logp + self.target_entropy)).mean()
                self.a_opt.zero_grad()
                a_loss.backward()
                self.a_opt.step()
        with torch.no_grad():
            for net, tgt in ((self.q1, self.q1_t), (self.q2, self.q2_t)):
                for p, pt in zip(net.parameters(), tgt.parameters()):
                    pt.mul_(1 - tau).add_(tau * p)

    def state(self) -> dict:
        return {k: getattr(self, k).state_dict() for k in ("actor", "q1", "q2", "q1_t", "q2_t")} | {"log_alpha": self.log_alpha.detach()}

    def load(self, s: dict) -> None:
        for k in ("actor", "q1", "q2", "q1_t", "q2_t"):
            getattr(self, k).load_state_dict(s[k])
        self.log_alpha.data.copy_(s["log_alpha"])


def train_node(rec: tb.Recorder, node: tb.Node, start_steps: int, batch: int = 256) -> None:
    env = tb.make(node.env_id, changes=node.changes)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    high = env.action_space.high.astype(np.float64)
    agent = SAC(obs_dim, act_dim, high, node.seed)
    if node.parent is not None and node.transfer is not None:
        parent = SAC(obs_dim, act_dim, high, node.seed)
        parent.load(torch.load(os.path.join(rec.node_dir(node.parent), "agent.pt")))
        for net in ("actor", "q1", "q2"):
            copy_layers(getattr(parent, net), getattr(agent, net), node.transfer.layers)
            if node.transfer.targets and net != "actor":
                copy_layers(getattr(parent, net), getattr(agent, net + "_t"), node.transfer.layers)
        # Entropy temperature: reset with the output layers (a documented choice of this example).
    buf = {k: np.zeros((node.steps, d), np.float32) for k, d in (("obs", obs_dim), ("act", act_dim), ("rew", 1), ("obs2", obs_dim), ("done", 1))}
    rng = np.random.default_rng(node.seed)
    env.action_space.seed(node.seed)
    evals = set(rec.plan.eval_steps(node))
    with rec.node(node) as n:
        obs, _ = env.reset(seed=node.seed)
        n.evaluate(lambda o: agent.act(o, True), 0)
        for step in range(1, node.steps + 1):
            a = env.action_space.sample().astype(np.float64) if step <= start_steps else agent.act(obs, False)
            obs2, r, term, trunc, _ = env.step(a)
            i = step - 1
            buf["obs"][i], buf["act"][i], buf["rew"][i], buf["obs2"][i], buf["done"][i] = obs, a, r, obs2, float(term)
            obs = obs2
            if term or trunc:
                obs, _ = env.reset()
            if step > start_steps:
                idx = rng.integers(0, step, size=batch)
                agent.update({k: torch.as_tensor(v[idx]) for k, v in buf.items()}, step)
            if step in evals:
                n.evaluate(lambda o: agent.act(o, True), step)
        torch.save(agent.state(), os.path.join(n.dir, "agent.pt"))
    env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/fig4a-sac")
    ap.add_argument("--scale", type=float, default=0.1)
    args = ap.parse_args()
    torch.set_num_threads(1)
    plan = tb.load_plan("paper/fig4a", scale=args.scale, external=["my_sac"])
    with tb.Recorder(args.out, plan, "my_sac") as rec:
        for node in rec.todo():
            train_node(rec, node, start_steps=max(1, round(5000 * args.scale)))
            print(f"{node.id}: {rec.status(node)['status']}, last eval {rec.status(node)['phase_step']}", flush=True)
    tb.run(os.path.join(args.out, "spec.toml"), args.out, scale=args.scale, jobs=2)
    print("report:", tb.report(args.out))
    m = tb.load_metrics(args.out)
    m = m[(m.convention == "weak") & m.metric.isin(["threshold", "jumpstart", "asymptotic", "time_to_threshold"])]
    print(m.pivot_table(index=["condition", "algorithm"], columns="metric", values="value").to_string())


if __name__ == "__main__":
    main()
