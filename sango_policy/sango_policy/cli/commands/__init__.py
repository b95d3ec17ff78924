"""One module per ``sango`` subcommand; each exposes ``register(subparsers)``."""

from . import bench, eval, plots, render, report, scenarios, train

REGISTRY = [
    scenarios.register,
    render.register,
    eval.register,
    train.register,
    plots.register,
    report.register,
    bench.register,
]
