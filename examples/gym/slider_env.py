"""A Gymnasium env of your own through transfer-bench's gym: backend, with its own adapter.

Slider-v0: a cart on a rail with viscous friction, pushed by a force in [-1, 1] towards the
origin. Importing this module registers the env with Gymnasium and lists the adapter in
TRANSFER_BENCH_ADAPTERS, where transfer-bench's worker finds it. Use it as
`gym:slider_env:Slider-v0` with this folder on PYTHONPATH (see examples/gym/slider.toml).
"""

import gymnasium
import numpy as np


class SliderEnv(gymnasium.Env):
    """Obs (x, v); reward -x^2 - 0.01 a^2; 200 steps of 0.05 s."""

    def __init__(self):
        self.mass = 1.0
        self.friction = 0.5
        self.dt = 0.05
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
        self.state = np.zeros(2)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.state = np.array([self.np_random.uniform(-1.0, 1.0), 0.0])
        return self.state.copy(), {}

    def step(self, action):
        a = float(np.clip(action[0], -1.0, 1.0))
        x, v = self.state
        v += self.dt * (5.0 * a - self.friction * v) / self.mass
        x += self.dt * v
        self.state = np.array([x, v])
        reward = -(x**2) - 0.01 * a**2
        return self.state.copy(), reward, bool(abs(x) > 5.0), False, {}


class SliderAdapter:
    """The parameters a spec may change, and how."""

    parameters = {"cart.mass": "mass of the cart (kg)", "friction": "viscous friction (N·s/m)"}

    def before_reset(self, env, changes):
        for c in changes:
            if c.param == "cart.mass":
                env.mass = c.apply(env.mass)
            elif c.param == "friction":
                env.friction = c.apply(env.friction)
        if env.mass <= 0:
            raise ValueError(f"cart.mass must stay positive, the change gives {env.mass}")

    def values(self, env):
        return {"cart.mass": env.mass, "friction": env.friction}


gymnasium.register(id="Slider-v0", entry_point=SliderEnv, max_episode_steps=200)
TRANSFER_BENCH_ADAPTERS = {"Slider-v0": SliderAdapter}
