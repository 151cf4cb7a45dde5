"""A PX4-SITL-like MAVLink v2 endpoint on UDP, driven by the sim loop (no threads, no ROS import).

It looks to a MAVLink client like one of PX4 SITL instance N's links (``link=``): the offboard-API link
(``"offboard"``, the default) or the ground-station link (``"gcs"``: binds ``18570+N`` and streams to
``127.0.0.1:14550``, where QGroundControl listens, at PX4's normal-mode rates). Both answer the same commands,
parameters and setpoints for the same commander, as PX4's links do. The offboard link:

* binds ``bind_host:local_port`` (default ``127.0.0.1:14580+N``) and sends to ``remote_host:remote_port``
  (default ``127.0.0.1:14540+N``; 14549 for N > 9), which is PX4's ``px4-rc.mavlink`` port pair
  (``udp_offboard_port_local = 14580 + instance``, ``udp_offboard_port_remote = 14540 + instance``).
  So these work unchanged: MAVROS ``fcu_url udp://:14540@127.0.0.1:14557`` (MAVROS binds 14540 and, as
  libmavconn does, replies to the address it last heard from, i.e. us), MAVSDK ``udpin://0.0.0.0:14540``,
  pymavlink ``udpin:127.0.0.1:14540``. A client that sends first from another address (e.g. pymavlink
  ``udpout:127.0.0.1:14580``) is learned as a peer and served too (PX4 learns its partner the same way).
* system id 1, component 1 (MAV_COMP_ID_AUTOPILOT1), MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, common dialect,
  real MAVLink v2 framing with CRC (pymavlink's codec).

Each sim tick call :meth:`MavlinkEndpoint.poll` with the sim time and the vehicle state (ENU); it reads what
arrived (non-blocking), feeds the :class:`~uav_sim.px4_commander.Px4Commander`, answers, and sends the
telemetry streams that are due (rates in the ``now`` clock: in lockstep that is sim time, as PX4 SITL in
lockstep). Then call ``commander.update(now, state)`` for the FlightSetpoint.

Bad input never raises: a datagram with a bad CRC / bad framing, a message for another system id, unknown
messages, setpoints in unsupported frames and floods (more than ``max_datagrams_per_poll`` datagrams in one
poll) are dropped and counted in :attr:`MavlinkEndpoint.stats`, with a rate-limited log line.

MAVLink 2 signing (``signing=``, a :class:`~uav_common.mavlink_signing.MavlinkSigner` that both links of a vehicle
share, as PX4's links share one key): while a key is active everything sent is signed, and a message that is
unsigned (HEARTBEAT and RADIO_STATUS excepted, as in PX4), wrongly signed or replayed is dropped before it is
handled, counted (``signing_unsigned``, ``signing_bad_signature``, ``signing_replayed``) and logged at most every 5 s;
only a signed message makes its sender a partner. SETUP_SIGNING installs, changes or clears the key by the
signer's rules (docs/design.md section 10).

Frames: the vehicle state and the commander are ENU / FLU; MAVLink is NED / FRD. The few conversions needed
are inlined here (``offboard_bridge.frames`` has the full, tested set) so this package does not depend on
the bridge.
"""

from __future__ import annotations

import errno
import logging
import math
import socket
import struct
import sys
import time
from collections import deque

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2
from uav_common.mavlink_datagram import parse_datagram
from uav_common.mavlink_signing import MavlinkSigner

from .flight_controller import GRAVITY
from .px4_commander import (
    FORCE_ARM_DISARM_MAGIC,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_FAILED,
    MAV_RESULT_UNSUPPORTED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    AttitudeSetpoint,
    NavMode,
    Px4Commander,
    RateLimitedLog,
    Setpoint,
)
from .setpoints import VehicleState

_log = logging.getLogger("uav_sim.mavlink_endpoint")

PX4_OFFBOARD_LOCAL_PORT = 14580
"""PX4 SITL: udp_offboard_port_local = 14580 + instance (px4-rc.mavlink)."""
PX4_OFFBOARD_REMOTE_PORT = 14540
"""PX4 SITL: udp_offboard_port_remote = 14540 + instance (14549 above instance 9)."""
PX4_GCS_LOCAL_PORT = 18570
"""PX4 SITL: udp_gcs_port_local = 18570 + instance (px4-rc.mavlink)."""
PX4_GCS_REMOTE_PORT = 14550
"""PX4 SITL: the ground-station link streams to 14550 for every instance (mavlink's default remote port)."""
PX4_SITL_HOME = (47.397742, 8.545594, 488.0)
"""PX4 SITL's default home (lat deg, lon deg, alt m AMSL); maps to the ground under the spawn point."""

DEFAULT_RATES_HZ = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 50.0,
    "ATTITUDE_QUATERNION": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "GLOBAL_POSITION_INT": 10.0,
    "SYS_STATUS": 5.0,
    "EXTENDED_SYS_STATE": 5.0,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 0.5,
    "POSITION_TARGET_LOCAL_NED": 10.0,
    "ATTITUDE_TARGET": 10.0,
    "HIGHRES_IMU": 50.0,
}
"""Telemetry rates (Hz) close to PX4's onboard-mode link; change with SET_MESSAGE_INTERVAL or ``rates=``."""

GCS_RATES_HZ = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 15.0,
    "ATTITUDE_QUATERNION": 10.0,
    "LOCAL_POSITION_NED": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 0.5,
    "POSITION_TARGET_LOCAL_NED": 1.5,
    "ATTITUDE_TARGET": 2.0,
}
"""PX4's normal-mode rates (its ground-station link) for the messages the sim produces."""

LINKS = {"offboard": (PX4_OFFBOARD_LOCAL_PORT, DEFAULT_RATES_HZ), "gcs": (PX4_GCS_LOCAL_PORT, GCS_RATES_HZ)}
"""Link kind -> (base of the local port, default stream rates)."""

SIGNING_LINK_IDS = {"gcs": 0, "offboard": 1}
"""Link kind -> the link id in its signatures: PX4 numbers its links in start order, and px4-rc.mavlink starts the
ground-station link first."""

_EARTH_RADIUS = 6378137.0
_FLIGHT_SW_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255  # reported as PX4 v1.14.0 (official)

_SENSORS = (
    mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink2.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink2.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink2.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink2.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
)
_BATTERY_CELLS = 4
_BATTERY_CELL_MV = 4050
_BATTERY_REMAINING = 100  # %: the sim's battery never drains
_HIGHRES_IMU_FIELDS = 0x3F | 0x800
"""HIGHRES_IMU fields_updated: the accelerometer and gyro axes (bits 0-5) and the pressure altitude (bit 11)."""

_CAPABILITIES = (
    mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
)

_MAV_FRAME_LOCAL_NED = 1
_MAV_FRAME_LOCAL_OFFSET_NED = 7
_MAV_FRAME_BODY_NED = 8
_MAV_FRAME_BODY_OFFSET_NED = 9
_MAV_FRAME_BODY_FRD = 12


def _ned(v) -> np.ndarray:
    """ENU <-> NED for a world vector (the map is its own inverse)."""
    return np.array([v[1], v[0], -v[2]], dtype=float)


def _int(x, default: int = 0) -> int:
    """float command parameter -> int; NaN / inf (MAVLink's "unset") -> default."""
    try:
        return int(round(float(x)))
    except (ValueError, OverflowError):
        return default


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _yaw_swap(yaw: float) -> float:
    """ENU yaw <-> NED yaw (pi/2 - yaw, wrapped; its own inverse)."""
    return _wrap(math.pi / 2.0 - yaw)


def _quat_ned_frd(roll: float, pitch: float, yaw_ned: float) -> list[float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw_ned / 2), math.sin(yaw_ned / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


class _PeerWriter:
    """The file object pymavlink's MAVLink.send writes packed frames to."""

    def __init__(self, endpoint: "MavlinkEndpoint"):
        self._ep = endpoint

    def write(self, buf: bytes) -> None:
        self._ep._send_raw(bytes(buf))


_SO_TIMESTAMPNS = 35  # Linux (asm-generic); not exported by Python's socket module


def _enable_receive_timestamps(sock: socket.socket) -> bool:
    """Ask the kernel to stamp every received datagram (SO_TIMESTAMPNS); False where it cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        return True
    except OSError:
        return False


def _kernel_stamp(ancillary) -> float | None:
    """The SCM_TIMESTAMPNS of one recvmsg (CLOCK_REALTIME seconds), None if absent."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(data) >= 16:
            sec, nsec = struct.unpack("qq", data[:16])
            return sec + nsec * 1e-9
    return None


class MavlinkEndpoint:
    """PX4-SITL-like MAVLink endpoint for one vehicle; see the module docstring.

    :param commander: the vehicle's commander (shared with the sim loop and any other link).
    :param instance: PX4 SITL instance number; picks the default port pair.
    :param link: ``"offboard"`` or ``"gcs"`` (see the module docstring): the default ports and rates.
    :param local_port / remote_port: override the ports (0 as local_port = any free port).
    :param signing: MAVLink 2 signing state (shared by the vehicle's links); None: no signing.
    """

    def __init__(
        self,
        commander: Px4Commander,
        *,
        instance: int = 0,
        link: str = "offboard",
        bind_host: str = "127.0.0.1",
        local_port: int | None = None,
        remote_host: str = "127.0.0.1",
        remote_port: int | None = None,
        system_id: int = 1,
        component_id: int = 1,
        home_lla: tuple[float, float, float] = PX4_SITL_HOME,
        rates: dict[str, float] | None = None,
        max_datagrams_per_poll: int = 200,
        learn_peers: bool = True,
        max_peers: int = 8,
        peer_timeout: float = 10.0,
        logger: logging.Logger | None = None,
        signing: MavlinkSigner | None = None,
    ):
        if link not in LINKS:
            raise ValueError(f"link must be one of {', '.join(LINKS)}, not {link!r}")
        self.commander = commander
        self.instance = int(instance)
        self.link = link
        local_base, link_rates = LINKS[link]
        if local_port is None:
            local_port = local_base + self.instance
        if remote_port is None and link == "gcs":
            remote_port = PX4_GCS_REMOTE_PORT
        elif remote_port is None:
            remote_port = PX4_OFFBOARD_REMOTE_PORT + self.instance if self.instance <= 9 else 14549
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self.home_lla = tuple(float(x) for x in home_lla)
        self.max_datagrams_per_poll = int(max_datagrams_per_poll)
        self.learn_peers = learn_peers
        self.max_peers = max_peers
        self.peer_timeout = peer_timeout
        self._logger = logger or _log
        self._rlog = RateLimitedLog(self._logger)

        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self._sock.bind((bind_host, int(local_port)))
        self._kernel_stamps = _enable_receive_timestamps(self._sock)
        self._rx_wall = 0.0  # arrival (wall clock) of the datagram being handled
        #: wall-clock arrival times of the latest setpoint datagrams: the kernel's receive stamp where the OS gives
        #: one (Linux), so latency measured against them does not include how often the sim polls its socket
        self.setpoint_arrivals: deque[float] = deque(maxlen=64)
        self.local_address = self._sock.getsockname()
        self.remote_address = (remote_host, int(remote_port)) if remote_port else None
        self._peers: dict[tuple[str, int], float] = {}  # learned peers -> last heard (now clock)

        self._tx = mavlink2.MAVLink(_PeerWriter(self), srcSystem=self.system_id, srcComponent=self.component_id)
        self._rx = mavlink2.MAVLink(None, srcSystem=self.system_id, srcComponent=self.component_id)
        self._rx.robust_parsing = True
        self.signing = signing
        if signing is not None:  # the receive side keeps no key: signing.check verifies each frame
            signing.attach(self._tx, SIGNING_LINK_IDS[link])

        rates = dict(link_rates if rates is None else rates)
        self._default_rates = dict(link_rates)
        self._interval: dict[str, float | None] = {
            name: (1.0 / hz if hz and hz > 0 else None) for name, hz in rates.items()
        }
        self._next_due: dict[str, float] = {}
        self._t0: float | None = None
        self._now = 0.0
        self.clock_period = 0.0
        """s the sim clock steps by (the runner sets its control period; see :meth:`clock_stepped`)."""
        self._clock_step: tuple[float, float] | None = None  # (sim time, monotonic time) of the last clock step
        self._state: VehicleState | None = None
        self._previous_velocity: tuple[float, np.ndarray] | None = None  # (sim time, ENU velocity)
        self._acceleration = np.zeros(3)
        """ENU world acceleration, from the velocity change between the last two simulator states."""
        self.gcs_heartbeats: dict[tuple[int, int], float] = {}
        self._statustext_seen = commander.statustext_count  # texts said before this link existed are not sent
        self.stats: dict[str, int] = {
            "datagrams": 0,
            "messages": 0,
            "bad_data": 0,
            "bad_crc": 0,
            "unknown": 0,
            "ignored": 0,
            "wrong_target": 0,
            "other_component": 0,
            "flood_dropped": 0,
            "commands": 0,
            "setpoints": 0,
            "setpoints_bad_frame": 0,
            "sent": 0,
            "send_errors": 0,
            "gcs_heartbeats": 0,
            "signing_unsigned": 0,
            "signing_bad_signature": 0,
            "signing_replayed": 0,
            "setup_signing": 0,
        }
        self._stream_senders = {
            "HEARTBEAT": self._send_heartbeat,
            "ATTITUDE": self._send_attitude,
            "ATTITUDE_QUATERNION": self._send_attitude_quaternion,
            "LOCAL_POSITION_NED": self._send_local_position,
            "GLOBAL_POSITION_INT": self._send_global_position,
            "SYS_STATUS": self._send_sys_status,
            "EXTENDED_SYS_STATE": self._send_extended_sys_state,
            "HOME_POSITION": self._send_home_position,
            "AUTOPILOT_VERSION": self._send_autopilot_version,
            "BATTERY_STATUS": self._send_battery_status,
            "POSITION_TARGET_LOCAL_NED": self._send_position_target,
            "ATTITUDE_TARGET": self._send_attitude_target,
            "HIGHRES_IMU": self._send_highres_imu,
        }
        self._logger.info(
            "MAVLink %s link (sys %d) on udp %s:%d -> %s",
            link,
            self.system_id,
            *self.local_address,
            self.remote_address,
        )

    # ------------------------------------------------------------------ public

    def clock_stepped(self, now: float) -> None:
        """The sim clock has just moved on to ``now``. TIMESYNC answers then add the wall time since, up to one
        ``clock_period``, so that a client's offset estimate sees a clock that runs on between steps, as PX4's does,
        while the stamps of the telemetry stay the step times."""
        self._clock_step = (now, time.monotonic())

    def _timesync_ns(self, now: float) -> int:
        within_step = 0.0
        if self._clock_step is not None and self._clock_step[0] == now:
            within_step = min(max(0.0, time.monotonic() - self._clock_step[1]), self.clock_period)
        return int(round((max(0.0, now - (self._t0 or 0.0)) + within_step) * 1e9))

    def poll(self, now: float, vehicle_state: VehicleState) -> int:
        """Handle everything that arrived, then send the due telemetry. Returns messages handled."""
        if self._t0 is None:
            self._t0 = now
        self._now = now
        self._state = vehicle_state
        self._track_acceleration(vehicle_state)
        handled = self._receive(now)
        self._expire_peers(now)
        self._send_statustext()
        self._send_streams(now)
        return handled

    def wait_readable(self, timeout: float) -> bool:
        """Block until a datagram is waiting (or ``timeout`` s pass): lets a lockstep sim sleep, not spin."""
        import select

        return bool(select.select([self._sock], [], [], max(0.0, timeout))[0])

    def close(self) -> None:
        try:
            self._sock.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def peers(self) -> list[tuple[str, int]]:
        out = [self.remote_address] if self.remote_address else []
        out += [p for p in self._peers if p not in out]
        return out

    def set_message_rate(self, name: str, hz: float | None) -> None:
        """Set a stream rate (Hz); None / 0 stops it."""
        self._interval[name] = 1.0 / hz if hz and hz > 0 else None
        self._next_due.pop(name, None)

    # ------------------------------------------------------------------ receive

    def _receive(self, now: float) -> int:
        handled = 0
        n = 0
        while True:
            try:
                if self._kernel_stamps:
                    data, ancillary, _flags, addr = self._sock.recvmsg(65535, 64)
                    self._rx_wall = _kernel_stamp(ancillary) or time.time()
                else:
                    data, addr = self._sock.recvfrom(65535)
                    self._rx_wall = time.time()
            except BlockingIOError:
                break
            except OSError as exc:  # ICMP errors surfaced on some platforms; never fatal
                if exc.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                self._rlog(logging.WARNING, "recv_err", "MAVLink receive error: %s", exc)
                break
            n += 1
            if n > self.max_datagrams_per_poll:
                self.stats["flood_dropped"] += 1
                if n > 4 * self.max_datagrams_per_poll:
                    self._rlog(logging.WARNING, "flood", "MAVLink flood: dropping datagrams (%d this poll)", n)
                    break
                continue
            self.stats["datagrams"] += 1
            handled += self._handle_datagram(data, addr, now)
        if n > self.max_datagrams_per_poll:
            self._rlog(
                logging.WARNING,
                "flood",
                "MAVLink flood: %d datagrams in one poll, %d dropped",
                n,
                n - self.max_datagrams_per_poll,
            )
        return handled

    def _handle_datagram(self, data: bytes, addr, now: float) -> int:
        try:
            msgs = parse_datagram(self._rx, data)
        except Exception as exc:  # pymavlink raises on some malformed input even in robust mode
            msgs = []
            self.stats["bad_data"] += 1
            self._rlog(logging.WARNING, "bad_data", "MAVLink datagram from %s dropped: %s", addr, exc)
        good = 0
        for msg in msgs:
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                reason = str(getattr(msg, "reason", ""))
                key = "bad_crc" if "CRC" in reason else "bad_data"
                self.stats[key] += 1
                self._rlog(logging.WARNING, key, "MAVLink data from %s dropped (%s)", addr, reason)
                continue
            if msg.get_srcSystem() == self.system_id and msg.get_srcComponent() == self.component_id:
                self.stats["ignored"] += 1  # our own echo
                continue
            signing = self.signing is not None and self.signing.active
            if signing:
                refused = self.signing.check(msg.get_msgbuf(), f"{addr[0]}:{addr[1]}")
                if refused:
                    self.stats["signing_" + refused] += 1
                    continue
            good += 1
            if not signing or msg.get_header().incompat_flags & mavlink2.MAVLINK_IFLAG_SIGNED:
                self._learn_peer(addr, now)
            self.stats["messages"] += 1
            try:
                self._dispatch(msg, mtype, now)
            except Exception as exc:  # a handler bug must not kill the sim loop
                self.stats["bad_data"] += 1
                self._rlog(logging.ERROR, "handler:" + mtype, "error handling %s: %s", mtype, exc)
        return good

    def _learn_peer(self, addr, now: float) -> None:
        if not self.learn_peers or addr == self.remote_address:
            return
        if addr not in self._peers and len(self._peers) >= self.max_peers:
            oldest = min(self._peers, key=self._peers.get)
            del self._peers[oldest]
        if addr not in self._peers:
            self._logger.info("MAVLink partner %s:%d", *addr)
        self._peers[addr] = now

    def _expire_peers(self, now: float) -> None:
        for addr, seen in list(self._peers.items()):
            if now - seen > self.peer_timeout or now < seen - 1.0:
                del self._peers[addr]

    def _for_us(self, msg, sys_field: str = "target_system", comp_field: str | None = "target_component") -> bool:
        tsys = int(getattr(msg, sys_field, 0))
        if tsys not in (0, self.system_id):
            self.stats["wrong_target"] += 1
            self._rlog(
                logging.WARNING,
                "wrong_target",
                "%s for system %d dropped (we are %d)",
                msg.get_type(),
                tsys,
                self.system_id,
            )
            return False
        if comp_field is not None:
            tcomp = int(getattr(msg, comp_field, 0))
            if tcomp not in (0, self.component_id):
                self.stats["other_component"] += 1
                return False
        return True

    def _dispatch(self, msg, mtype: str, now: float) -> None:
        if mtype == "HEARTBEAT":
            if msg.autopilot == mavlink2.MAV_AUTOPILOT_INVALID or msg.type == mavlink2.MAV_TYPE_GCS:
                self.stats["gcs_heartbeats"] += 1
                self.gcs_heartbeats[(msg.get_srcSystem(), msg.get_srcComponent())] = now
        elif mtype in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_us(msg):
                try:
                    self._handle_command(msg, mtype, now)
                except Exception as exc:  # still answer: every COMMAND_LONG gets its COMMAND_ACK
                    self._rlog(logging.ERROR, "cmd_err", "command %s failed: %s", msg.command, exc)
                    self._ack(msg, int(msg.command), MAV_RESULT_FAILED)
        elif mtype == "SET_MODE":
            if self._for_us(msg, comp_field=None):
                self._handle_set_mode_msg(msg, now)
        elif mtype == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_us(msg):
                self._handle_position_target(msg, now)
        elif mtype == "SET_ATTITUDE_TARGET":
            if self._for_us(msg):
                self._handle_attitude_target(msg, now)
        elif mtype == "TIMESYNC":
            if msg.tc1 == 0:
                self._tx.timesync_send(self._timesync_ns(now), msg.ts1)
        elif mtype == "PARAM_REQUEST_LIST":
            if self._for_us(msg):
                self._send_all_params()
        elif mtype == "PARAM_REQUEST_READ":
            if self._for_us(msg):
                self._handle_param_read(msg)
        elif mtype == "PARAM_SET":
            if self._for_us(msg):
                self._handle_param_set(msg)
        elif mtype in (
            "MISSION_REQUEST_LIST",
            "MISSION_CLEAR_ALL",
            "MISSION_COUNT",
            "MISSION_REQUEST_INT",
            "MISSION_REQUEST",
        ):
            if self._for_us(msg):
                self._handle_mission(msg, mtype)
        elif mtype == "SETUP_SIGNING":
            if self._for_us(msg):
                self._handle_setup_signing(msg)
        elif mtype.startswith("UNKNOWN"):
            self.stats["unknown"] += 1
            self._rlog(logging.DEBUG, "unknown", "unknown MAVLink message %s ignored", mtype)
        else:
            self.stats["ignored"] += 1

    def _handle_setup_signing(self, msg) -> None:
        """SETUP_SIGNING (no answer exists in MAVLink): the signer decides (docs/design.md section 10)."""
        self.stats["setup_signing"] += 1
        if self.signing is None:
            self._rlog(logging.WARNING, "setup_signing", "SETUP_SIGNING ignored: this link has no signing key file")
            return
        done, what = self.signing.setup_signing(
            bytes(msg.secret_key), int(msg.initial_timestamp), armed=self.commander.armed
        )
        if done:
            self._logger.warning("%s (from sys %d comp %d)", what, msg.get_srcSystem(), msg.get_srcComponent())
        else:
            self._rlog(logging.WARNING, "setup_signing", "%s (from sys %d)", what, msg.get_srcSystem())

    # ------------------------------------------------------------------ commands

    def _ack(self, msg, command: int, result: int) -> None:
        self._tx.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def _handle_command(self, msg, mtype: str, now: float) -> None:
        self.stats["commands"] += 1
        cmd = int(msg.command)
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if mtype == "COMMAND_INT":
            p += [msg.x, msg.y, msg.z]
        else:
            p += [msg.param5, msg.param6, msg.param7]
        c = self.commander
        send_after: str | None = None
        if cmd == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                result = MAV_RESULT_DENIED
            else:
                result = c.handle_arm(p[0] == 1.0, now, force=_int(p[1]) == FORCE_ARM_DISARM_MAGIC)
        elif cmd == mavlink2.MAV_CMD_DO_SET_MODE:
            if _int(p[0]) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                mode = NavMode.from_main_sub(_int(p[1]), _int(p[2]))
                result = MAV_RESULT_DENIED if mode is None else c.handle_set_mode(mode, now)
            else:
                result = MAV_RESULT_DENIED
        elif cmd == mavlink2.MAV_CMD_NAV_LAND:
            result = c.handle_land(now)
        elif cmd == mavlink2.MAV_CMD_NAV_TAKEOFF:
            alt = float(p[6])
            z = None if not math.isfinite(alt) else c.ground_z + (alt - self.home_lla[2])
            result = c.handle_takeoff(now, z)
        elif cmd == mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = c.handle_set_mode(NavMode.AUTO_RTL, now)
        elif cmd == mavlink2.MAV_CMD_DO_REPOSITION:
            result = self._handle_reposition(msg, mtype, p, now)
        elif cmd == mavlink2.MAV_CMD_REQUEST_MESSAGE:
            name = self._msg_name(_int(p[0], -1))
            if name in self._stream_senders:
                result, send_after = MAV_RESULT_ACCEPTED, name
            else:
                result = MAV_RESULT_UNSUPPORTED
        elif cmd == mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result, send_after = MAV_RESULT_ACCEPTED, "AUTOPILOT_VERSION"
        elif cmd == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = self._msg_name(_int(p[0], -1))
            if name in self._stream_senders and name != "AUTOPILOT_VERSION":
                us = float(p[1])
                if not math.isfinite(us):
                    result = MAV_RESULT_DENIED
                elif us < 0:
                    self.set_message_rate(name, None)
                elif us == 0:
                    self.set_message_rate(name, self._default_rates.get(name))
                else:
                    self.set_message_rate(name, 1e6 / us)
                if math.isfinite(us):
                    result = MAV_RESULT_ACCEPTED
            else:
                result = MAV_RESULT_UNSUPPORTED
        else:
            result = MAV_RESULT_UNSUPPORTED
            self._rlog(logging.INFO, f"cmd{cmd}", "command %d not supported (UNSUPPORTED sent)", cmd)
        self._ack(msg, cmd, result)
        if send_after and self._state is not None:
            self._stream_senders[send_after]()

    def _handle_set_mode_msg(self, msg, now: float) -> None:
        if int(msg.base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = self.commander.handle_set_mode(int(msg.custom_mode), now)
        else:
            result = MAV_RESULT_DENIED
        # PX4 turns SET_MODE into a DO_SET_MODE vehicle command and acknowledges that
        self._ack(msg, mavlink2.MAV_CMD_DO_SET_MODE, result)

    @staticmethod
    def _msg_name(msg_id: int) -> str | None:
        cls = mavlink2.mavlink_map.get(msg_id)
        return cls.msgname if cls is not None else None

    # ------------------------------------------------------------------ setpoints

    def _handle_position_target(self, msg, now: float) -> None:
        self.stats["setpoints"] += 1
        self.setpoint_arrivals.append(self._rx_wall)
        frame = int(msg.coordinate_frame)
        type_mask = int(msg.type_mask)
        st = self._state
        pos_ned = np.array([msg.x, msg.y, msg.z], dtype=float)
        vel_ned = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        acc_ned = np.array([msg.afx, msg.afy, msg.afz], dtype=float)
        yaw_enu_now = float(st.yaw) if st is not None else 0.0
        cur_ned = _ned(st.position) if st is not None else np.zeros(3)
        if frame == _MAV_FRAME_LOCAL_NED:
            pass
        elif frame == _MAV_FRAME_LOCAL_OFFSET_NED:
            pos_ned = cur_ned + pos_ned
        elif frame in (_MAV_FRAME_BODY_NED, _MAV_FRAME_BODY_OFFSET_NED, _MAV_FRAME_BODY_FRD):
            # body vectors (forward, right, down) rotated by the current heading only
            yn = _yaw_swap(yaw_enu_now)
            c, s = math.cos(yn), math.sin(yn)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            vel_ned = rot @ vel_ned
            acc_ned = rot @ acc_ned
            if frame == _MAV_FRAME_BODY_OFFSET_NED:
                pos_ned = cur_ned + rot @ pos_ned
            else:  # PX4 flies no position in a body frame
                type_mask |= 0b111
        else:
            self.stats["setpoints_bad_frame"] += 1
            self._rlog(logging.WARNING, "sp_frame", "SET_POSITION_TARGET_LOCAL_NED in frame %d not supported", frame)
            return
        sp = Setpoint.from_type_mask(
            type_mask,
            position=_ned(pos_ned),
            velocity=_ned(vel_ned),
            acceleration=_ned(acc_ned),
            yaw=_yaw_swap(float(msg.yaw)),
            yaw_rate=-float(msg.yaw_rate),
        )
        self.commander.submit_setpoint(sp, now)

    def _handle_attitude_target(self, msg, now: float) -> None:
        """SET_ATTITUDE_TARGET (NED / FRD) -> an :class:`AttitudeSetpoint` (ENU / FLU). Type mask bits as PX4 reads
        them: 1, 2, 4 ignore the body roll, pitch, yaw rate; 32 takes the thrust from ``thrust_body``; 64 ignores
        the thrust; 128 ignores the attitude."""
        self.stats["setpoints"] += 1
        self.setpoint_arrivals.append(self._rx_wall)
        tm = int(msg.type_mask)
        roll = pitch = yaw = None
        if not tm & 128:
            w, x, y, z = (float(v) for v in msg.q)
            n = math.sqrt(w * w + x * x + y * y + z * z)
            if n > 1e-6 and math.isfinite(n):
                w, x, y, z = w / n, x / n, y / n, z / n
                roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
                pitch = -math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))  # FRD -> FLU
                yaw = _yaw_swap(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
            else:  # no rotation: refused by the commander as non-finite
                roll = pitch = yaw = math.nan
        if tm & 32:
            thrust = -float(msg.thrust_body[2])
        else:
            thrust = None if tm & 64 else float(msg.thrust)
        sp = AttitudeSetpoint(
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            roll_rate=None if tm & 1 else float(msg.body_roll_rate),
            pitch_rate=None if tm & 2 else -float(msg.body_pitch_rate),
            yaw_rate=None if tm & 4 else -float(msg.body_yaw_rate),
            thrust=thrust,
        )
        self.commander.submit_setpoint(sp, now)

    def _handle_reposition(self, msg, mtype: str, p: list, now: float) -> int:
        """MAV_CMD_DO_REPOSITION: latitude, longitude (COMMAND_INT: degrees * 1e7; unset: NaN, INT32_MAX), altitude
        (AMSL; relative to home in a relative-altitude frame of COMMAND_INT), yaw (param4, NED rad; NaN: kept)."""
        lat, lon, alt = (float(v) for v in p[4:7])
        if mtype == "COMMAND_INT":
            lat, lon = (math.nan if int(v) == 0x7FFFFFFF else v * 1e-7 for v in (lat, lon))
            relative = int(msg.frame) in (
                mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            )
        else:
            relative = False
        home = self.commander.home
        if home is None:
            return MAV_RESULT_TEMPORARILY_REJECTED
        lat0, lon0, alt0 = self.home_lla
        target: list[float | None] = [None, None, None]
        if math.isfinite(lat) and math.isfinite(lon):
            target[0] = float(home[0]) + math.radians(lon - lon0) * _EARTH_RADIUS * math.cos(math.radians(lat0))
            target[1] = float(home[1]) + math.radians(lat - lat0) * _EARTH_RADIUS
        if math.isfinite(alt):
            target[2] = float(home[2]) + (alt if relative else alt - alt0)
        yaw = float(p[3])
        return self.commander.handle_reposition(now, tuple(target), _yaw_swap(yaw) if math.isfinite(yaw) else None)

    # ------------------------------------------------------------------ parameters

    def _param_list(self) -> list[tuple[str, float | int]]:
        """(param_id, value) in index order: PX4's names first, deltanav's own (``DN_``) after them."""
        prm = self.commander.params
        return [(pid, getattr(prm, name)) for pid, name in prm.param_ids()]

    def _send_param(self, index: int) -> None:
        plist = self._param_list()
        name, value = plist[index]
        if isinstance(value, bool) or isinstance(value, int):
            # PX4 encodes INT32 bytewise into the float field
            fval = struct.unpack("<f", struct.pack("<i", int(value)))[0]
            ptype = mavlink2.MAV_PARAM_TYPE_INT32
        else:
            fval, ptype = float(value), mavlink2.MAV_PARAM_TYPE_REAL32
        self._tx.param_value_send(name.encode()[:16], fval, ptype, len(plist), index)

    def _send_all_params(self) -> None:
        for i in range(len(self._param_list())):
            self._send_param(i)

    @staticmethod
    def _param_name(raw) -> str:
        if isinstance(raw, (bytes, bytearray)):
            raw = raw.decode("ascii", "ignore")
        return str(raw).split("\x00", 1)[0]

    def _handle_param_read(self, msg) -> None:
        names = [n for n, _ in self._param_list()]
        idx = int(msg.param_index)
        if idx < 0:
            name = self._param_name(msg.param_id)
            if name not in names:
                return
            idx = names.index(name)
        if 0 <= idx < len(names):
            self._send_param(idx)

    def _handle_param_set(self, msg) -> None:
        name = self._param_name(msg.param_id)
        names = [n for n, _ in self._param_list()]
        if name not in names:
            self._rlog(logging.INFO, "param_unknown", "PARAM_SET for unknown parameter %r ignored", name)
            return
        prm = self.commander.params
        field = dict(prm.param_ids())[name]
        old = getattr(prm, field)
        if isinstance(old, int) and not isinstance(old, bool):
            if int(msg.param_type) in (mavlink2.MAV_PARAM_TYPE_INT32, mavlink2.MAV_PARAM_TYPE_UINT32):
                new = struct.unpack("<i", struct.pack("<f", float(msg.param_value)))[0]
            else:
                new = int(round(msg.param_value))
        else:
            new = float(msg.param_value)
            if not math.isfinite(new):
                self._rlog(logging.WARNING, "param_nan", "PARAM_SET %s to a non-finite value ignored", name)
                self._send_param(names.index(name))
                return
        setattr(prm, field, new)
        self._logger.info("parameter %s: %s -> %s", name, old, new)
        self._send_param(names.index(name))

    # ------------------------------------------------------------------ mission

    def _handle_mission(self, msg, mtype: str) -> None:
        """The mission protocol as PX4 answers it with no mission, fence or rally points stored: a download
        is a count of 0, clearing succeeds; the sim flies no missions, so an upload of items is refused."""
        to = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = int(getattr(msg, "mission_type", mavlink2.MAV_MISSION_TYPE_MISSION))
        if mtype == "MISSION_REQUEST_LIST":
            self._tx.mission_count_send(*to, 0, kind)
            return
        if mtype == "MISSION_CLEAR_ALL" or (mtype == "MISSION_COUNT" and int(msg.count) == 0):
            result = mavlink2.MAV_MISSION_ACCEPTED
        elif mtype == "MISSION_COUNT":
            result = mavlink2.MAV_MISSION_UNSUPPORTED
            self._rlog(
                logging.INFO, "mission_upload", "mission upload of %d items refused (no missions here)", int(msg.count)
            )
        else:  # an item of a mission that has none
            result = mavlink2.MAV_MISSION_INVALID_SEQUENCE
        self._tx.mission_ack_send(*to, result, kind)

    # ------------------------------------------------------------------ send

    def _send_raw(self, buf: bytes) -> None:
        for addr in self.peers:
            try:
                self._sock.sendto(buf, addr)
                self.stats["sent"] += 1
            except OSError as exc:
                self.stats["send_errors"] += 1
                if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.EWOULDBLOCK):
                    self._rlog(logging.WARNING, "send_err", "MAVLink send to %s failed: %s", addr, exc)

    def _time_since_boot(self, units_per_s: float) -> int:
        # rounded, not truncated: the sim's time is a multiple of dt (16.15 s is 16.149999... in binary), and a
        # pose stamped 1 ms before its own step would not pair with that step's scan in lockstep
        return int(round(max(0.0, self._now - (self._t0 or 0.0)) * units_per_s))

    def _time_boot_ms(self) -> int:
        return self._time_since_boot(1e3) & 0xFFFFFFFF

    def _send_streams(self, now: float) -> None:
        if self._state is None:
            return
        for name, interval in self._interval.items():
            if interval is None or name not in self._stream_senders:
                continue
            due = self._next_due.get(name)
            if due is None or now >= due or now < due - 2.0 * interval:  # also re-arm if the clock jumped back
                self._stream_senders[name]()
                on_time = due is not None and 0.0 <= now - due <= interval
                self._next_due[name] = (due if on_time else now) + interval

    def _send_statustext(self) -> None:
        """The commander's texts this link has not sent yet: every link sends each one, as PX4's do."""
        c = self.commander
        new = c.statustext_count - self._statustext_seen
        self._statustext_seen = c.statustext_count
        if new <= 0:
            return
        for sev, text in list(c.statustext)[-new:]:
            self._tx.statustext_send(sev, text.encode("ascii", "replace")[:50])

    def _send_heartbeat(self) -> None:
        c = self.commander
        self._tx.heartbeat_send(
            mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, c.base_mode, c.custom_mode, c.system_status
        )

    def _att(self):
        st = self._state
        roll, pitch, yaw = float(st.roll), -float(st.pitch), _yaw_swap(float(st.yaw))
        w = np.asarray(st.angular_velocity, dtype=float)
        return roll, pitch, yaw, float(w[0]), -float(w[1]), -float(w[2])

    def _send_attitude(self) -> None:
        self._tx.attitude_send(self._time_boot_ms(), *self._att())

    def _send_attitude_quaternion(self) -> None:
        roll, pitch, yaw, p, q, r = self._att()
        self._tx.attitude_quaternion_send(self._time_boot_ms(), *_quat_ned_frd(roll, pitch, yaw), p, q, r)

    def _send_local_position(self) -> None:
        st = self._state
        pn, vn = _ned(st.position), _ned(st.velocity)
        self._tx.local_position_ned_send(self._time_boot_ms(), *pn.tolist(), *vn.tolist())

    def _lla(self, pos_enu) -> tuple[float, float, float]:
        home = self.commander.home if self.commander.home is not None else np.zeros(3)
        lat0, lon0, alt0 = self.home_lla
        d_n, d_e = float(pos_enu[1] - home[1]), float(pos_enu[0] - home[0])
        lat = lat0 + math.degrees(d_n / _EARTH_RADIUS)
        lon = lon0 + math.degrees(d_e / (_EARTH_RADIUS * math.cos(math.radians(lat0))))
        return lat, lon, alt0 + float(pos_enu[2] - home[2])

    def _send_global_position(self) -> None:
        st = self._state
        lat, lon, alt = self._lla(st.position)
        vn = _ned(st.velocity)
        hdg = int(round(math.degrees(_yaw_swap(float(st.yaw))) % 360.0 * 100)) % 36000
        rel = float(st.position[2] - (self.commander.home[2] if self.commander.home is not None else 0.0))
        self._tx.global_position_int_send(
            self._time_boot_ms(),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            int(round(rel * 1000)),
            *[int(round(x * 100)) for x in vn],
            hdg,
        )

    def _send_home_position(self) -> None:
        home = self.commander.home
        if home is None:
            return
        lat, lon, alt = self._lla(home)
        hn = _ned(home)
        self._tx.home_position_send(
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            *hn.tolist(),
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            self._time_since_boot(1e6),
        )

    def _send_sys_status(self) -> None:
        self._tx.sys_status_send(
            _SENSORS,
            _SENSORS,
            _SENSORS,
            100,
            _BATTERY_CELLS * _BATTERY_CELL_MV,
            -1,
            _BATTERY_REMAINING,
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def _send_battery_status(self) -> None:
        cells = [_BATTERY_CELL_MV] * _BATTERY_CELLS + [0xFFFF] * (10 - _BATTERY_CELLS)
        self._tx.battery_status_send(
            0,
            mavlink2.MAV_BATTERY_FUNCTION_ALL,
            mavlink2.MAV_BATTERY_TYPE_LIPO,
            0x7FFF,
            cells,
            -1,
            -1,
            -1,
            _BATTERY_REMAINING,
            charge_state=mavlink2.MAV_BATTERY_CHARGE_STATE_OK,
        )

    def _send_position_target(self) -> None:
        """The offboard position/velocity setpoint the commander holds, in NED as PX4 reports its local setpoint
        (an unused field NaN and flagged in the type mask). Nothing before the first one, or while the last one is
        an attitude setpoint."""
        sp = self.commander.last_setpoint
        if not isinstance(sp, Setpoint):
            return
        mask, fields = 0, []
        for bit, vec, axes in ((1, sp.position, sp.position_axes), (8, sp.velocity, sp.velocity_axes)):
            if vec is None:
                mask |= 7 * bit
                fields += [math.nan] * 3
            else:  # the axes as Setpoint.from_type_mask read them from the mask
                mask |= sum(bit << i for i, used in enumerate(axes) if not used)
                fields += _ned(vec).tolist()
        if sp.acceleration is None:
            mask |= 7 << 6
            fields += [math.nan] * 3
        else:
            fields += _ned(sp.acceleration).tolist()
        yaw = _yaw_swap(float(sp.yaw)) if sp.yaw is not None else math.nan
        yaw_rate = -float(sp.yaw_rate) if sp.yaw_rate is not None else math.nan
        mask |= (1024 if sp.yaw is None else 0) | (2048 if sp.yaw_rate is None else 0)
        self._tx.position_target_local_ned_send(
            self._time_boot_ms(), _MAV_FRAME_LOCAL_NED, mask, *fields, yaw, yaw_rate
        )

    def _send_attitude_target(self) -> None:
        """The offboard attitude or body-rate setpoint the commander holds (NED / FRD, type mask bits as
        SET_ATTITUDE_TARGET's). Nothing while the last setpoint is a position/velocity one: the emulated
        vehicle has no attitude controller whose setpoint could be reported then."""
        sp = self.commander.last_setpoint
        if not isinstance(sp, AttitudeSetpoint):
            return
        mask = 0
        if sp.roll is None or sp.pitch is None or sp.yaw is None:
            mask |= 128
            q = [1.0, 0.0, 0.0, 0.0]
        else:
            q = _quat_ned_frd(float(sp.roll), -float(sp.pitch), _yaw_swap(float(sp.yaw)))
        rates = []
        for bit, rate, sign in ((1, sp.roll_rate, 1.0), (2, sp.pitch_rate, -1.0), (4, sp.yaw_rate, -1.0)):
            if rate is None:
                mask |= bit
                rates.append(0.0)
            else:
                rates.append(sign * float(rate))
        thrust = 0.0 if sp.thrust is None else float(sp.thrust)
        self._tx.attitude_target_send(self._time_boot_ms(), mask, q, *rates, thrust)

    def _track_acceleration(self, st: VehicleState) -> None:
        t = float(st.time)
        if self._previous_velocity is not None:
            t_prev, v_prev = self._previous_velocity
            if t == t_prev:
                return
            if t > t_prev:
                self._acceleration = (np.asarray(st.velocity, dtype=float) - v_prev) / (t - t_prev)
            else:  # a reset or a clock jumped back: no difference across it
                self._acceleration = np.zeros(3)
        self._previous_velocity = (t, np.array(st.velocity, dtype=float))

    def _send_highres_imu(self) -> None:
        """What an IMU at the vehicle's centre measures, in body FRD: the specific force (acceleration minus
        gravity, so -9.81 m/s^2 on z while hovering level) and the body rates; the barometric altitude is the
        height above home. Magnetometer, pressures and temperature are not simulated (their bits are unset)."""
        st = self._state
        f_enu = self._acceleration + np.array([0.0, 0.0, GRAVITY])
        cr, sr = math.cos(float(st.roll)), math.sin(float(st.roll))
        cp, sp = math.cos(float(st.pitch)), math.sin(float(st.pitch))
        cy, sy = math.cos(float(st.yaw)), math.sin(float(st.yaw))
        # world ENU -> body FLU: the transpose of R = Rz(yaw) Ry(pitch) Rx(roll)
        r = np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
        f_flu = r.T @ f_enu
        _, _, _, p, q, rr = self._att()
        home_z = float(self.commander.home[2]) if self.commander.home is not None else 0.0
        self._tx.highres_imu_send(
            self._time_since_boot(1e6),
            float(f_flu[0]),
            -float(f_flu[1]),
            -float(f_flu[2]),
            p,
            q,
            rr,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            float(st.position[2]) - home_z,
            0.0,
            _HIGHRES_IMU_FIELDS,
        )

    def _send_extended_sys_state(self) -> None:
        self._tx.extended_sys_state_send(mavlink2.MAV_VTOL_STATE_UNDEFINED, self.commander.landed_state)

    def _send_autopilot_version(self) -> None:
        self._tx.autopilot_version_send(
            _CAPABILITIES, _FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1 + self.instance
        )


__all__ = [
    "MavlinkEndpoint",
    "DEFAULT_RATES_HZ",
    "GCS_RATES_HZ",
    "LINKS",
    "PX4_GCS_LOCAL_PORT",
    "PX4_GCS_REMOTE_PORT",
    "PX4_OFFBOARD_LOCAL_PORT",
    "PX4_OFFBOARD_REMOTE_PORT",
    "PX4_SITL_HOME",
]
