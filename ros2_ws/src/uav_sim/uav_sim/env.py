"""The gymnasium environment: the simulator, the reward, Delta-LiDAR and the observation, in one process.

Registered on ``import uav_sim`` as ``deltanav/Corridor-v0`` (training world) and ``deltanav/Tunnel-v0``
(the unseen, noisier test world). The ROS graph steps the same :class:`~uav_sim.simulator.Simulator`
and :class:`~uav_sim.reward.RewardFunction`, and the policy node builds the same observation.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lidar_delta.registration import ScanGeometry, clip_ranges, clipped_scan_and_delta, ego_motion

from .lidar import LidarConfig
from .observation import (
    ACTION_LAYOUTS,
    ActionLimits,
    action_to_velocity_command,
    build_observation,
    observation_layout,
    observation_space,
)
from .vehicle import OffboardVehicle
from .reward import RewardConfig, RewardFunction
from .simulator import SimConfig, Simulator
from .world import GOAL_SCALE, WorldConfig

DEFAULT_NOISE = {"corridor": 0.01, "tunnel": 0.03}
"""LiDAR range noise sigma per world (m): the paper's sensor, and the tunnel's extra noise (paper 3.7)."""


class UavNavEnv(gym.Env):
    """Fly from x = 1.5 to the goal at x = 28.5 through static and moving obstacles.

    Episodes end when the goal is reached (terminated) or after ``max_episode_steps`` (truncated);
    collisions are penalised and counted but do not end the episode, as in the paper.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        world: str = "corridor",
        layout: int | None = None,
        seed: int | None = None,
        lidar_noise_std: float | None = None,
        obstacle_speed_scale: float = 1.0,
        num_dynamic_obstacles: int | None = None,
        max_episode_steps: int = 600,
        delta_lidar: bool = True,
        action_layout: str = "px4_4",
        caster: str = "analytic",
        physics_hz: float = 120.0,
        reward: dict[str, float] | None = None,
        curriculum_steps: int = 0,
        obstacle_fraction: float = 1.0,
        goal_radius_start: float = 0.5,
        goal_curriculum_steps: int = 0,
        corridor_narrowing: float = 0.0,
        delta_registration: bool = True,
        render_mode: str | None = None,
    ):
        if action_layout not in ACTION_LAYOUTS:
            raise ValueError(f"unknown action_layout {action_layout!r}; expected one of {tuple(ACTION_LAYOUTS)}")
        if world not in DEFAULT_NOISE:
            raise ValueError(f"unknown world {world!r}; expected one of {tuple(DEFAULT_NOISE)}")
        noise = DEFAULT_NOISE[world] if lidar_noise_std is None else lidar_noise_std
        if not (isinstance(noise, (int, float)) and math.isfinite(noise) and noise >= 0.0):
            raise ValueError(f"lidar_noise_std must be a finite number >= 0, got {lidar_noise_std!r}")
        if not (isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps > 0):
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps!r}")
        self.sim_cfg = SimConfig(
            world=WorldConfig(
                world=world,
                layout=layout,
                num_dynamic_obstacles=num_dynamic_obstacles,
                obstacle_speed_scale=float(obstacle_speed_scale),
                obstacle_fraction=float(obstacle_fraction),
                corridor_narrowing=corridor_narrowing,
            ),
            lidar=LidarConfig(noise_std=float(noise)),
            caster=caster,
            physics_hz=physics_hz,
        )
        self.sim_cfg.validate()
        self.sim = Simulator(self.sim_cfg)
        self.vehicle = OffboardVehicle(self.sim)
        self.reward_fn = RewardFunction(RewardConfig(**(reward or {})))
        self.delta_lidar = bool(delta_lidar)
        if not isinstance(delta_registration, (bool, np.bool_)):
            raise ValueError(f"delta_registration must be True or False, got {delta_registration!r}")
        self.delta_registration = bool(delta_registration)
        """False: Delta-LiDAR is the raw difference of consecutive scans, the previous scan not moved into the
        current ego frame (the registration ablation). True (default): the paper's SE(2) registration."""
        self.action_layout = action_layout
        self.max_episode_steps = int(max_episode_steps)
        self.limits = ActionLimits()
        lc = self.sim_cfg.lidar
        self.geometry = ScanGeometry(lc.num_beams, lc.angle_min, lc.angle_increment, lc.range_max)
        self.observation_layout = observation_layout(self.delta_lidar, lc.num_beams)
        self.observation_space = observation_space(self.observation_layout)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(ACTION_LAYOUTS[action_layout],), dtype=np.float32)
        self.render_mode = render_mode
        if not (isinstance(curriculum_steps, (int, np.integer)) and curriculum_steps >= 0):
            raise ValueError(f"curriculum_steps must be an integer >= 0, got {curriculum_steps!r}")
        self.curriculum_steps = int(curriculum_steps)
        """> 0: a training curriculum. The share of obstacles present grows linearly from 0 to all over this many
        steps of this env instance (flying an empty corridor first makes the goal reachable by exploration, so
        progress pays before collisions are avoidable). 0 (default): the full world, always."""
        if not (math.isfinite(goal_radius_start) and 0.5 <= goal_radius_start <= 5.0):
            raise ValueError(f"goal_radius_start must be in [0.5, 5] m, got {goal_radius_start!r}")
        self.goal_radius_start = float(goal_radius_start)
        self.goal_curriculum_steps = int(goal_curriculum_steps)
        """> 0: a training curriculum on the goal radius, shrinking linearly from ``goal_radius_start`` to the
        paper's 0.5 m over this many steps of this env instance (a policy that never reached the goal cannot
        learn what the +1500 is for). 0 (default): 0.5 m always."""
        self._lifetime_steps = 0
        self._initial_seed = seed
        self._prev_ranges: np.ndarray | None = None
        self._prev_pose: tuple[float, float, float] | None = None
        self._steps = 0
        self.spec_world = None

    # ------------------------------------------------------------------------------------------ api
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is None and self._initial_seed is not None:
            seed, self._initial_seed = self._initial_seed, None
        super().reset(seed=seed)
        if self.curriculum_steps:
            self.sim.cfg.world.obstacle_fraction = min(1.0, self._lifetime_steps / self.curriculum_steps)
        if self.goal_curriculum_steps:
            f = min(1.0, self._lifetime_steps / self.goal_curriculum_steps)
            self.sim.cfg.goal_radius = self.goal_radius_start + f * (0.5 - self.goal_radius_start)
        self.spec_world = self.sim.reset(self.np_random)
        self.vehicle.start_offboard()
        st = self.sim.state
        self.reward_fn.reset(st.velocity, self.sim.distance_to_goal())
        self._steps = 0
        self._prev_ranges = None
        obs = self._observe()
        return obs, self._info(None, {k: 0.0 for k in ("goal", "collision", "stability", "smoothness", "progress")})

    def step(self, action):
        return self._finish_step(self._advance(action), distances=None)

    @staticmethod
    def step_many(envs: list["UavNavEnv"], actions) -> list[tuple]:
        """``env.step(action)`` for several envs of one process, with the LiDAR cast once for all of them
        (:meth:`Simulator.true_distances_many`). Each env's result is the one its own ``step`` gives (tested)."""
        advanced = [env._advance(a) for env, a in zip(envs, actions)]
        distances = Simulator.true_distances_many([env.sim for env in envs])
        return [env._finish_step(adv, d) for env, adv, d in zip(envs, advanced, distances)]

    def _advance(self, action):
        if self.spec_world is None:
            raise RuntimeError("call reset() before step()")
        velocity, yaw_rate = action_to_velocity_command(action, self.sim.state.yaw, self.action_layout, self.limits)
        outcome = self.vehicle.step_velocity(velocity, yaw_rate)
        reward, terms = self.reward_fn.of_step(self.sim.state, outcome)
        self._steps += 1
        self._lifetime_steps += 1
        terminated = bool(outcome.goal_reached)
        truncated = bool(not terminated and self._steps >= self.max_episode_steps)
        return outcome, reward, terms, terminated, truncated

    def _finish_step(self, advanced, distances: np.ndarray | None):
        outcome, reward, terms, terminated, truncated = advanced
        obs = self._observe(distances)
        return obs, float(reward), terminated, truncated, self._info(outcome, terms)

    def close(self):
        self.sim.close()

    # -------------------------------------------------------------------------------------- internals
    def _observe(self, distances: np.ndarray | None = None) -> np.ndarray:
        st = self.sim.state
        ranges = self.sim.scan(self.np_random, distances)
        x, y, _ = st.position.tolist()
        pose = (x, y, st.yaw)
        if self.delta_lidar:
            registered = self._prev_ranges is not None and self.delta_registration
            inc = ego_motion(self._prev_pose, pose) if registered else (0.0, 0.0, 0.0)
            lidar, delta = clipped_scan_and_delta(ranges, self._prev_ranges, inc, self.geometry)
        else:
            lidar, delta = clip_ranges(ranges, self.geometry.range_max), None
        self._prev_ranges, self._prev_pose = ranges, pose
        self.last_ranges = ranges
        return build_observation(
            lidar_clipped=lidar,
            delta=delta,
            range_max=self.geometry.range_max,
            vehicle=st,
            goal=self.spec_world.goal,
            goal_scale=GOAL_SCALE,
            limits=self.limits,
        )

    def _info(self, outcome, terms: dict[str, float]) -> dict[str, Any]:
        st = self.sim.state
        return {
            "reward_terms": terms,
            "collision": bool(outcome.collision_onset) if outcome else False,
            "in_contact": bool(outcome.in_contact) if outcome else False,
            "collisions": self.sim.collisions,
            "goal_reached": bool(outcome.goal_reached) if outcome else False,
            "distance_to_goal": outcome.distance_to_goal if outcome else self.sim.distance_to_goal(),
            "position": st.position.copy(),
            "velocity": st.velocity.copy(),
            "attitude": np.array([st.roll, st.pitch, st.yaw]),
            "path_length": self.sim.path_length,
            "layout": self.spec_world.layout,
            "episode_step": self._steps,
            "flight_mode": self.vehicle.mode_name,
        }
