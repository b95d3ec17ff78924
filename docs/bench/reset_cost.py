"""Episode starts and steps at an earlier commit against this checkout, interleaved in one run.

Usage: .venv/bin/python docs/bench/reset_cost.py REV [ROUNDS]   (e.g. 2454933 5)

REV's core libraries (sango_sim, sango_grouping, sango_policy) are exported with git archive
into a temporary directory with its own numba cache; each round runs one subprocess per
variant, alternating the order, after one untimed round that compiles both. Each reports:
- reset ms: Simulator.reset, 50 resets per scenario of a fresh Simulator (cold) and 50 after
  150 untimed ones (warm);
- GoalPath ms: the robot's geodesic field for 40 goals;
- step random ms: Simulator.step with random king moves;
- env ms/step: a SangoEnv on the shipped mix driven by the shipped model, resets included
  (the model's inference is not), and the share of that time in resets.
Medians over the rounds and the median of the per-round ratios are printed, with whether the
model chose the same actions under both (the episodes are meant to be identical).
"""

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MODEL = str(ROOT / "sango_policy/sango_policy/models/mosang-eval-grouping.zip")

CHILD = r"""
import json, sys
MODEL = sys.argv[1]
import json, time, numpy as np, torch
torch.set_num_threads(1)
from sango_sim.scenarios import get_scenario
from sango_sim.simulator import Simulator
import sango_sim
out = {"pkg": sango_sim.__file__}
for name in ("env-1", "env-2", "env-3"):
    sim = Simulator(get_scenario(name).config, seed=0)
    t0 = time.perf_counter()
    for s in range(1, 51):
        sim.reset(s)
    out[f"reset cold {name}"] = (time.perf_counter() - t0) / 50 * 1e3
    for s in range(51, 201):
        sim.reset(s)
    t0 = time.perf_counter()
    for s in range(201, 251):
        sim.reset(s)
    out[f"reset warm {name}"] = (time.perf_counter() - t0) / 50 * 1e3
    from sango_sim.planning.goal_path import GoalPath
    w = sim._world
    rr, cc = np.nonzero(w.path_mask)
    pick = np.random.default_rng(1).integers(len(rr), size=40)
    goals = w.grid.center_of(rr[pick], cc[pick])
    t0 = time.perf_counter()
    for g in goals:
        GoalPath(w.grid, g, 0.5, w.path_mask, w.mask_nearest)
    out[f"GoalPath {name}"] = (time.perf_counter() - t0) / 40 * 1e3
    moves = np.random.default_rng(0)
    sim.reset(7)
    t = 0.0
    for k in range(600):
        a = int(moves.integers(9))
        t0 = time.perf_counter()
        sim.step(a)
        t += time.perf_counter() - t0
    out[f"step random {name}"] = t / 600 * 1e3
from sango_policy.agents.ppo import load_ppo, model_observation_config
from sango_policy.env import SangoEnv
from sango_policy.reward import reward_preset
path = MODEL
env = SangoEnv(scenario="env-1", scenarios=("env-1", "env-2", "env-3"), grouping=True,
               reward=reward_preset("social"), observation=model_observation_config(path))
model = load_ppo(path)
obs, _ = env.reset(seed=0)
for k in range(300):  # warm-up, untimed
    a, _ = model.predict(obs, deterministic=True)
    obs, r, term, trunc, _ = env.step(int(a))
    if term or trunc:
        obs, _ = env.reset(seed=k + 1)
t_env = 0.0
t_reset = 0.0
acts = []
for k in range(2000):
    a, _ = model.predict(obs, deterministic=True)
    acts.append(int(a))
    t0 = time.perf_counter()
    obs, r, term, trunc, _ = env.step(int(a))
    t1 = time.perf_counter()
    t_env += t1 - t0
    if term or trunc:
        obs, _ = env.reset(seed=10_000 + k)
        t_reset += time.perf_counter() - t1
out["env ms/step (step+reset)"] = (t_env + t_reset) / 2000 * 1e3
out["env reset share %"] = 100 * t_reset / (t_env + t_reset)
out["actions hash"] = hash(tuple(acts))
print(json.dumps(out))
"""


def run(paths: str | None, cache: str) -> dict:
    env = dict(os.environ, PYTHONHASHSEED="0", NUMBA_CACHE_DIR=cache)
    if paths:
        env["PYTHONPATH"] = paths
    else:
        env.pop("PYTHONPATH", None)
    r = subprocess.run(
        [sys.executable, "-c", CHILD, MODEL], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> int:
    rev = sys.argv[1]
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp, "old")
        old.mkdir()
        tar = subprocess.run(
            [
                "git",
                "-C",
                str(ROOT),
                "archive",
                rev,
                "sango_sim",
                "sango_grouping",
                "sango_policy",
            ],
            capture_output=True,
            check=True,
        ).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=tar, check=True)
        paths = {
            "old": os.pathsep.join(
                str(old / p) for p in ("sango_sim", "sango_grouping", "sango_policy")
            ),
            "new": None,
        }
        caches = {"old": str(Path(tmp, "cache-old")), "new": os.environ.get("NUMBA_CACHE_DIR", "")}
        for v in ("old", "new"):  # compile, untimed
            run(paths[v], caches[v])
        res: dict[str, list[dict]] = {"old": [], "new": []}
        for k in range(rounds):
            for v in ("old", "new") if k % 2 == 0 else ("new", "old"):
                res[v].append(run(paths[v], caches[v]))
    keys = [k for k in res["old"][0] if k not in ("pkg", "actions hash")]
    print(f"{'metric':34s} {rev:>8s} {'now':>8s} {'now/old':>8s}  (medians of {rounds})")
    for key in keys:
        o = statistics.median(r[key] for r in res["old"])
        n = statistics.median(r[key] for r in res["new"])
        ratios = [b[key] / a[key] for a, b in zip(res["old"], res["new"], strict=True)]
        print(f"{key:34s} {o:8.3f} {n:8.3f} {statistics.median(ratios):8.3f}")
    same = {r["actions hash"] for r in res["old"] + res["new"]}
    print("model-driven actions identical:", len(same) == 1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
