"""Greedy: the king move best aligned with the waypoint whose scan cone is clear.

One algorithm under one name: :class:`GreedyAgent` (evaluation, rendering, ``--policy
greedy``) and the policy node's ``policy:=greedy`` fallback both call :func:`greedy_move` on
an :class:`ObservationInput` (``sango_policy.world.observation_input`` in evaluation, the
topics' in the node), the state the observation is built from.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from sango_sim.actions import KING_MOVES, STAY
from sango_sim.simulator import Simulator

from ..observation import ObservationInput
from .protocol import Observation

if TYPE_CHECKING:
    from ..world import SangoWorld

CLEARANCE_M = 0.6
"""Free range a move's scan cone needs (the policy node's ``greedy_clearance_m`` default)."""


def greedy_move(
    inp: ObservationInput,
    range_max_m: float,
    clearance_m: float,
    cone_rad: float = math.radians(10),
) -> int:
    """The fallback policy: the king move best aligned with the waypoint whose scan cone is
    clear for ``clearance_m``; STAY when none is.

    The policy node's fallback (``policy:=greedy``) when no trained model is available.
    """
    a = np.asarray(inp.agent_xy, dtype=float)
    target = np.asarray(inp.waypoint_xy, dtype=float) - a
    if float(np.hypot(*target)) < 1e-9:
        target = np.asarray(inp.goal_xy, dtype=float) - a
    if float(np.hypot(*target)) < 1e-9:
        return STAY
    dirs = KING_MOVES[:8].astype(float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    order = np.argsort(-(dirs @ (target / np.hypot(*target))), kind="stable")
    scan = np.asarray(inp.scan, dtype=float)
    scan = np.where(np.isfinite(scan), scan, range_max_m)
    n = len(scan)
    inc = 2 * math.pi / n
    beam_angles = inp.scan_angle_min + np.arange(n) * inc
    for k in order[:3]:  # never turn more than 90 degrees away from the waypoint
        ang = math.atan2(dirs[k, 1], dirs[k, 0])
        diff = np.abs((beam_angles - ang + math.pi) % (2 * math.pi) - math.pi)
        if scan[diff <= cone_rad].min(initial=range_max_m) > clearance_m:
            return int(k)
    return STAY


class GreedyAgent:
    """:func:`greedy_move` on the simulator's observation input (what the node would see)."""

    name = "greedy"
    observation = None

    def __init__(self, clearance_m: float = CLEARANCE_M) -> None:
        self.clearance_m = clearance_m

    def reset(self, sim: Simulator) -> None:
        pass

    def act(self, world: SangoWorld, obs: Observation | None = None) -> int:
        from ..world import observation_input

        inp = observation_input(world.sim, world.groups)
        return greedy_move(inp, world.sim.config.lidar.range_m, self.clearance_m)
