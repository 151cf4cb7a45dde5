"""The simulator as PX4 SITL runs it: world + vehicle + commander + MAVLink links, one tick per scan.

The links are PX4 SITL's: the offboard-API link (``endpoint``: 14580+i <-> 14540+i, for MAVROS / the bridge /
MAVSDK) and, unless turned off, the ground-station link (``gcs``: 18570+i -> 14550, for QGroundControl). With a
signing key file both links sign and check with one key, as PX4's do (``signing``, docs/design.md section 10).

Plain Python, no rclpy: ``sim_node`` is a thin shell that publishes what :meth:`SimRunner.tick` returns.
The gymnasium env drives the same Simulator, commander and reward in-process (:mod:`uav_sim.vehicle`);
here the setpoints come over MAVLink instead, from MAVROS or our bridge.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from uav_common.mavlink_signing import PX4_UNSIGNED_ALLOWED, MavlinkSigner, check_key_file

from .mavlink_endpoint import (
    DEFAULT_RATES_HZ,
    PX4_GCS_LOCAL_PORT,
    PX4_GCS_REMOTE_PORT,
    PX4_OFFBOARD_LOCAL_PORT,
    MavlinkEndpoint,
)
from .px4_commander import NavMode, Px4Commander, Px4Params
from .reward import RewardConfig, RewardFunction
from .simulator import SimConfig, Simulator


TELEMETRY_EVERY_STEP = {"LOCAL_POSITION_NED": 50.0, "ATTITUDE": 50.0}
"""Faster than the 20 Hz control step, so each step's pose goes out with that step (the delta node and the
policy then pair a scan with the odometry of the same instant, as the in-process env does)."""


@dataclass
class TickResult:
    """One control step as the ROS side publishes it."""

    episode: int
    step: int
    time: float
    ranges: np.ndarray
    reward: float
    terms: dict[str, float]
    collision: bool
    goal_reached: bool
    terminated: bool
    truncated: bool
    distance_to_goal: float
    collisions: int


@dataclass
class RunnerConfig:
    sim: SimConfig = field(default_factory=SimConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    px4: Px4Params = field(default_factory=Px4Params)
    seed: int = 0
    max_episode_steps: int = 600
    mavlink_instance: int = 0
    mavlink_system_id: int = 1
    """The autopilot's MAVLink system id (PX4's MAV_SYS_ID) on both links; 0: 1 + mavlink_instance, the id PX4 SITL
    started with ``-i mavlink_instance`` takes (its clients then target that id, the bridge with target_system_id)."""
    mavlink_bind_host: str = "127.0.0.1"
    mavlink_local_port: int | None = None
    mavlink_remote_port: int | None = None
    gcs_link: bool = True
    """PX4 SITL's ground-station link beside the offboard one (False: none)."""
    gcs_local_port: int | None = None
    """None: 18570 + mavlink_instance."""
    gcs_remote_host: str = "127.0.0.1"
    gcs_remote_port: int | None = None
    """None: 14550 (every instance streams there, as PX4 SITL's do)."""
    mavlink_signing_key_file: str = ""
    """MAVLink 2 signing key (32 bytes, mode 0600); absent: none yet, a SETUP_SIGNING installs one; "": no signing."""
    keep_flying_between_episodes: bool = True
    """On a new episode the vehicle is moved to the new start (like a Gazebo world reset) while the autopilot keeps
    its arming state and mode, so an OFFBOARD client flies on; otherwise the commander reboots too."""

    def validate(self) -> None:
        """The checks of the env's own config (SimConfig), and the runner's: before any socket is bound."""
        self.sim.validate()
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not (isinstance(self.max_episode_steps, int) and self.max_episode_steps > 0):
            raise ValueError(f"max_episode_steps must be a positive integer, got {self.max_episode_steps!r}")
        if not (isinstance(self.mavlink_instance, int) and self.mavlink_instance >= 0):
            raise ValueError(f"mavlink_instance must be an integer >= 0, got {self.mavlink_instance!r}")
        if not (isinstance(self.mavlink_system_id, int) and 0 <= self.mavlink_system_id <= 255):
            raise ValueError(f"mavlink_system_id must be an integer in 0..255, got {self.mavlink_system_id!r}")
        if self.system_id() > 255:
            raise ValueError(f"mavlink_system_id 0 takes 1 + mavlink_instance = {self.system_id()}, more than 255")
        for name in ("mavlink_local_port", "mavlink_remote_port", "gcs_local_port", "gcs_remote_port"):
            port = getattr(self, name)
            if port is not None and not (isinstance(port, int) and 0 < port <= 65535):
                raise ValueError(f"{name} must be a UDP port in 1..65535 (or unset), got {port!r}")
        if not self.mavlink_bind_host:
            raise ValueError("mavlink_bind_host is empty")
        if self.gcs_link and not self.gcs_remote_host:
            raise ValueError("gcs_remote_host is empty")
        offboard_port = self.mavlink_local_port or PX4_OFFBOARD_LOCAL_PORT + self.mavlink_instance
        if self.gcs_link and self.gcs_port() == offboard_port:
            raise ValueError(f"gcs_local_port {self.gcs_port()} is the offboard link's local port")
        if self.mavlink_signing_key_file:
            check_key_file(self.mavlink_signing_key_file, "mavlink_signing_key_file", may_be_absent=True)

    def system_id(self) -> int:
        """The MAVLink system id both links use."""
        return self.mavlink_system_id or 1 + self.mavlink_instance

    def gcs_port(self) -> int:
        """The ground-station link's local port."""
        return self.gcs_local_port or PX4_GCS_LOCAL_PORT + self.mavlink_instance


class SimRunner:
    def __init__(self, cfg: RunnerConfig, logger: logging.Logger | None = None):
        cfg.validate()
        self.cfg = cfg
        self.sim = Simulator(cfg.sim)
        self.commander = Px4Commander(cfg.px4, initial_mode=NavMode.POSCTL, logger=logger)
        self.signing: MavlinkSigner | None = None
        if cfg.mavlink_signing_key_file:
            self.signing = MavlinkSigner(
                cfg.mavlink_signing_key_file,
                name="mavlink_signing_key_file",
                provisionable=True,
                unsigned_allowed=PX4_UNSIGNED_ALLOWED,
                logger=logger,
            )
        try:
            self.endpoint = MavlinkEndpoint(
                self.commander,
                instance=cfg.mavlink_instance,
                system_id=cfg.system_id(),
                bind_host=cfg.mavlink_bind_host,
                local_port=cfg.mavlink_local_port,
                remote_port=cfg.mavlink_remote_port,
                logger=logger,
                rates=dict(DEFAULT_RATES_HZ, **TELEMETRY_EVERY_STEP),
                signing=self.signing,
            )
            self.endpoint.clock_period = self.sim.dt
        except OSError as e:
            self.sim.close()
            port = cfg.mavlink_local_port or PX4_OFFBOARD_LOCAL_PORT + cfg.mavlink_instance
            raise OSError(e.errno, f"offboard link: cannot bind {cfg.mavlink_bind_host}:{port}: {e.strerror}") from e
        self.gcs: MavlinkEndpoint | None = None
        if cfg.gcs_link:
            try:
                self.gcs = MavlinkEndpoint(
                    self.commander,
                    instance=cfg.mavlink_instance,
                    system_id=cfg.system_id(),
                    link="gcs",
                    bind_host=cfg.mavlink_bind_host,
                    local_port=cfg.gcs_port(),
                    remote_host=cfg.gcs_remote_host,
                    remote_port=cfg.gcs_remote_port or PX4_GCS_REMOTE_PORT,
                    logger=logger,
                    signing=self.signing,
                )
                self.gcs.clock_period = self.sim.dt
            except OSError as e:
                self.endpoint.close()
                self.sim.close()
                raise OSError(
                    e.errno,
                    f"ground-station link: cannot bind {cfg.mavlink_bind_host}:{cfg.gcs_port()}: "
                    f"{e.strerror} (gcs_link=False, sim_node mavlink_gcs:=false, turns it off)",
                ) from e
        self.reward_fn = RewardFunction(cfg.reward)
        self.rng = np.random.default_rng(cfg.seed)
        self.noise_rng = np.random.default_rng(cfg.seed + 1)  # re-seeded per episode (new_episode)
        self.episode = -1
        self.step_in_episode = 0
        self.time = 0.0
        """Sim time (s) since the node started; it never goes back across episodes."""
        self.new_episode(first=True)

    def new_episode(self, first: bool = False, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.sim.reset(self.rng)
        if first or not self.cfg.keep_flying_between_episodes:
            self.commander.reset(self.sim.state)
        self.reward_fn.reset(self.sim.state.velocity, self.sim.distance_to_goal())
        self.episode += 1
        self.step_in_episode = 0
        # the range noise of an episode depends on the seed and the episode only, not on how many scans were
        # published while the vehicle waited to be armed
        self.noise_rng = np.random.default_rng([self.cfg.seed + 1, self.episode])

    def poll_mavlink(self) -> int:
        """Handle MAVLink that arrived on either link (commands, setpoints) without advancing the sim, and send
        the telemetry that is due."""
        handled = self.endpoint.poll(self.time, self.sim.state)
        if self.gcs is not None:
            handled += self.gcs.poll(self.time, self.sim.state)
        return handled

    def tick(self, start_allowed: bool = True) -> TickResult | None:
        """Advance one control period with whatever setpoint the commander holds now.

        Until the vehicle is armed (and ``start_allowed``: in lockstep, until the policy answers as flying) the
        episode does not start: the clock runs (the autopilot's timers, the offboard handshake) but the world
        and the episode's step count stand still, so the episode a client flies is the one the same seed gives,
        from its first step, however long the handshake took. Returns None then.
        """
        self.poll_mavlink()
        setpoint = self.commander.update(self.time, self.sim.state)
        self.time = round(self.time + self.sim.dt, 9)
        for link in (self.endpoint, self.gcs):
            if link is not None:
                link.clock_stepped(self.time)
        if self.step_in_episode == 0 and not (self.commander.armed and start_allowed):
            return None
        outcome = self.sim.step(setpoint)
        self.step_in_episode += 1
        reward, terms = self.reward_fn.of_step(self.sim.state, outcome)
        terminated = bool(outcome.goal_reached)
        truncated = bool(not terminated and self.step_in_episode >= self.cfg.max_episode_steps)
        ranges = self.sim.scan(self.noise_rng)
        return TickResult(
            self.episode,
            self.step_in_episode,
            self.time,
            ranges,
            reward,
            terms,
            outcome.collision_onset,
            outcome.goal_reached,
            terminated,
            truncated,
            outcome.distance_to_goal,
            self.sim.collisions,
        )

    def first_scan(self) -> np.ndarray:
        """The scan of the episode's initial state: the same every time it is asked for (the world stands
        still until the episode starts), so the first observation a policy acts on does not depend on when."""
        return self.sim.scan(np.random.default_rng([self.cfg.seed + 1, self.episode, 0]))

    def close(self) -> None:
        self.endpoint.close()
        if self.gcs is not None:
            self.gcs.close()
        self.sim.close()
