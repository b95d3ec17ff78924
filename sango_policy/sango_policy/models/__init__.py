"""Shipped PPO models: which file serves which scenario and grouping mode."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: scenario -> model stem; "-grouping" / "-nogrouping" is appended.
_MODEL_FOR = {
    "env-1": "mosang-eval",
    "env-2": "mosang-eval",
    "env-3": "mosang-eval",
    "cog-complex": "cog-complex",
}


def models_dir() -> Path:
    return Path(str(resources.files("sango_policy") / "models"))


def shipped_model_path(scenario: str, grouping: bool) -> Path | None:
    """The shipped model for a scenario, or None when no model was trained for it."""
    stem = _MODEL_FOR.get(
        scenario, "mosang-eval" if scenario.startswith(("mosang", "world")) else None
    )
    if stem is None:
        return None
    p = models_dir() / f"{stem}-{'grouping' if grouping else 'nogrouping'}.zip"
    return p if p.is_file() else None
