"""Steps a Gymnasium env in plain Python, as a user would, for the gym: backend's parity test
(crates/envs/tests/gym.rs): the worker must give these numbers bit for bit.

Reads {"id", "seed", "actions": [[...], ...]} as JSON on stdin; `id` is what follows `gym:`.
Resets with `seed`, applies the actions in turn (each converted to the action space's dtype,
as the worker does), resets without a seed whenever an episode ends, and writes one JSON list:
the reset observations and every step's observation, reward and flags, each float as the
integer of its IEEE-754 bits (so that nothing is lost in decimal).

Usage: PYTHON tools/gym_step_reference.py < request.json
"""

import importlib
import json
import os
import struct
import sys

# PyBullet prints its build time to fd 1: keep stdout for the result only.
_out = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def main():
    req = json.load(sys.stdin)
    gym_id = req["id"]
    if ":" in gym_id:
        importlib.import_module(gym_id.split(":")[0])
    else:
        import pybullet_envs_gymnasium  # noqa: F401 (registers the PyBullet ids)
    env = gymnasium.make(gym_id)
    obs, _ = env.reset(seed=req["seed"])
    out = [{"reset": [bits(x) for x in np.asarray(obs, dtype=np.float64)]}]
    for a in req["actions"]:
        obs, reward, terminated, truncated, _ = env.step(np.asarray(a, dtype=np.float64).astype(env.action_space.dtype))
        rec = {
            "obs": [bits(x) for x in np.asarray(obs, dtype=np.float64)],
            "reward": bits(reward),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
        }
        if terminated or truncated:
            obs, _ = env.reset()
            rec["reset"] = [bits(x) for x in np.asarray(obs, dtype=np.float64)]
        out.append(rec)
    json.dump(out, _out)
    _out.flush()


if __name__ == "__main__":
    main()
