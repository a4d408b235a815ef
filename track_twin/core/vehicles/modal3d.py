r"""Natural modes of a 3D vehicle (:class:`~.model3d.Vehicle3DModel`) and a description of each
mode read from its shape.

The description comes from the mode's kinetic energy :math:`T_i = \tfrac12\omega^2\phi_i(M\phi)_i`
split by DOF, grouped by body (carbody, bogie 1, …, wheelset 4: the DOF name up to its last
``_``) and by motion (lateral, bounce, roll, pitch, yaw: the last part):

* the **dominant body** is the one with the largest share; its motions holding at least
  :data:`MOTION_SHARE` of that body's energy are named, largest first (``carbody lateral +
  roll``); two bodies of the same kind (the bogies, the wheelsets) each holding at least
  :data:`PAIR_SHARE` of the larger one's energy are named together (``bogies 1 + 2 pitch``);
* every other kind of body holding at least :data:`OTHER_SHARE` of the mode's energy is added
  with its dominant motion (``carbody yaw with bogie lateral``);
* a carbody mode that combines lateral and roll is a **sway** mode: its roll centre (the height
  at which the carbody does not move laterally, :math:`h_{rc} = h_{cg} - v/\phi`) tells the
  two apart — **lower sway** when it lies below the carbody's centre of gravity (the body
  swings laterally and rolls, its top moving most), **upper sway** when it lies above (the body
  rolls about a high centre, its bottom swinging most).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..contact import linearised_stiffness
from ..errors import ConfigError
from .model3d import Vehicle3DModel

__all__ = ["Modes3D", "modes3d", "MOTION_SHARE", "PAIR_SHARE", "OTHER_SHARE", "SWAY_SHARE"]

#: A motion is named for the dominant body when it holds this share of that body's energy.
MOTION_SHARE = 0.03
#: The second body of a pair (bogies, wheelsets) is named with the first above this ratio.
PAIR_SHARE = 0.5
#: Another kind of body is named ("with …") above this share of the mode's energy.
OTHER_SHARE = 0.15
#: A carbody mode is a sway mode when lateral and roll each hold this share of its energy.
SWAY_SHARE = 0.02

_LABEL = {"body": "carbody", "bogie": "bogie", "wheelset": "wheelset"}


@dataclass(frozen=True)
class Modes3D:
    r"""Natural modes of a 3D vehicle.

    Attributes
    ----------
    vehicle : str
        Model name.
    support : str
        ``"rail"`` (each contact on a rigid rail through the Hertz spring linearised at its
        static load) or ``"fixed"`` (the wheel DOFs held: every DOF the contact map uses).
    dof_names : tuple of str
    frequencies_hz : ndarray, shape (m,)
        Undamped natural frequencies, Hz, ascending (all of them; see ``f_max_hz``).
    damping_ratios : ndarray, shape (m,)
        :math:`\zeta = \phi^T C\phi / (2\omega\,\phi^T M\phi)` (first-order estimate).
    shapes : ndarray, shape (n, m)
        Mode shapes (m and rad), largest-magnitude entry +1.
    energy_shares : ndarray, shape (n, m)
        Share of each DOF in the mode's kinetic energy.
    body_energy_shares : dict of str to ndarray, shape (m,)
        Share of each body (``body``, ``bogie_1``, …) in the mode's kinetic energy.
    descriptions : tuple of str
        What each mode is, from its shape (module docstring).
    roll_centre_heights_m : ndarray, shape (m,)
        Height above rail of the carbody's roll centre, m (NaN when the carbody does not roll
        appreciably in the mode or the model has no carbody lateral and roll DOFs).
    hertz_coefficient : float or None
        C_H used, N/m^1.5 (None for ``fixed``).
    contact_stiffness_n_per_m : ndarray, shape (n_contacts,)
        Linearised Hertz stiffness at each contact (empty for ``fixed``), N/m.
    """

    vehicle: str
    support: str
    dof_names: tuple[str, ...]
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    energy_shares: np.ndarray
    body_energy_shares: dict[str, np.ndarray]
    descriptions: tuple[str, ...]
    roll_centre_heights_m: np.ndarray
    hertz_coefficient: float | None
    contact_stiffness_n_per_m: np.ndarray

    def below(self, f_max_hz: float) -> np.ndarray:
        """Indices of the modes at or below ``f_max_hz``."""
        return np.flatnonzero(self.frequencies_hz <= f_max_hz)


def _split(name: str) -> tuple[str, str]:
    body, _, motion = name.rpartition("_")
    return body, motion


def _kind(body: str) -> tuple[str, str]:
    """("bogie", "1") for ``bogie_1``, ("body", "") for ``body``."""
    kind, _, number = body.partition("_")
    return kind, number


def modes3d(
    vehicle: Vehicle3DModel, C_H: float | None = None, support: str = "rail", body_cog_height_m: float | None = None
) -> Modes3D:
    r"""Undamped modes of a 3D vehicle, each with a description from its shape.

    Solves :math:`(K_s - \omega^2 M)\phi = 0` with

    * ``support="rail"``: :math:`K_s = K + A^T\,\mathrm{diag}(k_H)\,A`, :math:`A` the contact map
      and :math:`k_H = \tfrac32 C_H^{2/3}P_0^{1/3}` at each contact's static load;
    * ``support="fixed"``: the DOFs the contact map uses (the wheelsets') held at zero.

    Parameters
    ----------
    vehicle : Vehicle3DModel
    C_H : float, optional
        Hertz constant, N/m^1.5; required for ``support="rail"``.
    support : {"rail", "fixed"}
    body_cog_height_m : float, optional
        Height of the carbody's centre of gravity above rail, m: the reference of the roll
        centre (sway modes are lower or upper relative to it).  Without it roll centres are
        given relative to the centre of gravity (height 0 = the centre of gravity).

    Raises
    ------
    ConfigError
        Unknown support, or no C_H for ``support="rail"``.
    """
    if support not in ("rail", "fixed"):
        raise ConfigError(f"`support` must be one of rail, fixed, got {support!r}")
    n = vehicle.n_dofs
    A = vehicle.contact_map
    K = np.array(vehicle.K, dtype=float)
    k_h = np.zeros(0)
    if support == "rail":
        if C_H is None:
            raise ConfigError("a Hertz constant C_H is needed for modes on the rail")
        k_h = np.atleast_1d(linearised_stiffness(vehicle.static_wheel_loads_n, C_H)).astype(float)
        K = K + A.T @ (k_h[:, None] * A)
        active = np.arange(n)
    else:
        held = np.flatnonzero(np.any(A != 0.0, axis=0))
        active = np.setdiff1d(np.arange(n), held)
    m = len(active)
    Ma = vehicle.M[np.ix_(active, active)]
    lam, phi = scipy.linalg.eigh(K[np.ix_(active, active)], Ma)
    omega = np.sqrt(np.clip(lam, 0.0, None))
    shapes = np.zeros((n, m))
    shapes[active] = phi
    idx = np.argmax(np.abs(shapes), axis=0)
    shapes = shapes / shapes[idx, np.arange(m)]
    Ca = vehicle.C[np.ix_(active, active)]
    modal_m = np.einsum("ij,ik,kj->j", phi, Ma, phi)
    modal_c = np.einsum("ij,ik,kj->j", phi, Ca, phi)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0.0, modal_c / (2.0 * omega * modal_m), np.inf)
    energy = shapes * (vehicle.M @ shapes)
    energy = energy / energy.sum(axis=0)
    bodies: dict[str, list[int]] = {}
    for i, name in enumerate(vehicle.dof_names):
        bodies.setdefault(_split(name)[0], []).append(i)
    body_share = {b: energy[ix].sum(axis=0) for b, ix in bodies.items()}
    h_rc = _roll_centres(vehicle, shapes, energy, body_cog_height_m)
    desc = tuple(_describe(vehicle.dof_names, energy[:, j], shapes[:, j], body_share, j, h_rc[j], body_cog_height_m) for j in range(m))
    return Modes3D(
        vehicle=vehicle.name,
        support=support,
        dof_names=vehicle.dof_names,
        frequencies_hz=omega / (2.0 * math.pi),
        damping_ratios=zeta,
        shapes=shapes,
        energy_shares=energy,
        body_energy_shares=body_share,
        descriptions=desc,
        roll_centre_heights_m=h_rc,
        hertz_coefficient=float(C_H) if support == "rail" else None,
        contact_stiffness_n_per_m=k_h,
    )


def _roll_centres(vehicle, shapes, energy, h_cg) -> np.ndarray:
    names = vehicle.dof_names
    out = np.full(shapes.shape[1], np.nan)
    if "body_lateral" not in names or "body_roll" not in names:
        return out
    iy, ir = names.index("body_lateral"), names.index("body_roll")
    for j in range(shapes.shape[1]):
        if energy[ir, j] >= SWAY_SHARE * energy[:, j].sum() and shapes[ir, j] != 0.0:
            # v(h) = y + (h - h_cg) phi = 0
            out[j] = (0.0 if h_cg is None else h_cg) - shapes[iy, j] / shapes[ir, j]
    return out


def _phase(names, shape, kind, partners) -> str:
    """``in phase`` / ``in antiphase``: the two partners' largest common DOF, same or opposite sign."""
    rows = {}
    for i, name in enumerate(names):
        b, mo = _split(name)
        k, num = _kind(b)
        if k == kind and num in partners[:2]:
            rows.setdefault(mo, {})[num] = shape[i]
    pairs = [v for v in rows.values() if len(v) == 2]
    if not pairs:
        return ""
    a, b = max(pairs, key=lambda v: min(abs(x) for x in v.values())).values()
    if a == 0.0 or b == 0.0:
        return ""
    return "in phase" if a * b > 0 else "in antiphase"


def _describe(names, e, shapes_j, body_share, j, h_rc, h_cg) -> str:
    shares = {b: float(s[j]) for b, s in body_share.items()}
    top = max(shares, key=shares.get)
    kind, number = _kind(top)
    motions: dict[str, float] = {}
    for i, name in enumerate(names):
        b, mo = _split(name)
        if b == top:
            motions[mo] = motions.get(mo, 0.0) + float(e[i])
    named = [mo for mo, s in sorted(motions.items(), key=lambda kv: -kv[1]) if s >= MOTION_SHARE * shares[top]]
    label = _LABEL.get(kind, kind)
    if number:
        partners = sorted(
            _kind(b)[1] for b, s in shares.items() if _kind(b)[0] == kind and s >= PAIR_SHARE * shares[top]
        )
        if len(partners) > 1:
            # the partners move alike (the symmetric and antisymmetric pair of a bogie mode)
            label = f"{label}s {' + '.join(partners)}"
            phase = _phase(names, shapes_j, kind, partners)
            motions = {}
            for i, name in enumerate(names):
                b, mo = _split(name)
                if _kind(b)[0] == kind and _kind(b)[1] in partners:
                    motions[mo] = motions.get(mo, 0.0) + float(e[i])
            total = sum(motions.values())
            named = [mo for mo, s in sorted(motions.items(), key=lambda kv: -kv[1]) if s >= MOTION_SHARE * total]
            if phase and len(partners) == 2:
                named[-1] += f" {phase}"
        else:
            label = f"{label} {number}"
    text = f"{label} {' + '.join(named)}"
    # the other kinds of body, each with its dominant motion
    kinds: dict[str, dict[str, float]] = {}
    for i, name in enumerate(names):
        b, mo = _split(name)
        k = _kind(b)[0]
        if k != kind:
            kinds.setdefault(k, {}).setdefault(mo, 0.0)
            kinds[k][mo] += float(e[i])
    extras = []
    for k, mo in sorted(kinds.items(), key=lambda kv: -sum(kv[1].values())):
        if sum(mo.values()) >= OTHER_SHARE:
            extras.append(f"{_LABEL.get(k, k)} {max(mo, key=mo.get)}")
    if extras:
        text += " with " + " and ".join(extras)
    if kind == "body" and {"lateral", "roll"} <= set(named) and math.isfinite(h_rc):
        ref = 0.0 if h_cg is None else h_cg
        if h_cg is None:
            where = f"{abs(h_rc):.2f} m {'above' if h_rc >= 0 else 'below'} the centre of gravity"
        else:
            where = f"{abs(h_rc):.2f} m {'above' if h_rc >= 0 else 'below'} rail"
        sway = "lower sway" if h_rc < ref else "upper sway"
        text += f" ({sway}, roll centre {where})"
    return text
