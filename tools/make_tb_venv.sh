#!/usr/bin/env bash
# Create (or refresh) tools/.venv-tb with a pinned TensorBoard, used by
# tools/tensorboard_check.py to read back the events files written by crates/tfevents.
# Idempotent: re-running does nothing when the pinned version is already installed.
#
# Usage: tools/make_tb_venv.sh            (from anywhere)
# Env:   PYTHON=python3.11 tools/make_tb_venv.sh   to choose the interpreter (3.10 or newer).
set -euo pipefail

tensorboard_version="2.22.0"

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv-tb"
python="${PYTHON:-python3}"

if ! command -v "$python" >/dev/null 2>&1; then
    echo "make_tb_venv.sh: '$python' not found; install Python 3 (3.10 or newer) or set PYTHON=" >&2
    exit 1
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "make_tb_venv.sh: creating $venv with $("$python" --version 2>&1)"
    if ! "$python" -m venv "$venv"; then
        echo "make_tb_venv.sh: '$python -m venv' failed (on Debian: apt-get install python3-venv)" >&2
        rm -rf "$venv"
        exit 1
    fi
fi

if "$venv/bin/python" -c "
import sys
from importlib.metadata import version
sys.exit(0 if version('tensorboard') == '$tensorboard_version' else 1)" 2>/dev/null; then
    echo "make_tb_venv.sh: $venv is up to date (tensorboard $tensorboard_version)"
    exit 0
fi

echo "make_tb_venv.sh: installing tensorboard==$tensorboard_version into $venv"
log="$(mktemp)"
if ! "$venv/bin/python" -m pip install --disable-pip-version-check \
    "tensorboard==$tensorboard_version" >"$log" 2>&1; then
    echo "make_tb_venv.sh: pip install FAILED. Last lines of pip's output:" >&2
    tail -n 25 "$log" >&2
    if grep -qiE "connection|timed out|temporary failure|name resolution|proxy|ssl|no matching distribution" "$log"; then
        echo "make_tb_venv.sh: pip could not reach the package index (or it has no matching wheel" >&2
        echo "  for this Python/platform). Needed: tensorboard==$tensorboard_version" >&2
    fi
    rm -f "$log"
    exit 1
fi
rm -f "$log"
"$venv/bin/python" -c 'import tensorboard, google.protobuf; print("make_tb_venv.sh: ok: tensorboard", tensorboard.__version__, "protobuf", google.protobuf.__version__)'
