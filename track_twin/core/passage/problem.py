"""The prepared problem of a passage: matrices, wheel paths and start state, and the run-in.

:func:`prepare` turns a track, a vehicle (or prescribed forces) and the wheels' positions at
every step into the :class:`Problem` both stepping loops consume; the start state comes from
:mod:`.start`, or from a :func:`run_in` that brings the track to its steady moving state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..integrator import IntegrationConfig, hht_coefficients
from ..track import Track
from . import kernel
from .config import ConstantLoads
from .factors import StepFactors, dof_period, step_factors
from .numpy_loop import run_numpy
from .start import ahead_taper, behind_taper, moving_start, ramp, static_start, vehicle_follower, vehicle_on

__all__ = ["Problem", "prepare", "run_in", "monitor_sleepers"]


@dataclass
class Problem:
    track: Track
    n: int
    bw: int
    K_ab: np.ndarray
    C_ab: np.ndarray
    A_t: sp.csr_matrix  # effective matrix of the acceleration form
    U_ab: np.ndarray  # Cholesky factor of A_t, upper banded
    nv: int
    Avinv: np.ndarray
    Kv: np.ndarray
    Cv: np.ndarray
    gv: np.ndarray
    wheel_dof: np.ndarray
    edof: np.ndarray  # (nt, nw, 4) int32
    shp: np.ndarray  # (nt, nw, 4)
    eta: np.ndarray  # (nt, nw)
    gloc: np.ndarray  # (nt, nw) local flexibility of the loaded element (m/N)
    Fpresc: np.ndarray  # (nt, nw)
    CH: float
    alpha: float
    beta: float
    gamma: float
    dt: float
    tol: float
    maxit: int
    mon_dof: np.ndarray
    # state at t = 0
    u0: np.ndarray
    q0: np.ndarray
    F0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    qd0: np.ndarray
    qdd0: np.ndarray
    win_lo: np.ndarray | None = None
    cols: np.ndarray | None = None
    shared: StepFactors | None = None  # factors shared with the run-in (same track, dt, alpha)
    envelopes: bool = True  # record the per-sleeper and per-node envelopes (not in a run-in)

    @property
    def nsteps(self) -> int:
        return self.edof.shape[0] - 1

    @property
    def nw(self) -> int:
        return self.edof.shape[1]



def prepare(
    track: Track,
    vehicle,
    wheel_x: np.ndarray,
    eta: np.ndarray,
    forces: np.ndarray | None,
    integration: IntegrationConfig,
    CH: float,
    monitor_x: tuple[float, ...],
    run_in_m: float = 0.0,
    shared: StepFactors | None = None,
) -> Problem:
    edof, shp = track.interpolation(wheel_x)
    gloc = track.local_flexibility(track.locate(wheel_x)[1])
    alpha = integration.alpha
    beta, gamma = hht_coefficients(alpha)
    dt = integration.dt_s
    nv = vehicle.M.shape[0] if forces is None else 0
    if nv:
        Mv, Cv, Kv = (np.asarray(m, dtype=float) for m in (vehicle.M, vehicle.C, vehicle.K))
        Av = Mv + (1 + alpha) * gamma * dt * Cv + (1 + alpha) * beta * dt * dt * Kv
        Avinv = np.linalg.inv(Av)
        gv = np.asarray(vehicle.gravity_n, dtype=float)
        wheel_dof = np.asarray(vehicle.wheel_dofs, dtype=np.int32)
        u0, q0, F0 = static_start(track, vehicle, CH, edof[0], shp[0], eta[0], gloc[0])
        Fpresc = np.zeros((1, edof.shape[1]))
        # the suspended DOFs follow the wheels quasi-statically (see start.moving_start)
        vehicle_at = vehicle_follower(track, vehicle, CH, F0, eta[0])
    else:
        Avinv = Kv = Cv = np.zeros((1, 1))
        gv = np.zeros(1)
        wheel_dof = np.zeros(max(edof.shape[1], 1), dtype=np.int32)
        Fpresc = np.ascontiguousarray(forces, dtype=float)
        F0 = Fpresc[0].copy()
        u0 = track.solve_static(track.load_vector(wheel_x[0], F0))
        q0 = np.zeros(0)
        vehicle_at = None
    mon_sleepers = monitor_sleepers(track, monitor_x)
    if shared is None:
        shared = step_factors(track, dt, alpha)
    start = None
    if run_in_m > 0:
        # the run-in depends on the loads, their positions, the speed and the step only (not
        # on the irregularity): successive passages of a prediction reuse it
        key = (run_in_m, wheel_x[0].tobytes(), wheel_x[1].tobytes(), F0.tobytes())
        if key not in shared.run_ins:
            shared.run_ins[key] = run_in(track, wheel_x, dt, F0, integration, run_in_m, shared)
        start = shared.run_ins[key]
    if start is None:
        v0, a0, qd0, qdd0 = moving_start(track, wheel_x, dt, F0, vehicle_at, q0.size)
    else:
        u0, v0, a0, w_end = start
        qd0, qdd0 = np.zeros(q0.size), np.zeros(q0.size)
        if nv:
            q0, qd0, qdd0 = vehicle_on(vehicle, CH, F0, eta[0], w_end, dt)
    P = Problem(
        track=track, n=track.n_dof, bw=track.half_bandwidth,
        K_ab=shared.K_ab, C_ab=shared.C_ab, A_t=shared.A_t, U_ab=shared.U_ab,
        shared=shared,
        nv=nv, Avinv=Avinv, Kv=Kv, Cv=Cv, gv=gv, wheel_dof=wheel_dof,
        edof=np.ascontiguousarray(edof, dtype=np.int32), shp=np.ascontiguousarray(shp),
        eta=np.ascontiguousarray(eta, dtype=float), gloc=np.ascontiguousarray(gloc),
        Fpresc=Fpresc, CH=float(CH),
        alpha=alpha, beta=beta, gamma=gamma, dt=dt,
        tol=integration.newton_tolerance_n, maxit=integration.newton_max_iterations,
        # the monitored sleepers' DOFs, then the rail's vertical DOF above each (its rail seat):
        # the histories a wayside sensor reads (sleeper and rail displacement, pad load)
        # (a rail DOF fixed by a pinned end is recorded as its sleeper's and zeroed by the run)
        mon_dof=np.concatenate([track.sleeper_dof[mon_sleepers], np.where(
            track.rail_w[track.sleeper_node[mon_sleepers]] >= 0, track.rail_w[track.sleeper_node[mon_sleepers]],
            track.sleeper_dof[mon_sleepers])]).astype(np.int32),
        u0=u0, q0=q0, F0=F0, v0=v0, a0=a0, qd0=qd0, qdd0=qdd0,
    )
    return P


_RAMP_FRAC = 0.7  # share of the run-in over which the loads are ramped in


def run_in(track: Track, wheel_x, dt, F0, integration, run_in_m, shared):
    r"""Steady moving state of the track under the loads F0 at the start positions.

    The track is periodic bay by bay, so the state with the loads at :math:`x_0` is the state
    with the loads at :math:`x_0 + m a`, shifted back by m bays.  The loads run in from
    :math:`x_0 + m a - R` to :math:`x_0 + m a` (R = ``run_in_m``), ramped in with a half cosine
    over the first 70 % of the way and constant after, in the interior of the model; the final
    state (u, v, a) is mapped back node by node and sleeper by sleeper (outside: zero).  The
    passage then starts without the transient a start from rest, or from the static bowl, sets
    off (which would distort d at the start of the section and send waves to the ends).

    Returns ``(u, v, a, w_end)`` — ``w_end`` the rail deflection under each wheel over the last
    three steps (3, nw) — or None when the model has no room for the run-in.
    """
    speed = (wheel_x[1, 0] - wheel_x[0, 0]) / dt if wheel_x.shape[0] > 1 else 0.0
    period = dof_period(track)
    if speed <= 0 or not period:
        return None
    a = track.config.sleeper_spacing_m
    length = track.node_x_m[-1]
    x0 = wheel_x[0]
    # run in as far from both ends as the model allows (centred), so that what the run-in
    # sends towards the ends comes back weakest; at least `margin` from each end
    margin = 10.0
    lo = x0.min() - run_in_m  # leftmost load position of the run-in, before the shift
    hi = x0.max()
    m = int(np.floor(((length - hi) - lo) / 2 / a))
    m = max(m, int(np.ceil((margin - lo) / a)), 0)
    if hi + m * a > length - margin or lo + m * a < margin:
        return None
    nsteps = max(int(round(run_in_m / (speed * dt))), 2)
    s = np.arange(nsteps + 1) * speed * dt
    xs = x0[None, :] + m * a - s[::-1, None]
    forces = F0[None, :] * ramp(s, _RAMP_FRAC * run_in_m)[:, None]
    P = prepare(track, ConstantLoads(np.maximum(F0, 0.0)), xs, np.zeros_like(xs), forces,
                 integration, 0.0, (), run_in_m=0.0, shared=shared)
    P.envelopes = False
    out = kernel.run(P) if kernel.available() else run_numpy(P)
    st = out["state"]
    shift = m * track.config.elements_per_bay
    back = []
    for vec in (st["u"], st["v"], st["a"]):
        dst = np.zeros(track.n_dof)
        for dof_map, step in ((track.rail_w, shift), (track.rail_theta, shift),
                              (track.sleeper_dof, m), (track.ballast_dof, m)):
            src = np.arange(dof_map.size) + step
            ok = (src < dof_map.size) & (dof_map >= 0)
            ok[ok] &= dof_map[src[ok]] >= 0
            dst[dof_map[ok]] = vec[dof_map[src[ok]]]
        back.append(dst)
    # Far behind the last wheel the run-in's own start-up is still in the field (it began R
    # behind); fade it out between 6 and 9 m behind, where the steady bowl is below 1e-4 of
    # its peak (e^(-beta x), 1/beta ~ 0.85 m), so that no remnant of it reaches the ends.
    fade = behind_taper(track, x0.min(), 6.0, 9.0) * ahead_taper(track, x0.max(), 6.0, 9.0)
    return back[0] * fade, back[1] * fade, back[2] * fade, out["w_hist"][-3:]


def monitor_sleepers(track: Track, monitor_x) -> np.ndarray:
    """Indices of the sleepers nearest to ``monitor_x`` (m); raises for positions off the rail."""
    x = np.asarray(monitor_x, dtype=float)
    if x.size == 0:
        return np.zeros(0, dtype=int)
    track.locate(x)  # raises for positions off the rail
    return np.argmin(np.abs(track.sleeper_x_m[None, :] - x[:, None]), axis=1)

