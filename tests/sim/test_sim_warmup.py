"""The warm-ups (``python -m sango_sim.warmup``, ``python -m sango_tools.warmup``) reach every
cached numba kernel with the argument types a run passes: after them, longer and different
runs compile nothing new."""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sango_sim import kernels
from sango_sim.params import override
from sango_sim.pedestrians import crowd_step, rvo2
from sango_sim.scenarios import SCENARIOS, get_scenario
from sango_sim.simulator import Simulator
from sango_sim.warmup import kernel_stats, run_scenarios, signatures

ROOT = Path(__file__).resolve().parents[2]
CORE = ("sango_sim", "sango_grouping", "sango_policy")


def _modules_with_cached_kernels() -> set[str]:
    out = set()
    for pkg in CORE:
        base = ROOT / pkg
        for path in (base / pkg).rglob("*.py"):
            if re.search(r"@njit\([^)]*cache=True", path.read_text()):
                out.add(".".join(path.relative_to(base).with_suffix("").parts))
    return out


def test_the_whole_stack_warmup_lists_every_module_with_cached_kernels() -> None:
    from sango_tools.warmup import KERNEL_MODULES

    assert set(KERNEL_MODULES) == _modules_with_cached_kernels()


THROUGH_CALLERS = {
    "sango_sim.kernels.fits": "sango_sim.kernels.place_people",
    **{
        f"sango_sim.{k}": "sango_sim.pedestrians.crowd_step.crowd_step"
        for k in (
            "kernels.arrived_into",
            "kernels.desired_velocities",
            "kernels.sfm_velocities",
            "kernels.move_people_into",
            "pedestrians.rvo2.people_step",
        )
    },
}
"""Public kernels a run reaches only through another kernel (named here), which holds their
code: loaded from the cache, the caller leaves them without a signature of their own."""


def test_sim_warmup_reaches_every_simulator_kernel() -> None:
    modules = [kernels, rvo2, crowd_step]
    run_scenarios()
    after = signatures(modules)
    # Kernels called only from other kernels (the _helpers) are compiled into their callers.
    public = [k for k in after if not k.rsplit(".", 1)[1].startswith("_")]
    missed = [k for k in public if after[k] < 1 and k not in THROUGH_CALLERS]
    assert public and not missed, after
    for callee, caller in THROUGH_CALLERS.items():
        assert callee in after and after[caller] >= 1, (callee, caller)
    for name in SCENARIOS:  # longer episodes, people reacting to the robot: nothing new
        cfg = override(get_scenario(name).config, {"people": {"react_to_robot": True}})
        sim = Simulator(cfg, seed=5)
        for k in range(12):
            sim.step(k % 9)
    assert signatures(modules) == after


def test_whole_stack_warmup_covers_training_and_evaluation_paths() -> None:
    from sango_policy.agents.predictive import PredictiveAgent
    from sango_policy.metrics import summarise
    from sango_policy.world import SangoWorld, WorldConfig
    from sango_tools.warmup import KERNEL_MODULES, warm_up

    modules = [importlib.import_module(m) for m in KERNEL_MODULES]
    warm_up()
    after = signatures(modules)
    for grouping in (True, False):  # the default observation, with and without groups
        for name in ("env-1", "cog-complex", "world-1"):
            world = SangoWorld(get_scenario(name).config, WorldConfig(grouping=grouping), seed=2)
            planner = PredictiveAgent(groups=grouping)  # the predictive warm start's pairs
            planner.reset(world.sim)
            for k in range(10):
                world.step(planner.act(world) if k % 2 else k % 9)
                world.observe()
            summarise([world.stats])
    assert signatures(modules) == after


@pytest.mark.slow
def test_after_a_cold_warmup_a_run_compiles_nothing(tmp_path: Path) -> None:
    """With an empty cache (NUMBA_CACHE_DIR), the warm-up compiles; an evaluation-like run in
    a new process afterwards only loads from the cache."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    run = [sys.executable, "-m", "sango_tools.warmup"]
    out = subprocess.run(run, env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    assert re.search(r"[1-9]\d* kernel signatures compiled", out.stdout), out.stdout
    check = (
        "from sango_policy.world import SangoWorld\n"
        "from sango_policy.metrics import summarise\n"
        "from sango_sim.scenarios import get_scenario\n"
        "from sango_sim.warmup import kernel_stats\n"
        "w = SangoWorld(get_scenario('env-2').config, seed=9)\n"
        "for k in range(20):\n"
        "    w.step(k % 9); w.observe()\n"
        "summarise([w.stats])\n"
        "print(*kernel_stats())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", check], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    compiled, loaded = (int(x) for x in out.stdout.split())
    assert compiled == 0 and loaded > 0, out.stdout


def test_kernel_stats_counts_this_process() -> None:
    run_scenarios(["cog-simple"], steps=1)
    compiled, loaded = kernel_stats()
    assert compiled + loaded > 0


@pytest.mark.slow
def test_an_edit_to_a_callee_recompiles_the_cached_crowd_step(tmp_path: Path) -> None:
    """On a copy of sango_sim with its own cache: a second run loads crowd_step from the
    cache, touching kernels.py changes nothing, and an edit to rvo2.py (one of the files
    whose kernels its machine code holds) makes the next run compile it again."""
    src = tmp_path / "sango_sim"
    shutil.copytree(ROOT / "sango_sim", src, ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    check = (
        "from sango_sim.pedestrians.crowd_step import crowd_step\n"
        "from sango_sim.scenarios import get_scenario\n"
        "from sango_sim.simulator import Simulator\n"
        "Simulator(get_scenario('env-1').config, seed=0).step(0)\n"
        "print(len(crowd_step.stats.cache_hits), len(crowd_step.stats.cache_misses))\n"
    )

    def run() -> tuple[int, int]:
        out = subprocess.run(
            [sys.executable, "-c", check], env=env, capture_output=True, text=True, timeout=600
        )
        assert out.returncode == 0, out.stderr
        hits, misses = (int(x) for x in out.stdout.split())
        return hits, misses

    assert run() == (0, 1)
    assert run() == (1, 0)
    (src / "sango_sim" / "kernels.py").touch()
    assert run() == (1, 0)
    with open(src / "sango_sim" / "pedestrians" / "rvo2.py", "a") as f:
        f.write("# an edit\n")
    assert run() == (0, 1)
