"""Ctrl-C and SIGTERM stop a node process cleanly at any moment of its life: while its module
still imports (numba), and while it spins. Real executables, as ``ros2 run`` starts
them (sango_msgs_py.stop)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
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
    the node's module is importing numba then, with the project's modules still to come (a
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
    out = proc.communicate(timeout=STARTUP_S)[0].decode(errors="replace")
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out
    assert "[policy_node]" not in out, out  # the node never started


def test_a_second_ctrl_c_during_the_import_forces_the_stop(tmp_path: Path) -> None:
    """The entry point on a node module whose import is Ctrl-C'd twice (it signals itself,
    so each signal is handled before the next: two sent from outside during one long C call
    would be handled as one): exit 130, no traceback, and the rest of the import never runs."""
    (tmp_path / "slow_node.py").write_text(
        "import os, signal\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "print('import went on')\n"
    )
    code = (
        "import sys\n"
        f"sys.path.insert(0, {str(tmp_path)!r})\n"
        "from sango_msgs_py.stop import launch\n"
        "sys.exit(launch('slow_node', 'Node', 'slow_node'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 130, out.stdout + out.stderr
    assert "Traceback" not in out.stderr and "import went on" not in out.stdout


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_while_the_nodes_spin_exits_0(sig: int) -> None:
    g = RosGraph([sim_node(autostart=True, rate_hz=20.0), policy_node(policy="greedy")])
    try:
        g.start()
        g.wait_connected(STARTUP_S)
        # The exit codes are the point, not the time: a loaded machine can take over 5 s.
        codes = {
            name: g.stop_node(name, sig, timeout_s=30.0) for name in ("sim_node", "policy_node")
        }
        logs = {name: g.log_text(name) for name in codes}
    finally:
        g.stop()
    assert codes == {"sim_node": 0, "policy_node": 0}, logs
    assert not any("Traceback" in text for text in logs.values()), logs


def test_stop_signals_record_then_force_and_interrupt_a_build() -> None:
    """In a child process (signal handlers are per process): the first signal of either kind
    is recorded, the second raises; inside ``interruptible`` the first one raises."""
    import subprocess as sp

    code = (
        "import os, signal\n"
        "from sango_msgs_py.stop import StopSignals\n"
        "s = StopSignals().install()\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "print('recorded', bool(s))\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "except KeyboardInterrupt:\n"
        "    print('second forces')\n"
        "t = StopSignals().install()\n"
        "try:\n"
        "    with t.interruptible():\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "        print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('build interrupted', t.received == [signal.SIGTERM])\n"
    )
    out = sp.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split("\n")[:3] == [
        "recorded True",
        "second forces",
        "build interrupted True",
    ], out.stdout + out.stderr
