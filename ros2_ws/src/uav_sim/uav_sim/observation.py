"""The policy's observation and action conventions (docs/design.md section 5), shared by the env and policy_node.

Observation (float32), in this order:
  lidar     (360)  ranges clipped to [0, range_max] (+inf -> range_max, -inf/NaN -> 0), divided by range_max
  delta     (360)  Delta-LiDAR (current minus registered previous) / range_max; delta variants only
  velocity    (3)  measured velocity in the level heading frame (x forward, y left, z up) / max_speed_xy
  attitude    (3)  roll, pitch, yaw / pi
  goal        (3)  goal minus position in the level heading frame, each component / its own range, clipped to +-1

Action (in [-1, 1], clipped when outside): ``px4_4`` = [vx, vy, vz, yaw_rate] in the level heading frame,
scaled by the limits below and rotated to ENU before it becomes a setpoint, exactly what a policy node sends
on ``mavros/setpoint_velocity/cmd_vel``; ``paper5`` = [vx, vy, vz, wy, wz] of the paper, whose ``wy`` is
dropped as MAVROS drops angular x/y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

ACTION_LAYOUTS = {"px4_4": 4, "paper5": 5}


@dataclass(frozen=True)
class ActionLimits:
    """Physical meaning of an action of 1.0."""

    max_speed_xy: float = 2.0
    max_speed_z: float = 0.5
    max_yaw_rate: float = 1.0


def observation_layout(delta_lidar: bool, num_beams: int = 360) -> list[tuple[str, int]]:
    layout = [("lidar", num_beams)]
    if delta_lidar:
        layout.append(("delta", num_beams))
    return layout + [("velocity", 3), ("attitude", 3), ("goal", 3)]


OBSERVATION_BOUNDS = {
    "lidar": (0.0, 1.0),
    "delta": (-1.0, 1.0),
    "velocity": (-3.0, 3.0),
    "attitude": (-1.0, 1.0),
    "goal": (-1.0, 1.0),
}


def observation_space(layout: list[tuple[str, int]]):
    from gymnasium import spaces

    low = np.concatenate([np.full(n, OBSERVATION_BOUNDS[name][0]) for name, n in layout]).astype(np.float32)
    high = np.concatenate([np.full(n, OBSERVATION_BOUNDS[name][1]) for name, n in layout]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def heading_frame(vector_world: np.ndarray, yaw: float) -> np.ndarray:
    """Rotate a world ENU vector into the level frame that turns with the vehicle's yaw."""
    x, y, z = (float(v) for v in vector_world)
    return np.array(_heading_frame(x, y, z, float(yaw)))


@njit(cache=True)
def _heading_frame(x: float, y: float, z: float, yaw: float) -> tuple[float, float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x + s * y, -s * x + c * y, z


def build_observation(
    *,
    lidar_clipped: np.ndarray,
    delta: np.ndarray | None,
    range_max: float,
    vehicle,
    goal: np.ndarray,
    goal_scale: tuple[float, float, float],
    limits: ActionLimits = ActionLimits(),
) -> np.ndarray:
    """``vehicle``: its ``position``, ``velocity`` (both in the world frame), ``roll``, ``pitch`` and ``yaw``, as a
    :class:`~uav_sim.setpoints.VehicleState` or the policy node's odometry hold them."""
    lidar = np.asarray(lidar_clipped, dtype=np.float64).reshape(-1)
    delta = _NO_DELTA if delta is None else np.asarray(delta, dtype=np.float64).reshape(-1)
    vectors = [np.asarray(v, dtype=np.float64) for v in (vehicle.velocity, vehicle.position, goal, goal_scale)]
    if any(v.shape != (3,) for v in vectors):  # the kernel has no bounds checks
        raise ValueError(
            f"velocity, position, goal and goal_scale must have 3 values each, got shapes {[v.shape for v in vectors]}"
        )
    roll, pitch, yaw = float(vehicle.roll), float(vehicle.pitch), float(vehicle.yaw)
    out = np.empty(lidar.shape[0] + delta.shape[0] + 9, np.float32)
    _fill_observation(lidar, delta, float(range_max), *vectors, roll, pitch, yaw, float(limits.max_speed_xy), out)
    return out


_NO_DELTA = np.empty(0)


@njit(cache=True)
def _clamp(x: float, lo: float, hi: float) -> float:
    y = lo if lo > x else x  # min(max(x, lo), hi), NaN passing through as it does there
    return hi if hi < y else y


@njit(cache=True)
def _fill_observation(
    lidar, delta, range_max, velocity, position, goal, goal_scale, roll, pitch, yaw, max_speed_xy, out
):
    """The layout above into ``out`` (float32), each value computed in float64 and rounded once. One compiled
    call, because as numpy and Python floats most of the time would be per-call overhead."""
    n, m = lidar.shape[0], delta.shape[0]
    for i in range(n):
        out[i] = lidar[i] / range_max
    for i in range(m):
        out[n + i] = delta[i] / range_max
    vx, vy, vz = _heading_frame(velocity[0], velocity[1], velocity[2], yaw)
    gx, gy, gz = _heading_frame(goal[0] - position[0], goal[1] - position[1], goal[2] - position[2], yaw)
    k = n + m
    out[k], out[k + 1], out[k + 2] = (
        _clamp(vx / max_speed_xy, -3.0, 3.0),
        _clamp(vy / max_speed_xy, -3.0, 3.0),
        _clamp(vz / max_speed_xy, -3.0, 3.0),
    )
    out[k + 3], out[k + 4], out[k + 5] = roll / math.pi, pitch / math.pi, yaw / math.pi
    out[k + 6], out[k + 7], out[k + 8] = (
        _clamp(gx / goal_scale[0], -1.0, 1.0),
        _clamp(gy / goal_scale[1], -1.0, 1.0),
        _clamp(gz / goal_scale[2], -1.0, 1.0),
    )


def action_to_velocity_command(
    action: np.ndarray, yaw: float, layout: str = "px4_4", limits: ActionLimits = ActionLimits()
) -> tuple[np.ndarray, float]:
    """Map a policy action to (ENU world velocity, ENU yaw rate). NaN/inf raise; out-of-range values are clipped."""
    if layout not in ACTION_LAYOUTS:
        raise ValueError(f"unknown action_layout {layout!r}; expected one of {tuple(ACTION_LAYOUTS)}")
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape[0] != ACTION_LAYOUTS[layout]:
        raise ValueError(f"action for layout {layout!r} must have {ACTION_LAYOUTS[layout]} values, got shape {a.shape}")
    values = a.tolist()  # plain floats from here: this runs every step
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"action contains NaN or inf: {values}")
    a = [min(max(x, -1.0), 1.0) for x in values]
    yaw_rate = a[3] if layout == "px4_4" else a[4]  # paper5: a[3] is wy, dropped like MAVROS drops angular x/y
    c, s = math.cos(yaw), math.sin(yaw)
    vx, vy = a[0] * limits.max_speed_xy, a[1] * limits.max_speed_xy
    vel = np.array([c * vx - s * vy, s * vx + c * vy, a[2] * limits.max_speed_z])
    return vel, float(yaw_rate * limits.max_yaw_rate)
