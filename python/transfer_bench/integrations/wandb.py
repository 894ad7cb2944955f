"""Weights & Biases logging of a results folder (optional: needs wandb).

The same scalars as the folder's TensorBoard events (``runs/<run>/tensorboard``): ``eval/return``
(each evaluation's mean return) and ``train/<name>`` (each ``train.csv`` column: critic_loss,
q_mean, steps_per_s, ...), on the run's step axis (earlier phases included), one W&B run per
results run, named by its id, grouped by its experiment, with the run's manifest as config
(algorithm, seed, condition, agent config, loop). Each run is logged once it is done, and once
per entity, project and mode: ``runs/<run>/wandb.json`` records what was logged where, and a
run whose rows are unchanged is not logged there again::

    from transfer_bench.integrations import wandb as tb_wandb
    tb_wandb.log_folder("results/fig4a", project="fig4a")      # mode="offline" without an account

``transfer-bench run|report DIR --wandb PROJECT`` (or the spec's ``[report] wandb = "PROJECT"``)
calls this module (``python -m transfer_bench.integrations.wandb DIR --project PROJECT``).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import os
import sys
from typing import Any

MARKER = "wandb.json"
_NOT_SCALARS = {"phase", "global_step", "phase_step", "wall_time", "episodes", "iterations"}


def _rows(path: str) -> list[dict[str, str]]:
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def scalars(run_dir: str) -> list[tuple[int, dict[str, float]]]:
    """The run's scalars by global step, ascending, as TensorBoard has them (at a step that a
    phase's last evaluation and the next phase's first share, the later one)."""
    by_step: dict[int, dict[str, float]] = {}
    means: dict[tuple[str, int], list[float]] = {}
    for r in _rows(os.path.join(run_dir, "evals.csv")):
        means.setdefault((r["phase"], int(r["global_step"])), []).append(float(r["return"]))
    for (_, step), rets in means.items():
        by_step.setdefault(step, {})["eval/return"] = sum(rets) / len(rets)
    for r in _rows(os.path.join(run_dir, "train.csv")):
        step = int(r["global_step"])
        for k, v in r.items():
            if k not in _NOT_SCALARS and v not in ("", None):
                by_step.setdefault(step, {})[f"train/{k}"] = float(v)
    return sorted(by_step.items())


def _digest(run_dir: str) -> str:
    h = hashlib.sha256()
    for name in ("evals.csv", "train.csv", "manifest.json"):
        p = os.path.join(run_dir, name)
        if os.path.exists(p):
            with open(p, "rb") as f:
                h.update(f.read())
    return h.hexdigest()[:16]


def log_folder(dir: str | os.PathLike[str], project: str, *, entity: str | None = None, mode: str | None = None) -> list[str]:
    """Logs each done run of results folder ``dir`` not yet logged (or changed since) to W&B
    ``project``; ``mode`` is wandb's (``"online"``, ``"offline"``; default: wandb's setting).
    Returns the runs logged now."""
    try:
        import wandb
    except ImportError as e:
        raise ImportError("W&B logging needs the wandb package: pip install wandb") from e
    dir = os.fspath(dir)
    with open(os.path.join(dir, "plan.json")) as f:
        plan = json.load(f)
    logged = []
    for run in plan["runs"]:
        run_dir = os.path.join(dir, "runs", run["id"])
        manifest_path = os.path.join(run_dir, "manifest.json")
        if not os.path.exists(manifest_path):
            continue
        with open(manifest_path) as f:
            manifest: dict[str, Any] = json.load(f)
        if manifest.get("status") != "done":
            continue
        digest = _digest(run_dir)
        marker = os.path.join(run_dir, MARKER)
        # Logged once per (entity, project, mode): offline first, online later still uploads.
        where = {"entity": entity, "project": project, "mode": mode or os.environ.get("WANDB_MODE") or "online"}
        done: list[dict[str, Any]] = []
        if os.path.exists(marker):
            with open(marker) as f:
                done = json.load(f).get("logged", [])
        key = {**where, "digest": digest}
        if any(all(d.get(k) == v for k, v in key.items()) for d in done):
            continue
        wid = hashlib.sha256(f"{plan['hash']} {run['id']} {digest} {where}".encode()).hexdigest()[:16]
        w = wandb.init(project=project, entity=entity, mode=mode, id=wid, name=run["id"], group=run["experiment"],
                       job_type=run["condition"], config=manifest, dir=dir, reinit="create_new")
        for step, values in scalars(run_dir):
            w.log(values, step=step)
        w.finish()
        done = [d for d in done if {k: d.get(k) for k in where} != where] + [{**where, "digest": digest, "id": wid}]
        tmp = marker + ".tmp"
        with open(tmp, "w") as f:
            json.dump({"logged": done}, f)
        os.replace(tmp, marker)
        logged.append(run["id"])
    if logged:
        # Waits for wandb's service to write everything (offline files, uploads) before returning.
        wandb.teardown()
    return logged


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Log a results folder's runs to Weights & Biases.")
    ap.add_argument("dir")
    ap.add_argument("--project", required=True)
    ap.add_argument("--entity")
    ap.add_argument("--mode", choices=["online", "offline"])
    a = ap.parse_args(argv)
    runs = log_folder(a.dir, a.project, entity=a.entity, mode=a.mode)
    print(f"wandb: {len(runs)} runs logged to project {a.project}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
