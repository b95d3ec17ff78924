"""Ctrl-C and SIGTERM stop a node process cleanly at any moment of its life: while its module
still imports (numba, torch), and while it spins. Real executables, as ``ros2 run`` starts
them (sango_msgs_py.stop)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from sango_tools.ros_graph import (
    RosGraph,
    installed_executable,
    policy_node,
    private_domain_id,
    sim_node,
    workspace_env,
)

pytestmark = pytest.mark.ros

STARTUP_S = 90.0


def _mapped(pid: int) -> str:
    """The files mapped into process ``pid`` now (/proc/PID/maps), as one text."""
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return ""


def _start_importing(package: str, executable: str) -> subprocess.Popen[bytes]:
    """The installed executable, started on a private domain, once it has loaded llvmlite:
    the node's module is importing numba then, with torch and the rest still to come (a
    second or more of imports)."""
    exe = installed_executable(package, executable)
    env = workspace_env()
    if exe is None or not env:
        pytest.skip("ros_ws is not built (bash ros_ws/build.sh)")
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(private_domain_id()))
    proc = subprocess.Popen(
        [str(exe)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + STARTUP_S
    while "llvmlite" not in _mapped(proc.pid):
        assert proc.poll() is None, proc.communicate()[0].decode(errors="replace")
        assert time.monotonic() < deadline, "the node never imported numba"
        time.sleep(0.001)
    return proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_node_imports_exits_0_without_a_traceback(sig: int) -> None:
    proc = _start_importing("sango_policy", "policy_node")
    os.killpg(proc.pid, sig)
    torch_then = "libtorch" in _mapped(proc.pid)
    out = proc.communicate(timeout=STARTUP_S)[0].decode(errors="replace")
    assert not torch_then  # the import was still under way when the signal came
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out
    assert "[policy_node]" not in out, out  # the node never started


def test_a_second_ctrl_c_during_the_import_forces_the_stop() -> None:
    proc = _start_importing("sango_policy", "policy_node")
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.05)  # two separate Ctrl-Cs, not one coalesced signal
    os.killpg(proc.pid, signal.SIGINT)
    out = proc.communicate(timeout=STARTUP_S)[0].decode(errors="replace")
    assert proc.returncode == 130, out
    assert "Traceback" not in out, out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_nodes_spin_exits_0(sig: int) -> None:
    g = RosGraph([sim_node(autostart=True, rate_hz=20.0), policy_node(policy="greedy")])
    try:
        g.start()
        g.wait_connected(STARTUP_S)
        codes = {name: g.stop_node(name, sig) for name in ("sim_node", "policy_node")}
        logs = {name: g.log_text(name) for name in codes}
    finally:
        g.stop()
    assert codes == {"sim_node": 0, "policy_node": 0}, logs
    assert not any("Traceback" in text for text in logs.values()), logs
