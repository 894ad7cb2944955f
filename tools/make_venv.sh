#!/usr/bin/env bash
# Create (or refresh) a venv with the pinned packages of a requirements file; by default
# tools/.venv with the Gymnasium + MuJoCo stack of tools/requirements-gym.txt.
# Idempotent: re-running does nothing when every pinned version is installed.
#
# Usage: tools/make_venv.sh [REQUIREMENTS VENV]   (from anywhere; make_tb_venv.sh passes its own)
# Env:   PYTHON=python3.11 tools/make_venv.sh   to choose the interpreter.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
req="${1:-$here/requirements-gym.txt}"
venv="${2:-$here/.venv}"
python="${PYTHON:-python3}"

if ! command -v "$python" >/dev/null 2>&1; then
    echo "make_venv.sh: '$python' not found; install Python 3 (3.10 or newer) or set PYTHON=" >&2
    exit 1
fi

if [ ! -x "$venv/bin/python" ]; then
    echo "make_venv.sh: creating $venv with $("$python" --version 2>&1)"
    if ! "$python" -m venv "$venv"; then
        echo "make_venv.sh: '$python -m venv' failed (on Debian: apt-get install python3-venv)" >&2
        rm -rf "$venv"
        exit 1
    fi
fi

# Fast path: everything already installed at the pinned versions.
if "$venv/bin/python" - "$req" <<'EOF' 2>/dev/null
import sys
from importlib.metadata import version
want = {}
for line in open(sys.argv[1]):
    line = line.split("#", 1)[0].strip()
    if not line:
        continue
    name, ver = line.split("==")
    want[name.split("[")[0]] = ver
ok = all(version(n) == v for n, v in want.items())
sys.exit(0 if ok else 1)
EOF
then
    echo "make_venv.sh: $venv is up to date"
    exit 0
fi

echo "make_venv.sh: installing $req into $venv"
log="$(mktemp)"
if ! "$venv/bin/python" -m pip install --disable-pip-version-check -r "$req" >"$log" 2>&1; then
    echo "make_venv.sh: pip install FAILED. Last lines of pip's output:" >&2
    tail -n 25 "$log" >&2
    if grep -qiE "connection|timed out|temporary failure|name resolution|proxy|ssl|no matching distribution" "$log"; then
        echo "make_venv.sh: pip could not reach the package index (or it has no matching wheel" >&2
        echo "  for this Python/platform). The pinned packages are: $(grep -v '^#' "$req" | xargs)" >&2
    fi
    rm -f "$log"
    exit 1
fi
rm -f "$log"
"$venv/bin/python" - "$req" <<'EOF'
import sys
from importlib.metadata import version
names = [l.split("#", 1)[0].strip().split("==")[0].split("[")[0] for l in open(sys.argv[1])]
print("make_venv.sh: ok:", ", ".join(f"{n} {version(n)}" for n in names if n))
EOF
