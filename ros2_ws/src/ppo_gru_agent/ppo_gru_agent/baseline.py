"""A reactive, hand-written controller: follow the widest safe gap towards the goal. No learning.

It reads the same observation as the learned policies (the LiDAR and goal parts), so it runs wherever they
run, and it is a row of the comparison table: it tells whether learning beats a few lines of geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from uav_sim.world import GOAL_SCALE
from uav_sim.observation import ActionLimits, observation_layout


@dataclass
class FollowTheGapConfig:
    safety_radius: float = 0.75
    """Vehicle radius (0.25) plus margin (m): obstacles are inflated by this much."""
    min_free_distance: float = 0.9
    """A heading whose free distance is shorter than this is not taken (m)."""
    lookahead: float = 3.0
    """Free distance beyond this earns no extra score (m)."""
    goal_weight: float = 1.0
    clearance_weight: float = 0.8
    cruise_speed: float = 1.6
    yaw_gain: float = 1.0
    climb_gain: float = 1.0
    """Vertical speed command per metre of height error (1/s)."""
    goal_scale: tuple[float, float, float] = GOAL_SCALE
    """How the env scales the goal vector (the same in every world); only its direction matters here."""
    range_max: float = 5.0


class FollowTheGapPolicy:
    """Policy protocol: ``reset()``, ``act(obs) -> action in [-1, 1]^4``."""

    name = "baseline"

    def __init__(self, cfg: FollowTheGapConfig | None = None, delta_lidar: bool = False, num_beams: int = 360):
        self.cfg = cfg or FollowTheGapConfig()
        self.env_kwargs = {"delta_lidar": delta_lidar}
        self.layout = observation_layout(delta_lidar, num_beams)
        self.angles = -math.pi + 2.0 * math.pi / num_beams * np.arange(num_beams)
        self.limits = ActionLimits()
        # bearing i vs beam j: the angle between them and its cosine do not change, so they are computed once
        self._diff = np.abs((self.angles[:, None] - self.angles[None, :] + math.pi) % (2 * math.pi) - math.pi)
        self._cos_diff = np.cos(np.minimum(self._diff, math.pi / 2))

    def reset(self) -> None:
        pass

    def _part(self, obs: np.ndarray, name: str) -> np.ndarray:
        i = 0
        for n, size in self.layout:
            if n == name:
                return obs[i : i + size]
            i += size
        raise KeyError(name)

    def free_distance(self, ranges: np.ndarray) -> np.ndarray:
        """For each candidate bearing (the beam angles), how far the inflated vehicle can fly straight."""
        c = self.cfg
        r = np.maximum(ranges, 1e-3)
        near = np.flatnonzero(r < c.range_max - 1e-3)  # only returns within range can block a bearing
        if near.size == 0:
            return np.full(len(r), c.range_max)
        rn = r[near]
        half_width = np.arcsin(np.clip(c.safety_radius / rn, 0.0, 1.0))
        return _free_distance(self._diff, self._cos_diff, near, rn, half_width, c.safety_radius, c.range_max)

    def act(self, obs: np.ndarray) -> np.ndarray:
        c = self.cfg
        obs = np.asarray(obs, dtype=np.float64)
        ranges = self._part(obs, "lidar") * c.range_max
        goal = self._part(obs, "goal") * np.asarray(c.goal_scale)
        yaw = self._part(obs, "attitude")[2] * math.pi
        goal_bearing = math.atan2(goal[1], goal[0])
        goal_dist = math.hypot(goal[0], goal[1])
        free = self.free_distance(ranges)
        ok = free >= min(c.min_free_distance, goal_dist)
        score = (
            c.goal_weight * np.cos(self.angles - goal_bearing)
            + c.clearance_weight * np.minimum(free, c.lookahead) / c.lookahead
        )
        if not ok.any():
            # boxed in: back away from the nearest return
            nearest = self.angles[int(np.argmin(ranges))]
            heading, speed = nearest + math.pi, 0.5
        else:
            best = int(np.argmax(np.where(ok, score, -np.inf)))
            heading = self.angles[best]
            speed = min(c.cruise_speed, 0.8 * free[best], 1.2 * goal_dist + 0.2)
        vx, vy = speed * math.cos(heading), speed * math.sin(heading)
        vz = goal[2] * c.climb_gain  # goal[2] is the goal's height above the vehicle; the action's vz is up
        yaw_rate = -c.yaw_gain * yaw
        a = np.array(
            [
                vx / self.limits.max_speed_xy,
                vy / self.limits.max_speed_xy,
                vz / self.limits.max_speed_z,
                yaw_rate / self.limits.max_yaw_rate,
            ]
        )
        return np.clip(a, -1.0, 1.0).astype(np.float32)


@njit(cache=True)
def _free_distance(diff, cos_diff, near, near_ranges, half_width, safety_radius, range_max):
    """Per bearing i: the nearest stop over the returns j whose inflated disc covers it (|diff| <= half width);
    along bearing i, return j (at range r_j) stops the vehicle about r_j * cos(diff) - safety ahead.

    Compiled, and each return visits only the bearings around its own beam that its half width can reach (the
    beams are evenly spaced; two beams of margin for rounding): in numpy, bearings x returns took 0.6 ms, more
    than an env step, and the guide labels every step."""
    n = diff.shape[0]
    increment = 2.0 * math.pi / n
    out = np.full(n, np.inf)
    for k in range(near.shape[0]):
        j = near[k]
        reach = min(int(half_width[k] / increment) + 2, n // 2)
        for offset in range(-reach, reach + 1):
            i = (j + offset) % n
            if diff[i, j] <= half_width[k]:
                stop = near_ranges[k] * cos_diff[i, j] - safety_radius
                if stop < out[i]:
                    out[i] = stop
    for i in range(n):
        out[i] = min(out[i], range_max)
    return out
