"""One simulated vehicle in one world: pybullet for contacts (free flight integrated as pybullet would), the
flight controller, the LiDAR.

This class is what both the gymnasium env and ``sim_node`` step, so what is trained is what flies.
It knows nothing of rewards, observations or ROS.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from .flight_controller import QuadrotorParams, VelocityController, integrate_free_flight, setpoint_args, wrap_angle
from .lidar import AnalyticLidar, LidarConfig, PybulletLidar, apply_range_model, cast_analytic, cast_analytic_batch
from .setpoints import FlightSetpoint, VehicleState
from .world import Box, Cylinder, ShapeArrays, Sphere, WorldConfig, WorldSpec, generate_world

CASTERS = ("analytic", "pybullet")
GOAL_RADIUS = 0.5
VEHICLE_COLLISION_GROUP = 4
FRESH_SIMULATION_EVERY = 100
"""Worlds between two ``resetSimulation`` calls. In between, a reset keeps the static bodies the new world shares
with the last one; pybullet cannot free a collision shape once a body used it, so the shapes of removed bodies
pile up (14 per corridor world: its obstacles, movers and vehicle) until the next fresh simulation. Measured:
a process grows by 4.4 MB over the first 100 worlds and no further over the next 300."""
FREE_FLIGHT_CLEARANCE = 0.1
"""m of gap beyond the collision radius that a free-flight step keeps from every shape: five times Bullet's
contact-breaking threshold (0.02 m), so no contact point can exist in such a step. Trajectories do not depend on
it (bench/trajectory_hash.py); a smaller margin sends fewer steps through pybullet (docs/performance.md)."""
GROUND_Z = 0.0
"""m: the ground under a ground start; the vehicle's reference point rests there when landed."""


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
    free_flight: bool = True
    """Integrate a control step without pybullet when the vehicle stays FREE_FLIGHT_CLEARANCE clear of every
    shape over all of its sub-steps. pybullet's own integration of a force-free body whose velocity is set is
    x += v h, bit for bit (tested), so the trajectory is the same; pybullet still resolves every step that comes
    near a contact (tested: the same contacts and collisions, positions within 1e-9 m). False: every sub-step
    through pybullet (the reference)."""
    ground_start: bool = False
    """False (training, the default): the vehicle starts at flight altitude, "on a stand", and the controller
    keeps it in the vehicle's altitude band. True: it starts landed on the ground (z = GROUND_Z) under the start
    point, flies as PX4 SITL's vehicle takes off and lands (no altitude band), and the ground stops every descent
    at GROUND_Z."""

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
        vehicle = self.cfg.vehicle
        if self.cfg.ground_start:  # take-off, landing and RTL climbs leave the training's altitude band
            vehicle = dataclasses.replace(vehicle, altitude_min=-math.inf, altitude_max=math.inf)
        self.controller = VelocityController(vehicle)
        self.analytic = AnalyticLidar(self.cfg.lidar)
        self.spec: WorldSpec | None = None
        self.start: tuple[float, float, float] | None = None
        self.state = VehicleState()
        self.substeps = max(1, int(round(self.cfg.physics_hz / self.cfg.control_hz)))
        self.dt = 1.0 / self.cfg.control_hz
        self.vehicle_id = -1
        self.mover_ids: list[int] = []
        self._static_bodies: dict | None = None
        """Static shape -> its pybullet bodies, kept from world to world."""
        self._episode_bodies: list[int] = []
        """The movers' and the vehicle's bodies, made anew for every world."""
        self._worlds = 0
        self.collisions = 0
        self.path_length = 0.0
        self._steps_since_contact = 10**9
        self._shapes = ShapeArrays(())
        self._mover_speed_max = 0.0
        self._clearance: float = -math.inf
        """Lower bound on the gap (beyond collision radius + FREE_FLIGHT_CLEARANCE) from ``_clearance_from`` to
        every shape, movers where they stood during the last step."""
        self._clearance_from: list[float] | None = None
        """Where ``_clearance`` holds from (the end of the last free-flight step)."""
        self._mover_ys_at: tuple[float, np.ndarray] = (-1.0, np.empty(0))
        self._bodies_synced = True

    # ----------------------------------------------------------------------------------------- world
    def reset(self, rng: np.random.Generator) -> WorldSpec:
        """Draw a new world from ``rng`` and place the vehicle at the start, level and still."""
        self.spec = generate_world(self.cfg.world, rng)
        sx, sy, _ = self.spec.start
        self.start = (sx, sy, GROUND_Z) if self.cfg.ground_start else self.spec.start
        """Where the vehicle starts: the world's start, or the ground under it (ground_start)."""
        c = self.client
        self._worlds += 1
        if self._static_bodies is None or self._worlds % FRESH_SIMULATION_EVERY == 0:
            p.resetSimulation(physicsClientId=c)
            p.setGravity(0, 0, 0, physicsClientId=c)  # the flight controller holds altitude; see flight_controller
            p.setPhysicsEngineParameter(
                fixedTimeStep=1.0 / (self.substeps * self.cfg.control_hz), numSubSteps=1, physicsClientId=c
            )
            self._static_bodies, self._episode_bodies = {}, []
        self._rebuild_bodies()
        self.analytic.set_static(list(self.spec.static))
        self.analytic.set_movers(self.spec.movers)
        self.pybullet_lidar = PybulletLidar(self.cfg.lidar, c, exclude_body=self.vehicle_id)
        self.controller.reset()
        self.state = VehicleState(
            position=np.array(self.start, dtype=np.float64), velocity=np.zeros(3), yaw=0.0, time=0.0
        )
        self.collisions = 0
        self.path_length = 0.0
        self._steps_since_contact = 10**9
        self._shapes = ShapeArrays(self.spec.static, self.spec.movers)
        self._mover_speed_max = max((m.speed for m in self.spec.movers), default=0.0)
        self._clearance, self._clearance_from = -math.inf, None
        self._mover_ys_at = (-1.0, np.empty(0))
        self._bodies_synced = True
        return self.spec

    def _rebuild_bodies(self) -> None:
        """pybullet's bodies for the new world. A static body the last world had too (the corridor's walls, the
        tunnel) stays, and the rest goes: creating a body costs 0.1-0.3 ms, and a fresh ``resetSimulation`` 1.5 ms,
        a tenth of an episode's free-flight time. The vehicle is made anew after the world, as in a fresh
        simulation, so no contact of the last episode survives in pybullet (its contacts go with its body)."""
        c = self.client
        for body in self._episode_bodies:
            p.removeBody(body, physicsClientId=c)
        kept, wanted = self._static_bodies, collections.Counter(self.spec.static)
        for shape in list(kept):
            while len(kept[shape]) > wanted[shape]:
                p.removeBody(kept[shape].pop(), physicsClientId=c)
            if not kept[shape]:
                del kept[shape]
        have = collections.Counter({shape: len(bodies) for shape, bodies in kept.items()})
        for shape in self.spec.static:
            if have[shape] > 0:
                have[shape] -= 1
            else:
                kept.setdefault(shape, []).append(self._add_body(shape))
        self.mover_ids = [self._add_body(m.shape_at(0.0)) for m in self.spec.movers]
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=self.cfg.vehicle.collision_radius, physicsClientId=c)
        self.vehicle_id = p.createMultiBody(self.cfg.vehicle.mass, col, -1, self.start, physicsClientId=c)
        self._episode_bodies = self.mover_ids + [self.vehicle_id]
        p.changeDynamics(
            self.vehicle_id,
            -1,
            lateralFriction=0.0,
            restitution=0.2,
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=c,
        )
        # Bullet puts static bodies in group 2 and dynamic ones in group 1; the vehicle gets a group of its
        # own (4) so the reference LiDAR's rays (mask 1|2) never see the vehicle's own body
        p.setCollisionFilterGroupMask(self.vehicle_id, -1, VEHICLE_COLLISION_GROUP, 1 | 2, physicsClientId=c)

    def _add_body(self, shape) -> int:
        """A static pybullet body for the shape."""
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
        """Advance one control period tracking ``setpoint``; movers advance on their closed-form paths and stand at
        their end-of-step place during it (as pybullet sees them)."""
        assert self.spec is not None, "call reset() first"
        t_next = self.state.time + self.dt
        x0, y0, z0 = self.state.position.tolist()
        flown = self._free_flight(setpoint, t_next) if self.cfg.free_flight else None
        if flown is not None:
            pos, vel, yaw = flown
            in_contact = False
            self._bodies_synced = False
        else:
            pos, vel, yaw = self._pybullet_flight(setpoint, t_next)
            in_contact = len(p.getContactPoints(bodyA=self.vehicle_id, physicsClientId=self.client)) > 0
        if self.cfg.ground_start and pos[2] < GROUND_Z:  # touch-down: the ground takes the descent
            pos[2], vel[2] = GROUND_Z, max(0.0, float(vel[2]))
            self._bodies_synced = False
        onset = in_contact and self._steps_since_contact >= self.cfg.collision_release_steps
        self._steps_since_contact = 0 if in_contact else self._steps_since_contact + 1
        self.collisions += int(onset)
        x1, y1, z1 = pos.tolist()
        dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
        self.path_length += math.sqrt(dx * dx + dy * dy + dz * dz)
        st = self.state
        st.position, st.velocity, st.yaw, st.time = pos, vel, yaw, t_next
        self.controller.fill_state(st)
        dist = self.distance_to_goal()
        return StepOutcome(in_contact, onset, dist, dist < self.cfg.goal_radius)

    def _free_flight(self, setpoint: FlightSetpoint, t_next: float):
        """The sub-steps integrated as pybullet integrates a body in free flight; None (controller untouched) when
        any sub-step position comes within FREE_FLIGHT_CLEARANCE of a shape."""
        h = self.dt / self.substeps
        ctl = self.controller
        saved = ctl.snapshot()
        start = self.state.position.tolist()
        x, y, z, vx, vy, vz, yaw, travelled = integrate_free_flight(
            ctl.att,
            ctl.gains(h),
            tuple(setpoint_args(setpoint)),
            *start,
            *self.state.velocity.tolist(),
            float(self.state.yaw),
            h,
            self.substeps,
        )
        # Every sub-step position lies within `travelled` of the start, and the movers stand still during a step,
        # a mover's jump to it no longer than its speed times dt. So a clearance known at the start, less both,
        # still holds over the whole step and at its end: the exact distance is needed only once that runs out.
        lost = travelled + self._mover_speed_max * self.dt
        if self._clearance_from != start:
            self._clearance = -math.inf  # first step, or the state was moved from outside
        if self._clearance - lost <= 0.0:
            self._shapes.move(self._mover_ys(t_next))
            reach = self.cfg.vehicle.collision_radius + FREE_FLIGHT_CLEARANCE
            self._clearance = self._shapes.min_distance(self.state.position) - reach
            lost = travelled  # the movers' distance is now taken where they stand during this step
        if self._clearance - lost <= 0.0:
            self.controller.restore(saved)
            self._clearance_from = None
            return None
        self._clearance, self._clearance_from = self._clearance - lost, [x, y, z]
        return np.array((x, y, z)), np.array((vx, vy, vz)), yaw

    def _pybullet_flight(self, setpoint: FlightSetpoint, t_next: float):
        c, vid = self.client, self.vehicle_id
        self._place_movers(t_next)
        if not self._bodies_synced:  # the vehicle flew free since pybullet last saw it
            p.resetBasePositionAndOrientation(
                vid, self.state.position.tolist(), (0.0, 0.0, 0.0, 1.0), physicsClientId=c
            )
        h = self.dt / self.substeps
        pos, vel, yaw = self.state.position.tolist(), self.state.velocity.tolist(), self.state.yaw
        args = setpoint_args(setpoint)  # pybullet's tuples and plain floats until the end: 6+ sub-steps per step
        for _ in range(self.substeps):
            new_vel, yaw_rate = self.controller.substep(args, pos, vel, yaw, h)
            p.resetBaseVelocity(vid, new_vel, (0.0, 0.0, 0.0), physicsClientId=c)
            p.stepSimulation(physicsClientId=c)
            pos = p.getBasePositionAndOrientation(vid, physicsClientId=c)[0]
            vel = p.getBaseVelocity(vid, physicsClientId=c)[0]
            yaw = wrap_angle(yaw + yaw_rate * h)
        self._bodies_synced = True
        return np.array(pos), np.array(vel), yaw

    def sync_bodies(self) -> None:
        """Put pybullet's vehicle and movers where the state says (after free-flight steps), for a ray cast or
        a contact query against pybullet's scene."""
        if self._bodies_synced or self.spec is None:
            return
        c = self.client
        self._place_movers(self.state.time)
        p.resetBasePositionAndOrientation(
            self.vehicle_id, self.state.position.tolist(), (0.0, 0.0, 0.0, 1.0), physicsClientId=c
        )
        self._bodies_synced = True

    def _mover_ys(self, t: float) -> np.ndarray:
        """Every mover's y at time t (cached: the step, the scan and the clearance ask for the same t)."""
        if self._mover_ys_at[0] != t:
            self._mover_ys_at = (t, np.array([m.position_y(t) for m in self.spec.movers]))
        return self._mover_ys_at[1]

    def _place_movers(self, t: float) -> None:
        """Move pybullet's mover bodies to where they stand at time t (they shuttle along y)."""
        for m, y, bid in zip(self.spec.movers, self._mover_ys(t).tolist(), self.mover_ids):
            x, _, z = m.shape.center
            p.resetBasePositionAndOrientation(bid, (x, y, z), (0.0, 0.0, 0.0, 1.0), physicsClientId=self.client)

    def distance_to_goal(self) -> float:
        (gx, gy, gz), (x, y, z) = self.spec.goal, self.state.position.tolist()
        dx, dy, dz = gx - x, gy - y, gz - z
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    # ------------------------------------------------------------------------------------------ scan
    def true_distances(self, caster: str | None = None) -> np.ndarray:
        """Noise-free distance per beam from the vehicle's centre (inf where nothing is hit)."""
        caster = caster or self.cfg.caster
        if caster == "pybullet":
            self.sync_bodies()
            return self.pybullet_lidar.distances(self.state.position, self.state.yaw)
        return cast_analytic(self.state.position[:2], self.state.yaw, self._scan_section(), self.cfg.lidar)

    def _scan_section(self):
        """The world (movers at the current time) cut at the vehicle's height: what the analytic caster sees."""
        return self.analytic.section(self._mover_ys(self.state.time), float(self.state.position[2]))

    @staticmethod
    def true_distances_many(sims: list["Simulator"]) -> list[np.ndarray]:
        """``true_distances()`` of several simulators; analytic ones are cast in one batch."""
        if not all(s.cfg.caster == "analytic" for s in sims) or len({s.cfg.lidar for s in sims}) != 1:
            return [s.true_distances() for s in sims]
        return list(
            cast_analytic_batch(
                np.stack([s.state.position[:2] for s in sims]),
                [s.state.yaw for s in sims],
                [s._scan_section() for s in sims],
                sims[0].cfg.lidar,
            )
        )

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
