"""YAML configuration files: one file, one section per core parameter set, SI units.

A config file is a mapping of *sections*; each section is the mapping of one
:class:`~track_twin.core.params.Config` subclass (``track:``, ``integration:``, ...).  Unknown
sections and unknown keys are errors, and every section present is validated when the file is
loaded, so a typo anywhere fails before any work starts.

Files are read with a size limit (:data:`~track_twin.core.limits.MAX_CONFIG_BYTES`), must be
UTF-8, and are parsed by libyaml when available; a key given twice is an error, and error
messages quote at most a few dozen characters of what they refuse (an alias bomb fails in
milliseconds).
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Any, Mapping

import yaml

from ..core.errors import ConfigError
from ..core.limits import MAX_CONFIG_BYTES, read_text_limited, short_repr
from ..core.params import Config

#: libyaml's parser when PyYAML was built with it (100x faster on a large file), else Python's.
_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_BaseLoader):
    """Safe YAML loader that also reads ``1e6``, ``5e-5`` as numbers, and refuses duplicate keys.

    YAML 1.1 (PyYAML) requires a dot and a signed exponent (``1.0e+6``); engineers write
    ``1e6``.  Only plain (unquoted) scalars that Python reads as a float are affected.  A key
    given twice in one mapping is an error naming it and both lines (PyYAML would keep the
    last silently, while an unknown key is an error).
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    continue  # merge keys and complex keys: PyYAML's own checks
                key = self.construct_object(key_node, deep=False)
                line = key_node.start_mark.line + 1
                try:
                    first = seen.setdefault(key, line)
                except TypeError:
                    continue
                if first != line:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {short_repr(key, 60)} (first at line {first})",
                        key_node.start_mark,
                    )
        return super().construct_mapping(node, deep=deep)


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
    """Parse YAML text with the project's loader (safe; ``1e6`` is a number; duplicate keys
    refused)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader derives from SafeLoader


def yaml_error_text(exc: yaml.YAMLError) -> str:
    """One short line for a YAML error: the problem and its line, never the quoted text."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None)
    detail = f": {problem[:100]}" if isinstance(problem, str) and problem else ""
    return f"{where}{detail}"


def load_yaml_file(path: str | Path, what: str, *, error: type[Exception] = ConfigError) -> Any:
    """Read and parse a YAML file with the size limit and the project's loader.

    Raises ``error`` (one line) for an unreadable, oversized, non-UTF-8 or invalid file.
    """
    text = read_text_limited(path, what=what, max_bytes=MAX_CONFIG_BYTES, error=error)
    try:
        return yaml_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{what} {path} is not valid YAML{yaml_error_text(exc)}") from None
    except RecursionError:  # a nesting depth no config has
        raise error(f"{what} {path} is nested too deeply") from None


def check_params_file(path: str | Path) -> Path:
    """Validate a ROS params file (``--params-file``) before any node starts.

    It must be a YAML mapping of node names (or ``/**``) to mappings holding a
    ``ros__parameters`` mapping: what ``rcl`` accepts, checked here so that a bad file is one
    line instead of every node's RCLError.

    Returns the resolved path.
    """
    p = Path(path)
    data = load_yaml_file(p, "params file")
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"params file {p} must be a mapping of node names to "
                          "{ros__parameters: {...}}")
    for node, body in data.items():
        name = short_repr(node, 60)
        if not isinstance(node, str):
            raise ConfigError(f"params file {p}: node name {name} is not a string")
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ConfigError(f"params file {p}: `{node}` must hold a `ros__parameters` mapping")
    return p.resolve()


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
    "section": "track_twin.assets.section:SectionConfig",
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
    data = load_yaml_file(p, "config")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config {p} must be a mapping of sections, got {type(data).__name__}")
    for name, body in data.items():
        cls = section_class(name if isinstance(name, str) else short_repr(name, 40))
        if body is not None and not isinstance(body, dict):
            raise ConfigError(f"config section `{name}` must be a mapping")
        cls.from_mapping(body)  # validate now, fail before any work
    return data


def section(config: Mapping[str, Any], name: str, **overrides: Any) -> Any:
    """Build section ``name`` from a loaded config, command-line ``overrides`` winning."""
    return section_class(name).from_mapping(config.get(name), **overrides)
