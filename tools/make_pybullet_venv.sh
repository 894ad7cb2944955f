#!/usr/bin/env bash
# Create (or refresh) the venv that `gym:` envs run in by default (crates/envs/src/gym):
# ${XDG_CACHE_HOME:-~/.cache}/transfer-bench/pybullet-venv with tools/requirements-pybullet.txt.
# It lives outside the clone, so every checkout (and CI's cache) shares it.
#
# pybullet 3.2.7 has Linux wheels up to CPython 3.11 only; on a newer Python this says so and
# stops without failing (the gym: tests then skip, except under CI=true). It never builds
# pybullet from source (PIP_ONLY_BINARY).
#
# Usage: tools/make_pybullet_venv.sh          Env: PYTHON=python3.11 to choose the interpreter.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="${XDG_CACHE_HOME:-$HOME/.cache}/transfer-bench/pybullet-venv"
python="${PYTHON:-python3}"
if ! command -v "$python" >/dev/null 2>&1; then
    echo "make_pybullet_venv.sh: '$python' not found; set PYTHON= to a CPython 3.8-3.11" >&2
    exit 1
fi
if ! "$python" -c 'import sys; sys.exit(0 if (3, 8) <= sys.version_info[:2] <= (3, 11) else 1)'; then
    echo "make_pybullet_venv.sh: skipped: pybullet 3.2.7 has no wheel for $("$python" --version 2>&1)" \
        "(Linux wheels stop at 3.11, bullet3 issue #4789); set PYTHON=python3.11 to use one"
    exit 0
fi
mkdir -p "$(dirname "$venv")"
PIP_ONLY_BINARY=pybullet PYTHON="$python" exec bash "$here/make_venv.sh" "$here/requirements-pybullet.txt" "$venv"
