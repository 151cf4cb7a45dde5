"""The MAVROS emulation core: one MAVLink link to an FCU, with MAVROS' conventions. No ROS import.

* ``fcu_url`` in MAVROS / libmavconn syntax (:func:`parse_fcu_url`):
  ``udp://[bind_host][:port]@[remote_host][:port][/?ids=sysid,compid]`` (defaults 0.0.0.0:14555 and
  remote 14550; an empty remote host means "whoever talks to us"), ``udp-b://`` / ``udp-pb://`` (broadcast
  remote), ``tcp://[host][:port]`` (client, default localhost:5760), ``tcp-l://[host][:port]`` (server),
  ``serial:///dev/ttyACM0[:baud]`` / ``serial-hwfc://...`` / a bare ``/dev/ttyACM0:921600`` (default baud 57600).
  As libmavconn, UDP replies go to the last address heard from, so ``udp://:14540@127.0.0.1:14557`` talks to
  PX4 SITL (which sends from 14580) or to deltanav's sim endpoint.
* FCU state as MAVROS' sys_status plugin derives it from HEARTBEAT of the target system/component:
  ``connected`` (heartbeat within ``conn_timeout`` = 10 s), ``armed`` (SAFETY_ARMED), ``guided`` (GUIDED_ENABLED),
  ``manual_input`` (MANUAL_INPUT_ENABLED), ``mode`` (PX4 custom mode string, ``CMODE(n)`` if unknown),
  ``system_status``; plus EXTENDED_SYS_STATE.
* Commands: :meth:`FcuLink.arming` (COMMAND_LONG 400, waits for COMMAND_ACK like mavros/cmd/arming: returns
  ``(success, result)``), :meth:`FcuLink.set_mode` (SET_MODE with the PX4 custom mode; returns ``mode_sent``,
  which only means "sent", as in MAVROS).
* Setpoints: :meth:`FcuLink.send_velocity` (setpoint_velocity/cmd_vel: SET_POSITION_TARGET_LOCAL_NED with
  type_mask 1479, ENU->NED, only angular z used, yaw rate sign flipped) and :meth:`FcuLink.send_position_target`
  (setpoint_raw/local: ENU inputs even when the frame says LOCAL_NED; body frames FLU->FRD).
* Telemetry out in ROS conventions: local position / velocity ENU, attitude ENU/FLU quaternion, body-FLU
  angular velocity, and :meth:`FcuLink.odometry` with the twist in base_link (body FLU) as MAVROS does.
* MAVLink 2 signing (``signing_key_file``, bridge_node's ``fcu_signing_key_file``; MAVROS has none, PX4 has it):
  everything sent is signed with the key, and everything heard is checked
  (:class:`uav_common.mavlink_signing.MavlinkSigner`). Nothing is accepted unsigned, the FCU's HEARTBEAT included,
  since it is the vehicle's state here; unsigned, wrongly signed and replayed messages are dropped, counted in
  :attr:`FcuLink.stats` (``signing_unsigned``, ``signing_bad_signature``, ``signing_replayed``) and logged at most
  every 5 s.

* Time sync (``timesync_rate`` > 0): TIMESYNC requests at that rate, as MAVROS's ``time`` plugin in its MAVLINK
  mode, answered ones fed to :attr:`FcuLink.timesync` (:mod:`offboard_bridge.timesync`), whose offset maps FCU
  times onto ``clock_ns``, the caller's clock; the FCU's own TIMESYNC requests are answered on that clock.

A background thread (:meth:`start`) reads the link and sends MAVROS-like heartbeats (1 Hz, type
ONBOARD_CONTROLLER). Callbacks run on that thread. Without :meth:`start`, call :meth:`poll` yourself.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace
from urllib.parse import unquote

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from uav_common.mavlink_datagram import parse_datagram  # noqa: E402
from uav_common.mavlink_signing import MavlinkSigner  # noqa: E402

from . import frames  # noqa: E402
from .timesync import TimesyncEstimator  # noqa: E402

_log = logging.getLogger("offboard_bridge.fcu_link")

MAV_RESULT_FAILED = 4
TYPE_MASK_VELOCITY_YAW_RATE = 1479
FRAME_LOCAL_NED = 1
FRAME_LOCAL_OFFSET_NED = 7
FRAME_BODY_NED = 8
FRAME_BODY_OFFSET_NED = 9

# PX4 custom modes as MAVROS names them: (main, sub) -> name
_PX4_MODES = {
    (1, 0): "MANUAL",
    (2, 0): "ALTCTL",
    (3, 0): "POSCTL",
    (5, 0): "ACRO",
    (6, 0): "OFFBOARD",
    (7, 0): "STABILIZED",
    (8, 0): "RATTITUDE",
    (4, 1): "AUTO.READY",
    (4, 2): "AUTO.TAKEOFF",
    (4, 3): "AUTO.LOITER",
    (4, 4): "AUTO.MISSION",
    (4, 5): "AUTO.RTL",
    (4, 6): "AUTO.LAND",
    (4, 7): "AUTO.RTGS",
    (4, 8): "AUTO.FOLLOW_TARGET",
    (4, 9): "AUTO.PRECLAND",
}
_PX4_MODE_VALUES = {name: (main << 16) | (sub << 24) for (main, sub), name in _PX4_MODES.items()}


def px4_mode_name(custom_mode: int) -> str:
    """PX4 HEARTBEAT custom_mode -> MAVROS mode string."""
    cm = int(custom_mode) & 0xFFFFFFFF
    main, sub = (cm >> 16) & 0xFF, (cm >> 24) & 0xFF
    if main != 4:
        sub = 0
    return _PX4_MODES.get((main, sub), f"CMODE({cm})")


def px4_custom_mode(name: str) -> int | None:
    """MAVROS mode string -> PX4 custom_mode (None if unknown)."""
    return _PX4_MODE_VALUES.get(str(name).strip().upper())


# ------------------------------------------------------------------ fcu_url


@dataclass(frozen=True)
class FcuUrl:
    scheme: str  # udp, udp-b, udp-pb, tcp, tcp-l, serial, serial-hwfc
    bind_host: str = ""
    bind_port: int = 0
    remote_host: str = ""  # udp: "" = learn from the first packet; tcp: server host
    remote_port: int = 0
    device: str = ""
    baudrate: int = 0
    ids: tuple[int, int] | None = None  # ?ids=sysid,compid (our own ids, overriding parameters)
    broadcast: bool = False


def _host_port(text: str, def_host: str, def_port: int) -> tuple[str, int]:
    if ":" not in text:
        return (text or def_host), def_port
    host, port = text.rsplit(":", 1)
    return (host or def_host), int(port)


def parse_fcu_url(url: str) -> FcuUrl:
    """Parse a MAVROS/libmavconn connection URL (see the module docstring). ValueError if invalid."""
    url = str(url).strip()
    if "://" not in url:  # bare serial device path
        dev, baud = _host_port(url, "/dev/ttyACM0", 57600)
        return FcuUrl("serial", device=dev, baudrate=baud)
    proto, rest = url.split("://", 1)
    proto = proto.lower()
    slash = rest.find("/")
    host = rest if slash < 0 else rest[:slash]
    path_query = "" if slash < 0 else rest[slash:]
    path, _, query = path_query.partition("?")
    ids = None
    if query:
        for part in query.split("&"):
            if part.startswith("ids="):
                a, _, b = unquote(part[4:]).partition(",")
                if not b:
                    raise ValueError(f"ids= needs 'sysid,compid' in {url!r}")
                ids = (int(a), int(b))
    try:
        if proto in ("udp", "udp-b", "udp-pb"):
            if "@" not in host:
                raise ValueError("UDP URL should contain @")
            bind, remote = host.split("@", 1)
            bh, bp = _host_port(bind, "0.0.0.0", 14555)
            rh, rp = _host_port(remote, "", 14550)
            bcast = proto != "udp"
            if bcast:
                rh = "255.255.255.255"
            return FcuUrl(proto, bind_host=bh, bind_port=bp, remote_host=rh, remote_port=rp, ids=ids, broadcast=bcast)
        if proto == "tcp":
            h, p = _host_port(host, "localhost", 5760)
            return FcuUrl(proto, remote_host=h, remote_port=p, ids=ids)
        if proto == "tcp-l":
            h, p = _host_port(host, "0.0.0.0", 5760)
            return FcuUrl(proto, bind_host=h, bind_port=p, ids=ids)
        if proto in ("serial", "serial-hwfc"):
            dev, baud = _host_port(path, "/dev/ttyACM0", 57600)
            return FcuUrl(proto, device=dev, baudrate=baud, ids=ids)
    except ValueError as exc:
        raise ValueError(f"bad fcu_url {url!r}: {exc}") from None
    raise ValueError(f"bad fcu_url {url!r}: unknown scheme {proto!r}")


# ------------------------------------------------------------------ transports


class _UdpTransport:
    """libmavconn-like UDP: bound socket, remote = configured, then the last sender."""

    datagram = True

    def __init__(self, url: FcuUrl):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if url.broadcast:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        self.sock.bind((url.bind_host, url.bind_port))
        self.sock.settimeout(0.05)
        self.remote = (url.remote_host, url.remote_port) if url.remote_host else None
        self._permanent_broadcast = url.scheme == "udp-pb"

    def recv(self) -> bytes | None:
        try:
            data, addr = self.sock.recvfrom(65535)
        except (socket.timeout, BlockingIOError):
            return None
        except OSError:
            return None
        if not self._permanent_broadcast:
            self.remote = addr
        return data

    def send(self, buf: bytes) -> None:
        if self.remote is None:
            return
        try:
            self.sock.sendto(buf, self.remote)
        except OSError:
            pass

    def close(self) -> None:
        self.sock.close()


class _MavutilTransport:
    """TCP and serial through pymavlink's mavutil (byte stream)."""

    datagram = False

    def __init__(self, url: FcuUrl):
        from pymavlink import mavutil

        if url.scheme == "tcp":
            self.conn = mavutil.mavlink_connection(f"tcp:{url.remote_host}:{url.remote_port}")
        elif url.scheme == "tcp-l":
            self.conn = mavutil.mavlink_connection(f"tcpin:{url.bind_host}:{url.bind_port}")
        else:
            self.conn = mavutil.mavlink_connection(url.device, baud=url.baudrate)

    def recv(self) -> bytes | None:
        try:
            data = self.conn.recv(4096)
        except OSError:
            data = b""
        if not data:
            time.sleep(0.01)
            return None
        return bytes(data)

    def send(self, buf: bytes) -> None:
        try:
            self.conn.write(buf)
        except OSError:
            pass

    def close(self) -> None:
        self.conn.close()


class _Writer:
    def __init__(self, link: "FcuLink"):
        self._link = link

    def write(self, buf):
        self._link._transport.send(bytes(buf))


# ------------------------------------------------------------------ state records (ENU / FLU)


@dataclass
class FcuState:
    """mavros_msgs/State fields (+ extended state)."""

    connected: bool = False
    armed: bool = False
    guided: bool = False
    manual_input: bool = False
    mode: str = ""
    system_status: int = 0
    landed_state: int = 0
    vtol_state: int = 0
    stamp: float = 0.0


@dataclass
class LocalPosition:
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # ENU m (map frame)
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # ENU m/s
    stamp: float = 0.0


@dataclass
class Attitude:
    orientation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # q ENU<-FLU (w,x,y,z)
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # body FLU rad/s
    stamp: float = 0.0


# ------------------------------------------------------------------ the link


class FcuLink:
    def __init__(
        self,
        fcu_url: str,
        *,
        system_id: int = 1,
        component_id: int = 240,
        target_system_id: int = 1,
        target_component_id: int = 1,
        conn_timeout: float = 10.0,
        heartbeat_rate: float = 1.0,
        command_ack_timeout: float = 5.0,
        logger: logging.Logger | None = None,
        signing_key_file: str = "",
        signing_link_id: int = 0,
        timesync_rate: float = 0.0,
        timesync: dict | None = None,
        clock_ns=time.time_ns,
    ):
        self.url = parse_fcu_url(fcu_url)
        if self.url.ids is not None:
            system_id, component_id = self.url.ids
        self.system_id, self.component_id = int(system_id), int(component_id)
        self.target_system_id, self.target_component_id = int(target_system_id), int(target_component_id)
        self.conn_timeout = float(conn_timeout)
        self.heartbeat_rate = float(heartbeat_rate)
        self.command_ack_timeout = float(command_ack_timeout)
        self.timesync_rate = float(timesync_rate)
        self.timesync = TimesyncEstimator(**(timesync or {}))
        self.clock_ns = clock_ns
        self._logger = logger or _log
        self.signing = (
            MavlinkSigner(signing_key_file, name="fcu_signing_key_file", logger=self._logger)
            if signing_key_file
            else None
        )
        self._transport = _UdpTransport(self.url) if self.url.scheme.startswith("udp") else _MavutilTransport(self.url)
        self._tx = mavlink2.MAVLink(_Writer(self), srcSystem=self.system_id, srcComponent=self.component_id)
        if self.signing is not None:  # the receive side keeps no key: signing.check verifies each frame
            self.signing.attach(self._tx, signing_link_id)
        self._rx = mavlink2.MAVLink(None, srcSystem=self.system_id, srcComponent=self.component_id)
        self._rx.robust_parsing = True
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._acks: deque = deque(maxlen=32)
        self._ack_seq = 0
        self._state = FcuState()
        self._last_hb: float | None = None
        self.local_position: LocalPosition | None = None
        self.attitude: Attitude | None = None
        self.stats = {
            "messages": 0,
            "bad_data": 0,
            "other_system": 0,
            "heartbeats": 0,
            "setpoints_sent": 0,
            "signing_unsigned": 0,
            "signing_bad_signature": 0,
            "signing_replayed": 0,
        }
        self.on_state: list = []  # callbacks(FcuState): every FCU heartbeat and on disconnect
        self.on_local_position: list = []  # callbacks(LocalPosition)
        self.on_attitude: list = []  # callbacks(Attitude)
        self.on_extended_state: list = []  # callbacks(FcuState): every EXTENDED_SYS_STATE
        self.on_message: list = []  # callbacks(pymavlink message): every message of the target system, last
        self.on_timesync: list = []  # callbacks(TimesyncSample): every answered TIMESYNC request
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._next_hb = 0.0
        self._next_timesync = 0.0
        self._have_att_q = False

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> "FcuLink":
        self._thread = threading.Thread(target=self._run, name="fcu-link", daemon=True)
        self._thread.start()
        return self

    def stop_reading(self) -> None:
        """End the reader thread: no callback runs after this returns (sending still works)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def close(self) -> None:
        self.stop_reading()
        self._transport.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.poll()
            except Exception as exc:  # never let the reader die
                self._logger.error("fcu link error: %s", exc)
                time.sleep(0.05)

    def poll(self) -> None:
        """Read what is there (short blocking read), send our heartbeat, check the connection timeout."""
        now = time.monotonic()
        if self.heartbeat_rate > 0 and now >= self._next_hb:
            self._next_hb = now + 1.0 / self.heartbeat_rate
            self._tx.heartbeat_send(
                mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE
            )
        if self.timesync_rate > 0 and now >= self._next_timesync:
            self._next_timesync = now + 1.0 / self.timesync_rate
            self._tx.timesync_send(0, self.clock_ns())
        data = self._transport.recv()
        if data:
            self._parse(data)
        self._check_timeout(time.monotonic())

    # ------------------------------------------------------------------ state

    @property
    def state(self) -> FcuState:
        with self._lock:
            return replace(self._state)

    @property
    def connected(self) -> bool:
        return self.state.connected

    def _await_message(self, left: float) -> None:
        """With ``_cond`` held: let inbound messages in, by polling once when no reader thread runs, else by waiting
        (at most 0.1 s and ``left``) for the reader's notification."""
        if self._thread is None:
            self._cond.release()
            try:
                self.poll()
            finally:
                self._cond.acquire()
        else:
            self._cond.wait(min(left, 0.1))

    def wait_connected(self, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        with self._cond:
            while not self._state.connected:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._await_message(left)
            return True

    def _check_timeout(self, now: float) -> None:
        fire = None
        with self._lock:
            if self._state.connected and self._last_hb is not None and now - self._last_hb > self.conn_timeout:
                self._state.connected = False
                self._state.stamp = now
                self._logger.warning("FCU connection lost (no heartbeat for %.1f s)", self.conn_timeout)
                fire = replace(self._state)
        if fire is not None:
            self._emit(self.on_state, fire)

    def _emit(self, callbacks, value) -> None:
        for cb in list(callbacks):
            try:
                cb(value)
            except Exception as exc:
                self._logger.error("callback error: %s", exc)

    # ------------------------------------------------------------------ receive

    def _parse(self, data: bytes) -> None:
        rx = self._rx
        try:
            msgs = parse_datagram(rx, data) if self._transport.datagram else (rx.parse_buffer(data) or [])
        except Exception:
            self.stats["bad_data"] += 1
            return
        for msg in msgs:
            t = msg.get_type()
            if t == "BAD_DATA" or t.startswith("UNKNOWN"):
                self.stats["bad_data"] += 1
                continue
            if msg.get_srcSystem() != self.target_system_id:
                self.stats["other_system"] += 1
                continue
            if self.signing is not None:
                refused = self.signing.check(msg.get_msgbuf())
                if refused:
                    self.stats["signing_" + refused] += 1
                    continue
            self.stats["messages"] += 1
            self._handle(msg, t)
            if self.on_message:
                self._emit(self.on_message, msg)

    def _handle(self, msg, t: str) -> None:
        now = time.monotonic()
        if t == "HEARTBEAT":
            if msg.get_srcComponent() != self.target_component_id:
                return
            self.stats["heartbeats"] += 1
            with self._cond:
                s = self._state
                was = s.connected
                s.connected = True
                s.armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
                s.guided = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED)
                s.manual_input = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED)
                s.mode = (
                    px4_mode_name(msg.custom_mode)
                    if msg.autopilot == mavlink2.MAV_AUTOPILOT_PX4
                    else f"CMODE({msg.custom_mode})"
                )
                s.system_status = int(msg.system_status)
                s.stamp = now
                self._last_hb = now
                snap = replace(s)
                self._cond.notify_all()
            if not was:
                self._logger.info("FCU connected: sys %d, mode %s", msg.get_srcSystem(), snap.mode)
            self._emit(self.on_state, snap)
        elif t == "EXTENDED_SYS_STATE":
            with self._lock:
                self._state.landed_state = int(msg.landed_state)
                self._state.vtol_state = int(msg.vtol_state)
                snap = replace(self._state)
            self._emit(self.on_extended_state, snap)
        elif t == "COMMAND_ACK":
            with self._cond:
                self._ack_seq += 1
                self._acks.append((self._ack_seq, msg))
                self._cond.notify_all()
        elif t == "LOCAL_POSITION_NED":
            lp = LocalPosition(
                position=frames.ned_to_enu([msg.x, msg.y, msg.z]),
                velocity=frames.ned_to_enu([msg.vx, msg.vy, msg.vz]),
                stamp=msg.time_boot_ms / 1e3,
            )
            with self._lock:
                self.local_position = lp
            self._emit(self.on_local_position, lp)
        elif t == "ATTITUDE_QUATERNION":
            self._have_att_q = True
            q = frames.quat_ned_frd_to_enu_flu(np.array([msg.q1, msg.q2, msg.q3, msg.q4]))
            self._set_attitude(q, [msg.rollspeed, msg.pitchspeed, msg.yawspeed], msg.time_boot_ms)
        elif t == "TIMESYNC":
            self._on_timesync(msg)
        elif t == "ATTITUDE" and not self._have_att_q:
            r, p, y = frames.euler_ned_frd_to_enu_flu(msg.roll, msg.pitch, msg.yaw)
            self._set_attitude(
                frames.quat_from_euler(r, p, y), [msg.rollspeed, msg.pitchspeed, msg.yawspeed], msg.time_boot_ms
            )

    def _on_timesync(self, msg) -> None:
        now_ns = self.clock_ns()
        if msg.tc1 == 0:  # the FCU's request: answer on our clock (PX4 estimates its offset to the companion)
            self._tx.timesync_send(now_ns, msg.ts1)
            return
        if msg.tc1 < 0:
            return
        sample = self.timesync.observe(msg.tc1, msg.ts1, now_ns)
        if sample.reset:
            self._logger.error("time sync: the FCU's clock jumped; the offset estimate starts over")
        elif self.timesync.rtt_warning_due:
            self._logger.warning("time sync: round trip too long for a usable sample (%.1f ms)", sample.rtt_ns / 1e6)
        self._emit(self.on_timesync, sample)

    def _set_attitude(self, q_enu_flu, rates_frd, time_boot_ms) -> None:
        att = Attitude(
            orientation=np.asarray(q_enu_flu, dtype=float),
            angular_velocity=frames.frd_to_flu(rates_frd),
            stamp=time_boot_ms / 1e3,
        )
        with self._lock:
            self.attitude = att
        self._emit(self.on_attitude, att)

    # ------------------------------------------------------------------ telemetry in ROS conventions

    def odometry(self):
        """(position ENU, orientation q ENU<-FLU (w,x,y,z), linear velocity in base_link FLU, angular FLU),
        or None before both local position and attitude arrived. As MAVROS' local_position/odom."""
        with self._lock:
            lp, att = self.local_position, self.attitude
        if lp is None or att is None:
            return None
        v_body = frames.rotate_world_to_body(att.orientation, lp.velocity)
        return lp.position.copy(), att.orientation.copy(), v_body, att.angular_velocity.copy()

    # ------------------------------------------------------------------ commands

    def command_long(
        self, command: int, *params: float, timeout: float | None = None, confirmation: int = 0
    ) -> tuple[bool, int]:
        """Send COMMAND_LONG to the target and wait for its COMMAND_ACK. -> (success, MAV_RESULT);
        (False, MAV_RESULT_FAILED) on timeout."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        timeout = self.command_ack_timeout if timeout is None else timeout
        with self._cond:
            seq0 = self._ack_seq
        self._tx.command_long_send(self.target_system_id, self.target_component_id, int(command), confirmation, *p)
        return self._wait_ack(command, seq0, timeout)

    def command_int(
        self,
        command: int,
        frame: int,
        params=(0.0, 0.0, 0.0, 0.0),
        x: int = 0,
        y: int = 0,
        z: float = 0.0,
        *,
        current: int = 0,
        autocontinue: int = 0,
        timeout: float | None = None,
    ) -> tuple[bool, int]:
        """Send COMMAND_INT (mavros/cmd/command_int) and wait for its COMMAND_ACK, as :meth:`command_long`."""
        p = [float(v) for v in params] + [0.0] * (4 - len(params))
        timeout = self.command_ack_timeout if timeout is None else timeout
        with self._cond:
            seq0 = self._ack_seq
        self._tx.command_int_send(
            self.target_system_id,
            self.target_component_id,
            int(frame),
            int(command),
            int(current),
            int(autocontinue),
            *p[:4],
            int(x),
            int(y),
            float(z),
        )
        return self._wait_ack(command, seq0, timeout)

    def _wait_ack(self, command: int, seq0: int, timeout: float) -> tuple[bool, int]:
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                for seq, a in self._acks:
                    if seq > seq0 and a.command == command:
                        return a.result == mavlink2.MAV_RESULT_ACCEPTED, int(a.result)
                left = end - time.monotonic()
                if left <= 0:
                    self._logger.warning("command %d: no COMMAND_ACK within %.1f s", command, timeout)
                    return False, MAV_RESULT_FAILED
                self._await_message(left)

    def arming(self, value: bool, timeout: float | None = None) -> tuple[bool, int]:
        """mavros/cmd/arming: MAV_CMD_COMPONENT_ARM_DISARM -> (success, result)."""
        return self.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if value else 0.0, timeout=timeout)

    def set_mode(self, custom_mode: str = "", base_mode: int = 0) -> bool:
        """mavros/set_mode: SET_MODE with the PX4 custom mode for ``custom_mode``. Returns mode_sent."""
        cm = 0
        base = int(base_mode)
        if custom_mode:
            value = px4_custom_mode(custom_mode)
            if value is None:
                self._logger.error("SetMode: unknown custom mode %r", custom_mode)
                return False
            cm = value
            base |= mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if self.state.armed:
                base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        self._tx.set_mode_send(self.target_system_id, base, cm)
        return True

    def send_message(self, msg) -> None:
        """Send a pymavlink message object (built with :attr:`mavlink`'s ``*_encode``) from this end's ids."""
        self._tx.send(msg)

    @property
    def mavlink(self):
        """The pymavlink encoder of this link (its ``*_encode`` methods build messages for :meth:`send_message`)."""
        return self._tx

    # ------------------------------------------------------------------ setpoints

    def _time_ms(self) -> int:
        return int(time.monotonic() * 1000) & 0xFFFFFFFF

    def send_velocity(self, linear, angular_z: float = 0.0, frame: int = FRAME_LOCAL_NED) -> None:
        """setpoint_velocity/cmd_vel: ``linear`` ENU (or body FLU if ``frame`` is a body frame), yaw rate ENU.
        Angular x/y do not exist here: MAVROS drops them."""
        lin = np.asarray(linear, dtype=float).reshape(3)
        if frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
            v = frames.flu_to_frd(lin)
        else:
            v = frames.enu_to_ned(lin)
        yr = frames.yaw_rate_enu_to_ned(angular_z)
        self._tx.set_position_target_local_ned_send(
            self._time_ms(),
            self.target_system_id,
            self.target_component_id,
            int(frame),
            TYPE_MASK_VELOCITY_YAW_RATE,
            0.0,
            0.0,
            0.0,
            float(v[0]),
            float(v[1]),
            float(v[2]),
            0.0,
            0.0,
            0.0,
            0.0,
            float(yr),
        )
        self.stats["setpoints_sent"] += 1

    def send_position_target(
        self,
        coordinate_frame: int,
        type_mask: int,
        position=(0, 0, 0),
        velocity=(0, 0, 0),
        acceleration=(0, 0, 0),
        yaw: float = 0.0,
        yaw_rate: float = 0.0,
    ) -> None:
        """setpoint_raw/local (mavros_msgs/PositionTarget): inputs ENU/FLU, converted as MAVROS does."""
        if coordinate_frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
            conv = frames.flu_to_frd
            yaw_out = -float(yaw)
        else:
            conv = frames.enu_to_ned
            yaw_out = frames.yaw_enu_to_ned(yaw) if math.isfinite(yaw) else float(yaw)
        p, v, a = conv(position), conv(velocity), conv(acceleration)
        self._tx.set_position_target_local_ned_send(
            self._time_ms(),
            self.target_system_id,
            self.target_component_id,
            int(coordinate_frame),
            int(type_mask),
            *map(float, p),
            *map(float, v),
            *map(float, a),
            float(yaw_out),
            frames.yaw_rate_enu_to_ned(yaw_rate),
        )
        self.stats["setpoints_sent"] += 1


__all__ = [
    "FcuLink",
    "FcuUrl",
    "FcuState",
    "LocalPosition",
    "Attitude",
    "parse_fcu_url",
    "px4_mode_name",
    "px4_custom_mode",
    "TYPE_MASK_VELOCITY_YAW_RATE",
]
