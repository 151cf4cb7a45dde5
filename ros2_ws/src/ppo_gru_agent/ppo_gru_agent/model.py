"""Recurrent actor-critic: shared MLP 256-128 (ReLU) -> GRU 128 / LSTM 128 -> Gaussian actor + value head.

Paper section 2.7 / Table 1 (docs/design.md section 5). Plain PyTorch, no ROS.

Conventions used everywhere in ``ppo_gru_agent``:

* The recurrent state is ONE tensor of shape ``[batch, state_size]``. For a GRU ``state_size == hidden``
  and the tensor is ``h``; for an LSTM ``state_size == 2 * hidden`` and the tensor is ``cat([h, c], -1)``.
  This keeps rollout buffers, checkpoints and the ROS node agnostic of the cell type; ``export_onnx``
  splits it back into ``h`` / ``c`` for deployment.
* Actions: an *unsquashed* diagonal Gaussian. During training the sample is sent to the env clipped to
  [-1, 1], while PPO's log-probability is that of the *unclipped* sample (the clip is treated as part of the
  environment, as CleanRL and SB3 do). The deterministic action is ``clip(mean, -1, 1)``. This is preferred to
  tanh squashing because it keeps log-probabilities and entropy exact and simple, and a mean head initialised
  with gain 0.01 starts in the linear middle of the box anyway.
* ``log_std`` is a learned, state-independent vector, clamped to ``[log_std_min, log_std_max]`` =
  ``[-3.0, 0.0]`` by default, i.e. std in [0.05, 1.0], and initialised to -0.5 (std 0.61). The upper bound
  of 1.0 (half the action range) keeps the std from drifting up under the entropy bonus, the lower bound
  keeps some exploration and finite log-probs. The optimiser
  step is followed by an in-place projection of the parameter into the range (``project_log_std``), so the
  parameter can never sit beyond the clamp where its gradient would be zero.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
import torch
from torch import nn

from .gru import gru_sequence

RnnType = Literal["gru", "lstm"]


@dataclass
class ModelConfig:
    """Architecture of :class:`RecurrentActorCritic` (stored with every checkpoint)."""

    obs_dim: int = 729
    """Size of the flat observation vector (729 with Delta-LiDAR, 369 without)."""
    action_dim: int = 4
    """Size of the action vector (``px4_4``: vx, vy, vz, yaw_rate)."""
    mlp_hidden: tuple[int, ...] = (256, 128)
    """Hidden sizes of the shared ReLU encoder (paper: 256, 128)."""
    rnn_type: RnnType = "gru"
    """Recurrent core: ``gru`` (paper's method) or ``lstm`` (baseline)."""
    rnn_hidden: int = 128
    """Hidden units of the single recurrent layer (paper: 128)."""
    log_std_init: float = -0.5
    """Initial value of the state-independent log standard deviation (std 0.61)."""
    log_std_min: float = -3.0
    """Lower clamp of log_std (std 0.05)."""
    log_std_max: float = 0.0
    """Upper clamp of log_std (std 1.0, half the action range)."""

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mlp_hidden"] = list(self.mlp_hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        d = dict(d)
        d["mlp_hidden"] = tuple(int(x) for x in d.get("mlp_hidden", (256, 128)))
        known = {k: v for k, v in d.items() if k in cls.__dataclass_fields__}
        return cls(**known)


def layer_init(layer: nn.Linear, gain: float = math.sqrt(2.0), bias: float = 0.0) -> nn.Linear:
    """Orthogonal weight init with ``gain`` and constant bias (PPO implementation detail)."""
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.constant_(layer.bias, bias)
    return layer


class RecurrentActorCritic(nn.Module):
    """obs -> MLP -> RNN -> (Gaussian mean, value). One RNN shared by actor and critic."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        layers: list[nn.Module] = []
        last = cfg.obs_dim
        for width in cfg.mlp_hidden:
            layers += [layer_init(nn.Linear(last, width)), nn.ReLU()]
            last = width
        self.encoder = nn.Sequential(*layers)
        if cfg.rnn_type == "gru":
            self.rnn: nn.Module = nn.GRU(last, cfg.rnn_hidden)
        elif cfg.rnn_type == "lstm":
            self.rnn = nn.LSTM(last, cfg.rnn_hidden)
        else:
            raise ValueError(f"rnn_type must be 'gru' or 'lstm', got {cfg.rnn_type!r}")
        for name, p in self.rnn.named_parameters():
            if "weight" in name:
                nn.init.orthogonal_(p, 1.0)
            else:
                nn.init.constant_(p, 0.0)
        self.actor_mean = layer_init(nn.Linear(cfg.rnn_hidden, cfg.action_dim), gain=0.01)
        self.actor_logstd = nn.Parameter(torch.full((cfg.action_dim,), float(cfg.log_std_init)))
        self.critic = layer_init(nn.Linear(cfg.rnn_hidden, 1), gain=1.0)

    # ------------------------------------------------------------------ recurrent state helpers
    @property
    def state_size(self) -> int:
        """Width of the flat recurrent state tensor (H for GRU, 2H for LSTM)."""
        return self.cfg.rnn_hidden * (2 if self.cfg.rnn_type == "lstm" else 1)

    def initial_state(self, batch: int) -> torch.Tensor:
        """Zero recurrent state for ``batch`` independent sequences."""
        return torch.zeros(batch, self.state_size, device=self.actor_logstd.device)

    def _split(self, state: torch.Tensor):
        h = self.cfg.rnn_hidden
        if self.cfg.rnn_type == "lstm":
            return (state[:, :h].unsqueeze(0).contiguous(), state[:, h:].unsqueeze(0).contiguous())
        return state.unsqueeze(0).contiguous()

    def _join(self, rnn_state) -> torch.Tensor:
        if self.cfg.rnn_type == "lstm":
            return torch.cat([rnn_state[0][0], rnn_state[1][0]], dim=-1)
        return rnn_state[0]

    def log_std(self) -> torch.Tensor:
        """Clamped log standard deviation, shape ``[action_dim]``."""
        return self.actor_logstd.clamp(self.cfg.log_std_min, self.cfg.log_std_max)

    @torch.no_grad()
    def project_log_std(self) -> None:
        """Project the raw log_std parameter into its range (call after every optimiser step)."""
        self.actor_logstd.clamp_(self.cfg.log_std_min, self.cfg.log_std_max)

    # ------------------------------------------------------------------ forward passes
    def step(self, obs: torch.Tensor, state: torch.Tensor, episode_start: torch.Tensor | None = None):
        """One time step for a batch. ``obs [B, D]``, ``state [B, S]``, ``episode_start [B]`` (1 = reset
        the state to zero before this observation). Returns ``(mean [B, A], value [B], new_state [B, S])``."""
        if episode_start is not None:
            state = state * (1.0 - episode_start.to(state.dtype)).unsqueeze(-1)
        x = obs
        for layer in self.encoder:  # the layers' own functions: at batch 1 nn.Module's call overhead is worth saving
            x = _linear(layer, x) if isinstance(layer, nn.Linear) else torch.relu(x)
        # One step of the layer's own weights through ATen's cell kernel: on CPU, nn.LSTM's sequence kernel
        # (oneDNN) costs ~150 us per call at batch 1-8, the cell ~30-50 us; the arithmetic is the same.
        rnn, h = self.rnn, self.cfg.rnn_hidden
        weights = (rnn.weight_ih_l0, rnn.weight_hh_l0, rnn.bias_ih_l0, rnn.bias_hh_l0)
        if self.cfg.rnn_type == "lstm":
            core, cell = torch.lstm_cell(x, (state[:, :h], state[:, h:]), *weights)
            new_state = torch.cat([core, cell], dim=-1)
        else:
            core = new_state = torch.gru_cell(x, state, *weights)
        return _linear(self.actor_mean, core), _linear(self.critic, core).squeeze(-1), new_state

    def forward_sequence(self, obs: torch.Tensor, state: torch.Tensor, episode_starts: torch.Tensor):
        """A batch of sequences. ``obs [T, B, D]``, ``state [B, S]`` (state before step 0),
        ``episode_starts [T, B]`` (1 where a new episode begins at that step: the state is zeroed there,
        also in the middle of the sequence). Returns ``(mean [T, B, A], value [T, B], final_state [B, S])``.

        The encoder and the GRU's input projection run on all ``T*B`` rows at once. The GRU's recurrence is
        :func:`ppo_gru_agent.gru.gru_sequence`, which zeroes the state step by step. The LSTM runs ATen's kernel
        over the maximal segments that contain no episode start for any sequence of the batch."""
        T, B = obs.shape[:2]
        x = self.encoder(obs.reshape(T * B, -1))
        starts = episode_starts.to(x.dtype)
        rnn = self.rnn
        if self.cfg.rnn_type == "gru":
            gi = nn.functional.linear(x, rnn.weight_ih_l0, rnn.bias_ih_l0).reshape(T, B, -1)
            core, state = gru_sequence(gi, state, rnn.weight_hh_l0, rnn.bias_hh_l0, 1.0 - starts)
        else:
            x = x.reshape(T, B, -1)
            cut = torch.nonzero(starts.any(dim=1)).flatten().tolist()
            bounds = sorted(set([0] + cut + [T]))
            outs = []
            for a, b in zip(bounds[:-1], bounds[1:]):
                state = state * (1.0 - starts[a]).unsqueeze(-1)
                out, new = rnn(x[a:b], self._split(state))
                state = self._join(new)
                outs.append(out)
            core = torch.cat(outs, dim=0)
        return self.actor_mean(core), self.critic(core).squeeze(-1), state

    def distribution(self, mean: torch.Tensor) -> "DiagGaussian":
        """Diagonal Gaussian around ``mean`` with the shared clamped std."""
        return DiagGaussian(mean, self.log_std().exp().expand_as(mean))


def _linear(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)``, the same kernel without the module call."""
    return nn.functional.linear(x, layer.weight, layer.bias)


_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


def gaussian_log_density(value, mean, var, log_std):
    """Log-density of N(mean, var) at ``value`` per dimension, for torch tensors (the update differentiates it) and
    numpy arrays (:class:`RolloutSampler`) alike, so both compute the same bits."""
    return -((value - mean) ** 2) / (2 * var) - log_std - _LOG_SQRT_2PI


class DiagGaussian:
    """Independent Normals (``mean``, ``stddev``), per action dimension: the numbers of
    ``torch.distributions.Normal``, bit for bit (the same sampling call and formulas), without its argument
    validation and bookkeeping, which at a rollout step cost as much as the policy's encoder."""

    def __init__(self, mean: torch.Tensor, stddev: torch.Tensor):
        self.mean, self.stddev = mean, stddev

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        with torch.no_grad():
            return torch.normal(self.mean, self.stddev, generator=generator)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        return gaussian_log_density(value, self.mean, self.stddev**2, self.stddev.log())

    def entropy(self) -> torch.Tensor:
        return 0.5 + 0.5 * math.log(2 * math.pi) + torch.log(self.stddev)


class RolloutSampler:
    """The rollout's action sampler: :class:`DiagGaussian`'s samples and summed log-probabilities bit for bit, on
    numpy arrays. The std is fixed for a rollout (the policy is frozen), so it is computed once. At batch 8 the ten
    torch ops of sample + log_prob + clamp cost 5-8 us each with cold caches, numpy's about 1 (docs/performance.md)."""

    def __init__(self, model: RecurrentActorCritic, generator: torch.Generator | None = None):
        with torch.no_grad():
            std = model.log_std().exp()  # model.distribution's std
            self.std, self.var, self.log_std = std.numpy(), (std**2).numpy(), std.log().numpy()
        self.generator = generator

    def sample(self, mean: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(action [B, A], log_prob [B])`` for the means ``[B, A]``: torch.normal's draw (the generator's
        standard normals, scaled then shifted, as ATen does) and its log-density summed over the action."""
        noise = torch.randn(mean.shape, generator=self.generator).numpy()
        action = noise * self.std + mean
        return action, self.log_prob(action, mean)

    def log_prob(self, action: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """The summed log-density ``[B]`` of ``action [B, A]`` around ``mean [B, A]``, as ``DiagGaussian`` gives it."""
        return gaussian_log_density(action, mean, self.var, self.log_std).sum(-1)


def count_parameters(model: nn.Module) -> dict[str, int]:
    """Trainable parameter counts: total and per block (encoder, rnn, actor, critic)."""

    def n(mod) -> int:
        return sum(p.numel() for p in mod.parameters() if p.requires_grad)

    assert isinstance(model, RecurrentActorCritic)
    counts = {
        "encoder": n(model.encoder),
        "rnn": n(model.rnn),
        "actor": n(model.actor_mean) + model.actor_logstd.numel(),
        "critic": n(model.critic),
    }
    counts["total"] = sum(counts.values())
    return counts


def parameter_table() -> dict[str, dict[str, int]]:
    """Parameter counts of the three shipped variants on their observation sizes."""
    rows = {
        "gru_delta": ModelConfig(obs_dim=729, rnn_type="gru"),
        "gru": ModelConfig(obs_dim=369, rnn_type="gru"),
        "lstm": ModelConfig(obs_dim=369, rnn_type="lstm"),
    }
    return {k: count_parameters(RecurrentActorCritic(c)) for k, c in rows.items()}


if __name__ == "__main__":  # pragma: no cover
    for k, v in parameter_table().items():
        print(f"{k:10s} {v}")
