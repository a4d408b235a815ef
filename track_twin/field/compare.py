r"""Predicted against measured: wayside sensor signals per passage, geometry per survey.

Pure functions of arrays and field types (numpy and :mod:`track_twin.core` only), so that a
replay node, a report and a test compute the same numbers.

Sensors (:func:`compare_passage`)
---------------------------------
The prediction and the record of a passage share a nominal time base (both start when the
leading axle passes the detector) but the detector's timing and the acquisition trigger are not
exact: the prediction is first shifted by the whole number of samples ``L`` (within
``max_lag_s``) that maximises the summed normalised cross-correlation over the sensors (one lag
for all sensors: they share one acquisition clock), so that measured sample ``i`` is compared
with predicted sample ``i - L``.  Then, per sensor, over the samples where both exist (missing
measured samples skipped):

.. math:: e_\mathrm{rms} = \sqrt{\tfrac1n \sum_i (p_{i-L} - m_i)^2}, \qquad
          e_\mathrm{peak} = \hat p - \hat m

with the peak :math:`\hat x` the largest value for displacements and loads (positive down /
compression: the loaded direction) and the largest magnitude for accelerations.  With the
right model, :math:`e_\mathrm{rms}` is the sensor noise σ.

Geometry (:func:`compare_survey`)
---------------------------------
The measured survey (chainage shifted by ``offset_m``, the registration result) and the
predicted level are put on one grid at the survey's step over the chainage both cover, gaps up
to ``max_gap_m`` interpolated; both are judged by EN 13848 (:func:`track_twin.core.en13848.evaluate`)
on that grid, so their 200 m segments are the same stretches: SD of D1 per segment, D1 max, and
the correlation of the two D1 signals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..core.en13848 import QualityConfig, evaluate
from ..core.errors import InputError
from ..core.profile import Profile
from .sensors import SensorPassage, SensorTable
from .survey import Survey

__all__ = ["PassageComparison", "SensorResidual", "SurveyComparison", "align_lag", "compare_passage", "compare_survey"]


@dataclass(frozen=True)
class SensorResidual:
    """Predicted minus measured for one sensor in one passage (SI, the sensor's unit)."""

    sensor_id: str
    quantity: str
    unit: str
    peak_measured: float
    peak_predicted: float
    peak_error: float  # predicted - measured
    rms_error: float  # RMS of predicted - measured over the aligned samples
    n_samples: int


@dataclass(frozen=True)
class PassageComparison:
    """One passage: the alignment lag and the residual of every sensor."""

    passage: int
    lag_samples: int
    lag_s: float  # measured(t) is compared with predicted(t - lag_s)
    sensors: tuple[SensorResidual, ...]

    def by_id(self, sensor_id: str) -> SensorResidual:
        for s in self.sensors:
            if s.sensor_id == sensor_id:
                return s
        raise KeyError(sensor_id)

    def to_dict(self) -> dict:
        return {"passage": self.passage, "lag_samples": self.lag_samples, "lag_s": self.lag_s,
                "sensors": [asdict(s) for s in self.sensors]}


def _peak(x: np.ndarray, quantity: str) -> float:
    x = x[np.isfinite(x)]
    if quantity == "acceleration":
        return float(x[np.argmax(np.abs(x))])
    return float(np.max(x))


def align_lag(measured: np.ndarray, predicted: np.ndarray, max_lag: int) -> int:
    """Whole-sample lag ``L`` in ``[-max_lag, max_lag]`` maximising the summed normalised
    cross-correlation of ``measured[:, i]`` with ``predicted[:, i - L]`` (rows: sensors)."""
    m = np.asarray(measured, dtype=float)
    p = np.asarray(predicted, dtype=float)
    best, best_lag = -math.inf, 0
    for lag in range(-max_lag, max_lag + 1):
        i0 = max(0, lag)
        i1 = min(m.shape[1], p.shape[1] + lag)
        if i1 - i0 < 2:
            continue
        a = m[:, i0:i1]
        b = p[:, i0 - lag : i1 - lag]
        ok = np.isfinite(a)
        score = 0.0
        for j in range(a.shape[0]):
            aj, bj = a[j, ok[j]], b[j, ok[j]]
            den = math.sqrt(float(aj @ aj) * float(bj @ bj))
            if den > 0:
                score += float(aj @ bj) / den
        if score > best:
            best, best_lag = score, lag
    return best_lag


def compare_passage(
    measured: SensorPassage, table: SensorTable, predicted, *, max_lag_s: float = 0.02
) -> PassageComparison:
    """Residuals of a predicted passage against the measured one (module docstring).

    Parameters
    ----------
    measured : the recorded passage (samples in the table's sensor order, SI)
    table : its sensor table
    predicted : array (n_sensors, n), the prediction at the measured rate, same order and units
    max_lag_s : largest time shift searched, s
    """
    p = np.asarray(predicted, dtype=float)
    m = measured.samples
    if p.ndim != 2 or p.shape[0] != m.shape[0]:
        raise InputError(f"prediction has shape {p.shape}, expected ({m.shape[0]}, n) like the measured passage")
    if not np.all(np.isfinite(p)):
        raise InputError("the prediction has non-finite samples")
    max_lag = int(round(max_lag_s * measured.sample_rate_hz))
    lag = align_lag(m, p, max_lag)
    i0, i1 = max(0, lag), min(m.shape[1], p.shape[1] + lag)
    a, b = m[:, i0:i1], p[:, i0 - lag : i1 - lag]
    out = []
    for j, s in enumerate(table.sensors):
        ok = np.isfinite(a[j])
        if ok.sum() < 2:
            raise InputError(f"passage {measured.index}: sensor {s.sensor_id} has fewer than 2 samples to compare")
        d = b[j, ok] - a[j, ok]
        pm, pp = _peak(m[j], s.quantity), _peak(p[j], s.quantity)
        out.append(SensorResidual(s.sensor_id, s.quantity, s.si_unit, pm, pp, pp - pm,
                                  float(np.sqrt(np.mean(d * d))), int(ok.sum())))
    return PassageComparison(measured.index, int(lag), lag / measured.sample_rate_hz, tuple(out))


@dataclass(frozen=True)
class SurveyComparison:
    """Predicted against measured geometry at one survey (m; chainages in m)."""

    date: str
    window_m: tuple[float, float]  # chainage compared
    d1_max_measured_m: float
    d1_max_predicted_m: float
    segment_start_m: tuple[float, ...]  # chainage of each segment's start
    sd_measured_m: tuple[float, ...]
    sd_predicted_m: tuple[float, ...]
    sd_relative_error: tuple[float, ...]  # (predicted - measured) / measured per segment
    d1_correlation: float  # Pearson correlation of the two D1 signals
    notes: tuple[str, ...]

    def to_dict(self) -> dict:
        return asdict(self)


def compare_survey(
    measured: Survey,
    predicted_chainage_m,
    predicted_level_m,
    *,
    rail: str = "mean",
    offset_m: float = 0.0,
    quality: QualityConfig | None = None,
    speed_kmh: float = 300.0,
    max_gap_m: float = 4.0,
) -> SurveyComparison:
    """EN 13848 metrics of a predicted level against a measured survey (module docstring).

    Parameters
    ----------
    measured : the survey
    predicted_chainage_m, predicted_level_m : the predicted rail level (m, up) on the chainage
    rail : the survey's rail compared (``left``, ``right`` or ``mean``)
    offset_m : added to the survey's chainage first (what registration found)
    quality, speed_kmh : EN 13848 settings and line speed
    max_gap_m : longest gap of missing survey samples or rows interpolated, m
    """
    pc = np.asarray(predicted_chainage_m, dtype=float)
    pl = np.asarray(predicted_level_m, dtype=float)
    if pc.ndim != 1 or pc.shape != pl.shape or pc.size < 2 or np.any(np.diff(pc) <= 0):
        raise InputError("the predicted level needs ascending chainages and one level each")
    s = measured.shifted(offset_m) if offset_m else measured
    w0, w1 = max(s.start_m, pc[0]), min(s.end_m, pc[-1])
    if w1 - w0 < 25.0:
        raise InputError(
            f"survey (km {s.start_m / 1e3:.3f}-{s.end_m / 1e3:.3f}) and prediction "
            f"(km {pc[0] / 1e3:.3f}-{pc[-1] / 1e3:.3f}) overlap over less than 25 m (the longest D1 wavelength)"
        )
    prof, gaps = s.to_profile(rail, origin_m=w0, max_gap_m=max_gap_m)
    step = s.step_m
    x = np.arange(0.0, w1 - w0 + 1e-9, step)
    meas = np.interp(x, prof.x_m, prof.level_m)
    pred = np.interp(x + w0, pc, pl)
    # a missing-rows gap is a jump in chainage larger than the step: interpolate it too, up to
    # max_gap_m, and say so
    notes = [*gaps.lines()]
    jumps = np.flatnonzero(np.diff(s.chainage_m) > 1.5 * step)
    for j in jumps:
        length = float(s.chainage_m[j + 1] - s.chainage_m[j])
        if length > max_gap_m:
            raise InputError(f"survey {s.date}: {length:.2f} m of rows missing at chainage {s.chainage_m[j]:.3f} m "
                             f"(longer than max_gap_m = {max_gap_m:g} m)")
        notes.append(f"rows missing over {length:.2f} m from chainage {s.chainage_m[j]:.3f} m: interpolated")
    rm = evaluate(Profile(x, meas), quality, speed_kmh)
    rp = evaluate(Profile(x, pred), quality, speed_kmh)
    sdm, sdp = rm.sd_per_segment_m, rp.sd_per_segment_m
    corr = float(np.corrcoef(rm.d1_m, rp.d1_m)[0, 1])
    return SurveyComparison(
        date="" if s.date is None else s.date.isoformat(), window_m=(float(w0), float(w1)),
        d1_max_measured_m=float(rm.d1_max_m), d1_max_predicted_m=float(rp.d1_max_m),
        segment_start_m=tuple(float(w0 + seg.start_m) for seg in rm.segments),
        sd_measured_m=tuple(float(v) for v in sdm), sd_predicted_m=tuple(float(v) for v in sdp),
        sd_relative_error=tuple(float((b - a) / a) if a > 0 else math.nan for a, b in zip(sdm, sdp)),
        d1_correlation=corr, notes=tuple(notes),
    )
