"""YAML configuration files: one file, one section per core parameter set, SI units.

A config file is a mapping of *sections*; each section is the mapping of one
:class:`~track_twin.core.params.Config` subclass (``track:``, ``integration:``, ...).  Unknown
sections and unknown keys are errors, and every section present is validated when the file is
loaded, so a typo anywhere fails before any work starts.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Any, Mapping

import yaml

from ..core.errors import ConfigError
from ..core.params import Config

class _Loader(yaml.SafeLoader):
    """Safe YAML loader that also reads ``1e6``, ``5e-5`` as numbers.

    YAML 1.1 (PyYAML) requires a dot and a signed exponent (``1.0e+6``); engineers write
    ``1e6``.  Only plain (unquoted) scalars that Python reads as a float are affected.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+
        |[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def yaml_load(text: str):
    """Parse YAML text with the project's loader (safe; ``1e6`` is a number)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader derives from SafeLoader


#: section name -> "module:Class" of its Config subclass.
SECTIONS: dict[str, str] = {
    "track": "track_twin.core.track:TrackConfig",
    "integration": "track_twin.core.integrator:IntegrationConfig",
    "vehicle": "track_twin.core.vehicles:VehicleConfig",
    "contact": "track_twin.core.contact:ContactConfig",
    "passage": "track_twin.core.passage:PassageConfig",
    "irregularity": "track_twin.core.irregularity:IrregularityConfig",
    "quality": "track_twin.core.en13848:QualityConfig",
    "settlement": "track_twin.core.settlement:SettlementConfig",
    "prediction": "track_twin.core.settlement_loop:PredictionConfig",
    "measured": "track_twin.field.section:MeasuredConfig",
}


def section_class(name: str) -> type[Config]:
    """The Config subclass registered for section ``name``."""
    try:
        target = SECTIONS[name]
    except KeyError:
        raise ConfigError(
            f"unknown config section `{name}` (known sections: {', '.join(SECTIONS)})"
        ) from None
    module, cls = target.split(":")
    return getattr(importlib.import_module(module), cls)


def load_config(path: str | Path | None) -> dict[str, Any]:
    """Read and validate a YAML config; ``None`` gives the empty config (all defaults)."""
    if path is None:
        return {}
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config {p}: {exc.strerror}") from None
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"config {p} is not valid YAML{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config {p} must be a mapping of sections, got {type(data).__name__}")
    for name, body in data.items():
        cls = section_class(str(name))
        if body is not None and not isinstance(body, dict):
            raise ConfigError(f"config section `{name}` must be a mapping")
        cls.from_mapping(body)  # validate now, fail before any work
    return data


def section(config: Mapping[str, Any], name: str, **overrides: Any) -> Any:
    """Build section ``name`` from a loaded config, command-line ``overrides`` winning."""
    return section_class(name).from_mapping(config.get(name), **overrides)
