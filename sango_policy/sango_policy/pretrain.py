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
from .world import SangoWorld, WorldConfig


def collect_demos(
    scenarios: tuple[str, ...],
    grouping: bool,
    n_steps: int,
    seed: int,
    sim_overrides: dict[str, Any] | None = None,
) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.int64]]:
    """``n_steps`` (observation, demonstrator action) pairs, episodes cycling the scenarios."""
    from .env import scenario_config_with

    rng = np.random.default_rng(seed)
    worlds = [
        SangoWorld(scenario_config_with(s, sim_overrides), WorldConfig(grouping=grouping), seed)
        for s in scenarios
    ]
    agent = WaypointAgent()
    obs_rows: list[dict[str, NDArray[np.float32]]] = []
    actions: list[int] = []
    while len(actions) < n_steps:
        world = worlds[int(rng.integers(len(worlds)))]
        obs = world.reset(int(rng.integers(2**31 - 1)))
        for _ in range(world.sim.config.tau):
            a = agent.act(world.sim)
            obs_rows.append(obs)
            actions.append(a)
            info, _ = world.step(a)
            obs = world.observe()
            if info.reached_goal or info.timeout or len(actions) >= n_steps:
                break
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
