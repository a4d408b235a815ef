"""Helpers shared by the CLI verbs: common options, config sections, output, progress."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any, Iterable


from ..scenario.config import load_config, section
from ..core.jsonable import jsonable


def add_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", metavar="FILE.yaml", help="YAML config: one section per parameter set, SI units"
    )


def add_json(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def add_plot(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--plot", metavar="FILE.png", help="write a figure of the result")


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


__all__ = ["Progress", "add_config", "add_measured", "measured_kwargs", "add_json", "add_plot", "config_of", "emit", "section", "to_json"]
