"""Vectorised envs: SANGO envs stepped together, and shards of envs in helper processes.

:class:`SangoVecEnv` steps n SANGO envs in one process as SB3's ``DummyVecEnv`` over
``Monitor``-wrapped envs would (same observations, rewards, dones and infos), but observes all
of them with one compiled call (:func:`~sango_policy.world.world_observation_rows`) and
without per-env buffer copies.

:class:`ShardedVecEnv` spreads envs over processes.

The envs are split into contiguous shards: the first is stepped in the learner's process,
each other one by a forked helper that owns a ``DummyVecEnv`` over its shard. Three things
matter on this machine (a Firecracker VM whose idle vCPUs halt at once):

- one exchange per helper and vector step, not one per env as in SB3's ``SubprocVecEnv``,
  and the learner's process steps a shard itself instead of waiting;
- a helper of :class:`SangoVecEnv` s steps through memory shared by fork
  (:class:`_StepChannel`): actions in, observation rows, rewards and dones out as raw
  arrays, only the infos pickled, both sides spinning on a counter. Through the pipe, the
  pickles and system calls made the learner wait for the helper after its own shard
  (``docs/PERFORMANCE.md``, "The fifth session");
- both sides poll in a short busy loop before they block: waking a halted vCPU makes a
  blocking pipe round trip cost 56-170 us here, a polled one 31-59 us
  (``docs/bench/pipe_latency.py``, output in ``docs/bench/pipe-latency.txt``; it varies from
  run to run). A helper idle for more than ``SPIN_S`` sleeps, waking every millisecond to
  look at its channel, so it does not burn a core through a PPO update.

While the learner updates, a helper starts its own envs' next episodes, and the learner's:
the learner draws them (scenario and seed, as it would itself), the helper starts each and
sends its simulator back through memory shared by fork (:class:`_Mailbox`,
:meth:`~sango_sim.simulator.Simulator.dumps_episode`), and the learner's reset only loads it
(``docs/PERFORMANCE.md``, "The tenth session"). One whose bytes are not there when its reset
comes is started by the learner, the same episode.

Env ``i`` is built, seeded and stepped exactly as in a ``DummyVecEnv`` of the same factories,
so training with any number of processes gives the same episodes (tests/policy check it).
"""

from __future__ import annotations

import contextlib
import functools
import mmap
import multiprocessing as mp
import pickle
import platform
import signal
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from .errors import PolicyError

SPIN_S = 0.05
PREPARE_AHEAD = 4
"""Episodes a helper's env keeps started ahead: a rollout of n_steps = 256 at trained episode
lengths (~60 steps) ends about four per env, and the learner's update between rollouts is when
the helper has time to start them."""
PREPARE_AFTER_S = 0.015
"""A helper idle for this long starts its envs' next episodes ahead
(:meth:`SangoVecEnv.prepare_one`, ~7 ms each on MOSANG). During a rollout the learner answers
within a few milliseconds (its own shard's resets included), so only its update between
rollouts (~0.1 s) is long enough: starting one in a rollout's gap would delay the next step,
unless the learner is starting one inline meanwhile (then the helper starts one at once:
:class:`_StepChannel`)."""


def _recv(remote: Any, spin_s: float = SPIN_S, idle: Callable[[], bool] | None = None) -> Any:
    """``remote.recv()``, polling for up to ``spin_s`` before blocking; ``idle``: work to do
    (one piece per call, False when none is left) once nothing came for PREPARE_AFTER_S."""
    t0 = time.perf_counter()
    while not remote.poll():
        waited = time.perf_counter() - t0
        if idle is not None and waited > PREPARE_AFTER_S and not idle():
            idle = None
        elif waited > spin_s:
            remote.poll(None)
            break
    return remote.recv()


class WorkerError(PolicyError):
    """An env raised in a helper process (the message carries its traceback), or a helper died."""


STEP_AHEAD = True
"""Whether a helper moves its envs' people of the next step while the learner runs the policy,
and the learner its own envs' while it waits for a helper (:meth:`SangoVecEnv.step_ahead`;
a helper reads it when it is forked)."""
SLAB_BYTES = 1 << 20
"""Each helper's shared step channel (:class:`_StepChannel`); a reply that does not fit goes
through the pipe instead."""
SHARED_STEPS = platform.machine().lower() in ("x86_64", "amd64")
"""The channel orders its writes by program order alone, which x86's memory model keeps
(stores are seen in the order made, loads are not passed by later loads); elsewhere helpers
step through the pipe."""
_IN_PIPE = -1
_HEADER_WORDS = 6
"""int64 words at the start of a step channel's slab (:class:`_StepChannel`)."""
START_ELSEWHERE = True
"""Whether a helper starts the learner's envs' next episodes too, while the learner updates,
and sends their simulators over (:class:`_Mailbox`); the learner then only loads them
(:meth:`~sango_policy.env.SangoEnv.start_elsewhere`). Only for envs whose worlds are static
(blueprints) and where the step channel is used (:data:`SHARED_STEPS`)."""
MAILBOX_SLOTS = 8
"""Started episodes a helper can have waiting for the learner: the learner's two envs with
PREPARE_AHEAD each."""
MAILBOX_SLOT_BYTES = 4 << 20
"""Each one's room. A blueprint's started simulator is mostly the robot's goal field, 16 bytes
a cell of its grid (env-3's 212 x 282 cells: under 1 MB); a bigger one is started by the
learner."""


class _StepChannel:
    """One helper's step, through memory shared by fork instead of pickles through a pipe.

    The learner writes the shard's actions and bumps ``cmd_seq``; the helper steps, writes
    the observation rows, rewards and dones as raw arrays and the infos as a pickle, then sets
    ``reply_seq`` to the same number (its last store, so whoever reads it sees the rest). Both
    sides spin on a counter instead of polling a pipe with system calls, and no array is
    pickled (what that saves: ``docs/bench/step_channel.py``). Errors, replies too big for
    the slab, and every other command still go through the pipe (``reply_len`` = -1 says the
    reply is there).

    Two more words say who is starting an episode inline (a reset with none started ahead):
    ``helper_starting``, set by the helper's shard while it does, and ``learner_starting``, set
    by the learner's. Whichever side waits for the other then starts one of its own envs'
    next episodes ahead (:meth:`SangoVecEnv.prepare_one`), so that both sides' resets fall in
    the same stretch of time instead of each holding the other up in turn."""

    def __init__(self, slab: mmap.mmap, n: int, columns: int) -> None:
        self.slab, self.n, self.columns = slab, n, columns
        # cmd, reply, reply_len, helper_starting, learner_starting, -
        self.hdr = np.frombuffer(slab, dtype=np.int64, count=_HEADER_WORDS)
        self.helper_starting, self.learner_starting = self.hdr[3:4], self.hdr[4:5]
        at = self.hdr.nbytes
        self.actions = np.frombuffer(slab, dtype=np.int64, count=n, offset=at)
        at += self.actions.nbytes
        self.rows = np.ndarray((n, columns), np.float32, buffer=slab, offset=at)
        at += self.rows.nbytes
        self.rews = np.ndarray(n, np.float32, buffer=slab, offset=at)
        at += self.rews.nbytes
        self.dones = np.ndarray(n, np.bool_, buffer=slab, offset=at)
        self.meta_at = at + self.dones.nbytes
        if self.meta_at >= len(slab):
            raise PolicyError(f"a shard of {n} envs with {columns} columns does not fit the slab")
        self.seq = 0

    # the learner's side
    def fits(self, actions: np.ndarray) -> bool:
        """Whether :meth:`post` can send these actions (n int64 values, as SB3 gives a
        Discrete space's); others go through the pipe."""
        return actions.dtype == np.int64 and actions.shape == (self.n,)

    def post(self, actions: np.ndarray) -> None:
        """Send a step's actions (:meth:`fits`)."""
        self.actions[:] = actions
        self.seq += 1
        self.hdr[0] = self.seq

    def reply(
        self,
        remote: Any,
        layout: dict[str, tuple[int, int]],
        idle: Callable[[], bool] | None = None,
    ) -> Any:
        """The helper's reply to the last :meth:`post` (``None``: it is in the pipe);
        ``idle``: work to do while waiting, a piece per call (True when it did one)."""
        hdr, seq = self.hdr, self.seq
        t0 = time.perf_counter()
        spins = 0
        while hdr[1] != seq:
            if idle is not None and idle():
                continue
            spins += 1
            if spins % 256 == 0:  # a dead helper, or a message in the pipe
                if remote.poll():
                    return None
                if time.perf_counter() - t0 > SPIN_S:
                    remote.poll(0.001)
        if hdr[2] == _IN_PIPE:
            return None
        end = self.meta_at + int(hdr[2])
        infos, reset_infos = pickle.loads(self.slab[self.meta_at : end])
        obs = ObservationRows(self.rows.copy(), layout)
        return obs, self.rews.copy(), self.dones.copy(), infos, reset_infos

    # the helper's side
    def posted(self) -> bool:
        """Whether a step was posted that is not answered yet."""
        return bool(self.hdr[0] != self.seq)

    def answer(self, venv: Any, remote: Any) -> None:
        """Step ``venv`` with the posted actions and write the reply."""
        self.seq = int(self.hdr[0])
        try:
            out = _handle(venv, "step", self.actions.copy())
            obs = out[0]
            meta = pickle.dumps((out[3], out[4]), protocol=pickle.HIGHEST_PROTOCOL)
            if (
                isinstance(obs, ObservationRows)
                and obs.rows.shape == self.rows.shape
                and self.meta_at + len(meta) <= len(self.slab)
            ):
                self.rows[:] = obs.rows
                self.rews[:] = out[1]
                self.dones[:] = out[2]
                self.slab[self.meta_at : self.meta_at + len(meta)] = meta
                self.hdr[2] = len(meta)
            else:
                self.hdr[2] = _IN_PIPE
                remote.send(("ok", out))
        except Exception:  # the step failed, or its reply could not be written or sent
            self.hdr[2] = _IN_PIPE
            remote.send(("error", traceback.format_exc()))
        self.hdr[1] = self.seq


class _Mailbox:
    """Started episodes from a helper to the learner, through memory shared by fork.

    ``MAILBOX_SLOTS`` slots, each three int64 words (full, token, length) and then the bytes.
    The helper fills a slot that is not full (:meth:`put`: the bytes, then the length and
    token, then ``full``, its last store, as in :class:`_StepChannel`); the learner reads the
    full ones (:meth:`arrived`) and empties each once it has taken its bytes (:meth:`take`)
    or does not want them (:meth:`free`)."""

    def __init__(self, slab: mmap.mmap) -> None:
        self.slab = slab
        self.size = len(slab) // MAILBOX_SLOTS
        self.hdr = [
            np.frombuffer(slab, dtype=np.int64, count=3, offset=i * self.size)
            for i in range(MAILBOX_SLOTS)
        ]

    # the helper's side
    def has_room(self) -> bool:
        return any(h[0] == 0 for h in self.hdr)

    def put(self, token: int, data: bytes) -> bool:
        """False when ``data`` does not fit a slot (or no slot is empty: :meth:`has_room`
        first)."""
        if len(data) > self.size - 24:
            return False
        for i, h in enumerate(self.hdr):
            if h[0] == 0:
                at = i * self.size + 24
                self.slab[at : at + len(data)] = data
                h[1], h[2] = token, len(data)
                h[0] = 1
                return True
        return False

    # the learner's side
    def arrived(self) -> list[tuple[int, int]]:
        """(slot, token) of every full slot."""
        return [(i, int(h[1])) for i, h in enumerate(self.hdr) if h[0] == 1]

    def take(self, slot: int) -> bytes:
        at = slot * self.size + 24
        data = self.slab[at : at + int(self.hdr[slot][2])]
        self.free(slot)
        return data

    def free(self, slot: int) -> None:
        self.hdr[slot][0] = 0


def _channel(slab: mmap.mmap, n: int, layout: dict[str, tuple[int, int]]) -> _StepChannel | None:
    """The step channel of a helper's ``n`` envs over ``slab``; None when their arrays do not
    fit it (the helper then steps by pipe; both sides decide alike)."""
    try:
        return _StepChannel(slab, n, max(b for _, b in layout.values()))
    except PolicyError:
        return None


def _next_command(
    remote: Any, channel: _StepChannel | None, idle: Callable[[], bool] | None
) -> Any:
    """:func:`_recv` that also watches ``channel``: ``("shared step", None)`` when a step was
    posted there."""
    if channel is None:
        return _recv(remote, idle=idle)
    t0 = time.perf_counter()
    spins = 0
    eager = idle  # while the learner starts an episode inline, start ours ahead too
    while True:
        if channel.posted():
            return "shared step", None
        if eager is not None and channel.learner_starting[0]:
            if not eager():
                eager = None  # every env has its episodes started ahead
            continue
        spins += 1
        if spins % 64:
            continue
        if remote.poll():
            return remote.recv()
        waited = time.perf_counter() - t0
        if idle is not None and waited > PREPARE_AFTER_S and not idle():
            idle = None
        elif waited > SPIN_S and remote.poll(0.001):
            return remote.recv()


def _handle(venv: Any, cmd: str, data: Any) -> Any:
    """Carry out one command on a shard's ``DummyVecEnv`` (in a helper or in the learner)."""
    if cmd == "step":
        venv.step_async(data)
        return (*venv.step_wait(), list(venv.reset_infos))
    if cmd == "reset":
        seeds, options = data
        venv._seeds, venv._options = list(seeds), list(options)
        return venv.reset(), list(venv.reset_infos)
    if cmd == "get_attr":
        return venv.get_attr(data[0], data[1])
    if cmd == "set_attr":
        return venv.set_attr(data[0], data[1], data[2])
    if cmd == "env_method":
        name, args, kwargs, idx = data
        return venv.env_method(name, *args, indices=idx, **kwargs)
    if cmd == "env_is_wrapped":
        return venv.env_is_wrapped(data[0], data[1])
    raise ValueError(f"unknown command {cmd!r}")


def _helper(
    remote: Any,
    parent_remote: Any,
    fns: list[Callable[[], Any]],
    shard: Callable[..., Any],
    slab: mmap.mmap | None = None,
    mail: mmap.mmap | None = None,
) -> None:
    # Ctrl-C reaches the whole process group: the learner handles it and closes the helpers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent_remote.close()
    channel = None
    try:
        venv = shard(fns)
        layout = getattr(venv, "layout", None)
        if slab is not None and layout is not None:
            channel = _channel(slab, len(fns), layout)
    except Exception:
        remote.send(("error", traceback.format_exc()))
        return
    remote.send(("ok", layout if channel is not None else None))
    prepare = getattr(venv, "prepare_one", None)
    if channel is not None and hasattr(venv, "starting"):
        venv.starting = [channel.helper_starting]
    ahead = getattr(venv, "step_ahead", None) if STEP_AHEAD else None
    mailbox = _Mailbox(mail) if mail is not None else None
    requests: deque[tuple[int, int, int, str]] = deque()  # the learner's, oldest first
    start_here = getattr(venv, "start_here", None)

    too_big: set[str] = set()  # scenarios whose started simulator does not fit a slot

    def idle() -> bool:
        # While the learner updates: start one of its envs' next episodes and send it over,
        # then one of this shard's own (a piece of work per call, True when there was one).
        if requests and mailbox is not None and start_here is not None and mailbox.has_room():
            token, k, seed, name = requests.popleft()
            if name in too_big:
                return True  # the learner starts it itself
            try:
                data = start_here(k, seed, name)
            except Exception:  # the learner starts it itself, and meets the error there
                data = None
            if data is not None and not mailbox.put(token, data):
                too_big.add(name)
            return True
        return bool(prepare()) if prepare is not None else False

    while True:
        try:
            cmd, data = _next_command(remote, channel, idle)
        except EOFError:  # the learner is gone
            break
        if cmd == "start elsewhere":  # no reply: the starts come back through the mailbox
            wanted, dropped = data
            if dropped:
                gone = set(dropped)
                requests = deque(r for r in requests if r[0] not in gone)
            requests.extend(wanted)
            continue
        if cmd == "shared step":
            assert channel is not None
            channel.answer(venv, remote)
            if ahead is not None:
                ahead()
            continue
        if cmd == "close":
            venv.close()
            remote.send(("ok", None))
            break
        try:
            out = _handle(venv, cmd, data)
            remote.send(("ok", out))
        except Exception:  # the command failed, or its result cannot be pickled
            remote.send(("error", traceback.format_exc()))
            continue
        if ahead is not None and cmd in ("step", "reset"):
            ahead()


def _split(n: int, parts: int) -> list[range]:
    """``n`` env indices in ``parts`` contiguous slices whose sizes differ by at most one."""
    bounds = np.linspace(0, n, parts + 1).round().astype(int)
    return [range(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def sharded_vec_env(
    env_fns: Sequence[Callable[[], Any]],
    processes: int,
    shard: Callable[[list[Callable[[], Any]]], Any] | None = None,
    local: int | None = None,
) -> Any:
    """``shard(env_fns)`` for one process, a :class:`ShardedVecEnv` of such shards for more.
    ``shard``: the VecEnv that steps one process's envs (default ``DummyVecEnv``, for any
    env; :class:`SangoVecEnv` for SANGO envs); ``local``: see :class:`ShardedVecEnv`."""
    shard = shard or DummyVecEnv
    if processes == 1:
        return shard(list(env_fns))
    return ShardedVecEnv(env_fns, processes, shard, local)


class ObservationRows(dict):  # type: ignore[type-arg]
    """A batch of Dict observations whose entries are column slices of one float32 array
    (``rows``, one row per env; ``layout``: entry -> (start, stop) columns). It pickles as that
    array and its layout, so a helper's step reply carries one array instead of one per entry
    (about 40 us less to pickle and unpickle per reply here: docs/PERFORMANCE.md)."""

    def __init__(self, rows: np.ndarray, layout: dict[str, tuple[int, int]]) -> None:
        super().__init__((k, rows[:, a:b]) for k, (a, b) in layout.items())
        self.rows, self.layout = rows, layout

    def __reduce__(self) -> tuple[Any, ...]:
        return (ObservationRows, (self.rows, self.layout))


class SangoVecEnv(VecEnv):  # type: ignore[misc]
    """``len(env_fns)`` :class:`~sango_policy.env.SangoEnv` s stepped together in this process.

    Equivalent to ``DummyVecEnv([lambda: Monitor(f()) for f in env_fns])`` step for step
    (tests/policy compare them): the same episodes, float32 rewards, ``TimeLimit.truncated``,
    ``terminal_observation`` and auto-reset, and Monitor's ``info["episode"]`` (return, length,
    seconds) at each episode's end. What differs is the cost: each env advances without
    observing (:meth:`SangoEnv.advance`), then one compiled call observes every env that needs
    it. All envs must share one observation config and grouping variant (one space)."""

    def __init__(self, env_fns: Sequence[Callable[[], Any]]) -> None:
        self.envs = [fn() for fn in env_fns]
        if not self.envs:
            raise PolicyError("SangoVecEnv needs at least one env")
        first = self.envs[0]
        for e in self.envs:
            if not hasattr(e, "advance") or not hasattr(e, "begin"):
                raise PolicyError(f"SangoVecEnv steps SangoEnvs only, got {type(e).__name__}")
            if (e.world.cfg.observation, e.grouping) != (
                first.world.cfg.observation,
                first.grouping,
            ):
                raise PolicyError("SangoVecEnv: every env must observe the same way (one space)")
        super().__init__(len(self.envs), first.observation_space, first.action_space)
        self.metadata = first.metadata
        self._obs_cfg = first.world.cfg.observation
        self._grouping = first.grouping
        from .observation import observation_layout

        self.layout = observation_layout(self._obs_cfg, self._grouping)
        """Each observation entry's (start, stop) columns in the rows it steps with."""
        self._rewards: list[list[float]] = [[] for _ in range(self.num_envs)]
        self._lengths = [0] * self.num_envs
        self._t0 = time.time()
        self.starting: list[np.ndarray] = []
        """Flags (one-element arrays in a step channel) set to 1 while a step starts an
        episode that was not started ahead, 0 otherwise (:class:`_StepChannel`)."""

    def _observe(self, idx: Sequence[int]) -> ObservationRows:
        from .world import world_observation_rows

        rows = world_observation_rows(
            [self.envs[i].world for i in idx], self._obs_cfg, self._grouping
        )
        return ObservationRows(rows, self.layout)

    def reset(self) -> Any:
        for i, env in enumerate(self.envs):
            options = self._options[i] or None
            self.reset_infos[i] = env.begin(seed=self._seeds[i], options=options)
            self._rewards[i], self._lengths[i] = [], 0
        self._reset_seeds()
        self._reset_options()
        return self._observe(range(self.num_envs))

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> Any:
        n = self.num_envs
        rews = np.zeros(n, dtype=np.float32)
        dones = np.zeros(n, dtype=bool)
        infos: list[dict[str, Any]] = []
        for i, env in enumerate(self.envs):
            r, terminated, truncated, info = env.advance(self._actions[i])
            rews[i] = r
            self._rewards[i].append(float(r))
            self._lengths[i] += 1
            dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if dones[i]:
                info["episode"] = {
                    "r": round(sum(self._rewards[i]), 6),  # as Monitor sums them
                    "l": self._lengths[i],
                    "t": round(time.time() - self._t0, 6),
                }
            infos.append(info)
        obs = self._observe(range(n))
        ended = np.flatnonzero(dones).tolist()
        if ended:
            inline = bool(self.starting) and any(not self.envs[i].next_start_ready for i in ended)
            try:
                for f in self.starting if inline else ():
                    f[0] = 1
                for i in ended:
                    infos[i]["terminal_observation"] = {k: v[i].copy() for k, v in obs.items()}
                    self.reset_infos[i] = self.envs[i].begin()
                    self._rewards[i], self._lengths[i] = [], 0
            finally:
                for f in self.starting if inline else ():
                    f[0] = 0
            fresh = self._observe(ended)
            for k, v in obs.items():
                v[ended] = fresh[k]
        return obs, rews, dones, infos

    def step_ahead(self) -> None:
        """Move every env's people of the next step now where they ignore the robot
        (:meth:`~sango_sim.simulator.Simulator.step_ahead`): a helper does it while the learner
        runs the policy, so that the next step's actions find less left to do. The episodes are
        the same (tests/policy compare them)."""
        while self.step_ahead_one():
            pass

    def step_ahead_one(self) -> bool:
        """:meth:`step_ahead` for one env (the first not done yet); False when none is left
        (the learner does it piece by piece while it waits for a helper)."""
        return any(env.world.sim.step_ahead() for env in self.envs)

    def prepare_one(self) -> bool:
        """Start one env's next episode ahead (:meth:`SangoEnv.prepare_next`), the env with
        the fewest first; False when every env has PREPARE_AHEAD prepared."""
        env = min(self.envs, key=lambda e: e.prepared_episodes)
        return bool(env.prepare_next(PREPARE_AHEAD))

    def start_here(self, k: int, seed: int, name: str) -> bytes | None:
        """Start an episode another process's env drew (:meth:`SangoEnv.start_here`, on this
        shard's first env's worlds: every training env has the same scenarios)."""
        return self.envs[0].start_here(k, seed, name)

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for i in self._get_indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        return [
            getattr(self.envs[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """As ``DummyVecEnv`` over ``Monitor`` answers: this VecEnv keeps Monitor's episode
        records in the infos itself (SB3's ``evaluate_policy`` reads them when the envs are
        Monitor-wrapped), so an env counts as wrapped in Monitor and its bases too."""
        from stable_baselines3.common import env_util
        from stable_baselines3.common.monitor import Monitor

        monitored = issubclass(Monitor, wrapper_class)
        return [
            monitored or env_util.is_wrapped(self.envs[i], wrapper_class)
            for i in self._get_indices(indices)
        ]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [self.envs[i].render() for i in range(self.num_envs)]


class ShardedVecEnv(VecEnv):  # type: ignore[misc]
    """``len(env_fns)`` envs in ``processes`` shards: the first stepped in this process, the
    others by forked helpers (Linux ``fork``; the factories are inherited, not pickled).
    ``local``: the envs of the first shard (the rest split evenly over the helpers); default,
    an even split of all of them."""

    def __init__(
        self,
        env_fns: Sequence[Callable[[], Any]],
        processes: int,
        shard: Callable[[list[Callable[[], Any]]], Any] = DummyVecEnv,
        local: int | None = None,
    ) -> None:
        n = len(env_fns)
        if not 1 <= processes <= n:
            raise PolicyError(f"train.env_processes must be in 1..{n} (the envs), got {processes}")
        if local is None or (processes == 1 and local == n):
            self._shards = _split(n, processes)
        elif processes == 1 or not 1 <= local <= n - processes + 1:
            raise PolicyError(
                f"train.learner_envs must be {n} with one process, got {local}"
                if processes == 1
                else f"train.learner_envs must be in 1..{n - processes + 1} ({n} envs, one "
                f"for each of {processes - 1} helpers), got {local}"
            )
        else:
            rest = _split(n - local, processes - 1)
            self._shards = [range(local)] + [range(r.start + local, r.stop + local) for r in rest]
        ctx = mp.get_context("fork")
        self._remotes: list[Any] = []
        self._procs: list[Any] = []
        self._local: Any = None
        self._closed = False
        self._slabs: list[mmap.mmap | None] = []  # per helper (None: it steps by pipe)
        self._mail: list[_Mailbox] = []  # per helper, when it starts the learner's episodes
        self._asked: dict[int, tuple[Any, int]] = {}  # token -> (StartElsewhere, helper)
        self._claimed: dict[tuple[int, int], Any] = {}  # (helper, slot) -> its draw
        self._token = 0
        self._elsewhere: list[Any] = []
        # Per helper, its step channel and observation layout (None: it steps by pipe).
        self._channels: list[tuple[_StepChannel, dict[str, tuple[int, int]]] | None] = []
        try:
            for sl in self._shards[1:]:
                remote, child = ctx.Pipe()
                fns = [env_fns[i] for i in sl]
                slab = mmap.mmap(-1, SLAB_BYTES) if SHARED_STEPS else None
                self._slabs.append(slab)
                # Untouched pages of an anonymous map cost nothing until a start fills them.
                mail = (
                    mmap.mmap(-1, MAILBOX_SLOTS * MAILBOX_SLOT_BYTES)
                    if SHARED_STEPS and START_ELSEWHERE
                    else None
                )
                if mail is not None:
                    self._mail.append(_Mailbox(mail))
                p = ctx.Process(
                    target=_helper, args=(child, remote, fns, shard, slab, mail), daemon=True
                )
                p.start()
                child.close()
                self._remotes.append(remote)
                self._procs.append(p)
            self._local = shard([env_fns[i] for i in self._shards[0]])
            for r, sl, slab in zip(self._remotes, self._shards[1:], self._slabs, strict=True):
                layout = self._reply(r)  # None: the helper steps by pipe
                chan = None if layout is None or slab is None else _channel(slab, len(sl), layout)
                self._channels.append(None if chan is None else (chan, layout))
            if hasattr(self._local, "starting"):
                self._local.starting = [c[0].learner_starting for c in self._channels if c]
            local_envs = getattr(self._local, "envs", [])
            self._elsewhere = (
                list(local_envs)
                if self._mail
                and len(self._mail) == len(self._remotes)
                and all(self._channels)
                and all(getattr(e, "starts_elsewhere", False) for e in local_envs)
                else []
            )
            """The learner's envs whose next episodes the helpers start."""
        except BaseException:
            self.close()  # no helper outlives a failed construction
            raise
        super().__init__(n, self._local.observation_space, self._local.action_space)
        self.metadata = self._local.metadata

    def _reply(self, remote: Any) -> Any:
        try:
            status, payload = _recv(remote)
        except (EOFError, OSError) as e:
            raise WorkerError("an env helper process died") from e
        if status == "error":
            raise WorkerError(f"an env failed in a helper process:\n{payload}")
        return payload

    def _targets(self, indices: Any) -> list[list[tuple[int, int]]]:
        """Per shard, (position in the answer, index within the shard) of each env asked for,
        in the order asked for; negative indices count from the end, as in DummyVecEnv."""
        n = self.num_envs
        if indices is None:
            wanted = list(range(n))
        elif isinstance(indices, int | np.integer):
            wanted = [int(indices)]
        else:
            wanted = [int(i) for i in indices]
        per: list[list[tuple[int, int]]] = [[] for _ in self._shards]
        for pos, i in enumerate(wanted):
            if not -n <= i < n:
                raise IndexError(f"env index {i} out of range for {n} envs")
            i %= n
            k = next(k for k, sl in enumerate(self._shards) if i in sl)
            per[k].append((pos, i - self._shards[k].start))
        return per

    def _run(
        self,
        cmd: str,
        make: Callable[[range, list[int]], Any],
        targets: list[list[tuple[int, int]]] | None = None,
    ) -> list:
        """Send ``cmd`` to the shards holding ``targets`` (:meth:`_targets`; all envs by
        default), do the local shard's part meanwhile; the shards' results, in shard order."""
        self._check_open()
        jobs = [
            (k, make(self._shards[k], [j for _, j in t]))
            for k, t in enumerate(targets or self._targets(None))
            if t
        ]
        err: Exception | None = None
        sent = []
        for k, data in jobs:
            if k == 0:
                continue
            try:
                self._remotes[k - 1].send((cmd, data))
                sent.append(k)
            except (BrokenPipeError, OSError) as e:
                if err is None:
                    err = WorkerError("an env helper process died")
                    err.__cause__ = e
        results: list[Any] = []
        for k, data in jobs:  # read every reply that was asked for: no pipe left out of step
            if k > 0 and k not in sent:
                continue
            try:
                results.append(
                    _handle(self._local, cmd, data)
                    if k == 0
                    else self._reply(self._remotes[k - 1])
                )
            except Exception as e:
                err = err or e
        if err is not None:
            raise err
        return results

    @property
    def local_envs(self) -> int:
        """The envs stepped in this process (the first shard)."""
        return len(self._shards[0])

    def _per_env(self, cmd: str, make: Callable[[list[int]], Any], indices: Any) -> list[Any]:
        """A per-env query (get_attr, env_method, ...), answered in the order asked for."""
        targets = self._targets(indices)
        res = self._run(cmd, lambda _, loc: make(loc), targets)
        out: list[Any] = [None] * sum(len(t) for t in targets)
        for t, part in zip([t for t in targets if t], res, strict=True):
            for (pos, _), v in zip(t, part, strict=True):
                out[pos] = v
        return out

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def _check_open(self) -> None:
        if self._closed:  # its helpers are gone: "a helper process died" said otherwise
            raise WorkerError("ShardedVecEnv: used after close()")

    def step_wait(self) -> Any:
        self._check_open()
        res = self._step_shared() if any(self._channels) else None
        if res is None:
            res = self._run("step", lambda sl, _: self._actions[sl.start : sl.stop])
        obs = self._join_obs([x[0] for x in res])
        rews = np.concatenate([x[1] for x in res])
        dones = np.concatenate([x[2] for x in res])
        infos = [i for x in res for i in x[3]]
        self.reset_infos = [i for x in res for i in x[4]]  # auto-resets update them
        return obs, rews, dones, infos

    def _collect_starts(self) -> None:
        """Hand the episodes the helpers started to the learner's envs' waiting draws, each
        slot to its own draw, claimed until that draw's reset takes it; free what is not
        wanted any more (a draw a reset started here first, or dropped, before or after its
        slot was handed to it)."""
        for key, entry in list(self._claimed.items()):
            if entry.dropped:  # dropped with its bytes untaken (a seeded reset)
                del self._claimed[key]
                entry.payload = None
                self._mail[key[0]].free(key[1])
        for m, mailbox in enumerate(self._mail):
            for slot, token in mailbox.arrived():
                if (m, slot) in self._claimed:
                    continue  # handed to a draw already, still full until its reset
                entry = self._asked.pop(token, (None, 0))[0]
                if entry is None or entry.dropped or entry.payload is not None:
                    mailbox.free(slot)
                else:
                    self._claimed[(m, slot)] = entry
                    entry.payload = functools.partial(self._take, m, slot)

    def _take(self, m: int, slot: int) -> bytes:
        del self._claimed[(m, slot)]
        return self._mail[m].take(slot)

    @property
    def started_elsewhere(self) -> int:
        """The learner's episodes a helper started: their simulators arrived in time and
        were loaded."""
        return sum(getattr(e, "sent_starts", 0) for e in self._elsewhere)

    def _ask_starts(self) -> None:
        """Draw the learner's envs' next episodes, up to PREPARE_AHEAD each, and ask the
        helpers (in turn) to start them; tell them which earlier ones are not wanted."""
        wanted: list[list[tuple[int, int, int, str]]] = [[] for _ in self._remotes]
        for env in self._elsewhere:
            while (entry := env.start_elsewhere(PREPARE_AHEAD)) is not None:
                self._token += 1
                h = self._token % len(self._remotes)
                self._asked[self._token] = (entry, h)
                wanted[h].append((self._token, entry.k, entry.seed, env.scenario_names[entry.k]))
        dropped: list[list[int]] = [[] for _ in self._remotes]
        for token, (entry, h) in list(self._asked.items()):
            if entry.dropped:
                del self._asked[token]
                dropped[h].append(token)
        for remote, w, d in zip(self._remotes, wanted, dropped, strict=True):
            if w or d:
                # A helper gone is found, and said, by the step.
                with contextlib.suppress(BrokenPipeError, OSError):
                    remote.send(("start elsewhere", (w, d)))

    def _step_shared(self) -> list[Any] | None:
        """:meth:`step_wait`'s results, the helpers stepped through their shared channels;
        None (nothing sent) when one of them cannot take this step's actions."""
        acts = [np.asarray(self._actions[sl.start : sl.stop]) for sl in self._shards]
        chans = self._channels
        if not all(c is not None and c[0].fits(a) for c, a in zip(chans, acts[1:], strict=True)):
            return None
        for c, a in zip(chans, acts[1:], strict=True):
            c[0].post(a)  # type: ignore[index]
        err: Exception | None = None
        results: list[Any] = []
        try:
            if self._elsewhere:
                self._collect_starts()
            results.append(_handle(self._local, "step", acts[0]))
            if self._elsewhere:
                self._ask_starts()
        except Exception as e:
            err = e
        ahead = getattr(self._local, "step_ahead_one", None) if STEP_AHEAD else None
        prepare = getattr(self._local, "prepare_one", None)

        def idle(chan: _StepChannel) -> bool:
            # Waiting for a helper: start one of this process's next episodes while the helper
            # starts one of its own inline, then move this process's people ahead (one env at
            # a time), so that its next shard has less to do. An error stops the work and is
            # raised once every reply is read.
            nonlocal prepare, ahead, err
            try:
                if prepare is not None and chan.helper_starting[0]:
                    if prepare():
                        return True
                    prepare = None  # every local env has its episodes started ahead
                if ahead is not None and ahead():
                    return True
            except Exception as e:
                err = err or e
                prepare = None
            ahead = None  # every local env's people are a step ahead, or it failed
            return False

        for c, remote in zip(chans, self._remotes, strict=True):  # every reply, as in _run
            chan, layout = c  # type: ignore[misc]
            try:
                out = chan.reply(
                    remote, layout, functools.partial(idle, chan) if err is None else None
                )
                results.append(self._reply(remote) if out is None else out)
            except Exception as e:
                err = err or e
        if err is not None:
            raise err
        return results

    def reset(self) -> Any:
        res = self._run(
            "reset",
            lambda sl, _: ([self._seeds[i] for i in sl], [self._options[i] for i in sl]),
        )
        self.reset_infos = [i for x in res for i in x[1]]
        self._reset_seeds()
        self._reset_options()
        return self._join_obs([x[0] for x in res])

    @staticmethod
    def _join_obs(parts: list[Any]) -> Any:
        if isinstance(parts[0], dict):
            return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        return np.concatenate(parts)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return self._per_env("get_attr", lambda loc: (attr_name, loc), indices)

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._run("set_attr", lambda _, loc: (attr_name, value, loc), self._targets(indices))

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._per_env(
            "env_method", lambda loc: (method_name, method_args, method_kwargs, loc), indices
        )

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return self._per_env("env_is_wrapped", lambda loc: (wrapper_class, loc), indices)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self.env_method("render")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self._local is not None:
                self._local.close()
        finally:
            for r in self._remotes:
                try:
                    r.send(("close", None))
                    if r.poll(5):  # a stuck helper is killed below instead
                        r.recv()
                except (BrokenPipeError, EOFError, OSError):
                    pass
                finally:
                    r.close()
            for p in self._procs:
                p.join(timeout=5)
                if p.is_alive():
                    p.kill()
                    p.join(timeout=5)
            # Unmapped once nothing refers to them (closing could fail while an exception's
            # traceback still holds the channel's arrays).
            self._channels, self._slabs, self._mail = [], [], []
