"""The product of every 3D vehicle builder, :class:`Vehicle3DModel`: a linear multibody vehicle
that runs on two rails.

Only what the track interaction needs is fixed here: the matrices of the vehicle alone and, for
each wheel–rail contact, the linear map from the vehicle's DOFs to the wheel's vertical
displacement at that contact, with the rail (left or right) and the position along the track.
The vehicle's own DOFs (bounce, pitch, roll, lateral, yaw of each body) and their sign
conventions are the builder's, documented in its module.

Conventions shared with the 2D family: x points in the direction of travel, vertical
displacements and forces are **positive down**; rail index 0 is the **left** rail and 1 the
**right** rail seen in the direction of travel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LEFT_RAIL", "RIGHT_RAIL", "CONTACT_SPACING_M", "Vehicle3DModel"]

#: Rail index of the left rail (seen in the direction of travel).
LEFT_RAIL = 0
#: Rail index of the right rail.
RIGHT_RAIL = 1

#: Lateral distance between the left and right wheel–rail contact points of a wheelset, m: the
#: nominal 1.500 m of standard gauge (1 435 mm between the rails' gauge faces plus the distance
#: from each gauge face to the running band's centre).  The two-rail track puts its rail axes at
#: the same spacing, so a wheel runs over its rail's axis.
CONTACT_SPACING_M = 1.5


@dataclass(frozen=True)
class Vehicle3DModel:
    """A linear 3D vehicle model on two rails (SI units, vertical positive down).

    Attributes
    ----------
    name : str
        Model name (e.g. ``ice3-3d``).
    preset : str
        Name of the preset the data came from.
    dof_names : tuple of str
        One name per DOF, e.g. ``("body_lateral", "body_bounce", "body_roll", ...)``; the units
        follow the DOF (m for translations, rad for rotations).
    M, C, K : ndarray, shape (n, n)
        Mass, damping and stiffness matrices of the vehicle alone (no contact spring), symmetric;
        M positive definite.
    contact_map : ndarray, shape (n_contacts, n)
        Row *i* maps the DOF vector q to the vertical displacement (m, positive down) of the wheel
        at contact *i*: ``w_i = contact_map[i] @ q``.  The contact force :math:`F_i` (compression
        positive) acts on the vehicle as the generalised load ``-contact_map.T @ F``.
    wheel_offsets_m : ndarray, shape (n_contacts,)
        Position of each contact along the track relative to the leading axle, m: 0 for the
        leading axle's two contacts, negative behind it (non-increasing over axles).
    wheel_rails : tuple of int
        Rail of each contact: :data:`LEFT_RAIL` or :data:`RIGHT_RAIL`.
    gravity_n : ndarray, shape (n,)
        Constant external load on the DOFs, N (positive down on vertical DOFs): the weights.
    static_wheel_loads_n : ndarray, shape (n_contacts,)
        Contact force of each wheel at static equilibrium on rigid, level rails, N (compression
        positive).
    wheel_radius_m : float
        Wheel rolling radius, m.
    hertz_coefficient : float or None
        The preset's Hertz constant C_H, N/m^1.5, when it states one.
    """

    name: str
    preset: str
    dof_names: tuple[str, ...]
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    contact_map: np.ndarray
    wheel_offsets_m: np.ndarray
    wheel_rails: tuple[int, ...]
    gravity_n: np.ndarray
    static_wheel_loads_n: np.ndarray
    wheel_radius_m: float
    hertz_coefficient: float | None = None

    def __post_init__(self) -> None:
        for name in ("M", "C", "K", "contact_map", "wheel_offsets_m", "gravity_n", "static_wheel_loads_n"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        n = len(self.dof_names)
        for name in ("M", "C", "K"):
            if getattr(self, name).shape != (n, n):
                raise ValueError(f"{name} must be {n}×{n}, got {getattr(self, name).shape}")
        n_c = len(self.wheel_offsets_m)
        if self.contact_map.shape != (n_c, n):
            raise ValueError(f"contact_map must be {n_c}×{n}, got {self.contact_map.shape}")
        if len(self.wheel_rails) != n_c or any(r not in (LEFT_RAIL, RIGHT_RAIL) for r in self.wheel_rails):
            raise ValueError("wheel_rails must give 0 (left) or 1 (right) for every contact")
        if self.gravity_n.shape != (n,) or self.static_wheel_loads_n.shape != (n_c,):
            raise ValueError("gravity_n must have one entry per DOF and static_wheel_loads_n one per contact")

    @property
    def n_dofs(self) -> int:
        """Number of DOFs n."""
        return len(self.dof_names)

    @property
    def n_contacts(self) -> int:
        """Number of wheel–rail contacts (two per wheelset)."""
        return len(self.wheel_offsets_m)
