"""Training end to end with a tiny budget: CSV, checkpoint, resume, plots, env processes."""

import csv
from pathlib import Path

from sango_policy.training import TrainConfig, train
from sango_tools.plots import make_plots


def _tiny(**overrides) -> TrainConfig:
    base = dict(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, net_arch=(8,), bc_epochs=1)
    return TrainConfig(**{**base, **overrides})


def test_train_resume_and_plot(tmp_path) -> None:
    cfg = _tiny(checkpoint_every=128, bc_demo_steps=300)
    out = tmp_path / "run"
    train(("cog-simple",), True, 256, 0, out, cfg, progress=False)
    assert (out / "model.zip").is_file() and (out / "checkpoint.zip").is_file()
    assert (out / "bc.json").is_file()
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    assert rows and {"discomfort", "group_intrusion_pct", "return"} <= set(rows[0])
    train(("cog-simple",), True, 512, 0, out, cfg, resume=out, progress=False)
    from stable_baselines3 import PPO

    assert PPO.load(out / "model.zip").num_timesteps >= 512
    pngs = make_plots(tmp_path, tmp_path / "fig")
    assert all(p.stat().st_size > 0 for p in pngs)


def test_training_writes_the_same_episodes_with_one_or_two_processes(tmp_path) -> None:
    logs = []
    for procs in (1, 2):
        out = tmp_path / f"p{procs}"
        cfg = _tiny(env_processes=procs, bc_demo_steps=200)
        train(("cog-simple",), True, 640, 3, out, cfg, progress=False)
        with (out / "episodes.csv").open() as f:
            logs.append([{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)])
    assert len(logs[0]) > 5
    assert logs[0] == logs[1]


def test_dagger_rounds_add_labelled_student_states(tmp_path) -> None:
    import json

    cfg = _tiny(bc_demonstrator="predictive", bc_demo_steps=60, bc_dagger_iters=1)
    train(("env-1",), False, 128, 0, tmp_path / "d", cfg, progress=False)
    bc = json.loads((tmp_path / "d" / "bc.json").read_text())
    assert bc["demo_steps"] == 120 and len(bc["accuracy_per_round"]) == 2
    assert (tmp_path / "d" / "bc_model.zip").is_file()


def test_dagger_needs_a_demonstrator_that_can_label_any_state() -> None:
    import pytest

    from sango_sim.errors import ConfigError

    with pytest.raises(ConfigError, match="bc_dagger_iters"):
        TrainConfig(bc_demonstrator="clairvoyant", bc_dagger_iters=1)


def test_the_predictive_demonstrator_needs_a_step_cost() -> None:
    import pytest

    from sango_sim.errors import ConfigError

    with pytest.raises(ConfigError, match="bc_step_cost"):
        TrainConfig(bc_demonstrator="predictive", bc_step_cost=0.0)


def test_move_features_train_resume_and_evaluate(tmp_path) -> None:
    """A model trained with observation.move_features keeps them on resume (run.json) and
    is evaluated with them: the eval builds the observation its model was trained on."""
    import json

    from sango_policy.agents.ppo import model_observation_config
    from sango_policy.evaluation import evaluate
    from sango_policy.observation import ObservationConfig
    from sango_sim.scenarios import get_scenario

    cfg = _tiny(bc_demo_steps=200)
    out = tmp_path / "moves"
    # max_speed_mps does not change the observation space: only the record in the zip tells it.
    obs = ObservationConfig(move_features=True, max_speed_mps=3.0)
    train(("cog-simple",), True, 128, 0, out, cfg, progress=False, observation=obs)
    assert json.loads((out / "run.json").read_text())["observation"]["move_features"] is True
    assert model_observation_config(out / "bc_model.zip") == obs
    train(("cog-simple",), True, 256, 0, out, cfg, resume=out, progress=False)
    assert model_observation_config(out / "model.zip") == obs
    assert model_observation_config(out / "checkpoint.zip") == obs
    assert not model_observation_config(tmp_path / "missing.zip").move_features
    res = evaluate("cog-simple", get_scenario("cog-simple").config, 1, 0,
                   str(out / "model.zip"), True)  # fmt: skip
    assert res["episodes"] == 1


def test_model_observation_record_old_and_bad(tmp_path) -> None:
    """Zips without the record (older models) fall back to what their observation space
    tells; a corrupt record is an error naming the file, not a silent default."""
    import zipfile

    import pytest

    from sango_policy.agents.ppo import OBSERVATION_ENTRY, model_observation_config
    from sango_policy.errors import PolicyError
    from sango_policy.observation import ObservationConfig

    out = tmp_path / "run"
    obs = ObservationConfig(move_features=True, max_speed_mps=3.0)
    train(("cog-simple",), True, 64, 0, out, _tiny(), progress=False, observation=obs)
    with zipfile.ZipFile(out / "model.zip") as z:
        entries = {n: z.read(n) for n in z.namelist()}
    assert OBSERVATION_ENTRY in entries

    def rewrite(name: str, record: bytes | None) -> Path:
        path = tmp_path / name
        with zipfile.ZipFile(path, "w") as z:
            for n, data in entries.items():
                if n != OBSERVATION_ENTRY:
                    z.writestr(n, data)
            if record is not None:
                z.writestr(OBSERVATION_ENTRY, record)
        return path

    old = model_observation_config(rewrite("old.zip", None))
    assert old == ObservationConfig(move_features=True)  # max_speed_mps unknown: the default
    for bad in (b"not json", b"[1, 2]", b'{"k_people": 0}', b'{"no_such_field": 1}'):
        with pytest.raises(PolicyError, match=r"bad\.zip"):
            model_observation_config(rewrite("bad.zip", bad))
