"""``sango demo`` end to end: three node processes, K episodes, exit 0, no orphans; one
readable line per episode and a summary table; Ctrl-C stops everything within 5 s."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sango_tools import ros_graph
from sango_tools.cli.commands.demo import episode_line, summary_table

pytestmark = pytest.mark.ros

EPISODE_LINE = (
    r"episode {k}/{n}  seed \d+  (goal|timeout) after \d+ steps  collisions \d+\.\d% of steps  "
    r"group intrusion \d+\.\d%  discomfort \d+\.\d{{3}}  path efficiency \d\.\d\d\n"
)


def sango(*args: str) -> list[str]:
    return [sys.executable, "-m", "sango_tools.cli.main", *args]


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
    domain = ros_graph.private_domain_id()
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    proc = subprocess.Popen(
        sango("demo", *args, "--domain-id", str(domain)),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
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
    for k in (1, 2):
        assert len(re.findall(EPISODE_LINE.format(k=k, n=2), text)) == 1, text
    assert '"collision_pct"' not in text, "no raw metrics JSON on stdout"
    table = text[text.index("episode  seed  outcome") :]
    assert re.search(r"\n +1 +0  (goal|timeout) +\d+ ", table), table
    assert re.search(r"\n +2 +1  (goal|timeout) +\d+ ", table), table
    assert re.search(r"\n +mean +\d/2 goal +\d+\.\d ", table), table
    assert re.search(r"2 episodes in [\d.]+ s: \d goal, \d timeout; nodes stopped\n", text), text
    assert len(kids) == 3, f"expected 3 node processes, saw {kids}"
    assert not [k for k in kids if _alive(k)], "node processes outlived the demo"
    records = json.loads(out_json.read_text())
    assert [r["episode"] for r in records] == [0, 1] and "min_human_distance_m" in str(records)


def test_demo_ctrl_c_stops_everything_by_the_kill_deadline() -> None:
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
    # The nodes get SIGINT, then SIGKILL after 5 s (STOP_TIMEOUT_S); the demo's own exit
    # after that (the observer's shutdown, the interpreter's) is given 3 s on a loaded machine.
    assert took < ros_graph.STOP_TIMEOUT_S + 3.0, f"took {took:.1f} s"
    assert len(kids) == 3 and not [k for k in kids if _alive(k)]
    # Within the bound is not enough: each node stopped on the SIGINT itself, none was killed
    # at the deadline (the demo names those).
    reader.thread.join(timeout=5)
    assert not [line for line in reader.lines if "killed" in line], "".join(reader.lines)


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


def test_demo_bag_into_a_non_empty_directory_is_one_error_line(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("x")
    out = subprocess.run(
        sango("demo", "--bag", str(tmp_path)), capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("error: --bag") and "not empty" in out.stderr
    assert out.stderr.count("\n") == 1 and "nodes on ROS domain" not in out.stdout
    assert os.listdir(tmp_path) == ["keep.txt"]


def test_episode_line_and_summary_table() -> None:
    def rec(k: int, outcome: str, steps: int, coll: float) -> dict[str, object]:
        metrics = {
            "collision_pct": coll,
            "group_intrusion_pct": 2.5,
            "discomfort": 0.25,
            "path_efficiency": 0.9 if outcome == "goal" else 0.0,
        }
        return {"episode": k, "seed": k, "outcome": outcome, "steps": steps, "metrics": metrics}

    records = [rec(0, "goal", 20, 5.0), rec(1, "timeout", 40, 0.0)]
    assert episode_line(records[0], 2) == (
        "episode 1/2  seed 0  goal after 20 steps  collisions 5.0% of steps  "
        "group intrusion 2.5%  discomfort 0.250  path efficiency 0.90"
    )
    lines = summary_table(records).splitlines()
    assert lines[0].startswith("episode  seed  outcome")
    assert "collisions %" in lines[0] and "path efficiency" in lines[0]
    assert lines[2].split() == ["1", "0", "goal", "20", "5.0", "2.5", "0.250", "0.90"]
    assert lines[3].split() == ["2", "1", "timeout", "40", "0.0", "2.5", "0.250", "0.00"]
    assert lines[-1].split() == ["mean", "1/2", "goal", "30.0", "2.5", "2.5", "0.250", "0.45"]
    assert len({len(line) for line in lines[:2]}) == 1
