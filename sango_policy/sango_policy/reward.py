"""The SANGO reward (the paper's equation 1), term by term.

Distances are centre-to-centre in metres in the world frame. The progress term measures the
distance to the goal along the static shortest path (a geodesic on the free grid), not in a
straight line: through rooms and corridors a straight-line distance rewards walking into walls
that face the goal, while the geodesic rewards only moves that shorten the real way there (in
an open hall the two agree). Contact (centre distance <=
agent radius + person radius) is a collision and takes the collision term; the proximity terms
apply strictly between contact and their threshold, so d never reaches 0 in them. Proximity
terms sum over people (the paper's per-person ``(i)``). Without grouping, the group terms are 0
and a core member's collision counts as an ordinary person collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from sango_sim.params import param, validate_fields


@dataclass(frozen=True)
class RewardConfig:
    """Weights and thresholds of the reward; defaults from the paper."""

    collision_person: float = param(-30.0, "per person in contact")
    collision_static: float = param(-20.0, "move blocked by a wall or static obstacle")
    collision_boundary: float = param(-20.0, "move blocked by the environment boundary")
    collision_core: float = param(-50.0, "per core member of a group in contact")
    near_boundary: float = param(-15.0, "agent within eta1_m of the environment boundary")
    eta1_m: float = param(0.5, "boundary proximity threshold", low=0.0)
    person_scale: float = param(-20.0, "person proximity: person_scale / d within eta2_m")
    eta2_m: float = param(1.2, "person proximity threshold (centre distance)", low=0.0)
    eta3_m: float = param(
        2.0, "group boundary-member proximity threshold (centre distance)", low=0.0
    )
    group_exp: float = param(3.0, "group proximity: -exp(group_exp / d) within eta3_m", low=0.0)
    zeta: float = param(4.688, "progress: -delta * zeta, delta = change of goal distance")
    timeout: float = param(-2500.0, "at t >= tau without reaching the goal")
    goal: float = param(3000.0, "goal reached")
    step: float = param(-1.0, "every step")

    def __post_init__(self) -> None:
        validate_fields(self, "reward.")


@dataclass(frozen=True)
class RewardTerms:
    """Every term of one step's reward; ``total`` is their sum."""

    collision_person: float = 0.0
    collision_core: float = 0.0
    collision_static: float = 0.0
    collision_boundary: float = 0.0
    near_boundary: float = 0.0
    person_proximity: float = 0.0
    group_proximity: float = 0.0
    progress: float = 0.0
    timeout: float = 0.0
    goal: float = 0.0
    step: float = 0.0

    @property
    def total(self) -> float:
        return float(sum(self.as_dict().values()))

    def as_dict(self) -> dict[str, float]:
        return {f: getattr(self, f) for f in _TERM_NAMES}


_TERM_NAMES = tuple(f.name for f in fields(RewardTerms))


def compute_reward(
    cfg: RewardConfig,
    *,
    people_dist_m: NDArray[np.float64],
    contact_m: float,
    core_mask: NDArray[np.bool_],
    boundary_mask: NDArray[np.bool_],
    blocked: str,
    boundary_dist_m: float,
    dist_to_goal_m: float,
    prev_dist_to_goal_m: float,
    reached_goal: bool,
    timeout: bool,
    grouping: bool,
) -> RewardTerms:
    """One step's reward terms.

    ``people_dist_m``: centre distance to every person; ``core_mask`` / ``boundary_mask``: which
    people are core / boundary members of a current group (ignored without grouping).
    """
    d = np.asarray(people_dist_m, dtype=float)
    touching = d <= contact_m
    core = core_mask & touching if grouping else np.zeros_like(touching)
    n_core = int(core.sum())
    n_plain = int(touching.sum()) - n_core
    near = (d > contact_m) & (d < cfg.eta2_m)
    person_prox = float(np.sum(cfg.person_scale / d[near])) if near.any() else 0.0
    group_prox = 0.0
    if grouping:
        gb = boundary_mask & (d > contact_m) & (d < cfg.eta3_m)
        if gb.any():
            group_prox = -float(np.sum(np.exp(cfg.group_exp / d[gb])))
    delta = dist_to_goal_m - prev_dist_to_goal_m
    return RewardTerms(
        collision_person=cfg.collision_person * n_plain,
        collision_core=cfg.collision_core * n_core,
        collision_static=cfg.collision_static if blocked == "static" else 0.0,
        collision_boundary=cfg.collision_boundary if blocked == "boundary" else 0.0,
        near_boundary=cfg.near_boundary if boundary_dist_m < cfg.eta1_m else 0.0,
        person_proximity=person_prox,
        group_proximity=group_prox,
        progress=-delta * cfg.zeta if math.isfinite(delta) else 0.0,
        timeout=cfg.timeout if timeout else 0.0,
        goal=cfg.goal if reached_goal else 0.0,
        step=cfg.step,
    )
