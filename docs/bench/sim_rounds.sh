#!/usr/bin/env bash
# `sango bench sim --scenario cog-complex --ceiling` at another commit and at this checkout,
# in interleaved rounds, for a before/after pair of the simulator target with its spread.
#
# Usage (repository root, after make setup): bash docs/bench/sim_rounds.sh REV [ROUNDS] > OUT.json
# e.g. bash docs/bench/sim_rounds.sh 22b3391 3 > docs/bench/sim-cog-complex-rounds.json
set -euo pipefail
REV="${1:?revision}"
ROUNDS="${2:-3}"
PY="$(pwd)/.venv/bin/python"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
git archive "$REV" | tar -x -C "$WORK/"
before() {
  (cd "$WORK" && PYTHONPATH="$WORK/sango_sim:$WORK/sango_grouping:$WORK/sango_policy:$WORK/sango_msgs_py:$WORK/ros_ws/src/sango_tools" \
    NUMBA_CACHE_DIR="$WORK/numba_cache" "$PY" -c \
    "import sys; from sango_tools.cli.main import main; sys.exit(main())" "$@")
}
before bench sim --scenario cog-complex --steps 200 > /dev/null  # compile that commit's kernels
for r in $(seq "$ROUNDS"); do
  before bench sim --scenario cog-complex --ceiling --json "$WORK/before-$r.json" > /dev/null
  .venv/bin/sango bench sim --scenario cog-complex --ceiling --json "$WORK/after-$r.json" > /dev/null
done
"$PY" - "$WORK" "$REV" "$ROUNDS" <<'PYEOF'
import json, statistics, sys
work, rev, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
out = {}
for side in ("before", "after"):
    runs = [json.load(open(f"{work}/{side}-{r}.json")) for r in range(1, rounds + 1)]
    out[side] = {
        "revision": rev if side == "before" else "checkout",
        "ratio_with_resets_median": statistics.median(r["ratio_with_resets"] for r in runs),
        "ratio_median": statistics.median(r["ratio"] for r in runs),
        "rounds": [{k: r[k] for k in ("steps_per_s", "steps_per_s_with_resets", "ceiling_fps",
                                       "ratio", "ratio_with_resets")} for r in runs],
    }
print(json.dumps(out, indent=2))
PYEOF
