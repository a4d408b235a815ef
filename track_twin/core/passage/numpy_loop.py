"""The stepping loop in numpy/scipy: the reference the C kernel is held to, step for step."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import cho_solve_banded

if TYPE_CHECKING:
    from .problem import Problem

__all__ = ["run_numpy", "alloc_out"]


def _sym_band_matvec(ab: np.ndarray, x: np.ndarray, bw: int) -> np.ndarray:
    n = x.size
    y = ab[bw] * x
    for k in range(1, bw + 1):
        d = ab[bw - k, k:]  # A[i, i+k]
        y[:-k] += d * x[k:]
        y[k:] += d * x[:-k]
    return y


def run_numpy(P: Problem) -> dict:
    """Run the stepping loop on ``P`` with exact banded solves; the histories, envelopes,
    Newton counters, status and final state as a dict (the kernel's output, field by field)."""
    track = P.track
    n, nv, nw, al, be, ga, dt = P.n, P.nv, P.nw, P.alpha, P.beta, P.gamma, P.dt
    bdt2, opa = be * dt * dt, 1 + al
    u, v, a = P.u0.copy(), P.v0.copy(), P.a0.copy()
    q, qd, qdd = P.q0.copy(), P.qd0.copy(), P.qdd0.copy()
    F = P.F0.copy()
    nt = P.nsteps + 1
    out = alloc_out(P)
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
            F, it, ok = hertz_newton(P, dstar, G, F)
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


def hertz_newton(P: Problem, dstar: np.ndarray, G: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """Contact forces of one step: Newton on F = C_H max(d* - G F, 0)^(3/2), from ``F``.

    Returns ``(F, iterations, converged)``; F >= 0 (a wheel off the rail carries nothing).
    """
    nw = F.size
    for it in range(1, P.maxit + 1):
        dl = np.maximum(dstar - G @ F, 0.0)
        R = -(F - P.CH * dl**1.5)
        J = 1.5 * P.CH * np.sqrt(dl)[:, None] * G + np.eye(nw)
        dF = np.linalg.solve(J, R)
        F = np.maximum(F + dF, 0.0)
        if np.max(np.abs(dF)) <= P.tol:
            return F, it, True
    return F, it, False


def alloc_out(P: Problem) -> dict:
    """Zeroed histories and envelopes of ``P`` (what both loops fill)."""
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
