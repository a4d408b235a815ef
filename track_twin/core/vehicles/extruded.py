r"""A 3D vehicle extruded from any 2D vehicle model: each body gains a roll DOF, each wheel
becomes a wheelset with a left and a right contact.

The 2D model is one rail side (:mod:`track_twin.core.vehicles`: half masses, one axle box and
one air spring per side).  The extruded vehicle is the full-width body: its bounce and pitch
DOFs are the 2D DOFs with twice the 2D mass, damping, stiffness and gravity (both sides), so
with equal left and right input its motion **is** the 2D model's (the roll DOFs stay at rest
and each contact force equals the 2D wheel's).  What it adds:

* a **roll DOF** (rad, positive when the left side goes down) for every translational DOF of
  the 2D model (bodies, bogies, sprung masses, wheels), with roll inertia
  :math:`I = m\,r^2` — m the full body mass, r a stated radius of gyration per body kind
  (:data:`ROLL_GYRATION_M`);
* the 2D suspensions at a stated **lateral spacing**: each 2D spring-damper (per side) becomes
  one on each side at :math:`\pm b` (:data:`HALF_SPACING_M`: primary for the springs above a
  wheel, secondary for the others), giving the roll stiffness :math:`2 k b^2` and damping
  :math:`2 c b^2`.  The springs are read from the 2D matrices: the translational block of K
  holds :math:`-k` between every pair of bodies a spring joins;
* per wheel, a wheelset (bounce :math:`z` and roll :math:`\varphi`) whose contacts at
  :math:`\pm s/2` (:data:`CONTACT_SPACING_M`) move as :math:`z \pm (s/2)\varphi` (left +).

It has no lateral, yaw or lateral-roll coupling: it is the 2D vehicle made two-sided, the
test vehicle of the two-rail track and the 3D passage (with cross-level input its wheel loads
differ left/right by the roll stiffnesses it is given).  The values of
:data:`ROLL_GYRATION_M` and :data:`HALF_SPACING_M` are typical of standard-gauge passenger
stock, not measured data of one car; the 3D ICE3 multibody preset supersedes them.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from .model import VehicleModel
from .model3d import CONTACT_SPACING_M, LEFT_RAIL, RIGHT_RAIL, Vehicle3DModel

__all__ = ["ROLL_GYRATION_M", "HALF_SPACING_M", "extrude", "body_kind"]

#: Roll radius of gyration by body kind (m): a wheelset ~0.7 m (its mass at the wheels,
#: 0.75 m out, and the axle), a bogie frame ~0.9 m, a car body ~1.3 m (a 2.9 m wide,
#: 3.9 m high shell).
ROLL_GYRATION_M = {"wheelset": 0.70, "bogie": 0.90, "body": 1.30}

#: Lateral half-spacing of the suspensions (m): primary springs (axle boxes) and secondary
#: (air) springs both ~1.0 m from the track axis on standard-gauge bogies.
HALF_SPACING_M = {"primary": 1.0, "secondary": 1.0}


def body_kind(name: str, is_wheel: bool) -> str:
    """The kind of body a 2D DOF belongs to: ``wheelset``, ``bogie`` (also the 1/4 bogie's
    sprung mass) or ``body``."""
    if is_wheel:
        return "wheelset"
    if "body" in name:
        return "body"
    return "bogie"


def extrude(vehicle: VehicleModel, *, roll_gyration_m: dict | None = None,
            half_spacing_m: dict | None = None, contact_spacing_m: float = CONTACT_SPACING_M,
            name: str | None = None) -> Vehicle3DModel:
    """The 3D vehicle of a 2D model (see the module docstring).

    Parameters
    ----------
    vehicle : VehicleModel
        A 2D model with at least one DOF (the moving force has no body to roll).
    roll_gyration_m, half_spacing_m : dict, optional
        Overrides of :data:`ROLL_GYRATION_M` / :data:`HALF_SPACING_M` (m).
    contact_spacing_m : float
        Lateral distance of a wheelset's two contacts (m).
    name : str, optional
        Model name (default: the 2D name + ``-3d``).

    Returns
    -------
    Vehicle3DModel
        DOFs: the 2D DOFs (same names and units), then one ``<name>_roll`` per translational
        DOF; contacts: per wheel, left then right.
    """
    n2 = vehicle.n_dofs
    if n2 == 0:
        raise ConfigError(f"the {vehicle.name} model has no DOF to extrude into a 3D vehicle "
                          "(use a model with a wheel mass)")
    gyr = {**ROLL_GYRATION_M, **(roll_gyration_m or {})}
    spc = {**HALF_SPACING_M, **(half_spacing_m or {})}
    for table, what in ((gyr, "roll radius of gyration"), (spc, "suspension half-spacing")):
        for key, val in table.items():
            if not (np.isfinite(val) and 0 < val < 5):
                raise ConfigError(f"the {what} `{key}` must be 0 to 5 m, got {val:g}")
    M2, C2, K2 = (np.asarray(a, dtype=float) for a in (vehicle.M, vehicle.C, vehicle.K))
    names = vehicle.dof_names
    wheels = set(vehicle.wheel_dofs)
    trans = [i for i, nm in enumerate(names) if "pitch" not in nm]
    nr = len(trans)
    n = n2 + nr
    roll_of = {i: n2 + k for k, i in enumerate(trans)}
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    M[:n2, :n2] = 2 * M2
    C[:n2, :n2] = 2 * C2
    K[:n2, :n2] = 2 * K2
    for i in trans:
        r = gyr[body_kind(names[i], i in wheels)]
        M[roll_of[i], roll_of[i]] = 2 * M2[i, i] * r * r
    # the spring network of the translational block: -k between each joined pair
    for a_i, i in enumerate(trans):
        for j in trans[a_i + 1:]:
            k, c = -K2[i, j], -C2[i, j]
            if k == 0 and c == 0:
                continue
            b = spc["primary" if (i in wheels or j in wheels) else "secondary"]
            t = np.zeros(n)
            t[roll_of[i]], t[roll_of[j]] = 1.0, -1.0
            K += 2 * k * b * b * np.outer(t, t)
            C += 2 * c * b * b * np.outer(t, t)
        # springs to the ground (none in the 2D family; kept so that none is lost)
        ground_k = K2[i, i] - sum(-K2[i, j] for j in trans if j != i)
        ground_c = C2[i, i] - sum(-C2[i, j] for j in trans if j != i)
        if abs(ground_k) > 1e-9 * max(abs(K2[i, i]), 1.0) or abs(ground_c) > 1e-9 * max(abs(C2[i, i]), 1.0):
            b = spc["primary"]
            K[roll_of[i], roll_of[i]] += 2 * ground_k * b * b
            C[roll_of[i], roll_of[i]] += 2 * ground_c * b * b
    half = 0.5 * contact_spacing_m
    nw = len(vehicle.wheel_dofs)
    cmap = np.zeros((2 * nw, n))
    rails, offsets, loads = [], [], []
    for k, w in enumerate(vehicle.wheel_dofs):
        for row, (rail, sign) in enumerate(((LEFT_RAIL, 1.0), (RIGHT_RAIL, -1.0))):
            cmap[2 * k + row, w] = 1.0
            cmap[2 * k + row, roll_of[w]] = sign * half
            rails.append(rail)
            offsets.append(vehicle.wheel_offsets_m[k])
            loads.append(vehicle.static_wheel_loads_n[k])
    gravity = np.zeros(n)
    gravity[:n2] = 2 * np.asarray(vehicle.gravity_n, dtype=float)
    return Vehicle3DModel(
        name=name or f"{vehicle.name}-3d",
        preset=vehicle.preset,
        dof_names=tuple(names) + tuple(f"{names[i]}_roll" for i in trans),
        M=M, C=C, K=K, contact_map=cmap, wheel_offsets_m=np.array(offsets),
        wheel_rails=tuple(rails), gravity_n=gravity, static_wheel_loads_n=np.array(loads),
        wheel_radius_m=vehicle.wheel_radius_m, hertz_coefficient=vehicle.hertz_coefficient,
    )
