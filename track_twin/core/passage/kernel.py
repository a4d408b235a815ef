"""The bridge to the compiled stepping kernel ``_kernel.c``: its problem and output layouts
(ctypes), the factor layouts it needs, and :func:`run`, the kernel's twin of
:func:`.numpy_loop.run_numpy`."""

from __future__ import annotations

import ctypes
import os
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded

from .factors import step_factors
from .numpy_loop import alloc_out

if TYPE_CHECKING:
    from .problem import Problem

__all__ = ["NO_KERNEL_ENV", "kernel_available", "kernel_expected", "available", "run", "split_solver",
           "contact_newton", "track_residual"]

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
        ("nvd", ctypes.c_int), ("vd_top", _ip), ("vd_bot", _ip), ("vd_g", _dp),
        ("kb", ctypes.c_double), ("cb", ctypes.c_double), ("Wy", ctypes.c_int), ("y_lo", _ip),
        ("Y", _dp), ("H", _dp), ("max_set_it", ctypes.c_int),
    ]


class _COutput(ctypes.Structure):
    _fields_ = [
        (name, _dp)
        for name in (
            "u", "v", "a", "q", "qd", "qdd", "F", "F_hist", "w_hist", "q_hist", "mon_hist",
            "d_max", "d_min", "bc_max", "rs_max", "rs_min", "w_max", "w_min",
        )
    ] + [(name, ctypes.c_int) for name in ("status", "fail_step", "newton_total", "newton_max")] + [
        ("open_steps", _ip), ("set_it_max", ctypes.c_int), ("unsettled", ctypes.c_int),
    ]


#: Set to 1 to run without the compiled kernel (the numpy loop), also when it is built.
NO_KERNEL_ENV = "TRACK_TWIN_NO_KERNEL"


def _load_kernel():
    if os.environ.get(NO_KERNEL_ENV) == "1":
        return None
    try:
        from .. import _kernel  # built by setup.py
    except ImportError:
        return None
    lib = ctypes.CDLL(_kernel.__file__)
    lib.tt_problem_size.restype = ctypes.c_size_t
    lib.tt_output_size.restype = ctypes.c_size_t
    if lib.tt_problem_size() != ctypes.sizeof(_CProblem) or lib.tt_output_size() != ctypes.sizeof(_COutput):
        return None  # layout mismatch: a stale build; the numpy loop is used instead
    if not all(hasattr(lib, f) for f in ("tt_split_solve", "tt_track_residual", "tt_contact_newton")):
        return None  # built from an older _kernel.c (without the 3D step's pieces): stale
    lib.tt_passage.argtypes = [ctypes.POINTER(_CProblem), ctypes.POINTER(_COutput)]
    lib.tt_passage.restype = ctypes.c_int
    lib.tt_split_solve.argtypes = [ctypes.POINTER(_CProblem), _dp, _dp]
    lib.tt_split_solve.restype = ctypes.c_int
    lib.tt_track_residual.argtypes = [ctypes.POINTER(_CProblem), _dp, _dp, _dp]
    lib.tt_track_residual.restype = ctypes.c_int
    lib.tt_contact_newton.argtypes = [ctypes.POINTER(_CProblem)] + [ctypes.c_void_p] * 4
    lib.tt_contact_newton.restype = ctypes.c_int
    return lib


_KERNEL = _load_kernel()


def kernel_available() -> bool:
    """True when the compiled stepping kernel is built and matches this module."""
    return _KERNEL is not None


available = kernel_available


def kernel_expected() -> bool:
    """False only when ``TRACK_TWIN_NO_KERNEL=1`` asks for the numpy loop: everywhere else
    the kernel is part of the build (a missing kernel is an error, not a fallback)."""
    return os.environ.get(NO_KERNEL_ENV) != "1"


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


def void_columns(P: Problem, factors, vj: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    r"""The columns :math:`y_j = A_t^{-1} b_j` of the voided supports ``vj`` and their couplings.

    :math:`b_j = e_{s,j} - e_{b,j}` (:math:`e_{s,j}` on rigid subgrade) is the ballast spring's
    compression, as in :mod:`.voids`.  The columns are exact banded solves with the cached
    factor, stored over the window of the contact columns (:func:`.factors.inverse_columns`:
    rows beyond it below 1e-16 of the peak) widened to cover both DOFs of the spring.

    Returns
    -------
    y_lo : (nv,) int32, first stored row of each column
    Y : (nv, Wy) the columns over their windows
    Wy : int, window length
    H : (nv, nv) :math:`H_{ij} = b_i \cdot y_j` (exact, from the full columns)
    """
    track, n = P.track, P.n
    top = track.sleeper_dof[vj]
    bot = track.ballast_dof[vj]
    B = np.zeros((n, vj.size))
    B[top, np.arange(vj.size)] = 1.0
    has = bot >= 0
    B[bot[has], np.flatnonzero(has)] = -1.0
    Yfull = cho_solve_banded((factors.U_ab, False), B)
    H = B.T @ Yfull
    H = 0.5 * (H + H.T)  # symmetric by construction; remove the solves' round-off asymmetry
    lo_s = P.win_lo[top].astype(np.int64)
    lo_b = np.where(has, P.win_lo[np.maximum(bot, 0)], lo_s).astype(np.int64)
    lo = np.minimum(lo_s, lo_b)
    Wy = int(min(P.W + np.max(np.abs(lo_s - lo_b)), n))
    lo = np.minimum(lo, n - Wy)
    Y = np.stack([Yfull[lo[j] : lo[j] + Wy, j] for j in range(vj.size)])
    return lo.astype(np.int32), Y, Wy, H


def run(P: Problem, void_m: np.ndarray | None = None) -> dict:
    """Run the stepping loop on ``P`` in the C kernel; the same dict as :func:`.numpy_loop.run_numpy`.

    With ``void_m`` (n_sleepers,) having values > 0 the supports over those voids are
    unilateral, as in :func:`.voids.run_numpy_voids` (and the same extra fields are returned);
    without (or all zeros) the loop is the void-free one, operation for operation.
    """
    track = P.track
    factors = P.shared if P.shared is not None else step_factors(track, P.dt, P.alpha)
    if P.cols is None:
        P.win_lo, P.cols, P.W = factors.columns_for(track, np.unique(P.edof))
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
    if factors.split is None:
        factors.split = _split_layout(P.A_t, P.bw)
    split = factors.split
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
    g_all = None if void_m is None else np.asarray(void_m, dtype=float)
    vj = np.zeros(0, dtype=np.int64) if g_all is None else np.flatnonzero(g_all > 0)
    if vj.size:
        from .voids import _MAX_SET_ITERATIONS

        y_lo, Y, Wy, H = void_columns(P, factors, vj)
        prob.nvd = vj.size
        prob.vd_top, prob.vd_bot = iptr(track.sleeper_dof[vj]), iptr(track.ballast_dof[vj])
        prob.vd_g = dptr(g_all[vj])
        prob.kb, prob.cb = cfg.ballast_stiffness_n_per_m, cfg.ballast_damping_ns_per_m
        prob.Wy, prob.y_lo, prob.Y, prob.H = Wy, iptr(y_lo), dptr(Y), dptr(H)
        prob.max_set_it = _MAX_SET_ITERATIONS
    open_steps = np.zeros(max(vj.size, 1), dtype=np.int32)
    out = alloc_out(P)
    state = {
        "u": P.u0.copy(), "v": P.v0.copy(), "a": P.a0.copy(),
        "q": P.q0.copy() if P.nv else np.zeros(1),
        "qd": P.qd0.copy() if P.nv else np.zeros(1),
        "qdd": P.qdd0.copy() if P.nv else np.zeros(1), "F": P.F0.copy(),
    }
    res = _COutput(**{k: dptr(x) for k, x in {**state, **out}.items()},
                   open_steps=open_steps.ctypes.data_as(_ip))
    # dptr copied nothing for contiguous float64 arrays, so `state`/`out` see the results
    rc = _KERNEL.tt_passage(ctypes.byref(prob), ctypes.byref(res))
    if rc < -1:
        raise RuntimeError(f"passage kernel failed to start (code {rc})")
    out.update(status=res.status, fail_step=res.fail_step, newton_total=res.newton_total,
               newton_max=res.newton_max)
    if not P.nv:
        state["q"] = state["qd"] = state["qdd"] = np.zeros(0)
    if vj.size:
        steps = np.zeros(g_all.size, dtype=np.int64)
        steps[vj] = open_steps
        out.update(support_open_steps=steps, support_set_iterations_max=res.set_it_max,
                   support_set_unsettled=res.unsettled)
    out["state"] = state
    return out


# --------------------------------------------------------------------------------------------
# public entry points


def split_solver(track, factors, r: np.ndarray):
    """The kernel's banded solve of :math:`A_t x = r`, in place on the float64 vector ``r``
    (n_dof,): returns a function of no argument that overwrites ``r`` with
    :math:`A_t^{-1} r`, or None when the kernel (or its ``tt_split_solve``) is not built or
    the bandwidth has no fast path — the caller then uses LAPACK (``dpbtrs``).

    The factor is the split L D L^T of the 2D kernel (:func:`_split_layout`, cached in the
    track's :class:`~.factors.StepFactors`); the solve agrees with LAPACK's Cholesky solve to
    round-off (~1e-15 relative).  ``r`` must stay alive and in place while the function is used.
    """
    lib = _KERNEL
    bw = track.half_bandwidth
    if lib is None or bw not in (4, 5):
        return None
    if not (r.dtype == np.float64 and r.flags.c_contiguous and r.shape == (track.n_dof,)):
        raise ValueError("split_solver needs a contiguous float64 vector of the track's DOFs")
    if factors.split is None:
        factors.split = _split_layout(factors.A_t, bw)
    split = factors.split
    keep = [r]

    def dptr(x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        keep.append(x)
        return x.ctypes.data_as(_dp)

    prob = _CProblem(n=track.n_dof, bw=bw, m=split["m"], n2=split["n2"],
                     **{k: dptr(v) for k, v in split.items() if k not in ("m", "n2")})
    work = np.zeros(track.n_dof + 4 * bw)
    keep.append(work)
    pp, rp, wp = ctypes.byref(prob), r.ctypes.data_as(_dp), work.ctypes.data_as(_dp)
    call = lib.tt_split_solve

    def solve() -> None:
        call(pp, rp, wp)

    solve.keep = (keep, prob)  # the arrays and the struct live as long as the function
    return solve


def contact_newton(n_contacts: int, CH: float, tol: float, maxit: int):
    """The kernel's contact Newton of one step (the 2D law and iteration of
    :func:`.numpy_loop.hertz_newton`, Gaussian elimination with partial pivoting for the
    small solve), or None when it is not built.

    Returns ``newton(F, G, dstar) -> (converged, iterations)``: ``F`` (n,) float64 in/out
    (start in, solution out), ``G`` (n, n) and ``dstar`` (n,) C-contiguous float64.
    """
    lib = _KERNEL
    if lib is None or not 1 <= n_contacts <= 128:
        return None
    prob = _CProblem(nw=n_contacts, CH=float(CH), tol=float(tol), maxit=int(maxit))
    it = ctypes.c_int(0)
    pp, pit, call = ctypes.byref(prob), ctypes.addressof(it), lib.tt_contact_newton

    def newton(F: np.ndarray, G: np.ndarray, dstar: np.ndarray) -> tuple[bool, int]:
        ok = call(pp, F.ctypes.data, G.ctypes.data, dstar.ctypes.data, pit)
        return ok == 1, it.value

    newton.keep = prob
    return newton


def track_residual(track, zk: np.ndarray, zc: np.ndarray, r: np.ndarray):
    """The kernel's :math:`r = -(K z_k + C z_c)` of ``track`` on the float64 vectors ``zk``,
    ``zc`` and ``r`` (n_dof,), in place: returns a function of no argument that overwrites
    ``r`` from the current ``zk`` and ``zc``, or None when the kernel (or its
    ``tt_track_residual``) is not built.  Agrees with the sparse product to round-off.
    The three vectors must stay alive and in place while the function is used.
    """
    lib = _KERNEL
    if lib is None:
        return None
    n, bw = track.n_dof, track.half_bandwidth
    for x in (zk, zc, r):
        if not (x.dtype == np.float64 and x.flags.c_contiguous and x.shape == (n,)):
            raise ValueError("track_residual needs contiguous float64 vectors of the track's DOFs")
    keep = [zk, zc, r]

    def ptr(x, kind):
        x = np.ascontiguousarray(x, dtype=kind)
        if x.size == 0:
            x = np.zeros(1, dtype=kind)
        keep.append(x)
        return x.ctypes.data_as(_dp if kind == np.float64 else _ip)

    Ccoo = track.C.tocoo()
    prob = _CProblem(n=n, bw=bw, Kd=ptr(_diagonals(track.banded(track.K), bw), np.float64),
                     cnnz=Ccoo.nnz, ci=ptr(Ccoo.row, np.int32), cj=ptr(Ccoo.col, np.int32),
                     cv=ptr(Ccoo.data, np.float64))
    pp, call = ctypes.byref(prob), lib.tt_track_residual
    zp, cp, rp = (x.ctypes.data_as(_dp) for x in (zk, zc, r))

    def residual() -> None:
        call(pp, zp, cp, rp)

    residual.keep = (keep, prob)
    return residual
