r"""Vehicle/track passage: HHT-α integration of the track with moving wheels and Hertz contact.

One stepping loop serves every vehicle model, from the moving force (prescribed wheel loads,
no vehicle DOFs) to a full train of half-vehicles, and also the *track response* to a given
contact-force history (the identity the ROS graph relies on: the track is linear, so its
response to the forces a coupled passage found equals the coupled solution's track response).

Per step :math:`n \to n+1` (acceleration form, see :mod:`track_twin.core.integrator`):

1. track predictor — :math:`A_t a^* = -\alpha f_n - C[(1+\alpha)\tilde v - \alpha v_n]
   - K[(1+\alpha)\tilde u - \alpha u_n]` with :math:`\tilde u, \tilde v` the Newmark predictors
   and :math:`A_t = M + (1+\alpha)\gamma\Delta t C + (1+\alpha)\beta\Delta t^2 K` (banded
   Cholesky, factored once);
2. vehicle predictor, likewise with :math:`A_v` (dense, inverted once);
3. contact — with :math:`N_k` the rail interpolation at wheel :math:`k` (the Timoshenko shape
   functions, so the contact point is interpolated on the element), the compression is affine in
   the unknown forces, :math:`\delta = \delta^* - G F`,
   :math:`G = (1+\alpha)\beta\Delta t^2 [A_v^{-1}|_{ww} + N^T A_t^{-1} N]`, and
   :math:`F_k = C_H \max(\delta_k, 0)^{3/2}` is solved by Newton to ``newton_tolerance_n``
   (contact loss and re-contact are the ``max``); non-convergence stops the run with a status;
4. correction — :math:`a = a^* + (1+\alpha) A_t^{-1}\sum_k N_k F_k` using columns of
   :math:`A_t^{-1}` precomputed over a window outside which they are below
   ``1e-16`` of their peak (they decay over a few element lengths), then Newmark updates.

The passage starts without a jolt: the wheel loads are the static wheel loads of the vehicle
(static equilibrium of vehicle and track), and the track is in its *steady moving state* under
them — found by a run-in of ``run_in_m`` over an interior stretch of the bay-periodic track with
the loads ramped in, shifted back to the start by whole bays (:func:`.problem.run_in`) — while the
vehicle rides on the rail line under its wheels.  Starting at rest instead sends a transient
through the section (+11 % on d at the first sleepers at 360 km/h, waves to the ends and back).
The irregularity is ramped in with a half cosine over ``lead_in_m`` so that the wheels start
on level rail.

The loop exists twice, line for line: :mod:`.numpy_loop` (numpy/scipy, exact solves, the
reference) and the C kernel ``_kernel.c`` bridged by :mod:`.kernel`; ``tests/core/test_passage.py``
holds them together. Over voided sleepers (unilateral ballast supports) the same
holds for :mod:`.voids` (the numpy reference) and the kernel's voids path
(``tests/core/test_kernel_voids.py``).

Modules: :mod:`.config` (what a passage is given), :mod:`.result` (what it returns),
:mod:`.run` (the two entry points), :mod:`.problem` (the prepared problem and the run-in),
:mod:`.start` (the start state: static pose, moving start), :mod:`.factors` (the step matrix's
factors, cached per track), :mod:`.numpy_loop` and :mod:`.kernel` (the stepping loops).
May import numpy, scipy, the standard library and the rest of :mod:`track_twin.core`.
"""

from .config import ConstantLoads, PassageConfig, VehicleLike
from .kernel import kernel_available
from .result import PassageResult
from .run import run_passage, track_response

__all__ = [
    "PassageConfig",
    "VehicleLike",
    "ConstantLoads",
    "PassageResult",
    "run_passage",
    "track_response",
    "kernel_available",
]
