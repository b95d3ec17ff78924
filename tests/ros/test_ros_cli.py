"""The ``sango`` edge (sango_tools.cli.main): the first screen, usage errors as one line naming
the command's own --help, project errors as one ``error:`` line (exit 2), anything else as a
bug with its traceback (exit 1)."""

from __future__ import annotations

import argparse
import subprocess
import sys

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
