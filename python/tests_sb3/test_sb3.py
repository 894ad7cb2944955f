"""The Stable-Baselines3 integration with the real stable-baselines3 package, at a tiny scale
(run by `make test-sb3` in the SB3 venv, tools/make_sb3_venv.sh)."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC, TD3

import transfer_bench as tb
from transfer_bench.integrations import sb3

ROOT = pathlib.Path(__file__).resolve().parents[2]

SPEC = """
name = "sb3"
algorithms = ["td3"]
external_algorithms = ["sb3_td3"]
seeds = 1

[[experiment]]
name = "pole_mass"
kind = "dynamics_change"
env = "InvertedPendulum-v5"
changes = ["pole.mass*=4"]
pre_steps = 400
post_steps = 200
transfer = "l1,l2"

[agent]
hidden = [16, 16]
start_steps = 100

[loop]
eval_every = 100
eval_episodes = 2
"""


def td3(env, seed=0):
    return TD3("MlpPolicy", env, seed=seed, policy_kwargs={"net_arch": [16, 16]}, learning_starts=50, device="cpu")


def weights(layer):
    return [t.detach().clone() for t in layer.state_dict().values()]


def same(a, b):
    return all(torch.equal(x, y) for x, y in zip(weights(a), weights(b)))


def test_layers_move_between_sb3_policies_in_the_specs_grammar():
    env = tb.make("InvertedPendulum-v5")
    src, dst = td3(env, 0), td3(env, 1)
    before = sb3.networks(dst)
    assert set(before) == {"actor", "actor_target", "critic1", "critic2", "critic1_target", "critic2_target"}
    written = sb3.copy_layers(src, dst, ["l1", "l2"])
    s, d = sb3.networks(src), sb3.networks(dst)
    for net in ("actor", "critic1", "critic2"):
        for layer in ("l1", "l2"):
            assert same(s[net][layer], d[net][layer]), f"{net}.{layer}"
            # The targets get the online values copied, as the Rust transfer does.
            assert same(s[net][layer], d[f"{net}_target"][layer]), f"{net}_target.{layer}"
        assert not same(s[net]["l3"], d[net]["l3"]), f"{net}.l3 is not transferred"
    assert "actor_target.l1" in written and "critic2.l2" in written
    # Patterns of one network; SAC's layer names; the errors name what is valid.
    other = td3(env, 2)
    assert sb3.copy_layers(src, other, ["actor.l3"], targets=False) == ["actor.l3"]
    assert not same(sb3.networks(src)["actor_target"]["l3"], sb3.networks(other)["actor_target"]["l3"])
    sac = SAC("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [16, 16]}, device="cpu")
    assert {"l1", "l2", "mean", "log_std"} == set(sb3.networks(sac)["actor"])
    with pytest.raises(ValueError, match="selects nothing; layers: actor.l1"):
        sb3.copy_layers(sac, SAC("MlpPolicy", env, device="cpu"), ["actor.l3"])
    hopper = td3(tb.make("Hopper-v5"))
    with pytest.raises(ValueError, match=r"actor.l1`: weight is \(16, 4\) in the source, \(16, 11\)"):
        sb3.copy_layers(src, hopper, ["l1"])


def test_paper_kwargs_are_the_plans_td3_settings():
    plan = tb.load_plan("paper/fig4a")
    kw = sb3.paper_kwargs(plan, "td3", tb.make("InvertedPendulum-v5"))
    assert kw["policy_kwargs"] == {"net_arch": [400, 300]} and kw["batch_size"] == 100
    assert (kw["learning_rate"], kw["tau"], kw["gamma"], kw["learning_starts"]) == (1e-3, 0.005, 0.99, 1000)
    assert (kw["policy_delay"], kw["target_policy_noise"], kw["target_noise_clip"]) == (2, 0.2, 0.5)
    # SB3 adds it in its [-1, 1] action space: 0.1 there is 0.1 of the max action.
    assert np.allclose(kw["action_noise"]._sigma, [0.1])
    with pytest.raises(ValueError, match="no sac runs"):
        sb3.paper_kwargs(plan, "sac", tb.make("InvertedPendulum-v5"))


def test_an_sb3_model_follows_the_procedure_beside_the_builtins_into_one_report(tmp_path):
    spec = tmp_path / "sb3.toml"
    spec.write_text(SPEC)
    plan = tb.load_plan(spec)
    out = tmp_path / "r"
    sb3.train(plan, out, "sb3_td3", lambda env, seed: td3(env, seed), log=None)
    evals = tb.load_evals(out)
    mine = evals[evals.algorithm == "sb3_td3"]
    assert sorted(set(mine[mine.phase == "pre"].phase_step)) == [0, 100, 200, 300, 400]
    assert sorted(set(mine[mine.phase == "post"].phase_step)) == [0, 100, 200]
    # The post phase starts from the pre phase's final model through the transfer: saved
    # for it, and a rerun finds everything done.
    pre = [n for n in plan.nodes("sb3_td3") if n.parent is None][0]
    assert (out / "nodes" / pre.id / sb3.MODEL_FILE).exists()
    with tb.Recorder(out, plan, "sb3_td3") as rec:
        assert rec.todo() == []
    counts = tb.run(out / "spec.toml", out)
    assert counts["done"] == 2 and counts["external"] == 2, counts
    metrics = tb.load_metrics(out)
    assert {"td3", "sb3_td3"} <= set(metrics.algorithm)
    assert "sb3_td3" in (out / "report.md").read_text()


def test_the_example_runs_outside_the_repository(tmp_path):
    script = tmp_path / "sb3_td3.py"
    script.write_text((ROOT / "examples" / "python" / "sb3_td3.py").read_text())
    p = subprocess.run([sys.executable, script, "--out", tmp_path / "out", "--scale", "0.004"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "sb3_td3" in p.stdout and "report:" in p.stdout, p.stdout
