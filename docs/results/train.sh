#!/usr/bin/env bash
# Trains the shipped models (one command per model) and the ablation models of docs/RESULTS.md.
# On this 2-core machine each MOSANG command takes ~20 min alone (four ran side by side in
# ~25 min); run from the repository root after make setup.
set -euo pipefail
STEPS="${STEPS:-300000}"
MIX=env-1,env-2,env-3
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --out runs/eval300-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --out runs/eval300-nogrouping
cp runs/eval300-grouping/model.zip sango_policy/sango_policy/models/mosang-eval-grouping.zip
cp runs/eval300-nogrouping/model.zip sango_policy/sango_policy/models/mosang-eval-nogrouping.zip
# COG models (shipped: 60,000 steps).
.venv/bin/sango train --scenario cog-complex --steps "${COG_STEPS:-60000}" --seed 0 --out runs/cog-complex-grouping
.venv/bin/sango train --scenario cog-complex --no-grouping --steps "${COG_STEPS:-60000}" --seed 0 --out runs/cog-complex-nogrouping
cp runs/cog-complex-grouping/model.zip sango_policy/sango_policy/models/cog-complex-grouping.zip
cp runs/cog-complex-nogrouping/model.zip sango_policy/sango_policy/models/cog-complex-nogrouping.zip
# Ablation: gamma 0.99 and a steeper group term (group_exp 5, the paper has 3) vs gamma 0.99
# without grouping.
printf 'gamma: 0.99\nreward:\n  group_exp: 5.0\n' > runs/g99-gexp5.yaml
printf 'gamma: 0.99\n' > runs/g99.yaml
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config runs/g99-gexp5.yaml --out runs/g99gexp5-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config runs/g99.yaml --out runs/g99-300-nogrouping
mkdir -p docs/results/ablation
cp runs/g99gexp5-grouping/model.zip docs/results/ablation/g99-gexp5-grouping.zip
cp runs/g99-300-nogrouping/model.zip docs/results/ablation/g99-nogrouping.zip
# People who see and avoid the robot, in training too (docs/RESULTS.md, "People who see the robot").
printf 'sim:\n  people:\n    react_to_robot: true\n' > runs/react.yaml
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config runs/react.yaml --out runs/react-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config runs/react.yaml --out runs/react-nogrouping
cp runs/react-grouping/model.zip docs/results/react/react-trained-grouping.zip
cp runs/react-nogrouping/model.zip docs/results/react/react-trained-nogrouping.zip
