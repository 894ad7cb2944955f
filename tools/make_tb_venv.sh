#!/usr/bin/env bash
# Create (or refresh) tools/.venv-tb with the pinned TensorBoard of tools/requirements-tb.txt,
# used by tools/tensorboard_check.py to read back the events files written by crates/tfevents.
#
# Usage: tools/make_tb_venv.sh            (from anywhere)
# Env:   PYTHON=python3.11 tools/make_tb_venv.sh   to choose the interpreter (3.10 or newer).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
exec bash "$here/make_venv.sh" "$here/requirements-tb.txt" "$here/.venv-tb"
