"""Each reward term against the paper's table."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sango_policy.reward import RewardConfig, compute_reward

CFG = RewardConfig()


def terms(d, core=None, boundary=None, grouping=True, **kw):
    d = np.asarray(d, dtype=float)
    base = dict(
        contact_m=0.6,
        blocked="none",
        boundary_dist_m=5.0,
        dist_to_goal_m=10.0,
        prev_dist_to_goal_m=10.0,
        reached_goal=False,
        timeout=False,
    )
    base.update(kw)
    core = np.zeros(len(d), bool) if core is None else np.asarray(core, dtype=bool)
    boundary = np.zeros(len(d), bool) if boundary is None else np.asarray(boundary, dtype=bool)
    return compute_reward(
        CFG, people_dist_m=d, core_mask=core, boundary_mask=boundary, grouping=grouping, **base
    )


def test_collisions() -> None:
    t = terms([0.5, 0.3, 5.0], core=[False, True, False])
    assert t.collision_person == -30 and t.collision_core == -50
    t = terms([0.3], core=[True], grouping=False)
    assert t.collision_person == -30 and t.collision_core == 0
    assert terms([], blocked="static").collision_static == -20
    assert terms([], blocked="boundary").collision_boundary == -20
    assert terms([], boundary_dist_m=0.2).near_boundary == -15


def test_proximity_sums_over_people() -> None:
    t = terms([1.0, 0.8, 3.0])
    assert t.person_proximity == pytest.approx(-20 / 1.0 - 20 / 0.8)
    t = terms([1.0, 1.5], boundary=[True, True])
    assert t.group_proximity == pytest.approx(-math.exp(3 / 1.0) - math.exp(3 / 1.5))
    assert terms([1.0], boundary=[True], grouping=False).group_proximity == 0.0


def test_progress_goal_timeout_step() -> None:
    t = terms([], dist_to_goal_m=9.0, prev_dist_to_goal_m=10.0)
    assert t.progress == pytest.approx(4.688)
    assert terms([], reached_goal=True).goal == 3000
    assert terms([], timeout=True).timeout == -2500
    assert terms([]).step == -1


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.0, 20.0), max_size=30))
def test_terms_finite_and_contact_guarded(ds) -> None:
    t = terms(ds, boundary=[True] * len(ds))
    assert all(math.isfinite(v) for v in t.as_dict().values())
    n_touch = sum(d <= 0.6 for d in ds)
    assert t.collision_person == -30 * n_touch


def test_social_zone_terms_price_the_metric_depths() -> None:
    from sango_policy.reward import reward_preset

    social = reward_preset("social")
    kw = dict(
        people_dist_m=np.array([0.6, 1.2, 3.0]),  # at 0.6 m: depth 0.5; at 1.2 m and beyond: 0
        contact_m=0.5,
        core_mask=np.zeros(3, bool),
        boundary_mask=np.zeros(3, bool),
        blocked="none",
        boundary_dist_m=5.0,
        dist_to_goal_m=9.5,
        prev_dist_to_goal_m=10.0,
        reached_goal=False,
        timeout=False,
        group_dist_m=np.array([0.0, 0.75, 2.0]),  # group-zone depths 1, 0.5, 0
    )
    t = compute_reward(social, grouping=True, **kw)
    assert t.personal_zone == pytest.approx(social.personal_zone * 0.5)
    assert t.group_zone == pytest.approx(social.group_zone * 1.5)
    assert t.progress == pytest.approx(0.5 * social.zeta)
    assert compute_reward(social, grouping=False, **kw).group_zone == 0.0
    paper = compute_reward(RewardConfig(), grouping=True, **kw)
    assert paper.personal_zone == 0.0 and paper.group_zone == 0.0
    assert social.contact_ends and not RewardConfig().contact_ends
    with pytest.raises(ValueError, match="unknown reward preset"):
        reward_preset("nope")


def test_zone_radii_must_be_positive() -> None:
    with pytest.raises(ValueError, match=r"reward\.personal_zone_m"):
        RewardConfig(personal_zone_m=0.0)
