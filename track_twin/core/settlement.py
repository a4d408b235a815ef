r"""Ballast settlement laws behind one interface.

Every law maps the per-sleeper deflection of a loading cycle and a number of cycles to a
settlement increment.  Units outside a law are SI: deflections ``d_m`` and settlements
``tau_m`` in metres, positive **down**; rates in m/cycle.  A law that is published in other
units (Guérin's law is written in millimetres) converts explicitly at its boundary.

One *load cycle* is one axle passage (the seed paper's N counts axle passages).

Laws
----
* :class:`GuerinLaw` — :math:`d\tau/dN = \alpha\,d^{\beta}` (τ, d in mm), every coefficient set
  of the seed paper's Table 1 (:data:`GUERIN_SETS`).  d enters directly.
* :class:`ShentonLaw` — :math:`S(N) = k_1 N^{0.2} + k_2 N`.  Published as a function of N only.
* :class:`SatoLaw` — :math:`S(N) = \gamma(1 - e^{-a N}) + b N`.  Published as a function of N only.
* :class:`WithConsolidation` — adds an initial consolidation phase to any law.

For the N-laws (Shenton, Sato, consolidation) the loop's deflection can optionally scale the
whole curve, :math:`S(N; d) = (d/d_\mathrm{ref})^{m} S_0(N)`; this scaling is **not** part of the
published laws (it is a user-supplied model; the default :math:`m = 0` keeps the published
form, in which d does not enter).  With a deflection that changes from cycle block to cycle
block, the N-laws are advanced by *time hardening*: the increment from N to N + ΔN is
:math:`S(N + \Delta N; d) - S(N; d)` with the current d, N being the cycles already applied.

Sources
-------
* Guérin N., Sab K., Moucheront P. (1999). Identification expérimentale d'une loi de tassement
  du ballast. *Canadian Geotechnical Journal* 36(3), 523–532.
* Al-Shaer A., Duhamel D., Sab K., Foret G., Schmitt L. (2008). Experimental settlement and
  dynamic behavior of a portion of ballasted railway track under high speed trains. *Journal of
  Sound and Vibration* 316, 211–233.
* Bodin V. (2001). *Comportement du ballast des voies ferrées soumises à un chargement vertical
  et latéral*. PhD thesis, ENPC Paris (the set listed as "Bordin" in the seed paper's Table 1).
* Shenton M.J. (1985). Ballast deformation and track deterioration. In *Track Technology*,
  Thomas Telford, London, 253–265.
* Sato Y. (1995). Japanese studies on deterioration of ballasted track. *Vehicle System
  Dynamics* 24 (sup1), 197–208.
* Dahlberg T. (2001). Some railroad settlement models — a critical review. *Proc. IMechE Part F*
  215(4), 289–300 (review of the laws above).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import ConfigError, InputError
from .params import Config, param

__all__ = [
    "GUERIN_SETS",
    "LAW_NAMES",
    "GuerinCoefficients",
    "GuerinLaw",
    "SatoLaw",
    "SettlementConfig",
    "SettlementLaw",
    "AccumulatedSettlement",
    "ShentonLaw",
    "WithConsolidation",
    "guerin_alpha_si",
]


# --------------------------------------------------------------------------------------------
# state
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AccumulatedSettlement:
    """Accumulated loading of a section: cycles applied and settlement per sleeper.

    Attributes
    ----------
    cycles
        Load cycles (axle passages) applied so far, N ≥ 0.
    tau_m
        Accumulated settlement per sleeper, m, positive down, shape ``(n_sleepers,)``.
    """

    cycles: float
    tau_m: np.ndarray = field(repr=False)

    @classmethod
    def initial(cls, n_sleepers: int) -> "AccumulatedSettlement":
        """The unloaded state: N = 0, τ = 0 at ``n_sleepers`` sleepers."""
        return cls(0.0, np.zeros(int(n_sleepers)))

    def advanced(self, n_cycles: float, increment_m: np.ndarray) -> "AccumulatedSettlement":
        """The state after ``n_cycles`` more cycles that settled by ``increment_m`` (m)."""
        return AccumulatedSettlement(self.cycles + float(n_cycles), self.tau_m + increment_m)


def _deflection(d_m) -> np.ndarray:
    d = np.asarray(d_m, dtype=float)
    if not np.all(np.isfinite(d)):
        raise InputError("sleeper deflection `d_m` contains non-finite values")
    # A sleeper that never moves down in a cycle does not load the ballast: no settlement.
    return np.maximum(d, 0.0)


def _cycles(n_cycles: float, name: str = "n_cycles") -> float:
    n = float(n_cycles)
    if not math.isfinite(n) or n < 0.0:
        raise InputError(f"`{name}` must be a finite number >= 0 cycles, got {n_cycles!r}")
    return n


# --------------------------------------------------------------------------------------------
# interface
# --------------------------------------------------------------------------------------------
class SettlementLaw(ABC):
    r"""A settlement law: per-sleeper settlement increments from deflections and cycles.

    Subclasses implement :meth:`rate`, :meth:`settle` and :meth:`closed_form`; all three are
    vectorised over sleepers (``d_m`` of any shape) and take/return SI units.
    """

    #: short name of the law, as in :class:`SettlementConfig`.
    name: str = ""

    @abstractmethod
    def rate(self, d_m, state: AccumulatedSettlement | None = None) -> np.ndarray:
        r"""Settlement rate :math:`d\tau/dN` in m/cycle at the state's cycle count.

        Parameters
        ----------
        d_m
            Maximum downward sleeper deflection of one cycle, m (positive down), any shape.
        state
            Accumulated state (only its ``cycles`` matter for the N-laws); ``None`` is N = 0.
        """

    @abstractmethod
    def settle(self, d_m, n_cycles: float, state: AccumulatedSettlement | None = None) -> np.ndarray:
        r"""Settlement increment over ``n_cycles`` more cycles at constant ``d_m``, m (≥ 0).

        Parameters
        ----------
        d_m
            Maximum downward sleeper deflection of each cycle, m, any shape.
        n_cycles
            Number of load cycles ΔN ≥ 0 (axle passages).
        state
            State before the increment; ``None`` is the unloaded state (N = 0).
        """

    @abstractmethod
    def closed_form(self, d_m, n_cycles: float) -> np.ndarray:
        """Settlement after ``n_cycles`` cycles from the unloaded state at constant ``d_m``, m."""

    def describe(self) -> str:
        """One line naming the law and its coefficients."""
        return self.name

    def to_dict(self) -> dict:
        """Name and coefficients, for JSON output."""
        return {"name": self.name, "description": self.describe()}


# --------------------------------------------------------------------------------------------
# Guérin
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GuerinCoefficients:
    """One coefficient set of Guérin's law, in the law's own units (τ and d in mm).

    Attributes
    ----------
    alpha_mm
        α in mm^(1−β)/cycle.
    beta
        β, dimensionless.
    source
        Where the set comes from.
    """

    alpha_mm: float
    beta: float
    source: str


#: The seed paper's Table 1.  The paper's Table 1 gives α = 1.44e-6 for
#: Guérin's own set and its text 0.48e-6: both are offered.
GUERIN_SETS: Mapping[str, GuerinCoefficients] = {
    "guerin": GuerinCoefficients(1.44e-6, 2.51, "Guérin et al. 1999, seed paper Table 1"),
    "guerin_text": GuerinCoefficients(
        0.48e-6, 2.51, "Guérin et al. 1999, value quoted in the seed paper's text"
    ),
    "bordin": GuerinCoefficients(2.50e-6, 1.17, "Bodin 2001 ('Bordin'), seed paper Table 1"),
    "al_shaer_lt350_normal": GuerinCoefficients(
        9.67e-6, 1.46, "Al-Shaer et al. 2008, v < 350 km/h, normal soil; seed paper Table 1"
    ),
    "al_shaer_lt350_soft": GuerinCoefficients(
        3.05e-6, 2.41, "Al-Shaer et al. 2008, v < 350 km/h, soft soil; seed paper Table 1"
    ),
    "al_shaer_gt350_normal": GuerinCoefficients(
        1.10e-6, 1.5, "Al-Shaer et al. 2008, v > 350 km/h, normal soil; seed paper Table 1"
    ),
    "al_shaer_gt350_soft": GuerinCoefficients(
        1.33e-6, 1.56, "Al-Shaer et al. 2008, v > 350 km/h, soft soil; seed paper Table 1"
    ),
}


def guerin_alpha_si(alpha_mm: float, beta: float) -> float:
    r"""Guérin's α converted from millimetre units to SI.

    .. math:: \alpha_\mathrm{SI} = \alpha_\mathrm{mm}\,10^{-3(1-\beta)}

    so that :math:`d\tau_m/dN = \alpha_\mathrm{SI}\, d_m^{\beta}` with τ and d in metres
    (from :math:`\tau_{mm} = 10^3\tau_m`, :math:`d_{mm} = 10^3 d_m`).

    Parameters
    ----------
    alpha_mm
        α in mm^(1−β)/cycle.
    beta
        β, dimensionless.

    Returns
    -------
    float
        α in m^(1−β)/cycle.
    """
    return float(alpha_mm) * 10.0 ** (-3.0 * (1.0 - float(beta)))


class GuerinLaw(SettlementLaw):
    r"""Guérin's law: the settlement rate is a power of the cycle's deflection.

    .. math:: \frac{d\tau}{dN} = \alpha\, d^{\beta} \qquad (\tau, d \text{ in mm})

    d is the maximum elastic deflection of ballast and subgrade during the loading cycle — the
    sleeper's largest downward displacement in a passage (it enters directly).  The rate does
    not depend on N, so at constant d, :math:`\tau(N) = N\alpha d^{\beta}`.  Negative d (the
    sleeper never goes down) gives no settlement.

    Parameters
    ----------
    alpha_mm
        α in mm^(1−β)/cycle (the paper's unit).
    beta
        β, dimensionless, > 0.
    label
        Name of the coefficient set (for output).

    References
    ----------
    Guérin, Sab & Moucheront (1999), Can. Geotech. J. 36, 523–532; coefficient sets from the
    seed paper's Table 1 (:data:`GUERIN_SETS`).
    """

    name = "guerin"

    def __init__(self, alpha_mm: float, beta: float, label: str = "custom"):
        if not (math.isfinite(alpha_mm) and alpha_mm > 0):
            raise ConfigError(f"`settlement.alpha` must be > 0, got {alpha_mm!r}")
        if not (math.isfinite(beta) and beta > 0):
            raise ConfigError(f"`settlement.beta` must be > 0, got {beta!r}")
        self.alpha_mm = float(alpha_mm)
        self.beta = float(beta)
        self.label = label
        self.alpha_si = guerin_alpha_si(self.alpha_mm, self.beta)

    @classmethod
    def from_set(cls, name: str) -> "GuerinLaw":
        """The law with coefficient set ``name`` of :data:`GUERIN_SETS`."""
        try:
            c = GUERIN_SETS[name]
        except KeyError:
            raise ConfigError(
                f"`settlement.coefficient_set` must be one of {', '.join(GUERIN_SETS)}, "
                f"got {name!r}"
            ) from None
        return cls(c.alpha_mm, c.beta, label=name)

    def rate(self, d_m, state=None) -> np.ndarray:
        return self.alpha_si * _deflection(d_m) ** self.beta

    def settle(self, d_m, n_cycles, state=None) -> np.ndarray:
        return _cycles(n_cycles) * self.rate(d_m)

    def closed_form(self, d_m, n_cycles) -> np.ndarray:
        return _cycles(n_cycles) * self.alpha_si * _deflection(d_m) ** self.beta

    def describe(self) -> str:
        return (
            f"Guérin dτ/dN = α·d^β ({self.label}: α = {self.alpha_mm:g} mm^(1-β)/cycle, "
            f"β = {self.beta:g}; α_SI = {self.alpha_si:.6g} m^(1-β)/cycle)"
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "coefficient_set": self.label,
            "alpha_mm": self.alpha_mm,
            "beta": self.beta,
            "alpha_si": self.alpha_si,
            "description": self.describe(),
        }


# --------------------------------------------------------------------------------------------
# laws written as S(N)
# --------------------------------------------------------------------------------------------
class _CurveLaw(SettlementLaw):
    r"""A law written as a settlement curve :math:`S(N; d) = s(d)\,S_0(N)`, time hardening.

    :math:`s(d) = (d/d_\mathrm{ref})^{m}` (user-supplied scaling; m = 0: d does not enter).
    Subclasses give :math:`S_0(N)`, its derivative and the stable difference
    :math:`S_0(N + \Delta N) - S_0(N)`.
    """

    def __init__(self, deflection_exponent: float = 0.0, reference_deflection_m: float = 1e-3):
        if not (math.isfinite(deflection_exponent) and deflection_exponent >= 0):
            raise ConfigError(
                f"`settlement.deflection_exponent` must be >= 0, got {deflection_exponent!r}"
            )
        if not (math.isfinite(reference_deflection_m) and reference_deflection_m > 0):
            raise ConfigError(
                f"`settlement.reference_deflection` must be > 0 m, got {reference_deflection_m!r}"
            )
        self.deflection_exponent = float(deflection_exponent)
        self.reference_deflection_m = float(reference_deflection_m)

    def scale(self, d_m) -> np.ndarray:
        """Deflection factor :math:`s(d) = (\\max(d, 0)/d_\\mathrm{ref})^{m}` (1 when m = 0)."""
        d = _deflection(d_m)
        if self.deflection_exponent == 0.0:
            return np.ones_like(d)
        return (d / self.reference_deflection_m) ** self.deflection_exponent

    @abstractmethod
    def _curve(self, n: float) -> float: ...

    @abstractmethod
    def _slope(self, n: float) -> float: ...

    @abstractmethod
    def _difference(self, n: float, dn: float) -> float: ...

    def rate(self, d_m, state=None) -> np.ndarray:
        n = 0.0 if state is None else state.cycles
        return self.scale(d_m) * self._slope(n)

    def settle(self, d_m, n_cycles, state=None) -> np.ndarray:
        n0 = 0.0 if state is None else _cycles(state.cycles, "state.cycles")
        return self.scale(d_m) * self._difference(n0, _cycles(n_cycles))

    def closed_form(self, d_m, n_cycles) -> np.ndarray:
        return self.scale(d_m) * self._curve(_cycles(n_cycles))

    def _scaling_text(self) -> str:
        if self.deflection_exponent == 0.0:
            return "d does not enter"
        return f"× (d/{self.reference_deflection_m:g} m)^{self.deflection_exponent:g}"


class ShentonLaw(_CurveLaw):
    r"""Shenton's law: a decaying power of N plus a linear term.

    .. math:: S(N) = k_1 N^{p} + k_2 N, \qquad p = 0.2

    As published, S depends on N only (k₁, k₂ fitted to a given track and traffic); here the
    curve may be scaled by :math:`(d/d_\mathrm{ref})^{m}` (user model, default m = 0: d does not
    enter).  The rate :math:`k_1 p N^{p-1} + k_2` is infinite at N = 0.

    Parameters
    ----------
    k1_m
        k₁, m (settlement at N = 1 of the power term).
    k2_m
        k₂, m/cycle.
    exponent
        p, dimensionless (Shenton: 0.2).
    deflection_exponent, reference_deflection_m
        m and :math:`d_\mathrm{ref}` (m) of the optional deflection scaling.

    References
    ----------
    Shenton (1985), *Track Technology*, 253–265; Dahlberg (2001), Proc. IMechE F 215, 289–300.
    Coefficients are track-specific and must be supplied (no defaults are shipped).
    """

    name = "shenton"

    def __init__(
        self,
        k1_m: float,
        k2_m: float,
        exponent: float = 0.2,
        deflection_exponent: float = 0.0,
        reference_deflection_m: float = 1e-3,
    ):
        super().__init__(deflection_exponent, reference_deflection_m)
        for key, v in (("shenton_k1", k1_m), ("shenton_k2", k2_m)):
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"`settlement.{key}` must be >= 0, got {v!r}")
        if not (math.isfinite(exponent) and 0 < exponent <= 1):
            raise ConfigError(f"`settlement.shenton_exponent` must be in (0, 1], got {exponent!r}")
        self.k1_m, self.k2_m, self.exponent = float(k1_m), float(k2_m), float(exponent)

    def _curve(self, n):
        return self.k1_m * n**self.exponent + self.k2_m * n

    def _slope(self, n):
        if n == 0.0:
            return math.inf if self.k1_m > 0 else self.k2_m
        return self.k1_m * self.exponent * n ** (self.exponent - 1.0) + self.k2_m

    def _difference(self, n, dn):
        if n == 0.0:
            return self._curve(dn)
        # (n+dn)^p - n^p without cancellation for dn << n
        power = n**self.exponent * math.expm1(self.exponent * math.log1p(dn / n))
        return self.k1_m * power + self.k2_m * dn

    def describe(self) -> str:
        return (
            f"Shenton S = k1·N^{self.exponent:g} + k2·N (k1 = {self.k1_m:g} m, "
            f"k2 = {self.k2_m:g} m/cycle; {self._scaling_text()})"
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "k1_m": self.k1_m,
            "k2_m": self.k2_m,
            "exponent": self.exponent,
            "deflection_exponent": self.deflection_exponent,
            "reference_deflection_m": self.reference_deflection_m,
            "description": self.describe(),
        }


class SatoLaw(_CurveLaw):
    r"""Sato's law: exponential initial consolidation plus linear long-term settlement.

    .. math:: S(N) = \gamma\,(1 - e^{-a N}) + b N

    As published, S depends on N only (γ, a, b fitted per track; Sato relates b to the sleeper
    pressure and track condition); here the curve may be scaled by
    :math:`(d/d_\mathrm{ref})^{m}` (user model, default m = 0: d does not enter).

    Parameters
    ----------
    gamma_m
        γ, m (the consolidation settlement).
    a_per_cycle
        a (Sato's α), 1/cycle.
    b_m_per_cycle
        b (Sato's β), m/cycle.
    deflection_exponent, reference_deflection_m
        m and :math:`d_\mathrm{ref}` (m) of the optional deflection scaling.

    References
    ----------
    Sato (1995), Vehicle System Dynamics 24 (sup1), 197–208; Dahlberg (2001).  Coefficients are
    track-specific and must be supplied (no defaults are shipped).
    """

    name = "sato"

    def __init__(
        self,
        gamma_m: float,
        a_per_cycle: float,
        b_m_per_cycle: float,
        deflection_exponent: float = 0.0,
        reference_deflection_m: float = 1e-3,
    ):
        super().__init__(deflection_exponent, reference_deflection_m)
        for key, v in (("sato_gamma", gamma_m), ("sato_a", a_per_cycle), ("sato_b", b_m_per_cycle)):
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"`settlement.{key}` must be >= 0, got {v!r}")
        self.gamma_m, self.a, self.b = float(gamma_m), float(a_per_cycle), float(b_m_per_cycle)

    def _curve(self, n):
        return -self.gamma_m * math.expm1(-self.a * n) + self.b * n

    def _slope(self, n):
        return self.gamma_m * self.a * math.exp(-self.a * n) + self.b

    def _difference(self, n, dn):
        return -self.gamma_m * math.exp(-self.a * n) * math.expm1(-self.a * dn) + self.b * dn

    def describe(self) -> str:
        return (
            f"Sato S = γ(1 - e^(-aN)) + bN (γ = {self.gamma_m:g} m, a = {self.a:g} 1/cycle, "
            f"b = {self.b:g} m/cycle; {self._scaling_text()})"
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "gamma_m": self.gamma_m,
            "a_per_cycle": self.a,
            "b_m_per_cycle": self.b,
            "deflection_exponent": self.deflection_exponent,
            "reference_deflection_m": self.reference_deflection_m,
            "description": self.describe(),
        }


class WithConsolidation(SettlementLaw):
    r"""A law plus an initial consolidation phase of the freshly tamped ballast.

    .. math::
        \tau(N) = \tau_\mathrm{law}(N) + c_0\,(d/d_\mathrm{ref})^{m}\,
                  \left(1 - e^{-N/N_0}\right)

    The consolidation adds :math:`c_0` (at the reference deflection), 63 % of it within the
    first :math:`N_0` cycles and 99 % within :math:`4.6 N_0`.  The exponential form is the first
    term of Sato's law (Sato 1995); using it as an add-on to another law, and its d-scaling, is a
    user-supplied model, not a published calibration.  Advanced by time hardening like the
    N-laws.

    Parameters
    ----------
    law
        The long-term law.
    amplitude_m
        :math:`c_0`, m, ≥ 0.
    cycles
        :math:`N_0`, cycles, > 0.
    deflection_exponent, reference_deflection_m
        m (≥ 0) and :math:`d_\mathrm{ref}` (m) of the deflection scaling.
    """

    def __init__(
        self,
        law: SettlementLaw,
        amplitude_m: float,
        cycles: float,
        deflection_exponent: float = 0.0,
        reference_deflection_m: float = 1e-3,
    ):
        self.law = law
        self.name = law.name
        self._phase = SatoLaw(
            amplitude_m, 1.0 / cycles, 0.0, deflection_exponent, reference_deflection_m
        )
        self.amplitude_m, self.cycles = float(amplitude_m), float(cycles)

    def rate(self, d_m, state=None) -> np.ndarray:
        return self.law.rate(d_m, state) + self._phase.rate(d_m, state)

    def settle(self, d_m, n_cycles, state=None) -> np.ndarray:
        return self.law.settle(d_m, n_cycles, state) + self._phase.settle(d_m, n_cycles, state)

    def closed_form(self, d_m, n_cycles) -> np.ndarray:
        return self.law.closed_form(d_m, n_cycles) + self._phase.closed_form(d_m, n_cycles)

    def describe(self) -> str:
        return (
            f"{self.law.describe()} + consolidation c0·(1 - e^(-N/N0)) "
            f"(c0 = {self.amplitude_m:g} m, "
            f"N0 = {self.cycles:g}; {self._phase._scaling_text()})"
        )

    def to_dict(self) -> dict:
        out = dict(self.law.to_dict())
        out["consolidation"] = {
            "amplitude_m": self.amplitude_m,
            "cycles": self.cycles,
            "deflection_exponent": self._phase.deflection_exponent,
            "reference_deflection_m": self._phase.reference_deflection_m,
        }
        out["description"] = self.describe()
        return out


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------
#: Laws selectable by name in :class:`SettlementConfig`.
LAW_NAMES: tuple[str, ...] = ("guerin", "shenton", "sato")


@dataclass(frozen=True)
class SettlementConfig(Config):
    """The settlement law and its coefficients (YAML section ``settlement``).

    ``law: guerin`` uses the Table 1 set ``coefficient_set``, with ``alpha``/``beta`` as
    optional overrides in the law's own units (mm).  ``shenton`` and ``sato`` need their
    coefficients (SI) — none are shipped because published values are track-specific.
    ``consolidation_settlement > 0`` adds the initial consolidation phase
    (:class:`WithConsolidation`).  Build the law with :meth:`build`.
    """

    SECTION = "settlement"

    law: str = param("guerin", unit="-", doc="settlement law", choices=LAW_NAMES)
    coefficient_set: str = param(
        "guerin", unit="-", doc="Guérin coefficient set (seed paper Table 1)",
        choices=tuple(GUERIN_SETS),
    )
    alpha: float | None = param(
        None, unit="mm^(1-beta)/cycle", doc="override of Guérin's alpha (mm units)", gt=0.0
    )
    beta: float | None = param(None, unit="-", doc="override of Guérin's beta", gt=0.0, le=10.0)
    shenton_k1: float | None = param(None, unit="m", doc="Shenton k1", ge=0.0)
    shenton_k2: float | None = param(None, unit="m/cycle", doc="Shenton k2", ge=0.0)
    shenton_exponent: float = param(0.2, unit="-", doc="Shenton's power of N", gt=0.0, le=1.0)
    sato_gamma: float | None = param(None, unit="m", doc="Sato gamma (consolidation)", ge=0.0)
    sato_a: float | None = param(None, unit="1/cycle", doc="Sato alpha (decay rate)", ge=0.0)
    sato_b: float | None = param(None, unit="m/cycle", doc="Sato beta (linear rate)", ge=0.0)
    deflection_exponent: float = param(
        0.0, unit="-", doc="exponent m of (d/d_ref)^m scaling the N-laws (0: d does not enter)",
        ge=0.0, le=10.0,
    )
    reference_deflection: float = param(
        1.0e-3, unit="m", doc="reference deflection d_ref of the (d/d_ref)^m scalings", gt=0.0
    )
    consolidation_settlement: float = param(
        0.0, unit="m", doc="initial consolidation c0 at d_ref (0: no consolidation phase)", ge=0.0
    )
    consolidation_cycles: float = param(
        1.0e5, unit="cycles", doc="consolidation cycle constant N0", gt=0.0
    )
    consolidation_deflection_exponent: float = param(
        0.0, unit="-", doc="exponent m of (d/d_ref)^m scaling the consolidation", ge=0.0, le=10.0
    )

    def validate(self) -> None:
        needed = {
            "shenton": ("shenton_k1", "shenton_k2"),
            "sato": ("sato_gamma", "sato_a", "sato_b"),
        }.get(self.law, ())
        for key in needed:
            if getattr(self, key) is None:
                raise ConfigError(
                    f"`settlement.{key}` is required for law {self.law} "
                    "(published coefficients are track-specific; none are shipped)"
                )

    def build(self) -> SettlementLaw:
        """The configured :class:`SettlementLaw`."""
        if self.law == "guerin":
            base = GUERIN_SETS[self.coefficient_set]
            law: SettlementLaw = GuerinLaw(
                base.alpha_mm if self.alpha is None else self.alpha,
                base.beta if self.beta is None else self.beta,
                label=self.coefficient_set
                if self.alpha is None and self.beta is None
                else f"{self.coefficient_set} with overrides",
            )
        elif self.law == "shenton":
            law = ShentonLaw(
                self.shenton_k1, self.shenton_k2, self.shenton_exponent,
                self.deflection_exponent, self.reference_deflection,
            )
        else:
            law = SatoLaw(
                self.sato_gamma, self.sato_a, self.sato_b,
                self.deflection_exponent, self.reference_deflection,
            )
        if self.consolidation_settlement > 0.0:
            law = WithConsolidation(
                law, self.consolidation_settlement, self.consolidation_cycles,
                self.consolidation_deflection_exponent, self.reference_deflection,
            )
        return law
