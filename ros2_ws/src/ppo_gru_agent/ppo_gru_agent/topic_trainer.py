"""The learner behind ``trainer_node`` (plain Python): the in-process PPO update on rollouts that arrive over topics.

Outputs in ``out`` (as ``train`` writes them): ``last.safetensors`` (training checkpoint with optimiser state,
normaliser, counters; rewritten atomically after every update BEFORE the new weights are published, so a
published version is always a saved one and a kill loses at most the update in progress), ``initial.safetensors``
(the weights of version 1, for before/after evaluations), ``progress.csv`` (one row per update, train.py's
columns + over-topics counters), ``rollouts.jsonl`` (per update: versions trained on, step-id checks, counters,
steps trained per vehicle), ``summary.json``, ``tb/`` (TensorBoard: ``train/<column>`` of every numeric progress column at the trained step
count, as ``train`` writes them, and ``topics/stale_share``).

Versions: the weights after ``u`` completed updates are version ``u + 1`` (version 1 = the initial weights).
``resume``: continue from ``last.safetensors``: weights, optimiser, normaliser, step / update counters; the
version republished is the saved one (policy nodes that already have it ignore it, see policy_node.on_weights).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from . import VARIANTS
from .checkpoint import (
    CheckpointError,
    LearnedPolicy,
    build_model,
    check_output_dir,
    load_checkpoint,
    load_optimizer_state,
    save_checkpoint,
    to_bytes,
)
from .model import ModelConfig
from .ppo import PPOConfig, RecurrentPPO
from .topic_rollouts import TopicRolloutBuilder
from .train import CSV_FIELDS, EPISODE_FIELDS, UPDATE_FIELDS, machine_info, summarize_episodes

TOPIC_FIELDS = CSV_FIELDS + [
    "policy_version",
    "trained_steps",
    "dropped_stale",
    "unverified",
    "step_gaps",
    "missing_event",
    "untrained_tail",
]


def observation_dim(variant: str) -> int:
    from uav_sim.observation import observation_layout

    return sum(n for _, n in observation_layout(bool(VARIANTS[variant][1].get("delta_lidar", False))))


class TopicTrainer:
    def __init__(
        self,
        variant: str,
        seed: int,
        out: str | Path,
        lanes: list[str],
        ppo: dict[str, Any] | None = None,
        resume: bool = False,
        max_policy_lag: int = 0,
        log: Callable[[str], None] = print,
        tensorboard: bool = False,
    ):
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {sorted(VARIANTS)}, got {variant!r}")
        self.variant, self.seed, self.out, self.lanes, self.log = variant, int(seed), Path(out), list(lanes), log
        self.last_path = self.out / "last.safetensors"
        check_output_dir(self.out)
        ppo = dict(ppo or {})
        meta = tensors = None
        if resume and self.last_path.exists():
            tensors, meta = load_checkpoint(self.last_path)  # CheckpointError: the caller says so and stops
            ppo = {**meta.get("config", {}), **ppo}
        elif resume:
            log(f"trainer: resume: no {self.last_path}, starting fresh")
        ppo.update(num_envs=max(1, len(self.lanes)), num_workers=0)
        self.cfg = PPOConfig(**{k: v for k, v in ppo.items() if k in PPOConfig.__dataclass_fields__})
        rnn_type, env_kw = VARIANTS[variant]
        self.rnn_type, self.policy_env_kwargs = rnn_type, dict(env_kw)
        mcfg = ModelConfig(obs_dim=observation_dim(variant), action_dim=4, rnn_type=rnn_type)
        self.agent = RecurrentPPO(self.cfg, mcfg, None, seed=self.seed)
        self.wall_before, self.t_start = 0.0, time.time()
        self.steps_since_start = 0
        if meta is not None:
            model, norm = build_model(tensors, meta, str(self.last_path))
            if model.cfg != self.agent.model_cfg:
                raise CheckpointError(f"{self.last_path}: model {model.cfg} does not match {self.agent.model_cfg}")
            self.agent.model.load_state_dict(model.state_dict())
            self.agent.obs_norm = norm
            load_optimizer_state(self.agent.optimizer, tensors, meta)
            self.agent.global_step = int(meta["steps"])
            self.agent.num_updates = int(meta["num_updates"])
            self.agent.episodes_done = int(meta.get("episodes", 0))
            self.wall_before = float(meta.get("wall_time_s", 0.0))
            log(f"trainer: resumed {self.last_path} at step {self.agent.global_step} (update {self.agent.num_updates})")
        self.builder = TopicRolloutBuilder(
            self.cfg.seq_len, self.cfg.gamma, self.cfg.gae_lambda, self.cfg.reward_scale, max_policy_lag=max_policy_lag
        )
        self.csv_path, self.rollouts_path = self.out / "progress.csv", self.out / "rollouts.jsonl"
        self._trim_logs(resumed=meta is not None)
        self._weights: Optional[bytes] = None
        self._counted = {"steps_received": 0, "dropped_stale": 0}  # the counters at the last update
        self.writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(self.out / "tb"), purge_step=self.agent.global_step if meta else None)
        if meta is None:
            save_checkpoint(self.out / "initial.safetensors", self.agent.model, self.agent.obs_norm, self.meta())
        self._new_version()

    # ------------------------------------------------------------------------------------------ state
    @property
    def version(self) -> int:
        return self.agent.num_updates + 1

    def meta(self) -> dict[str, Any]:
        from uav_sim.observation import observation_layout

        return {
            "kind": "topic-training",
            "variant": self.variant,
            "name": self.variant,
            "rnn_type": self.rnn_type,
            "policy_env_kwargs": self.policy_env_kwargs,
            "env_id": "deltanav/Corridor-v0",
            "observation_layout": observation_layout(bool(self.policy_env_kwargs.get("delta_lidar"))),
            "obs_dim": self.agent.model_cfg.obs_dim,
            "action_layout": "px4_4",
            "action_dim": 4,
            "steps": self.agent.global_step,
            "num_updates": self.agent.num_updates,
            "episodes": self.agent.episodes_done,
            "seed": self.seed,
            "policy_version": self.version,
            "config": dataclasses.asdict(self.cfg),
            "namespaces": self.lanes,
            "max_policy_lag": self.builder.max_policy_lag if hasattr(self, "builder") else 0,
            "wall_time_s": self.wall_before + (time.time() - self.t_start),
            "machine": machine_info(),
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }

    def _new_version(self) -> None:
        """Serialise the current weights as the next version and let the builder verify steps against them."""
        tensors = {f"model.{k}": v for k, v in self.agent.model.state_dict().items()}
        arr = self.agent.obs_norm.arrays()
        import torch

        tensors["obs_norm.mean"], tensors["obs_norm.var"] = torch.as_tensor(arr["mean"]), torch.as_tensor(arr["var"])
        meta = dict(self.meta(), model=self.agent.model.cfg.to_dict(), obs_norm=self.agent.obs_norm.state_dict())
        self._weights = to_bytes(tensors, meta)
        self.builder.set_policy(self.version, LearnedPolicy.from_bytes(self._weights))  # exactly what nodes load

    def weights(self) -> tuple[int, bytes, str]:
        """(version, safetensors bytes, metadata JSON) of the policy the nodes should fly now."""
        return (
            self.version,
            self._weights,
            json.dumps(
                {"variant": self.variant, "obs_dim": self.agent.model_cfg.obs_dim, "steps": self.agent.global_step}
            ),
        )

    def done(self) -> bool:
        return self.agent.global_step >= self.cfg.total_steps

    def ready(self) -> bool:
        return self.builder.trainable_steps() >= self.cfg.steps_per_update()

    # ------------------------------------------------------------------------------------------ update
    def train_once(self) -> Optional[dict]:
        t0 = time.time()
        batch = self.builder.build()
        if batch is None:
            return None
        eps = self.builder.take_episodes()
        a = self.agent
        a.obs_norm.update(batch["raw_obs"])  # next version's normaliser (this batch was normalised by its own)
        a.global_step += batch["num_steps"]
        self.steps_since_start += batch["num_steps"]
        a.episodes_done += len(eps)
        a.recent.extend(eps)
        t_upd = time.time()
        upd = a.update(batch)
        save_checkpoint(self.last_path, a.model, a.obs_norm, self.meta(), a.optimizer)  # saved, then published
        self._new_version()
        c = self.builder.counters
        ep = summarize_episodes(eps)
        row = {
            "update": a.num_updates,
            "steps": a.global_step,
            "time_s": round(self.wall_before + time.time() - self.t_start, 2),
            "sps": round(self.steps_since_start / max(time.time() - self.t_start, 1e-9), 1),
            **{k: ep[k] for k in EPISODE_FIELDS},
            **{k: upd[k] for k in UPDATE_FIELDS},
            "rollout_time_s": round(t_upd - t0, 3),
            "update_time_s": round(upd["update_time"], 3),
            "policy_version": self.version,
            "trained_steps": batch["num_steps"],
            **{k: int(c[k]) for k in ("dropped_stale", "unverified", "step_gaps", "missing_event", "untrained_tail")},
        }
        got = {k: int(c[k]) - self._counted[k] for k in self._counted}
        self._counted = {k: int(c[k]) for k in self._counted}
        row["stale_share"] = round(got["dropped_stale"] / max(got["steps_received"], 1), 4)
        if self.writer:
            for k, v in row.items():
                if k not in ("update", "steps") and isinstance(v, (int, float)) and np.isfinite(v):
                    self.writer.add_scalar(f"topics/{k}" if k == "stale_share" else f"train/{k}", v, a.global_step)
            self.writer.flush()
        new = not self.csv_path.exists() or self.csv_path.stat().st_size == 0
        with open(self.csv_path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=TOPIC_FIELDS, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)
        sid, eid = batch["step_ids"], batch["event_ids"]
        rec = {
            "update": a.num_updates,
            "steps": a.global_step,
            "wall": time.time(),
            "update_time_s": round(upd["update_time"], 3),
            "trained_on_versions": batch["versions"],
            "published_version": self.version,
            "sequences": batch["num_sequences"],
            "consecutive_step_ids": bool((np.diff(sid, axis=0) == 1).all()),
            "event_is_step_plus_one": bool((eid == sid + 1).all()),
            "misaligned": self.builder.misaligned,
            "counters": dict(c),
            "episodes": len(eps),
            "lane_steps": batch["lane_steps"],
        }
        with open(self.rollouts_path, "a") as f:
            f.write(json.dumps(rec) + "\n")
        return row

    def _trim_logs(self, resumed: bool) -> None:
        """Drop log rows a kill left beyond the checkpoint (or all of them on a fresh start)."""
        for path in (self.csv_path, self.rollouts_path):
            if not path.exists():
                continue
            if path.suffix == ".csv":
                rows = list(csv.DictReader(open(path)))
                keep = [r for r in rows if resumed and int(float(r["steps"])) <= self.agent.global_step]
                with open(path, "w", newline="") as f:
                    if keep:
                        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
                        w.writeheader()
                        w.writerows(keep)
            else:
                lines = [l for l in path.read_text().splitlines() if l.strip()]
                keep = [l for l in lines if resumed and json.loads(l)["steps"] <= self.agent.global_step]
                path.write_text("".join(l + "\n" for l in keep))

    def write_summary(self, interrupted: bool = False) -> None:
        s = {
            "variant": self.variant,
            "seed": self.seed,
            "env_steps": self.agent.global_step,
            "updates": self.agent.num_updates,
            "policy_version": self.version,
            "training_time_min": round((self.wall_before + time.time() - self.t_start) / 60, 3),
            "mean_sps_since_start": round(self.steps_since_start / max(time.time() - self.t_start, 1e-9), 1),
            "counters": dict(self.builder.counters),
            "misaligned": self.builder.misaligned,
            "namespaces": self.lanes,
            "machine": machine_info(),
            "interrupted": interrupted,
            "recent": summarize_episodes(list(self.agent.recent)),
        }
        (self.out / "summary.json").write_text(json.dumps(s, indent=2, default=str))
        if self.writer:
            self.writer.close()
            self.writer = None


def progress_line(row: dict, total_steps: int) -> str:
    """One console line per update: trained steps, rate, the share of steps dropped as stale, the new version."""
    return (
        f"update {row['update']}: {row['steps']}/{total_steps} steps trained (+{row['trained_steps']}), "
        f"{row['sps']:.0f} steps/s, stale {100 * row.get('stale_share', 0.0):.1f} %, "
        f"episodes {row['episodes']} return {row['ep_reward_mean']:.1f}, published version {row['policy_version']}"
    )
