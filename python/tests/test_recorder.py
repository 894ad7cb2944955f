"""The recorder: a folder a researcher's agent fills, resumable after a kill, refused when it
holds another plan; the same folder holds `transfer-bench run`'s TD3 and one report compares
them; load_evals is `transfer-bench export`."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import transfer_bench as tb
from conftest import ROOT

HERE = ROOT / "python" / "tests"
TINY = """
name = "tiny"
algorithms = ["td3"]
seeds = 2

[agent]
hidden = [32, 32]
batch_size = 16
start_steps = 100

[loop]
eval_every = 200
eval_episodes = 2
checkpoint_every = 200

[[experiment]]
name = "pole"
kind = "dynamics_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=3"]
pre_steps = 600
post_steps = 600
transfer = "l1,l2"
"""


def spec_file(tmp_path):
    p = tmp_path / "tiny.toml"
    p.write_text(TINY)
    return p


def record(spec, out, slow=False):
    args = [sys.executable, HERE / "record_linear.py", spec, "1.0", out] + (["--slow"] if slow else [])
    return subprocess.Popen(args, stderr=subprocess.PIPE)


def evals_csvs(out):
    return {p.parent.name: p.read_bytes() for p in sorted((out / "runs").glob("*/evals.csv"))}


def test_a_killed_recorder_resumes_to_the_same_files(tmp_path):
    spec = spec_file(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert record(spec, a).wait() == 0
    p = record(spec, b, slow=True)
    deadline = time.time() + 60
    while time.time() < deadline and p.poll() is None:
        statuses = [json.loads(s.read_text()) for s in (b / "nodes").glob("*/status.json")] if (b / "nodes").exists() else []
        if any(s["status"] == "running" and s["phase_step"] > 0 for s in statuses):
            break
        time.sleep(0.01)
    assert p.poll() is None, "the recorder finished before it could be killed"
    p.kill()
    p.wait()
    assert not all(json.loads(s.read_text())["status"] == "done" for s in (b / "nodes").glob("*/status.json"))
    assert record(spec, b).wait() == 0
    assert evals_csvs(a) == evals_csvs(b)
    manifest = json.loads((b / "runs" / "pole.pole.mass_x3.my_linear.s1" / "manifest.json").read_text())
    assert manifest["status"] == "done" and manifest["algorithm"] == "my_linear"


def test_a_mixed_folder_reports_the_python_agent_beside_td3(tmp_path, bin_path):
    spec = spec_file(tmp_path)
    out = tmp_path / "mixed"
    assert record(spec, out).wait() == 0
    run = subprocess.run([bin_path, "run", out / "spec.toml", "--out", out, "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "not run here" in run.stderr
    tb.report(out)
    metrics = tb.load_metrics(out)
    assert set(metrics["algorithm"]) == {"td3", "my_linear"}
    assert "my_linear" in (out / "report.md").read_text()
    evals = tb.load_evals(out)
    subprocess.run([bin_path, "export", out, "-o", tmp_path / "all.csv"], check=True, capture_output=True)
    exported = pd.read_csv(tmp_path / "all.csv", keep_default_na=False)
    assert list(evals.columns) == list(exported.columns)
    assert len(evals) == len(exported) and set(evals["algorithm"]) == {"td3", "my_linear"}
    for col in evals.columns:
        assert list(evals[col].astype(str)) == list(exported[col].astype(str)), col


def test_wrong_use_is_refused_with_what_to_do(tmp_path):
    spec = spec_file(tmp_path)
    plan = tb.load_plan(spec, external=["my_linear"])
    out = tmp_path / "x"
    rec = tb.Recorder(out, plan)
    with pytest.raises(ValueError, match="in use"):
        tb.Recorder(out, plan, "my_linear")
    with pytest.raises(ValueError, match="not an external algorithm"):
        tb.Recorder(tmp_path / "y", plan, "td3")
    root, child = plan.nodes("my_linear")[:2]
    with pytest.raises(ValueError, match="not done"):
        with rec.node(child):
            pass
    with pytest.raises(ValueError, match="is not done: its last evaluation is at step 200"):
        with rec.node(root) as n:
            n.record(0, [1.0, 2.0], [10, 10])
            with pytest.raises(ValueError, match="not after"):
                n.record(0, [1.0], [10])
            with pytest.raises(ValueError, match="returns and"):
                n.record(100, [1.0], [10, 11])
            n.record(200, [1.0, 2.0], [10, 10])
    assert rec.status(root)["status"] == "failed"
    rec.close()
    with pytest.raises(ValueError, match="closed"):
        with rec.node(root):
            pass
    other = tb.load_plan(spec, scale=0.5, external=["my_linear"])
    with pytest.raises(ValueError, match="different spec or scale"):
        tb.Recorder(out, other)


def test_a_diverged_node_blocks_its_children_in_todo(tmp_path):
    plan = tb.load_plan(spec_file(tmp_path), external=["my_linear"])
    with tb.Recorder(tmp_path / "d", plan) as rec:
        root = rec.todo()[0]
        with pytest.raises(FloatingPointError):
            with rec.node(root) as n:
                n.record(0, [1.0], [1])
                raise FloatingPointError("Q is NaN")
        assert rec.status(root)["status"] == "diverged"
        left = rec.todo()
        assert root not in left and all(n.parent != root.id for n in left)
        assert len(left) == len(plan.nodes("my_linear")) - 2  # seed 0's root and child


def test_evaluate_follows_the_runners_seeding():
    env = tb.make("InvertedPendulum-v5")
    zero = lambda obs: np.zeros(1)  # noqa: E731
    r1 = tb.evaluate(zero, env, episodes=3, seed=100)
    r2 = tb.evaluate(zero, env, episodes=3, seed=100)
    assert r1 == r2 and len(r1[0]) == 3 and all(n >= 1 for n in r1[1])
    # InvertedPendulum-v5 pays 1 per step the pole stays up: not the step it falls.
    assert r1[0] == [float(n - 1) for n in r1[1]]
