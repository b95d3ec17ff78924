"""ROS tests start real node processes over DDS. No test is retried: a test that fails once
fails. Readiness is waited for (graph connections, topics, services), never slept on.

Run through `make test`, the workspace's setup.bash is sourced; run as plain `pytest`, the
checkout's built ros_ws is used (SANGO_ROS_WS), as it would be after sourcing it.
"""

import os
from pathlib import Path

WS = Path(__file__).resolve().parents[2] / "ros_ws"
if (WS / "install" / "setup.bash").is_file():
    os.environ.setdefault("SANGO_ROS_WS", str(WS))
