"""The two entry points: :func:`run_passage` (a vehicle or moving forces over the track) and
:func:`track_response` (the track under a given history of wheel forces)."""

from __future__ import annotations

import time

import numpy as np

from ..errors import ConfigError, InputError
from ..integrator import IntegrationConfig
from ..track import Track
from . import kernel
from .config import ConstantLoads, PassageConfig
from .numpy_loop import run_numpy
from .voids import run_numpy_voids
from .problem import Problem, monitor_sleepers, prepare
from .result import PassageResult
from .start import ramp

__all__ = ["run_passage", "track_response"]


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



def run_passage(
    track: Track,
    vehicle,
    *,
    passage: PassageConfig | None = None,
    integration: IntegrationConfig | None = None,
    hertz_coefficient: float | None = None,
    irregularity=None,
    backend: str = "auto",
    void_m=None,
) -> PassageResult:
    """Simulate a vehicle (or moving forces) running over the track.

    Parameters
    ----------
    track : Track
    vehicle : VehicleLike or ConstantLoads
        Vehicle model; a :class:`ConstantLoads` (or any model without DOFs) applies its
        ``static_wheel_loads_n`` as constant moving forces.
    passage, integration : configs
    hertz_coefficient : float
        :math:`C_H` (N/m^1.5) of the wheel–rail contact; required for vehicles with DOFs.
    irregularity : object with ``x_m`` and ``level_m`` arrays (m, level positive UP), optional
        Rail-top vertical profile; linearly interpolated at the wheels; must cover the wheels'
        path.
    backend : "auto" | "c" | "numpy"
        Stepping loop to use ("auto": the compiled kernel when available).
    void_m : array_like (n_sleepers,), optional
        Void under each sleeper at rest (m, >= 0; :func:`track_twin.core.carry_over.void_rest_state`).
        With any void > 0 the supports over the voids open and close: in the C kernel
        (``backend`` "auto" or "c", reported as "c-voids") or in its numpy reference
        :func:`.voids.run_numpy_voids` ("numpy", or "auto" without the kernel; reported as
        "numpy-voids"); without, exactly as when it is not given.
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
    from ..limits import MAX_PASSAGE_STEPS, check_count  # checked before any array is built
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
        eta = np.interp(wheel_x, px, pz) * ramp(s, passage.lead_in_m)[:, None]
    has_dofs = np.asarray(vehicle.M).shape[0] > 0
    if has_dofs:
        if hertz_coefficient is None or not hertz_coefficient > 0:
            raise ConfigError("a vehicle with DOFs needs a Hertz coefficient C_H > 0 (N/m^1.5)")
        _contact_period_check(track, vehicle, hertz_coefficient, dt)
        forces = None
    else:
        forces = np.broadcast_to(np.asarray(vehicle.static_wheel_loads_n, float), (nsteps + 1, nw))
    P = prepare(track, vehicle, wheel_x, eta, forces, integration, hertz_coefficient or 0.0,
                 passage.monitor_x_m, run_in_m=passage.run_in_m)
    return _execute(P, vehicle.name, np.asarray(vehicle.static_wheel_loads_n, float), v, t,
                    wheel_x, backend, t_start, void_m)


def _execute(P: Problem, name, static_loads, speed, t, wheel_x, backend, t_start,
             void_m=None) -> PassageResult:
    """Run the stepping loop on a prepared problem; ``wall_time_s`` counts from ``t_start``
    (the set-up — factorisation, static state, run-in — is part of the solve)."""
    if backend not in ("auto", "c", "numpy"):
        raise ConfigError(f"backend must be auto, c or numpy, got {backend!r}")
    voids = None
    if void_m is not None:
        voids = np.asarray(void_m, dtype=float)
        if voids.shape != P.track.sleeper_x_m.shape or not np.all(np.isfinite(voids)) or np.any(voids < 0):
            raise InputError(
                f"`void_m` must be {P.track.sleeper_x_m.size} finite values >= 0 m (one per sleeper)"
            )
        if not np.any(voids > 0):
            voids = None  # a void-free track runs exactly as without voids
    use_c = backend == "c" or (backend == "auto" and kernel.available())
    if use_c and not kernel.available():
        raise ConfigError(
            "the compiled passage kernel is not built or is switched off (TRACK_TWIN_NO_KERNEL=1)"
        )
    if voids is not None:
        out = kernel.run(P, voids) if use_c else run_numpy_voids(P, voids)
    else:
        out = kernel.run(P) if use_c else run_numpy(P)
    wall = time.perf_counter() - t_start
    track = P.track
    steps_done = P.nsteps if out["status"] == 0 else out["fail_step"] - 1
    sl = slice(0, steps_done + 1)
    if out["status"] == 0:
        msg = "ok"
    elif out["status"] == 2:
        msg = (f"the step matrix with the open supports is not positive definite at step "
               f"{out['fail_step']} (t = {out['fail_step'] * P.dt:.5f} s)")
    else:
        msg = (
            f"contact Newton did not converge at step {out['fail_step']} "
            f"(t = {out['fail_step'] * P.dt:.5f} s) within {P.maxit} iterations"
        )
    nsteps_newton = max(steps_done, 1)
    nm = P.mon_dof.size // 2  # sleeper DOFs, then the rail DOFs above them (problem.prepare)
    mon_sl = np.searchsorted(track.sleeper_dof, P.mon_dof[:nm])
    mon_rail = out["mon_hist"][sl][:, nm:].copy()
    mon_rail[:, track.rail_w[track.sleeper_node[mon_sl]] < 0] = 0.0  # a pinned end: the rail is fixed there
    return PassageResult(
        vehicle=name, speed_m_s=speed, dt_s=P.dt, time_s=t[sl], wheel_x_m=wheel_x[sl],
        contact_force_n=out["F_hist"][sl], rail_deflection_under_wheel_m=out["w_hist"][sl],
        vehicle_state_m=out["q_hist"][sl], static_wheel_loads_n=static_loads,
        sleeper_x_m=track.sleeper_x_m, sleeper_deflection_max_m=out["d_max"],
        sleeper_deflection_min_m=out["d_min"], ballast_compression_max_m=out["bc_max"],
        rail_seat_load_max_n=out["rs_max"], rail_seat_load_min_n=out["rs_min"],
        node_x_m=track.node_x_m, rail_deflection_max_m=out["w_max"],
        rail_deflection_min_m=out["w_min"],
        monitor_sleepers=monitor_sleepers(track, ()) if P.mon_dof.size == 0 else mon_sl,
        monitor_deflection_m=out["mon_hist"][sl][:, :nm],
        monitor_rail_deflection_m=mon_rail, success=out["status"] == 0, message=msg,
        steps=steps_done, newton_iterations_mean=out["newton_total"] / nsteps_newton if P.nv else 0.0,
        newton_iterations_max=out["newton_max"], backend=("c" if use_c else "numpy") + ("-voids" if voids is not None else ""),
        wall_time_s=wall, final_state=out["state"],
        void_m=voids, support_open_steps=out.get("support_open_steps"),
        support_compression_max_m=None if voids is None else
        np.where(voids > 0, np.maximum(out["d_max"] - voids, 0.0), out["d_max"]),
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
    P = prepare(track, ConstantLoads(np.maximum(F[0], 0.0)), x, np.zeros_like(x), F,
                 integration, 0.0, monitor_x_m, run_in_m=run_in_m)
    dt = integration.dt_s
    t = np.arange(x.shape[0]) * dt
    speed = float((x[-1, 0] - x[0, 0]) / t[-1])
    return _execute(P, name, np.maximum(np.max(F, axis=0), 1e-30), speed, t, x, backend, t_start)
