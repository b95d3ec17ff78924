"""The sango CLI: determinism of eval JSON, errors as one line with exit status 2."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

SANGO = [sys.executable, "-m", "sango_tools.cli.main"]


def sango(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([*SANGO, *args], capture_output=True, text=True, timeout=timeout)


def test_scenarios_lists_every_contract_name() -> None:
    out = sango("scenarios").stdout
    for name in ("mosang-simple", "cog-complex", "world-3", "env-1", "env-2", "env-3"):
        assert name in out


def test_eval_json_is_deterministic(tmp_path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    traj = tmp_path / "t.jsonl"
    for out in (a, b):
        r = sango(
            "eval",
            "--scenario",
            "cog-simple",
            "--episodes",
            "2",
            "--seed",
            "3",
            "--policy",
            "greedy",
            "--json",
            str(out),
            "--trajectories",
            str(traj),
        )
        assert r.returncode == 0, r.stderr
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    assert ja == jb
    assert ja["episodes"] == 2 and ja["policy"] == "greedy"
    assert all(isinstance(v, float) for v in ja["metrics"].values())
    rows = [json.loads(line) for line in traj.read_text().splitlines()]
    assert rows[-1]["outcome"] in ("goal", "timeout")
    assert {"episode", "t", "agent", "people", "groups", "collision"} <= set(rows[0])


def test_render_writes_gif(tmp_path) -> None:
    out = tmp_path / "ep.gif"
    r = sango(
        "render",
        "--scenario",
        "cog-simple",
        "--policy",
        "random",
        "--max-steps",
        "5",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000


@pytest.mark.parametrize("kind", ["missing", "corrupt", "all-wall"])
def test_bad_blueprint_one_line_exit_2(tmp_path, kind) -> None:
    p = tmp_path / "bp.png"
    if kind == "corrupt":
        p.write_bytes(b"\x89PNG garbage")
    elif kind == "all-wall":
        Image.fromarray(np.zeros((50, 50), dtype=np.uint8)).save(p)
    r = sango("render", "--blueprint", str(p), "--out", str(tmp_path / "x.gif"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and str(p) in lines[0]


def test_unknown_scenario_lists_valid_ones() -> None:
    r = sango("eval", "--scenario", "nope", "--policy", "greedy")
    assert r.returncode == 2 and "cog-complex" in r.stderr and "Traceback" not in r.stderr


def test_bad_model_file(tmp_path) -> None:
    p = tmp_path / "m.zip"
    p.write_text("not a zip")
    r = sango("eval", "--scenario", "cog-simple", "--episodes", "1", "--policy", str(p))
    assert r.returncode == 2 and str(p) in r.stderr and r.stderr.startswith("error:")


def test_bad_yaml_names_parameter(tmp_path) -> None:
    y = tmp_path / "c.yaml"
    y.write_text("people:\n  n_dynamic: -3\n")
    r = sango("eval", "--scenario", "cog-simple", "--policy", "greedy", "--config", str(y))
    assert r.returncode == 2 and "people.n_dynamic" in r.stderr


def test_model_space_mismatch(tmp_path) -> None:
    """A without-grouping model in a grouping env names the file and the mismatch."""
    import torch
    from stable_baselines3 import PPO

    from sango_policy.env import SangoEnv

    torch.set_num_threads(1)
    env = SangoEnv(scenario="cog-simple", grouping=False)
    model = PPO(
        "MultiInputPolicy", env, n_steps=16, batch_size=16, policy_kwargs={"net_arch": [8]}
    )
    path = tmp_path / "nog.zip"
    model.save(path)
    r = sango("eval", "--scenario", "cog-simple", "--episodes", "1", "--policy", str(path))
    assert r.returncode == 2 and "nog.zip" in r.stderr and "grouping" in r.stderr


def test_train_config_yaml_is_validated(tmp_path) -> None:
    y = tmp_path / "t.yaml"
    y.write_text("gamma: 2.0\n")
    r = sango("train", "--scenario", "cog-simple", "--steps", "10", "--config", str(y),
              "--out", str(tmp_path / "run"))  # fmt: skip
    assert r.returncode == 2 and "train.gamma" in r.stderr and "Traceback" not in r.stderr


def test_train_config_reward_section(tmp_path) -> None:
    """'reward:' and 'sim:' sections train with that reward and world, recorded in run.json;
    bad fields are named."""
    import json

    bad = tmp_path / "bad.yaml"
    bad.write_text("reward:\n  group_expo: 5.0\n")
    r = sango("train", "--scenario", "cog-simple", "--steps", "10", "--config", str(bad),
              "--out", str(tmp_path / "bad"))  # fmt: skip
    assert r.returncode == 2 and "reward.group_expo" in r.stderr and "Traceback" not in r.stderr
    good = tmp_path / "good.yaml"
    good.write_text(
        "reward:\n  group_exp: 5.0\nsim:\n  people:\n    react_to_robot: true\n"
        "bc_demo_steps: 0\nn_envs: 1\nn_steps: 32\nbatch_size: 32\nn_epochs: 1\nnet_arch: [8]\n"
    )
    out = tmp_path / "run"
    r = sango("train", "--scenario", "cog-simple", "--steps", "32", "--config", str(good),
              "--out", str(out), "--no-progress")  # fmt: skip
    assert r.returncode == 0, r.stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["reward"]["group_exp"] == 5.0 and meta["reward"]["goal"] == 3000.0
    assert meta["sim"] == {"people": {"react_to_robot": True}}
    bad_sim = tmp_path / "bad_sim.yaml"
    bad_sim.write_text("sim:\n  people:\n    react_to_robt: true\n")
    r = sango("train", "--scenario", "cog-simple", "--steps", "10", "--config", str(bad_sim),
              "--out", str(tmp_path / "bad_sim"))  # fmt: skip
    assert r.returncode == 2 and "people.react_to_robt" in r.stderr


def test_bench_sim_and_train_write_the_contract_keys(tmp_path) -> None:
    import json

    out = tmp_path / "sim.json"
    r = sango("bench", "sim", "--scenario", "cog-simple", "--steps", "50", "--json", str(out))
    assert r.returncode == 0, r.stderr
    sim = json.loads(out.read_text())
    assert {"scenario", "dynamic", "steps_per_s"} <= set(sim) and sim["steps_per_s"] > 0
    out = tmp_path / "train.json"
    r = sango("bench", "train", "--scenario", "cog-simple", "--steps", "256", "--rounds", "3",
              "--learner-envs", "1", "--json", str(out))  # fmt: skip
    assert r.returncode == 0, r.stderr
    tr = json.loads(out.read_text())
    assert {"scenario", "train_fps", "ceiling_fps", "ratio", "env_only_fps"} <= set(tr)
    assert tr["env_processes"] == 2  # training's default: the envs stepped on both cores
    assert tr["learner_envs"] == 1  # --learner-envs: one in the learner's, three in the helper
    rounds = tr["rounds"]
    assert len(rounds) == 3
    for x in rounds:  # each round's ratio is of its own unrounded rates (printed to 0.1)
        assert x["train_fps"] > 0 and x["ceiling_fps"] > 0
        assert abs(x["ratio"] - x["train_fps"] / x["ceiling_fps"]) < 1e-3
    for key in ("train_fps", "ceiling_fps", "ratio"):  # the headline numbers are medians
        assert tr[key] == sorted(x[key] for x in rounds)[1]


@pytest.mark.parametrize(
    "args, name",
    [(("sim", "--steps", "0"), "--steps"), (("train", "--steps", "-3"), "--steps"),
     (("train", "--env-processes", "9"), "--env-processes"),
     (("train", "--learner-envs", "4"), "--learner-envs"),
     (("train", "--learner-envs", "-1"), "--learner-envs"),
     (("train", "--rounds", "0"), "--rounds"),
     (("ros", "--cycles", "0"), "--cycles"), (("ros", "--dynamic", "-1"), "--dynamic")],
)  # fmt: skip
def test_bench_rejects_bad_counts(args, name) -> None:
    r = sango("bench", *args)
    assert r.returncode == 2 and name in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "flags, label", [((), "predictive (groups)"), (("--no-grouping",), "predictive")]
)
def test_eval_predictive_planner(tmp_path, flags, label) -> None:
    out = tmp_path / "p.json"
    r = sango(
        "eval",
        "--scenario",
        "env-2",
        "--episodes",
        "1",
        "--policy",
        "predictive",
        *flags,
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["policy"] == label
