#!/usr/bin/env bash
# The wheel as a user gets it: installed with pip into a fresh venv in a folder outside the
# clone (its dependencies from PyPI), then the example and the SB3-style API run from there,
# with neither the repository nor Rust in reach.
#
# Usage: tools/check_wheel.sh [WHEEL_DIR]   (default target/wheels; `make test-python` runs it)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
wheels="$(cd "${1:-$here/target/wheels}" && pwd)"
wheel=$(ls "$wheels"/transfer_bench-*.whl | head -1)
case "$(basename "$wheel")" in
    *manylinux*) ;;
    *) echo "check_wheel.sh: $wheel has no manylinux tag" >&2; exit 1 ;;
esac
work=$(mktemp -d "${TMPDIR:-/tmp}/tb-wheel.XXXXXX")
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet "$wheel[pandas]"
cp "$here/examples/python/random_agent.py" "$work/"
cd "$work"
# No repository: nothing of it on the path, no binary, no model files but the packages'.
env -u TRANSFER_BENCH_ASSETS PATH=/usr/bin:/bin "$work/venv/bin/python" random_agent.py --out mine --scale 0.01
env -u TRANSFER_BENCH_ASSETS "$work/venv/bin/python" - <<'PY'
import numpy as np
import transfer_bench as tb

assert "paper/fig4a" in tb.presets(), tb.presets()
env = tb.make("InvertedPendulum-v5")
agent = tb.TD3(env, seed=0, hidden=[16, 16], start_steps=100).learn(total_timesteps=300)
agent.save("ckpt")
again = tb.TD3.load("ckpt", env=env)
obs, _ = env.reset(seed=1)
a, _ = agent.predict(obs, deterministic=True)
b, _ = again.predict(obs, deterministic=True)
assert np.array_equal(a, b), (a, b)
print("check_wheel.sh: the wheel works outside the clone:", tb.__file__)
PY
