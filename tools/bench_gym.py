"""Env steps/s of Gymnasium's MuJoCo v5 envs under a uniform random policy.

Reference for `transfer-bench bench-envs` (which runs this script and prints the ratio).
Prints a JSON list of [env_id, steps_per_second].
"""
import argparse
import json
import time

import gymnasium as gym
import numpy as np

ENVS = ["InvertedPendulum-v5", "InvertedDoublePendulum-v5", "Hopper-v5", "Walker2d-v5",
        "HalfCheetah-v5", "Ant-v5", "Swimmer-v5", "Reacher-v5"]


def steps_per_second(env_id: str, steps: int) -> float:
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(low, high))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=100_000)
    args = parser.parse_args()
    print(json.dumps([[e, steps_per_second(e, args.steps)] for e in ENVS]))
