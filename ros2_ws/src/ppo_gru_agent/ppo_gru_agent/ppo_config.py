"""The hyper-parameters of recurrent PPO and the values each accepts (no torch: the node parameters read them)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Optional

GUIDES = ("", "baseline")

PPO_RANGES: dict[str, tuple[float, float]] = {
    "total_steps": (1, 10**12),
    "num_envs": (1, 4096),
    "num_workers": (0, 1024),
    "rollout_steps": (1, 10**6),
    "seq_len": (1, 10**5),
    "minibatch_sequences": (1, 10**6),
    "update_epochs": (1, 1000),
    "gamma": (0.0, 1.0),
    "gae_lambda": (0.0, 1.0),
    "clip_coef": (0.0, 10.0),
    "learning_rate": (0.0, 1.0),
    "adam_eps": (1e-12, 1.0),
    "ent_coef": (0.0, 10.0),
    "vf_coef": (0.0, 100.0),
    "max_grad_norm": (0.0, 1e6),
    "target_kl": (0.0, 10.0),
    "reward_scale": (1e-9, 1e6),
    "obs_clip": (1e-3, 1e6),
    "obs_std_floor": (1e-9, 1e3),
    "torch_threads": (1, 1024),
    "update_threads": (0, 1024),
    "guide_coef": (0.0, 1e6),
    "guide_steps": (0, 10**12),
}
"""Inclusive bounds of every numeric field (target_kl: or None)."""


@dataclass
class PPOConfig:
    """Hyper-parameters of recurrent PPO (defaults: paper Table 1 and the additions of docs/design.md section 5)."""

    total_steps: int = 3_000_000
    """Total environment steps to train for (paper: 1M-3M)."""
    num_envs: int = 16
    """Parallel environments (spread over ``num_workers`` subprocesses)."""
    num_workers: int = 2
    """Rollout actor processes, each running the policy for its share of the envs (0 = in the learner process)."""
    rollout_steps: int = 512
    """Steps per env per rollout; ``num_envs * rollout_steps`` steps per update (a multiple of seq_len)."""
    seq_len: int = 32
    """Truncated-BPTT chunk length (steps)."""
    minibatch_sequences: int = 64
    """Chunks per minibatch (paper 'batch size 64'); default rollout gives 4 minibatches per epoch."""
    update_epochs: int = 4
    """Passes over the rollout per update (paper: 4)."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_coef: float = 0.2
    """PPO ratio clip epsilon."""
    learning_rate: float = 3e-4
    """Adam learning rate (initial value when annealing)."""
    anneal_lr: bool = True
    """Linearly anneal the learning rate to 0 over ``total_steps``."""
    adam_eps: float = 1e-5
    """Adam epsilon."""
    ent_coef: float = 0.01
    """Entropy bonus coefficient c2."""
    vf_coef: float = 0.5
    """Value loss coefficient c1."""
    clip_vloss: bool = False
    """Clip the value loss around the rollout's values (PPO2-style), with ``clip_coef``."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip."""
    target_kl: Optional[float] = None
    """Stop the epochs of an update early when the approximate KL exceeds this (None: never)."""
    reward_scale: float = 0.01
    """Multiplier on env rewards seen by the learner (goal +1500 -> +15)."""
    norm_obs: bool = True
    """Normalise observations with running mean/var (stored in the checkpoint)."""
    obs_clip: float = 10.0
    """Clip of normalised observations."""
    obs_std_floor: float = 0.1
    """Floor of the normaliser's std (a near-constant channel is amplified at most 1/floor times)."""
    torch_threads: int = 1
    """torch.set_num_threads in the learner outside the update (the in-process actor's batch-16 steps gain
    nothing from more; actor processes always use 1)."""
    update_threads: int = 0
    """torch threads during the PPO update. 0: every core this process may use when the envs step in actor
    processes (they wait during the update, so their cores are free: 1.5x faster updates on 2 cores),
    else ``torch_threads`` (envs in this process, or the topic trainer, whose nodes keep running)."""
    guide: str = ""
    """Imitation guide: "" (none: the paper's PPO) or "baseline" (the follow-the-gap controller labels the
    visited observations; see guide_coef)."""
    guide_coef: float = 1.0
    """Initial weight of the imitation loss (squared error between the actor mean and the guide's action)."""
    guide_steps: int = 1_000_000
    """Env steps over which guide_coef decays linearly to 0 (afterwards: plain PPO)."""

    def steps_per_update(self) -> int:
        return self.num_envs * self.rollout_steps

    def guide_coef_at(self, step: int) -> float:
        """Weight of the imitation loss after ``step`` env steps."""
        if not self.guide or self.guide_steps <= 0:
            return 0.0
        return self.guide_coef * max(0.0, 1.0 - step / self.guide_steps)

    def threads_for_update(self) -> int:
        if self.update_threads > 0:
            return self.update_threads
        return len(os.sched_getaffinity(0)) if self.num_workers > 0 else max(1, self.torch_threads)

    def validate(self) -> None:
        for name, (lo, hi) in PPO_RANGES.items():
            value = getattr(self, name)
            if name == "target_kl" and value is None:
                continue
            kind = int if isinstance(getattr(PPOConfig, name), int) else float
            ok = (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and math.isfinite(value)
                and (kind is float or float(value).is_integer())
                and lo <= value <= hi
            )
            if not ok:
                raise ValueError(
                    f"{name} must be {'an integer' if kind is int else 'a number'} in [{lo}, {hi}], got {value!r}"
                )
        if self.rollout_steps % self.seq_len:
            raise ValueError(f"rollout_steps ({self.rollout_steps}) must be a multiple of seq_len ({self.seq_len})")
        if self.guide not in GUIDES:
            raise ValueError(f"guide must be '' or 'baseline', got {self.guide!r}")
