"""When each node of a running graph is discovered by a newly started participant.

Usage: .venv/bin/python docs/bench/discovery_times.py [RUNS] [--load]
(after . ros_ws/install/setup.bash; output: docs/bench/discovery-times.txt)

Starts sim_node, grouping_node and policy_node on a private domain, then RUNS times starts a
fresh process that polls the ROS graph every 50 ms for 8 s and prints when it first saw each
node (seconds after its own node was created). With --load two busy loops keep both cores
busy meanwhile. This is what ``sango topic list``'s minimum listening time is set from.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from sango_tools.ros_graph import RosGraph, grouping_node, policy_node, sim_node

PROBE = r"""
import sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
rclpy.init()
node = rclpy.create_node("discovery_probe")
ex = SingleThreadedExecutor()
ex.add_node(node)
t0 = time.monotonic()
seen = {}
while time.monotonic() - t0 < 8.0:
    ex.spin_once(timeout_sec=0.05)
    for name, _ in node.get_node_names_and_namespaces():
        seen.setdefault(name, time.monotonic() - t0)
print(" ".join(f"{n}={t:.2f}" for n, t in sorted(seen.items(), key=lambda kv: kv[1])))
"""
NODES = ("sim_node", "grouping_node", "policy_node")


def main() -> int:
    args = [a for a in sys.argv[1:] if a != "--load"]
    runs = int(args[0]) if args else 4
    load = "--load" in sys.argv
    g = RosGraph([sim_node(rate_hz=20.0), grouping_node(), policy_node(policy="greedy")])
    latest = []
    try:
        g.start()
        g.wait_connected(90.0)
        env = {
            **os.environ,
            "ROS_DOMAIN_ID": str(g.domain_id),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        }
        state = "both cores busy" if load else "idle"
        print(f"seconds until a new participant sees each node ({state})")
        for k in range(runs):
            burners = [
                subprocess.Popen([sys.executable, "-c", "while True: pass"])
                for _ in range(2 if load else 0)
            ]
            try:
                out = subprocess.run(
                    [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True
                )
            finally:
                for p in burners:
                    p.kill()
                    p.wait()
            line = out.stdout.strip()
            times = dict(item.split("=") for item in line.split())
            latest.append(max(float(times.get(n, "nan")) for n in NODES))
            print(f"  run {k + 1}: {line}")
            time.sleep(1.0)
    finally:
        g.stop()
    print(f"  the last of the three nodes: {min(latest):.2f}-{max(latest):.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
