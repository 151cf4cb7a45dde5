"""One simulated vehicle in one world: pybullet for physics and contacts, the flight controller, the LiDAR.

This class is what both the gymnasium env and ``sim_node`` step, so what is trained is what flies.
It knows nothing of rewards, observations or ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from .flight_controller import QuadrotorParams, VelocityController, wrap_angle
from .lidar import AnalyticLidar, LidarConfig, PybulletLidar, apply_range_model, cast_analytic, cast_analytic_batch
from .setpoints import FlightSetpoint, VehicleState
from .world import Box, Cylinder, Sphere, WorldConfig, WorldSpec, generate_world

CASTERS = ("analytic", "pybullet")
GOAL_RADIUS = 0.5
VEHICLE_COLLISION_GROUP = 4


@dataclass
class SimConfig:
    """How one simulator instance runs."""

    world: WorldConfig = field(default_factory=WorldConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    vehicle: QuadrotorParams = field(default_factory=QuadrotorParams)
    control_hz: float = 20.0
    """One step = one LiDAR scan = one setpoint (the paper's 20 Hz)."""
    physics_hz: float = 120.0
    """pybullet sub-steps per second; 6 per control step at the defaults."""
    caster: str = "analytic"
    """'analytic' (fast, held to pybullet by a test) or 'pybullet' (rayTestBatch, the reference)."""
    goal_radius: float = GOAL_RADIUS
    """m: the goal counts as reached within this distance (the paper's 0.5 m; larger only in a training curriculum)."""
    collision_release_steps: int = 20
    """Contact-free steps (1 s) needed before a new contact counts as a new collision onset: a vehicle that
    scrapes along a wall or bounces off an obstacle has one collision, not one per bounce."""

    def validate(self) -> None:
        self.world.validate()
        if self.caster not in CASTERS:
            raise ValueError(f"unknown caster {self.caster!r}; expected one of {CASTERS}")
        if not (math.isfinite(self.lidar.noise_std) and self.lidar.noise_std >= 0.0):
            raise ValueError(f"lidar noise std must be a finite number >= 0, got {self.lidar.noise_std!r}")
        if self.physics_hz < self.control_hz:
            raise ValueError("physics_hz must be >= control_hz")


@dataclass
class StepOutcome:
    """What happened during one control step."""

    in_contact: bool
    collision_onset: bool
    distance_to_goal: float
    goal_reached: bool


class Simulator:
    """A pybullet DIRECT world with one quadrotor. ``reset`` draws the world, ``step`` advances 1/control_hz."""

    def __init__(self, cfg: SimConfig | None = None):
        self.cfg = cfg or SimConfig()
        self.cfg.validate()
        self.client = p.connect(p.DIRECT)
        self.controller = VelocityController(self.cfg.vehicle)
        self.analytic = AnalyticLidar(self.cfg.lidar)
        self.spec: WorldSpec | None = None
        self.state = VehicleState()
        self.substeps = max(1, int(round(self.cfg.physics_hz / self.cfg.control_hz)))
        self.dt = 1.0 / self.cfg.control_hz
        self.vehicle_id = -1
        self.mover_ids: list[int] = []
        self.collisions = 0
        self.path_length = 0.0
        self._steps_since_contact = 10**9

    # ----------------------------------------------------------------------------------------- world
    def reset(self, rng: np.random.Generator) -> WorldSpec:
        """Draw a new world from ``rng`` and place the vehicle at the start, level and still."""
        self.spec = generate_world(self.cfg.world, rng)
        c = self.client
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, 0, physicsClientId=c)  # the flight controller holds altitude; see flight_controller
        p.setPhysicsEngineParameter(fixedTimeStep=1.0 / (self.substeps * self.cfg.control_hz),
                                    numSubSteps=1, physicsClientId=c)
        for shape in self.spec.static:
            self._add_body(shape)
        self.mover_ids = [self._add_body(m.shape_at(0.0)) for m in self.spec.movers]
        self.analytic.set_static(list(self.spec.static))
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=self.cfg.vehicle.collision_radius, physicsClientId=c)
        self.vehicle_id = p.createMultiBody(self.cfg.vehicle.mass, col, -1, self.spec.start, physicsClientId=c)
        p.changeDynamics(self.vehicle_id, -1, lateralFriction=0.0, restitution=0.2, linearDamping=0.0,
                         angularDamping=0.0, physicsClientId=c)
        # Bullet puts static bodies in group 2 and dynamic ones in group 1; the vehicle gets a group of its
        # own (4) so the reference LiDAR's rays (mask 1|2) never see the vehicle's own body
        p.setCollisionFilterGroupMask(self.vehicle_id, -1, VEHICLE_COLLISION_GROUP, 1 | 2, physicsClientId=c)
        self.pybullet_lidar = PybulletLidar(self.cfg.lidar, c, exclude_body=self.vehicle_id)
        self.controller.reset()
        self.state = VehicleState(position=np.array(self.spec.start, dtype=np.float64), velocity=np.zeros(3),
                                  yaw=0.0, time=0.0)
        self.collisions = 0
        self.path_length = 0.0
        self._steps_since_contact = 10**9
        return self.spec

    def _add_body(self, shape) -> int:
        c = self.client
        if isinstance(shape, Box):
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=shape.half_extents, physicsClientId=c)
            orn = p.getQuaternionFromEuler((0.0, 0.0, shape.yaw))
        elif isinstance(shape, Cylinder):
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=shape.radius, height=shape.height, physicsClientId=c)
            orn = (0.0, 0.0, 0.0, 1.0)
        elif isinstance(shape, Sphere):
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=shape.radius, physicsClientId=c)
            orn = (0.0, 0.0, 0.0, 1.0)
        else:  # pragma: no cover - the world only makes these
            raise TypeError(shape)
        return p.createMultiBody(0.0, col, -1, shape.center, orn, physicsClientId=c)

    # ------------------------------------------------------------------------------------------ step
    def step(self, setpoint: FlightSetpoint) -> StepOutcome:
        """Advance one control period tracking ``setpoint``; movers advance on their closed-form paths."""
        assert self.spec is not None, "call reset() first"
        c, vid = self.client, self.vehicle_id
        t_next = self.state.time + self.dt
        for m, bid in zip(self.spec.movers, self.mover_ids):
            p.resetBasePositionAndOrientation(bid, m.shape_at(t_next).center, (0.0, 0.0, 0.0, 1.0), physicsClientId=c)
        h = self.dt / self.substeps
        pos, vel, yaw = self.state.position, self.state.velocity, self.state.yaw
        start = pos.copy()
        for _ in range(self.substeps):
            new_vel, yaw_rate = self.controller.substep(setpoint, pos, vel, yaw, h)
            p.resetBaseVelocity(vid, new_vel, (0.0, 0.0, 0.0), physicsClientId=c)
            p.stepSimulation(physicsClientId=c)
            pos = np.array(p.getBasePositionAndOrientation(vid, physicsClientId=c)[0])
            vel = np.array(p.getBaseVelocity(vid, physicsClientId=c)[0])
            yaw = wrap_angle(yaw + yaw_rate * h)
        in_contact = len(p.getContactPoints(bodyA=vid, physicsClientId=c)) > 0
        onset = in_contact and self._steps_since_contact >= self.cfg.collision_release_steps
        self._steps_since_contact = 0 if in_contact else self._steps_since_contact + 1
        self.collisions += int(onset)
        self.path_length += float(np.linalg.norm(pos - start))
        st = self.state
        st.position, st.velocity, st.yaw, st.time = pos, vel, yaw, t_next
        self.controller.fill_state(st)
        dist = self.distance_to_goal()
        return StepOutcome(in_contact, onset, dist, dist < self.cfg.goal_radius)

    def distance_to_goal(self) -> float:
        return float(np.linalg.norm(np.asarray(self.spec.goal) - self.state.position))

    # ------------------------------------------------------------------------------------------ scan
    def true_distances(self, caster: str | None = None) -> np.ndarray:
        """Noise-free distance per beam from the vehicle's centre (inf where nothing is hit)."""
        caster = caster or self.cfg.caster
        if caster == "pybullet":
            return self.pybullet_lidar.distances(self.state.position, self.state.yaw)
        return cast_analytic(self.state.position[:2], self.state.yaw, self._scan_section(), self.cfg.lidar)

    def _scan_section(self):
        """The world (movers at the current time) cut at the vehicle's height: what the analytic caster sees."""
        moving = [m.shape_at(self.state.time) for m in self.spec.movers]
        return self.analytic.section(moving, float(self.state.position[2]))

    @staticmethod
    def true_distances_many(sims: list["Simulator"]) -> list[np.ndarray]:
        """``true_distances()`` of several simulators; analytic ones are cast in one batch."""
        if not all(s.cfg.caster == "analytic" for s in sims) or len({s.cfg.lidar for s in sims}) != 1:
            return [s.true_distances() for s in sims]
        return list(cast_analytic_batch(np.stack([s.state.position[:2] for s in sims]), [s.state.yaw for s in sims],
                                        [s._scan_section() for s in sims], sims[0].cfg.lidar))

    def scan(self, rng: np.random.Generator | None, distances: np.ndarray | None = None) -> np.ndarray:
        """A LaserScan's ``ranges`` (float32, REP 117 infinities) with the configured noise, from ``distances``
        (default: cast now)."""
        return apply_range_model(self.true_distances() if distances is None else distances, self.cfg.lidar, rng)

    def close(self) -> None:
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
