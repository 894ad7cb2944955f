"""Records a linear policy (never trained, deterministic) as external algorithm `my_linear`
for every node of SPEC at SCALE into DIR; `--slow` sleeps between evaluations so a test can
kill it mid-phase. Used by test_recorder.py."""

from __future__ import annotations

import sys
import time

import numpy as np

import transfer_bench as tb


def main(spec: str, scale: float, out: str, slow: bool) -> None:
    plan = tb.load_plan(spec, scale=scale, external=["my_linear"])
    rec = tb.Recorder(out, plan, "my_linear")
    for node in rec.todo():
        env = tb.make(node.env_id, changes=node.changes)
        w = np.random.default_rng(node.seed).normal(0, 0.3, (env.action_space.shape[0], env.observation_space.shape[0]))

        def policy(obs):
            return np.tanh(w @ obs)

        with rec.node(node) as n:
            for step in plan.eval_steps(node):
                n.evaluate(policy, step)
                if slow:
                    time.sleep(0.05)


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), sys.argv[3], "--slow" in sys.argv)
