"""examples/python/random_agent.py, the smallest complete use, runs end to end."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT


def test_random_agent_example_records_runs_builtins_and_reports(tmp_path, bin_path):
    out = tmp_path / "mine"
    script = ROOT / "examples" / "python" / "random_agent.py"
    p = subprocess.run(
        [sys.executable, script, "--out", out, "--scale", "0.01", "--bin", bin_path],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "my_linear" in p.stdout and "td3" in p.stdout and "ddpg" in p.stdout, p.stdout
    assert (out / "report.html").exists()
