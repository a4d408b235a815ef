r"""Speed sweep: passages over speeds × irregularity realisations (the seed paper's Figs. 14–15).

For every speed :math:`V_i` and realisation (seed) :math:`s_j` one passage is run by a callable
the caller supplies, ``passage(speed_kmh, seed) -> PassageResult`` — the scenario layer builds
it from a config (:mod:`track_twin.scenario.speed_sweep`), so this module needs no YAML and no presets.  Per
speed the sweep keeps, over the realisations,

* the dynamic amplification of the contact force, :math:`\mathrm{DAF}_{ij} = \max_{t,k} F_k(t) / P_k`
  (max force over the static wheel load, all wheels), its envelope
  :math:`\max_j \mathrm{DAF}_{ij}` (the paper's Fig. 15) and its mean;
* the minimum contact force (N; 0 means contact loss) and the contact-loss time (s);
* the maximum sleeper deflection (m, down; the Guérin-law d);
* the force history of the leading wheel against its position for the first realisation
  (the paper's Fig. 14).

A passage whose contact Newton does not converge is a status, not an exception: its numbers
are NaN and its message is kept in :attr:`SweepResult.failures`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .errors import ConfigError

__all__ = ["DEFAULT_SPEEDS_KMH", "SweepResult", "run_sweep"]

#: The paper's speed range (200–360 km/h).
DEFAULT_SPEEDS_KMH = (200.0, 240.0, 280.0, 320.0, 360.0)

#: ``passage(speed_kmh, seed)`` -> PassageResult
PassageFn = Callable[[float, int], Any]
#: ``progress(done, total, note)``
ProgressFn = Callable[[int, int, str], None]


@dataclass
class SweepResult:
    """Results of a speed sweep; arrays are (n_speeds, n_realisations) unless said otherwise.

    Attributes
    ----------
    speeds_kmh : (ns,) speeds, km/h (ascending, as given)
    seeds : (nr,) irregularity seeds, one per realisation
    static_wheel_load_n : (nw,) static wheel loads of the vehicle, N
    dynamic_amplification : max contact force / static load, -
    max_contact_force_n, min_contact_force_n : N (compressive positive; 0 = contact lost)
    contact_loss_s : longest time a wheel spent out of contact, s
    max_sleeper_deflection_m : m (down)
    histories : per speed, the first realisation's leading-wheel ``x_m`` (m) and ``force_n``
        (N) arrays
    failures : one message per passage that did not converge (its entries are NaN)
    wall_time_s : total solve time of the passages (s, without set-up outside them)
    """

    speeds_kmh: np.ndarray
    seeds: np.ndarray
    vehicle: str
    static_wheel_load_n: np.ndarray
    dynamic_amplification: np.ndarray
    max_contact_force_n: np.ndarray
    min_contact_force_n: np.ndarray
    contact_loss_s: np.ndarray
    max_sleeper_deflection_m: np.ndarray
    histories: list[dict[str, np.ndarray]]
    failures: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    elapsed_s: float = 0.0

    @property
    def daf_envelope(self) -> np.ndarray:
        """(ns,) max over the realisations of the dynamic amplification (NaN-aware)."""
        return _nan_reduce(np.nanmax, self.dynamic_amplification)

    @property
    def daf_mean(self) -> np.ndarray:
        """(ns,) mean over the realisations of the dynamic amplification (NaN-aware)."""
        return _nan_reduce(np.nanmean, self.dynamic_amplification)

    def per_speed(self) -> list[dict[str, Any]]:
        """One record per speed: envelope and mean of each quantity over the realisations."""
        out = []
        for i, v in enumerate(self.speeds_kmh):
            row = {"speed_kmh": float(v), "realisations": int(np.sum(np.isfinite(self.dynamic_amplification[i])))}
            for name, arr, worst in (
                ("dynamic_amplification", self.dynamic_amplification, np.nanmax),
                ("max_contact_force_n", self.max_contact_force_n, np.nanmax),
                ("min_contact_force_n", self.min_contact_force_n, np.nanmin),
                ("contact_loss_s", self.contact_loss_s, np.nanmax),
                ("max_sleeper_deflection_m", self.max_sleeper_deflection_m, np.nanmax),
            ):
                row[name] = {
                    "envelope": _nan_reduce(worst, arr[i : i + 1])[0],
                    "mean": _nan_reduce(np.nanmean, arr[i : i + 1])[0],
                    "values": arr[i],
                }
            out.append(row)
        return out

    def to_dict(self, histories: bool = True) -> dict[str, Any]:
        """JSON-ready mapping (numpy arrays kept; the CLI converts them; NaN -> null there)."""
        d: dict[str, Any] = {
            "vehicle": self.vehicle,
            "speeds_kmh": self.speeds_kmh,
            "seeds": self.seeds,
            "static_wheel_load_n": self.static_wheel_load_n,
            "daf_envelope": self.daf_envelope,
            "daf_mean": self.daf_mean,
            "per_speed": self.per_speed(),
            "failures": list(self.failures),
            "wall_time_s": self.wall_time_s,
            "elapsed_s": self.elapsed_s,
        }
        if histories:
            d["force_histories"] = [
                {"speed_kmh": float(v), "x_m": h["x_m"], "force_n": h["force_n"]}
                for v, h in zip(self.speeds_kmh, self.histories)
            ]
        return d


def _nan_reduce(fn, arr: np.ndarray) -> np.ndarray:
    out = np.full(arr.shape[0], np.nan)
    for i, row in enumerate(arr):
        if np.any(np.isfinite(row)):
            out[i] = fn(row)
    return out


def _check_inputs(speeds_kmh, seeds) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(list(speeds_kmh), dtype=float).ravel()
    if v.size == 0:
        raise ConfigError("the sweep needs at least one speed (km/h)")
    bad = [x for x in v if not (math.isfinite(x) and x > 0)]
    if bad:
        raise ConfigError(f"sweep speeds must be > 0 km/h, got {bad[0]:g}")
    if np.unique(v).size != v.size:
        raise ConfigError("sweep speeds must be distinct")
    s = list(seeds)
    if not s:
        raise ConfigError("the sweep needs at least one realisation (seed)")
    if any(int(x) != x or x < 0 for x in s):
        raise ConfigError(f"irregularity seeds must be integers >= 0, got {s}")
    if len(set(s)) != len(s):
        raise ConfigError("irregularity seeds must be distinct")
    return v, np.asarray(s, dtype=int)


def run_sweep(
    passage: PassageFn,
    speeds_kmh: Sequence[float],
    seeds: Sequence[int],
    progress: ProgressFn | None = None,
) -> SweepResult:
    """Run ``passage(speed_kmh, seed)`` for every speed and seed.

    Parameters
    ----------
    passage : callable
        ``passage(speed_kmh, seed) -> PassageResult`` (:mod:`track_twin.core.passage`); the same
        seed must give the same irregularity at every speed for the envelope to mean "this
        track, faster".
    speeds_kmh : sequence of float
        Speeds, km/h (> 0, distinct).
    seeds : sequence of int
        One irregularity seed per realisation (>= 0, distinct).
    progress : callable, optional
        ``progress(done, total, note)`` after each passage.

    Returns
    -------
    SweepResult
    """
    v, s = _check_inputs(speeds_kmh, seeds)
    shape = (v.size, s.size)
    daf, fmax, fmin, loss, dmax = (np.full(shape, np.nan) for _ in range(5))
    histories: list[dict[str, np.ndarray]] = []
    failures: list[str] = []
    static = np.zeros(0)
    name = ""
    wall = 0.0
    t0 = time.perf_counter()
    total, done = v.size * s.size, 0
    for i, speed in enumerate(v):
        for j, seed in enumerate(s):
            r = passage(float(speed), int(seed))
            wall += float(getattr(r, "wall_time_s", 0.0))
            static, name = np.asarray(r.static_wheel_loads_n, dtype=float), r.vehicle
            if j == 0:
                histories.append({"x_m": r.wheel_x_m[:, 0].copy(), "force_n": r.contact_force_n[:, 0].copy()})
            if r.success:
                daf[i, j] = r.dynamic_amplification
                fmax[i, j] = float(np.max(r.contact_force_n))
                fmin[i, j] = float(np.min(r.contact_force_n))
                loss[i, j] = float(np.max(r.contact_loss_s))
                dmax[i, j] = float(np.max(r.sleeper_deflection_max_m))
            else:
                failures.append(f"{speed:g} km/h, seed {seed}: {r.message}")
            done += 1
            if progress is not None:
                progress(done, total, f"{speed:g} km/h seed {seed}")
    return SweepResult(
        speeds_kmh=v, seeds=s, vehicle=name, static_wheel_load_n=static,
        dynamic_amplification=daf, max_contact_force_n=fmax, min_contact_force_n=fmin,
        contact_loss_s=loss, max_sleeper_deflection_m=dmax, histories=histories,
        failures=failures, wall_time_s=wall, elapsed_s=time.perf_counter() - t0,
    )
