"""Delta-LiDAR: register the previous scan into the current ego frame (SE(2)) and subtract.

A static world seen from a moving vehicle changes between two scans only because the vehicle moved.
Transforming the previous returns by the odometry increment removes that part, so what is left in
``current - registered_previous`` is, away from occlusion edges, the motion of the obstacles themselves.

Conventions: a pose is (x, y, yaw) in a world frame; a scan's beam i points at
``angle_min + i * angle_increment`` in the sensor frame; ranges follow REP 117 (+inf: no return).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class ScanGeometry:
    """The angular layout shared by both scans."""

    num_beams: int = 360
    angle_min: float = -math.pi
    angle_increment: float = 2.0 * math.pi / 360
    range_max: float = 5.0

    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.num_beams)

    @functools.cached_property
    def unit_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """cos and sin of every beam's bearing (read-only: computed once per geometry, used for every scan)."""
        c, s = np.cos(self.angles()), np.sin(self.angles())
        c.flags.writeable = s.flags.writeable = False
        return c, s


def ego_motion(previous_pose: np.ndarray, current_pose: np.ndarray) -> np.ndarray:
    """The SE(2) increment (dx, dy, dyaw) of the current pose expressed in the previous pose's frame."""
    x0, y0, th0 = (float(v) for v in previous_pose)
    x1, y1, th1 = (float(v) for v in current_pose)
    c, s = math.cos(th0), math.sin(th0)
    dx, dy = x1 - x0, y1 - y0
    dth = (th1 - th0 + math.pi) % (2.0 * math.pi) - math.pi
    return np.array([c * dx + s * dy, -s * dx + c * dy, dth])


def register_previous_scan(previous_ranges: np.ndarray, increment: np.ndarray, geometry: ScanGeometry) -> np.ndarray:
    """Re-express the previous scan's returns in the current sensor frame and re-bin them to beams.

    Each finite return of the previous scan becomes a point, is moved by the inverse of ``increment``,
    and lands in the beam nearest to its new bearing; when several land in one beam the nearest wins
    (it would occlude the others). Beams that receive no point are +inf.
    """
    dist, bearing = _previous_returns_moved(previous_ranges, increment, geometry)
    registered = np.empty(geometry.num_beams)
    _bin_nearest(dist, bearing, geometry.angle_min, geometry.angle_increment, registered)
    return registered


def _beam_ranges(ranges, geometry: ScanGeometry) -> np.ndarray:
    """A scan as the kernels take it: one range per beam of the geometry, flat, its float type kept (the kernels
    widen each range to float64 exactly)."""
    r = ranges if type(ranges) is np.ndarray else np.asarray(ranges, dtype=np.float64)
    r = r.reshape(-1)
    if r.shape[0] != geometry.num_beams:  # the kernels index the beam table with it (no bounds checks)
        raise ValueError(f"scan has {r.shape[0]} ranges, the geometry {geometry.num_beams}")
    return r


def _previous_returns_moved(previous_ranges, increment, geometry: ScanGeometry):
    """The previous scan's finite returns moved into the current frame: their ranges and bearings."""
    r = _beam_ranges(previous_ranges, geometry)
    cos_b, sin_b = geometry.unit_vectors
    dx, dy, dth = (float(v) for v in increment)
    points = np.empty((3, r.shape[0]))  # x, y and range of each moved return
    n = _move_returns(r, cos_b, sin_b, dx, dy, math.cos(dth), math.sin(dth), points)
    # numpy's arctan2 (SIMD) rounds unlike libm's in ~7 % of inputs: it stays numpy's, so the bins do not move
    return points[2, :n], np.arctan2(points[1, :n], points[0, :n])


@njit(cache=True)
def _move_returns(r, cos_b, sin_b, dx, dy, c, s, points):
    """The finite, positive returns as points in the current frame, p' = R(-dth) (p - t), written to the first
    columns of ``points`` (rows x, y, range, in beam order); returns how many. ``r`` may be float32: each range
    is widened to float64 exactly before any arithmetic."""
    j = 0
    for i in range(r.shape[0]):
        ri = np.float64(r[i])
        if np.isfinite(ri) and ri > 0.0:
            qx, qy = ri * cos_b[i] - dx, ri * sin_b[i] - dy
            x, y = c * qx + s * qy, -s * qx + c * qy
            points[0, j], points[1, j], points[2, j] = x, y, math.hypot(x, y)
            j += 1
    return j


@njit(cache=True)
def _bin_nearest(dist, bearing, angle_min, angle_increment, registered):
    """Per beam of ``registered``, the nearest of the points whose bearing rounds to it (+inf where none does)."""
    num_beams = registered.shape[0]
    registered[:] = np.inf
    for j in range(dist.shape[0]):
        b = int(np.rint((bearing[j] - angle_min) / angle_increment)) % num_beams
        if dist[j] < registered[b]:
            registered[b] = dist[j]


def clip_ranges(ranges: np.ndarray, range_max: float) -> np.ndarray:
    """Ranges as the network sees them: no return (+inf) -> range_max, too close (-inf) or NaN -> 0."""
    r = np.asarray(ranges, dtype=np.float64)
    out = np.empty(r.shape)
    _clip_ranges(np.ascontiguousarray(r).reshape(-1), float(range_max), out.reshape(-1))
    return out


@njit(cache=True)
def _clip(x, range_max):
    return 0.0 if (x != x or x < 0.0) else (range_max if x > range_max else x)


@njit(cache=True)
def _clip_ranges(r, range_max, out):
    for i in range(r.shape[0]):
        out[i] = _clip(np.float64(r[i]), range_max)


def scan_delta(
    current_ranges: np.ndarray, previous_ranges: np.ndarray | None, increment: np.ndarray, geometry: ScanGeometry
) -> np.ndarray:
    """``clip(current) - clip(registered previous)`` in metres; zeros when there is no previous scan."""
    return clipped_scan_and_delta(current_ranges, previous_ranges, increment, geometry)[1]


def clipped_scan_and_delta(
    current_ranges: np.ndarray, previous_ranges: np.ndarray | None, increment: np.ndarray, geometry: ScanGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """``(clip(current), scan_delta(...))``: the two halves of a delta observation, the current scan clipped once.
    Both are float64 in metres, whatever the float type of the scans (a LaserScan's float32 widens exactly)."""
    cur = _beam_ranges(current_ranges, geometry)
    out = np.empty((2, cur.shape[0]))  # clipped scan, delta: one allocation for both
    if previous_ranges is None:
        _clip_ranges(cur, geometry.range_max, out[0])
        out[1] = 0.0
    else:
        dist, bearing = _previous_returns_moved(previous_ranges, increment, geometry)
        _clip_and_delta(cur, dist, bearing, geometry.angle_min, geometry.angle_increment, geometry.range_max, out)
    return out[0], out[1]


@njit(cache=True)
def _clip_and_delta(cur, dist, bearing, angle_min, angle_increment, range_max, out):
    """``out[0] = clip(cur)``, ``out[1] = clip(cur) - clip(_bin_nearest(...))``: the three steps in one pass,
    operation for operation."""
    _bin_nearest(dist, bearing, angle_min, angle_increment, out[1])
    for i in range(cur.shape[0]):
        c = _clip(np.float64(cur[i]), range_max)
        out[0, i] = c
        out[1, i] = c - _clip(out[1, i], range_max)


def warm_up(geometry: ScanGeometry) -> None:
    """Compile the kernels above, or load them from numba's cache, now: a node calls this before it spins, so
    its first scans are not held up by it (0.1-0.2 s, long enough to miss their odometry)."""
    ranges = np.ones(geometry.num_beams)
    scan_delta(ranges, ranges, np.zeros(3), geometry)
