"""transfer-bench from Python.

The Rust envs (Gymnasium v5 MuJoCo envs, bit for bit, with dynamics changes), the paper's
procedures as a plan your own agent follows, a recorder that writes its evaluations into a
results folder, and the report that compares it with TD3, DDPG and SAC trained by
``transfer-bench run`` in the same folder.

>>> import transfer_bench
>>> env = transfer_bench.make("Hopper-v5", changes=["foot.length*=0.75"])
>>> obs, info = env.reset(seed=0)
"""

from __future__ import annotations

import importlib.util as _util
import os as _os


def _gymnasium_assets() -> str:
    spec = _util.find_spec("gymnasium")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("transfer_bench needs gymnasium==1.2.2 (its model files): pip install gymnasium==1.2.2")
    return _os.path.join(list(spec.submodule_search_locations)[0], "envs", "mujoco", "assets")


# The envs read Gymnasium's own model files, from the installed gymnasium package.
_os.environ.setdefault("TRANSFER_BENCH_ASSETS", _gymnasium_assets())

from . import _native  # noqa: E402
from ._agents import DDPG, SAC, TD3, copy_layers, load_agent  # noqa: E402
from ._env import TransferBenchEnv, envs, make, register_envs  # noqa: E402
from ._evaluate import evaluate  # noqa: E402
from ._plan import BufferMode, Kind, Node, OptimizerMode, Phase, Plan, RoleName, Run, Transfer, load_plan  # noqa: E402
from ._results import load_evals, load_metrics, preset_text, presets, report, run  # noqa: E402
from ._recorder import Recorder  # noqa: E402

ENV_IDS: list[str] = list(_native.ENV_IDS)
"""The env ids: the paper's four, HalfCheetah, Ant, Swimmer, Reacher (all ``-v5``)."""

register_envs()

__all__ = [
    "BufferMode",
    "DDPG",
    "ENV_IDS",
    "Kind",
    "SAC",
    "TD3",
    "copy_layers",
    "load_agent",
    "Node",
    "OptimizerMode",
    "Phase",
    "Plan",
    "Recorder",
    "RoleName",
    "Run",
    "Transfer",
    "TransferBenchEnv",
    "envs",
    "evaluate",
    "load_evals",
    "load_metrics",
    "load_plan",
    "make",
    "preset_text",
    "presets",
    "report",
    "run",
]
