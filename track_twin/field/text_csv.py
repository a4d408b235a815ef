"""The small text-CSV layout every field file of the project shares.

A survey CSV, a sensor CSV and a train-event CSV are UTF-8 text: ``# key: value`` metadata lines
first, then a header line and one row per line; blank lines and other ``#`` lines are ignored.
This module reads such a file (with the data-file size limit, one-line errors) and walks its
lines; each format checks its own header and rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

from ..core.limits import MAX_DATA_FILE_BYTES, read_text_limited

__all__ = ["data_lines", "read_data_text"]


def read_data_text(path: str | Path, what: str) -> tuple[str, str]:
    """``(name, text)`` of a field data file: UTF-8, at most the data-file size limit.

    Raises :class:`~track_twin.core.errors.InputError` naming the file (and, for bad UTF-8,
    the byte and line).
    """
    return str(Path(path)), read_text_limited(path, what=what, max_bytes=MAX_DATA_FILE_BYTES)


def data_lines(text: str, meta: dict[str, tuple[str, int]] | None = None) -> Iterator[tuple[int, str]]:
    """The data lines of ``text`` (header first), stripped, with their 1-based line numbers.

    ``# key: value`` lines before the first data line go into ``meta`` as
    ``key -> (value, line number)``; blank lines and other comments are skipped.
    """
    started = False
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            key, sep, value = line[1:].partition(":")
            if sep and not started and meta is not None:
                meta[key.strip()] = (value.strip(), ln)
            continue
        started = True
        yield ln, line
