"""A training run's directory stays usable: a run stopped with Ctrl-C keeps a checkpoint and
resumes with its own recipe, a resume drops the rows its checkpoint had not reached, and an
unusable ``--out`` or ``--resume`` is one error line (a read-only review reproduced each)."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SANGO = [sys.executable, "-m", "sango_tools.cli.main"]
RECIPE = (
    "bc_demo_steps: 0\nn_envs: 2\nenv_processes: 1\nn_steps: 64\nbatch_size: 64\n"
    "n_epochs: 1\nnet_arch: [8]\ngamma: 0.99\ncheckpoint_every: 1000000\n"
    "reward: {collision_static: -21.0}\n"
)


def _timesteps(run: Path) -> list[int]:
    with (run / "episodes.csv").open(newline="") as f:
        return [int(r["timesteps"]) for r in csv.DictReader(f)]


def test_a_stopped_run_keeps_a_checkpoint_and_resumes_with_its_recipe(tmp_path: Path) -> None:
    cfg = tmp_path / "recipe.yaml"
    cfg.write_text(RECIPE)
    run = tmp_path / "run"
    train = [*SANGO, "train", "--scenario", "cog-simple", "--steps", "200000", "--no-progress"]
    proc = subprocess.Popen(
        [*train, "--out", str(run), "--config", str(cfg)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 180
        while proc.poll() is None:
            csv_file = run / "episodes.csv"
            if csv_file.is_file() and len(csv_file.read_text().splitlines()) > 4:
                break
            if time.monotonic() > deadline:
                pytest.fail("the run logged no episodes in 180 s")
            time.sleep(0.2)
        assert proc.poll() is None, "the run ended before it could be stopped"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted", err
    # Before, no checkpoint was written before checkpoint_every steps: the directory could be
    # neither resumed ("no checkpoint") nor trained into again ("already holds a run").
    assert (run / "checkpoint.zip").is_file()
    # A row past the checkpoint (a run killed between checkpoints logs such rows) is dropped.
    with (run / "episodes.csv").open("a", newline="") as f:
        csv.writer(f).writerow([10**9, "cog-simple", 0, 1, 0, 0, 0, 0, 1.0])
    # One TrainConfig field named now: that one changes, the rest of the run's recipe stays.
    reward_only = tmp_path / "one-field.yaml"
    reward_only.write_text("checkpoint_every: 100000\nreward: {collision_boundary: -22.0}\n")
    r = subprocess.run(
        [*train[:6], "--steps", "3000", "--no-progress", "--resume", str(run),
         "--config", str(reward_only)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    run_json = json.loads((run / "run.json").read_text())
    recorded, reward = run_json["train"], run_json["reward"]
    # The same for the reward: the field named now changes, the run's own others stay.
    assert reward["collision_static"] == -21.0 and reward["collision_boundary"] == -22.0
    # The resumed run trains with the run's own recipe (it used the defaults, and run.json
    # said so: gamma 0.97, 4 envs).
    assert recorded["gamma"] == 0.99 and recorded["n_envs"] == 2
    assert recorded["checkpoint_every"] == 100000
    steps = _timesteps(run)
    assert 10**9 not in steps and steps == sorted(steps), steps


@pytest.mark.parametrize("flag", ["--out", "--resume"])
def test_an_unusable_run_directory_is_one_error_line(tmp_path: Path, flag: str) -> None:
    where = "/dev/null/run" if flag == "--out" else str(tmp_path / "none")
    r = subprocess.run(
        [*SANGO, "train", "--scenario", "cog-simple", "--steps", "100", flag, where],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and where in lines[0], r.stderr
    assert not (tmp_path / "none").exists()  # a resume of nothing made an empty directory


def test_ctrl_c_inside_a_compiled_call_exits_130(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """A SIGINT landing in a numba kernel surfaces as a SystemError caused by the
    KeyboardInterrupt (4 of 5 Ctrl-Cs of `eval --policy predictive` gave a traceback)."""
    from sango_tools.cli import main as cli
    from sango_tools.cli.commands import eval as eval_command

    def run(args: object) -> int:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("returned a result with an exception set") from exc

    monkeypatch.setattr(eval_command, "run", run)
    assert cli.main(["eval", "--scenario", "cog-simple"]) == 130
    assert capsys.readouterr().err.strip() == "error: interrupted"


def test_a_new_output_reads_the_umask_without_setting_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Setting the umask to read it back leaves it 0 for a moment, and a file another thread
    creates then is world-writable: on Linux the mask is read from /proc instead."""
    import os

    from sango_tools.cli.outputs import write_text

    mask = os.umask(0o027)
    calls: list[int] = []
    monkeypatch.setattr(os, "umask", lambda m: calls.append(m) or 0o027)
    try:
        write_text(tmp_path / "new.json", "{}\n")
    finally:
        monkeypatch.undo()
        os.umask(mask)
    assert calls == []
    assert (tmp_path / "new.json").stat().st_mode & 0o777 == 0o640


def test_outputs_append_to_streams_and_new_files_get_the_umask(tmp_path: Path) -> None:
    """/dev/stdout redirected to a file (``>> log``) was replaced by the JSON alone; a new
    --json file was made 0600 (mkstemp's mode)."""
    import os

    from sango_tools.cli.outputs import write_text

    mask = os.umask(0o022)
    try:
        write_text(tmp_path / "new.json", "{}\n")
    finally:
        os.umask(mask)
    assert (tmp_path / "new.json").stat().st_mode & 0o777 == 0o644
    log = tmp_path / "log.txt"
    log.write_text("kept\n")
    code = (
        "from sango_tools.cli.outputs import write_text\n"
        "print('before', flush=True)\n"
        "write_text('/dev/stdout', 'JSON\\n')\n"
        "print('after')\n"
    )
    with log.open("a") as out:
        subprocess.run([sys.executable, "-c", code], stdout=out, check=True, timeout=60)
    assert log.read_text() == "kept\nbefore\nJSON\nafter\n"


def test_a_failed_step_logs_its_first_unexpected_exception_with_the_traceback() -> None:
    from sango_msgs_py.runtime import WarnThrottle

    class Logger:
        def __init__(self) -> None:
            self.lines: list[tuple[str, str]] = []

        def warning(self, text: str) -> None:
            self.lines.append(("warning", text))

        def error(self, text: str) -> None:
            self.lines.append(("error", text))

    log = Logger()
    warn = WarnThrottle(log, period_s=0.0)
    for exc in (ValueError("pose off the map"), AttributeError("no x"), AttributeError("no x")):
        try:
            raise exc
        except Exception as caught:
            warn.failed("decide", "step 5 not decided", caught)
    kinds = [k for k, _ in log.lines]
    assert kinds == ["warning", "error", "warning"], log.lines
    assert "Traceback" in log.lines[1][1] and "raise exc" in log.lines[1][1]
    assert "Traceback" not in log.lines[0][1] + log.lines[2][1]
