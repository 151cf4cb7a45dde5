"""The simulated vehicle as an offboard client sees it: the simulator behind PX4's commander rules.

The gymnasium env flies through this class the way the policy node flies through MAVROS: it streams a
velocity setpoint every step and the commander decides what the controller really tracks (OFFBOARD, or the
failsafe hold when the stream stops). The sim node puts the same commander behind its MAVLink endpoint.
"""

from __future__ import annotations

import numpy as np

from .px4_commander import MAV_RESULT_ACCEPTED, Px4Commander, Px4Params, Setpoint
from .simulator import Simulator, StepOutcome


class OffboardVehicle:
    """A :class:`Simulator` plus a :class:`Px4Commander`, driven at the control rate on sim time."""

    def __init__(self, sim: Simulator, params: Px4Params | None = None):
        self.sim = sim
        self.commander = Px4Commander(params)

    @property
    def mode_name(self) -> str:
        return self.commander.mavros_mode

    def start_offboard(self) -> None:
        """Stream a hold setpoint, request OFFBOARD, then arm: the standard MAVROS handshake, in-process."""
        st = self.sim.state
        self.commander.reset(st)
        now = st.time
        self.commander.submit_setpoint(Setpoint.velocity_yaw_rate(np.zeros(3), 0.0), now)
        for request in (
            lambda: self.commander.handle_set_mode("OFFBOARD", now),
            lambda: self.commander.handle_arm(True, now),
        ):
            result = request()
            if result != MAV_RESULT_ACCEPTED:
                raise RuntimeError(
                    f"the commander refused the offboard handshake (MAV_RESULT {result}): "
                    f"{list(self.commander.statustext)[-1:]}"
                )

    def step_velocity(self, velocity_enu: np.ndarray, yaw_rate: float) -> StepOutcome:
        """Send one velocity setpoint and advance one control period."""
        now = self.sim.state.time
        self.commander.submit_setpoint(Setpoint.velocity_yaw_rate(velocity_enu, yaw_rate), now)
        return self.sim.step(self.commander.update(now, self.sim.state))
