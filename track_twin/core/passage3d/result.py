"""What a 3D passage returns: histories per contact (left and right rail), envelopes per rail
seat, sleeper bounce and roll, status."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Passage3DResult"]


@dataclass
class Passage3DResult:
    """Result of a 3D passage.  Arrays over time have ``steps + 1`` rows; forces positive
    compressive, displacements positive down, roll positive left end down; index 0 of a
    ``(2, ...)`` array is the left rail, 1 the right.

    Attributes
    ----------
    time_s : (nt,)
    wheel_x_m, contact_force_n, rail_deflection_under_wheel_m : (nt, nc), one column per contact
    wheel_rails : (nc,) rail of each contact
    vehicle_state_m : (nt, nv)
    sleeper_x_m : (ns,); seat_deflection_max_m / _min_m, rail_seat_load_max_n : (2, ns)
    sleeper_bounce_max_m / _min_m, sleeper_roll_max_rad / _min_rad : (ns,)
    node_x_m : (nn,); rail_deflection_max_m : (2, nn)
    monitor_sleepers : (nm,); monitor_bounce_m, monitor_roll_rad : (nt, nm)
    """

    vehicle: str
    speed_m_s: float
    dt_s: float
    time_s: np.ndarray
    wheel_x_m: np.ndarray
    wheel_rails: np.ndarray
    contact_force_n: np.ndarray
    rail_deflection_under_wheel_m: np.ndarray
    vehicle_state_m: np.ndarray
    static_wheel_loads_n: np.ndarray
    sleeper_x_m: np.ndarray
    seat_deflection_max_m: np.ndarray
    seat_deflection_min_m: np.ndarray
    rail_seat_load_max_n: np.ndarray
    sleeper_bounce_max_m: np.ndarray
    sleeper_bounce_min_m: np.ndarray
    sleeper_roll_max_rad: np.ndarray
    sleeper_roll_min_rad: np.ndarray
    node_x_m: np.ndarray
    rail_deflection_max_m: np.ndarray
    monitor_sleepers: np.ndarray
    monitor_bounce_m: np.ndarray
    monitor_roll_rad: np.ndarray
    success: bool
    message: str
    steps: int
    newton_iterations_mean: float
    newton_iterations_max: int
    backend: str
    wall_time_s: float
    final_state: dict = field(repr=False, default_factory=dict)

    def rail_forces(self, rail: int) -> np.ndarray:
        """Contact forces (nt, contacts on that rail) of rail 0 (left) or 1 (right), N."""
        return self.contact_force_n[:, self.wheel_rails == rail]

    @property
    def dynamic_amplification(self) -> float:
        """max contact force / static wheel load, over all contacts."""
        return float(np.max(self.contact_force_n / self.static_wheel_loads_n[None, :]))

    def rail_amplification(self, rail: int) -> float:
        """max contact force / static load over the contacts of one rail."""
        sel = self.wheel_rails == rail
        return float(np.max(self.contact_force_n[:, sel] / self.static_wheel_loads_n[None, sel]))

    def summary(self) -> dict[str, Any]:
        """The scalar results (the CLI's JSON)."""
        out: dict[str, Any] = {
            "model": "3d",
            "vehicle": self.vehicle,
            "speed_m_s": self.speed_m_s,
            "speed_kmh": self.speed_m_s * 3.6,
            "dt_s": self.dt_s,
            "steps": self.steps,
            "success": self.success,
            "status": self.message,
            "contacts": int(self.contact_force_n.shape[1]),
            "static_wheel_load_n": self.static_wheel_loads_n,
            "max_contact_force_n": float(np.max(self.contact_force_n)),
            "min_contact_force_n": float(np.min(self.contact_force_n)),
            "dynamic_amplification": self.dynamic_amplification,
            "contact_loss_s": float(np.max(np.sum(self.contact_force_n <= 0, axis=0)) * self.dt_s),
            "max_sleeper_bounce_m": float(np.max(self.sleeper_bounce_max_m)),
            "max_abs_sleeper_roll_rad": float(max(np.max(self.sleeper_roll_max_rad),
                                                  -np.min(self.sleeper_roll_min_rad))),
            "newton_iterations_mean": self.newton_iterations_mean,
            "newton_iterations_max": self.newton_iterations_max,
            "backend": self.backend,
            "wall_time_s": self.wall_time_s,
        }
        for rail, side in ((0, "left"), (1, "right")):
            f = self.rail_forces(rail)
            out[side] = {
                "max_contact_force_n": float(np.max(f)),
                "min_contact_force_n": float(np.min(f)),
                "dynamic_amplification": self.rail_amplification(rail),
                "max_seat_deflection_m": float(np.max(self.seat_deflection_max_m[rail])),
                "max_rail_seat_load_n": float(np.max(self.rail_seat_load_max_n[rail])),
                "max_rail_deflection_m": float(np.max(self.rail_deflection_max_m[rail])),
            }
        return out
