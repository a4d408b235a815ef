r"""The stepping loop with voided sleepers: ballast supports that open and close (numpy reference).

This is :func:`.numpy_loop.run_numpy` with unilateral ballast springs at the sleepers that hang
over a void :math:`g_j > 0` at rest (:func:`track_twin.core.carry_over.void_rest_state`); the
state is measured from the rest state, as in every passage.  Only these supports can open; a
support resting on its ballast (:math:`g_j = 0`) is the linear support of the track model.
A void-free track never comes here: :func:`.run._execute` runs today's loops (the C kernel or
:func:`.numpy_loop.run_numpy`) unchanged, bit for bit.

**The force of a voided support.**  With :math:`c_j = b_j\cdot u` the ballast spring's
compression (:math:`b_j = e_{s,j} - e_{b,j}`, or :math:`e_{s,j}` on rigid subgrade), the
support pushes :math:`k_b(c_j - g_j) + c_b\dot c_j` while closed (:math:`c_j \ge g_j`) and
nothing while open.  Written as a correction of the linear model,
:math:`M a + C v + K u = f + \sum_j r_j b_j` with :math:`r_j = k_b g_j` (closed) or
:math:`r_j = k_b c_j + c_b \dot c_j` (open, cancelling the linear spring), weighted like every
other force in HHT-α: :math:`(1+\alpha) R_{n+1} - \alpha R_n`.

**The step.**  An open support's :math:`r_j` at :math:`n+1` is affine in the new acceleration,
:math:`r_j = r_j^* + \kappa\, b_j\cdot a`, :math:`\kappa = k_b\beta\Delta t^2 + c_b\gamma\Delta t`,
so the step matrix of an open set O is :math:`A_t - (1+\alpha)\kappa \sum_{j\in O} b_j b_j^T`:
still banded and positive definite (the masses stay).  It is factored once per open set that
occurs (a handful per passage: the wheel arrives at and leaves each hanging sleeper) and cached.
Per step the open set is found by an active-set iteration: start from the set of the previous
step, solve the step (predictor, contact Newton, correction) with it, take the set the new
state gives (:math:`c_j < g_j`), repeat until it repeats (at most ``_MAX_SET_ITERATIONS``; a
set that alternates is counted in ``support_set_unsettled`` and the last one kept).

This loop is the reference the C kernel's voids path is held to (``tests/core/test_kernel_voids.py``,
1e-12): the kernel keeps the void-free factor and applies the open set by the Woodbury
identity instead of refactoring (see ``_kernel.c``); this loop runs when the kernel is not
built or ``backend="numpy"`` is asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from .numpy_loop import _record_numpy, _sym_band_matvec, alloc_out, hertz_newton

if TYPE_CHECKING:
    from .problem import Problem

__all__ = ["run_numpy_voids"]

_MAX_SET_ITERATIONS = 12


def run_numpy_voids(P: Problem, void_m: np.ndarray) -> dict:
    """Run the stepping loop on ``P`` with the ballast supports of ``void_m > 0`` unilateral.

    Parameters
    ----------
    P : the prepared problem (:func:`.problem.prepare`)
    void_m : (n_sleepers,) void under each sleeper at rest (m, >= 0)

    Returns
    -------
    dict
        As :func:`.numpy_loop.run_numpy`, plus ``support_open_steps`` (n_sleepers,) the steps
        each support was open, ``support_set_iterations_max`` and ``support_set_unsettled``.
    """
    track = P.track
    cfg = track.config
    kb, cb = cfg.ballast_stiffness_n_per_m, cfg.ballast_damping_ns_per_m
    n, nv, nw, al, be, ga, dt = P.n, P.nv, P.nw, P.alpha, P.beta, P.gamma, P.dt
    bdt2, opa = be * dt * dt, 1 + al
    kappa = kb * bdt2 + cb * ga * dt
    g_all = np.asarray(void_m, dtype=float)
    vj = np.flatnonzero(g_all > 0)  # the voided supports, the only ones that can open
    g = g_all[vj]
    top = track.sleeper_dof[vj]
    bot = track.ballast_dof[vj]
    has_bot = bot >= 0
    bw = P.bw
    At_ab = track.banded(P.A_t)
    factors: dict[bytes, np.ndarray] = {}

    def factor(open_: np.ndarray) -> np.ndarray:
        key = open_.tobytes()
        if key not in factors:
            ab = At_ab.copy()
            k = opa * kappa
            for s, b in zip(top[open_], bot[open_]):
                ab[bw, s] -= k
                if b >= 0:
                    ab[bw, b] -= k
                    lo, hi = min(s, b), max(s, b)
                    ab[bw + lo - hi, hi] += k
            factors[key] = cholesky_banded(ab, lower=False)
        return factors[key]

    def comp(x: np.ndarray) -> np.ndarray:
        return x[top] - np.where(has_bot, x[np.maximum(bot, 0)], 0.0)

    def spread(r: np.ndarray) -> np.ndarray:
        f = np.zeros(n)
        np.add.at(f, top, r)
        np.add.at(f, bot[has_bot], -r[has_bot])
        return f

    def correction(x: np.ndarray, xd: np.ndarray, open_: np.ndarray) -> np.ndarray:
        return np.where(open_, kb * comp(x) + cb * comp(xd), kb * g)

    u, v, a = P.u0.copy(), P.v0.copy(), P.a0.copy()
    q, qd, qdd = P.q0.copy(), P.qd0.copy(), P.qdd0.copy()
    F = P.F0.copy()
    open_ = comp(u) < g
    R = correction(u, v, open_)
    nt = P.nsteps + 1
    out = alloc_out(P)
    open_steps = np.zeros(g_all.size, dtype=np.int64)
    status, fail_step, nit_total, nit_max = 0, -1, 0, 0
    set_it_max, unsettled = 0, 0
    Eidx = P.wheel_dof[:nw]
    factors[np.zeros(vj.size, bool).tobytes()] = P.U_ab  # all closed: the linear step matrix

    def rec(step, wdisp):
        _record_numpy(P, out, step, u, v, q, F, wdisp)

    rec(0, np.sum(P.shp[0] * u[P.edof[0]], axis=1) + P.gloc[0] * F)
    for step in range(1, nt):
        ed0, ed1, sh0, sh1 = P.edof[step - 1], P.edof[step], P.shp[step - 1], P.shp[step]
        ut = u + dt * v + (0.5 - be) * dt * dt * a
        vt = v + (1 - ga) * dt * a
        r_lin = -_sym_band_matvec(P.K_ab, opa * ut - al * u, P.bw) - _sym_band_matvec(
            P.C_ab, opa * vt - al * v, P.bw
        )
        np.add.at(r_lin, ed0, -al * sh0 * F[:, None])
        r_lin -= al * spread(R)
        rstar_open = kb * comp(ut) + cb * comp(vt)
        Nmat = np.zeros((n, nw))
        for k in range(nw):
            np.add.at(Nmat[:, k], ed1[k], sh1[k])
        if nv:
            qt = q + dt * qd + (0.5 - be) * dt * dt * qdd
            qdt = qd + (1 - ga) * dt * qdd
            rv = P.gv - P.Cv @ (opa * qdt - al * qd) - P.Kv @ (opa * qt - al * q)
            rv[Eidx] += al * F
            qs = P.Avinv @ rv
        guess = open_.copy()
        F_in = F.copy()
        for set_it in range(1, _MAX_SET_ITERATIONS + 1):
            U = factor(guess)
            r = r_lin + opa * spread(np.where(guess, rstar_open, kb * g))

            def solve(rhs, U=U):
                return cho_solve_banded((U, False), rhs)

            astar = solve(r)
            Z = solve(Nmat)
            F = F_in.copy()
            if nv:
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
            a_new = astar + opa * (Z @ F)
            u_new = ut + bdt2 * a_new
            now_open = comp(u_new) < g
            if np.array_equal(now_open, guess):
                break
            guess = now_open
        else:
            unsettled += 1
        if status:
            break
        set_it_max = max(set_it_max, set_it)
        open_ = guess
        a = a_new
        u = ut + bdt2 * a
        v = vt + ga * dt * a
        R = correction(u, v, open_)
        open_steps[vj[open_]] += 1
        if nv:
            qdd = qs - opa * (P.Avinv[:, Eidx] @ F)
            q = qt + bdt2 * qdd
            qd = qdt + ga * dt * qdd
        rec(step, np.sum(sh1 * u[ed1], axis=1) + P.gloc[step] * F)
    out.update(status=status, fail_step=fail_step, newton_total=nit_total, newton_max=nit_max)
    out["state"] = {"u": u, "v": v, "a": a, "q": q, "qd": qd, "qdd": qdd, "F": F}
    out.update(support_open_steps=open_steps, support_set_iterations_max=set_it_max,
               support_set_unsettled=unsettled)
    return out
