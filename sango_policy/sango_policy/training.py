"""PPO training (Stable-Baselines3, MultiInputPolicy) with CSV episode logs and checkpoints.

Paper hyperparameters: learning rate 0.0006, gamma 0.97. The rest are documented in
:class:`TrainConfig`. torch runs as :func:`agents.ppo.configure_torch` sets it: one thread (on
this 2-core machine SB3 PPO is ~10x faster with one thread than with two) and no argument
validation in ``torch.distributions`` (the same numbers, less time).
"""

from __future__ import annotations

import csv
import json
import os
import time
import warnings
from collections.abc import Collection
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from sango_sim.errors import ConfigError, interrupted
from sango_sim.params import from_dict, param, validate_fields

from .errors import PolicyError
from .observation import ObservationConfig
from .reward import RewardConfig


@dataclass(frozen=True)
class TrainConfig:
    """PPO settings; lr and gamma from the paper, the rest chosen for this task and machine."""

    learning_rate: float = param(0.0006, "Adam learning rate (paper)", low=0.0, low_open=True)
    gamma: float = param(0.97, "discount (paper)", low=0.0, high=1.0)
    n_envs: int = param(4, "vectorised envs", low=1)
    env_processes: int = param(
        2,
        "processes that step the envs, the learner's included (1 = all in the learner's; "
        "the envs are split evenly unless learner_envs says otherwise, at most one process "
        "per env); the episodes are the same for any value",
        low=1,
    )
    learner_envs: int = param(
        0,
        "with env_processes > 1, the envs the learner's own process steps, the others split "
        "evenly over the helpers (0 = all split evenly; a larger value than "
        "n_envs - env_processes + 1 is capped there, leaving each helper an env); the "
        "episodes are the same for any value",
        low=0,
    )
    n_steps: int = param(256, "rollout steps per env per update", low=8)
    batch_size: int = param(256, "minibatch size", low=8)
    n_epochs: int = param(5, "epochs per update", low=1)
    gae_lambda: float = param(0.95, "GAE lambda", low=0.0, high=1.0)
    ent_coef: float = param(0.01, "entropy bonus", low=0.0)
    clip_range: float = param(0.2, "PPO clip range", low=0.0, low_open=True)
    net_arch: tuple[int, ...] = param((128, 128), "hidden layers of policy and value nets")
    normalize_reward: bool = param(True, "scale rewards by a running return std (training only)")
    checkpoint_every: int = param(20_000, "env steps between checkpoints", low=1)
    bc_demo_steps: int = param(
        30_000, "behaviour-cloning warm start: demonstration steps (0 = from scratch)", low=0
    )
    bc_epochs: int = param(8, "behaviour-cloning epochs over the demonstrations", low=1)
    bc_processes: int = param(
        0,
        "processes that collect the warm start's demonstrations (and DAgger's), the first "
        "ones forked while the envs and the model are built (0 = one per CPU core this "
        "process may run on, at most 8, recorded in bc.json; 1 = in the learner's process, "
        "after the model is built); the demonstrations are the same for any value",
        low=0,
    )
    bc_demonstrator: str = param(
        "waypoint",
        "who the warm start imitates: the waypoint baseline, the predictive planner "
        "(constant-velocity people; sango_policy.agents.predictive) or the clairvoyant one "
        "(knows the people's future; sango_policy.analysis.clairvoyant)",
        choices=("waypoint", "predictive", "clairvoyant"),
    )
    bc_dagger_iters: int = param(
        0,
        "after cloning, rounds of DAgger: the student drives, the demonstrator labels "
        "bc_demo_steps more states, the student is cloned again on everything",
        low=0,
    )
    bc_step_cost: float = param(
        0.25, "planner demonstrators: discomfort units one step costs them", low=0.0
    )
    reward_preset: str = param(
        "social",
        "the training reward before the YAML's 'reward:' overrides: 'social' (the shipped "
        "models' objective) or 'paper' (equation 1 as published); sango_policy.reward",
        choices=("social", "paper"),
    )

    def local_envs(self) -> int | None:
        """The envs training steps in the learner's process: ``learner_envs``, at most what
        leaves one env for each helper (``env_processes`` is capped at ``n_envs`` too); None
        for an even split."""
        procs = min(self.env_processes, self.n_envs)
        if procs == 1:
            return self.n_envs
        return min(self.learner_envs, self.n_envs - procs + 1) if self.learner_envs else None

    def demo_processes(self) -> int:
        """The processes that collect the demonstrations: ``bc_processes``, or for 0 the CPU
        cores this process may run on, at most 8 (each is a fork of this process: a container
        may see a host's many cores without the right to use them)."""
        if self.bc_processes:
            return self.bc_processes
        try:
            cores = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            cores = os.cpu_count() or 1
        return max(1, min(cores, 8))

    def __post_init__(self) -> None:
        validate_fields(self, "train.")
        if self.bc_demonstrator == "predictive" and not self.bc_step_cost > 0:
            raise ConfigError(
                "train.bc_step_cost must be > 0 for the predictive demonstrator (with no cost "
                f"per step nothing pulls it towards the goal), got {self.bc_step_cost}"
            )
        if self.bc_dagger_iters and self.bc_demonstrator == "clairvoyant":
            raise ConfigError(
                "train.bc_dagger_iters: the clairvoyant demonstrator cannot label the "
                "student's states (its plans are fixed at the episode's start)"
            )


RUN_FILES = ("run.json", "episodes.csv", "checkpoint.zip", "model.zip")
"""What a run directory holds once its PPO has started: a new run (not a resume) refuses a
directory with any of them, since its episode log would be appended to another run's."""


class _EpisodeLogger:
    """Writes one CSV row per finished episode (the paper's training curves come from it)."""

    FIELDS = (
        "timesteps",
        "scenario",
        "return",
        "steps",
        "success",
        "discomfort",
        "group_intrusion_pct",
        "dynamic_collision_pct",
        "wall_s",
    )

    def __init__(self, path: Path, wall_s: float = 0.0) -> None:
        """``wall_s``: the run's wall-clock seconds so far (a resumed run's ``wall_s`` goes
        on from its last kept row)."""
        new = not path.exists()
        # Line-buffered: every episode's row is in the file once written, so `sango plots`
        # reads a run that is still training, or one that was killed, up to its last episode.
        self.f = path.open("a", newline="", buffering=1)
        self.w = csv.writer(self.f)
        if new:
            self.w.writerow(self.FIELDS)
        self.t0 = time.time() - wall_s

    def row(self, timesteps: int, scenario: str, m: dict[str, float]) -> None:
        self.w.writerow(
            [
                timesteps,
                scenario,
                f"{m['return']:.3f}",
                int(m["steps"]),
                int(m["success"]),
                f"{m['discomfort']:.4f}",
                f"{m['group_intrusion_pct']:.3f}",
                f"{m['dynamic_collision_pct']:.3f}",
                f"{time.time() - self.t0:.1f}",
            ]
        )

    def close(self) -> None:
        self.f.close()


def _keep_rows_until(path: Path, timesteps: int) -> float:
    """Drop the rows of ``path`` (an episodes.csv) logged after ``timesteps``: a run stopped
    after its checkpoint logged episodes its resumed run takes again. Rows whose timesteps do
    not read as a number are dropped too. Returns the last kept row's ``wall_s`` (0.0 for
    none); no file, nothing done."""
    if not path.is_file():
        return 0.0
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return 0.0
    head, kept = rows[0], []
    for r in rows[1:]:
        try:
            if r and int(r[0]) <= timesteps:
                kept.append(r)
        except ValueError:
            continue
    if len(kept) < len(rows) - 1:
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            csv.writer(f).writerows([head, *kept])
        os.replace(tmp, path)
    try:
        return float(kept[-1][head.index("wall_s")]) if kept else 0.0
    except (ValueError, IndexError):
        return 0.0


NORMALIZER_ENTRY = "sango_vecnormalize.json"
"""The zip entry in which training records the reward normaliser's state (JSON, no pickle)
next to the model it goes with: in the same file, so one rename replaces both."""


def _atomic_save(
    model: Any, path: Path, observation: ObservationConfig, normalizer: Any | None = None
) -> None:
    """Write the model zip, with its ObservationConfig and (given the run's VecNormalize) the
    reward normaliser's state recorded in it, then rename it in place."""
    import zipfile

    from .agents.ppo import save_observation_config

    tmp = path.with_suffix(".tmp.zip")
    model.save(tmp)
    save_observation_config(tmp, observation)
    if normalizer is not None:
        state = _normalizer_state(normalizer, model.num_timesteps)
        with zipfile.ZipFile(tmp, "a") as z:
            z.writestr(NORMALIZER_ENTRY, json.dumps(state, indent=1))
    os.replace(tmp, path)


def _normalizer_state(vn: Any, num_timesteps: int) -> dict[str, Any]:
    """What VecNormalize's reward path (``_update_reward``, ``normalize_reward``) reads.
    Python floats: JSON writes them with ``repr``, so they read back bit for bit."""
    return {
        "num_timesteps": int(num_timesteps),
        "ret_rms": {
            "mean": float(vn.ret_rms.mean),
            "var": float(vn.ret_rms.var),
            "count": float(vn.ret_rms.count),
        },
        "returns": [float(r) for r in vn.returns],
        "gamma": float(vn.gamma),
        "epsilon": float(vn.epsilon),
        "clip_reward": float(vn.clip_reward),
    }


def _restore_normalizer(path: Path, vn: Any) -> bool:
    """Put the reward-normaliser state recorded in the zip ``path`` into the VecNormalize
    ``vn``; False when the zip has none (checkpoints from before it was recorded), PolicyError
    naming the file when the record is bad. ``returns`` (the running discounted return of each
    env's episode in progress) is restored too, although SB3's reset of the envs at the start of
    a resumed ``learn`` zeroes it: the episodes in progress are not resumed."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            if NORMALIZER_ENTRY not in z.namelist():
                return False
            state = json.loads(z.read(NORMALIZER_ENTRY))
        rms = state["ret_rms"]
        mean, var, count = (float(rms[k]) for k in ("mean", "var", "count"))
        returns = np.array([float(r) for r in state["returns"]], dtype=np.float64)
        gamma, epsilon, clip = (float(state[k]) for k in ("gamma", "epsilon", "clip_reward"))
    except (OSError, zipfile.BadZipFile, ValueError, KeyError, TypeError) as exc:
        raise PolicyError(
            f"{path}: bad {NORMALIZER_ENTRY} ({type(exc).__name__}: {exc})"
        ) from None
    vn.ret_rms.mean = np.array(mean, dtype=np.float64)
    vn.ret_rms.var = np.array(var, dtype=np.float64)
    vn.ret_rms.count = count
    vn.returns = returns if returns.shape == (vn.num_envs,) else np.zeros(vn.num_envs)
    vn.gamma, vn.epsilon, vn.clip_reward = gamma, epsilon, clip
    return True


def process_age_s() -> float | None:
    """Seconds since this process started (Linux: ``/proc/self/stat``'s start time against
    the boot clock, to the kernel's clock tick, 10 ms), or None where that is not available.
    run.json records it at PPO's start beside ``seconds_before_ppo`` (from :func:`train`'s
    call): the difference is the interpreter's start and the imports before it."""
    try:
        with open("/proc/self/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        started = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22: starttime
        return time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def make_vec_env(
    scenarios: tuple[str, ...],
    grouping: bool,
    n_envs: int,
    seed: int,
    reward: RewardConfig | None = None,
    sim_overrides: dict[str, Any] | None = None,
    env_processes: int = 1,
    observation: ObservationConfig | None = None,
    learner_envs: int | None = None,
) -> Any:
    """``n_envs`` SANGO envs in ``env_processes`` processes, each process's envs stepped and
    observed together (:class:`~sango_policy.vec_env.SangoVecEnv`, which also reports
    Monitor's episode returns and lengths); ``learner_envs`` of them in this process (default:
    an even split)."""
    from .env import SangoEnv
    from .vec_env import SangoVecEnv, sharded_vec_env

    def factory(rank: int) -> Any:
        def _make() -> Any:
            env = SangoEnv(
                scenario=scenarios[0],
                scenarios=scenarios,
                grouping=grouping,
                reward=reward,
                sim_overrides=sim_overrides,
                observation=observation,
            )
            env.reset(seed=seed + rank)
            return env

        return _make

    return sharded_vec_env(
        [factory(i) for i in range(n_envs)], env_processes, SangoVecEnv, learner_envs or None
    )


def make_ppo(venv: Any, cfg: TrainConfig, seed: int, tensorboard_log: str | None = None) -> Any:
    """A fresh SB3 PPO (MultiInputPolicy, CPU) with the settings of ``cfg``: what training
    and the training benchmark both use. Without ``tensorboard_log`` it logs nowhere (SB3's
    default logger would leave an empty directory in the temporary directory per learn)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    from .agents.ppo import configure_torch

    configure_torch()
    model = PPO(
        "MultiInputPolicy",
        venv,
        learning_rate=cfg.learning_rate,
        gamma=cfg.gamma,
        n_steps=cfg.n_steps,
        batch_size=cfg.batch_size,
        n_epochs=cfg.n_epochs,
        gae_lambda=cfg.gae_lambda,
        ent_coef=cfg.ent_coef,
        clip_range=cfg.clip_range,
        policy_kwargs={"net_arch": list(cfg.net_arch)},
        seed=seed,
        device="cpu",
        tensorboard_log=tensorboard_log,
        verbose=0,
    )
    if tensorboard_log is None:
        model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def train(
    scenarios: tuple[str, ...],
    grouping: bool,
    steps: int,
    seed: int,
    out: Path,
    cfg: TrainConfig | None = None,
    resume: Path | None = None,
    progress: bool = True,
    reward: RewardConfig | None = None,
    sim_overrides: dict[str, Any] | None = None,
    observation: ObservationConfig | None = None,
    train_fields: Collection[str] | None = None,
    reward_fields: Collection[str] | None = None,
) -> Path:
    """Train and write ``out/model.zip`` (+ checkpoints, CSV, TensorBoard, run.json).

    ``reward``: the training reward (default: ``cfg.reward_preset``); ``sim_overrides``:
    nested SimConfig
    values applied to every training scenario (and the demonstrations). A resumed run without
    them keeps what its run.json recorded; so does ``observation`` (default: ObservationConfig's
    defaults; without a run.json, what the checkpoint records). Every model zip written records
    its ObservationConfig (:func:`agents.ppo.model_observation_config` reads it back); with
    ``cfg.normalize_reward``, the checkpoints and the final model also record the reward
    normaliser's state (:data:`NORMALIZER_ENTRY`), which a resumed run restores. Checkpoints are
    loaded with :func:`agents.ppo.load_ppo`, which unpickles nothing from them.

    A resumed run trains with its run.json's TrainConfig when ``cfg`` is None; with
    ``train_fields`` (the fields a ``--config`` named), it takes only those from ``cfg`` and
    the rest from run.json; otherwise ``cfg`` whole. ``reward`` and ``reward_fields`` are the
    same for the RewardConfig."""
    t_start = time.perf_counter()
    given_cfg = cfg
    cfg = cfg or TrainConfig()
    if out.exists() and not out.is_dir():
        raise PolicyError(f"{out}: exists and is not a directory (the run directory)")
    if resume is None or out.resolve() != resume.resolve():
        held = [f for f in RUN_FILES if (out / f).exists()]
        if held:
            raise PolicyError(
                f"{out} already holds a training run ({', '.join(held)}): continue it with "
                "resume (--resume) into itself, or give another run directory"
            )
    if resume is not None and not resume.is_dir():
        raise PolicyError(f"{resume}: no such run directory to resume")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PolicyError(
            f"{out}: cannot be made a run directory ({exc.strerror or exc})"
        ) from None
    if resume is not None and (resume / "run.json").is_file():
        try:
            recorded_run = json.loads((resume / "run.json").read_text())
            if not isinstance(recorded_run, dict):
                raise ValueError("not a JSON object")
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise PolicyError(f"{resume / 'run.json'}: not a run record ({exc})") from None
        try:
            if recorded_run.get("train") and (given_cfg is None or train_fields is not None):
                # The run's own recipe (gamma, n_envs, checkpoint_every, ...), as for the
                # reward, sim and observation below; the fields given now win.
                recorded = from_dict(TrainConfig, recorded_run["train"], prefix="train.")
                now = {f: getattr(given_cfg, f) for f in train_fields or ()} if given_cfg else {}
                cfg = replace(recorded, **now)
            if recorded_run.get("reward") and (reward is None or reward_fields is not None):
                ran = from_dict(RewardConfig, recorded_run["reward"], prefix="reward.")
                now = {f: getattr(reward, f) for f in reward_fields or ()} if reward else {}
                reward = replace(ran, **now)
            if sim_overrides is None:
                sim_overrides = recorded_run.get("sim") or None
                if sim_overrides is not None and not isinstance(sim_overrides, dict):
                    raise ConfigError("sim must be a mapping")
            if observation is None and recorded_run.get("observation"):
                observation = from_dict(
                    ObservationConfig, recorded_run["observation"], prefix="observation."
                )
        except ConfigError as exc:
            raise PolicyError(f"{resume / 'run.json'}: not a run record ({exc})") from None
    if observation is None and resume is not None and (resume / "checkpoint.zip").is_file():
        from .agents.ppo import model_observation_config

        observation = model_observation_config(resume / "checkpoint.zip")
    obs_cfg = observation or ObservationConfig()
    if reward is None:
        from .reward import reward_preset

        reward = reward_preset(cfg.reward_preset)
    demos = None
    if resume is None and cfg.bc_demo_steps > 0:
        from .pretrain import DemoCollection

        # The warm start's demonstrations are collected in the background while the envs and
        # the model are built (the same pairs: DemoCollection).
        demos = DemoCollection(
            scenarios,
            grouping,
            cfg.bc_demo_steps,
            seed,
            sim_overrides,
            demonstrator=cfg.bc_demonstrator,
            step_cost=cfg.bc_step_cost,
            observation=obs_cfg,
            processes=cfg.demo_processes(),
        )
    # torch and SB3 are imported only now, after the demonstration processes forked: their
    # ~2 s of imports overlap the demonstrations, and the forked processes do not carry them.
    try:
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import VecNormalize

        from .agents.ppo import configure_torch

        configure_torch()
        venv = make_vec_env(
            scenarios,
            grouping,
            cfg.n_envs,
            seed,
            reward,
            sim_overrides,
            env_processes=min(cfg.env_processes, cfg.n_envs),
            observation=obs_cfg,
            learner_envs=cfg.local_envs(),
        )
    except BaseException:
        if demos is not None:
            demos.close()
        raise
    try:  # until PPO starts: a failure closes the env processes and the demonstrations
        if cfg.normalize_reward:
            venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=cfg.gamma)
        ckpt = out / "checkpoint.zip"
        start_from = None
        if resume is not None:
            cand = resume / "checkpoint.zip"
            if not cand.is_file():
                raise PolicyError(f"{cand}: no checkpoint to resume from")
            start_from = cand
        normalizer = venv if cfg.normalize_reward else None
        if start_from is not None:
            from .agents.ppo import load_ppo

            model = load_ppo(start_from, env=venv)  # never unpickles anything from the file
            restored = normalizer is None or _restore_normalizer(start_from, normalizer)
            if not restored:
                warnings.warn(
                    f"{start_from}: no reward-normaliser state recorded (a checkpoint from before "
                    "it was); the resumed run starts its reward scaling afresh",
                    stacklevel=2,
                )
            model.tensorboard_log = str(out / "tb")
        else:
            model = make_ppo(venv, cfg, seed, tensorboard_log=str(out / "tb"))
        every = cfg.checkpoint_every
        if demos is not None:
            from .pretrain import behaviour_clone, collect_demos

            t_wait = time.perf_counter()
            demo_obs, demo_act = demos.result()
            t_clone = time.perf_counter()
            collect_s, waited_s = t_clone - (demos.started or t_wait), t_clone - t_wait
            acc = [behaviour_clone(model, demo_obs, demo_act, epochs=cfg.bc_epochs, seed=seed)]
            for i in range(cfg.bc_dagger_iters):
                more_obs, more_act = collect_demos(
                    scenarios,
                    grouping,
                    cfg.bc_demo_steps,
                    seed + 1 + i,
                    sim_overrides,
                    demonstrator=cfg.bc_demonstrator,
                    step_cost=cfg.bc_step_cost,
                    student=model.policy,
                    observation=obs_cfg,
                    processes=cfg.demo_processes(),
                )
                demo_obs = {k: np.concatenate([v, more_obs[k]]) for k, v in demo_obs.items()}
                demo_act = np.concatenate([demo_act, more_act])
                acc.append(
                    behaviour_clone(model, demo_obs, demo_act, epochs=cfg.bc_epochs, seed=seed)
                )
            clone_s = time.perf_counter() - t_clone
            (out / "bc.json").write_text(
                json.dumps(
                    {
                        "demonstrator": cfg.bc_demonstrator,
                        "demo_steps": len(demo_act),
                        "processes": cfg.demo_processes(),
                        "epochs": cfg.bc_epochs,
                        "dagger_iters": cfg.bc_dagger_iters,
                        "accuracy": acc[-1],
                        "accuracy_per_round": acc,
                        "seconds": {
                            # from their start (with more than one process, while the envs
                            # and the model were built) to the last pair; how much of it
                            # training waited
                            "demonstrations": collect_s,
                            "waited_for_demonstrations": waited_s,
                            "cloning_and_dagger": clone_s,
                        },
                    }
                )
            )
            _atomic_save(model, out / "bc_model.zip", obs_cfg)  # the warm-start policy, before PPO
        meta = {
            "scenarios": list(scenarios),
            "grouping": grouping,
            "seed": seed,
            "steps": steps,
            "train": asdict(cfg),
            "reward": asdict(reward),
            "sim": sim_overrides or {},
            "observation": asdict(obs_cfg),
            "seconds_before_ppo": time.perf_counter() - t_start,
            "process_seconds_before_ppo": process_age_s(),
        }
        (out / "run.json").write_text(json.dumps(meta, indent=2))
        wall = 0.0
        if start_from is not None:  # rows past the checkpoint are of steps now taken again
            wall = _keep_rows_until(out / "episodes.csv", model.num_timesteps)
        log = _EpisodeLogger(out / "episodes.csv", wall)
    except BaseException:
        venv.close()
        if demos is not None:
            demos.close()
        raise

    class LogAndCheckpointCallback(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                m = info.get("episode_metrics")
                if m is not None:
                    log.row(self.num_timesteps, info.get("scenario", scenarios[0]), m)
                    for k in ("discomfort", "group_intrusion_pct", "success"):
                        self.logger.record_mean(f"sango/{k}", m[k])
            n = self.num_timesteps
            if n // every != (n - self.training_env.num_envs) // every:
                _atomic_save(self.model, ckpt, obs_cfg, normalizer)
                log.f.flush()
            return True

    remaining = max(0, steps - model.num_timesteps)
    try:
        model.learn(
            total_timesteps=remaining,
            callback=LogAndCheckpointCallback(),
            progress_bar=progress,
            reset_num_timesteps=start_from is None,
            tb_log_name="ppo",
        )
    except BaseException as exc:
        if interrupted(exc):  # Ctrl-C: the run so far is kept for --resume
            _atomic_save(model, ckpt, obs_cfg, normalizer)
        raise
    finally:
        log.close()
        venv.close()
    _atomic_save(model, ckpt, obs_cfg, normalizer)
    final = out / "model.zip"
    _atomic_save(model, final, obs_cfg, normalizer)
    return final
