"""The two records passed between the PX4-like commander and the vehicle's flight controller (ENU, SI units)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class FlightSetpoint:
    """What the velocity/position controller tracks during one control tick (ENU world frame)."""

    velocity: np.ndarray | None = None
    """(3,) desired velocity, m/s; None when position control is wanted."""
    position: np.ndarray | None = None
    """(3,) hold / go-to position; the controller runs a P loop to a velocity."""
    yaw_rate: float = 0.0
    """rad/s, ENU (counter-clockwise positive)."""
    yaw: float | None = None
    """Absolute yaw target (ENU rad); overrides yaw_rate when set."""
    armed: bool = True
    """False: motors off, no thrust."""


@dataclass
class VehicleState:
    """The vehicle as the simulator knows it (ENU world frame, body FLU)."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """Body FLU rad/s."""
    time: float = 0.0
