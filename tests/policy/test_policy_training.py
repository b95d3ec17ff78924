"""Training end to end with a tiny budget: CSV, checkpoint, resume, plots, env processes."""

import csv
import os
from pathlib import Path

import pytest

from sango_policy.training import TrainConfig, train
from sango_sim.errors import ConfigError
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
    from sango_policy.agents.ppo import load_ppo

    assert load_ppo(out / "model.zip").num_timesteps >= 512
    pngs = make_plots(tmp_path, tmp_path / "fig")
    assert all(p.stat().st_size > 0 for p in pngs)


def test_training_writes_the_same_episodes_with_one_or_two_processes(tmp_path) -> None:
    """Envs and demonstrations in the learner's process, or each in two processes."""
    logs = []
    for procs in (1, 2):
        out = tmp_path / f"p{procs}"
        cfg = _tiny(env_processes=procs, bc_processes=procs, bc_demo_steps=200)
        train(("cog-simple",), True, 640, 3, out, cfg, progress=False)
        with (out / "episodes.csv").open() as f:
            logs.append([{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)])
    assert len(logs[0]) > 5
    assert logs[0] == logs[1]
    import json

    meta = json.loads((tmp_path / "p2" / "run.json").read_text())
    # From the process's start (this test session's) and from train()'s call to PPO's start.
    assert meta["process_seconds_before_ppo"] > meta["seconds_before_ppo"] > 0


@pytest.mark.parametrize("fails", ["make_ppo", "behaviour_clone"])
def test_a_failure_before_ppo_leaves_no_process_behind(tmp_path, monkeypatch, fails) -> None:
    """Training forks its demonstration processes first, then its env processes: a failure
    while the model is built or cloned ends them all."""
    import multiprocessing

    import sango_policy.pretrain
    import sango_policy.training

    def broken(*_a, **_k):
        raise RuntimeError(f"{fails} broke")

    owner = sango_policy.training if fails == "make_ppo" else sango_policy.pretrain
    monkeypatch.setattr(owner, fails, broken)
    cfg = _tiny(env_processes=2, bc_processes=2, bc_demo_steps=200)
    before = set(multiprocessing.active_children())  # an earlier test's are not this one's
    with pytest.raises(RuntimeError, match=f"{fails} broke"):
        train(("cog-simple",), True, 128, 0, tmp_path / "r", cfg, progress=False)
    assert set(multiprocessing.active_children()) <= before


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads Linux's /proc")
def test_process_age_counts_from_the_process_start() -> None:
    import subprocess
    import sys

    code = (
        "import time; time.sleep(0.6); from sango_policy.training import process_age_s; "
        "print(process_age_s())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    age = float(out.stdout)
    # Slept 0.6 s before the import, then imported: the age is at least that (to the clock's
    # 10 ms tick) and not an uptime or a Unix time.
    assert 0.59 <= age < 60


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


def _normalizer(path: Path) -> dict:
    import json
    import zipfile

    from sango_policy.training import NORMALIZER_ENTRY

    with zipfile.ZipFile(path) as z:
        return json.loads(z.read(NORMALIZER_ENTRY))


def test_resume_keeps_the_reward_normaliser(tmp_path) -> None:
    """A run stopped at its checkpoint after N steps and resumed to 2N continues the reward
    normaliser the checkpoint recorded (JSON in the zip, no pickle).

    Equal to the uninterrupted 2N run: num_timesteps, the number of updates, and the
    normaliser's count (the env steps it has seen: without the restore, the resumed run's
    would be N + 1e-4 instead of 2N + 1e-4); and resuming with no steps left writes back the
    checkpoint's statistics bit for bit. Not equal, by design of an SB3 resume, and so not
    compared: the policy parameters and the normaliser's mean/var after 2N. The resumed
    ``learn`` resets the envs (the episodes in progress at the checkpoint are dropped, their
    running returns zeroed, and the re-made envs, seeded as at the run's start, replay their
    episodes from the beginning), and ``PPO.load`` re-seeds the RNGs with the run's seed, so
    the rollouts after N differ from the uninterrupted run's."""
    import zipfile

    import pytest

    from sango_policy.agents.ppo import load_ppo
    from sango_policy.errors import PolicyError

    n = 128  # one rollout of 2 envs x 64 steps
    cfg = _tiny(checkpoint_every=n, bc_demo_steps=0, env_processes=1)
    stopped, straight = tmp_path / "stopped", tmp_path / "straight"
    train(("cog-simple",), True, n, 0, stopped, cfg, progress=False)
    assert not (stopped / "done.npy").exists()
    at_n = _normalizer(stopped / "checkpoint.zip")
    assert at_n == _normalizer(stopped / "model.zip")
    assert at_n["num_timesteps"] == n and at_n["ret_rms"]["count"] == n + 1e-4
    assert at_n["ret_rms"]["var"] != 1.0  # not the fresh statistics

    # No steps left: what the resume restored is what it saves (the env reset zeroes returns).
    train(("cog-simple",), True, n, 0, tmp_path / "again", cfg, resume=stopped, progress=False)
    again = _normalizer(tmp_path / "again" / "model.zip")
    assert again == {**at_n, "returns": [0.0, 0.0]}

    train(("cog-simple",), True, 2 * n, 0, stopped, cfg, resume=stopped, progress=False)
    train(("cog-simple",), True, 2 * n, 0, straight, cfg, progress=False)
    resumed, uninterrupted = load_ppo(stopped / "model.zip"), load_ppo(straight / "model.zip")
    assert resumed.num_timesteps == uninterrupted.num_timesteps == 2 * n
    assert resumed._n_updates == uninterrupted._n_updates == 2
    a, b = _normalizer(stopped / "model.zip"), _normalizer(straight / "model.zip")
    assert a["ret_rms"]["count"] == b["ret_rms"]["count"] == 2 * n + 1e-4
    assert {k: a[k] for k in ("gamma", "epsilon", "clip_reward")} == {
        k: b[k] for k in ("gamma", "epsilon", "clip_reward")
    }

    # A checkpoint from before the record resumes with a warning; a bad record is an error.
    with zipfile.ZipFile(stopped / "checkpoint.zip") as z:
        entries = {name: z.read(name) for name in z.namelist()}
    for name, record, expect in (("old", None, "warn"), ("bad", b'{"ret_rms": 1}', "error")):
        d = tmp_path / name
        d.mkdir()
        (d / "run.json").write_bytes((stopped / "run.json").read_bytes())
        with zipfile.ZipFile(d / "checkpoint.zip", "w") as z:
            for e, data in entries.items():
                if e != "sango_vecnormalize.json":
                    z.writestr(e, data)
            if record is not None:
                z.writestr("sango_vecnormalize.json", record)
        if expect == "warn":
            with pytest.warns(UserWarning, match="reward-normaliser"):
                train(("cog-simple",), True, 2 * n, 0, d, cfg, resume=d, progress=False)
        else:
            with pytest.raises(PolicyError, match=r"bad/checkpoint\.zip.*sango_vecnormalize"):
                train(("cog-simple",), True, 2 * n, 0, d, cfg, resume=d, progress=False)


def test_torch_setup_changes_no_number() -> None:
    """configure_torch turns torch.distributions' argument checks off: a rollout step (sample,
    log-probability, value) and a PPO minibatch's evaluation (log-probability, entropy) of the
    shipped policy come out the same with the checks on and off, for the same seed."""
    import numpy as np
    import torch
    from stable_baselines3.common.utils import obs_as_tensor

    from sango_policy.agents.ppo import configure_torch, load_ppo

    root = Path(__file__).resolve().parents[2]
    pol = load_ppo(root / "sango_policy/sango_policy/models/mosang-eval-grouping.zip").policy
    assert not torch.distributions.Distribution._validate_args
    rng = np.random.default_rng(0)
    obs = {
        k: rng.uniform(sp.low, sp.high, (64, *sp.shape)).astype(np.float32)
        for k, sp in pol.observation_space.spaces.items()
    }
    x = obs_as_tensor(obs, "cpu")

    def outputs() -> list[torch.Tensor]:
        torch.manual_seed(0)
        with torch.no_grad():
            actions, values, log_prob = pol(x)
            v, lp, ent = pol.evaluate_actions(x, actions)
        return [actions, values, log_prob, v, lp, ent]

    off = outputs()
    torch.distributions.Distribution.set_default_validate_args(True)
    try:
        on = outputs()
    finally:
        configure_torch()
    assert all(torch.equal(a, b) for a, b in zip(off, on, strict=True))
    assert len(set(off[0].tolist())) > 1  # the sample is not one action everywhere


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="Linux's CPU affinity")
def test_demonstrations_take_the_cores_unless_told() -> None:
    assert TrainConfig(bc_processes=3).demo_processes() == 3
    assert TrainConfig().demo_processes() == min(len(os.sched_getaffinity(0)), 8)
    with pytest.raises(ConfigError, match=r"train\.bc_processes"):
        TrainConfig(bc_processes=-1)


def test_a_new_run_refuses_a_directory_holding_one_and_a_bad_record(tmp_path) -> None:
    """Training into a run directory without resuming it would append to the other run's
    episode log: refused, naming it. A resume whose run.json is not a record says so."""
    from sango_policy.errors import PolicyError

    held = tmp_path / "held"
    held.mkdir()
    (held / "episodes.csv").write_text("timesteps\n16\n")
    with pytest.raises(PolicyError, match=r"held already holds a training run \(episodes.csv\)"):
        train(("cog-simple",), True, 64, 0, held, _tiny(bc_demo_steps=0), progress=False)
    assert (held / "episodes.csv").read_text() == "timesteps\n16\n"
    other = tmp_path / "other"
    other.mkdir()
    with pytest.raises(PolicyError, match="held already holds a training run"):  # resumed into it
        train(("cog-simple",), True, 64, 0, held, _tiny(), resume=other, progress=False)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "run.json").write_text("{bad")
    with pytest.raises(PolicyError, match=r"run.json: not a run record"):
        train(("cog-simple",), True, 64, 0, bad, _tiny(), resume=bad, progress=False)


def test_plots_read_a_log_cut_off_mid_row(tmp_path) -> None:
    """A run still training (or killed) may end in half a row: the complete rows plot."""
    from sango_tools.plots import _read

    path = tmp_path / "episodes.csv"
    head = "timesteps,scenario,return,steps,success,discomfort,group_intrusion_pct,"
    path.write_text(
        head + "dynamic_collision_pct,wall_s\n"
        "16,cog-simple,1.5,16,1,0.1,0.0,0.0,0.4\n"
        "40,cog-simple,2.5,24,0,0.2,1.0,0.0,0.9\n"
        "56,cog-simpl"
    )
    cols = _read(path)
    assert cols["timesteps"].tolist() == [16.0, 40.0]
