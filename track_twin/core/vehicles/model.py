"""The product of every vehicle builder, :class:`VehicleModel`, and the names of the models
and shipped presets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GRAVITY_M_S2", "MODEL_NAMES", "SHORTHANDS", "BUILTIN_PRESETS", "VehicleModel", "vehicle_names"]


#: Gravitational acceleration used for weights, m/s².
GRAVITY_M_S2 = 9.81

#: The six vehicle models.
MODEL_NAMES: tuple[str, ...] = (
    "moving-force",
    "moving-mass",
    "quarter-bogie",
    "half-bogie",
    "half-vehicle",
    "train",
)

#: CLI shorthands: name -> (model, preset).
SHORTHANDS: dict[str, tuple[str, str]] = {"paper-quarter-bogie": ("quarter-bogie", "paper-quarter-bogie")}

#: Presets shipped in ``track_twin/data/vehicles/<name>.yaml``.
BUILTIN_PRESETS: tuple[str, ...] = ("ice3", "paper-quarter-bogie")

def vehicle_names() -> tuple[str, ...]:
    """Every name :func:`build_vehicle` accepts: the six models, then the shorthands."""
    return MODEL_NAMES + tuple(SHORTHANDS)


# ------------------------------------------------------------------------------------------------
# The product
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VehicleModel:
    """A linear vehicle model in the vertical plane (SI units, positive down).

    Attributes
    ----------
    name : str
        Model name (``quarter-bogie``, ...).
    preset : str
        Name of the preset the data came from.
    dof_names : tuple of str
        One name per DOF, e.g. ``("body_bounce", "body_pitch", ..., "wheel_4")``; bounce and
        wheel DOFs in m (positive down), pitch DOFs in rad (positive front end down).
    M, C, K : ndarray, shape (n, n)
        Mass (kg, kg·m²), damping (N·s/m, N·m·s/rad, ...) and stiffness (N/m, N·m/rad, ...)
        matrices of the vehicle alone (no contact spring).  M is diagonal.
    wheel_dofs : tuple of int
        Index of each wheel's vertical DOF, leading wheel first (empty for the moving force).
    wheel_offsets_m : ndarray, shape (n_wheels,)
        Position of each wheel along the track relative to the leading wheel, m: 0 for the
        first, negative behind it (non-increasing).
    gravity_n : ndarray, shape (n,)
        Constant external load on the DOFs, N (positive down): weights :math:`m g` on bounce
        and wheel DOFs plus any carried static load; 0 on pitch DOFs (centres of gravity at the
        body centres).
    static_wheel_loads_n : ndarray, shape (n_wheels,)
        Contact force of each wheel at static equilibrium on a rigid rail, N (compression
        positive); for the moving force, the applied load.
    wheel_radius_m : float
        Wheel rolling radius, m.
    hertz_coefficient : float or None
        The preset's Hertz constant C_H, N/m^1.5, when it states one (see
        :meth:`track_twin.core.contact.ContactConfig.coefficient`).
    """

    name: str
    preset: str
    dof_names: tuple[str, ...]
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    wheel_dofs: tuple[int, ...]
    wheel_offsets_m: np.ndarray
    gravity_n: np.ndarray
    static_wheel_loads_n: np.ndarray
    wheel_radius_m: float
    hertz_coefficient: float | None = None

    def __post_init__(self) -> None:
        for name in ("M", "C", "K", "wheel_offsets_m", "gravity_n", "static_wheel_loads_n"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_dofs(self) -> int:
        """Number of DOFs n."""
        return len(self.dof_names)

    @property
    def n_wheels(self) -> int:
        """Number of wheels (contact points)."""
        return len(self.wheel_offsets_m)

    @property
    def free_dofs(self) -> tuple[int, ...]:
        """Indices of the DOFs that are not wheel DOFs."""
        w = set(self.wheel_dofs)
        return tuple(i for i in range(self.n_dofs) if i not in w)
