"""ROS 2 parameters from config dataclasses: one parameter per field, same default, doc and
range, checked at start and at runtime.

Every field is declared with ``sango_sim.params.param``, which carries its doc and range in
its metadata. The node supplies ``build``, which turns the flat values into its config objects
and raises ``ValueError`` (ConfigError, GroupingError) for cross-field problems; an update
is applied only when ``build`` accepts the whole new set. This module imports message types
only; ``declare`` takes the node as an argument.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)

from sango_sim.params import check_value, flat_fields

_ROS_TYPE = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}
_INT_MAX = 2**63 - 1


class ParameterStartError(Exception):
    """A parameter override given at start is invalid; the message names it."""


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter generated from one dataclass field."""

    name: str
    type: type
    default: Any
    doc: str
    field: dataclasses.Field[Any] | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(
            name=self.name,
            type=_ROS_TYPE[self.type],
            description=self.doc,
            read_only=self.read_only,
        )
        m = self.field.metadata if self.field is not None else {}
        low, high = m.get("low"), m.get("high")
        if m.get("choices") is not None:
            d.additional_constraints = "one of " + ", ".join(str(c) for c in m["choices"])
        if self.type is float and (low is not None or high is not None):
            d.floating_point_range = [
                FloatingPointRange(
                    from_value=float(low) if low is not None else -sys.float_info.max,
                    to_value=float(high) if high is not None else sys.float_info.max,
                    step=0.0,
                )
            ]
            if m.get("low_open"):
                d.additional_constraints = f"> {low}"
        elif self.type is int and (low is not None or high is not None):
            d.integer_range = [
                IntegerRange(
                    from_value=int(low) if low is not None else -_INT_MAX,
                    to_value=int(high) if high is not None else _INT_MAX,
                    step=1,
                )
            ]
        return d

    def check(self, value: Any) -> str | None:
        """Why ``value`` is invalid for this field (None when it is valid)."""
        if self.type is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, self.type) or (self.type is int and isinstance(value, bool)):
            return f"{self.name} must be a {self.type.__name__}, got {value!r}"
        if self.field is not None and "doc" in self.field.metadata:
            try:
                check_value(self.name[: -len(self.field.name)], self.field, value)
            except ValueError as exc:
                return str(exc)
        return None


def specs_from_dataclass(
    cls: type, defaults: Any = None, prefix: str = "", read_only: Iterable[str] = ()
) -> list[ParamSpec]:
    """One spec per leaf field of ``cls`` (nested dataclasses become ``a.b`` names).

    Defaults come from the instance ``defaults`` (e.g. a scenario's config), else from the
    class; ``read_only`` adds names to those the metadata marks read-only.
    """
    forced = set(read_only)
    out = []
    for name, f, tp in flat_fields(cls):
        value = _get_path(defaults, name) if defaults is not None else _field_default(f)
        meta = f.metadata
        if "doc" not in meta:
            raise TypeError(f"{cls.__name__}.{name} is not declared with sango_sim.params.param")
        doc = meta["doc"]
        ro = bool(meta.get("read_only")) or (prefix + name) in forced
        out.append(ParamSpec(prefix + name, tp, value, doc, f, ro))
    return out


def nested(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}``, keeping only names under ``prefix``."""
    out: dict[str, Any] = {}
    for key, v in values.items():
        if not key.startswith(prefix):
            continue
        *path, leaf = key[len(prefix) :].split(".")
        d = out
        for p in path:
            d = d.setdefault(p, {})
        d[leaf] = v
    return out


class ParameterTable:
    """Declares specs on a node and validates every later change against ``build``."""

    def __init__(
        self,
        specs: list[ParamSpec],
        build: Callable[[dict[str, Any]], Any],
        on_change: Callable[[Any, set[str]], None] | None = None,
        check: Callable[[Any], None] | None = None,
    ) -> None:
        """``check``: run on the config a runtime change would give, after ``build``; a
        ValueError it raises refuses the change with its message (what a config can only
        show by being used, such as a world in which no start and goal can be placed)."""
        self.specs = {s.name: s for s in specs}
        self.build = build
        self.on_change = on_change
        self.check = check
        self.values: dict[str, Any] = {}
        self.config: Any = None
        self._declaring = False
        self._restoring = False

    def declare(self, node: Any) -> Any:
        """Declare every parameter (overrides from the command line or YAML apply), then
        build the config. Raises ParameterStartError naming the bad parameter."""
        node.add_on_set_parameters_callback(self._on_set)
        self._declaring = True
        try:
            for s in self.specs.values():
                try:
                    p = node.declare_parameter(s.name, s.default, s.descriptor())
                except Exception as exc:  # rclpy's InvalidParameter{Type,Value}Exception
                    raise ParameterStartError(_first_line(exc, s)) from None
                self.values[s.name] = _coerce(s, p.value)
        finally:
            self._declaring = False
        try:
            self.config = self.build(dict(self.values))
        except ValueError as exc:
            raise ParameterStartError(str(exc)) from None
        node.add_post_set_parameters_callback(self._post_set)
        return self.config

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        candidate = dict(self.values)
        for p in params:
            s = self.specs.get(p.name)
            if s is None:
                continue
            reason = s.check(p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            candidate[p.name] = _coerce(s, p.value)
        if self._declaring or self._restoring:
            return SetParametersResult(successful=True)
        try:
            config = self.build(candidate)
            if self.check is not None:
                self.check(config)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Any]) -> None:
        changed = {p.name for p in params if p.name in self.specs}
        if not changed:
            return
        for p in params:
            if p.name in self.specs:
                self.values[p.name] = _coerce(self.specs[p.name], p.value)
        if self._restoring:
            return  # restore() sets the config it restores
        self.config = self.build(dict(self.values))
        if self.on_change is not None:
            self.on_change(self.config, changed)

    def restore(self, node: Any, config: Any) -> list[str]:
        """Set the node's parameters back to ``config``'s values (a config the node went back
        to, when the one a runtime change gave could not be used after all), all at once and
        without the check or ``on_change``: what ``ros2 param get`` shows is then what the
        node runs with. Returns the names set back; RuntimeError if rclpy refused them."""
        from rclpy.parameter import Parameter

        back = [
            Parameter(name, value=_get_path(config, name))
            for name in self.specs
            if self.values[name] != _get_path(config, name)
        ]
        if back:
            # Atomically: one at a time, a half-restored set can be invalid (speed_min back
            # above a changed speed_max), and rclpy would build and check each.
            self._restoring = True
            try:
                result = node.set_parameters_atomically(back)
            finally:
                self._restoring = False
            if not result.successful:
                raise RuntimeError(f"parameters not set back: {result.reason}")
        self.config = config
        return [p.name for p in back]


def _coerce(s: ParamSpec, value: Any) -> Any:
    return float(value) if s.type is float and isinstance(value, int) else value


def _first_line(exc: Exception, s: ParamSpec) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if "type" in type(exc).__name__.lower():
        return f"parameter {s.name} must be a {s.type.__name__} (default {s.default!r}): {text}"
    return f"parameter {s.name}: {text}"


def _get_path(obj: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def _field_default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    raise TypeError(f"field {f.name} has no default")
