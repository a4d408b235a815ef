r"""How the sleepers' settlement reaches the rail line: ``paper``, ``bending`` and ``voids``.

Each iteration of the prediction loop turns the accumulated settlement :math:`\tau_j` of every
sleeper (m, positive down) into the rail line the next passage runs on.  Three models:

``paper``
    The paper's mesh update: the settlement is added to the rail line at each point, the mesh
    follows it stress-free.  Settlement is known at the sleepers only; between two sleepers the
    rail line is **linear** in x (:func:`paper_rail_line`): moving the support nodes of a
    stress-free mesh by :math:`\tau_j` and keeping the rail straight between them is the
    update that adds no curvature the settlement field does not contain.  Any smooth
    interpolant would differ from it by at most :math:`a^2|\tau''|/8` (a the sleeper spacing),
    which is below 1 µm for the settlement fields of a prediction.
``bending``
    The static rail line over supports whose ground ends have settled
    (:meth:`Track.settled_rail_deflection`): linear, bilateral supports; the rail bends over a
    sleeper that settled more than its neighbours and the support pulls that sleeper down.
``voids``
    Unilateral sleeper–ballast contact (:func:`void_rest_state`): the settled ballast surface
    lies :math:`\tau_j` below the sleeper's unsettled position; under the track's self-weight
    (rail, sleepers, ballast masses) the track comes to rest on it with contacts that can only
    push.  A sleeper the rail holds above its ballast hangs over a void
    :math:`g_j = \tau_j - c_j^{rest} > 0`; it carries no ballast force in a passage until its
    travel closes the void (:mod:`track_twin.core.passage.voids`), and the deflection that
    feeds the settlement law is the support's compression beyond the void,
    :math:`d_j = \max(0, \max_t u_{s,j} - g_j)`.  A support that rests on its ballast is the
    linear support of the track model in the passage, as in ``bending`` (the linear model's
    convention that the static preload keeps the sleeper on the ballast).
"""

from __future__ import annotations

from dataclasses import dataclass
import weakref

import numpy as np
from scipy.linalg import LinAlgError, cho_solve_banded, cholesky_banded

from .errors import InputError
from .track import Track, timoshenko_shape

__all__ = [
    "CARRY_OVERS",
    "GRAVITY_M_S2",
    "paper_rail_line",
    "self_weight_load",
    "RestState",
    "void_rest_state",
    "support_vectors",
    "static_with_voids",
    "rest_rail_line",
]

#: The carry-over models (``prediction.carry_over``).
CARRY_OVERS = ("paper", "bending", "voids")
#: Standard gravity (m/s²) for the self-weight of the track at rest.
GRAVITY_M_S2 = 9.80665
_MAX_ACTIVE_SET_ITERATIONS = 200


def _check_tau(track: Track, settlement_m) -> np.ndarray:
    tau = np.asarray(settlement_m, dtype=float)
    if tau.shape != track.sleeper_x_m.shape or not np.all(np.isfinite(tau)):
        raise InputError(
            f"settlement must be {track.sleeper_x_m.size} finite values (one per sleeper), "
            f"got shape {tau.shape}"
        )
    return tau


def paper_rail_line(track: Track, settlement_m, x_m) -> np.ndarray:
    r"""Rail line change (m, down) of the paper's mesh update at ``x_m``.

    :math:`w(x) = \tau_j + (\tau_{j+1} - \tau_j)(x - x_j)/a` for :math:`x_j \le x \le x_{j+1}`:
    the settlement of each sleeper added to the rail at that sleeper, the rail straight between
    two sleepers (see the module docstring for why linear).
    """
    tau = _check_tau(track, settlement_m)
    return np.interp(np.asarray(x_m, dtype=float), track.sleeper_x_m, tau)


def self_weight_load(track: Track, gravity_m_s2: float = GRAVITY_M_S2) -> np.ndarray:
    """Consistent nodal load vector (N, down) of the track's self-weight: the rail (ρ A g per
    metre, integrated with the element's shape functions), half-sleepers and ballast masses."""
    cfg = track.config
    le = track.element_length_m
    q = cfg.density_kg_m3 * cfg.area_m2 * gravity_m_s2  # N/m
    xg, wg = np.polynomial.legendre.leggauss(4)
    nw, _ = timoshenko_shape(0.5 * (xg + 1.0), le, track.phi)
    fe = q * le * 0.5 * (wg @ nw)  # (4,) equivalent loads of one element
    f = np.zeros(track.n_dof)
    for e in range(track.n_elements):
        dofs = track.element_dofs[e]
        ok = dofs >= 0
        np.add.at(f, dofs[ok], fe[ok])
    f[track.sleeper_dof] += cfg.sleeper_mass_kg * gravity_m_s2
    if cfg.subgrade_stiffness_n_per_m is not None and cfg.ballast_mass_kg > 0:
        f[track.ballast_dof] += cfg.ballast_mass_kg * gravity_m_s2
    return f


def support_vectors(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """DOFs of each ballast spring's two ends: ``(top, bottom)`` per sleeper, bottom -1 on
    rigid subgrade; the spring's compression is ``u[top] - u[bottom]``."""
    return track.sleeper_dof.copy(), track.ballast_dof.copy()


def _without(track: Track, ab: np.ndarray, open_: np.ndarray, k: float) -> np.ndarray:
    """Upper banded ``ab`` with stiffness ``k`` of the ballast springs of ``open_`` removed."""
    out = ab.copy()
    bw = track.half_bandwidth
    top, bot = support_vectors(track)
    for j in np.flatnonzero(open_):
        s, b = top[j], bot[j]
        out[bw, s] -= k
        if b >= 0:
            out[bw, b] -= k
            lo, hi = min(s, b), max(s, b)
            out[bw + lo - hi, hi] += k
    return out


def _compression(track: Track, u: np.ndarray) -> np.ndarray:
    top, bot = support_vectors(track)
    return u[..., top] - np.where(bot >= 0, u[..., np.maximum(bot, 0)], 0.0)


@dataclass(frozen=True)
class RestState:
    """The track at rest on a settled ballast surface with unilateral contact.

    Attributes
    ----------
    u_m : (n_dof,) displacements from the unsettled, unloaded geometry (m, down), self-weight
        included.
    closed : (n_sleepers,) bool, the sleeper rests on its ballast.
    void_m : (n_sleepers,) depth of the void under each sleeper at rest (m; 0 where closed).
    ballast_force_n : (n_sleepers,) ballast contact force at rest (N, >= 0).
    iterations : active-set iterations the solve took.
    """

    u_m: np.ndarray
    closed: np.ndarray
    void_m: np.ndarray
    ballast_force_n: np.ndarray
    iterations: int

    def rail_deflection_at(self, track: Track, x_m) -> np.ndarray:
        """Rail deflection at rest (m, down) at positions ``x_m`` (m)."""
        dofs, w = track.interpolation(np.asarray(x_m, dtype=float))
        return np.sum(w * self.u_m[dofs], axis=-1)


def static_with_voids(
    track: Track, gap_m: np.ndarray, load_n: np.ndarray, *, unilateral: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, int]:
    r"""Static equilibrium with ballast springs that act only once their gap is closed.

    Solves :math:`K_{\bar O} u = f + \sum_{j \notin O,\, j \in U} k_b g_j b_j` with the open set
    :math:`O = \{j \in U : b_j\cdot u < g_j\}` found by a primal active-set (semismooth Newton)
    iteration; :math:`K_{\bar O}` is K with the ballast springs of O removed (a banded
    refactorisation per iterate).  Supports outside ``unilateral`` (default: all) are linear.

    Parameters
    ----------
    gap_m : (n_sleepers,) gap between sleeper and ballast (m) in the coordinates of ``load_n``.
    load_n : (n_dof,) nodal loads (N, down).
    unilateral : (n_sleepers,) bool, supports that can open.

    Returns
    -------
    u, closed, iterations
    """
    cfg = track.config
    kb = cfg.ballast_stiffness_n_per_m
    g = np.asarray(gap_m, dtype=float)
    uni = np.ones(g.size, bool) if unilateral is None else np.asarray(unilateral, bool)
    top, bot = support_vectors(track)
    K_ab = _banded_K(track)
    open_ = np.zeros(g.size, bool)
    for it in range(1, _MAX_ACTIVE_SET_ITERATIONS + 1):
        f = np.array(load_n, dtype=float)
        act = uni & ~open_
        np.add.at(f, top[act], kb * g[act])
        sub = act & (bot >= 0)
        np.add.at(f, bot[sub], -kb * g[sub])
        # the linear supports outside `uni` keep their gap offset too (zero in practice)
        lin = ~uni & (g != 0)
        np.add.at(f, top[lin], kb * g[lin])
        try:
            U = cholesky_banded(_without(track, K_ab, open_, kb), lower=False)
        except LinAlgError:
            raise InputError("no static equilibrium: too few supports in contact with the ballast") from None
        u = cho_solve_banded((U, False), f)
        c = _compression(track, u)
        new_open = uni & (c < g)
        if np.array_equal(new_open, open_):
            return u, ~open_, it
        open_ = new_open
    raise InputError("the sleeper-ballast contact set did not settle (active-set iteration)")


_K_CACHE: "weakref.WeakKeyDictionary[Track, np.ndarray]" = weakref.WeakKeyDictionary()
_REST0: "weakref.WeakKeyDictionary[Track, RestState]" = weakref.WeakKeyDictionary()


def _banded_K(track: Track) -> np.ndarray:
    if track not in _K_CACHE:
        _K_CACHE[track] = track.banded(track.K)
    return _K_CACHE[track]


def void_rest_state(track: Track, settlement_m, *, gravity_m_s2: float = GRAVITY_M_S2) -> RestState:
    r"""The track at rest under its self-weight on the settled ballast surface.

    The ballast top under sleeper j lies :math:`\tau_j` below the sleeper's unsettled position;
    the ballast spring pushes with :math:`k_b \max(c_j - \tau_j, 0)`, :math:`c_j` the spring's
    compression from the unsettled geometry.  This is the linear complementarity problem
    :math:`\lambda \ge 0,\ \lambda/k_b - (c - \tau) \ge 0,\ \lambda(\lambda/k_b - c + \tau) = 0`
    with the track's equilibrium, solved by :func:`static_with_voids`.

    Parameters
    ----------
    settlement_m : (n_sleepers,) settlement τ (m, down), one per sleeper.
    """
    tau = _check_tau(track, settlement_m)
    fg = self_weight_load(track, gravity_m_s2)
    u, closed, it = static_with_voids(track, tau, fg)
    c = _compression(track, u)
    kb = track.config.ballast_stiffness_n_per_m
    void = np.where(closed, 0.0, np.maximum(tau - c, 0.0))
    return RestState(u_m=u, closed=closed, void_m=void,
                     ballast_force_n=np.where(closed, kb * np.maximum(c - tau, 0.0), 0.0),
                     iterations=it)


def rest_rail_line(track: Track, settlement_m, x_m) -> tuple[np.ndarray, RestState]:
    """Rail line change (m, down) at ``x_m`` of the ``voids`` carry-over, and the rest state:
    the rest line over the settled surface minus the rest line of the unsettled track (the
    self-weight bowl, which the linear passages leave out)."""
    rest = void_rest_state(track, settlement_m)
    base = _unsettled_rest(track)
    x = np.asarray(x_m, dtype=float)
    return rest.rail_deflection_at(track, x) - base.rail_deflection_at(track, x), rest


def _unsettled_rest(track: Track) -> RestState:
    if track not in _REST0:
        _REST0[track] = void_rest_state(track, np.zeros(track.sleeper_x_m.size))
    return _REST0[track]
