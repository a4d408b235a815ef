"""Survey format files: the YAML that says how a survey export is laid out, read and validated.

The format itself (its keys and their checks) is :func:`track_twin.field.survey_import.parse_format`,
which takes a plain mapping so that the measurement layer needs no YAML; this module reads the file
with the project's YAML loader.
"""

from __future__ import annotations

from pathlib import Path

from ..field.survey_import import SurveyFormat, parse_format
from .config import load_yaml_file

__all__ = ["load_format"]


def load_format(path: str | Path) -> SurveyFormat:
    """Read and validate a YAML survey format file (see :func:`parse_format`)."""
    p = Path(path)
    data = load_yaml_file(p, "survey format")
    return parse_format(data, f"survey format {p}")
