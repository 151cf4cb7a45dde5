"""``trainer_node``: recurrent PPO over topics (thin rclpy shell around :mod:`ppo_gru_agent.topic_trainer`).

Subscribes ``<ns>/agent/step`` (AgentStep) and ``<ns>/sim/episode`` (EpisodeEvent) of every namespace in the
parameter ``namespaces`` (e.g. ``['/uav0', '/uav1']``; ``['']`` = this node's own namespace), aligns them into
transitions (see :mod:`ppo_gru_agent.topic_rollouts` for the step-id convention, the recurrent-state
re-computation and the stale-version rule), runs the in-process trainer's PPO update every
``num_envs * rollout_steps`` trainable steps (``num_envs`` = the number of namespaces), saves
``<out>/last.safetensors`` and then publishes the new weights on ``agent/policy`` (PolicyWeights, transient local:
a policy node that starts later gets the current version). Exits 0 once ``total_steps`` are trained (the
``train`` profile then ends the run).

Parameters: ``namespaces``, ``variant``, ``seed``, ``out`` (default ``runs/train_topics/<variant>_s<seed>``),
``resume`` (continue from ``<out>/last.safetensors``, like ``train --resume``), ``tensorboard`` (event files under
``<out>/tb``, as ``train`` writes them), ``max_policy_lag`` (0: drop
transitions of older versions), ``queue_depth`` (per subscription; the DDS reader buffers while an update runs),
and every numeric / boolean field of :class:`ppo_gru_agent.ppo.PPOConfig` under its own name (``total_steps``,
``rollout_steps``, ``seq_len``, ``learning_rate``, ...).
"""

from __future__ import annotations

import dataclasses
import re
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from uav_common.executor import CachedWaitSetExecutor
from uav_common.node import config_check, declare_parameters, lean_publisher, run_node
from uav_interfaces.msg import AgentStep, EpisodeEvent, PolicyWeights

from .checkpoint import CheckpointError
from .parameters import TRAINER_NODE, TRAINER_SKIP
from .ppo_config import PPOConfig
from .topic_rollouts import EventMsg, StepMsg, decode_message
from .topic_trainer import TopicTrainer, progress_line

NAMESPACE = re.compile(r"^(/?[A-Za-z][A-Za-z0-9_]*)*/?$")


class TrainerNode(Node):
    def __init__(self):
        super().__init__("trainer_node")
        v = declare_parameters(self, TRAINER_NODE)
        namespaces, variant, seed = list(v["namespaces"]), v["variant"], v["seed"]
        out = v["out"] or f"runs/train_topics/{variant}_s{seed}"
        ppo = {f.name: v[f.name] for f in dataclasses.fields(PPOConfig) if f.name not in TRAINER_SKIP}
        with config_check(self):
            bad = [ns for ns in namespaces if not NAMESPACE.match(ns)]
            if bad or not namespaces:
                raise ValueError(
                    f"namespaces {namespaces!r}: expected ROS namespaces such as '/uav0' ('' = this "
                    f"node's own){', not ' + repr(bad[0]) if bad else ''}"
                )
            PPOConfig(**{**ppo, "num_envs": max(1, len(namespaces)), "num_workers": 0}).validate()
            try:
                self.trainer = TopicTrainer(
                    variant,
                    seed,
                    out,
                    namespaces,
                    ppo,
                    resume=v["resume"],
                    max_policy_lag=v["max_policy_lag"],
                    log=self.get_logger().info,
                    tensorboard=v["tensorboard"],
                )
            except CheckpointError as e:
                raise ValueError(f"resume: {e}") from None
            except OSError as e:
                raise ValueError(f"out {out!r}: {e}") from None
        depth = v["queue_depth"]
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.weights_pub = lean_publisher(self, PolicyWeights, "agent/policy", latched)
        # reliable, deep: while an update runs the DDS readers keep the streams (nothing lost, nothing misaligned)
        qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        for ns in namespaces:
            base = ns.rstrip("/")
            self.create_subscription(
                AgentStep, f"{base}/agent/step" if base else "agent/step", lambda m, ns=ns: self.on_step(ns, m), qos
            )
            self.create_subscription(
                EpisodeEvent,
                f"{base}/sim/episode" if base else "sim/episode",
                lambda m, ns=ns: self.on_event(ns, m),
                qos,
            )
        self._last_report = time.monotonic()
        self.publish_weights()
        cfg = self.trainer.cfg
        self.get_logger().info(
            f"trainer_node: {variant} over {len(namespaces)} namespace(s) {namespaces}, "
            f"{cfg.steps_per_update()} steps/update, {cfg.total_steps} steps total, out={self.trainer.out}, "
            f"version {self.trainer.version}"
        )

    def on_step(self, ns: str, m: AgentStep) -> None:
        self.trainer.builder.add_step(ns, decode_message(StepMsg, m))

    def on_event(self, ns: str, m: EpisodeEvent) -> None:
        self.trainer.builder.add_event(ns, decode_message(EventMsg, m))

    def publish_weights(self) -> None:
        version, data, meta = self.trainer.weights()
        self.weights_pub.publish(
            PolicyWeights(
                version=version, variant=self.trainer.variant, format="safetensors", metadata_json=meta, data=data
            )
        )

    def tick(self) -> bool:
        """Train when a rollout is complete. Returns False once the step budget is done."""
        if self.trainer.ready():
            row = self.trainer.train_once()
            if row is not None:
                self.publish_weights()
                self.get_logger().info(progress_line(row, self.trainer.cfg.total_steps))
        now = time.monotonic()
        if now - self._last_report > 15.0:
            self._last_report = now
            self.get_logger().info(
                f"trainer: {self.trainer.builder.trainable_steps()}/"
                f"{self.trainer.cfg.steps_per_update()} steps for the next update; "
                f"counters {dict(self.trainer.builder.counters)}"
            )
        return not self.trainer.done()


def _train(node: TrainerNode) -> int:
    """Spin until the step budget is trained; the summary is written however the run ends."""
    finished = False
    try:
        executor = CachedWaitSetExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.02)
            if not node.tick():
                node.get_logger().info(f"trainer: {node.trainer.agent.global_step} steps trained, done")
                finished = True
                break
    finally:
        node.trainer.write_summary(interrupted=not finished and not node.trainer.done())
    return 0


def main(args=None) -> int:
    return run_node(TrainerNode, args, spin=_train)


if __name__ == "__main__":
    sys.exit(main())
