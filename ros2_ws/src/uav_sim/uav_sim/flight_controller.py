"""A PX4-like multicopter velocity controller with a first-order attitude response.

The chain mirrors PX4's: velocity setpoint -> (limited) acceleration -> roll/pitch that would produce it
-> attitude that follows with a time constant -> the acceleration the tilted thrust actually gives.
Roll and pitch are therefore real outputs with their own lag, which is what the paper's stability
penalty (eq. 6) acts on. Translation is integrated by the simulator, through pybullet wherever a
contact is possible; see :mod:`uav_sim.simulator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .setpoints import FlightSetpoint, VehicleState

GRAVITY = 9.80665


@dataclass(frozen=True)
class QuadrotorParams:
    """Vehicle and controller constants (a 1.5 kg quadrotor, PX4-flavoured gains and limits)."""

    mass: float = 1.5
    """kg; used for the pybullet body (contacts)."""
    collision_radius: float = 0.25
    """m; the vehicle's collision sphere."""
    max_speed_xy: float = 2.0
    """Horizontal speed limit of the controller (m/s); PX4's MPC_XY_VEL_MAX is higher, the task is slow."""
    max_speed_up: float = 1.0
    max_speed_down: float = 1.0
    max_accel_xy: float = 3.0
    """m/s^2, like PX4's MPC_ACC_HOR."""
    max_accel_z: float = 2.0
    max_tilt: float = math.radians(35.0)
    """rad, like PX4's MPC_TILTMAX_AIR."""
    max_yaw_rate: float = math.radians(60.0)
    """rad/s, like PX4's MPC_YAWRAUTO_MAX."""
    velocity_gain: float = 2.5
    """1/s: acceleration per m/s of velocity error."""
    position_gain: float = 1.0
    """1/s: velocity per metre of position error (position hold)."""
    yaw_gain: float = 2.0
    attitude_time_constant: float = 0.12
    """s: first-order lag of roll/pitch (and of vertical thrust)."""
    yaw_rate_time_constant: float = 0.1
    drag: float = 0.15
    """1/s linear drag."""
    altitude_min: float = 1.3
    altitude_max: float = 1.7
    """Geofence band (m) for the vertical setpoint: keeps the 2D scan plane where every obstacle cuts it
    (people are 1.8 m tall, balls span 1.2-1.8 m) and the goal (at 1.5 m) within its 0.5 m radius. With the
    band at 1-2 m, learned policies climbed to 2 m, over the people and the balls, where the scan no longer
    sees them, and then hovered 0.5 m above the goal without ever counting as reaching it."""


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class VelocityController:
    """Integrates attitude and returns the next velocity for one physics sub-step.

    Plain Python floats on purpose: the sub-step runs 6+ times per env step and numpy's per-call cost
    on 3-vectors would dominate it.
    """

    def __init__(self, params: QuadrotorParams):
        self.p = params
        self.roll = 0.0
        self.pitch = 0.0
        self.yaw_rate = 0.0
        self.accel_z = 0.0
        self.roll_rate = 0.0
        self.pitch_rate = 0.0
        self._gains_dt = -1.0

    def reset(self) -> None:
        self.roll = self.pitch = self.yaw_rate = self.accel_z = 0.0
        self.roll_rate = self.pitch_rate = 0.0

    def snapshot(self) -> tuple[float, ...]:
        """The integrator state, for :meth:`restore` (a simulator that tries a step one way, then another)."""
        return self.roll, self.pitch, self.yaw_rate, self.accel_z, self.roll_rate, self.pitch_rate

    def restore(self, state: tuple[float, ...]) -> None:
        self.roll, self.pitch, self.yaw_rate, self.accel_z, self.roll_rate, self.pitch_rate = state

    def desired_velocity(self, sp: FlightSetpoint, pos: np.ndarray) -> tuple[float, float, float]:
        p = self.p
        if sp.velocity is not None:
            v = sp.velocity
            vx, vy, vz = v.tolist() if isinstance(v, np.ndarray) else map(float, v)
        elif sp.position is not None:
            vx, vy, vz = (p.position_gain * (float(a) - float(b)) for a, b in zip(sp.position, pos))
        else:
            vx = vy = vz = 0.0
        speed = math.hypot(vx, vy)
        if speed > p.max_speed_xy:
            vx, vy = vx * p.max_speed_xy / speed, vy * p.max_speed_xy / speed
        vz = min(max(vz, -p.max_speed_down), p.max_speed_up)
        # altitude geofence: never command a climb above / a descent below the band
        z = float(pos[2])
        if z >= p.altitude_max and vz > 0.0:
            vz = p.position_gain * (p.altitude_max - z)
        elif z <= p.altitude_min and vz < 0.0:
            vz = p.position_gain * (p.altitude_min - z)
        return vx, vy, vz

    def substep(self, sp: FlightSetpoint, pos: np.ndarray, vel: np.ndarray, yaw: float,
                dt: float) -> tuple[tuple[float, float, float], float]:
        """Advance attitude by dt; return (new world velocity, yaw rate) for the physics to integrate."""
        p = self.p
        vx, vy, vz = float(vel[0]), float(vel[1]), float(vel[2])
        if not sp.armed:
            # motors off: the emulated vehicle rests on its stand (see README), level and still
            self.roll = self.pitch = self.yaw_rate = self.accel_z = 0.0
            return (0.0, 0.0, 0.0), 0.0
        tvx, tvy, tvz = self.desired_velocity(sp, pos)
        ax, ay = p.velocity_gain * (tvx - vx), p.velocity_gain * (tvy - vy)
        az = p.velocity_gain * (tvz - vz)
        a = math.hypot(ax, ay)
        if a > p.max_accel_xy:
            ax, ay = ax * p.max_accel_xy / a, ay * p.max_accel_xy / a
        az = min(max(az, -p.max_accel_z), p.max_accel_z)
        # tilt that produces the wanted horizontal acceleration (FLU: +pitch tips the nose down -> forward)
        c, s = math.cos(yaw), math.sin(yaw)
        a_fwd, a_left = c * ax + s * ay, -s * ax + c * ay
        pitch_des = min(max(math.atan2(a_fwd, GRAVITY), -p.max_tilt), p.max_tilt)
        roll_des = min(max(math.atan2(-a_left, GRAVITY), -p.max_tilt), p.max_tilt)
        if dt != self._gains_dt:  # the first-order lags' per-sub-step factors, for this dt
            self._gains_dt = dt
            self._k_attitude = 1.0 - math.exp(-dt / p.attitude_time_constant)
            self._k_yaw_rate = 1.0 - math.exp(-dt / p.yaw_rate_time_constant)
        k = self._k_attitude
        new_roll = self.roll + (roll_des - self.roll) * k
        new_pitch = self.pitch + (pitch_des - self.pitch) * k
        self.roll_rate, self.pitch_rate = (new_roll - self.roll) / dt, (new_pitch - self.pitch) / dt
        self.roll, self.pitch = new_roll, new_pitch
        self.accel_z += (az - self.accel_z) * k
        # the acceleration the tilted thrust really gives, back in the world frame
        f, l = GRAVITY * math.tan(self.pitch), -GRAVITY * math.tan(self.roll)
        wax, way = c * f - s * l, s * f + c * l
        nvx = vx + (wax - p.drag * vx) * dt
        nvy = vy + (way - p.drag * vy) * dt
        nvz = vz + (self.accel_z - p.drag * vz) * dt
        if sp.yaw is not None:
            yr_des = p.yaw_gain * wrap_angle(sp.yaw - yaw)
        else:
            yr_des = float(sp.yaw_rate)
        yr_des = min(max(yr_des, -p.max_yaw_rate), p.max_yaw_rate)
        self.yaw_rate += (yr_des - self.yaw_rate) * self._k_yaw_rate
        return (nvx, nvy, nvz), self.yaw_rate

    def fill_state(self, state: VehicleState) -> None:
        state.roll, state.pitch = self.roll, self.pitch
        state.angular_velocity = np.array([self.roll_rate, self.pitch_rate, self.yaw_rate])
