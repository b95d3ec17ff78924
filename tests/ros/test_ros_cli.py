"""The ``sango`` edge (sango_tools.cli.main): the first screen, usage errors as one line naming
the command's own --help, project errors as one ``error:`` line (exit 2), anything else as a
bug with its traceback (exit 1)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sango_grouping import GroupingError
from sango_msgs_py import MessageError
from sango_policy.errors import PolicyError
from sango_sim.errors import ConfigError
from sango_tools.cli import commands, main
from sango_tools.ros_graph import RosGraphError


def _sango(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sango_tools.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _error_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("error:")]


def test_help_describes_every_command_for_a_user() -> None:
    out = _sango("--help")
    assert out.returncode == 0, out.stderr
    assert "one parser" not in out.stdout and "error edge" not in out.stdout
    assert "commands:" in out.stdout and "examples:" in out.stdout
    listed = {line.split()[0] for line in out.stdout.split("commands:")[1].splitlines()[1:] if
              line.startswith("  ") and not line.startswith("   ")}  # fmt: skip
    parser = main.build_parser()
    names = next(
        a for a in parser._actions if isinstance(a, argparse._SubParsersAction)
    ).choices.keys()
    assert set(names) <= listed, (sorted(names), out.stdout)


@pytest.mark.parametrize(
    "args, needle",
    [
        ((), "no command given"),
        (("nosuch",), "unknown command 'nosuch'"),
        (("--bogus",), "unrecognized arguments: --bogus (see sango --help)"),
        (("eval", "--bogus"), "unrecognized arguments: --bogus (see sango eval --help)"),
        (("eval", "--scenario", "env-1", "--bogus"), "(see sango eval --help)"),
        (("topic", "list", "--bogus"), "(see sango topic list --help)"),
        (("bench",), "the following arguments are required: {"),
        (("topic",), "(see sango topic --help)"),
        (("eval", "--scenario", "nope"), "unknown scenario 'nope'"),
    ],
)
def test_usage_and_user_errors_are_one_error_line_exit_2(
    args: tuple[str, ...], needle: str
) -> None:
    out = _sango(*args)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert len(_error_lines(out.stderr)) == 1 and needle in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and "sango sango" not in out.stderr


def _run_with(exc: BaseException, argv: list[str] | None = None) -> int:
    def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
        p = sub.add_parser("boom", help="raise")

        def run(_: argparse.Namespace) -> int:
            raise exc

        p.set_defaults(run=run)

    commands.REGISTRY.append(register)
    try:
        return main.main(argv or ["boom"])
    finally:
        commands.REGISTRY.remove(register)


@pytest.mark.parametrize(
    "exc",
    [
        ConfigError("people.n_dynamic must be >= 0"),
        GroupingError("eps_m must be > 0"),
        PolicyError("m.zip: not a model"),
        MessageError("scan: 1 of 360 ranges are NaN"),
        main.UsageError("--out x: directory does not exist"),
        RosGraphError("sim_node exited with status 1:\nthe end of its log"),
    ],
)
def test_project_errors_are_user_errors(
    exc: BaseException, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _run_with(exc) == 2
    err = capsys.readouterr().err
    assert _error_lines(err) == [f"error: {str(exc).splitlines()[0]}"], err


@pytest.mark.parametrize("exc", [ValueError("a bug"), KeyError("k"), FileNotFoundError("f")])
def test_anything_else_is_a_bug_with_its_traceback(exc: BaseException) -> None:
    with pytest.raises(type(exc)):
        _run_with(exc)


def test_a_bug_exits_1_with_a_traceback() -> None:
    code = (
        "import sys\n"
        "from sango_tools.cli import commands, main\n"
        "def register(sub):\n"
        "    p = sub.add_parser('boom')\n"
        "    p.set_defaults(run=lambda a: 1 / 0)\n"
        "commands.REGISTRY.append(register)\n"
        "sys.exit(main.main(['boom']))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "Traceback" in out.stderr and "ZeroDivisionError" in out.stderr


def _bad_outputs(tmp: Path) -> list[tuple[tuple[str, ...], dict[str, str], str]]:
    """(argv, extra environment, the flag or value the one error line must name)."""
    a_dir, a_file = tmp / "adir", tmp / "afile"
    a_dir.mkdir()
    a_file.write_text("x")
    (tmp / "list.json").write_text("[1, 2]")
    (tmp / "obj.json").write_text('{"a": 1}')
    ev = ("eval", "--scenario", "cog-simple", "--episodes", "1", "--policy", "greedy")
    rd = ("render", "--scenario", "cog-simple", "--policy", "greedy")
    return [
        ((*ev, "--json", str(a_dir)), {}, "--json"),
        ((*ev, "--json", "/proc/sango-test.json"), {}, "--json"),
        ((*ev, "--trajectories", str(a_dir)), {}, "--trajectories"),
        ((*ev, "--seed", "-1"), {}, "--seed"),
        ((*rd, "--out", str(tmp / "d.gif"), "--max-steps", "0"), {}, "--max-steps"),
        ((*rd, "--out", str(tmp / "x.gif"), "--seed", "-1"), {}, "--seed"),
        (("train", "--scenario", ",", "--steps", "10", "--out", str(tmp / "r")), {}, "--scenario"),
        (("train", "--scenario", "cog-simple", "--out", str(a_file)), {}, "--out"),
        (("train", "--scenario", "cog-simple", "--seed", "-2", "--out", str(tmp / "r")), {},
         "--seed"),
        (("bench", "sim", "--steps", "10", "--json", str(tmp / "nodir" / "x.json")), {}, "--json"),
        (("report", str(tmp / "list.json")), {}, "list.json: not an eval JSON"),
        (("report", str(tmp / "obj.json")), {}, "obj.json: not an eval JSON"),
        (("plots", "--logs", str(tmp), "--out", str(a_file)), {}, "--out"),
        (("topic", "list", "--wait-s", "-1"), {}, "--wait-s"),
        (("topic", "list", "--wait-s", "1"), {"ROS_DOMAIN_ID": "abc"}, "ROS_DOMAIN_ID"),
        (("record", "--out", str(tmp / "bag"), "--duration-s", "1"), {"ROS_DOMAIN_ID": "abc"},
         "ROS_DOMAIN_ID"),
        (("demo", "--episodes", "1", "--json", str(a_dir)), {}, "--json"),
        (("demo", "--episodes", "1", "--seed", "-1"), {}, "--seed"),
        (("demo", "--episodes", "1", "--timeout-s", "-5"), {}, "--timeout-s"),
    ]  # fmt: skip


def test_bad_outputs_and_values_are_refused_before_any_work(tmp_path: Path) -> None:
    """A path that cannot be written, a negative seed, a count of nothing: one error line
    naming it, exit 2, before the command runs (an eval's result is not computed and then
    lost), and no file left behind."""
    before = None
    for argv, env, needle in _bad_outputs(tmp_path):
        if before is None:
            before = sorted(p.name for p in tmp_path.rglob("*"))
        out = subprocess.run(
            [sys.executable, "-m", "sango_tools.cli.main", *argv],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", **env},
        )
        assert out.returncode == 2, (argv, out.stdout, out.stderr)
        lines = _error_lines(out.stderr)
        assert len(lines) == 1 and needle in lines[0], (argv, out.stderr)
        assert "Traceback" not in out.stderr, (argv, out.stderr)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_no_output_overwrites_a_file_sango_ships(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without ``--policy``, eval reads the shipped model; ``--json`` naming that model (or a
    blueprint, through a symlink too) is refused before any work, and the file is kept. The
    shipped files are copies here, so a regression cannot overwrite the checkout's."""
    import shutil

    import sango_policy.models
    import sango_sim.worlds.blueprint as blueprints

    models, prints = tmp_path / "models", tmp_path / "blueprints"
    shutil.copytree(sango_policy.models.models_dir(), models)
    shutil.copytree(blueprints.shipped_blueprint("world-1").parent, prints)
    monkeypatch.setattr(sango_policy.models, "models_dir", lambda: models)
    monkeypatch.setattr(blueprints, "shipped_blueprint", lambda name: prints / f"{name}.png")
    model, blueprint = models / "mosang-eval-grouping.zip", prints / "world-2.png"
    link, gif = tmp_path / "looks-new.json", tmp_path / "frames.gif"
    link.symlink_to(model)
    gif.symlink_to(blueprint)
    ev = ("eval", "--scenario", "env-1", "--episodes", "1")
    cases = [
        ((*ev, "--json", str(model)), model),
        ((*ev, "--json", str(link)), model),
        ((*ev, "--trajectories", str(model)), model),
        (("render", "--scenario", "env-2", "--policy", "greedy", "--out", str(gif)), blueprint),
    ]
    for argv, shipped in cases:
        before = shipped.read_bytes()
        assert main.main(list(argv)) == 2, argv
        lines = _error_lines(capsys.readouterr().err)
        assert len(lines) == 1 and "shipped" in lines[0] and argv[-1] in lines[0], lines
        assert shipped.read_bytes() == before


def test_an_output_file_check_leaves_files_as_they_were(tmp_path: Path) -> None:
    from sango_tools.cli.checks import output_file

    new, old = tmp_path / "new.json", tmp_path / "old.json"
    old.write_text("kept")
    output_file(str(new), "--json")
    output_file(str(old), "--json")
    assert not new.exists() and old.read_text() == "kept"
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "target.json")  # dangling: a write would create its target
    output_file(str(link), "--json")
    assert link.is_symlink() and not (tmp_path / "target.json").exists()
