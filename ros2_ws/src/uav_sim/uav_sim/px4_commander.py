"""PX4's commander rules, emulated: arming, navigation modes, the offboard contract and its failsafe.

One implementation serves the in-process gym env and the ROS sim node (through the MAVLink endpoint), so
what is trained is what flies. Plain Python + numpy, no ROS import.

Conventions
-----------
* Everything here is **ENU world frame, SI units, radians** (yaw counter-clockwise from east, yaw rate
  counter-clockwise positive). MAVLink NED/FRD conversion is the endpoint's job.
* ``now`` is the caller's clock in seconds (sim time in lockstep, wall time otherwise); it only has to be
  monotonic. If it jumps back, every stored time stamp is shifted by the same amount (ages are kept) and the
  event is counted and logged.

The emulated vehicle and its "stand"
------------------------------------
The sim spawns the vehicle *in the air* at flight altitude (z about 1.5 m, the LiDAR plane): think of it as
hovering on a stand. Before arming it is reported landed (``MAV_LANDED_STATE_ON_GROUND``, PX4 reports landed
while disarmed) and the controller gets ``armed=False``. Landed detection uses the height above
``ground_z`` (not above home): an armed vehicle higher than ``Px4Params.LANDED_HEIGHT`` (0.3 m) is in the
air at once, so arming on the stand counts as a take-off and COM_DISARM_PRFLT does not disarm it. Below
that height the vehicle is landed, goes in-air once it climbs past it, and is declared landed again after
``LANDED_DWELL`` s low and slow (then COM_DISARM_LAND applies).

With the simulator's ground start (``SimConfig.ground_start``) the vehicle starts on the ground instead, so the
flight is PX4 SITL's: arming leaves it landed (COM_DISARM_PRFLT applies), AUTO.TAKEOFF climbs to
MIS_TAKEOFF_ALT above home and switches to AUTO.LOITER, AUTO.LAND (and RTL's last leg) descends at
MPC_LAND_SPEED until the ground stops it, the landing is detected and COM_DISARM_LAND disarms.

Virtual RC
----------
There is no RC. The manual modes (MANUAL, STABILIZED, ALTCTL, POSCTL) behave as with **centred sticks**
and a present, healthy RC, so they can be selected and armed in, as in SITL with a joystick:
POSCTL brakes and holds the position, ALTCTL holds the altitude with zero horizontal velocity, MANUAL and
STABILIZED command zero velocity (centred sticks ask for no tilt). Real PX4 without any manual control would
fall further back (towards Hold/Land); that chain is not emulated.

Offboard setpoints
------------------
:class:`Setpoint` (SET_POSITION_TARGET_LOCAL_NED, by its type mask) flies position, velocity or both (position
with the velocity as feed-forward, per axis), an absolute yaw or a yaw rate, and an acceleration where it is the
whole setpoint. :class:`AttitudeSetpoint` (SET_ATTITUDE_TARGET) flies an attitude with thrust, or body rates:
the vehicle is velocity-controlled, so both become an acceleration demand (tilt -> horizontal acceleration,
thrust -> vertical), flown as the velocity ``v + a * ACCEL_LEAD``.

Sources for the defaults: PX4-Autopilot ``commander_params.c``, ``mc_pos_control`` params,
``mode_requirements.cpp`` (which modes prevent arming), ``failsafe.cpp`` (COM_OBL_RC_ACT mapping; the
fallback mode becomes the user's intended mode, so the vehicle does *not* return to OFFBOARD when the stream
comes back), ``px4_custom_mode.h`` (encoding).
"""

from __future__ import annotations

import enum
import logging
import math
import time as _time
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

from .setpoints import FlightSetpoint, VehicleState

_log = logging.getLogger("uav_sim.px4_commander")

# ------------------------------------------------------------------ MAVLink constants used here

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4

MAV_STATE_UNINIT = 0
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5
MAV_STATE_EMERGENCY = 6

MAV_LANDED_STATE_UNDEFINED = 0
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
MAV_LANDED_STATE_TAKEOFF = 3
MAV_LANDED_STATE_LANDING = 4

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_TEST_ENABLED = 2
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6

FORCE_ARM_DISARM_MAGIC = 21196
"""param2 of MAV_CMD_COMPONENT_ARM_DISARM that forces (skips the checks), as in PX4."""

# PositionTarget / SET_POSITION_TARGET_*.type_mask bits (POSITION_TARGET_TYPEMASK)
IGNORE_PX, IGNORE_PY, IGNORE_PZ = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ = 64, 128, 256
FORCE_SET = 512
IGNORE_YAW = 1024
IGNORE_YAW_RATE = 2048
VELOCITY_YAW_RATE_MASK = 1479
"""What MAVROS' setpoint_velocity sends: use vx, vy, vz, yaw_rate; ignore position, acceleration, yaw."""


# ------------------------------------------------------------------ PX4 custom modes


class Px4MainMode(enum.IntEnum):
    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8
    SIMPLE = 9


class Px4AutoSubMode(enum.IntEnum):
    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6
    RTGS = 7
    FOLLOW_TARGET = 8
    PRECLAND = 9


def encode_custom_mode(main: int, sub: int = 0) -> int:
    """PX4 union px4_custom_mode: reserved (bits 0-15), main_mode (16-23), sub_mode (24-31)."""
    return ((int(main) & 0xFF) << 16) | ((int(sub) & 0xFF) << 24)


def decode_custom_mode(custom_mode: int) -> tuple[int, int]:
    """-> (main_mode, sub_mode)."""
    custom_mode = int(custom_mode) & 0xFFFFFFFF
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


class NavMode(enum.Enum):
    """PX4 navigation modes with their MAVROS name and PX4 (main, sub) custom mode."""

    MANUAL = ("MANUAL", Px4MainMode.MANUAL, 0)
    ACRO = ("ACRO", Px4MainMode.ACRO, 0)
    ALTCTL = ("ALTCTL", Px4MainMode.ALTCTL, 0)
    POSCTL = ("POSCTL", Px4MainMode.POSCTL, 0)
    OFFBOARD = ("OFFBOARD", Px4MainMode.OFFBOARD, 0)
    STABILIZED = ("STABILIZED", Px4MainMode.STABILIZED, 0)
    RATTITUDE = ("RATTITUDE", Px4MainMode.RATTITUDE, 0)
    AUTO_MISSION = ("AUTO.MISSION", Px4MainMode.AUTO, Px4AutoSubMode.MISSION)
    AUTO_LOITER = ("AUTO.LOITER", Px4MainMode.AUTO, Px4AutoSubMode.LOITER)
    AUTO_RTL = ("AUTO.RTL", Px4MainMode.AUTO, Px4AutoSubMode.RTL)
    AUTO_LAND = ("AUTO.LAND", Px4MainMode.AUTO, Px4AutoSubMode.LAND)
    AUTO_RTGS = ("AUTO.RTGS", Px4MainMode.AUTO, Px4AutoSubMode.RTGS)
    AUTO_READY = ("AUTO.READY", Px4MainMode.AUTO, Px4AutoSubMode.READY)
    AUTO_TAKEOFF = ("AUTO.TAKEOFF", Px4MainMode.AUTO, Px4AutoSubMode.TAKEOFF)
    AUTO_FOLLOW_TARGET = ("AUTO.FOLLOW_TARGET", Px4MainMode.AUTO, Px4AutoSubMode.FOLLOW_TARGET)
    AUTO_PRECLAND = ("AUTO.PRECLAND", Px4MainMode.AUTO, Px4AutoSubMode.PRECLAND)

    def __init__(self, mavros_name: str, main: int, sub: int):
        self.mavros_name = mavros_name
        self.main_mode = int(main)
        self.sub_mode = int(sub)

    @property
    def custom_mode(self) -> int:
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @classmethod
    def from_mavros(cls, name: str) -> "NavMode":
        """MAVROS mode string (case-insensitive) -> mode; ValueError if unknown."""
        key = str(name).strip().upper()
        for m in cls:
            if m.mavros_name == key:
                return m
        raise ValueError(f"unknown PX4 mode string {name!r}")

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> "NavMode | None":
        """PX4 custom_mode (HEARTBEAT / SET_MODE) -> mode, None if unknown. Sub mode counts only for AUTO."""
        main, sub = decode_custom_mode(custom_mode)
        return cls.from_main_sub(main, sub)

    @classmethod
    def from_main_sub(cls, main: int, sub: int = 0) -> "NavMode | None":
        main, sub = int(main), int(sub)
        if main != Px4MainMode.AUTO:
            sub = 0
        for m in cls:
            if m.main_mode == main and m.sub_mode == sub:
                return m
        return None


def mavros_mode_string(custom_mode: int) -> str:
    """The string MAVROS puts in State.mode for a PX4 HEARTBEAT custom_mode ("CMODE(n)" if unknown)."""
    m = NavMode.from_custom_mode(custom_mode)
    return m.mavros_name if m is not None else f"CMODE({int(custom_mode) & 0xFFFFFFFF})"


_AUTO_FLAGS = MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED
_MODE_FLAGS = {
    NavMode.MANUAL: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED,  # rotary wing
    NavMode.ACRO: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    NavMode.RATTITUDE: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    NavMode.STABILIZED: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED,
    NavMode.ALTCTL: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED,
    NavMode.POSCTL: MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED,
}


def heartbeat_base_mode(mode: NavMode, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it (CUSTOM_MODE_ENABLED always, SAFETY_ARMED when armed)."""
    flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | _MODE_FLAGS.get(mode, _AUTO_FLAGS)
    if armed:
        flags |= MAV_MODE_FLAG_SAFETY_ARMED
    return flags


SUPPORTED_MODES = frozenset(
    {
        NavMode.MANUAL,
        NavMode.STABILIZED,
        NavMode.ALTCTL,
        NavMode.POSCTL,
        NavMode.AUTO_LOITER,
        NavMode.AUTO_TAKEOFF,
        NavMode.AUTO_LAND,
        NavMode.AUTO_RTL,
        NavMode.OFFBOARD,
    }
)
"""Modes this emulation can fly. Others (ACRO, AUTO.MISSION without a mission, ...) are rejected."""

PREVENT_ARMING_MODES = frozenset(
    {NavMode.AUTO_RTL, NavMode.AUTO_LAND, NavMode.AUTO_FOLLOW_TARGET, NavMode.AUTO_PRECLAND}
)
"""PX4 mode_requirements.cpp: mode_req_prevent_arming."""

IN_AIR_DISARM_MODES = frozenset({NavMode.MANUAL, NavMode.ACRO, NavMode.STABILIZED, NavMode.RATTITUDE})
"""Modes in which PX4 lets a pilot disarm in the air without forcing."""


class OffboardLossAction(enum.IntEnum):
    """COM_OBL_RC_ACT values (PX4 commander_params.c)."""

    POSITION = 0
    ALTITUDE = 1
    STABILIZED = 2  # "Manual" in older releases
    RETURN = 3
    LAND = 4
    HOLD = 5
    TERMINATE = 6
    DISARM = 7


_OBL_TO_MODE = {
    OffboardLossAction.POSITION: NavMode.POSCTL,
    OffboardLossAction.ALTITUDE: NavMode.ALTCTL,
    OffboardLossAction.STABILIZED: NavMode.STABILIZED,
    OffboardLossAction.RETURN: NavMode.AUTO_RTL,
    OffboardLossAction.LAND: NavMode.AUTO_LAND,
    OffboardLossAction.HOLD: NavMode.AUTO_LOITER,
}


# ------------------------------------------------------------------ parameters


@dataclass
class Px4Params:
    """PX4 parameters that the emulation honours. Defaults are PX4's (names as in PX4; angles in deg/s
    like PX4's own parameters). The fields in :data:`DELTANAV_PARAM_IDS` are deltanav's own knobs, which
    PX4 does not have: the parameter protocol offers them apart, under ``DN_`` names."""

    COM_OF_LOSS_T: float = 1.0  # s, offboard loss timeout
    COM_OBL_RC_ACT: int = (
        0  # offboard loss action: 0 Position (hold), 1 Alt, 2 Stab, 3 RTL, 4 Land, 5 Hold, 6 Term, 7 Disarm
    )
    COM_DISARM_PRFLT: float = 10.0  # s, auto-disarm if no take-off after arming (<= 0 disables)
    COM_DISARM_LAND: float = 2.0  # s, auto-disarm after landing (<= 0 disables)
    MPC_XY_VEL_MAX: float = 12.0  # m/s, horizontal velocity limit (all velocity controlled modes)
    MPC_Z_VEL_MAX_UP: float = 3.0  # m/s
    MPC_Z_VEL_MAX_DN: float = 1.5  # m/s
    MPC_YAWRAUTO_MAX: float = 45.0  # deg/s, yaw rate limit in auto modes
    MC_YAWRATE_MAX: float = 200.0  # deg/s, yaw rate limit (applies to offboard yaw_rate)
    MPC_XY_CRUISE: float = 5.0  # m/s, auto-mode horizontal speed (RTL)
    MPC_LAND_SPEED: float = 0.7  # m/s, AUTO.LAND descent speed
    MPC_TKO_SPEED: float = 1.5  # m/s, AUTO.TAKEOFF climb speed
    MIS_TAKEOFF_ALT: float = 2.5  # m above home, AUTO.TAKEOFF target
    RTL_RETURN_ALT: float = 60.0  # m above home; RTL climbs to max(current, this) first
    MPC_XY_P: float = 0.95  # 1/s, position -> velocity gain (used when we compose velocities)
    MPC_Z_P: float = 1.0  # 1/s
    LANDED_HEIGHT: float = 0.3  # m above ground_z under which the vehicle can be landed (deltanav)
    LANDED_DWELL: float = 0.5  # s low and slow before "landed" (deltanav)
    HOLD_BRAKE_SPEED: float = 0.2  # m/s: POSCTL/LOITER lock the position once slower than this (deltanav)
    MPC_THR_HOVER: float = 0.5  # hover thrust (0..1): SET_ATTITUDE_TARGET's thrust at which the height holds
    MPC_TILTMAX_AIR: float = 45.0  # deg, tilt limit of offboard attitude and body-rate setpoints
    ACCEL_LEAD: float = 0.4  # s: an acceleration demand a flies as velocity setpoint v + a * this (deltanav)

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    @classmethod
    def param_ids(cls) -> list[tuple[str, str]]:
        """(MAVLink param_id, field) of every parameter: PX4's under their own names, then deltanav's."""
        px4 = [(n, n) for n in cls.names() if n not in DELTANAV_PARAM_IDS]
        return px4 + [(pid, n) for n, pid in DELTANAV_PARAM_IDS.items()]


DELTANAV_PARAM_IDS = {
    "LANDED_HEIGHT": "DN_LANDED_HGT",
    "LANDED_DWELL": "DN_LANDED_DWELL",
    "HOLD_BRAKE_SPEED": "DN_HOLD_BRAKE_V",
    "ACCEL_LEAD": "DN_ACC_LEAD",
}
"""Px4Params fields PX4 has no parameter for -> their MAVLink param_id (at most 16 characters, no PX4 prefix)."""


# ------------------------------------------------------------------ setpoints in


@dataclass
class Setpoint:
    """An offboard setpoint, ENU world frame, with PositionTarget-like semantics.

    ``position`` / ``velocity`` / ``acceleration`` are (3,) arrays or None; the ``*_axes`` masks say which
    components are used (a None field uses no axis). ``yaw`` (absolute, ENU rad) and ``yaw_rate`` (ENU rad/s)
    are None when ignored. Body-frame MAVLink setpoints are rotated to the world frame by the endpoint
    before they get here. As in PX4, each of position, velocity and acceleration is in use when any of its axes
    is; a setpoint that uses none of them is rejected ("empty"), and one that uses acceleration with the force
    bit is rejected as unsupported. The vehicle is velocity-controlled, so acceleration is flown only where it
    is the whole setpoint (as the velocity demand ``v + a * ACCEL_LEAD``); beside a position or a velocity it
    is PX4's feed-forward, and the emulation drops it.
    """

    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    yaw: float | None = None
    yaw_rate: float | None = None
    position_axes: tuple[bool, bool, bool] = (True, True, True)
    velocity_axes: tuple[bool, bool, bool] = (True, True, True)
    force: bool = False

    @classmethod
    def velocity_yaw_rate(cls, velocity, yaw_rate: float = 0.0) -> "Setpoint":
        """The MAVROS cmd_vel setpoint (type_mask 1479): velocity + yaw rate."""
        return cls(velocity=np.asarray(velocity, dtype=float).reshape(3), yaw_rate=float(yaw_rate))

    @classmethod
    def from_type_mask(
        cls, type_mask: int, position=None, velocity=None, acceleration=None, yaw: float = 0.0, yaw_rate: float = 0.0
    ) -> "Setpoint":
        """Build from a POSITION_TARGET_TYPEMASK and full ENU fields (ignored components are dropped)."""
        tm = int(type_mask)
        p_axes = (not tm & IGNORE_PX, not tm & IGNORE_PY, not tm & IGNORE_PZ)
        v_axes = (not tm & IGNORE_VX, not tm & IGNORE_VY, not tm & IGNORE_VZ)
        a_axes = (not tm & IGNORE_AFX, not tm & IGNORE_AFY, not tm & IGNORE_AFZ)

        def vec(v, axes):
            if not any(axes) or v is None:
                return None
            return np.where(axes, np.asarray(v, dtype=float).reshape(3), 0.0)

        return cls(
            position=vec(position, p_axes),
            velocity=vec(velocity, v_axes),
            acceleration=vec(acceleration, a_axes),
            yaw=None if tm & IGNORE_YAW else float(yaw),
            yaw_rate=None if tm & IGNORE_YAW_RATE else float(yaw_rate),
            position_axes=p_axes,
            velocity_axes=v_axes,
            force=bool(tm & FORCE_SET),
        )

    @property
    def uses_position(self) -> bool:
        return self.position is not None and any(self.position_axes)

    @property
    def uses_velocity(self) -> bool:
        return self.velocity is not None and any(self.velocity_axes)

    def problem(self) -> str | None:
        """Why this setpoint cannot be flown (None if it can)."""

        def bad(v, axes):
            return v is not None and any(a and not math.isfinite(float(x)) for x, a in zip(v, axes))

        if (
            bad(self.position, self.position_axes)
            or bad(self.velocity, self.velocity_axes)
            or (self.acceleration is not None and not np.all(np.isfinite(self.acceleration)))
            or (self.yaw is not None and not math.isfinite(self.yaw))
            or (self.yaw_rate is not None and not math.isfinite(self.yaw_rate))
        ):
            return "nan"
        if self.force and self.uses_acceleration:
            return "unsupported"
        if not self.uses_position and not self.uses_velocity and not self.uses_acceleration:
            return "empty"
        return None

    @property
    def uses_acceleration(self) -> bool:
        return self.acceleration is not None


@dataclass
class AttitudeSetpoint:
    """An offboard attitude or body-rate setpoint (SET_ATTITUDE_TARGET), body FLU / ENU world, radians.

    PX4 flies the attitude when it is given and the body rates otherwise (roll and pitch rate both needed). The
    emulated vehicle is velocity-controlled, so the commander turns either into an acceleration demand, flown
    like an acceleration setpoint (:class:`Setpoint`):

    * tilt -> horizontal acceleration ``g tan(pitch)`` forward and ``-g tan(roll)`` to the left (the inverse of
      what the flight controller tilts for an acceleration), on the vehicle's current heading;
    * thrust -> vertical acceleration ``g (thrust / MPC_THR_HOVER - 1)``; thrust None is zero thrust, as in PX4
      when the throttle is ignored;
    * yaw: the attitude's yaw is the yaw target; in body-rate mode the yaw rate is flown, and roll and pitch
      rates turn the tilt held since the rates started (from the attitude then).

    Tilt is limited to MPC_TILTMAX_AIR.
    """

    roll: float | None = None
    pitch: float | None = None
    yaw: float | None = None
    """Attitude (None when ignored: then the body rates count)."""
    roll_rate: float | None = None
    pitch_rate: float | None = None
    yaw_rate: float | None = None
    """Body rates, rad/s (None when ignored)."""
    thrust: float | None = None
    """Collective thrust 0..1 (clipped); None: ignored."""

    @property
    def uses_attitude(self) -> bool:
        return self.roll is not None and self.pitch is not None and self.yaw is not None

    @property
    def uses_rates(self) -> bool:
        return not self.uses_attitude and self.roll_rate is not None and self.pitch_rate is not None

    def problem(self) -> str | None:
        """Why this setpoint cannot be flown (None if it can)."""
        values = (self.roll, self.pitch, self.yaw, self.roll_rate, self.pitch_rate, self.yaw_rate, self.thrust)
        if any(v is not None and not math.isfinite(v) for v in values):
            return "nan"
        if not self.uses_attitude and not self.uses_rates:
            return "empty"
        return None


# ------------------------------------------------------------------ rate-limited logging


class RateLimitedLog:
    """Logs each key at most once per ``period`` seconds (wall clock) and says how many were suppressed."""

    def __init__(self, logger: logging.Logger, period: float = 5.0):
        self._logger = logger
        self._period = period
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def __call__(self, level: int, key: str, msg: str, *args) -> None:
        t = _time.monotonic()
        last = self._last.get(key)
        if last is not None and t - last < self._period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = t
        if n:
            msg = msg + f" ({n} similar suppressed)"
        self._logger.log(level, msg, *args)


# ------------------------------------------------------------------ the commander


STANDARD_GRAVITY = 9.80665
"""m/s^2: what a tilted hover thrust turns into horizontal acceleration."""


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Px4Commander:
    """Arming, modes, offboard contract and failsafes of PX4, turning setpoints into a FlightSetpoint.

    Typical tick::

        endpoint.poll(now, state)          # feeds handle_* / submit_setpoint
        fsp = commander.update(now, state) # what the flight controller tracks this tick
    """

    def __init__(
        self,
        params: Px4Params | None = None,
        *,
        initial_mode: NavMode = NavMode.MANUAL,
        ground_z: float = 0.0,
        home: np.ndarray | None = None,
        logger: logging.Logger | None = None,
    ):
        self.params = params or Px4Params()
        self.ground_z = float(ground_z)
        self._initial_mode = initial_mode
        self._logger = logger or _log
        self._rlog = RateLimitedLog(self._logger)
        self.counters: dict[str, int] = {
            "setpoints": 0,
            "setpoints_rejected_nan": 0,
            "setpoints_rejected_unsupported": 0,
            "setpoints_rejected_empty": 0,
            "setpoints_clipped": 0,
            "arm_requests": 0,
            "arm_denied": 0,
            "mode_requests": 0,
            "mode_denied": 0,
            "offboard_loss": 0,
            "auto_disarm_preflight": 0,
            "auto_disarm_land": 0,
            "clock_backwards": 0,
        }
        self.statustext: deque[tuple[int, str]] = deque(maxlen=32)
        """The latest (MAV_SEVERITY, text), for the MAVLink links to send as STATUSTEXT."""
        self.statustext_count = 0
        """Texts said so far: each link sends those past the count it has seen."""
        self._home_fixed = home is not None
        self.home = None if home is None else np.asarray(home, dtype=float).reshape(3).copy()
        self.reset()

    # -------------------------------------------------------------- lifecycle

    def reset(self, state: VehicleState | None = None) -> None:
        """Back to boot state (disarmed, initial mode, no setpoint); counters are kept."""
        self.armed = False
        self.terminated = False
        self.mode = self._initial_mode
        self.landed = True
        self._low_since: float | None = None
        self._armed_time = 0.0
        self._took_off = False
        self._landed_time: float | None = None
        self.last_setpoint: Setpoint | None = None
        self.last_setpoint_time: float | None = None
        self._last_now: float | None = None
        self._mode_entry_pending = True
        self._hold_pos: np.ndarray | None = None
        self._hold_yaw: float | None = None
        self._braking = False
        self._target_z: float | None = None
        self._rtl_phase = "climb"
        self._takeoff_alt: float | None = None
        self._reposition: tuple[tuple[float | None, float | None, float | None], float | None] | None = None
        self._rate_tilt: tuple[float, float, float] | None = None
        """Body-rate setpoints: the (roll, pitch) they have turned the tilt to, and when."""
        self._state: VehicleState | None = None
        if not self._home_fixed:
            self.home = None
        if state is not None:
            self._observe(state)

    # -------------------------------------------------------------- read-outs

    @property
    def mavros_mode(self) -> str:
        return self.mode.mavros_name

    @property
    def custom_mode(self) -> int:
        return self.mode.custom_mode

    @property
    def base_mode(self) -> int:
        return heartbeat_base_mode(self.mode, self.armed)

    @property
    def system_status(self) -> int:
        if self.terminated:
            return MAV_STATE_EMERGENCY
        return MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        if not self.armed or self.landed:
            return MAV_LANDED_STATE_ON_GROUND
        if self.mode == NavMode.AUTO_TAKEOFF:
            return MAV_LANDED_STATE_TAKEOFF
        if self.mode == NavMode.AUTO_LAND or (self.mode == NavMode.AUTO_RTL and self._rtl_phase == "land"):
            return MAV_LANDED_STATE_LANDING
        return MAV_LANDED_STATE_IN_AIR

    def offboard_signal_ok(self, now: float) -> bool:
        """PX4's offboard availability: a valid setpoint arrived within COM_OF_LOSS_T."""
        return self.last_setpoint_time is not None and (now - self.last_setpoint_time) <= self.params.COM_OF_LOSS_T

    # -------------------------------------------------------------- requests (MAV_RESULT answers)

    def handle_arm(self, arm: bool, now: float, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM. Returns a MAV_RESULT."""
        self._clock(now)
        self.counters["arm_requests"] += 1
        if arm:
            if self.armed:
                return MAV_RESULT_ACCEPTED
            reason = None
            if self.terminated:
                reason = "flight terminated"
            elif not force:
                if self.mode not in SUPPORTED_MODES:
                    reason = f"mode {self.mode.mavros_name} not available"
                elif self.mode in PREVENT_ARMING_MODES:
                    reason = f"arming not allowed in {self.mode.mavros_name}"
                elif self.mode == NavMode.OFFBOARD and not self.offboard_signal_ok(now):
                    reason = "no offboard signal"
            if reason:
                return self._deny_arm("Arming denied: " + reason)
            self.armed = True
            self._armed_time = now
            self._took_off = False
            self._landed_time = None
            self._mode_entry_pending = True
            if self._state is not None:
                self.landed = self._height(self._state) <= self.params.LANDED_HEIGHT
                self._took_off = not self.landed
            self._say(MAV_SEVERITY_INFO, "Armed by external command")
            return MAV_RESULT_ACCEPTED
        # disarm
        if not self.armed:
            return MAV_RESULT_ACCEPTED
        if not force and not self.landed and self.mode not in IN_AIR_DISARM_MODES:
            return self._deny_arm("Disarming denied: not landed")
        self._disarm("Disarmed by external command")
        return MAV_RESULT_ACCEPTED

    def handle_set_mode(self, mode: "NavMode | str | int", now: float) -> int:
        """DO_SET_MODE / SET_MODE: a NavMode, a MAVROS string or a PX4 custom_mode. Returns a MAV_RESULT."""
        self._clock(now)
        self.counters["mode_requests"] += 1
        try:
            if isinstance(mode, NavMode):
                target = mode
            elif isinstance(mode, str):
                target = NavMode.from_mavros(mode)
            else:
                target = NavMode.from_custom_mode(int(mode))
                if target is None:
                    raise ValueError(f"unknown custom mode {int(mode)}")
        except ValueError as exc:
            self.counters["mode_denied"] += 1
            self._rlog(logging.WARNING, "mode_unknown", "mode change refused: %s", exc)
            return MAV_RESULT_DENIED
        if target == self.mode:
            return MAV_RESULT_ACCEPTED
        reason = None
        if target not in SUPPORTED_MODES:
            reason = f"{target.mavros_name} not supported by the emulation"
        elif target == NavMode.OFFBOARD and not self.offboard_signal_ok(now):
            reason = "offboard signal not present (stream setpoints first)"
        elif self.terminated:
            reason = "flight terminated"
        if reason:
            self.counters["mode_denied"] += 1
            self._rlog(logging.WARNING, "mode_denied", "Switching to %s denied: %s", target.mavros_name, reason)
            self._say(MAV_SEVERITY_CRITICAL, f"Switching to {target.mavros_name} is currently not available")
            return MAV_RESULT_TEMPORARILY_REJECTED
        self._enter_mode(target)
        return MAV_RESULT_ACCEPTED

    def handle_takeoff(self, now: float, altitude: float | None = None) -> int:
        """MAV_CMD_NAV_TAKEOFF: switch to AUTO.TAKEOFF; ``altitude`` is the target z (ENU, world)."""
        res = self.handle_set_mode(NavMode.AUTO_TAKEOFF, now)
        if res == MAV_RESULT_ACCEPTED:
            self._takeoff_alt = None if altitude is None or not math.isfinite(altitude) else float(altitude)
            self._target_z = None
        return res

    def handle_reposition(
        self, now: float, position: tuple[float | None, float | None, float | None], yaw: float | None = None
    ) -> int:
        """MAV_CMD_DO_REPOSITION (what MAVSDK's goto_location sends): AUTO.LOITER, flying to ``position`` (ENU;
        a None component keeps the vehicle's own) and turning to ``yaw`` (None: the heading kept). As PX4's
        navigator, only for a vehicle armed and in the air."""
        self._clock(now)
        if not self.armed or self.landed:
            self._say(MAV_SEVERITY_CRITICAL, "Reposition denied: not in the air")
            return MAV_RESULT_TEMPORARILY_REJECTED
        res = self.handle_set_mode(NavMode.AUTO_LOITER, now)
        if res == MAV_RESULT_ACCEPTED:
            self._enter_mode(NavMode.AUTO_LOITER)  # a new entry even when already loitering
            self._reposition = (tuple(position), yaw)
        return res

    def handle_land(self, now: float) -> int:
        """MAV_CMD_NAV_LAND: switch to AUTO.LAND."""
        return self.handle_set_mode(NavMode.AUTO_LAND, now)

    def submit_setpoint(self, sp: "Setpoint | AttitudeSetpoint", now: float) -> bool:
        """An offboard setpoint arrives (ENU). NaN / unsupported ones are dropped, counted and logged and do
        not refresh the offboard signal. Velocities are clipped to the PX4 limits. Returns True if kept."""
        self._clock(now)
        problem = sp.problem()
        if problem is not None:
            self.counters[f"setpoints_rejected_{problem}"] += 1
            self._rlog(logging.WARNING, "sp_" + problem, "offboard setpoint rejected (%s)", problem)
            return False
        self.counters["setpoints"] += 1
        if isinstance(sp, AttitudeSetpoint):
            if not sp.uses_rates:
                self._rate_tilt = None
            self.last_setpoint = sp
            self.last_setpoint_time = now
            return True
        self._rate_tilt = None
        was_clipped = False
        if sp.velocity is not None:
            v = tuple(x if used else 0.0 for x, used in zip(sp.velocity.tolist(), sp.velocity_axes))
            clipped = self._clip_velocity_xyz(*v)
            if clipped != v:  # inside the limits _clip_velocity_xyz returns v exactly
                was_clipped = True
                self._rlog(
                    logging.INFO,
                    "sp_clip",
                    "offboard velocity %s clipped to PX4 limits %s",
                    [round(x, 2) for x in v],
                    [round(x, 2) for x in clipped],
                )
            sp = Setpoint(
                position=sp.position,
                velocity=np.array(clipped),
                acceleration=sp.acceleration,
                yaw=sp.yaw,
                yaw_rate=sp.yaw_rate,
                position_axes=sp.position_axes,
                velocity_axes=sp.velocity_axes,
            )
        if sp.yaw_rate is not None:
            lim = math.radians(self.params.MC_YAWRATE_MAX)
            if abs(sp.yaw_rate) > lim:
                was_clipped = True
                sp.yaw_rate = math.copysign(lim, sp.yaw_rate)
        if was_clipped:
            self.counters["setpoints_clipped"] += 1
        self.last_setpoint = sp
        self.last_setpoint_time = now
        return True

    # -------------------------------------------------------------- the control tick

    def update(self, now: float, state: VehicleState) -> FlightSetpoint:
        """Advance the state machine to ``now`` and return what the flight controller should track."""
        self._clock(now)
        self._observe(state)
        p = self.params
        # landed detection
        self._update_landed(now, state)
        # automatic disarm
        if self.armed and self.landed:
            if not self._took_off and p.COM_DISARM_PRFLT > 0 and now - self._armed_time > p.COM_DISARM_PRFLT:
                self.counters["auto_disarm_preflight"] += 1
                self._disarm("Disarmed: no takeoff within COM_DISARM_PRFLT")
            elif (
                self._took_off
                and p.COM_DISARM_LAND > 0
                and self._landed_time is not None
                and now - self._landed_time > p.COM_DISARM_LAND
            ):
                self.counters["auto_disarm_land"] += 1
                self._disarm("Disarmed: landed")
        # offboard loss failsafe (only matters while armed; disarmed, PX4 just shows the mode)
        if self.mode == NavMode.OFFBOARD and not self.offboard_signal_ok(now) and self.armed:
            self._offboard_lost(now)
        if not self.armed:
            self._mode_entry_pending = True
            return FlightSetpoint(velocity=np.zeros(3), position=None, yaw_rate=0.0, yaw=None, armed=False)
        if self._mode_entry_pending:
            self._on_mode_entry(state)
        return self._mode_output(now, state)

    # -------------------------------------------------------------- internals

    def _say(self, severity: int, text: str) -> None:
        self.statustext.append((severity, text))
        self.statustext_count += 1
        level = logging.WARNING if severity <= MAV_SEVERITY_WARNING else logging.INFO
        self._rlog(level, "say:" + text, "%s", text)

    def _deny_arm(self, text: str) -> int:
        self.counters["arm_denied"] += 1
        self._say(MAV_SEVERITY_CRITICAL, text)
        return MAV_RESULT_TEMPORARILY_REJECTED

    def _disarm(self, text: str) -> None:
        self.armed = False
        self._took_off = False
        self._landed_time = None
        self._mode_entry_pending = True
        self._say(MAV_SEVERITY_INFO, text)

    def _clock(self, now: float) -> None:
        if self._last_now is not None and now < self._last_now - 1e-9:
            delta = now - self._last_now
            self.counters["clock_backwards"] += 1
            self._rlog(logging.WARNING, "clock_back", "clock jumped back by %.3f s; timers rebased", -delta)
            for name in ("last_setpoint_time", "_landed_time", "_low_since"):
                val = getattr(self, name)
                if val is not None:
                    setattr(self, name, val + delta)
            self._armed_time += delta
        self._last_now = now

    def _observe(self, state: VehicleState) -> None:
        self._state = state
        if self.home is None:
            pos = np.asarray(state.position, dtype=float)
            self.home = np.array([pos[0], pos[1], self.ground_z])

    def _height(self, state: VehicleState) -> float:
        return float(state.position[2]) - self.ground_z

    def _update_landed(self, now: float, state: VehicleState) -> None:
        p = self.params
        if not self.armed:
            self.landed = True
            self._low_since = None
            return
        h = self._height(state)
        v = np.asarray(state.velocity, dtype=float)
        if self.landed:
            if h > p.LANDED_HEIGHT:
                self.landed = False
                self._took_off = True
                self._low_since = None
            return
        if h <= p.LANDED_HEIGHT and float(np.hypot(v[0], v[1])) < 0.5 and abs(float(v[2])) < 0.3:
            if self._low_since is None:
                self._low_since = now
            elif now - self._low_since >= p.LANDED_DWELL:
                self.landed = True
                self._landed_time = now
                self._say(MAV_SEVERITY_INFO, "Landing detected")
        else:
            self._low_since = None

    def _offboard_lost(self, now: float) -> None:
        self.counters["offboard_loss"] += 1
        try:
            action = OffboardLossAction(int(self.params.COM_OBL_RC_ACT))
        except ValueError:
            action = OffboardLossAction.POSITION
        self._say(MAV_SEVERITY_WARNING, f"Failsafe activated: offboard signal lost, action {action.name}")
        if action == OffboardLossAction.DISARM:
            self._disarm("Disarmed by failsafe")  # the intended mode stays OFFBOARD, as in PX4
        elif action == OffboardLossAction.TERMINATE:
            self._disarm("Flight termination")
            self.terminated = True
            self._enter_mode(NavMode.MANUAL)
        else:
            self._enter_mode(_OBL_TO_MODE[action])

    def _enter_mode(self, mode: NavMode) -> None:
        if mode != self.mode:
            self._rlog(logging.INFO, "mode:" + mode.name, "mode %s -> %s", self.mode.mavros_name, mode.mavros_name)
        self.mode = mode
        self._mode_entry_pending = True

    def _on_mode_entry(self, state: VehicleState) -> None:
        self._mode_entry_pending = False
        self._hold_pos = np.asarray(state.position, dtype=float).copy()
        self._hold_yaw = float(state.yaw)
        self._braking = self.mode in (NavMode.POSCTL, NavMode.AUTO_LOITER)
        self._target_z = None
        self._rtl_phase = "climb"
        if self._reposition is not None and self.mode == NavMode.AUTO_LOITER:
            target, yaw = self._reposition
            self._hold_pos = np.array([h if t is None else float(t) for t, h in zip(target, self._hold_pos)])
            if yaw is not None:
                self._hold_yaw = float(yaw)
            self._braking = False
        self._reposition = None

    def _clip_velocity(self, v: np.ndarray) -> np.ndarray:
        return np.array(self._clip_velocity_xyz(*(float(x) for x in v)))

    def _clip_velocity_xyz(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """PX4's velocity limits: horizontal speed to MPC_XY_VEL_MAX (direction kept), vertical to the up/down
        limits. Plain floats: this runs twice per control tick."""
        p = self.params
        limit = p.MPC_XY_VEL_MAX
        # hypot only near or above the limit: below 0.998 of its square (0.999 of the speed), it cannot round to
        # above the limit
        if limit > 0 and not x * x + y * y < 0.998 * limit * limit:
            hn = float(np.hypot(x, y))
            if hn > limit:
                k = limit / hn
                x, y = x * k, y * k
        return x, y, min(max(z, -p.MPC_Z_VEL_MAX_DN), p.MPC_Z_VEL_MAX_UP)

    def _goto_velocity(self, target: np.ndarray, pos: np.ndarray, xy_speed: float) -> np.ndarray:
        p = self.params
        v = np.array(
            [p.MPC_XY_P * (target[0] - pos[0]), p.MPC_XY_P * (target[1] - pos[1]), p.MPC_Z_P * (target[2] - pos[2])]
        )
        hn = float(np.hypot(v[0], v[1]))
        if hn > xy_speed > 0:
            v[:2] *= xy_speed / hn
        return self._clip_velocity(v)

    def _auto_yaw(self) -> FlightSetpoint:
        return FlightSetpoint(velocity=None, position=None, yaw=self._hold_yaw, yaw_rate=0.0, armed=True)

    def _mode_output(self, now: float, state: VehicleState) -> FlightSetpoint:
        p = self.params
        pos = np.asarray(state.position, dtype=float)
        vel = np.asarray(state.velocity, dtype=float)
        mode = self.mode
        if mode == NavMode.OFFBOARD:
            return self._offboard_output(now, state)
        if mode in (NavMode.POSCTL, NavMode.AUTO_LOITER):
            if self._braking:
                if float(np.linalg.norm(vel)) < p.HOLD_BRAKE_SPEED:
                    self._braking = False
                    self._hold_pos = pos.copy()
                else:
                    return FlightSetpoint(velocity=np.zeros(3), position=None, yaw=self._hold_yaw, armed=True)
            return FlightSetpoint(velocity=None, position=self._hold_pos.copy(), yaw=self._hold_yaw, armed=True)
        if mode == NavMode.ALTCTL:
            vz = p.MPC_Z_P * (self._hold_pos[2] - pos[2])
            return FlightSetpoint(
                velocity=self._clip_velocity(np.array([0.0, 0.0, vz])), position=None, yaw=self._hold_yaw, armed=True
            )
        if mode in (NavMode.MANUAL, NavMode.STABILIZED):
            return FlightSetpoint(velocity=np.zeros(3), position=None, yaw_rate=0.0, armed=True)
        if mode == NavMode.AUTO_TAKEOFF:
            if self._target_z is None:
                want = self._takeoff_alt if self._takeoff_alt is not None else self.ground_z + p.MIS_TAKEOFF_ALT
                self._target_z = max(want, float(pos[2]))
            err = self._target_z - float(pos[2])
            if abs(err) < 0.1:
                self._say(MAV_SEVERITY_INFO, "Takeoff complete, holding")
                self._enter_mode(NavMode.AUTO_LOITER)
                self._on_mode_entry(state)
                return self._mode_output(now, state)
            vz = min(max(p.MPC_Z_P * err, -p.MPC_Z_VEL_MAX_DN), p.MPC_TKO_SPEED)
            v = self._goto_velocity(np.array([self._hold_pos[0], self._hold_pos[1], pos[2]]), pos, p.MPC_XY_CRUISE)
            v[2] = vz
            return FlightSetpoint(velocity=v, position=None, yaw=self._hold_yaw, armed=True)
        if mode == NavMode.AUTO_LAND:
            return self._land_output(pos, self._hold_pos)
        if mode == NavMode.AUTO_RTL:
            return self._rtl_output(pos)
        # not flyable (cannot normally be entered): hold still
        return FlightSetpoint(velocity=np.zeros(3), position=None, yaw=self._hold_yaw, armed=True)

    def _land_output(self, pos: np.ndarray, xy: np.ndarray) -> FlightSetpoint:
        p = self.params
        v = self._goto_velocity(np.array([xy[0], xy[1], pos[2]]), pos, p.MPC_XY_CRUISE)
        v[2] = 0.0 if self.landed else -min(p.MPC_LAND_SPEED, p.MPC_Z_VEL_MAX_DN)
        return FlightSetpoint(velocity=v, position=None, yaw=self._hold_yaw, armed=True)

    def _rtl_output(self, pos: np.ndarray) -> FlightSetpoint:
        p = self.params
        home = self.home
        if self._target_z is None:
            self._target_z = max(float(pos[2]), float(home[2]) + p.RTL_RETURN_ALT)
        if self._rtl_phase == "climb":
            if self._target_z - pos[2] < 0.2:
                self._rtl_phase = "return"
            else:
                v = self._goto_velocity(
                    np.array([self._hold_pos[0], self._hold_pos[1], self._target_z]), pos, p.MPC_XY_CRUISE
                )
                return FlightSetpoint(velocity=v, position=None, yaw=self._hold_yaw, armed=True)
        if self._rtl_phase == "return":
            if float(np.hypot(home[0] - pos[0], home[1] - pos[1])) < 0.3:
                self._rtl_phase = "land"
            else:
                v = self._goto_velocity(np.array([home[0], home[1], self._target_z]), pos, p.MPC_XY_CRUISE)
                return FlightSetpoint(velocity=v, position=None, yaw=self._hold_yaw, armed=True)
        return self._land_output(pos, home)

    def _offboard_output(self, now: float, state: VehicleState) -> FlightSetpoint:
        p = self.params
        sp = self.last_setpoint
        if isinstance(sp, AttitudeSetpoint):
            return self._attitude_output(now, sp, state)
        if sp.position is None and sp.velocity is None:
            return self._acceleration_output(sp.acceleration.tolist(), sp.yaw, sp.yaw_rate, state)
        pos = np.asarray(state.position, dtype=float)
        yaw = sp.yaw if sp.yaw is not None else None
        yaw_rate = 0.0 if sp.yaw_rate is None or yaw is not None else float(sp.yaw_rate)
        pa = sp.position_axes if sp.position is not None else (False, False, False)
        va = sp.velocity_axes if sp.velocity is not None else (False, False, False)
        if all(pa) and not any(va):
            return FlightSetpoint(
                velocity=None, position=np.array(sp.position, dtype=float), yaw=yaw, yaw_rate=yaw_rate, armed=True
            )
        v = [0.0, 0.0, 0.0]
        vel = sp.velocity.tolist() if any(va) else None
        target, here = (sp.position.tolist(), pos.tolist()) if any(pa) else (None, None)
        gains = (p.MPC_XY_P, p.MPC_XY_P, p.MPC_Z_P)
        for i in range(3):
            if va[i]:
                v[i] += vel[i]
            if pa[i]:
                v[i] += gains[i] * (target[i] - here[i])
        return FlightSetpoint(
            velocity=np.array(self._clip_velocity_xyz(*v)), position=None, yaw=yaw, yaw_rate=yaw_rate, armed=True
        )

    def _acceleration_output(self, accel, yaw: float | None, yaw_rate: float | None, state: VehicleState):
        """An acceleration demand (ENU) flown by the velocity controller: the velocity ``v + a * ACCEL_LEAD``."""
        lead = self.params.ACCEL_LEAD
        v = np.asarray(state.velocity, dtype=float).tolist()
        want = self._clip_velocity_xyz(*(vi + ai * lead for vi, ai in zip(v, accel)))
        rate = 0.0 if yaw is not None or yaw_rate is None else float(yaw_rate)
        return FlightSetpoint(velocity=np.array(want), position=None, yaw=yaw, yaw_rate=rate, armed=True)

    def _attitude_output(self, now: float, sp: AttitudeSetpoint, state: VehicleState) -> FlightSetpoint:
        """An attitude or body-rate setpoint as an acceleration demand (see :class:`AttitudeSetpoint`)."""
        p = self.params
        if sp.uses_attitude:
            roll, pitch, yaw, yaw_rate = sp.roll, sp.pitch, sp.yaw, None
        else:
            roll, pitch, since = self._rate_tilt or (float(state.roll), float(state.pitch), now)
            dt = max(0.0, now - since)
            roll, pitch = roll + sp.roll_rate * dt, pitch + sp.pitch_rate * dt
            yaw, yaw_rate = None, sp.yaw_rate
        limit = math.radians(p.MPC_TILTMAX_AIR)
        roll, pitch = min(max(roll, -limit), limit), min(max(pitch, -limit), limit)
        if not sp.uses_attitude:
            self._rate_tilt = (roll, pitch, now)
        g = STANDARD_GRAVITY
        forward, left = g * math.tan(pitch), -g * math.tan(roll)
        c, s = math.cos(state.yaw), math.sin(state.yaw)
        thrust = 0.0 if sp.thrust is None else min(max(sp.thrust, 0.0), 1.0)
        up = g * (thrust / max(p.MPC_THR_HOVER, 1e-3) - 1.0)
        return self._acceleration_output((c * forward - s * left, s * forward + c * left, up), yaw, yaw_rate, state)


__all__ = [
    "Px4Params",
    "Px4Commander",
    "Setpoint",
    "AttitudeSetpoint",
    "NavMode",
    "Px4MainMode",
    "Px4AutoSubMode",
    "OffboardLossAction",
    "encode_custom_mode",
    "decode_custom_mode",
    "mavros_mode_string",
    "heartbeat_base_mode",
    "SUPPORTED_MODES",
    "PREVENT_ARMING_MODES",
    "RateLimitedLog",
    "VELOCITY_YAW_RATE_MASK",
    "FlightSetpoint",
    "VehicleState",
]
