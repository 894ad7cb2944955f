"""The envs as ``gymnasium.Env``: the same spaces as Gymnasium's v5 envs, steps bitwise equal
to them (float64 actions), dynamics changes applied to the model before it is compiled."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ._native import ENV_IDS, NativeEnv, envs_json, max_episode_steps

NAMESPACE = "transfer_bench"


class TransferBenchEnv(gymnasium.Env):
    """One env: ``TransferBenchEnv("Hopper-v5", changes=["foot.length*=0.75"], **kwargs)``.

    ``kwargs`` are Gymnasium's constructor arguments of that env (``reset_noise_scale``,
    ``frame_skip``, ``healthy_reward`` ...); an unknown one raises ``ValueError`` naming the
    valid ones, and so does a change of a parameter the env does not have.

    Reset noise is drawn as Gymnasium draws it (same distributions) from the env's own seeded
    generator: ``reset(seed=s)`` is reproducible, but its bits differ from Gymnasium's for the
    same seed. Steps from the same state are bitwise Gymnasium's.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 50}

    def __init__(
        self,
        env_id: str,
        changes: Sequence[str] = (),
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_id: int | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(changes, str):
            changes = [changes]
        self._native = NativeEnv(env_id, list(changes), json.dumps(kwargs))
        self.env_id = env_id
        low, high = self._native.observation_bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        alow, ahigh = self._native.action_bounds()
        self.action_space = spaces.Box(alow.astype(np.float32), ahigh.astype(np.float32), dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self._native.dt))}
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: valid are {self.metadata['render_modes']} or None")
        self.render_mode = render_mode
        self._size = (height, width)
        self._camera = -1 if camera_id is None else camera_id
        self._renderer: Any = None

    @property
    def changes(self) -> list[str]:
        """The dynamics changes, in canonical form."""
        return list(self._native.changes)

    @property
    def dt(self) -> float:
        """Simulated seconds per step."""
        return self._native.dt

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts an episode; ``seed`` reseeds the reset noise (``None`` continues it)."""
        super().reset(seed=seed)
        obs = self._native.reset(seed)
        return obs, {}

    def step(self, action):
        """Applies ``action`` (cast to float64, as MuJoCo's ``ctrl`` is)."""
        a = np.ascontiguousarray(action, dtype=np.float64).reshape(-1)
        obs, reward, terminated, truncated = self._native.step(a)
        return obs, reward, terminated, truncated, {}

    def set_state(self, qpos, qvel) -> np.ndarray:
        """Sets joint positions and velocities (Gymnasium's ``MujocoEnv.set_state``); returns
        the observation of that state."""
        return self._native.set_state(
            np.ascontiguousarray(qpos, dtype=np.float64), np.ascontiguousarray(qvel, dtype=np.float64)
        )

    def state_vector(self) -> np.ndarray:
        """``qpos`` and ``qvel`` joined, as Gymnasium's ``state_vector()``."""
        return np.concatenate([self._native.qpos(), self._native.qvel()])

    def model_xml(self) -> str:
        """The changed model as MuJoCo XML."""
        return self._native.model_xml()

    def render(self):
        """An image of the current state through the ``mujoco`` package (``render_mode`` of
        ``rgb_array`` or ``depth_array``)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array'")
            return None
        if self._renderer is None:
            try:
                import mujoco
            except ImportError as e:
                raise gymnasium.error.DependencyNotInstalled(
                    "rendering needs the mujoco package: pip install mujoco==3.17.0"
                ) from e
            model = mujoco.MjModel.from_xml_string(self.model_xml())
            self._mj = (mujoco, model, mujoco.MjData(model))
            self._renderer = mujoco.Renderer(model, *self._size)
        mujoco, model, data = self._mj
        data.qpos[:] = self._native.qpos()
        data.qvel[:] = self._native.qvel()
        mujoco.mj_forward(model, data)
        if self.render_mode == "depth_array":
            self._renderer.enable_depth_rendering()
        self._renderer.update_scene(data, camera=self._camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make(env_id: str, changes: Sequence[str] = (), **kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make("transfer_bench/" + env_id, changes=changes, **kwargs)``: the env with
    Gymnasium's usual wrappers (time limit of 1000 steps, order enforcing, passive checker)."""
    if env_id.startswith(NAMESPACE + "/"):
        env_id = env_id[len(NAMESPACE) + 1 :]
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env `{env_id}`; valid: {', '.join(ENV_IDS)}")
    return gymnasium.make(f"{NAMESPACE}/{env_id}", changes=list(changes), **kwargs)


def register_envs() -> None:
    """Registers ``transfer_bench/<id>`` for every env (done on import), with Gymnasium's
    episode limits (1000 steps, Reacher 50)."""
    for env_id in ENV_IDS:
        name = f"{NAMESPACE}/{env_id}"
        if name not in gymnasium.registry:
            gymnasium.register(
                id=name,
                entry_point="transfer_bench._env:TransferBenchEnv",
                kwargs={"env_id": env_id},
                max_episode_steps=max_episode_steps(env_id),
            )


def envs() -> list[dict[str, Any]]:
    """Every env with its observation and action sizes, episode limit and changeable
    parameters (name, default, unit, doc), as ``transfer-bench envs`` lists them."""
    return json.loads(envs_json())
