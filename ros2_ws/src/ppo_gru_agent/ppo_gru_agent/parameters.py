"""The parameters of ``policy_node`` and ``trainer_node`` (plain data, no torch: read by the nodes, the supervisor,
the docs and the tests).

``trainer_node`` takes every field of :class:`~ppo_gru_agent.ppo_config.PPOConfig` under its own name, with the
bounds :meth:`PPOConfig.validate` checks (``PPO_RANGES``).
"""

import dataclasses

from uav_common.parameters import Param

from . import VARIANTS
from .dataclass_args import field_docs
from .ppo_config import GUIDES, PPO_RANGES, PPOConfig

WORLDS = ("corridor", "tunnel")

POLICY_NODE = (
    Param(
        "policy",
        "gru_delta",
        "a shipped policy (gru_delta, gru, lstm), baseline, a checkpoint path, or "
        "topic:<variant> (hold until a trainer's weights arrive on agent/policy)",
        nonempty=True,
    ),
    Param(
        "world",
        "corridor",
        "the world the sim flies (reported only: the observation is the same in every world)",
        choices=WORLDS,
    ),
    Param("control_period", 0.05, "s per control step: the step id of a scan is its stamp / this", min=0.001, max=10.0),
    Param("max_odom_age", 0.2, "s: a scan with odometry off by more gets a hold", min=0.001, max=10.0, read_only=False),
    Param("deterministic", True, "act with the mean action (false: sample, as in training)", read_only=False),
    Param("offboard_handshake", True, "request OFFBOARD and arming through mavros/set_mode and mavros/cmd/arming"),
    Param("torch_threads", 1, "torch threads for inference", min=1, max=256),
    Param("state_timeout", 3.0, "s without mavros/state before the link is lost", min=0.1, max=3600.0, read_only=False),
    Param("max_wait", 0.05, "s of wall time a scan waits for its odometry", min=0.0, max=10.0),
)

TRAINER_SKIP = {"num_envs", "num_workers", "target_kl"}
"""PPOConfig fields the trainer does not take: the number of namespaces is num_envs, the envs are the graph's."""


def _ppo_params() -> tuple[Param, ...]:
    docs = field_docs(PPOConfig)
    out = []
    for f in dataclasses.fields(PPOConfig):
        if f.name in TRAINER_SKIP:
            continue
        desc = (docs.get(f.name, "") or f.name).split(". ")[0].rstrip(".")
        if f.name == "guide":
            out.append(Param(f.name, f.default, desc, choices=GUIDES))
        elif f.name in PPO_RANGES:
            lo, hi = PPO_RANGES[f.name]
            kind = "integer" if isinstance(f.default, int) and not isinstance(f.default, bool) else "double"
            conv = int if kind == "integer" else float
            out.append(Param(f.name, f.default, desc, type=kind, min=conv(lo), max=conv(hi)))
        else:
            out.append(Param(f.name, f.default, desc))
    return tuple(out)


TRAINER_NODE = (
    Param("namespaces", [""], "namespaces of the vehicles trained on ('' = this node's own)", type="string_array"),
    Param("variant", "gru_delta", "model variant", choices=tuple(VARIANTS)),
    Param("seed", 0, "seed of torch and the minibatch shuffling", min=0),
    Param("out", "", "output folder; '': runs/train_topics/<variant>_s<seed>"),
    Param("resume", False, "continue from <out>/last.safetensors"),
    Param("tensorboard", True, "write TensorBoard event files under <out>/tb"),
    Param(
        "max_policy_lag",
        0,
        "policy versions a transition may lag behind the learner (0: drop older ones)",
        min=0,
        max=1000,
    ),
    Param(
        "queue_depth",
        20000,
        "depth of each subscription (the DDS reader buffers while an update runs)",
        min=1,
        max=10_000_000,
    ),
) + _ppo_params()

NODES = {"policy_node": POLICY_NODE, "trainer_node": TRAINER_NODE}
"""Executable -> its parameters (what the supervisor checks ``--set`` against)."""
