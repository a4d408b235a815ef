r"""Calibration of the settlement law to measured geometry, and forecasts with uncertainty.

What it is for: from two or more registered surveys of one section and the traffic between
them, a Bayesian posterior of Guérin's α and β, of a per-sleeper factor on α (with a
smoothness prior) and of the survey noise σ (:mod:`.posterior`); from that posterior, the
distribution of the section's future quality — SD of D1 per segment and D1 max against load
cycles and dates, when the limits are reached, the probability of reaching IL by a date — with
the statistical baseline (a per-segment linear trend of SD through the same surveys) beside it
(:mod:`.forecast`).

The likelihood is a cheap linear version of the replay engine: the sleeper deflections of a
passage are computed once per survey interval (outside this package, by
:mod:`track_twin.scenario.calibration_inputs`) and the rail-level change is a precomputed
linear operator of the per-sleeper settlement.

May import numpy, scipy, the standard library, :mod:`track_twin.core` and
:mod:`track_twin.field`; no ROS, no mcap, no matplotlib (a pure package).
"""

from .forecast import forecast, linear_baseline
from .posterior import CalibrationData, Posterior, calibrate, metropolis


__all__ = ["CalibrationData", "Posterior", "calibrate", "forecast", "linear_baseline", "metropolis"]
