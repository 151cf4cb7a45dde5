"""``compare``: the paper's comparison (Table 2) of PPO-LSTM, PPO-GRU and PPO-GRU-Delta, plus the baseline.

    compare --seeds 0 1 --total-steps 1000000 --episodes 50 --out results
    compare --skip-train ...      # evaluate the runs already in --runs-dir (runs/train/<variant>_s<seed>/)

For each variant and seed it trains (unless the run exists and is complete, or ``--skip-train``), evaluates the
run's best checkpoint on the corridor and on the unseen noisy tunnel with the same held-out episode seeds,
and writes to ``--out``: ``<variant>_s<seed>.json`` (variant, seed, training_time_min, env_steps, param_count,
machine, evaluation results), ``baseline.json``, ``comparison.json`` and ``comparison.md`` (the Table-2-shaped
table with mean +- std across seeds), learning curves and trajectory plots. Whether Delta-LiDAR helps is read
off the table, not assumed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import VARIANTS

WORLDS = ("corridor", "tunnel")
ROWS = [  # (metric key, label, scale, format)
    ("success_rate", "success rate %", 100.0, "{:.1f}"),
    ("avg_distance_to_goal_m", "avg distance to goal (m)", 1.0, "{:.2f}"),
    ("avg_collisions", "avg collisions", 1.0, "{:.2f}"),
    ("trajectory_length_m", "trajectory length (m)", 1.0, "{:.1f}"),
    ("smoothness", "smoothness (rad)", 1.0, "{:.2f}"),
    ("frac_high_curvature", "share of kappa > 0.5", 1.0, "{:.3f}"),
]
LABELS = {"lstm": "PPO-LSTM", "gru": "PPO-GRU", "gru_delta": "PPO-GRU-Delta", "baseline": "follow-the-gap"}


def train_run(variant: str, seed: int, total_steps: int, run_dir: Path, extra: list[str]) -> None:
    from .train import main as train_main

    args = ["--variant", variant, "--seed", str(seed), "--total-steps", str(total_steps), "--out", str(run_dir),
            "--resume", *extra]
    print(f"compare: training {variant} seed {seed} for {total_steps} steps -> {run_dir}", flush=True)
    code = train_main(args)
    if code:
        raise SystemExit(f"compare: training {variant} seed {seed} failed ({code})")


def evaluate_run(policy, episodes: int, eval_seed: int) -> dict[str, Any]:
    from .evaluation import evaluate_policy

    out = {}
    for world in WORLDS:
        t0 = time.perf_counter()
        r = evaluate_policy(policy, world=world, episodes=episodes, seed=eval_seed)
        print(f"compare:   {world}: success {r['success_rate']:.0%}, collisions {r['avg_collisions']:.2f}/episode "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
        out[world] = r
    return out


def mean_std(values: list[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    return float(v.mean()), float(v.std())


def table(results: dict[str, list[dict]], world: str) -> list[str]:
    cols = [k for k in ("lstm", "gru", "gru_delta", "baseline") if results.get(k)]
    lines = [f"| metric ({world}) | " + " | ".join(LABELS[c] for c in cols) + " |",
             "| --- |" + " --- |" * len(cols)]
    for key, label, scale, fmt in ROWS:
        cells = []
        for c in cols:
            m, s = mean_std([r["eval"][world][key] * scale for r in results[c]])
            cells.append(f"{fmt.format(m)} +- {fmt.format(s)}" if len(results[c]) > 1 else fmt.format(m))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for key, label in (("training_time_min", "training time (min)"), ("env_steps", "env steps"),
                       ("param_count", "parameters")):
        cells = []
        for c in cols:
            vals = [r.get(key) for r in results[c] if r.get(key) is not None]
            if not vals:
                cells.append("-")
            elif key == "training_time_min":
                cells.append(f"{np.mean(vals):.1f}")
            else:
                cells.append(f"{int(np.mean(vals)):,}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append(f"| runs (seeds) | " + " | ".join(str(len(results[c])) for c in cols) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="compare", description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", nargs="+", default=["gru_delta", "gru", "lstm"], choices=sorted(VARIANTS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--total-steps", type=int, default=1_000_000)
    ap.add_argument("--train-arg", action="append", default=[], help="extra argument for train (repeatable)")
    ap.add_argument("--episodes", type=int, default=50, help="evaluation episodes per world and run")
    ap.add_argument("--eval-seed", type=int, default=2_000_000, help="first held-out episode seed")
    ap.add_argument("--runs-dir", default="runs/train")
    ap.add_argument("--out", default="results")
    ap.add_argument("--skip-train", action="store_true", help="only evaluate runs that exist")
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args(argv)

    from .checkpoint import LearnedPolicy
    from .evaluation import plot_trajectories
    from .plots import plot_runs

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, list[dict]] = {}
    run_dirs = []
    for variant in args.variants:
        for seed in args.seeds:
            run_dir = Path(args.runs_dir) / f"{variant}_s{seed}"
            summary = run_dir / "summary.json"
            done = summary.exists() and json.loads(summary.read_text()).get("env_steps", 0) >= args.total_steps
            if not done and not args.skip_train:
                train_run(variant, seed, args.total_steps, run_dir, args.train_arg)
            ckpt = run_dir / "best.safetensors"
            if not ckpt.exists():
                ckpt = run_dir / "last.safetensors"
            if not ckpt.exists():
                print(f"compare: no checkpoint in {run_dir}, skipped", file=sys.stderr)
                continue
            run_dirs.append(run_dir)
            meta = json.loads(summary.read_text()) if summary.exists() else {}
            print(f"compare: evaluating {variant} seed {seed} ({ckpt.name})", flush=True)
            policy = LearnedPolicy.from_checkpoint(ckpt)
            ev = evaluate_run(policy, args.episodes, args.eval_seed)
            rec = {"variant": variant, "seed": seed, "checkpoint": str(ckpt),
                   "training_time_min": meta.get("training_time_min"), "env_steps": meta.get("env_steps"),
                   "param_count": meta.get("param_count"), "machine": meta.get("machine"),
                   "train_env_kwargs": meta.get("env_kwargs"), "eval": ev}
            (out / f"{variant}_s{seed}.json").write_text(json.dumps(rec, indent=1, default=str))
            results.setdefault(variant, []).append(rec)
            if seed == args.seeds[0]:
                for world in WORLDS:
                    plot_trajectories(ev[world], str(out / f"trajectories_{variant}_{world}.png"))
    if not args.no_baseline:
        from .baseline import FollowTheGapPolicy

        print("compare: evaluating the follow-the-gap baseline", flush=True)
        ev = evaluate_run(FollowTheGapPolicy(), args.episodes, args.eval_seed)
        rec = {"variant": "baseline", "seed": None, "eval": ev}
        (out / "baseline.json").write_text(json.dumps(rec, indent=1, default=str))
        results["baseline"] = [rec]
        for world in WORLDS:
            plot_trajectories(ev[world], str(out / f"trajectories_baseline_{world}.png"))
    if run_dirs:
        plot_runs(run_dirs, out / "learning_curves")
    lines = ["# Comparison (design.md section 6 metrics)", "",
             f"Each learned row: mean +- std across seeds {args.seeds} of the run's best checkpoint, each evaluated on "
             f"{args.episodes} held-out episodes per world (seeds {args.eval_seed}...). Training budget "
             f"{args.total_steps:,} env steps per run. Generated by `compare {' '.join(argv or sys.argv[1:])}`.", ""]
    for world in WORLDS:
        lines += table(results, world) + [""]
    (out / "comparison.md").write_text("\n".join(lines))
    (out / "comparison.json").write_text(json.dumps(
        {k: [{kk: vv for kk, vv in r.items() if kk != "eval"} | {
            "eval": {w: {m: r["eval"][w][m] for m in r["eval"][w] if m not in ("per_episode", "trajectories")}
                     for w in WORLDS}} for r in v] for k, v in results.items()}, indent=1, default=str))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
