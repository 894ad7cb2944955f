"""transfer-bench's Gymnasium worker: one env per process, driven by the Rust binary over pipes.

Run as `python -u worker-<hash>.py`, a file the Rust side writes once: this file, adapters.py and
a call of main(). The protocol runs on the
process's original stdout, which is moved away first, so that whatever the env prints (PyBullet
prints its build time to fd 1) goes to stderr and cannot corrupt a reply.

Frames both ways are one tag byte, a little-endian u32 length and the payload:
  M json   make: {"id", "kwargs", "changes": [[param, op, value], ...]} -> json spaces
  R u8 u64 reset (has_seed, seed)                                        -> f64 obs
  S f64*   step                                                          -> f64 obs, f64 reward,
                                                                            u8 terminated, u8 truncated
  V        values of the changeable parameters (after a reset)          -> json {name: value}
  G        the env's RNG state                                           -> json
  P json   put an RNG state back                                         -> empty
  N        nothing (the protocol's own round trip, for bench-gym)      -> empty
  Q        quit
A reply's tag is b"O" (ok), b"C" (a change the adapter refuses; the message says why) or b"E"
(any other error: its message, with the traceback's last frames where it was unexpected).
"""

import collections
import contextlib
import importlib
import json
import os
import struct
import sys
import traceback

# The protocol's own descriptors; fd 1 becomes stderr for whatever the env prints.
_OUT = os.dup(1)
os.dup2(2, 1)
sys.stdout = sys.stderr
_IN = os.dup(0)
_pending = bytearray()


def _read_frame():
    """The next request, (tag, payload): one read syscall per frame in the common case (the
    Rust side writes a frame at once)."""
    global _pending
    while True:
        if len(_pending) >= 5:
            n = int.from_bytes(_pending[1:5], "little")
            if len(_pending) >= 5 + n:
                tag, body = _pending[:1], bytes(_pending[5 : 5 + n])
                del _pending[: 5 + n]
                return bytes(tag), body
        chunk = os.read(_IN, 1 << 16)
        if not chunk:
            raise EOFError
        _pending += chunk


def _reply(tag, payload=b""):
    data = tag + len(payload).to_bytes(4, "little") + payload
    while data:
        data = data[os.write(_OUT, data) :]


class ChangeError(Exception):
    """A change the env's adapter cannot apply (unknown parameter, bad value)."""


class Change(collections.namedtuple("Change", "param op value")):
    """One dynamics change as an adapter gets it: `pole.mass*=3` is
    Change("pole.mass", "*=", 3.0); `apply(current)` gives the new value."""

    def apply(self, current):
        if self.op == "=":
            return self.value
        if self.op == "*=":
            return current * self.value
        if self.op == "+=":
            return current + self.value
        raise ChangeError(f"unknown operator {self.op!r}")


def find_adapter(gym_id, env):
    """The adapter for `gym_id`: one registered by an imported module in its
    TRANSFER_BENCH_ADAPTERS dict, else a built-in one, else None (no changeable parameters)."""
    name = gym_id.split(":")[-1]
    for module in list(sys.modules.values()):
        table = getattr(module, "TRANSFER_BENCH_ADAPTERS", None)
        if isinstance(table, dict) and name in table:
            return table[name]()
    builtin = BUILTIN_ADAPTERS.get(name)  # noqa: F821 (adapters.py, appended)
    return builtin() if builtin else None


@contextlib.contextmanager
def _refusals():
    """An adapter refuses a change by raising ValueError (or ChangeError)."""
    try:
        yield
    except ValueError as e:
        raise ChangeError(str(e)) from e


class Worker:
    def __init__(self):
        self.env = None
        self.adapter = None
        self.changes = []
        self.loaded = False

    def make(self, spec):
        import gymnasium

        gym_id = spec["id"]
        if ":" in gym_id:
            importlib.import_module(gym_id.split(":")[0])
        elif gym_id in BUILTIN_MODULES:  # noqa: F821 (adapters.py)
            importlib.import_module(BUILTIN_MODULES[gym_id])  # noqa: F821
        self.env = gymnasium.make(gym_id, **spec.get("kwargs", {}))
        self.adapter = find_adapter(gym_id, self.env)
        params = dict(getattr(self.adapter, "parameters", {}) or {})
        self.changes = [Change(p, op, float(v)) for p, op, v in spec.get("changes", [])]
        unknown = [c.param for c in self.changes if c.param not in params]
        if unknown:
            valid = ", ".join(params) if params else "(none: the env has no adapter)"
            raise ChangeError(
                "unknown parameter(s) " + ", ".join(f"`{p}`" for p in unknown) + "; valid: " + valid
            )
        if self.adapter is not None and hasattr(self.adapter, "before_reset"):
            with _refusals():
                self.adapter.before_reset(self.env.unwrapped, self.changes)
        a, o = self.env.action_space, self.env.observation_space
        if not hasattr(a, "low") or len(a.shape) != 1 or len(o.shape) != 1:
            raise ChangeError(
                f"{gym_id}: transfer-bench needs flat Box spaces, got {o} and {a}"
            )
        import numpy as np

        # Looked up once: step is the hot path.
        self._frombuffer, self._asarray, self._f64 = np.frombuffer, np.asarray, np.float64
        self._dtype, self._step, self._tail = a.dtype, self.env.step, struct.Struct("<dBB")
        unwrapped = self.env.unwrapped
        dt = getattr(unwrapped, "dt", None)
        return {
            "obs_dim": int(o.shape[0]),
            "low": [float(x) for x in a.low],
            "high": [float(x) for x in a.high],
            "max_episode_steps": self.env.spec.max_episode_steps if self.env.spec else None,
            "dt": float(dt) if isinstance(dt, (int, float)) else None,
            "parameters": params,
        }

    def reset(self, seed):
        import numpy as np

        obs, _ = self.env.reset(seed=seed)
        if not self.loaded:
            self.loaded = True
            if self.adapter is not None and self.changes and hasattr(self.adapter, "after_load"):
                with _refusals():
                    self.adapter.after_load(self.env.unwrapped, self.changes)
        return np.asarray(obs, dtype=np.float64).tobytes()

    def step(self, action_bytes):
        a = self._frombuffer(action_bytes, dtype=self._f64).astype(self._dtype)
        obs, reward, terminated, truncated, _ = self._step(a)
        return self._asarray(obs, dtype=self._f64).tobytes() + self._tail.pack(
            float(reward), bool(terminated), bool(truncated)
        )

    def values(self):
        if not self.loaded:
            self.reset(0)
        if self.adapter is None or not hasattr(self.adapter, "values"):
            return {}
        return {k: float(v) for k, v in self.adapter.values(self.env.unwrapped).items()}

    def rng_state(self):
        rng = getattr(self.env.unwrapped, "np_random", None)
        return {"bit_generator": rng.bit_generator.state if rng is not None else None}

    def put_rng_state(self, state):
        bg = state.get("bit_generator")
        if bg is not None:
            self.env.unwrapped.np_random.bit_generator.state = bg


def main():
    w = Worker()
    while True:
        try:
            tag, body = _read_frame()
        except EOFError:
            return
        try:
            if tag == b"S":
                _reply(b"O", w.step(body))
            elif tag == b"R":
                has, seed = struct.unpack("<BQ", body)
                _reply(b"O", w.reset(int(seed) if has else None))
            elif tag == b"M":
                _reply(b"O", json.dumps(w.make(json.loads(body))).encode())
            elif tag == b"V":
                _reply(b"O", json.dumps(w.values()).encode())
            elif tag == b"G":
                _reply(b"O", json.dumps(w.rng_state()).encode())
            elif tag == b"P":
                w.put_rng_state(json.loads(body))
                _reply(b"O")
            elif tag == b"N":
                _reply(b"O")
            elif tag == b"Q":
                _reply(b"O")
                return
            else:
                _reply(b"E", f"unknown request {tag!r}".encode())
        except ChangeError as e:
            _reply(b"C", str(e).encode())
        except Exception as e:
            _reply(b"E", _describe(e).encode())


def _describe(e):
    """One line for an expected failure (no such env, module or file), else the traceback's
    last frames too."""
    message = f"{type(e).__name__}: {e}"
    expected = (ImportError, FileNotFoundError)
    if isinstance(e, expected) or type(e).__module__.startswith("gymnasium.error"):
        return message
    frames = traceback.format_tb(e.__traceback__)[-3:]
    return message + "\n" + "".join(frames).rstrip()

