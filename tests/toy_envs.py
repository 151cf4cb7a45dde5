"""A tiny env that needs memory, for the learning tests and smoke runs (not part of the deltanav task).

``CueMemoryEnv`` ("remember the cue"): at step 0 the observation shows a cue c in {-1, +1}; afterwards the
cue channel is 0. From step ``delay`` on, the agent is asked (a query flag is 1) and earns ``1 - |a0 - c|``
per query step. A memoryless policy cannot beat an expected 0 per query step; a policy that remembers the
cue earns up to 1. Episodes end by the time limit (truncation), which exercises the bootstrap path.

Registered as ``ppo_gru_agent/CueMemory-v0`` when this module is imported, so
``gym.make("toy_envs:ppo_gru_agent/CueMemory-v0")`` works in any process that has this folder (``tests/``) on its
``PYTHONPATH``; the conftests put it there.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class CueMemoryEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, length: int = 8, delay: int = 4, action_dim: int = 1, obs_pad: int = 0, **_ignored):
        self.length, self.delay = int(length), int(delay)
        self.observation_space = spaces.Box(-1.0, 1.0, (3 + int(obs_pad),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (int(action_dim),), np.float32)
        self.observation_layout = [("cue", 1), ("time", 1), ("query", 1)] + ([("pad", int(obs_pad))] if obs_pad else [])
        self._t, self._cue = 0, 1.0

    def _obs(self) -> np.ndarray:
        o = np.zeros(self.observation_space.shape, np.float32)
        o[0] = self._cue if self._t == 0 else 0.0
        o[1] = self._t / self.length
        o[2] = 1.0 if self._t >= self.delay else 0.0
        return o

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        self._cue = float(self.np_random.choice([-1.0, 1.0]))
        self._score = 0.0
        return self._obs(), {}

    def step(self, action):
        a = float(np.clip(np.asarray(action, np.float64).reshape(-1)[0], -1, 1))
        r = 1.0 - abs(a - self._cue) if self._t >= self.delay else 0.0
        self._score += r
        self._t += 1
        truncated = self._t >= self.length
        n_query = self.length - self.delay
        info = {"is_success": truncated and self._score > 0.5 * n_query}
        return self._obs(), r, False, truncated, info


gym.register("ppo_gru_agent/CueMemory-v0", entry_point=CueMemoryEnv)
CUE = "toy_envs:ppo_gru_agent/CueMemory-v0"
"""The env id for ``gym.make`` and ``train --env-id`` (importing this module registers it)."""


def cue_train_args(*, eval_every: int, eval_episodes: int, seed: int) -> list[str]:
    """``train`` arguments of a smoke run on the cue env: a small GRU policy, 256 steps per update, no
    progress bar or TensorBoard; the budget, workers and output folder are the caller's."""
    return [
        "--variant",
        "gru",
        "--env-id",
        CUE,
        "--num-envs",
        "4",
        "--rollout-steps",
        "64",
        "--seq-len",
        "16",
        "--minibatch-sequences",
        "8",
        "--eval-every",
        str(eval_every),
        "--eval-episodes",
        str(eval_episodes),
        "--no-progress",
        "--no-tensorboard",
        "--seed",
        str(seed),
    ]
