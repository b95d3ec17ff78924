"""Episode starts on both sides of a step channel falling together, on and off, in one tree.

Usage: .venv/bin/python docs/bench/start_together.py [ROUNDS] [STEPS]
(output: docs/bench/start-together.txt)

Runs the default training run (`sango train --seed 0 --scenario env-1,env-2,env-3 --steps
STEPS` through sango_policy.training.train: 4 envs in 2 processes) ROUNDS times each way,
alternating which goes first, each in a fresh process: "on" as the code is; "off" with each
side's starting flags private to it (vec_env._StepChannel's helper_starting and
learner_starting replaced by arrays of its own), so neither side starts episodes ahead while
the other starts one inline, as before 43841b2. Prints each run's time from PPO's start to
the end (wall minus run.json's seconds_before_ppo), the ratio on/off per round and its
median, and the final policy's sha256 (the same both ways).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np


def one(mode: str, steps: int, out: Path) -> None:
    from sango_policy import training, vec_env

    if mode == "off":
        init = vec_env._StepChannel.__init__

        def private(self, *a, **k):  # type: ignore[no-untyped-def]
            init(self, *a, **k)
            self.helper_starting = np.zeros(1, dtype=np.int64)
            self.learner_starting = np.zeros(1, dtype=np.int64)

        vec_env._StepChannel.__init__ = private  # type: ignore[method-assign]
    t0 = time.perf_counter()
    training.train(("env-1", "env-2", "env-3"), True, steps, 0, out, progress=False)
    wall = time.perf_counter() - t0
    pre = json.loads((out / "run.json").read_text())["seconds_before_ppo"]
    with zipfile.ZipFile(out / "model.zip") as z:
        digest = hashlib.sha256(z.read("policy.pth")).hexdigest()[:16]
    print(json.dumps({"ppo_s": wall - pre, "before_ppo_s": pre, "policy": digest}))


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        one(sys.argv[2], int(sys.argv[3]), Path(sys.argv[4]))
        return 0
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 30_000
    work = Path(tempfile.mkdtemp())
    runs: dict[str, list[dict[str, float | str]]] = {"on": [], "off": []}
    for r in range(rounds):
        for mode in ("off", "on") if r % 2 == 0 else ("on", "off"):
            res = subprocess.run(
                [sys.executable, __file__, "--one", mode, str(steps), str(work / f"{mode}-{r}")],
                check=True,
                capture_output=True,
                text=True,
            )
            runs[mode].append(json.loads(res.stdout.strip().splitlines()[-1]))
    print(f"default training run, {steps} steps; seconds from PPO's start to the end")
    ratios = []
    for r in range(rounds):
        on, off = runs["on"][r], runs["off"][r]
        ratios.append(float(on["ppo_s"]) / float(off["ppo_s"]))
        print(
            f"  round {r + 1}: off {off['ppo_s']:.2f}, on {on['ppo_s']:.2f}, on/off "
            f"{ratios[-1]:.3f}; policy {off['policy']} / {on['policy']}"
        )
    print(f"  median on/off: {np.median(ratios):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
