"""Adapters: the changeable parameters of a Gymnasium env, and how to apply a change.

An adapter is a class with
  parameters: dict           name -> what it edits (the names changes may target)
  before_reset(env, changes) optional; called once before the first reset (model file edits)
  after_load(env, changes)   optional; called once after the first reset (loaded bodies)
  values(env) -> dict        current value of every parameter (after a reset)
where `env` is the unwrapped env and `changes` the list of changes, each a named tuple
(param, op, value) with op one of "=", "*=", "+=", whose `apply(current)` gives the new value,
in the order the spec gives them. Only changes naming a listed parameter reach the adapter.
A module of your own registers adapters with a module-level dict
TRANSFER_BENCH_ADAPTERS = {"MyEnv-v0": MyAdapter}; examples/gym/slider_env.py is one.

The built-in ones cover PyBullet's envs of the paper (pybullet-envs-gymnasium 0.6.0).
"""

import hashlib
import os
import re
import tempfile


def _changes_of(changes, name):
    return [c for c in changes if c.param == name]


def _apply_all(current, changes):
    for c in changes:
        current = c.apply(current)
    if not current == current or current in (float("inf"), float("-inf")):
        raise ChangeError(f"the change gives {current}")  # noqa: F821
    return current


class _Bullet:
    """Shared parts of the PyBullet adapters: masses of named links, gravity, friction."""

    masses = {}  # parameter -> robot part name
    friction = False

    def __init__(self):
        self.parameters = {f"{p}.mass": f"mass of {part} (its inertia scales with it)" for p, part in self.masses.items()}
        self.parameters["gravity"] = "z component of gravity (the scene sets it at every reset)"
        if self.friction:
            self.parameters["friction"] = "lateral friction of every link, floor included (Bullet multiplies the pair's)"

    def _part(self, env, name):
        part = env.robot.parts[name]
        return part.bodies[part.bodyIndex], part.bodyPartIndex

    def _links(self, env):
        """Every (body, link) of the scene, bases included."""
        p = env._p
        for b in range(p.getNumBodies()):
            body = p.getBodyUniqueId(b)
            for link in range(-1, p.getNumJoints(body)):
                yield body, link

    def after_load(self, env, changes):
        p = env._p
        for param, part in self.masses.items():
            ops = _changes_of(changes, f"{param}.mass")
            if ops:
                body, link = self._part(env, part)
                mass = _apply_all(p.getDynamicsInfo(body, link)[0], ops)
                if mass <= 0:
                    raise ChangeError(f"`{param}.mass` must stay positive, the change gives {mass}")  # noqa: F821
                p.changeDynamics(body, link, mass=mass)
        ops = _changes_of(changes, "gravity")
        if ops:
            world = env.scene.cpp_world
            g = _apply_all(-world.gravity, ops)
            world.gravity = -g
            p.setGravity(0, 0, g)
        ops = _changes_of(changes, "friction")
        if ops:
            for body, link in self._links(env):
                mu = _apply_all(p.getDynamicsInfo(body, link)[1], ops)
                if mu < 0:
                    raise ChangeError(f"`friction` must stay non-negative, the change gives {mu}")  # noqa: F821
                p.changeDynamics(body, link, lateralFriction=mu)

    def values(self, env):
        p = env._p
        out = {}
        for param, part in self.masses.items():
            body, link = self._part(env, part)
            out[f"{param}.mass"] = p.getDynamicsInfo(body, link)[0]
        out["gravity"] = -env.scene.cpp_world.gravity
        if self.friction:
            body, link = self._part(env, self.friction_part)
            out["friction"] = p.getDynamicsInfo(body, link)[1]
        return out


class InvertedPendulum(_Bullet):
    masses = {"pole": "pole", "cart": "cart"}


class InvertedDoublePendulum(_Bullet):
    masses = {"pole": "pole", "pole2": "pole2", "cart": "cart"}


class _Walker(_Bullet):
    """Hopper and Walker2D: masses, gravity, friction, and each foot's length, which is an edit
    of the model file (the toe moves, the heel stays) written under a name made of its content:
    PyBullet caches model files by name, so an edited file never has the name of another."""

    friction = True
    friction_part = "torso"
    feet = {"foot": "foot_geom"}

    def __init__(self):
        super().__init__()
        for foot in self.feet:
            self.parameters[f"{foot}.length"] = f"length of {foot}'s capsule (the heel stays)"

    def _xml(self, env):
        import pybullet_data

        return os.path.join(pybullet_data.getDataPath(), "mjcf", env.robot.model_xml)

    def before_reset(self, env, changes):
        ops = {foot: _changes_of(changes, f"{foot}.length") for foot in self.feet}
        if not any(ops.values()):
            return
        with open(self._xml(env)) as f:
            text = f.read()
        for foot, geom in self.feet.items():
            if ops[foot]:
                text = _scale_fromto(text, geom, lambda length, o=ops[foot]: _apply_all(length, o), foot)
        digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        folder = os.path.join(tempfile.gettempdir(), "transfer-bench-gym")
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, f"{digest}-{os.path.basename(env.robot.model_xml)}")
        if not os.path.exists(path):
            tmp = f"{path}.{os.getpid()}.partial"
            with open(tmp, "w") as f:
                f.write(text)
            os.replace(tmp, path)
        env.robot.model_xml = path

    def values(self, env):
        out = super().values(env)
        with open(self._xml(env)) as f:
            text = f.read()
        for foot, geom in self.feet.items():
            a, b = _fromto(text, geom)
            out[f"{foot}.length"] = sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5
        return out


_GEOM = r'(<geom[^>]*\bname="{}"[^>]*>)'


def _fromto(text, geom):
    m = re.search(_GEOM.format(re.escape(geom)), text)
    f = re.search(r'fromto="([^"]*)"', m.group(1)) if m else None
    if not f:
        raise ChangeError(f"the model file has no geom `{geom}` with a fromto")  # noqa: F821
    v = [float(x) for x in f.group(1).split()]
    return v[:3], v[3:]


def _scale_fromto(text, geom, new_length, foot):
    heel, toe = _fromto(text, geom)
    length = sum((x - y) ** 2 for x, y in zip(heel, toe)) ** 0.5
    target = new_length(length)
    if target <= 0:
        raise ChangeError(f"`{foot}.length` must stay positive, the change gives {target}")  # noqa: F821
    k = target / length
    toe = [h + k * (t - h) for h, t in zip(heel, toe)]
    fromto = " ".join(repr(x) for x in heel + toe)

    def edit(m):
        return re.sub(r'fromto="[^"]*"', f'fromto="{fromto}"', m.group(1))

    return re.sub(_GEOM.format(re.escape(geom)), edit, text, count=1)


class Hopper(_Walker):
    masses = {"torso": "torso", "thigh": "thigh", "leg": "leg", "foot": "foot"}


class Walker2D(_Walker):
    masses = {"torso": "torso", "thigh": "thigh", "leg": "leg", "foot": "foot",
              "thigh_left": "thigh_left", "leg_left": "leg_left", "foot_left": "foot_left"}
    feet = {"foot": "foot_geom", "foot_left": "foot_left_geom"}


# The package that registers each built-in id, imported for a `gym:ID` without a module.
BUILTIN_MODULES = {
    name: "pybullet_envs_gymnasium"
    for name in [
        "InvertedPendulumBulletEnv-v0",
        "InvertedPendulumSwingupBulletEnv-v0",
        "InvertedDoublePendulumBulletEnv-v0",
        "HopperBulletEnv-v0",
        "Walker2DBulletEnv-v0",
        "HalfCheetahBulletEnv-v0",
        "AntBulletEnv-v0",
        "ReacherBulletEnv-v0",
    ]
}

BUILTIN_ADAPTERS = {
    "InvertedPendulumBulletEnv-v0": InvertedPendulum,
    "InvertedPendulumSwingupBulletEnv-v0": InvertedPendulum,
    "InvertedDoublePendulumBulletEnv-v0": InvertedDoublePendulum,
    "HopperBulletEnv-v0": Hopper,
    "Walker2DBulletEnv-v0": Walker2D,
}
