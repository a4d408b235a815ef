"""The settlement law integrated over one block of load cycles at a time (explicit or
extrapolated scheme, fixed or adaptive ΔN, the last block clipped to the stop)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import InputError
from ..settlement import SettlementLaw, AccumulatedSettlement
from .config import STOP_N_MAX, STOP_Y_MAX, PredictionConfig

__all__ = ["SettlementAccumulator", "StepResult"]


@dataclass(frozen=True)
class StepResult:
    """One block of cycles applied by :meth:`SettlementAccumulator.advance`.

    Attributes
    ----------
    delta_cycles
        Cycles applied, ΔN.
    increment_m
        Settlement increment per sleeper, m, shape ``(n_sleepers,)``.
    stop_reason
        ``"y_max reached"``, ``"N_max reached"`` or ``None`` (go on).
    """

    delta_cycles: float
    increment_m: np.ndarray = field(repr=False)
    stop_reason: str | None


def _bisect(f: Callable[[float], float], lo: float, hi: float, target: float,
            keep: str) -> float:
    """ΔN in [lo, hi] where the increasing ``f`` meets ``target``: the bracket end ``keep``.

    ``keep="lower"`` returns a ΔN with f ≤ target, ``"upper"`` one with f ≥ target; the
    bracket is shrunk to a relative width of 1e-12 of ``hi``.
    """
    tol = 1e-12 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if f(mid) >= target:
            hi = mid
        else:
            lo = mid
    return lo if keep == "lower" else hi


class SettlementAccumulator:
    r"""The section's settlement state and the law applied one block of cycles at a time.

    Parameters
    ----------
    config
        Loop settings (ΔN, stops, adaptive bound, traffic shares).
    law
        The settlement law.
    n_sleepers
        Number of sleepers.

    Notes
    -----
    For a block of ΔN cycles with deflections :math:`d_i` (component i, share :math:`s_i`),
    the components are applied in order, each for :math:`s_i\Delta N` cycles from the state the
    previous one left (this matters only for the N-laws).  The block's ΔN is the configured one,
    or — adaptive — the largest ΔN with :math:`\max_j \Delta\tau_j(\Delta N) \le` ``max_increment``
    (found on the law's own increment, so exact for non-linear laws as well), at most
    ``max_growth`` times the previous block's ΔN (the first: ``delta_cycles``) and not below
    ``min_delta_cycles``; then clipped to N_max and, with ``clip_last``, to the ΔN where
    :math:`\max_j \tau_j` reaches y_max.

    With ``scheme="extrapolated"`` the block is integrated with

    .. math:: d_\mathrm{eff} = \max\!\left(0,\; d_k + \min\!\left(\tfrac{\Delta N_k}
              {2\Delta N_{k-1}}, 1\right)(d_k - d_{k-1})\right)

    (the first block uses :math:`d_0`); the adaptive bound is evaluated with :math:`d_k`
    ("the current rates"), the y_max clip with :math:`d_\mathrm{eff}`.
    """

    def __init__(self, config: PredictionConfig, law: SettlementLaw, n_sleepers: int):
        self.config = config
        self.law = law
        self.state = AccumulatedSettlement.initial(n_sleepers)
        self.stop_reason: str | None = None
        self._previous: tuple[np.ndarray, float] | None = None  # (d, ΔN) of the last block

    @property
    def cycles(self) -> float:
        """Cycles applied so far, N."""
        return self.state.cycles

    @property
    def tau_m(self) -> np.ndarray:
        """Settlement per sleeper, m (a copy)."""
        return self.state.tau_m.copy()

    def _check(self, deflections_m) -> np.ndarray:
        d = np.asarray(deflections_m, dtype=float)
        n_comp = len(self.config.traffic)
        n = self.state.tau_m.shape[0]
        if d.ndim == 1 and n_comp == 1:
            d = d[None, :]
        if d.shape != (n_comp, n):
            raise InputError(
                f"deflections must have shape (n_components, n_sleepers) = ({n_comp}, {n}), "
                f"got {d.shape}"
            )
        if not np.all(np.isfinite(d)):
            raise InputError("deflections contain non-finite values")
        return d

    def increment(self, deflections_m, delta_cycles: float) -> np.ndarray:
        """Settlement increment per sleeper over ``delta_cycles`` from the current state, m."""
        d = self._check(deflections_m)
        return self._increment(d, float(delta_cycles))

    def _increment(self, d: np.ndarray, dn: float) -> np.ndarray:
        state = self.state
        total = np.zeros_like(state.tau_m)
        for share, d_i in zip(self.config.shares, d):
            inc = self.law.settle(d_i, share * dn, state)
            state = state.advanced(share * dn, inc)
            total += inc
        return total

    def _extrapolated(self, d: np.ndarray, dn: float) -> np.ndarray:
        """Deflection linearly extrapolated to the middle of a block of ``dn`` cycles."""
        if self.config.scheme != "extrapolated" or self._previous is None:
            return d
        d_prev, dn_prev = self._previous
        # Extrapolate at most one previous block's change: beyond that the line is a guess.
        ratio = min(0.5 * dn / dn_prev, 1.0)
        return np.maximum(d + ratio * (d - d_prev), 0.0)

    def _choose(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        cfg = self.config
        remaining = cfg.n_max - self.cycles
        if cfg.adaptive:
            previous = cfg.delta_cycles if self._previous is None else self._previous[1]
            hi = min(cfg.max_delta_cycles or cfg.n_max, remaining, cfg.max_growth * previous)
            def peak(dn: float) -> float:
                return float(np.max(self._increment(d, dn)))
            if peak(hi) <= cfg.max_increment:
                dn = hi
            else:
                dn = _bisect(peak, 0.0, hi, cfg.max_increment, keep="lower")
            dn = max(dn, cfg.min_delta_cycles)
        else:
            dn = cfg.delta_cycles
        dn = min(dn, remaining)
        d_eff = self._extrapolated(d, dn)
        if cfg.clip_last:
            tau = self.state.tau_m
            def top(x: float) -> float:
                return float(np.max(tau + self._increment(d_eff, x)))
            if top(dn) > cfg.y_max:
                dn = _bisect(top, 0.0, dn, cfg.y_max, keep="upper")
        return dn, d_eff

    def advance(self, deflections_m) -> StepResult:
        """Apply one block of cycles with per-component deflections ``(n_components, n_sleepers)``.

        Parameters
        ----------
        deflections_m
            Maximum downward deflection of every sleeper in the passage of each traffic
            component, m (positive down).  A 1-D array is accepted for a single component.

        Returns
        -------
        StepResult
            ΔN, the increment and the stop reason (``None`` to go on).
        """
        if self.stop_reason is not None:
            raise InputError(f"the prediction has stopped ({self.stop_reason})")
        d = self._check(deflections_m)
        dn, d_eff = self._choose(d)
        inc = self._increment(d_eff, dn)
        self._previous = (d, dn)
        n_new = self.cycles + dn
        if dn == self.config.n_max - self.cycles:
            n_new = self.config.n_max  # exact, free of round-off
        self.state = AccumulatedSettlement(n_new, self.state.tau_m + inc)
        if float(np.max(self.state.tau_m)) >= self.config.y_max:
            self.stop_reason = STOP_Y_MAX
        elif self.cycles >= self.config.n_max:
            self.stop_reason = STOP_N_MAX
        return StepResult(dn, inc, self.stop_reason)
