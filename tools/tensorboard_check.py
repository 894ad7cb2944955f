#!/usr/bin/env python3
"""Read TensorBoard event files with TensorBoard's own reader.

    tools/.venv-tb/bin/python tools/tensorboard_check.py read PATH
        Prints every scalar under PATH (an events file, or a directory searched recursively)
        as JSON: {run: {tag: [[step, value, wall_time], ...]}}. Runs are found the way
        TensorBoard finds them (each directory with an events file directly in it is a run,
        named by its path relative to PATH, "." for PATH itself or when PATH is a file).
        NaN and +-inf are printed as the strings "nan", "inf", "-inf".

    tools/.venv-tb/bin/python tools/tensorboard_check.py golden
        Reads crates/tfevents/tests/data/scalars.tfevents (written by
        `UPDATE_GOLDEN=1 cargo test -p tb-tfevents --test bytes`), writes what TensorBoard
        read to crates/tfevents/tests/data/scalars.expected.json, and exits 1 if that
        differs in any way from the points in crates/tfevents/tests/data/scalars.input.json.

tools/make_tb_venv.sh creates tools/.venv-tb with the pinned TensorBoard.
"""

import argparse
import json
import math
import os
import struct
import sys
from pathlib import Path

TENSORBOARD_VERSION = "2.22.0"  # keep in step with tools/make_tb_venv.sh
REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "crates" / "tfevents" / "tests" / "data"

try:
    import tensorboard
    from tensorboard.backend.event_processing import event_accumulator
    from tensorboard.backend.event_processing import event_file_loader
    from tensorboard.backend.event_processing import io_wrapper
    from tensorboard.backend.event_processing import plugin_event_accumulator
    from tensorboard.compat.proto import event_pb2
    from tensorboard.util import tensor_util
except ImportError as e:
    sys.exit(f"tensorboard_check.py: cannot import tensorboard ({e}); run tools/make_tb_venv.sh "
             "and use tools/.venv-tb/bin/python")


# --- numbers -------------------------------------------------------------------------------

def to_json_number(x):
    """JSON has no NaN/inf: those become strings."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def from_json_number(v):
    if isinstance(v, str):
        if v in ("nan", "inf", "-inf"):
            return float(v)
        raise ValueError(f"not a number: {v!r}")
    return float(v)


def f32(x):
    """Round to the nearest f32, as Rust's `x as f32` does (1e39 would become inf there but
    raises here; the inputs stay within f32 range)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def f32_bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def same_f32(a, b):
    """NaN matches any NaN; otherwise bit equality, so -0.0 != 0.0."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return f32_bits(a) == f32_bits(b)


# --- reading -------------------------------------------------------------------------------

def accumulate(path):
    """TensorBoard's legacy scalar reader over one run (a directory or a single file), with
    no sampling (size 0 keeps every point) and TensorBoard's default orphan purging."""
    acc = event_accumulator.EventAccumulator(str(path), size_guidance={event_accumulator.SCALARS: 0})
    acc.Reload()
    return acc


def scalars_of(acc):
    return {
        tag: [[e.step, to_json_number(e.value), to_json_number(e.wall_time)] for e in acc.Scalars(tag)]
        for tag in sorted(acc.Tags()["scalars"])
    }


def runs_under(path):
    """{run name: path to load}, found the way TensorBoard's multiplexer finds runs."""
    path = Path(path)
    if path.is_file():
        return {".": path}
    if not path.is_dir():
        sys.exit(f"tensorboard_check.py: {path}: no such file or directory")
    dirs = io_wrapper.GetLogdirSubdirectories(str(path))
    return {os.path.relpath(d, path): Path(d) for d in sorted(dirs)}


def dumps(obj, indent=0):
    """JSON with one [step, value, wall_time] point per line; strict (no NaN literals)."""
    pad = "  " * (indent + 1)
    if isinstance(obj, dict) and obj:
        items = [f"{pad}{json.dumps(k)}: {dumps(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * indent + "}"
    if isinstance(obj, list) and obj and isinstance(obj[0], list):
        items = [pad + json.dumps(p, allow_nan=False) for p in obj]
        return "[\n" + ",\n".join(items) + "\n" + "  " * indent + "]"
    return json.dumps(obj, allow_nan=False)


def cmd_read(args):
    runs = {name: scalars_of(accumulate(p)) for name, p in runs_under(args.path).items()}
    print(dumps(runs))


# --- golden --------------------------------------------------------------------------------

def cmd_golden(args):
    if tensorboard.__version__ != TENSORBOARD_VERSION and not args.any_version:
        sys.exit(f"tensorboard_check.py: tensorboard {tensorboard.__version__}, want "
                 f"{TENSORBOARD_VERSION} (tools/make_tb_venv.sh), or pass --any-version")
    events_path = DATA / "scalars.tfevents"
    spec = json.loads((DATA / "scalars.input.json").read_text())
    file_wall_time = from_json_number(spec["file_wall_time"])
    points = [
        (p["tag"], int(p["step"]), f32(from_json_number(p["value"])), from_json_number(p["wall_time"]))
        for p in spec["points"]
    ]
    errors = []

    # 1. Raw records. TensorBoard's loader stops silently at a bad CRC or a truncated record,
    #    so check it consumed the whole file; and the bytes must be what protobuf itself
    #    would serialize for the parsed event (canonical proto3).
    size = events_path.stat().st_size
    records = list(event_file_loader.RawEventFileLoader(str(events_path)).Load())
    consumed = sum(16 + len(r) for r in records)
    if consumed != size:
        errors.append(f"TensorBoard read {len(records)} records ({consumed} of {size} bytes); "
                      "the rest was dropped (bad CRC or framing)")
    events = [event_pb2.Event.FromString(r) for r in records]
    for i, (raw, ev) in enumerate(zip(records, events)):
        if ev.SerializeToString(deterministic=True) != raw:
            errors.append(f"record {i}: not protobuf's canonical encoding of {ev}")
    if len(events) != 1 + len(points):
        errors.append(f"{len(events)} events, want 1 file_version event + {len(points)} scalars")
    file_version = events[0].file_version if events else None
    if not events or events[0].WhichOneof("what") != "file_version" or file_version != "brain.Event:2":
        errors.append(f"first event is not file_version brain.Event:2: {events[:1]}")
    elif events[0].wall_time != file_wall_time or events[0].step != 0:
        errors.append(f"file_version event: wall_time {events[0].wall_time} step {events[0].step}, "
                      f"want {file_wall_time} and 0")

    # 2. The legacy EventAccumulator: simple_value events as scalars.
    acc = accumulate(events_path)
    got = scalars_of(acc)
    want = {}
    for tag, step, value, wall_time in points:
        want.setdefault(tag, []).append((step, value, wall_time))
    if sorted(got) != sorted(want):
        errors.append(f"tags: TensorBoard read {sorted(got)}, want {sorted(want)}")
    if acc.FirstEventTimestamp() != file_wall_time:
        errors.append(f"FirstEventTimestamp {acc.FirstEventTimestamp()}, want {file_wall_time}")

    # 3. The plugin EventAccumulator (TensorBoard's Python data path, --load_fast=false):
    #    data_compat turns simple_value into a scalar tensor of the "scalars" plugin.
    pacc = plugin_event_accumulator.EventAccumulator(
        str(events_path), size_guidance={plugin_event_accumulator.TENSORS: 0})
    pacc.Reload()
    plugin_tags = sorted(pacc.PluginTagToContent("scalars")) if "scalars" in pacc.ActivePlugins() else []
    if plugin_tags != sorted(want):
        errors.append(f"scalars plugin tags: {plugin_tags}, want {sorted(want)}")

    for tag, want_points in want.items():
        readers = {"EventAccumulator": [(s, from_json_number(v), from_json_number(w))
                                        for s, v, w in got.get(tag, [])]}
        if tag in plugin_tags:
            readers["plugin EventAccumulator"] = [
                (e.step, float(tensor_util.make_ndarray(e.tensor_proto).item()), e.wall_time)
                for e in pacc.Tensors(tag)]
        for reader, read in readers.items():
            if len(read) != len(want_points):
                errors.append(f"{reader} {tag}: {len(read)} points, want {len(want_points)}")
            for (s, v, w), (ws, wv, ww) in zip(read, want_points):
                if s != ws or not same_f32(v, wv) or w != ww:
                    errors.append(f"{reader} {tag}: read (step {s}, {v!r}, {w!r}), "
                                  f"wrote (step {ws}, {wv!r}, {ww!r})")

    out = {
        "comment": "Written by tools/tensorboard_check.py golden: what TensorBoard read from "
                   "scalars.tfevents. scalars: {tag: [[step, value, wall_time], ...]}.",
        "tensorboard_version": tensorboard.__version__,
        "file_version": file_version,
        "first_event_timestamp": to_json_number(acc.FirstEventTimestamp()),
        "scalars": got,
    }
    expected_path = DATA / "scalars.expected.json"
    expected_path.write_text(dumps(out) + "\n")
    print(f"tensorboard_check.py: wrote {expected_path.relative_to(REPO)} "
          f"({len(events)} events, tensorboard {tensorboard.__version__})")
    if errors:
        print("tensorboard_check.py: TensorBoard did not read back what the input lists:", file=sys.stderr)
        for e in errors:
            print("  " + e, file=sys.stderr)
        sys.exit(1)
    print("tensorboard_check.py: ok: TensorBoard read exactly the input points")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    read = sub.add_parser("read", help="print the scalars under PATH as JSON")
    read.add_argument("path", help="an events file, or a directory searched recursively")
    read.set_defaults(func=cmd_read)
    golden = sub.add_parser("golden", help="regenerate and check crates/tfevents/tests/data/scalars.expected.json")
    golden.add_argument("--any-version", action="store_true",
                        help=f"accept a tensorboard other than {TENSORBOARD_VERSION}")
    golden.set_defaults(func=cmd_golden)
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
