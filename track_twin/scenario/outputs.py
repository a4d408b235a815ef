"""Writers for prediction results: JSON, CSV of settlement against N, CSV of τ per sleeper.

All values in SI units (m, cycles = axle passages), columns named with their unit.  Writers
take a :class:`~track_twin.core.settlement_loop.PredictionResult` and a path (or text stream) and
return what they wrote where useful.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import IO, Any, Mapping

from ..core.settlement_loop import PredictionResult

__all__ = [
    "limit_lines",
    "result_json",
    "write_json",
    "write_outputs",
    "write_settlement_csv",
    "write_sleeper_csv",
]


def limit_lines(result: PredictionResult, limits: Mapping[str, Any]) -> list[str]:
    """The report's lines on the D1 limits: when the prediction reaches the alert and the
    intervention limit, from the engine's crossings of ``result`` (interpolated in its D1
    history, :func:`~track_twin.core.settlement_loop.limit_crossing`; "not reached" within the
    run otherwise).  ``limits`` is ``PredictionSetup.limits_info()`` (``al_m``, ``il_m``, m).
    ``track-twin predict`` and ``track-twin run`` both print these, so one config gives the
    same lines in one process and across the graph."""
    lines = []
    for level, key in (("alert", "al_m"), ("intervention", "il_m")):
        hits = [c for c in result.limit_crossings if c.level == level and c.cycles is not None]
        first = min(hits, key=lambda c: c.cycles) if hits else None
        when = "not reached" if first is None else f"{first.cycles:,.0f} cycles" + (f" ({first.date})" if first.date else "")
        lines.append(f"  D1 {level:<12} limit {limits[key] * 1e3:.1f} mm: {when}")
    return lines


def _open(target: str | Path | IO[str]):
    if isinstance(target, (str, Path)):
        return open(target, "w", newline=""), True
    return target, False


def result_json(result: PredictionResult, levels: bool = True) -> str:
    """JSON text of ``result.to_dict(levels)`` (non-finite floats are ``null``)."""
    return json.dumps(result.to_dict(levels=levels), indent=2, allow_nan=False)


def write_json(result: PredictionResult, target: str | Path | IO[str], levels: bool = True) -> None:
    """Write the whole result (summary, limit crossings, every iteration) as JSON.

    Parameters
    ----------
    result
        The prediction.
    target
        File path or text stream.
    levels
        Include the rail level of every iteration (``level_m``), the bulk of the file.
    """
    f, close = _open(target)
    try:
        f.write(result_json(result, levels=levels) + "\n")
    finally:
        if close:
            f.close()


def _metric_names(result: PredictionResult) -> list[str]:
    names: list[str] = []
    for r in result.records:
        for k in r.metrics:
            if k not in names:
                names.append(k)
    return names


def write_settlement_csv(result: PredictionResult, target: str | Path | IO[str]) -> None:
    """One row per iteration: N, ΔN, max/mean settlement, quality metrics, contact forces.

    Columns: ``iteration, load_cycles, delta_cycles, days`` (empty without a traffic rate),
    ``max_settlement_m, mean_settlement_m``, one column per ``assess`` metric (m) and
    ``max_contact_force_n[i]`` per traffic component (N, empty when not given).
    """
    rate = result.config.get("traffic_rate")
    metrics = _metric_names(result)
    n_comp = len(result.config.get("traffic", [])) or 1
    f, close = _open(target)
    try:
        w = csv.writer(f)
        w.writerow(
            ["iteration", "load_cycles", "delta_cycles", "days", "max_settlement_m",
             "mean_settlement_m", *metrics, *[f"max_contact_force_n[{i}]" for i in range(n_comp)]]
        )
        for r in result.records:
            forces = list(r.max_contact_force_n or [None] * n_comp)
            w.writerow(
                [r.index, repr(r.load_cycles), repr(r.delta_cycles),
                 "" if rate is None else repr(r.load_cycles / rate),
                 repr(r.max_settlement_m), repr(r.mean_settlement_m),
                 *[_num(r.metrics.get(m)) for m in metrics], *[_num(x) for x in forces]]
            )
    finally:
        if close:
            f.close()


def _num(x: Any) -> str:
    return "" if x is None else repr(float(x))


def write_sleeper_csv(result: PredictionResult, target: str | Path | IO[str]) -> None:
    """Settlement of every sleeper at every iteration, one row per (iteration, sleeper).

    Columns: ``iteration, load_cycles, sleeper, x_m`` (empty without sleeper positions),
    ``tau_m`` (settlement, positive down) and ``deflection_max_m`` — the largest over the
    traffic components of the passage deflection on that iteration's profile (empty when no
    passage ran).
    """
    xs = result.sleeper_x_m
    f, close = _open(target)
    try:
        w = csv.writer(f)
        w.writerow(["iteration", "load_cycles", "sleeper", "x_m", "tau_m", "deflection_max_m"])
        for r in result.records:
            d = None if r.deflection_m is None else r.deflection_m.max(axis=0)
            for j, tau in enumerate(r.tau_m):
                w.writerow(
                    [r.index, repr(r.load_cycles), j, "" if xs is None else repr(float(xs[j])),
                     repr(float(tau)), "" if d is None else repr(float(d[j]))]
                )
    finally:
        if close:
            f.close()


def write_outputs(result: PredictionResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``prediction.json``, ``settlement.csv`` and ``sleepers.csv`` into ``out_dir``.

    Returns
    -------
    dict
        ``{"json": path, "settlement_csv": path, "sleeper_csv": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out / "prediction.json",
        "settlement_csv": out / "settlement.csv",
        "sleeper_csv": out / "sleepers.csv",
    }
    write_json(result, paths["json"])
    write_settlement_csv(result, paths["settlement_csv"])
    write_sleeper_csv(result, paths["sleeper_csv"])
    return paths
