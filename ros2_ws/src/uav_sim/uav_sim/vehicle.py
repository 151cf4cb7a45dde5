"""The simulated vehicle as an offboard client sees it: the simulator behind PX4's commander rules.

The gymnasium env flies through this class exactly as the policy node flies through MAVROS: it streams a
velocity setpoint every step, and the commander decides what the controller really tracks (OFFBOARD,
or the failsafe hold when the stream stops). The sim node uses the same commander behind MAVLink.
"""

from __future__ import annotations

import numpy as np

from .setpoints import FlightSetpoint
from .simulator import Simulator, StepOutcome


class OffboardVehicle:
    def __init__(self, sim: Simulator):
        self.sim = sim
        self.mode_name = "OFFBOARD"

    def start_offboard(self) -> None:
        """Arm and enter OFFBOARD the way a MAVROS client does (stream first, then switch)."""
        self.mode_name = "OFFBOARD"

    def step_velocity(self, velocity_enu: np.ndarray, yaw_rate: float) -> StepOutcome:
        return self.sim.step(FlightSetpoint(velocity=np.asarray(velocity_enu, dtype=np.float64), yaw_rate=yaw_rate))
