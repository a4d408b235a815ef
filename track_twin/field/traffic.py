"""Train events — the real traffic over the section — and the train-event CSV.

An axle counter or weigh-in-motion station reports, per train, when it passed, its type, its
speed, where its axles are and what each weighs.  One axle passage is one load cycle N of the
settlement law, so the cycles between two dates are the axles counted between them.

Train-event CSV
---------------
UTF-8; a metadata line ``# format: track_twin-train-events/1`` (optionally
``# detector_chainage_m: <m>``), a header and one row per train, in time order::

    # format: track_twin-train-events/1
    time,train_type,speed_kmh,axle_positions_m,static_axle_loads_kn
    2026-03-02T06:12:40.250+00:00,S103,297.4,0;2.5;17.375;19.875,160.1;160.1;158.3;158.3

``time``: ISO 8601 date-time the leading axle passed the detector (no UTC offset: UTC);
``speed_kmh``: km/h, > 0; ``axle_positions_m``: each axle's distance behind the leading axle
(m, ``;``-separated, starting at 0, ascending); ``static_axle_loads_kn``: the static load of
each axle (kN, both wheels, one per axle).  Held in SI once read (m/s, N).
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterable

import numpy as np

from ..core.errors import InputError
from .sensors import parse_time
from .text_csv import data_lines, read_data_text

__all__ = ["FORMAT_TAG", "TrainEvent", "TrainEvents", "read_train_events_csv", "write_train_events_csv"]

#: The value of the ``format`` metadata line of a train-event CSV.
FORMAT_TAG = "track_twin-train-events/1"
HEADER = ["time", "train_type", "speed_kmh", "axle_positions_m", "static_axle_loads_kn"]
#: Plausible bounds: a speed above this (km/h) or an axle load above this (kN) is a unit mistake.
MAX_SPEED_KMH = 500.0
MAX_AXLE_LOAD_KN = 400.0


@dataclass(frozen=True, eq=False)
class TrainEvent:
    """One train over the section.

    Parameters
    ----------
    time : datetime
        When the leading axle passed the detector (aware; converted to UTC).
    train_type : str
        Train type or class.
    speed_m_s : float
        Speed, m/s, > 0.
    axle_position_m : array_like, shape (n_axles,)
        Distance of each axle behind the leading axle, m: 0 first, ascending.
    static_axle_load_n : array_like, shape (n_axles,)
        Static load of each axle, N, > 0 (positive down).
    """

    time: dt.datetime
    train_type: str
    speed_m_s: float
    axle_position_m: np.ndarray
    static_axle_load_n: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.time, dt.datetime) or self.time.tzinfo is None:
            raise InputError(f"train event time must be an aware date-time, got {self.time!r}")
        v = float(self.speed_m_s)
        if not (math.isfinite(v) and 0.0 < v <= MAX_SPEED_KMH / 3.6):
            raise InputError(f"train speed must be > 0 and <= {MAX_SPEED_KMH:g} km/h, got {v * 3.6:g} km/h")
        pos = np.array(self.axle_position_m, dtype=float).ravel()
        load = np.array(self.static_axle_load_n, dtype=float).ravel()
        if pos.size < 1:
            raise InputError("a train needs at least one axle")
        if load.shape != pos.shape:
            raise InputError(f"{pos.size} axle positions but {load.size} axle loads")
        if not np.all(np.isfinite(pos)) or pos[0] != 0.0 or np.any(np.diff(pos) <= 0.0):
            raise InputError("axle positions must start at 0 m and ascend (distance behind the leading axle)")
        if not np.all(np.isfinite(load)) or np.any(load <= 0.0) or np.any(load > MAX_AXLE_LOAD_KN * 1e3):
            raise InputError(f"static axle loads must be > 0 and <= {MAX_AXLE_LOAD_KN:g} kN")
        pos.setflags(write=False)
        load.setflags(write=False)
        object.__setattr__(self, "time", self.time.astimezone(dt.timezone.utc))
        object.__setattr__(self, "train_type", str(self.train_type).strip())
        object.__setattr__(self, "speed_m_s", v)
        object.__setattr__(self, "axle_position_m", pos)
        object.__setattr__(self, "static_axle_load_n", load)

    @property
    def n_axles(self) -> int:
        """Axles of the train = the load cycles it applies."""
        return int(self.axle_position_m.size)

    @property
    def speed_kmh(self) -> float:
        return self.speed_m_s * 3.6


@dataclass(frozen=True, eq=False)
class TrainEvents:
    """The trains over the section in time order (non-decreasing).

    ``detector_chainage_m``: chainage of the detector that timed them, m (NaN: unknown).
    """

    events: tuple[TrainEvent, ...]
    detector_chainage_m: float = math.nan

    def __post_init__(self) -> None:
        ev = tuple(self.events)
        for i in range(1, len(ev)):
            if ev[i].time < ev[i - 1].time:
                raise InputError(f"train event {i} ({ev[i].time.isoformat()}) is before event {i - 1}: time runs backwards")
        object.__setattr__(self, "events", ev)
        object.__setattr__(self, "detector_chainage_m", float(self.detector_chainage_m))

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self):
        return iter(self.events)

    @property
    def times(self) -> list[dt.datetime]:
        return [e.time for e in self.events]

    @property
    def axles(self) -> np.ndarray:
        """Axles (load cycles) of each train."""
        return np.array([e.n_axles for e in self.events], dtype=np.int64)

    @property
    def total_cycles(self) -> int:
        return int(self.axles.sum())

    def cycles_between(self, start: dt.datetime, end: dt.datetime) -> int:
        """Load cycles (axles) of the trains with ``start <= time < end``."""
        if start.tzinfo is None or end.tzinfo is None:
            raise InputError("cycles_between needs aware date-times")
        if end < start:
            raise InputError(f"end {end.isoformat()} is before start {start.isoformat()}")
        return int(sum(e.n_axles for e in self.events if start <= e.time < end))

    def between(self, start: dt.datetime, end: dt.datetime) -> "TrainEvents":
        """The trains with ``start <= time < end``."""
        return TrainEvents(tuple(e for e in self.events if start <= e.time < end), self.detector_chainage_m)


def _floats(text: str, what: str) -> list[float]:
    parts = [p for p in text.replace(" ", "").split(";") if p]
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{what} {text!r} is not a ';'-separated list of numbers") from None


def read_train_events_csv(path: str | Path) -> TrainEvents:
    """Read a train-event CSV (module docstring).

    Raises
    ------
    InputError
        Not a train-event CSV, a bad header, a time that is not ISO 8601 or runs backwards, a
        non-positive or implausible speed or load, axle lists of different lengths or not
        starting at 0 — each naming the file and line.
    """
    name, text = read_data_text(path, "train-event CSV")
    meta_lines: dict[str, tuple[str, int]] = {}
    header: list[str] | None = None
    events: list[TrainEvent] = []
    last: dt.datetime | None = None
    for ln, line in data_lines(text, meta_lines):
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            if cells != HEADER:
                raise InputError(f"{name}:{ln}: train-event header must be {','.join(HEADER)}, got {line[:80]!r}")
            header = cells
            continue
        if len(cells) != len(HEADER):
            raise InputError(f"{name}:{ln}: expected {len(HEADER)} values, got {len(cells)}")
        try:
            t = parse_time(cells[0])
            try:
                speed = float(cells[2])
            except ValueError:
                raise InputError(f"speed {cells[2]!r} is not a number") from None
            pos = _floats(cells[3], "axle positions")
            loads = _floats(cells[4], "axle loads")
            if last is not None and t < last:
                raise InputError(f"time {cells[0]} is before the previous train's: time runs backwards")
            ev = TrainEvent(t, cells[1], speed / 3.6, pos, np.array(loads) * 1e3)
        except InputError as e:
            raise InputError(f"{name}:{ln}: {e}") from None
        events.append(ev)
        last = t
    meta = {k: v for k, (v, _) in meta_lines.items()}
    if meta.get("format") != FORMAT_TAG:
        raise InputError(f"{name}: not a train-event CSV (no '# format: {FORMAT_TAG}' line)")
    if header is None:
        raise InputError(f"{name}: no header line")
    det = math.nan
    if meta.get("detector_chainage_m"):
        try:
            det = float(meta["detector_chainage_m"])
        except ValueError:
            raise InputError(f"{name}: detector_chainage_m {meta['detector_chainage_m']!r} is not a number") from None
    return TrainEvents(tuple(events), det)


def write_train_events_csv(target: str | Path | IO[str], events: Iterable[TrainEvent]) -> None:
    """Write train events (a :class:`TrainEvents` keeps its detector chainage) as a train-event
    CSV to a path or text stream."""
    det = getattr(events, "detector_chainage_m", math.nan)
    own = isinstance(target, (str, Path))
    f = open(target, "w", encoding="utf-8", newline="") if own else target
    try:
        f.write(f"# format: {FORMAT_TAG}\n")
        if math.isfinite(det):
            f.write(f"# detector_chainage_m: {det!r}\n")
        f.write(",".join(HEADER) + "\n")
        for e in events:
            pos = ";".join(f"{x:.6g}" for x in e.axle_position_m)
            load = ";".join(f"{x / 1e3:.5g}" for x in e.static_axle_load_n)
            f.write(f"{e.time.isoformat(timespec='milliseconds')},{e.train_type},{e.speed_kmh:.2f},{pos},{load}\n")
    finally:
        if own:
            f.close()
