"""``sango``: the command line. :func:`main` parses, runs one command, and is the one place
errors are handled: a project error (the packages' own error classes, :func:`user_errors`:
something the user can fix) prints one ``error:`` line and exits 2; any other exception is a
bug and propagates with its traceback (exit 1). Usage errors also exit 2 with one line."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import Any

from sango_tools.cli.errors import UsageError

__all__ = ["UsageError", "main", "user_errors"]

DESCRIPTION = """\
SANGO: socially aware robot navigation among groups of people. Simulate crowds in MOSANG
and COG worlds, train and evaluate navigation policies that see groups, and run them as
ROS 2 nodes."""

EPILOG = """\
examples:
  sango scenarios                               the worlds to choose from
  sango eval --scenario env-1 --episodes 10     metrics of the shipped policy
  sango render --scenario env-2 --out ep.gif    one episode as an animation
  sango demo --episodes 3                       the three ROS 2 nodes, headless
  sango topic list -t                           topics of a running graph

'sango COMMAND --help' shows a command's options."""

_PROG = "_sango_prog"  # namespace attribute: the prog of the (sub)parser that parsed last


class _Parser(argparse.ArgumentParser):
    """Usage errors as one ``error:`` line naming the command's own ``--help``."""

    _seen: list[str]

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: Any = None
    ) -> tuple[argparse.Namespace, list[str]]:
        self._seen = list(sys.argv[1:] if args is None else args)
        if namespace is None:
            namespace = argparse.Namespace()
        setattr(namespace, _PROG, self.prog)  # a subcommand's parser overwrites it later
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> None:  # type: ignore[override]
        # A misspelt flag often shows up first as a missing required one: name the flag.
        unknown = self.unknown_options()
        if unknown and "required" in message:
            message = f"unrecognized arguments: {' '.join(unknown)}"
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                bad = f"argument {action.metavar}: invalid choice: "
                if message.startswith(bad):
                    message = "unknown command " + message[len(bad) :]
        sys.stderr.write(f"error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)

    def unknown_options(self) -> list[str]:
        """The ``-x``/``--xyz`` words this parser saw that are none of its options."""
        out = []
        for word in getattr(self, "_seen", []):
            if word == "--":
                break
            if not word.startswith("-") or word == "-" or _is_number(word):
                continue
            flag = word.split("=", 1)[0]
            known = self._option_string_actions
            if flag in known or (
                flag.startswith("--") and sum(o.startswith(flag) for o in known) == 1
            ):
                continue
            out.append(word)
        return out


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def user_errors() -> tuple[type[BaseException], ...]:
    """The project's error classes: each reports something the user can fix (a bad value,
    file, model or graph), never a bug. Imported when an exception is being handled, so a
    command that succeeds does not pay for the imports."""
    from sango_grouping import GroupingError
    from sango_msgs_py import MessageError
    from sango_policy.errors import PolicyError
    from sango_sim.errors import SimError
    from sango_tools.ros_graph import RosGraphError

    return (SimError, GroupingError, PolicyError, MessageError, RosGraphError, UsageError)


class _Help(argparse.RawDescriptionHelpFormatter):
    """The top-level help: one line per command, no ``COMMAND`` line above them."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=18)

    def _iter_indented_subactions(self, action: argparse.Action) -> Any:
        if isinstance(action, argparse._SubParsersAction):
            yield from action._get_subactions()  # the commands at the options' indent

    def _format_action(self, action: argparse.Action) -> str:
        text = super()._format_action(action)
        if isinstance(action, argparse._SubParsersAction):
            text = text.split("\n", 1)[1]
        return text


def _name_subcommands(parser: argparse.ArgumentParser) -> None:
    """Give every nested subcommand list a metavar ``{a,b,c}``, so a missing one is named by
    its choices in the error, not by its ``dest``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            if action.metavar is None:
                action.metavar = "{" + ",".join(action.choices) + "}"
            for child in action.choices.values():
                _name_subcommands(child)


def build_parser() -> argparse.ArgumentParser:
    from sango_tools.cli import commands

    parser = _Parser(prog="sango", description=DESCRIPTION, epilog=EPILOG, formatter_class=_Help)
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors too")
    sub = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser, title="commands", metavar="COMMAND"
    )
    parser._action_groups.insert(0, parser._action_groups.pop())  # commands first
    for register in commands.REGISTRY:
        register(sub)
    _name_subcommands(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The ``sango`` program (``argv``: the command line without the program, default
    ``sys.argv[1:]``); returns the exit status."""
    try:
        return _main(argv)
    finally:
        if argv is None and threading.current_thread() is threading.main_thread():
            # The command's work is done (a bag closed, a file written): a Ctrl-C from now on
            # ends the process at once, not with a KeyboardInterrupt traceback from the
            # interpreter's exit handlers.
            signal.signal(signal.SIGINT, signal.SIG_DFL)


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()  # imports every command's module: seconds on a cold start
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    if not [a for a in argv if a != "--debug"]:
        sys.stderr.write(parser.format_help() + "\nerror: no command given\n")
        return 2
    args, extra = parser.parse_known_args(argv)
    if extra:
        _Parser(prog=getattr(args, _PROG)).error(f"unrecognized arguments: {' '.join(extra)}")
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return int(run(args) or 0)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except user_errors() as exc:
        if args.debug:
            traceback.print_exc()
        first, *rest = str(exc).splitlines() or [type(exc).__name__]
        # One error: line; a message's further lines (a node's log tail) follow indented.
        sys.stderr.write("".join([f"error: {first}\n", *(f"  {r}\n" for r in rest[:20])]))
        return 2
    except Exception as exc:
        from sango_sim.errors import interrupted

        if not interrupted(exc):
            raise
        # Ctrl-C inside a compiled kernel: CPython reports a SystemError caused by it.
        sys.stderr.write("error: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
