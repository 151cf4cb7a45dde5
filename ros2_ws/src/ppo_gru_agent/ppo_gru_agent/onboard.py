"""What the onboard policy does between ROS messages: build the observation, run the OFFBOARD handshake.

Plain Python (no rclpy), so ``policy_node`` stays a thin shell and these rules are unit-tested. The
observation is built by :func:`uav_sim.observation.build_observation`, the very function the gymnasium
env uses, from what MAVROS (or our bridge) publishes.

Defined behaviour for bad input (docs/design.md section 7; ``policy_node`` logs each kind, rate-limited):

- odometry with NaN/inf or a quaternion whose norm is off by more than 10 %: dropped
  (:meth:`VehicleOdometry.from_odometry_fields` returns None); the last good odometry is kept, and a scan
  whose stamp is more than ``max_odom_age`` from it gets a hold (zero velocity) instead of an action;
- a scan with the wrong beam count (or a delta of the wrong length): no action, a hold is sent;
- NaN or negative ranges: read as "no return" (+inf), as :mod:`lidar_delta.stream` does, so a raw-scan
  policy and a delta policy see the same scan; +inf -> range_max, -inf -> 0 (REP 117); NaN delta -> 0;
- a scan stamp not after the last one acted on: dropped (:class:`StampGate`); one more than
  ``clock_jump_back`` s older means the clock was reset (a bag looped, the sim restarted): accepted, and the
  gate starts over;
- a clock that jumps back (``/clock`` under ``use_sim_time``): :class:`OffboardHandshake` and
  :class:`Watchdog` rebase their timers instead of waiting for the clock to catch up (so the setpoint
  keep-alive and the OFFBOARD retries never stall);
- ``mavros/state`` silent for ``state_timeout`` s (the bridge died; a live MAVROS publishes on every FCU
  heartbeat, 1 Hz), on the wall clock and on the node's (sim) clock: the FCU link is treated as lost
  (``connected`` false, no OFFBOARD/arming requests, not flying) until a state message comes again;
- an action with NaN/inf from the policy: a hold is sent instead, never a NaN setpoint.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from lidar_delta.registration import clip_ranges
from uav_sim.world import GOAL_SCALE
from uav_sim.observation import ActionLimits, build_observation


def rpy_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def body_to_world(v_body: np.ndarray, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotate a FLU body vector (the MAVROS odometry twist) into the ENU world frame."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    R = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    return R @ np.asarray(v_body, dtype=np.float64)


@dataclass
class VehicleOdometry:
    """Pose and velocity as MAVROS reports them (map -> base_link, twist in base_link)."""

    stamp: float
    position: np.ndarray
    roll: float
    pitch: float
    yaw: float
    velocity: np.ndarray
    """In the world frame (MAVROS gives the twist in base_link)."""

    @classmethod
    def from_odometry_fields(cls, stamp, px, py, pz, qx, qy, qz, qw, vx, vy, vz) -> "VehicleOdometry | None":
        vals = (px, py, pz, qx, qy, qz, qw, vx, vy, vz)
        n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not all(math.isfinite(v) for v in vals) or abs(n - 1.0) > 0.1:
            return None
        r, p, y = rpy_from_quaternion(qx / n, qy / n, qz / n, qw / n)
        return cls(stamp, np.array([px, py, pz]), r, p, y, body_to_world(np.array([vx, vy, vz]), r, p, y))


@dataclass
class ObservationAssembler:
    """Turns (scan, optional delta, odometry, goal) into the policy's observation vector."""

    delta_lidar: bool
    goal_scale: tuple[float, float, float] = GOAL_SCALE
    range_max: float = 5.0
    num_beams: int = 360
    limits: ActionLimits = field(default_factory=ActionLimits)
    invalid_beams: int = 0
    """NaN / negative ranges read as no return so far."""

    def build(self, ranges, delta, odom: VehicleOdometry, goal: np.ndarray) -> np.ndarray:
        r = np.asarray(ranges, dtype=np.float64).reshape(-1)
        if r.shape != (self.num_beams,):
            raise ValueError(f"scan has {r.shape[0]} ranges, the policy expects {self.num_beams}")
        invalid = np.isnan(r) | (r < 0)
        self.invalid_beams += int(invalid.sum())
        r = np.where(invalid, np.inf, r)  # NaN / negative: no return, as lidar_delta.stream reads them
        if self.delta_lidar:
            if delta is None or len(delta) != self.num_beams:
                raise ValueError("this policy needs Delta-LiDAR (scan_delta) with one value per beam")
            delta = np.nan_to_num(np.asarray(delta, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        else:
            delta = None
        return build_observation(
            lidar_clipped=clip_ranges(r, self.range_max),
            delta=delta,
            range_max=self.range_max,
            vehicle=odom,
            goal=goal,
            goal_scale=self.goal_scale,
            limits=self.limits,
        )


@dataclass
class OffboardHandshake:
    """The canonical MAVROS offboard sequence: stream setpoints, then request OFFBOARD, then arm, retrying.

    ``decide(now, connected, mode, armed)`` says which request (if any) to send now. Setpoints must be
    streaming the whole time (the node sends one per observation and from a keep-alive timer), because PX4
    refuses OFFBOARD without a live stream and falls back to position hold when it stops.
    """

    stream_before_request_s: float = 1.0
    """Stream setpoints this long before the first OFFBOARD request (PX4 wants the stream running first)."""
    retry_period_s: float = 2.0
    enabled: bool = True
    _streaming_since: float | None = None
    _last_request: float = -1e9
    requests: dict = field(default_factory=lambda: {"set_mode": 0, "arming": 0})

    def note_setpoint_sent(self, now: float) -> None:
        if self._streaming_since is None or now < self._streaming_since:
            self._streaming_since = now

    def decide(self, now: float, connected: bool, mode: str, armed: bool) -> str | None:
        if now < self._last_request:  # the clock jumped back: keep the retry period, do not wait it out
            self._last_request = now - self.retry_period_s
        if not self.enabled or not connected or self._streaming_since is None:
            return None
        if now - self._streaming_since < self.stream_before_request_s or now - self._last_request < self.retry_period_s:
            return None
        if mode != "OFFBOARD":
            self._last_request = now
            self.requests["set_mode"] += 1
            return "set_mode"
        if not armed:
            self._last_request = now
            self.requests["arming"] += 1
            return "arm"
        return None

    def flying(self, mode: str, armed: bool) -> bool:
        return mode == "OFFBOARD" and armed


@dataclass
class StampGate:
    """Drops observations whose stamp is not after the last accepted one (out of order or repeated); a stamp
    more than ``clock_jump_back`` s older is a clock reset and starts the gate over."""

    clock_jump_back: float = 1.0
    last: float | None = None
    counters: dict = field(default_factory=lambda: {"accepted": 0, "dropped_out_of_order": 0, "clock_resets": 0})

    def accept(self, stamp: float) -> bool:
        if not math.isfinite(stamp):
            self.counters["dropped_out_of_order"] += 1
            return False
        if self.last is not None:
            if stamp < self.last - self.clock_jump_back:
                self.counters["clock_resets"] += 1
            elif stamp <= self.last:
                self.counters["dropped_out_of_order"] += 1
                return False
        self.last = stamp
        self.counters["accepted"] += 1
        return True


@dataclass
class Watchdog:
    """Says whether something that should arrive regularly is overdue; a clock that jumps back rebases it
    (the age is measured from the jump), so nothing waits for the clock to catch up."""

    timeout: float
    last: float | None = None

    def feed(self, now: float) -> None:
        self.last = now

    def age(self, now: float) -> float:
        if self.last is None:
            return math.inf
        if now < self.last:
            self.last = now
        return now - self.last

    def expired(self, now: float) -> bool:
        return self.age(now) > self.timeout


@dataclass
class StampedHistory:
    """Recent values (odometry, vehicle state) by header stamp, so that what the node does for a scan depends
    on the stamps of its inputs and not on the order in which they happened to arrive: a replay of the same
    stamped inputs, at any rate, gives the same answers.

    ``in_force(t)``: the latest value stamped at or before ``t`` (the state the vehicle was in at the scan's
    instant); ``first_from(t)``: the first value stamped at or after ``t`` (the odometry of the scan's
    instant). A stamp more than ``clock_jump_back`` s older than the newest one is a clock reset (a bag
    looped, the sim restarted): the history starts over. If every value is stamped more than ``max_skew`` s
    after ``t``, the publishers' clocks disagree with the scan's and ``in_force`` falls back to the newest
    value (never "no state at all" because of a time base mismatch).
    """

    maxlen: int = 64
    clock_jump_back: float = 1.0
    max_skew: float = 5.0

    def __post_init__(self):
        self._t: list[float] = []
        self._v: list = []

    def __len__(self) -> int:
        return len(self._t)

    def add(self, stamp: float, value) -> None:
        if not math.isfinite(stamp):
            return
        if self._t and stamp < self._t[-1] - self.clock_jump_back:
            self._t.clear()
            self._v.clear()
        i = bisect.bisect_right(self._t, stamp)
        self._t.insert(i, stamp)
        self._v.insert(i, value)
        if len(self._t) > self.maxlen:
            del self._t[0], self._v[0]

    @property
    def newest(self):
        return self._v[-1] if self._v else None

    @property
    def newest_stamp(self) -> float:
        return self._t[-1] if self._t else -math.inf

    def first_from(self, t: float, tol: float = 1e-6):
        i = bisect.bisect_left(self._t, t - tol)
        return self._v[i] if i < len(self._v) else None

    def in_force(self, t: float, tol: float = 1e-6):
        i = bisect.bisect_right(self._t, t + tol)
        if i:
            return self._v[i - 1]
        if self._t and self._t[0] - t > self.max_skew:
            return self._v[-1]
        return None
