"""The sharded vec env steps the same episodes as SB3's DummyVecEnv, reports helper errors,
and leaves no process behind."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from sango_policy.env import SangoEnv
from sango_policy.errors import PolicyError
from sango_policy.training import TrainConfig
from sango_policy.vec_env import ShardedVecEnv, WorkerError


def _fns(n: int) -> list:
    return [lambda: SangoEnv(scenario="cog-simple") for _ in range(n)]


def test_sharded_steps_exactly_like_dummy() -> None:
    ref, sh = DummyVecEnv(_fns(3)), ShardedVecEnv(_fns(3), 2)
    try:
        assert sh.num_envs == 3 and sh.observation_space == ref.observation_space
        ref.seed(5)
        sh.seed(5)
        o_ref, o_sh = ref.reset(), sh.reset()
        acts = np.random.default_rng(1).integers(0, 9, (300, 3))
        dones = 0
        for a in acts:
            for k in o_ref:
                np.testing.assert_array_equal(o_ref[k], o_sh[k])
            o_ref, r_ref, d_ref, i_ref = ref.step(a)
            o_sh, r_sh, d_sh, i_sh = sh.step(a)
            np.testing.assert_array_equal(r_ref, r_sh)
            np.testing.assert_array_equal(d_ref, d_sh)
            assert [i.get("episode_metrics") for i in i_ref] == [
                i.get("episode_metrics") for i in i_sh
            ]
            dones += int(d_ref.sum())
        assert dones > 0  # episodes ended and were reset inside the helper too
        sh.set_attr("grouping", False, indices=[0, 2])
        assert sh.get_attr("grouping") == [False, True, False]
        assert sh.get_attr("grouping", indices=[2]) == [False]
        assert sh.env_method("get_wrapper_attr", "grouping", indices=[1, 2]) == [True, False]
    finally:
        ref.close()
        sh.close()
    assert not any(p.is_alive() for p in sh._procs)


class _Explodes(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(9)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {}

    def step(self, action):
        if action == 8:
            raise RuntimeError("boom in step")
        return np.zeros(2, np.float32), 0.0, False, False, {}


def test_helper_error_names_the_cause_and_the_env_stays_usable() -> None:
    sh = ShardedVecEnv([_Explodes, _Explodes], 2)
    try:
        sh.reset()
        with pytest.raises(WorkerError, match="boom in step"):
            sh.step(np.array([0, 8]))  # env 1 lives in the helper
        obs, *_ = sh.step(np.array([0, 0]))  # every pipe is still in step
        assert obs.shape == (2, 2)
    finally:
        sh.close()
    assert not any(p.is_alive() for p in sh._procs)


def test_more_processes_than_envs_is_refused_by_the_vec_env_not_the_config() -> None:
    TrainConfig(n_envs=1)  # the default two processes: training uses one per env at most
    with pytest.raises(PolicyError, match=r"train\.env_processes"):
        ShardedVecEnv(_fns(2), 3)


def test_learner_envs_choose_the_first_shard_and_the_helpers_share_the_rest() -> None:
    fns = [_Explodes] * 5
    for local, shards in ((1, [1, 2, 2]), (3, [3, 1, 1])):
        sh = ShardedVecEnv(fns, 3, local=local)
        try:
            assert [len(r) for r in sh._shards] == shards
            assert [i for r in sh._shards for i in r] == list(range(5))
            assert sh.reset().shape == (5, 2)
        finally:
            sh.close()
    for bad in (0, 4):
        with pytest.raises(PolicyError, match=r"train\.learner_envs must be in 1\.\.3"):
            ShardedVecEnv(fns, 3, local=bad)
    with pytest.raises(PolicyError, match=r"train\.learner_envs must be 5 with one process"):
        ShardedVecEnv(fns, 1, local=2)  # not a shard of 2 posing as 5 envs
    # Training caps the value at what leaves each helper an env.
    assert TrainConfig(n_envs=4, env_processes=2, learner_envs=5).local_envs() == 3
    assert TrainConfig(n_envs=4, env_processes=1, learner_envs=1).local_envs() == 4
    assert TrainConfig(n_envs=2, env_processes=3, learner_envs=2).local_envs() == 1
    assert TrainConfig(n_envs=4).local_envs() is None  # the default: an even split


class _Counting(gym.Env):
    """Ends every episode after 3 steps; reset_info counts the resets."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(9)

    def __init__(self, k: int = 0) -> None:
        self.k, self.resets, self.t = k, 0, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.resets, self.t = self.resets + 1, 0
        return np.zeros(2, np.float32), {"resets": self.resets}

    def step(self, action):
        self.t += 1
        return np.zeros(2, np.float32), 0.0, self.t >= 3, False, {}


def test_queries_answer_in_the_order_asked_and_reset_infos_follow_auto_resets() -> None:
    fns = [lambda k=k: _Counting(k) for k in range(4)]
    ref, sh = DummyVecEnv(fns), ShardedVecEnv(fns, 3)
    try:
        for idx in ([3, 0], [-1], 2, None, [1, 3, 2]):
            assert sh.get_attr("k", idx) == ref.get_attr("k", idx)
            assert sh.env_method("get_wrapper_attr", "k", indices=idx) == ref.env_method(
                "get_wrapper_attr", "k", indices=idx
            )
        with pytest.raises(IndexError):
            sh.get_attr("k", [4])
        ref.reset()
        sh.reset()
        for _ in range(7):
            ref.step(np.zeros(4, int))
            sh.step(np.zeros(4, int))
            assert sh.reset_infos == ref.reset_infos
    finally:
        ref.close()
        sh.close()


def _fails_to_build():
    raise RuntimeError("no env for you")


def test_a_failed_construction_leaves_no_helper_running() -> None:
    import multiprocessing as mp

    before = set(mp.active_children())
    with pytest.raises(WorkerError, match="no env for you"):
        ShardedVecEnv([_Explodes, _fails_to_build], 2)
    assert not (set(mp.active_children()) - before)


def test_a_dead_helper_is_a_worker_error_and_close_still_works() -> None:
    sh = ShardedVecEnv([_Explodes, _Explodes, _Explodes], 3)
    sh.reset()
    sh._procs[0].kill()
    sh._procs[0].join()
    with pytest.raises(WorkerError):
        sh.step(np.zeros(3, int))
    sh.close()
    assert not any(p.is_alive() for p in sh._procs)


def test_a_closed_vec_env_says_it_is_closed() -> None:
    """Used after close(), it said "an env helper process died"."""
    sh = ShardedVecEnv([_Explodes, _Explodes], 2)
    sh.reset()
    sh.close()
    for use in (lambda: sh.step(np.zeros(2, int)), sh.reset, lambda: sh.get_attr("spec")):
        with pytest.raises(WorkerError, match=r"used after close\(\)"):
            use()
    sh.close()  # a second close is harmless
