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
    cx, cy, dist = _previous_returns_moved(previous_ranges, increment, geometry)
    # numpy's arctan2 (SIMD) rounds unlike libm's in ~7 % of inputs: it stays numpy's, so the bins do not move
    bearing = np.arctan2(cy, cx)
    return _bin_nearest(dist, bearing, geometry.angle_min, geometry.angle_increment, geometry.num_beams)


def _previous_returns_moved(previous_ranges, increment, geometry: ScanGeometry):
    r = np.ascontiguousarray(previous_ranges, dtype=np.float64).reshape(-1)
    if r.shape[0] != geometry.num_beams:  # the kernel indexes the beam table with it (no bounds checks)
        raise ValueError(f"scan has {r.shape[0]} ranges, the geometry {geometry.num_beams}")
    cos_b, sin_b = geometry.unit_vectors
    dx, dy, dth = increment
    dx, dy, dth = float(dx), float(dy), float(dth)
    return _move_returns(r, cos_b, sin_b, dx, dy, math.cos(dth), math.sin(dth))


@njit(cache=True)
def _move_returns(r, cos_b, sin_b, dx, dy, c, s):
    """The finite, positive returns as points in the current frame: p' = R(-dth) (p - t); their x, y, range."""
    n = 0
    for i in range(r.shape[0]):
        n += 1 if (np.isfinite(r[i]) and r[i] > 0.0) else 0
    cx, cy, dist = np.empty(n), np.empty(n), np.empty(n)
    j = 0
    for i in range(r.shape[0]):
        if np.isfinite(r[i]) and r[i] > 0.0:
            qx, qy = r[i] * cos_b[i] - dx, r[i] * sin_b[i] - dy
            cx[j], cy[j] = c * qx + s * qy, -s * qx + c * qy
            dist[j] = math.hypot(cx[j], cy[j])
            j += 1
    return cx, cy, dist


@njit(cache=True)
def _bin_nearest(dist, bearing, angle_min, angle_increment, num_beams):
    """Per beam, the nearest of the points whose bearing rounds to it (+inf where none does)."""
    registered = np.full(num_beams, np.inf)
    for j in range(dist.shape[0]):
        b = int(np.rint((bearing[j] - angle_min) / angle_increment)) % num_beams
        if dist[j] < registered[b]:
            registered[b] = dist[j]
    return registered


def clip_ranges(ranges: np.ndarray, range_max: float) -> np.ndarray:
    """Ranges as the network sees them: no return (+inf) -> range_max, too close (-inf) or NaN -> 0."""
    r = np.asarray(ranges, dtype=np.float64)
    return _clip_ranges(np.ascontiguousarray(r).reshape(-1), float(range_max)).reshape(r.shape)


@njit(cache=True)
def _clip_ranges(r, range_max):
    out = np.empty_like(r)
    for i in range(r.shape[0]):
        x = r[i]
        out[i] = 0.0 if (x != x or x < 0.0) else (range_max if x > range_max else x)
    return out


def scan_delta(current_ranges: np.ndarray, previous_ranges: np.ndarray | None, increment: np.ndarray,
               geometry: ScanGeometry) -> np.ndarray:
    """``clip(current) - clip(registered previous)`` in metres; zeros when there is no previous scan."""
    return clipped_scan_and_delta(current_ranges, previous_ranges, increment, geometry)[1]


def clipped_scan_and_delta(current_ranges: np.ndarray, previous_ranges: np.ndarray | None, increment: np.ndarray,
                           geometry: ScanGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(clip(current), scan_delta(...))``: the two halves of a delta observation, the current scan clipped once."""
    cur = clip_ranges(current_ranges, geometry.range_max)
    if previous_ranges is None:
        return cur, np.zeros_like(cur)
    if cur.size != geometry.num_beams:
        raise ValueError(f"scan has {cur.size} ranges, the geometry {geometry.num_beams}")
    cx, cy, dist = _previous_returns_moved(previous_ranges, increment, geometry)
    delta = _delta_to_nearest(cur.reshape(-1), dist, np.arctan2(cy, cx), geometry.angle_min,
                              geometry.angle_increment, geometry.range_max)
    return cur, delta.reshape(cur.shape)


@njit(cache=True)
def _delta_to_nearest(cur_clipped, dist, bearing, angle_min, angle_increment, range_max):
    """``cur_clipped - clip(_bin_nearest(...))`` in one pass, the same operations as the three steps."""
    registered = _bin_nearest(dist, bearing, angle_min, angle_increment, cur_clipped.shape[0])
    return cur_clipped - _clip_ranges(registered, range_max)


def warm_up(geometry: ScanGeometry) -> None:
    """Compile the kernels above, or load them from numba's cache, now: a node calls this before it spins, so
    its first scans are not held up by it (0.1-0.2 s, long enough to miss their odometry)."""
    ranges = np.ones(geometry.num_beams)
    scan_delta(ranges, ranges, np.zeros(3), geometry)
