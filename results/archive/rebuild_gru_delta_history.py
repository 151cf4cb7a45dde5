"""Rebuild the training history of the shipped gru_delta policy from its run directory (one-off, kept for the record).

The run was trained in three phases resumed from each other's ``last.safetensors`` (see results/README.md):
phase 1 (obstacle curriculum, 0 -> 2.33 M steps, annealing towards 3 M), phase 2 (goal-radius curriculum,
-> 3.4 M) and phase 3 (the full task, -> 6 M). A phase-1 process that was meant to be stopped kept running to 3 M
in the same directory while phase 2 ran, so ``progress.csv`` and ``eval.csv`` hold the rows of both between 2.33 M
and 3.0 M. The rows of the shipped lineage are told apart by their learning rate (each phase anneals towards its
own total) and, for evaluations, by the TensorBoard event file of each process. The other process's rows are kept
separately as ``*_phase1_continued.csv``: it is a second, honest data point (phase 1 without the goal curriculum).

    ./deltanav env python results/archive/rebuild_gru_delta_history.py runs/train/gru_delta_s0 results/archive/gru_delta_training
"""

import csv
import glob
import sys
from pathlib import Path

LR0 = 3e-4
PHASES = [(2_334_720, 3_000_000), (3_407_872, 3_400_000), (10**12, 6_000_000)]  # (last step, annealing total)


def lineage_total(steps: int) -> int:
    return next(total for last, total in PHASES if steps <= last)


def main(run: str, out: str) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_dir, out_dir = Path(run), Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = list(csv.DictReader(open(run_dir / "progress.csv")))
    keep, other = [], []
    for r in rows:
        s, lr = int(r["steps"]), float(r["learning_rate"])
        expected = LR0 * (1 - (s - 8192) / lineage_total(s))
        (keep if abs(lr - expected) <= 0.03 * LR0 else other).append(r)
    for name, data in (("progress.csv", keep), ("progress_phase1_continued.csv", other)):
        with open(out_dir / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(sorted(data, key=lambda r: int(r["steps"])))
    # evaluations: one TensorBoard event file per process, in start order (phase 1, phase 2, phase 3)
    files = sorted(
        glob.glob(str(run_dir / "tb" / "events.out.tfevents.*")),
        key=lambda p: int(p.split("tfevents.")[1].split(".")[0]),
    )
    evals = []
    for i, path in enumerate(files):
        ea = EventAccumulator(path)
        ea.Reload()
        tags = [t for t in ea.Tags()["scalars"] if t.startswith("eval/")]
        by_step: dict[int, dict] = {}
        for t in tags:
            for e in ea.Scalars(t):
                by_step.setdefault(e.step, {"steps": e.step, "process": i + 1})[t[5:]] = e.value
        evals += list(by_step.values())
    start2 = PHASES[0][0]
    lineage = [e for e in evals if (e["process"] == 1 and e["steps"] <= start2) or e["process"] > 1]
    continued = [e for e in evals if e["process"] == 1 and e["steps"] > start2]
    for name, data in (("eval.csv", lineage), ("eval_phase1_continued.csv", continued)):
        if not data:
            continue
        fields = sorted({k for e in data for k in e})
        with open(out_dir / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(sorted(data, key=lambda e: e["steps"]))
    print(
        f"kept {len(keep)} progress rows of the lineage, {len(other)} of the continued phase 1; "
        f"{len(lineage)} + {len(continued)} evaluations -> {out_dir}"
    )


if __name__ == "__main__":
    main(*sys.argv[1:3])


def plot_eval(out: str) -> None:
    """Held-out success and final distance of the shipped lineage over training, phases marked (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out)
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    for name, style, label in (
        ("eval.csv", "-o", "shipped lineage"),
        ("eval_phase1_continued.csv", "--x", "phase 1 continued (no goal curriculum)"),
    ):
        path = out_dir / name
        if not path.exists():
            continue
        rows = list(csv.DictReader(open(path)))
        steps = [int(float(r["steps"])) / 1e6 for r in rows]
        axes[0].plot(steps, [100 * float(r["success_rate"]) for r in rows], style, ms=3, label=label)
        axes[1].plot(steps, [float(r["distance_to_goal_m"]) for r in rows], style, ms=3, label=label)
    for ax, title in zip(
        axes, ("held-out success (%), 20 episodes, goal radius 0.5 m", "final distance to the goal (m)")
    ):
        for x, name in ((0.0, "1: obstacle curriculum"), (2.33, "2: goal-radius curriculum"), (3.41, "3: full task")):
            ax.axvline(x, color="0.7", lw=0.8)
            ax.text(x + 0.03, ax.get_ylim()[1] * 0.92 if ax.get_ylim()[1] > 0 else 1, name, fontsize=7, color="0.4")
        ax.set_xlabel("env steps (millions)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle("PPO-GRU-Delta, seed 0: periodic deterministic evaluation on held-out seeds", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "eval_curve.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__" and len(sys.argv) > 2:
    plot_eval(sys.argv[2])
