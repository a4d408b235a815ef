"""What a passage returns: histories at the wheels, envelopes per sleeper and node, status."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["PassageResult"]


@dataclass
class PassageResult:
    """Result of a passage.  Arrays over time have ``steps + 1`` rows; forces positive
    compressive, displacements positive down.

    Attributes
    ----------
    time_s : (nt,)
    wheel_x_m : (nt, nw) wheel positions along the rail (m)
    contact_force_n : (nt, nw) wheel–rail forces (N); for a moving force, the applied loads
    rail_deflection_under_wheel_m : (nt, nw)
    vehicle_state_m : (nt, nv) vehicle DOFs (m or rad, positive down / nose down)
    sleeper_x_m, sleeper_deflection_max_m (the Guérin d), sleeper_deflection_min_m,
    ballast_compression_max_m, rail_seat_load_max_n, rail_seat_load_min_n : (ns,)
    node_x_m, rail_deflection_max_m, rail_deflection_min_m : (nn,)
    monitor_sleepers : (nm,) sleeper indices, monitor_deflection_m : (nt, nm) their deflection,
    monitor_rail_deflection_m : (nt, nm) the rail's deflection above them (at the rail seat)
    void_m, support_open_steps : (ns,) or None, passages over voided sleepers
        (:mod:`.voids`); ``support_compression_max_m`` is then the law's d
    success, message : the integration status (Newton non-convergence is reported here)
    """

    vehicle: str
    speed_m_s: float
    dt_s: float
    time_s: np.ndarray
    wheel_x_m: np.ndarray
    contact_force_n: np.ndarray
    rail_deflection_under_wheel_m: np.ndarray
    vehicle_state_m: np.ndarray
    static_wheel_loads_n: np.ndarray
    sleeper_x_m: np.ndarray
    sleeper_deflection_max_m: np.ndarray
    sleeper_deflection_min_m: np.ndarray
    ballast_compression_max_m: np.ndarray
    rail_seat_load_max_n: np.ndarray
    rail_seat_load_min_n: np.ndarray
    node_x_m: np.ndarray
    rail_deflection_max_m: np.ndarray
    rail_deflection_min_m: np.ndarray
    monitor_sleepers: np.ndarray
    monitor_deflection_m: np.ndarray
    success: bool
    message: str
    steps: int
    newton_iterations_mean: float
    newton_iterations_max: int
    backend: str
    wall_time_s: float
    final_state: dict = field(repr=False, default_factory=dict)
    #: void under each sleeper at rest (m) when the passage ran over voided sleepers, else None
    void_m: np.ndarray | None = None
    #: steps each voided support was open (None without voids)
    support_open_steps: np.ndarray | None = None

    #: largest compression of each support beyond its void (m), the law's d:
    #: max(0, max_t u_s - g_j) where a void exists, the sleeper deflection elsewhere (None
    #: without voids: then it is ``sleeper_deflection_max_m``)
    support_compression_max_m: np.ndarray | None = None

    #: rail deflection (m, down) above each monitored sleeper, (nt, nm): with
    #: ``monitor_deflection_m`` the pad's compression, hence the rail-seat load history
    monitor_rail_deflection_m: np.ndarray | None = None

    @property
    def contact_loss_s(self) -> np.ndarray:
        """Time each wheel spent out of contact (s)."""
        return np.sum(self.contact_force_n <= 0.0, axis=0) * self.dt_s

    @property
    def dynamic_amplification(self) -> float:
        """max contact force / static wheel load, over all wheels."""
        return float(np.max(self.contact_force_n / self.static_wheel_loads_n[None, :]))

    def summary(self) -> dict[str, Any]:
        """The scalar results (the CLI's JSON)."""
        return {
            "vehicle": self.vehicle,
            "speed_m_s": self.speed_m_s,
            "speed_kmh": self.speed_m_s * 3.6,
            "dt_s": self.dt_s,
            "steps": self.steps,
            "success": self.success,
            "status": self.message,
            "wheels": int(self.contact_force_n.shape[1]),
            "static_wheel_load_n": self.static_wheel_loads_n,
            "max_contact_force_n": float(np.max(self.contact_force_n)),
            "min_contact_force_n": float(np.min(self.contact_force_n)),
            "dynamic_amplification": self.dynamic_amplification,
            "contact_loss_s": float(np.max(self.contact_loss_s)),
            "max_sleeper_deflection_m": float(np.max(self.sleeper_deflection_max_m)),
            "max_ballast_compression_m": float(np.max(self.ballast_compression_max_m)),
            "max_rail_seat_load_n": float(np.max(self.rail_seat_load_max_n)),
            "max_rail_deflection_m": float(np.max(self.rail_deflection_max_m)),
            "newton_iterations_mean": self.newton_iterations_mean,
            "newton_iterations_max": self.newton_iterations_max,
            "backend": self.backend,
            "wall_time_s": self.wall_time_s,
        }


