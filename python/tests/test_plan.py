"""load_plan gives the plan the Rust runner compiles, for every preset."""

from __future__ import annotations

import json
import subprocess
from typing import get_args

import pytest

import transfer_bench as tb
from conftest import ROOT

PRESETS = sorted((ROOT / "experiments").glob("*/*.toml"))


@pytest.mark.parametrize("spec", PRESETS, ids=[f"{p.parent.name}/{p.stem}" for p in PRESETS])
def test_load_plan_equals_the_rust_plan(spec, bin_path):
    out = subprocess.run([bin_path, "plan", spec, "--scale", "0.1", "--json"], capture_output=True, check=True)
    rust = json.loads(out.stdout)
    plan = tb.load_plan(spec, scale=0.1)
    assert plan.raw == rust
    assert plan.hash == rust["hash"] and plan.scale == 0.1
    # Every run's phases point at nodes of the plan, parents first.
    ids = [n.id for n in plan.nodes()]
    for r in plan.runs:
        for p in r.phases:
            n = plan.node(p.node)
            assert n.parent is None or ids.index(n.parent) < ids.index(n.id)
            assert (n.env_id, n.steps) == (p.env_id, p.steps)
        # The Literal types name every value the plan holds.
        assert r.kind in get_args(tb.Kind) and r.role["role"] in get_args(tb.RoleName)
    for n in plan.nodes():
        if n.transfer is not None:
            assert n.transfer.optimizer in get_args(tb.OptimizerMode)
            assert n.transfer.buffer in get_args(tb.BufferMode)


def test_external_algorithms_join_the_plan_and_the_cli_compiles_the_same(tmp_path, bin_path):
    spec = ROOT / "experiments" / "paper" / "fig4a.toml"
    base = tb.load_plan(spec, scale=0.01)
    mine = tb.load_plan(spec, scale=0.01, external=["my_sac"])
    assert mine.external == ["my_sac"] and mine.hash != base.hash
    algos = {r.algorithm for r in mine.runs}
    assert algos == {"td3", "ddpg", "my_sac"}
    nodes = mine.nodes("my_sac")
    assert len(nodes) == 4 and nodes[0].parent is None
    assert nodes[1].transfer.layers == ["l1", "l2"] and nodes[1].transfer.buffer == "clear"
    assert mine.eval_steps(nodes[0]) == list(range(0, 500, 50)) + [500]
    # The spec text it came from compiles to the same plan in the CLI.
    (tmp_path / "spec.toml").write_text(mine.spec_text)
    out = subprocess.run([bin_path, "plan", tmp_path / "spec.toml", "--scale", "0.01", "--json"], capture_output=True, check=True)
    assert json.loads(out.stdout) == mine.raw
    with pytest.raises(ValueError, match="built-in algorithm"):
        tb.load_plan(spec, external=["td3"])
    with pytest.raises(ValueError, match="missing.toml: no such spec file, nor a preset; presets: "):
        tb.load_plan(tmp_path / "missing.toml")


def test_the_presets_ship_in_the_package_and_compile_as_their_files():
    assert {"paper/fig4a", "paper/fig2a-10seeds", "pybullet/fig4a", "suite/dynamics"} <= set(tb.presets())
    from_file = tb.load_plan(ROOT / "experiments" / "paper" / "fig4a.toml", scale=0.1)
    from_preset = tb.load_plan("paper/fig4a", scale=0.1)
    assert from_preset.raw == from_file.raw
    assert tb.preset_text("paper/fig4a") == (ROOT / "experiments" / "paper" / "fig4a.toml").read_text()
    with pytest.raises(ValueError, match="no preset 'paper/fig9'; presets: "):
        tb.preset_text("paper/fig9")
