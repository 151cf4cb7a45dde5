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
from .checkpoint import (
    CheckpointError,
    LearnedPolicy,
    build_model,
    check_output_dir,
    load_checkpoint,
    load_optimizer_state,
    remove_stale_temporaries,
    save_checkpoint,
)
from .cli_args import MODEL_TYPES, TRAIN_TYPES, add_env_arg, ppo_types
from .dataclass_args import add_dataclass_args, given_fields
from .model import ModelConfig, count_parameters
from .ppo import PPOConfig, RecurrentPPO
from .vec_env import EpisodeTracker, make_env

OBSERVATION_ENV_KWARGS = ("action_layout", "delta_registration")
"""Env kwargs given with --env-arg that a checkpoint carries into evaluation (its ``policy_env_kwargs``)."""

EVAL_SEED_BASE = 1_000_000
"""Held-out evaluation seeds start here; training episodes never use seeds >= this."""

EPISODE_FIELDS = (
    "episodes",
    "ep_reward_mean",
    "ep_length_mean",
    "success_rate",
    "collisions_per_episode",
    "trajectory_length_m",
    "smoothness",
    "smoothness_penalty",
)
"""The episode summary (``summarize_episodes``) columns of a training log row."""
UPDATE_FIELDS = (
    "entropy",
    "value_loss",
    "policy_loss",
    "approx_kl",
    "clip_frac",
    "explained_variance",
    "std",
    "learning_rate",
    "grad_norm",
)
"""The PPO update (``RecurrentPPO.update``) columns of a training log row."""
GUIDE_FIELDS = ("imitation_loss", "guide_coef")
"""The guide's update columns (``train`` only: the topic trainer has no guide)."""
CSV_FIELDS = [
    "update",
    "steps",
    "time_s",
    "sps",
    *EPISODE_FIELDS,
    *UPDATE_FIELDS,
    *GUIDE_FIELDS,
    "rollout_time_s",
    "update_time_s",
]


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
    p = argparse.ArgumentParser(
        prog="train", description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    add_dataclass_args(p, TrainConfig, choices={"variant": sorted(VARIANTS)}, types=TRAIN_TYPES)
    add_env_arg(p, "env kwarg (repeatable), value parsed with ast.literal_eval")
    add_dataclass_args(p, PPOConfig, aliases={"num_workers": ["--workers"]}, types=ppo_types())
    add_dataclass_args(p, ModelConfig, skip={"obs_dim", "action_dim", "rnn_type", "mlp_hidden"}, types=MODEL_TYPES)
    return p


def machine_info() -> dict[str, Any]:
    return {
        "node": platform.node(),
        "system": platform.platform(),
        "processor": platform.processor(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cpu_count": os.cpu_count(),
        "device": "cpu",
    }


# -------------------------------------------------------------------------------------- evaluation
def evaluate(
    policy: LearnedPolicy, env_id: str, env_kwargs: dict, episodes: int, seed_base: int = EVAL_SEED_BASE
) -> dict[str, float]:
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

    return {
        "episodes": len(eps),
        "ep_reward_mean": mean("return"),
        "ep_length_mean": mean("length"),
        "success_rate": mean("success"),
        "collisions_per_episode": mean("collisions"),
        "trajectory_length_m": mean("path_length"),
        "smoothness": mean("smoothness"),
        "smoothness_penalty": mean("smoothness_penalty"),
        "distance_to_goal_m": mean("distance_to_goal"),
    }


def _score(ev: dict) -> tuple[float, float]:
    s, r = ev.get("success_rate", float("nan")), ev.get("ep_reward_mean", float("nan"))
    return (-math.inf if math.isnan(s) else s, -math.inf if math.isnan(r) else r)


# -------------------------------------------------------------------------------------- main
class UsageError(Exception):
    """A run that cannot start as asked; ``main`` prints it in one line and exits 2."""


@dataclasses.dataclass
class RunSetup:
    """What a run trains with: the options given now over a resumed run's stored ones."""

    tcfg: TrainConfig
    ppo_cfg: PPOConfig
    model_given: dict[str, Any]
    env_args: dict[str, Any]
    """``--env-arg`` values (kept in checkpoints, so a resume builds the same env)."""
    env_kwargs: dict[str, Any]
    policy_env_kwargs: dict[str, Any]
    rnn_type: str
    out: Path
    resume: tuple[dict, dict] | None = None
    """(tensors, metadata) of ``last.safetensors`` when resuming."""
    init: tuple[dict, dict] | None = None
    """(tensors, metadata) of ``--init-from`` when fine-tuning."""

    @property
    def last_path(self) -> Path:
        return self.out / "last.safetensors"

    @property
    def best_path(self) -> Path:
        return self.out / "best.safetensors"


@dataclasses.dataclass
class Progress:
    """The counters a checkpoint carries besides the agent's own."""

    wall_before: float = 0.0
    best_score: tuple[float, float] = (-math.inf, -math.inf)
    next_eval: int = 0
    init_from: dict[str, Any] | None = None
    t_start: float = dataclasses.field(default_factory=time.time)

    def wall_time(self) -> float:
        return self.wall_before + time.time() - self.t_start


def resolve_setup(args: argparse.Namespace) -> RunSetup:
    """The run's configuration; on ``--resume`` the stored settings are the base and options given now override
    them. Checks the output folder and the env options before anything starts."""
    run_given = given_fields(args, TrainConfig)
    ppo_given = given_fields(args, PPOConfig)
    model_given = given_fields(args, ModelConfig)
    env_args = parse_env_args(args.env_arg)
    tcfg = TrainConfig(**run_given)
    out = Path(tcfg.out or f"runs/train/{tcfg.variant}_s{tcfg.seed}")
    for name in ("last", "best"):
        for suffix in (".safetensors", ".json"):
            remove_stale_temporaries(out / f"{name}{suffix}")  # what a run killed mid-save left
    resume = init = None
    if tcfg.resume and (out / "last.safetensors").exists():
        try:
            resume = load_checkpoint(out / "last.safetensors")
        except CheckpointError as e:
            raise UsageError(f"cannot resume: {e}") from e
        meta = resume[1]
        tcfg = TrainConfig(**{**meta.get("train_config", {}), **run_given, "resume": True, "out": str(out)})
        ppo_cfg = PPOConfig(**{**meta.get("config", {}), **ppo_given})
        env_args = {**meta.get("cli_env_kwargs", {}), **env_args}
    else:
        if tcfg.resume:
            print(f"train: --resume: no {out / 'last.safetensors'}, starting fresh")
        ppo_cfg = PPOConfig(**ppo_given)
        if tcfg.init_from:
            try:
                init = load_checkpoint(tcfg.init_from)
            except CheckpointError as e:
                raise UsageError(f"cannot start from {tcfg.init_from}: {e}") from e
    if tcfg.eval_seed < EVAL_SEED_BASE:
        raise UsageError(f"--eval-seed must be >= {EVAL_SEED_BASE} (training episodes use the seeds below it)")
    if tcfg.variant not in VARIANTS:
        raise UsageError(f"--variant must be one of {sorted(VARIANTS)}")
    base_meta = (resume or init or (None, None))[1]
    if base_meta is not None:  # the stored model options are the base, as for the PPO ones
        model_given = {**base_meta.get("model_overrides", {}), **model_given}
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
        raise UsageError(str(e)) from e
    try:  # an env option the env refuses: say so here, not as a traceback from every env worker
        make_env(tcfg.env_id, env_kwargs).close()
    except (TypeError, ValueError) as e:
        raise UsageError(f"the env refuses {env_kwargs}: {e}") from e
    return RunSetup(tcfg, ppo_cfg, model_given, env_args, env_kwargs, policy_env_kwargs, rnn_type, out, resume, init)


def start_agent(setup: RunSetup) -> tuple[RecurrentPPO, Progress]:
    """The learner with its env workers, restored from the resumed checkpoint or the fine-tune's source."""
    tcfg, env_kwargs = setup.tcfg, setup.env_kwargs
    env_fns = [functools.partial(make_env, tcfg.env_id, env_kwargs) for _ in range(setup.ppo_cfg.num_envs)]
    guide_fn = None
    if setup.ppo_cfg.guide == "baseline":  # labels the observations of this variant's layout (delta or not)
        from .baseline import FollowTheGapPolicy

        guide_fn = functools.partial(FollowTheGapPolicy, delta_lidar=bool(env_kwargs.get("delta_lidar", False)))
    agent = RecurrentPPO(
        setup.ppo_cfg,
        ModelConfig(rnn_type=setup.rnn_type, **setup.model_given),
        env_fns,
        seed=tcfg.seed,
        guide_fn=guide_fn,
    )
    progress = Progress(next_eval=tcfg.eval_every)
    try:
        if setup.resume is not None:
            tensors, meta = setup.resume
            model, norm = build_model(tensors, meta, str(setup.last_path))
            if model.cfg != agent.model_cfg:
                raise UsageError(f"checkpoint model {model.cfg} does not match this run {agent.model_cfg}")
            agent.model.load_state_dict(model.state_dict())
            agent.obs_norm = norm
            load_optimizer_state(agent.optimizer, tensors, meta)
            agent.global_step = int(meta["steps"])
            agent.num_updates = int(meta["num_updates"])
            agent.episodes_done = int(meta.get("episodes", 0))
            progress.wall_before = float(meta.get("wall_time_s", 0.0))
            progress.best_score = tuple(meta.get("best_score", progress.best_score))  # type: ignore[assignment]
            progress.next_eval = int(meta.get("next_eval", progress.next_eval))
            progress.init_from = meta.get("init_from")
            while tcfg.eval_every and progress.next_eval <= agent.global_step:  # evaluated at its last step already
                progress.next_eval += tcfg.eval_every
            print(f"train: resumed {setup.last_path} at step {agent.global_step} (update {agent.num_updates})")
        elif setup.init is not None:
            tensors, meta = setup.init
            try:
                model, norm = build_model(tensors, meta, tcfg.init_from)
            except CheckpointError as e:
                raise UsageError(f"cannot start from {tcfg.init_from}: {e}") from e
            if model.cfg != agent.model_cfg:
                raise UsageError(
                    f"cannot start from {tcfg.init_from}: it holds model {model.cfg}, this run builds {agent.model_cfg}"
                )
            agent.model.load_state_dict(model.state_dict())
            agent.obs_norm = norm
            # the lineage of a fine-tune: its counters start from 0, so what it started from is kept
            progress.init_from = {
                "path": tcfg.init_from,
                "steps": meta.get("steps"),
                "wall_time_s": meta.get("wall_time_s"),
                "init_from": meta.get("init_from"),
            }
            print(f"train: starting from the weights of {tcfg.init_from} ({meta.get('steps', '?')} steps)")
    except BaseException:
        agent.close()  # its env workers are running already
        raise
    return agent, progress


class RunLog:
    """progress.csv, eval.csv and TensorBoard of one run; on resume, rows a kill left beyond the checkpoint go."""

    def __init__(self, out: Path, steps: int, resumed: bool, tensorboard: bool):
        self.progress_csv, self.eval_csv = out / "progress.csv", out / "eval.csv"
        for path in (self.progress_csv, self.eval_csv):
            if path.exists():
                rows = list(csv.DictReader(open(path)))
                keep = [r for r in rows if int(float(r["steps"])) <= steps] if resumed else []
                if len(keep) != len(rows) or not resumed:
                    with open(path, "w", newline="") as f:
                        if keep:
                            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
                            w.writeheader()
                            w.writerows(keep)
        self.writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(out / "tb"), purge_step=steps if resumed else None)

    @staticmethod
    def _append(path: Path, row: dict, fields: list[str]) -> None:
        new = not path.exists() or path.stat().st_size == 0
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            if new:
                w.writeheader()
            w.writerow(row)

    def update(self, row: dict) -> None:
        self._append(self.progress_csv, row, CSV_FIELDS)
        if self.writer:
            for k, v in row.items():
                if k not in ("update", "steps") and isinstance(v, (int, float)) and not math.isnan(v):
                    self.writer.add_scalar(f"train/{k}", v, row["steps"])

    def evaluation(self, steps: int, update: int, ev: dict) -> None:
        row = {"steps": steps, "update": update, **ev}
        self._append(self.eval_csv, row, list(row.keys()))
        if self.writer:
            for k, v in ev.items():
                self.writer.add_scalar(f"eval/{k}", v, steps)

    def close(self) -> None:
        if self.writer:
            self.writer.close()


def checkpoint_meta(kind: str, setup: RunSetup, agent: RecurrentPPO, progress: Progress) -> dict[str, Any]:
    tcfg, deltanav = setup.tcfg, setup.tcfg.env_id.startswith("deltanav/")
    return {
        "kind": kind,
        "variant": tcfg.variant,
        "name": tcfg.variant,
        "rnn_type": setup.rnn_type,
        "env_id": tcfg.env_id,
        "env_kwargs": setup.env_kwargs,
        "cli_env_kwargs": setup.env_args,
        "model_overrides": setup.model_given,
        "policy_env_kwargs": setup.policy_env_kwargs,
        "observation_layout": agent.envs.observation_layout,
        "obs_dim": agent.model_cfg.obs_dim,
        "action_layout": setup.env_kwargs.get("action_layout", "px4_4" if deltanav else None),
        "action_dim": agent.model_cfg.action_dim,
        "steps": agent.global_step,
        "num_updates": agent.num_updates,
        "episodes": agent.episodes_done,
        "seed": tcfg.seed,
        "wall_time_s": progress.wall_time(),
        "config": dataclasses.asdict(setup.ppo_cfg),
        "train_config": dataclasses.asdict(tcfg),
        "policy_version": agent.num_updates,
        "best_score": list(progress.best_score),
        "next_eval": progress.next_eval,
        "machine": machine_info(),
        "init_from": progress.init_from,
        "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def evaluate_agent(setup: RunSetup, agent: RecurrentPPO) -> dict[str, float]:
    """The validation episodes; they always fly the full world, whatever curriculum the training envs follow."""
    pol = LearnedPolicy(agent.model, agent.obs_norm, {"variant": setup.tcfg.variant})
    eval_kwargs = {
        k: v
        for k, v in setup.env_kwargs.items()
        if k not in ("curriculum_steps", "goal_radius_start", "goal_curriculum_steps")
    }
    ev = evaluate(pol, setup.tcfg.env_id, eval_kwargs, setup.tcfg.eval_episodes, setup.tcfg.eval_seed)
    agent.model.train()
    return ev


def update_row(agent: RecurrentPPO, roll: dict, upd: dict, seconds: float, progress: Progress) -> dict[str, Any]:
    ep = summarize_episodes(roll["episodes"])
    return {
        "update": agent.num_updates,
        "steps": agent.global_step,
        "time_s": round(progress.wall_time(), 2),
        "sps": round(agent.cfg.steps_per_update() / max(seconds, 1e-9), 1),
        **{k: ep[k] for k in EPISODE_FIELDS},
        **{k: upd[k] for k in UPDATE_FIELDS + GUIDE_FIELDS},
        "rollout_time_s": round(roll["rollout_time"], 3),
        "update_time_s": round(upd["update_time"], 3),
    }


def train_loop(setup: RunSetup, agent: RecurrentPPO, progress: Progress, log: RunLog) -> tuple[dict | None, bool]:
    """Updates until the budget, a checkpoint after each, a validation every ``eval_every`` steps (the best one
    kept as ``best.safetensors``). Returns the last validation and whether Ctrl-C stopped it."""
    tcfg, total = setup.tcfg, setup.ppo_cfg.total_steps
    bar = None
    if tcfg.progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=min(agent.global_step, total), unit="step", dynamic_ncols=True, mininterval=1.0)
    last_eval: dict[str, float] | None = None
    try:
        while agent.global_step < total:
            t_upd = time.time()
            roll = agent.collect_rollout()
            upd = agent.update()
            log.update(update_row(agent, roll, upd, time.time() - t_upd, progress))
            if bar:
                recent = summarize_episodes(list(agent.recent))
                bar.update(min(agent.global_step, total) - bar.n)
                bar.set_postfix(
                    sps=f"{agent.cfg.steps_per_update() / max(time.time() - t_upd, 1e-9):.0f}",
                    succ=f"{recent['success_rate']:.2f}",
                    R=f"{recent['ep_reward_mean']:.0f}",
                    refresh=False,
                )
            if tcfg.eval_every and agent.global_step >= progress.next_eval and agent.global_step < total:
                last_eval = evaluate_agent(setup, agent)
                log.evaluation(agent.global_step, agent.num_updates, last_eval)
                while progress.next_eval <= agent.global_step:
                    progress.next_eval += tcfg.eval_every
                if _score(last_eval) > progress.best_score:
                    progress.best_score = _score(last_eval)
                    save_checkpoint(
                        setup.best_path,
                        agent.model,
                        agent.obs_norm,
                        {**checkpoint_meta("best", setup, agent, progress), "eval": last_eval},
                    )
                if bar:
                    bar.write(
                        f"eval @ {agent.global_step}: success {last_eval['success_rate']:.2f} "
                        f"return {last_eval['ep_reward_mean']:.1f} (best {progress.best_score[0]:.2f})"
                    )
            save_checkpoint(
                setup.last_path,
                agent.model,
                agent.obs_norm,
                checkpoint_meta("last", setup, agent, progress),
                agent.optimizer,
            )
    except KeyboardInterrupt:
        print("\ntrain: interrupted; last.safetensors holds the last completed update")
        return last_eval, True
    finally:
        if bar:
            bar.close()
    return last_eval, False


def finish_run(
    setup: RunSetup, agent: RecurrentPPO, progress: Progress, log: RunLog, last_eval: dict | None, steps_at_start: int
) -> dict[str, float]:
    """The final validation (unless this start trained nothing and has one) and the final checkpoints."""
    if agent.global_step > steps_at_start or last_eval is None:
        last_eval = evaluate_agent(setup, agent)
        log.evaluation(agent.global_step, agent.num_updates, last_eval)
    if _score(last_eval) > progress.best_score or not setup.best_path.exists():
        progress.best_score = max(progress.best_score, _score(last_eval))
        save_checkpoint(
            setup.best_path,
            agent.model,
            agent.obs_norm,
            {**checkpoint_meta("best", setup, agent, progress), "eval": last_eval},
        )
    save_checkpoint(
        setup.last_path,
        agent.model,
        agent.obs_norm,
        {**checkpoint_meta("last", setup, agent, progress), "eval": last_eval},
        agent.optimizer,
    )
    return last_eval


def write_summary(
    setup: RunSetup,
    agent: RecurrentPPO,
    progress: Progress,
    last_eval: dict | None,
    interrupted: bool,
    steps_at_start: int,
    params: dict,
) -> None:
    tcfg = setup.tcfg
    summary = {
        "variant": tcfg.variant,
        "seed": tcfg.seed,
        "env_id": tcfg.env_id,
        "env_kwargs": setup.env_kwargs,
        "training_time_min": round(progress.wall_time() / 60.0, 3),
        "env_steps": agent.global_step,
        "updates": agent.num_updates,
        "episodes": agent.episodes_done,
        "param_count": params["total"],
        "param_breakdown": params,
        "machine": machine_info(),
        "final_eval": last_eval,
        "best_score": {"success_rate": progress.best_score[0], "ep_reward_mean": progress.best_score[1]},
        "checkpoints": {"last": str(setup.last_path), "best": str(setup.best_path)},
        "interrupted": interrupted,
        "mean_sps_since_start": round(
            (agent.global_step - steps_at_start) / max(time.time() - progress.t_start, 1e-9), 1
        ),
    }
    (setup.out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    print(
        "train summary: "
        + json.dumps(
            {
                k: summary[k]
                for k in ("variant", "seed", "env_steps", "training_time_min", "param_count", "mean_sps_since_start")
            }
        )
    )
    if last_eval:
        print("  final eval: " + ", ".join(f"{k}={v:.3g}" for k, v in last_eval.items()))
    print(f"  best: success {progress.best_score[0]:.3f}, return {progress.best_score[1]:.1f} -> {setup.best_path}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        setup = resolve_setup(args)
        agent, progress = start_agent(setup)
    except UsageError as e:
        print(f"train: {e}", file=sys.stderr)
        return 2
    params = count_parameters(agent.model)
    log = RunLog(setup.out, agent.global_step, setup.resume is not None, setup.tcfg.tensorboard)
    steps_at_start = agent.global_step
    progress.t_start = time.time()
    print(
        f"train: variant={setup.tcfg.variant} rnn={setup.rnn_type} env={setup.tcfg.env_id} "
        f"kwargs={setup.env_kwargs} obs_dim={agent.model_cfg.obs_dim} params={params['total']:,} out={setup.out}"
    )
    print(
        f"train: {setup.ppo_cfg.num_envs} envs x {setup.ppo_cfg.rollout_steps} steps = "
        f"{setup.ppo_cfg.steps_per_update()} steps/update on {agent.envs.num_workers} workers, "
        f"{setup.ppo_cfg.total_steps:,} steps total"
    )
    try:
        last_eval, interrupted = train_loop(setup, agent, progress, log)
    finally:
        agent.close()
    if not interrupted:
        last_eval = finish_run(setup, agent, progress, log, last_eval, steps_at_start)
    log.close()
    write_summary(setup, agent, progress, last_eval, interrupted, steps_at_start, params)
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
