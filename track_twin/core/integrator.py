r"""HHT-α time integration (Hilber, Hughes & Taylor 1977) with a constant step.

For :math:`M\ddot u + C\dot u + K u = f(t)` the HHT-α method solves, at each step,

.. math::
    M a_{n+1} + (1+\alpha) C v_{n+1} - \alpha C v_n + (1+\alpha) K u_{n+1} - \alpha K u_n
    = (1+\alpha) f_{n+1} - \alpha f_n

with Newmark's updates :math:`u_{n+1} = u_n + \Delta t\,v_n + \Delta t^2[(\tfrac12-\beta)a_n + \beta a_{n+1}]`,
:math:`v_{n+1} = v_n + \Delta t[(1-\gamma)a_n + \gamma a_{n+1}]`, :math:`\beta = (1-\alpha)^2/4`,
:math:`\gamma = \tfrac12 - \alpha`, :math:`\alpha \in [-1/3, 0]`.  At :math:`\alpha = 0` this is
Newmark's average-acceleration rule (energy-conserving, no numerical damping); :math:`\alpha < 0`
damps the high frequencies only, with the spectral radius at infinite frequency
:math:`\rho_\infty = (1+\alpha)/(1-\alpha)`, while keeping second-order accuracy.

The stepping loop itself is written once, in acceleration form with the effective matrix
:math:`A = M + (1+\alpha)\gamma\Delta t\,C + (1+\alpha)\beta\Delta t^2 K`, in
:mod:`track_twin.core.passage` (numpy reference and compiled kernel); the vehicle and the contact
plug into that loop.  This module holds the parameters and the method's coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Config, param

__all__ = ["IntegrationConfig", "hht_coefficients", "spectral_radius"]


@dataclass(frozen=True)
class IntegrationConfig(Config):
    """Time-integration parameters."""

    SECTION = "integration"

    dt_s: float = param(1.0e-4, unit="s", doc="constant time step", gt=0.0, le=0.1)
    alpha: float = param(
        -0.1,
        unit="-",
        doc="HHT alpha in [-1/3, 0]; 0 is Newmark average acceleration "
        "(-0.1 damps spurious high-frequency response, rho_inf = 0.82)",
        ge=-1.0 / 3.0 - 1e-12,
        le=0.0,
    )
    newton_tolerance_n: float = param(
        1e-6, unit="N", doc="contact Newton tolerance on the force increment", gt=0.0
    )
    newton_max_iterations: int = param(
        30, unit="-", doc="contact Newton iterations before the step is declared failed", ge=1, le=1000
    )


def hht_coefficients(alpha: float) -> tuple[float, float]:
    """Newmark ``(beta, gamma)`` of HHT-α: ``((1 - α)²/4, 1/2 - α)``."""
    return (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha


def spectral_radius(alpha: float, omega_dt: np.ndarray) -> np.ndarray:
    r"""Spectral radius of the HHT-α amplification matrix for an undamped SDOF oscillator.

    Parameters
    ----------
    alpha : float
        HHT parameter.
    omega_dt : array_like
        :math:`\omega\Delta t` (rad).

    Returns
    -------
    ndarray
        :math:`\max|\lambda_i|` of the 3×3 amplification matrix acting on
        :math:`(u, \Delta t\,v, \Delta t^2 a)` (1 means no numerical damping).
    """
    beta, gamma = hht_coefficients(alpha)
    out = []
    for x in np.atleast_1d(np.asarray(omega_dt, dtype=float)):
        w2 = x * x
        # one step of  a1 + (1+al) w2 u1 - al w2 u0 = 0 with Newmark updates, in scaled variables
        amp = np.zeros((3, 3))
        for j, e in enumerate(np.eye(3)):
            u0, v0, a0 = e  # (u, dt v, dt^2 a)
            ut = u0 + v0 + (0.5 - beta) * a0
            vt = v0 + (1 - gamma) * a0
            a1 = -((1 + alpha) * w2 * ut - alpha * w2 * u0) / (1 + (1 + alpha) * beta * w2)
            amp[:, j] = (ut + beta * a1, vt + gamma * a1, a1)
        out.append(np.max(np.abs(np.linalg.eigvals(amp))))
    return np.array(out)
