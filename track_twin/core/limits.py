"""Input limits: sizes checked against memory before allocating, bounded file reads, short
quotes of bad values, and plausibility warnings.

Everything that turns a user's number into an allocation or a loop goes through
:func:`check_count` first, so that ``dt = 1e-9`` or a speed of 0.001 km/h fails in
milliseconds with the product named ("(70 m + run-in 10 m) / 2.8e-07 m/s / 0.0001 s =
2.9e+09 steps") instead of exhausting memory after a minute.  Files are read through
:func:`read_text_limited` (a size limit, UTF-8 checked, one-line errors), so that
``/dev/zero`` or a 20 MB "config" is refused at once.

A value that is legal but almost surely a unit mistake (levels in mm read as m, 100 000 km/h)
is reported by :func:`warn_implausible` as a :class:`PlausibilityWarning`: the CLI prints it
as one line on stderr, or refuses it with ``--strict``.

Standard library only (the core imports numpy, scipy and the standard library).
"""

from __future__ import annotations

import reprlib
import warnings
from pathlib import Path
from typing import Any

from .errors import InputError

__all__ = [
    "MAX_ARRAY_ELEMENTS",
    "MAX_CONFIG_BYTES",
    "MAX_DATA_FILE_BYTES",
    "MAX_PASSAGE_STEPS",
    "MAX_PREDICTION_INCREMENTS",
    "PlausibilityWarning",
    "check_count",
    "memory_budget_bytes",
    "read_text_limited",
    "short_repr",
    "warn_implausible",
]

#: Largest config / preset / params YAML file read, bytes.  The shipped configs are ~2 kB; a
#: YAML file of 1 MiB is already a mistake (and the YAML parser needs ~100x its size in RAM).
MAX_CONFIG_BYTES = 1 << 20
#: Largest data file (profile, PSD table, limit table) read, bytes: a 100 km profile at
#: 0.25 m spacing is ~10 MB of CSV.
MAX_DATA_FILE_BYTES = 64 << 20
#: Most time steps of one passage (run-in included).  The reference case is 7 000 steps, a
#: 400 m train at 80 km/h with dt = 1e-5 s about 2e6; 2e7 steps take over ten minutes.
MAX_PASSAGE_STEPS = 20_000_000
#: Most increments ΔN of a prediction (n_max / delta_cycles; one passage each, ~0.1-1 s): the
#: paper's case has 20, an adaptive run with the defaults at most 1 000.
MAX_PREDICTION_INCREMENTS = 10_000
#: Most elements of one array built from a user's numbers (profile samples, frequencies).
MAX_ARRAY_ELEMENTS = 50_000_000

#: Share of the available memory one allocation may claim.
_MEMORY_SHARE = 0.5
#: Budget used when the available memory cannot be read (not Linux).
_FALLBACK_BUDGET = 2 << 30


class PlausibilityWarning(UserWarning):
    """A value is legal but almost surely a unit mistake (mm read as m, km/h read as m/s)."""


def warn_implausible(message: str) -> None:
    """Report a legal but implausible value (one line; the CLI refuses it with ``--strict``)."""
    warnings.warn(message, PlausibilityWarning, stacklevel=3)


_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to about ``limit`` characters, without building the full text.

    Error messages quote what they refuse; a YAML alias bomb expands to 10^9 elements, so the
    quote must be bounded by construction (``reprlib``), not by slicing a full ``repr``.
    """
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def memory_budget_bytes() -> int:
    """Bytes one allocation may use: half of ``MemAvailable`` (Linux), else 2 GiB."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(int(line.split()[1]) * 1024 * _MEMORY_SHARE)
    except (OSError, ValueError, IndexError):
        pass
    return _FALLBACK_BUDGET


def check_count(
    count: float,
    *,
    what: str,
    product: str,
    limit: float,
    bytes_each: float = 0.0,
    error: type[Exception] = InputError,
) -> int:
    """Refuse a count (steps, samples, ...) above ``limit`` or above the memory budget.

    Parameters
    ----------
    count
        The number about to be allocated or iterated (may be huge or non-finite).
    what
        Its unit in the message, plural ("steps", "samples").
    product
        How it was computed, with the user's numbers, e.g. ``"(70 m + run-in 10 m) / 100 m/s /
        1e-09 s"``; the message reads ``"<product> = <count> <what>: ..."``.
    limit
        Largest count accepted.
    bytes_each
        Memory per item, bytes (0: no memory check).
    error
        Exception class raised (a :class:`~track_twin.core.errors.TrackTwinError`).

    Returns
    -------
    int
        ``count`` as an integer.
    """
    c = float(count)
    if not c == c or c in (float("inf"), float("-inf")):
        raise error(f"{product} is not a finite number of {what}")
    if c > limit:
        raise error(f"{product} = {c:.3g} {what}: more than the limit of {limit:.3g} {what}")
    if bytes_each > 0:
        need = c * bytes_each
        budget = memory_budget_bytes()
        if need > budget:
            raise error(
                f"{product} = {c:.3g} {what} need {need / 2**30:.3g} GiB: more than the "
                f"{budget / 2**30:.3g} GiB this machine can spare"
            )
    return int(c)


def read_text_limited(path: str | Path, *, what: str, max_bytes: int, error: type[Exception] = InputError) -> str:
    """Read a UTF-8 text file of at most ``max_bytes`` bytes, with one-line errors.

    Reads at most ``max_bytes + 1`` bytes whatever the file is (``/dev/zero``, a FIFO that
    never ends, a 20 MB file), so the refusal is immediate.

    Parameters
    ----------
    path
        File to read.
    what
        What the file is, for the message ("config", "profile").
    max_bytes
        Size limit, bytes.
    error
        Exception class raised.
    """
    p = Path(path)
    try:
        if p.is_dir():
            raise error(f"{what} {p} is a directory, not a file")
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise error(f"{what} {p} is larger than the limit of {max_bytes / 2**20:g} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(f"{what} {p} is not UTF-8 text (byte {exc.start}, line {line})") from None
