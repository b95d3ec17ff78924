"""Self-documenting config fields: one default, one doc line and one range per parameter.

Every config dataclass in SANGO declares its fields with :func:`param`, so that validation,
YAML overrides, CLI flags and ROS 2 parameter descriptors are all generated from the same
place (``dataclasses.fields(cls)[i].metadata``).
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from .errors import ConfigError

T = TypeVar("T")

_SHOWN = reprlib.Repr()
_SHOWN.maxlevel, _SHOWN.maxlist, _SHOWN.maxdict, _SHOWN.maxstring, _SHOWN.maxother = (
    2,
    4,
    4,
    60,
    60,
)


def shown(value: Any) -> str:
    """``repr(value)`` cut short for an error message: a config file's value can be a nest of
    YAML aliases that would print as gigabytes."""
    return _SHOWN.repr(value)


def param(
    default: Any,
    doc: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    choices: tuple[Any, ...] | None = None,
    read_only: bool = False,
) -> Any:
    """A dataclass field with its documentation and valid range in the metadata.

    ``low``/``high`` are inclusive bounds unless ``low_open`` (then ``> low``).
    ``read_only`` marks parameters whose change needs a restart (ROS declares them read-only).
    """
    meta = {
        "doc": doc,
        "low": low,
        "high": high,
        "low_open": low_open,
        "choices": choices,
        "read_only": read_only,
    }
    if isinstance(default, list | dict | set):
        raise TypeError("mutable defaults are not allowed; use a tuple")
    return dataclasses.field(default=default, metadata=meta)


def check_value(prefix: str, f: dataclasses.Field[Any], value: Any) -> None:
    """Raise ConfigError naming ``prefix + f.name`` when ``value`` violates the field's range."""
    m = f.metadata
    name = prefix + f.name
    if m.get("choices") is not None and value not in m["choices"]:
        raise ConfigError(f"{name} must be one of {list(m['choices'])}, got {shown(value)}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return
    if value != value:  # NaN
        raise ConfigError(f"{name} must be a number, got NaN")
    if isinstance(value, float) and math.isinf(value):
        raise ConfigError(f"{name} must be finite, got {value}")
    low, high = m.get("low"), m.get("high")
    if low is not None:
        if m.get("low_open") and not value > low:
            raise ConfigError(f"{name} must be > {low}, got {value}")
        if not m.get("low_open") and not value >= low:
            raise ConfigError(f"{name} must be >= {low}, got {value}")
    if high is not None and not value <= high:
        raise ConfigError(f"{name} must be <= {high}, got {value}")


def validate_fields(obj: Any, prefix: str = "") -> None:
    """Check every documented field of a dataclass instance against its metadata."""
    for f in dataclasses.fields(obj):
        if "doc" in f.metadata:
            check_value(prefix, f, getattr(obj, f.name))


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(name: str, tp: Any, value: Any) -> Any:
    origin = typing.get_origin(tp)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        return from_dict(tp, value, prefix=name + ".")  # which refuses what is not a mapping
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(name, args[0], value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {shown(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{name} must be an integer, got {shown(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name} must be a number, got {shown(value)}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {shown(value)}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{name} must be a list, got {shown(value)}")
        targs = typing.get_args(tp)
        inner: Any = targs[0] if targs else float
        return tuple(_coerce(f"{name}[{i}]", inner, v) for i, v in enumerate(value))
    return value


def from_dict(cls: type[T], data: Mapping[str, Any], prefix: str = "") -> T:
    """Build ``cls`` from a (nested) mapping; unknown keys are an error naming the key."""
    if not isinstance(data, Mapping):
        what = prefix.rstrip(".") or "the config"
        raise ConfigError(f"{what} must be a mapping, got {shown(data)}")
    hints = _field_types(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise ConfigError(
                f"unknown parameter {prefix}{key} (valid: {', '.join(sorted(names))})"
            )
        kwargs[key] = _coerce(prefix + key, hints[key], value)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if prefix and not str(exc).startswith(prefix):
            raise ConfigError(f"{prefix}{exc}") from None
        raise


def override(obj: T, data: Mapping[str, Any]) -> T:
    """A copy of dataclass ``obj`` with the (nested) values of ``data`` replaced."""
    current = to_dict(obj)
    _deep_update(current, data)
    return from_dict(type(obj), current)


def _deep_update(base: dict[str, Any], data: Mapping[str, Any]) -> None:
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            _deep_update(base[key], value)
        else:
            base[key] = value


def to_dict(obj: Any) -> dict[str, Any]:
    """Nested plain dict of a config dataclass (tuples become lists, for YAML)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v: Any = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = list(v)
        else:
            out[f.name] = v
    return out


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; errors name the file."""
    import yaml

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a YAML file (not UTF-8 text)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: top level must be a mapping")
    return data


def flat_fields(cls: type, prefix: str = "") -> list[tuple[str, dataclasses.Field[Any], Any]]:
    """(dotted name, field, type) for every leaf field of a nested config class."""
    hints = _field_types(cls)
    out = []
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out.extend(flat_fields(tp, prefix + f.name + "."))  # type: ignore[arg-type]
        else:
            out.append((prefix + f.name, f, tp))
    return out
