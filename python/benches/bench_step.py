"""env.step through the transfer_bench binding against Gymnasium's own env.step, per env, run
by one script: both made with gymnasium.make (the same wrappers), the same pre-drawn actions,
rounds interleaved so that the machine's noise hits both alike; the median round counts.

    python python/benches/bench_step.py [--steps 20000] [--rounds 5] [--env Hopper-v5 ...]

Two settings, both printed:
- apart: each side in a fresh process of its own, as its users run it. Gymnasium's MuJoCo envs
  import the `mujoco` package, whose import sets MuJoCo's global timer callback (`mjcb_time`),
  which every `mj_step` then calls; a process using only transfer_bench never imports it.
- together: both in one process (the `mujoco` package imported, so both pay the callback).
Goal: >= 1x on every env, >= 2x on InvertedPendulum.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np


def make(side: str, env_id: str):
    if side == "gymnasium":
        import gymnasium

        return gymnasium.make(env_id)
    import transfer_bench

    return transfer_bench.make(env_id)


def actions_for(env, n: int) -> np.ndarray:
    env.action_space.seed(0)
    return np.stack([env.action_space.sample() for _ in range(n)])


def steps_per_s(env, actions: np.ndarray) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.perf_counter() - start)


def worker(side: str, env_id: str, steps: int) -> None:
    env = make(side, env_id)
    actions = actions_for(env, steps)
    steps_per_s(env, actions[:200])  # warm up (the passive checker's first-step checks)
    print(json.dumps({"steps_per_s": steps_per_s(env, actions), "mujoco_imported": "mujoco" in sys.modules}))


def apart(side: str, env_id: str, steps: int) -> float:
    out = subprocess.run(
        [sys.executable, __file__, "--worker", side, env_id, str(steps)], capture_output=True, text=True, check=True
    )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    if side == "transfer_bench" and r["mujoco_imported"]:
        raise SystemExit("transfer_bench imported the mujoco package: the apart setting is not what it says")
    return r["steps_per_s"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--env", nargs="*")
    ap.add_argument("--worker", nargs=3, metavar=("SIDE", "ENV", "STEPS"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.worker[0], a.worker[1], int(a.worker[2]))
        return
    import transfer_bench

    envs = a.env or transfer_bench.ENV_IDS
    print(f"env.step per second, median of {a.rounds} rounds of {a.steps} steps (random actions, reset at episode end)")
    print(f"{'env':<26}{'gymnasium':>11}{'ours apart':>12}{'ratio':>7}{'gymnasium':>11}{'ours together':>15}{'ratio':>7}")
    for env_id in envs:
        theirs, ours = make("gymnasium", env_id), make("transfer_bench", env_id)
        actions = actions_for(ours, a.steps)
        steps_per_s(theirs, actions[:200])
        steps_per_s(ours, actions[:200])
        ga, ta, gt, tt = [], [], [], []
        for _ in range(a.rounds):
            ga.append(apart("gymnasium", env_id, a.steps))
            ta.append(apart("transfer_bench", env_id, a.steps))
            gt.append(steps_per_s(theirs, actions))
            tt.append(steps_per_s(ours, actions))
        m = [statistics.median(x) for x in (ga, ta, gt, tt)]
        print(f"{env_id:<26}{m[0]:>11,.0f}{m[1]:>12,.0f}{m[1] / m[0]:>6.2f}x{m[2]:>11,.0f}{m[3]:>15,.0f}{m[3] / m[2]:>6.2f}x")
        theirs.close()
        ours.close()


if __name__ == "__main__":
    main()
