"""The worlds: the paper's corridor (six static layouts) and the unseen tunnel, with moving obstacles.

A world is first described as plain geometry (:class:`WorldSpec`, a list of primitives with a motion law),
drawn deterministically from a seed. The same description feeds both the pybullet scene (physics,
contacts, the reference ray cast) and the fast analytic LiDAR, so the two can never disagree about
where an obstacle is.

Frames: ENU world, x along the corridor, y to the left, z up; metres and seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

WORLDS = ("corridor", "tunnel")
NUM_CORRIDOR_LAYOUTS = 6
DEFAULT_MOVERS = {"corridor": 7, "tunnel": 5}
FLIGHT_ALTITUDE = 1.5
"""Nominal altitude of start, goal and the LiDAR plane (m)."""


@dataclass(frozen=True)
class Box:
    """A vertical box (yawed about z). Walls are boxes too."""

    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class Cylinder:
    """A vertical cylinder standing on z = center_z - height / 2."""

    center: tuple[float, float, float]
    radius: float
    height: float


@dataclass(frozen=True)
class Sphere:
    center: tuple[float, float, float]
    radius: float


Shape = Box | Cylinder | Sphere


def half_height(s: Shape) -> float:
    """Half of the shape's vertical extent (a sphere's is its radius)."""
    return s.half_extents[2] if isinstance(s, Box) else s.height / 2 if isinstance(s, Cylinder) else s.radius


@dataclass(frozen=True)
class Mover:
    """A dynamic obstacle shuttling along y between ``y_low`` and ``y_high`` at constant ``speed``.

    The motion is a closed-form triangle wave of time, so the simulator, the sim node and any test
    agree on where a mover is at time t without integrating anything.
    """

    kind: Literal["human", "ball", "cylinder"]
    shape: Cylinder | Sphere  # the shape at phase 0; its y is replaced by position_y(t)
    y_low: float
    y_high: float
    speed: float
    phase: float  # metres already travelled along the back-and-forth path at t = 0

    def position_y(self, t: float) -> float:
        span = self.y_high - self.y_low
        if span <= 0.0:
            return self.y_low
        s = (self.phase + self.speed * t) % (2.0 * span)
        return self.y_low + (s if s <= span else 2.0 * span - s)

    def velocity_y(self, t: float) -> float:
        span = self.y_high - self.y_low
        if span <= 0.0:
            return 0.0
        s = (self.phase + self.speed * t) % (2.0 * span)
        return self.speed if s <= span else -self.speed

    def shape_at(self, t: float) -> Cylinder | Sphere:
        x, _, z = self.shape.center
        center = (x, self.position_y(t), z)
        if isinstance(self.shape, Sphere):
            return Sphere(center, self.shape.radius)
        return Cylinder(center, self.shape.radius, self.shape.height)


@dataclass(frozen=True)
class WorldSpec:
    """Everything about one episode's world that is fixed at reset."""

    world: str
    layout: int
    static: tuple[Shape, ...]
    movers: tuple[Mover, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    bounds_x: tuple[float, float]

    def shapes_at(self, t: float) -> list[Shape]:
        return list(self.static) + [m.shape_at(t) for m in self.movers]


class ShapeArrays:
    """A world's shapes as arrays, for the exact 3D distance from a point to the nearest of them (the simulator's
    test of whether a step can touch anything). Movers keep their row and get new centres with :meth:`move`."""

    def __init__(self, static, movers=()) -> None:
        shapes = list(static) + [m.shape_at(0.0) for m in movers]
        boxes = [s for s in shapes if isinstance(s, Box)]
        round_ = [s for s in shapes if not isinstance(s, Box)]
        f = np.float64
        self.box_center = np.array([b.center for b in boxes], f).reshape(-1, 3)
        self.box_half = np.array([b.half_extents for b in boxes], f).reshape(-1, 3)
        yaw = np.array([b.yaw for b in boxes], f)
        self.box_cos, self.box_sin = np.cos(yaw), np.sin(yaw)
        # cylinders and spheres; a sphere of radius r is a cylinder of height 2 r here, whose surface is never
        # farther than the sphere's: the distance stays a lower bound, exact for every cylinder
        self.round_center = np.array([s.center for s in round_], f).reshape(-1, 3)
        self.round_radius = np.array([s.radius for s in round_], f)
        self.round_half_height = np.array([half_height(s) for s in round_], f)
        self._mover_rows = np.arange(len(round_) - len(movers), len(round_))

    def move(self, mover_ys) -> None:
        """The movers' y now (they shuttle along y), in the order of the movers given to the constructor."""
        self.round_center[self._mover_rows, 1] = mover_ys

    def min_distance(self, point) -> float:
        """Distance from the point (3,) to the nearest shape's surface (<= 0 inside one); +inf without shapes."""
        x, y, z = (float(v) for v in point)
        best = math.inf
        if len(self.box_center):
            rx, ry = x - self.box_center[:, 0], y - self.box_center[:, 1]
            lx = np.abs(self.box_cos * rx + self.box_sin * ry) - self.box_half[:, 0]  # in each box's frame
            ly = np.abs(self.box_cos * ry - self.box_sin * rx) - self.box_half[:, 1]
            lz = np.abs(z - self.box_center[:, 2]) - self.box_half[:, 2]
            outside = np.sqrt(np.maximum(lx, 0.0) ** 2 + np.maximum(ly, 0.0) ** 2 + np.maximum(lz, 0.0) ** 2)
            best = min(best, float((outside + np.minimum(np.maximum(np.maximum(lx, ly), lz), 0.0)).min()))
        if len(self.round_center):
            radial = np.hypot(x - self.round_center[:, 0], y - self.round_center[:, 1]) - self.round_radius
            axial = np.abs(z - self.round_center[:, 2]) - self.round_half_height
            outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
            best = min(best, float((outside + np.minimum(np.maximum(radial, axial), 0.0)).min()))
        return best


@dataclass
class WorldConfig:
    """Parameters of world generation (docs/design.md section 4)."""

    world: str = "corridor"
    """'corridor' (training, paper section 2) or 'tunnel' (unseen generalisation test, paper 3.7)."""
    layout: int | None = None
    """Corridor static layout 0-5; None draws one per episode. The tunnel has a single layout (0)."""
    num_dynamic_obstacles: int | None = None
    """Movers per episode; None: 7 in the corridor (the authors' world: 5 walking people, 2 balls), 5 in the
    narrower tunnel."""
    obstacle_speed_scale: float = 1.0
    """Multiplies every mover's speed (drawn in 0.3-1.0 m/s)."""
    obstacle_fraction: float = 1.0
    """Share of the static obstacles (not walls) and of the movers that are present: < 1 only during a training
    curriculum (see ``UavNavEnv(curriculum_steps=...)``)."""
    mover_clearance: float = 0.4
    """Minimum gap between a mover's path and any static obstacle (m)."""
    start_lateral_range: float = 1.5
    """Start and goal get a uniform lateral offset in +-this (m), kept START_WALL_MARGIN from the walls."""
    corridor_narrowing: float = 0.0
    """Training-time domain randomisation, corridor only: each episode's half-width is 3 m less a uniform draw
    in [0, this] m. The static obstacles move inward with the walls, any that would leave a passage narrower than
    MIN_PASSAGE is left out, the movers' number scales with the width and the start/goal band shrinks with it.
    At 1.0 a policy meets passages as narrow as the tunnel's (4 m) and goals 0.8 m from a wall without ever
    seeing the tunnel. 0 (default): the paper's 6 m corridor, drawn from the same random stream as before."""

    def validate(self) -> None:
        if self.world not in WORLDS:
            raise ValueError(f"unknown world {self.world!r}; expected one of {WORLDS}")
        if self.layout is not None:
            n = NUM_CORRIDOR_LAYOUTS if self.world == "corridor" else 1
            if not (isinstance(self.layout, (int, np.integer)) and 0 <= int(self.layout) < n):
                raise ValueError(
                    f"unknown layout {self.layout!r} for world {self.world!r}; expected 0..{n - 1} or None"
                )
        if self.num_dynamic_obstacles is not None and not (
            isinstance(self.num_dynamic_obstacles, (int, np.integer)) and 0 <= self.num_dynamic_obstacles <= 20
        ):
            raise ValueError(f"num_dynamic_obstacles must be an integer in 0..20, got {self.num_dynamic_obstacles!r}")
        if not (math.isfinite(self.obstacle_fraction) and 0.0 <= self.obstacle_fraction <= 1.0):
            raise ValueError(f"obstacle_fraction must be in [0, 1], got {self.obstacle_fraction!r}")
        if not (math.isfinite(self.obstacle_speed_scale) and 0.0 <= self.obstacle_speed_scale <= 5.0):
            raise ValueError(f"obstacle_speed_scale must be in [0, 5], got {self.obstacle_speed_scale!r}")
        if not (
            isinstance(self.corridor_narrowing, (int, float))
            and math.isfinite(self.corridor_narrowing)
            and 0.0 <= self.corridor_narrowing <= MAX_CORRIDOR_NARROWING
        ):
            raise ValueError(
                f"corridor_narrowing must be in [0, {MAX_CORRIDOR_NARROWING}] m, got {self.corridor_narrowing!r}"
            )
        if self.corridor_narrowing and self.world != "corridor":
            raise ValueError(
                f"corridor_narrowing randomises the corridor only; the {self.world!r} world has its own fixed width"
            )


# ---------------------------------------------------------------------------------------------------------
# geometry helpers


def is_wall(shape: Shape) -> bool:
    """Walls are the long boxes that bound the world (everything else is an obstacle)."""
    return isinstance(shape, Box) and max(shape.half_extents[:2]) > 1.0  # obstacle boxes: at most 0.5


def shape_footprint_radius(shape: Shape) -> float:
    """Radius of a circle around the shape's xy centre that contains its footprint."""
    if isinstance(shape, Box):
        return math.hypot(shape.half_extents[0], shape.half_extents[1])
    return shape.radius


def _wall(x0: float, y0: float, x1: float, y1: float, thickness: float = 0.2, height: float = 6.5) -> Box:
    """A wall box centred on the segment (x0, y0)-(x1, y1)."""
    length = math.hypot(x1 - x0, y1 - y0)
    return Box(
        ((x0 + x1) / 2, (y0 + y1) / 2, height / 2),
        (length / 2, thickness / 2, height / 2),
        math.atan2(y1 - y0, x1 - x0),
    )


# ---------------------------------------------------------------------------------------------------------
# the corridor

CORRIDOR_LENGTH = 30.0
CORRIDOR_HALF_WIDTH = 3.0
START_WALL_MARGIN = 0.8
"""m: start and goal are drawn at least this far from a side wall, in every world."""
GOAL_SCALE = (CORRIDOR_LENGTH, 2 * CORRIDOR_HALF_WIDTH, 3.0)
"""m per unit of the observation's relative goal, per axis (each by its own range: scaled by the length, dy/30
is too small to steer by). The same in every world, so a policy reads the goal alike wherever it flies, in process
and on board; a per-world scale would make the tunnel's lateral offsets look 1.5x larger than in training."""


MAX_CORRIDOR_NARROWING = 1.5
"""m of half-width: a corridor at least 3 m wide (near that width MIN_PASSAGE leaves out every obstacle)."""
WALL_MARGIN = 0.9
"""m between a wall and the farthest lateral position of a static obstacle's centre."""
MIN_PASSAGE = CORRIDOR_HALF_WIDTH - math.hypot(0.5, 0.5)
"""m: the narrowest gap beside an obstacle in the paper's corridor (a 0.5 x 0.5 m box, centred, at 3 m)."""


def corridor_static(layout: int, half_width: float = CORRIDOR_HALF_WIDTH) -> tuple[Shape, ...]:
    """Walls plus the static obstacles of one of the six layouts (fixed by the layout id alone). A narrower
    ``half_width`` (domain randomisation) moves the obstacles toward the centreline in proportion."""
    t = 0.2
    shapes: list[Shape] = [
        Box((CORRIDOR_LENGTH / 2, half_width + t / 2, 3.25), (CORRIDOR_LENGTH / 2 + t, t / 2, 3.25)),
        Box((CORRIDOR_LENGTH / 2, -half_width - t / 2, 3.25), (CORRIDOR_LENGTH / 2 + t, t / 2, 3.25)),
        Box((-t / 2, 0.0, 3.25), (t / 2, half_width, 3.25)),
        Box((CORRIDOR_LENGTH + t / 2, 0.0, 3.25), (t / 2, half_width, 3.25)),
    ]
    rng = np.random.default_rng(7_000 + layout)
    slots = np.array([4.5, 8.5, 12.5, 16.5, 20.5, 24.5])
    lateral = (half_width - WALL_MARGIN) / (CORRIDOR_HALF_WIDTH - WALL_MARGIN)
    for x in slots + rng.uniform(-1.0, 1.0, size=len(slots)):
        y = float(rng.uniform(-2.1, 2.1)) * lateral
        if rng.random() < 0.5:
            r = float(rng.uniform(0.25, 0.5))
            shape: Shape = Cylinder((float(x), y, 1.5), r, 3.0)
        else:
            hx, hy = (float(v) for v in rng.uniform(0.2, 0.5, size=2))
            shape = Box((float(x), y, 1.5), (hx, hy, 1.5), float(rng.uniform(-math.pi, math.pi)))
        # a narrower corridor never gets a narrower passage than the paper's: an obstacle that would leave
        # less than that on its wider side is left out (at 3 m every obstacle stays)
        if half_width + abs(y) - shape_footprint_radius(shape) >= MIN_PASSAGE - 1e-9:
            shapes.append(shape)
    return tuple(shapes)


# ---------------------------------------------------------------------------------------------------------
# the tunnel: a chicane, narrower (4 m) than the corridor, with pillars

TUNNEL_HALF_WIDTH = 2.0
TUNNEL_CENTRELINE = (
    (0.0, 0.0),
    (6.0, 0.0),
    (10.0, 0.8),
    (14.0, 0.8),
    (18.0, -0.8),
    (22.0, -0.8),
    (25.0, 0.0),
    (30.0, 0.0),
)


def tunnel_centre_y(x: float) -> float:
    xs, ys = zip(*TUNNEL_CENTRELINE)
    return float(np.interp(x, xs, ys))


def _offset_polyline(points, offset: float) -> list[tuple[float, float]]:
    """The polyline shifted sideways by ``offset`` (left positive) with mitred joints, so walls close."""
    pts = np.asarray(points, dtype=np.float64)
    seg = np.diff(pts, axis=0)
    normals = np.stack([-seg[:, 1], seg[:, 0]], axis=1) / np.linalg.norm(seg, axis=1, keepdims=True)
    out = [pts[0] + offset * normals[0]]
    for i in range(1, len(pts) - 1):
        n = normals[i - 1] + normals[i]
        n /= np.linalg.norm(n)
        out.append(pts[i] + offset / float(n @ normals[i]) * n)
    out.append(pts[-1] + offset * normals[-1])
    return [tuple(p) for p in out]


def tunnel_static() -> tuple[Shape, ...]:
    shapes: list[Shape] = []
    t = 0.2
    for side in (+1.0, -1.0):
        wall = _offset_polyline(TUNNEL_CENTRELINE, side * (TUNNEL_HALF_WIDTH + t / 2))
        for (x0, y0), (x1, y1) in zip(wall[:-1], wall[1:]):
            # lengthen each piece by half the thickness at both ends: the mitred joints then overlap
            ang = math.atan2(y1 - y0, x1 - x0)
            ex, ey = t / 2 * math.cos(ang), t / 2 * math.sin(ang)
            shapes.append(_wall(x0 - ex, y0 - ey, x1 + ex, y1 + ey, thickness=t))
    shapes.append(Box((-0.1, 0.0, 3.25), (0.1, 2.6, 3.25)))
    shapes.append(Box((30.1, 0.0, 3.25), (0.1, 2.6, 3.25)))
    for x, dy in ((7.5, -1.0), (15.0, 0.9), (21.0, 0.9)):
        shapes.append(Cylinder((x, tunnel_centre_y(x) + dy, 1.5), 0.25, 3.0))
    return tuple(shapes)


# ---------------------------------------------------------------------------------------------------------
# movers


def _free_interval(
    x: float, radius: float, static: tuple[Shape, ...], clearance: float, y_min: float, y_max: float
) -> tuple[float, float]:
    """Longest y interval at this x where a mover of this radius keeps ``clearance`` from every static shape."""
    blocked: list[tuple[float, float]] = []
    for s in static:
        if is_wall(s):
            continue  # walls: handled by y_min / y_max
        r = shape_footprint_radius(s) + radius + clearance
        dx = abs(s.center[0] - x)
        if dx < r:
            half = math.sqrt(r * r - dx * dx)
            blocked.append((s.center[1] - half, s.center[1] + half))
    edges = [y_min]
    best = (y_min, y_min)
    for lo, hi in sorted(blocked):
        if lo > edges[-1] and lo - edges[-1] > best[1] - best[0]:
            best = (edges[-1], min(lo, y_max))
        edges.append(max(edges[-1], hi))
    if y_max - edges[-1] > best[1] - best[0]:
        best = (edges[-1], y_max)
    return best


def draw_movers(
    rng: np.random.Generator, static: tuple[Shape, ...], cfg: WorldConfig, lateral_limit, width_share: float = 1.0
) -> tuple[Mover, ...]:
    """Movers crossing the corridor at 0.3-1.0 m/s, each path kept ``mover_clearance`` from static shapes.

    ``lateral_limit(x)`` returns the (y_min, y_max) a mover's centre may reach at x; ``width_share`` (a narrowed
    corridor's width over the paper's) scales their number, so a narrower corridor is not more crowded.
    """
    movers: list[Mover] = []
    kinds = ["human"] * 5 + ["ball"] * 2 + ["cylinder"] * 13
    count = cfg.num_dynamic_obstacles
    if count is None:
        count = DEFAULT_MOVERS[cfg.world]
    count = int(round(count * cfg.obstacle_fraction * width_share))
    for i in range(count):
        kind = kinds[i]
        radius = {"human": 0.25, "ball": 0.3, "cylinder": 0.3}[kind]
        for _ in range(200):
            x = float(rng.uniform(3.5, 27.0))
            if any(abs(m.shape.center[0] - x) < 1.2 for m in movers):
                continue
            y_min, y_max = lateral_limit(x)
            lo, hi = _free_interval(x, radius, static, cfg.mover_clearance, y_min + radius, y_max - radius)
            if hi - lo >= 1.5:
                break
        else:
            continue  # no room for this mover: the world is full; fewer movers rather than overlaps
        speed = float(rng.uniform(0.3, 1.0)) * cfg.obstacle_speed_scale
        phase = float(rng.uniform(0.0, 2.0 * (hi - lo)))
        if kind == "ball":
            shape: Cylinder | Sphere = Sphere((x, lo, FLIGHT_ALTITUDE), radius)
        elif kind == "human":
            shape = Cylinder((x, lo, 0.9), radius, 1.8)
        else:
            shape = Cylinder((x, lo, 1.5), radius, 3.0)
        movers.append(Mover(kind, shape, lo, hi, speed, phase))
    return tuple(movers)


def _thin(static: tuple[Shape, ...], fraction: float) -> tuple[Shape, ...]:
    """Keep the walls and the first ``fraction`` of the other static obstacles."""
    others = [s for s in static if not is_wall(s)]
    return tuple([s for s in static if is_wall(s)] + others[: int(round(len(others) * fraction))])


def generate_world(cfg: WorldConfig, rng: np.random.Generator) -> WorldSpec:
    """Draw one episode's world. The same rng state gives the same world."""
    cfg.validate()
    spec = _generate_world(cfg, rng)
    if cfg.obstacle_fraction < 1.0:
        from dataclasses import replace

        spec = replace(spec, static=_thin(spec.static, cfg.obstacle_fraction))
    return spec


def _generate_world(cfg: WorldConfig, rng: np.random.Generator) -> WorldSpec:
    if cfg.world == "corridor":
        layout = int(cfg.layout) if cfg.layout is not None else int(rng.integers(NUM_CORRIDOR_LAYOUTS))
        half_width = CORRIDOR_HALF_WIDTH
        if cfg.corridor_narrowing > 0.0:  # drawn only when asked: the default worlds keep their seeds
            half_width -= float(rng.uniform(0.0, cfg.corridor_narrowing))
        static = corridor_static(layout, half_width)
        lim = (-half_width, half_width)
        movers = draw_movers(rng, static, cfg, lambda x: lim, half_width / CORRIDOR_HALF_WIDTH)
        lat = min(cfg.start_lateral_range, half_width - START_WALL_MARGIN)
        sy, gy = (float(v) for v in rng.uniform(-lat, lat, size=2))
    else:
        layout = 0
        static = tunnel_static()
        movers = draw_movers(
            rng, static, cfg, lambda x: (tunnel_centre_y(x) - TUNNEL_HALF_WIDTH, tunnel_centre_y(x) + TUNNEL_HALF_WIDTH)
        )
        lat = min(cfg.start_lateral_range, TUNNEL_HALF_WIDTH - START_WALL_MARGIN)
        sy, gy = (float(v) for v in rng.uniform(-lat, lat, size=2))
    return WorldSpec(
        cfg.world,
        layout,
        static,
        movers,
        (1.5, sy, FLIGHT_ALTITUDE),
        (28.5, gy, FLIGHT_ALTITUDE),
        (0.0, CORRIDOR_LENGTH),
    )
