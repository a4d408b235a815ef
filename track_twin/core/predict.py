r"""The long-term prediction loop (the seed paper's Fig. 19) as an engine over callables.

One iteration::

    level_k ──respond(i, level_k)──▶ d_i per sleeper (every traffic component i)
            ──law, share_i·ΔN cycles each──▶ Δτ per sleeper ──▶ τ_{k+1} = τ_k + Δτ
            ──level_{k+1} = level_0 + settlement_to_level(τ_{k+1})──▶ next iteration

until :math:`\max\tau \ge y_\mathrm{max}` or :math:`N \ge N_\mathrm{max}`.  The physics lives in
the callables: ``respond`` runs a passage (any vehicle model, any speed) on a rail-level profile
and returns the per-sleeper maximum downward deflection; ``settlement_to_level`` carries the
per-sleeper settlement to the rail line; ``assess`` evaluates the track quality of a level.
The engine only integrates the settlement law in cycles, which makes it testable with synthetic
responders and lets the ROS ``settlement_accumulator`` reuse :class:`SettlementAccumulator`.

Conventions
-----------
* One **load cycle is one axle passage** (as the seed paper's N).  A ``respond`` that simulates a
  whole multi-axle train returns the envelope of its deflections; ΔN still counts axles.
* Levels are positive **up** (m); deflections and settlements positive **down** (m).
* ``scheme="explicit"`` (the paper's loop): every block of ΔN cycles uses the
  deflection of the passage on the profile at the start of the block — forward Euler in N,
  error first order in ΔN.  ``scheme="extrapolated"`` (the default) uses the deflection linearly
  extrapolated from the last two passages to the middle of the block (an Adams–Bashforth-like
  midpoint rule): second order, no extra passages.
* ``adaptive`` chooses ΔN per block so that the largest settlement increment stays below
  ``max_increment`` (ΔN growing by at most ``max_growth`` per block, the first at most
  ``delta_cycles``, never below ``min_delta_cycles``).  Bounding the increment alone does not
  raise the order of the scheme; combined with ``scheme="extrapolated"`` it gives the paper's
  accuracy with fewer passages (docs/settlement.md gives measured numbers).
* The last block is clipped (``clip_last``) so that the stop is met exactly: N = N_max, or the
  largest settlement equals y_max (to a relative 1e-12 in ΔN, never below y_max).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import ConfigError, InputError
from .jsonable import jsonable
from .limits import MAX_PREDICTION_INCREMENTS, check_count as _check_count, short_repr as _short
from .params import Config, ParamSpec, _kind, param
from .settlement import SettlementConfig, SettlementLaw, SettlementState

__all__ = [
    "IterationRecord",
    "LimitCrossing",
    "PredictionConfig",
    "PredictionResult",
    "SettlementAccumulator",
    "StepResult",
    "TrafficComponent",
    "crossing_cycles",
    "run_prediction",
]

STOP_Y_MAX = "y_max reached"
STOP_N_MAX = "N_max reached"
STOP_ITERATIONS = "max_iterations reached"

#: Relative tolerance of the shares' sum.
SHARE_TOLERANCE = 1e-9
_LEVELS = ("alert", "intervention", "immediate_action")
#: Integration schemes in cycles (see :class:`SettlementAccumulator`).
SCHEMES = ("explicit", "extrapolated")


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrafficComponent(Config):
    """One component of the traffic mix: a vehicle at a speed with its share of the cycles.

    In YAML, an item of the ``prediction.traffic`` list.
    """

    SECTION = "prediction.traffic"

    vehicle: str = param(
        "paper-quarter-bogie", unit="-",
        doc="vehicle model or preset name (interpreted by respond, not by the engine)",
    )
    speed_kmh: float = param(360.0, unit="km/h", doc="running speed", gt=0.0)
    share: float = param(1.0, unit="-", doc="share of the load cycles", gt=0.0, le=1.0)

    @property
    def speed_mps(self) -> float:
        """Running speed in m/s."""
        return self.speed_kmh / 3.6


def _parse_traffic(value: Any) -> tuple[TrafficComponent, ...]:
    if isinstance(value, (Mapping, TrafficComponent)):
        value = [value]
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ConfigError(f"`prediction.traffic` must be a list of mappings, got {_short(value)}")
    out = []
    for i, item in enumerate(value):
        if isinstance(item, TrafficComponent):
            out.append(item)
            continue
        if not isinstance(item, Mapping):
            raise ConfigError(f"`prediction.traffic[{i}]` must be a mapping, got {_short(item)}")
        try:
            out.append(TrafficComponent.from_mapping(dict(item)))
        except ConfigError as exc:
            raise ConfigError(
                str(exc).replace("`prediction.traffic.", f"`prediction.traffic[{i}].", 1)
            ) from None
    if not out:
        raise ConfigError("`prediction.traffic` must have at least one component")
    total = math.fsum(c.share for c in out)
    if abs(total - 1.0) > SHARE_TOLERANCE:
        raise ConfigError(
            f"`prediction.traffic` shares must sum to 1 (within {SHARE_TOLERANCE:g}), "
            f"got {total!r}"
        )
    return tuple(out)


@dataclass(frozen=True)
class PredictionConfig(Config):
    """Settings of the prediction loop (YAML section ``prediction``).

    ``traffic`` is a list of :class:`TrafficComponent` mappings
    (``{vehicle, speed_kmh, share}``), shares summing to 1; it is not a ROS parameter (it is
    left out of :meth:`param_table`).  Load cycles are axle passages.
    """

    SECTION = "prediction"

    delta_cycles: float = param(50_000.0, unit="cycles", doc="load cycles per iteration ΔN", gt=0.0)
    y_max: float = param(0.005, unit="m", doc="stop at this largest settlement", gt=0.0, le=1.0, warn_above=0.1)
    n_max: float = param(1.0e6, unit="cycles", doc="stop at this number of cycles", gt=0.0)
    adaptive: bool = param(False, unit="-", doc="choose ΔN per iteration from max_increment")
    max_increment: float = param(
        2.5e-4, unit="m", doc="adaptive: bound on the largest settlement increment per step",
        gt=0.0,
    )
    min_delta_cycles: float = param(
        1000.0, unit="cycles", doc="adaptive: smallest ΔN", gt=0.0
    )
    max_delta_cycles: float | None = param(
        None, unit="cycles", doc="adaptive: largest ΔN (none: up to n_max)", gt=0.0
    )
    max_growth: float = param(
        2.0, unit="-", doc="adaptive: largest ratio of ΔN to the previous (first: delta_cycles)",
        ge=1.0,
    )
    scheme: str = param(
        "extrapolated", unit="-", choices=SCHEMES,
        doc="extrapolated (default): d extrapolated to mid-block, second order in ΔN; "
        "explicit: d of the block's first passage (the paper's loop, first order)",
    )
    clip_last: bool = param(True, unit="-", doc="clip the last ΔN so the stop is met exactly")
    final_passage: bool = param(
        True, unit="-", doc="run the traffic once more on the final profile (recorded)"
    )
    max_iterations: int = param(10_000, unit="-", doc="safety bound on iterations", gt=0)
    traffic_rate: float | None = param(
        None, unit="axles/day", doc="axle passages per day (dates on cycle counts)", gt=0.0
    )
    start_date: str | None = param(None, unit="-", doc="date of N = 0, ISO YYYY-MM-DD")
    traffic: tuple = field(
        default=(TrafficComponent(),),
        metadata={"unit": "-", "doc": "traffic mix: list of {vehicle, speed_kmh, share}",
                  "composite": True},
    )

    def validate(self) -> None:
        object.__setattr__(self, "traffic", _parse_traffic(self.traffic))
        if self.start_date is not None:
            try:
                _dt.date.fromisoformat(self.start_date)
            except ValueError:
                raise ConfigError(
                    f"`prediction.start_date` must be an ISO date YYYY-MM-DD, got "
                    f"{self.start_date!r}"
                ) from None
        if self.min_delta_cycles > self.n_max:
            raise ConfigError(
                f"`prediction.min_delta_cycles` must be <= n_max ({self.n_max:g}), got "
                f"{self.min_delta_cycles:g}"
            )
        # one passage per increment: bound their number before the loop starts
        step, name = (self.min_delta_cycles, "min_delta_cycles") if self.adaptive else (self.delta_cycles, "delta_cycles")
        _check_count(self.n_max / step, what="increments", limit=MAX_PREDICTION_INCREMENTS,
                     product=f"`prediction.n_max` {self.n_max:g} / `{name}` {step:g}", error=ConfigError)
        if self.max_delta_cycles is not None and self.max_delta_cycles < self.min_delta_cycles:
            raise ConfigError(
                f"`prediction.max_delta_cycles` must be >= min_delta_cycles "
                f"({self.min_delta_cycles:g}), got {self.max_delta_cycles:g}"
            )

    @classmethod
    def param_table(cls) -> list[ParamSpec]:
        """The scalar parameters (``traffic`` is a list of records and is left out)."""
        import typing

        hints = typing.get_type_hints(cls)
        rows = []
        for f in dataclasses.fields(cls):
            md = f.metadata
            if md.get("composite"):
                continue
            rows.append(
                ParamSpec(f.name, _kind(hints[f.name]), f.default, md["unit"], md["doc"],
                          md["gt"], md["ge"], md["lt"], md["le"], md["choices"])
            )
        return rows

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["traffic"] = [c.to_dict() for c in self.traffic]
        return out

    @property
    def shares(self) -> np.ndarray:
        """Shares of the cycles per traffic component, shape ``(n_components,)``."""
        return np.array([c.share for c in self.traffic])


# --------------------------------------------------------------------------------------------
# the accumulator: one block of cycles at a time
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StepResult:
    """One block of cycles applied by :meth:`SettlementAccumulator.advance`.

    Attributes
    ----------
    delta_cycles
        Cycles applied, ΔN.
    increment_m
        Settlement increment per sleeper, m, shape ``(n_sleepers,)``.
    stop_reason
        ``"y_max reached"``, ``"N_max reached"`` or ``None`` (go on).
    """

    delta_cycles: float
    increment_m: np.ndarray = field(repr=False)
    stop_reason: str | None


def _bisect(f: Callable[[float], float], lo: float, hi: float, target: float,
            keep: str) -> float:
    """ΔN in [lo, hi] where the increasing ``f`` meets ``target``: the bracket end ``keep``.

    ``keep="lower"`` returns a ΔN with f ≤ target, ``"upper"`` one with f ≥ target; the
    bracket is shrunk to a relative width of 1e-12 of ``hi``.
    """
    tol = 1e-12 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if f(mid) >= target:
            hi = mid
        else:
            lo = mid
    return lo if keep == "lower" else hi


class SettlementAccumulator:
    r"""The section's settlement state and the law applied one block of cycles at a time.

    Parameters
    ----------
    config
        Loop settings (ΔN, stops, adaptive bound, traffic shares).
    law
        The settlement law.
    n_sleepers
        Number of sleepers.

    Notes
    -----
    For a block of ΔN cycles with deflections :math:`d_i` (component i, share :math:`s_i`),
    the components are applied in order, each for :math:`s_i\Delta N` cycles from the state the
    previous one left (this matters only for the N-laws).  The block's ΔN is the configured one,
    or — adaptive — the largest ΔN with :math:`\max_j \Delta\tau_j(\Delta N) \le` ``max_increment``
    (found on the law's own increment, so exact for non-linear laws as well), at most
    ``max_growth`` times the previous block's ΔN (the first: ``delta_cycles``) and not below
    ``min_delta_cycles``; then clipped to N_max and, with ``clip_last``, to the ΔN where
    :math:`\max_j \tau_j` reaches y_max.

    With ``scheme="extrapolated"`` the block is integrated with

    .. math:: d_\mathrm{eff} = \max\!\left(0,\; d_k + \min\!\left(\tfrac{\Delta N_k}
              {2\Delta N_{k-1}}, 1\right)(d_k - d_{k-1})\right)

    (the first block uses :math:`d_0`); the adaptive bound is evaluated with :math:`d_k`
    ("the current rates"), the y_max clip with :math:`d_\mathrm{eff}`.
    """

    def __init__(self, config: PredictionConfig, law: SettlementLaw, n_sleepers: int):
        self.config = config
        self.law = law
        self.state = SettlementState.initial(n_sleepers)
        self.stop_reason: str | None = None
        self._previous: tuple[np.ndarray, float] | None = None  # (d, ΔN) of the last block

    @property
    def cycles(self) -> float:
        """Cycles applied so far, N."""
        return self.state.cycles

    @property
    def tau_m(self) -> np.ndarray:
        """Settlement per sleeper, m (a copy)."""
        return self.state.tau_m.copy()

    def _check(self, deflections_m) -> np.ndarray:
        d = np.asarray(deflections_m, dtype=float)
        n_comp = len(self.config.traffic)
        n = self.state.tau_m.shape[0]
        if d.ndim == 1 and n_comp == 1:
            d = d[None, :]
        if d.shape != (n_comp, n):
            raise InputError(
                f"deflections must have shape (n_components, n_sleepers) = ({n_comp}, {n}), "
                f"got {d.shape}"
            )
        if not np.all(np.isfinite(d)):
            raise InputError("deflections contain non-finite values")
        return d

    def increment(self, deflections_m, delta_cycles: float) -> np.ndarray:
        """Settlement increment per sleeper over ``delta_cycles`` from the current state, m."""
        d = self._check(deflections_m)
        return self._increment(d, float(delta_cycles))

    def _increment(self, d: np.ndarray, dn: float) -> np.ndarray:
        state = self.state
        total = np.zeros_like(state.tau_m)
        for share, d_i in zip(self.config.shares, d):
            inc = self.law.settle(d_i, share * dn, state)
            state = state.advanced(share * dn, inc)
            total += inc
        return total

    def choose_delta(self, deflections_m) -> float:
        """The next block's ΔN (adaptive or fixed, clipped to the stops), cycles."""
        d = self._check(deflections_m)
        return self._choose(d)[0]

    def _extrapolated(self, d: np.ndarray, dn: float) -> np.ndarray:
        """Deflection linearly extrapolated to the middle of a block of ``dn`` cycles."""
        if self.config.scheme != "extrapolated" or self._previous is None:
            return d
        d_prev, dn_prev = self._previous
        # Extrapolate at most one previous block's change: beyond that the line is a guess.
        ratio = min(0.5 * dn / dn_prev, 1.0)
        return np.maximum(d + ratio * (d - d_prev), 0.0)

    def _choose(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        cfg = self.config
        remaining = cfg.n_max - self.cycles
        if cfg.adaptive:
            previous = cfg.delta_cycles if self._previous is None else self._previous[1]
            hi = min(cfg.max_delta_cycles or cfg.n_max, remaining, cfg.max_growth * previous)
            def peak(dn: float) -> float:
                return float(np.max(self._increment(d, dn)))
            if peak(hi) <= cfg.max_increment:
                dn = hi
            else:
                dn = _bisect(peak, 0.0, hi, cfg.max_increment, keep="lower")
            dn = max(dn, cfg.min_delta_cycles)
        else:
            dn = cfg.delta_cycles
        dn = min(dn, remaining)
        d_eff = self._extrapolated(d, dn)
        if cfg.clip_last:
            tau = self.state.tau_m
            def top(x: float) -> float:
                return float(np.max(tau + self._increment(d_eff, x)))
            if top(dn) > cfg.y_max:
                dn = _bisect(top, 0.0, dn, cfg.y_max, keep="upper")
        return dn, d_eff

    def advance(self, deflections_m) -> StepResult:
        """Apply one block of cycles with per-component deflections ``(n_components, n_sleepers)``.

        Parameters
        ----------
        deflections_m
            Maximum downward deflection of every sleeper in the passage of each traffic
            component, m (positive down).  A 1-D array is accepted for a single component.

        Returns
        -------
        StepResult
            ΔN, the increment and the stop reason (``None`` to go on).
        """
        if self.stop_reason is not None:
            raise InputError(f"the prediction has stopped ({self.stop_reason})")
        d = self._check(deflections_m)
        dn, d_eff = self._choose(d)
        inc = self._increment(d_eff, dn)
        self._previous = (d, dn)
        n_new = self.cycles + dn
        if dn == self.config.n_max - self.cycles:
            n_new = self.config.n_max  # exact, free of round-off
        self.state = SettlementState(n_new, self.state.tau_m + inc)
        if float(np.max(self.state.tau_m)) >= self.config.y_max:
            self.stop_reason = STOP_Y_MAX
        elif self.cycles >= self.config.n_max:
            self.stop_reason = STOP_N_MAX
        return StepResult(dn, inc, self.stop_reason)


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------
# the engine
# --------------------------------------------------------------------------------------------
def _get(resp: Any, key: str, required: bool) -> Any:
    if isinstance(resp, Mapping):
        if key in resp:
            return resp[key]
    elif hasattr(resp, key):
        return getattr(resp, key)
    if required:
        raise InputError(f"the passage response has no `{key}`")
    return None


def _check_limits(limits: Mapping[str, Mapping[str, float]] | None) -> list[tuple[str, str, float]]:
    out = []
    for metric, by_level in (limits or {}).items():
        if not isinstance(by_level, Mapping):
            raise ConfigError(f"limits for `{metric}` must be a mapping of level -> limit in m")
        for level, value in by_level.items():
            if level not in _LEVELS:
                raise ConfigError(
                    f"unknown limit level `{metric}.{level}` (known: {', '.join(_LEVELS)})"
                )
            if value is None:
                continue
            x = float(value)
            if not (math.isfinite(x) and x > 0):
                raise ConfigError(f"limit `{metric}.{level}` must be > 0 m, got {value!r}")
            out.append((str(metric), str(level), x))
    return out


def run_prediction(
    config: PredictionConfig,
    respond: Callable[[int, np.ndarray], Any],
    settlement_to_level: Callable[[np.ndarray], np.ndarray],
    initial_level_m,
    assess: Callable[[np.ndarray], Mapping[str, float]] | None = None,
    law: SettlementLaw | SettlementConfig | None = None,
    limits: Mapping[str, Mapping[str, float]] | None = None,
    progress: Callable[[int, float, float], None] | None = None,
    *,
    sleeper_x_m=None,
    grid_x_m=None,
    keep_levels: bool = True,
) -> PredictionResult:
    r"""Run the settlement prediction loop (seed paper Fig. 19).

    Parameters
    ----------
    config
        Loop settings (:class:`PredictionConfig`).
    respond
        ``respond(i, level_m)`` runs one passage of traffic component ``i`` (index into
        ``config.traffic``) over the rail level ``level_m`` (m, positive up, on the grid of
        ``initial_level_m``) and returns a mapping or object with
        ``sleeper_deflection_max_m`` — the maximum downward deflection of every sleeper in the
        passage, m, positive down, ``(n_sleepers,)`` — and optionally ``max_contact_force_n``
        (N; else the maximum of a ``contact_force_n`` history is recorded, if present).
    settlement_to_level
        ``settlement_to_level(tau_m)`` maps settlement per sleeper (m, positive down,
        ``(n_sleepers,)``) to the change of rail level on the grid of ``initial_level_m`` (m,
        positive up, so ≤ 0 for settlement).
    initial_level_m
        Initial rail level (irregularity), m, positive up, any 1-D grid.
    assess
        ``assess(level_m) -> {name: value}`` scalar quality metrics (m) recorded per iteration.
    law
        Settlement law, or its config; default ``SettlementConfig()`` (Guérin, Table 1 set).
    limits
        ``{metric: {"alert": L_a, "intervention": L_i}}`` limits in m on ``assess`` metrics; the
        result gives the cycle count (and date) at which each is reached.
    progress
        ``progress(iteration, load_cycles, max_settlement_m)`` called after every block.
    sleeper_x_m, grid_x_m
        Optional sleeper positions and level grid (m), stored in the result for outputs.
    keep_levels
        Record the level of every iteration (needed for the profile-evolution figure).

    Returns
    -------
    PredictionResult
        Final state, stop reason, per-iteration records and limit crossings.

    Notes
    -----
    With settlement :math:`\tau_k` after :math:`N_k` cycles, the level of iteration k is
    :math:`z_k = z_0 + \mathcal{L}(\tau_k)` (``settlement_to_level``, recomputed from the total
    settlement, not accumulated), the passages on :math:`z_k` give :math:`d_{i,k}` and the law
    gives :math:`\tau_{k+1} = \tau_k + \sum_i \Delta\tau(d_{i,k}, s_i\Delta N_k)`.
    """
    if not isinstance(config, PredictionConfig):
        raise ConfigError("`config` must be a PredictionConfig")
    if law is None:
        law = SettlementConfig().build()
    elif isinstance(law, SettlementConfig):
        law = law.build()
    level0 = np.asarray(initial_level_m, dtype=float)
    if level0.ndim != 1 or not np.all(np.isfinite(level0)):
        raise InputError("`initial_level_m` must be a finite 1-D array (m)")
    checked_limits = _check_limits(limits)
    n_comp = len(config.traffic)
    passages = 0

    def passage_round(level: np.ndarray):
        nonlocal passages
        ds, forces = [], []
        for i in range(n_comp):
            resp = respond(i, level.copy())
            passages += 1
            d = np.asarray(_get(resp, "sleeper_deflection_max_m", True), dtype=float)
            if d.ndim != 1 or not np.all(np.isfinite(d)):
                raise InputError(
                    f"`sleeper_deflection_max_m` of component {i} must be a finite 1-D array"
                )
            ds.append(d)
            f = _get(resp, "max_contact_force_n", False)
            if f is None:  # a full passage result carries the force history instead
                f = _get(resp, "contact_force_n", False)
            forces.append(None if f is None or np.size(f) == 0 else float(np.max(f)))
        shapes = {d.shape for d in ds}
        if len(shapes) != 1:
            raise InputError(f"components returned different sleeper counts: {sorted(shapes)}")
        return np.array(ds), tuple(forces)

    def metrics_of(level: np.ndarray) -> dict[str, float]:
        if assess is None:
            return {}
        return {str(k): float(v) for k, v in dict(assess(level.copy())).items()}

    def level_of(tau: np.ndarray) -> np.ndarray:
        change = np.asarray(settlement_to_level(tau.copy()), dtype=float)
        if change.shape != level0.shape or not np.all(np.isfinite(change)):
            raise InputError(
                f"settlement_to_level must return a finite array of shape {level0.shape}, "
                f"got {change.shape}"
            )
        return level0 + change

    level = level0.copy()
    d, forces = passage_round(level)
    acc = SettlementAccumulator(config, law, d.shape[1])
    records: list[IterationRecord] = []
    metrics = metrics_of(level)
    for name, *_ in checked_limits:
        if name not in metrics:
            raise InputError(f"limit metric `{name}` is not among the assess metrics "
                             f"({', '.join(metrics) or 'none'})")

    def record(index: int, n: float, tau: np.ndarray, dn: float, dd, ff) -> None:
        records.append(IterationRecord(
            index=index, load_cycles=n, delta_cycles=dn, tau_m=tau,
            max_settlement_m=float(np.max(tau)), mean_settlement_m=float(np.mean(tau)),
            metrics=metrics, deflection_m=dd, max_contact_force_n=ff,
            level_m=level.copy() if keep_levels else None,
        ))

    k = 0
    stop = None
    while stop is None:
        if k >= config.max_iterations:
            stop = STOP_ITERATIONS
            break
        n_before, tau_before = acc.cycles, acc.tau_m
        step = acc.advance(d)
        record(k, n_before, tau_before, step.delta_cycles, d, forces)
        k += 1
        stop = step.stop_reason
        level = level_of(acc.state.tau_m)
        metrics = metrics_of(level)
        if progress is not None:
            progress(k, acc.cycles, float(np.max(acc.state.tau_m)))
        if stop is None or config.final_passage:
            d, forces = passage_round(level)
        else:
            d, forces = None, None
    record(k, acc.cycles, acc.tau_m, 0.0, d, forces)

    history_n = [r.load_cycles for r in records]
    crossings = []
    for name, level_name, lim in checked_limits:
        n_star = crossing_cycles(history_n, [r.metrics[name] for r in records], lim)
        days = date = None
        if n_star is not None and config.traffic_rate is not None:
            days = n_star / config.traffic_rate
            if config.start_date is not None:
                start = _dt.date.fromisoformat(config.start_date)
                date = (start + _dt.timedelta(days=days)).isoformat()
        crossings.append(LimitCrossing(name, level_name, lim, n_star, days, date))

    tau = acc.tau_m
    return PredictionResult(
        load_cycles=acc.cycles,
        iterations=k,
        passages=passages,
        max_settlement_m=float(np.max(tau)),
        mean_settlement_m=float(np.mean(tau)),
        stop_reason=stop,
        records=tuple(records),
        limit_crossings=tuple(crossings),
        law=law.to_dict(),
        config=config.to_dict(),
        sleeper_x_m=None if sleeper_x_m is None else np.asarray(sleeper_x_m, dtype=float),
        grid_x_m=None if grid_x_m is None else np.asarray(grid_x_m, dtype=float),
    )
