"""Configuration of people grouping, and the package's user-facing error type."""

import math
import numbers
from dataclasses import dataclass

from sango_sim.params import param

BACKENDS = ("fast", "sklearn")
"""DBSCAN implementations a `GroupingConfig` may name."""


class GroupingError(ValueError):
    """Invalid grouping configuration or input; a `ValueError`, so callers may catch either."""


@dataclass(frozen=True)
class GroupingConfig:
    """How people near the agent are grouped with DBSCAN and how long groups are remembered.

    The ranges in the fields' metadata are what ROS parameter descriptors advertise (and
    rclpy enforces); ``__post_init__`` checks the same for every other way a config is
    built."""

    vicinity_m: float = param(
        7.0,
        "only people within this distance of the agent are grouped (the paper: 6-8 m)",
        low=0.0,
        low_open=True,
    )
    eps_m: float = param(
        1.5,
        "DBSCAN neighbourhood radius; conversational distance is about 1-1.5 m",
        low=0.0,
        low_open=True,
    )
    min_samples: int = param(
        3,
        "a group core needs this many people within eps_m, the person itself included",
        low=1,
    )
    use_velocity: bool = param(
        False,
        "cluster on (x, y, w*vx, w*vy), w = velocity_weight_s, so people walking together "
        "group and people crossing each other do not",
    )
    velocity_weight_s: float = param(
        1.0,
        "with use_velocity: 1 m/s of velocity difference counts like this many metres of "
        "separation",
        low=0.0,
    )
    forget_after_s: float = param(
        2.0,
        "a group not seen for longer than this (sim time) is removed from memory",
        low=0.0,
    )
    match_distance_m: float = param(
        1.5,
        "largest centroid distance for matching a cluster to a previous group when they "
        "share no member",
        low=0.0,
    )
    backend: str = param(
        "fast",
        "DBSCAN implementation: fast (numpy/scipy) or sklearn (the reference)",
        choices=BACKENDS,
    )

    def __post_init__(self) -> None:
        _require_positive("vicinity_m", self.vicinity_m)
        _require_positive("eps_m", self.eps_m)
        if isinstance(self.min_samples, bool) or not isinstance(
            self.min_samples, numbers.Integral
        ):
            raise GroupingError(f"min_samples must be an int, got {self.min_samples!r}")
        if self.min_samples < 1:
            raise GroupingError(f"min_samples must be >= 1, got {self.min_samples}")
        if not isinstance(self.use_velocity, bool):
            raise GroupingError(f"use_velocity must be a bool, got {self.use_velocity!r}")
        _require_non_negative("velocity_weight_s", self.velocity_weight_s)
        _require_non_negative("forget_after_s", self.forget_after_s)
        _require_non_negative("match_distance_m", self.match_distance_m)
        if self.backend not in BACKENDS:
            raise GroupingError(f"backend must be one of {BACKENDS}, got {self.backend!r}")


def _require_positive(name: str, value: float) -> None:
    if not _is_finite_number(value) or value <= 0:
        raise GroupingError(f"{name} must be > 0, got {value!r}")


def _require_non_negative(name: str, value: float) -> None:
    if not _is_finite_number(value) or value < 0:
        raise GroupingError(f"{name} must be >= 0, got {value!r}")


def _is_finite_number(value: object) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )
