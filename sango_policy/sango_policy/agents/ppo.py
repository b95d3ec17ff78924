"""The PPO agent: a Stable-Baselines3 model behind the shared observation builder."""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from sango_sim.errors import ConfigError
from sango_sim.params import from_dict

from ..errors import PolicyError
from ..observation import ObservationConfig


def load_model(path: str | Path, expected: gym.spaces.Dict) -> Any:
    """Load a PPO zip and check its observation space matches ``expected``; errors name both."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    p = Path(path)
    if not p.is_file():
        raise PolicyError(f"{p}: model file not found")
    if not zipfile.is_zipfile(p):
        raise PolicyError(f"{p}: not a Stable-Baselines3 model (not a zip file)")
    try:
        model = PPO.load(p, device="cpu")
    except Exception as exc:  # SB3 raises many types for corrupt archives
        raise PolicyError(f"{p}: cannot load model ({type(exc).__name__}: {exc})") from None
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
            if OBSERVATION_ENTRY not in z.namelist():
                spaces = str(json.loads(z.read("data"))["observation_space"]["spaces"])
                return ObservationConfig(
                    move_features="'moves'" in spaces, relative_velocity="'motion'" in spaces
                )
            recorded = z.read(OBSERVATION_ENTRY)
    except Exception:
        return ObservationConfig()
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
