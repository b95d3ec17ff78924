"""Behaviour-cloning warm start: PPO starts from a policy that imitates the waypoint baseline.

The paper trains PPO from scratch for 72 hours; on two CPU cores we have minutes. Cloning
the :class:`~sango_policy.agents.baselines.WaypointAgent` (which follows the static path and
stops before contact) gives PPO a policy that already heads for the goal; PPO then optimises
the paper's reward from there. The demonstrator acts on the simulator, the student only sees
its observation, exactly as at deployment.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .agents.baselines import WaypointAgent
from .observation import ObservationConfig
from .world import SangoWorld, WorldConfig


def collect_demos(
    scenarios: tuple[str, ...],
    grouping: bool,
    n_steps: int,
    seed: int,
    sim_overrides: dict[str, Any] | None = None,
    demonstrator: str = "waypoint",
    step_cost: float = 0.25,
    student: Any = None,
    observation: ObservationConfig | None = None,
) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.int64]]:
    """``n_steps`` (observation, demonstrator action) pairs, episodes cycling the scenarios.

    With a ``student`` (an SB3 policy), the student's own action is carried out and the
    demonstrator only labels the states it visits (DAgger); not with ``clairvoyant``, whose
    plans are fixed at the episode's start.

    ``demonstrator``: ``waypoint`` (:class:`WaypointAgent`); ``predictive``
    (:class:`~sango_policy.oracle.PredictiveAgent`: plans around the people in view
    predicted at constant velocity); or ``clairvoyant`` (:func:`~sango_policy.oracle.plan`,
    which knows the people's future). The last two minimise personal-zone discomfort plus
    ``step_cost`` per step and, with ``grouping``, group-zone discomfort too, so each agent
    is shown what its own reward asks for."""
    from .agents.predictive import PredictiveAgent
    from .analysis.clairvoyant import plan
    from .env import scenario_config_with

    if demonstrator not in ("waypoint", "predictive", "clairvoyant"):
        raise ValueError(
            f"demonstrator must be waypoint, predictive or clairvoyant, got {demonstrator!r}"
        )
    if student is not None and demonstrator == "clairvoyant":
        raise ValueError("the clairvoyant demonstrator cannot label a student's states")
    rng = np.random.default_rng(seed)
    cfgs = [scenario_config_with(s, sim_overrides) for s in scenarios]
    wcfg = WorldConfig(grouping=grouping, observation=observation or ObservationConfig())
    worlds = [SangoWorld(c, wcfg, seed) for c in cfgs]
    agent: Any = (
        PredictiveAgent(step_cost=step_cost, groups=grouping)
        if demonstrator == "predictive"
        else WaypointAgent()
    )
    obs_rows: list[dict[str, NDArray[np.float32]]] = []
    actions: list[int] = []
    while len(actions) < n_steps:
        k = int(rng.integers(len(worlds)))
        world, ep_seed = worlds[k], int(rng.integers(2**31 - 1))
        script: tuple[int, ...] | None = None
        if demonstrator == "clairvoyant":
            script = plan(cfgs[k], ep_seed, groups=grouping, step_cost=step_cost).actions
            if not script:
                continue  # the goal cannot be reached within the horizon
        obs = world.reset(ep_seed)
        agent.reset(world.sim)
        for t in range(world.sim.config.tau):
            a = agent.act(world, obs) if script is None else script[t]
            obs_rows.append(obs)
            actions.append(a)
            if student is not None:
                a = int(student.predict(obs, deterministic=True)[0])
            info, _ = world.step(a)
            obs = world.observe()
            if info.reached_goal or info.timeout or len(actions) >= n_steps:
                break
            if script is not None and t + 1 == len(script):
                raise AssertionError(f"clairvoyant plan of seed {ep_seed} did not reach the goal")
    keys = obs_rows[0].keys()
    batch = {k: np.stack([o[k] for o in obs_rows]) for k in keys}
    return batch, np.asarray(actions, dtype=np.int64)


def behaviour_clone(
    model: Any,
    obs: dict[str, NDArray[np.float32]],
    actions: NDArray[np.int64],
    epochs: int = 8,
    batch_size: int = 256,
    seed: int = 0,
) -> float:
    """Maximise the log-likelihood of the demonstrated actions; returns the final accuracy."""
    import torch

    policy = model.policy
    device = policy.device
    rng = np.random.default_rng(seed)
    n = len(actions)
    tobs = {k: torch.as_tensor(v, device=device) for k, v in obs.items()}
    tact = torch.as_tensor(actions, device=device)
    opt = policy.optimizer
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(n)
        for start in range(0, n, batch_size):
            idx = torch.as_tensor(order[start : start + batch_size], device=device)
            _, log_prob, _ = policy.evaluate_actions(
                {k: v[idx] for k, v in tobs.items()}, tact[idx]
            )
            loss = -log_prob.mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        dist = policy.get_distribution(tobs)
        pred = dist.distribution.probs.argmax(dim=1)
    return float((pred == tact).float().mean())
