#!/usr/bin/env python3
"""Write bitwise reference trajectories from Gymnasium's MuJoCo v5 envs.

A Rust test (crates/envs/tests/parity) replays each file: it builds the same env,
applies the same dynamics changes to its MjSpec, sets qpos/qvel right after reset,
applies the recorded actions and must reproduce obs, reward, terminated and
truncated bit for bit.

Run:  tools/make_venv.sh && tools/.venv/bin/python tools/gym_reference.py
      [--out DIR] [--self-check] [--only SUBSTRING]

Pinned stack: gymnasium 1.2.2, mujoco 3.17.0, numpy (tools/requirements-gym.txt).

File format, one JSON object per case (<env_slug>_<case>.json):
  env, case, changes (canonical change strings, applied in order), qpos, qvel,
  elapsed_steps (TimeLimit counter when the state is set: always 0),
  actions (float64, exactly what was passed to env.step; truncated to the steps
  that were taken), obs0 (_get_obs() right after set_state), steps: list of
  {obs, reward, terminated, truncated}. The last step is the first one that
  returned terminated or truncated, or the step cap.

Semantics of the change strings (k, v: float64 parsed from the string; every
edit is one float64 operation x = x * k, x = x + v or x = v on the MjSpec before
compiling):
  <body>.mass*=k        every geom of the body: density *= k (mass *= k where an
                        explicit mass is set; none is in these models)
  gravity=v             option.gravity[2] = v
  friction*=k           every geom: friction[0] *= k (floor included)
  pole.length*=k        (InvertedDoublePendulum) geom cpole: fromto[3:6] *= k; each
                        child body of `pole`: pos = pos + (new_end - old_end)
  hinge2.damping=v      joint hinge2: damping[0] = v
  foot.length*=k        (Hopper) geom foot_geom (capsule along -x): h = size[1];
                        heel = pos[0] - h; size[1] = h * k; pos[0] = heel + h * k
  option.<attr>[i]OPv   spec.option attribute
  <kind>:<name>.<attr>[i]OPv   kind in body, geom, joint, site, actuator; an
                        actuator without a name is found by its transmission
                        target. Joint damping/stiffness are polynomial arrays in
                        MuJoCo 3.17: without an index, element 0 is meant.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import sys

import numpy as np

import gymnasium as gym
import mujoco

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.normpath(os.path.join(HERE, "..", "crates", "envs", "tests", "parity"))

SLUG = {
    "InvertedPendulum-v5": "inverted_pendulum_v5",
    "InvertedDoublePendulum-v5": "inverted_double_pendulum_v5",
    "Hopper-v5": "hopper_v5",
    "Walker2d-v5": "walker2d_v5",
    "HalfCheetah-v5": "half_cheetah_v5",
    "Ant-v5": "ant_v5",
    "Swimmer-v5": "swimmer_v5",
    "Reacher-v5": "reacher_v5",
}

EXPECTED_VERSIONS = {"gymnasium": "1.2.2", "mujoco": "3.17.0"}


# --------------------------------------------------------------------------
# Dynamics changes on an MjSpec
# --------------------------------------------------------------------------

def _apply_op(old: float, op: str, val: float) -> float:
    old = float(old)
    if op == "*=":
        return old * val
    if op == "+=":
        return old + val
    if op == "=":
        return val
    raise ValueError(op)


def _edit_array_attr(obj, attr: str, index: int, op: str, val: float) -> None:
    arr = np.array(getattr(obj, attr), dtype=np.float64).copy()
    arr[index] = _apply_op(arr[index], op, val)
    setattr(obj, attr, arr)


def _edit_attr(obj, attr: str, index: int | None, op: str, val: float, poly_default0=False) -> None:
    cur = getattr(obj, attr)
    if isinstance(cur, (float, int)) and not isinstance(cur, bool):
        if index is not None:
            raise ValueError(f"{attr} is a scalar; no index allowed")
        setattr(obj, attr, _apply_op(cur, op, val))
        return
    if index is None:
        if poly_default0:
            index = 0
        else:
            raise ValueError(f"{attr} is an array; give an index")
    _edit_array_attr(obj, attr, index, op, val)


def _find_actuator(spec, name: str):
    named = [a for a in spec.actuators if a.name == name]
    if len(named) == 1:
        return named[0]
    by_target = [a for a in spec.actuators if not a.name and a.target == name]
    if len(by_target) == 1:
        return by_target[0]
    raise KeyError(f"no unique actuator named or targeting {name!r}")


def _scale_body_mass(spec, body_name: str, k: float) -> None:
    body = spec.body(body_name)
    geoms = body.geoms
    assert geoms, body_name
    for g in geoms:
        if not math.isnan(g.mass):
            g.mass = float(g.mass) * k
        else:
            g.density = float(g.density) * k


def _set_gravity_z(spec, v: float) -> None:
    g = np.array(spec.option.gravity, dtype=np.float64).copy()
    g[2] = v
    spec.option.gravity = g


def _scale_all_friction(spec, k: float) -> None:
    for g in spec.geoms:
        f = np.array(g.friction, dtype=np.float64).copy()
        f[0] = f[0] * k
        g.friction = f


def _idp_pole_length(spec, k: float) -> None:
    geom = spec.geom("cpole")
    ft = np.array(geom.fromto, dtype=np.float64).copy()
    assert not math.isnan(ft[0]), "cpole must be given by fromto"
    old_end = ft[3:6].copy()
    new_end = old_end * k
    ft[3:6] = new_end
    geom.fromto = ft
    disp = new_end - old_end
    pole = spec.body("pole")
    assert not pole.sites, "sites of body pole would have to move too"
    for child in pole.bodies:
        child.pos = np.array(child.pos, dtype=np.float64) + disp


def _joint_damping(spec, joint: str, v: float) -> None:
    _edit_attr(spec.joint(joint), "damping", None, "=", v, poly_default0=True)


def _hopper_foot_length(spec, k: float) -> None:
    geom = spec.geom("foot_geom")
    assert geom.type == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert math.isnan(geom.fromto[0]), "foot_geom must be given by pos/quat/size"
    # capsule axis = local z rotated by quat; must point along -x for "heel = pos.x - h"
    axis = np.zeros(3)
    mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, 1.0]), np.array(geom.quat, dtype=np.float64))
    assert abs(axis[0] + 1.0) < 1e-9 and abs(axis[1]) < 1e-9 and abs(axis[2]) < 1e-9, axis
    size = np.array(geom.size, dtype=np.float64).copy()
    pos = np.array(geom.pos, dtype=np.float64).copy()
    h = size[1]
    heel = pos[0] - h
    size[1] = h * k
    pos[0] = heel + h * k
    geom.size = size
    geom.pos = pos


NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
GENERIC_RE = re.compile(
    r"^(body|geom|joint|site|actuator):([A-Za-z0-9_\-]+)\.([a-z_]+)(?:\[(\d+)\])?(\*=|\+=|=)" + NUM + "$")
OPTION_RE = re.compile(r"^option\.([a-z_]+)(?:\[(\d+)\])?(\*=|\+=|=)" + NUM + "$")
SHORT_RE = re.compile(r"^([a-z_0-9]+)\.([a-z_]+)(\*=|=)" + NUM + "$")


# Capsule lengths given by fromto (the `from` end stays): (env, name) -> (geom, child bodies
# that move with the `to` end). The same table is crates/envs/src/changes/params.rs.
FROMTO_LENGTHS = {
    ("Ant-v5", "ankle_1"): ("left_ankle_geom", []),
    ("Ant-v5", "ankle_2"): ("right_ankle_geom", []),
    ("Ant-v5", "ankle_3"): ("third_ankle_geom", []),
    ("Ant-v5", "ankle_4"): ("fourth_ankle_geom", []),
    ("Reacher-v5", "link0"): ("link0", ["body1"]),
    ("Reacher-v5", "link1"): ("link1", ["fingertip"]),
}


# Named masses whose body is named otherwise (the rest: `NAME.mass` is body NAME).
MASS_BODIES = {("Reacher-v5", "link0"): "body0", ("Reacher-v5", "link1"): "body1"}


def _fromto_length(spec, geom_name: str, children: list, k: float) -> None:
    """to = from + (to - from) * k; the listed child bodies move with the `to` end."""
    geom = spec.geom(geom_name)
    ft = np.array(geom.fromto, dtype=np.float64).copy()
    assert not math.isnan(ft[0]), f"{geom_name} must be given by fromto"
    shift = np.zeros(3)
    for i in range(3):
        old = ft[3 + i]
        ft[3 + i] = ft[i] + (ft[3 + i] - ft[i]) * k
        shift[i] = ft[3 + i] - old
    geom.fromto = ft
    for name in children:
        b = spec.body(name)
        pos = np.array(b.pos, dtype=np.float64).copy()
        for i in range(3):
            pos[i] = pos[i] + shift[i]
        b.pos = pos


def apply_change(spec, env_id: str, change: str) -> None:
    m = GENERIC_RE.match(change)
    if m:
        kind, name, attr, idx, op, val = m.groups()
        idx = None if idx is None else int(idx)
        val = float(val)
        if kind == "actuator":
            obj = _find_actuator(spec, name)
        else:
            obj = getattr(spec, kind)(name)
            if obj is None:
                raise KeyError(f"{kind} {name!r} not found")
        poly = kind == "joint" and attr in ("damping", "stiffness")
        _edit_attr(obj, attr, idx, op, val, poly_default0=poly)
        return
    m = OPTION_RE.match(change)
    if m:
        attr, idx, op, val = m.groups()
        _edit_attr(spec.option, attr, None if idx is None else int(idx), op, float(val))
        return
    m = re.match(r"^gravity=" + NUM + "$", change)
    if m:
        _set_gravity_z(spec, float(m.group(1)))
        return
    m = re.match(r"^friction\*=" + NUM + "$", change)
    if m:
        _scale_all_friction(spec, float(m.group(1)))
        return
    m = SHORT_RE.match(change)
    if m:
        name, attr, op, val = m.groups()
        val = float(val)
        if attr == "mass" and op == "*=":
            _scale_body_mass(spec, MASS_BODIES.get((env_id, name), name), val)
            return
        if env_id == "InvertedDoublePendulum-v5" and name == "pole" and attr == "length" and op == "*=":
            _idp_pole_length(spec, val)
            return
        if env_id == "Hopper-v5" and name == "foot" and attr == "length" and op == "*=":
            _hopper_foot_length(spec, val)
            return
        if attr == "length" and op == "*=" and (env_id, name) in FROMTO_LENGTHS:
            geom, children = FROMTO_LENGTHS[(env_id, name)]
            _fromto_length(spec, geom, children, val)
            return
        if attr == "damping" and op == "=":
            _joint_damping(spec, name, val)
            return
    raise ValueError(f"unknown change {change!r} for {env_id}")


def swap_model(env, model: mujoco.MjModel) -> None:
    """Replace the physics of a made env by `model`, updating what MujocoEnv cached."""
    u = env.unwrapped
    # MujocoEnv._initialize_simulation sets these two (render-only) fields; copy them
    # so that the only differences from a from_xml_path model are the intended ones.
    model.vis.global_.offwidth = u.model.vis.global_.offwidth
    model.vis.global_.offheight = u.model.vis.global_.offheight
    data = mujoco.MjData(model)
    u.model = model
    u.data = data
    u.init_qpos = data.qpos.ravel().copy()
    u.init_qvel = data.qvel.ravel().copy()
    u._set_action_space()
    r = getattr(u, "mujoco_renderer", None)
    if r is not None:
        r.model = model
        r.data = data


def build_model(env, env_id: str, changes: list[str]) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(env.unwrapped.fullpath)
    for c in changes:
        apply_change(spec, env_id, c)
    return spec.compile()


# --------------------------------------------------------------------------
# Actions
# --------------------------------------------------------------------------

def _env_step_map(model: mujoco.MjModel, frame_skip: int, x: np.ndarray, a: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(model)
    nv = model.nv
    d.qpos[:] = x[:nv]
    d.qvel[:] = x[nv:]
    d.ctrl[:] = a
    mujoco.mj_step(model, d, nstep=frame_skip)
    return np.concatenate([d.qpos, d.qvel])


def lqr_gain(model: mujoco.MjModel, frame_skip: int, Q, R) -> np.ndarray:
    """Discrete LQR gain for one env step (frame_skip mj_steps, ctrl held) around
    qpos=qvel=0 (central finite differences; mjd_transitionFD has no RK4)."""
    nx, nu, eps = 2 * model.nv, model.nu, 1e-6
    x0, u0 = np.zeros(nx), np.zeros(nu)
    A = np.zeros((nx, nx))
    B = np.zeros((nx, nu))
    for i in range(nx):
        e = np.zeros(nx)
        e[i] = eps
        A[:, i] = (_env_step_map(model, frame_skip, x0 + e, u0) - _env_step_map(model, frame_skip, x0 - e, u0)) / (2 * eps)
    for i in range(nu):
        e = np.zeros(nu)
        e[i] = eps
        B[:, i] = (_env_step_map(model, frame_skip, x0, u0 + e) - _env_step_map(model, frame_skip, x0, u0 - e)) / (2 * eps)
    P = Q.copy()
    for _ in range(5000):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ K)
    return K


# --------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------

def C(env, case, seed, noise, n, changes=(), oob=1.0, policy="uniform", amp=1.0, zero_state=False):
    return dict(env=env, case=case, seed=seed, noise=noise, n=n, changes=list(changes),
                oob=oob, policy=policy, amp=amp, zero_state=zero_state)


IP, IDP, HOP, WAL = "InvertedPendulum-v5", "InvertedDoublePendulum-v5", "Hopper-v5", "Walker2d-v5"
HC, ANT, SWI, REA = "HalfCheetah-v5", "Ant-v5", "Swimmer-v5", "Reacher-v5"

# policy: "uniform" = i.i.d. uniform in [oob*low, oob*high] (falls within a few dozen
# steps); "lqr_noisy"/"pd_noisy" = a stabilising controller plus amp * uniform noise,
# clipped to [oob*low, oob*high] (long trajectories through many contacts, still ending
# in termination). The controller is evaluated here; the files hold plain actions.
CASES = [
    # InvertedPendulum: terminated when |hinge| > 0.2
    C(IP, "random_a", 1001, 0.05, 300),
    C(IP, "random_oob", 1002, 0.1, 300, oob=1.5),
    C(IP, "lqr_noisy_a", 1003, 0.1, 300, policy="lqr_noisy", amp=0.6),
    C(IP, "lqr_noisy_oob", 1004, 0.15, 300, oob=1.5, policy="lqr_noisy", amp=0.6),
    C(IP, "truncation", 1005, 0.0, 1000, policy="lqr_noisy", amp=0.2, zero_state=True),
    C(IP, "pole_mass_3", 1006, 0.05, 300, ["pole.mass*=3"], policy="lqr_noisy", amp=0.6),
    C(IP, "pole_mass_2_5", 1007, 0.1, 300, ["pole.mass*=2.5"], policy="lqr_noisy", amp=0.6),
    C(IP, "gravity_half", 1008, 0.1, 300, ["gravity=-4.9"], oob=1.5, policy="lqr_noisy", amp=0.6),
    C(IP, "cart_mass_2", 1009, 0.1, 300, ["cart.mass*=2"], policy="lqr_noisy", amp=0.6),
    # InvertedDoublePendulum: terminated when the tip's y <= 1
    C(IDP, "random_a", 2001, 0.05, 300),
    C(IDP, "random_oob", 2002, 0.2, 300, oob=1.5),
    C(IDP, "lqr_noisy_a", 2003, 0.1, 300, policy="lqr_noisy", amp=0.5),
    C(IDP, "lqr_noisy_oob", 2004, 0.1, 300, oob=1.5, policy="lqr_noisy", amp=0.5),
    C(IDP, "pole_length_1_5", 2005, 0.1, 300, ["pole.length*=1.5"], policy="lqr_noisy", amp=0.5),
    C(IDP, "hinge2_damping", 2006, 0.1, 300, ["hinge2.damping=0.5"], oob=1.5, policy="lqr_noisy", amp=0.5),
    # Hopper: foot touches the floor within a few steps; terminated on height/angle
    C(HOP, "contact_a", 3001, 0.005, 400),
    C(HOP, "contact_oob", 3002, 0.1, 400, oob=1.5),
    C(HOP, "pd_a", 3003, 0.05, 400, policy="pd_noisy", amp=0.5),
    C(HOP, "pd_oob", 3004, 0.02, 400, oob=1.5, policy="pd_noisy", amp=0.5),
    C(HOP, "foot_length_0_5", 3005, 0.02, 400, ["foot.length*=0.5"], policy="pd_noisy", amp=0.5),
    C(HOP, "foot_length_0_75", 3006, 0.02, 400, ["foot.length*=0.75"], oob=1.5, policy="pd_noisy", amp=0.5),
    C(HOP, "torso_mass_1_5", 3007, 0.05, 400, ["torso.mass*=1.5"], policy="pd_noisy", amp=0.5),
    C(HOP, "timestep_half", 3008, 0.02, 400, ["option.timestep*=0.5"], policy="pd_noisy", amp=0.5),
    C(HOP, "foot_0_75_gravity", 3009, 0.02, 400, ["foot.length*=0.75", "gravity=-4.9"], policy="pd_noisy", amp=0.5),
    # Walker2d
    C(WAL, "contact_a", 4001, 0.005, 400),
    C(WAL, "contact_oob", 4002, 0.1, 400, oob=1.5),
    C(WAL, "pd_a", 4003, 0.05, 400, policy="pd_noisy", amp=0.5),
    C(WAL, "friction_half", 4004, 0.02, 400, ["friction*=0.5"], policy="pd_noisy", amp=0.5),
    C(WAL, "thigh_damping_2", 4005, 0.02, 400, ["joint:thigh_joint.damping=2"], policy="pd_noisy", amp=0.5),
    C(WAL, "thigh_gear_2", 4006, 0.02, 400, ["actuator:thigh_joint.gear[0]*=2"], oob=1.5, policy="pd_noisy", amp=0.5),
    C(WAL, "foot_size_half", 4007, 0.02, 400, ["geom:foot_geom.size[1]*=0.5"], policy="pd_noisy", amp=0.5),
    C(WAL, "torso_up", 4008, 0.02, 400, ["body:torso.pos[2]+=0.1"], policy="pd_noisy", amp=0.5),
    # HalfCheetah: never terminates; 200 random steps through many ground contacts
    C(HC, "random_a", 5001, 0.1, 200),
    C(HC, "random_oob", 5002, 0.1, 200, oob=1.5),
    C(HC, "gravity_fthigh_gear", 5003, 0.1, 200, ["gravity=-14.7", "actuator:fthigh.gear[0]*=0.5"]),
    C(HC, "bthigh_damping_friction", 5004, 0.1, 200, ["bthigh.damping=2", "friction*=0.5"]),
    # Ant: terminated when the torso leaves z in [0.2, 1]; contact forces in the observation
    C(ANT, "random_a", 6001, 0.1, 300),
    C(ANT, "random_oob", 6002, 0.1, 300, oob=1.5),
    C(ANT, "torso_mass_2", 6003, 0.1, 300, ["torso.mass*=2"]),
    C(ANT, "ankle_1_length_gravity", 6004, 0.1, 300, ["ankle_1.length*=0.75", "gravity=-4.9"]),
    C(ANT, "gentle", 6005, 0.05, 150, oob=0.3),
    C(ANT, "gentle_friction_half", 6006, 0.05, 150, ["friction*=0.5"], oob=0.3),
    # Swimmer: never terminates
    C(SWI, "random_a", 7001, 0.1, 300),
    C(SWI, "viscosity_2", 7002, 0.1, 300, ["option.viscosity*=2"]),
    C(SWI, "motor1_gear_2", 7003, 0.1, 300, ["actuator:motor1_rot.gear[0]*=2"], oob=1.5),
    # Reacher: never terminates; the target is part of qpos
    C(REA, "random_a", 8001, 0.05, 200),
    C(REA, "link0_length_1_5", 8002, 0.05, 200, ["link0.length*=1.5"]),
    C(REA, "link1_mass_2_damping", 8003, 0.05, 200, ["link1.mass*=2", "joint0.damping=0.5"]),
]


# LQR weights per env (state = qpos, qvel), R = 1.
LQR_Q = {
    IP: np.diag([1.0, 20.0, 0.1, 0.5]),
    IDP: np.diag([1.0, 20.0, 20.0, 0.1, 0.5, 0.5]),
}
# Joint PD gains for the walkers (actuated joints are qpos[3:], qvel[3:]).
PD_GAINS = {HOP: (1.0, 0.1), WAL: (1.0, 0.1)}


def make_policy(rng, env, c):
    """Return a function state -> action (float64 array). Every action is drawn here and
    recorded; the Rust side only replays the numbers. Actions are limited to
    [oob * low, oob * high]: oob = 1 keeps them inside the bounds, oob = 1.5 lets them
    go up to 1.5x outside (MuJoCo clamps ctrl to ctrlrange)."""
    u = env.unwrapped
    lo = u.model.actuator_ctrlrange[:, 0].astype(np.float64)
    hi = u.model.actuator_ctrlrange[:, 1].astype(np.float64)
    policy, oob, amp = c["policy"], c["oob"], c["amp"]
    nu = u.model.nu

    if policy == "uniform":
        return lambda state: rng.uniform(lo * oob, hi * oob)
    if policy in ("lqr", "lqr_noisy"):
        K = lqr_gain(u.model, u.frame_skip, LQR_Q[c["env"]], np.eye(nu))

        def lqr(state):
            a = -(K @ state)
            if policy == "lqr_noisy":
                a = a + amp * rng.uniform(lo * oob, hi * oob)
            return np.clip(a, lo * oob, hi * oob).astype(np.float64).reshape(nu)
        return lqr
    if policy == "pd_noisy":
        kp, kd = PD_GAINS[c["env"]]
        nq = u.model.nq

        def pd(state):
            q, qd = state[3:nq], state[nq + 3:]
            a = -kp * q - kd * qd + amp * rng.uniform(lo * oob, hi * oob)
            return np.clip(a, lo * oob, hi * oob).astype(np.float64)
        return pd
    raise ValueError(policy)


def _f(x) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError("non-finite value in a reference trajectory")
    return x


def _fl(a) -> list[float]:
    return [_f(x) for x in np.asarray(a, dtype=np.float64).ravel()]


def run_case(c, model_override=None, actions_override=None, state_override=None):
    """Run one case; returns the record dict. `model_override` replaces the compiled
    model (used by the self-check); `actions_override`/`state_override` replay."""
    env = gym.make(c["env"])
    env.reset(seed=0)
    u = env.unwrapped
    if model_override is not None:
        if model_override != "xml":
            swap_model(env, model_override)
    elif c["changes"]:
        swap_model(env, build_model(env, c["env"], c["changes"]))
    rng = np.random.default_rng(c["seed"])
    if state_override is not None:
        qpos, qvel = (np.array(x, dtype=np.float64) for x in state_override)
    elif c["zero_state"]:
        qpos, qvel = np.zeros(u.model.nq), np.zeros(u.model.nv)
    else:
        s = c["noise"]
        qpos = u.init_qpos + rng.uniform(-s, s, size=u.model.nq)
        qvel = u.init_qvel + rng.uniform(-s, s, size=u.model.nv)
    u.set_state(qpos, qvel)
    assert env._elapsed_steps == 0  # TimeLimit wrapper
    obs0 = u._get_obs()
    if actions_override is not None:
        actions, ctrl = [np.array(a, dtype=np.float64) for a in actions_override], None
    else:
        actions, ctrl = None, make_policy(rng, env, c)
    applied, steps = [], []
    n = len(actions) if actions is not None else c["n"]
    for t in range(n):
        if actions is not None:
            a = actions[t]
        else:
            a = ctrl(np.concatenate([u.data.qpos, u.data.qvel]))
        obs, reward, terminated, truncated, _ = env.step(a)
        applied.append(_fl(a))
        steps.append({"obs": _fl(obs), "reward": _f(reward),
                      "terminated": bool(terminated), "truncated": bool(truncated)})
        if terminated or truncated:
            break
    rec = {"env": c["env"], "case": c["case"], "changes": list(c["changes"]),
           "qpos": _fl(qpos), "qvel": _fl(qvel), "elapsed_steps": 0,
           "actions": applied, "obs0": _fl(obs0), "steps": steps}
    env.close()
    return rec, u


def dumps(rec) -> str:
    """Compact JSON, one step per line. Python's float repr is the shortest string that
    round-trips, so a correct f64 parser recovers the exact bits."""
    def d(x):
        return json.dumps(x, separators=(",", ":"), allow_nan=False)
    head = {k: rec[k] for k in ("env", "case", "changes", "qpos", "qvel", "elapsed_steps")}
    parts = ["{" + d(head)[1:-1]]
    parts.append('"actions":[\n' + ",\n".join(d(a) for a in rec["actions"]) + "\n]")
    parts.append('"obs0":' + d(rec["obs0"]))
    parts.append('"steps":[\n' + ",\n".join(d(s) for s in rec["steps"]) + "\n]}")
    return ",\n".join(parts) + "\n"


def file_name(c) -> str:
    return f"{SLUG[c['env']]}_{c['case']}.json"


# --------------------------------------------------------------------------
# Self-check
# --------------------------------------------------------------------------

MODEL_FIELDS = ["body_mass", "body_inertia", "body_pos", "body_subtreemass", "geom_size",
                "geom_pos", "geom_friction", "geom_rbound", "dof_damping", "dof_invweight0",
                "actuator_gear", "jnt_qposadr"]


def _model_diff(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    out = []
    for f in MODEL_FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        if x.shape != y.shape or not np.array_equal(x, y):
            out.append(f)
    for f in ("timestep", "gravity"):
        if not np.array_equal(np.asarray(getattr(a.opt, f)), np.asarray(getattr(b.opt, f))):
            out.append("opt." + f)
    return out


def _full_model_equal(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """Compare every numeric array attribute of two models; return the differing names."""
    diff = []
    for name in dir(a):
        if name.startswith("_"):
            continue
        try:
            x = getattr(a, name)
        except Exception:
            continue
        if isinstance(x, np.ndarray):
            y = getattr(b, name)
            if x.shape != y.shape or x.tobytes() != y.tobytes():
                diff.append(name)
    for sub in ("opt", "stat"):
        for name in dir(getattr(a, sub)):
            if name.startswith("_"):
                continue
            x, y = getattr(getattr(a, sub), name), getattr(getattr(b, sub), name)
            if isinstance(x, (float, int, np.ndarray)) and not callable(x):
                if np.asarray(x).tobytes() != np.asarray(y).tobytes():
                    diff.append(f"{sub}.{name}")
    return diff


def replay_file(path: str) -> bool:
    """Replay a written file the way the Rust test does (fresh env, changes from the
    file, state and actions parsed from JSON) and compare everything bitwise."""
    with open(path) as fh:
        rec = json.load(fh)
    c = C(rec["env"], rec["case"], 0, 0.0, len(rec["actions"]), rec["changes"])
    again, _ = run_case(c, actions_override=rec["actions"], state_override=(rec["qpos"], rec["qvel"]))
    return again == rec


def self_check(out_dir: str) -> bool:
    ok = True

    def report(cond, msg):
        nonlocal ok
        ok = ok and bool(cond)
        print(("PASS " if cond else "FAIL ") + msg)

    # 1. xml model vs compiled unedited spec: identical trajectories and models
    for name in ("hopper_v5_pd_a", "walker2d_v5_pd_a", "inverted_double_pendulum_v5_lqr_noisy_a",
                 "inverted_pendulum_v5_truncation"):
        c = next(c for c in CASES if file_name(c) == name + ".json")
        rec_xml, u_xml = run_case(c, model_override="xml")
        env = gym.make(c["env"])
        spec_model = build_model(env, c["env"], [])
        xml_model = mujoco.MjModel.from_xml_path(env.unwrapped.fullpath)
        env.close()
        fd = _full_model_equal(xml_model, spec_model)
        report(not fd, f"{name}: MjModel from_xml_path == MjSpec.compile() (all arrays) {fd}")
        rec_spec, u_spec = run_case(c, model_override=spec_model)
        report(u_spec.model is spec_model, f"{name}: env uses swapped model object")
        report(dumps(rec_xml) == dumps(rec_spec),
               f"{name}: xml-model trajectory == swapped unedited-spec trajectory "
               f"({len(rec_xml['steps'])} steps, end terminated={rec_xml['steps'][-1]['terminated']})")

    # 2. each changed case: the swap took effect and changes the trajectory
    for c in CASES:
        if not c["changes"]:
            continue
        rec, u = run_case(c)
        env = gym.make(c["env"])
        base = mujoco.MjModel.from_xml_path(env.unwrapped.fullpath)
        env.close()
        diffs = _model_diff(base, u.model)
        base_rec, _ = run_case(c, model_override="xml", actions_override=rec["actions"],
                               state_override=(rec["qpos"], rec["qvel"]))
        differs = dumps(base_rec) != dumps(rec)
        report(diffs and differs, f"{file_name(c)}: {c['changes']} -> model fields differ: {diffs}; "
               f"trajectory differs from unedited: {differs}")
        if c["changes"] == ["pole.mass*=3"] or c["changes"] == ["torso.mass*=1.5"]:
            bid = 2 if c["env"] == IP else 1
            k = 3.0 if c["env"] == IP else 1.5
            report(u.model.body_mass[bid] == base.body_mass[bid] * k or
                   abs(u.model.body_mass[bid] / base.body_mass[bid] - k) < 1e-12,
                   f"  body_mass[{bid}] {base.body_mass[bid]!r} -> {u.model.body_mass[bid]!r}")
        if c["env"] == HOP and "foot.length*=0.5" in c["changes"]:
            g = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, "foot_geom")
            report(u.model.geom_size[g][1] == 0.0975 and u.model.geom_pos[g][0] == -0.1625,
                   f"  foot_geom size {u.model.geom_size[g]} pos {u.model.geom_pos[g]}")
        if c["env"] == HOP and "option.timestep*=0.5" in c["changes"]:
            report(u.model.opt.timestep == 0.001 and u.dt == 0.004, f"  timestep {u.model.opt.timestep} dt {u.dt}")

    # 3. step semantics the Rust side relies on
    env = gym.make(HOP)
    env.reset(seed=0)
    u = env.unwrapped
    m, d = u.model, u.data
    d2 = mujoco.MjData(m)
    mujoco.mj_copyData(d2, m, d)
    a = np.array([0.3, -0.7, 1.2])
    u.do_simulation(a, u.frame_skip)
    d2.ctrl[:] = a
    for _ in range(u.frame_skip):
        mujoco.mj_step(m, d2)
    mujoco.mj_rnePostConstraint(m, d2)
    same = all(np.array_equal(getattr(d, f), getattr(d2, f))
               for f in ("qpos", "qvel", "qacc", "cfrc_ext", "qfrc_constraint", "site_xpos", "xpos"))
    report(same, "mj_step(nstep=n) + mj_rnePostConstraint == n x mj_step + mj_rnePostConstraint")
    report(d.ctrl[2] == 1.2, f"data.ctrl keeps the unclamped action ({d.ctrl}); MuJoCo clamps internally")
    env.close()

    rng = np.random.default_rng(7)
    seq_ok = True
    for n in (1, 3, 6):
        for _ in range(20000):
            s = np.square(rng.uniform(-1.5, 1.5, n))
            acc = 0.0
            for x in s:
                acc += float(x)
            seq_ok &= (np.sum(s) == acc)
    report(seq_ok, "np.sum(np.square(a)) for len 1/3/6 == left-to-right sum ((a0^2+a1^2)+a2^2)...")

    # 4. the written files replay bit for bit from their JSON contents
    files = sorted(f for f in os.listdir(out_dir) if f.endswith(".json")) if os.path.isdir(out_dir) else []
    bad = [f for f in files if not replay_file(os.path.join(out_dir, f))]
    report(files and not bad, f"replayed {len(files)} files in {out_dir} from JSON: mismatches {bad}")

    # RK4: position-dependent data after mj_step belongs to the last RK4 stage, not
    # to the final qpos; rewards/obs read it as is (no extra mj_forward).
    env = gym.make(IDP)
    env.reset(seed=0)
    u = env.unwrapped
    u.set_state(u.init_qpos + 0.1, u.init_qvel + 0.3)
    env.step(np.array([0.5]))
    d3 = mujoco.MjData(u.model)
    d3.qpos[:] = u.data.qpos
    d3.qvel[:] = u.data.qvel
    mujoco.mj_kinematics(u.model, d3)
    stale = not np.array_equal(u.data.site_xpos, d3.site_xpos)
    print(f"INFO IDP (RK4): site_xpos after step differs from kinematics of final qpos: {stale} "
          f"(diff {u.data.site_xpos[0] - d3.site_xpos[0]})")
    env.close()
    return ok


# --------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    ap.add_argument("--only", default=None, help="only cases whose file name contains this")
    ap.add_argument("--self-check", action="store_true",
                    help="run the model-swap and step-semantics checks instead of writing files")
    args = ap.parse_args(argv)

    for mod, want in EXPECTED_VERSIONS.items():
        have = sys.modules[mod].__version__
        if have != want:
            print(f"gym_reference.py: {mod} {have} found, {want} required "
                  f"(run tools/make_venv.sh and use tools/.venv/bin/python)", file=sys.stderr)
            return 2

    if args.self_check:
        return 0 if self_check(args.out) else 1

    os.makedirs(args.out, exist_ok=True)
    total = 0
    for c in CASES:
        name = file_name(c)
        if args.only and args.only not in name:
            continue
        rec, _ = run_case(c)
        text = dumps(rec)
        json.loads(text)  # well-formed
        path = os.path.join(args.out, name)
        with open(path, "w") as fh:
            fh.write(text)
        total += len(text)
        last = rec["steps"][-1]
        end = "terminated" if last["terminated"] else ("truncated" if last["truncated"] else "cap")
        env = gym.make(c["env"])
        cr = env.unwrapped.model.actuator_ctrlrange
        env.close()
        acts = np.array(rec["actions"])
        outside = int(np.sum((acts < cr[:, 0]) | (acts > cr[:, 1])))
        print(f"{name:48s} {len(rec['steps']):5d} steps  end={end:10s} oob={outside:4d} {len(text):8d} B  "
              f"sha256={hashlib.sha256(text.encode()).hexdigest()[:12]}")
    print(f"total {total} B")
    return 0


if __name__ == "__main__":
    sys.exit(main())
