"""``evaluate``: Table 2 metrics of a policy (docs/design.md sections 1 and 6).

    evaluate --policy gru_delta --world tunnel --episodes 50 --seed 0 --json out.json [--plot traj.png]
    evaluate --policy runs/train/gru_delta_s0/best.safetensors --world corridor --env-arg lidar_noise_std=0.03

``--policy`` is a checkpoint path, a shipped name (gru_delta, gru, lstm: ``checkpoints/<name>.safetensors``
beside this module) or ``baseline`` (follow-the-gap).
The episodes are run by ``ppo_gru_agent.evaluation.evaluate_policy``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from . import VARIANTS
from uav_common.cli import ArgumentParser, int_range, output_file

from .checkpoint import CheckpointError, LearnedPolicy
from .cli_args import add_env_arg, policy_spec
from .train import parse_env_args

SHIPPED_DIR = Path(__file__).resolve().parent / "checkpoints"


def shipped_checkpoint(name: str) -> Path:
    """Path of a shipped checkpoint (installed as package data, beside this module)."""
    path = SHIPPED_DIR / f"{name}.safetensors"
    if not path.is_file():
        raise CheckpointError(f"no shipped checkpoint {name!r} in {SHIPPED_DIR}")
    return path


def load_policy(spec: str, env_kwargs: dict[str, Any] | None = None):
    """``baseline`` | shipped variant name | checkpoint path -> a Policy (reset(), act(obs)).
    ``env_kwargs`` only matter to the baseline (it reads the observation layout the env will produce)."""
    if spec == "baseline":
        from .baseline import FollowTheGapPolicy

        return FollowTheGapPolicy(delta_lidar=bool((env_kwargs or {}).get("delta_lidar", False)))
    if spec in VARIANTS and not Path(spec).exists():
        path = shipped_checkpoint(spec)
    else:
        path = Path(spec)
    return LearnedPolicy.from_checkpoint(path)


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--policy",
        required=True,
        type=policy_spec,
        help="checkpoint path, shipped name (gru_delta, gru, lstm) or 'baseline'",
    )
    p.add_argument("--world", choices=["corridor", "tunnel"], default="corridor")
    p.add_argument("--episodes", type=int_range(1, 1_000_000), default=50)
    p.add_argument("--seed", type=int_range(0), default=0, help="seed of the first episode (episode i uses seed+i)")
    add_env_arg(p, "env kwarg of design.md section 4 (repeatable), value parsed with ast.literal_eval")
    p.add_argument("--json", dest="json_path", default=None, type=output_file, help="write the metrics here")
    p.add_argument("--plot", default=None, type=output_file, help="write a trajectory plot (PNG) here")
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="no progress bar (episodes done, ETA) on stderr"
    )
    return p


def episode_progress(episodes: int):
    """A tqdm bar on stderr over the episodes (done, rate, ETA, successes so far) and the per-episode callback
    of :func:`evaluation.evaluate_policy` that advances it."""
    from tqdm import tqdm

    bar = tqdm(total=episodes, unit="episode", desc="evaluate", dynamic_ncols=True, mininterval=1.0)
    successes = 0

    def progress(i: int, m: dict[str, Any]) -> None:
        nonlocal successes
        successes += bool(m.get("success"))
        bar.set_postfix_str(f"{successes}/{i + 1} reached the goal", refresh=False)
        bar.update(1)

    return bar, progress


def check_env_kwargs(world: str, env_kwargs: dict[str, Any]) -> str | None:
    """The reason the env refuses these kwargs, or None: asked before the first episode, not during it."""
    from uav_sim.env import UavNavEnv

    try:
        UavNavEnv(**{**env_kwargs, "world": world}).close()
    except (TypeError, ValueError) as e:
        return str(e)
    return None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cli_env = parse_env_args(args.env_arg)
    try:
        policy = load_policy(args.policy, cli_env)
    except (CheckpointError, OSError) as e:
        print(f"evaluate: --policy {args.policy}: {e}", file=sys.stderr)
        return 2
    env_kwargs: dict[str, Any] = {**(getattr(policy, "env_kwargs", None) or {}), **cli_env}
    reason = check_env_kwargs(args.world, env_kwargs)
    if reason:
        print(f"evaluate: --env-arg: {reason}", file=sys.stderr)
        return 2
    from .evaluation import METRIC_KEYS, evaluate_policy, plot_trajectories

    bar, progress = episode_progress(args.episodes) if args.progress else (None, None)
    try:
        result = evaluate_policy(
            policy, world=args.world, episodes=args.episodes, seed=args.seed, env_kwargs=env_kwargs, progress=progress
        )
    finally:
        if bar is not None:
            bar.close()
    result.setdefault("policy", getattr(policy, "name", args.policy))
    if args.json_path:
        Path(args.json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json_path).write_text(json.dumps(result, indent=2, default=str))
    if args.plot:
        plot_trajectories(result, args.plot)
    print(f"evaluate: policy={result.get('policy')} world={args.world} episodes={args.episodes} seed={args.seed}")
    for k in METRIC_KEYS:
        if k in result:
            std = result.get(f"{k}_std")
            print(f"  {k:24s} {result[k]:10.4g}" + (f"  (std {std:.3g})" if isinstance(std, (int, float)) else ""))
    if args.json_path:
        print(f"  -> {args.json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
