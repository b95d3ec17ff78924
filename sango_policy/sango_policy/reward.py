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

Two presets (:data:`REWARD_PRESETS`): ``paper`` is equation 1 as published (the dataclass
defaults); ``social`` is the training objective of the shipped models. It adds two zone terms
that price the discomfort metric's depths (docs/METRICS.md: personal zone 1.2 m, group zone
1.5 m around the hull), ends a training episode at contact with a person (as CrowdNav,
CrowdNav++ and Arena-Rosnav do), and pays progress and time at a rate that makes stalling
cost (at gamma 0.97 a timeout 300 steps away is worth nothing today). Why these weights:
docs/results/objective.py and docs/SOCIAL.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sango_sim.errors import ConfigError
from sango_sim.params import param, validate_fields

from .metrics import reward_person_sums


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
    personal_zone: float = param(
        0.0, "per step: personal_zone * sum_i max(0, 1 - d_i / personal_zone_m) (0 = off)"
    )
    personal_zone_m: float = param(
        1.2, "personal zone radius (centre distance)", low=0.0, low_open=True
    )
    group_zone: float = param(
        0.0,
        "per step, grouping only: group_zone * sum_j max(0, 1 - g_j / group_zone_m), g_j the "
        "distance to visible group j's hull (0 = off)",
    )
    group_zone_m: float = param(
        1.5, "group zone width around a group's hull", low=0.0, low_open=True
    )
    contact_ends: bool = param(
        False,
        "contact with a person ends a training episode (terminated); evaluation never ends "
        "an episode early",
    )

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
    personal_zone: float = 0.0
    group_zone: float = 0.0

    @property
    def total(self) -> float:
        return float(sum(self.as_dict().values()))

    def as_dict(self) -> dict[str, float]:
        # A frozen dataclass's __dict__ holds its fields and nothing else, in field order
        # (__init__ sets them in that order and no other attribute can be set): copying it
        # is the {field: value} dict, several times faster than getattr per field.
        return dict(self.__dict__)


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
    group_dist_m: NDArray[np.float64] | None = None,
) -> RewardTerms:
    """One step's reward terms.

    ``people_dist_m``: centre distance to every person; ``core_mask`` / ``boundary_mask``: which
    people are core / boundary members of a current group (ignored without grouping);
    ``group_dist_m``: distance to each visible group's hull (0 inside; the group-zone term).
    """
    d = np.ascontiguousarray(people_dist_m, dtype=np.float64)
    core = boundary = _NO_PEOPLE
    if grouping:
        core, boundary = _per_person(core_mask, d), _per_person(boundary_mask, d)
    g = _NO_GROUPS
    if grouping and cfg.group_zone and group_dist_m is not None and len(group_dist_m):
        g = np.ascontiguousarray(group_dist_m, dtype=np.float64)
    # One compiled pass over the people (and groups) gives every count and sum below, each
    # the same bits as its numpy expression (see reward_person_sums):
    #   touching = d <= contact_m; n_core = (core & touching).sum()
    #   near = (contact_m < d < eta2_m); person_prox = np.sum(person_scale / d[near])
    #   personal = np.sum(np.maximum(0, 1 - d / personal_zone_m)), likewise the group zone
    n_touch, n_core, n_near, near_sum, n_group, depth_sum, group_depth_sum = reward_person_sums(
        d,
        g,
        core,
        boundary,
        bool(grouping),
        float(contact_m),
        float(cfg.eta2_m),
        float(cfg.eta3_m),
        float(cfg.person_scale),
        float(cfg.personal_zone_m),
        float(cfg.group_zone_m),
    )
    n_plain = n_touch - n_core
    person_prox = near_sum if n_near else 0.0
    group_prox = 0.0
    if n_group:  # boundary members between contact and eta3 (grouping only)
        gb = boundary & (d > contact_m) & (d < cfg.eta3_m)
        group_prox = -float(np.sum(np.exp(cfg.group_exp / d[gb])))
    delta = dist_to_goal_m - prev_dist_to_goal_m
    personal = 0.0
    if cfg.personal_zone and len(d):
        personal = cfg.personal_zone * depth_sum
    group_zone = 0.0
    if len(g):
        group_zone = cfg.group_zone * group_depth_sum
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
        personal_zone=personal,
        group_zone=group_zone,
    )


_NO_PEOPLE = np.zeros(0, dtype=np.bool_)
_NO_GROUPS = np.zeros(0, dtype=np.float64)


def _per_person(mask: NDArray[np.bool_], d: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``mask`` as a contiguous bool vector of ``d``'s length (broadcast as ``mask & d``
    would be; a mask that does not fit raises as that would)."""
    m = np.asarray(mask, dtype=np.bool_)
    if m.shape != d.shape:
        m = np.broadcast_to(m, d.shape)
    return np.ascontiguousarray(m)


SOCIAL = RewardConfig(
    collision_person=-1000.0,
    collision_core=-1000.0,
    personal_zone=-150.0,
    group_zone=-3000.0,
    zeta=200.0,
    step=-10.0,
    contact_ends=True,
)
REWARD_PRESETS: dict[str, RewardConfig] = {"paper": RewardConfig(), "social": SOCIAL}
"""Named rewards: ``paper`` (equation 1 as published) and ``social`` (the shipped models')."""


def reward_preset(name: str) -> RewardConfig:
    """The preset ``name``; an unknown name is a ConfigError listing the valid ones."""
    if name not in REWARD_PRESETS:
        raise ConfigError(f"unknown reward preset {name!r} (valid: {', '.join(REWARD_PRESETS)})")
    return REWARD_PRESETS[name]
