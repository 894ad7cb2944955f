"""A spec's plan, as the Rust runner compiles it: runs, their phases, and the training nodes
(shared phases trained once) your agent trains in order."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Literal

from ._native import plan_json

#: An experiment kind, as specs name it (plan.json's ``kind``).
Kind = Literal["baseline", "multi_task", "dynamics_change", "chain", "detect_change"]
#: What a run is for (``Run.role["role"]``).
RoleName = Literal["solo", "reference", "transfer", "change"]
#: What a transfer does with the optimizer state.
OptimizerMode = Literal["reset", "keep"]
#: What a transfer does with the replay buffer.
BufferMode = Literal["clear", "keep"]


@dataclass(frozen=True)
class Transfer:
    """How a phase starts from its parent: the layers to copy (patterns such as ``"l2"`` or
    ``"actor.l1"``, in your own network's terms), whether the target networks get them too,
    and whether the optimizer state and the replay buffer are reset (``"reset"``/``"clear"``)
    or kept."""

    layers: list[str]
    targets: bool
    optimizer: OptimizerMode
    buffer: BufferMode


@dataclass(frozen=True)
class Node:
    """One training unit: ``steps`` env steps of ``algorithm`` (seed ``seed``) on ``env_id``
    with ``changes``, starting fresh (``parent`` is None) or from the final agent of node
    ``parent`` through ``transfer``. Runs that share a prefix share its nodes."""

    id: str
    parent: str | None
    algorithm: str
    seed: int
    env_id: str
    changes: list[str]
    steps: int
    transfer: Transfer | None
    runs: list[str]


@dataclass(frozen=True)
class Phase:
    """One phase of a run: ``name`` (``source``, ``target``, ``pre``, ``post`` ...), its node,
    and where it sits on the run's step axis (``step_offset``)."""

    name: str
    node: str
    env_id: str
    changes: list[str]
    steps: int
    step_offset: int
    transfer: Transfer | None


@dataclass(frozen=True)
class Run:
    """One run: an algorithm and seed through a chain of phases, with its role in the
    experiment (``role["role"]``: ``solo``, ``reference``, ``transfer``, ``change``)."""

    id: str
    experiment: str
    #: A built-in kind, or the name of one registered in Rust (``tb_bench::kinds::register``).
    kind: Kind | str
    condition: str
    algorithm: str
    seed: int
    role: dict[str, Any]
    phases: list[Phase]


def _transfer(t: dict[str, Any] | None) -> Transfer | None:
    if t is None:
        return None
    layers = [p.strip() for p in t["layers"].split(",") if p.strip()]
    return Transfer(layers, bool(t.get("targets", True)), t.get("optimizer", "reset"), t.get("buffer", "clear"))


@dataclass(frozen=True)
class Plan:
    """The compiled plan of a spec (``load_plan``). ``raw`` is plan.json as a dict."""

    name: str
    hash: str
    scale: float
    spec_text: str
    raw: dict[str, Any] = field(repr=False)

    @property
    def external(self) -> list[str]:
        """The external algorithms (yours), recorded by ``Recorder``."""
        return list(self.raw.get("external", []))

    @property
    def eval_every(self) -> int:
        """Env steps between evaluations (also one at step 0 and one at the end of a phase)."""
        return int(self.raw["loop_config"]["eval_every"])

    @property
    def eval_episodes(self) -> int:
        """Episodes per evaluation."""
        return int(self.raw["loop_config"]["eval_episodes"])

    @property
    def eval_seed_offset(self) -> int:
        """The evaluation env of a node with seed ``s`` is reset with seed ``s + offset`` at
        the first episode of every evaluation (``evaluate`` does this)."""
        return int(self.raw["loop_config"]["eval_seed_offset"])

    @property
    def runs(self) -> list[Run]:
        """Every run, in plan order."""
        out = []
        for r in self.raw["runs"]:
            phases = [
                Phase(
                    p["name"],
                    p["node"],
                    p["env"]["id"],
                    list(p["env"].get("changes", [])),
                    int(p["steps"]),
                    int(p["step_offset"]),
                    _transfer(p.get("transfer_in")),
                )
                for p in r["phases"]
            ]
            role = r["role"] if isinstance(r["role"], dict) else {"role": r["role"]}
            out.append(Run(r["id"], r["experiment"], r["kind"], r["condition"], r["algo"], int(r["seed"]), role, phases))
        return out

    def nodes(self, algorithm: str | None = None) -> list[Node]:
        """The training nodes (of ``algorithm`` when given), parents before children: train
        them in this order, each once."""
        out = []
        for n in self.raw["nodes"]:
            if algorithm is not None and n["algo"] != algorithm:
                continue
            out.append(
                Node(
                    n["id"],
                    n.get("parent"),
                    n["algo"],
                    int(n["seed"]),
                    n["env"]["id"],
                    list(n["env"].get("changes", [])),
                    int(n["steps"]),
                    _transfer(n.get("transfer_in")),
                    list(n["runs"]),
                )
            )
        return out

    def node(self, node_id: str) -> Node:
        """Node ``node_id``."""
        for n in self.nodes():
            if n.id == node_id:
                return n
        raise KeyError(f"the plan has no node {node_id!r}")

    def eval_steps(self, node: Node) -> list[int]:
        """The phase steps at which ``node`` is evaluated: 0, every ``eval_every``, and the end."""
        steps = list(range(0, node.steps, max(self.eval_every, 1)))
        return steps + [node.steps]


def load_plan(spec: str | os.PathLike[str], scale: float = 1.0, external: list[str] | None = None) -> Plan:
    """Compiles spec file ``spec`` (or a preset name such as ``"paper/fig4a"``, see
    ``presets()``) at ``scale`` exactly as ``transfer-bench run --scale`` does.

    ``external`` names your own algorithms (e.g. ``["my_sac"]``): the plan then holds their
    runs beside the built-in ones (as if the spec had ``external_algorithms = [...]``), and a
    ``Recorder`` writes their results. A bad spec raises ``ValueError`` with the CLI's message
    (file, line, field, valid choices)."""
    text_json, text = plan_json(os.fspath(spec), float(scale), list(external or []))
    raw = json.loads(text_json)
    return Plan(raw["name"], raw["hash"], float(raw["scale"]), text, raw)
