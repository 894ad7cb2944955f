#!/usr/bin/env bash
# Fetches MuJoCo's shared library and Gymnasium's model files from their PyPI wheels,
# pinned by version and sha256, into vendor/ (git-ignored). Idempotent: a second run
# verifies the files and does nothing else.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENDOR="$ROOT/vendor"
WHEELS="$VENDOR/wheels"

MUJOCO_VERSION=3.17.0
MUJOCO_WHEEL="mujoco-3.17.0-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl"
MUJOCO_WHEEL_SHA=d66928d86a2d1b601bbaa4dc11db50214d17d5301bb8afd84721313b67ff0874
MUJOCO_LIB_SHA=23496b023ee80fb61ab71167e94bc649f9941710fde96b18bb8204fb332523ad
GYM_VERSION=1.2.2
GYM_WHEEL="gymnasium-1.2.2-py3-none-any.whl"
GYM_WHEEL_SHA=f04ec362b1fdf73a8b327db5ef89384a3f2ba411e05d3521513414fbbb2199c8
MODELS="inverted_pendulum.xml inverted_double_pendulum.xml hopper.xml walker2d_v5.xml half_cheetah.xml ant.xml swimmer.xml reacher.xml"

die() { echo "setup: error: $*" >&2; exit 1; }
say() { echo "setup: $*"; }

if [ "$(uname -s)-$(uname -m)" != "Linux-x86_64" ]; then
  die "only Linux x86_64 is supported (MuJoCo comes from the manylinux wheel); this is $(uname -s)-$(uname -m)"
fi
command -v python3 >/dev/null || die "python3 is needed (to run pip and unpack the wheels); install it, e.g. apt-get install python3 python3-pip"
python3 -m pip --version >/dev/null 2>&1 || die "pip is needed: python3 -m pip is missing; install it, e.g. apt-get install python3-pip"

stamp="$VENDOR/.complete-mujoco-$MUJOCO_VERSION-gymnasium-$GYM_VERSION"
if [ -f "$stamp" ] && [ -f "$VENDOR/mujoco/lib/libmujoco.so.$MUJOCO_VERSION" ]; then
  say "MuJoCo $MUJOCO_VERSION and Gymnasium $GYM_VERSION models already in vendor/ (delete vendor/ to fetch again)"
  exit 0
fi

mkdir -p "$WHEELS"

fetch_wheel() { # name version wheel-file sha extra-pip-args...
  local name=$1 version=$2 file=$3 sha=$4; shift 4
  if [ ! -f "$WHEELS/$file" ]; then
    say "downloading $name==$version from PyPI"
    if ! python3 -m pip download --quiet --no-deps --only-binary=:all: "$@" \
        -d "$WHEELS" "$name==$version" >"$WHEELS/pip-$name.log" 2>&1; then
      cat "$WHEELS/pip-$name.log" >&2
      die "could not download $name==$version with pip (is PyPI reachable? proxy settings?). Missing: $WHEELS/$file"
    fi
  fi
  [ -f "$WHEELS/$file" ] || die "pip did not produce $WHEELS/$file (got: $(ls "$WHEELS" | tr '\n' ' '))"
  local got
  got=$(sha256sum "$WHEELS/$file" | cut -d' ' -f1)
  [ "$got" = "$sha" ] || { rm -f "$WHEELS/$file"; die "sha256 mismatch for $file: expected $sha, got $got (file removed; rerun to fetch again)"; }
}

# Pin the wheel's tag so the result does not depend on the local Python.
fetch_wheel mujoco "$MUJOCO_VERSION" "$MUJOCO_WHEEL" "$MUJOCO_WHEEL_SHA" \
  --python-version 3.11 --implementation cp --abi cp311 --platform manylinux_2_28_x86_64
fetch_wheel gymnasium "$GYM_VERSION" "$GYM_WHEEL" "$GYM_WHEEL_SHA"

python3 - "$WHEELS" "$VENDOR" "$MUJOCO_WHEEL" "$GYM_WHEEL" "$MUJOCO_VERSION" "$MUJOCO_LIB_SHA" $MODELS <<'PY'
import hashlib, os, sys, zipfile
wheels, vendor, mj_wheel, gym_wheel, mj_version, lib_sha, *models = sys.argv[1:]

def write(path, data, mode=0o644):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.chmod(tmp, mode)
    os.replace(tmp, path)

with zipfile.ZipFile(os.path.join(wheels, mj_wheel)) as z:
    lib = z.read(f"mujoco/libmujoco.so.{mj_version}")
    got = hashlib.sha256(lib).hexdigest()
    if got != lib_sha:
        sys.exit(f"setup: error: sha256 mismatch for libmujoco.so.{mj_version}: expected {lib_sha}, got {got}")
    libdir = os.path.join(vendor, "mujoco", "lib")
    write(os.path.join(libdir, f"libmujoco.so.{mj_version}"), lib, 0o755)
    link = os.path.join(libdir, "libmujoco.so")
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(f"libmujoco.so.{mj_version}", link)
    for name in ("LICENSE", "LICENSES_THIRD_PARTY.md"):
        write(os.path.join(vendor, "mujoco", name), z.read(f"mujoco-{mj_version}.dist-info/licenses/{name}"))

with zipfile.ZipFile(os.path.join(wheels, gym_wheel)) as z:
    version = gym_wheel.split("-")[1]
    for m in models:
        write(os.path.join(vendor, "gymnasium", "assets", m), z.read(f"gymnasium/envs/mujoco/assets/{m}"))
    write(os.path.join(vendor, "gymnasium", "LICENSE"), z.read(f"gymnasium-{version}.dist-info/licenses/LICENSE"))
PY

( cd "$VENDOR/gymnasium/assets" && sha256sum --quiet -c "$ROOT/scripts/gymnasium-models.sha256" ) \
  || die "model files differ from scripts/gymnasium-models.sha256"
touch "$stamp"
say "ready: vendor/mujoco/lib/libmujoco.so.$MUJOCO_VERSION (Apache-2.0, see vendor/mujoco/LICENSE)"
say "ready: vendor/gymnasium/assets/ ($MODELS) (MIT, see vendor/gymnasium/LICENSE)"
