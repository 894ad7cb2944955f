"""The Rust agents' `learn()` from Python against the CLI's `transfer-bench train` on the same
env, steps and config, in one script: rounds interleaved so that the machine's noise hits both
alike; the median round counts. The CLI's run evaluates only at its first and last step (one
episode each) and writes its files; `learn()` evaluates nothing.

    python python/benches/bench_learn.py [--env Hopper-v5] [--steps 5000] [--rounds 3] [--bin target/release/transfer-bench]

Goal: learn() within 5% of the CLI (ratio >= 0.95).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import transfer_bench as tb


def main() -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", default="Hopper-v5")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--bin", default=os.path.join(here, "..", "..", "target", "release", "transfer-bench"))
    a = ap.parse_args()
    start = 1000
    learn_s, cli_s = [], []
    for r in range(a.rounds):
        t = time.perf_counter()
        tb.TD3(tb.make(a.env), seed=r, start_steps=start).learn(total_timesteps=a.steps)
        learn_s.append(time.perf_counter() - t)
        with tempfile.TemporaryDirectory() as d:
            cmd = [a.bin, "train", "--env", a.env, "--algo", "td3", "--steps", str(a.steps), "--seed", str(r),
                   "--set", f"start_steps={start}", "--set", f"loop.eval_every={a.steps}", "--set", "loop.eval_episodes=1",
                   "--set", f"loop.checkpoint_every={a.steps}", "--quiet", "--out", os.path.join(d, "out")]
            t = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            cli_s.append(time.perf_counter() - t)
    learn, cli = statistics.median(learn_s), statistics.median(cli_s)
    print(f"TD3 on {a.env} at the TD3 paper's sizes, {a.steps} steps ({start} random), median of {a.rounds} rounds")
    print("| side | seconds | steps/s |")
    print("|---|---|---|")
    print(f"| tb.TD3(...).learn() | {learn:.1f} | {a.steps / learn:.0f} |")
    print(f"| transfer-bench train | {cli:.1f} | {a.steps / cli:.0f} |")
    print(f"ratio learn/CLI (steps/s): {cli / learn:.2f} (goal >= 0.95)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
