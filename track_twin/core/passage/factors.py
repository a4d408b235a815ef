"""Factors of the HHT-α step matrix, computed once per (track, dt, α) and cached per track.

Every passage over the same track with the same step (a prediction's 21, a sweep's) reuses
them, together with the run-in states and the windowed columns of :math:`A_t^{-1}` computed
with them.  The cache is a :class:`weakref.WeakKeyDictionary` keyed by the :class:`Track`, so
it lives exactly as long as the track does.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded

from ..integrator import hht_coefficients
from ..track import Track

__all__ = ["StepFactors", "step_factors", "effective_matrix", "dof_period"]


def effective_matrix(track: Track, dt: float, alpha: float) -> sp.csr_matrix:
    """A_t = M + (1 + α) γ dt C + (1 + α) β dt² K."""
    beta, gamma = hht_coefficients(alpha)
    return (track.M + (1 + alpha) * gamma * dt * track.C + (1 + alpha) * beta * dt * dt * track.K).tocsr()


@dataclass
class StepFactors:
    """What every passage over one track with one (dt, α) shares.

    Attributes
    ----------
    A_t : csr_matrix (n, n)
        Effective matrix of the acceleration form, :func:`effective_matrix`.
    U_ab : ndarray (bw + 1, n)
        Its Cholesky factor, upper banded (LAPACK form).
    K_ab, C_ab : ndarray (bw + 1, n)
        Stiffness and damping, upper banded.
    columns : (win_lo, cols, W) or None
        Windowed columns of :math:`A_t^{-1}` (:func:`inverse_columns`), extended on demand by
        :meth:`columns_for`; ``have`` marks the DOFs whose column is stored.
    split : dict or None
        The C kernel's split factor of ``A_t`` (built by :mod:`.kernel` on first use).
    run_ins : dict
        Run-in start states by (run-in length, first two rows of wheel positions, loads).
    """

    A_t: sp.csr_matrix
    U_ab: np.ndarray
    K_ab: np.ndarray
    C_ab: np.ndarray
    columns: tuple[np.ndarray, np.ndarray, int] | None = None
    have: np.ndarray | None = None
    split: dict[str, Any] | None = None
    run_ins: dict[tuple, Any] = field(default_factory=dict)

    def columns_for(self, track: Track, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Windowed columns of A_t^-1 covering ``dofs``, computed on first demand and extended
        when a later passage needs more (the run-in and the passage share them)."""
        if self.columns is None:
            self.columns = inverse_columns(track, self.U_ab, dofs)
            self.have = np.zeros(track.n_dof, dtype=bool)
            self.have[dofs] = True
            return self.columns
        win_lo, cols, W = self.columns
        missing = dofs[~self.have[dofs]]
        if missing.size:
            _, more, _ = inverse_columns(track, self.U_ab, missing)
            cols[missing] = more[missing]
            self.have[missing] = True
        return win_lo, cols, W


_CACHE: "weakref.WeakKeyDictionary[Track, dict[tuple[float, float], StepFactors]]" = weakref.WeakKeyDictionary()


def step_factors(track: Track, dt: float, alpha: float) -> StepFactors:
    """The :class:`StepFactors` of (track, dt, α), computed on first use."""
    by_step = _CACHE.setdefault(track, {})
    key = (float(dt), float(alpha))
    if key not in by_step:
        A_t = effective_matrix(track, dt, alpha)
        by_step[key] = StepFactors(
            A_t=A_t, U_ab=cholesky_banded(track.banded(A_t), lower=False),
            K_ab=track.banded(track.K), C_ab=track.banded(track.C),
        )
    return by_step[key]


def inverse_columns(track: Track, U_ab: np.ndarray, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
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
    period = dof_period(track)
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




def dof_period(track: Track) -> int:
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
