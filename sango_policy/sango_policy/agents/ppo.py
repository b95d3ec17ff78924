"""The PPO agent: a Stable-Baselines3 model behind the shared observation builder."""

from __future__ import annotations

import base64
import io
import json
import pickle
import pickletools
import re
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sango_sim.actions import N_ACTIONS
from sango_sim.errors import ConfigError
from sango_sim.params import from_dict

from ..errors import PolicyError
from ..observation import ObservationConfig, observation_space


def configure_torch() -> None:
    """torch as training and inference here run it: one thread (two ran SB3 PPO ~10x slower on
    a 2-core machine), and no argument validation in ``torch.distributions``. SB3's policy
    builds a ``Categorical`` for every forward pass and minibatch, and the validation (checking
    the logits and each action against the distribution's constraints) only raises on bad
    input; it never changes a number. Off, one rollout forward call on 4 observations costs
    about three quarters as much (``docs/bench/forward_parts.py``). What it would have caught
    cannot reach the policy here: observations are built finite (the ROS nodes refuse
    non-finite messages, the observation builder replaces non-finite ranges and
    velocities), and NaN logits would still fail in sampling (``torch.multinomial`` raises),
    though a deterministic action from them would no longer be refused. Both settings are
    process-wide."""
    import torch

    torch.set_num_threads(1)
    torch.distributions.Distribution.set_default_validate_args(False)


def load_model(path: str | Path, expected: gym.spaces.Dict) -> Any:
    """Load a PPO zip (:func:`load_ppo`: nothing in it is unpickled) and check its observation
    space matches ``expected``; errors name both."""
    p = Path(path)
    model = load_ppo(p)
    got = model.observation_space
    if not isinstance(got, gym.spaces.Dict) or set(got.spaces) != set(expected.spaces):
        have = sorted(got.spaces) if isinstance(got, gym.spaces.Dict) else got
        raise PolicyError(
            f"{p}: observation keys {have} do not match the env's {sorted(expected.spaces)} "
            "(a with/without-grouping mismatch?)"
        )
    for k, sp in expected.spaces.items():
        if got.spaces[k].shape != sp.shape:
            raise PolicyError(
                f"{p}: observation {k!r} has shape {got.spaces[k].shape}, env has {sp.shape}"
            )
    return model


MAX_MODEL_BYTES = 256 * 2**20
"""The most a model zip may hold uncompressed (a shipped one holds about 1 MB): a small zip
can declare gigabytes."""
MAX_LAYER_WIDTH, MAX_LAYERS = 4096, 16
"""The largest network a model's ``net_arch`` may ask for; SB3 builds it before it reads the
weights, so a zip of a few bytes could otherwise ask for terabytes."""


def _check_net_arch(p: Path, kwargs: Any) -> None:
    """A PolicyError naming the file unless ``policy_kwargs``' ``net_arch`` is a list of at
    most MAX_LAYERS widths of 1..MAX_LAYER_WIDTH, or a mapping of ``pi``/``vf`` to such lists."""
    if not isinstance(kwargs, dict) or "net_arch" not in kwargs:
        return
    arch = kwargs["net_arch"]
    nets = arch.values() if isinstance(arch, dict) and set(arch) <= {"pi", "vf"} else [arch]
    for net in nets:
        if not (
            isinstance(net, list)
            and len(net) <= MAX_LAYERS
            and all(type(w) is int and 1 <= w <= MAX_LAYER_WIDTH for w in net)
        ):
            raise PolicyError(
                f"{p}: policy_kwargs.net_arch {str(arch)[:80]} is not a network this loads "
                f"(at most {MAX_LAYERS} layers of 1 to {MAX_LAYER_WIDTH} units)"
            )


def load_ppo(path: str | Path, env: Any = None) -> Any:
    """``PPO.load(path, env=env, device="cpu")`` without unpickling anything from the file.

    SB3 keeps the objects it cannot write as JSON (policy class, spaces, schedules, ...)
    cloudpickled in the zip's ``data`` entry, and unpickling a crafted zip runs its code. Here
    every such entry is rebuilt from trusted parts (:func:`_rebuild_serialized`) and handed to
    SB3 as ``custom_objects``, which SB3 uses *instead of* deserialising the entry; an entry
    that cannot be rebuilt is a PolicyError naming the file and the entry, raised before SB3
    reads the file. The file is read once: SB3 loads the very bytes that were checked. The
    tensors (``*.pth``) are read by SB3 with ``torch.load(..., weights_only=True)``."""
    from stable_baselines3 import PPO

    configure_torch()
    p = Path(path)
    if not p.is_file():
        raise PolicyError(f"{p}: model file not found")
    raw = p.read_bytes()
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            held = sum(i.file_size for i in z.infolist())  # zipfile reads no more than this
            if held > MAX_MODEL_BYTES:
                raise PolicyError(
                    f"{p}: the zip holds {held:,} bytes uncompressed, over the "
                    f"{MAX_MODEL_BYTES:,} a model may"
                )
            data = json.loads(z.read("data"))
            if not isinstance(data, dict):
                raise ValueError("the 'data' entry is not a JSON object")
            _check_net_arch(p, data.get("policy_kwargs"))
            obs_cfg = _zip_observation_config(z, p)
    except PolicyError:
        raise
    except zipfile.BadZipFile:
        raise PolicyError(f"{p}: not a Stable-Baselines3 model (not a zip file)") from None
    except Exception as exc:
        raise PolicyError(f"{p}: not a Stable-Baselines3 model ({_one_line(exc)})") from None
    custom = _rebuild_serialized(p, data, obs_cfg)
    try:
        return PPO.load(io.BytesIO(raw), env=env, device="cpu", custom_objects=custom)
    except Exception as exc:  # SB3 raises many types for corrupt archives
        raise PolicyError(f"{p}: cannot load model ({_one_line(exc)})") from None


def _one_line(exc: Exception) -> str:
    """``exc`` as one line: the CLI's ``error:`` line shows only the first one. For torch's
    (long, multi-line) refusal of a ``*.pth`` entry that holds more than tensors, its reason."""
    lines = [ln.strip() for ln in re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).splitlines()]
    lines = [ln for ln in lines if ln]
    if isinstance(exc, pickle.UnpicklingError) and lines and "weights only" in lines[0].lower():
        # torch's first line is its advice to load without weights_only (never take it on
        # a file someone handed you); the reason is on a later line, after a marker in some
        # torch versions, and the documentation pointer ends it.
        marked, other = [], []
        for ln in lines[1:]:
            if ln.startswith("Check the documentation"):
                break
            if "WeightsUnpickler error:" in ln:  # its first sentence; the rest is advice
                why = ln.split("WeightsUnpickler error:", 1)[1].split(". ", 1)[0].strip()
                marked += [why] if why else []
            elif "weights_only" not in ln:  # the numbered advice mentions it
                other.append(ln)
        why = next(iter(marked + other), "no reason given")
        return f"a tensor entry holds more than tensors, refused by weights_only loading: {why}"
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"


_POLICY_CLASSES = {("stable_baselines3.common.policies", "MultiInputActorCriticPolicy")}
"""The policy classes a model zip may name (SB3's ``MultiInputPolicy`` is this one)."""
_ROLLOUT_BUFFER_CLASSES = {("stable_baselines3.common.buffers", "DictRolloutBuffer")}
_RESET_ON_LOAD = (
    "_last_obs",
    "_last_original_obs",
    "_last_episode_starts",
    "ep_info_buffer",
    "ep_success_buffer",
)
"""Rollout state that SB3 rebuilds when it is ``None`` as ``learn`` starts (the env is reset,
the episode-info windows start empty); predicting never uses it."""
_CONSTANT_SCHEDULE = re.compile(r"ConstantSchedule\(val=([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\)")
_BOX_SHAPE = re.compile(r"'(\w+)': Box\([^()]*\(([\d, ]*)\)")
_PICKLE_BOOKKEEPING = {"PROTO", "FRAME", "MEMOIZE", "PUT", "BINPUT", "LONG_BINPUT", "STOP"}


def _pickled_global(blob: object) -> tuple[str, str] | None:
    """(module, name) when the base64 pickle ``blob`` is nothing but a reference to an
    importable global (how cloudpickle writes an importable class), else None. The opcodes are
    only parsed (``pickletools.genops``), never executed."""
    try:
        ops = [
            (op.name, arg)
            for op, arg, _ in pickletools.genops(base64.b64decode(str(blob)))
            if op.name not in _PICKLE_BOOKKEEPING
        ]
    except Exception:
        return None
    names = [name for name, _ in ops]
    if names == ["GLOBAL"]:
        module, _, name = str(ops[0][1]).partition(" ")
        return module, name
    if names in (
        ["SHORT_BINUNICODE"] * 2 + ["STACK_GLOBAL"],
        ["BINUNICODE"] * 2 + ["STACK_GLOBAL"],
    ):
        return str(ops[0][1]), str(ops[1][1])
    return None


def _rebuild_serialized(
    p: Path, data: dict[str, Any], obs_cfg: ObservationConfig
) -> dict[str, Any]:
    """``custom_objects`` for ``PPO.load``: a trusted replacement for every cloudpickled entry
    of the zip's ``data``, built from the project's own code and the JSON text SB3 writes next
    to each pickle; PolicyError naming ``p`` and the entry for one it cannot rebuild.

    - ``policy_class``, ``rollout_buffer_class``: from a fixed registry, when the pickle is a
      bare reference to a registered class (parsed, not run);
    - ``observation_space``: ``observation_space(obs_cfg, grouping)``, grouping when the
      recorded space has a ``groups`` key; its keys and shapes must be the recorded ones;
    - ``action_space``: ``Discrete(N_ACTIONS)``;
    - ``lr_schedule``: constant ``learning_rate`` (SB3 rebuilds it from that anyway);
      ``clip_range``, ``clip_range_vf``: the constant the recorded ``ConstantSchedule`` shows;
    - the rollout state in ``_RESET_ON_LOAD``: ``None``."""
    from stable_baselines3.common.buffers import DictRolloutBuffer
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy
    from stable_baselines3.common.utils import FloatSchedule

    def refuse(key: str, why: str) -> PolicyError:
        return PolicyError(f"{p}: cannot load model: entry {key!r} {why}; refusing to unpickle it")

    custom: dict[str, Any] = {}
    for key, entry in data.items():
        if not (isinstance(entry, dict) and ":serialized:" in entry):
            continue  # plain JSON: SB3 reads it as it is
        kind = entry.get(":type:")
        if key in ("policy_class", "rollout_buffer_class"):
            known = _POLICY_CLASSES if key == "policy_class" else _ROLLOUT_BUFFER_CLASSES
            if _pickled_global(entry[":serialized:"]) not in known:
                raise refuse(key, f"is not one of the known classes {sorted(known)}")
            custom[key] = (
                MultiInputActorCriticPolicy if key == "policy_class" else DictRolloutBuffer
            )
        elif key == "observation_space":
            spaces = entry.get("spaces")
            if kind != "<class 'gymnasium.spaces.dict.Dict'>" or not isinstance(spaces, str):
                raise refuse(key, f"is not a recorded gymnasium Dict space (a {kind})")
            space = observation_space(obs_cfg, "'groups'" in spaces)
            recorded = {
                k: tuple(int(n) for n in shape.split(",") if n.strip())
                for k, shape in _BOX_SHAPE.findall(spaces)
            }
            rebuilt = {k: sp.shape for k, sp in space.spaces.items()}
            if recorded != rebuilt:
                raise refuse(
                    key, f"has the shapes {recorded}, the model's observation config {rebuilt}"
                )
            custom[key] = space
        elif key == "action_space":
            if kind != "<class 'gymnasium.spaces.discrete.Discrete'>" or entry.get("n") != str(
                N_ACTIONS
            ):
                raise refuse(key, f"is not Discrete({N_ACTIONS}) (a {kind}, n={entry.get('n')})")
            custom[key] = gym.spaces.Discrete(N_ACTIONS)
        elif key == "lr_schedule":
            lr = data.get("learning_rate")
            if isinstance(lr, bool) or not isinstance(lr, int | float):
                raise refuse(key, f"has no constant learning_rate (recorded {lr!r})")
            custom[key] = FloatSchedule(float(lr))
        elif key in ("clip_range", "clip_range_vf"):
            text = entry.get("value_schedule")
            m = _CONSTANT_SCHEDULE.fullmatch(text) if isinstance(text, str) else None
            if m is None:
                raise refuse(key, f"is not a constant schedule (recorded {text!r})")
            custom[key] = FloatSchedule(float(m.group(1)))
        elif key in _RESET_ON_LOAD:
            custom[key] = None
        else:
            raise refuse(key, f"(a {kind}) is not one this loader can rebuild")
    return custom


OBSERVATION_ENTRY = "sango_observation.json"
"""The zip entry in which training records the model's whole ObservationConfig."""


def save_observation_config(path: str | Path, cfg: ObservationConfig) -> None:
    """Record ``cfg`` inside the model zip ``path`` (SB3's loader ignores the extra entry)."""
    with zipfile.ZipFile(path, "a") as z:
        z.writestr(OBSERVATION_ENTRY, json.dumps(asdict(cfg), sort_keys=True))


def model_observation_config(path: str | Path) -> ObservationConfig:
    """The ObservationConfig a PPO zip was trained with: the one training recorded in it, or
    for zips without that record (models from before it) what the observation space tells,
    ``move_features`` when it has a ``moves`` entry, ``relative_velocity`` when it has a
    ``motion`` entry, with the other fields at their defaults.
    Unreadable files give the defaults (``load_model`` then reports what is wrong with them);
    a record that is not a valid ObservationConfig raises PolicyError naming the file."""
    try:
        with zipfile.ZipFile(path) as z:
            return _zip_observation_config(z, path)
    except PolicyError:
        raise
    except Exception:
        return ObservationConfig()


def _zip_observation_config(z: zipfile.ZipFile, path: str | Path) -> ObservationConfig:
    """:func:`model_observation_config` of an open zip; reading errors propagate."""
    if OBSERVATION_ENTRY not in z.namelist():
        spaces = str(json.loads(z.read("data"))["observation_space"]["spaces"])
        return ObservationConfig(
            move_features="'moves'" in spaces, relative_velocity="'motion'" in spaces
        )
    recorded = z.read(OBSERVATION_ENTRY)
    try:
        values = json.loads(recorded)
        if not isinstance(values, dict):
            raise ConfigError("not a mapping")
        return from_dict(ObservationConfig, values, prefix="observation.")
    except (ValueError, ConfigError) as exc:
        raise PolicyError(f"{path}: bad {OBSERVATION_ENTRY} ({exc})") from None


class PpoAgent:
    """Greedy (deterministic) actions of a trained model."""

    def __init__(
        self,
        path: str | Path,
        expected: gym.spaces.Dict,
        label: str = "",
        observation: ObservationConfig | None = None,
    ) -> None:
        """``observation``: the config ``expected`` was built from; the world the agent acts
        in must build its observations with it (:attr:`observation`)."""
        self.model = load_model(path, expected)
        self.name = label or Path(path).name
        self.observation = observation or ObservationConfig()

    def reset(self, sim: object) -> None:
        pass

    def predict(self, obs: dict[str, NDArray[np.float32]]) -> int:
        action, _ = self.model.predict(obs, deterministic=True)
        return int(action)

    def act(self, world: object, obs: dict[str, NDArray[np.float32]]) -> int:
        return self.predict(obs)
