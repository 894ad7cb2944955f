"""examples/python/random_agent.py, the smallest complete use, runs end to end."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT


def test_random_agent_example_records_runs_builtins_and_reports(tmp_path):
    # Copied out of the repository and run from there: the preset and the runner are in the
    # package (no repository files, no transfer-bench binary).
    script = tmp_path / "random_agent.py"
    script.write_text((ROOT / "examples" / "python" / "random_agent.py").read_text())
    out = tmp_path / "mine"
    p = subprocess.run(
        [sys.executable, script, "--out", out, "--scale", "0.01"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "my_linear" in p.stdout and "td3" in p.stdout and "ddpg" in p.stdout, p.stdout
    assert (out / "report.html").exists()
