"""``./deltanav demo``: fly the shipped PPO-GRU-Delta policy through one corridor episode and write ``runs/<name>/``.

Until the node graph runs the demo, the flight happens in-process through the same env the policy was trained
in; when no trained checkpoint is shipped yet it flies the follow-the-gap baseline and says so.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="deltanav demo", description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", default="gru_delta", help="shipped name, checkpoint path or 'baseline'")
    ap.add_argument("--world", default="corridor", choices=["corridor", "tunnel"])
    ap.add_argument("--seed", type=int, default=2026, help="episode seed (world, start, goal, movers)")
    ap.add_argument("--name", default=None, help="run name (default demo-<time>)")
    ap.add_argument("--runs-dir", default="runs")
    args = ap.parse_args(argv)

    from .checkpoint import CheckpointError
    from .evaluate import load_policy
    from .evaluation import evaluate_policy, plot_trajectories

    try:
        policy = load_policy(args.policy)
        label = args.policy
    except CheckpointError as e:
        print(f"demo: {e}\ndemo: flying the follow-the-gap baseline instead", file=sys.stderr)
        policy, label = load_policy("baseline"), "baseline"
    out = Path(args.runs_dir) / (args.name or time.strftime("demo-%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"demo: {label} on the {args.world}, seed {args.seed} -> {out}/", flush=True)

    def progress(i, m):
        print(f"demo: episode done: {'reached the goal' if m['success'] else 'goal not reached'} in {m['steps']} steps, "
              f"{m['collisions']} collisions, path {m['trajectory_length_m']:.1f} m", flush=True)

    result = evaluate_policy(policy, world=args.world, episodes=1, seed=args.seed, progress=progress)
    result["policy"] = label
    result["mode"] = "in-process"
    plot_trajectories(result, str(out / "trajectory.png"))
    (out / "metrics.json").write_text(json.dumps({k: v for k, v in result.items() if k != "trajectories"}, indent=2))
    (out / "trajectory.json").write_text(json.dumps(result["trajectories"]))
    print(f"demo: wrote {out / 'metrics.json'} and {out / 'trajectory.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
