"""Recording your own algorithm's training into a results folder, in the store's layout, so
that ``transfer-bench report`` treats it exactly like a built-in algorithm."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from ._env import make
from ._evaluate import evaluate
from ._native import NativeFolder
from ._plan import Node, Plan


class NodeRecording:
    """One node being recorded (``Recorder.node``): evaluate and record, then leave the
    ``with`` block (the node is done once its evaluation at the last step is recorded)."""

    def __init__(self, rec: "Recorder", node: Node, evals: list[dict[str, Any]]) -> None:
        self._rec = rec
        self.node = node
        self.evals = evals
        """The evaluations recorded so far (kept from an earlier attempt up to ``resume_step``)."""
        self.dir = rec._native.node_dir(node.id)
        """The node's folder: save your agent here (a child node transfers from it)."""
        self._eval_env: Any = None
        self._started = time.monotonic()

    @property
    def last_step(self) -> int:
        """The phase step of the last recorded evaluation, -1 if none."""
        return self.evals[-1]["phase_step"] if self.evals else -1

    def record(self, phase_step: int, returns: list[float], lengths: list[int]) -> None:
        """Records an evaluation after ``phase_step`` env steps of this node (atomically: a
        kill leaves the files as they were before or after)."""
        self._rec._native.record(self.node.id, int(phase_step), [float(r) for r in returns], [int(n) for n in lengths])
        self.evals.append({"phase_step": int(phase_step), "returns": list(returns), "lengths": list(lengths)})

    def evaluate(self, policy: Callable[[np.ndarray], Any], phase_step: int) -> tuple[list[float], list[int]]:
        """Evaluates ``policy`` with the runner's protocol on the node's own evaluation env
        (its env and changes; seeded with the node's seed plus ``eval_seed_offset``) and
        records it at ``phase_step``."""
        if self._eval_env is None:
            self._eval_env = make(self.node.env_id, changes=self.node.changes)
        plan = self._rec.plan
        returns, lengths = evaluate(policy, self._eval_env, plan.eval_episodes, seed=self.node.seed + plan.eval_seed_offset)
        self.record(phase_step, returns, lengths)
        return returns, lengths

    def close(self) -> None:
        """Closes the node's evaluation env (the recorder does it when the block ends)."""
        if self._eval_env is not None:
            self._eval_env.close()
            self._eval_env = None


class Recorder:
    """Writes the results of your algorithm into results folder ``dir`` for ``plan`` (from
    ``load_plan(spec, scale, external=[algorithm])``).

    The folder gets the spec and plan (a folder of another plan is refused, as by ``transfer-bench
    run``), so ``transfer-bench run DIR/spec.toml --out DIR --scale S`` trains the built-in
    algorithms of the same plan into it, and ``transfer-bench report DIR`` compares them all.

    >>> with Recorder("results/mine", plan, "my_sac") as rec:
    ...     for node in rec.todo():
    ...         with rec.node(node) as n:
    ...             ...  # train, calling n.evaluate(policy, step) at every step of plan.eval_steps(node)

    It holds the folder until ``close()`` or the end of the ``with`` block: shared with
    ``transfer-bench run --shard I/N`` runners (``--shard 0/1`` runs the whole plan beside it),
    while a whole-plan ``transfer-bench run`` is refused with a clear error until then.
    """

    def __init__(self, dir: str | os.PathLike[str], plan: Plan, algorithm: str | None = None) -> None:
        if algorithm is None:
            if len(plan.external) != 1:
                raise ValueError(f"the plan has external algorithms {plan.external}: say which one this recorder records")
            algorithm = plan.external[0]
        self.dir = os.fspath(dir)
        self.plan = plan
        self.algorithm = algorithm
        self._native = NativeFolder(self.dir, json.dumps(plan.raw), plan.spec_text, algorithm)

    def status(self, node: Node | str) -> dict[str, Any]:
        """``status.json`` of a node: status (pending, running, done, diverged, failed),
        phase_step, error, wall_s."""
        return json.loads(self._native.status(node if isinstance(node, str) else node.id))

    def is_done(self, node: Node | str) -> bool:
        """Whether the node has ended (done or diverged): skip it on a rerun."""
        return self.status(node)["status"] in ("done", "diverged")

    def todo(self) -> list[Node]:
        """This algorithm's nodes still to record, parents first: not ended, and not below a
        node that diverged (those can never start; the Rust runner calls them blocked)."""
        out, dead = [], set()
        for n in self.plan.nodes(self.algorithm):
            status = self.status(n)["status"]
            if n.parent in dead or status == "diverged":
                dead.add(n.id)
            elif status != "done":
                out.append(n)
        return out

    def node_dir(self, node: Node | str) -> str:
        """A node's folder (where its agent was saved: a child loads its parent's from here)."""
        return self._native.node_dir(node if isinstance(node, str) else node.id)

    @contextmanager
    def node(self, node: Node, resume_step: int = 0) -> Iterator[NodeRecording]:
        """Records ``node``: its lock is held for the block; only the evaluations before
        ``resume_step`` are kept (the step of your own checkpoint; 0, the default, starts
        over), so evaluate again from ``resume_step`` on. Leaving the block after the
        evaluation at the last step marks the node done; an exception marks it failed (a
        ``FloatingPointError`` diverged, Ctrl-C leaves it to resume) and is re-raised."""
        evals = json.loads(self._native.start(node.id, int(resume_step)))
        rec = NodeRecording(self, node, evals)
        try:
            yield rec
        except FloatingPointError as e:
            self._native.finish(node.id, "diverged", time.monotonic() - rec._started, str(e))
            raise
        except (KeyboardInterrupt, SystemExit):
            self._native.finish(node.id, "interrupted", time.monotonic() - rec._started)
            raise
        except BaseException as e:
            self._native.finish(node.id, "failed", time.monotonic() - rec._started, f"{type(e).__name__}: {e}")
            raise
        else:
            wall = time.monotonic() - rec._started
            try:
                self._native.finish(node.id, "done", wall)
            except ValueError as e:
                self._native.finish(node.id, "failed", wall, str(e))
                raise
        finally:
            rec.close()

    def close(self) -> None:
        """Releases the folder (so that ``transfer-bench run`` can take it)."""
        self._native.close()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def builtin_command(self) -> list[str]:
        """The command (argv) that trains the plan's built-in algorithms into the same folder."""
        spec = os.path.join(self.dir, "spec.toml")
        return ["transfer-bench", "run", spec, "--out", self.dir, "--scale", repr(self.plan.scale)]
