"""``policy_node``: the onboard PPO-GRU policy flying through MAVROS.

Listens to ``scan_delta`` (delta variants) or ``scan`` (raw variants), ``mavros/local_position/odom``,
``mavros/state`` and ``sim/goal``; answers every observation with a velocity setpoint on
``mavros/setpoint_velocity/cmd_vel`` (stamped with the scan's stamp) and an ``agent/step`` record; performs the
OFFBOARD handshake through ``mavros/set_mode`` and ``mavros/cmd/arming``; resets its recurrent state when
``sim/episode_end`` reports an episode end; hot-swaps weights from ``agent/policy``.

Bad input and faults (the rules live in :mod:`ppo_gru_agent.onboard`): bad odometry is dropped (the last good
one is kept), a scan without odometry of its instant, with the wrong beam count or giving a non-finite action
gets a hold (zero velocity) instead, out-of-order scan stamps are dropped, NaN / negative ranges read as no
return, a ``/clock`` jumping back does not stall the keep-alive, and ``mavros/state`` silent for
``state_timeout`` s (default 3; the bridge died) counts as a lost FCU link: no requests, not flying, until
the bridge is back. Silent means for that long both on the wall clock and on the node's clock: under
``use_sim_time`` a lockstep sim that waits for an answer stops its clock and its 1 Hz heartbeat alike. Each
kind has its own rate-limited log line.

Determinism (replay parity): the answer to a scan depends on the stamps of the inputs, not on their arrival
order, so replaying a recorded flight (``uav_bringup replay``) reproduces the recorded setpoints. Scans wait in
a queue (in order, none overwritten) for the odometry of their instant; the odometry used is the first one
stamped at or after the scan (the newest one if none comes within ``max_wait``); the vehicle state is the
``mavros/state`` in force at the scan's stamp; the recurrent state is reset at the first flying scan stamped
at or after the ``sim/episode_end`` event that ended the episode.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from mavros_msgs.msg import State
from mavros_msgs.srv import CommandBool, SetMode
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from uav_interfaces.msg import AgentStep, EpisodeEvent, PolicyWeights, ScanDelta

from uav_common.node import config_check, declare_parameters, guard_parameters, run_node, stamp_seconds
from uav_common.node import float32_field, lean_publisher
from uav_sim.observation import ActionLimits, action_to_velocity_command

from .checkpoint import AwaitingWeights, CheckpointError, LearnedPolicy
from .evaluate import load_policy
from .onboard import ObservationAssembler, OffboardHandshake, StampedHistory, StampGate, VehicleOdometry, Watchdog
from .parameters import POLICY_NODE


class PolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__("policy_node", **kwargs)
        v = declare_parameters(self, POLICY_NODE)
        spec = v["policy"]
        # the world the sim flies, as the profiles pass it: only reported, the observation is the same in every
        # world (one goal scale, uav_sim.world.GOAL_SCALE, as in the env)
        world = v["world"]
        self.control_dt = v["control_period"]
        self.max_odom_age = v["max_odom_age"]
        self.handshake = OffboardHandshake(enabled=v["offboard_handshake"])
        with config_check(self):
            try:
                # "topic:<variant>": no weights until agent/policy brings them (a trainer's), hold meanwhile
                self.policy = AwaitingWeights(spec[len("topic:") :]) if spec.startswith("topic:") else load_policy(spec)
            except (CheckpointError, OSError) as e:
                raise ValueError(f"policy: {e}" if spec in str(e) else f"policy {spec!r}: {e}") from None
        if isinstance(self.policy, (LearnedPolicy, AwaitingWeights)):
            self.policy.deterministic = v["deterministic"]
            import torch

            # batch-1 inference gains nothing from more threads; on a loaded machine extra threads stall the
            # callbacks long enough for best-effort inputs to be dropped
            torch.set_num_threads(v["torch_threads"])
        self.delta_lidar = bool(getattr(self.policy, "env_kwargs", {}).get("delta_lidar", False))
        self.limits = ActionLimits()
        self.assembler = ObservationAssembler(self.delta_lidar)
        self.odom: VehicleOdometry | None = None
        self.goal: np.ndarray | None = None
        self.state = State()
        self.odoms = StampedHistory(maxlen=64)
        self.states = StampedHistory(maxlen=32)
        self.state_watch = Watchdog(v["state_timeout"])  # on the wall clock
        self.state_watch_node_clock = Watchdog(self.state_watch.timeout)  # on /clock under use_sim_time
        self.link_lost = False
        self.stamp_gate = StampGate()
        self.keep_alive_watch = Watchdog(0.25)
        self.reset_from: float | None = -math.inf  # reset the memory at the first flying scan stamped >= this
        self.policy_version = int(getattr(self.policy, "policy_version", 0))
        self.counters = {
            "observations": 0,
            "answered": 0,
            "dropped_no_odom": 0,
            "dropped_no_goal": 0,
            "bad_observation": 0,
            "weights_loaded": 0,
            "weights_rejected": 0,
        }

        self.cmd_pub = lean_publisher(self, TwistStamped, "mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data)
        self.step_pub = lean_publisher(self, AgentStep, "agent/step", QoSProfile(depth=100))
        self.arming = self.create_client(CommandBool, "mavros/cmd/arming")
        self.set_mode = self.create_client(SetMode, "mavros/set_mode")
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(
            State, "mavros/state", self.on_state, QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        )
        # sensor QoS (best effort) with a deeper queue: a callback stalled by the machine's load loses no input
        sensor_in = QoSProfile(
            depth=20, reliability=qos_profile_sensor_data.reliability, durability=qos_profile_sensor_data.durability
        )
        self.create_subscription(Odometry, "mavros/local_position/odom", self.on_odom, sensor_in)
        self.create_subscription(PoseStamped, "sim/goal", self.on_goal, latched)
        self.create_subscription(EpisodeEvent, "sim/episode_end", self.on_episode, QoSProfile(depth=10))
        self.create_subscription(PolicyWeights, "agent/policy", self.on_weights, latched)
        if self.delta_lidar:
            self.create_subscription(ScanDelta, "scan_delta", self.on_scan_delta, sensor_in)
        else:
            self.create_subscription(LaserScan, "scan", self.on_scan, sensor_in)
        # keep-alive: the setpoint stream must not stop while no observation comes (PX4 would fail safe)
        self.create_timer(0.1, self.keep_alive)
        self.wall = rclpy.clock.Clock()
        self.pending: list[tuple] = []  # (wall arrival, stamp, ranges, delta), in arrival order
        self.max_pending = 20
        self.max_wait = v["max_wait"]
        # the odometry wait is checked at half its length: a faster timer only adds wake-ups on the latency path
        self.create_timer(max(self.max_wait / 2, 0.005), self.flush, clock=self.wall)
        self.create_timer(0.5, self.check_link, clock=self.wall)
        self._last_cmd_time = -1.0
        guard_parameters(self, POLICY_NODE, self._apply_parameters)
        self.get_logger().info(
            f"policy_node: {getattr(self.policy, 'name', spec)} "
            f"({'scan_delta' if self.delta_lidar else 'scan'} input, world {world})"
        )

    def _apply_parameters(self, changes: dict) -> None:
        """Run-time changes of the parameters that are not read-only (their Param has checked them)."""
        self.max_odom_age = changes.get("max_odom_age", self.max_odom_age)
        if "state_timeout" in changes:
            self.state_watch.timeout = self.state_watch_node_clock.timeout = changes["state_timeout"]
        if "deterministic" in changes and hasattr(self.policy, "deterministic"):
            self.policy.deterministic = changes["deterministic"]

    # -------------------------------------------------------------------------------------- inputs
    def on_state(self, msg: State) -> None:
        self.state = msg
        self.states.add(stamp_seconds(msg.header.stamp), msg)
        self.state_watch.feed(self._wall_s())
        self.state_watch_node_clock.feed(self._node_s())
        if self.link_lost:
            self.link_lost = False
            self.get_logger().info(f"mavros/state back (connected: {msg.connected}, mode {msg.mode})")

    def check_link(self) -> None:
        """No mavros/state for state_timeout s: the bridge is gone; its last (latched) state is not the truth.
        Both clocks must say so: a lockstep sim stalled 3 s of wall time (waiting for an answer on a loaded
        machine) sends no heartbeat in that time, but its clock stood still too, and the link was fine."""
        if (
            not self.link_lost
            and self.state_watch.last is not None
            and self.state_watch.expired(self._wall_s())
            and self.state_watch_node_clock.expired(self._node_s())
        ):
            self.link_lost = True
            self.state = State(connected=False, armed=self.state.armed, mode=self.state.mode)
            self.get_logger().warning(
                f"no mavros/state for {self.state_watch.timeout:.1f} s: FCU link considered "
                "lost (connected: false); holding, no OFFBOARD requests until it is back",
                throttle_duration_sec=5.0,
            )

    def on_odom(self, msg: Odometry) -> None:
        p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
        od = VehicleOdometry.from_odometry_fields(
            stamp_seconds(msg.header.stamp), p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z
        )
        if od is None:
            self.get_logger().warning("dropped odometry with NaN or a non-unit quaternion", throttle_duration_sec=5.0)
            return
        self.odom = od
        self.odoms.add(od.stamp, od)
        self.flush()

    def on_goal(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.goal = np.array([p.x, p.y, p.z])

    def on_episode(self, msg: EpisodeEvent) -> None:
        if msg.terminated or msg.truncated:
            t = stamp_seconds(msg.header.stamp)
            self.reset_from = t if self.reset_from is None else min(self.reset_from, t)

    def on_weights(self, msg: PolicyWeights) -> None:
        if msg.version <= self.policy_version and self.counters["weights_loaded"]:
            return
        try:
            new = LearnedPolicy.from_bytes(bytes(msg.data), deterministic=getattr(self.policy, "deterministic", True))
            if new.obs_dim != getattr(self.policy, "obs_dim", new.obs_dim):
                raise CheckpointError(
                    f"weights expect {new.obs_dim} inputs, this node builds {getattr(self.policy, 'obs_dim', '?')}"
                )
        except (CheckpointError, ValueError) as e:
            self.counters["weights_rejected"] += 1
            self.get_logger().error(f"rejected policy weights version {msg.version}: {e}", throttle_duration_sec=5.0)
            return
        new._state = getattr(self.policy, "_state", new._state)  # keep the memory of the running episode
        self.policy, self.policy_version = new, int(msg.version)
        self.counters["weights_loaded"] += 1

    def on_scan_delta(self, msg: ScanDelta) -> None:
        self._queue((self._wall_s(), msg.header.stamp, msg.ranges, msg.delta))

    def on_scan(self, msg: LaserScan) -> None:
        self._queue((self._wall_s(), msg.header.stamp, msg.ranges, None))

    def _queue(self, item) -> None:
        self.pending.append(item)
        if len(self.pending) > self.max_pending:  # only if odometry stopped and the timers starve
            self.pending.pop(0)
            self.get_logger().warning("observation queue full: dropped the oldest scan", throttle_duration_sec=5.0)
        self.flush()

    def _wall_s(self) -> float:
        return self.wall.now().nanoseconds * 1e-9

    def _node_s(self) -> float:
        """The node's clock (/clock under use_sim_time), s."""
        return self.get_clock().now().nanoseconds * 1e-9

    def flush(self) -> None:
        """Act on the queued observations, in order, once the odometry of each one's instant is in (or after
        ``max_wait``)."""
        while self.pending:
            arrived, stamp, ranges, delta = self.pending[0]
            have_odom = self.odoms.newest_stamp >= stamp_seconds(stamp) - 1e-6
            if not (have_odom or self._wall_s() - arrived > self.max_wait):
                return
            self.pending.pop(0)
            self.act(stamp, ranges, delta)

    # ----------------------------------------------------------------------------------------- act
    def act(self, stamp, ranges, delta) -> None:
        self.counters["observations"] += 1
        t = stamp_seconds(stamp)
        if not self.stamp_gate.accept(t):
            self.get_logger().warning(
                f"dropped a scan stamped {t:.3f}, not after the last one "
                f"({self.stamp_gate.last:.3f}) (counters: {self.stamp_gate.counters})",
                throttle_duration_sec=5.0,
            )
            return
        odom = self.odoms.first_from(t) or self.odoms.newest  # the odometry of the scan's instant
        if odom is None or abs(odom.stamp - t) > self.max_odom_age:
            self.counters["dropped_no_odom"] += 1
            self.get_logger().warning(
                "no recent odometry for this scan: holding (zero velocity)", throttle_duration_sec=5.0
            )
            self.send(stamp, np.zeros(3), 0.0)
            return
        if self.goal is None:
            self.counters["dropped_no_goal"] += 1
            self.get_logger().warning("no goal on sim/goal yet: holding", throttle_duration_sec=5.0)
            self.send(stamp, np.zeros(3), 0.0)
            return
        try:
            obs = self.assembler.build(ranges, delta, odom, self.goal)
        except ValueError as e:
            self.counters["bad_observation"] += 1
            self.get_logger().warning(f"bad observation, holding: {e}", throttle_duration_sec=5.0)
            self.send(stamp, np.zeros(3), 0.0)
            return
        state = self.states.in_force(t) or State()  # the vehicle's state at the scan's instant
        flying = not self.link_lost and state.connected and self.handshake.flying(state.mode, state.armed)
        if (
            flying
            and self.reset_from is not None
            and (t >= self.reset_from - 1e-6 or self.reset_from - t > self.stamp_gate.clock_jump_back)
        ):
            self.policy.reset()
            self.reset_from = None
        if hasattr(self.policy, "step_sample"):  # sample: the unclipped action whose log-prob logp is (for PPO)
            action, value, logp, sample = self.policy.step_sample(obs)
        elif hasattr(self.policy, "step"):
            action, value, logp = self.policy.step(obs)
            sample = action
        else:
            action, value, logp = self.policy.act(obs), 0.0, 0.0
            sample = action
        try:
            velocity, yaw_rate = action_to_velocity_command(action, odom.yaw, "px4_4", self.limits)
        except ValueError as e:  # NaN / inf action: never a NaN setpoint
            self.counters["bad_observation"] += 1
            self.get_logger().error(f"policy gave a bad action, holding: {e}", throttle_duration_sec=5.0)
            velocity, yaw_rate, flying = np.zeros(3), 0.0, False
        if not flying:
            velocity, yaw_rate = np.zeros(3), 0.0
        self.send(stamp, velocity, yaw_rate)
        rec = AgentStep()
        rec.header.stamp = stamp
        rec.step = int(round(t / self.control_dt))
        rec.policy_version = self.policy_version
        rec.observation = float32_field(obs)
        rec.action = float32_field(sample)  # unclipped; the vehicle flew clip(sample)
        rec.log_prob, rec.value, rec.active = float(logp), float(value), bool(flying)
        self.step_pub.publish(rec)
        self.counters["answered"] += 1

    def send(self, stamp, velocity: np.ndarray, yaw_rate: float) -> None:
        msg = TwistStamped()
        msg.header.stamp, msg.header.frame_id = stamp, "map"
        msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(v) for v in velocity)
        msg.twist.angular.z = float(yaw_rate)
        self.cmd_pub.publish(msg)
        now = self.get_clock().now().nanoseconds * 1e-9
        self._last_cmd_time = now
        self.keep_alive_watch.feed(now)
        self.handshake.note_setpoint_sent(now)
        self.request_offboard(now)

    def keep_alive(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if self.keep_alive_watch.expired(now):  # a /clock that jumped back rebases it, never stalls it
            # no observation lately: keep the stream alive with a hold, PX4 needs >= 2 Hz
            self.send(self.get_clock().now().to_msg(), np.zeros(3), 0.0)

    def request_offboard(self, now: float) -> None:
        what = self.handshake.decide(now, self.state.connected, self.state.mode, self.state.armed)
        if what == "set_mode" and self.set_mode.service_is_ready():
            self.get_logger().info("requesting OFFBOARD")
            self.set_mode.call_async(SetMode.Request(base_mode=0, custom_mode="OFFBOARD"))
        elif what == "arm" and self.arming.service_is_ready():
            self.get_logger().info("requesting arming")
            self.arming.call_async(CommandBool.Request(value=True))


COMPONENT = PolicyNode
"""What a container (``uav_bringup container``) builds for ``ppo_gru_agent policy_node``."""


def main(args=None) -> int:
    return run_node(PolicyNode, args)


if __name__ == "__main__":
    sys.exit(main())
