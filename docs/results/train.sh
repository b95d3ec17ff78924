#!/usr/bin/env bash
# Trains the shipped models (one command per model; each ~20-40 min on 2 cores).
set -euo pipefail
STEPS="${STEPS:-180000}"
.venv/bin/sango train --scenario env-1,env-2,env-3 --steps "$STEPS" --seed 0 --out runs/mosang-eval-grouping
.venv/bin/sango train --scenario env-1,env-2,env-3 --no-grouping --steps "$STEPS" --seed 0 --out runs/mosang-eval-nogrouping
.venv/bin/sango train --scenario cog-complex --steps "${COG_STEPS:-60000}" --seed 0 --out runs/cog-complex-grouping
.venv/bin/sango train --scenario cog-complex --no-grouping --steps "${COG_STEPS:-60000}" --seed 0 --out runs/cog-complex-nogrouping
for m in mosang-eval-grouping mosang-eval-nogrouping cog-complex-grouping cog-complex-nogrouping; do
  cp "runs/$m/model.zip" "sango_policy/sango_policy/models/$m.zip"
done
