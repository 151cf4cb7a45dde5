"""Rollout actors: the policy runs beside the envs, one whole rollout at a time.

Each actor owns a group of envs and a copy of the policy. For a rollout it gets the learner's weights and
observation normaliser, steps its envs ``rollout_steps`` times, sampling from the policy with both frozen, and
writes that rollout into its envs' columns of the learner's buffers (shared memory, allocated once); only the
episode statistics and the final states go back through the pipe. The learner waits for every actor, then
updates. Nothing crosses a process boundary per step, so W actor processes keep W cores busy for the whole
rollout (a learner that chose every step's actions itself would wait for the slowest worker at every step, and the
workers for the learner).

The normaliser is updated once per rollout, from every observation the policy acted on in it (the actors'
moments are merged by the learner). Each step of the rollout is normalised with the statistics it started
with. ``num_workers=0`` runs one actor in the learner's process, with the learner's own model.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection
import time
import traceback
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
import torch
import torch.multiprocessing  # noqa: F401  (registers the pickling of shared-memory tensors, see _shared_buffers)

from .model import ModelConfig, RecurrentActorCritic, RolloutSampler
from .normalizer import RunningNormalizer
from .vec_env import EnvGroup

ROLLOUT_KEYS = ("obs", "starts", "states", "actions", "logprobs", "values", "rewards", "dones", "guide")
"""The ``[T, n, ...]`` buffers of a rollout, per env (axis 1); ``guide`` only while a guide labels."""


def rollout_buffer_specs(
    steps: int, num_envs: int, obs_dim: int, state_size: int, action_dim: int
) -> dict[str, tuple[tuple[int, ...], type]]:
    """Shape and dtype of each rollout buffer (ROLLOUT_KEYS)."""
    T, n, f32, f64 = steps, num_envs, np.float32, np.float64
    return {
        "obs": ((T, n, obs_dim), f32),
        "starts": ((T, n), f32),
        "states": ((T, n, state_size), f32),
        "actions": ((T, n, action_dim), f32),
        "logprobs": ((T, n), f32),
        "values": ((T, n), f64),
        "rewards": ((T, n), f64),
        "dones": ((T, n), f64),
        "guide": ((T, n, action_dim), f32),
    }


@dataclass
class RolloutRequest:
    """What an actor needs for one rollout."""

    steps: int
    reward_scale: float
    gamma: float
    """For the time-limit bootstrap: r += gamma * V(final obs)."""
    normalizer: RunningNormalizer
    """Frozen for the rollout."""
    weights: dict[str, np.ndarray] | None = None
    """The learner's ``state_dict`` as arrays (None: the actor shares the learner's model)."""


class RolloutActor:
    """A group of envs (stepped in this process) and the policy that acts in them."""

    def __init__(self, env_fns: list[Callable], seeds: list[int], sample_seed: int, guide_fn: Callable | None = None):
        self.envs = EnvGroup(env_fns, seeds, guide_fn)
        self.generator = torch.Generator().manual_seed(int(sample_seed))
        self.model: RecurrentActorCritic | None = None
        self.buffers: dict[str, np.ndarray] | None = None
        """The learner's shared rollout buffers for this actor's envs (see :meth:`RolloutActors.collect`)."""

    def set_model(self, model: RecurrentActorCritic) -> None:
        self.model = model

    def shared_buffers_for(self, steps: int) -> dict[str, np.ndarray] | None:
        """The learner's shared buffers when they fit a rollout of ``steps`` steps, else None."""
        if self.buffers is not None and self.buffers["obs"].shape[0] == steps:
            return self.buffers
        return None

    def reset(self, seeds: list[int]) -> None:
        """Start new episodes in every env (the recurrent state starts from zero)."""
        self.raw_obs = self.envs.reset(seeds)
        self.state = self.model.initial_state(self.envs.num_envs)
        self.start = torch.ones(self.envs.num_envs)

    def stop_guide(self) -> None:
        self.envs.stop_guide()

    @torch.inference_mode()
    def collect(self, req: RolloutRequest) -> dict:
        """One rollout of ``req.steps`` steps in every env of this actor (numpy arrays, see ROLLOUT_KEYS), the
        state to go on from, the value of the next observation (the GAE tail), the finished episodes' statistics
        and the moments of the observations acted on."""
        t0 = time.perf_counter()
        model, norm, envs = self.model, req.normalizer, self.envs
        if req.weights is not None:
            model.load_state_dict({k: torch.from_numpy(v) for k, v in req.weights.items()})
        T, n, dim = req.steps, envs.num_envs, self.raw_obs.shape[1]
        labelled = envs.guide_actions is not None
        # numpy buffers, written with numpy's assignment (a torch tensor's costs several times more per step);
        # the torch tensors of a step are views of numpy arrays or their own outputs. Every step writes every
        # buffer, so shared ones are not cleared.
        raw_seen = np.empty((T, n, dim), np.float32)
        shared = self.shared_buffers_for(T)
        if shared is not None:
            out = dict(shared)
        else:
            specs = rollout_buffer_specs(T, n, dim, model.state_size, model.cfg.action_dim)
            out = {k: np.zeros(shape, dtype) for k, (shape, dtype) in specs.items()}
        if not labelled:
            del out["guide"]
        episodes: list[dict] = []
        sampler = RolloutSampler(model, self.generator)
        for t in range(T):
            obs_np = norm(self.raw_obs)
            raw_seen[t], out["obs"][t] = self.raw_obs, obs_np
            out["starts"][t], out["states"][t] = self.start.numpy(), self.state.numpy()
            if labelled:
                out["guide"][t] = envs.guide_actions
            mean, value, new_state = model.step(torch.from_numpy(obs_np), self.state, self.start)
            action, out["logprobs"][t] = sampler.sample(mean.numpy())
            out["actions"][t], out["values"][t] = action, value.numpy()
            raw_obs, reward, terminated, truncated, final = envs.step(np.clip(action, -1.0, 1.0))
            reward = reward * req.reward_scale
            # time-limit truncation: bootstrap V(final obs) with the state the episode had reached
            boot = [i for i in final if truncated[i] and not terminated[i]]
            if boot:
                f_obs = torch.from_numpy(norm(np.stack([final[i][0] for i in boot])))
                _, f_val, _ = model.step(f_obs, new_state[boot])
                reward[boot] += req.gamma * f_val.numpy()
            done = np.logical_or(terminated, truncated)
            out["rewards"][t], out["dones"][t] = reward, done
            episodes += [stats for _, stats in final.values()]
            self.raw_obs, self.state = raw_obs, new_state
            self.start = torch.from_numpy(done.astype(np.float32))
        next_obs = torch.from_numpy(norm(self.raw_obs))
        _, last_value, _ = model.step(next_obs, self.state, self.start)
        seen = raw_seen.reshape(-1, raw_seen.shape[2]).astype(np.float64)
        result = dict(out)
        result.update(
            next_obs=next_obs.numpy(),
            state=self.state.numpy().copy(),
            next_start=self.start.numpy().copy(),
            last_value=last_value.numpy(),
            episodes=episodes,
            obs_moments=(seen.mean(0), seen.var(0), seen.shape[0]),
            seconds=time.perf_counter() - t0,
        )
        return result

    def close(self) -> None:
        self.envs.close()


def _actor_process(
    remote, env_fns: list[Callable], seeds: list[int], sample_seed: int, guide_fn: Callable | None
) -> None:
    """An actor in its own process, driven by the learner's commands over ``remote``."""
    try:
        torch.set_num_threads(1)  # batch-8 steps gain nothing from more; the other actors need the cores
        actor = RolloutActor(env_fns, seeds, sample_seed, guide_fn)
        while True:
            cmd, data = remote.recv()
            if cmd == "spaces":
                e = actor.envs
                remote.send((e.observation_space, e.action_space, e.observation_layout))
            elif cmd == "model":
                actor.set_model(RecurrentActorCritic(data))
                remote.send(None)
            elif cmd == "reset":
                actor.reset(data)
                remote.send(None)
            elif cmd == "buffers":
                actor.buffers = {k: v.numpy() for k, v in data.items()}
                remote.send(None)
            elif cmd == "collect":
                result = actor.collect(data)
                shared = actor.shared_buffers_for(data.steps) is not None  # then the learner has them already
                remote.send({k: v for k, v in result.items() if not (shared and k in ROLLOUT_KEYS)})
            elif cmd == "stop_guide":
                actor.stop_guide()
                remote.send(None)
            elif cmd == "close":
                actor.close()
                remote.send(None)
                break
    except (KeyboardInterrupt, EOFError, BrokenPipeError):
        pass
    except Exception:  # report to the learner instead of dying silently
        try:
            remote.send(("__error__", traceback.format_exc()))
        except Exception:
            pass
    finally:
        remote.close()


class RolloutActors:
    """A learner's actors: ``num_workers`` processes, the envs split evenly between them (0: one actor in this
    process). Their rollouts come back as one, in env order."""

    def __init__(
        self,
        env_fns: list[Callable],
        num_workers: int,
        seeds: list[int],
        sample_seed: int,
        guide_fn: Callable | None = None,
    ):
        self.num_envs = len(env_fns)
        self.num_workers = max(0, min(int(num_workers), self.num_envs))
        self.seeds = list(seeds)
        self.labelling = guide_fn is not None
        chunks = np.array_split(np.arange(self.num_envs), max(1, self.num_workers))
        self.slices = [(int(c[0]), int(c[-1]) + 1) for c in chunks]
        # one sampling stream per actor, from the run's seed
        streams = np.random.SeedSequence(int(sample_seed)).generate_state(len(self.slices))
        if self.num_workers == 0:
            self._local = RolloutActor(env_fns, self.seeds, int(streams[0]), guide_fn)
            e = self._local.envs
            self.observation_space, self.action_space = e.observation_space, e.action_space
            self.observation_layout = e.observation_layout
            return
        self._local = None
        self._shared: dict[str, np.ndarray] | None = None
        ctx = mp.get_context("spawn")
        self._remotes, self._procs = [], []
        for (a, b), stream in zip(self.slices, streams):
            parent, child = ctx.Pipe()
            p = ctx.Process(
                target=_actor_process, args=(child, env_fns[a:b], self.seeds[a:b], int(stream), guide_fn), daemon=True
            )
            p.start()
            child.close()
            self._remotes.append(parent)
            self._procs.append(p)
        self.observation_space, self.action_space, self.observation_layout = self._ask(self._remotes[0], "spaces")

    @staticmethod
    def _ask(remote, cmd: str, data=None):
        remote.send((cmd, data))
        return RolloutActors._recv(remote)

    @staticmethod
    def _recv(remote):
        try:
            msg = remote.recv()
        except (EOFError, ConnectionError) as e:
            raise RuntimeError(f"rollout actor exited unexpectedly ({e!r}); see its traceback above") from None
        if isinstance(msg, tuple) and len(msg) == 2 and isinstance(msg[0], str) and msg[0] == "__error__":
            raise RuntimeError("rollout actor failed:\n" + msg[1])
        return msg

    def _all(self, cmd: str, data_per_actor: list) -> list:
        """Send each actor its command, then take the answers in the order they are ready (an actor that finishes
        its rollout first hands over its buffers while the others still run), returned in actor order."""
        for r, d in zip(self._remotes, data_per_actor):
            r.send((cmd, d))
        answers, waiting = {}, list(self._remotes)
        while waiting:
            for r in mp.connection.wait(waiting):
                answers[id(r)] = self._recv(r)
                waiting.remove(r)
        return [answers[id(r)] for r in self._remotes]

    def set_model(self, model: RecurrentActorCritic, model_cfg: ModelConfig) -> None:
        """The local actor acts with ``model`` itself; each process gets a model of the same shape, whose
        weights come with every rollout request."""
        if self._local is not None:
            self._local.set_model(model)
        else:
            self._all("model", [model_cfg] * len(self._remotes))

    def reset(self, seeds: list[int]) -> None:
        if self._local is not None:
            self._local.reset(list(seeds))
        else:
            self._all("reset", [list(seeds[a:b]) for a, b in self.slices])

    def stop_guide(self) -> None:
        """Stop labelling (the guide's weight has decayed to 0): its act() per step would be wasted work."""
        if self._local is not None:
            self._local.stop_guide()
        else:
            self._all("stop_guide", [None] * len(self._remotes))
        self.labelling = False

    def _shared_buffers(self, steps: int, model: RecurrentActorCritic) -> dict[str, np.ndarray]:
        """The rollout buffers (``[T, N, ...]``, all envs) in shared memory, made on the first rollout of ``steps``
        steps; each actor process writes its envs' columns. Sending each actor's 12 MB back through its pipe and
        joining them cost the learner 25-35 ms per rollout (16 envs x 512 steps)."""
        if self._shared is None or self._shared["obs"].shape[0] != steps:
            obs_dim = int(np.prod(self.observation_space.shape))
            specs = rollout_buffer_specs(steps, self.num_envs, obs_dim, model.state_size, model.cfg.action_dim)
            dtypes = {np.float32: torch.float32, np.float64: torch.float64}
            tensors = {
                k: torch.zeros(shape, dtype=dtypes[dtype]).share_memory_() for k, (shape, dtype) in specs.items()
            }
            self._all("buffers", [{k: t[:, a:b] for k, t in tensors.items()} for a, b in self.slices])
            self._shared = {k: t.numpy() for k, t in tensors.items()}  # each view keeps its tensor alive
        return self._shared

    def collect(self, req: RolloutRequest, model: RecurrentActorCritic) -> dict:
        """One rollout of every env: the actors' results joined along the env axis; ``obs_moments`` is the
        list of each actor's, ``actor_seconds`` each actor's time. With actor processes the rollout's buffers
        (ROLLOUT_KEYS) are shared memory that the next rollout overwrites."""
        if self._local is not None:
            parts = [self._local.collect(req)]
            joined = {k: parts[0][k] for k in ROLLOUT_KEYS if k in parts[0]}
        else:
            shared = self._shared_buffers(req.steps, model)
            weights = {k: v.detach().numpy() for k, v in model.state_dict().items()}
            parts = self._all("collect", [replace(req, weights=weights)] * len(self._remotes))
            joined = {k: v for k, v in shared.items() if k != "guide" or self.labelling}
        for k in ("next_obs", "state", "next_start", "last_value"):
            joined[k] = np.concatenate([p[k] for p in parts], axis=0)
        joined["episodes"] = [e for p in parts for e in p["episodes"]]
        joined["obs_moments"] = [p["obs_moments"] for p in parts]
        joined["actor_seconds"] = [p["seconds"] for p in parts]
        return joined

    def close(self) -> None:
        if self._local is not None:
            self._local.close()
            return
        for r in self._remotes:
            try:
                r.send(("close", None))
                r.recv()
            except (EOFError, BrokenPipeError, OSError):
                pass
        for p in self._procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
        self._remotes, self._procs = [], []
