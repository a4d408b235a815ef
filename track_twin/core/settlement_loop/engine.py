"""The prediction loop over callables: :func:`run_prediction`."""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import ConfigError, InputError
from ..settlement import SettlementConfig, SettlementLaw
from .accumulator import SettlementAccumulator
from .config import STOP_ITERATIONS, PredictionConfig
from .records import LIMIT_LEVELS, IterationRecord, PredictionResult, limit_crossing

__all__ = ["run_prediction"]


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
            if level not in LIMIT_LEVELS:
                raise ConfigError(
                    f"unknown limit level `{metric}.{level}` (known: {', '.join(LIMIT_LEVELS)})"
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
    crossings = [
        limit_crossing(name, level_name, lim, history_n, [r.metrics[name] for r in records],
                       config.traffic_rate, config.start_date)
        for name, level_name, lim in checked_limits
    ]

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
