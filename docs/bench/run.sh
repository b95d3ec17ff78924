#!/usr/bin/env bash
# Re-runs every benchmark behind the README's tables and writes docs/bench/*.json.
# Usage: bash docs/bench/run.sh   (from the repository root, after make setup; nothing else
# should be running: the machine has two cores and time here is noisy)
set -euo pipefail
B=docs/bench
.venv/bin/python docs/bench/trace_hashes.py 1000 > "$B/trace-hashes.txt"
bash docs/bench/bench_at.sh 22b3391 "$B/22b3391"  # the end of the second session, for the third session's before/after
.venv/bin/sango bench sim --scenario cog-complex --scaling --ceiling --json "$B/sim-cog-complex.json"
bash docs/bench/rounds.sh 22b3391 3 sim --scenario cog-complex --ceiling > "$B/sim-cog-complex-rounds.json"
bash docs/bench/rounds.sh e060194 5 sim --scenario cog-complex --ceiling > "$B/sim-cog-complex-rounds-e060194.json"  # the fourth session against the third's end
.venv/bin/sango bench sim --scenario env-2 --ceiling --json "$B/sim-env-2.json"
.venv/bin/sango bench grouping --json "$B/grouping.json"
.venv/bin/sango bench train --scenario cog-complex --rounds 3 --json "$B/train-cog-complex.json"
.venv/bin/sango bench train --scenario env-1,env-2,env-3 --policy sango_policy/sango_policy/models/mosang-eval-grouping.zip --rounds 3 --json "$B/train-mix-shipped.json"
M=sango_policy/sango_policy/models/mosang-eval-grouping.zip
.venv/bin/python docs/bench/step_breakdown.py env-1,env-2,env-3 4000 --policy "$M" > "$B/step-breakdown-mix-shipped.txt"
.venv/bin/python docs/bench/step_breakdown.py cog-complex 5000 > "$B/step-breakdown-cog-complex.txt"
.venv/bin/python docs/bench/train_timeline.py 8192 3 > "$B/train-timeline.txt"
.venv/bin/python docs/bench/forward_parts.py > "$B/forward-parts.txt"
bash docs/bench/rounds.sh e060194 5 train --scenario env-1,env-2,env-3 --policy "$M" --rounds 1 > "$B/train-mix-shipped-rounds.json"  # against the third session's end
bash docs/bench/rounds.sh e060194 5 train --scenario cog-complex --rounds 1 > "$B/train-cog-complex-rounds.json"
bash docs/bench/rounds.sh 8865a2b 5 train --scenario env-1,env-2,env-3 --policy "$M" --rounds 1 > "$B/train-mix-shipped-rounds-8865a2b.json"  # the fifth session against the fourth's end
bash docs/bench/rounds.sh 8865a2b 5 train --scenario cog-complex --rounds 1 > "$B/train-cog-complex-rounds-8865a2b.json"
bash docs/bench/rounds.sh 8865a2b 5 sim --scenario cog-complex --ceiling > "$B/sim-cog-complex-rounds-8865a2b.json"
.venv/bin/python docs/bench/step_channel.py 8192 5 > "$B/step-channel.txt"
.venv/bin/python docs/bench/glue_share.py env-1,env-2,env-3 4000 --policy "$M" > "$B/glue-share.txt"
.venv/bin/python docs/bench/glue_share.py cog-complex 5000 >> "$B/glue-share.txt"
.venv/bin/python docs/bench/reset_cost.py 2454933 3 > "$B/reset-cost.txt"  # against the commit before the batched core
.venv/bin/python docs/bench/cache_hits.py 20000 > "$B/cache-hits.txt"
.venv/bin/python docs/bench/demo_speed.py predictive 6000 > "$B/demo-speed.txt"
.venv/bin/python docs/bench/demo_speed.py waypoint 10000 >> "$B/demo-speed.txt"
.venv/bin/python docs/bench/prepare_ahead.py > "$B/prepare-ahead.txt"
bash docs/bench/train_wall.sh 2454933 HEAD 300000 > "$B/train-wall-300k.json"  # ~10 minutes
bash docs/bench/train_wall.sh e060194 HEAD 300000 > "$B/train-wall-300k-e060194.json"  # ~6 minutes
bash docs/bench/train_wall.sh 8865a2b HEAD 300000 > "$B/train-wall-300k-8865a2b.json"  # ~7 minutes
ALONE=1 CONFIG=docs/bench/social-two-processes.yaml bash docs/bench/train_wall.sh 8865a2b HEAD 300000 > "$B/train-wall-300k-two-processes-8865a2b.json"  # ~14 minutes
rm -rf "$B/train-30k/8865a2b-rounds" && bash docs/bench/warm_start_rounds.sh 8865a2b 2 "$B/train-30k/8865a2b-rounds"  # ~4 minutes
rm -rf "$B/train-30k/e060194-rounds" && bash docs/bench/warm_start_rounds.sh e060194 2 "$B/train-30k/e060194-rounds"  # ~3 minutes
.venv/bin/sango bench ros --dynamic 75 --cycles 2000 --executor events --json "$B/ros-events.json"
.venv/bin/sango bench ros --dynamic 75 --cycles 2000 --executor single --json "$B/ros-single.json"
.venv/bin/python docs/bench/first_start.py --runs 2 > "$B/first-start.json"  # after . ros_ws/install/setup.bash
(.venv/bin/python docs/bench/discovery_times.py 4 && .venv/bin/python docs/bench/discovery_times.py 4 --load) > "$B/discovery-times.txt"
# The tenth session, against the ninth's end (56daca6):
bash docs/bench/rounds.sh 56daca6 11 train --scenario env-1,env-2,env-3 --policy "$M" --rounds 1 > "$B/train-mix-shipped-rounds-56daca6.json"
.venv/bin/sango bench train --scenario env-1,env-2,env-3 --policy "$M" --rounds 21 --json "$B/train-mix-shipped-21-rounds-0390663.json"
.venv/bin/sango bench train --scenario env-1,env-2,env-3 --policy "$M" --rounds 21 --json "$B/train-mix-shipped-21-rounds-0390663-2.json"
bash docs/bench/rounds.sh 56daca6 5 sim --scenario cog-complex --ceiling > "$B/sim-cog-complex-rounds-56daca6.json"
.venv/bin/python docs/bench/start_elsewhere.py 6 > "$B/start-elsewhere.txt"
.venv/bin/python docs/bench/reset_cost.py 56daca6 5 > "$B/reset-cost-56daca6.txt"
.venv/bin/sango bench train --scenario env-1,env-2,env-3 --policy "$M" --rounds 21 --json "$B/train-mix-shipped-21-rounds-6225642.json"
bash docs/bench/rounds.sh 56daca6 11 train --scenario env-1,env-2,env-3 --policy "$M" --rounds 1 > "$B/train-mix-shipped-rounds-56daca6-at-6225642.json"
