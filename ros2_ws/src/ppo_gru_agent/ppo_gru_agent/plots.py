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
    for k in (rows[0].keys() if rows else []):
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
        seg = y[max(0, i - window + 1):i + 1]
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
