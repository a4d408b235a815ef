r"""Two-rail ballasted track: both rails Timoshenko beams on discrete supports, rigid sleepers.

Model
-----
* **Rails** — two identical rails, the left (rail index 0) and the right (1) seen in the
  direction of travel, their axes :data:`~track_twin.core.vehicles.model3d.CONTACT_SPACING_M`
  = 1.5 m apart (a wheel runs over its rail's axis).  Each is the 2D model's rail
  (:mod:`track_twin.core.track`: Timoshenko elements, same section, same mesh).
* **Sleepers** — rigid bodies with two DOFs, bounce :math:`z` (m, down) and roll :math:`\varphi`
  (rad, positive when the **left** end goes down); the rail seats move as
  :math:`z \pm (s/2)\varphi` (+ left, - right).  Mass :math:`M_s = 2 m_s` (the 2D model carries a
  half-sleeper :math:`m_s` per rail side); roll inertia about the track axis by default that
  of a uniform bar of length :math:`L_s` = 2.60 m (the length of a monoblock concrete sleeper
  for 1 435 mm gauge): :math:`I_s = M_s L_s^2 / 12`.  A flexible sleeper *beam* is not modelled.
* **Supports** — under each rail seat the 2D model's chain: pad :math:`(k_p, c_p)` between rail
  and seat, ballast :math:`(k_b, c_b)` from the seat to a ballast/subgrade node (mass
  ``ballast_mass_kg``, massless by default), subgrade :math:`(k_c, c_c)` to the ground.  The
  Table 3 values are per rail seat, so they are exactly the 2D model's values (the 2D model is
  one rail side).

Why it decouples (and why that was chosen)
------------------------------------------
With symmetric coordinates :math:`u^{s} = (u^L + u^R)/2`, :math:`u^{a} = (u^L - u^R)/2` for
the rails and the ballast nodes, and :math:`z`, :math:`y = (s/2)\varphi` for a sleeper, the
energies split into a symmetric and an antisymmetric part, each exactly twice a 2D track's:

* the **symmetric track** is the 2D track itself (half-sleeper mass :math:`M_s/2 = m_s`);
* the **antisymmetric track** is the 2D track with the half-sleeper mass replaced by the roll
  inertia's equivalent :math:`m_a = 2 I_s / s^2` per rail side (kinetic energy
  :math:`\tfrac12 I_s \dot\varphi^2 = 2\cdot\tfrac12 (2I_s/s^2)\,\dot y^2`).  For the uniform
  2.6 m sleeper :math:`m_a = M_s L_s^2/(6 s^2) = 1.0015\,m_s`: the two rail sides are almost
  independent (they would be exactly so for a sleeper of two point masses at the rail seats).

Loads :math:`F^L, F^R` at a position load the symmetric track with :math:`(F^L + F^R)/2` and
the antisymmetric one with :math:`(F^L - F^R)/2`; the rail deflections are
:math:`w^{L,R} = w^{s} \pm w^{a}`.  The two tracks are coupled only at the wheels, through the
Hertz contacts (:mod:`track_twin.core.passage3d`).  This keeps every piece of the 2D machinery
— banded factorisations of bandwidth 5, the cached step factors and windowed inverse columns,
the run-in — and makes a 3D passage cost about two 2D track solves per step.

What would break the decoupling: a flexible sleeper beam (bending couples the seats through
the sleeper's centre, and the sleeper modes at ~100-300 Hz add DOFs), ballast or subgrade
distributed along the sleeper or shared between the rail seats (a support under the centre
couples bounce with nothing but roll with the seat springs differently), or rails of
different sections or supports of different stiffness left and right.  Each would need the
full coupled assembly (:meth:`Track3D.full_matrices`, here the verification reference).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ConfigError, InputError
from .track import Track, TrackConfig, timoshenko_shape
from .vehicles.model3d import CONTACT_SPACING_M, LEFT_RAIL, RIGHT_RAIL

__all__ = ["SLEEPER_LENGTH_M", "Track3D", "Static3DResult", "static_response_3d", "rail_sign"]

#: Length of a monoblock concrete sleeper for standard gauge (m): 2.60 m (e.g. the B70 and the
#: AI-04 sleepers of high-speed lines).
SLEEPER_LENGTH_M = 2.60


def rail_sign(rails) -> np.ndarray:
    """+1 for the left rail, -1 for the right: the sign of the antisymmetric part on a rail."""
    r = np.asarray(rails)
    if np.any((r != LEFT_RAIL) & (r != RIGHT_RAIL)):
        raise InputError("rail indices must be 0 (left) or 1 (right)")
    return np.where(r == LEFT_RAIL, 1.0, -1.0)


class Track3D:
    """The two-rail track and its symmetric / antisymmetric 2D tracks.

    Parameters
    ----------
    config : TrackConfig
        Per rail side: the rail, the mesh, one rail seat's pad, ballast and subgrade, and the
        *half*-sleeper mass (the 2D model's values; the sleeper's mass is twice it).
    sleeper_length_m : float
        Length of the sleeper (m), setting the default roll inertia :math:`M_s L_s^2/12`.
    sleeper_roll_inertia_kg_m2 : float, optional
        Roll inertia of one sleeper about the track axis (kg m²), overriding the uniform bar.
    rail_spacing_m : float
        Distance between the rail axes (m); the vehicles' contact spacing by default.

    Attributes
    ----------
    symmetric, antisymmetric : Track
        The decoupled 2D tracks (see the module docstring).
    """

    def __init__(self, config: TrackConfig | None = None, *, sleeper_length_m: float = SLEEPER_LENGTH_M,
                 sleeper_roll_inertia_kg_m2: float | None = None,
                 rail_spacing_m: float = CONTACT_SPACING_M):
        self.config = cfg = config or TrackConfig()
        if not (np.isfinite(rail_spacing_m) and 0.5 <= rail_spacing_m <= 3.0):
            raise ConfigError(f"the rail spacing must be 0.5 to 3 m, got {rail_spacing_m:g} m")
        if not (np.isfinite(sleeper_length_m) and rail_spacing_m < sleeper_length_m <= 5.0):
            raise ConfigError(
                f"the sleeper length must exceed the rail spacing ({rail_spacing_m:g} m) and be "
                f"<= 5 m, got {sleeper_length_m:g} m"
            )
        self.rail_spacing_m = float(rail_spacing_m)
        self.sleeper_length_m = float(sleeper_length_m)
        self.sleeper_mass_kg = 2.0 * cfg.sleeper_mass_kg
        if sleeper_roll_inertia_kg_m2 is None:
            sleeper_roll_inertia_kg_m2 = self.sleeper_mass_kg * sleeper_length_m**2 / 12.0
        elif not (np.isfinite(sleeper_roll_inertia_kg_m2) and sleeper_roll_inertia_kg_m2 > 0):
            raise ConfigError(f"the sleeper roll inertia must be > 0 kg m^2, got {sleeper_roll_inertia_kg_m2:g}")
        self.sleeper_roll_inertia_kg_m2 = float(sleeper_roll_inertia_kg_m2)
        self.symmetric = Track(cfg)
        self.antisymmetric = Track(cfg.replace(sleeper_mass_kg=self.antisymmetric_sleeper_mass_kg))

    @property
    def antisymmetric_sleeper_mass_kg(self) -> float:
        """:math:`m_a = 2 I_s / s^2`, the antisymmetric track's mass per rail seat (kg)."""
        return 2.0 * self.sleeper_roll_inertia_kg_m2 / self.rail_spacing_m**2

    @property
    def n_dof(self) -> int:
        """DOFs of the two decoupled tracks together (= DOFs of the full two-rail track)."""
        return self.symmetric.n_dof + self.antisymmetric.n_dof

    @property
    def sleeper_x_m(self) -> np.ndarray:
        return self.symmetric.sleeper_x_m

    @property
    def node_x_m(self) -> np.ndarray:
        return self.symmetric.node_x_m

    # -- decoupled solution ------------------------------------------------------------------
    def split_loads(self, forces_n, rails) -> tuple[np.ndarray, np.ndarray]:
        """Loads of the symmetric and antisymmetric tracks, :math:`(F^L+F^R)/2` and
        :math:`\\pm F/2`, of forces ``forces_n`` (N, down) on rails ``rails`` (0/1)."""
        f = np.asarray(forces_n, dtype=float)
        return 0.5 * f, 0.5 * rail_sign(rails) * f

    def solve_static(self, x_m, forces_n, rails) -> tuple[np.ndarray, np.ndarray]:
        """Static state ``(u_s, u_a)`` of the two decoupled tracks under point forces (N, down)
        at ``x_m`` on ``rails``."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        f = np.broadcast_to(np.atleast_1d(np.asarray(forces_n, dtype=float)), x.shape)
        r = np.broadcast_to(np.atleast_1d(np.asarray(rails)), x.shape)
        if not np.all(np.isfinite(f)):
            raise InputError("static loads must be finite numbers (N)")
        fs, fa = self.split_loads(f, r)
        us = self.symmetric.solve_static(self.symmetric.load_vector(x, fs))
        ua = self.antisymmetric.solve_static(self.antisymmetric.load_vector(x, fa))
        return us, ua

    def rail_deflection(self, us: np.ndarray, ua: np.ndarray) -> np.ndarray:
        """Nodal deflection of both rails (2, n_nodes), m down: :math:`w^s \\pm w^a`."""
        ws, wa = self.symmetric.rail_deflection(us), self.antisymmetric.rail_deflection(ua)
        return np.stack([ws + wa, ws - wa], axis=-2)

    def sleeper_bounce(self, us: np.ndarray) -> np.ndarray:
        """Sleeper bounce z (m, down) per sleeper."""
        return self.symmetric.sleeper_displacement(us)

    def sleeper_roll(self, ua: np.ndarray) -> np.ndarray:
        """Sleeper roll (rad, left end down) per sleeper: :math:`2 y / s`."""
        return 2.0 * self.antisymmetric.sleeper_displacement(ua) / self.rail_spacing_m

    def seat_displacement(self, us: np.ndarray, ua: np.ndarray) -> np.ndarray:
        """Rail-seat displacement of the sleepers (2, n_sleepers), m down: left, right."""
        z, y = self.symmetric.sleeper_displacement(us), self.antisymmetric.sleeper_displacement(ua)
        return np.stack([z + y, z - y], axis=-2)

    def rail_seat_load(self, us, ua, vs=None, va=None) -> np.ndarray:
        """Pad forces (2, n_sleepers), N compressive: left, right."""
        fs = self.symmetric.rail_seat_load(us, vs)
        fa = self.antisymmetric.rail_seat_load(ua, va)
        return np.stack([fs + fa, fs - fa], axis=-2)

    # -- the full coupled assembly (the verification reference) -------------------------------
    @cached_property
    def full(self) -> "FullTrack3D":
        """The two-rail track assembled in physical DOFs, without any decoupling."""
        return FullTrack3D(self)

    def full_matrices(self) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        """(M, C, K) of :attr:`full`."""
        f = self.full
        return f.M, f.C, f.K


class FullTrack3D:
    r"""The two-rail track in physical DOFs: rail L (w, θ per node), rail R, per sleeper z and
    φ, per rail seat a ballast/subgrade node.  Assembled directly from the element matrices,
    the support springs at the seats :math:`z \pm (s/2)\varphi` and the sleeper's
    :math:`M_s, I_s` — independently of the decoupling, which the tests check against it."""

    def __init__(self, t3: Track3D):
        cfg = t3.config
        base = t3.symmetric
        ne, nb = base.n_elements, cfg.n_bays
        has_bl = cfg.subgrade_stiffness_n_per_m is not None
        fixed_w = cfg.boundary in ("pinned", "clamped")
        fixed_t = cfg.boundary == "clamped"
        k = 0
        rw = np.full((2, ne + 1), -1)
        rt = np.full((2, ne + 1), -1)
        for r in range(2):
            for i in range(ne + 1):
                end = i in (0, ne)
                if not (end and fixed_w):
                    rw[r, i] = k
                    k += 1
                if not (end and fixed_t):
                    rt[r, i] = k
                    k += 1
        z = np.arange(nb + 1) + k
        k += nb + 1
        phi = np.arange(nb + 1) + k
        k += nb + 1
        bl = np.full((2, nb + 1), -1)
        if has_bl:
            bl[0] = np.arange(nb + 1) + k
            bl[1] = np.arange(nb + 1) + k + nb + 1
            k += 2 * (nb + 1)
        self.n_dof = k
        self.rail_w, self.rail_theta, self.z_dof, self.phi_dof, self.ballast_dof = rw, rt, z, phi, bl
        self.track3d = t3
        half = 0.5 * t3.rail_spacing_m
        K = sp.lil_matrix((k, k))
        C = sp.lil_matrix((k, k))
        M = sp.lil_matrix((k, k))
        ke, me = base.element_stiffness, base.element_mass

        def couple(mat, a: dict, b: dict, val):  # val * (t)(t)^T with t = b - a
            t = {}
            for i, c in b.items():
                t[i] = t.get(i, 0.0) + c
            for i, c in a.items():
                t[i] = t.get(i, 0.0) - c
            for i, ci in t.items():
                if i < 0:
                    continue
                for j, cj in t.items():
                    if j >= 0:
                        mat[i, j] += val * ci * cj

        for r in range(2):
            for e in range(ne):
                dofs = [rw[r, e], rt[r, e], rw[r, e + 1], rt[r, e + 1]]
                for a in range(4):
                    for b in range(4):
                        if dofs[a] >= 0 and dofs[b] >= 0:
                            K[dofs[a], dofs[b]] += ke[a, b]
                            M[dofs[a], dofs[b]] += me[a, b]
        for j, node in enumerate(base.sleeper_node):
            M[z[j], z[j]] += t3.sleeper_mass_kg
            M[phi[j], phi[j]] += t3.sleeper_roll_inertia_kg_m2
            for r, sign in ((0, 1.0), (1, -1.0)):
                seat = {z[j]: 1.0, phi[j]: sign * half}
                rail = {rw[r, node]: 1.0}
                couple(K, rail, seat, cfg.pad_stiffness_n_per_m)
                couple(C, rail, seat, cfg.pad_damping_ns_per_m)
                bottom = {bl[r, j]: 1.0} if has_bl else {}
                couple(K, seat, bottom, cfg.ballast_stiffness_n_per_m)
                couple(C, seat, bottom, cfg.ballast_damping_ns_per_m)
                if has_bl:
                    M[bl[r, j], bl[r, j]] += cfg.ballast_mass_kg
                    couple(K, bottom, {}, cfg.subgrade_stiffness_n_per_m)
                    couple(C, bottom, {}, cfg.subgrade_damping_ns_per_m)
        self.K, self.C, self.M = K.tocsr(), C.tocsr(), M.tocsr()

    def load_vector(self, x_m, forces_n, rails) -> np.ndarray:
        """Consistent load vector of point forces (N, down) at ``x_m`` on ``rails``."""
        base = self.track3d.symmetric
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        f = np.broadcast_to(np.atleast_1d(np.asarray(forces_n, dtype=float)), x.shape)
        r = np.broadcast_to(np.atleast_1d(np.asarray(rails)), x.shape)
        out = np.zeros(self.n_dof)
        e, xi = base.locate(x)
        nw, _ = timoshenko_shape(xi, base.element_length_m, base.phi)
        for k in range(x.size):
            dofs = [self.rail_w[r[k], e[k]], self.rail_theta[r[k], e[k]],
                    self.rail_w[r[k], e[k] + 1], self.rail_theta[r[k], e[k] + 1]]
            for d, wgt in zip(dofs, nw[k]):
                if d >= 0:
                    out[d] += wgt * f[k]
        return out

    def solve_static(self, f: np.ndarray) -> np.ndarray:
        return spla.spsolve(self.K.tocsc(), f)


@dataclass(frozen=True)
class Static3DResult:
    """Static response of the two-rail track (all positive down / compressive).

    ``rail_deflection_m`` (2, n_nodes), ``seat_displacement_m`` (2, n_sleepers),
    ``sleeper_bounce_m`` and ``sleeper_roll_rad`` (n_sleepers,), ``rail_seat_load_n`` (2, n_sleepers),
    ``deflection_under_loads_m`` (k,) on each load's own rail.
    """

    rail_deflection_m: np.ndarray
    seat_displacement_m: np.ndarray
    sleeper_bounce_m: np.ndarray
    sleeper_roll_rad: np.ndarray
    rail_seat_load_n: np.ndarray
    deflection_under_loads_m: np.ndarray


def static_response_3d(track: Track3D, x_m, loads_n, rails) -> Static3DResult:
    """Static response of the two-rail track to point loads.

    Parameters
    ----------
    track : Track3D
    x_m, loads_n, rails : array_like (k,)
        Load positions (m), loads (N, down) and rails (0 left, 1 right).
    """
    x = np.atleast_1d(np.asarray(x_m, dtype=float))
    p = np.broadcast_to(np.atleast_1d(np.asarray(loads_n, dtype=float)), x.shape)
    r = np.broadcast_to(np.atleast_1d(np.asarray(rails)), x.shape)
    us, ua = track.solve_static(x, p, r)
    sym, anti = track.symmetric, track.antisymmetric
    ds, ws = sym.interpolation(x)
    da, wa = anti.interpolation(x)
    sg = rail_sign(r)
    under = np.sum(ws * us[ds], axis=-1) + sg * np.sum(wa * ua[da], axis=-1)
    # a load's own element adds its clamped-element deflection (Track.local_flexibility); the
    # symmetric and antisymmetric halves of the load add up to it on the loaded rail
    under = under + sym.local_flexibility(sym.locate(x)[1]) * p
    return Static3DResult(
        rail_deflection_m=track.rail_deflection(us, ua),
        seat_displacement_m=track.seat_displacement(us, ua),
        sleeper_bounce_m=track.sleeper_bounce(us),
        sleeper_roll_rad=track.sleeper_roll(ua),
        rail_seat_load_n=track.rail_seat_load(us, ua),
        deflection_under_loads_m=under,
    )
