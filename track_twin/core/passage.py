r"""Vehicle/track passage: HHT-α integration of the track with moving wheels and Hertz contact.

One stepping loop serves every vehicle model, from the moving force (prescribed wheel loads,
no vehicle DOFs) to a full train of half-vehicles, and also the *track response* to a given
contact-force history (the identity the ROS graph relies on: the track is linear, so its
response to the forces a coupled passage found equals the coupled solution's track response).

Per step :math:`n \to n+1` (acceleration form, see :mod:`track_twin.core.integrator`):

1. track predictor — :math:`A_t a^* = -\alpha f_n - C[(1+\alpha)\tilde v - \alpha v_n]
   - K[(1+\alpha)\tilde u - \alpha u_n]` with :math:`\tilde u, \tilde v` the Newmark predictors
   and :math:`A_t = M + (1+\alpha)\gamma\Delta t C + (1+\alpha)\beta\Delta t^2 K` (banded
   Cholesky, factored once);
2. vehicle predictor, likewise with :math:`A_v` (dense, inverted once);
3. contact — with :math:`N_k` the rail interpolation at wheel :math:`k` (the Timoshenko shape
   functions, so the contact point is interpolated on the element), the compression is affine in
   the unknown forces, :math:`\delta = \delta^* - G F`,
   :math:`G = (1+\alpha)\beta\Delta t^2 [A_v^{-1}|_{ww} + N^T A_t^{-1} N]`, and
   :math:`F_k = C_H \max(\delta_k, 0)^{3/2}` is solved by Newton to ``newton_tolerance_n``
   (contact loss and re-contact are the ``max``); non-convergence stops the run with a status;
4. correction — :math:`a = a^* + (1+\alpha) A_t^{-1}\sum_k N_k F_k` using columns of
   :math:`A_t^{-1}` precomputed over a window outside which they are below
   ``1e-16`` of their peak (they decay over a few element lengths), then Newmark updates.

The passage starts without a jolt: the wheel loads are the static wheel loads of the vehicle
(static equilibrium of vehicle and track), and the track is in its *steady moving state* under
them — found by a run-in of ``run_in_m`` over an interior stretch of the bay-periodic track with
the loads ramped in, shifted back to the start by whole bays (:func:`_run_in`) — while the
vehicle rides on the rail line under its wheels.  Starting at rest instead sends a transient
through the section (+11 % on d at the first sleepers at 360 km/h, waves to the ends and back).
The irregularity is ramped in with a half cosine over ``lead_in_m`` so that the wheels start
on level rail.

The loop exists twice, line for line: :func:`_run_numpy` (numpy/scipy, exact solves, the
reference) and the C kernel ``_kernel.c`` (used when built); ``tests/core/test_passage.py``
holds them together.
"""

from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded

from .errors import ConfigError, InputError
from .integrator import IntegrationConfig, hht_coefficients
from .params import Config, param
from .track import Track

__all__ = [
    "PassageConfig",
    "VehicleLike",
    "MovingForces",
    "PassageResult",
    "run_passage",
    "track_response",
    "kernel_available",
]


@dataclass(frozen=True)
class PassageConfig(Config):
    """Passage parameters: speed, travelled span, irregularity lead-in, monitored points."""

    SECTION = "passage"

    speed_m_s: float = param(100.0, unit="m/s", doc="vehicle speed (100 m/s = 360 km/h)", gt=0.0, le=250.0)
    start_x_m: float = param(10.0, unit="m", doc="position of the last wheel at t = 0", ge=0.0)
    end_x_m: float = param(80.0, unit="m", doc="position of the leading wheel at the end", gt=0.0)
    lead_in_m: float = param(
        3.0, unit="m", doc="distance over which the irregularity is ramped in (half cosine)", ge=0.0
    )
    monitor_x_m: tuple[float, ...] = param(
        (45.0,), unit="m", doc="sleepers (nearest to these positions) whose history is recorded", ge=0.0
    )
    run_in_m: float = param(
        10.0, unit="m",
        doc="length of the run-in that brings the track to its steady moving state before t = 0 "
        "(0: start from the travelling static bowl)", ge=0.0,
    )

    def validate(self) -> None:
        if self.end_x_m <= self.start_x_m:
            raise ConfigError(
                f"`passage.end_x_m` ({self.end_x_m:g} m) must be beyond `passage.start_x_m` "
                f"({self.start_x_m:g} m)"
            )


class VehicleLike(Protocol):
    """What the passage needs of a vehicle model (see :mod:`track_twin.core.vehicles`)."""

    name: str
    M: np.ndarray  # (nv, nv)
    C: np.ndarray
    K: np.ndarray
    wheel_dofs: tuple[int, ...]  # (nw,)
    wheel_offsets_m: np.ndarray  # (nw,) relative to the leading wheel, <= 0
    gravity_n: np.ndarray  # (nv,) positive down
    static_wheel_loads_n: np.ndarray  # (nw,)


@dataclass(frozen=True)
class MovingForces:
    """The moving-force model: constant loads (N, down) at fixed offsets, no vehicle DOFs."""

    static_wheel_loads_n: np.ndarray
    wheel_offsets_m: np.ndarray = field(default_factory=lambda: np.zeros(1))
    name: str = "moving-force"

    def __post_init__(self):
        p = np.atleast_1d(np.asarray(self.static_wheel_loads_n, dtype=float))
        o = np.broadcast_to(np.atleast_1d(np.asarray(self.wheel_offsets_m, dtype=float)), p.shape)
        if not np.all(np.isfinite(p)) or np.any(p < 0):
            raise ConfigError("moving-force loads must be finite and >= 0 N")
        object.__setattr__(self, "static_wheel_loads_n", p)
        object.__setattr__(self, "wheel_offsets_m", np.array(o))

    M = C = K = np.zeros((0, 0))
    gravity_n = np.zeros(0)
    wheel_dofs: tuple[int, ...] = ()


@dataclass
class PassageResult:
    """Result of a passage.  Arrays over time have ``steps + 1`` rows; forces positive
    compressive, displacements positive down.

    Attributes
    ----------
    time_s : (nt,)
    wheel_x_m : (nt, nw) wheel positions along the rail (m)
    contact_force_n : (nt, nw) wheel–rail forces (N); for a moving force, the applied loads
    rail_deflection_under_wheel_m : (nt, nw)
    vehicle_state_m : (nt, nv) vehicle DOFs (m or rad, positive down / nose down)
    sleeper_x_m, sleeper_deflection_max_m (the Guérin d), sleeper_deflection_min_m,
    ballast_compression_max_m, rail_seat_load_max_n, rail_seat_load_min_n : (ns,)
    node_x_m, rail_deflection_max_m, rail_deflection_min_m : (nn,)
    monitor_sleepers : (nm,) sleeper indices, monitor_deflection_m : (nt, nm)
    success, message : the integration status (Newton non-convergence is reported here)
    """

    vehicle: str
    speed_m_s: float
    dt_s: float
    time_s: np.ndarray
    wheel_x_m: np.ndarray
    contact_force_n: np.ndarray
    rail_deflection_under_wheel_m: np.ndarray
    vehicle_state_m: np.ndarray
    static_wheel_loads_n: np.ndarray
    sleeper_x_m: np.ndarray
    sleeper_deflection_max_m: np.ndarray
    sleeper_deflection_min_m: np.ndarray
    ballast_compression_max_m: np.ndarray
    rail_seat_load_max_n: np.ndarray
    rail_seat_load_min_n: np.ndarray
    node_x_m: np.ndarray
    rail_deflection_max_m: np.ndarray
    rail_deflection_min_m: np.ndarray
    monitor_sleepers: np.ndarray
    monitor_deflection_m: np.ndarray
    success: bool
    message: str
    steps: int
    newton_iterations_mean: float
    newton_iterations_max: int
    backend: str
    wall_time_s: float
    final_state: dict = field(repr=False, default_factory=dict)

    @property
    def contact_loss_s(self) -> np.ndarray:
        """Time each wheel spent out of contact (s)."""
        return np.sum(self.contact_force_n <= 0.0, axis=0) * self.dt_s

    @property
    def dynamic_amplification(self) -> float:
        """max contact force / static wheel load, over all wheels."""
        return float(np.max(self.contact_force_n / self.static_wheel_loads_n[None, :]))

    def summary(self) -> dict[str, Any]:
        """The scalar results (the CLI's JSON)."""
        return {
            "vehicle": self.vehicle,
            "speed_m_s": self.speed_m_s,
            "speed_kmh": self.speed_m_s * 3.6,
            "dt_s": self.dt_s,
            "steps": self.steps,
            "success": self.success,
            "status": self.message,
            "wheels": int(self.contact_force_n.shape[1]),
            "static_wheel_load_n": self.static_wheel_loads_n,
            "max_contact_force_n": float(np.max(self.contact_force_n)),
            "min_contact_force_n": float(np.min(self.contact_force_n)),
            "dynamic_amplification": self.dynamic_amplification,
            "contact_loss_s": float(np.max(self.contact_loss_s)),
            "max_sleeper_deflection_m": float(np.max(self.sleeper_deflection_max_m)),
            "max_ballast_compression_m": float(np.max(self.ballast_compression_max_m)),
            "max_rail_seat_load_n": float(np.max(self.rail_seat_load_max_n)),
            "max_rail_deflection_m": float(np.max(self.rail_deflection_max_m)),
            "newton_iterations_mean": self.newton_iterations_mean,
            "newton_iterations_max": self.newton_iterations_max,
            "backend": self.backend,
            "wall_time_s": self.wall_time_s,
        }


# --------------------------------------------------------------------------------------------
# problem set-up shared by both backends
# --------------------------------------------------------------------------------------------


@dataclass
class _Problem:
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
    shared: dict | None = None  # factors shared with the run-in (same track, dt, alpha)
    envelopes: bool = True  # record the per-sleeper and per-node envelopes (not in a run-in)

    @property
    def nsteps(self) -> int:
        return self.edof.shape[0] - 1

    @property
    def nw(self) -> int:
        return self.edof.shape[1]


def _effective_matrix(track: Track, dt: float, alpha: float) -> sp.csr_matrix:
    """A_t = M + (1 + α) γ dt C + (1 + α) β dt² K."""
    beta, gamma = hht_coefficients(alpha)
    return (track.M + (1 + alpha) * gamma * dt * track.C + (1 + alpha) * beta * dt * dt * track.K).tocsr()


def _inverse_columns(track: Track, U_ab: np.ndarray, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Columns of A_t^-1 for ``dofs``, each stored over a window of W rows.

    The window half-width is measured on the column of a DOF in the middle of the model: the
    rows beyond it are below 1e-16 of the column's peak (the columns decay exponentially over a
    few element lengths), plus one bay of margin.
    """
    n = track.n_dof
    mid = track.rail_w[len(track.rail_w) // 2]
    e = np.zeros(n)
    e[mid] = 1.0
    col = cho_solve_banded((U_ab, False), e)
    big = np.flatnonzero(np.abs(col) > 1e-16 * np.max(np.abs(col)))
    dofs_per_bay = 2 * track.config.elements_per_bay + 2
    half = int(max(mid - big[0], big[-1] - mid)) + dofs_per_bay
    W = min(2 * half + 1, n)
    win_lo = np.clip(np.arange(n) - half, 0, n - W).astype(np.int32)
    cols = np.zeros((n, W))
    dofs = np.unique(dofs)
    # The track is periodic bay by bay: away from the ends (further than the window, where the
    # end effects are below the same 1e-16), the column of a DOF is the column of the DOF one
    # period earlier, shifted by one period — identical in window coordinates.  Solve for a
    # reference period in the middle and for the DOFs near the ends only.
    period = _dof_period(track)
    if period and n > 4 * half + 4 * period:
        ref0 = mid - mid % period  # reference period [ref0, ref0 + period)
        interior = (dofs >= 2 * half + period) & (dofs < n - 2 * half - period)
        ref = np.arange(ref0, ref0 + period)
        solve = np.union1d(dofs[~interior], ref)
    else:
        interior = np.zeros(dofs.size, dtype=bool)
        solve = dofs
    _solve_columns(U_ab, solve, win_lo, W, cols)
    if np.any(interior):
        d = dofs[interior]
        cols[d] = cols[ref0 + (d - ref0) % period]
    return win_lo, cols, W


def _columns_for(cache: dict, track: Track, U_ab: np.ndarray, dofs: np.ndarray):
    """Windowed columns of A_t^-1 covering ``dofs``, kept in ``cache`` and extended on demand
    (the run-in and the passage share them)."""
    if "cols" not in cache:
        cache["cols"] = _inverse_columns(track, U_ab, dofs)
        cache["cols_have"] = np.zeros(track.n_dof, dtype=bool)
        cache["cols_have"][dofs] = True
        return cache["cols"]
    win_lo, cols, W = cache["cols"]
    missing = dofs[~cache["cols_have"][dofs]]
    if missing.size:
        _, more, _ = _inverse_columns(track, U_ab, missing)
        cols[missing] = more[missing]
        cache["cols_have"][missing] = True
    return win_lo, cols, W


def _dof_period(track: Track) -> int:
    """Number of DOFs per bay if the DOF pattern is bay-periodic in the interior, else 0."""
    w = track.rail_w[track.sleeper_node[1:-1]]
    steps = np.diff(w)
    return int(steps[0]) if steps.size and np.all(steps == steps[0]) else 0


def _solve_columns(U_ab, dofs, win_lo, W, cols) -> None:
    n = U_ab.shape[1]
    for start in range(0, dofs.size, 512):
        block = dofs[start : start + 512]
        rhs = np.zeros((n, block.size))
        rhs[block, np.arange(block.size)] = 1.0
        sol = cho_solve_banded((U_ab, False), rhs)
        for j, d in enumerate(block):
            cols[d] = sol[win_lo[d] : win_lo[d] + W, j]


def _static_state(track: Track, vehicle, CH: float, edof0, shp0, eta0, g0):
    """Static equilibrium of vehicle and track at t = 0 (Newton on the condensed system)."""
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
    q = np.zeros(nv)
    wheels = list(vehicle.wheel_dofs)
    free = [i for i in range(nv) if i not in wheels]
    q[wheels] = (F / CH) ** (2.0 / 3.0) + T @ F - eta0
    if free:
        q[free] = np.linalg.solve(Kv[np.ix_(free, free)], (g - Kv @ q)[free])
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


def _prepare(
    track: Track,
    vehicle,
    wheel_x: np.ndarray,
    eta: np.ndarray,
    forces: np.ndarray | None,
    integration: IntegrationConfig,
    CH: float,
    monitor_x: tuple[float, ...],
    run_in_m: float = 0.0,
    shared: dict | None = None,
) -> _Problem:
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
        u0, q0, F0 = _static_state(track, vehicle, CH, edof[0], shp[0], eta[0], gloc[0])
        Fpresc = np.zeros((1, edof.shape[1]))
        # the suspended DOFs follow the wheels quasi-statically (see _moving_start)
        vehicle_at = _vehicle_follower(track, vehicle, CH, F0, eta[0])
    else:
        Avinv = Kv = Cv = np.zeros((1, 1))
        gv = np.zeros(1)
        wheel_dof = np.zeros(max(edof.shape[1], 1), dtype=np.int32)
        Fpresc = np.ascontiguousarray(forces, dtype=float)
        F0 = Fpresc[0].copy()
        u0 = track.solve_static(track.load_vector(wheel_x[0], F0))
        q0 = np.zeros(0)
        vehicle_at = None
    mon_sleepers = _monitor_sleepers(track, monitor_x)
    if shared is None:
        shared = _shared_factors(track, dt, alpha)
    start = None
    if run_in_m > 0:
        # the run-in depends on the loads, their positions, the speed and the step only (not
        # on the irregularity): successive passages of a prediction reuse it
        key = ("run_in", run_in_m, wheel_x[0].tobytes(), wheel_x[1].tobytes(), F0.tobytes())
        if key not in shared:
            shared[key] = _run_in(track, wheel_x, dt, F0, integration, run_in_m, shared)
        start = shared[key]
    if start is None:
        v0, a0, qd0, qdd0 = _moving_start(track, wheel_x, dt, F0, vehicle_at, q0.size)
    else:
        u0, v0, a0, w_end = start
        qd0, qdd0 = np.zeros(q0.size), np.zeros(q0.size)
        if nv:
            q0, qd0, qdd0 = _vehicle_on(vehicle, CH, F0, eta[0], w_end, dt)
    P = _Problem(
        track=track, n=track.n_dof, bw=track.half_bandwidth,
        K_ab=shared["K_ab"], C_ab=shared["C_ab"], A_t=shared["A_t"], U_ab=shared["U_ab"],
        shared=shared,
        nv=nv, Avinv=Avinv, Kv=Kv, Cv=Cv, gv=gv, wheel_dof=wheel_dof,
        edof=np.ascontiguousarray(edof, dtype=np.int32), shp=np.ascontiguousarray(shp),
        eta=np.ascontiguousarray(eta, dtype=float), gloc=np.ascontiguousarray(gloc),
        Fpresc=Fpresc, CH=float(CH),
        alpha=alpha, beta=beta, gamma=gamma, dt=dt,
        tol=integration.newton_tolerance_n, maxit=integration.newton_max_iterations,
        mon_dof=track.sleeper_dof[mon_sleepers].astype(np.int32),
        u0=u0, q0=q0, F0=F0, v0=v0, a0=a0, qd0=qd0, qdd0=qdd0,
    )
    return P


_RAMP_FRAC = 0.7  # share of the run-in over which the loads are ramped in


def _run_in(track: Track, wheel_x, dt, F0, integration, run_in_m, shared):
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
    period = _dof_period(track)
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
    forces = F0[None, :] * _ramp(s, _RAMP_FRAC * run_in_m)[:, None]
    P = _prepare(track, MovingForces(np.maximum(F0, 0.0)), xs, np.zeros_like(xs), forces,
                 integration, 0.0, (), run_in_m=0.0, shared=shared)
    P.envelopes = False
    out = _run_c(P) if _KERNEL is not None else _run_numpy(P)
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
    fade = _behind_taper(track, x0.min(), 6.0, 9.0) * _ahead_taper(track, x0.max(), 6.0, 9.0)
    return back[0] * fade, back[1] * fade, back[2] * fade, out["w_hist"][-3:]


def _ahead_taper(track: Track, x_first: float, d0: float, d1: float) -> np.ndarray:
    """Per DOF: 1 up to d0 ahead of x_first, half-cosine to 0 at d1 ahead, 0 further on."""
    return _distance_taper(track, track.node_x_m - x_first, d0, d1)


def _behind_taper(track: Track, x_last: float, d0: float, d1: float) -> np.ndarray:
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


def _vehicle_on(vehicle, CH, F0, eta0, w_end, dt):
    """Vehicle state on the steady moving rail line: wheels at the Hertz compression of F0
    above the rail under them (velocity and acceleration from the run-in's last three steps),
    the suspended DOFs in static balance with the wheels and at rest."""
    Kv, g = np.asarray(vehicle.K, float), np.asarray(vehicle.gravity_n, float)
    wheels = list(vehicle.wheel_dofs)
    free = [i for i in range(Kv.shape[0]) if i not in wheels]
    w2, w1, w0 = w_end
    n = Kv.shape[0]
    q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
    q[wheels] = (F0 / CH) ** (2.0 / 3.0) + w0 - eta0
    qd[wheels] = (3 * w0 - 4 * w1 + w2) / (2 * dt)
    qdd[wheels] = (w0 - 2 * w1 + w2) / dt**2
    if free:
        # in static balance with the wheels, and at rest: the wheels' motion on the steady
        # rail line is the sleeper-passing vibration (167 Hz at 360 km/h), which the
        # suspension does not pass on to the bogie and body (giving them the wheels' velocity
        # would set the 3.8 Hz bounce going)
        q[free] = np.linalg.solve(Kv[np.ix_(free, free)], (g - Kv @ q)[free])
    return q, qd, qdd


def _shared_factors(track: Track, dt: float, alpha: float) -> dict:
    """Factors of the step matrix for (track, dt, α), kept on the track object: every passage
    over the same track with the same step (a prediction's 21, a sweep's) reuses them, and the
    run-in states and inverse columns computed with them."""
    cache = track.__dict__.setdefault("_hht_factors", {})
    key = (float(dt), float(alpha))
    if key not in cache:
        A_t = _effective_matrix(track, dt, alpha)
        cache[key] = {"A_t": A_t, "U_ab": cholesky_banded(track.banded(A_t), lower=False),
                      "K_ab": track.banded(track.K), "C_ab": track.banded(track.C)}
    return cache[key]


def _vehicle_follower(track: Track, vehicle, CH: float, F0: np.ndarray, eta0: np.ndarray):
    """q(x): the vehicle's static state with its wheels on the static rail line of loads F0
    placed at wheel positions x (each wheel at the Hertz compression of F0)."""
    Kv, g = np.asarray(vehicle.K, float), np.asarray(vehicle.gravity_n, float)
    wheels = list(vehicle.wheel_dofs)
    free = [i for i in range(Kv.shape[0]) if i not in wheels]
    delta0 = (F0 / CH) ** (2.0 / 3.0)

    def at(x: np.ndarray) -> np.ndarray:
        u = track.solve_static(track.load_vector(x, F0))
        dofs, w = track.interpolation(x)
        under = np.sum(w * u[dofs], axis=-1) + track.local_flexibility(track.locate(x)[1]) * F0
        q = np.zeros(Kv.shape[0])
        q[wheels] = delta0 + under - eta0
        if free:
            q[free] = np.linalg.solve(Kv[np.ix_(free, free)], (g - Kv @ q)[free])
        return q

    return at


def _moving_start(track: Track, wheel_x: np.ndarray, dt: float, F0: np.ndarray, vehicle_at, nv: int):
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


def _monitor_sleepers(track: Track, monitor_x) -> np.ndarray:
    x = np.asarray(monitor_x, dtype=float)
    if x.size == 0:
        return np.zeros(0, dtype=int)
    track.locate(x)  # raises for positions off the rail
    return np.argmin(np.abs(track.sleeper_x_m[None, :] - x[:, None]), axis=1)


# --------------------------------------------------------------------------------------------
# the stepping loop — numpy reference
# --------------------------------------------------------------------------------------------


def _sym_band_matvec(ab: np.ndarray, x: np.ndarray, bw: int) -> np.ndarray:
    n = x.size
    y = ab[bw] * x
    for k in range(1, bw + 1):
        d = ab[bw - k, k:]  # A[i, i+k]
        y[:-k] += d * x[k:]
        y[k:] += d * x[:-k]
    return y


def _run_numpy(P: _Problem) -> dict:
    track = P.track
    n, nv, nw, al, be, ga, dt = P.n, P.nv, P.nw, P.alpha, P.beta, P.gamma, P.dt
    bdt2, opa = be * dt * dt, 1 + al
    u, v, a = P.u0.copy(), P.v0.copy(), P.a0.copy()
    q, qd, qdd = P.q0.copy(), P.qd0.copy(), P.qdd0.copy()
    F = P.F0.copy()
    nt = P.nsteps + 1
    out = _alloc_out(P)
    status, fail_step, nit_total, nit_max = 0, -1, 0, 0
    Eidx = P.wheel_dof[:nw]

    def solve(rhs):
        return cho_solve_banded((P.U_ab, False), rhs)

    def rec(step, wdisp):
        _record_numpy(P, out, step, u, v, q, F, wdisp)

    rec(0, np.sum(P.shp[0] * u[P.edof[0]], axis=1) + P.gloc[0] * F)
    for step in range(1, nt):
        ed0, ed1, sh0, sh1 = P.edof[step - 1], P.edof[step], P.shp[step - 1], P.shp[step]
        ut = u + dt * v + (0.5 - be) * dt * dt * a
        vt = v + (1 - ga) * dt * a
        r = -_sym_band_matvec(P.K_ab, opa * ut - al * u, P.bw) - _sym_band_matvec(
            P.C_ab, opa * vt - al * v, P.bw
        )
        np.add.at(r, ed0, -al * sh0 * F[:, None])
        astar = solve(r)
        # columns A_t^-1 N_k (exact solves)
        Nmat = np.zeros((n, nw))
        for k in range(nw):
            np.add.at(Nmat[:, k], ed1[k], sh1[k])
        Z = solve(Nmat)
        if nv:
            qt = q + dt * qd + (0.5 - be) * dt * dt * qdd
            qdt = qd + (1 - ga) * dt * qdd
            rv = P.gv - P.Cv @ (opa * qdt - al * qd) - P.Kv @ (opa * qt - al * q)
            rv[Eidx] += al * F
            qs = P.Avinv @ rv
            wstar = np.sum(sh1 * (ut + bdt2 * astar)[ed1], axis=1)
            dstar = (qt + bdt2 * qs)[Eidx] - wstar + P.eta[step]
            G = opa * bdt2 * (Nmat.T @ Z + P.Avinv[np.ix_(Eidx, Eidx)]) + np.diag(P.gloc[step])
            ok = False
            for it in range(1, P.maxit + 1):
                dl = np.maximum(dstar - G @ F, 0.0)
                R = -(F - P.CH * dl**1.5)
                J = 1.5 * P.CH * np.sqrt(dl)[:, None] * G + np.eye(nw)
                dF = np.linalg.solve(J, R)
                F = np.maximum(F + dF, 0.0)
                if np.max(np.abs(dF)) <= P.tol:
                    ok = True
                    break
            nit_total += it
            nit_max = max(nit_max, it)
            if not ok:
                status, fail_step = 1, step
                break
        else:
            F = P.Fpresc[step].copy()
        a = astar + opa * (Z @ F)
        u = ut + bdt2 * a
        v = vt + ga * dt * a
        if nv:
            qdd = qs - opa * (P.Avinv[:, Eidx] @ F)
            q = qt + bdt2 * qdd
            qd = qdt + ga * dt * qdd
        rec(step, np.sum(sh1 * u[ed1], axis=1) + P.gloc[step] * F)
    out.update(status=status, fail_step=fail_step, newton_total=nit_total, newton_max=nit_max)
    out["state"] = {"u": u, "v": v, "a": a, "q": q, "qd": qd, "qdd": qdd, "F": F}
    return out


def _alloc_out(P: _Problem) -> dict:
    track, nt = P.track, P.nsteps + 1
    ns, nn = track.sleeper_x_m.size, track.node_x_m.size
    z = np.zeros
    return {
        "F_hist": z((nt, P.nw)), "w_hist": z((nt, P.nw)), "q_hist": z((nt, P.nv)),
        "mon_hist": z((nt, P.mon_dof.size)),
        "d_max": z(ns), "d_min": z(ns), "bc_max": z(ns), "rs_max": z(ns), "rs_min": z(ns),
        "w_max": z(nn), "w_min": z(nn),
    }


def _record_numpy(P, out, step, u, v, q, F, wdisp):
    track = P.track
    out["F_hist"][step] = F
    out["w_hist"][step] = wdisp
    out["q_hist"][step] = q
    out["mon_hist"][step] = u[P.mon_dof]
    d = track.sleeper_displacement(u)
    bc = track.ballast_compression(u)
    rs = track.rail_seat_load(u, v)
    w = track.rail_deflection(u)
    for key, val, fn in (
        ("d_max", d, np.maximum), ("d_min", d, np.minimum), ("bc_max", bc, np.maximum),
        ("rs_max", rs, np.maximum), ("rs_min", rs, np.minimum),
        ("w_max", w, np.maximum), ("w_min", w, np.minimum),
    ):
        out[key][:] = val if step == 0 else fn(out[key], val)


# --------------------------------------------------------------------------------------------
# the stepping loop — compiled kernel (same algorithm)
# --------------------------------------------------------------------------------------------

_dp = ctypes.POINTER(ctypes.c_double)
_ip = ctypes.POINTER(ctypes.c_int)


class _CProblem(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_int), ("bw", ctypes.c_int), ("Kd", _dp),
        ("cnnz", ctypes.c_int), ("ci", _ip), ("cj", _ip), ("cv", _dp),
        ("m", ctypes.c_int), ("n2", ctypes.c_int),
        ("Lcol1", _dp), ("Lrow1", _dp), ("Dinv1", _dp), ("Lcol2", _dp), ("Lrow2", _dp),
        ("Dinv2", _dp), ("X1", _dp), ("X2", _dp), ("Ls", _dp), ("Dsinv", _dp),
        ("W", ctypes.c_int), ("win_lo", _ip), ("cols", _dp),
        ("nv", ctypes.c_int), ("Avinv", _dp), ("Kv", _dp), ("Cv", _dp), ("gv", _dp),
        ("nw", ctypes.c_int), ("wheel_dof", _ip),
        ("nsteps", ctypes.c_int), ("edof", _ip), ("shp", _dp), ("eta", _dp), ("gloc", _dp),
        ("Fpresc", _dp),
        ("CH", ctypes.c_double), ("alpha", ctypes.c_double), ("beta", ctypes.c_double),
        ("gamma", ctypes.c_double), ("dt", ctypes.c_double), ("tol", ctypes.c_double),
        ("maxit", ctypes.c_int),
        ("ns", ctypes.c_int), ("sl_dof", _ip), ("bl_dof", _ip), ("seat_dof", _ip),
        ("kp", ctypes.c_double), ("cp", ctypes.c_double),
        ("nn", ctypes.c_int), ("node_dof", _ip), ("nmon", ctypes.c_int), ("mon_dof", _ip),
    ]


class _COutput(ctypes.Structure):
    _fields_ = [
        (name, _dp)
        for name in (
            "u", "v", "a", "q", "qd", "qdd", "F", "F_hist", "w_hist", "q_hist", "mon_hist",
            "d_max", "d_min", "bc_max", "rs_max", "rs_min", "w_max", "w_min",
        )
    ] + [(name, ctypes.c_int) for name in ("status", "fail_step", "newton_total", "newton_max")]


def _load_kernel():
    try:
        from . import _kernel  # built by setup.py (optional extension)
    except ImportError:
        return None
    lib = ctypes.CDLL(_kernel.__file__)
    lib.tt_problem_size.restype = ctypes.c_size_t
    lib.tt_output_size.restype = ctypes.c_size_t
    if lib.tt_problem_size() != ctypes.sizeof(_CProblem) or lib.tt_output_size() != ctypes.sizeof(_COutput):
        return None  # layout mismatch: a stale build; the numpy loop is used instead
    lib.tt_passage.argtypes = [ctypes.POINTER(_CProblem), ctypes.POINTER(_COutput)]
    lib.tt_passage.restype = ctypes.c_int
    return lib


_KERNEL = _load_kernel()


def kernel_available() -> bool:
    """True when the compiled stepping kernel is built and matches this module."""
    return _KERNEL is not None


def _diagonals(ab: np.ndarray, bw: int) -> np.ndarray:
    """All 2bw+1 diagonals of a symmetric matrix given in LAPACK upper banded form:
    ``Ad[d, i] = A[i, i + d - bw]`` (zero outside the matrix)."""
    n = ab.shape[1]
    Ad = np.zeros((2 * bw + 1, n))
    for d in range(2 * bw + 1):
        k = d - bw
        if k >= 0:
            Ad[d, : n - k] = ab[bw - k, k:]  # A[i, i+k] = ab[bw - k, i + k]
        else:
            Ad[d, -k:] = ab[bw + k, -k:]  # A[i, i+k] = A[i+k, i] = ab[bw + k, i]
    return Ad


def _ldl_layout(U_ab: np.ndarray, bw: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """L D L^T factor of A = U^T U (U upper banded, LAPACK form) in the kernel's layout."""
    n = U_ab.shape[1]
    diag = U_ab[bw]
    Lcol = np.zeros((n, bw))  # Lcol[j, k] = L[j, j - bw + k] = U[i, j] / U[i, i], i = j - bw + k
    Lrow = np.zeros((n, bw))  # Lrow[i, k] = L[i + 1 + k, i] = U[i, i + 1 + k] / U[i, i]
    for k in range(bw):
        off = bw - k  # j - i
        j = np.arange(off, n)
        Lcol[j, k] = U_ab[bw - off, j] / diag[j - off]
        i = np.arange(0, n - (k + 1))
        Lrow[i, k] = U_ab[bw - (k + 1), i + k + 1] / diag[i]
    return Lcol, Lrow, 1.0 / diag**2


def _split_layout(A: sp.spmatrix, bw: int) -> dict:
    """The kernel's split factor of A (see ``split_solve`` in _kernel.c).

    Domain 1 = DOFs [0, m), separator [m, m + bw), domain 2 = [m + bw, n) in reversed order.
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    m = (n - bw) // 2
    n2 = n - m - bw
    sep = slice(m, m + bw)
    out = {"m": m, "n2": n2}
    schur = A[sep, sep].toarray()
    for tag, blk, coup in (
        ("1", A[:m, :m], A[:m, sep].toarray()),
        ("2", A[m + bw :, m + bw :][::-1, ::-1], A[m + bw :, sep].toarray()[::-1]),
    ):
        nb = blk.shape[0]
        ab = np.zeros((bw + 1, nb))
        coo = sp.triu(blk).tocoo()
        ab[bw + coo.row - coo.col, coo.col] = coo.data
        U = cholesky_banded(ab, lower=False)
        Lcol, Lrow, Dinv = _ldl_layout(U, bw)
        out["Lcol" + tag], out["Lrow" + tag], out["Dinv" + tag] = Lcol, Lrow, Dinv
        # last bw x bw block of the unit lower L: L[i, j] = U[j, i] / U[j, j]
        last = np.arange(nb - bw, nb)
        Lb = np.eye(bw)
        for a_, i in enumerate(last):
            for b_, j in enumerate(last[:a_]):
                Lb[a_, b_] = U[bw + j - i, i] / U[bw, j]
        # X^T = D_b^-1 L_b^-1 A_b,sep  (only the last bw rows of the coupling are nonzero)
        y = np.linalg.solve(Lb, coup[nb - bw :])
        out["X" + tag] = np.ascontiguousarray((Dinv[nb - bw :, None] * y).T)
        schur -= coup.T @ cho_solve_banded((U, False), coup)
    Cs = np.linalg.cholesky(schur)
    out["Ls"] = Cs / np.diag(Cs)[None, :]
    out["Dsinv"] = 1.0 / np.diag(Cs) ** 2
    return out


def _run_c(P: _Problem) -> dict:
    track = P.track
    cache = P.shared if P.shared is not None else {}
    if P.cols is None:
        P.win_lo, P.cols, P.W = _columns_for(cache, track, P.U_ab, np.unique(P.edof))
    keep = []  # keep every array alive while C runs

    def dptr(x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.size == 0:
            x = np.zeros(1)
        keep.append(x)
        return x.ctypes.data_as(_dp)

    def iptr(x):
        x = np.ascontiguousarray(x, dtype=np.int32)
        if x.size == 0:
            x = np.zeros(1, dtype=np.int32)
        keep.append(x)
        return x.ctypes.data_as(_ip)

    cfg = track.config
    seat_dof = track.rail_w[track.sleeper_node]
    if "split" not in cache:
        cache["split"] = _split_layout(P.A_t, P.bw)
    split = cache["split"]
    Ccoo = track.C.tocoo()
    Ccoo = Ccoo if Ccoo.nnz else sp.coo_matrix(([0.0], ([0], [0])), shape=track.C.shape)
    prob = _CProblem(
        n=P.n, bw=P.bw, Kd=dptr(_diagonals(P.K_ab, P.bw)), cnnz=Ccoo.nnz,
        ci=iptr(Ccoo.row), cj=iptr(Ccoo.col), cv=dptr(Ccoo.data),
        m=split["m"], n2=split["n2"], **{k: dptr(v) for k, v in split.items() if k not in ("m", "n2")},
        W=P.W, win_lo=iptr(P.win_lo), cols=dptr(P.cols),
        nv=P.nv, Avinv=dptr(P.Avinv), Kv=dptr(P.Kv), Cv=dptr(P.Cv), gv=dptr(P.gv),
        nw=P.nw, wheel_dof=iptr(P.wheel_dof),
        nsteps=P.nsteps, edof=iptr(P.edof), shp=dptr(P.shp), eta=dptr(P.eta), gloc=dptr(P.gloc),
        Fpresc=dptr(P.Fpresc), CH=P.CH, alpha=P.alpha, beta=P.beta, gamma=P.gamma, dt=P.dt,
        tol=P.tol, maxit=P.maxit, ns=track.sleeper_x_m.size if P.envelopes else 0, sl_dof=iptr(track.sleeper_dof),
        bl_dof=iptr(track.ballast_dof), seat_dof=iptr(seat_dof),
        kp=cfg.pad_stiffness_n_per_m, cp=cfg.pad_damping_ns_per_m,
        nn=track.node_x_m.size if P.envelopes else 0, node_dof=iptr(track.rail_w), nmon=P.mon_dof.size,
        mon_dof=iptr(P.mon_dof),
    )
    out = _alloc_out(P)
    state = {
        "u": P.u0.copy(), "v": P.v0.copy(), "a": P.a0.copy(),
        "q": P.q0.copy() if P.nv else np.zeros(1),
        "qd": P.qd0.copy() if P.nv else np.zeros(1),
        "qdd": P.qdd0.copy() if P.nv else np.zeros(1), "F": P.F0.copy(),
    }
    res = _COutput(**{k: dptr(x) for k, x in {**state, **out}.items()})
    # dptr copied nothing for contiguous float64 arrays, so `state`/`out` see the results
    rc = _KERNEL.tt_passage(ctypes.byref(prob), ctypes.byref(res))
    if rc < -1:
        raise RuntimeError(f"passage kernel failed to start (code {rc})")
    out.update(status=res.status, fail_step=res.fail_step, newton_total=res.newton_total,
               newton_max=res.newton_max)
    if not P.nv:
        state["q"] = state["qd"] = state["qdd"] = np.zeros(0)
    out["state"] = state
    return out


# --------------------------------------------------------------------------------------------
# public entry points
# --------------------------------------------------------------------------------------------


def _contact_period_check(track: Track, vehicle, CH: float, dt: float) -> None:
    """Refuse a step that cannot resolve the wheel–rail contact resonance.

    The contact resonance is that of the wheel mass against one bay of rail through the Hertz
    spring linearised at the static load, f_c = sqrt(k_H (1/m_w + 1/m_r)) / 2π; HHT-α needs
    about 6 steps per period to keep its period error below ~5 %.
    """
    Fs = float(np.max(vehicle.static_wheel_loads_n))
    kH = 1.5 * CH ** (2.0 / 3.0) * Fs ** (1.0 / 3.0)
    mw = float(np.min(np.diag(np.asarray(vehicle.M))[list(vehicle.wheel_dofs)]))
    cfg = track.config
    mr = cfg.density_kg_m3 * cfg.area_m2 * cfg.sleeper_spacing_m
    fc = np.sqrt(kH * (1 / mw + 1 / mr)) / (2 * np.pi)
    dt_max = 1.0 / (6.0 * fc)
    if dt > dt_max:
        raise ConfigError(
            f"`integration.dt_s` = {dt:g} s is too large to resolve the wheel-rail contact "
            f"(resonance {fc:.0f} Hz): use dt <= {dt_max:.3g} s"
        )


def _ramp(s: np.ndarray, lead_in: float) -> np.ndarray:
    if lead_in <= 0:
        return np.ones_like(s)
    return np.where(s >= lead_in, 1.0, 0.5 * (1 - np.cos(np.pi * np.clip(s, 0, None) / lead_in)))


def run_passage(
    track: Track,
    vehicle,
    *,
    passage: PassageConfig | None = None,
    integration: IntegrationConfig | None = None,
    hertz_coefficient: float | None = None,
    irregularity=None,
    backend: str = "auto",
) -> PassageResult:
    """Simulate a vehicle (or moving forces) running over the track.

    Parameters
    ----------
    track : Track
    vehicle : VehicleLike or MovingForces
        Vehicle model; a :class:`MovingForces` (or any model without DOFs) applies its
        ``static_wheel_loads_n`` as constant moving forces.
    passage, integration : configs
    hertz_coefficient : float
        :math:`C_H` (N/m^1.5) of the wheel–rail contact; required for vehicles with DOFs.
    irregularity : object with ``x_m`` and ``level_m`` arrays (m, level positive UP), optional
        Rail-top vertical profile; linearly interpolated at the wheels; must cover the wheels'
        path.
    backend : "auto" | "c" | "numpy"
        Stepping loop to use ("auto": the compiled kernel when available).
    """
    t_start = time.perf_counter()
    passage = passage or PassageConfig()
    integration = integration or IntegrationConfig()
    offsets = np.asarray(vehicle.wheel_offsets_m, dtype=float)
    v, dt = passage.speed_m_s, integration.dt_s
    if v * dt > track.config.sleeper_spacing_m / 4:
        raise ConfigError(
            f"`integration.dt_s` = {dt:g} s: the vehicle would travel {v * dt:.3g} m per step, "
            f"more than a quarter of a sleeper bay; use dt <= {track.config.sleeper_spacing_m / 4 / v:.3g} s"
        )
    # the whole vehicle runs over [start_x_m, end_x_m]: its last wheel starts at start_x_m and
    # its leading wheel stops at end_x_m
    extent = float(-np.min(offsets)) if offsets.size else 0.0
    x_lead0 = passage.start_x_m + extent
    if passage.end_x_m - x_lead0 < 2 * v * dt:
        raise ConfigError(
            f"the vehicle ({extent:.2f} m from first to last wheel) does not fit between "
            f"`passage.start_x_m` = {passage.start_x_m:g} m and `passage.end_x_m` = "
            f"{passage.end_x_m:g} m (lengthen `track.length_m` and move `end_x_m`)"
        )
    from .limits import MAX_PASSAGE_STEPS, check_count  # checked before any array is built
    check_count((passage.end_x_m - x_lead0 + passage.run_in_m) / (v * dt), what="steps",
                limit=MAX_PASSAGE_STEPS, bytes_each=64 + 8 * np.asarray(vehicle.M).shape[0] + 256 * offsets.size,
                product=f"(run {passage.end_x_m - x_lead0:g} m + run-in {passage.run_in_m:g} m) / speed {v:.3g} m/s / dt {dt:g} s")
    nsteps = int(round((passage.end_x_m - x_lead0) / (v * dt)))
    t = np.arange(nsteps + 1) * dt
    s = v * t
    wheel_x = x_lead0 + s[:, None] + offsets[None, :]
    length = track.node_x_m[-1]
    if wheel_x.min() < -1e-9 or wheel_x.max() > length + 1e-9:
        raise InputError(
            f"the wheels leave the rail model: they span {wheel_x.min():.2f} to "
            f"{wheel_x.max():.2f} m but the model is 0 to {length:g} m "
            f"(move `passage.start_x_m`/`end_x_m` or lengthen `track.length_m`)"
        )
    nw = offsets.size
    eta = np.zeros_like(wheel_x)
    if irregularity is not None:
        px, pz = np.asarray(irregularity.x_m, float), np.asarray(irregularity.level_m, float)
        if wheel_x.min() < px[0] - 1e-9 or wheel_x.max() > px[-1] + 1e-9:
            raise InputError(
                f"the irregularity profile covers {px[0]:g} to {px[-1]:g} m but the wheels run "
                f"from {wheel_x.min():.2f} to {wheel_x.max():.2f} m"
            )
        eta = np.interp(wheel_x, px, pz) * _ramp(s, passage.lead_in_m)[:, None]
    has_dofs = np.asarray(vehicle.M).shape[0] > 0
    if has_dofs:
        if hertz_coefficient is None or not hertz_coefficient > 0:
            raise ConfigError("a vehicle with DOFs needs a Hertz coefficient C_H > 0 (N/m^1.5)")
        _contact_period_check(track, vehicle, hertz_coefficient, dt)
        forces = None
    else:
        forces = np.broadcast_to(np.asarray(vehicle.static_wheel_loads_n, float), (nsteps + 1, nw))
    P = _prepare(track, vehicle, wheel_x, eta, forces, integration, hertz_coefficient or 0.0,
                 passage.monitor_x_m, run_in_m=passage.run_in_m)
    return _execute(P, vehicle.name, np.asarray(vehicle.static_wheel_loads_n, float), v, t,
                    wheel_x, backend, t_start)


def _execute(P: _Problem, name, static_loads, speed, t, wheel_x, backend, t_start) -> PassageResult:
    """Run the stepping loop on a prepared problem; ``wall_time_s`` counts from ``t_start``
    (the set-up — factorisation, static state, run-in — is part of the solve)."""
    if backend not in ("auto", "c", "numpy"):
        raise ConfigError(f"backend must be auto, c or numpy, got {backend!r}")
    use_c = backend == "c" or (backend == "auto" and _KERNEL is not None)
    if use_c and _KERNEL is None:
        raise ConfigError("the compiled passage kernel is not built (run `make setup`)")
    out = _run_c(P) if use_c else _run_numpy(P)
    wall = time.perf_counter() - t_start
    track = P.track
    steps_done = P.nsteps if out["status"] == 0 else out["fail_step"] - 1
    sl = slice(0, steps_done + 1)
    if out["status"] == 0:
        msg = "ok"
    else:
        msg = (
            f"contact Newton did not converge at step {out['fail_step']} "
            f"(t = {out['fail_step'] * P.dt:.5f} s) within {P.maxit} iterations"
        )
    nsteps_newton = max(steps_done, 1)
    return PassageResult(
        vehicle=name, speed_m_s=speed, dt_s=P.dt, time_s=t[sl], wheel_x_m=wheel_x[sl],
        contact_force_n=out["F_hist"][sl], rail_deflection_under_wheel_m=out["w_hist"][sl],
        vehicle_state_m=out["q_hist"][sl], static_wheel_loads_n=static_loads,
        sleeper_x_m=track.sleeper_x_m, sleeper_deflection_max_m=out["d_max"],
        sleeper_deflection_min_m=out["d_min"], ballast_compression_max_m=out["bc_max"],
        rail_seat_load_max_n=out["rs_max"], rail_seat_load_min_n=out["rs_min"],
        node_x_m=track.node_x_m, rail_deflection_max_m=out["w_max"],
        rail_deflection_min_m=out["w_min"],
        monitor_sleepers=_monitor_sleepers(track, ()) if P.mon_dof.size == 0 else
        np.searchsorted(track.sleeper_dof, P.mon_dof),
        monitor_deflection_m=out["mon_hist"][sl], success=out["status"] == 0, message=msg,
        steps=steps_done, newton_iterations_mean=out["newton_total"] / nsteps_newton if P.nv else 0.0,
        newton_iterations_max=out["newton_max"], backend="c" if use_c else "numpy",
        wall_time_s=wall, final_state=out["state"],
    )


def track_response(
    track: Track,
    wheel_x_m: np.ndarray,
    contact_force_n: np.ndarray,
    *,
    integration: IntegrationConfig | None = None,
    monitor_x_m: tuple[float, ...] = (),
    run_in_m: float = PassageConfig().run_in_m,
    backend: str = "auto",
    name: str = "prescribed forces",
) -> PassageResult:
    """Track response to a given history of wheel forces at given positions.

    Parameters
    ----------
    wheel_x_m : (nt, nw)
        Wheel positions (m) at each step (constant step ``integration.dt_s``).
    contact_force_n : (nt, nw)
        Wheel–rail forces (N, compressive positive), e.g. from a coupled passage or measured.

    The track starts in the same state as a passage does (the steady moving state under the
    first row of forces after a run-in of ``run_in_m``, see :func:`run_passage`).  Because the
    track is linear, the response to the forces a coupled passage found is the coupled
    solution's track response (pass the passage's ``run_in_m``).
    """
    t_start = time.perf_counter()
    integration = integration or IntegrationConfig()
    x = np.asarray(wheel_x_m, dtype=float)
    F = np.asarray(contact_force_n, dtype=float)
    if x.ndim != 2 or x.shape != F.shape or x.shape[0] < 2:
        raise InputError("wheel positions and forces must be (steps + 1, wheels) arrays of one shape")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(F))):
        raise InputError("wheel positions and forces must be finite")
    P = _prepare(track, MovingForces(np.maximum(F[0], 0.0)), x, np.zeros_like(x), F,
                 integration, 0.0, monitor_x_m, run_in_m=run_in_m)
    dt = integration.dt_s
    t = np.arange(x.shape[0]) * dt
    speed = float((x[-1, 0] - x[0, 0]) / t[-1])
    return _execute(P, name, np.maximum(np.max(F, axis=0), 1e-30), speed, t, x, backend, t_start)
