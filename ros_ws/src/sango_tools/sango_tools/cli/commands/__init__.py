"""One module per ``sango`` subcommand; each exposes ``register(subparsers)``."""

from sango_tools.cli.commands import (
    bench,
    demo,
    eval,
    play,
    plots,
    record,
    render,
    report,
    scenarios,
    topic,
    train,
)

REGISTRY = [
    scenarios.register,
    render.register,
    eval.register,
    train.register,
    plots.register,
    report.register,
    bench.register,
    demo.register,
    record.register,
    play.register,
    topic.register,
]
