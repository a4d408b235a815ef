r"""The start state of a passage: the static pose of vehicle and track, the moving start.

The vehicle's suspended DOFs are always placed by :func:`track_twin.core.vehicles.static_state`
(static balance with the wheels held where the contact puts them); this module finds where
that is — on the static rail line (:func:`static_start`, :func:`vehicle_follower`) or on the
steady moving rail line a run-in leaves (:func:`vehicle_on`) — and the velocities of a start
in the travelling static bowl (:func:`moving_start`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..track import Track
from ..vehicles import static_state

__all__ = ["static_start", "vehicle_on", "vehicle_follower", "moving_start", "ahead_taper",
           "behind_taper", "ramp"]


def static_start(track: Track, vehicle, CH: float, edof0, shp0, eta0, g0):
    """Static equilibrium of vehicle and track at t = 0 (Newton on the condensed system).

    Returns ``(u, q, F)``: track displacements (m), vehicle DOFs (m, rad) and contact forces
    (N) of the balanced pose.
    """
    nw = edof0.shape[0]
    nv = vehicle.M.shape[0]
    Fs = np.asarray(vehicle.static_wheel_loads_n, dtype=float)
    # static flexibility of the track at the contact points: T = N^T K^-1 N
    Nmat = np.zeros((track.n_dof, nw))
    for k in range(nw):
        np.add.at(Nmat[:, k], edof0[k], shp0[k])
    Z = track.solve_static(Nmat)
    T = Nmat.T @ Z + np.diag(g0)  # rail deflection under the wheels per unit force
    if nv == 0:
        return Z @ Fs, np.zeros(0), Fs.copy()
    E = np.zeros((nv, nw))
    E[list(vehicle.wheel_dofs), np.arange(nw)] = 1.0
    Kv, g = np.asarray(vehicle.K, float), np.asarray(vehicle.gravity_n, float)
    # initial guess: static wheel loads, wheels at the matching compression
    F = Fs.copy()
    q = static_state(vehicle, (F / CH) ** (2.0 / 3.0) + T @ F - eta0).u_m
    for _ in range(50):
        delta = E.T @ q - T @ F + eta0
        dp = np.maximum(delta, 0.0)
        R = np.concatenate([Kv @ q + E @ F - g, F - CH * dp**1.5])
        kc = 1.5 * CH * np.sqrt(dp)
        J = np.block([[Kv, E], [-kc[:, None] * E.T, np.eye(nw) + kc[:, None] * T]])
        step = np.linalg.solve(J, -R)
        q += step[:nv]
        F += step[nv:]
        if np.max(np.abs(step[nv:])) < 1e-9 * max(1.0, np.max(Fs)):
            break
    else:
        raise InputError("no static equilibrium of the vehicle on the track at the start position")
    if np.any(F <= 0):
        raise InputError("a wheel is not in contact at the start position (static equilibrium)")
    return Z @ F, q, F


def vehicle_on(vehicle, CH, F0, eta0, w_end, dt):
    """Vehicle state on the steady moving rail line: wheels at the Hertz compression of F0
    above the rail under them (velocity and acceleration from the run-in's last three steps),
    the suspended DOFs in static balance with the wheels and at rest.

    The suspended DOFs are at rest because the wheels' motion on the steady rail line is the
    sleeper-passing vibration (167 Hz at 360 km/h), which the suspension does not pass on to
    the bogie and body (giving them the wheels' velocity would set the 3.8 Hz bounce going).
    """
    wheels = list(vehicle.wheel_dofs)
    w2, w1, w0 = w_end
    n = np.asarray(vehicle.K).shape[0]
    q = static_state(vehicle, (F0 / CH) ** (2.0 / 3.0) + w0 - eta0).u_m
    qd, qdd = np.zeros(n), np.zeros(n)
    qd[wheels] = (3 * w0 - 4 * w1 + w2) / (2 * dt)
    qdd[wheels] = (w0 - 2 * w1 + w2) / dt**2
    return q, qd, qdd


def vehicle_follower(track: Track, vehicle, CH: float, F0: np.ndarray, eta0: np.ndarray):
    """q(x): the vehicle's static state with its wheels on the static rail line of loads F0
    placed at wheel positions x (each wheel at the Hertz compression of F0)."""
    delta0 = (F0 / CH) ** (2.0 / 3.0)

    def at(x: np.ndarray) -> np.ndarray:
        u = track.solve_static(track.load_vector(x, F0))
        dofs, w = track.interpolation(x)
        under = np.sum(w * u[dofs], axis=-1) + track.local_flexibility(track.locate(x)[1]) * F0
        return static_state(vehicle, delta0 + under - eta0).u_m

    return at


def moving_start(track: Track, wheel_x: np.ndarray, dt: float, F0: np.ndarray, vehicle_at, nv: int):
    r"""Velocities and accelerations of a passage that starts in the *moving* static state.

    The static deflection bowl travels with the loads: :math:`u(t) = u_s(x_0 + Vt)` gives
    :math:`\dot u = V u_s'`, :math:`\ddot u = V^2 u_s''` (central differences over
    ±1 mm of load position), and the vehicle follows the rail line under its wheels likewise.
    Starting at rest instead would give each wheel a vertical velocity mismatch of
    V × (slope of the rail line under it) — a jolt proportional to the speed.  The forces are
    held at F0 (the track's initial state depends on the positions and F0 only, so the track
    response to a force history starts from the same state as the coupled passage).
    """
    n = track.n_dof
    speed = (wheel_x[1, 0] - wheel_x[0, 0]) / dt if wheel_x.shape[0] > 1 else 0.0
    h = 1e-3
    x0 = wheel_x[0]
    length = track.node_x_m[-1]
    if speed == 0.0 or x0.min() - h < 0 or x0.max() + h > length:
        return np.zeros(n), np.zeros(n), np.zeros(nv), np.zeros(nv)

    def u_at(x):
        return track.solve_static(track.load_vector(x, F0))

    um, u0, up = u_at(x0 - h), u_at(x0), u_at(x0 + h)
    v0 = speed * (up - um) / (2 * h)
    a0 = speed**2 * (up - 2 * u0 + um) / h**2
    if vehicle_at is None or nv == 0:
        return v0, a0, np.zeros(nv), np.zeros(nv)
    qm, q0, qp = vehicle_at(x0 - h), vehicle_at(x0), vehicle_at(x0 + h)
    return v0, a0, speed * (qp - qm) / (2 * h), speed**2 * (qp - 2 * q0 + qm) / h**2


def ahead_taper(track: Track, x_first: float, d0: float, d1: float) -> np.ndarray:
    """Per DOF: 1 up to d0 ahead of x_first, half-cosine to 0 at d1 ahead, 0 further on."""
    return _distance_taper(track, track.node_x_m - x_first, d0, d1)


def behind_taper(track: Track, x_last: float, d0: float, d1: float) -> np.ndarray:
    """Per DOF: 1 up to d0 behind x_last, half-cosine to 0 at d1 behind, 0 further back."""
    return _distance_taper(track, x_last - track.node_x_m, d0, d1)


def _distance_taper(track: Track, behind: np.ndarray, d0: float, d1: float) -> np.ndarray:
    node_w = np.where(behind <= d0, 1.0,
                      np.where(behind >= d1, 0.0, 0.5 * (1 + np.cos(np.pi * (behind - d0) / (d1 - d0)))))
    fade = np.ones(track.n_dof)
    for dof_map, nodes in ((track.rail_w, slice(None)), (track.rail_theta, slice(None)),
                           (track.sleeper_dof, track.sleeper_node), (track.ballast_dof, track.sleeper_node)):
        w = node_w[nodes]
        ok = dof_map >= 0
        fade[dof_map[ok]] = w[ok]
    return fade


def ramp(s: np.ndarray, lead_in: float) -> np.ndarray:
    """1 - half cosine from 0 at s = 0 to 1 at s = ``lead_in`` (m), 1 beyond."""
    if lead_in <= 0:
        return np.ones_like(s)
    return np.where(s >= lead_in, 1.0, 0.5 * (1 - np.cos(np.pi * np.clip(s, 0, None) / lead_in)))
