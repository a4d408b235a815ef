r"""What a wayside sensor reads during a train passage, from the twin's passage of one axle.

The twin's vehicle model (one axle, the paper's 1/4 bogie) runs a passage over a rail level at
the train's speed; the displacement histories of every sensor's sleeper and of the rail above it
(its rail seat) are recorded (the passage's monitored points).  The
train's signal is that single-axle response superposed once per axle, each delayed by the
axle's distance behind the leading axle over the speed:

.. math:: s_j(t) = \sum_k h_j\!\left(t - a_k / v\right)

exact for the linear track given the axle forces; it neglects how the axles of one train
interact through the vehicle and through each other's rail deflection (they are 2.5 m and more
apart, three characteristic lengths of the rail on its supports).  Per quantity:

* ``sleeper_displacement`` :math:`u_s` and ``rail_displacement`` :math:`w` (the rail above the
  sleeper), m, down;
* ``acceleration``: the sleeper's, the second central difference of :math:`u_s` at the
  passage's time step, m/s², down;
* ``rail_seat_load``: the pad's force :math:`k_p (w - u_s) + c_p (\dot w - \dot u_s)`, N,
  compression positive (:meth:`track_twin.core.track.Track.rail_seat_load`; the velocities by
  central differences of the superposed displacements: linear, so the train's load is the
  superposition of each axle's).  Each sample at
``sample_rate_hz`` is the mean of the response over its sample period (an integrating
acquisition, also its anti-alias filter), so the rate must divide the passage's step rate.

Time 0 of the result is the instant the leading axle is at the passage's start
(``passage.start_x_m``), where the train-event detector is taken to be.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..core.errors import InputError

__all__ = ["PREDICTED_QUANTITIES", "sensor_response", "train_signal"]

#: The quantities the single-axle passage can predict: every quantity of a sensor table
#: (:data:`track_twin.field.sensors.QUANTITIES`).
PREDICTED_QUANTITIES = ("sleeper_displacement", "rail_displacement", "rail_seat_load", "acceleration")


def train_signal(single: np.ndarray, dt_s: float, speed_m_s: float, axle_position_m) -> np.ndarray:
    """A whole train's sleeper displacements (nt', ns) from the single-axle ones ``single`` (nt, ns).

    Each axle's response is the single one delayed by its distance over the speed (linear
    interpolation at the passage step ``dt_s``); before and after the single passage the axle is
    more than 20 m from every sensor (the far field, < 1e-9 of the peak) and contributes 0.
    """
    single = np.asarray(single, dtype=float)
    nt, ns = single.shape
    delays = np.asarray(axle_position_m, dtype=float) / float(speed_m_s)
    n_total = nt + int(math.ceil(delays[-1] / dt_s)) + 1
    t = np.arange(n_total) * dt_s
    t_single = np.arange(nt) * dt_s
    out = np.zeros((n_total, ns))
    for d in delays:
        for j in range(ns):
            out[:, j] += np.interp(t - d, t_single, single[:, j], left=0.0, right=0.0)
    return out


def sensor_response(
    scenario,
    level_m: np.ndarray,
    speed_m_s: float,
    axle_position_m,
    sensor_x_m,
    quantities,
    sample_rate_hz: float,
) -> np.ndarray:
    """Noise-free samples (n_sensors, n) of the sensors during one train passage.

    Parameters
    ----------
    scenario : :class:`track_twin.scenario.assemble.Scenario`
        Track, vehicle (one axle) and passage settings; its ``run(level)`` runs the passage.
    level_m : array, the rail level on the scenario profile's grid, m, positive up
    speed_m_s : train speed, m/s
    axle_position_m : each axle's distance behind the leading one, m
    sensor_x_m : model x of each sensor's sleeper, m
    quantities : each sensor's quantity, one of :data:`PREDICTED_QUANTITIES`
    sample_rate_hz : sensor rate, Hz; must divide 1 / ``integration.dt_s``

    Returns
    -------
    ndarray (n_sensors, n)
        Per sensor: sleeper or rail displacement (m, down), rail-seat load (N, compression
        positive) or sleeper acceleration (m/s², down).
    """
    quantities = list(quantities)
    bad = [q for q in quantities if q not in PREDICTED_QUANTITIES]
    if bad:
        raise InputError(
            f"the twin cannot predict {bad[0]} sensors (it predicts {', '.join(PREDICTED_QUANTITIES)})"
        )
    dt_s = scenario.integration.dt_s
    decim_f = 1.0 / (sample_rate_hz * dt_s)
    decim = int(round(decim_f))
    if decim < 1 or abs(decim_f - decim) > 1e-9:
        raise InputError(
            f"sensor rate {sample_rate_hz:g} Hz does not divide the passage's {1 / dt_s:g} Hz step rate"
        )
    xs = np.asarray(sensor_x_m, dtype=float)
    uniq = sorted(set(float(x) for x in xs))
    scn = dataclasses.replace(
        scenario, passage=scenario.passage.replace(speed_m_s=float(speed_m_s), monitor_x_m=tuple(uniq))
    )
    res = scn.run(np.asarray(level_m, dtype=float))
    if not res.success:
        raise InputError(f"passage for the sensor prediction failed: {res.message}")
    sleepers = list(res.monitor_sleepers)
    track = scn.track
    cols = [sleepers.index(int(np.argmin(np.abs(track.sleeper_x_m - x)))) for x in xs]
    sig = train_signal(res.monitor_deflection_m[:, cols], res.dt_s, speed_m_s, axle_position_m)
    keep = sig.shape[0] - sig.shape[0] % decim  # whole sample periods only
    sig = sig[:keep]
    rail = None
    if any(q in ("rail_displacement", "rail_seat_load") for q in quantities):
        rail = train_signal(res.monitor_rail_deflection_m[:, cols], res.dt_s, speed_m_s, axle_position_m)[:keep]
    cfg = track.config
    fine = np.empty_like(sig)
    for j, q in enumerate(quantities):
        if q == "sleeper_displacement":
            fine[:, j] = sig[:, j]
        elif q == "rail_displacement":
            fine[:, j] = rail[:, j]
        elif q == "rail_seat_load":
            pad = rail[:, j] - sig[:, j]  # the pad's compression, m
            fine[:, j] = cfg.pad_stiffness_n_per_m * pad + cfg.pad_damping_ns_per_m * np.gradient(pad, res.dt_s)
        else:
            a = np.zeros(sig.shape[0])
            a[1:-1] = (sig[2:, j] - 2.0 * sig[1:-1, j] + sig[:-2, j]) / res.dt_s**2
            fine[:, j] = a
    return fine.reshape(-1, decim, fine.shape[1]).mean(axis=1).T
