"""Helpers shared by the CLI verbs: common options, config sections, output, progress.

Bounded numeric options (:func:`number`) and output paths checked before the computation
(:func:`check_output_file`, :func:`check_output_dir`) live here, so that every verb refuses a
bad value or an unwritable path in one line, in milliseconds, and not after minutes of work.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterable


from ..core.errors import InputError
from ..core.jsonable import jsonable
from ..core.limits import warn_implausible
from ..core.params import format_number
from ..scenario.config import load_config, section

#: Figure formats every ``--plot`` accepts (matplotlib's Agg canvas writes them all).
FIGURE_EXTENSIONS = (".png", ".pdf", ".svg", ".eps", ".ps")

#: Plausible range of a speed given in km/h on the command line (the same as the configs':
#: nothing runs faster than 900 km/h), and the speed above which it is most likely a mistake.
SPEED_KMH_MAX = 900.0
SPEED_KMH_WARN = 400.0


def number(
    lo: float,
    hi: float,
    *,
    unit: str = "",
    lo_open: bool = False,
    hi_open: bool = False,
    integer: bool = False,
) -> Callable[[str], float | int]:
    """An argparse ``type`` for a number in a plausible range, refused outside in one line.

    Parameters
    ----------
    lo, hi
        The range (inclusive unless ``lo_open`` / ``hi_open``).
    unit
        Unit shown in the message ("km/h", "s").
    integer
        Accept whole numbers only (written ``400`` or ``4e2``) and return an int.

    The message names the range: ``argument --dt: must be in (0, 0.1] s, got 1e+300``.
    """
    rng = (f"{'(' if lo_open else '['}{format_number(lo)}, {format_number(hi)}{')' if hi_open else ']'}"
           f"{' ' + unit if unit else ''}")
    kind = "a whole number" if integer else "a number"

    def parse(text: str):
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {kind} in {rng}, got {text[:40]!r}") from None
        ok = math.isfinite(x) and (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)
        if not ok:
            raise argparse.ArgumentTypeError(f"must be in {rng}, got {text[:40]}")
        if integer:
            if not x.is_integer():
                raise argparse.ArgumentTypeError(f"must be a whole number in {rng}, got {text[:40]}")
            return int(x)
        return x

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in messages
    return parse


#: Flag types shared by the verbs (the ranges of the config keys they override).
DT_S = number(0.0, 0.1, unit="s", lo_open=True)
ELEMENTS_PER_BAY = number(1, 64, integer=True)
GAP_M = number(0.0, 1000.0, unit="m")
POSITION_M = number(0.0, 1e5, unit="m")
LIMIT_POSITION = number(0.0, 1.0)
REALISATIONS = number(1, 1000, integer=True)


def speed_kmh() -> Callable[[str], float]:
    """An argparse ``type`` for a speed in km/h: in (0, 900] km/h."""
    return number(0.0, SPEED_KMH_MAX, unit="km/h", lo_open=True)


def warn_speed(flag: str, value_kmh: float | None) -> None:
    """A plausibility warning for a speed flag above 400 km/h (refused with ``--strict``)."""
    if value_kmh is not None and value_kmh > SPEED_KMH_WARN:
        warn_implausible(
            f"{flag} {value_kmh:g} km/h is above {SPEED_KMH_WARN:g} km/h: legal, but most likely "
            "a unit mistake"
        )


def _probe_dir(d: Path, shown: str) -> None:
    """Refuse a directory that cannot be written (tried, not guessed: root ignores modes)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".track-twin-probe-", dir=d)
    except OSError as exc:
        raise InputError(f"{shown}: cannot write into {d}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(name)


def _existing_ancestor(p: Path) -> Path:
    for a in [p, *p.parents]:
        if a.exists():
            return a
    return Path(".")


def check_output_file(
    path: str | None, *, flag: str, extensions: tuple[str, ...] | None = None,
    create_parents: bool = False,
) -> Path | None:
    """Check an output file before the computation; ``None`` passes.

    Refused in one line: an existing directory, a missing parent (unless ``create_parents``),
    a parent that is a file, a directory that cannot be written, an extension not in
    ``extensions`` (so ``--plot DIR`` does not silently become ``DIR.png``).
    """
    if path is None:
        return None
    p = Path(path)
    if path.endswith(("/", os.sep)) or p.is_dir():
        raise InputError(f"{flag} {path} is a directory; give a file name")
    if extensions is not None and p.suffix.lower() not in extensions:
        what = f"extension {p.suffix!r}" if p.suffix else "no extension"
        raise InputError(f"{flag} {path}: {what}; use one of {', '.join(extensions)}")
    parent = p.parent
    if not parent.exists():
        if not create_parents:
            raise InputError(f"{flag} {path}: directory {parent} does not exist")
        parent = _existing_ancestor(parent)
    if not parent.is_dir():
        raise InputError(f"{flag} {path}: {parent} is not a directory")
    _probe_dir(parent, f"{flag} {path}")
    return p


def check_output_dir(path: str | None, *, flag: str) -> Path | None:
    """Check an output directory (created later, with its parents) before the computation.

    Refused in one line: an existing file in its place, an existing file among its parents,
    or a directory that cannot be written.
    """
    if path is None:
        return None
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{flag} {path} is a file; give a directory")
    base = _existing_ancestor(p)
    if not base.is_dir():
        raise InputError(f"{flag} {path}: {base} is a file, not a directory")
    _probe_dir(base, f"{flag} {path}")
    return p


def add_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", metavar="FILE.yaml", help="YAML config: one section per parameter set, SI units"
    )


def add_json(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def add_plot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plot", metavar="FILE.png",
                        help="write a figure of the result (" + ", ".join(FIGURE_EXTENSIONS) + ")")


def check_plot(args: argparse.Namespace) -> None:
    """Check ``--plot`` before the computation (see :func:`check_output_file`)."""
    check_output_file(getattr(args, "plot", None), flag="--plot", extensions=FIGURE_EXTENSIONS)


def config_of(args: argparse.Namespace) -> dict[str, Any]:
    """The validated config named by ``--config`` (empty when not given)."""
    return load_config(getattr(args, "config", None))


def to_json(obj: Any) -> str:
    """JSON text of ``obj`` (numpy arrays and scalars converted; non-finite floats -> null)."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def emit(args: argparse.Namespace, result: dict[str, Any], lines: Iterable[str]) -> None:
    """Print ``result`` as JSON with ``--json``, else the human-readable ``lines``."""
    if getattr(args, "json", False):
        sys.stdout.write(to_json(result) + "\n")
    else:
        for line in lines:
            sys.stdout.write(line + "\n")


class Progress:
    """A progress line on stderr: redrawn in place on a terminal, a few plain lines otherwise."""

    def __init__(self, total: int, label: str, enabled: bool = True, stream=None):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()
        self._last_pct = -1

    def update(self, done: int, note: str = "") -> None:
        if not self.enabled:
            return
        pct = int(100 * min(done, self.total) / self.total)
        step = 1 if self.tty else 25
        if pct // step == self._last_pct // step and done < self.total:
            return
        self._last_pct = pct
        elapsed = time.perf_counter() - self.t0
        text = f"{self.label}: {done}/{self.total} ({pct:3d} %) {elapsed:6.1f} s {note}"
        if self.tty:
            self.stream.write("\r" + text.ljust(78))
            if done >= self.total:
                self.stream.write("\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def add_measured(parser: argparse.ArgumentParser) -> None:
    """Options choosing the window and band of a measured ``--irregularity`` profile."""
    parser.add_argument("--rail", choices=("left", "right", "mean"), default=None,
                        help="survey CSV: rail whose level is used (default: config's measured.rail, mean)")
    parser.add_argument("--from-km", type=float, default=None, metavar="KM",
                        help="chainage where the wheel run starts, km: a window of a profile longer than "
                        "the track model (sets the track length and the wheel run; with --to-km)")
    parser.add_argument("--to-km", type=float, default=None, metavar="KM",
                        help="chainage where the wheel run ends, km")
    parser.add_argument("--band-m", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                        help="band-pass the measured profile to MIN-MAX m wavelengths first (default: unfiltered)")


def measured_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The :func:`add_measured` options as keyword arguments of ``build_scenario``."""
    return {"rail": args.rail, "from_km": args.from_km, "to_km": args.to_km, "band_m": args.band_m}


__all__ = [
    "FIGURE_EXTENSIONS", "Progress", "add_config", "add_measured", "measured_kwargs", "add_json", "add_plot", "check_output_dir",
    "check_output_file", "check_plot", "config_of", "emit", "number", "section", "speed_kmh", "to_json",
    "warn_speed",
]
