"""The warm start's shortcuts change nothing: cloning fits the action distribution alone, with
the weights the full evaluate_actions pass (policy and value heads) gives, and demonstration
steps skip the reward and metrics, with the episode going on as under a priced step."""

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor

from sango_policy.observation import ObservationConfig
from sango_policy.pretrain import behaviour_clone
from sango_policy.training import TrainConfig, make_ppo, make_vec_env
from sango_policy.world import SangoWorld, WorldConfig
from sango_sim.scenarios import scenario_config


def _reference_clone(model, obs, actions, epochs, batch_size=256, seed=0):
    policy = model.policy
    rng = np.random.default_rng(seed)
    tobs = {k: torch.as_tensor(v) for k, v in obs.items()}
    tact = torch.as_tensor(actions)
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(len(actions))
        for start in range(0, len(actions), batch_size):
            idx = torch.as_tensor(order[start : start + batch_size])
            _, log_prob, _ = policy.evaluate_actions(
                {k: v[idx] for k, v in tobs.items()}, tact[idx]
            )
            loss = -log_prob.mean()
            policy.optimizer.zero_grad()
            loss.backward()
            policy.optimizer.step()
    policy.set_training_mode(False)


def _random_pairs(space, n=700):  # 700: two full batches and a short one
    rng = np.random.default_rng(3)
    obs = {
        k: rng.uniform(-1, 1, size=(n, *s.shape)).astype(np.float32)
        for k, s in space.spaces.items()
    }
    return obs, rng.integers(9, size=n)


def test_clone_weights_equal_the_evaluate_actions_loop():
    """SB3's default extractor has no weights: cloning extracts every row's features once."""
    torch.set_num_threads(1)
    venv = make_vec_env(("cog-simple",), True, 2, 0)
    try:
        obs, actions = _random_pairs(venv.observation_space)
        fresh = make_ppo(venv, TrainConfig(), seed=0).policy.state_dict()
        fast, ref = make_ppo(venv, TrainConfig(), seed=0), make_ppo(venv, TrainConfig(), seed=0)
        assert not list(fast.policy.pi_features_extractor.parameters())
        behaviour_clone(fast, obs, actions, epochs=2, seed=5)
        _reference_clone(ref, obs, actions, epochs=2, seed=5)
    finally:
        venv.close()
    a, b = fast.policy.state_dict(), ref.policy.state_dict()
    assert a.keys() == b.keys() == fresh.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    moved = {k for k in a if not torch.equal(a[k], fresh[k])}
    assert any(k.startswith("action_net") for k in moved)
    assert not any(k.startswith("value_net") for k in moved)  # the loss does not reach it


class _LearnedExtractor(BaseFeaturesExtractor):
    def __init__(self, space):
        super().__init__(space, features_dim=16)
        self.flat = CombinedExtractor(space)
        self.linear = torch.nn.Linear(self.flat.features_dim, 16)

    def forward(self, obs):
        return torch.tanh(self.linear(self.flat(obs)))


def test_clone_trains_a_learned_extractor_as_the_evaluate_actions_loop():
    """An extractor with weights is trained too, so it runs on every minibatch."""
    torch.set_num_threads(1)
    venv = make_vec_env(("cog-simple",), True, 2, 0)
    try:
        obs, actions = _random_pairs(venv.observation_space)

        def model():
            torch.manual_seed(0)
            kw = {"features_extractor_class": _LearnedExtractor, "net_arch": [32]}
            return PPO("MultiInputPolicy", venv, policy_kwargs=kw, seed=0, device="cpu")

        fresh, fast, ref = model().policy.state_dict(), model(), model()
        behaviour_clone(fast, obs, actions, epochs=2, seed=5)
        _reference_clone(ref, obs, actions, epochs=2, seed=5)
    finally:
        venv.close()
    a, b = fast.policy.state_dict(), ref.policy.state_dict()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    key = "features_extractor.linear.weight"
    assert not torch.equal(a[key], fresh[key])  # the loss reaches the extractor's weights


def test_unpriced_steps_go_on_as_priced_ones():
    cfg = WorldConfig(grouping=True, observation=ObservationConfig(move_features=True))
    rng = np.random.default_rng(0)
    for name in ("env-2", "cog-complex"):
        priced = SangoWorld(scenario_config(name), cfg, seed=4)
        unpriced = SangoWorld(scenario_config(name), cfg, seed=4)
        priced.begin(11)
        unpriced.begin(11)
        for _ in range(60):
            a = int(rng.integers(9))
            want, _ = priced.step(a)
            got = unpriced.step_unpriced(a)
            assert vars(got).keys() == vars(want).keys()
            for k, v in vars(want).items():
                assert np.asarray(getattr(got, k)).tobytes() == np.asarray(v).tobytes(), k
            assert unpriced.groups == priced.groups
            for k, v in priced.observe().items():
                assert unpriced.observe()[k].tobytes() == v.tobytes(), k
            if want.reached_goal or want.timeout:
                break
        assert unpriced.stats.steps == 0 < priced.stats.steps  # nothing was measured
