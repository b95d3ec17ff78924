"""Behaviour-cloning warm start: PPO starts from a policy that imitates the waypoint baseline.

The paper trains PPO from scratch for 72 hours; on two CPU cores we have minutes. Cloning
the :class:`~sango_policy.agents.baselines.WaypointAgent` (which follows the static path and
stops before contact) gives PPO a policy that already heads for the goal; PPO then optimises
the paper's reward from there. The demonstrator acts on the simulator, the student only sees
its observation, exactly as at deployment.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .agents.baselines import WaypointAgent
from .observation import ObservationConfig
from .world import SangoWorld, WorldConfig


@dataclass
class _Episode:
    """One demonstration episode in progress on one of the lockstep worlds."""

    scenario: int
    world: SangoWorld
    agent: Any
    script: tuple[int, ...] | None
    obs: list[dict[str, NDArray[np.float32]]] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    t: int = 0
    done: bool = False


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
    lockstep: int = 8,
) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.int64]]:
    """``n_steps`` (observation, demonstrator action) pairs, episodes cycling the scenarios.

    With a ``student`` (an SB3 policy), the student's own action is carried out and the
    demonstrator only labels the states it visits (DAgger); not with ``clairvoyant``, whose
    plans are fixed at the episode's start.

    ``demonstrator``: ``waypoint`` (:class:`WaypointAgent`); ``predictive``
    (:class:`~sango_policy.agents.predictive.PredictiveAgent`: plans around the people in view
    predicted at constant velocity); or ``clairvoyant``
    (:func:`~sango_policy.analysis.clairvoyant.plan`, which knows the people's future). The
    last two minimise personal-zone discomfort plus ``step_cost`` per step and, with
    ``grouping``, group-zone discomfort too, so each agent is shown what its own reward asks
    for.

    Episodes (scenario, seed) are drawn one after another from ``seed``'s generator and their
    rows are kept in that order up to ``n_steps``; ``lockstep`` of them run side by side on
    their own worlds, observed together by one compiled call (``build_observations``). Each
    episode depends only on its scenario and seed, so the pairs are the same for any
    ``lockstep`` (tests check 1 against 8); at most ``lockstep - 1`` episodes past the last
    one kept are run for nothing."""
    from .agents.predictive import PredictiveAgent
    from .analysis.clairvoyant import plan
    from .env import scenario_config_with
    from .observation import build_observations

    if demonstrator not in ("waypoint", "predictive", "clairvoyant"):
        raise ValueError(
            f"demonstrator must be waypoint, predictive or clairvoyant, got {demonstrator!r}"
        )
    if student is not None and demonstrator == "clairvoyant":
        raise ValueError("the clairvoyant demonstrator cannot label a student's states")
    if lockstep < 1:
        raise ValueError(f"lockstep must be >= 1, got {lockstep}")
    rng = np.random.default_rng(seed)
    cfgs = [scenario_config_with(s, sim_overrides) for s in scenarios]
    wcfg = WorldConfig(grouping=grouping, observation=observation or ObservationConfig())
    idle: list[list[SangoWorld]] = [[] for _ in cfgs]  # finished worlds, per scenario

    def start() -> _Episode | None:
        k = int(rng.integers(len(cfgs)))
        ep_seed = int(rng.integers(2**31 - 1))
        script: tuple[int, ...] | None = None
        if demonstrator == "clairvoyant":
            script = plan(cfgs[k], ep_seed, groups=grouping, step_cost=step_cost).actions
            if not script:
                return None  # the goal cannot be reached within the horizon
        world = idle[k].pop() if idle[k] else SangoWorld(cfgs[k], wcfg, seed)
        world.begin(ep_seed)
        agent: Any = (
            PredictiveAgent(step_cost=step_cost, groups=grouping)
            if demonstrator == "predictive"
            else WaypointAgent()
        )
        agent.reset(world.sim)
        return _Episode(k, world, agent, script)

    episodes: list[_Episode] = []  # in draw order
    running: list[_Episode] = []
    queued = 0  # rows the drawn episodes hold or are sure to hold (every step taken adds one)
    first = kept = 0  # episodes[:first] are finished and hold ``kept`` rows
    while True:
        while len(running) < lockstep and queued < n_steps:
            ep = start()
            if ep is not None:
                episodes.append(ep)
                running.append(ep)
                queued += 1
        if not running:
            break
        obs = build_observations(
            [e.world.observation_input() for e in running], wcfg.observation, grouping
        )
        for j, ep in enumerate(running):
            o = {key: v[j] for key, v in obs.items()}
            a = ep.agent.act(ep.world, o) if ep.script is None else ep.script[ep.t]
            ep.obs.append(o)
            ep.actions.append(a)
            if student is not None:
                a = int(student.predict(o, deterministic=True)[0])
            info, _ = ep.world.step(a)
            ep.t += 1
            if info.reached_goal or info.timeout:
                ep.done = True
            elif ep.script is not None and ep.t == len(ep.script):
                raise AssertionError("clairvoyant plan did not reach the goal")
            else:
                queued += 1
        # Rows past n_steps in draw order are never kept: the episode that fills n_steps and
        # every later one stop at once.
        while first < len(episodes):
            ep = episodes[first]
            if kept + len(ep.actions) >= n_steps:
                for late in episodes[first:]:
                    late.done = True
            if not ep.done:
                break
            kept += len(ep.actions)
            first += 1
        for ep in running:
            if ep.done:
                idle[ep.scenario].append(ep.world)
        running = [e for e in running if not e.done]
    obs_rows = [o for ep in episodes for o in ep.obs][:n_steps]
    actions = [a for ep in episodes for a in ep.actions][:n_steps]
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
