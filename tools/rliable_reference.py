#!/usr/bin/env python3
"""Write rliable's aggregate statistics on fixed score matrices, for tb-bench's stats test.

crates/bench/tests/stats_rliable.rs reads the output and checks src/stats.rs against it.

Run:  python3 tools/rliable_reference.py [--out PATH] [--noise-seeds N]

The script creates tools/.venv-rliable on first use, installs the pinned stack (PINS below)
and re-runs itself inside it. The output is deterministic for the pinned versions.

Score layout in the JSON: scores[task][run] (one list per task, as the Rust API takes them);
rliable gets the transpose, a C-contiguous (num_runs, num_tasks) float64 array.

Per dataset (algorithms x and y) the file holds:
  point:   aggregate_iqm, aggregate_mean, aggregate_median of x and y; probability of
           improvement of x over y (overall and per task)
  ci:      get_interval_estimates(..., reps=2000, confidence_interval_size=0.95,
           method='percentile') after np.random.seed(SEED), once per algorithm for
           [iqm, mean, median] and once for the pair [x, y] for probability_of_improvement
  replay:  the same with reps=REPLAY_REPS and the bootstrap indices rliable drew (recorded by
           wrapping np.random.choice): per repetition the flat C-order (num_runs, num_tasks)
           index matrix; for the pair, x's then y's. Replaying them must give rliable's
           intervals exactly, up to float summation order.
  noise:   the spread of the 2000-rep bounds over --noise-seeds other numpy seeds, in units of
           the interval width (sd and max |bound - bound at SEED|), which justifies the
           tolerances of the Rust test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv-rliable")
DEFAULT_OUT = os.path.normpath(
    os.path.join(HERE, "..", "crates", "report", "tests", "data", "rliable_reference.json"))

# What pip resolved for `pip install rliable numpy scipy` on Python 3.11, except pandas: arch
# 7.2.0 (the newest for Python 3.11) does not import with pandas 3, so pandas is held at 2.3.3.
PINS = {
    "rliable": "1.2.0",
    "numpy": "2.4.6",
    "scipy": "1.17.1",
    "arch": "7.2.0",
    "pandas": "2.3.3",
}

SEED = 2021
REPS = 2000
CONFIDENCE = 0.95
REPLAY_SEED = 7
REPLAY_REPS = 100

# scores[task][run]. "a": 3 tasks x 5 runs on very different scales (so that a bootstrap that
# pools tasks is visibly wrong), ties between x and y, and a task where x and y are identical.
# "b": 4 tasks, 10 runs of x and 8 of y, integer-valued task 3 (many ties).
DATASETS = [
    {
        "name": "a",
        "x": [
            [12.5, 14.0, 13.25, 15.5, 11.75],
            [210.0, 180.5, 250.25, 199.0, 230.0],
            [-3.5, -1.25, -2.0, 0.5, -4.75],
        ],
        "y": [
            [10.0, 12.5, 11.0, 14.0, 9.5],
            [210.0, 180.5, 250.25, 199.0, 230.0],
            [-5.0, -2.0, -6.25, -3.5, -1.0],
        ],
    },
    {
        "name": "b",
        "x": [
            [1.3, 1.42, 1.19, 0.94, 1.12, 0.9, 1.32, 1.84, 1.1, 1.05],
            [63.9, 62.3, 59.3, 46.8, 57.6, 66.3, 41.9, 52.5, 35.2, 42.5],
            [0.79, 1.67, 6.2, 5.3, 1.22, 6.15, 2.72, 2.73, 10.19, 5.04],
            [3.0, 2.0, 3.0, 5.0, 2.0, 4.0, 3.0, 3.0, 5.0, 4.0],
        ],
        "y": [
            [0.52, 1.03, 1.23, 0.92, 1.27, 0.97, 1.27, 1.58],
            [46.9, 57.4, 49.4, 56.5, 40.8, 48.0, 52.6, 65.8],
            [10.88, 2.51, 0.57, 4.63, 8.17, 3.7, 13.53, 3.91],
            [3.0, 3.0, 2.0, 3.0, 3.0, 4.0, 4.0, 3.0],
        ],
    },
]

STATS = ["iqm", "mean", "median"]


def to_json(v, indent: str = "") -> str:
    """JSON with one line per list of numbers; floats as Python's shortest round-trip repr."""
    inner = indent + " "
    if isinstance(v, dict):
        items = [f"{inner}{json.dumps(k)}: {to_json(x, inner)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(v, list) and any(isinstance(x, (list, dict)) for x in v):
        return "[\n" + ",\n".join(inner + to_json(x, inner) for x in v) + "\n" + indent + "]"
    return json.dumps(v, allow_nan=False)


def in_venv() -> bool:
    return os.path.realpath(sys.prefix) == os.path.realpath(VENV)


def installed_ok(python: str) -> bool:
    check = (
        "import sys\nfrom importlib.metadata import version\n"
        f"pins = {PINS!r}\n"
        "sys.exit(0 if all(version(n) == v for n, v in pins.items()) else 1)\n"
    )
    return subprocess.run([python, "-c", check], capture_output=True).returncode == 0


def ensure_venv_and_reexec() -> None:
    python = os.path.join(VENV, "bin", "python")
    if not os.path.exists(python):
        print(f"rliable_reference.py: creating {VENV}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", VENV], check=True)
    if not installed_ok(python):
        pins = [f"{n}=={v}" for n, v in PINS.items()]
        print(f"rliable_reference.py: installing {' '.join(pins)}", file=sys.stderr)
        r = subprocess.run([python, "-m", "pip", "install", "--disable-pip-version-check", *pins])
        if r.returncode != 0:
            sys.exit("rliable_reference.py: pip install failed (is the package index reachable?)")
    os.execv(python, [python, os.path.abspath(__file__), *sys.argv[1:]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--noise-seeds", type=int, default=30,
                    help="numpy seeds for the noise measurement (0 skips it)")
    args = ap.parse_args()

    if not in_venv():
        ensure_venv_and_reexec()

    from importlib.metadata import version

    import numpy as np
    from rliable import library as rly
    from rliable import metrics

    versions = {n: version(n) for n in PINS}
    for n, v in PINS.items():
        if versions[n] != v:
            sys.exit(f"rliable_reference.py: {n} {versions[n]} installed, {v} pinned")
    print("rliable_reference.py: versions " + ", ".join(f"{n} {v}" for n, v in versions.items()))

    def matrix(per_task):
        # (num_runs, num_tasks), C-contiguous float64
        return np.ascontiguousarray(np.array(per_task, dtype=np.float64).T)

    def aggregates(scores):
        return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_mean(scores),
                         metrics.aggregate_median(scores)])

    recorded: list[np.ndarray] | None = None
    numpy_choice = np.random.choice

    def recording_choice(*a, **k):
        out = numpy_choice(*a, **k)
        if recorded is not None:
            recorded.append(np.array(out))
        return out

    np.random.choice = recording_choice  # rliable calls np.random.choice for every resample

    def intervals(x, y, seed, reps, conf=CONFIDENCE):
        """(ci per algorithm {stat: [lo, hi]}, poi [lo, hi])"""
        ci = {}
        for key, s in (("x", x), ("y", y)):
            np.random.seed(seed)
            _, est = rly.get_interval_estimates({key: s}, aggregates, reps=reps,
                                                confidence_interval_size=conf)
            ci[key] = {st: [float(est[key][0][i]), float(est[key][1][i])]
                       for i, st in enumerate(STATS)}
        np.random.seed(seed)
        _, est = rly.get_interval_estimates({"x,y": [x, y]}, metrics.probability_of_improvement,
                                            reps=reps, confidence_interval_size=conf)
        ci["poi"] = [float(est["x,y"][0][0]), float(est["x,y"][1][0])]
        return ci

    def flat_bounds(ci):
        out = []
        for key in ("x", "y"):
            for st in STATS:
                out += ci[key][st]
        return np.array(out + ci["poi"])

    datasets = []
    for d in DATASETS:
        x, y = matrix(d["x"]), matrix(d["y"])
        point = {key: {st: float(v) for st, v in zip(STATS, aggregates(s))}
                 for key, s in (("x", x), ("y", y))}
        point["poi"] = float(metrics.probability_of_improvement(x, y))
        point["poi_tasks"] = [float(metrics.probability_of_improvement(x[:, [t]], y[:, [t]]))
                              for t in range(x.shape[1])]
        ci = intervals(x, y, SEED, REPS)

        # Replay: record rliable's indices.
        replay = {"seed": REPLAY_SEED, "reps": REPLAY_REPS}
        for key, s in (("x", x), ("y", y)):
            recorded = []
            np.random.seed(REPLAY_SEED)
            _, est = rly.get_interval_estimates({key: s}, aggregates, reps=REPLAY_REPS)
            assert len(recorded) == REPLAY_REPS, len(recorded)
            assert all(r.shape == s.shape for r in recorded)
            replay[key] = {
                "indices": [r.ravel().tolist() for r in recorded],
                "ci": {st: [float(est[key][0][i]), float(est[key][1][i])]
                       for i, st in enumerate(STATS)},
            }
        recorded = []
        np.random.seed(REPLAY_SEED)
        _, est = rly.get_interval_estimates({"x,y": [x, y]}, metrics.probability_of_improvement,
                                            reps=REPLAY_REPS)
        assert len(recorded) == 2 * REPLAY_REPS, len(recorded)
        replay["poi"] = {
            "indices": [recorded[2 * i].ravel().tolist() + recorded[2 * i + 1].ravel().tolist()
                        for i in range(REPLAY_REPS)],
            "ci": [float(est["x,y"][0][0]), float(est["x,y"][1][0])],
        }
        recorded = None

        entry = {"name": d["name"], "x": d["x"], "y": d["y"], "point": point, "ci": ci,
                 "replay": replay}
        if args.noise_seeds > 0:
            ref = flat_bounds(ci)
            width = np.repeat(ref[1::2] - ref[0::2], 2)
            others = np.array([flat_bounds(intervals(x, y, SEED + 1 + i, REPS))
                               for i in range(args.noise_seeds)])
            dev = (others - ref) / width
            ci90 = flat_bounds(intervals(x, y, SEED, REPS, conf=0.90))
            entry["noise"] = {
                "order": "x iqm lo, x iqm hi, x mean lo, ..., y median hi, poi lo, poi hi",
                "seeds": args.noise_seeds,
                "sd_over_width": [round(float(v), 4) for v in others.std(axis=0) / width],
                "max_abs_dev_over_width": [round(float(v), 4) for v in np.abs(dev).max(axis=0)],
                "rms_dev_over_width_per_seed_max": round(
                    float(np.sqrt((dev ** 2).mean(axis=1)).max()), 4),
                "ci90_dev_over_width": [round(float(v), 4) for v in (ci90 - ref) / width],
            }
        datasets.append(entry)

    out = {
        "generator": "tools/rliable_reference.py",
        "versions": versions,
        "layout": "scores[task][run]; rliable gets the (num_runs, num_tasks) transpose",
        "seed": SEED,
        "reps": REPS,
        "confidence": CONFIDENCE,
        "datasets": datasets,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        f.write(to_json(out) + "\n")
    print(f"rliable_reference.py: wrote {args.out}")
    for e in datasets:
        print(f"  {e['name']}: point {e['point']}")
        if "noise" in e:
            print(f"  {e['name']}: noise {e['noise']}")


if __name__ == "__main__":
    main()
