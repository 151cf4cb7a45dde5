"""The 360-beam 2D LiDAR: an analytic caster over the world's primitives, and pybullet's as the reference.

Both casters share :class:`LidarConfig` and the same range model (REP 117: ``+inf`` when nothing is
within range_max, ``-inf`` for a return closer than range_min). The scan plane is horizontal at the
vehicle's height with beam 0 along the vehicle's heading: the LiDAR is modelled as yaw-fixed and
roll/pitch-stabilised, so a tilt of the airframe does not sweep the beams into the floor.

The analytic caster exists because pybullet's ``rayTestBatch`` caps one core near 1-2 k scans/s
(docs/performance.md); a test holds it to pybullet's ranges beam by beam on every layout.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .world import Box, Shape, Sphere, half_height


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
    round_ = RoundShapes([s for s in shapes if not isinstance(s, Box)])
    centres, radii = np.empty((len(round_.x), 2)), np.empty(len(round_.x))
    n = round_.cut(round_.y, z, centres, radii, 0)
    boxes = [s for s in shapes if isinstance(s, Box) and abs(z - s.center[2]) <= s.half_extents[2]]
    f = np.float64
    return (
        centres[:n],
        radii[:n],
        np.asarray([b.center[:2] for b in boxes], f).reshape(-1, 2),
        np.asarray([b.half_extents[:2] for b in boxes], f).reshape(-1, 2),
        np.asarray([b.yaw for b in boxes], f),
    )


class RoundShapes:
    """Cylinders and spheres as arrays, for cutting them at a height in one compiled call; the movers keep
    these arrays for the whole episode and only pass their current y."""

    def __init__(self, shapes) -> None:
        f = np.float64
        self.x = np.array([s.center[0] for s in shapes], f)
        self.y = np.array([s.center[1] for s in shapes], f)
        self.z = np.array([s.center[2] for s in shapes], f)
        self.radius = np.array([s.radius for s in shapes], f)
        self.half_height = np.array([half_height(s) for s in shapes], f)
        self.is_sphere = np.array([isinstance(s, Sphere) for s in shapes], np.bool_)

    def cut(self, y: np.ndarray, z: float, centres: np.ndarray, radii: np.ndarray, start: int) -> int:
        """Write the circles the plane at height z cuts (with the shapes' centres at ``y``) into rows
        ``start...`` of centres and radii, in shape order; return the row after the last one written."""
        if not (len(y) == len(self.x) and len(radii) >= start + len(self.x) and len(centres) == len(radii)):
            raise ValueError("RoundShapes.cut: one y per shape and room for every circle")  # no bounds checks below
        return _cut_round_shapes(
            self.x,
            np.asarray(y, np.float64),
            self.z,
            self.radius,
            self.half_height,
            self.is_sphere,
            float(z),
            centres,
            radii,
            start,
        )


@njit(cache=True)
def _cut_round_shapes(x, y, zc, radius, half_height, is_sphere, z, centres, radii, start):
    n = start
    for i in range(x.shape[0]):
        dz = z - zc[i]
        if is_sphere[i]:
            if not abs(dz) < radius[i]:
                continue
            r = math.sqrt(radius[i] * radius[i] - dz * dz)
        elif abs(dz) <= half_height[i]:
            r = radius[i]
        else:
            continue
        centres[n, 0], centres[n, 1], radii[n] = x[i], y[i], r
        n += 1
    return n


def cast_analytic(origin_xy: np.ndarray, yaw: float, section, cfg: LidarConfig) -> np.ndarray:
    """Distance to the first primitive along every beam (inf where nothing is hit), vectorised over beams x shapes."""
    ox, oy = (float(v) for v in origin_xy[:2])
    best = np.empty(cfg.num_beams)
    _cast_scan(ox, oy, float(yaw), _beam_angles(cfg), *_section_arrays(section), float(cfg.range_max), best)
    return best


def cast_analytic_batch(origins_xy: np.ndarray, yaws, sections: list, cfg: LidarConfig) -> np.ndarray:
    """``cast_analytic`` for K scans at once, (K, N): one scan per env of a worker. The sections are packed into
    flat arrays (scan k's shapes between ``offsets[k]`` and ``offsets[k + 1]``) for one compiled call; a scan's
    result does not depend on the others in the batch (a test holds batched steps to single ones)."""
    f = np.float64
    origins = np.ascontiguousarray(origins_xy, dtype=f).reshape(-1, 2)  # (K, 2)
    yaws = np.asarray(yaws, f).reshape(-1)
    if not len(origins) == len(yaws) == len(sections):  # the kernel has no bounds checks
        raise ValueError(f"{len(origins)} origins, {len(yaws)} yaws and {len(sections)} sections: one each per scan")
    packed = [_section_arrays(sec) for sec in sections]
    circ_c, circ_r, box_c, box_h, box_yaw = (np.concatenate(parts) for parts in zip(*packed))
    circ_off = np.cumsum([0] + [len(sec[1]) for sec in packed])
    box_off = np.cumsum([0] + [len(sec[4]) for sec in packed])
    best = np.empty((len(origins), cfg.num_beams))
    _cast_batch(
        origins,
        yaws,
        _beam_angles(cfg),
        circ_c,
        circ_r,
        circ_off,
        box_c,
        box_h,
        box_yaw,
        box_off,
        float(cfg.range_max),
        best,
    )
    return best


def _section_arrays(section) -> tuple[np.ndarray, ...]:
    """A section (circle centres and radii, box centres, half extents and yaws) as the kernels take it: float64,
    centres and half extents (M, 2). The analytic lidar's own sections already are, and pass through as they are."""
    circ_c, circ_r, box_c, box_h, box_yaw = section
    if _is_f64(circ_c, 2) and _is_f64(circ_r, 1) and _is_f64(box_c, 2) and _is_f64(box_h, 2) and _is_f64(box_yaw, 1):
        return circ_c, circ_r, box_c, box_h, box_yaw
    f = np.float64
    return (
        np.asarray(circ_c, f).reshape(-1, 2),
        np.asarray(circ_r, f).reshape(-1),
        np.asarray(box_c, f).reshape(-1, 2),
        np.asarray(box_h, f).reshape(-1, 2),
        np.asarray(box_yaw, f).reshape(-1),
    )


def _is_f64(a, ndim: int) -> bool:
    return type(a) is np.ndarray and a.dtype == np.float64 and a.ndim == ndim and (ndim == 1 or a.shape[1] == 2)


@functools.lru_cache(maxsize=8)
def _beam_angles(cfg: LidarConfig) -> np.ndarray:
    a = cfg.beam_angles()  # once per sensor configuration, not per scan
    a.flags.writeable = False
    return a


@njit(cache=True, nogil=True)
def _nan_min(a: float, b: float) -> float:
    # np.minimum's rule: a NaN wins (a ray parallel to a slab through its edge gives 0/0)
    if a != a or b != b:
        return math.nan
    return a if a < b else b


@njit(cache=True, nogil=True)
def _nan_max(a: float, b: float) -> float:
    if a != a or b != b:
        return math.nan
    return a if a > b else b


@njit(cache=True, nogil=True, error_model="numpy")  # x / 0 gives inf or nan, as in numpy
def _cast_scan(ox0, oy0, yaw, beam_angles, circ_c, circ_r, box_c, box_h, box_yaw, reach, best):
    """Per beam n: the nearest hit ``t >= 0`` on the circles and oriented rectangles (``best[n]``, inf when none).
    Shapes farther than ``reach`` from the origin are skipped: they can only be hit beyond range_max, where the
    range model reports +inf anyway, and the cost is beams x shapes.

    The arithmetic is the closed form, operation for operation as numpy evaluated it before this was compiled
    (cos and sin are libm's in both): ray-circle ``t = -b - sqrt(b^2 - c)``, and the slab test in each
    rectangle's frame."""
    num_beams = beam_angles.shape[0]
    dx_w, dy_w = np.empty(num_beams), np.empty(num_beams)
    for n in range(num_beams):
        best[n] = math.inf
        angle = beam_angles[n] + yaw
        dx_w[n], dy_w[n] = math.cos(angle), math.sin(angle)
    for j in range(circ_r.shape[0]):
        fx, fy, r = ox0 - circ_c[j, 0], oy0 - circ_c[j, 1], circ_r[j]
        if math.hypot(fx, fy) - r > reach:
            continue
        c = (fx * fx + fy * fy) - r * r
        for n in range(num_beams):
            b = dx_w[n] * fx + dy_w[n] * fy
            disc = b * b - c
            if disc >= 0.0:
                t = -b - math.sqrt(disc)
                if t >= 0.0 and t < best[n]:
                    best[n] = t
    for j in range(box_yaw.shape[0]):
        cs, sn, hx, hy = math.cos(box_yaw[j]), math.sin(box_yaw[j]), box_h[j, 0], box_h[j, 1]
        rx, ry = ox0 - box_c[j, 0], oy0 - box_c[j, 1]
        ox, oy = cs * rx + sn * ry, -sn * rx + cs * ry  # the origin in the rectangle's frame
        if math.hypot(max(abs(ox) - hx, 0.0), max(abs(oy) - hy, 0.0)) > reach:
            continue
        for n in range(num_beams):
            dx = dx_w[n] * cs + dy_w[n] * sn
            dy = -dx_w[n] * sn + dy_w[n] * cs
            tx1, tx2 = (-hx - ox) / dx, (hx - ox) / dx
            ty1, ty2 = (-hy - oy) / dy, (hy - oy) / dy
            tmin = _nan_max(_nan_min(tx1, tx2), _nan_min(ty1, ty2))
            tmax = _nan_min(_nan_max(tx1, tx2), _nan_max(ty1, ty2))
            if tmax >= tmin and tmin >= 0.0 and tmin < best[n]:
                best[n] = tmin


@njit(cache=True, nogil=True)
def _cast_batch(origins, yaws, beam_angles, circ_c, circ_r, circ_off, box_c, box_h, box_yaw, box_off, reach, best):
    """``_cast_scan`` for scan k of a batch: its origin and yaw, and its shapes between the offsets k and k + 1."""
    for k in range(origins.shape[0]):
        c0, c1, b0, b1 = circ_off[k], circ_off[k + 1], box_off[k], box_off[k + 1]
        _cast_scan(
            origins[k, 0],
            origins[k, 1],
            yaws[k],
            beam_angles,
            circ_c[c0:c1],
            circ_r[c0:c1],
            box_c[b0:b1],
            box_h[b0:b1],
            box_yaw[b0:b1],
            reach,
            best[k],
        )


def apply_range_model(distances: np.ndarray, cfg: LidarConfig, rng: np.random.Generator | None) -> np.ndarray:
    """Turn true distances into a LaserScan's ranges: noise, clipping and the REP 117 infinities."""
    d = np.asarray(distances, dtype=np.float64)
    flat = d.reshape(-1)
    noisy = rng is not None and cfg.noise_std > 0.0
    # one draw per return, in beam order, from the env's generator (the same stream whatever computes the rest)
    noise = rng.normal(0.0, cfg.noise_std, size=_count_returns(flat, cfg.range_max)) if noisy else _NO_NOISE
    out = np.empty(d.shape, np.float32)
    _range_model(flat, noise, noisy, cfg.range_min, cfg.range_max, out.reshape(-1))
    return out


_NO_NOISE = np.empty(0)


@njit(cache=True)
def _count_returns(d, range_max):
    n = 0
    for i in range(d.shape[0]):
        n += 1 if d[i] <= range_max else 0
    return n


@njit(cache=True)
def _range_model(d, noise, noisy, range_min, range_max, out):
    j = 0
    for i in range(d.shape[0]):
        if not d[i] <= range_max:  # beyond range (or NaN): no return
            out[i] = np.inf
            continue
        r = d[i]
        if noisy:
            r = min(max(r + noise[j], range_min), range_max)
            j += 1
        out[i] = -np.inf if d[i] < range_min else r


class AnalyticLidar:
    """The fast caster: the world's primitives cut at the scan plane, rays intersected in closed form.

    The static shapes are cut once per world and height (they are vertical prisms, so the cut only changes
    when the plane leaves one of them); only the movers are cut at every scan.
    """

    def __init__(self, cfg: LidarConfig):
        self.cfg = cfg
        self.set_static([])
        self.set_movers([])

    def set_static(self, shapes: list[Shape]) -> None:
        self._static = list(shapes)
        self._static_cache: tuple[float, float, tuple] | None = None  # (z_low, z_high, section) valid in between
        # the heights where some static shape begins or ends: between two of them the cut is the same
        # (spheres change their cut continuously, so they get no cache)
        self._levels = np.unique([lv for s in self._static for lv in _z_extent(s)])
        self._cacheable = not any(isinstance(s, Sphere) for s in self._static)
        self._circles_for: tuple | None = None

    def set_movers(self, movers) -> None:
        """The world's movers (:class:`~uav_sim.world.Mover`): fixed x, z and size, a new y at every scan."""
        self._movers = RoundShapes([m.shape for m in movers])
        self._circles_for = None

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

    def section(self, mover_ys, z: float):
        """The world cut at the scan plane, the movers at ``mover_ys`` (one y per mover of :meth:`set_movers`):
        the cached static cut, then the movers' circles. The arrays are valid until the next call."""
        st = self._static_section(z)
        if self._circles_for is not st:  # the static cut changed: a new buffer, its circles first
            n = len(st[1])
            self._circle_c, self._circle_r = np.empty((n + len(self._movers.x), 2)), np.empty(n + len(self._movers.x))
            self._circle_c[:n], self._circle_r[:n] = st[0], st[1]
            self._circles_for = st
        end = self._movers.cut(mover_ys, z, self._circle_c, self._circle_r, len(st[1]))
        return self._circle_c[:end], self._circle_r[:end], st[2], st[3], st[4]


def _z_extent(s: Shape) -> tuple[float, float]:
    return s.center[2] - half_height(s), s.center[2] + half_height(s)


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
