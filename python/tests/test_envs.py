"""The envs through the binding: Gymnasium's spaces and checker, registration, bitwise parity
with Gymnasium 1.2.2 on the committed trajectories, errors with the CLI's messages."""

from __future__ import annotations

import json

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import transfer_bench as tb
from conftest import ROOT

PARITY = sorted((ROOT / "crates" / "envs" / "tests" / "parity").glob("*.json"))


@pytest.mark.parametrize("env_id", tb.ENV_IDS)
def test_spaces_equal_gymnasiums_and_check_env_passes(env_id):
    ours = tb.make(env_id)
    theirs = gymnasium.make(env_id)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    assert ours.spec.max_episode_steps == theirs.spec.max_episode_steps
    check_env(ours.unwrapped, skip_render_check=True)
    obs, info = ours.reset(seed=3)
    again, _ = ours.reset(seed=3)
    assert obs.dtype == np.float64 and np.array_equal(obs, again)
    ours.close()
    theirs.close()


def test_registered_with_gymnasium_with_changes_and_kwargs():
    env = gymnasium.make("transfer_bench/Hopper-v5", changes=["foot.length*=0.75"], reset_noise_scale=0.0)
    assert env.unwrapped.changes == ["foot.length*=0.75"]
    obs, _ = env.reset(seed=0)
    # No reset noise: the initial state exactly.
    assert obs[0] == 1.25 and np.all(obs[1:] == 0.0)
    short = gymnasium.make("transfer_bench/InvertedPendulum-v5", max_episode_steps=5)
    short.reset(seed=0)
    flags = [short.step(np.zeros(1, np.float32))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


@pytest.mark.parametrize("path", PARITY, ids=[p.stem for p in PARITY])
def test_committed_gymnasium_trajectories_replay_bit_for_bit(path):
    case = json.loads(path.read_text())
    env = tb.make(case["env"], changes=case["changes"]).unwrapped
    env.reset(seed=0)
    obs0 = env.set_state(np.array(case["qpos"]), np.array(case["qvel"]))
    assert np.array_equal(obs0, np.array(case["obs0"])), "obs0"
    for t, (action, want) in enumerate(zip(case["actions"], case["steps"])):
        obs, reward, terminated, truncated, _ = env.step(np.array(action, dtype=np.float64))
        assert np.array_equal(obs, np.array(want["obs"])), f"step {t}: obs"
        assert reward == want["reward"], f"step {t}: reward"
        assert (terminated, truncated) == (want["terminated"], want["truncated"]), f"step {t}"
    assert len(PARITY) >= 16


def test_bad_changes_kwargs_and_ids_raise_value_error_with_the_valid_choices():
    with pytest.raises(ValueError) as e:
        tb.make("InvertedPendulum-v5", changes=["pole.lenth*=0.5"])
    msg = str(e.value)
    assert "unknown parameter `pole.lenth`" in msg and "pole.mass, pole.length, cart.mass" in msg, msg
    with pytest.raises(ValueError, match="not a number"):
        tb.make("InvertedPendulum-v5", changes=["pole.mass*=0.5x"])
    with pytest.raises(ValueError) as e:
        tb.make("Hopper-v5", changes=["pole.mass*=2"])
    assert "foot.length" in str(e.value), str(e.value)
    with pytest.raises(ValueError, match="reset_noise_scale"):
        tb.make("Hopper-v5", reset_nois_scale=0.1)
    with pytest.raises(ValueError, match="InvertedPendulum-v5"):
        tb.make("Hopper-v9")
    env = tb.make("Hopper-v5").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3"):
        env.step(np.zeros(2))


def test_changed_model_xml_compiles_in_mujoco_with_the_change_applied():
    base = tb.make("InvertedPendulum-v5").unwrapped
    heavy = tb.make("InvertedPendulum-v5", changes=["pole.mass*=3"]).unwrapped
    m0 = mujoco.MjModel.from_xml_string(base.model_xml())
    m3 = mujoco.MjModel.from_xml_string(heavy.model_xml())
    pole = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, "pole")
    assert m3.body_mass[pole] == pytest.approx(3 * m0.body_mass[pole], rel=1e-9)
    params = {e["id"]: e for e in tb.envs()}
    assert set(params) == set(tb.ENV_IDS)
    pm = [p for p in params["InvertedPendulum-v5"]["parameters"] if p["name"] == "pole.mass"][0]
    # MuJoCo's XML writer prints 6 significant digits: the saved model is that close.
    assert pm["default"] == pytest.approx(m0.body_mass[pole], rel=1e-5) and pm["unit"] == "kg"


def test_render_rgb_array_through_the_mujoco_package():
    env = tb.make("InvertedPendulum-v5", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    try:
        img = env.render()
    except Exception as e:  # no OpenGL on this machine (set MUJOCO_GL=egl or osmesa)
        pytest.skip(f"no OpenGL context for mujoco.Renderer: {e}")
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 0
    env.close()
