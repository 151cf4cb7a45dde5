"""Delta-LiDAR over a live stream of scans and odometry: stamp matching and bad-input handling.

Plain Python (no rclpy), so the node is a thin shell and the rules are unit-tested. The arithmetic itself is
:func:`lidar_delta.registration.clipped_scan_and_delta`, the same function the gymnasium env uses.

Defined behaviour for bad input (docs/design.md section 7), each counted in ``counters``:
- wrong beam count or angle fields: the scan is dropped;
- NaN or negative ranges: those beams are read as "no return" (+inf), the scan is kept;
- a stamp older than or equal to the previous scan's: dropped (out of order);
- a scan stamp that jumps back by more than ``clock_jump_back`` s: the stream restarts (the clock was reset,
  e.g. a replayed bag looped or the sim reset); no delta is formed across the jump;
- a scan waits (up to ``max_wait`` s of wall time) for odometry stamped at or after it, then the pose at the
  scan's stamp is interpolated between the two bracketing poses; if none comes in time the nearest pose within
  ``max_pose_age`` is used, and with none that close the scan is dropped (an SE(2) increment from a stale
  pose would give a silently wrong delta);
- odometry with NaN, or a quaternion whose norm is off by more than 10 %: dropped; a slightly off norm is
  renormalised.

Determinism (replay parity): given the same stamped inputs, the output does not depend on their arrival
times, as long as the odometry stamped at or after a scan arrives within ``max_wait`` (then the pose is
interpolated between the two poses that bracket the scan's stamp, whatever else has arrived), and an episode
reset (:meth:`reset_at`) applies by stamp: to the first scan stamped at or after the reset. Only the
``max_wait`` fallback (odometry late or lost) depends on timing; it is counted in ``counters['pose_timeouts']``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from .registration import ScanGeometry, clipped_scan_and_delta, ego_motion


@dataclass
class DeltaResult:
    stamp: float
    ranges: np.ndarray  # clipped to [range_min, range_max]
    delta: np.ndarray
    ego_motion: np.ndarray  # (dx, dy, dyaw)
    dt: float


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float | None:
    """Yaw of a quaternion, or None if it is not (close to) a unit quaternion."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or abs(n - 1.0) > 0.1:
        return None
    x, y, z, w = x / n, y / n, z / n, w / n
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass
class DeltaStream:
    geometry: ScanGeometry = field(default_factory=ScanGeometry)
    max_pose_age: float = 0.1
    """s: the pose used for a scan must be this close to the scan's stamp."""
    clock_jump_back: float = 1.0
    """s: a scan this much older than the last one means the clock was reset."""
    pose_buffer_s: float = 2.0
    max_jump: float = 1.0
    """m between consecutive scans beyond which the vehicle was moved (an episode reset), not flown."""
    max_wait: float = 0.05
    """s of wall time a scan may wait for the odometry of its own instant."""
    counters: dict = field(
        default_factory=lambda: {
            "scans": 0,
            "published": 0,
            "dropped_beam_count": 0,
            "dropped_angles": 0,
            "invalid_beams": 0,
            "dropped_out_of_order": 0,
            "clock_resets": 0,
            "dropped_no_pose": 0,
            "dropped_bad_odom": 0,
            "poses": 0,
            "teleports": 0,
            "pose_timeouts": 0,
            "episode_resets": 0,
        }
    )

    def __post_init__(self):
        self.validate()
        self._pose_t: list[float] = []
        self._poses: list[np.ndarray] = []
        self._prev: tuple[float, np.ndarray, np.ndarray] | None = None  # (stamp, raw ranges, pose)
        self._pending: list[tuple[float, tuple]] = []  # (wall arrival, scan args)
        self._reset_from: float | None = None  # stamp of an episode reset not yet applied

    def validate(self) -> None:
        """The geometry and the time limits the stream works with (the node's parameters)."""
        g = self.geometry
        if not (isinstance(g.num_beams, int) and g.num_beams > 0):
            raise ValueError(f"num_beams must be a positive integer, got {g.num_beams!r}")
        if not (math.isfinite(g.range_max) and g.range_max > 0):
            raise ValueError(f"range_max must be a finite number > 0, got {g.range_max!r}")
        for name in ("max_pose_age", "clock_jump_back", "pose_buffer_s", "max_jump"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.max_wait) and self.max_wait >= 0):
            raise ValueError(f"max_wait must be a finite number >= 0, got {self.max_wait!r}")

    # ------------------------------------------------------------------------------------------ input
    def add_pose(self, stamp: float, x: float, y: float, qx: float, qy: float, qz: float, qw: float) -> bool:
        yaw = yaw_from_quaternion(qx, qy, qz, qw)
        if yaw is None or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(stamp)):
            self.counters["dropped_bad_odom"] += 1
            return False
        if self._pose_t and stamp < self._pose_t[-1] - self.clock_jump_back:
            self._pose_t.clear()
            self._poses.clear()
        if self._pose_t and stamp <= self._pose_t[-1]:
            return False
        self._pose_t.append(stamp)
        self._poses.append(np.array([x, y, yaw]))
        while self._pose_t and self._pose_t[0] < stamp - self.pose_buffer_s:
            self._pose_t.pop(0)
            self._poses.pop(0)
        self.counters["poses"] += 1
        return True

    def pose_at(self, stamp: float) -> np.ndarray | None:
        """The pose at ``stamp``: interpolated between the bracketing poses, else the nearest within ``max_pose_age``."""
        if not self._pose_t:
            return None
        i = bisect.bisect_left(self._pose_t, stamp)
        if i < len(self._pose_t) and abs(self._pose_t[i] - stamp) < 1e-6:
            return self._poses[i]
        if 0 < i < len(self._pose_t) and self._pose_t[i] - self._pose_t[i - 1] <= 2 * self.max_pose_age:
            t0, t1 = self._pose_t[i - 1], self._pose_t[i]
            a, b = self._poses[i - 1], self._poses[i]
            w = (stamp - t0) / (t1 - t0)
            dyaw = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
            return np.array([a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * dyaw])
        best = min((j for j in (i - 1, i) if 0 <= j < len(self._pose_t)), key=lambda j: abs(self._pose_t[j] - stamp))
        return self._poses[best] if abs(self._pose_t[best] - stamp) <= self.max_pose_age else None

    def check_geometry(self, n: int, angle_min: float, angle_increment: float) -> str | None:
        g = self.geometry
        if n != g.num_beams:
            self.counters["dropped_beam_count"] += 1
            return f"scan has {n} ranges, expected {g.num_beams}"
        if abs(angle_min - g.angle_min) > 1e-3 or abs(angle_increment - g.angle_increment) > 1e-5:
            self.counters["dropped_angles"] += 1
            return (
                f"scan angles (min {angle_min:.4f}, increment {angle_increment:.6f}) differ from the expected "
                f"({g.angle_min:.4f}, {g.angle_increment:.6f})"
            )
        return None

    def submit_scan(self, wall: float, stamp: float, ranges, angle_min: float, angle_increment: float) -> None:
        """Queue a scan until the odometry of its instant is in (see :meth:`ready_results`)."""
        self._pending.append((wall, (stamp, ranges, angle_min, angle_increment)))

    def ready_results(self, wall: float) -> list[tuple[DeltaResult | None, str | None]]:
        """Process the queued scans whose pose is known (odometry at or after their stamp), or that waited
        longer than ``max_wait``; in arrival order."""
        out = []
        newest_pose = self._pose_t[-1] if self._pose_t else -math.inf
        while self._pending:
            arrived, args = self._pending[0]
            if newest_pose < args[0] - 1e-6 and wall - arrived < self.max_wait:
                break
            self._pending.pop(0)
            result, note = self.add_scan(*args)
            if result is not None and newest_pose < args[0] - 1e-6:
                self.counters["pose_timeouts"] += 1
                note = note or (
                    f"no odometry stamped at or after the scan {args[0]:.3f} within {self.max_wait} s: "
                    "pose of the nearest odometry used"
                )
            out.append((result, note))
        return out

    def add_scan(
        self, stamp: float, ranges, angle_min: float, angle_increment: float
    ) -> tuple[DeltaResult | None, str | None]:
        """Process one scan now. Returns (result, note) or (None, reason it was dropped)."""
        self.counters["scans"] += 1
        r = np.asarray(ranges, dtype=np.float64)
        problem = self.check_geometry(len(r), angle_min, angle_increment)
        if problem:
            return None, problem
        if self._prev is not None:
            if stamp < self._prev[0] - self.clock_jump_back:
                self.counters["clock_resets"] += 1
                self._prev = None
            elif stamp <= self._prev[0]:
                self.counters["dropped_out_of_order"] += 1
                return None, f"scan stamp {stamp:.3f} is not after the previous one ({self._prev[0]:.3f})"
        if self._reset_from is not None and stamp >= self._reset_from - 1e-9:
            if self._prev is not None and self._prev[0] < self._reset_from - 1e-9:
                self._prev = None  # the first scan of a new episode: no delta across the reset
                self.counters["episode_resets"] += 1
            self._reset_from = None
        invalid = np.isnan(r) | (r < 0)
        if invalid.any():
            self.counters["invalid_beams"] += int(invalid.sum())
            r = np.where(invalid, np.inf, r)
        pose = self.pose_at(stamp)
        if pose is None:
            self.counters["dropped_no_pose"] += 1
            return None, f"no odometry within {self.max_pose_age}s of the scan stamp {stamp:.3f}"
        if self._prev is not None and np.hypot(*(pose[:2] - self._prev[2][:2])) > self.max_jump:
            self.counters["teleports"] += 1  # a reset moved the vehicle: a new stream, as after a clock reset
            self._prev = None
        if self._prev is None:
            inc, dt, prev_r = np.zeros(3), 0.0, None
        else:
            inc, dt, prev_r = ego_motion(self._prev[2], pose), stamp - self._prev[0], self._prev[1]
        clipped, d = clipped_scan_and_delta(r, prev_r, inc, self.geometry)
        self._prev = (stamp, r, pose)
        self.counters["published"] += 1
        return DeltaResult(stamp, clipped, d, inc, dt), (
            f"{int(invalid.sum())} NaN/negative ranges read as no return" if invalid.any() else None
        )

    def reset(self) -> None:
        self._prev = None

    def reset_at(self, stamp: float) -> None:
        """An episode reset at ``stamp``: the first scan stamped at or after it starts a new stream (no delta
        against a scan stamped before it), whether the reset arrives before or after scans still queued."""
        if not math.isfinite(stamp) or stamp <= 0.0:  # unstamped: reset now
            self.reset()
            return
        self._reset_from = stamp if self._reset_from is None else min(self._reset_from, stamp)
