"""Behaviour-cloning warm start: PPO starts from a policy that imitates the waypoint baseline.

The paper trains PPO from scratch for 72 hours; on two CPU cores we have minutes. Cloning
the :class:`~sango_policy.agents.baselines.WaypointAgent` (which follows the static path and
stops before contact) gives PPO a policy that already heads for the goal; PPO then optimises
the paper's reward from there. The demonstrator acts on the simulator, the student only sees
its observation, exactly as at deployment.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .agents.baselines import WaypointAgent
from .errors import PolicyError
from .observation import ObservationConfig, observation_layout
from .world import SangoWorld, WorldConfig, world_observation_rows


@dataclass
class _Episode:
    """One demonstration episode in progress on one of the lockstep worlds."""

    scenario: int
    world: SangoWorld
    agent: Any
    script: tuple[int, ...] | None
    obs: list[dict[str, NDArray[np.float32]]] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    done: bool = False


class _Demonstrator:
    """Runs demonstration episodes, ``lockstep`` at a time on their own worlds, observed
    together by one compiled call (``world_observation_rows``)."""

    def __init__(
        self,
        cfgs: list[Any],
        wcfg: WorldConfig,
        grouping: bool,
        demonstrator: str,
        step_cost: float,
        student: Any,
        seed: int,
    ) -> None:
        self.cfgs, self.wcfg, self.grouping = cfgs, wcfg, grouping
        self.demonstrator, self.step_cost, self.student, self.seed = (
            demonstrator,
            step_cost,
            student,
            seed,
        )
        self.idle: list[list[SangoWorld]] = [[] for _ in cfgs]  # finished worlds, per scenario
        self.first: list[SangoWorld | None] = [None] * len(cfgs)  # whose static world all share

    def start(self, k: int, ep_seed: int) -> _Episode | None:
        """Episode ``ep_seed`` of scenario ``k``; None when the clairvoyant planner finds no
        way to the goal within the horizon (the episode gives no pairs)."""
        from .agents.predictive import PredictiveAgent
        from .analysis.clairvoyant import plan

        script: tuple[int, ...] | None = None
        if self.demonstrator == "clairvoyant":
            script = plan(
                self.cfgs[k], ep_seed, groups=self.grouping, step_cost=self.step_cost
            ).actions
            if not script:
                return None
        pool = self.idle[k]
        if pool:
            world = pool.pop()
        else:  # the scenario's worlds share one static world and its caches
            world = SangoWorld(self.cfgs[k], self.wcfg, self.seed, static_of=self.first[k])
            self.first[k] = self.first[k] or world
        world.begin(ep_seed)
        agent: Any = (
            PredictiveAgent(step_cost=self.step_cost, groups=self.grouping)
            if self.demonstrator == "predictive"
            else WaypointAgent()
        )
        agent.reset(world.sim)
        return _Episode(k, world, agent, script)

    def run(
        self, specs: Iterator[tuple[int, int]], n_steps: float, lockstep: int
    ) -> list[_Episode | None]:
        """The episodes of ``specs`` ((scenario, seed) pairs, in order) until their pairs
        reach ``n_steps`` in that order (or ``specs`` ends), in order; rows past ``n_steps``
        are cut short, never kept."""
        episodes: list[_Episode | None] = []  # in draw order
        running: list[_Episode] = []
        queued = 0  # rows the drawn episodes hold or are sure to hold (each step adds one)
        first = kept = 0  # episodes[:first] are finished and hold ``kept`` rows
        more = True
        layout = observation_layout(self.wcfg.observation, self.grouping)
        while True:
            while more and len(running) < lockstep and queued < n_steps:
                spec = next(specs, None)
                if spec is None:
                    more = False
                    break
                ep = self.start(*spec)
                episodes.append(ep)
                if ep is not None:
                    running.append(ep)
                    queued += 1
            if not running:
                break
            rows = world_observation_rows(
                [e.world for e in running], self.wcfg.observation, self.grouping
            )
            for j, ep in enumerate(running):
                o = {key: rows[j, a:b] for key, (a, b) in layout.items()}
                a = ep.agent.act(ep.world, o) if ep.script is None else ep.script[len(ep.actions)]
                ep.obs.append(o)
                ep.actions.append(a)
                if self.student is not None:
                    a = int(self.student.predict(o, deterministic=True)[0])
                info = ep.world.step_unpriced(a)  # the pairs need no reward or metrics
                if info.reached_goal or info.timeout:
                    ep.done = True
                elif ep.script is not None and len(ep.actions) == len(ep.script):
                    raise AssertionError("clairvoyant plan did not reach the goal")
                else:
                    queued += 1
            # The episode that fills n_steps and every later one stop at once.
            while first < len(episodes):
                ep = episodes[first]
                if ep is not None:
                    if kept + len(ep.actions) >= n_steps:
                        for late in episodes[first:]:
                            if late is not None:
                                late.done = True
                    if not ep.done:
                        break
                    kept += len(ep.actions)
                first += 1
            for ep in running:
                if ep.done:
                    self.idle[ep.scenario].append(ep.world)
            running = [e for e in running if not e.done]
        return episodes


def _draws(seed: int, n_scenarios: int) -> Iterator[tuple[int, int]]:
    """The demonstration episodes, (scenario, seed), in draw order: every process that
    collects them draws the same sequence from ``seed``."""
    rng = np.random.default_rng(seed)
    while True:
        yield int(rng.integers(n_scenarios)), int(rng.integers(2**31 - 1))


def _worker(
    remote: Any,
    parent_remote: Any,
    demo: _Demonstrator,
    specs: Iterator[tuple[int, int]],
    lockstep: int,
    n_steps: int,
    shared: Any,
    lock: Any,
) -> None:
    """A demonstration process: claims the next ``lockstep`` episodes of the draw order
    (``shared[0]``: the next unclaimed one) while the pairs of finished episodes
    (``shared[1]``) are short of ``n_steps``, runs them, and sends back every claimed
    episode's (draw index, (observations, actions)) when it stops."""
    import signal
    import traceback

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends us
    parent_remote.close()
    drawn = 0  # of ``specs``, here
    out: list[tuple[int, tuple[dict[str, NDArray[np.float32]] | None, list[int]]]] = []
    try:
        while True:
            with lock:
                if shared[1] >= n_steps:
                    break
                first = shared[0]
                shared[0] = first + lockstep
            while drawn < first:  # the episodes other processes claimed
                next(specs)
                drawn += 1
            chunk = [next(specs) for _ in range(lockstep)]
            drawn += lockstep
            pairs = [_pairs(ep) for ep in demo.run(iter(chunk), math.inf, lockstep)]
            with lock:
                shared[1] += sum(len(a) for _, a in pairs)
            out.extend(zip(range(first, first + lockstep), pairs, strict=True))
        remote.send(("ok", out))
    except Exception:
        remote.send(("error", traceback.format_exc()))


def _pairs(ep: _Episode | None) -> tuple[dict[str, NDArray[np.float32]] | None, list[int]]:
    if ep is None or not ep.obs:
        return None, []
    return {k: np.stack([o[k] for o in ep.obs]) for k in ep.obs[0]}, ep.actions


def _batch(
    pairs: list[tuple[dict[str, NDArray[np.float32]] | None, list[int]]], n_steps: int
) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.int64]]:
    """The first ``n_steps`` pairs of the episodes ``pairs``, in their order."""
    obs = [o for o, _ in pairs if o is not None]
    batch = {k: np.concatenate([o[k] for o in obs])[:n_steps] for k in obs[0]}
    actions = np.concatenate([np.asarray(a, dtype=np.int64) for o, a in pairs if o is not None])
    return batch, actions[:n_steps]


class DemoCollection:
    """:func:`collect_demos`, started now and collected by :meth:`result`: with more than one
    process the demonstrations are collected in the background by forked processes while
    this one goes on (training builds its envs and its model meanwhile). Each process claims
    the next ``lockstep`` episodes of the draw order from a shared counter until the pairs of
    finished episodes reach ``n_steps``; every claimed episode is finished, so the episodes
    before the last one claimed are all there, and the first ``n_steps`` pairs in draw order
    are the same as one process collects. :meth:`close` ends the processes early."""

    def __init__(
        self,
        scenarios: tuple[str, ...],
        grouping: bool,
        n_steps: int,
        seed: int,
        sim_overrides: dict[str, Any] | None = None,
        demonstrator: str = "waypoint",
        step_cost: float = 0.25,
        student: Any = None,
        observation: ObservationConfig | None = None,
        lockstep: int = 1,
        processes: int = 1,
    ) -> None:
        from .env import scenario_config_with

        if demonstrator not in ("waypoint", "predictive", "clairvoyant"):
            raise ValueError(
                f"demonstrator must be waypoint, predictive or clairvoyant, got {demonstrator!r}"
            )
        if student is not None and demonstrator == "clairvoyant":
            raise ValueError("the clairvoyant demonstrator cannot label a student's states")
        if lockstep < 1 or processes < 1:
            raise ValueError(f"lockstep and processes must be >= 1, got {lockstep}, {processes}")
        cfgs = [scenario_config_with(s, sim_overrides) for s in scenarios]
        wcfg = WorldConfig(grouping=grouping, observation=observation or ObservationConfig())
        self._demo = _Demonstrator(cfgs, wcfg, grouping, demonstrator, step_cost, student, seed)
        self._specs = _draws(seed, len(cfgs))
        self._n_steps, self._lockstep = n_steps, lockstep
        self._remotes: list[Any] = []
        self._procs: list[Any] = []
        self._done = False
        self.started: float | None = None
        """time.perf_counter() when the collection started (at construction with processes,
        else at :meth:`result`)."""
        if processes > 1:
            self.started = time.perf_counter()
            self._start(processes)

    def _start(self, processes: int) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        lock = ctx.Lock()
        shared = ctx.RawArray("q", 2)  # the next episode to claim, the pairs finished
        try:
            for _ in range(processes):
                remote, child = ctx.Pipe()
                args = (
                    child, remote, self._demo, self._specs, self._lockstep, self._n_steps,
                    shared, lock,
                )  # fmt: skip
                p = ctx.Process(target=_worker, args=args, daemon=True)
                p.start()
                child.close()
                self._remotes.append(remote)
                self._procs.append(p)
        except BaseException:
            self.close()
            raise

    def result(self) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.int64]]:
        """The ``n_steps`` (observation, action) pairs (waits for the processes; once)."""
        from multiprocessing.connection import wait

        if self._done:
            raise PolicyError("DemoCollection.result: already collected, or closed")
        self._done = True
        if not self._procs:
            self.started = time.perf_counter()
            eps = self._demo.run(self._specs, self._n_steps, self._lockstep)
            return _batch([_pairs(ep) for ep in eps], self._n_steps)
        results: dict[int, tuple[dict[str, NDArray[np.float32]] | None, list[int]]] = {}
        try:
            pending = list(self._remotes)
            while pending:  # whichever answers first: a failure is reported at once
                ready: list[Any] = wait(pending)
                for r in ready:
                    pending.remove(r)
                    try:
                        status, payload = r.recv()
                    except EOFError:  # killed (its pipe closed), maybe holding the lock
                        raise PolicyError("a demonstration process died") from None
                    if status == "error":
                        raise PolicyError(f"a demonstration process failed:\n{payload}")
                    results.update(payload)
        finally:
            self.close()
        return _batch([results[j] for j in range(len(results))], self._n_steps)

    def close(self) -> None:
        self._done = True
        for r in self._remotes:
            r.close()
        for p in self._procs:
            p.join(timeout=0.1)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)
        self._remotes, self._procs = [], []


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
    lockstep: int = 1,
    processes: int = 1,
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
    pairs are kept in that order up to ``n_steps``. ``processes`` forked processes collect
    them (more than one: each claims the next ``lockstep`` episodes in turn,
    :class:`DemoCollection`, which can also run them in the background), each running
    ``lockstep`` episodes side by side on worlds that share the scenario's static world,
    observed together by one compiled call. Each episode depends only on its scenario and
    seed, so the pairs are the same for any ``lockstep`` and ``processes`` (tests compare
    them); a few episodes past the last one kept run for nothing. Two processes collect
    1.7-2.0x faster than one here; ``lockstep`` above 1 does not pay (docs/PERFORMANCE.md; for the
    predictive planner docs/bench/demo-speed-predictive-a1bb12b.txt), hence the default of 1."""
    return DemoCollection(
        scenarios,
        grouping,
        n_steps,
        seed,
        sim_overrides,
        demonstrator=demonstrator,
        step_cost=step_cost,
        student=student,
        observation=observation,
        lockstep=lockstep,
        processes=processes,
    ).result()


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
    tact = torch.as_tensor(actions, device=device)
    tobs = {k: torch.as_tensor(v, device=device) for k, v in obs.items()}
    extractor = policy.pi_features_extractor
    # Only the action distribution is trained, as get_distribution builds it (evaluate_actions
    # would also run the value head, which this loss does not reach: ~20 % less time).
    if any(True for _ in extractor.parameters()):  # a learned extractor runs per minibatch

        def dist_of(idx: Any) -> Any:  # idx: row indices, None for every row
            return policy.get_distribution(
                tobs if idx is None else {k: v[idx] for k, v in tobs.items()}
            )

    else:
        # SB3's default extractor (flatten and concatenate the entries) has no weights, so
        # its output for every demonstration is computed once. A minibatch's rows of it are
        # what the extractor would build from that minibatch: copies, the same bits, so the
        # same gradients and weights (tests/policy check it).
        from stable_baselines3.common.policies import BaseModel

        with torch.no_grad():
            features = BaseModel.extract_features(policy, tobs, extractor)

        def dist_of(idx: Any) -> Any:
            latent = policy.mlp_extractor.forward_actor(features if idx is None else features[idx])
            return policy._get_action_dist_from_latent(latent)

    opt = policy.optimizer
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(n)
        for start in range(0, n, batch_size):
            idx = torch.as_tensor(order[start : start + batch_size], device=device)
            loss = -dist_of(idx).log_prob(tact[idx]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        pred = dist_of(None).distribution.probs.argmax(dim=1)
    return float((pred == tact).float().mean())
