"""The smallest complete use of transfer_bench: your own agent through figure 4a's procedure
(InvertedPendulum, pole mass x2.5 / x3 / x4 after the first phase), recorded into a results
folder that `transfer-bench run` then fills with TD3 and DDPG, and one report for all three.

    python examples/python/random_agent.py [--out results/fig4a-mine] [--scale 0.02]

The agent is a linear policy with random weights that is never trained ("my_linear"): the
point is the loop, not the learning. Every agent follows the same loop: for each node of its
algorithm (parents first), start from scratch or from the parent's saved agent, train
`node.steps` env steps, and evaluate at every step of `plan.eval_steps(node)`.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import transfer_bench as tb


class LinearAgent:
    """a = tanh(W obs) * max_action; W random, "trained" by not changing at all."""

    def __init__(self, obs_dim: int, act_dim: int, high: np.ndarray, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.w = self.rng.normal(0.0, 0.1, size=(act_dim, obs_dim))
        self.high = high

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.tanh(self.w @ obs) * self.high

    def save(self, folder: str) -> None:
        np.save(os.path.join(folder, "w.npy"), self.w)

    def load_layers(self, folder: str) -> None:
        # "Transfer": this agent has one layer; a real agent copies plan's layer list.
        self.w = np.load(os.path.join(folder, "w.npy"))


def train_node(rec: tb.Recorder, node: tb.Node) -> None:
    env = tb.make(node.env_id, changes=node.changes)
    high = env.action_space.high.astype(np.float64)
    agent = LinearAgent(env.observation_space.shape[0], env.action_space.shape[0], high, node.seed)
    if node.parent is not None and node.transfer is not None:
        agent.load_layers(rec.node_dir(node.parent))
    evals = set(rec.plan.eval_steps(node))
    with rec.node(node) as n:
        obs, _ = env.reset(seed=node.seed)
        n.evaluate(agent.act, 0)
        for step in range(1, node.steps + 1):
            obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                obs, _ = env.reset()
            if step in evals:
                n.evaluate(agent.act, step)
        agent.save(n.dir)
    env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/fig4a-mine")
    ap.add_argument("--scale", type=float, default=0.02)
    args = ap.parse_args()

    # A preset shipped in the package (tb.presets() lists them); a spec file works the same.
    plan = tb.load_plan("paper/fig4a", scale=args.scale, external=["my_linear"])
    with tb.Recorder(args.out, plan, "my_linear") as rec:
        todo = rec.todo()
        print(f"{plan.name}: {len(plan.runs)} runs; my_linear has {len(todo)} nodes to record")
        for node in todo:
            train_node(rec, node)
            print(f"  {node.id}: {rec.status(node)['status']}")
    # The built-in algorithms of the same plan, into the same folder (as `transfer-bench run
    # OUT/spec.toml --out OUT --scale SCALE` would).
    counts = tb.run(os.path.join(args.out, "spec.toml"), args.out, scale=args.scale, jobs=2)
    print(f"built-in algorithms: {counts['done']} phases done, {counts['external']} left to my_linear")
    html = tb.report(args.out)
    metrics = tb.load_metrics(args.out)
    print(metrics.groupby("algorithm").size().to_string())
    print("report:", html)


if __name__ == "__main__":
    sys.exit(main())
