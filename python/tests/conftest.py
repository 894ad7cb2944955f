"""Shared paths: the repository, the `transfer-bench` binary the Rust tests built, temp dirs."""

from __future__ import annotations

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("TRANSFER_BENCH_BIN", ROOT / "target" / "release" / "transfer-bench"))


@pytest.fixture(scope="session")
def bin_path() -> pathlib.Path:
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: build it first (cargo build --release -p transfer-bench)")
    return BIN
