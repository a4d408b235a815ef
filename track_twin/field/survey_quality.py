"""EN 13848 quality of a survey on the line's own chainage: D1 and D2 SD per 200 m segment.

A survey of km 98.013–99.987 and another of km 97.950–100.020 of the same track must be judged
on the *same* segments, or their SDs cannot be compared from one survey to the next.  Here the
segments are stretches of the line's chainage, ``[origin + k·L, origin + (k+1)·L)`` with L the
segment length (``quality.segment_length``, 200 m), and ``origin`` by default the survey's
first chainage rounded down to a multiple of L — so every survey of the section gets km
98.000–98.200, 98.200–98.400, ... whatever its own start.  Segments the survey does not
cover from end to end are flagged partial.

The processing is :func:`track_twin.core.en13848.evaluate` on the level of each rail (or their
mean) with x = chainage (m): D1 (3–25 m) and D2 (25–70 m) zero-phase band-pass, SD of each per
segment, isolated defects, class and verdict.  Gaps of missing samples up to ``max_gap_m`` are
interpolated and reported; longer ones are refused (see :func:`track_twin.core.profile.fill_gaps`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.en13848 import QualityConfig, QualityReport, evaluate
from ..core.errors import InputError
from ..core.profile import GapReport
from .survey import RAILS, Survey

__all__ = ["SurveyQuality", "default_origin_m", "survey_quality"]


def default_origin_m(survey: Survey, segment_m: float = 200.0) -> float:
    """The survey's first chainage rounded down to a multiple of ``segment_m`` (m)."""
    return math.floor(survey.start_m / segment_m + 1e-9) * segment_m


@dataclass(frozen=True, eq=False)
class SurveyQuality:
    """Quality of one survey per rail, on segments of the line's chainage (m)."""

    survey: Survey
    origin_m: float
    reports: dict[str, QualityReport]
    gaps: dict[str, GapReport]

    def to_dict(self) -> dict:
        s = self.survey
        return {
            "survey": {k: v for k, v in s.metadata().items() if k != "format"},
            "start_m": s.start_m, "end_m": s.end_m, "n_samples": s.n,
            "segment_origin_m": self.origin_m,
            "rails": {
                rail: {
                    "gaps": self.gaps[rail].to_dict(),
                    **rep.to_dict(),
                    "segments_table": [
                        {"start_m": a.start_m, "end_m": a.end_m, "d1_sd_m": a.sd_m, "d2_sd_m": b.sd_m,
                         "n_samples": a.n_samples, "complete": a.complete}
                        for a, b in zip(rep.segments, rep.segments_d2)
                    ],
                }
                for rail, rep in self.reports.items()
            },
        }

    def lines(self) -> list[str]:
        """Human-readable report (levels in mm, chainage in km)."""
        s = self.survey
        rep0 = next(iter(self.reports.values()))
        lim = rep0.limits
        meta = ", ".join(f"{k} {v}" for k, v in (("line", s.line_id), ("track", s.track_id),
                                                   ("date", s.date.isoformat() if s.date else "")) if v)
        out = [
            f"survey: {s.n} samples, km {s.start_m / 1000:.3f}-{s.end_m / 1000:.3f} at {s.step_m:g} m"
            + (f" ({meta})" if meta else ""),
            f"limits at {lim.speed_kmh:g} km/h (row {lim.row}, position {lim.position:g}): AL "
            f"{lim.al_m * 1e3:.2f} mm, IL {lim.il_m * 1e3:.2f} mm, IAL {lim.ial_m * 1e3:.2f} mm, "
            f"SD alert {lim.sd_alert_m * 1e3:.2f} mm",
            f"segments of {rep0.segments[0].end_m - rep0.segments[0].start_m:g} m from km "
            f"{self.origin_m / 1000:.3f} (the line's chainage)",
        ]
        for rail, rep in self.reports.items():
            gaps = self.gaps[rail]
            out.append(
                f"{rail} rail: D1 max {rep.d1_max_m * 1e3:.2f} mm at km {rep.d1_max_x_m / 1000:.4f}, "
                f"D2 max {rep.d2_max_m * 1e3:.2f} mm, {len(rep.defects)} isolated defect(s), class {rep.quality_class}"
                + (f"; {gaps.n_interpolated} missing sample(s) interpolated" if gaps.n_interpolated else "")
                + (f", {gaps.n_trimmed} trimmed at the ends" if gaps.n_trimmed else "")
            )
            out.append("  km from-to          D1 SD (mm)  D2 SD (mm)")
            for a, b in zip(rep.segments, rep.segments_d2):
                out.append(f"  {a.start_m / 1000:7.3f}-{a.end_m / 1000:7.3f}  {a.sd_m * 1e3:10.2f}  "
                           f"{b.sd_m * 1e3:10.2f}{'' if a.complete else '  (partial)'}")
        notes = sorted({n for rep in self.reports.values() for n in rep.notes})
        out += [f"note: {n}" for n in notes]
        for rail, rep in self.reports.items():
            out.append(f"verdict ({rail}): {rep.verdict}")
        return out


def survey_quality(
    survey: Survey,
    config: QualityConfig | None = None,
    speed_kmh: float = 300.0,
    *,
    rails: tuple[str, ...] = ("mean",),
    origin_m: float | None = None,
) -> SurveyQuality:
    """EN 13848 quality of ``survey`` per rail on segments of its chainage.

    Parameters
    ----------
    survey : Survey
    config : QualityConfig, optional
        Bands, segment length, limits and ``max_gap`` (longest gap interpolated, m).
    speed_kmh : float
        Line speed, km/h (the row of the limit table).
    rails : tuple of str
        Any of ``left``, ``right``, ``mean``.
    origin_m : float, optional
        Chainage where the segment grid starts, m; default :func:`default_origin_m`.

    Raises
    ------
    InputError
        A rail the survey did not measure, a gap longer than ``config.max_gap``, a step too
        coarse for D1.
    """
    cfg = config or QualityConfig()
    if not rails:
        raise InputError("name at least one rail (left, right, mean)")
    for r in rails:
        if r not in RAILS:
            raise InputError(f"rail must be one of {', '.join(RAILS)}, got {r!r}")
    origin = default_origin_m(survey, cfg.segment_length) if origin_m is None else float(origin_m)
    if not math.isfinite(origin):
        raise InputError(f"segment origin must be finite, got {origin_m!r}")
    reports, gaps = {}, {}
    for r in rails:
        try:
            prof, gap = survey.to_profile(r, origin_m=0.0, max_gap_m=cfg.max_gap)
        except InputError as e:
            raise InputError(f"{r} rail: {e}") from None
        reports[r] = evaluate(prof, cfg, speed_kmh, segment_origin_m=origin)
        gaps[r] = gap
    return SurveyQuality(survey, origin, reports, gaps)
