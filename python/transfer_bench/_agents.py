"""The Rust agents, shaped like Stable-Baselines3's: ``TD3(env, **config).learn(n)``,
``predict``, ``save``/``load``; ``load_agent`` for a policy a results folder trained, and
``copy_layers`` with the spec's layer grammar.

Training runs the runner's loop: uniform random actions for the first ``start_steps`` env
steps, then the policy with exploration noise; one training iteration per env step from
``start_steps`` on, with the GIL released. The env is any Gymnasium env with Box spaces and a
symmetric action bound (``transfer_bench.make`` or ``gymnasium.make``).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ._native import NativeAgent


def _max_action(env: Any) -> list[float]:
    space = env.action_space
    low = np.asarray(space.low, dtype=np.float64)
    high = np.asarray(space.high, dtype=np.float64)
    if low.ndim != 1 or not np.array_equal(low, -high) or not np.all(high > 0):
        raise ValueError(f"the agents need a symmetric bounded action space, got {space}")
    return [float(h) for h in high]


class _Agent:
    """One agent of algorithm ``ALGORITHM``; see the module docstring."""

    ALGORITHM = ""

    def __init__(self, env: Any = None, seed: int = 0, *, _native: NativeAgent | None = None, **config: Any):
        if _native is None:
            if env is None:
                raise ValueError(f"{type(self).__name__}(env, **config): an env is needed for its sizes")
            obs_dim = int(np.prod(env.observation_space.shape))
            _native = NativeAgent(self.ALGORITHM, json.dumps(config), obs_dim, _max_action(env), int(seed))
        self._native = _native
        self.env = env
        self.seed = int(seed)
        self._obs: np.ndarray | None = None

    def learn(self, total_timesteps: int) -> "_Agent":
        """Trains for ``total_timesteps`` more env steps. The first call resets the env with the
        agent's seed; later calls continue its episode and step count (SB3 would reset both
        unless told ``reset_num_timesteps=False``)."""
        if self.env is None:
            raise ValueError("learn: this agent has no env (pass env= to load)")
        if self._obs is None:
            self._obs, _ = self.env.reset(seed=self.seed)
        obs = np.asarray(self._obs, dtype=np.float64)
        fast = _native_chain(self.env)
        if fast is not None:
            # An env of tb.make with Gymnasium's usual wrappers: the same loop, all in Rust.
            native, limit = fast
            obs, limit._elapsed_steps = self._native.learn_native(
                native, obs, int(total_timesteps), int(limit._elapsed_steps), int(limit._max_episode_steps)
            )
            self._obs = obs
            return self
        for _ in range(int(total_timesteps)):
            action = self._native.act(obs)
            next_obs, reward, terminated, truncated, _ = self.env.step(action)
            next_obs = np.asarray(next_obs, dtype=np.float64)
            self._native.observe(obs, action, float(reward), next_obs, bool(terminated))
            if terminated or truncated:
                next_obs, _ = self.env.reset()
                next_obs = np.asarray(next_obs, dtype=np.float64)
            obs = next_obs
        self._obs = obs
        return self

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """``(action, None)`` as SB3 returns it; ``deterministic=False`` adds the exploration
        noise (or random actions before ``start_steps``)."""
        obs = np.asarray(observation, dtype=np.float64).ravel()
        action = self._native.predict(obs) if deterministic else self._native.act(obs)
        return action, None

    def save(self, path: str) -> None:
        """Writes ``path/agent/`` (weights, Adam state, config; no buffer), which
        ``load`` and ``transfer-bench evaluate path --env ID`` read."""
        self._native.save(str(path))

    @classmethod
    def load(cls, path: str, env: Any = None, seed: int = 0) -> "_Agent":
        """The agent saved at ``path`` (by ``save``, ``transfer-bench train``, or a checkpoint
        folder of a results folder); ``env`` is needed to ``learn`` further."""
        native = NativeAgent.load(str(path), int(seed))
        return _wrap(native, env, seed, cls)

    @property
    def algorithm(self) -> str:
        return self._native.algorithm

    @property
    def config(self) -> dict[str, Any]:
        """Every config field, defaults included."""
        return json.loads(self._native.config_json)

    @property
    def layer_names(self) -> list[str]:
        return list(self._native.layer_names)

    @property
    def num_timesteps(self) -> int:
        """Env steps trained on."""
        return int(self._native.steps)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(algorithm={self.algorithm!r}, steps={self.num_timesteps})"


class TD3(_Agent):
    """TD3 with the TD3 paper's hyperparameters (``transfer-bench algos td3`` lists them)."""

    ALGORITHM = "td3"


class DDPG(_Agent):
    """The TD3 paper's "Our DDPG"."""

    ALGORITHM = "ddpg"


class SAC(_Agent):
    """SAC with CleanRL's defaults."""

    ALGORITHM = "sac"


_CLASSES = {c.ALGORITHM: c for c in (TD3, DDPG, SAC)}


def _wrap(native: NativeAgent, env: Any, seed: int, cls: type | None = None) -> _Agent:
    cls = cls if cls not in (None, _Agent) else _CLASSES.get(native.algorithm, _Agent)
    if cls.ALGORITHM and cls.ALGORITHM != native.algorithm:
        raise ValueError(f"{cls.__name__}.load: the saved agent is {native.algorithm}")
    return cls(env, seed, _native=native)


def load_agent(results_dir: str, run: str | None = None, phase: str | None = None) -> _Agent:
    """The policy that phase ``phase`` (default: the last) of run ``run`` of a results folder
    ended with, on that phase's env and changes (``agent.env``) when they are transfer_bench's
    own; ``run`` may be left out when the folder holds one."""
    native, env_id, changes = NativeAgent.load_phase(str(results_dir), run, phase)
    env = None
    from . import ENV_IDS, make

    if env_id in ENV_IDS:
        env = make(env_id, changes=list(changes))
    agent = _wrap(native, env, 0)
    agent.env_id, agent.changes = env_id, list(changes)
    return agent


def copy_layers(src: _Agent, dst: _Agent, layers: str) -> list[str]:
    """Copies the layers ``layers`` selects (the spec's grammar: ``"l1,l2"``, ``"actor.l3"``)
    from ``src`` into ``dst``, with their target copies, and resets ``dst``'s Adam state, as a
    transfer in a spec does. Returns the destination layers written."""
    return list(dst._native.copy_layers_from(src._native, layers))


def _native_chain(env: Any) -> tuple[Any, Any] | None:
    """(the native env, the TimeLimit) when ``env`` is a ``tb.make`` env under only Gymnasium's
    TimeLimit, OrderEnforcing and PassiveEnvChecker (which change no number), else None."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

    from ._env import TransferBenchEnv

    limit = None
    while True:
        if type(env) is TransferBenchEnv:
            return (env._native, limit) if limit is not None else None
        if type(env) is TimeLimit and limit is None:
            limit = env
        elif type(env) not in (OrderEnforcing, PassiveEnvChecker):
            return None
        env = getattr(env, "env", None)
        if env is None:
            return None
