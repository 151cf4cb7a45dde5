"""Learning curves from ``progress.csv`` like the paper's figures 6-11 (PNG, matplotlib Agg).

    python -m ppo_gru_agent.plots runs/train/gru_delta_s0 runs/train/gru_s0 runs/train/lstm_s0 --out runs/plots

Each argument is a run directory (or its progress.csv); runs are overlaid with their variant as label.
Panels: episode reward (fig. 6), collisions per episode (7), trajectory length (8), policy entropy (9),
value loss (10), smoothness (11: total absolute curvature of the path, rad; when the env gives no positions
the smoothness penalty is plotted instead). Written: one PNG per metric plus ``learning_curves.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

PANELS = [
    ("ep_reward_mean", "Episode reward", "fig6_reward"),
    ("collisions_per_episode", "Collisions per episode", "fig7_collisions"),
    ("trajectory_length_m", "Trajectory length (m)", "fig8_trajectory_length"),
    ("entropy", "Policy entropy", "fig9_entropy"),
    ("value_loss", "Value loss", "fig10_value_loss"),
    ("smoothness", "Smoothness (rad, lower is smoother)", "fig11_smoothness"),
]


def read_progress(path: str | Path) -> tuple[str, dict[str, np.ndarray]]:
    """(label, columns) of one run's progress.csv; the label is the run's variant when known."""
    path = Path(path)
    csv_path = path / "progress.csv" if path.is_dir() else path
    label = csv_path.parent.name
    summary = csv_path.parent / "summary.json"
    if summary.exists():
        try:
            label = f"{json.loads(summary.read_text())['variant']} ({csv_path.parent.name})"
        except (ValueError, KeyError):
            pass
    rows = list(csv.DictReader(open(csv_path)))
    cols: dict[str, np.ndarray] = {}
    for k in rows[0].keys() if rows else []:
        vals = []
        for r in rows:
            try:
                vals.append(float(r[k]))
            except (TypeError, ValueError):
                vals.append(math.nan)
        cols[k] = np.asarray(vals)
    return label, cols


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average that skips NaNs (updates without finished episodes)."""
    out = np.full_like(y, np.nan)
    for i in range(len(y)):
        seg = y[max(0, i - window + 1) : i + 1]
        seg = seg[~np.isnan(seg)]
        if len(seg):
            out[i] = seg.mean()
    return out


def plot_runs(runs: list[str | Path], out_dir: str | Path, window: int = 10) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    data = [read_progress(r) for r in runs]
    written = []
    fig_all, axes = plt.subplots(2, 3, figsize=(15, 8))
    for ax_all, (key, title, stem) in zip(axes.flat, PANELS):
        fig, ax = plt.subplots(figsize=(6, 4))
        for label, cols in data:
            k = key
            if key == "smoothness" and np.all(np.isnan(cols.get(key, np.array([np.nan])))):
                k = "smoothness_penalty"
            if k not in cols or "steps" not in cols:
                continue
            x, y = cols["steps"], cols[k]
            for a in (ax, ax_all):
                a.plot(x, y, alpha=0.25, lw=0.8)
                a.plot(x, smooth(y, window), lw=1.6, label=label, color=a.lines[-1].get_color())
        for a in (ax, ax_all):
            a.set_title(title)
            a.set_xlabel("environment steps")
            a.grid(alpha=0.3)
            if a.get_legend_handles_labels()[0]:
                a.legend(fontsize=8)
        fig.tight_layout()
        p = out_dir / f"{stem}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    fig_all.tight_layout()
    p = out_dir / "learning_curves.png"
    fig_all.savefig(p, dpi=110)
    plt.close(fig_all)
    written.append(p)
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="plots", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run directories or progress.csv files")
    p.add_argument("--out", default="runs/plots", help="output directory")
    p.add_argument("--window", type=int, default=10, help="moving-average window (updates)")
    args = p.parse_args(argv)
    for f in plot_runs(args.runs, args.out, args.window):
        print(f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


# ------------------------------------------------------------------------------------ the comparison
COMPARISON_PANELS = [
    ("success_rate", "Training success rate", "progress"),
    ("ep_reward_mean", "Episode reward (fig. 6)", "progress"),
    ("collisions_per_episode", "Collisions per episode (fig. 7)", "progress"),
    ("trajectory_length_m", "Trajectory length, m (fig. 8)", "progress"),
    ("entropy", "Policy entropy (fig. 9)", "progress"),
    ("value_loss", "Value loss (fig. 10)", "progress"),
    ("smoothness", "Smoothness, rad (fig. 11)", "progress"),
    ("success_rate", "Validation success (100 episodes)", "eval"),
]
SET_COLORS = {
    "gru_delta": "tab:red",
    "gru": "tab:blue",
    "lstm": "tab:green",
    "gru_delta_noguide": "tab:orange",
    "gru_delta_raw": "tab:purple",
    "baseline": "0.3",
}


def _columns(path: Path) -> dict[str, np.ndarray]:
    return read_progress(path)[1] if path.exists() else {}


def plot_learning_bands(
    set_runs: dict[str, list[Path]], labels: dict[str, str], path: Path, x_axis: str, window: int = 10
) -> Path:
    """Mean over seeds (line) and min-max over seeds (band) of each run set, against env steps or wall time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(20, 8))
    for ax, (key, title, source) in zip(axes.flat, COMPARISON_PANELS):
        for name, dirs in set_runs.items():
            cols = [_columns(d / ("progress.csv" if source == "progress" else "eval.csv")) for d in dirs]
            cols = [c for c in cols if key in c and len(c[key])]
            if not cols:
                continue
            n = min(len(c[key]) for c in cols)
            ys = np.stack([smooth(c[key][:n], window) if source == "progress" else c[key][:n] for c in cols])
            if x_axis == "steps":
                x = cols[0]["steps"][:n]
            else:  # wall time: eval rows carry no time, so they take their steps' time in progress.csv
                prog = [_columns(d / "progress.csv") for d in dirs]
                x = (
                    np.mean(
                        [
                            np.interp(c["steps"][:n] if source == "eval" else p["steps"][:n], p["steps"], p["time_s"])
                            for c, p in zip(cols, prog)
                        ],
                        axis=0,
                    )
                    / 60.0
                )
            # updates that finished no episode (long episodes, one seed) have no value: left out, not averaged
            known = ~np.all(np.isnan(ys), axis=0)
            x, ys = np.asarray(x)[known], ys[:, known]
            color = SET_COLORS.get(name)
            ax.plot(
                x,
                np.nanmean(ys, axis=0),
                color=color,
                lw=1.6,
                label=f"{labels[name]} ({len(cols)} seeds)",
                marker="o" if source == "eval" else None,
                ms=3,
            )
            if len(cols) > 1:
                ax.fill_between(x, np.nanmin(ys, axis=0), np.nanmax(ys, axis=0), color=color, alpha=0.2, lw=0)
        ax.set_title(title)
        ax.set_xlabel("environment steps" if x_axis == "steps" else "wall time (min)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("Learning curves: mean over seeds, band = min to max over seeds", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_trajectory_comparison(tests: dict[str, dict], labels: dict[str, str], path: Path, episodes: int = 4) -> Path:
    """Each policy's path in the same test episodes (the paper's figure 13), one panel per episode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .evaluation import draw_static_layout

    first = next(iter(tests.values()))
    world = first["world"]
    shown = first["trajectories"][:episodes]
    fig, axes = plt.subplots(len(shown), 1, figsize=(12, 2.5 * len(shown) + 0.8), squeeze=False)
    for ax, ref in zip(axes[:, 0], shown):
        draw_static_layout(ax, world, ref["layout"])
        for m in ref.get("movers", []):
            ax.plot([m[0], m[0]], [m[1], m[2]], ls="--", color="tab:cyan", lw=1)
        for name, t in tests.items():
            tr = next((x for x in t["trajectories"] if x["seed"] == ref["seed"]), None)
            if tr is None:
                continue
            xy = np.asarray(tr["xy"])
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=SET_COLORS.get(name),
                lw=1.3,
                ls="-" if tr["success"] else ":",
                label=labels.get(name, name),
            )
        ax.plot(*ref["goal"][:2], marker="*", color="gold", ms=12, mec="k")
        ax.set_xlim(-0.5, 30.5)
        ax.set_ylim(-3.5, 3.5)
        ax.set_aspect("equal")
        ax.set_title(f"{world}, episode seed {ref['seed']} (layout {ref['layout']})", fontsize=9)
    axes[0, 0].legend(fontsize=8, ncol=len(tests), loc="upper left")
    axes[-1, 0].set_xlabel("x (m)   solid: reached the goal; dotted: did not; dashed: mover paths")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_robustness(results: dict, path: Path, labels: dict[str, str]) -> Path:
    """Success against LiDAR noise, obstacle speed and mover count, per world, with 95 % Wilson bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    factors = [
        ("lidar_noise_std", "LiDAR noise sigma (m)"),
        ("obstacle_speed_scale", "obstacle speed x"),
        ("num_dynamic_obstacles", "moving obstacles"),
    ]
    worlds = sorted({w for r in results.values() for w in r})
    fig, axes = plt.subplots(len(worlds), 3, figsize=(15, 4 * len(worlds)), squeeze=False)
    for i, world in enumerate(worlds):
        for j, (factor, xlabel) in enumerate(factors):
            ax = axes[i, j]
            for name, per_world in results.items():
                pts = per_world.get(world, {}).get(factor, [])
                if not pts:
                    continue
                x = [p["value"] for p in pts]
                ax.plot(
                    x,
                    [p["success_rate"] for p in pts],
                    marker="o",
                    color=SET_COLORS.get(name),
                    label=labels.get(name, name),
                )
                ax.fill_between(
                    x,
                    [p["success_ci95"][0] for p in pts],
                    [p["success_ci95"][1] for p in pts],
                    color=SET_COLORS.get(name),
                    alpha=0.15,
                    lw=0,
                )
            ax.set_title(f"{world}: success vs {xlabel}", fontsize=10)
            ax.set_xlabel(xlabel)
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_delta_lidar(path: Path, seed: int = 7, max_steps: int = 400) -> Path:
    """The paper's figure 3 on a real corridor flight: the current scan, the previous scan registered into the
    current ego frame, and their difference, at the step where a moving obstacle changes the scan the most."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lidar_delta.registration import clip_ranges, ego_motion, register_previous_scan
    from uav_sim.env import UavNavEnv

    from .baseline import FollowTheGapPolicy

    env = UavNavEnv(world="corridor", lidar_noise_std=0.0)
    policy = FollowTheGapPolicy(delta_lidar=True)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    g = env.geometry
    ang = g.angles()
    best = None
    for _ in range(max_steps):
        prev_ranges, st = env.last_ranges.copy(), env.sim.state
        prev_pose = (float(st.position[0]), float(st.position[1]), float(st.yaw))
        obs, _, term, trunc, _ = env.step(policy.act(obs))
        st = env.sim.state
        pose = (float(st.position[0]), float(st.position[1]), float(st.yaw))
        inc = ego_motion(prev_pose, pose)
        registered = register_previous_scan(prev_ranges, inc, g)
        cur = clip_ranges(env.last_ranges, g.range_max)
        delta = cur - clip_ranges(registered, g.range_max)
        movers = []
        for m in env.spec_world.movers:
            c = m.shape_at(st.time).center
            dx, dy = c[0] - pose[0], c[1] - pose[1]
            cs, sn = np.cos(pose[2]), np.sin(pose[2])
            movers.append((cs * dx + sn * dy, -sn * dx + cs * dy))
        near = [m for m in movers if np.hypot(*m) < g.range_max]
        on_mover = _mover_beams(near, ang, g.num_beams)
        score = float(np.abs(delta[on_mover]).mean()) if on_mover.any() else -1.0
        if best is None or score > best[0]:
            best = (
                score,
                cur,
                clip_ranges(prev_ranges, g.range_max),
                clip_ranges(registered, g.range_max),
                delta,
                near,
                inc,
            )
        if term or trunc:
            break
    env.close()
    _, cur, prev_raw, reg, delta, near, inc = best
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 6), gridspec_kw={"width_ratios": [1, 1.3]})
    for r, style, label in (
        (prev_raw, dict(color="0.7", s=4), "previous scan, as measured"),
        (reg, dict(color="tab:orange", s=6), "previous scan, registered (SE(2))"),
        (cur, dict(color="tab:blue", s=6), "current scan"),
    ):
        ok = r < g.range_max
        ax0.scatter(r[ok] * np.cos(ang[ok]), r[ok] * np.sin(ang[ok]), label=label, **style)
    for mx, my in near:
        ax0.add_patch(plt.Circle((mx, my), 0.35, fill=False, color="tab:red", lw=1.5))
    ax0.plot(0, 0, marker=">", color="k", ms=10)
    ax0.set_aspect("equal")
    ax0.set_title(
        f"ego frame (x forward); red circles: moving obstacles\nego motion dx={inc[0]:.3f} m, "
        f"dy={inc[1]:.3f} m, dyaw={np.degrees(inc[2]):.2f} deg",
        fontsize=10,
    )
    ax0.legend(fontsize=8, loc="lower left")
    ax0.grid(alpha=0.3)
    on_mover = _mover_beams(near, ang, g.num_beams)
    ax1.plot(np.degrees(ang), delta, color="k", lw=0.8)
    ax1.plot(np.degrees(ang), np.where(on_mover, delta, np.nan), color="tab:red", lw=2)
    lim = 3.0 * max(float(np.abs(delta[on_mover]).max()) if on_mover.any() else 0.0, 0.02)
    ax1.set_ylim(-lim, lim)
    ax1.set_xlabel("beam bearing (deg)")
    ax1.set_ylabel("Delta-LiDAR = current - registered previous (m)")
    ax1.set_title(
        "the difference: static surfaces cancel, the movers' beams (red) do not;\n"
        "the black spikes past the axis are occlusion edges, where a beam meets a new surface",
        fontsize=10,
    )
    ax1.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _mover_beams(movers_xy, angles: np.ndarray, num_beams: int, radius: float = 0.35) -> np.ndarray:
    """Beams whose bearing falls on one of the movers (cylinders of ``radius``, ego-frame centres)."""
    mask = np.zeros(num_beams, dtype=bool)
    for mx, my in movers_xy:
        d = float(np.hypot(mx, my))
        half = np.arcsin(min(1.0, radius / max(d, 1e-6)))
        off = (angles - np.arctan2(my, mx) + np.pi) % (2 * np.pi) - np.pi
        mask |= np.abs(off) <= half
    return mask


def plot_comparison_figures(out: Path, report: dict, runs, labels: dict[str, str]) -> list[Path]:
    """Learning bands (steps and wall time), figure-13 trajectories per world and the Delta-LiDAR picture."""
    from .compare import BASELINE, WORLDS, selected_checkpoint, test_file

    labels = {**labels, BASELINE: "follow-the-gap"}
    set_runs: dict[str, list[Path]] = {}
    for name, s in report["sets"].items():
        if name != BASELINE:
            set_runs[name] = [out / "runs" / f"{name}_s{seed}" for seed in s["seeds"]]
    figs = out / "figures"
    written = []
    if set_runs:
        main_sets = {k: v for k, v in set_runs.items() if not report["sets"][k].get("ablation")}
        written.append(plot_learning_bands(main_sets, labels, figs / "learning_curves_steps.png", "steps"))
        written.append(plot_learning_bands(main_sets, labels, figs / "learning_curves_wall_time.png", "wall"))
        written.append(plot_learning_bands(set_runs, labels, figs / "learning_curves_ablations.png", "steps"))
    for world in WORLDS:
        tests = {}
        for name in ("gru_delta", "gru", "lstm"):
            sel = selected_checkpoint(report, name, out)
            if sel:
                tests[name] = json.loads(test_file(out, f"{name}_s{sel[0]}", "best", world).read_text())
        b = test_file(out, BASELINE, None, world)
        if b.exists():
            tests[BASELINE] = json.loads(b.read_text())
        if tests:
            written.append(plot_trajectory_comparison(tests, labels, figs / f"trajectories_{world}.png"))
    written.append(plot_delta_lidar(figs / "delta_lidar.png"))
    return written
