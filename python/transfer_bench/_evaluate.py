"""The evaluation protocol of the runner, for your own policy."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def evaluate(
    policy: Callable[[np.ndarray], Any], env: Any, episodes: int = 10, seed: int | None = None
) -> tuple[list[float], list[int]]:
    """Runs ``episodes`` episodes of the deterministic ``policy`` (observation -> action, no
    exploration noise) on ``env`` and returns their returns and lengths.

    Seeding as the runner's: the first episode resets with ``seed`` (the node's seed plus the
    plan's ``eval_seed_offset``), the others continue the env's reset-noise stream, so an
    evaluation is reproducible and the same for every algorithm. Use an env of its own (the
    runner keeps one per node beside the training env)."""
    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: must be at least 1")
    returns: list[float] = []
    lengths: list[int] = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed if i == 0 else None)
        ret, length = 0.0, 0
        while True:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            ret += float(reward)
            length += 1
            if terminated or truncated:
                break
        returns.append(ret)
        lengths.append(length)
    return returns, lengths
