"""One module per ``sango`` subcommand; each exposes ``register(subparsers)``."""

from . import bench, eval, plots, render, scenarios, train

REGISTRY = [
    scenarios.register,
    render.register,
    eval.register,
    train.register,
    plots.register,
    bench.register,
]
