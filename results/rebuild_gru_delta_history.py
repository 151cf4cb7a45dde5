"""Rebuild the training history of the shipped gru_delta policy from its run directory (one-off, kept for the record).

The run was trained in three phases resumed from each other's ``last.safetensors`` (see results/README.md):
phase 1 (obstacle curriculum, 0 -> 2.33 M steps, annealing towards 3 M), phase 2 (goal-radius curriculum,
-> 3.4 M) and phase 3 (the full task, -> 6 M). A phase-1 process that was meant to be stopped kept running to 3 M
in the same directory while phase 2 ran, so ``progress.csv`` and ``eval.csv`` hold the rows of both between 2.33 M
and 3.0 M. The rows of the shipped lineage are told apart by their learning rate (each phase anneals towards its
own total) and, for evaluations, by the TensorBoard event file of each process. The other process's rows are kept
separately as ``*_phase1_continued.csv``: it is a second, honest data point (phase 1 without the goal curriculum).

    ./deltanav env python results/rebuild_gru_delta_history.py runs/train/gru_delta_s0 results/gru_delta_training
"""

import csv
import glob
import sys
from pathlib import Path

LR0 = 3e-4
PHASES = [(2_334_720, 3_000_000), (3_407_872, 3_400_000), (10 ** 12, 6_000_000)]  # (last step, annealing total)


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
    files = sorted(glob.glob(str(run_dir / "tb" / "events.out.tfevents.*")), key=lambda p: int(p.split("tfevents.")[1].split(".")[0]))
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
    print(f"kept {len(keep)} progress rows of the lineage, {len(other)} of the continued phase 1; "
          f"{len(lineage)} + {len(continued)} evaluations -> {out_dir}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
