"""Wayside sensors: the sensor table and the sensor CSV of their samples during train passages.

A wayside installation puts sensors on chosen sleepers or rail seats of the section: sleeper or
rail displacement transducers, rail-seat load cells (strain gauges on the rail over a sleeper)
and accelerometers on the sleepers.  They record while a train passes, at 1–10 kHz.

Units and signs
---------------
Samples are converted to SI when read (m, N, m/s²) and follow the twin's signs: displacements
**positive down**, rail-seat load **positive in compression**, acceleration **positive down**.

Sensor table (CSV)
------------------
One row per sensor; the unit is that of the sensor's column in the sensor CSV::

    sensor_id,chainage_m,quantity,unit
    D01,98030.0,sleeper_displacement,mm
    Q01,98030.0,rail_seat_load,kN
    A01,98045.0,acceleration,m/s^2

``quantity`` is one of :data:`QUANTITIES`; ``unit`` one of that quantity's :data:`UNITS`.

Sensor CSV
----------
UTF-8; metadata lines ``# format: track_twin-sensors/1`` and ``# t0: <ISO 8601 date-time>``
(the time origin; without a UTC offset it is taken as UTC), a header ``time_s`` then one column
per sensor id of the table (any order, every sensor once), then one row per sample instant::

    # format: track_twin-sensors/1
    # t0: 2026-03-02T08:00:00+00:00
    time_s,D01,Q01,A01
    12.000000,0.000012,0.41,0.03
    12.000500,0.000013,0.43,-0.12

``time_s`` is seconds after ``t0``, strictly increasing.  Samples of one passage are evenly
spaced; a step longer than 1.5 sample periods starts the next passage (the acquisition
triggers on each train), so one file holds every recorded passage.  Each passage's rate must
be within :data:`RATE_HZ`.  A missing sample (``nan`` or empty) is refused unless asked for.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterable, Sequence

import numpy as np

from ..core.errors import InputError
from .text_csv import data_lines, read_data_text

__all__ = [
    "FORMAT_TAG",
    "QUANTITIES",
    "RATE_HZ",
    "UNITS",
    "Sensor",
    "SensorPassage",
    "SensorRecord",
    "SensorTable",
    "parse_time",
    "read_sensor_csv",
    "read_sensor_table",
    "write_sensor_csv",
    "write_sensor_table",
]

#: The value of the ``format`` metadata line of a sensor CSV.
FORMAT_TAG = "track_twin-sensors/1"
#: Measured quantities and the SI unit their samples are held in.
QUANTITIES = {
    "sleeper_displacement": "m",
    "rail_displacement": "m",
    "rail_seat_load": "N",
    "acceleration": "m/s^2",
}
#: Accepted units per SI unit, with the factor to SI.
UNITS = {
    "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "N": {"N": 1.0, "kN": 1e3},
    "m/s^2": {"m/s^2": 1.0, "g": 9.80665},
}
#: Accepted sample rates of a passage [Hz] (the issue's 1–10 kHz band of wayside systems).
RATE_HZ = (1000.0, 10000.0)
#: Relative spread of the sample steps tolerated inside one passage (clock jitter, rounding of
#: the written times): 1 %.
STEP_TOLERANCE = 0.01
#: A step longer than this many sample periods ends a passage.
PASSAGE_GAP_PERIODS = 1.5


def parse_time(text: str, what: str = "time") -> dt.datetime:
    """An ISO 8601 date-time as an aware UTC ``datetime`` (no offset given: UTC)."""
    s = text.strip()
    if s.endswith("Z"):
        s = s[:-1] + "+00:00"
    try:
        t = dt.datetime.fromisoformat(s)
    except ValueError:
        raise InputError(f"{what} {text!r} is not an ISO 8601 date-time") from None
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.timezone.utc)
    return t.astimezone(dt.timezone.utc)


@dataclass(frozen=True)
class Sensor:
    """One wayside sensor.

    Parameters
    ----------
    sensor_id : str
        Its id (a column name of the sensor CSV): letters, digits, ``_``, ``-`` or ``.``.
    chainage_m : float
        Chainage of the sleeper or rail seat it sits on, m.
    quantity : str
        One of :data:`QUANTITIES`.
    unit : str
        Unit of its samples in the sensor CSV, one of the quantity's :data:`UNITS`.
    """

    sensor_id: str
    chainage_m: float
    quantity: str
    unit: str

    def __post_init__(self) -> None:
        sid = str(self.sensor_id).strip()
        if not sid or not all(c.isalnum() or c in "_-." for c in sid):
            raise InputError(f"sensor id {self.sensor_id!r} must be letters, digits, '_', '-' or '.'")
        if self.quantity not in QUANTITIES:
            raise InputError(
                f"sensor {sid}: quantity {self.quantity!r} is not one of {', '.join(QUANTITIES)}"
            )
        units = UNITS[QUANTITIES[self.quantity]]
        if self.unit not in units:
            raise InputError(
                f"sensor {sid}: unit {self.unit!r} is not one of {', '.join(units)} for {self.quantity}"
            )
        c = float(self.chainage_m)
        if not math.isfinite(c):
            raise InputError(f"sensor {sid}: chainage must be finite, got {self.chainage_m!r}")
        object.__setattr__(self, "sensor_id", sid)
        object.__setattr__(self, "chainage_m", c)

    @property
    def si_unit(self) -> str:
        """Unit of the samples once read (``m``, ``N`` or ``m/s^2``)."""
        return QUANTITIES[self.quantity]

    @property
    def to_si(self) -> float:
        """Factor from the table's unit to :attr:`si_unit`."""
        return UNITS[self.si_unit][self.unit]


@dataclass(frozen=True)
class SensorTable:
    """The sensors of an installation, in table order; ids unique."""

    sensors: tuple[Sensor, ...]

    def __post_init__(self) -> None:
        s = tuple(self.sensors)
        if not s:
            raise InputError("a sensor table needs at least one sensor")
        seen: set[str] = set()
        for x in s:
            if x.sensor_id in seen:
                raise InputError(f"sensor id {x.sensor_id} appears twice in the sensor table")
            seen.add(x.sensor_id)
        object.__setattr__(self, "sensors", s)

    @property
    def ids(self) -> list[str]:
        return [s.sensor_id for s in self.sensors]

    @property
    def chainage_m(self) -> np.ndarray:
        return np.array([s.chainage_m for s in self.sensors])

    def __len__(self) -> int:
        return len(self.sensors)

    def __getitem__(self, sensor_id: str) -> Sensor:
        for s in self.sensors:
            if s.sensor_id == sensor_id:
                return s
        raise KeyError(sensor_id)

    def check_on_track(self, start_m: float, end_m: float, what: str = "the section") -> None:
        """Refuse sensors whose chainage is outside ``[start_m, end_m]`` (m); ``what`` names
        that stretch in the message."""
        for s in self.sensors:
            if not (start_m - 1e-6 <= s.chainage_m <= end_m + 1e-6):
                raise InputError(
                    f"sensor {s.sensor_id} at chainage {s.chainage_m:.3f} m is off the track "
                    f"({what} runs from {start_m:.3f} to {end_m:.3f} m)"
                )


def read_sensor_table(path: str | Path) -> SensorTable:
    """Read a sensor table CSV (``sensor_id,chainage_m,quantity,unit``; ``#`` lines are comments).

    Raises :class:`InputError` naming the file and line of a bad row.
    """
    name, text = read_data_text(path, "sensor table")
    header: list[str] | None = None
    sensors: list[Sensor] = []
    want = ["sensor_id", "chainage_m", "quantity", "unit"]
    for ln, line in data_lines(text):
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            if cells != want:
                raise InputError(f"{name}:{ln}: sensor table header must be {','.join(want)}, got {line[:80]!r}")
            header = cells
            continue
        if len(cells) != 4:
            raise InputError(f"{name}:{ln}: expected 4 values, got {len(cells)}")
        try:
            chainage = float(cells[1])
        except ValueError:
            raise InputError(f"{name}:{ln}: chainage {cells[1]!r} is not a number") from None
        try:
            sensors.append(Sensor(cells[0], chainage, cells[2], cells[3]))
        except InputError as e:
            raise InputError(f"{name}:{ln}: {e}") from None
    if not sensors:
        raise InputError(f"{name}: the sensor table lists no sensor")
    try:
        return SensorTable(tuple(sensors))
    except InputError as e:
        raise InputError(f"{name}: {e}") from None


def write_sensor_table(target: str | Path | IO[str], table: SensorTable) -> None:
    """Write ``table`` as a sensor table CSV to a path or text stream."""
    own = isinstance(target, (str, Path))
    f = open(target, "w", encoding="utf-8", newline="") if own else target
    try:
        f.write("sensor_id,chainage_m,quantity,unit\n")
        for s in table.sensors:
            f.write(f"{s.sensor_id},{s.chainage_m:.4f},{s.quantity},{s.unit}\n")
    finally:
        if own:
            f.close()


@dataclass(frozen=True, eq=False)
class SensorPassage:
    """The samples of every sensor during one recorded passage.

    Attributes
    ----------
    index : int
        Index of the passage in its record (0, 1, ...).
    start : datetime
        Time of the first sample (aware, UTC).
    sample_rate_hz : float
        Sampling rate, within :data:`RATE_HZ`.
    samples : ndarray, shape (n_sensors, n_samples)
        SI samples in the table's sensor order (displacement m down, load N compression,
        acceleration m/s² down); NaN = missing.
    """

    index: int
    start: dt.datetime
    sample_rate_hz: float
    samples: np.ndarray

    def __post_init__(self) -> None:
        a = np.array(self.samples, dtype=float)
        if a.ndim != 2 or a.shape[1] < 2:
            raise InputError(f"passage {self.index}: samples must be (sensors, >= 2 samples), got {a.shape}")
        lo, hi = RATE_HZ
        if not (lo * (1 - STEP_TOLERANCE) <= self.sample_rate_hz <= hi * (1 + STEP_TOLERANCE)):
            raise InputError(
                f"passage {self.index}: sample rate {self.sample_rate_hz:.1f} Hz is outside "
                f"{lo:g}-{hi:g} Hz"
            )
        if self.start.tzinfo is None:
            raise InputError(f"passage {self.index}: start time must carry a UTC offset")
        a.setflags(write=False)
        object.__setattr__(self, "samples", a)

    @property
    def n_samples(self) -> int:
        return int(self.samples.shape[1])

    @property
    def time_s(self) -> np.ndarray:
        """Sample times after :attr:`start`, s."""
        return np.arange(self.n_samples) / self.sample_rate_hz

    @property
    def duration_s(self) -> float:
        return (self.n_samples - 1) / self.sample_rate_hz


@dataclass(frozen=True, eq=False)
class SensorRecord:
    """A sensor table and the passages recorded with it."""

    table: SensorTable
    passages: tuple[SensorPassage, ...]

    def __post_init__(self) -> None:
        p = tuple(self.passages)
        for x in p:
            if x.samples.shape[0] != len(self.table):
                raise InputError(
                    f"passage {x.index} holds {x.samples.shape[0]} sensors, the table {len(self.table)}"
                )
        for a, b in zip(p, p[1:]):
            end = a.start + dt.timedelta(seconds=a.duration_s)
            if b.start <= end:
                raise InputError(f"passage {b.index} starts before passage {a.index} ends: time runs backwards")
        object.__setattr__(self, "passages", p)


def _split_passages(t: np.ndarray, lines: np.ndarray, name: str) -> list[tuple[int, int, float]]:
    """Index ranges ``[i, j)`` of the passages in the times ``t`` and their rates (Hz)."""
    steps = np.diff(t)
    out: list[tuple[int, int, float]] = []
    i = 0
    n = t.size
    while i < n:
        if i == n - 1:
            raise InputError(f"{name}:{lines[i]}: a passage of one sample (a passage needs at least 2)")
        period = steps[i]
        j = i + 1
        # extend while the step is one period (within tolerance); a long step ends the passage
        while j < n - 1 and steps[j] <= PASSAGE_GAP_PERIODS * period:
            if abs(steps[j] - period) > STEP_TOLERANCE * period:
                raise InputError(
                    f"{name}:{lines[j + 1]}: irregular sampling (step {steps[j] * 1e3:.4f} ms after "
                    f"{period * 1e3:.4f} ms)"
                )
            j += 1
        j += 1  # j is now one past the last sample of the passage
        seg = t[i:j]
        rate = (seg.size - 1) / (seg[-1] - seg[0])
        lo, hi = RATE_HZ
        if not (lo * (1 - STEP_TOLERANCE) <= rate <= hi * (1 + STEP_TOLERANCE)):
            raise InputError(
                f"{name}:{lines[i]}: sample rate {rate:.1f} Hz of the passage starting here is outside "
                f"{lo:g}-{hi:g} Hz"
            )
        out.append((i, j, float(rate)))
        i = j
    return out


def read_sensor_csv(path: str | Path, table: SensorTable, *, allow_missing: bool = False) -> SensorRecord:
    """Read a sensor CSV (module docstring) with the sensors of ``table``.

    Parameters
    ----------
    path : path of the CSV
    table : the sensor table; every sensor must have its column
    allow_missing : keep missing samples as NaN instead of refusing the file

    Raises
    ------
    InputError
        Not a sensor CSV, a column not in the table or a sensor without column, a value that
        is not a number, a missing sample (unless allowed), time not strictly increasing
        ("time runs backwards" at its line), irregular sampling inside a passage or a rate
        outside 1–10 kHz — each naming the file and line.
    """
    name, text = read_data_text(path, "sensor CSV")
    meta_lines: dict[str, tuple[str, int]] = {}
    header: list[str] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    for ln, line in data_lines(text, meta_lines):
        cells = line.split(",")
        if header is None:
            header = [c.strip() for c in cells]
            if header[:1] != ["time_s"] or len(header) < 2:
                raise InputError(f"{name}:{ln}: sensor CSV header must be time_s then sensor ids, got {line[:80]!r}")
            unknown = [c for c in header[1:] if c not in table.ids]
            if unknown:
                raise InputError(f"{name}:{ln}: column {unknown[0]!r} is not a sensor of the sensor table")
            if len(set(header)) != len(header):
                raise InputError(f"{name}:{ln}: a sensor column appears twice")
            absent = [s for s in table.ids if s not in header]
            if absent:
                raise InputError(f"{name}:{ln}: no column for sensor {absent[0]}")
            continue
        if len(cells) != len(header):
            raise InputError(f"{name}:{ln}: expected {len(header)} values, got {len(cells)}")
        try:
            row = [float(c) if c.strip() else math.nan for c in cells]
        except ValueError:
            raise InputError(f"{name}:{ln}: not a number in {line[:80]!r}") from None
        if not math.isfinite(row[0]):
            raise InputError(f"{name}:{ln}: time_s is missing or not finite")
        rows.append(row)
        lines.append(ln)
    meta = {k: v for k, (v, _) in meta_lines.items()}
    if meta.get("format") != FORMAT_TAG:
        raise InputError(f"{name}: not a sensor CSV (no '# format: {FORMAT_TAG}' line)")
    if "t0" not in meta:
        raise InputError(f"{name}: no '# t0: <ISO 8601 date-time>' line (the time origin)")
    try:
        t0 = parse_time(meta["t0"], "t0")
    except InputError as e:
        raise InputError(f"{name}: {e}") from None
    if header is None or len(rows) < 2:
        raise InputError(f"{name}: a sensor CSV needs a header and at least 2 rows")
    data = np.array(rows)
    ln_arr = np.array(lines)
    t = data[:, 0]
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        k = bad[0] + 1
        what = "repeats" if steps[bad[0]] == 0 else "runs backwards"
        raise InputError(f"{name}:{ln_arr[k]}: time {what} ({t[k]:.6f} s after {t[k - 1]:.6f} s)")
    vals = data[:, 1:]
    inf = np.argwhere(np.isinf(vals))
    if inf.size:
        r, c = inf[0]
        raise InputError(f"{name}:{ln_arr[r]}: sensor {header[c + 1]} sample is infinite")
    if not allow_missing:
        nan = np.argwhere(np.isnan(vals))
        if nan.size:
            r, c = nan[0]
            raise InputError(f"{name}:{ln_arr[r]}: sensor {header[c + 1]} sample is missing (nan)")
    order = [header.index(s) - 1 for s in table.ids]
    scale = np.array([s.to_si for s in table.sensors])[:, None]
    si = vals[:, order].T * scale
    passages = []
    for k, (i, j, rate) in enumerate(_split_passages(t, ln_arr, name)):
        start = t0 + dt.timedelta(seconds=float(t[i]))
        passages.append(SensorPassage(k, start, rate, si[:, i:j]))
    return SensorRecord(table, tuple(passages))


def write_sensor_csv(target: str | Path | IO[str], record: SensorRecord, t0: dt.datetime | None = None) -> None:
    """Write ``record`` as a sensor CSV in the table's units; ``t0`` defaults to the first
    passage's start truncated to the second."""
    if not record.passages:
        raise InputError("a sensor CSV needs at least one passage")
    if t0 is None:
        t0 = record.passages[0].start.replace(microsecond=0)
    own = isinstance(target, (str, Path))
    f = open(target, "w", encoding="utf-8", newline="") if own else target
    scale = np.array([s.to_si for s in record.table.sensors])[:, None]
    try:
        f.write(f"# format: {FORMAT_TAG}\n# t0: {t0.isoformat()}\n")
        f.write("time_s," + ",".join(record.table.ids) + "\n")
        for p in record.passages:
            off = (p.start - t0).total_seconds()
            vals = p.samples / scale
            for k in range(p.n_samples):
                f.write(f"{off + k / p.sample_rate_hz:.6f},"
                        + ",".join("nan" if math.isnan(v) else f"{v:.7g}" for v in vals[:, k]) + "\n")
    finally:
        if own:
            f.close()
