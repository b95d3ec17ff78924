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


def shipped_model_path(scenario: str, grouping: bool, kind: str | None = None) -> Path | None:
    """The shipped model for a scenario (or, for a user's blueprint, its world ``kind``), or
    None when no model was trained for it. MOSANG worlds share the model trained on env-1..3,
    COG halls the cog-complex one."""
    fallback = {"mosang": "mosang-eval", "cog": "cog-complex"}.get(kind or "")
    if scenario.startswith(("mosang", "world")):
        fallback = "mosang-eval"
    elif scenario.startswith("cog"):
        fallback = "cog-complex"
    stem = _MODEL_FOR.get(scenario, fallback)
    if stem is None:
        return None
    p = models_dir() / f"{stem}-{'grouping' if grouping else 'nogrouping'}.zip"
    return p if p.is_file() else None
