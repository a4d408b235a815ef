"""Validated, frozen parameter sets: one table drives dataclass, YAML config and ROS parameters.

A configuration section is a frozen dataclass deriving from :class:`Config` whose fields are
declared with :func:`param`.  Each field carries its unit, a one-line description and its
bounds; the same metadata is used

* to validate the value at construction (``__post_init__``), with the field named in the
  message (``"`track.pad_stiffness` must be > 0 N/m, got -1e+08"``),
* to build a section from a mapping read from YAML, rejecting unknown keys
  (:meth:`Config.from_mapping`),
* to declare ROS 2 parameters with descriptors and ranges (:meth:`Config.param_table`).

Example
-------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Demo(Config):
...     SECTION = "demo"
...     speed: float = param(10.0, unit="m/s", doc="travel speed", gt=0.0)
>>> Demo.from_mapping({"speed": 3}).speed
3.0
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

from .errors import ConfigError

__all__ = ["Config", "ParamSpec", "param"]


def param(
    default: Any,
    *,
    unit: str,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[Any, ...] | None = None,
) -> Any:
    """Declare a configuration field with its unit, description and bounds.

    Parameters
    ----------
    default
        Default value, in SI units (``unit``).
    unit
        Unit of the value as written in configs and outputs ("m", "N/m", "-", ...).
    doc
        One-line description (shown in ``--help`` tables and ROS parameter descriptors).
    gt, ge, lt, le
        Strict / inclusive lower and upper bounds for numbers (and for every element of a
        tuple of numbers).
    choices
        Allowed values for strings.
    """
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices}
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed; use a tuple")
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ParamSpec:
    """One row of a parameter table: what a ROS node declares and a config accepts."""

    name: str
    type: str  # "float", "int", "bool", "str", "float_array", "optional_float"
    default: Any
    unit: str
    doc: str
    gt: float | None
    ge: float | None
    lt: float | None
    le: float | None
    choices: tuple[Any, ...] | None

    def bounds_text(self) -> str:
        """Human-readable bounds, e.g. ``"> 0"`` or ``"in [-0.333, 0]"``."""
        parts = []
        if self.gt is not None:
            parts.append(f"> {self.gt:g}")
        if self.ge is not None:
            parts.append(f">= {self.ge:g}")
        if self.lt is not None:
            parts.append(f"< {self.lt:g}")
        if self.le is not None:
            parts.append(f"<= {self.le:g}")
        if self.choices is not None:
            parts.append("one of " + ", ".join(str(c) for c in self.choices))
        return " and ".join(parts)


def _kind(tp: Any) -> str:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is float:
        return "float"
    if tp is bool:
        return "bool"
    if tp is int:
        return "int"
    if tp is str:
        return "str"
    if origin is tuple and args and all(a in (float, int) or a is Ellipsis for a in args):
        return "float_array"
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1 and rest[0] is float:
            return "optional_float"
        if len(rest) == 1 and rest[0] is str:
            return "optional_str"
    raise TypeError(f"unsupported config field type {tp!r}")


class Config:
    """Base class of frozen, validated configuration dataclasses (SI units).

    Subclasses are ``@dataclass(frozen=True)`` with every field declared by :func:`param`, and
    set ``SECTION`` to the key under which they appear in a YAML config.
    """

    SECTION: ClassVar[str] = ""

    # -- construction -------------------------------------------------------------------------
    def __post_init__(self) -> None:
        for spec in self.param_table():
            value = getattr(self, spec.name)
            object.__setattr__(self, spec.name, _coerce(spec, value, self._where()))
        self.validate()

    def validate(self) -> None:
        """Cross-field checks; override in subclasses (raise :class:`ConfigError`)."""

    @classmethod
    def _where(cls) -> str:
        return f"{cls.SECTION}." if cls.SECTION else ""

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None, **overrides: Any):
        """Build from a mapping (e.g. a YAML section); unknown keys are errors.

        ``overrides`` (typically command-line options) win over the mapping; ``None`` values
        in ``overrides`` are ignored so that unset options keep the config's value.
        """
        if mapping is None:
            mapping = {}
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"`{cls.SECTION}` must be a mapping, got {type(mapping).__name__}")
        mapping = dict(mapping)
        names = [f.name for f in dataclasses.fields(cls)]
        for key in mapping:
            if key not in names:
                raise ConfigError(
                    f"unknown config key `{cls._where()}{key}` (known keys: {', '.join(names)})"
                )
        mapping.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**mapping)

    def replace(self, **changes: Any):
        """A copy with some fields changed (validated again)."""
        unknown = [k for k in changes if k not in {f.name for f in dataclasses.fields(self)}]
        if unknown:
            raise ConfigError(f"unknown config key `{self._where()}{unknown[0]}`")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of the values (tuples become lists), for YAML/JSON output."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def param_table(cls) -> list[ParamSpec]:
        """The parameter table (name, type, default, unit, bounds, description)."""
        hints = typing.get_type_hints(cls)
        rows = []
        for f in dataclasses.fields(cls):
            md = f.metadata
            if "unit" not in md:
                raise TypeError(f"{cls.__name__}.{f.name} must be declared with param()")
            rows.append(
                ParamSpec(
                    name=f.name,
                    type=_kind(hints[f.name]),
                    default=f.default,
                    unit=md["unit"],
                    doc=md["doc"],
                    gt=md["gt"],
                    ge=md["ge"],
                    lt=md["lt"],
                    le=md["le"],
                    choices=md["choices"],
                )
            )
        return rows


def _fmt_unit(unit: str) -> str:
    return "" if unit in ("", "-") else f" {unit}"


def _check_number(spec: ParamSpec, x: float, where: str, shown: Any) -> None:
    name = f"`{where}{spec.name}`"
    u = _fmt_unit(spec.unit)
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be a finite number{u}, got {shown!r}")
    if spec.gt is not None and not x > spec.gt:
        raise ConfigError(f"{name} must be > {spec.gt:g}{u}, got {shown!r}")
    if spec.ge is not None and not x >= spec.ge:
        raise ConfigError(f"{name} must be >= {spec.ge:g}{u}, got {shown!r}")
    if spec.lt is not None and not x < spec.lt:
        raise ConfigError(f"{name} must be < {spec.lt:g}{u}, got {shown!r}")
    if spec.le is not None and not x <= spec.le:
        raise ConfigError(f"{name} must be <= {spec.le:g}{u}, got {shown!r}")


def _as_float(spec: ParamSpec, value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(
            f"`{where}{spec.name}` must be a number{_fmt_unit(spec.unit)}, got {value!r}"
        )
    return float(value)


def _coerce(spec: ParamSpec, value: Any, where: str) -> Any:
    name = f"`{where}{spec.name}`"
    if spec.type == "float":
        x = _as_float(spec, value, where)
        _check_number(spec, x, where, value)
        return x
    if spec.type == "optional_float":
        if value is None:
            return None
        x = _as_float(spec, value, where)
        _check_number(spec, x, where, value)
        return x
    if spec.type == "int":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        _check_number(spec, float(value), where, value)
        return int(value)
    if spec.type == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {value!r}")
        return value
    if spec.type in ("str", "optional_str"):
        if value is None and spec.type == "optional_str":
            return None
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
        if spec.choices is not None and value not in spec.choices:
            raise ConfigError(
                f"{name} must be one of {', '.join(map(str, spec.choices))}, got {value!r}"
            )
        return value
    if spec.type == "float_array":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise ConfigError(f"{name} must be a list of numbers, got {value!r}")
        items = tuple(_as_float(spec, v, where) for v in value)
        for v in items:
            _check_number(spec, v, where, list(value))
        return items
    raise TypeError(spec.type)  # pragma: no cover - guarded by _kind
