"""``sango``: one parser, one error edge. User errors print one ``error:`` line, exit 2."""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Callable, Sequence

from sango_sim.errors import SimError
from sango_tools.cli.errors import UsageError

__all__ = ["UsageError", "main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"error: {message} (see sango {self.prog.split()[-1]} --help)\n")
        raise SystemExit(2)


def _user_errors() -> tuple[type[BaseException], ...]:
    errs: list[type[BaseException]] = [SimError, UsageError, ValueError, FileNotFoundError]
    try:
        from sango_grouping import GroupingError

        errs.append(GroupingError)
    except ImportError:  # pragma: no cover - grouping is part of the install
        pass
    try:
        from sango_policy.errors import PolicyError

        errs.append(PolicyError)
    except ImportError:
        pass
    return tuple(errs)


def build_parser() -> argparse.ArgumentParser:
    from sango_tools.cli import commands

    parser = _Parser(prog="sango", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for register in commands.REGISTRY:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return int(run(args) or 0)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except _user_errors() as exc:
        if args.debug:
            traceback.print_exc()
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"error: {msg}\n")
        return 2


if __name__ == "__main__":
    sys.exit(main())
