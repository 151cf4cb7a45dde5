"""Frame conventions between ROS (ENU world, FLU body) and MAVLink / PX4 (NED world, FRD body).

Plain numpy, no ROS import. Conventions used throughout deltanav:

* World vectors: ENU is (x east, y north, z up); NED is (x north, y east, z down), so
  ``ned = (enu_y, enu_x, -enu_z)``. The map is its own inverse.
* Body vectors: FLU is (forward, left, up); FRD is (forward, right, down): ``frd = (x, -y, -z)``,
  a rotation of pi about the body x axis; also its own inverse.
* Yaw: ``yaw_ned = pi/2 - yaw_enu`` (ENU yaw is counter-clockwise from east, NED yaw is clockwise from
  north), results wrapped to [-pi, pi). Yaw *rate* (about the vertical) flips sign.
* Quaternions are numpy arrays ``(w, x, y, z)`` (MAVLink's order; ROS messages store x, y, z, w: use
  :func:`quat_to_ros` / :func:`quat_from_ros`). A quaternion ``q_A_B`` rotates body-B vectors into world A.
  ``q_enu_flu = T * q_ned_frd * B`` with T the ENU<-NED swap and B the FLU->FRD flip, both constant
  rotations; so an attitude converts with :func:`quat_ned_frd_to_enu_flu` and back.
* Euler angles are Z-Y-X (yaw, pitch, roll) as MAVLink's ATTITUDE and ROS' tf use them. For an attitude,
  ``roll_flu = roll_frd``, ``pitch_flu = -pitch_frd``, ``yaw_enu = pi/2 - yaw_ned``.
"""

from __future__ import annotations

import math

import numpy as np

# Constant rotation matrices (both symmetric and their own inverse).
ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Maps NED vectors to ENU vectors (and ENU to NED)."""
FLU_FRD = np.diag([1.0, -1.0, -1.0])
"""Maps FRD body vectors to FLU body vectors (and back)."""


def wrap_pi(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (float(angle) + math.pi) % (2.0 * math.pi) - math.pi


# ---------------------------------------------------------------- vectors


def enu_to_ned(v) -> np.ndarray:
    """World vector ENU -> NED (works on (..., 3) arrays)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def ned_to_enu(v) -> np.ndarray:
    """World vector NED -> ENU (the same swap)."""
    return enu_to_ned(v)


def flu_to_frd(v) -> np.ndarray:
    """Body vector FLU -> FRD."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


def frd_to_flu(v) -> np.ndarray:
    """Body vector FRD -> FLU (the same flip)."""
    return flu_to_frd(v)


# ---------------------------------------------------------------- yaw


def yaw_enu_to_ned(yaw_enu: float) -> float:
    return wrap_pi(math.pi / 2.0 - yaw_enu)


def yaw_ned_to_enu(yaw_ned: float) -> float:
    return wrap_pi(math.pi / 2.0 - yaw_ned)


def yaw_rate_enu_to_ned(rate: float) -> float:
    return -float(rate)


def yaw_rate_ned_to_enu(rate: float) -> float:
    return -float(rate)


# ---------------------------------------------------------------- quaternions (w, x, y, z)


def quat_normalize(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError("quaternion with zero or non-finite norm")
    return q / n


def quat_multiply(a, b) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = quat_normalize(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(m) -> np.ndarray:
    """Rotation matrix -> unit quaternion (w >= 0)."""
    m = np.asarray(m, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    if q[0] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Z-Y-X Euler angles -> quaternion (w, x, y, z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def quat_to_euler(q) -> tuple[float, float, float]:
    """Quaternion -> Z-Y-X Euler (roll, pitch, yaw); pitch clamped at +-pi/2."""
    w, x, y, z = quat_normalize(q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    sinp = max(-1.0, min(1.0, 2 * (w * y - z * x)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_ned_frd_to_enu_flu(q_ned_frd) -> np.ndarray:
    """Attitude of an FRD body in NED (MAVLink) -> attitude of the FLU body in ENU (ROS)."""
    return matrix_to_quat(ENU_NED @ quat_to_matrix(q_ned_frd) @ FLU_FRD)


def quat_enu_flu_to_ned_frd(q_enu_flu) -> np.ndarray:
    """Attitude of an FLU body in ENU (ROS) -> attitude of the FRD body in NED (MAVLink)."""
    return matrix_to_quat(ENU_NED @ quat_to_matrix(q_enu_flu) @ FLU_FRD)


def euler_ned_frd_to_enu_flu(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """ATTITUDE (NED/FRD) Euler -> ENU/FLU Euler: (roll, -pitch, pi/2 - yaw)."""
    return float(roll), -float(pitch), yaw_ned_to_enu(yaw)


def euler_enu_flu_to_ned_frd(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    return float(roll), -float(pitch), yaw_enu_to_ned(yaw)


def quat_to_ros(q) -> tuple[float, float, float, float]:
    """(w, x, y, z) -> ROS message order (x, y, z, w)."""
    w, x, y, z = (float(c) for c in q)
    return x, y, z, w


def quat_from_ros(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([w, x, y, z], dtype=float)


def rotate_world_to_body(q_world_body, v_world) -> np.ndarray:
    """Express a world vector in the body frame: R^T v."""
    return quat_to_matrix(q_world_body).T @ np.asarray(v_world, dtype=float)


def rotate_body_to_world(q_world_body, v_body) -> np.ndarray:
    return quat_to_matrix(q_world_body) @ np.asarray(v_body, dtype=float)
