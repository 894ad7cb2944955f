"""The Rust agents from Python, shaped like SB3's: they learn, predict, save and load (and a
checkpoint saved here is one the CLI evaluates to the same returns, and back), copy layers with
the spec's grammar, and refuse a bad config naming the valid fields."""

from __future__ import annotations

import json
import subprocess

import gymnasium
import numpy as np
import pytest

import transfer_bench as tb

SMALL = {"hidden": [64, 64], "batch_size": 64, "start_steps": 500}


def _mean_return(agent, env_id="InvertedPendulum-v5", episodes=5, seed=7):
    env = tb.make(env_id)
    returns, _ = tb.evaluate(lambda o: agent.predict(o)[0], env, episodes=episodes, seed=seed)
    return float(np.mean(returns))


def test_td3_learns_from_python():
    agent = tb.TD3(tb.make("InvertedPendulum-v5"), seed=0, **SMALL)
    untrained = _mean_return(agent)
    best = max(_mean_return(agent.learn(1500)) for _ in range(4))
    # A random policy keeps the pole up for 5 to 10 steps; the untrained one about as long.
    assert untrained < 20 and best >= 40, f"untrained {untrained}, best {best} within 6000 steps"


def test_learn_is_the_runners_loop_bit_for_bit(tmp_path, bin_path):
    # `transfer-bench train` (the runner's Trainer) and learn() from the same seed and config
    # end with the same weights: the same actions, buffer and updates, step for step.
    out = tmp_path / "cli"
    subprocess.run(
        [bin_path, "train", "--env", "InvertedPendulum-v5", "--steps", "2000", "--set", "hidden=[64,64]",
         "--set", "start_steps=500", "--set", "batch_size=64", "--out", out, "--quiet"],
        capture_output=True, text=True, check=True,
    )
    ours = tb.TD3(tb.make("InvertedPendulum-v5"), seed=0, **SMALL).learn(2000)
    theirs = tb.load_agent(out)
    for i in range(5):
        obs = np.array([0.01 * i, 0.05 * i, 0.01, -0.02])
        assert np.array_equal(ours.predict(obs)[0], theirs.predict(obs)[0])


@pytest.mark.parametrize("cls", [tb.TD3, tb.DDPG, tb.SAC])
def test_save_load_predicts_the_same_and_the_cli_evaluates_it_to_the_same_returns(tmp_path, bin_path, cls):
    env = tb.make("InvertedPendulum-v5")
    agent = cls(env, seed=3, **{**SMALL, "start_steps": 100}).learn(400)
    agent.save(tmp_path / "ckpt")
    back = cls.load(tmp_path / "ckpt")
    assert back.algorithm == agent.algorithm and back.config == agent.config
    obs = np.linspace(-0.1, 0.1, 4)
    assert np.array_equal(back.predict(obs)[0], agent.predict(obs)[0])
    ours = tb.evaluate(lambda o: back.predict(o)[0], tb.make("InvertedPendulum-v5"), episodes=3, seed=5)[0]
    out = subprocess.run(
        [bin_path, "evaluate", tmp_path / "ckpt", "--env", "InvertedPendulum-v5", "--episodes", "3", "--seed", "5", "--json"],
        capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    assert [e["return"] for e in cli["episodes"]] == ours
    with pytest.raises(ValueError, match="saved agent is"):
        (tb.DDPG if cls is not tb.DDPG else tb.TD3).load(tmp_path / "ckpt")


def test_a_policy_trained_by_the_cli_loads_in_python(tmp_path, bin_path):
    out = tmp_path / "ip"
    subprocess.run(
        [bin_path, "train", "--env", "InvertedPendulum-v5", "--steps", "600", "--set", "start_steps=200",
         "--set", "hidden=[32,32]", "--out", out, "--quiet"],
        capture_output=True, text=True, check=True,
    )
    agent = tb.load_agent(out)
    assert agent.algorithm == "td3" and agent.env_id == "InvertedPendulum-v5"
    cli = json.loads(subprocess.run([bin_path, "evaluate", out, "--json"], capture_output=True, text=True, check=True).stdout)
    # The CLI's default seed is the run's evaluation seed (seed 0 + eval_seed_offset 100).
    assert cli["seed"] == 100
    ours = tb.evaluate(lambda o: agent.predict(o)[0], agent.env, episodes=len(cli["episodes"]), seed=100)[0]
    assert [e["return"] for e in cli["episodes"]] == ours
    with pytest.raises(ValueError, match="no run `nope`"):
        tb.load_agent(out, run="nope")


def test_copy_layers_uses_the_spec_grammar():
    env = tb.make("InvertedPendulum-v5")
    src, dst = tb.TD3(env, seed=1, **SMALL), tb.TD3(env, seed=2, **SMALL)
    obs = np.array([0.0, 0.05, 0.0, -0.1])
    assert not np.array_equal(src.predict(obs)[0], dst.predict(obs)[0])
    written = tb.copy_layers(src, dst, "l1,l2")
    assert "actor.l1" in written and "critic2_target.l2" in written and "actor.l3" not in written
    tb.copy_layers(src, dst, "actor.l3")
    assert np.array_equal(src.predict(obs)[0], dst.predict(obs)[0])
    with pytest.raises(ValueError, match="l9"):
        tb.copy_layers(src, dst, "l9")


def test_a_bad_config_names_the_valid_fields_and_any_gymnasium_env_trains():
    env = tb.make("InvertedPendulum-v5")
    with pytest.raises(ValueError, match="actor_lr"):
        tb.TD3(env, learning_rate=1e-3)
    with pytest.raises(ValueError, match="unknown algorithm|valid"):
        type("X", (tb.TD3,), {"ALGORITHM": "nope"})(env)
    plain = gymnasium.make("Pendulum-v1")
    agent = tb.DDPG(plain, seed=0, **{**SMALL, "start_steps": 50}).learn(120)
    assert agent.num_timesteps == 120 and agent.predict(plain.reset(seed=0)[0])[0].shape == (1,)


def test_learn_in_rust_equals_the_python_loop_and_keeps_the_time_limit():
    # tb.make's env runs learn()'s loop in Rust; under another wrapper (which changes no
    # number) the same loop runs in Python. Both end with the same policy and episode count.
    import gymnasium

    from transfer_bench._agents import _native_chain

    fast_env = tb.make("InvertedPendulum-v5")
    slow_env = gymnasium.wrappers.RecordEpisodeStatistics(tb.make("InvertedPendulum-v5"))
    assert _native_chain(fast_env) is not None and _native_chain(slow_env) is None
    cfg = dict(seed=3, hidden=[16, 16], start_steps=100)
    fast = tb.TD3(fast_env, **cfg).learn(700).learn(650)
    slow = tb.TD3(slow_env, **cfg).learn(700).learn(650)
    obs = np.linspace(-0.5, 0.5, 4)
    assert np.array_equal(fast.predict(obs)[0], slow.predict(obs)[0])
    assert fast_env._elapsed_steps == slow_env.env._elapsed_steps
    assert np.array_equal(fast._obs, slow._obs)
