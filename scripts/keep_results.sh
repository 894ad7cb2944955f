#!/usr/bin/env bash
# Copies what a reader needs from a results folder into a folder to commit (reproduction/):
# the spec and plan, every run's evals.csv, train.csv and manifest.json, every node's
# status.json, evals.json, train.csv and detection.json (what `transfer-bench report` reads),
# metrics.csv, report.md, report.html and the plots. No checkpoints, TensorBoard events, locks or logs.
#
# Usage: scripts/keep_results.sh results/fig4a reproduction/fig4a
# Then `transfer-bench report reproduction/fig4a` redraws the same report.md.
set -euo pipefail
src=${1:?usage: keep_results.sh RESULTS_DIR OUT_DIR}
out=${2:?usage: keep_results.sh RESULTS_DIR OUT_DIR}
[ -f "$src/plan.json" ] || { echo "keep_results.sh: $src has no plan.json" >&2; exit 1; }
out=$(realpath -m "$out")
rm -rf "$out"
mkdir -p "$out"
cd "$src"
find . \( -path ./shards -o -path ./slurm -o -name checkpoint -o -name checkpoints -o -name tensorboard \) -prune -o \
    -type f \( -path './spec.toml' -o -path './plan.json' -o -path './metrics.csv' -o -path './report.md' \
    -o -path './report.html' -o -path './plots/*' -o -path './runs/*/evals.csv' -o -path './runs/*/train.csv' \
    -o -path './runs/*/manifest.json' -o -path './nodes/*/status.json' -o -path './nodes/*/evals.json' \
    -o -path './nodes/*/train.csv' -o -path './nodes/*/detection.json' \) -print0 |
    while IFS= read -r -d '' f; do
        mkdir -p "$out/$(dirname "$f")"
        cp "$f" "$out/$f"
    done
echo "keep_results.sh: $(find "$out" -type f | wc -l) files, $(du -sh "$out" | cut -f1) in $out"
