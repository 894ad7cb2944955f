"""Stable-Baselines3's TD3 through figure 4a's procedure (InvertedPendulum, pole mass x2.5 /
x3 / x4 after the first phase), beside the benchmark's own TD3 and DDPG, into one report.

    pip install transfer_bench-*.whl stable-baselines3
    python examples/python/sb3_td3.py [--out results/fig4a-sb3] [--scale 0.02]

SB3's TD3 gets the plan's own TD3 settings (``sb3.paper_kwargs``: the TD3 paper's, scaled as
the spec says), so the comparison is of implementations, not of hyperparameters. Layers move
between SB3 policies as the spec's transfer says (hidden layers 1 and 2; the output layers and
the buffer start fresh).
"""

from __future__ import annotations

import argparse
import os

import torch
from stable_baselines3 import TD3

import transfer_bench as tb
from transfer_bench.integrations import sb3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/fig4a-sb3")
    ap.add_argument("--scale", type=float, default=0.02)
    args = ap.parse_args()
    torch.set_num_threads(1)
    plan = tb.load_plan("paper/fig4a", scale=args.scale, external=["sb3_td3"])

    def make_model(env, seed):
        return TD3("MlpPolicy", env, seed=seed, verbose=0, **sb3.paper_kwargs(plan, "td3", env))

    sb3.train(plan, args.out, "sb3_td3", make_model)
    tb.run(os.path.join(args.out, "spec.toml"), args.out, scale=args.scale, jobs=2)
    print("report:", tb.report(args.out))
    m = tb.load_metrics(args.out)
    m = m[(m.convention == "weak") & m.metric.isin(["jumpstart", "asymptotic"])]
    print(m.pivot_table(index=["condition", "algorithm"], columns="metric", values="value").to_string())


if __name__ == "__main__":
    main()
