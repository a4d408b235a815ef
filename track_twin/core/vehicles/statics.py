"""Static pose of a vehicle with its wheels held at given displacements."""

from __future__ import annotations

from dataclasses import dataclass

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .model import VehicleModel

__all__ = ["StaticState", "static_state"]


@dataclass(frozen=True)
class StaticState:
    """Static equilibrium of a vehicle with its wheels held at given displacements.

    Attributes
    ----------
    u_m : ndarray, shape (n,)
        Static displacements (m or rad, positive down / front end down).
    contact_forces_n : ndarray, shape (n_wheels,)
        Upward force each wheel needs (= contact force, compression positive), N.
    """

    u_m: np.ndarray
    contact_forces_n: np.ndarray


def static_state(vehicle: VehicleModel, wheel_displacements_m=None) -> StaticState:
    r"""Static equilibrium with the wheel DOFs prescribed.

    .. math::

        K_{ff} u_f = g_f - K_{fw} u_w, \qquad P = g_w - K_{wf} u_f - K_{ww} u_w

    Parameters
    ----------
    vehicle : VehicleModel or any object with ``K``, ``gravity_n``, ``wheel_dofs`` and
        ``static_wheel_loads_n`` (:class:`track_twin.core.passage.VehicleLike`)
    wheel_displacements_m : array_like, shape (n_wheels,), optional
        Wheel displacements, m (positive down); default 0 (rigid, level rail).  A passage
        places its vehicle with this function, the wheels at the rail under them + Hertz
        compression.

    Returns
    -------
    StaticState
        For the moving force, ``u_m`` is empty and the contact force is the applied load.
    """
    K, g = np.asarray(vehicle.K, dtype=float), np.asarray(vehicle.gravity_n, dtype=float)
    n = K.shape[0]
    if n == 0:
        return StaticState(np.zeros(0), np.array(vehicle.static_wheel_loads_n, dtype=float))
    w = np.asarray(vehicle.wheel_dofs, dtype=int)
    f = np.setdiff1d(np.arange(n), w)
    uw = np.zeros(len(w)) if wheel_displacements_m is None else np.asarray(wheel_displacements_m, float)
    u = np.zeros(n)
    u[w] = uw
    if len(f):
        u[f] = np.linalg.solve(K[np.ix_(f, f)], g[f] - K[np.ix_(f, w)] @ uw)
    P = g[w] - K[w] @ u
    return StaticState(u, P)
