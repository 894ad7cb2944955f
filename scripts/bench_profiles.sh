#!/usr/bin/env bash
# Compares release-profile variants on the training-step bench, back to back in one script
# (docs/benchmarks.md, "Release profile"). Each variant builds into its own target folder.
set -euo pipefail
cd "$(dirname "$0")/.."
bench() { cargo bench -q -p tb-agents --bench train_step -- --quick 2>&1 | grep -E "400-300"; }
echo "== lto=fat cgu=1 (chosen)"; bench
echo "== cargo defaults (lto off, cgu 16)"
CARGO_TARGET_DIR=target/profile-default CARGO_PROFILE_BENCH_LTO=false CARGO_PROFILE_BENCH_CODEGEN_UNITS=16 bench
echo "== lto=fat cgu=1 + target-cpu=native"
CARGO_TARGET_DIR=target/profile-native RUSTFLAGS="-C target-cpu=native" bench
echo "== lto=fat cgu=1 (chosen), again"; bench
