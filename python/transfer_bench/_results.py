"""Reading a results folder: every evaluation as a tidy table, the metrics, the report."""

from __future__ import annotations

import json
import os
from typing import Any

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
