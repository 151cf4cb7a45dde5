"""The 360-beam 2D LiDAR: an analytic caster over the world's primitives, and pybullet's as the reference.

Both casters share :class:`LidarConfig` and the same range model (REP 117: ``+inf`` when nothing is
within range_max, ``-inf`` for a return closer than range_min). The scan plane is horizontal at the
vehicle's height with beam 0 along the vehicle's heading: the LiDAR is modelled as yaw-fixed and
roll/pitch-stabilised, so a tilt of the airframe does not sweep the beams into the floor.

The analytic caster exists because pybullet's ``rayTestBatch`` caps one core near 1-2 k scans/s
(learning-notes.md); a test holds it to pybullet's ranges beam by beam on every layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .world import Box, Cylinder, Shape, Sphere


@dataclass(frozen=True)
class LidarConfig:
    """The paper's sensor (section 2.2 and its SDF): 360 samples, 1 degree, 0.06-5 m, 20 Hz."""

    num_beams: int = 360
    range_min: float = 0.06
    range_max: float = 5.0
    noise_std: float = 0.01
    """Gaussian range noise (m) added to every finite return."""
    rate_hz: float = 20.0

    @property
    def angle_min(self) -> float:
        return -math.pi

    @property
    def angle_increment(self) -> float:
        return 2.0 * math.pi / self.num_beams

    def beam_angles(self) -> np.ndarray:
        """Beam bearings in the sensor frame (rad), beam i at angle_min + i * increment."""
        return self.angle_min + self.angle_increment * np.arange(self.num_beams)


def plane_section(shapes: list[Shape], z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cut the shapes with the horizontal plane at height z.

    Returns circles (centres (M, 2), radii (M,)) and oriented rectangles (centres (B, 2),
    half extents (B, 2), yaws (B,)). Shapes the plane misses are left out.
    """
    cc, cr, bc, bh, by = [], [], [], [], []
    for s in shapes:
        if isinstance(s, Cylinder):
            if abs(z - s.center[2]) <= s.height / 2:
                cc.append(s.center[:2])
                cr.append(s.radius)
        elif isinstance(s, Sphere):
            dz = z - s.center[2]
            if abs(dz) < s.radius:
                cc.append(s.center[:2])
                cr.append(math.sqrt(s.radius * s.radius - dz * dz))
        elif isinstance(s, Box):
            if abs(z - s.center[2]) <= s.half_extents[2]:
                bc.append(s.center[:2])
                bh.append(s.half_extents[:2])
                by.append(s.yaw)
    f = np.float64
    return (np.asarray(cc, f).reshape(-1, 2), np.asarray(cr, f), np.asarray(bc, f).reshape(-1, 2),
            np.asarray(bh, f).reshape(-1, 2), np.asarray(by, f))


def cast_analytic(origin_xy: np.ndarray, yaw: float, section, cfg: LidarConfig) -> np.ndarray:
    """Distance to the first primitive along every beam (inf where nothing is hit), vectorised over beams x shapes."""
    return cast_analytic_batch(np.asarray(origin_xy, np.float64)[None, :2], [yaw], [section], cfg)[0]


_FAR = 1e9  # where padding shapes go: any hit on them lies far beyond range_max


def cast_analytic_batch(origins_xy: np.ndarray, yaws, sections: list, cfg: LidarConfig) -> np.ndarray:
    """``cast_analytic`` for K scans at once, (K, N): one scan per env of a worker, so numpy's per-call cost is
    paid once for all K (measured: ~1.15x more env steps/s at K = 8; most of a scan's time is the elementwise work
    over beams x shapes). Sections with fewer shapes are padded with empty ones far away. A scan's result does not
    depend on the others in the batch (a test holds batched steps to single ones)."""
    o = np.asarray(origins_xy, dtype=np.float64).reshape(-1, 2)  # (K, 2)
    k = len(o)
    angles = cfg.beam_angles()[None, :] + np.asarray(yaws, np.float64)[:, None]  # (K, N)
    dx_w, dy_w = np.cos(angles), np.sin(angles)
    best = np.full((k, cfg.num_beams), np.inf)
    sections = [_near(sec, oi, cfg.range_max) for sec, oi in zip(sections, o)]
    m = max(len(sec[1]) for sec in sections)
    b = max(len(sec[4]) for sec in sections)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if m:
            circ_c, circ_r = np.full((k, m, 2), _FAR), np.zeros((k, m))
            for i, sec in enumerate(sections):
                circ_c[i, :len(sec[1])], circ_r[i, :len(sec[1])] = sec[0], sec[1]
            f = o[:, None, :] - circ_c  # (K, M, 2)
            bb = dx_w[:, :, None] * f[:, None, :, 0] + dy_w[:, :, None] * f[:, None, :, 1]  # (K, N, M)
            c = (f[..., 0] * f[..., 0] + f[..., 1] * f[..., 1]) - circ_r ** 2  # (K, M)
            disc = bb * bb - c[:, None, :]
            t = -bb - np.sqrt(disc)
            t = np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)
            best = np.minimum(best, t.min(axis=2))
        if b:
            box_c, box_h, box_yaw = np.full((k, b, 2), _FAR), np.zeros((k, b, 2)), np.zeros((k, b))
            for i, sec in enumerate(sections):
                n = len(sec[4])
                box_c[i, :n], box_h[i, :n], box_yaw[i, :n] = sec[2], sec[3], sec[4]
            cs, sn = np.cos(box_yaw)[:, None, :], np.sin(box_yaw)[:, None, :]  # (K, 1, B)
            rel = o[:, None, :] - box_c  # (K, B, 2)
            ox = cs[:, 0] * rel[..., 0] + sn[:, 0] * rel[..., 1]  # origin in each box's frame, (K, B)
            oy = -sn[:, 0] * rel[..., 0] + cs[:, 0] * rel[..., 1]
            dx = dx_w[:, :, None] * cs + dy_w[:, :, None] * sn  # (K, N, B) directions in each box's frame
            dy = -dx_w[:, :, None] * sn + dy_w[:, :, None] * cs
            hx, hy = box_h[:, None, :, 0], box_h[:, None, :, 1]
            tx1, tx2 = (-hx - ox[:, None, :]) / dx, (hx - ox[:, None, :]) / dx
            ty1, ty2 = (-hy - oy[:, None, :]) / dy, (hy - oy[:, None, :]) / dy
            tmin = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
            tmax = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
            t = np.where((tmax >= tmin) & (tmin >= 0.0), tmin, np.inf)
            best = np.minimum(best, t.min(axis=2))
    return best


def _near(section, origin_xy: np.ndarray, reach: float):
    """The shapes of a section that come within ``reach`` of the origin. The others can only be hit beyond it,
    where the range model reports +inf, so leaving them out changes no return up to range_max (and the cast's
    cost grows with beams x shapes: in a 30 m corridor most shapes are out of a 5 m sensor's reach)."""
    circ_c, circ_r, box_c, box_h, box_yaw = section
    keep_c = np.hypot(circ_c[:, 0] - origin_xy[0], circ_c[:, 1] - origin_xy[1]) - circ_r <= reach
    cs, sn = np.cos(box_yaw), np.sin(box_yaw)
    rx, ry = origin_xy[0] - box_c[:, 0], origin_xy[1] - box_c[:, 1]
    ox, oy = np.abs(cs * rx + sn * ry) - box_h[:, 0], np.abs(-sn * rx + cs * ry) - box_h[:, 1]
    keep_b = np.hypot(np.maximum(ox, 0.0), np.maximum(oy, 0.0)) <= reach  # distance to the rectangle
    return circ_c[keep_c], circ_r[keep_c], box_c[keep_b], box_h[keep_b], box_yaw[keep_b]


def apply_range_model(distances: np.ndarray, cfg: LidarConfig, rng: np.random.Generator | None) -> np.ndarray:
    """Turn true distances into a LaserScan's ranges: noise, clipping and the REP 117 infinities."""
    r = np.asarray(distances, dtype=np.float64).copy()
    hit = r <= cfg.range_max
    if rng is not None and cfg.noise_std > 0.0:
        r[hit] += rng.normal(0.0, cfg.noise_std, size=int(hit.sum()))
        r[hit] = np.clip(r[hit], cfg.range_min, cfg.range_max)
    out = np.where(hit, r, np.inf)
    out[hit & (np.asarray(distances) < cfg.range_min)] = -np.inf
    return out.astype(np.float32)


class AnalyticLidar:
    """The fast caster: the world's primitives cut at the scan plane, rays intersected in closed form.

    The static shapes are cut once per world and height (they are vertical prisms, so the cut only changes
    when the plane leaves one of them); only the movers are cut at every scan.
    """

    def __init__(self, cfg: LidarConfig):
        self.cfg = cfg
        self.set_static([])

    def set_static(self, shapes: list[Shape]) -> None:
        self._static = list(shapes)
        self._static_cache: tuple[float, float, tuple] | None = None  # (z_low, z_high, section) valid in between
        # the heights where some static shape begins or ends: between two of them the cut is the same
        # (spheres change their cut continuously, so they get no cache)
        self._levels = np.unique([lv for s in self._static for lv in _z_extent(s)])
        self._cacheable = not any(isinstance(s, Sphere) for s in self._static)

    def _static_section(self, z: float):
        c = self._static_cache
        if c is not None and c[0] < z < c[1]:
            return c[2]
        section = plane_section(self._static, z)
        if self._cacheable:
            i = int(np.searchsorted(self._levels, z))
            low = self._levels[i - 1] if i > 0 else -math.inf
            high = self._levels[i] if i < len(self._levels) else math.inf
            if low < z < high:  # not exactly on a level, where <= and < decide
                self._static_cache = (float(low), float(high), section)
        return section

    def section(self, moving: list[Shape], z: float):
        """The world cut at the scan plane: the cached static cut plus the movers'."""
        st = self._static_section(z)
        mv = plane_section(moving, z)
        return tuple(np.concatenate([a, b]) for a, b in zip(st, mv))


def _z_extent(s: Shape) -> tuple[float, float]:
    half = s.half_extents[2] if isinstance(s, Box) else s.height / 2 if isinstance(s, Cylinder) else s.radius
    return s.center[2] - half, s.center[2] + half


class PybulletLidar:
    """The reference: pybullet's ``rayTestBatch`` against the bodies of the scene, skipping the vehicle."""

    def __init__(self, cfg: LidarConfig, client: int, exclude_body: int | None = None):
        self.cfg = cfg
        self.client = client
        self.exclude_body = exclude_body

    def distances(self, origin: np.ndarray, yaw: float) -> np.ndarray:
        import pybullet as p

        angles = self.cfg.beam_angles() + yaw
        dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        o = np.asarray(origin, dtype=np.float64)
        frm = np.broadcast_to(o, dirs.shape)
        to = o + dirs * self.cfg.range_max
        hits = p.rayTestBatch(frm.tolist(), to.tolist(), physicsClientId=self.client, collisionFilterMask=1 | 2)
        out = np.full(self.cfg.num_beams, np.inf)
        for i, (body, _link, frac, _pos, _n) in enumerate(hits):
            if body >= 0 and body != self.exclude_body:
                out[i] = frac * self.cfg.range_max
        return out
