"""Validated, frozen parameter sets: one table drives dataclass, YAML config and ROS parameters.

A configuration section is a frozen dataclass deriving from :class:`Config` whose fields are
declared with :func:`param`.  Each field carries its unit, a one-line description and its
bounds; the same metadata is used

* to validate the value at construction (``__post_init__``), with the field named in the
  message (``"`track.pad_stiffness` must be > 0 N/m, got -1e+08"``),
* to build a section from a mapping read from YAML, rejecting unknown keys
  (:meth:`Config.from_mapping`),
* to declare ROS 2 parameters with descriptors and ranges (:meth:`Config.param_table`).

Every number has a *plausible range*, refused outside with the range in the message: the
bounds its ``param()`` states, and on a side it leaves open the range of its unit
(:data:`UNIT_RANGES`: no stiffness above 1e12 N/m, no speed above 900 km/h, ...), so that a
value read in the wrong unit or mistyped by orders of magnitude fails at load time.  A value
inside the range but beyond ``warn_above`` / ``warn_below`` (or the unit's warning threshold,
:data:`UNIT_WARNINGS`) is legal but almost surely a unit mistake: it raises a
:class:`~track_twin.core.limits.PlausibilityWarning` (one line on stderr from the CLI,
refused with ``--strict``).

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
from .limits import short_repr, warn_implausible

__all__ = ["Config", "ParamSpec", "UNIT_RANGES", "UNIT_WARNINGS", "format_number", "param"]

#: Magnitude bound of a number by its unit, applied on a side its ``param()`` leaves open
#: (``(-hi, hi]`` when both are open).  Each is a few orders above any real track or
#: vehicle (docs/inputs.md lists them with the typical values).
UNIT_RANGES: dict[str, float] = {
    "-": 1e6,  # dimensionless: counts, ratios, exponents (seeds and the like state their own)
    "m": 1e5,  # 100 km: longer than any modelled section or profile
    "km": 1e5,  # chainage: longer than any line (the longest, 9 289 km)
    # sections and stiffnesses leave room for the limit cases of the verification (a rail
    # made shear-rigid, supports made dense), orders above a real track
    "m^2": 1e4,
    "m^4": 1e4,
    "s": 1e6,  # 11.6 days
    "Hz": 1e6,
    "B": float(1 << 31),
    "kg": 1e6,  # a whole 400 m train is ~4.5e5 kg
    "kg m^2": 1e8,
    "kg/m^3": 1e5,
    "N": 1e8,  # 100 MN; a wheel load is ~1e5 N
    "N/m": 1e15,  # pads/ballast ~1e8 N/m; "rigid" springs of the verification ~1e13
    "N s/m": 1e10,
    "N/m^1.5": 1e13,  # Hertz constant ~1e11
    "Pa": 1e13,  # steel 2.1e11 Pa
    "m/s": 250.0,  # 900 km/h: beyond any train
    "km/h": 900.0,
    "cycles": 1e10,  # 1e6 axles a year for 10 000 years
    "axles/day": 1e6,
    "m/cycle": 1e-3,
    "1/cycle": 1.0,
    "mm^(1-beta)/cycle": 1e3,
}

#: Warning threshold by unit: legal, but a unit mistake more often than a real value.
UNIT_WARNINGS: dict[str, float] = {
    "km/h": 400.0,  # no line in service runs faster
    "m/s": 400.0 / 3.6,
}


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
    warn_above: float | None = None,
    warn_below: float | None = None,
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
    warn_above, warn_below
        Values beyond these are accepted with a plausibility warning (a unit mistake, most
        likely); default: the unit's threshold in :data:`UNIT_WARNINGS`, if any.

    A side without a bound gets the unit's magnitude bound (:data:`UNIT_RANGES`).
    """
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices,
            "warn_above": warn_above, "warn_below": warn_below}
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
    warn_above: float | None = None
    warn_below: float | None = None

    @property
    def is_number(self) -> bool:
        """True for numeric rows (float, int, optional float, array of floats)."""
        return self.type in ("float", "int", "optional_float", "float_array")

    def limits(self) -> tuple[float, bool, float, bool]:
        """The plausible range ``(lo, lo_inclusive, hi, hi_inclusive)``: the stated bounds,
        the unit's magnitude bound (:data:`UNIT_RANGES`) on an open side."""
        lo, lo_in = (self.gt, False) if self.gt is not None else (self.ge, True)
        hi, hi_in = (self.lt, False) if self.lt is not None else (self.le, True)
        if lo is None or hi is None:
            try:
                mag = UNIT_RANGES[self.unit]
            except KeyError:
                raise TypeError(
                    f"parameter `{self.name}` ({self.unit}) needs both bounds: its unit has no "
                    "default range in UNIT_RANGES"
                ) from None
            if hi is None:
                hi, hi_in = mag, True
            if lo is None:
                lo, lo_in = -mag, True
        return float(lo), lo_in, float(hi), hi_in

    def range_text(self) -> str:
        """The plausible range as an interval, e.g. ``"(0, 1e+12] N/m"``."""
        lo, lo_in, hi, hi_in = self.limits()
        return f"{'[' if lo_in else '('}{format_number(lo)}, {format_number(hi)}{']' if hi_in else ')'}{_fmt_unit(self.unit)}"

    def warnings_at(self) -> tuple[float | None, float | None]:
        """``(warn_below, warn_above)``: the stated thresholds, else the unit's."""
        above = self.warn_above if self.warn_above is not None else UNIT_WARNINGS.get(self.unit)
        return self.warn_below, above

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
        for spec in Config._table(type(self)):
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
        if mapping is not None and not isinstance(mapping, Mapping):
            raise ConfigError(f"`{cls.SECTION}` must be a mapping, got {type(mapping).__name__}")
        mapping = dict(mapping or {})
        names = [f.name for f in dataclasses.fields(cls)]
        for key in mapping:
            if key not in names:
                shown = key if isinstance(key, str) else short_repr(key)
                raise ConfigError(
                    f"unknown config key `{cls._where()}{short_repr(shown, 60).strip(chr(39))}` "
                    f"(known keys: {', '.join(names)})"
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
        return Config._table(cls)

    @staticmethod
    def _table(cls) -> list[ParamSpec]:
        # the rows of every param() field, composite fields (validated by the class) left out;
        # construction validates through this, whatever a subclass's param_table() shows
        hints = typing.get_type_hints(cls)
        rows = []
        for f in dataclasses.fields(cls):
            md = f.metadata
            if md.get("composite"):
                continue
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
                    warn_above=md.get("warn_above"),
                    warn_below=md.get("warn_below"),
                )
            )
        return rows


#: Most numbers in one list-valued parameter (monitored positions, bands): a config is typed
#: by hand; a longer list is generated by mistake (or an alias bomb).
_MAX_LIST = 10_000


def format_number(x: float) -> str:
    """A bound as written: whole numbers in full up to 2^53 (a seed's 4294967295), else %g."""
    return str(int(x)) if float(x).is_integer() and 1e6 <= abs(x) < 2**53 and x != 10 ** round(math.log10(abs(x))) else f"{x:g}"


def _fmt_unit(unit: str) -> str:
    return "" if unit in ("", "-") else f" {unit}"


def _check_number(spec: ParamSpec, x: float, where: str, shown: Any) -> None:
    name = f"`{where}{spec.name}`"
    u = _fmt_unit(spec.unit)
    got = short_repr(shown)
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be a finite number in {spec.range_text()}, got {got}")
    lo, lo_in, hi, hi_in = spec.limits()
    if not (x >= lo if lo_in else x > lo):
        side = f"{'>=' if lo_in else '>'} {format_number(lo)}"
    elif not (x <= hi if hi_in else x < hi):
        side = f"{'<=' if hi_in else '<'} {format_number(hi)}"
    else:
        below, above = spec.warnings_at()
        if above is not None and x > above:
            warn_implausible(
                f"{name} = {x:g}{u} is above {above:g}{u}: legal, but most likely a unit mistake"
            )
        elif below is not None and x < below:
            warn_implausible(
                f"{name} = {x:g}{u} is below {below:g}{u}: legal, but most likely a unit mistake"
            )
        return
    raise ConfigError(f"{name} must be {side}{u}, got {got} (plausible range {spec.range_text()})")


def _as_float(spec: ParamSpec, value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(
            f"`{where}{spec.name}` must be a number{_fmt_unit(spec.unit)}, got {short_repr(value)}"
        )
    try:
        return float(value)
    except OverflowError:  # an integer beyond the float range (YAML reads 1e400 as inf, 10**400 as int)
        raise ConfigError(
            f"`{where}{spec.name}` must be in {spec.range_text()}, got {short_repr(value)}"
        ) from None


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
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or (isinstance(value, float) and not value.is_integer())):
            raise ConfigError(f"{name} must be an integer, got {short_repr(value)}")
        _check_number(spec, _as_float(spec, value, where), where, value)
        return int(value)
    if spec.type == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {short_repr(value)}")
        return value
    if spec.type in ("str", "optional_str"):
        if value is None and spec.type == "optional_str":
            return None
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {short_repr(value)}")
        if spec.choices is not None and value not in spec.choices:
            raise ConfigError(
                f"{name} must be one of {', '.join(map(str, spec.choices))}, got {short_repr(value)}"
            )
        return value
    if spec.type == "float_array":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise ConfigError(f"{name} must be a list of numbers, got {short_repr(value)}")
        items = []
        for v in value:
            items.append(_as_float(spec, v, where))
            if len(items) > _MAX_LIST:
                raise ConfigError(f"{name} must have at most {_MAX_LIST} numbers")
        for v in items:
            _check_number(spec, v, where, value)
        return tuple(items)
    raise TypeError(spec.type)  # pragma: no cover - guarded by _kind
