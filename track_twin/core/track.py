r"""Finite-element model of a ballasted track: Timoshenko rail on discrete supports.

Model (the paper's Table 3 track by default)
--------------------------------------------
* **Rail** — two-node shear-deformable Timoshenko beam elements with the *interdependent
  interpolation* of Friedman & Kosmatka (1993, Computers & Structures 47(3)): cubic transverse
  displacement and quadratic rotation, both functions of the shear parameter
  :math:`\phi = 12EI/(\kappa G A L_e^2)`.  This element is free of shear locking and gives the
  exact static Timoshenko solution at the nodes; its consistent mass (translational
  :math:`\rho A` plus rotary :math:`\rho I`) is integrated from the same shape functions.
  DOFs per node: deflection :math:`w` (m, positive **down**) and section rotation
  :math:`\theta` (rad, positive when :math:`w` grows with :math:`x`, i.e. :math:`\theta\approx w'`).
* **Supports**, one per sleeper, at the rail nodes :math:`x_j = j\,a`: rail pad
  :math:`(k_p, c_p)` → half-sleeper mass :math:`m_s` → ballast :math:`(k_b, c_b)` → a
  ballast/subgrade interface node (mass ``ballast_mass_kg``, 0 by default, i.e. massless) →
  subgrade spring :math:`k_c` (optionally damped :math:`c_c`) to the fixed ground.  With
  ``subgrade_stiffness_n_per_m: null`` the ballast sits on rigid ground.
* **Ends** (``boundary``): ``free``, ``pinned`` (w = 0) or ``clamped`` (w = θ = 0) at
  x = 0 and x = L.  The section analysed is kept away from the ends by margins: passages start
  and stop ``passage.start_x_m`` / ``L - passage.end_x_m`` inside the model (10 m in the
  paper's case, about 12 characteristic lengths 1/β of the rail on its supports).  Statically
  the three end conditions then give the same sleeper deflections in the section to 1e-10; in
  a passage the wake of waves behind the load reaches the ends and comes back, and the end
  condition changes d in the section by < 0.1 % with 10 m margins and < 5e-5 with 30 m
  (``tests/core/test_moving_load.py``, ``tests/core/test_track.py``).

Outputs, all positive **down** / compressive: rail deflection :math:`w`, sleeper displacement
:math:`d = u_s` (the Guérin-law input), ballast compression :math:`u_s - u_b`, rail-seat (pad)
load :math:`k_p(w - u_s) + c_p(\dot w - \dot u_s)`.  Track self-weight is a permanent pre-load and
is not part of the load cycle, so it is left out (the model is linear).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded

from .errors import ConfigError, InputError
from .limits import check_count
from .params import Config, param

__all__ = [
    "RAIL_SECTIONS",
    "TrackConfig",
    "Track",
    "StaticResult",
    "static_response",
    "Receptance",
    "receptance",
    "timoshenko_shape",
    "timoshenko_element_matrices",
]

#: Rail sections: area (m²), second moment of area for vertical bending (m⁴), mass (kg/m).
#: 60E1: EN 13674-1; UIC60: the older UIC 861-3 profile.
RAIL_SECTIONS = {
    "60E1": {"area_m2": 76.70e-4, "second_moment_m4": 3038e-8, "mass_kg_per_m": 60.21},
    "UIC60": {"area_m2": 76.86e-4, "second_moment_m4": 3055e-8, "mass_kg_per_m": 60.34},
}


#: Most rail elements of a track model: 10 km of track at 0.6 m and 64 elements per bay is
#: 1.1e6; the reference model has 600.
MAX_TRACK_ELEMENTS = 2_000_000


@dataclass(frozen=True)
class TrackConfig(Config):
    """Track parameters (SI units); defaults are the paper's Table 3."""

    SECTION = "track"

    length_m: float = param(90.0, unit="m", doc="model length (a whole number of bays)", gt=0.0, le=1e4)
    sleeper_spacing_m: float = param(0.60, unit="m", doc="sleeper spacing a", gt=0.0, le=2.0)
    elements_per_bay: int = param(4, unit="-", doc="rail elements between two sleepers", ge=1, le=64)
    rail: str = param("60E1", unit="-", doc="rail section", choices=tuple(RAIL_SECTIONS))
    rail_area_m2: float | None = param(None, unit="m^2", doc="override of the rail area", gt=0.0)
    rail_second_moment_m4: float | None = param(
        None, unit="m^4", doc="override of the rail second moment of area", gt=0.0
    )
    youngs_modulus_pa: float = param(210e9, unit="Pa", doc="rail steel Young's modulus", gt=0.0)
    poisson_ratio: float = param(0.3, unit="-", doc="rail steel Poisson ratio", gt=-1.0, lt=0.5)
    density_kg_m3: float = param(7850.0, unit="kg/m^3", doc="rail steel density", gt=0.0)
    shear_coefficient: float = param(
        0.34, unit="-",
        doc="Timoshenko shear coefficient kappa of the rail section (0.34-0.40 for rails; "
        "values above 1 only to approach the Euler-Bernoulli limit)", gt=0.0, le=1e6,
    )
    pad_stiffness_n_per_m: float = param(1.0e8, unit="N/m", doc="rail pad stiffness k_p", gt=0.0)
    pad_damping_ns_per_m: float = param(1.5e4, unit="N s/m", doc="rail pad damping c_p", ge=0.0)
    sleeper_mass_kg: float = param(160.0, unit="kg", doc="half-sleeper mass", gt=0.0)
    ballast_stiffness_n_per_m: float = param(1.0e8, unit="N/m", doc="ballast stiffness k_b", gt=0.0)
    ballast_damping_ns_per_m: float = param(1.23e4, unit="N s/m", doc="ballast damping c_b", ge=0.0)
    ballast_mass_kg: float = param(
        0.0, unit="kg", doc="mass at the ballast/subgrade interface (0: massless)", ge=0.0
    )
    subgrade_stiffness_n_per_m: float | None = param(
        8.0e7, unit="N/m", doc="subgrade (point foundation) stiffness k_c; null: rigid", gt=0.0
    )
    subgrade_damping_ns_per_m: float = param(0.0, unit="N s/m", doc="subgrade damping c_c", ge=0.0)
    boundary: str = param(
        "free", unit="-", doc="rail end condition at x = 0 and x = L",
        choices=("free", "pinned", "clamped"),
    )

    def validate(self) -> None:
        bays = self.length_m / self.sleeper_spacing_m
        # before anything is assembled: a tiny spacing would make 1e11 bays
        check_count(bays * self.elements_per_bay, what="rail elements", limit=MAX_TRACK_ELEMENTS,
                    product=f"`track.length_m` {self.length_m:g} m / `sleeper_spacing_m` "
                    f"{self.sleeper_spacing_m:g} m x `elements_per_bay` {self.elements_per_bay}",
                    bytes_each=2048, error=ConfigError)
        if abs(bays - round(bays)) > 1e-6 or round(bays) < 2:
            raise ConfigError(
                f"`track.length_m` ({self.length_m:g} m) must be a whole number (>= 2) of "
                f"sleeper spacings ({self.sleeper_spacing_m:g} m)"
            )
        if self.subgrade_stiffness_n_per_m is None and self.ballast_mass_kg > 0:
            raise ConfigError("`track.ballast_mass_kg` needs a subgrade spring (rigid subgrade given)")

    @property
    def n_bays(self) -> int:
        return int(round(self.length_m / self.sleeper_spacing_m))

    @property
    def area_m2(self) -> float:
        return self.rail_area_m2 or RAIL_SECTIONS[self.rail]["area_m2"]

    @property
    def second_moment_m4(self) -> float:
        return self.rail_second_moment_m4 or RAIL_SECTIONS[self.rail]["second_moment_m4"]

    @property
    def shear_modulus_pa(self) -> float:
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def support_stiffness_n_per_m(self) -> float:
        """Static stiffness of one support: pad, ballast and subgrade in series (N/m)."""
        flex = 1.0 / self.pad_stiffness_n_per_m + 1.0 / self.ballast_stiffness_n_per_m
        if self.subgrade_stiffness_n_per_m is not None:
            flex += 1.0 / self.subgrade_stiffness_n_per_m
        return 1.0 / flex


def timoshenko_shape(xi: np.ndarray, le: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Interdependent-interpolation shape functions of the Timoshenko element.

    Parameters
    ----------
    xi : array_like
        Local coordinate :math:`\xi = x/L_e \in [0, 1]`.
    le : float
        Element length (m).
    phi : float
        Shear parameter :math:`\phi = 12EI/(\kappa GAL_e^2)` (-).

    Returns
    -------
    nw, nt : ndarray, shape (..., 4)
        Shape functions of the deflection :math:`w` and rotation :math:`\theta` for the element
        DOFs :math:`(w_1, \theta_1, w_2, \theta_2)` (Friedman & Kosmatka 1993).
    """
    x = np.asarray(xi, dtype=float)[..., None]
    x2, x3 = x * x, x * x * x
    d = 1.0 + phi
    nw = np.concatenate(
        [
            (2 * x3 - 3 * x2 - phi * x + 1 + phi) / d,
            le * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * x) / d,
            (-2 * x3 + 3 * x2 + phi * x) / d,
            le * (x3 - (1 - phi / 2) * x2 - (phi / 2) * x) / d,
        ],
        axis=-1,
    )
    nt = np.concatenate(
        [
            6 * (x2 - x) / (d * le),
            (3 * x2 - (4 + phi) * x + 1 + phi) / d,
            -6 * (x2 - x) / (d * le),
            (3 * x2 - (2 - phi) * x) / d,
        ],
        axis=-1,
    )
    return nw, nt


def timoshenko_element_matrices(
    le: float, E: float, G: float, A: float, I: float, rho: float, kappa: float
) -> tuple[np.ndarray, np.ndarray]:
    r"""Stiffness and consistent mass (4×4) of the Timoshenko element, DOFs (w1, θ1, w2, θ2).

    .. math::
        K_e = \int_0^{L_e} EI\,N_\theta'^T N_\theta' + \kappa GA\,(N_w' - N_\theta)^T(N_w' - N_\theta)\,dx,
        \qquad
        M_e = \int_0^{L_e} \rho A\,N_w^T N_w + \rho I\,N_\theta^T N_\theta\,dx

    integrated exactly (6-point Gauss–Legendre for polynomials of degree ≤ 6).
    """
    phi = 12.0 * E * I / (kappa * G * A * le * le)
    gx, gw = np.polynomial.legendre.leggauss(6)
    xi = 0.5 * (gx + 1.0)
    wts = 0.5 * gw * le
    nw, nt = timoshenko_shape(xi, le, phi)
    # derivatives d/dx by central differences would be inexact: use the analytic ones.
    x = xi[:, None]
    d = 1.0 + phi
    dnw = np.concatenate(
        [
            (6 * x * x - 6 * x - phi) / d / le,
            (3 * x * x - (4 + phi) * x + (1 + phi / 2)) / d,
            (-6 * x * x + 6 * x + phi) / d / le,
            (3 * x * x - (2 - phi) * x - phi / 2) / d,
        ],
        axis=-1,
    )
    dnt = np.concatenate(
        [
            6 * (2 * x - 1) / (d * le * le),
            (6 * x - (4 + phi)) / (d * le),
            -6 * (2 * x - 1) / (d * le * le),
            (6 * x - (2 - phi)) / (d * le),
        ],
        axis=-1,
    )
    gam = dnw - nt
    k = E * I * np.einsum("g,gi,gj->ij", wts, dnt, dnt) + kappa * G * A * np.einsum(
        "g,gi,gj->ij", wts, gam, gam
    )
    m = rho * A * np.einsum("g,gi,gj->ij", wts, nw, nw) + rho * I * np.einsum(
        "g,gi,gj->ij", wts, nt, nt
    )
    return 0.5 * (k + k.T), 0.5 * (m + m.T)


class Track:
    """Assembled track: matrices, DOF map and the interpolation of the rail.

    Parameters
    ----------
    config : TrackConfig
        The track parameters.

    Attributes
    ----------
    n_dof : int
        Number of free DOFs.
    node_x_m : ndarray (n_nodes,)
        Rail node positions (m).
    sleeper_x_m : ndarray (n_sleepers,)
        Sleeper positions (m), at the rail nodes ``j * elements_per_bay``.
    rail_w, rail_theta : ndarray of int (n_nodes,)
        DOF index of each node's deflection / rotation (-1 where constrained by the ends).
    sleeper_dof, ballast_dof : ndarray of int (n_sleepers,)
        DOF index of each sleeper and ballast/subgrade node (-1: no such DOF, rigid subgrade).
    M, C, K : scipy.sparse.csr_matrix (n_dof, n_dof)
        Mass (kg), damping (N s/m) and stiffness (N/m) matrices; symmetric.
    """

    def __init__(self, config: TrackConfig | None = None):
        self.config = cfg = config or TrackConfig()
        nb, epb = cfg.n_bays, cfg.elements_per_bay
        self.n_elements = ne = nb * epb
        self.element_length_m = le = cfg.sleeper_spacing_m / epb
        self.node_x_m = np.arange(ne + 1) * le
        self.sleeper_node = np.arange(nb + 1) * epb
        self.sleeper_x_m = self.node_x_m[self.sleeper_node]
        self.phi = 12 * cfg.youngs_modulus_pa * cfg.second_moment_m4 / (
            cfg.shear_coefficient * cfg.shear_modulus_pa * cfg.area_m2 * le * le
        )

        # DOF numbering, node by node: w, theta, then (at sleeper nodes) sleeper, ballast node.
        # Interleaving keeps the half bandwidth at 5 whatever the length.
        fixed_w = cfg.boundary in ("pinned", "clamped")
        fixed_t = cfg.boundary == "clamped"
        has_ballast_node = cfg.subgrade_stiffness_n_per_m is not None
        rail_w = np.full(ne + 1, -1)
        rail_t = np.full(ne + 1, -1)
        sl = np.full(nb + 1, -1)
        bl = np.full(nb + 1, -1)
        k = 0
        for i in range(ne + 1):
            end = i in (0, ne)
            if not (end and fixed_w):
                rail_w[i] = k
                k += 1
            if not (end and fixed_t):
                rail_t[i] = k
                k += 1
            if i % epb == 0:
                j = i // epb
                sl[j] = k
                k += 1
                if has_ballast_node:
                    bl[j] = k
                    k += 1
        self.n_dof = k
        self.rail_w, self.rail_theta = rail_w, rail_t
        self.sleeper_dof, self.ballast_dof = sl, bl
        self.element_dofs = np.stack([rail_w[:-1], rail_t[:-1], rail_w[1:], rail_t[1:]], axis=1)

        ke, me = timoshenko_element_matrices(
            le, cfg.youngs_modulus_pa, cfg.shear_modulus_pa, cfg.area_m2, cfg.second_moment_m4,
            cfg.density_kg_m3, cfg.shear_coefficient,
        )
        self.element_stiffness, self.element_mass = ke, me
        rows, cols, kv, mv, cv = [], [], [], [], []

        def add(i, j, kval=0.0, mval=0.0, cval=0.0):
            if i < 0 or j < 0:
                return
            rows.append(i)
            cols.append(j)
            kv.append(kval)
            mv.append(mval)
            cv.append(cval)

        for e in range(ne):
            dofs = self.element_dofs[e]
            for a in range(4):
                for b in range(4):
                    add(dofs[a], dofs[b], ke[a, b], me[a, b])

        def spring(i, j, kk, cc):  # between DOF i and DOF j (j = -1: ground)
            add(i, i, kk, 0.0, cc)
            add(j, j, kk, 0.0, cc)
            add(i, j, -kk, 0.0, -cc)
            add(j, i, -kk, 0.0, -cc)

        for j, node in enumerate(self.sleeper_node):
            spring(rail_w[node], sl[j], cfg.pad_stiffness_n_per_m, cfg.pad_damping_ns_per_m)
            add(sl[j], sl[j], 0.0, cfg.sleeper_mass_kg)
            spring(sl[j], bl[j], cfg.ballast_stiffness_n_per_m, cfg.ballast_damping_ns_per_m)
            if has_ballast_node:
                add(bl[j], bl[j], 0.0, cfg.ballast_mass_kg)
                spring(bl[j], -1, cfg.subgrade_stiffness_n_per_m, cfg.subgrade_damping_ns_per_m)

        shape = (self.n_dof, self.n_dof)
        r, c = np.array(rows), np.array(cols)
        self.K = sp.csr_matrix((kv, (r, c)), shape=shape)
        self.M = sp.csr_matrix((mv, (r, c)), shape=shape)
        self.C = sp.csr_matrix((cv, (r, c)), shape=shape)
        for mat in (self.K, self.M, self.C):
            mat.sum_duplicates()
            mat.eliminate_zeros()
        coo = self.K.tocoo()
        self.half_bandwidth = int(np.max(np.abs(coo.row - coo.col)))

    # -- geometry ---------------------------------------------------------------------------
    def locate(self, x_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Element index and local coordinate ξ ∈ [0, 1] of rail positions ``x_m`` (m).

        Raises :class:`InputError` for a position off the rail (outside [0, L]).
        """
        x = np.asarray(x_m, dtype=float)
        length = self.node_x_m[-1]
        bad = ~np.isfinite(x) | (x < -1e-9) | (x > length + 1e-9)
        if np.any(bad):
            xb = float(np.atleast_1d(x)[np.atleast_1d(bad)][0])
            raise InputError(f"position {xb:g} m is off the rail (model spans 0 to {length:g} m)")
        s = np.clip(x / self.element_length_m, 0.0, self.n_elements)
        e = np.minimum(np.floor(s).astype(int), self.n_elements - 1)
        return e, s - e

    def point_vector(self, x_m: float) -> tuple[np.ndarray, np.ndarray]:
        """DOF indices (4,) and weights (4,) such that ``w(x) = weights @ u[dofs]``.

        Constrained DOFs get index 0 and weight 0.  The same vector distributes a point force
        at ``x`` on the DOFs (consistent load).
        """
        e, xi = self.locate(x_m)
        nw, _ = timoshenko_shape(xi, self.element_length_m, self.phi)
        dofs = self.element_dofs[e]
        w = np.where(dofs >= 0, nw, 0.0)
        return np.where(dofs >= 0, dofs, 0), w

    def interpolation(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`point_vector`: arrays of shape ``x.shape + (4,)``."""
        e, xi = self.locate(x_m)
        nw, _ = timoshenko_shape(xi, self.element_length_m, self.phi)
        dofs = self.element_dofs[e]
        return np.where(dofs >= 0, dofs, 0), np.where(dofs >= 0, nw, 0.0)

    def local_flexibility(self, xi: np.ndarray) -> np.ndarray:
        r"""Deflection (m/N) at a unit load inside an element clamped at both of its nodes.

        The element's shape functions are the exact static Timoshenko solution for loads *at
        the nodes*; a point load inside the element adds the deflection of the element clamped
        at its nodes, loaded at :math:`\xi` — mostly the rail's own shear deflection
        :math:`\approx F L_e \xi(1-\xi)/(\kappa G A)`.  The deflection under a wheel is
        therefore :math:`N(\xi)\cdot u + g(\xi) F`; without :math:`g` the deflection under a
        moving load would have a slope kink at every node and excite the contact at the
        node-passing frequency.  Computed exactly with two sub-elements of lengths
        :math:`a = \xi L_e` and :math:`b = (1-\xi) L_e` meeting at the load.
        """
        cfg = self.config
        x = np.asarray(xi, dtype=float)
        EI = cfg.youngs_modulus_pa * cfg.second_moment_m4
        kGA = cfg.shear_coefficient * cfg.shear_modulus_pa * cfg.area_m2
        le = self.element_length_m
        a = np.clip(x, 0.0, 1.0) * le
        b = le - a
        inside = (a > 1e-9 * le) & (b > 1e-9 * le)
        a = np.where(inside, a, 0.5 * le)
        b = np.where(inside, b, 0.5 * le)

        def end_block(L, sign):  # stiffness of a clamped sub-element at its loaded end
            phi = 12 * EI / (kGA * L * L)
            c = EI / ((1 + phi) * L**3)
            return 12 * c, sign * 6 * L * c, (4 + phi) * L * L * c

        kww_a, kwt_a, ktt_a = end_block(a, -1.0)
        kww_b, kwt_b, ktt_b = end_block(b, 1.0)
        kww, kwt, ktt = kww_a + kww_b, kwt_a + kwt_b, ktt_a + ktt_b
        g = ktt / (kww * ktt - kwt * kwt)
        return np.where(inside, g, 0.0)

    def rail_deflection(self, u: np.ndarray) -> np.ndarray:
        """Nodal rail deflection (m, down) from a state vector (0 at constrained nodes)."""
        return np.where(self.rail_w >= 0, u[..., np.maximum(self.rail_w, 0)], 0.0)

    def sleeper_displacement(self, u: np.ndarray) -> np.ndarray:
        """Sleeper displacement d (m, down) — the Guérin-law input."""
        return u[..., self.sleeper_dof]

    def ballast_compression(self, u: np.ndarray) -> np.ndarray:
        """Ballast compression u_s - u_b (m, positive when compressed)."""
        bottom = u[..., np.maximum(self.ballast_dof, 0)] * (self.ballast_dof >= 0)
        return u[..., self.sleeper_dof] - bottom

    def rail_seat_load(self, u: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """Pad (rail-seat) force k_p (w - u_s) + c_p (w' - u_s') (N, compressive positive)."""
        cfg = self.config
        wn = self.rail_deflection(u)[..., self.sleeper_node]
        f = cfg.pad_stiffness_n_per_m * (wn - u[..., self.sleeper_dof])
        if v is not None:
            vn = self.rail_deflection(v)[..., self.sleeper_node]
            f = f + cfg.pad_damping_ns_per_m * (vn - v[..., self.sleeper_dof])
        return f

    # -- matrices in LAPACK banded form -------------------------------------------------------
    def banded(self, A: sp.spmatrix) -> np.ndarray:
        """Upper banded storage ``ab[bw + i - j, j] = A[i, j]`` (i <= j) of a symmetric matrix."""
        bw = self.half_bandwidth
        coo = sp.triu(A).tocoo()
        ab = np.zeros((bw + 1, self.n_dof))
        ab[bw + coo.row - coo.col, coo.col] = coo.data
        return ab

    @cached_property
    def _static_factor(self) -> np.ndarray:
        return cholesky_banded(self.banded(self.K), lower=False)

    def solve_static(self, f: np.ndarray) -> np.ndarray:
        """Solve K u = f (f: (n_dof,) or (n_dof, k), N) for the static displacement (m)."""
        return cho_solve_banded((self._static_factor, False), f)

    def settled_rail_deflection(self, settlement_m: np.ndarray, x_m: np.ndarray) -> np.ndarray:
        r"""Static rail deflection (m, down) at ``x_m`` over supports that have settled.

        The permanent settlement :math:`\tau_j` of sleeper j (m, down) moves the ground end of
        its support (below the subgrade spring, or below the ballast on rigid subgrade) down by
        :math:`\tau_j`; the static equilibrium of the unloaded track over those supports is the
        rail line the next passage runs on.  For settlement varying slowly over the rail's
        characteristic length this is :math:`\tau` interpolated between sleepers; where it
        varies fast, the rail bends as the track model says (the consistent carry-over of the
        settlement to the rail line).

        Parameters
        ----------
        settlement_m : (n_sleepers,)
            Settlement per sleeper, m, positive down.
        x_m : (k,)
            Rail positions, m.
        """
        tau = np.asarray(settlement_m, dtype=float)
        if tau.shape != self.sleeper_x_m.shape or not np.all(np.isfinite(tau)):
            raise InputError(
                f"settlement must be {self.sleeper_x_m.size} finite values (one per sleeper), "
                f"got shape {tau.shape}"
            )
        cfg = self.config
        f = np.zeros(self.n_dof)
        if cfg.subgrade_stiffness_n_per_m is not None:
            f[self.ballast_dof] = cfg.subgrade_stiffness_n_per_m * tau
        else:
            f[self.sleeper_dof] = cfg.ballast_stiffness_n_per_m * tau
        u = self.solve_static(f)
        dofs, w = self.interpolation(np.asarray(x_m, dtype=float))
        return np.sum(w * u[dofs], axis=-1)

    def load_vector(self, x_m, forces_n) -> np.ndarray:
        """Consistent nodal load vector (n_dof,) of point forces (N, down) at ``x_m`` (m)."""
        f = np.zeros(self.n_dof)
        dofs, w = self.interpolation(np.atleast_1d(np.asarray(x_m, dtype=float)))
        np.add.at(f, dofs, w * np.atleast_1d(forces_n)[:, None])
        return f


@dataclass(frozen=True)
class StaticResult:
    """Static response to point loads (the paper's Fig. 10); all positive down / compressive.

    Attributes: ``x_m`` rail node positions, ``rail_deflection_m`` (n_nodes,),
    ``sleeper_x_m``, ``sleeper_deflection_m`` (n_sleepers,), ``ballast_compression_m``,
    ``rail_seat_load_n`` (n_sleepers,), and the maxima.
    """

    x_m: np.ndarray
    rail_deflection_m: np.ndarray
    sleeper_x_m: np.ndarray
    sleeper_deflection_m: np.ndarray
    ballast_compression_m: np.ndarray
    rail_seat_load_n: np.ndarray
    load_x_m: np.ndarray
    load_n: np.ndarray
    deflection_under_loads_m: np.ndarray

    def to_dict(self) -> dict:
        return {
            "load_x_m": self.load_x_m,
            "load_n": self.load_n,
            "rail_deflection_m": float(np.max(self.deflection_under_loads_m)),
            "rail_deflection_under_loads_m": self.deflection_under_loads_m,
            "max_rail_deflection_m": float(np.max(self.rail_deflection_m)),
            "sleeper_deflection_m": float(np.max(self.sleeper_deflection_m)),
            "max_ballast_compression_m": float(np.max(self.ballast_compression_m)),
            "max_rail_seat_load_n": float(np.max(self.rail_seat_load_n)),
            "sum_rail_seat_loads_n": float(np.sum(self.rail_seat_load_n)),
        }


def static_response(track: Track, x_m, loads_n) -> StaticResult:
    """Static response of the track to point loads.

    Parameters
    ----------
    track : Track
    x_m : float or array_like (k,)
        Load positions along the rail (m, within [0, L]).
    loads_n : float or array_like (k,)
        Loads (N, positive down).
    """
    x = np.atleast_1d(np.asarray(x_m, dtype=float))
    p = np.broadcast_to(np.atleast_1d(np.asarray(loads_n, dtype=float)), x.shape)
    if not np.all(np.isfinite(p)):
        raise InputError("static loads must be finite numbers (N)")
    u = track.solve_static(track.load_vector(x, p))
    dofs, w = track.interpolation(x)
    # under each load, the clamped-element deflection of its own load (Track.local_flexibility)
    local = track.local_flexibility(track.locate(x)[1]) * p
    return StaticResult(
        x_m=track.node_x_m,
        rail_deflection_m=track.rail_deflection(u),
        sleeper_x_m=track.sleeper_x_m,
        sleeper_deflection_m=track.sleeper_displacement(u),
        ballast_compression_m=track.ballast_compression(u),
        rail_seat_load_n=track.rail_seat_load(u),
        load_x_m=x,
        load_n=np.array(p),
        deflection_under_loads_m=np.sum(w * u[dofs], axis=-1) + local,
    )


@dataclass(frozen=True)
class Receptance:
    """Point receptance ``H(f) = w/F`` (m/N, complex) of the rail at ``x_m``."""

    x_m: float
    freq_hz: np.ndarray
    receptance_m_per_n: np.ndarray

    @property
    def magnitude(self) -> np.ndarray:
        return np.abs(self.receptance_m_per_n)

    def peaks_hz(self) -> np.ndarray:
        """Frequencies of the local maxima of ``|H|`` (Hz)."""
        m = self.magnitude
        i = np.flatnonzero((m[1:-1] > m[:-2]) & (m[1:-1] >= m[2:])) + 1
        return self.freq_hz[i]

    def to_dict(self) -> dict:
        return {
            "x_m": self.x_m,
            "freq_hz": self.freq_hz,
            "magnitude_m_per_n": self.magnitude,
            "phase_deg": np.degrees(np.angle(self.receptance_m_per_n)),
            "peaks_hz": self.peaks_hz(),
        }


def receptance(track: Track, x_m: float, freq_hz) -> Receptance:
    r"""Point receptance of the rail at ``x_m``: :math:`H(\omega) = N^T(K + i\omega C - \omega^2 M)^{-1}N`.

    Parameters
    ----------
    track : Track
    x_m : float
        Excitation and response position on the rail (m).
    freq_hz : array_like
        Frequencies (Hz, > 0).
    """
    import scipy.sparse.linalg as spla

    f = np.asarray(freq_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise InputError("receptance frequencies must be a non-empty list of positive numbers (Hz)")
    dofs, w = track.point_vector(float(x_m))
    load = np.zeros(track.n_dof)
    np.add.at(load, dofs, w)
    K, C, M = track.K.tocsc(), track.C.tocsc(), track.M.tocsc()
    out = np.empty(f.size, dtype=complex)
    for i, fi in enumerate(f):
        om = 2 * np.pi * fi
        u = spla.spsolve((K - om * om * M + 1j * om * C).tocsc(), load.astype(complex))
        out[i] = w @ u[dofs]
    return Receptance(x_m=float(x_m), freq_hz=f, receptance_m_per_n=out)
