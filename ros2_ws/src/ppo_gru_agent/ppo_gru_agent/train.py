"""``train``: recurrent PPO on deltanav in one process (+ env worker subprocesses).

    train --variant gru_delta --total-steps 3000000 --seed 0 --out runs/train/gru_delta_s0
    train --out runs/train/gru_delta_s0 --resume            # continue after a kill / to a larger budget

Outputs in ``--out``: ``last.safetensors`` (training checkpoint with optimiser state, rewritten atomically
after every update, so a kill loses at most the update in progress), ``best.safetensors`` (best periodic
deterministic evaluation on held-out seeds from ``--eval-seed``, by success rate then mean return), ``progress.csv``
(one row per update), ``eval.csv``, ``tb/`` (TensorBoard), ``summary.json``.

Training runs whole updates (``num_envs * rollout_steps`` steps each), so the final step count is
``total_steps`` rounded up to a whole update. Worker processes need the packages importable, i.e. on
``PYTHONPATH`` (as ``./deltanav run`` and colcon's setup do).
"""
from __future__ import annotations

import argparse
import ast
import csv
import dataclasses
import functools
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from . import VARIANTS
from .checkpoint import (CheckpointError, LearnedPolicy, build_model, check_output_dir, load_checkpoint,
                         load_optimizer_state, remove_stale_temporaries, save_checkpoint)
from .cli_args import MODEL_TYPES, TRAIN_TYPES, env_arg, ppo_types
from .dataclass_args import add_dataclass_args, given_fields
from .model import ModelConfig, count_parameters
from .ppo import PPOConfig, RecurrentPPO
from .vec_env import EpisodeTracker, make_env

OBSERVATION_ENV_KWARGS = ("action_layout", "delta_registration")
"""Env kwargs given with --env-arg that a checkpoint carries into evaluation (its ``policy_env_kwargs``)."""

EVAL_SEED_BASE = 1_000_000
"""Held-out evaluation seeds start here; training episodes never use seeds >= this."""

CSV_FIELDS = ["update", "steps", "time_s", "sps", "episodes", "ep_reward_mean", "ep_length_mean",
              "success_rate", "collisions_per_episode", "trajectory_length_m", "smoothness",
              "smoothness_penalty", "entropy", "value_loss", "policy_loss", "approx_kl", "clip_frac",
              "explained_variance", "std", "learning_rate", "grad_norm", "imitation_loss", "guide_coef",
              "rollout_time_s", "update_time_s"]


@dataclasses.dataclass
class TrainConfig:
    """Run-level options of ``train`` (the PPO hyper-parameters are in PPOConfig)."""

    variant: str = "gru_delta"
    """gru_delta (GRU + Delta-LiDAR), gru (GRU, no delta) or lstm (LSTM, no delta)."""
    env_id: str = "deltanav/Corridor-v0"
    """gymnasium id to train on; deltanav/* ids get the variant's env kwargs (delta_lidar)."""
    seed: int = 0
    """Seed of torch, the minibatch shuffling and the training episodes."""
    out: str = ""
    """Output directory (default runs/train/<variant>_s<seed>)."""
    resume: bool = False
    """Continue from <out>/last.safetensors (weights, optimiser, normaliser, counters)."""
    init_from: str = ""
    """Fine-tune: start from this checkpoint's weights and observation normaliser (e.g. a shipped policy) with a
    fresh optimiser and counters from 0, so the options given now (env args, learning rate) apply in full.
    Ignored when ``--resume`` finds a checkpoint of this run."""
    eval_every: int = 100_000
    """Deterministic evaluation every this many env steps (0: only at the end)."""
    eval_episodes: int = 10
    """Episodes per evaluation, on seeds eval_seed, eval_seed + 1, ..."""
    eval_seed: int = EVAL_SEED_BASE
    """First seed of the periodic evaluation (the validation set that picks best.safetensors); >= 1_000_000,
    which training episodes never use."""
    tensorboard: bool = True
    """Write TensorBoard event files under <out>/tb."""
    progress: bool = True
    """Show a tqdm progress bar."""


def parse_env_args(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings -> kwargs; values are Python literals when they parse, else strings."""
    out: dict[str, Any] = {}
    for it in items or []:
        if "=" not in it:
            raise SystemExit(f"--env-arg wants KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k.strip()] = v
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="train", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_dataclass_args(p, TrainConfig, choices={"variant": sorted(VARIANTS)}, types=TRAIN_TYPES)
    p.add_argument("--env-arg", action="append", default=[], metavar="KEY=VALUE", type=env_arg,
                   help="env kwarg (repeatable), value parsed with ast.literal_eval")
    add_dataclass_args(p, PPOConfig, aliases={"num_workers": ["--workers"]}, types=ppo_types())
    add_dataclass_args(p, ModelConfig, skip={"obs_dim", "action_dim", "rnn_type", "mlp_hidden"}, types=MODEL_TYPES)
    return p


def machine_info() -> dict[str, Any]:
    return {"node": platform.node(), "system": platform.platform(), "processor": platform.processor(),
            "python": platform.python_version(), "torch": torch.__version__, "cpu_count": os.cpu_count(),
            "device": "cpu"}


# -------------------------------------------------------------------------------------- evaluation
def evaluate(policy: LearnedPolicy, env_id: str, env_kwargs: dict, episodes: int,
             seed_base: int = EVAL_SEED_BASE) -> dict[str, float]:
    """Deterministic episodes on held-out seeds; the training-time model-selection metric."""
    env = make_env(env_id, env_kwargs)
    eps = []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed_base + i)
            policy.reset()
            tr = EpisodeTracker()
            while True:
                obs, r, term, trunc, info = env.step(policy.act(obs))
                tr.add(r, info)
                if term or trunc:
                    eps.append(tr.finish(info, term, trunc))
                    break
    finally:
        env.close()
    return summarize_episodes(eps)


def summarize_episodes(eps: list[dict]) -> dict[str, float]:
    def mean(key):
        vals = [e[key] for e in eps if key in e]
        return float(np.mean(vals)) if vals else float("nan")
    return {"episodes": len(eps), "ep_reward_mean": mean("return"), "ep_length_mean": mean("length"),
            "success_rate": mean("success"), "collisions_per_episode": mean("collisions"),
            "trajectory_length_m": mean("path_length"), "smoothness": mean("smoothness"),
            "smoothness_penalty": mean("smoothness_penalty"), "distance_to_goal_m": mean("distance_to_goal")}


def _score(ev: dict) -> tuple[float, float]:
    s, r = ev.get("success_rate", float("nan")), ev.get("ep_reward_mean", float("nan"))
    return (-math.inf if math.isnan(s) else s, -math.inf if math.isnan(r) else r)


# -------------------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    run_given = given_fields(args, TrainConfig)
    ppo_given = given_fields(args, PPOConfig)
    env_args = parse_env_args(args.env_arg)

    tcfg = TrainConfig(**run_given)
    out = Path(tcfg.out or f"runs/train/{tcfg.variant}_s{tcfg.seed}")
    last_path, best_path = out / "last.safetensors", out / "best.safetensors"
    for path in (last_path, best_path, last_path.with_suffix(".json"), best_path.with_suffix(".json")):
        remove_stale_temporaries(path)  # what a run killed mid-save left

    # ---- resume: stored settings are the base, options given now override them
    resume_tensors, resume_meta = None, None
    if tcfg.resume and last_path.exists():
        try:
            resume_tensors, resume_meta = load_checkpoint(last_path)
        except CheckpointError as e:
            print(f"train: cannot resume: {e}", file=sys.stderr)
            return 2
        stored_run = resume_meta.get("train_config", {})
        tcfg = TrainConfig(**{**stored_run, **run_given, "resume": True, "out": str(out)})
        ppo_cfg = PPOConfig(**{**resume_meta.get("config", {}), **ppo_given})
        env_args = {**resume_meta.get("cli_env_kwargs", {}), **env_args}
    else:
        if tcfg.resume:
            print(f"train: --resume: no {last_path}, starting fresh")
        ppo_cfg = PPOConfig(**ppo_given)
    if tcfg.eval_seed < EVAL_SEED_BASE:
        raise SystemExit(f"--eval-seed must be >= {EVAL_SEED_BASE} (training episodes use the seeds below it)")
    if tcfg.variant not in VARIANTS:
        raise SystemExit(f"--variant must be one of {sorted(VARIANTS)}")
    rnn_type, variant_env = VARIANTS[tcfg.variant]
    deltanav = tcfg.env_id.startswith("deltanav/")
    policy_env_kwargs = dict(variant_env) if deltanav else {}
    for key in OBSERVATION_ENV_KWARGS:  # they shape what the policy sees, so evaluation must build the same
        if key in env_args:
            policy_env_kwargs[key] = env_args[key]
    env_kwargs = {**(variant_env if deltanav else {}), **env_args}
    try:  # a read-only or full output folder: say so now, not at the first checkpoint after minutes of work
        check_output_dir(out)
    except OSError as e:
        print(f"train: {e}", file=sys.stderr)
        return 2
    try:  # an env option the env refuses: say so here, not as a traceback from every env worker
        make_env(tcfg.env_id, env_kwargs).close()
    except (TypeError, ValueError) as e:
        print(f"train: the env refuses {env_kwargs}: {e}", file=sys.stderr)
        return 2

    # ---- learner
    env_fns = [functools.partial(make_env, tcfg.env_id, env_kwargs) for _ in range(ppo_cfg.num_envs)]
    model_given = given_fields(args, ModelConfig)
    init_tensors, init_meta = None, None
    if resume_meta is None and tcfg.init_from:
        try:
            init_tensors, init_meta = load_checkpoint(tcfg.init_from)
        except CheckpointError as e:
            print(f"train: cannot start from {tcfg.init_from}: {e}", file=sys.stderr)
            return 2
    base_meta = resume_meta if resume_meta is not None else init_meta
    # the lineage of a fine-tune: its counters start from 0, so what it started from is kept in the metadata
    init_from = (resume_meta or {}).get("init_from") or (
        {"path": tcfg.init_from, "steps": init_meta.get("steps"), "wall_time_s": init_meta.get("wall_time_s"),
         "init_from": init_meta.get("init_from")} if init_meta is not None else None)
    if base_meta is not None:  # the stored model options are the base, as for the PPO ones
        model_given = {**{k: v for k, v in base_meta.get("model_overrides", {}).items()}, **model_given}
    guide_fn = None
    if ppo_cfg.guide == "baseline":  # labels the observations of this variant's layout (delta or not)
        from .baseline import FollowTheGapPolicy
        guide_fn = functools.partial(FollowTheGapPolicy, delta_lidar=bool(env_kwargs.get("delta_lidar", False)))
    agent = RecurrentPPO(ppo_cfg, ModelConfig(rnn_type=rnn_type, **model_given), env_fns, seed=tcfg.seed,
                         guide_fn=guide_fn)
    wall_before = 0.0
    best_score: tuple[float, float] = (-math.inf, -math.inf)
    next_eval = tcfg.eval_every
    if resume_meta is not None:
        model, norm = build_model(resume_tensors, resume_meta, str(last_path))
        if model.cfg != agent.model_cfg:
            agent.close()  # its env workers are running already
            raise SystemExit(f"train: checkpoint model {model.cfg} does not match this run {agent.model_cfg}")
        agent.model.load_state_dict(model.state_dict())
        agent.obs_norm = norm
        load_optimizer_state(agent.optimizer, resume_tensors, resume_meta)
        agent.global_step = int(resume_meta["steps"])
        agent.num_updates = int(resume_meta["num_updates"])
        agent.episodes_done = int(resume_meta.get("episodes", 0))
        wall_before = float(resume_meta.get("wall_time_s", 0.0))
        best_score = tuple(resume_meta.get("best_score", best_score))  # type: ignore[assignment]
        next_eval = int(resume_meta.get("next_eval", next_eval))
        while tcfg.eval_every and next_eval <= agent.global_step:  # a finished run evaluated its last step already
            next_eval += tcfg.eval_every
        print(f"train: resumed {last_path} at step {agent.global_step} (update {agent.num_updates})")
    elif init_meta is not None:
        try:
            model, norm = build_model(init_tensors, init_meta, tcfg.init_from)
            if model.cfg != agent.model_cfg:
                raise CheckpointError(f"it holds model {model.cfg}, this run builds {agent.model_cfg}")
        except CheckpointError as e:
            agent.close()  # its env workers are running already
            print(f"train: cannot start from {tcfg.init_from}: {e}", file=sys.stderr)
            return 2
        agent.model.load_state_dict(model.state_dict())
        agent.obs_norm = norm
        print(f"train: starting from the weights of {tcfg.init_from} ({init_meta.get('steps', '?')} steps)")
    params = count_parameters(agent.model)

    # ---- logs (drop rows that a kill left beyond the checkpoint)
    csv_path, eval_csv = out / "progress.csv", out / "eval.csv"
    for path in (csv_path, eval_csv):
        if path.exists():
            rows = list(csv.DictReader(open(path)))
            keep = [r for r in rows if int(float(r["steps"])) <= agent.global_step] if resume_meta else []
            if len(keep) != len(rows) or not resume_meta:
                with open(path, "w", newline="") as f:
                    if keep:
                        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
                        w.writeheader()
                        w.writerows(keep)
    writer = None
    if tcfg.tensorboard:
        from torch.utils.tensorboard import SummaryWriter
        writer = SummaryWriter(str(out / "tb"), purge_step=agent.global_step if resume_meta else None)

    def meta(kind: str) -> dict[str, Any]:
        return {
            "kind": kind, "variant": tcfg.variant, "name": tcfg.variant, "rnn_type": rnn_type,
            "env_id": tcfg.env_id, "env_kwargs": env_kwargs, "cli_env_kwargs": env_args, "model_overrides": model_given,
            "policy_env_kwargs": policy_env_kwargs,
            "observation_layout": agent.envs.observation_layout, "obs_dim": agent.model_cfg.obs_dim,
            "action_layout": env_kwargs.get("action_layout", "px4_4" if deltanav else None),
            "action_dim": agent.model_cfg.action_dim, "steps": agent.global_step,
            "num_updates": agent.num_updates, "episodes": agent.episodes_done, "seed": tcfg.seed,
            "wall_time_s": wall_before + (time.time() - t_start), "config": dataclasses.asdict(ppo_cfg),
            "train_config": dataclasses.asdict(tcfg), "policy_version": agent.num_updates,
            "best_score": list(best_score), "next_eval": next_eval, "machine": machine_info(),
            "init_from": init_from,
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }

    def run_eval() -> dict[str, float]:
        pol = LearnedPolicy(agent.model, agent.obs_norm, {"variant": tcfg.variant})
        # held-out evaluation always flies the full world, whatever curriculum the training envs follow
        eval_kwargs = {k: v for k, v in env_kwargs.items()
                       if k not in ("curriculum_steps", "goal_radius_start", "goal_curriculum_steps")}
        ev = evaluate(pol, tcfg.env_id, eval_kwargs, tcfg.eval_episodes, tcfg.eval_seed)
        agent.model.train()
        return ev

    def log_eval(ev: dict) -> None:
        row = {"steps": agent.global_step, "update": agent.num_updates, **ev}
        new = not eval_csv.exists() or eval_csv.stat().st_size == 0
        with open(eval_csv, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row.keys()))
            if new:
                w.writeheader()
            w.writerow(row)
        if writer:
            for k, v in ev.items():
                writer.add_scalar(f"eval/{k}", v, agent.global_step)

    t_start = time.time()
    print(f"train: variant={tcfg.variant} rnn={rnn_type} env={tcfg.env_id} kwargs={env_kwargs} "
          f"obs_dim={agent.model_cfg.obs_dim} params={params['total']:,} out={out}")
    print(f"train: {ppo_cfg.num_envs} envs x {ppo_cfg.rollout_steps} steps = {ppo_cfg.steps_per_update()} "
          f"steps/update on {agent.envs.num_workers} workers, {ppo_cfg.total_steps:,} steps total")
    bar = None
    if tcfg.progress:
        from tqdm import tqdm
        bar = tqdm(total=ppo_cfg.total_steps, initial=min(agent.global_step, ppo_cfg.total_steps),
                   unit="step", dynamic_ncols=True, mininterval=1.0)
    last_eval: dict[str, float] | None = None
    interrupted = False
    steps_at_start = agent.global_step
    try:
        while agent.global_step < ppo_cfg.total_steps:
            t_upd = time.time()
            roll = agent.collect_rollout()
            upd = agent.update()
            ep = summarize_episodes(roll["episodes"])
            recent = summarize_episodes(list(agent.recent))
            dt = time.time() - t_upd
            row = {"update": agent.num_updates, "steps": agent.global_step,
                   "time_s": round(wall_before + time.time() - t_start, 2),
                   "sps": round(ppo_cfg.steps_per_update() / max(dt, 1e-9), 1),
                   **{k: ep[k] for k in ("episodes", "ep_reward_mean", "ep_length_mean", "success_rate",
                                         "collisions_per_episode", "trajectory_length_m", "smoothness",
                                         "smoothness_penalty")},
                   **{k: upd[k] for k in ("entropy", "value_loss", "policy_loss", "approx_kl", "clip_frac",
                                          "explained_variance", "std", "learning_rate", "grad_norm",
                                          "imitation_loss", "guide_coef")},
                   "rollout_time_s": round(roll["rollout_time"], 3), "update_time_s": round(upd["update_time"], 3)}
            new = not csv_path.exists() or csv_path.stat().st_size == 0
            with open(csv_path, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
                if new:
                    w.writeheader()
                w.writerow(row)
            if writer:
                for k, v in row.items():
                    if k not in ("update", "steps") and isinstance(v, (int, float)) and not math.isnan(v):
                        writer.add_scalar(f"train/{k}", v, agent.global_step)
            if bar:
                bar.update(min(agent.global_step, ppo_cfg.total_steps) - bar.n)
                bar.set_postfix(sps=f"{row['sps']:.0f}", succ=f"{recent['success_rate']:.2f}",
                                R=f"{recent['ep_reward_mean']:.0f}", refresh=False)

            if tcfg.eval_every and agent.global_step >= next_eval and agent.global_step < ppo_cfg.total_steps:
                last_eval = run_eval()
                log_eval(last_eval)
                while next_eval <= agent.global_step:
                    next_eval += tcfg.eval_every
                if _score(last_eval) > best_score:
                    best_score = _score(last_eval)
                    save_checkpoint(best_path, agent.model, agent.obs_norm, {**meta("best"), "eval": last_eval})
                if bar:
                    bar.write(f"eval @ {agent.global_step}: success {last_eval['success_rate']:.2f} "
                              f"return {last_eval['ep_reward_mean']:.1f} (best {best_score[0]:.2f})")
            save_checkpoint(last_path, agent.model, agent.obs_norm, meta("last"), agent.optimizer)
    except KeyboardInterrupt:
        interrupted = True
        print("\ntrain: interrupted; last.safetensors holds the last completed update")
    finally:
        if bar:
            bar.close()
        agent.close()

    if not interrupted:
        if agent.global_step > steps_at_start or last_eval is None:
            last_eval = run_eval()
            log_eval(last_eval)
        if _score(last_eval) > best_score or not best_path.exists():
            best_score = max(best_score, _score(last_eval))
            save_checkpoint(best_path, agent.model, agent.obs_norm, {**meta("best"), "eval": last_eval})
        save_checkpoint(last_path, agent.model, agent.obs_norm, {**meta("last"), "eval": last_eval},
                        agent.optimizer)
    if writer:
        writer.close()
    wall = wall_before + time.time() - t_start
    summary = {
        "variant": tcfg.variant, "seed": tcfg.seed, "env_id": tcfg.env_id, "env_kwargs": env_kwargs,
        "training_time_min": round(wall / 60.0, 3), "env_steps": agent.global_step,
        "updates": agent.num_updates, "episodes": agent.episodes_done, "param_count": params["total"],
        "param_breakdown": params, "machine": machine_info(), "final_eval": last_eval,
        "best_score": {"success_rate": best_score[0], "ep_reward_mean": best_score[1]},
        "checkpoints": {"last": str(last_path), "best": str(best_path)}, "interrupted": interrupted,
        "mean_sps_this_session": round((agent.global_step - steps_at_start) / max(time.time() - t_start, 1e-9), 1),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    print("train summary: " + json.dumps({k: summary[k] for k in ("variant", "seed", "env_steps",
                                                                   "training_time_min", "param_count",
                                                                   "mean_sps_this_session")}))
    if last_eval:
        print("  final eval: " + ", ".join(f"{k}={v:.3g}" for k, v in last_eval.items()))
    print(f"  best: success {best_score[0]:.3f}, return {best_score[1]:.1f} -> {best_path}")
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
