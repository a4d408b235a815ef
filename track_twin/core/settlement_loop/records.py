"""What a prediction returns: one record per iteration, the limit crossings and their dates,
the result."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..jsonable import jsonable

__all__ = [
    "IterationRecord", "LimitCrossing", "PredictionResult", "crossing_cycles", "crossing_date",
    "limit_crossing", "LIMIT_LEVELS",
]

#: The EN 13848-5 limit levels a limit crossing is given for.
LIMIT_LEVELS = ("alert", "intervention", "immediate_action")


@dataclass(frozen=True)
class IterationRecord:
    """The section at one iteration of the loop (the state *before* its block of cycles).

    Attributes
    ----------
    index
        Iteration number, 0 for the initial profile.
    load_cycles
        Cycles applied before this iteration, N.
    delta_cycles
        Cycles applied in this iteration's block (0 for the final record).
    tau_m
        Settlement per sleeper, m, positive down, ``(n_sleepers,)``.
    max_settlement_m, mean_settlement_m
        Largest and mean settlement over the sleepers, m.
    metrics
        Quality metrics of ``level_m`` from ``assess`` (m), empty without ``assess``.
    deflection_m
        Maximum downward sleeper deflection per traffic component, m,
        ``(n_components, n_sleepers)``; ``None`` when no passage ran on this profile.
    max_contact_force_n
        Largest contact force per traffic component, N (entries ``None`` when not given).
    level_m
        Rail level on the grid of the initial level, m, positive up (``None`` if not kept).
    """

    index: int
    load_cycles: float
    delta_cycles: float
    tau_m: np.ndarray = field(repr=False)
    max_settlement_m: float
    mean_settlement_m: float
    metrics: Mapping[str, float]
    deflection_m: np.ndarray | None = field(repr=False)
    max_contact_force_n: tuple[float | None, ...] | None
    level_m: np.ndarray | None = field(repr=False)

    def to_dict(self, levels: bool = True) -> dict[str, Any]:
        out = {
            "index": self.index,
            "load_cycles": self.load_cycles,
            "delta_cycles": self.delta_cycles,
            "max_settlement_m": self.max_settlement_m,
            "mean_settlement_m": self.mean_settlement_m,
            "metrics": dict(self.metrics),
            "max_contact_force_n": (
                None if self.max_contact_force_n is None else list(self.max_contact_force_n)
            ),
            "tau_m": self.tau_m,
            "deflection_m": self.deflection_m,
        }
        if levels:
            out["level_m"] = self.level_m
        return jsonable(out)


@dataclass(frozen=True)
class LimitCrossing:
    """When a quality metric is predicted to reach a limit.

    Attributes
    ----------
    metric
        Name of the ``assess`` metric.
    level
        ``"alert"``, ``"intervention"`` or ``"immediate_action"``.
    limit_m
        The limit, m.
    cycles
        Cycles at which the metric first reaches the limit (linear interpolation between
        iterations; 0 if already reached initially); ``None`` if not reached within the run.
    days
        ``cycles / traffic_rate`` (days), ``None`` without a traffic rate or crossing.
    date
        ``start_date + days`` (ISO date), ``None`` without a start date.
    """

    metric: str
    level: str
    limit_m: float
    cycles: float | None
    days: float | None
    date: str | None

    def to_dict(self) -> dict[str, Any]:
        return jsonable(dataclasses.asdict(self))


@dataclass(frozen=True)
class PredictionResult:
    """Outcome of :func:`run_prediction`.

    Attributes
    ----------
    load_cycles
        Final cycle count N (axle passages).
    iterations
        Number of blocks of cycles applied.
    passages
        Number of ``respond`` calls (passages simulated).
    max_settlement_m, mean_settlement_m
        Final largest / mean settlement over the sleepers, m.
    stop_reason
        ``"y_max reached"``, ``"N_max reached"`` or ``"max_iterations reached"``.
    records
        One :class:`IterationRecord` per iteration, the initial (index 0) and final included.
    limit_crossings
        One :class:`LimitCrossing` per (metric, level) passed in ``limits``.
    law
        ``law.to_dict()`` of the settlement law used.
    config
        ``config.to_dict()``.
    sleeper_x_m, grid_x_m
        Sleeper positions and level grid (m), when passed in (for outputs and figures).
    """

    load_cycles: float
    iterations: int
    passages: int
    max_settlement_m: float
    mean_settlement_m: float
    stop_reason: str
    records: tuple[IterationRecord, ...] = field(repr=False)
    limit_crossings: tuple[LimitCrossing, ...]
    law: Mapping[str, Any] = field(repr=False)
    config: Mapping[str, Any] = field(repr=False)
    sleeper_x_m: np.ndarray | None = field(default=None, repr=False)
    grid_x_m: np.ndarray | None = field(default=None, repr=False)

    def _first(self, level: str, what: str):
        hits = [c for c in self.limit_crossings if c.level == level and c.cycles is not None]
        if not hits:
            return None
        return getattr(min(hits, key=lambda c: c.cycles), what)

    @property
    def cycles_to_alert(self) -> float | None:
        """Earliest predicted cycle count at an alert limit (any metric), ``None`` if none."""
        return self._first("alert", "cycles")

    @property
    def cycles_to_intervention(self) -> float | None:
        """Earliest predicted cycle count at an intervention limit, ``None`` if none."""
        return self._first("intervention", "cycles")

    @property
    def tau_history_m(self) -> np.ndarray:
        """Settlement per sleeper per record, m, ``(n_records, n_sleepers)``."""
        return np.array([r.tau_m for r in self.records])

    @property
    def cycles_history(self) -> np.ndarray:
        """N per record, ``(n_records,)``."""
        return np.array([r.load_cycles for r in self.records])

    def to_dict(self, levels: bool = True) -> dict[str, Any]:
        """JSON-able mapping (numpy arrays as lists, non-finite floats as ``None``)."""
        summary = {}
        for level in ("alert", "intervention"):
            summary[f"cycles_to_{level}"] = self._first(level, "cycles")
            summary[f"days_to_{level}"] = self._first(level, "days")
            summary[f"date_{level}"] = self._first(level, "date")
        return jsonable({
            "load_cycles": self.load_cycles,
            "iterations": self.iterations,
            "passages": self.passages,
            "max_settlement_m": self.max_settlement_m,
            "mean_settlement_m": self.mean_settlement_m,
            "stop_reason": self.stop_reason,
            **summary,
            "limit_crossings": [c.to_dict() for c in self.limit_crossings],
            "cycle_convention": "one load cycle = one axle passage",
            "law": dict(self.law),
            "config": dict(self.config),
            "sleeper_x_m": self.sleeper_x_m,
            "grid_x_m": self.grid_x_m,
            "records": [r.to_dict(levels=levels) for r in self.records],
        })


def crossing_cycles(cycles: Sequence[float], values: Sequence[float], limit: float) -> float | None:
    r"""Cycle count at which a series first reaches ``limit``, by linear interpolation.

    With :math:`k` the first index where :math:`v_k \ge L`:

    .. math:: N^* = N_{k-1} + (L - v_{k-1})\,\frac{N_k - N_{k-1}}{v_k - v_{k-1}}

    and :math:`N^* = N_0` when :math:`v_0 \ge L`.  No extrapolation beyond the last point.

    Parameters
    ----------
    cycles
        Increasing cycle counts, ``(n,)``.
    values
        Metric at those counts (same unit as ``limit``), ``(n,)``; NaN entries are skipped.
    limit
        The limit.

    Returns
    -------
    float or None
        The crossing cycle count, ``None`` if the series never reaches the limit.
    """
    n = np.asarray(cycles, dtype=float)
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    n, v = n[ok], v[ok]
    hits = np.nonzero(v >= limit)[0]
    if hits.size == 0:
        return None
    k = int(hits[0])
    if k == 0:
        return float(n[0])
    return float(n[k - 1] + (limit - v[k - 1]) * (n[k] - n[k - 1]) / (v[k] - v[k - 1]))


def crossing_date(cycles: float | None, traffic_rate: float | None,
                  start_date: str | None) -> tuple[float | None, str | None]:
    """Days and date at which ``cycles`` load cycles are reached.

    Parameters
    ----------
    cycles
        Cycle count (axle passages); ``None`` or non-finite: not reached.
    traffic_rate
        Axle passages per day; ``None``: no dates.
    start_date
        ISO date YYYY-MM-DD of N = 0; ``None``: days only.

    Returns
    -------
    (days, date)
        ``cycles / traffic_rate`` (days) and ``start_date + days`` (ISO date), each ``None``
        when it cannot be given.
    """
    if cycles is None or not math.isfinite(cycles) or traffic_rate is None:
        return None, None
    days = cycles / traffic_rate
    if start_date is None:
        return days, None
    return days, (_dt.date.fromisoformat(start_date) + _dt.timedelta(days=days)).isoformat()


def limit_crossing(metric: str, level: str, limit_m: float, cycles: Sequence[float],
                   values: Sequence[float], traffic_rate: float | None,
                   start_date: str | None) -> LimitCrossing:
    """The :class:`LimitCrossing` of a metric's history (:func:`crossing_cycles`, then
    :func:`crossing_date`): the one rule of the offline prediction and of a recorded run."""
    n_star = crossing_cycles(cycles, values, limit_m)
    days, date = crossing_date(n_star, traffic_rate, start_date)
    return LimitCrossing(metric, level, limit_m, n_star, days, date)
