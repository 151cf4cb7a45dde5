"""Vectorised envs in subprocesses (no torch import here, so workers start light).

Each worker process owns several envs and steps them one after the other; the learner talks to all
workers at once, so with W workers W cores step envs in parallel. Envs auto-reset: when an episode ends the
worker returns the episode's final observation (for the time-limit bootstrap) and a statistics dict, and
the observation it sends for that env is the first one of the next episode.

With a ``guide_fn`` (a picklable factory of a policy with ``act(obs) -> action``, e.g. the follow-the-gap
controller), each worker also labels every observation it returns with the guide's action, so the labelling
runs in parallel with the envs; the learner reads them as ``guide_actions`` after ``reset``/``step``.
"""
from __future__ import annotations

import multiprocessing as mp
import traceback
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


def _worker(remote, env_fns: list[Callable], guide_fn: Callable | None = None) -> None:
    try:
        envs = [fn() for fn in env_fns]
        trackers = [EpisodeTracker() for _ in envs]
        many = batched_step_fn(envs)
        guide = guide_fn() if guide_fn is not None else None
        while True:
            cmd, data = remote.recv()
            if cmd == "reset":
                obs = [env.reset(seed=int(s))[0] for env, s in zip(envs, data)]
                for t in trackers:
                    t.__init__()
                obs = np.stack(obs).astype(np.float32)
                remote.send((obs, _labels(guide, obs)))
            elif cmd == "step":
                obs, rew, term, trunc, final = step_envs(envs, trackers, data, many)
                remote.send((obs, rew, term, trunc, final, _labels(guide, obs)))
            elif cmd == "stop_guide":
                guide = None
                remote.send(None)
            elif cmd == "spaces":
                e = envs[0].unwrapped
                remote.send((envs[0].observation_space, envs[0].action_space,
                             getattr(e, "observation_layout", None)))
            elif cmd == "close":
                for env in envs:
                    env.close()
                remote.send(None)
                break
    except (KeyboardInterrupt, EOFError, BrokenPipeError):
        pass
    except Exception:  # report to the learner instead of dying silently
        try:
            remote.send(("__error__", traceback.format_exc()))
        except Exception:
            pass
    finally:
        remote.close()


class SubprocVecEnv:
    """``num_envs`` envs split over ``num_workers`` processes (``num_workers=0``: in this process)."""

    def __init__(self, env_fns: list[Callable], num_workers: int, seeds: list[int] | None = None,
                 guide_fn: Callable | None = None):
        self.num_envs = len(env_fns)
        self.guide_actions: np.ndarray | None = None  # [N, A]: the guide's action for the latest observations
        self.seeds = list(seeds) if seeds is not None else list(range(self.num_envs))
        self.num_workers = max(0, min(int(num_workers), self.num_envs))
        if self.num_workers == 0:
            self._local = [fn() for fn in env_fns]
            self._trackers = [EpisodeTracker() for _ in self._local]
            self._many = batched_step_fn(self._local)
            self._guide = guide_fn() if guide_fn is not None else None
            self._pending = None  # the actions of step_async, stepped by step_wait
            e = self._local[0]
            self.observation_space, self.action_space = e.observation_space, e.action_space
            self.observation_layout = getattr(e.unwrapped, "observation_layout", None)
            return
        self._local = None
        ctx = mp.get_context("spawn")
        chunks = np.array_split(np.arange(self.num_envs), self.num_workers)
        self._slices = [(int(c[0]), int(c[-1]) + 1) for c in chunks]
        self._remotes, self._procs = [], []
        for a, b in self._slices:
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(child, env_fns[a:b], guide_fn), daemon=True)
            p.start()
            child.close()
            self._remotes.append(parent)
            self._procs.append(p)
        self._remotes[0].send(("spaces", None))
        self.observation_space, self.action_space, self.observation_layout = self._recv(self._remotes[0])

    @staticmethod
    def _recv(remote):
        try:
            msg = remote.recv()
        except (EOFError, ConnectionError) as e:
            raise RuntimeError(f"env worker exited unexpectedly ({e!r}); see its traceback above") from None
        if isinstance(msg, tuple) and len(msg) == 2 and isinstance(msg[0], str) and msg[0] == "__error__":
            raise RuntimeError("env worker failed:\n" + msg[1])
        return msg

    def reset(self, seeds: list[int] | None = None) -> np.ndarray:
        seeds = list(seeds) if seeds is not None else self.seeds
        if self._local is not None:
            for t in self._trackers:
                t.__init__()
            obs = np.stack([e.reset(seed=int(s))[0] for e, s in zip(self._local, seeds)]).astype(np.float32)
            self.guide_actions = _labels(self._guide, obs)
            return obs
        for r, (a, b) in zip(self._remotes, self._slices):
            r.send(("reset", seeds[a:b]))
        parts = [self._recv(r) for r in self._remotes]
        self.guide_actions = None if parts[0][1] is None else np.concatenate([p[1] for p in parts])
        return np.concatenate([p[0] for p in parts])

    @property
    def worker_slices(self) -> list[tuple[int, int]]:
        """The env index range ``[a, b)`` of each worker (one range for all envs in-process)."""
        return [(0, self.num_envs)] if self._local is not None else list(self._slices)

    def step(self, actions: np.ndarray):
        """Returns ``obs [N, D], reward [N], terminated [N], truncated [N], final`` where ``final`` maps an
        env index whose episode just ended to ``(final_obs, episode_stats)``."""
        self.step_async(actions)
        return self.step_wait()

    def step_async(self, actions: np.ndarray, workers: list[int] | None = None) -> None:
        """Start a step of the given workers' envs (default all; ``actions`` for their envs only, in order) and
        return at once: the learner can work on other envs meanwhile. :meth:`step_wait` with the same workers
        collects it."""
        if self._local is not None:
            self._pending = actions
            return
        workers = range(len(self._remotes)) if workers is None else workers
        i = 0
        for w in workers:
            a, b = self._slices[w]
            self._remotes[w].send(("step", actions[i:i + b - a]))
            i += b - a

    def step_wait(self, workers: list[int] | None = None):
        """The result of :meth:`step_async` for these workers, as :meth:`step` returns it (``final``'s keys are
        indices into the given workers' envs, in order); ``guide_actions`` holds their labels after it."""
        if self._local is not None:
            return self._step_local(self._pending)
        workers = range(len(self._remotes)) if workers is None else workers
        obs, rew, term, trunc, final, labels = [], [], [], [], {}, []
        offset = 0
        for w in workers:
            o, rw, te, tr, fi, lb = self._recv(self._remotes[w])
            obs.append(o), rew.append(rw), term.append(te), trunc.append(tr), labels.append(lb)
            final.update({offset + i: v for i, v in fi.items()})
            offset += len(o)
        self.guide_actions = None if labels[0] is None else np.concatenate(labels)
        return np.concatenate(obs), np.concatenate(rew), np.concatenate(term), np.concatenate(trunc), final

    def _step_local(self, actions):
        obs, rew, term, trunc, final = step_envs(self._local, self._trackers, actions, self._many)
        self.guide_actions = _labels(self._guide, obs)
        return obs, rew, term, trunc, final

    def stop_guide(self) -> None:
        """Stop labelling observations (the guide's weight has decayed to 0): its act() per env step is then
        wasted work, about as long as the env step itself for follow-the-gap."""
        if self._local is not None:
            self._guide = None
        else:
            for r in self._remotes:
                r.send(("stop_guide", None))
            for r in self._remotes:
                self._recv(r)
        self.guide_actions = None

    def close(self) -> None:
        if self._local is not None:
            for e in self._local:
                e.close()
            self._local = []
            return
        for r in self._remotes:
            try:
                r.send(("close", None))
                r.recv()
            except (EOFError, BrokenPipeError, OSError):
                pass
        for p in self._procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
        self._remotes, self._procs = [], []
