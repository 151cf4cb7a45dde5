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
from typing import NamedTuple

import numpy as np
from numba import njit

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


@njit(cache=True)
def _two_square(x: float) -> tuple[float, float]:
    """x * x as hi + lo exactly (Veltkamp's split, Dekker's product)."""
    c = 134217729.0 * x  # 2**27 + 1
    xh = c - (c - x)
    xl = x - xh
    hi = x * x
    return hi, ((xh * xh - hi) + 2.0 * xh * xl) + xl * xl


@njit(cache=True)
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) rounded as CPython's math.hypot rounds it (a test holds the two together; numba's
    math.hypot differs in the last bit for ~0.6 % of inputs), so the compiled controller flies the Python one's
    bits. The sum of squares is kept exact in double-double and the square root gets one Newton correction.
    No rescaling: meant for speeds and accelerations (|x|, |y| < 1e150, where x * x cannot overflow)."""
    x, y = abs(x), abs(y)
    if x == math.inf or y == math.inf:
        return math.inf
    if x != x or y != y:
        return math.nan
    if x < y:
        x, y = y, x
    if x == 0.0:
        return 0.0
    a, a_err = _two_square(x)
    b, b_err = _two_square(y)
    s = a + b
    s_err = (a - s) + b  # exact, as a >= b
    h = math.sqrt(s)
    hh, hh_err = _two_square(h)
    return h + (((s - hh) - hh_err) + (s_err + a_err + b_err)) / (2.0 * h)


@njit(cache=True)
def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class ControllerGains(NamedTuple):
    """The constants one sub-step reads (QuadrotorParams plus the lag factors for the sub-step's dt)."""

    max_speed_xy: float
    max_speed_up: float
    max_speed_down: float
    max_accel_xy: float
    max_accel_z: float
    max_tilt: float
    max_yaw_rate: float
    velocity_gain: float
    position_gain: float
    yaw_gain: float
    drag: float
    altitude_min: float
    altitude_max: float
    k_attitude: float
    """1 - exp(-dt / attitude_time_constant): the first-order lag's factor per sub-step."""
    k_yaw_rate: float


class SetpointArgs(NamedTuple):
    """A FlightSetpoint as the compiled sub-step takes it (plain floats)."""

    armed: bool
    mode: int
    """VELOCITY, POSITION or HOLD (zero velocity)."""
    x: float
    y: float
    z: float
    """The velocity (VELOCITY) or position (POSITION) target."""
    yaw: float
    """Absolute yaw target; NaN: track yaw_rate."""
    yaw_rate: float


VELOCITY, POSITION, HOLD = 0, 1, 2

ROLL, PITCH, YAW_RATE, ACCEL_Z, ROLL_RATE, PITCH_RATE = range(6)
"""Indices of the controller's integrator state vector."""


def setpoint_args(sp: FlightSetpoint) -> SetpointArgs:
    if sp.velocity is not None:
        mode, (x, y, z) = VELOCITY, (float(v) for v in sp.velocity)
    elif sp.position is not None:
        mode, (x, y, z) = POSITION, (float(v) for v in sp.position)
    else:
        mode, x, y, z = HOLD, 0.0, 0.0, 0.0
    return SetpointArgs(
        bool(sp.armed), mode, x, y, z, math.nan if sp.yaw is None else float(sp.yaw), float(sp.yaw_rate)
    )


@njit(cache=True)
def _desired_velocity(g: ControllerGains, sp: SetpointArgs, x: float, y: float, z: float):
    if sp.mode == VELOCITY:
        vx, vy, vz = sp.x, sp.y, sp.z
    elif sp.mode == POSITION:
        vx, vy, vz = g.position_gain * (sp.x - x), g.position_gain * (sp.y - y), g.position_gain * (sp.z - z)
    else:
        vx = vy = vz = 0.0
    speed = hypot(vx, vy)
    if speed > g.max_speed_xy:
        vx, vy = vx * g.max_speed_xy / speed, vy * g.max_speed_xy / speed
    vz = min(max(vz, -g.max_speed_down), g.max_speed_up)
    # altitude geofence: never command a climb above / a descent below the band
    if z >= g.altitude_max and vz > 0.0:
        vz = g.position_gain * (g.altitude_max - z)
    elif z <= g.altitude_min and vz < 0.0:
        vz = g.position_gain * (g.altitude_min - z)
    return vx, vy, vz


@njit(cache=True)
def controller_substep(
    att: np.ndarray,
    g: ControllerGains,
    sp: SetpointArgs,
    x: float,
    y: float,
    z: float,
    vx: float,
    vy: float,
    vz: float,
    yaw: float,
    dt: float,
):
    """Advance the integrator state ``att`` (ROLL ... PITCH_RATE, in place) by dt; return the new world
    velocity and the yaw rate, for the physics to integrate."""
    if not sp.armed:
        # motors off: the emulated vehicle rests on its stand (see README), level and still
        att[ROLL] = att[PITCH] = att[YAW_RATE] = att[ACCEL_Z] = 0.0
        return 0.0, 0.0, 0.0, 0.0
    tvx, tvy, tvz = _desired_velocity(g, sp, x, y, z)
    ax, ay = g.velocity_gain * (tvx - vx), g.velocity_gain * (tvy - vy)
    az = g.velocity_gain * (tvz - vz)
    a = hypot(ax, ay)
    if a > g.max_accel_xy:
        ax, ay = ax * g.max_accel_xy / a, ay * g.max_accel_xy / a
    az = min(max(az, -g.max_accel_z), g.max_accel_z)
    # tilt that produces the wanted horizontal acceleration (FLU: +pitch tips the nose down -> forward)
    c, s = math.cos(yaw), math.sin(yaw)
    a_fwd, a_left = c * ax + s * ay, -s * ax + c * ay
    pitch_des = min(max(math.atan2(a_fwd, GRAVITY), -g.max_tilt), g.max_tilt)
    roll_des = min(max(math.atan2(-a_left, GRAVITY), -g.max_tilt), g.max_tilt)
    roll, pitch = att[ROLL], att[PITCH]
    new_roll = roll + (roll_des - roll) * g.k_attitude
    new_pitch = pitch + (pitch_des - pitch) * g.k_attitude
    att[ROLL_RATE], att[PITCH_RATE] = (new_roll - roll) / dt, (new_pitch - pitch) / dt
    att[ROLL], att[PITCH] = new_roll, new_pitch
    att[ACCEL_Z] += (az - att[ACCEL_Z]) * g.k_attitude
    # the acceleration the tilted thrust really gives, back in the world frame
    f, l = GRAVITY * math.tan(new_pitch), -GRAVITY * math.tan(new_roll)
    wax, way = c * f - s * l, s * f + c * l
    nvx = vx + (wax - g.drag * vx) * dt
    nvy = vy + (way - g.drag * vy) * dt
    nvz = vz + (att[ACCEL_Z] - g.drag * vz) * dt
    if sp.yaw == sp.yaw:  # an absolute yaw target (NaN: none)
        yr_des = g.yaw_gain * wrap_angle(sp.yaw - yaw)
    else:
        yr_des = sp.yaw_rate
    yr_des = min(max(yr_des, -g.max_yaw_rate), g.max_yaw_rate)
    att[YAW_RATE] += (yr_des - att[YAW_RATE]) * g.k_yaw_rate
    return nvx, nvy, nvz, att[YAW_RATE]


# The two entry points from Python below take the gains and the setpoint as plain tuples (a ControllerGains, a
# SetpointArgs, unnamed) and name them again inside: numba types a NamedTuple argument in Python on every call,
# about 2 us, and a plain tuple in C.


@njit(cache=True)
def substep_from_tuples(att, gains, sp, x, y, z, vx, vy, vz, yaw, dt):
    """``controller_substep`` called from Python (the simulator's pybullet path)."""
    return controller_substep(att, ControllerGains(*gains), SetpointArgs(*sp), x, y, z, vx, vy, vz, yaw, dt)


@njit(cache=True)
def integrate_free_flight(att, gains, sp, x, y, z, vx, vy, vz, yaw, h, substeps):
    """A control step's sub-steps as pybullet integrates a force-free body whose velocity is set (x += v h), for
    the simulator's free-flight path; returns the end state and the distance flown. It lives here, beside
    controller_substep, because numba's cache only notices edits to the file of the function it caches."""
    g, s = ControllerGains(*gains), SetpointArgs(*sp)
    travelled = 0.0
    for _ in range(substeps):
        vx, vy, vz, yaw_rate = controller_substep(att, g, s, x, y, z, vx, vy, vz, yaw, h)
        x, y, z = x + vx * h, y + vy * h, z + vz * h
        yaw = wrap_angle(yaw + yaw_rate * h)
        travelled += math.sqrt(vx * vx + vy * vy + vz * vz) * h
    return x, y, z, vx, vy, vz, yaw, travelled


class VelocityController:
    """The attitude integrator of one vehicle around :func:`controller_substep` (compiled: the sub-step runs
    6+ times per env step, and as Python it was the largest item of a step's profile after the LiDAR)."""

    def __init__(self, params: QuadrotorParams):
        self.p = params
        self.att = np.zeros(6)
        """ROLL, PITCH, YAW_RATE, ACCEL_Z, ROLL_RATE, PITCH_RATE."""
        self._gains: tuple[float, tuple] | None = None  # (dt, the gains for it)

    def reset(self) -> None:
        self.att[:] = 0.0

    roll = property(lambda self: float(self.att[ROLL]))
    pitch = property(lambda self: float(self.att[PITCH]))
    yaw_rate = property(lambda self: float(self.att[YAW_RATE]))

    def snapshot(self) -> np.ndarray:
        """The integrator state, for :meth:`restore` (a simulator that tries a step one way, then another)."""
        return self.att.copy()

    def restore(self, state: np.ndarray) -> None:
        self.att[:] = state

    def gains(self, dt: float) -> tuple:
        """The sub-step's constants for this dt, a ControllerGains as a plain tuple, the form the compiled entry
        points take (cached: dt is the same every sub-step)."""
        if self._gains is None or self._gains[0] != dt:
            p = self.p
            self._gains = (
                dt,
                tuple(
                    ControllerGains(
                        p.max_speed_xy,
                        p.max_speed_up,
                        p.max_speed_down,
                        p.max_accel_xy,
                        p.max_accel_z,
                        p.max_tilt,
                        p.max_yaw_rate,
                        p.velocity_gain,
                        p.position_gain,
                        p.yaw_gain,
                        p.drag,
                        p.altitude_min,
                        p.altitude_max,
                        1.0 - math.exp(-dt / p.attitude_time_constant),
                        1.0 - math.exp(-dt / p.yaw_rate_time_constant),
                    )
                ),
            )
        return self._gains[1]

    def substep(
        self, sp: FlightSetpoint | SetpointArgs, pos, vel, yaw: float, dt: float
    ) -> tuple[tuple[float, float, float], float]:
        """Advance attitude by dt; return (new world velocity, yaw rate) for the physics to integrate. ``sp`` may
        come converted already (``setpoint_args``), once for the sub-steps of a control step."""
        args = sp if isinstance(sp, SetpointArgs) else setpoint_args(sp)
        nvx, nvy, nvz, yaw_rate = substep_from_tuples(
            self.att,
            self.gains(dt),
            tuple(args),
            float(pos[0]),
            float(pos[1]),
            float(pos[2]),
            float(vel[0]),
            float(vel[1]),
            float(vel[2]),
            float(yaw),
            float(dt),
        )
        return (nvx, nvy, nvz), yaw_rate

    def fill_state(self, state: VehicleState) -> None:
        state.roll, state.pitch = float(self.att[ROLL]), float(self.att[PITCH])
        state.angular_velocity = self.att[[ROLL_RATE, PITCH_RATE, YAW_RATE]]  # fancy indexing copies
