"""ROS tests start real node processes over DDS. No test is retried: a test that fails once
fails. Readiness is waited for (graph connections, topics, services), never slept on.

Run through `make test`, the workspace's setup.bash is sourced; run as plain `pytest`, the
checkout's built ros_ws is used (SANGO_ROS_WS), as it would be after sourcing it.

``SANGO_TEST_DOMAIN_IDS=LO-HI`` (e.g. ``170-190``) keeps every graph the tests start on
those ROS domains, so test runs on a shared machine stay out of each other's graphs.
"""

import itertools
import os
from pathlib import Path

WS = Path(__file__).resolve().parents[2] / "ros_ws"
if (WS / "install" / "setup.bash").is_file():
    os.environ.setdefault("SANGO_ROS_WS", str(WS))

_DOMAINS = os.environ.get("SANGO_TEST_DOMAIN_IDS", "")
if _DOMAINS:
    from sango_tools import ros_graph

    _lo, _hi = (int(x) for x in _DOMAINS.split("-"))
    _ids = itertools.cycle(range(_lo, _hi + 1))
    ros_graph.private_domain_id = lambda: next(_ids)
