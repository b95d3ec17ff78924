"""``python -m sango_tools.warmup`` leaves nothing for the nodes to compile: after it, on an
otherwise empty numba cache, the three nodes start and decide steps without writing a single
new cache file, and the sim node says it loaded its kernels."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from std_msgs.msg import Header

from sango_msgs_py import names
from sango_policy.models import shipped_model_path
from sango_tools.ros_graph import RosGraph, grouping_node, policy_node, sim_node

pytestmark = [pytest.mark.ros, pytest.mark.slow]  # a cold compile takes ~20 s, more when busy


def _files(root: Path) -> set[Path]:
    return {p.relative_to(root) for p in root.rglob("*") if p.is_file()}


def test_after_the_warmup_the_nodes_compile_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = tmp_path / "numba"
    cache.mkdir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))  # the node processes inherit it
    out = subprocess.run(
        [sys.executable, "-m", "sango_tools.warmup"],
        env=dict(os.environ),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr
    warmed = _files(cache)
    assert warmed, out.stdout
    policy = "ppo" if shipped_model_path("env-1", True) else "greedy"
    g = RosGraph([sim_node(rate_hz=20.0), grouping_node(), policy_node(policy=policy)])
    echoes: list[int] = []
    try:
        g.start()
        g.wait_connected(120.0)
        with g.subscription(Header, names.CMD_MOVE_STAMP, lambda m: echoes.append(1), 10):
            g.wait_for(lambda: len(echoes) >= 10, 120.0, "10 decisions")
        log = g.log_text("sim_node")
    finally:
        g.stop()
    assert _files(cache) == warmed, sorted(map(str, _files(cache) - warmed))
    assert "numba kernel signatures loaded from the cache" in log, log
