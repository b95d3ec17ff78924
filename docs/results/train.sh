#!/usr/bin/env bash
# Trains the paper-reward models (docs/results/paper/, the models shipped before the social
# objective) and the ablation models of docs/RESULTS.md, one command per model. The shipped
# models are trained by docs/results/social/train.sh. Every run here uses the paper's reward
# (train.reward_preset: paper) and the observation those models had (world-frame velocities:
# observation.relative_velocity: false). On this 2-core machine each MOSANG command takes
# ~20 min alone (four ran side by side in ~25 min); run from the repository root after
# make setup.
set -euo pipefail
STEPS="${STEPS:-300000}"
MIX=env-1,env-2,env-3
mkdir -p runs docs/results/paper
PAPER='reward_preset: paper\n'
OLD_OBS='observation:\n  relative_velocity: false\n'
printf "$PAPER$OLD_OBS" > runs/paper.yaml
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config runs/paper.yaml --out runs/eval300-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config runs/paper.yaml --out runs/eval300-nogrouping
cp runs/eval300-grouping/model.zip docs/results/paper/mosang-grouping.zip
cp runs/eval300-nogrouping/model.zip docs/results/paper/mosang-nogrouping.zip
# COG models (60,000 steps).
.venv/bin/sango train --scenario cog-complex --steps "${COG_STEPS:-60000}" --seed 0 --config runs/paper.yaml --out runs/cog-complex-grouping
.venv/bin/sango train --scenario cog-complex --no-grouping --steps "${COG_STEPS:-60000}" --seed 0 --config runs/paper.yaml --out runs/cog-complex-nogrouping
cp runs/cog-complex-grouping/model.zip docs/results/paper/cog-complex-grouping.zip
cp runs/cog-complex-nogrouping/model.zip docs/results/paper/cog-complex-nogrouping.zip
# Ablation: gamma 0.99 and a steeper group term (group_exp 5, the paper has 3) vs gamma 0.99
# without grouping.
printf "gamma: 0.99\nreward:\n  group_exp: 5.0\n$PAPER$OLD_OBS" > runs/g99-gexp5.yaml
printf "gamma: 0.99\n$PAPER$OLD_OBS" > runs/g99.yaml
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config runs/g99-gexp5.yaml --out runs/g99gexp5-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config runs/g99.yaml --out runs/g99-300-nogrouping
mkdir -p docs/results/ablation
cp runs/g99gexp5-grouping/model.zip docs/results/ablation/g99-gexp5-grouping.zip
cp runs/g99-300-nogrouping/model.zip docs/results/ablation/g99-nogrouping.zip
# People who see and avoid the robot, in training too (docs/RESULTS.md, "People who see the robot").
printf "sim:\n  people:\n    react_to_robot: true\n$PAPER$OLD_OBS" > runs/react.yaml
.venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config runs/react.yaml --out runs/react-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config runs/react.yaml --out runs/react-nogrouping
cp runs/react-grouping/model.zip docs/results/react/react-trained-grouping.zip
cp runs/react-nogrouping/model.zip docs/results/react/react-trained-nogrouping.zip
# Warm starts from planners (docs/RESULTS.md, "PPO from planner demonstrations"): the
# clairvoyant and the predictive demonstrator (sango_policy/analysis/clairvoyant.py,
# sango_policy/agents/predictive.py), each with the paper's reward and with a stronger one
# (gamma 0.99, person_scale -100, group_exp 5).
STRONG="gamma: 0.99\nenv_processes: 1\nreward:\n  person_scale: -100.0\n  group_exp: 5.0\n$PAPER$OLD_OBS"
printf "bc_demonstrator: clairvoyant\nenv_processes: 1\n$PAPER$OLD_OBS" > runs/clairvoyant.yaml
printf "bc_demonstrator: clairvoyant\n$STRONG" > runs/cv-strong.yaml
printf "bc_demonstrator: predictive\nenv_processes: 1\n$PAPER$OLD_OBS" > runs/pred.yaml
printf "bc_demonstrator: predictive\n$STRONG" > runs/pred-strong.yaml
for v in cv:clairvoyant cvs:cv-strong pred:pred pred-strong:pred-strong; do
  name="${v%%:*}"; cfg="${v##*:}"
  .venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config "runs/$cfg.yaml" --out "runs/$name-grouping"
  .venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config "runs/$cfg.yaml" --out "runs/$name-nogrouping"
done
# DAgger: 20,000 predictive-planner demonstrations, then two rounds in which the student
# drives and the planner labels 20,000 more states; then 150,000 PPO steps.
printf "bc_demonstrator: predictive\nbc_demo_steps: 20000\nbc_dagger_iters: 2\nenv_processes: 1\n$PAPER$OLD_OBS" > runs/dagger.yaml
.venv/bin/sango train --scenario "$MIX" --steps 150000 --seed 0 --config runs/dagger.yaml --out runs/dagger-grouping
.venv/bin/sango train --scenario "$MIX" --no-grouping --steps 150000 --seed 0 --config runs/dagger.yaml --out runs/dagger-nogrouping
mkdir -p docs/results/planner
for name in cv cvs pred pred-strong dagger; do
  for g in grouping nogrouping; do
    cp "runs/$name-$g/model.zip" "docs/results/planner/$name-$g.zip"
    case "$name" in cv|pred|dagger) cp "runs/$name-$g/bc_model.zip" "docs/results/planner/$name-$g-bc.zip" ;; esac
  done
done
# Per-move risk features (observation.move_features), with the paper's gamma and with 0.999
# (docs/RESULTS.md, "Per-move risk features and the discount").
printf "env_processes: 1\n${PAPER}observation:\n  move_features: true\n  relative_velocity: false\n" > runs/moves.yaml
printf "env_processes: 1\ngamma: 0.999\n${PAPER}observation:\n  move_features: true\n  relative_velocity: false\n" > runs/moves-g999.yaml
mkdir -p docs/results/moves
for name in moves moves-g999; do
  .venv/bin/sango train --scenario "$MIX" --steps "$STEPS" --seed 0 --config "runs/$name.yaml" --out "runs/$name-grouping"
  .venv/bin/sango train --scenario "$MIX" --no-grouping --steps "$STEPS" --seed 0 --config "runs/$name.yaml" --out "runs/$name-nogrouping"
  for g in grouping nogrouping; do cp "runs/$name-$g/model.zip" "docs/results/moves/$name-$g.zip"; done
done
# The same gamma-0.999 move-feature setup with 1,000,000 PPO steps instead of 300,000
# (docs/RESULTS.md, "A larger budget"); run side by side, each spent 74 min in PPO here.
for g in grouping nogrouping; do
  flag=(); [ "$g" = nogrouping ] && flag=(--no-grouping)
  .venv/bin/sango train --scenario "$MIX" "${flag[@]}" --steps 1000000 --seed 0 --config runs/moves-g999.yaml --out "runs/moves-g999-1m-$g"
  cp "runs/moves-g999-1m-$g/model.zip" "docs/results/moves/moves-g999-1m-$g.zip"
done
