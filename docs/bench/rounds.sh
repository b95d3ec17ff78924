#!/usr/bin/env bash
# A `sango bench` command at another commit and at this checkout, in interleaved rounds, for a
# before/after pair of one target with its spread.
#
# Usage (repository root, after make setup):
#   bash docs/bench/rounds.sh REV ROUNDS sango-bench-arguments... > OUT.json
# e.g. bash docs/bench/rounds.sh 22b3391 3 sim --scenario cog-complex --ceiling \
#        > docs/bench/sim-cog-complex-rounds.json
#      bash docs/bench/rounds.sh e060194 5 train --scenario cog-complex --rounds 1 \
#        > docs/bench/train-cog-complex-rounds.json
# The two sides alternate which runs first from round to round. Prints, per side, the median
# of every ratio the benchmark's JSON reports ("ratio", and "ratio_with_resets" where there
# is one) and each round's numeric figures; the checkout side names its commit (with
# "+dirty" when the work tree has changes).
set -euo pipefail
REV="${1:?revision}"
ROUNDS="${2:?rounds}"
shift 2
[ "$#" -gt 0 ] || { echo "rounds.sh: give the sango bench arguments (e.g. sim --scenario cog-complex)" >&2; exit 2; }
PY="$(pwd)/.venv/bin/python"
HEAD_REV="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . || echo +dirty)"  # the checkout as the runs start
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
. "$(dirname "$0")/at_rev.sh"
export_rev "$WORK" "$REV"
before() { sango_at "$WORK" "$@"; }
before bench sim --scenario cog-complex --steps 200 > /dev/null  # compile that commit's kernels
before bench sim --scenario env-1 --steps 200 > /dev/null
after() { .venv/bin/sango bench "$@"; }
for r in $(seq "$ROUNDS"); do
  if [ $((r % 2)) -eq 1 ]; then
    before bench "$@" --json "$WORK/before-$r.json" > /dev/null
    after "$@" --json "$WORK/after-$r.json" > /dev/null
  else
    after "$@" --json "$WORK/after-$r.json" > /dev/null
    before bench "$@" --json "$WORK/before-$r.json" > /dev/null
  fi
done
"$PY" - "$WORK" "$(git rev-parse --short "$REV")" "$ROUNDS" "$*" "$HEAD_REV" <<'PYEOF'
import json, statistics, sys
work, rev, rounds, args, head = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5]
out = {"command": f"sango bench {args}"}
for side in ("before", "after"):
    runs = [json.load(open(f"{work}/{side}-{r}.json")) for r in range(1, rounds + 1)]
    keys = [k for k in ("ratio", "ratio_with_resets") if k in runs[0]]
    out[side] = {"revision": rev if side == "before" else head}
    out[side].update({f"{k}_median": statistics.median(r[k] for r in runs) for k in keys})
    out[side]["rounds"] = [
        {k: v for k, v in r.items() if not isinstance(v, (list, dict, str))} for r in runs
    ]
print(json.dumps(out, indent=2))
PYEOF
