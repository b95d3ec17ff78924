"""Training end to end with a tiny budget: CSV, checkpoint, resume, plots."""

import csv

from sango_policy.plots import make_plots
from sango_policy.training import TrainConfig, train


def test_train_resume_and_plot(tmp_path) -> None:
    cfg = TrainConfig(
        n_envs=2,
        n_steps=64,
        batch_size=64,
        n_epochs=1,
        net_arch=(8,),
        checkpoint_every=128,
        bc_demo_steps=300,
        bc_epochs=1,
    )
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
