"""MAVLink messages <-> MAVROS conventions for the bridge's plugin topics (plain numpy, no ROS import).

Each decoder takes a pymavlink message and returns the values MAVROS publishes, already in ROS conventions
(ENU world, FLU body, ROS units); each encoder takes ROS-convention values and returns the MAVLink fields.
The conversions follow MAVROS 2's plugins (home_position, global_position, imu, sys_status, setpoint_raw,
setpoint_position), including their choices where those are surprising (noted where they occur).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

from . import frames

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

TYPE_MASK_POSITION_YAW = (1 << 11) | (7 << 6) | (7 << 3)
"""setpoint_position/local: position and yaw used; velocity, acceleration and yaw rate ignored (2552)."""
ATTITUDE_IGNORE_THRUST = 64
GAUSS_TO_TESLA = 1e-4
MG_TO_MS2 = 9.80665e-3
MRAD_TO_RAD = 1e-3


# ------------------------------------------------------------------ geodesy


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
    """WGS-84 latitude, longitude (degrees) and height (m) -> ECEF (m)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return np.array(
        [
            (n + alt_m) * math.cos(lat) * math.cos(lon),
            (n + alt_m) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - WGS84_E2) + alt_m) * math.sin(lat),
        ]
    )


def ecef_offset_to_enu(offset, lat_deg: float, lon_deg: float) -> np.ndarray:
    """An ECEF offset expressed in the ENU axes at (lat, lon)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    r = np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])
    return r @ np.asarray(offset, dtype=float)


# ------------------------------------------------------------------ FCU -> ROS


@dataclass
class Home:
    """mavros_msgs/HomePosition: geo (deg, deg, m), local position ENU, orientation (w,x,y,z) ENU, approach ENU."""

    latitude: float
    longitude: float
    altitude: float
    position: np.ndarray
    orientation: np.ndarray
    approach: np.ndarray
    time_usec: int = 0


def home_position(msg) -> Home:
    """HOME_POSITION. The altitude is the message's (AMSL): there is no geoid model here, so MAVROS's
    geoid-to-ellipsoid correction is not added."""
    q = np.asarray(msg.q, dtype=float)
    if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    return Home(
        latitude=msg.latitude / 1e7,
        longitude=msg.longitude / 1e7,
        altitude=msg.altitude / 1e3,
        position=frames.ned_to_enu([msg.x, msg.y, msg.z]),
        orientation=frames.matrix_to_quat(frames.ENU_NED @ frames.quat_to_matrix(q)),
        approach=frames.ned_to_enu([msg.approach_x, msg.approach_y, msg.approach_z]),
        time_usec=int(getattr(msg, "time_usec", 0) or 0),
    )


@dataclass
class GlobalPosition:
    """What global_position/global, local, rel_alt and compass_hdg carry."""

    latitude: float
    longitude: float
    altitude: float
    relative_alt: float
    velocity: np.ndarray
    """MAVROS's global_position/local twist: (vy, vx, vz) of GLOBAL_POSITION_INT in m/s (east, north, and the
    message's down-positive vz, unchanged as MAVROS leaves it)."""
    compass_hdg: float
    time_boot_ms: int


def global_position(msg) -> GlobalPosition:
    return GlobalPosition(
        latitude=msg.lat / 1e7,
        longitude=msg.lon / 1e7,
        altitude=msg.alt / 1e3,
        relative_alt=msg.relative_alt / 1e3,
        velocity=np.array([msg.vy, msg.vx, msg.vz], dtype=float) / 1e2,
        compass_hdg=msg.hdg / 1e2 if msg.hdg != 0xFFFF else math.nan,
        time_boot_ms=int(msg.time_boot_ms),
    )


@dataclass
class MapOrigin:
    """global_position/local's origin: the home position once known, else the first fix (as MAVROS)."""

    geo: tuple[float, float, float] | None = None
    ecef: np.ndarray | None = None
    from_home: bool = False

    def set(self, lat: float, lon: float, alt: float, from_home: bool) -> None:
        self.geo, self.ecef, self.from_home = (lat, lon, alt), geodetic_to_ecef(lat, lon, alt), from_home

    def local(self, gp: GlobalPosition, use_relative_alt: bool) -> np.ndarray:
        """ENU position of a fix relative to the origin (set from this fix when there is none yet)."""
        if self.ecef is None:
            self.set(gp.latitude, gp.longitude, gp.altitude, from_home=False)
        offset = geodetic_to_ecef(gp.latitude, gp.longitude, gp.altitude) - self.ecef
        p = ecef_offset_to_enu(offset, self.geo[0], self.geo[1])
        if use_relative_alt:
            p[2] = gp.relative_alt
        return p


@dataclass
class Battery:
    """sensor_msgs/BatteryState as MAVROS fills it (NaN where unknown)."""

    voltage: float
    current: float
    percentage: float
    cell_voltage: list[float] = field(default_factory=list)
    temperature: float = math.nan


def battery_from_sys_status(msg) -> Battery:
    """SYS_STATUS (MAVROS's fallback until a BATTERY_STATUS arrives): current sign flipped, as MAVROS does."""
    curr = msg.current_battery / 100.0
    return Battery(voltage=msg.voltage_battery / 1e3, current=-curr, percentage=msg.battery_remaining / 100.0)


def battery_from_battery_status(msg) -> Battery:
    """BATTERY_STATUS: voltage is the sum of the known cells, current negated (discharge is negative)."""
    cells = [v / 1e3 for v in msg.voltages if v != 0xFFFF]
    ext = [v / 1e3 for v in getattr(msg, "voltages_ext", []) if v not in (0, 0xFFFF)]
    cells += ext
    current = -msg.current_battery / 100.0 if msg.current_battery != -1 else math.nan
    temp = msg.temperature / 100.0 if msg.temperature != 0x7FFF else math.nan
    pct = msg.battery_remaining / 100.0 if msg.battery_remaining != -1 else math.nan
    return Battery(voltage=sum(cells), current=current, percentage=pct, cell_voltage=cells, temperature=temp)


def statustext(msg) -> tuple[int, str]:
    """STATUSTEXT -> (severity, text) with the NUL padding removed."""
    text = msg.text
    if isinstance(text, (bytes, bytearray)):
        text = text.decode("utf-8", "replace")
    return int(msg.severity), str(text).split("\x00", 1)[0]


def imu_raw(msg) -> tuple[np.ndarray, np.ndarray] | None:
    """HIGHRES_IMU (SI units) or SCALED_IMU (mG, mrad/s) -> (angular velocity FLU, linear acceleration FLU),
    or None when the message says gyro and accelerometer were not updated."""
    t = msg.get_type()
    if t == "HIGHRES_IMU":
        if not msg.fields_updated & ((7 << 3) | 7):
            return None
        gyro, acc = [msg.xgyro, msg.ygyro, msg.zgyro], [msg.xacc, msg.yacc, msg.zacc]
    else:
        gyro = [v * MRAD_TO_RAD for v in (msg.xgyro, msg.ygyro, msg.zgyro)]
        acc = [v * MG_TO_MS2 for v in (msg.xacc, msg.yacc, msg.zacc)]
    return frames.frd_to_flu(gyro), frames.frd_to_flu(acc)


def target_local(msg) -> dict:
    """POSITION_TARGET_LOCAL_NED -> mavros_msgs/PositionTarget fields in ENU (setpoint_raw/target_local)."""
    return {
        "coordinate_frame": int(msg.coordinate_frame),
        "type_mask": int(msg.type_mask),
        "position": frames.ned_to_enu([msg.x, msg.y, msg.z]),
        "velocity": frames.ned_to_enu([msg.vx, msg.vy, msg.vz]),
        "acceleration": frames.ned_to_enu([msg.afx, msg.afy, msg.afz]),
        "yaw": frames.yaw_ned_to_enu(msg.yaw) if math.isfinite(msg.yaw) else float(msg.yaw),
        "yaw_rate": frames.yaw_rate_ned_to_enu(msg.yaw_rate),
        "time_boot_ms": int(msg.time_boot_ms),
    }


def target_attitude(msg) -> dict:
    """ATTITUDE_TARGET -> mavros_msgs/AttitudeTarget fields (orientation of base_link in ENU, FLU body rates)."""
    q = np.asarray(msg.q, dtype=float)
    if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    return {
        "type_mask": int(msg.type_mask),
        "orientation": frames.quat_ned_frd_to_enu_flu(q),
        "body_rate": frames.frd_to_flu([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate]),
        "thrust": float(msg.thrust),
        "time_boot_ms": int(msg.time_boot_ms),
    }


# ------------------------------------------------------------------ ROS -> FCU


def attitude_setpoint(orientation_enu_flu, body_rate_flu, thrust: float, thrust_scaling: float | None):
    """setpoint_raw/attitude -> (q NED/FRD (w,x,y,z), body rates FRD, thrust in [0, 1]), or None when MAVROS
    refuses it: a nonzero thrust while ``thrust_scaling`` is unset."""
    if thrust_scaling is None or math.isnan(thrust_scaling):
        if thrust != 0.0:
            return None
        thrust_scaling = 1.0
    q = frames.quat_enu_flu_to_ned_frd(frames.quat_normalize(orientation_enu_flu))
    return q, frames.flu_to_frd(body_rate_flu), min(1.0, max(0.0, float(thrust) * thrust_scaling))


def yaw_of(orientation_enu_flu) -> float:
    """The ENU yaw of a ROS orientation (what setpoint_position/local sends)."""
    return frames.quat_to_euler(frames.quat_normalize(orientation_enu_flu))[2]


# ------------------------------------------------------------------ parameters


def param_value(msg) -> tuple[str, int | float]:
    """PARAM_VALUE -> (name, value). PX4 sends integers bytewise in the float field (MAVROS's param_union); a
    REAL32 stays a float."""
    name = msg.param_id
    if isinstance(name, (bytes, bytearray)):
        name = name.decode("ascii", "ignore")
    name = str(name).split("\x00", 1)[0]
    ptype = int(msg.param_type)
    if ptype in (9, 10):  # REAL32, REAL64
        return name, float(msg.param_value)
    raw = struct.pack("<f", float(msg.param_value))
    fmt = {1: "<Bxxx", 2: "<bxxx", 3: "<Hxx", 4: "<hxx", 5: "<I", 6: "<i"}.get(ptype, "<i")
    return name, int(struct.unpack(fmt, raw)[0])


def param_encode(value: int | float, is_int: bool) -> tuple[float, int]:
    """A value -> (float field, MAV_PARAM_TYPE) for PARAM_SET: INT32 bytewise, else REAL32."""
    if is_int:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0], 6
    return float(value), 9
