#!/usr/bin/env bash
# The speed benchmarks of docs/PERFORMANCE.md's table at another commit, for a before/after pair
# measured in one session (the machine's speed drifts between sessions; ratios much less).
#
# Usage (repository root, after make setup): bash docs/bench/bench_at.sh REV OUTDIR
# e.g. bash docs/bench/bench_at.sh c4edc0c docs/bench/c4edc0c
#
# Exports REV (git archive) with its own numba cache and runs that commit's
#   sango bench sim --scenario cog-complex --ceiling
#   sango bench train --scenario cog-complex --rounds 3
#   sango bench train --scenario env-1,env-2,env-3 --policy <shipped model> --rounds 3
#   docs/bench/step_breakdown.py env-1,env-2,env-3 4000 --policy <shipped model>
# writing sim-cog-complex.json, train-cog-complex.json, train-mix-shipped.json and
# step-breakdown-mix-shipped.txt in OUTDIR.
set -euo pipefail
REV="${1:?revision}"
OUT="$(realpath -m "${2:?output directory}")"
PY="$(pwd)/.venv/bin/python"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
. "$(dirname "$0")/at_rev.sh"
export_rev "$WORK" "$REV"
mkdir -p "$OUT"
run() { sango_at "$WORK" "$@"; }  # that commit's sango CLI
run bench sim --scenario cog-complex --steps 200 > /dev/null  # compile every kernel first
run bench sim --scenario cog-complex --ceiling --json "$OUT/sim-cog-complex.json"
run bench train --scenario cog-complex --rounds 3 --json "$OUT/train-cog-complex.json"
run bench train --scenario env-1,env-2,env-3 \
  --policy sango_policy/sango_policy/models/mosang-eval-grouping.zip --rounds 3 \
  --json "$OUT/train-mix-shipped.json"
run_at "$WORK" "$PY" docs/bench/step_breakdown.py env-1,env-2,env-3 4000 \
  --policy sango_policy/sango_policy/models/mosang-eval-grouping.zip \
  > "$OUT/step-breakdown-mix-shipped.txt"
