#!/usr/bin/env bash
# Create (or reuse) the venv of the Stable-Baselines3 integration (python/tests_sb3/):
# ${XDG_CACHE_HOME:-~/.cache}/transfer-bench/sb3-venv-<first 12 hex of sha256 of
# tools/requirements-sb3.txt>, outside the clone and keyed by its requirements, so CI builds it
# once per machine (torch from PyPI is ~5 GB with its CUDA libraries; about 5 minutes).
# Prints the venv's path (its only line on stdout).
#
# Usage: tools/make_sb3_venv.sh          Env: PYTHON=python3.11 to choose the interpreter.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
req="$here/requirements-sb3.txt"
key=$(sha256sum "$req" | cut -c1-12)
venv="${XDG_CACHE_HOME:-$HOME/.cache}/transfer-bench/sb3-venv-$key"
mkdir -p "$(dirname "$venv")"
bash "$here/make_venv.sh" "$req" "$venv" >&2
echo "$venv"
