"""Where the default 30k-step run's time before PPO goes, phase by phase, in one real run.

Usage: .venv/bin/python docs/bench/warm_start_timeline.py OUT_DIR [ROUNDS]
Runs ``sango train --no-progress --seed 0 --scenario env-1,env-2,env-3 --steps 30000 --out
OUT_DIR/run-K`` in this process ROUNDS times (default 2), with timers around the phases of
``training.train`` (nothing else changes: the run trains the same model as without them).
Each round prints, in seconds from the process's start (``training.process_age_s``):

- the imports before ``train`` (interpreter and the ``sango`` CLI);
- the demonstration processes' start and end, and each one's own CPU time;
- the main process meanwhile: torch and SB3 imported, the envs built (the helper process
  forked), the PPO model built (its optimiser imports ``torch._dynamo`` on first use), the
  wait for the demonstrations;
- behaviour cloning, alone on the machine;
- PPO, and the share of the run before it.

Then, for comparison on the same machine, the same 30,000 pairs collected with nothing else
running (two processes, as training collects them), and the share before PPO each round would
have with every import and build free (those pairs plus its cloning). Round 1 is the
first start of the process: numba's kernels load from the cache then (later rounds have them
loaded: expect round 1's phases to be the longer ones)."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

import sango_policy.pretrain as pretrain
import sango_policy.training as training


def _cpu() -> float:
    t = os.times()
    return t.user + t.system


class Marks:
    def __init__(self) -> None:
        self.at: dict[str, float] = {}

    def mark(self, label: str) -> None:
        self.at.setdefault(label, training.process_age_s() or 0.0)

    def wrap(self, owner: Any, name: str, label: str) -> None:
        f = getattr(owner, name)

        def wrapper(*a: Any, **k: Any) -> Any:
            self.mark(f"{label} start")
            try:
                return f(*a, **k)
            finally:
                self.mark(f"{label} end")

        setattr(owner, name, wrapper)


def main() -> int:
    out = Path(sys.argv[1])
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    import multiprocessing as mp

    worker_cpu = mp.get_context("fork").SimpleQueue()  # each demonstration process's CPU time
    real_worker = pretrain._worker

    def worker(*a: Any) -> None:
        c0 = _cpu()
        try:
            real_worker(*a)
        finally:
            worker_cpu.put(_cpu() - c0)

    pretrain._worker = worker
    from sango_tools.cli.main import main as cli

    results = []  # per round: (cloning s, PPO s)
    for k in range(1, rounds + 1):
        marks = Marks()
        saved = {
            (training, "make_vec_env"): training.make_vec_env,
            (training, "make_ppo"): training.make_ppo,
            (pretrain.DemoCollection, "__init__"): pretrain.DemoCollection.__init__,
            (pretrain.DemoCollection, "result"): pretrain.DemoCollection.result,
            (pretrain, "behaviour_clone"): pretrain.behaviour_clone,
            (training, "train"): training.train,
        }
        marks.wrap(training, "train", "train")
        marks.wrap(training, "make_vec_env", "envs built")
        marks.wrap(training, "make_ppo", "model built")
        marks.wrap(pretrain.DemoCollection, "__init__", "demonstrations forked")
        marks.wrap(pretrain.DemoCollection, "result", "waiting for the demonstrations")
        marks.wrap(pretrain, "behaviour_clone", "cloning")
        real_make_ppo = training.make_ppo
        learns: list[tuple[type, Any]] = []

        def make_ppo(
            *a: Any,
            _m: Marks = marks,
            _real: Any = real_make_ppo,
            _learns: list = learns,
            **kw: Any,
        ) -> Any:
            # PPO's start and end, timed on the model itself: SB3 is not imported here before
            # train() imports it (the run's own order of imports stays as it is)
            model = _real(*a, **kw)
            cls = type(model)
            real_learn = cls.learn
            _learns.append((cls, real_learn))

            def learn(self: Any, *la: Any, **lk: Any) -> Any:
                _m.mark("PPO start")
                try:
                    return real_learn(self, *la, **lk)
                finally:
                    _m.mark("PPO end")

            cls.learn = learn  # on the class: an instance attribute would be saved in model.zip
            return model

        training.make_ppo = make_ppo
        run = out / f"run-{k}"
        c0 = _cpu()
        rc = cli(["train", "--no-progress", "--seed", "0", "--scenario", "env-1,env-2,env-3",
                  "--steps", "30000", "--out", str(run)])  # fmt: skip
        main_cpu = _cpu() - c0
        for cls, f in learns:
            cls.learn = f
        for (owner, name), f in saved.items():
            setattr(owner, name, f)
        if rc != 0:
            print(f"round {k}: sango train exited {rc}")
            return 1
        cpus = [worker_cpu.get() for _ in range(2)] if not worker_cpu.empty() else []
        while not worker_cpu.empty():
            cpus.append(worker_cpu.get())
        a = marks.at
        import json

        bc = json.loads((run / "bc.json").read_text())
        torch_start = a["demonstrations forked end"]
        forked = a["demonstrations forked start"]
        rows = [
            ("imports before train() (process start to train)", 0.0, a["train start"]),
            ("demonstrations (2 processes, from fork to last pair)", forked,
             forked + bc["seconds"]["demonstrations"]),
            ("  main: torch, SB3 imported", torch_start, a["envs built start"]),
            ("  main: envs built (learner's 2, helper forked)", a["envs built start"],
             a["envs built end"]),
            ("  main: PPO model built", a["model built start"], a["model built end"]),
            ("  main: waiting for the demonstrations", a["waiting for the demonstrations start"],
             a["waiting for the demonstrations end"]),
            ("behaviour cloning (8 epochs)", a["cloning start"], a["cloning end"]),
            ("PPO (model.learn)", a["PPO start"], a["PPO end"]),
        ]  # fmt: skip
        print(f"round {k} ({'first start of the process' if k == 1 else 'kernels loaded'}):")
        print(f"  {'phase':<56} {'from s':>7} {'to s':>7} {'took s':>7}")
        for label, t0, t1 in rows:
            print(f"  {label:<56} {t0:7.2f} {t1:7.2f} {t1 - t0:7.2f}")
        results.append((a["cloning end"] - a["cloning start"], a["PPO end"] - a["PPO start"]))
        before, total = a["PPO start"], a["PPO end"]
        if k > 1:  # the process's start does not belong to this round
            before, total = before - a["train start"], total - a["train start"]
            print("  (later rounds: the share below counts from train(), the process is older)")
        print(f"  before PPO {before:.2f} s of {total:.2f} s: {100 * before / total:.1f} %")
        print(
            f"  CPU: main process {main_cpu:.1f} s (PPO's helper process not counted), "
            f"demonstration processes {' + '.join(f'{c:.1f}' for c in cpus)} s"
        )
    # The same pairs with the machine to themselves, and cloning's CPU time.
    t = time.perf_counter()
    c0 = _cpu()
    pretrain.collect_demos(("env-1", "env-2", "env-3"), True, 30000, 0, processes=2)
    alone = time.perf_counter() - t
    cpus = []
    while not worker_cpu.empty():
        cpus.append(worker_cpu.get())
    print(
        f"the 30,000 pairs alone, 2 processes: {alone:.2f} s "
        f"(their CPU {' + '.join(f'{c:.1f}' for c in cpus)} s; this process {_cpu() - c0:.1f} s)"
    )
    for k, (clone, ppo) in enumerate(results, 1):
        least = alone + clone
        print(
            f"round {k}: with the imports and the main process's setup free, the share before "
            f"PPO would still be (pairs alone + cloning) / (that + PPO) = {alone:.2f} + "
            f"{clone:.2f} of {least + ppo:.2f} s: {100 * least / (least + ppo):.1f} %"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
