"""Evaluation: fly a policy for N seeded episodes and compute the metrics of docs/design.md section 6 (Table 2).

Any object with ``reset()`` and ``act(obs)`` can be evaluated (the learned policies, the baseline, a policy
served over ROS). Episode i uses seed ``seed + i``, so two policies evaluated with the same seed meet the
same worlds, starts, goals and movers.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

METRIC_KEYS = (
    "success_rate",
    "avg_distance_to_goal_m",
    "avg_collisions",
    "trajectory_length_m",
    "smoothness",
    "frac_high_curvature",
)
HIGH_CURVATURE = 0.5
"""1/m: the paper's threshold between smooth and not smooth (section 3.6)."""
CURVATURE_SPACING = 0.1
"""m: the path is resampled at this arc length before differentiating, so hovering jitter adds nothing."""


def resample_by_arc_length(xy: np.ndarray, spacing: float = CURVATURE_SPACING) -> np.ndarray:
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return xy
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < spacing:
        return xy[[0, -1]]
    grid = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])], axis=1)


def path_curvature(xy: np.ndarray, spacing: float = CURVATURE_SPACING) -> tuple[float, np.ndarray]:
    """Total absolute curvature (the integral of eq. 17's kappa over arc length, rad) and kappa per sample (1/m).

    On a path resampled at constant arc length, kappa ds is the turn angle between consecutive segments.
    """
    pts = resample_by_arc_length(xy, spacing)
    if len(pts) < 3:
        return 0.0, np.zeros(0)
    d = np.diff(pts, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + math.pi) % (2.0 * math.pi) - math.pi)
    ds = np.linalg.norm(d, axis=1)
    kappa = turn / np.maximum(0.5 * (ds[:-1] + ds[1:]), 1e-9)
    return float(turn.sum()), kappa


def episode_metrics(positions: np.ndarray, info: dict[str, Any], episode_return: float, steps: int) -> dict[str, Any]:
    total_turn, kappa = path_curvature(positions[:, :2])
    return {
        "success": bool(info["goal_reached"]),
        "distance_to_goal_m": float(info["distance_to_goal"]),
        "collisions": int(info["collisions"]),
        "trajectory_length_m": float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1))),
        "smoothness": total_turn,
        "frac_high_curvature": float(np.mean(kappa > HIGH_CURVATURE)) if len(kappa) else 0.0,
        "return": float(episode_return),
        "steps": int(steps),
    }


def summarize(per_episode: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over episodes with the contract's keys, each with a ``*_std``."""

    def col(k):
        return np.array([e[k] for e in per_episode], dtype=np.float64)

    pairs = {
        "success_rate": "success",
        "avg_distance_to_goal_m": "distance_to_goal_m",
        "avg_collisions": "collisions",
        "trajectory_length_m": "trajectory_length_m",
        "smoothness": "smoothness",
        "frac_high_curvature": "frac_high_curvature",
        "avg_return": "return",
    }
    out: dict[str, Any] = {}
    for key, field in pairs.items():
        v = col(field)
        out[key] = float(v.mean()) if len(v) else float("nan")
        out[f"{key}_std"] = float(v.std()) if len(v) else float("nan")
    return out


def evaluate_policy(
    policy,
    world: str = "corridor",
    episodes: int = 50,
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    keep_trajectories: bool = True,
    progress: Callable[[int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Fly ``policy`` for ``episodes`` episodes (seeds seed, seed+1, ...) and return the section-6 metrics."""
    from uav_sim.env import UavNavEnv

    kwargs = dict(getattr(policy, "env_kwargs", {}) or {})
    kwargs.update(env_kwargs or {})
    kwargs["world"] = world
    env = UavNavEnv(**kwargs)
    per_episode, trajectories = [], []
    t0 = time.perf_counter()
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            policy.reset()
            positions = [info["position"]]
            ret, steps, done = 0.0, 0, False
            while not done:
                obs, r, term, trunc, info = env.step(policy.act(obs))
                positions.append(info["position"])
                ret += r
                steps += 1
                done = term or trunc
            pos = np.asarray(positions)
            m = episode_metrics(pos, info, ret, steps)
            m.update(seed=seed + i, layout=int(info["layout"]))
            per_episode.append(m)
            if keep_trajectories:
                trajectories.append(
                    {
                        "seed": seed + i,
                        "xy": pos[:, :2].round(3).tolist(),
                        "success": m["success"],
                        "goal": list(env.spec_world.goal),
                        "layout": int(info["layout"]),
                        "movers": [[m.shape.center[0], m.y_low, m.y_high] for m in env.spec_world.movers],
                    }
                )
            if progress:
                progress(i, m)
    finally:
        env.close()
    result = summarize(per_episode)
    result.update(
        episodes=episodes,
        seed=seed,
        world=world,
        policy=getattr(policy, "name", type(policy).__name__),
        env_kwargs={k: v for k, v in kwargs.items()},
        wall_time_s=time.perf_counter() - t0,
        per_episode=per_episode,
    )
    if keep_trajectories:
        result["trajectories"] = trajectories
    return result


def draw_static_layout(ax, world: str, layout: int) -> None:
    """The static obstacles of one layout of ``world`` on a matplotlib axis (grey, top view)."""
    from matplotlib.patches import Circle, Polygon

    from uav_sim.world import Box, Cylinder, WorldConfig, generate_world

    spec = generate_world(WorldConfig(world=world, layout=layout, num_dynamic_obstacles=0), np.random.default_rng(0))
    for s in spec.static:
        if isinstance(s, Box):
            c, sn = math.cos(s.yaw), math.sin(s.yaw)
            hx, hy = s.half_extents[:2]
            corners = [
                (s.center[0] + c * x - sn * y, s.center[1] + sn * x + c * y)
                for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
            ]
            ax.add_patch(Polygon(corners, color="0.55"))
        elif isinstance(s, Cylinder):
            ax.add_patch(Circle(s.center[:2], s.radius, color="0.55"))


def plot_trajectories(result: dict[str, Any], path: str, max_episodes: int = 30) -> None:
    """xy paths of the evaluated episodes, one panel per static layout, over that layout's obstacles (PNG).

    Green paths reached the goal, red ones did not; for a single episode the movers' crossing lines are drawn.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trajs = result.get("trajectories", [])[:max_episodes]
    world = result.get("world", "corridor")
    layouts = sorted({t["layout"] for t in trajs}) or [0]
    fig, axes = plt.subplots(len(layouts), 1, figsize=(12, 2.6 * len(layouts) + 0.6), squeeze=False)
    for ax, layout in zip(axes[:, 0], layouts):
        draw_static_layout(ax, world, layout)
        mine = [t for t in trajs if t["layout"] == layout]
        for tr in mine:
            xy = np.asarray(tr["xy"])
            ax.plot(xy[:, 0], xy[:, 1], color="tab:green" if tr["success"] else "tab:red", lw=1.0, alpha=0.8)
            ax.plot(*tr["goal"][:2], marker="*", color="gold", ms=10, mec="k")
            for m in tr.get("movers", []) if len(trajs) == 1 else []:
                ax.plot([m[0], m[0]], [m[1], m[2]], ls="--", color="tab:blue", lw=1)
        ax.set_xlim(-0.5, 30.5)
        ax.set_ylim(-3.5, 3.5)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_title(
            f"{world} layout {layout}: {sum(t['success'] for t in mine)}/{len(mine)} reached the goal", fontsize=9
        )
    axes[-1, 0].set_xlabel("x (m)")
    fig.suptitle(
        f"{result.get('policy')} on the {world}: success {result.get('success_rate', 0):.0%} over "
        f"{result.get('episodes')} episodes (green: goal reached; dashed: mover paths)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
