r"""The long-term prediction loop (the seed paper's Fig. 19) as an engine over callables.

One iteration::

    level_k ──respond(i, level_k)──▶ d_i per sleeper (every traffic component i)
            ──law, share_i·ΔN cycles each──▶ Δτ per sleeper ──▶ τ_{k+1} = τ_k + Δτ
            ──level_{k+1} = level_0 + settlement_to_level(τ_{k+1})──▶ next iteration

until :math:`\max\tau \ge y_\mathrm{max}` or :math:`N \ge N_\mathrm{max}`.  The physics lives in
the callables: ``respond`` runs a passage (any vehicle model, any speed) on a rail-level profile
and returns the per-sleeper maximum downward deflection; ``settlement_to_level`` carries the
per-sleeper settlement to the rail line; ``assess`` evaluates the track quality of a level.
The engine only integrates the settlement law in cycles, which makes it testable with synthetic
responders and lets the ROS ``settlement_accumulator`` reuse :class:`SettlementAccumulator`.

Conventions
-----------
* One **load cycle is one axle passage** (as the seed paper's N).  A ``respond`` that simulates a
  whole multi-axle train returns the envelope of its deflections; ΔN still counts axles.
* Levels are positive **up** (m); deflections and settlements positive **down** (m).
* ``scheme="explicit"`` (the paper's loop): every block of ΔN cycles uses the
  deflection of the passage on the profile at the start of the block — forward Euler in N,
  error first order in ΔN.  ``scheme="extrapolated"`` (the default) uses the deflection linearly
  extrapolated from the last two passages to the middle of the block (an Adams–Bashforth-like
  midpoint rule): second order, no extra passages.
* ``adaptive`` chooses ΔN per block so that the largest settlement increment stays below
  ``max_increment`` (ΔN growing by at most ``max_growth`` per block, the first at most
  ``delta_cycles``, never below ``min_delta_cycles``).  Bounding the increment alone does not
  raise the order of the scheme; combined with ``scheme="extrapolated"`` it gives the paper's
  accuracy with fewer passages (docs/settlement.md gives measured numbers).
* The last block is clipped (``clip_last``) so that the stop is met exactly: N = N_max, or the
  largest settlement equals y_max (to a relative 1e-12 in ΔN, never below y_max).

Modules: :mod:`.config` (the ``prediction:`` section and its traffic mix),
:mod:`.accumulator` (the law integrated over one block of cycles at a time, shared with the ROS
``settlement_accumulator``), :mod:`.records` (the per-iteration records, the limit crossings
and the result), :mod:`.engine` (:func:`run_prediction`, the loop over callables).  May import
numpy, the standard library and the rest of :mod:`track_twin.core`.
"""

from .accumulator import SettlementAccumulator, StepResult
from .config import (
    SCHEMES, SHARE_TOLERANCE, STOP_CODES, STOP_ITERATIONS, STOP_N_MAX, STOP_REASONS, STOP_Y_MAX, PredictionConfig,
    TrafficComponent,
)
from .engine import run_prediction
from .records import IterationRecord, LimitCrossing, PredictionResult, crossing_cycles, crossing_date, limit_crossing

__all__ = [
    "IterationRecord",
    "LimitCrossing",
    "PredictionConfig",
    "PredictionResult",
    "SettlementAccumulator",
    "StepResult",
    "TrafficComponent",
    "crossing_cycles",
    "crossing_date",
    "limit_crossing",
    "run_prediction",
    "STOP_Y_MAX",
    "STOP_N_MAX",
    "STOP_ITERATIONS",
    "STOP_CODES",
    "STOP_REASONS",
    "SCHEMES",
    "SHARE_TOLERANCE",
]
