"""Survey format files: the YAML that says how a survey export is laid out, read and validated.

The format itself (its keys and their checks) is :func:`track_twin.field.survey_import.parse_format`,
which takes a plain mapping so that the measurement layer needs no YAML; this module reads the file
with the project's YAML loader.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..core.errors import ConfigError
from ..field.survey_import import SurveyFormat, parse_format
from .config import yaml_load

__all__ = ["load_format"]


def load_format(path: str | Path) -> SurveyFormat:
    """Read and validate a YAML survey format file (see :func:`parse_format`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"cannot read survey format {p}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"survey format {p} is not UTF-8 text") from None
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"survey format {p} is not valid YAML{where}") from None
    return parse_format(data, f"survey format {p}")
