"""The reward of the paper's equations 4-8, plus a documented progress term. One implementation, used by the
gymnasium env and by ``sim_node`` (which publishes every term on ``sim/episode``)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

REWARD_TERMS = ("goal", "collision", "stability", "smoothness", "progress")


@dataclass(frozen=True)
class RewardConfig:
    """Weights of each term. The first four are the paper's; ``progress_per_metre`` is ours (not in eq. 8)."""

    goal_reward: float = 1500.0
    """Eq. 4: once, on reaching the goal (within 0.5 m); the episode then ends."""
    collision_penalty: float = 200.0
    """Eq. 5: at each collision onset; the episode goes on, as in the paper's collision counts."""
    stability_weight: float = 1.0
    """Eq. 6: -(|roll| + |pitch|) per step, radians."""
    smoothness_weight: float = 1.0
    """Eq. 7 (a penalty, though printed without a minus): mean squared change of the *measured* velocity."""
    smoothness_window: int = 5
    """K of eq. 7."""
    progress_per_metre: float = 10.0
    """Reward per metre of reduced distance to the goal; without it the sparse terms are too rare to learn from."""


class RewardFunction:
    """Stateful (eq. 7 needs the last K velocity changes): ``reset`` at every episode start."""

    def __init__(self, cfg: RewardConfig | None = None):
        self.cfg = cfg or RewardConfig()
        self._squared_changes: deque[float] = deque(maxlen=self.cfg.smoothness_window)
        """|v_k - v_(k-1)|^2 of the last K steps (plain floats: numpy's per-call cost on 3-vectors was most of
        this function's time)."""
        self._last_velocity = (0.0, 0.0, 0.0)
        self._last_distance = 0.0

    def reset(self, velocity: np.ndarray, distance_to_goal: float) -> None:
        self._squared_changes.clear()
        vx, vy, vz = velocity
        self._last_velocity = (float(vx), float(vy), float(vz))
        self._last_distance = float(distance_to_goal)

    def __call__(
        self,
        *,
        velocity: np.ndarray,
        roll: float,
        pitch: float,
        distance_to_goal: float,
        collision_onset: bool,
        goal_reached: bool,
    ) -> tuple[float, dict[str, float]]:
        """Reward of one step and each term separately (keys ``REWARD_TERMS``)."""
        c = self.cfg
        vx, vy, vz = velocity
        vx, vy, vz = float(vx), float(vy), float(vz)
        px, py, pz = self._last_velocity
        dx, dy, dz = vx - px, vy - py, vz - pz
        self._squared_changes.append(dx * dx + dy * dy + dz * dz)
        self._last_velocity = (vx, vy, vz)
        distance_to_goal = float(distance_to_goal)
        terms = {
            "goal": c.goal_reward if goal_reached else 0.0,
            "collision": -c.collision_penalty if collision_onset else 0.0,
            "stability": -c.stability_weight * (abs(float(roll)) + abs(float(pitch))),
            "smoothness": -c.smoothness_weight * (sum(self._squared_changes) / c.smoothness_window),
            "progress": c.progress_per_metre * (self._last_distance - distance_to_goal),
        }
        self._last_distance = distance_to_goal
        return float(sum(terms.values())), terms

    def of_step(self, state, outcome) -> tuple[float, dict[str, float]]:
        """The reward of a simulator step from the vehicle state after it (``velocity``, ``roll``, ``pitch``) and
        the step's :class:`~uav_sim.simulator.StepOutcome`: what the env and ``sim_node`` both score."""
        return self(
            velocity=state.velocity,
            roll=state.roll,
            pitch=state.pitch,
            distance_to_goal=outcome.distance_to_goal,
            collision_onset=outcome.collision_onset,
            goal_reached=outcome.goal_reached,
        )
