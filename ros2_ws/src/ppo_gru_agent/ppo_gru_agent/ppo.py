"""Recurrent PPO (GRU / LSTM), CleanRL-style: config, GAE, rollout, update -- read top to bottom.

Algorithm per update (paper Algorithm 1 + the standard PPO implementation details):

1. ``collect_rollout``: ``num_envs`` envs run ``rollout_steps`` steps each with the current policy, in rollout
   actors (:mod:`ppo_gru_agent.rollout_actors`: worker processes that each run the policy beside their envs,
   with the observation normaliser frozen for the rollout and updated after it). For each step we store the
   normalised observation, the episode-start flag, the recurrent state *before* the step, the action (unclipped
   Gaussian sample), its log-prob and the value. Rewards are multiplied by ``reward_scale``. At a time-limit
   truncation the value of the final observation (computed with the recurrent state the episode had reached) is
   bootstrapped into the reward: r += gamma * V(s_T).
2. ``compute_gae``: GAE(gamma, lambda) over the rollout, with the value of the next observation as the tail.
3. ``update``: the rollout is cut into ``seq_len``-step chunks per env (truncated BPTT); each chunk starts
   from the recurrent state stored at its first step, and the state is zeroed where an episode starts inside
   the chunk. ``update_epochs`` epochs over shuffled minibatches of ``minibatch_sequences`` chunks:
   clipped surrogate + (optionally clipped) value loss - entropy bonus, per-minibatch advantage
   normalisation, global gradient-norm clipping, Adam, then log_std projected into its range.

Optional guide (``guide="baseline"``, not in the paper): the env workers label every observation the policy
acts on with a hand-written controller's action, and the update adds ``guide_coef_at(step) * |mean - guide|^2``
to the loss. The rollouts stay on-policy (the executed action is always the policy's own sample, so the PPO
ratios are exact); the guide only shapes where the actor's mean starts, like DAgger with the learner in
control, and its weight decays linearly to zero over ``guide_steps``, after which this is plain PPO.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import asdict
from typing import Callable, Optional

import numpy as np
import torch
from torch import nn

from .model import ModelConfig, RecurrentActorCritic
from .normalizer import RunningNormalizer
from .ppo_config import PPOConfig
from .rollout_actors import RolloutActors, RolloutRequest


def compute_gae(
    rewards: np.ndarray, values: np.ndarray, dones: np.ndarray, last_value: np.ndarray, gamma: float, gae_lambda: float
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation over a ``[T, N]`` rollout.

    ``dones[t]`` is 1 when the episode ended at step t (terminated or truncated; a truncation's bootstrap is
    already in ``rewards[t]``), ``last_value [N]`` is V of the observation after the last step.
    Returns ``(advantages, returns)``, both ``[T, N]``."""
    T = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float64)
    last_gae = np.zeros(rewards.shape[1:], np.float64)
    for t in reversed(range(T)):
        next_value = last_value if t == T - 1 else values[t + 1]
        not_done = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * not_done - values[t]
        last_gae = delta + gamma * gae_lambda * not_done * last_gae
        adv[t] = last_gae
    return adv, adv + values


class RecurrentPPO:
    """Learner state: model, optimiser, normaliser, envs, the rollout buffer and the step counters."""

    def __init__(
        self,
        cfg: PPOConfig,
        model_cfg: ModelConfig,
        env_fns: Optional[list[Callable]],
        seed: int = 0,
        guide_fn: Optional[Callable] = None,
    ):
        """``env_fns=None``: a learner without envs (the topic trainer feeds :meth:`update` with rollouts it
        builds itself); the model's sizes are then ``model_cfg``'s and no rollout buffer is allocated.
        ``guide_fn``: a picklable factory of the guide policy (needed when ``cfg.guide`` is set)."""
        cfg.validate()
        assert env_fns is None or len(env_fns) == cfg.num_envs
        self.cfg, self.seed = cfg, seed
        torch.set_num_threads(max(1, cfg.torch_threads))
        torch.manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        # training episodes use seeds below 1_000_000 (held-out evaluation uses seeds >= 1_000_000)
        self.env_seeds = [(seed * 1009 + i) % 1_000_000 for i in range(cfg.num_envs)]
        if env_fns is None:
            self.envs = None
            obs_dim, act_dim = model_cfg.obs_dim, model_cfg.action_dim
        else:
            if cfg.guide and guide_fn is None:
                raise ValueError(f"guide {cfg.guide!r} needs a guide_fn")
            self.envs = RolloutActors(
                env_fns, cfg.num_workers, self.env_seeds, sample_seed=seed, guide_fn=guide_fn if cfg.guide else None
            )
            obs_dim = int(np.prod(self.envs.observation_space.shape))
            act_dim = int(np.prod(self.envs.action_space.shape))
        if model_cfg.obs_dim != obs_dim or model_cfg.action_dim != act_dim:
            model_cfg = ModelConfig(**{**model_cfg.__dict__, "obs_dim": obs_dim, "action_dim": act_dim})
        self.model_cfg = model_cfg
        self.model = RecurrentActorCritic(model_cfg)
        # fused: one kernel per parameter instead of a dozen foreach ops (the same update to rounding, half the time)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=cfg.learning_rate, eps=cfg.adam_eps, fused=True)
        self.obs_norm = RunningNormalizer(obs_dim, cfg.obs_clip, cfg.obs_std_floor, cfg.norm_obs)
        self.global_step = 0
        self.num_updates = 0
        self.episodes_done = 0
        self.recent = deque(maxlen=100)  # stats of the last finished training episodes
        self._started = False

        if self.envs is None:
            return
        self.envs.set_model(self.model, self.model_cfg)
        # the rollout buffer ([T, N, ...], filled by collect_rollout)
        self.buf_obs = self.buf_starts = self.buf_states = self.buf_actions = self.buf_logprobs = None
        self.buf_values = self.buf_rewards = self.buf_dones = self.buf_guide = None

    # ---------------------------------------------------------------------------------------- rollout
    def _start(self) -> None:
        """First reset of all envs (also after a resume: episodes restart, counters do not)."""
        self.envs.reset([(s + 7919 * self.num_updates) % 1_000_000 for s in self.env_seeds])
        self._started = True

    def collect_rollout(self) -> dict:
        """Run ``rollout_steps`` steps in every env (in the rollout actors); fill the buffer; fold the rollout's
        observations into the normaliser; compute GAE. Returns episode statistics and timings."""
        if not self._started:
            self._start()
        cfg = self.cfg
        if self.envs.labelling and cfg.guide_coef_at(self.global_step) == 0.0:
            self.envs.stop_guide()  # plain PPO from here on: no labels, no "guide" in the rollouts
        t0 = time.perf_counter()
        part = self.envs.collect(
            RolloutRequest(cfg.rollout_steps, cfg.reward_scale, cfg.gamma, self.obs_norm), self.model
        )
        self.buf_obs, self.buf_starts = torch.from_numpy(part["obs"]), torch.from_numpy(part["starts"])
        self.buf_states, self.buf_actions = torch.from_numpy(part["states"]), torch.from_numpy(part["actions"])
        self.buf_logprobs = torch.from_numpy(part["logprobs"])
        self.buf_values, self.buf_rewards, self.buf_dones = part["values"], part["rewards"], part["dones"]
        self.buf_guide = torch.from_numpy(part["guide"]) if "guide" in part else None
        # the state to go on from, and the observation it acts on next (normalised as this rollout's were)
        self.next_obs, self.state = torch.from_numpy(part["next_obs"]), torch.from_numpy(part["state"])
        self.next_start = torch.from_numpy(part["next_start"])
        for moments in part["obs_moments"]:
            self.obs_norm.merge(*moments)
        self.advantages, self.returns = compute_gae(
            self.buf_rewards, self.buf_values, self.buf_dones, part["last_value"], cfg.gamma, cfg.gae_lambda
        )
        self.global_step += cfg.steps_per_update()
        self.episodes_done += len(part["episodes"])
        self.recent.extend(part["episodes"])
        return {
            "episodes": part["episodes"],
            "rollout_time": time.perf_counter() - t0,
            "actor_seconds": part["actor_seconds"],
        }

    # ---------------------------------------------------------------------------------------- update
    def rollout_sequences(self) -> dict:
        """The last collected rollout as the sequence batch :meth:`update` trains on.

        Keys (``L = seq_len`` steps, ``S`` sequences): ``obs [L, S, D]``, ``starts [L, S]`` (1 where the
        recurrent state is zeroed before that step), ``actions [L, S, A]`` (the unclipped samples),
        ``logprobs``, ``values``, ``advantages``, ``returns`` (``[L, S]``), ``init_states [S, state]`` (the
        behaviour policy's recurrent state before each sequence's first step), and ``values_np`` /
        ``returns_np`` (flat float64, for the explained variance), and ``guide [L, S, A]`` (the guide's actions)
        when a guide labels the rollouts. The topic trainer
        (:mod:`ppo_gru_agent.topic_rollouts`) builds the same dict from ROS messages."""
        cfg = self.cfg
        # [T, N, ...] -> [L, num_seq, ...]: chunk c of env n is sequence (c * N + n)
        L, N = cfg.seq_len, cfg.num_envs
        C = cfg.rollout_steps // L

        def seqs(x: torch.Tensor) -> torch.Tensor:
            return x.reshape(C, L, N, *x.shape[2:]).transpose(0, 1).reshape(L, C * N, *x.shape[2:])

        out = {
            "obs": seqs(self.buf_obs),
            "starts": seqs(self.buf_starts),
            "actions": seqs(self.buf_actions),
            "logprobs": seqs(self.buf_logprobs),
            "values": seqs(torch.as_tensor(self.buf_values, dtype=torch.float32)),
            "advantages": seqs(torch.as_tensor(self.advantages, dtype=torch.float32)),
            "returns": seqs(torch.as_tensor(self.returns, dtype=torch.float32)),
            "init_states": self.buf_states[0::L].reshape(C * N, -1),  # state before each chunk's first step
            "values_np": self.buf_values.ravel(),
            "returns_np": self.returns.ravel(),
        }
        if self.buf_guide is not None:
            out["guide"] = seqs(self.buf_guide)
        return out

    def update(self, rollout: Optional[dict] = None) -> dict:
        """PPO epochs over sequence minibatches of ``rollout`` (default: the last collected one, see
        :meth:`rollout_sequences` for the keys). The learning rate anneals with ``self.global_step``, which
        already counts the rollout's steps. Returns mean losses and diagnostics."""
        torch.set_num_threads(self.cfg.threads_for_update())
        try:
            return self._update(rollout)
        finally:
            torch.set_num_threads(max(1, self.cfg.torch_threads))

    def _update(self, rollout: Optional[dict]) -> dict:
        cfg, model = self.cfg, self.model
        t0 = time.perf_counter()
        if rollout is None:
            rollout = self.rollout_sequences()
        if cfg.anneal_lr:
            frac = max(0.0, 1.0 - (self.global_step - cfg.steps_per_update()) / cfg.total_steps)
            self.optimizer.param_groups[0]["lr"] = frac * cfg.learning_rate

        obs, starts, actions = rollout["obs"], rollout["starts"], rollout["actions"]
        old_logprobs, old_values = rollout["logprobs"], rollout["values"]
        advantages, returns = rollout["advantages"], rollout["returns"]
        init_states = rollout["init_states"]
        num_seq = obs.shape[1]
        mb = min(cfg.minibatch_sequences, num_seq)
        guide = rollout.get("guide")
        guide_coef = cfg.guide_coef_at(self.global_step - cfg.steps_per_update()) if guide is not None else 0.0

        log = {
            k: []
            for k in ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_frac", "grad_norm", "imitation_loss")
        }
        stop = False
        for _epoch in range(cfg.update_epochs):
            perm = torch.as_tensor(self.rng.permutation(num_seq))
            for s in range(0, num_seq, mb):
                idx = perm[s : s + mb]
                mean, new_value, _ = model.forward_sequence(obs[:, idx], init_states[idx], starts[:, idx])
                dist = model.distribution(mean)
                new_logprob = dist.log_prob(actions[:, idx]).sum(-1)
                entropy = dist.entropy().sum(-1).mean()
                log_ratio = new_logprob - old_logprobs[:, idx]
                ratio = log_ratio.exp()
                with torch.no_grad():
                    approx_kl = ((ratio - 1.0) - log_ratio).mean()
                    clip_frac = ((ratio - 1.0).abs() > cfg.clip_coef).float().mean()

                adv = advantages[:, idx]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1.0 - cfg.clip_coef, 1.0 + cfg.clip_coef)).mean()

                ret = returns[:, idx]
                if cfg.clip_vloss:
                    v_old = old_values[:, idx]
                    v_clipped = v_old + (new_value - v_old).clamp(-cfg.clip_coef, cfg.clip_coef)
                    v_loss = 0.5 * torch.max((new_value - ret) ** 2, (v_clipped - ret) ** 2).mean()
                else:
                    v_loss = 0.5 * ((new_value - ret) ** 2).mean()

                loss = pg_loss - cfg.ent_coef * entropy + cfg.vf_coef * v_loss
                imitation = ((mean - guide[:, idx]) ** 2).sum(-1).mean() if guide is not None else 0.0
                if guide_coef > 0.0:
                    loss = loss + guide_coef * imitation
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                grad_norm = nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                model.project_log_std()

                for k, v in (
                    ("policy_loss", pg_loss),
                    ("value_loss", v_loss),
                    ("entropy", entropy),
                    ("approx_kl", approx_kl),
                    ("clip_frac", clip_frac),
                    ("grad_norm", grad_norm),
                    ("imitation_loss", imitation),
                ):
                    log[k].append(float(v.detach()) if torch.is_tensor(v) else float(v))
                if cfg.target_kl is not None and float(approx_kl) > cfg.target_kl:
                    stop = True
                    break
            if stop:
                break

        y_pred, y_true = np.asarray(rollout["values_np"], np.float64), np.asarray(rollout["returns_np"], np.float64)
        var_y = np.var(y_true)
        out = {k: float(np.mean(v)) if v else float("nan") for k, v in log.items()}
        out["explained_variance"] = float("nan") if var_y == 0 else float(1 - np.var(y_true - y_pred) / var_y)
        out["learning_rate"] = float(self.optimizer.param_groups[0]["lr"])
        out["guide_coef"] = guide_coef
        out["std"] = float(model.log_std().detach().exp().mean())
        out["update_time"] = time.perf_counter() - t0
        out["early_stop"] = stop
        self.num_updates += 1
        return out

    def close(self) -> None:
        if self.envs is not None:
            self.envs.close()

    def config_dict(self) -> dict:
        return asdict(self.cfg)
