"""Held-out validation success against training wall time for the from-scratch attempts (run from the repository
root: ``./deltanav env python results/archive/gru_delta_from_scratch/plot_validation.py``)."""

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
RUNS = {  # label: (eval csv, progress csv, wall time already spent before this stage, min)
    "seed 7, stage 1: guided corridor (validated on the paper corridor)": (
        "stage1_eval.csv",
        "stage1_progress.csv",
        0.0,
    ),
    "seed 7, stage 2: narrowing, from stage 1's 1.25 M": ("stage2_eval.csv", "stage2_progress.csv", 28.1),
    "s8: guided + narrowing from step 0 (the shipped policy)": ("s8_eval.csv", "s8_progress.csv", 0.0),
    "s9: s8 + shorter guide, KL limit, lr to 0": ("s9_eval.csv", "s9_progress.csv", 0.0),
    "s10: s8's recipe, seed 10": ("s10_eval.csv", "s10_progress.csv", 0.0),
    "s8b: s8's recipe and seed, rollout actors": ("s8b_eval.csv", "s8b_progress.csv", 0.0),
    "s8c: s8's recipe and seed, gru_sequence backward, fused Adam": ("s8c_eval.csv", "s8c_progress.csv", 0.0),
}


def minutes_at(progress: Path) -> dict[int, float]:
    return {int(r["steps"]): float(r["time_s"]) / 60.0 for r in csv.DictReader(open(progress))}


def main() -> None:
    fig, ax = plt.subplots(figsize=(8, 6))
    for label, (ev, pr, offset) in RUNS.items():
        if not (HERE / ev).exists():
            continue
        at = minutes_at(HERE / pr)
        rows = list(csv.DictReader(open(HERE / ev)))
        xs = [offset + at[int(r["steps"])] for r in rows if int(r["steps"]) in at]
        ys = [100 * float(r["success_rate"]) for r in rows if int(r["steps"]) in at]
        ax.plot(xs, ys, marker="o", label=label)
    ax.axvline(45, color="k", ls="--", lw=1)
    ax.axhline(90, color="grey", ls=":", lw=1)
    ax.set_xlabel("training wall time (min, 2-core machine)")
    ax.set_ylabel("validation success (%, 20 episodes)")
    ax.set_ylim(0, 125)
    ax.set_yticks(range(0, 101, 20))
    ax.set_title("gru_delta from scratch: held-out validation (narrowed corridor unless noted)")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14))  # below: the curves fill the top
    fig.tight_layout()
    fig.savefig(HERE / "validation_vs_wall_time.png", dpi=110)
    print(HERE / "validation_vs_wall_time.png")


if __name__ == "__main__":
    main()
