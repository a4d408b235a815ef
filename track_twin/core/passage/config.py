"""What a passage is given: its settings, the vehicle interface and the moving-force model."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..errors import ConfigError
from ..params import Config, param

__all__ = ["PassageConfig", "VehicleLike", "ConstantLoads"]


@dataclass(frozen=True)
class PassageConfig(Config):
    """Passage parameters: speed, travelled span, irregularity lead-in, monitored points."""

    SECTION = "passage"

    speed_m_s: float = param(100.0, unit="m/s", doc="vehicle speed (100 m/s = 360 km/h)", gt=0.0, le=250.0)
    start_x_m: float = param(10.0, unit="m", doc="position of the last wheel at t = 0", ge=0.0)
    end_x_m: float = param(80.0, unit="m", doc="position of the leading wheel at the end", gt=0.0)
    lead_in_m: float = param(
        3.0, unit="m", doc="distance over which the irregularity is ramped in (half cosine)", ge=0.0
    )
    monitor_x_m: tuple[float, ...] = param(
        (45.0,), unit="m", doc="sleepers (nearest to these positions) whose history is recorded", ge=0.0
    )
    run_in_m: float = param(
        10.0, unit="m",
        doc="length of the run-in that brings the track to its steady moving state before t = 0 "
        "(0: start from the travelling static bowl)", ge=0.0,
    )

    def validate(self) -> None:
        if self.end_x_m <= self.start_x_m:
            raise ConfigError(
                f"`passage.end_x_m` ({self.end_x_m:g} m) must be beyond `passage.start_x_m` "
                f"({self.start_x_m:g} m)"
            )


class VehicleLike(Protocol):
    """What the passage needs of a vehicle model (see :mod:`track_twin.core.vehicles`)."""

    name: str
    M: np.ndarray  # (nv, nv)
    C: np.ndarray
    K: np.ndarray
    wheel_dofs: tuple[int, ...]  # (nw,)
    wheel_offsets_m: np.ndarray  # (nw,) relative to the leading wheel, <= 0
    gravity_n: np.ndarray  # (nv,) positive down
    static_wheel_loads_n: np.ndarray  # (nw,)


@dataclass(frozen=True)
class ConstantLoads:
    """Constant wheel loads (N, down) at fixed offsets and no vehicle DOFs: what a passage
    runs for the moving-force model (``vehicles.moving_force`` builds the equivalent
    :class:`~track_twin.core.vehicles.VehicleModel` from a preset)."""

    static_wheel_loads_n: np.ndarray
    wheel_offsets_m: np.ndarray = field(default_factory=lambda: np.zeros(1))
    name: str = "moving-force"

    def __post_init__(self):
        p = np.atleast_1d(np.asarray(self.static_wheel_loads_n, dtype=float))
        o = np.broadcast_to(np.atleast_1d(np.asarray(self.wheel_offsets_m, dtype=float)), p.shape)
        if not np.all(np.isfinite(p)) or np.any(p < 0):
            raise ConfigError("moving-force loads must be finite and >= 0 N")
        object.__setattr__(self, "static_wheel_loads_n", p)
        object.__setattr__(self, "wheel_offsets_m", np.array(o))

    M = C = K = np.zeros((0, 0))
    gravity_n = np.zeros(0)
    wheel_dofs: tuple[int, ...] = ()

