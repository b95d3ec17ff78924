"""``sango demo`` end to end: three node processes, K episodes, exit 0, no orphans; Ctrl-C
stops everything within 5 s."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

# Until `demo` is in the CLI REGISTRY, register it on the fly (the same parser otherwise).
_CLI = (
    "import sys\n"
    "from sango_tools.cli import commands, main\n"
    "from sango_tools.cli.commands import demo, topic\n"
    "for r in (demo.register, topic.register):\n"
    "    if all(getattr(x, '__module__', '') != r.__module__ for x in commands.REGISTRY):\n"
    "        commands.REGISTRY.append(r)\n"
    "sys.exit(main.main(sys.argv[1:]))\n"
)


def sango(*args: str) -> list[str]:
    return [sys.executable, "-c", _CLI, *args]


def _children(pid: int) -> set[int]:
    """Direct children of ``pid`` (the node processes of a running demo)."""
    out = set()
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            text = status.read_text()
        except OSError:
            continue
        m = re.search(r"^PPid:\s+(\d+)", text, re.M)
        if m and int(m.group(1)) == pid:
            out.add(int(status.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except OSError:
        return False
    return state != "Z"


class _Reader:
    """Collects a process's stdout lines in a thread, so waits can time out."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._run, args=(proc,), daemon=True)
        self.thread.start()

    def _run(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.lines.append(line)

    def wait_for(self, pattern: str, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while not any(re.search(pattern, line) for line in self.lines):
            if time.monotonic() > end:
                raise AssertionError(f"no {pattern!r} in output:\n{''.join(self.lines)}")
            time.sleep(0.1)


def _run_demo(*args: str) -> tuple[subprocess.Popen[str], _Reader]:
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    proc = subprocess.Popen(
        sango("demo", *args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    return proc, _Reader(proc)


def test_demo_runs_episodes_and_leaves_no_orphans(tmp_path: Path) -> None:
    out_json = tmp_path / "episodes.json"
    proc, reader = _run_demo("--episodes", "2", "--json", str(out_json))
    kids: set[int] = set()
    try:
        reader.wait_for(r"nodes on ROS domain", 60)
        time.sleep(1.0)
        kids = _children(proc.pid)
        code = proc.wait(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.thread.join(timeout=5)
    text = "".join(reader.lines)
    assert code == 0, text
    assert "episode 1/2" in text and "episode 2/2" in text, text
    assert re.search(r"2 episodes in [\d.]+ s: \d goal, \d timeout; nodes stopped\n", text), text
    assert len(kids) == 3, f"expected 3 node processes, saw {kids}"
    assert not [k for k in kids if _alive(k)], "node processes outlived the demo"
    assert out_json.is_file() and '"metrics"' in out_json.read_text()


def test_demo_ctrl_c_stops_everything_within_5_s() -> None:
    proc, reader = _run_demo("--episodes", "100")
    kids: set[int] = set()
    try:
        reader.wait_for(r"episode 1/100", 120)
        kids = _children(proc.pid)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=15)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 130, "".join(reader.lines)
    assert took < 6.0, f"took {took:.1f} s"
    assert len(kids) == 3 and not [k for k in kids if _alive(k)]


def test_demo_bad_usage_is_one_error_line() -> None:
    out = subprocess.run(
        sango("demo", "--episodes", "0"), capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2
    assert out.stderr.startswith("error: --episodes") and "Traceback" not in out.stderr
    out = subprocess.run(
        sango("demo", "--policy", "/no/such.zip"), capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2 and "/no/such.zip" in out.stderr
