"""Reading a results folder: every evaluation as a tidy table, the metrics, the report."""

from __future__ import annotations

import json
import os
from typing import Any

from . import _native
from ._native import evals_json, write_report


def _pandas() -> Any:
    try:
        import pandas
    except ImportError as e:
        raise ImportError("load_evals and load_metrics need pandas: pip install pandas") from e
    return pandas


def load_evals(dir: str | os.PathLike[str]) -> Any:
    """A pandas DataFrame with one row per evaluation episode of every run in results folder
    ``dir``: the columns of ``transfer-bench export`` (run, algorithm, seed, experiment,
    condition, phase, env, changes, phase_step, global_step, episode, return, length, node,
    duplicate). A phase that several runs share is listed under each of them, ``duplicate``
    under all but the first: ``df[~df.duplicate]`` counts each evaluation once."""
    pd = _pandas()
    rows = json.loads(evals_json(os.fspath(dir)))
    columns = ["run", "algorithm", "seed", "experiment", "condition", "phase", "env", "changes",
               "phase_step", "global_step", "episode", "return", "length", "node", "duplicate"]
    return pd.DataFrame(rows, columns=columns)


def report(dir: str | os.PathLike[str]) -> str:
    """Writes report.html, report.md, metrics.csv and plots/ for ``dir`` (as ``transfer-bench
    report``) and returns the path of report.html."""
    return write_report(os.fspath(dir))


def load_metrics(dir: str | os.PathLike[str]) -> Any:
    """The transfer metrics of every run as a pandas DataFrame (metrics.csv, written by
    ``report`` first if the folder has none)."""
    pd = _pandas()
    path = os.path.join(os.fspath(dir), "metrics.csv")
    if not os.path.exists(path):
        report(dir)
    return pd.read_csv(path)


def presets() -> list[str]:
    """The spec presets shipped in the package (the repository's experiments/ folder): the
    paper's figures (``paper/fig4a``, ``paper/fig2a-10seeds``, ...), their PyBullet versions
    (``pybullet/...``), the detection and suite specs. ``load_plan`` and ``run`` take these
    names where they take a spec file."""
    return list(_native.presets())


def preset_text(name: str) -> str:
    """The TOML text of preset ``name`` (see ``presets()``), e.g. to write and edit a copy."""
    text = _native.preset_text(name)
    if text is None:
        raise ValueError(f"no preset {name!r}; presets: {', '.join(presets())}")
    return text


def run(spec: str | os.PathLike[str], out: str | os.PathLike[str], scale: float = 1.0,
        jobs: int = 1, force: bool = False) -> dict[str, Any]:
    """Trains the built-in algorithms (TD3, DDPG, SAC) of ``spec`` (a spec file, e.g. the
    ``spec.toml`` a ``Recorder`` wrote, or a preset name) into results folder ``out`` at
    ``scale``, as ``transfer-bench run SPEC --out OUT --scale SCALE --jobs JOBS`` does:
    finished phases are skipped, unfinished ones resume from their checkpoint, phases of
    external algorithms are left to you. Then writes the report. Returns the counts (done,
    diverged, blocked, failed with their errors, unfinished, external, wall_s) where the CLI
    would exit non-zero on a failure: check ``counts["failed"]``. No binary is needed: the
    runner is in the package."""
    counts = json.loads(_native.run_spec(os.fspath(spec), os.fspath(out), float(scale), int(jobs), bool(force)))
    write_report(os.fspath(out))
    return counts
