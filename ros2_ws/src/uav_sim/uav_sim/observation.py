"""The policy's observation and action conventions (design.md section 5), shared by the env and policy_node.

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


OBSERVATION_BOUNDS = {"lidar": (0.0, 1.0), "delta": (-1.0, 1.0), "velocity": (-3.0, 3.0), "attitude": (-1.0, 1.0),
                      "goal": (-1.0, 1.0)}


def observation_space(layout: list[tuple[str, int]]):
    from gymnasium import spaces

    low = np.concatenate([np.full(n, OBSERVATION_BOUNDS[name][0]) for name, n in layout]).astype(np.float32)
    high = np.concatenate([np.full(n, OBSERVATION_BOUNDS[name][1]) for name, n in layout]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def heading_frame(vector_world: np.ndarray, yaw: float) -> np.ndarray:
    """Rotate a world ENU vector into the level frame that turns with the vehicle's yaw."""
    return np.array(_heading_frame(*(float(v) for v in vector_world), yaw))


def _heading_frame(x: float, y: float, z: float, yaw: float) -> tuple[float, float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x + s * y, -s * x + c * y, z


def build_observation(*, lidar_clipped: np.ndarray, delta: np.ndarray | None, range_max: float,
                      velocity_world: np.ndarray, roll: float, pitch: float, yaw: float,
                      position: np.ndarray, goal: np.ndarray, goal_scale: tuple[float, float, float],
                      limits: ActionLimits = ActionLimits()) -> np.ndarray:
    lidar = np.asarray(lidar_clipped, dtype=np.float64).reshape(-1)
    delta = None if delta is None else np.asarray(delta, dtype=np.float64).reshape(-1)
    n, m = lidar.shape[0], 0 if delta is None else delta.shape[0]
    out = np.empty(n + m + 9, np.float32)
    np.divide(lidar, range_max, out=out[:n])  # in float64, then rounded to float32
    if delta is not None:
        np.divide(delta, range_max, out=out[n:n + m])
    # the last nine as Python floats: numpy's per-call cost on 3-vectors was a tenth of an env step
    vx, vy, vz = velocity_world
    vel = _heading_frame(float(vx), float(vy), float(vz), yaw)
    (gx, gy, gz), (px, py, pz) = goal, position
    rel = _heading_frame(float(gx) - float(px), float(gy) - float(py), float(gz) - float(pz), yaw)
    s, (kx, ky, kz) = limits.max_speed_xy, goal_scale
    out[n + m:] = (min(max(vel[0] / s, -3.0), 3.0), min(max(vel[1] / s, -3.0), 3.0), min(max(vel[2] / s, -3.0), 3.0),
                   roll / math.pi, pitch / math.pi, yaw / math.pi,
                   min(max(rel[0] / float(kx), -1.0), 1.0), min(max(rel[1] / float(ky), -1.0), 1.0),
                   min(max(rel[2] / float(kz), -1.0), 1.0))
    return out


def action_to_velocity_command(action: np.ndarray, yaw: float, layout: str = "px4_4",
                               limits: ActionLimits = ActionLimits()) -> tuple[np.ndarray, float]:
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
