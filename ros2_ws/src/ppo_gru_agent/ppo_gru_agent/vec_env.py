"""A group of envs stepped together in one process, with episode statistics (no torch import here).

A rollout actor (:mod:`ppo_gru_agent.rollout_actors`) owns one :class:`EnvGroup` and steps its envs one after
the other, with one LiDAR cast for all of them where the env supports it (``UavNavEnv.step_many``).

With a ``guide_fn`` (a picklable factory of a policy with ``act(obs) -> action``, e.g. the follow-the-gap
controller), the group also labels every observation it returns with the guide's action (``guide_actions``),
so the labelling runs in the actor processes, in parallel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np


def make_env(env_id: str, env_kwargs: dict | None = None):
    """Create one env. ``deltanav/*`` ids import ``uav_sim`` (which registers them); ``module:id`` ids are
    handled by gymnasium (it imports ``module`` first)."""
    import gymnasium as gym

    if env_id.startswith("deltanav/"):
        import uav_sim  # noqa: F401  (registers deltanav/Corridor-v0, deltanav/Tunnel-v0)
    return gym.make(env_id, **(env_kwargs or {}))


def path_curvature(xy: np.ndarray) -> float:
    """Total absolute curvature of the xy path (rad), computed exactly as the evaluator does
    (``evaluation.path_curvature``: resampled at constant arc length, so hovering jitter adds nothing)."""
    from .evaluation import path_curvature as _curvature

    return float(_curvature(np.asarray(xy, np.float64))[0])


@dataclass
class EpisodeTracker:
    """Accumulates one env's episode statistics from the env's ``info`` dicts."""

    ret: float = 0.0
    length: int = 0
    smooth_penalty: float = 0.0
    xy: list = field(default_factory=list)

    def add(self, reward: float, info: dict) -> None:
        self.ret += float(reward)
        self.length += 1
        terms = info.get("reward_terms") or {}
        if "smoothness" in terms:
            self.smooth_penalty += float(terms["smoothness"])
        if "position" in info:
            self.xy.append(np.asarray(info["position"], np.float64)[:2])

    def finish(self, info: dict, terminated: bool, truncated: bool) -> dict[str, Any]:
        out: dict[str, Any] = {
            "return": self.ret,
            "length": self.length,
            "success": float(bool(info.get("goal_reached", info.get("is_success", False)))),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
        }
        if "collisions" in info:
            out["collisions"] = float(info["collisions"])
        if "path_length" in info:
            out["path_length"] = float(info["path_length"])
        if "distance_to_goal" in info:
            out["distance_to_goal"] = float(info["distance_to_goal"])
        if self.xy:
            out["smoothness"] = path_curvature(np.asarray(self.xy))
            out["smoothness_penalty"] = self.smooth_penalty
        self.ret, self.length, self.smooth_penalty, self.xy = 0.0, 0, 0.0, []
        return out


def _labels(guide, obs: np.ndarray) -> np.ndarray | None:
    return None if guide is None else np.stack([guide.act(o) for o in obs]).astype(np.float32)


_PLAIN_WRAPPERS = ("OrderEnforcing", "PassiveEnvChecker")


def batched_step_fn(envs: list) -> Callable | None:
    """The envs' ``step_many`` (one LiDAR cast for all, see ``UavNavEnv.step_many``) when they are all of one class
    that has it and wrapped only by gymnasium's default checks (a TimeLimit or any other wrapper must see every
    step, so then each env steps on its own)."""

    def raw(env):
        while hasattr(env, "env"):
            if type(env).__name__ not in _PLAIN_WRAPPERS:
                return None
            env = env.env
        return env

    inner = [raw(e) for e in envs]
    if not inner or any(e is None for e in inner) or len({type(e) for e in inner}) != 1:
        return None
    many = getattr(type(inner[0]), "step_many", None)
    return None if many is None else (lambda actions: many(inner, actions))


def step_envs(envs: list, trackers: list[EpisodeTracker], actions, many: Callable | None = None):
    """Step every env once, with ``many`` (:func:`batched_step_fn` of these envs, found once when they are made)
    where there is one, auto-resetting finished ones."""
    results = many(actions) if many is not None else [env.step(a) for env, a in zip(envs, actions)]
    obs_l, rew_l, term_l, trunc_l, final = [], [], [], [], {}
    for i, (env, tr, (obs, r, term, trunc, info)) in enumerate(zip(envs, trackers, results)):
        tr.add(r, info)
        if term or trunc:
            final[i] = (np.asarray(obs, np.float32), tr.finish(info, term, trunc))
            obs, _ = env.reset()
        obs_l.append(obs), rew_l.append(r), term_l.append(term), trunc_l.append(trunc)
    obs = np.stack(obs_l).astype(np.float32)
    return obs, np.asarray(rew_l, np.float64), np.asarray(term_l, bool), np.asarray(trunc_l, bool), final


class EnvGroup:
    """Several envs stepped one after the other in this process (a rollout actor's envs), auto-resetting: when
    an episode ends, ``step`` returns its final observation (for the time-limit bootstrap) and statistics, and
    the observation it returns for that env is the first one of the next episode."""

    def __init__(self, env_fns: list[Callable], seeds: list[int] | None = None, guide_fn: Callable | None = None):
        self.envs = [fn() for fn in env_fns]
        self.num_envs = len(self.envs)
        self.seeds = list(seeds) if seeds is not None else list(range(self.num_envs))
        self.trackers = [EpisodeTracker() for _ in self.envs]
        self._many = batched_step_fn(self.envs)
        self._guide = guide_fn() if guide_fn is not None else None
        self.guide_actions: np.ndarray | None = None
        """[N, A]: the guide's action for the latest observations (None without a guide)."""
        e = self.envs[0]
        self.observation_space, self.action_space = e.observation_space, e.action_space
        self.observation_layout = getattr(e.unwrapped, "observation_layout", None)

    def reset(self, seeds: list[int] | None = None) -> np.ndarray:
        seeds = list(seeds) if seeds is not None else self.seeds
        for t in self.trackers:
            t.__init__()
        obs = np.stack([e.reset(seed=int(s))[0] for e, s in zip(self.envs, seeds)]).astype(np.float32)
        self.guide_actions = _labels(self._guide, obs)
        return obs

    def step(self, actions: np.ndarray):
        """Returns ``obs [N, D], reward [N], terminated [N], truncated [N], final`` where ``final`` maps an
        env index whose episode just ended to ``(final_obs, episode_stats)``."""
        obs, rew, term, trunc, final = step_envs(self.envs, self.trackers, actions, self._many)
        self.guide_actions = _labels(self._guide, obs)
        return obs, rew, term, trunc, final

    def stop_guide(self) -> None:
        """Stop labelling observations (the guide's weight has decayed to 0): its act() per env step is then
        wasted work, about as long as the env step itself for follow-the-gap."""
        self._guide = None
        self.guide_actions = None

    def close(self) -> None:
        for e in self.envs:
            e.close()
        self.envs = []
