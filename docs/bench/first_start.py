"""First start: seconds from starting sim_node to its first /clock, with an empty numba cache
(what the first start after an install costs) and after `python -m sango_tools.warmup` filled
an empty cache (what `make setup` leaves), in one run, as a ratio.

The node is the installed executable (`. ros_ws/install/setup.bash` first; a non-symlink
`bash ros_ws/build.sh --no-symlink` install works the same) or, without one, `python -m`.
Each case gets its own empty NUMBA_CACHE_DIR, so nothing of this checkout's cache is used.

Usage: .venv/bin/python docs/bench/first_start.py [--runs N]   (prints JSON)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from sango_tools.ros_graph import node_command, private_domain_id, sim_node, workspace_env


def first_clock_s(cache: str, timeout_s: float = 180.0) -> float:
    """Start sim_node with NUMBA_CACHE_DIR=cache; seconds until this process sees /clock."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from sango_msgs_py import names

    domain = private_domain_id()
    env = {
        **os.environ,
        **workspace_env(),
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "NUMBA_CACHE_DIR": cache,
    }
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("first_start_probe", context=ctx)
    seen: list[float] = []
    node.create_subscription(Clock, names.CLOCK, lambda _: seen.append(time.monotonic()), 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    argv, _ = node_command(sim_node(scenario="env-1"))
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not seen:
            if time.monotonic() - t0 > timeout_s or proc.poll() is not None:
                raise RuntimeError(f"no /clock within {timeout_s:g} s (exit {proc.poll()})")
            ex.spin_once(timeout_sec=0.05)
        return seen[0] - t0
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    rows = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as cold, tempfile.TemporaryDirectory() as warm:
            cold_s = first_clock_s(cold)
            env = dict(os.environ, NUMBA_CACHE_DIR=warm)
            t0 = time.monotonic()
            subprocess.run(
                [sys.executable, "-m", "sango_tools.warmup"],
                env=env,
                check=True,
                stdout=subprocess.DEVNULL,
            )
            warmup_s = time.monotonic() - t0
            warm_s = first_clock_s(warm)
        rows.append(
            {
                "cold_first_clock_s": round(cold_s, 2),
                "warmup_s": round(warmup_s, 2),
                "after_warmup_first_clock_s": round(warm_s, 2),
                "speedup": round(cold_s / warm_s, 1),
            }
        )
    print(json.dumps({"runs": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
