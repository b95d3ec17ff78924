"""SangoVecEnv (all envs observed by one compiled call) steps exactly like SB3's DummyVecEnv
over Monitor-wrapped SangoEnvs, alone and as the shards of a ShardedVecEnv, and PPO learns the
same weights on it; build_observations' rows are build_observation's."""

import tempfile

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sango_policy.env import SangoEnv
from sango_policy.errors import PolicyError
from sango_policy.observation import ObservationConfig, build_observation, build_observations
from sango_policy.reward import reward_preset
from sango_policy.training import TrainConfig, make_ppo
from sango_policy.vec_env import PREPARE_AHEAD, SangoVecEnv, ShardedVecEnv
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.scenarios import get_scenario

OBS = ObservationConfig(move_features=True)


def _env(grouping: bool = True) -> SangoEnv:
    # A training mix whose episodes end often: contact ends them (social), the goal is near.
    return SangoEnv(
        scenarios=("cog-simple", "cog-complex"),
        grouping=grouping,
        reward=reward_preset("social"),
        observation=OBS,
    )


def _pair(n: int, grouping: bool = True) -> tuple[DummyVecEnv, SangoVecEnv]:
    ref = DummyVecEnv([lambda: Monitor(_env(grouping)) for _ in range(n)])
    return ref, SangoVecEnv([lambda: _env(grouping) for _ in range(n)])


def _same_infos(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            if k == "episode":  # Monitor's seconds differ, return and length may not
                assert (x[k]["r"], x[k]["l"]) == (y[k]["r"], y[k]["l"])
            elif k == "terminal_observation":
                assert x[k].keys() == y[k].keys()
                for key in x[k]:
                    assert x[k][key].tobytes() == y[k][key].tobytes()
            else:
                assert x[k] == y[k], k


def _step_alike(ref, other, actions, before=None) -> None:
    """Step both vec envs with the same actions, asserting equal observations, rewards, dones
    and infos; ``before(t)`` runs ahead of step ``t``."""
    o_ref, o_other = ref.reset(), other.reset()
    for t, a in enumerate(actions):
        if before is not None:
            before(t)
        for k in o_ref:
            np.testing.assert_array_equal(o_ref[k], o_other[k])
        o_ref, r_ref, d_ref, i_ref = ref.step(a)
        o_other, r_other, d_other, i_other = other.step(a)
        np.testing.assert_array_equal(r_ref, r_other)
        np.testing.assert_array_equal(d_ref, d_other)
        _same_infos(i_ref, i_other)
        assert ref.reset_infos == other.reset_infos
    for k in o_ref:  # the last step's observations too
        np.testing.assert_array_equal(o_ref[k], o_other[k])


@pytest.mark.parametrize("grouping", [True, False])
def test_steps_exactly_like_dummy_over_monitor(grouping: bool) -> None:
    ref, vec = _pair(3, grouping)
    try:
        assert vec.observation_space == ref.observation_space
        ref.seed(7)
        vec.seed(7)
        o_ref, o_vec = ref.reset(), vec.reset()
        assert ref.reset_infos == vec.reset_infos
        ended = 0
        for a in np.random.default_rng(2).integers(0, 9, (250, 3)):
            assert o_ref.keys() == o_vec.keys()
            for k in o_ref:
                assert o_vec[k].dtype == o_ref[k].dtype and o_vec[k].shape == o_ref[k].shape
                assert o_ref[k].tobytes() == np.ascontiguousarray(o_vec[k]).tobytes(), k
            o_ref, r_ref, d_ref, i_ref = ref.step(a)
            o_vec, r_vec, d_vec, i_vec = vec.step(a)
            assert r_vec.dtype == r_ref.dtype and r_ref.tobytes() == r_vec.tobytes()
            np.testing.assert_array_equal(d_ref, d_vec)
            _same_infos(i_ref, i_vec)
            assert ref.reset_infos == vec.reset_infos
            ended += int(d_ref.sum())
        assert ended >= 5  # auto-resets were compared, not only running episodes
    finally:
        ref.close()
        vec.close()


def _through_pipe_or_channel(sh, replies_by_pipe):
    """Count the helper's step replies that came through the pipe, not the channel."""
    reply = sh._reply

    def counted(remote):
        out = reply(remote)
        if isinstance(out, tuple) and len(out) == 5:  # a step's reply
            replies_by_pipe.append(1)
        return out

    sh._reply = counted


@pytest.mark.parametrize(
    ("slab", "dtype", "by_pipe", "local"),
    [
        (None, np.int64, False, None),  # SB3's actions: the shared channel
        (None, np.int64, False, 1),  # two envs in the helper (train.learner_envs = 1)
        (None, np.int32, True, None),  # other actions: the pipe
        ("small", np.int64, True, None),  # replies too big for the slab: the pipe
    ],
)
def test_as_shards_in_two_processes(monkeypatch, slab, dtype, by_pipe, local) -> None:
    """The helper steps through the shared channel, or the pipe, and moves its people ahead
    between steps: the episodes are the same."""
    from sango_policy import vec_env

    if not vec_env.SHARED_STEPS:  # not x86: every step through the pipe
        if slab == "small":
            pytest.skip("no shared step channel off x86")
        by_pipe = True
    if slab == "small":  # the helper's one env: room for its arrays, not for its infos
        from sango_policy.observation import observation_layout

        columns = max(b for _, b in observation_layout(OBS, True).values())
        arrays = vec_env._HEADER_WORDS * 8 + 8 + 4 * columns + 4 + 1  # header, action, row,
        # reward, done
        monkeypatch.setattr(vec_env, "SLAB_BYTES", arrays + 16)
    ref = DummyVecEnv([lambda: Monitor(_env()) for _ in range(3)])
    sh = ShardedVecEnv([_env for _ in range(3)], 2, SangoVecEnv, local)
    piped: list[int] = []
    try:
        assert (sh._channels[0] is not None) == vec_env.SHARED_STEPS
        # Monitor's episode records are in the infos: SB3's evaluate_policy reads them when
        # the envs say they are Monitor-wrapped, as DummyVecEnv over Monitor says.
        for wrapper in (Monitor, gym.Wrapper, gym.ObservationWrapper):
            assert sh.env_is_wrapped(wrapper) == ref.env_is_wrapped(wrapper), wrapper
        _through_pipe_or_channel(sh, piped)
        ref.seed(3)
        sh.seed(3)
        acts = np.random.default_rng(4).integers(0, 9, (120, 3)).astype(dtype)
        _step_alike(ref, sh, acts)
    finally:
        ref.close()
        sh.close()
    assert len(piped) == (120 if by_pipe else 0)


class _FailsOnEight(SangoEnv):
    def advance(self, action):
        if action == 8:
            raise RuntimeError("boom in a shared step")
        return super().advance(action)


def test_a_shared_step_error_names_the_cause_and_a_dead_helper_is_reported() -> None:
    from sango_policy.vec_env import SHARED_STEPS, WorkerError

    sh = ShardedVecEnv(
        [lambda: _FailsOnEight(scenario="cog-simple") for _ in range(2)], 2, SangoVecEnv
    )
    try:
        assert (sh._channels[0] is not None) == SHARED_STEPS
        sh.reset()
        with pytest.raises(WorkerError, match="boom in a shared step"):
            sh.step(np.array([0, 8]))  # env 1 lives in the helper
        obs, *_ = sh.step(np.array([0, 0]))  # the channel is still in step
        assert obs["scan"].shape[0] == 2
        sh._procs[0].kill()
        sh._procs[0].join()
        with pytest.raises(WorkerError, match="died"):
            sh.step(np.array([0, 0]))
    finally:
        sh.close()
    assert not any(p.is_alive() for p in sh._procs)


def test_ppo_learns_the_same_weights(monkeypatch, tmp_path) -> None:
    """... and, without a TensorBoard directory, learns without leaving SB3's empty log
    directory in the temporary directory (as SB3's default logger does on every learn)."""
    torch.set_num_threads(1)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cfg = TrainConfig(n_steps=64, batch_size=64, n_epochs=2, net_arch=(16,))
    ref, vec = _pair(2)
    try:
        params = []
        for venv in (ref, vec):
            model = make_ppo(venv, cfg, seed=0)
            model.learn(total_timesteps=256)
            params.append([p.detach().clone() for p in model.policy.parameters()])
        for a, b in zip(*params, strict=True):
            assert torch.equal(a, b)
    finally:
        ref.close()
        vec.close()
    assert not list(tmp_path.glob("SB3-*"))


def test_refuses_mixed_spaces_and_other_envs() -> None:
    with pytest.raises(PolicyError, match="same way"):
        SangoVecEnv([lambda: _env(True), lambda: _env(False)])
    with pytest.raises(PolicyError, match="SangoEnvs only"):
        SangoVecEnv([lambda: Monitor(_env())])


def test_batch_rows_are_single_observations() -> None:
    rng = np.random.default_rng(0)
    inputs = []
    for name in ("env-1", "cog-complex"):
        w = SangoWorld(get_scenario(name).config, WorldConfig(observation=OBS), seed=3)
        for _ in range(40):
            info, _ = w.step(int(rng.integers(9)))
            if info.reached_goal or info.timeout:
                w.reset(int(rng.integers(100)))
            inputs.append(w.observation_input())
    for grouping in (True, False):
        batch = build_observations(inputs, OBS, grouping)
        for e, inp in enumerate(inputs):
            one = build_observation(inp, OBS, grouping)
            assert one.keys() == batch.keys()
            for k in one:
                assert one[k].tobytes() == batch[k][e].tobytes()


@pytest.mark.parametrize("demonstrator", ["waypoint", "predictive"])
def test_lockstep_demonstrations_are_the_sequential_ones(demonstrator: str) -> None:
    from sango_policy.pretrain import collect_demos

    kw = dict(observation=OBS, demonstrator=demonstrator)
    n = 260 if demonstrator == "waypoint" else 90
    scen = ("cog-simple", "cog-complex")
    one_obs, one_act = collect_demos(scen, True, n, 4, lockstep=1, **kw)
    assert len(one_act) == n
    for lockstep, processes in ((5, 1), (3, 2)):
        obs, act = collect_demos(scen, True, n, 4, lockstep=lockstep, processes=processes, **kw)
        assert one_act.tobytes() == act.tobytes()
        assert one_obs.keys() == obs.keys()
        for k in one_obs:
            assert one_obs[k].shape[0] == n and one_obs[k].tobytes() == obs[k].tobytes()


def test_demonstrations_collected_in_the_background_are_the_sequential_ones(monkeypatch) -> None:
    """DemoCollection's processes collect while this one goes on; their pairs are the ones a
    single process collects; close() before the result ends them; a failing one is named."""
    import time

    from sango_policy import pretrain

    scen = ("cog-simple", "cog-complex")
    one_obs, one_act = pretrain.collect_demos(scen, True, 150, 2, observation=OBS)
    bg = pretrain.DemoCollection(scen, True, 150, 2, observation=OBS, processes=2)
    workers = list(bg._procs)
    time.sleep(0.3)  # the caller's own work meanwhile
    obs, act = bg.result()
    assert len(workers) == 2 and not any(p.is_alive() for p in workers)
    with pytest.raises(PolicyError, match="already collected"):
        bg.result()
    assert act.tobytes() == one_act.tobytes()
    assert all(obs[k].tobytes() == one_obs[k].tobytes() for k in one_obs)
    early = pretrain.DemoCollection(scen, True, 10_000, 2, observation=OBS, processes=2)
    procs = list(early._procs)
    early.close()
    assert procs and not any(p.is_alive() for p in procs)

    def boom(self, specs, n_steps, lockstep):
        raise RuntimeError("boom in a demonstration")

    monkeypatch.setattr(pretrain._Demonstrator, "run", boom)
    with pytest.raises(PolicyError, match=r"(?s)demonstration process failed.*boom"):
        pretrain.DemoCollection(scen, True, 50, 2, observation=OBS, processes=2).result()


def test_episodes_started_ahead_are_the_ones_a_reset_starts() -> None:
    """prepare_next (what a helper does while it waits) changes no episode: two envs with the
    same seed, one always starting its next episode ahead (on a second world of each MOSANG
    scenario, sharing the first's static world), step identically through many episodes."""
    make = lambda: SangoEnv(  # noqa: E731
        scenarios=("env-1", "cog-simple"), reward=reward_preset("social"), observation=OBS
    )
    plain, ahead = make(), make()
    o1, i1 = plain.reset(seed=11)
    o2, i2 = ahead.reset(seed=11)
    rng = np.random.default_rng(5)
    episodes = twins = 0
    for t in range(700):
        assert i1 == i2 and all(o1[k].tobytes() == o2[k].tobytes() for k in o1), t
        while ahead.prepare_next(ahead=3):
            pass
        assert ahead.prepared_episodes == 3
        a = int(rng.integers(9))
        o1, r1, te1, tr1, i1 = plain.step(a)
        o2, r2, te2, tr2, i2 = ahead.step(a)
        assert (r1, te1, tr1) == (r2, te2, tr2)
        if te1 or tr1:
            episodes += 1
            o1, i1 = plain.reset()
            o2, i2 = ahead.reset()
            twins = max(twins, len(ahead._pool[0]))
    assert episodes >= 8 and twins >= 2
    assert ahead._pool[0][1].sim._world is ahead._pool[0][0].sim._world  # shared static world
    ahead.prepare_next()
    ahead.reset(seed=3)  # a seeded reset discards what was prepared from the old generator
    plain.reset(seed=3)
    assert ahead.prepared_episodes == 0
    for k in o1:
        assert plain.world.observe()[k].tobytes() == ahead.world.observe()[k].tobytes()


def test_helpers_start_episodes_ahead_while_idle_and_step_the_same() -> None:
    import time

    ref = DummyVecEnv([lambda: Monitor(_env()) for _ in range(2)])
    sh = ShardedVecEnv([_env for _ in range(2)], 2, SangoVecEnv)
    try:
        ref.seed(9)
        sh.seed(9)

        def idle(t: int) -> None:
            if t % 10 == 0:  # the learner "updates": the helper prepares its next episodes
                deadline = time.monotonic() + 10.0
                while sh.get_attr("prepared_episodes", indices=[1])[0] < 1:
                    assert time.monotonic() < deadline, "the idle helper prepared nothing"
                    time.sleep(0.05)  # idle for longer than PREPARE_AFTER_S

        _step_alike(ref, sh, np.random.default_rng(6).integers(0, 9, (150, 2)), idle)
    finally:
        ref.close()
        sh.close()


def test_a_step_flags_the_episodes_it_starts_inline() -> None:
    """SangoVecEnv raises its ``starting`` flags while a step starts an episode that was not
    started ahead, and only then (what the other side of a step channel reads)."""
    vec = SangoVecEnv([_env])
    flag = np.zeros(1, dtype=np.int64)
    vec.starting = [flag]
    env = vec.envs[0]
    begin, seen = env.begin, []

    def spy(**kw):
        seen.append((int(flag[0]), env.prepared_episodes))
        return begin(**kw)

    env.begin = spy
    vec.seed(1)
    vec.reset()
    seen.clear()
    rng = np.random.default_rng(0)
    try:
        for _ in range(2000):
            if len(seen) >= 6:
                break
            if len(seen) % 2:  # every other episode is started ahead
                env.prepare_next()
            vec.step(rng.integers(0, 9, 1))
            assert flag[0] == 0
    finally:
        vec.close()
    assert len(seen) >= 6
    assert {(1, 0), (0, 1)} <= set(seen)
    assert all(f == int(p == 0) for f, p in seen)


_LEARNER_PID = __import__("os").getpid()


class _SlowInHelper(SangoEnv):
    """Steps 30 ms slower in a helper process, so the learner always waits for its reply."""

    def advance(self, action):
        import os
        import time

        if os.getpid() != _LEARNER_PID:
            time.sleep(0.03)
        return super().advance(action)


def test_the_learner_starts_episodes_ahead_while_a_helper_starts_one_inline() -> None:
    """While the helper says it is starting an episode inline, the waiting learner starts its
    own envs' next episodes ahead; otherwise it does not; the episodes stay the same."""
    from sango_policy import vec_env

    if not vec_env.SHARED_STEPS:
        pytest.skip("no shared step channel off x86")
    make = lambda: _SlowInHelper(  # noqa: E731
        scenarios=("cog-simple", "cog-complex"), reward=reward_preset("social"), observation=OBS
    )
    ref = DummyVecEnv([lambda: Monitor(make()) for _ in range(2)])
    sh = ShardedVecEnv([make, make], 2, SangoVecEnv)  # env 0 here, env 1 in the helper
    try:
        chan = sh._channels[0][0]
        local = sh._local.envs[0]
        ref.seed(5)
        sh.seed(5)
        counts = []

        def before(t: int) -> None:
            counts.append(local.prepared_episodes)
            chan.helper_starting[0] = int(10 <= t < 20)  # as if the helper started inline

        _step_alike(ref, sh, np.random.default_rng(7).integers(0, 9, (40, 2)), before)
    finally:
        ref.close()
        sh.close()
    assert counts[:11] == [0] * 11  # none started ahead before the flag
    assert max(counts[11:21]) >= 1  # started ahead while it was up


def test_a_waiting_helper_starts_episodes_ahead_while_the_learner_starts_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A helper waiting for a step starts its envs' next episodes ahead at once while the
    learner's flag says it is starting an episode inline, until every env has its episodes
    started ahead; with the flag down it waits PREPARE_AFTER_S first."""
    from types import SimpleNamespace

    from sango_policy import vec_env

    # One fake clock for the helper's loop and the learner, 0.1 ms a reading: the order of
    # "posted after 5 ms" and "PREPARE_AFTER_S = 15 ms" holds however the machine is loaded
    # (on the real clock a stall of a few ms between two lines broke it).
    now = [0.0]

    def clock() -> float:
        now[0] += 1e-4
        return now[0]

    monkeypatch.setattr(vec_env, "time", SimpleNamespace(perf_counter=clock))

    class Learner:  # the learner's side of a step channel, as a helper sees it
        def __init__(self, starting: int, post_after: float) -> None:
            self.learner_starting = np.array([starting], dtype=np.int64)
            self.at = now[0] + post_after

        def posted(self) -> bool:
            return clock() >= self.at

    class Pipe:
        def poll(self, timeout: float = 0.0) -> bool:
            return False

    calls: list[float] = []

    def prepare() -> bool:
        calls.append(now[0])
        return len(calls) < 3  # the third start fills every env's episodes ahead

    assert vec_env.PREPARE_AFTER_S > 0.005
    chan = Learner(1, 0.005)
    assert vec_env._next_command(Pipe(), chan, prepare) == ("shared step", None)
    assert len(calls) == 3  # at once, then no more: nothing was left to start
    calls.clear()
    chan = Learner(0, 0.005)
    assert vec_env._next_command(Pipe(), chan, prepare) == ("shared step", None)
    assert calls == []  # posted before PREPARE_AFTER_S: the helper only waited


def test_a_state_with_fewer_velocities_is_observed_alone_as_in_a_batch() -> None:
    """Without a velocity per person (a direct API call), people are held still in 'moves' as
    in 'people', and a batch neighbour's velocities are never read."""
    from dataclasses import replace

    w = SangoWorld(get_scenario("cog-complex").config, WorldConfig(observation=OBS), seed=1)
    inp = w.observation_input()
    short = replace(
        inp,
        people_xy=inp.people_xy[:2] if len(inp.people_xy) >= 2 else np.ones((2, 2)),
        people_vel=np.zeros((1, 2)),
    )
    fast = replace(inp, people_vel=np.ones_like(inp.people_vel))
    still = replace(short, people_vel=np.zeros((2, 2)))
    alone = build_observation(short, OBS, True)
    batch = build_observations([short, fast], OBS, True)
    for k in alone:
        assert alone[k].tobytes() == batch[k][0].tobytes(), k
    assert alone["moves"].tobytes() == build_observation(still, OBS, True)["moves"].tobytes()


def test_a_new_generator_drops_episodes_drawn_ahead_and_a_failed_start_is_raised_at_reset() -> (
    None
):
    env = _env()
    env.reset(seed=2)
    env.prepare_next(ahead=2)
    env.prepare_next(ahead=2)
    assert env.prepared_episodes == 2
    env.np_random = np.random.default_rng(8)
    assert env.prepared_episodes == 0

    calls = []

    def failing(spare: bool) -> None:
        calls.append(spare)
        raise RuntimeError("no start/goal pair")

    env._start = failing  # type: ignore[method-assign]
    assert env.prepare_next(ahead=3)  # the error is kept, not raised in the helper
    assert not env.prepare_next(ahead=3)  # nothing is drawn past a failed start
    with pytest.raises(RuntimeError, match="no start/goal pair"):
        env.reset()
    assert calls == [True]


def _mix_env() -> SangoEnv:
    # MOSANG worlds only (static: their episodes can be started elsewhere), episodes that end
    # often (contact ends them under the social reward).
    return SangoEnv(
        scenarios=("env-1", "env-2", "env-3"), reward=reward_preset("social"), observation=OBS
    )


def test_episodes_started_elsewhere_are_the_ones_a_reset_starts() -> None:
    """An env whose draws another env starts (start_elsewhere / start_here / the bytes) steps
    exactly as one that starts its own; draws whose bytes never come, or come after the
    reset, are started where they were drawn, the same episodes; a seeded reset drops them."""
    plain, here, there = _mix_env(), _mix_env(), _mix_env()
    assert here.starts_elsewhere and not _env().starts_elsewhere  # COG halls are not static
    o1, _ = plain.reset(seed=4)
    o2, _ = here.reset(seed=4)
    rng = np.random.default_rng(8)
    shipped = locally = episodes = 0
    for t in range(900):
        assert all(o1[k].tobytes() == o2[k].tobytes() for k in o1), t
        while (entry := here.start_elsewhere(3)) is not None:
            if rng.random() < 0.25:
                continue  # its bytes never come: started here when a reset comes to it
            data = there.start_here(entry.k, entry.seed, here.scenario_names[entry.k])
            assert data is not None
            entry.payload = lambda data=data: data
        a = int(rng.integers(9))
        o1, r1, te1, tr1, _ = plain.step(a)
        o2, r2, te2, tr2, _ = here.step(a)
        assert (r1, te1, tr1) == (r2, te2, tr2), t
        if te1 or tr1:
            episodes += 1
            arrived = here._prepared[0].payload is not None
            shipped, locally = shipped + arrived, locally + (not arrived)
            o1, _ = plain.reset()
            o2, _ = here.reset()
            world = here.world
            assert world.sim.grid is here._pool[here._k][0].sim.grid  # the static world shared
    assert episodes >= 12 and shipped >= 4 and locally >= 1, (episodes, shipped, locally)
    entry = here.start_elsewhere(4)
    assert entry is not None
    here.reset(seed=1)
    assert entry.dropped and here.prepared_episodes == 0
    assert there.start_here(0, 5, "env-2") is None  # not that scenario there


def test_a_simulator_sent_elsewhere_goes_on_exactly_and_shares_the_static_world() -> None:
    from sango_sim.simulator import Simulator

    cfg = get_scenario("env-2").config
    sender, receiver = Simulator(cfg, seed=0), Simulator(cfg, seed=0)
    sender.reset(7)
    data = sender.dumps_episode()
    assert data is not None
    sent = Simulator.loads_episode(data, static_of=receiver)
    assert sent.grid is receiver.grid and sent.lidar is receiver.lidar
    assert sent.crowd.plan is receiver.crowd.plan and sent.goal_path.grid is receiver.grid
    assert sent.crowd.rng is sent.rng  # one generator, as in the simulator that sent it
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = int(rng.integers(9))
        i1, i2 = sender.step(a), sent.step(a)
        assert sender.crowd.pos.tobytes() == sent.crowd.pos.tobytes()
        assert sender.last_scan.tobytes() == sent.last_scan.tobytes()
        assert (i1.geo_dist_to_goal_m, i1.collision) == (i2.geo_dist_to_goal_m, i2.collision)
    other = Simulator(get_scenario("env-1").config, seed=0)
    with pytest.raises(ValueError, match="not an episode of this"):
        Simulator.loads_episode(data, static_of=other)
    tagged = sender.dumps_episode(tag=7)
    assert tagged is not None
    Simulator.loads_episode(tagged, static_of=receiver, tag=7)
    with pytest.raises(ValueError, match="the episode of tag 7, not 8"):
        Simulator.loads_episode(tagged, static_of=receiver, tag=8)
    assert Simulator(get_scenario("cog-simple").config, seed=0).dumps_episode() is None


@pytest.mark.parametrize(
    "scenarios, pause_every", [(("env-2",), 20), (("env-1", "env-2", "env-3"), 40)]
)
def test_a_helper_starts_the_learners_episodes_while_it_updates_and_steps_the_same(
    scenarios: tuple[str, ...], pause_every: int
) -> None:
    """With the learner's envs' episodes started by the helper (during the learner's
    "updates", as sleeps here) and loaded by the learner, every step is the same as in one
    process, and many of those episodes did come from the helper. One scenario and frequent
    pauses: a simulator handed to the wrong draw would be of the same scenario, and show."""
    import time

    def make() -> SangoEnv:
        return SangoEnv(scenarios=scenarios, reward=reward_preset("social"), observation=OBS)

    ref = SangoVecEnv([make for _ in range(2)])
    sh = ShardedVecEnv([make for _ in range(2)], 2, SangoVecEnv)
    try:
        if not sh._elsewhere:
            pytest.skip("the step channel is not used on this machine")
        ref.seed(3)
        sh.seed(3)

        def waiting() -> bool:
            """Some episode asked of the helper (and still wanted) has not arrived."""
            arrived = {token for mail in sh._mail for _, token in mail.arrived()}
            return any(
                token not in arrived and not entry.dropped
                for token, (entry, _) in sh._asked.items()
            )

        def update(t: int) -> None:
            if t % pause_every == pause_every - 1:
                time.sleep(0.12)  # longer than PREPARE_AFTER_S: the helper starts some
                # ... and on a loaded machine, however long it takes it (up to 5 s).
                deadline = time.monotonic() + 5.0
                while waiting() and time.monotonic() < deadline:
                    time.sleep(0.02)

        _step_alike(ref, sh, np.random.default_rng(2).integers(0, 9, (700, 2)), update)
        assert sh.started_elsewhere >= 8, sh.started_elsewhere
        assert len(sh._claimed) <= 1 + PREPARE_AHEAD  # slots are given back as they are taken
    finally:
        ref.close()
        sh.close()
