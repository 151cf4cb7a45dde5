"""Rollouts over topics: ``agent/step`` + ``sim/episode`` streams -> the sequence batch of recurrent PPO.

Plain Python (no rclpy): :class:`TopicRolloutBuilder` is fed decoded messages (:class:`StepMsg`,
:class:`EventMsg`) by ``trainer_node`` or by tests, and hands :meth:`RecurrentPPO.update` the same dict as
:meth:`RecurrentPPO.rollout_sequences` builds in process.

Step-id convention (sim_node ``_global_step`` = round(sim time / dt), policy_node ``round(stamp / dt)``):
the sim publishes the observation (scan, odometry) of step ``k`` at sim time ``k * dt``; the policy answers it
with ``AgentStep(step=k)`` (observation, unclipped action sample, its log-prob, value, policy version,
``active``); the sim then flies that setpoint for one period and publishes ``EpisodeEvent(step=k+1)`` with the
reward of that action and whether the episode ended there. So **transition k = AgentStep(k) + EpisodeEvent(k+1)**.
Step ids are global (they never go back across episodes; a restarted sim starts again at 0, which is seen as a
new stream). When an episode ends at event ``k+1`` the observation of step ``k+1`` is the new episode's first.

Recurrent state (the policy node does not send it): the builder keeps, per vehicle, a copy of every policy
version it published (:class:`PolicyBank`) and re-runs the policy node's own computation step by step
(``LearnedPolicy.step`` with that step's version: normaliser + ``model.step``), from the vehicle's recurrent
state before the step. Each step is *verified*: the recomputed value and the log-prob of the reported action
must equal what the node reported, within ``atol`` (the same computation gives the same floats; the tolerance
is for a node on another machine, whose kernels may sum in another order: ATen's scalar kernels against its AVX2
ones differ by at most 5e-7 on the value and 2e-6 on the log-prob over 200-step memories, 200x inside it).
Candidates are the tracked state and zeros (the node reset its memory: an episode start; that step gets
``starts = 1``); the closer one wins, since with weights whose outputs barely depend on the memory both can come
within the tolerance at a reset. A step matching neither (a lost message, a node restart, a version we do not
know) leaves the vehicle *unsynced* until a step verifies from zeros, i.e. the node's next memory reset. So the
initial state of every training sequence is exactly the behaviour policy's, and a misalignment cannot go
unnoticed: an obs/action/log-prob from another step would not verify.

Stale policy versions: a transition whose action came from a version older than ``current - max_policy_lag``
is **dropped** (counted in ``dropped_stale``; default lag 0: only the version being trained on). Its step is
still used to track the recurrent state. With ``max_policy_lag >= 1`` older transitions are kept and
importance-corrected by PPO's own ratio ``pi_theta / pi_behaviour`` (the node reports the behaviour log-prob of
its version, and the clip bounds the correction); values/advantages then come from the older critic.

Sequences: per vehicle, consecutive accepted transitions form a *run* (a run breaks at a gap in step ids, a
stale or unverified step, an inactive step or a lost event). GAE is computed over each run (episode ends inside
a run cut the bootstrap as in process; a time-limit truncation bootstraps ``gamma * V`` of the last observed
state since the final observation is not published; the end of a run bootstraps with the value of the next
verified step when it is known, else of its last step) and the run is cut into ``seq_len`` chunks from its
start; a tail shorter than ``seq_len`` is not trained on (less than ``seq_len`` steps per run).
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import typing
from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from .checkpoint import LearnedPolicy
from .ppo import compute_gae


@dataclass
class StepMsg:
    """The fields of ``uav_interfaces/AgentStep`` the trainer uses."""

    step: int
    policy_version: int
    observation: np.ndarray
    action: np.ndarray
    log_prob: float
    value: float
    active: bool


@dataclass
class EventMsg:
    """The fields of ``uav_interfaces/EpisodeEvent`` the trainer uses."""

    step: int
    episode: int
    reward: float
    terminated: bool
    truncated: bool
    goal_reached: bool = False
    collisions: int = 0
    distance_to_goal: float = float("nan")
    reward_smoothness: float = 0.0


_DECODERS = {int: int, float: float, bool: bool, np.ndarray: lambda values: np.asarray(values, np.float32)}
"""How a message field becomes the annotated type of its decoded field (sequences: float32 arrays)."""


@functools.cache
def _field_decoders(cls) -> tuple:
    hints = typing.get_type_hints(cls)
    return tuple((f.name, _DECODERS[hints[f.name]]) for f in dataclasses.fields(cls))


def decode_message(cls, message):
    """``cls`` (:class:`StepMsg` or :class:`EventMsg`) from the ROS message of the same field names."""
    return cls(**{name: decode(getattr(message, name)) for name, decode in _field_decoders(cls)})


@dataclass
class Transition:
    step: int
    version: int
    obs: torch.Tensor  # normalised with the behaviour version's normaliser (what the node fed its model)
    raw_obs: np.ndarray
    action: torch.Tensor  # unclipped sample
    log_prob: float
    value: float
    state: torch.Tensor  # behaviour recurrent state before this step (after a reset: zeros)
    start: bool  # the node reset its memory before this step
    reward: float = 0.0  # scaled by reward_scale (+ truncation bootstrap)
    done: bool = False
    event_step: int = -1  # the EpisodeEvent.step the reward came from (== step + 1)


class PolicyBank:
    """The policy versions this trainer published (the last ``keep``), to re-run the nodes' computation."""

    def __init__(self, keep: int = 8):
        self.keep = keep
        self.versions: "collections.OrderedDict[int, LearnedPolicy]" = collections.OrderedDict()

    def add(self, version: int, policy: LearnedPolicy) -> None:
        self.versions[int(version)] = policy
        while len(self.versions) > self.keep:
            self.versions.popitem(last=False)

    def get(self, version: int) -> Optional[LearnedPolicy]:
        return self.versions.get(int(version))

    @torch.no_grad()
    def evaluate(self, policy: LearnedPolicy, obs: np.ndarray, state: torch.Tensor, action: np.ndarray):
        """What the node computed for ``obs`` from ``state``: ``(value, log_prob(action), new_state, norm_obs)``."""
        x = torch.as_tensor(policy.obs_norm(np.asarray(obs, np.float32).reshape(-1))).unsqueeze(0)
        mean, value, new_state = policy.model.step(x, state)
        logp = policy.sampler().log_prob(np.asarray(action, np.float32).reshape(1, -1), mean.numpy())
        return float(value[0]), float(logp[0]), new_state, x[0]


def _mismatch(value: float, value_node: float, logp: float, logp_node: float, atol: float) -> float:
    """How far a recomputed step is from the node's, as a fraction of the tolerance (<= 1: verified): ``atol`` on
    the value, 5 x ``atol`` on the log-prob, each plus 1e-5 relative."""
    return max(
        abs(value - value_node) / (atol + 1e-5 * abs(value_node)),
        abs(logp - logp_node) / (atol * 5 + 1e-5 * abs(logp_node)),
    )


class Lane:
    """One vehicle's stream (one namespace)."""

    def __init__(self, name: str):
        self.name = name
        self.state: Optional[torch.Tensor] = None  # behaviour recurrent state before the next step; None: unsynced
        self.last_step: Optional[int] = None  # last AgentStep id seen
        self.waiting: "collections.OrderedDict[int, Transition]" = collections.OrderedDict()  # verified, no event yet
        self.events: dict[int, EventMsg] = {}
        self.last_event_step: Optional[int] = None
        self.run: list[Transition] = []  # the open run
        self.runs: list[list[Transition]] = []  # closed runs since the last rollout
        self.next_value: dict[int, float] = {}  # step -> value of verified steps (for run-end bootstraps)
        self.episode: Optional[dict] = None  # stats of the episode in progress (from events)


class TopicRolloutBuilder:
    """Aligns the streams of many vehicles into transitions and builds recurrent-PPO sequence batches."""

    def __init__(
        self,
        seq_len: int,
        gamma: float,
        gae_lambda: float,
        reward_scale: float,
        max_policy_lag: int = 0,
        atol: float = 1e-4,
        keep_versions: int = 8,
    ):
        self.seq_len, self.gamma, self.gae_lambda, self.reward_scale = seq_len, gamma, gae_lambda, reward_scale
        self.max_policy_lag = int(max_policy_lag)
        self.atol = atol
        self.bank = PolicyBank(keep_versions)
        self.current_version = 0
        self.lanes: dict[str, Lane] = {}
        self.finished_episodes: list[dict] = []
        self.counters = collections.Counter()
        self.misaligned = 0  # transitions whose event step != action step + 1 (must stay 0; checked on build)

    # ---------------------------------------------------------------------------------------- versions
    def set_policy(self, version: int, policy: LearnedPolicy) -> None:
        """A new version was published: its transitions are the ones trained on from now on."""
        self.bank.add(version, policy)
        self.current_version = int(version)

    def lane(self, name: str) -> Lane:
        if name not in self.lanes:
            self.lanes[name] = Lane(name)
        return self.lanes[name]

    def _accepts(self, version: int) -> bool:
        return 0 <= self.current_version - version <= self.max_policy_lag

    # ---------------------------------------------------------------------------------------- agent/step
    def add_step(self, lane_name: str, m: StepMsg) -> None:
        ln = self.lane(lane_name)
        c = self.counters
        c["steps_received"] += 1
        if ln.last_step is not None and m.step <= ln.last_step:  # sim restarted (ids from 0) or node replayed
            c["stream_restarts"] += 1
            self._break(ln)
            # forget the old stream's events too: an old event with a reused step id must never pair with a new step
            ln.state, ln.waiting, ln.events = None, collections.OrderedDict(), {}
        elif ln.last_step is not None and m.step != ln.last_step + 1:
            c["step_gaps"] += 1
            self._break(ln)
        ln.last_step = m.step
        pol = self.bank.get(m.policy_version)
        if pol is None or len(m.observation) != pol.obs_dim:
            c["unknown_version"] += 1
            ln.state = None
            self._break(ln)
            return
        # the closest candidate within the tolerance, not the first: at a memory reset the tracked state can come
        # within it too (an untrained network's outputs barely depend on its memory), and keeping it would fail
        # the next step. A tracked state within 1 % of the tolerance is the node's without trying zeros.
        cands = ([ln.state] if ln.state is not None else []) + [pol.model.initial_state(1)]
        best = None
        for i, cand in enumerate(cands):
            value, logp, new_state, x = self.bank.evaluate(pol, m.observation, cand, m.action)
            err = _mismatch(value, m.value, logp, m.log_prob, self.atol)
            if err <= 1.0 and (best is None or err < best[0]):
                best = (err, i, cand, new_state, x)
            if best is not None and best[0] < 0.01:
                break
        if best is not None:
            _, i, cand, new_state, x = best
            start = i == len(cands) - 1  # verified from zeros: the node reset its memory here
            if ln.state is None:
                c["synced"] += 1
            elif start:
                c["memory_resets"] += 1
        else:
            if ln.state is not None:
                c["unverified"] += 1
            else:
                c["unsynced_steps"] += 1
            ln.state = None
            self._break(ln)
            return
        tr = Transition(
            m.step,
            int(m.policy_version),
            x,
            np.asarray(m.observation, np.float32),
            torch.as_tensor(np.asarray(m.action, np.float32)),
            float(m.log_prob),
            float(m.value),
            cand[0].clone(),
            bool(start),
        )
        ln.state = new_state
        ln.next_value[m.step] = float(m.value)
        if len(ln.next_value) > 64:
            for k in sorted(ln.next_value)[:-32]:
                del ln.next_value[k]
        if not m.active:
            c["inactive"] += 1
            self._break(ln)
            return
        if not self._accepts(tr.version):
            c["dropped_stale"] += 1
            self._break(ln)
            return
        ln.waiting[m.step] = tr
        self._match(ln)

    # ---------------------------------------------------------------------------------------- sim/episode
    def add_event(self, lane_name: str, e: EventMsg) -> None:
        ln = self.lane(lane_name)
        self.counters["events_received"] += 1
        if ln.last_event_step is not None and e.step <= ln.last_event_step:
            self.counters["event_stream_restarts"] += 1
            ln.episode, ln.events = None, {}
        elif ln.last_event_step is not None and e.step != ln.last_event_step + 1:
            self.counters["event_gaps"] += 1  # events are published every step once the episode runs
            ln.episode = None
        ln.last_event_step = e.step
        ln.events[e.step] = e
        # episode statistics, from the sim's own reward (unscaled), whatever policy flew
        if ln.episode is None or ln.episode["id"] != e.episode:
            ln.episode = {
                "id": e.episode,
                "return": 0.0,
                "length": 0,
                "smoothness_penalty": 0.0,
                "whole": ln.episode is not None,
            }
        ep = ln.episode
        ep["return"] += e.reward
        ep["length"] += 1
        ep["smoothness_penalty"] += e.reward_smoothness
        if e.terminated or e.truncated:
            if ep["whole"]:
                self.finished_episodes.append(
                    {
                        "return": ep["return"],
                        "length": ep["length"],
                        "success": float(e.goal_reached),
                        "collisions": float(e.collisions),
                        "distance_to_goal": e.distance_to_goal,
                        "smoothness_penalty": ep["smoothness_penalty"],
                        "lane": ln.name,
                    }
                )
            ln.episode = {"id": None, "return": 0.0, "length": 0, "smoothness_penalty": 0.0, "whole": True}
        self._match(ln)

    # ---------------------------------------------------------------------------------------- alignment
    def _match(self, ln: Lane) -> None:
        """Pair waiting transitions k with event k+1, in step order; a transition whose event can no longer come
        (a later event already arrived: events are in order) is dropped and breaks the run."""
        while ln.waiting:
            k, tr = next(iter(ln.waiting.items()))
            ev = ln.events.get(k + 1)
            if ev is None:
                if ln.last_event_step is not None and ln.last_event_step > k + 1:
                    ln.waiting.popitem(last=False)
                    self.counters["missing_event"] += 1
                    self._break(ln)
                    continue
                break
            ln.waiting.popitem(last=False)
            if ev.step != tr.step + 1:  # cannot happen by construction; counted and checked by the tests
                self.misaligned += 1
                continue
            if not self._accepts(tr.version):  # a new version was published while it waited for its event
                self.counters["dropped_stale"] += 1
                self._break(ln)
                continue
            r = float(ev.reward) * self.reward_scale
            done = bool(ev.terminated or ev.truncated)
            if ev.truncated and not ev.terminated:
                r += self.gamma * tr.value  # final observation not published: bootstrap V of the last one seen
            tr.reward, tr.done, tr.event_step = r, done, int(ev.step)
            if ln.run and (ln.run[-1].step + 1 != tr.step):
                self._break(ln)
            ln.run.append(tr)
            self.counters["transitions"] += 1
        for k in [k for k in ln.events if k <= (ln.last_event_step or 0) - 256]:
            del ln.events[k]

    def _break(self, ln: Lane) -> None:
        if ln.run:
            ln.runs.append(ln.run)
            ln.run = []
        # transitions still waiting belong to the broken run's end: they stay and open the next one in order

    # ---------------------------------------------------------------------------------------- rollouts
    def trainable_steps(self) -> int:
        L = self.seq_len
        return sum((len(r) // L) * L for ln in self.lanes.values() for r in ln.runs + ([ln.run] if ln.run else []))

    def build(self) -> Optional[dict]:
        """Close every run, compute GAE per run, cut into ``seq_len`` chunks; the batch of
        :meth:`RecurrentPPO.update` (+ ``num_steps``, ``raw_obs`` for the normaliser, ``step_ids``, ``lane_steps``:
        the steps each vehicle contributes). Returns None
        when there is not one whole chunk. Clears the collected runs (all of them are of the current version)."""
        L = self.seq_len
        chunks = []
        lane_steps = {}
        for ln in self.lanes.values():
            self._break(ln)
            lane_steps[ln.name] = sum((len(run) // L) * L for run in ln.runs)
            for run in ln.runs:
                n = len(run)
                rewards = np.array([t.reward for t in run], np.float64)[:, None]
                values = np.array([t.value for t in run], np.float64)[:, None]
                dones = np.array([t.done for t in run], np.float64)[:, None]
                nxt = ln.next_value.get(run[-1].step + 1, run[-1].value)
                adv, ret = compute_gae(rewards, values, dones, np.array([nxt]), self.gamma, self.gae_lambda)
                for c0 in range(0, n - L + 1, L):
                    part = run[c0 : c0 + L]
                    chunks.append((part, adv[c0 : c0 + L, 0], ret[c0 : c0 + L, 0]))
                self.counters["untrained_tail"] += n % L
            ln.runs = []
        if not chunks:
            return None
        S = len(chunks)

        obs = torch.stack([torch.stack([t.obs for t in part]) for part, _, _ in chunks], dim=1)
        actions = torch.stack([torch.stack([t.action for t in part]) for part, _, _ in chunks], dim=1)
        starts = torch.tensor([[float(t.start) for t in part] for part, _, _ in chunks]).T
        logprobs = torch.tensor([[t.log_prob for t in part] for part, _, _ in chunks]).T
        values = torch.tensor([[t.value for t in part] for part, _, _ in chunks]).T
        adv = torch.as_tensor(np.stack([a for _, a, _ in chunks], 1), dtype=torch.float32)
        ret = torch.as_tensor(np.stack([r for _, _, r in chunks], 1), dtype=torch.float32)
        init_states = torch.stack([part[0].state for part, _, _ in chunks])
        step_ids = np.array([[t.step for t in part] for part, _, _ in chunks]).T
        event_ids = np.array([[t.event_step for t in part] for part, _, _ in chunks]).T
        versions = {t.version for part, _, _ in chunks for t in part}
        raw = np.stack([t.raw_obs for part, _, _ in chunks for t in part])
        return {
            "obs": obs,
            "starts": starts,
            "actions": actions,
            "logprobs": logprobs,
            "values": values,
            "advantages": adv,
            "returns": ret,
            "init_states": init_states,
            "values_np": values.numpy().astype(np.float64).ravel(),
            "returns_np": ret.numpy().astype(np.float64).ravel(),
            "num_steps": S * L,
            "num_sequences": S,
            "raw_obs": raw,
            "step_ids": step_ids,
            "event_ids": event_ids,
            "versions": sorted(versions),
            "lane_steps": lane_steps,
        }

    def take_episodes(self) -> list[dict]:
        eps, self.finished_episodes = self.finished_episodes, []
        return eps
