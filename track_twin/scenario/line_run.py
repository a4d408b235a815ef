"""Running a line: sections on an executor, each result stored atomically, merged per segment.

:func:`run_line` submits every section of a :class:`~track_twin.scenario.line.LineSpec` not
already finished under ``DIR/sections/`` to an :class:`~track_twin.scenario.executors.Executor`;
each result is written to a temporary file and renamed (``os.replace``), so an interrupted run
leaves only whole results and a rerun skips them.  A failed section is retried once, then
reported (which section, why) while the others go on.  :func:`merge_line` joins the kept parts
along the chainage and :func:`segment_rows` gives the line-level table (one row per segment of
``quality.segment_length``, 200 m, on the line's chainage).
"""

from __future__ import annotations

import datetime as _dt
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np

from ..assets import writers as assets_writers
from .. import __version__
from ..assets.conditions import SEGMENT_COLUMNS as ASSET_SEGMENT_COLUMNS, config_hash, recommend
from ..core.en13848 import segment_sd, severity_of
from ..core.settlement_loop.records import crossing_cycles
from .executors import Executor
from .line import LineSpec, SectionSpec, run_section

__all__ = ["LINE_COLUMNS", "LineRun", "SEGMENT_COLUMNS", "line_figure", "line_traffic", "merge_line", "run_line",
           "segment_rows", "write_segments_csv"]

#: columns of segments.csv, in the condition table's names (the last one is this table's own)
#: Columns the line run adds after the asset export's (:data:`track_twin.assets.conditions.
#: SEGMENT_COLUMNS`): the prediction's own cycles to the limits (deterministic, so not the
#: forecast's 5/50/95 % columns) and the largest settlement in the segment.
LINE_COLUMNS = ("cycles_to_al", "cycles_to_il", "settlement_max_mm")
SEGMENT_COLUMNS = (*ASSET_SEGMENT_COLUMNS, *LINE_COLUMNS)


@dataclass
class LineRun:
    """What :func:`run_line` did."""

    results: dict[int, dict] = field(default_factory=dict)  # section index -> result
    computed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    retried: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)  # section index -> reason
    wall_time_s: float = 0.0


def result_path(out_dir: Path, spec: SectionSpec) -> Path:
    return Path(out_dir) / "sections" / f"{spec.key}.npz"


def _save(path: Path, result: dict) -> None:
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    with open(tmp, "wb") as f:
        np.savez(f, **{k: np.asarray(v) for k, v in result.items()})
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _load(path: Path) -> dict | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            out = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError):
        return None  # unreadable: computed again
    for k in ("index", "al_m", "il_m", "ial_m", "load_cycles", "traffic_rate", "line_speed_kmh"):
        out[k] = out[k].item()
    out["start_date"] = str(out["start_date"])
    return out


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:200]}" if text else type(exc).__name__


def run_line(
    line: LineSpec,
    out_dir: str | Path,
    executor: Executor,
    *,
    retries: int = 1,
    progress: Callable[[int, int, int], None] | None = None,
    task: Callable[[SectionSpec], dict] = run_section,
) -> LineRun:
    """Run every section of ``line`` not yet finished under ``out_dir/sections``.

    Parameters
    ----------
    retries : int
        Times a failed section is submitted again before it is reported.
    progress : callable, optional
        ``progress(done, total, computed_now)`` after each finished section.
    task : callable
        The section function (a module-level function; :func:`run_section`).

    Returns
    -------
    LineRun
        Every available result (finished before or now), and the failures.
    """
    t0 = time.perf_counter()
    sdir = Path(out_dir) / "sections"
    sdir.mkdir(parents=True, exist_ok=True)
    for stale in sdir.glob(".*.tmp.npz"):  # a write cut short by an earlier interruption
        stale.unlink(missing_ok=True)
    run = LineRun()
    todo: list[SectionSpec] = []
    for spec in line.sections:
        got = _load(result_path(out_dir, spec)) if result_path(out_dir, spec).exists() else None
        if got is not None:
            run.results[spec.index] = got
            run.skipped.append(spec.index)
        else:
            todo.append(spec)
    total = len(line.sections)
    if progress:
        progress(len(run.results), total, 0)
    attempts = {s.index: 0 for s in todo}
    pending: dict[Any, SectionSpec] = {}
    try:
        for spec in todo:
            attempts[spec.index] += 1
            pending[executor.submit(task, spec)] = spec
        while pending:
            done, _ = executor.wait_first(pending)
            for fut in done:
                spec = pending.pop(fut)
                try:
                    result = fut.result()
                except KeyboardInterrupt:
                    raise
                except BaseException as exc:  # noqa: BLE001 - a section's failure, reported
                    if attempts[spec.index] <= retries:
                        attempts[spec.index] += 1
                        run.retried.append(spec.index)
                        pending[executor.submit(task, spec)] = spec
                    else:
                        run.failed[spec.index] = _reason(exc)
                    continue
                _save(result_path(out_dir, spec), result)
                run.results[spec.index] = _load(result_path(out_dir, spec))
                run.computed.append(spec.index)
                if progress:
                    progress(len(run.results), total, len(run.computed))
    except KeyboardInterrupt:
        for fut in pending:
            fut.cancel()
        raise
    finally:
        run.wall_time_s = time.perf_counter() - t0
    return run


def merge_line(line: LineSpec, results: dict[int, dict]) -> dict[str, np.ndarray]:
    """Kept parts of the sections joined along the chainage (sections in line order)."""
    rs = [results[s.index] for s in line.sections if s.index in results]
    cat = lambda k: np.concatenate([r[k] for r in rs]) if rs else np.zeros(0)  # noqa: E731
    return {"grid_m": cat("grid_m"), "d1_m": cat("d1_m"), "d2_m": cat("d2_m"),
            "sleeper_m": cat("sleeper_m"), "tau_m": cat("tau_m")}


def _date(r: dict) -> str:
    rate, start = r["traffic_rate"], r["start_date"]
    if not start or not np.isfinite(rate):
        return ""
    return (_dt.date.fromisoformat(start) + _dt.timedelta(days=r["load_cycles"] / rate)).isoformat()


def segment_rows(line: LineSpec, results: dict[int, dict]) -> list[dict[str, Any]]:
    """One row per segment of the line's chainage that the finished sections cover.

    SD of D1 and D2 (population SD over the segment, as :func:`~track_twin.core.en13848.segment_sd`)
    and the largest |D1| of the final level; cycles to the alert and intervention limits: the
    first cycle count at which |D1| anywhere in the segment reaches them (each section's own
    history, the earliest over the sections in the segment); the largest settlement of its
    sleepers.  Cycle counts and classes use each section's own limits.
    """
    m = merge_line(line, results)
    if m["grid_m"].size < 2:
        return []
    seg_m = line.segment_m
    sd1 = segment_sd(m["grid_m"], m["d1_m"], seg_m, origin_m=0.0)
    sd2 = {s.start_m: s.sd_m for s in segment_sd(m["grid_m"], m["d2_m"], seg_m, origin_m=0.0)}
    rs = [results[s.index] for s in line.sections if s.index in results]
    rows = []
    for seg in sd1:
        a, b = seg.start_m, seg.end_m
        g = (m["grid_m"] >= a - 1e-6) & (m["grid_m"] < b - 1e-6)
        k = int(np.argmax(np.abs(np.where(g, m["d1_m"], 0.0))))
        s = (m["sleeper_m"] >= a - 1e-6) & (m["sleeper_m"] < b - 1e-6)
        inside = [r for r in rs if r["keep_m"][0] < b - 1e-6 and r["keep_m"][1] > a + 1e-6]
        to = {}
        for level, key in (("al", "al_m"), ("il", "il_m")):
            hits = []
            for r in inside:
                gr = (r["grid_m"] >= a - 1e-6) & (r["grid_m"] < b - 1e-6)
                if gr.any():
                    series = np.max(np.abs(r["d1_hist_m"][:, gr]), axis=1)
                    c = crossing_cycles(r["cycles"], series, r[key])
                    if c is not None:
                        hits.append(c)
            to[level] = min(hits) if hits else None
        worst = max(inside, key=lambda r: -r["il_m"])  # the strictest limits in the segment
        d1max = float(abs(m["d1_m"][k]))
        cls = severity_of(d1max, SimpleNamespace(al_m=worst["al_m"], il_m=worst["il_m"], ial_m=worst["ial_m"]))
        rows.append({
            "line_id": line.name, "track_id": line.track, "km_from": a / 1000.0, "km_to": b / 1000.0,
            "covered_km_from": max(a, float(m["grid_m"][g][0])) / 1000.0,
            "covered_km_to": min(b, float(m["grid_m"][g][-1])) / 1000.0,
            "source": "predicted",
            "date": min((_date(r) for r in inside), default=""),
            "load_cycles": min(r["load_cycles"] for r in inside),
            "sd_d1_mm": seg.sd_m * 1e3, "sd_d2_mm": sd2.get(a, float("nan")) * 1e3,
            "d1_max_mm": d1max * 1e3, "d1_max_km": float(m["grid_m"][k]) / 1000.0,
            "quality_class": cls, "cycles_to_al": to["al"], "cycles_to_il": to["il"],
            "settlement_max_mm": float(np.max(m["tau_m"][s])) * 1e3 if s.any() else None,
            "action": recommend(cls), "twin_version": __version__,
            "config_hash": config_hash(*(sec.config for sec in line.sections if sec.index in results)),
            "source_id": f"line {line.name} seed {line.seed}",
        })
    return rows


def write_segments_csv(path: str | Path, rows: list[dict]) -> Path:
    """Write the segment table in the asset export's format (:data:`SEGMENT_COLUMNS`), complete
    or not at all; empty cells: not reached, or not computed by a line run (the forecast's)."""
    return assets_writers.write_segments_csv(rows, path, extra=LINE_COLUMNS)


def line_traffic(results: dict[int, dict]) -> tuple[float, str] | None:
    """``(axles per day, start date)`` shared by every finished section, else None (no dates)."""
    pairs = {(float(r["traffic_rate"]), str(r["start_date"])) for r in results.values()}
    if len(pairs) != 1:
        return None
    rate, start = pairs.pop()
    return (rate, start) if start and np.isfinite(rate) else None


def line_figure(rows: list[dict], path: str | Path, title: str = "",
                traffic: tuple[float, str] | None = None) -> Path:
    """SD of D1 per segment and cycles to the intervention limit along the km.

    With ``traffic`` (axles per day, ISO start date; :func:`line_traffic`) the lower panel has
    a second axis giving the date at which each cycle count is reached.
    """
    from .figures import new_figure, save

    fig = new_figure((9.0, 5.5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    # each bar over what the line covers of its segment (a line's end segments are partial)
    lo = [r.get("covered_km_from", r["km_from"]) for r in rows]
    hi = [r.get("covered_km_to", r["km_to"]) for r in rows]
    mid = [0.5 * (a + b) for a, b in zip(lo, hi)]
    width = [0.95 * (b - a) for a, b in zip(lo, hi)]
    ax1.bar(mid, [r["sd_d1_mm"] for r in rows], width=width, color="tab:blue")
    ax1.set_ylabel("SD of D1 per segment (mm)")
    ax1.set_title(title or "line: final state")
    il = [np.nan if r["cycles_to_il"] is None else r["cycles_to_il"] for r in rows]
    ax2.plot(mid, il, "o-", color="tab:red", label="cycles to IL")
    none = [x for x, c in zip(mid, il) if not np.isfinite(c)]
    if none:
        ax2.plot(none, [0] * len(none), "x", color="grey", label="IL not reached")
    ax2.set_ylabel("load cycles to IL")
    ax2.set_xlabel("chainage (km)")
    ax2.legend(loc="best")
    if traffic is not None:
        import matplotlib.dates as mdates

        rate, start = traffic
        day0 = mdates.date2num(_dt.date.fromisoformat(start))
        right = ax2.secondary_yaxis("right", functions=(lambda c: day0 + np.asarray(c) / rate,
                                                        lambda d: (np.asarray(d) - day0) * rate))
        locator = mdates.AutoDateLocator()
        right.yaxis.set_major_locator(locator)
        right.yaxis.set_major_formatter(mdates.DateFormatter("%Y-%m-%d"))
        right.set_ylabel(f"date of IL\n({rate:g} axles/day)")
    return save(fig, path)
