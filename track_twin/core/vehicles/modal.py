"""Eigenfrequencies, damping ratios and mode shapes of a vehicle model."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..contact import linearised_stiffness
from ..errors import ConfigError
from .model import VehicleModel

__all__ = ["Modes", "modes"]


@dataclass(frozen=True)
class Modes:
    """Natural modes of a vehicle model.

    Attributes
    ----------
    vehicle : str
        Model name.
    support : str
        ``"rail"`` (wheels on a rigid rail through the Hertz spring linearised at the static
        wheel load) or ``"fixed"`` (wheel DOFs held at zero).
    dof_names : tuple of str
        The model's DOF names (rows of ``shapes``).
    frequencies_hz : ndarray, shape (m,)
        Undamped natural frequencies, Hz, ascending.
    damping_ratios : ndarray, shape (m,)
        Modal damping ratios :math:`\\zeta_i = \\phi_i^T C \\phi_i / (2\\omega_i \\phi_i^T M \\phi_i)`
        (exact for classically damped systems, the usual first-order estimate otherwise).
    shapes : ndarray, shape (n, m)
        Mode shapes (m and rad per DOF), each column scaled so its largest-magnitude entry is
        +1; wheel rows are 0 for ``support="fixed"``.
    energy_shares : ndarray, shape (n, m)
        Share of each DOF in the mode's kinetic energy, :math:`\\phi_{ij}^2 M_{ii} / \\phi_j^T M \\phi_j`.
    dominant_dofs : tuple of str
        The DOF with the largest energy share, per mode.
    hertz_coefficient : float or None
        C_H used, N/m^1.5 (None for ``fixed``).
    contact_stiffness_n_per_m : ndarray, shape (n_wheels,)
        Linearised Hertz stiffness at each wheel (empty for ``fixed``), N/m.
    """

    vehicle: str
    support: str
    dof_names: tuple[str, ...]
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    energy_shares: np.ndarray
    dominant_dofs: tuple[str, ...]
    hertz_coefficient: float | None
    contact_stiffness_n_per_m: np.ndarray


def modes(vehicle: VehicleModel, C_H: float | None = None, support: str = "rail") -> Modes:
    r"""Eigenfrequencies and mode shapes of a vehicle model.

    Solves :math:`(K_s - \omega^2 M)\phi = 0` with

    * ``support="rail"``: :math:`K_s = K + \mathrm{diag}_w(k_H)`, the wheels on a rigid rail
      through the Hertz spring linearised at each static wheel load,
      :math:`k_H = \tfrac32 C_H^{2/3} P_0^{1/3}` (how the paper's 220.9 Hz arises);
    * ``support="fixed"``: the wheel DOFs held at zero (only the suspended DOFs move).

    Parameters
    ----------
    vehicle : VehicleModel
    C_H : float, optional
        Hertz constant, N/m^1.5; required for ``support="rail"``.
    support : {"rail", "fixed"}

    Returns
    -------
    Modes
        Empty arrays for a model without DOFs (moving force) and, on fixed wheels, for the
        moving mass.
    """
    if support not in ("rail", "fixed"):
        raise ConfigError(f"`support` must be one of rail, fixed, got {support!r}")
    n = vehicle.n_dofs
    K = vehicle.K.copy()
    k_h = np.zeros(0)
    if support == "rail":
        if C_H is None:
            raise ConfigError("a Hertz constant C_H is needed for modes on the rail")
        if n:
            k_h = np.atleast_1d(linearised_stiffness(vehicle.static_wheel_loads_n, C_H))
            wd = np.asarray(vehicle.wheel_dofs, dtype=int)
            K[wd, wd] += k_h
        active = np.arange(n)
    else:
        active = np.asarray(vehicle.free_dofs, dtype=int)
    m = len(active)
    shapes = np.zeros((n, m))
    freqs = np.zeros(m)
    zeta = np.zeros(m)
    if m:
        Ma = vehicle.M[np.ix_(active, active)]
        lam, phi = scipy.linalg.eigh(K[np.ix_(active, active)], Ma)
        omega = np.sqrt(np.clip(lam, 0.0, None))
        freqs = omega / (2.0 * math.pi)
        shapes[active] = phi
        Ca = vehicle.C[np.ix_(active, active)]
        modal_m = np.einsum("ij,ik,kj->j", phi, Ma, phi)
        modal_c = np.einsum("ij,ik,kj->j", phi, Ca, phi)
        with np.errstate(divide="ignore", invalid="ignore"):
            zeta = np.where(omega > 0.0, modal_c / (2.0 * omega * modal_m), np.inf)
        idx = np.argmax(np.abs(shapes), axis=0)
        shapes = shapes / shapes[idx, np.arange(m)]
    mass_diag = np.diag(vehicle.M)
    energy = shapes**2 * mass_diag[:, None]
    tot = energy.sum(axis=0)
    energy = energy / np.where(tot > 0, tot, 1.0)
    dominant = tuple(vehicle.dof_names[i] for i in np.argmax(energy, axis=0)) if m else ()
    return Modes(
        vehicle=vehicle.name,
        support=support,
        dof_names=vehicle.dof_names,
        frequencies_hz=freqs,
        damping_ratios=zeta,
        shapes=shapes,
        energy_shares=energy,
        dominant_dofs=dominant,
        hertz_coefficient=float(C_H) if support == "rail" and C_H is not None else None,
        contact_stiffness_n_per_m=k_h,
    )
