"""Files users hand the CLI are untrusted: configs, blueprint images, eval results and
training logs that are hostile or damaged give one error line naming the file or the
parameter, exit 2, and leave the user's files as they were."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sango_sim.config import SimConfig
from sango_sim.errors import BlueprintError, ConfigError
from sango_sim.params import from_dict, load_yaml
from sango_sim.worlds import blueprint

SANGO = [sys.executable, "-m", "sango_tools.cli.main"]


def sango(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SANGO, *args], capture_output=True, text=True, timeout=240, cwd=cwd)


def one_error_line(r: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr[-2000:]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def test_a_yaml_alias_bomb_gives_a_short_error(tmp_path: Path) -> None:
    """Nine levels of nine aliases: 9**9 strings if printed out in full."""
    text = "a0: &a0 [" + ", ".join(['"xxxxxxxx"'] * 9) + "]\n"
    for i in range(1, 9):
        text += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]\n"
    text += "dt_s: *a8\n"
    y = tmp_path / "bomb.yaml"
    y.write_text(text)
    data = {k: v for k, v in load_yaml(y).items() if k == "dt_s"}
    with pytest.raises(ConfigError) as err:
        from_dict(SimConfig, data)
    assert str(err.value).startswith("dt_s must be a number") and len(str(err.value)) < 300


@pytest.mark.parametrize(
    ("section", "text", "named"),
    [
        ("lidar", "lidar:\n  range_m: .inf\n", "lidar.range_m must be finite"),
        ("lidar", "lidar:\n  range_m: 100000000.0\n", "lidar.range_m must be <= 100.0"),
        ("agent", "agent:\n  goal_tolerance_m: .inf\n", "agent.goal_tolerance_m must be finite"),
        ("dt", "dt_s: .inf\n", "dt_s must be finite"),
    ],
)
def test_infinite_or_huge_values_name_the_parameter(tmp_path, section, text, named) -> None:
    y = tmp_path / "c.yaml"
    y.write_text(text)
    r = sango(
        "eval", "--scenario", "env-1", "--episodes", "1", "--policy", "greedy", "--config", str(y)
    )
    one_error_line(r, named)


def test_an_integer_too_large_for_a_float_names_the_parameter(tmp_path: Path) -> None:
    y = tmp_path / "c.yaml"
    y.write_text("people:\n  n_dynamic: " + "9" * 400 + "\n")
    r = sango(
        "eval", "--scenario", "env-1", "--episodes", "1", "--policy", "greedy", "--config", str(y)
    )
    one_error_line(r, "people.n_dynamic must be <= 5000")


def test_the_lidar_limits_hold_for_simulations_not_for_a_real_scan() -> None:
    """The policy node models a robot's real scan (any range, any beam count) with a
    LidarConfig; only a simulation's sensor is held to the limits."""
    from sango_sim.config import LidarConfig

    LidarConfig(n_beams=5000, range_m=150.0)
    with pytest.raises(ConfigError, match=r"lidar\.range_m must be <= 100\.0"):
        SimConfig(lidar=LidarConfig(range_m=150.0))
    with pytest.raises(ConfigError, match=r"lidar\.n_beams must be <= 4096"):
        SimConfig(lidar=LidarConfig(n_beams=5000))


def test_a_config_that_is_not_text_names_the_file(tmp_path: Path) -> None:
    y = tmp_path / "c.yaml"
    y.write_bytes(b"\xff\xfe\x00binary")
    r = sango(
        "eval", "--scenario", "env-1", "--episodes", "1", "--policy", "greedy", "--config", str(y)
    )
    one_error_line(r, str(y), "not UTF-8")


def test_a_section_that_is_not_a_mapping_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="reward must be a mapping"):
        from sango_policy.reward import RewardConfig

        from_dict(RewardConfig, [1], prefix="reward.")  # type: ignore[arg-type]


def test_a_blueprint_over_the_pixel_limit_is_refused_before_decoding(
    tmp_path, monkeypatch
) -> None:
    p = tmp_path / "big.png"
    Image.fromarray(np.full((40, 30), 255, dtype=np.uint8)).save(p)
    monkeypatch.setattr(blueprint, "MAX_BLUEPRINT_PIXELS", 1000)
    with pytest.raises(BlueprintError, match=r"big\.png: the image 30 x 40 is over the 1,000"):
        blueprint.load_blueprint(p)
    monkeypatch.setattr(Image.Image, "load", lambda self: pytest.fail("decoded"))
    with pytest.raises(BlueprintError):
        blueprint.load_blueprint(p)


def test_a_blueprint_rescaled_over_the_limit_is_refused(monkeypatch) -> None:
    from sango_sim.config import WorldConfig

    monkeypatch.setattr(blueprint, "MAX_BLUEPRINT_PIXELS", 1000)
    grey = np.full((20, 20), 255, dtype=np.uint8)
    cfg = WorldConfig(kind="mosang", blueprint="x.png", grid_scale=4.0)
    with pytest.raises(BlueprintError, match=r"world\.grid_scale 4\.0, the grid 80 x 80"):
        blueprint.blueprint_to_cells(grey, cfg, "x.png")


def test_16_bit_and_transparent_blueprints_read_as_drawn(tmp_path: Path) -> None:
    """A grey wall in a 16-bit PNG stays a wall (a cast to 8 bits clipped it to white), and
    a transparent background is floor (read as black, the world was all wall)."""
    wide = np.full((20, 20), 65535, dtype=np.uint16)
    wide[5:10, 5:10] = 20000  # 78 of 255: below the default threshold
    Image.fromarray(wide).save(tmp_path / "w16.png")
    grey = blueprint.load_blueprint(tmp_path / "w16.png")
    assert grey[0, 0] == 255 and grey[7, 7] == 78
    rgba = np.zeros((20, 20, 4), dtype=np.uint8)  # transparent black
    rgba[5:10, 5:10] = (0, 0, 0, 255)  # an opaque black wall
    Image.fromarray(rgba, "RGBA").save(tmp_path / "alpha.png")
    grey = blueprint.load_blueprint(tmp_path / "alpha.png")
    assert grey[0, 0] == 255 and grey[7, 7] == 0
    wide[:, :2] = 0
    Image.fromarray(wide).save(tmp_path / "w16t.png", transparency=0)  # tRNS: level 0 is clear
    grey = blueprint.load_blueprint(tmp_path / "w16t.png")
    assert grey[0, 0] == 255 and grey[7, 7] == 78


def test_a_failed_eval_leaves_the_trajectories_file_as_it_was(tmp_path: Path) -> None:
    traj = tmp_path / "traj.jsonl"
    traj.write_text('{"kept": 1}\n')
    bad = tmp_path / "m.zip"
    bad.write_text("not a zip")
    r = sango("eval", "--scenario", "env-1", "--episodes", "1", "--policy", str(bad),
              "--trajectories", str(traj))  # fmt: skip
    one_error_line(r, "m.zip")
    assert traj.read_text() == '{"kept": 1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.zip", "traj.jsonl"]
    r = sango("eval", "--scenario", "env-1", "--episodes", "1", "--policy", "greedy",
              "--trajectories", str(traj))  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert '"kept"' not in traj.read_text() and traj.read_text().count("\n") > 1


def _eval_through_a_symlink(tmp_path: Path, flag: str, suffix: str) -> str:
    """``sango eval`` writing ``flag`` to a symlink (to a 0640 file): the link stays, its
    target gets the output with its mode kept, nothing else is left; the target's text."""
    target = tmp_path / f"target{suffix}"
    target.write_text("old\n")
    target.chmod(0o640)
    link = tmp_path / f"link{suffix}"
    link.symlink_to(target.name)
    r = sango("eval", "--scenario", "cog-simple", "--episodes", "1", "--policy", "greedy",
              flag, str(link))  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert link.is_symlink()
    assert target.stat().st_mode & 0o777 == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == [link.name, target.name]
    return target.read_text()


def test_trajectories_through_a_symlink_replace_its_target(tmp_path: Path) -> None:
    assert _eval_through_a_symlink(tmp_path, "--trajectories", ".jsonl").count("\n") > 1


def test_json_through_a_symlink_replaces_its_target_and_a_pipe_is_written(tmp_path) -> None:
    """--json once replaced a symlink by a file of its own, and refused /dev/stdout when it
    was a pipe (the check resolved it to /proc's "pipe:[...]" name)."""
    assert json.loads(_eval_through_a_symlink(tmp_path, "--json", ".json"))["episodes"] == 1
    r = sango(
        "eval",
        "--scenario",
        "cog-simple",
        "--episodes",
        "1",
        "--policy",
        "greedy",
        "--json",
        "/dev/stdout",
    )  # fmt: skip (capture_output: stdout is a pipe)
    assert r.returncode == 0, r.stderr
    assert '"metrics": {' in r.stdout  # the indented file, not the one-line print


def test_trajectories_into_a_fifo_reach_its_reader(tmp_path: Path) -> None:
    """The check opened a FIFO and closed it again, which ended its reader's input; the run
    then blocked opening it for good."""
    import os

    fifo = tmp_path / "traj.fifo"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE, text=True)
    try:
        r = subprocess.run([*SANGO, "eval", "--scenario", "cog-simple", "--episodes", "1",
                            "--policy", "greedy", "--trajectories", str(fifo)],
                           capture_output=True, text=True, timeout=240)  # fmt: skip
        got, _ = reader.communicate(timeout=30)
    finally:
        reader.kill()
    assert r.returncode == 0, r.stderr
    assert got.count("\n") > 1 and json.loads(got.splitlines()[0])


@pytest.mark.parametrize(
    ("out_flag", "in_flag"),
    [("--json", "--config"), ("--trajectories", "--policy"), ("--json", "--trajectories")],
)
def test_an_output_that_is_an_input_is_refused(tmp_path, out_flag, in_flag) -> None:
    f = tmp_path / "f"
    f.write_text("people:\n  n_dynamic: 3\n")
    args = {"--policy": "greedy", out_flag: str(f), in_flag: str(f)}
    flat = [x for kv in args.items() for x in kv]
    r = sango("eval", "--scenario", "env-1", "--episodes", "1", *flat)
    one_error_line(r, str(f), in_flag)
    assert f.read_text() == "people:\n  n_dynamic: 3\n"


@pytest.mark.parametrize(
    ("content", "needle"),
    [(b"\xff\xfe", "not an eval JSON"), (None, "success_pct: not numbers")],
)
def test_report_names_a_damaged_result(tmp_path, content, needle) -> None:
    p = tmp_path / "r.json"
    if content is None:
        rec = {"scenario": "env-1", "policy": "greedy", "grouping": True, "episodes": 1,
               "metrics": {"success_pct": "high"}}  # fmt: skip
        p.write_text(json.dumps(rec))
    else:
        p.write_bytes(content)
    one_error_line(sango("report", str(p)), "r.json", needle)


@pytest.mark.parametrize("content", [b"\xff\xfe\x00", b"a,b\n1,2\n"], ids=["binary", "columns"])
def test_plots_name_a_log_that_is_not_a_training_log(tmp_path, content) -> None:
    (tmp_path / "logs" / "run").mkdir(parents=True)
    (tmp_path / "logs" / "run" / "episodes.csv").write_bytes(content)
    out = tmp_path / "figs"
    r = sango("plots", "--logs", str(tmp_path / "logs"), "--out", str(out))
    one_error_line(r, "episodes.csv")
    assert not out.exists()
