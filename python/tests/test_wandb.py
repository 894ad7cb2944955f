"""W&B logging of a results folder with the real wandb package, offline: the logged history
is read back from wandb's own run file and matches the folder's evaluations and train rows."""

from __future__ import annotations

import csv
import glob
import json
import os
import struct
import subprocess
import sys

import pytest

wandb = pytest.importorskip("wandb")
from wandb.proto import wandb_internal_pb2 as pb2  # noqa: E402

from transfer_bench.integrations import wandb as tb_wandb  # noqa: E402


def records(path):
    """The records of a .wandb file (a LevelDB-style log after a 7-byte header)."""
    data = open(path, "rb").read()
    assert data[:4] == b":W&B", data[:8]
    pos, buf = 7, b""
    while pos + 7 <= len(data):
        left = 32768 - pos % 32768
        if left < 7:
            pos += left
            continue
        _, length, kind = struct.unpack("<IHB", data[pos:pos + 7])
        if kind == 0:
            pos += left
            continue
        chunk = data[pos + 7:pos + 7 + length]
        pos += 7 + length
        if kind == 1:
            yield chunk
        elif kind == 2:
            buf = chunk
        elif kind == 3:
            buf += chunk
        elif kind == 4:
            yield buf + chunk


def history(path):
    """(run record, {step: {key: value}}) of a .wandb file."""
    run, steps = None, {}
    for c in records(path):
        r = pb2.Record()
        r.ParseFromString(c)
        kind = r.WhichOneof("record_type")
        if kind == "run":
            run = r.run
        elif kind == "history":
            items = {(i.key or "/".join(i.nested_key)): json.loads(i.value_json) for i in r.history.item}
            steps[r.history.step.num] = {k: v for k, v in items.items() if not k.startswith("_")}
    return run, steps


@pytest.fixture()
def folder(tmp_path, bin_path):
    out = tmp_path / "ip"
    args = ["train", "--env", "InvertedPendulum-v5", "--steps", "600", "--set", "start_steps=100", "--set", "hidden=[16,16]",
            "--set", "loop.eval_every=200", "--set", "loop.eval_episodes=2", "--set", "loop.log_every=200", "--quiet", "--out", out]
    subprocess.run([bin_path, *args], check=True, capture_output=True)
    return out


def test_every_done_run_is_logged_once_with_the_tensorboard_scalars(folder, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    assert tb_wandb.log_folder(folder, "tb-test", mode="offline") == ["train.baseline.td3.s0"]
    files = glob.glob(str(folder / "wandb" / "offline-run-*" / "run-*.wandb"))
    assert len(files) == 1, files
    run, steps = history(files[0])
    assert run.display_name == "train.baseline.td3.s0" and run.project == "tb-test" and run.run_group == "train"
    config = {u.key: json.loads(u.value_json) for u in run.config.update}
    assert config["algorithm"] == "td3" and config["seed"] == 0
    run_dir = folder / "runs" / "train.baseline.td3.s0"
    evals = list(csv.DictReader(open(run_dir / "evals.csv")))
    for step in (0, 200, 400, 600):
        rets = [float(r["return"]) for r in evals if int(r["global_step"]) == step]
        assert steps[step]["eval/return"] == pytest.approx(sum(rets) / len(rets))
    train = list(csv.DictReader(open(run_dir / "train.csv")))
    assert train, "the folder has train rows"
    for row in train:
        got = steps[int(row["global_step"])]
        assert got["train/critic_loss"] == pytest.approx(float(row["critic_loss"]))
        assert got["train/steps_per_s"] == pytest.approx(float(row["steps_per_s"]))
    assert sorted(steps) == sorted({0, 200, 400, 600} | {int(r["global_step"]) for r in train})
    # Logged once: the same folder again logs nothing there; another project or mode, again.
    assert tb_wandb.log_folder(folder, "tb-test", mode="offline") == []
    assert tb_wandb.log_folder(folder, "tb-other", mode="offline") == ["train.baseline.td3.s0"]
    assert tb_wandb.log_folder(folder, "tb-test", mode="offline") == []


def test_the_cli_logs_through_python_and_says_what_it_needs(folder, bin_path):
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true", "TRANSFER_BENCH_WANDB_PYTHON": sys.executable}
    p = subprocess.run([bin_path, "report", folder, "--wandb", "tb-cli"], capture_output=True, text=True, env=env)
    assert p.returncode == 0 and "wandb: 1 runs logged to project tb-cli" in p.stderr, p.stderr
    env["TRANSFER_BENCH_WANDB_PYTHON"] = "/nonexistent/python"
    p = subprocess.run([bin_path, "report", folder, "--wandb", "tb-cli"], capture_output=True, text=True, env=env)
    assert p.returncode == 0, "the report is written; W&B is an extra"
    assert "could not log to W&B: cannot start /nonexistent/python" in p.stderr, p.stderr
