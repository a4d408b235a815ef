r"""Hertz wheel–rail contact (the paper's eq. 2): force law, its derivative and linearisation.

The vertical wheel–rail contact is a non-linear spring that only pushes:

.. math::

    F = C_H \, \max(\delta, 0)^{3/2}, \qquad
    C_H = \frac{2E}{3(1-\nu^2)} \, (r_r \, r_w)^{1/4},

with :math:`\delta` the contact **compression** (m, positive when wheel and rail overlap, i.e.
wheel displacement minus rail displacement minus the rail-top irregularity, all positive down),
:math:`F` the contact force (N, positive in compression: down on the rail, up on the wheel),
:math:`E` (Pa) and :math:`\nu` the steel's Young modulus and Poisson ratio, :math:`r_w` the wheel
rolling radius and :math:`r_r` the rail head's transverse radius (m).  With E = 210 GPa,
ν = 0.3, r_w = 0.46 m, r_r = 0.30 m this gives C_H ≈ 9.38e10 N/m^1.5 (the paper's eq. 2 with these values: ≈ 9.4e10).

Linearised about a static load :math:`F_0` (how the paper's 220.9 Hz wheel mode arises):

.. math::

    k_H = \left.\frac{dF}{d\delta}\right|_{F_0} = \tfrac32 C_H \delta_0^{1/2}
        = \tfrac32 C_H^{2/3} F_0^{1/3}, \qquad \delta_0 = (F_0 / C_H)^{2/3}.

Contact loss (δ ≤ 0 → F = 0) and re-contact follow from the ``max``; the coupled solver
(:mod:`track_twin.core.passage`) evaluates :func:`force` and :func:`dforce` inside its Newton
iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, InputError
from .params import Config, param

__all__ = [
    "ContactConfig",
    "hertz_coefficient",
    "force",
    "dforce",
    "static_compression",
    "linearised_stiffness",
]


def hertz_coefficient(E: float, nu: float, r_rail: float, r_wheel: float) -> float:
    r"""Hertz constant of the wheel–rail contact (paper eq. 2).

    .. math:: C_H = \frac{2E}{3(1-\nu^2)} (r_r r_w)^{1/4}

    Parameters
    ----------
    E : float
        Young's modulus of wheel and rail steel, Pa (> 0).
    nu : float
        Poisson's ratio, - (in [0, 0.5)).
    r_rail : float
        Transverse radius of the rail head, m (> 0).
    r_wheel : float
        Wheel rolling radius, m (> 0).

    Returns
    -------
    float
        :math:`C_H` in N/m^1.5.

    Raises
    ------
    ConfigError
        If an argument is out of its range (named in the message).
    """
    for name, value, unit in (("E", E, "Pa"), ("r_rail", r_rail, "m"), ("r_wheel", r_wheel, "m")):
        if not np.isfinite(value) or value <= 0.0:
            raise ConfigError(f"`{name}` must be > 0 {unit}, got {value!r}")
    if not np.isfinite(nu) or not 0.0 <= nu < 0.5:
        raise ConfigError(f"`nu` must be in [0, 0.5), got {nu!r}")
    return float(2.0 * E / (3.0 * (1.0 - nu**2)) * (r_rail * r_wheel) ** 0.25)


def _check_coefficient(C_H: float) -> float:
    if not np.isfinite(C_H) or C_H <= 0.0:
        raise ConfigError(f"`C_H` must be > 0 N/m^1.5, got {C_H!r}")
    return float(C_H)


def force(delta, C_H: float):
    r"""Hertz contact force :math:`F = C_H \max(\delta, 0)^{3/2}` (vectorised).

    Parameters
    ----------
    delta : float or array_like
        Contact compression, m (positive = wheel pressed into the rail; ≤ 0 = no contact).
    C_H : float
        Hertz constant, N/m^1.5.

    Returns
    -------
    float or ndarray
        Contact force, N (≥ 0, compressive), same shape as ``delta``.
    """
    C_H = _check_coefficient(C_H)
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    out = C_H * d * np.sqrt(d)
    return float(out) if out.ndim == 0 else out


def dforce(delta, C_H: float):
    r"""Derivative of the Hertz force, :math:`dF/d\delta = \tfrac32 C_H \max(\delta,0)^{1/2}`.

    Parameters
    ----------
    delta : float or array_like
        Contact compression, m.
    C_H : float
        Hertz constant, N/m^1.5.

    Returns
    -------
    float or ndarray
        Tangent contact stiffness, N/m (0 out of contact), same shape as ``delta``.
    """
    C_H = _check_coefficient(C_H)
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    out = 1.5 * C_H * np.sqrt(d)
    return float(out) if out.ndim == 0 else out


def _check_load(F) -> np.ndarray:
    f = np.asarray(F, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0.0):
        raise InputError(f"contact force must be finite and >= 0 N (Hertz contact cannot pull), got {F!r}")
    return f


def static_compression(F, C_H: float):
    r"""Compression under a static contact force, :math:`\delta_0 = (F/C_H)^{2/3}`.

    Parameters
    ----------
    F : float or array_like
        Contact force, N (≥ 0).
    C_H : float
        Hertz constant, N/m^1.5.

    Returns
    -------
    float or ndarray
        Compression, m (≥ 0); the inverse of :func:`force` on F ≥ 0.

    Raises
    ------
    InputError
        If a force is negative or not finite.
    """
    C_H = _check_coefficient(C_H)
    out = np.cbrt(_check_load(F) / C_H) ** 2  # cube root first: no underflow of tiny loads
    return float(out) if out.ndim == 0 else out


def linearised_stiffness(F, C_H: float):
    r"""Tangent stiffness of the Hertz spring at a static load, :math:`k_H = 1.5\,C_H^{2/3}F^{1/3}`.

    Parameters
    ----------
    F : float or array_like
        Static contact force, N (≥ 0).
    C_H : float
        Hertz constant, N/m^1.5.

    Returns
    -------
    float or ndarray
        Stiffness, N/m; equal to ``dforce(static_compression(F, C_H), C_H)``.

    Raises
    ------
    InputError
        If a force is negative or not finite.
    """
    C_H = _check_coefficient(C_H)
    out = 1.5 * np.cbrt(C_H**2 * _check_load(F))
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class ContactConfig(Config):
    r"""Wheel–rail contact parameters (section ``contact:`` of a config file, SI units).

    The Hertz constant used is chosen, first match wins:

    1. ``hertz_coefficient_n_per_m1_5`` when given;
    2. the vehicle preset's own constant when it states one and ``use_preset_coefficient`` is
       true (``paper-quarter-bogie``: 1.356e11 N/m^1.5, the value that reproduces the paper's
       220.9 Hz);
    3. paper eq. 2 from ``youngs_modulus_pa``, ``poisson_ratio``, ``rail_radius_m`` and the wheel
       radius (``wheel_radius_m``, else the vehicle's).

    See :meth:`coefficient`.
    """

    SECTION = "contact"

    youngs_modulus_pa: float = param(210e9, unit="Pa", doc="wheel/rail steel Young's modulus E", gt=0.0)
    poisson_ratio: float = param(0.3, unit="-", doc="wheel/rail steel Poisson ratio", ge=0.0, lt=0.5)
    wheel_radius_m: float | None = param(
        None, unit="m", doc="wheel rolling radius r_w; null: the vehicle preset's", gt=0.0
    )
    rail_radius_m: float = param(0.30, unit="m", doc="transverse radius of the rail head r_r", gt=0.0)
    hertz_coefficient_n_per_m1_5: float | None = param(
        None, unit="N/m^1.5", doc="given Hertz constant C_H (overrides the formula and the preset)", gt=0.0
    )
    use_preset_coefficient: bool = param(
        True, unit="-", doc="use the vehicle preset's C_H when it states one (else the formula)"
    )

    def coefficient(
        self, wheel_radius_m: float | None = None, preset_coefficient: float | None = None
    ) -> float:
        """The Hertz constant C_H to use, N/m^1.5 (rule in the class docstring).

        Parameters
        ----------
        wheel_radius_m : float, optional
            The vehicle's wheel radius, m; used when ``self.wheel_radius_m`` is null.
        preset_coefficient : float, optional
            The vehicle preset's C_H, N/m^1.5, if it states one.

        Raises
        ------
        ConfigError
            When the formula is needed and no wheel radius is known.
        """
        if self.hertz_coefficient_n_per_m1_5 is not None:
            return self.hertz_coefficient_n_per_m1_5
        if preset_coefficient is not None and self.use_preset_coefficient:
            return _check_coefficient(preset_coefficient)
        r_w = self.wheel_radius_m if self.wheel_radius_m is not None else wheel_radius_m
        if r_w is None:
            raise ConfigError("`contact.wheel_radius_m` is needed to compute the Hertz constant")
        return hertz_coefficient(self.youngs_modulus_pa, self.poisson_ratio, self.rail_radius_m, r_w)

    def source(self, preset_coefficient: float | None = None) -> str:
        """Where :meth:`coefficient` takes C_H from: ``"given"``, ``"preset"`` or ``"formula"``."""
        if self.hertz_coefficient_n_per_m1_5 is not None:
            return "given"
        if preset_coefficient is not None and self.use_preset_coefficient:
            return "preset"
        return "formula"
