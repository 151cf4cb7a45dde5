"""``sim_node``: the Gazebo + PX4 SITL of the graph.

Publishes ``scan`` (LaserScan, SensorDataQoS, one per control step), ``sim/ground_truth/odom`` (built only while
someone subscribes), ``sim/episode`` (EpisodeEvent) and ``/clock``; speaks MAVLink like PX4 SITL on loopback UDP.

Clock modes:
- ``realtime``: a wall-clock timer runs one step every 1/20 s; messages are stamped with the sim time too
  (it advances with the wall clock), so the graph may or may not use ``use_sim_time``.
- ``lockstep``: step k+1 is taken only once the policy has answered step k (``agent/step`` with that step id)
  and its setpoint has come in over MAVLink, or after ``lockstep_timeout`` s (counted as a missed step). Every
  node then runs on ``use_sim_time`` and the chain runs as fast as it can, with nothing lost or misaligned.
  An episode starts at the first step the policy answers as flying (``active``) with the vehicle armed, not at
  the arming command (which comes in over MAVLink at whatever step the handshake reached): so a lockstep run
  with a deterministic policy flies the same episode every time.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_srvs.srv import Trigger
from builtin_interfaces.msg import Time
from uav_common.node import config_check, declare_parameters, guard_parameters, run_node, wanted
from uav_common.node import float32_field, lean_publisher, stamp_from_seconds
from uav_common.parameters import check_writable
from uav_interfaces.msg import AgentStep, EpisodeEvent

from .env import DEFAULT_NOISE
from .lidar import LidarConfig
from .parameters import SIM_NODE
from .px4_commander import Px4Params
from .sim_runner import RunnerConfig, SimRunner
from .simulator import SimConfig
from .world import WorldConfig


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> Quaternion:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return Quaternion(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )


class SimNode(Node):
    def __init__(self):
        super().__init__("sim_node")
        v = declare_parameters(self, SIM_NODE)
        world = v["world"]
        self.clock_mode = v["clock_mode"]
        self.lockstep_timeout = v["lockstep_timeout"]
        self.max_episodes = v["max_episodes"]
        self.frame_id = v["frame_id"]
        self.stats_file = v["stats_file"]
        noise = v["lidar_noise_std"]
        cfg = RunnerConfig(
            sim=SimConfig(
                world=WorldConfig(
                    world=world,
                    layout=None if v["layout"] < 0 else v["layout"],
                    num_dynamic_obstacles=None if v["num_dynamic_obstacles"] < 0 else v["num_dynamic_obstacles"],
                    obstacle_speed_scale=v["obstacle_speed_scale"],
                    # < 1: only this share of the obstacles (a fixed curriculum stage; 0: empty corridor)
                    obstacle_fraction=v["obstacle_fraction"],
                    # > 0: training-time randomisation of the corridor's width (WorldConfig)
                    corridor_narrowing=v["corridor_narrowing"],
                ),
                lidar=LidarConfig(noise_std=DEFAULT_NOISE.get(world, 0.01) if noise is None else noise),
                caster=v["caster"],
                ground_start=v["ground_start"],
            ),
            px4=Px4Params(),
            seed=v["seed"],
            max_episode_steps=v["max_episode_steps"],
            mavlink_instance=v["mavlink_instance"],
            mavlink_system_id=v["mavlink_system_id"],
            mavlink_bind_host=v["mavlink_bind_host"],
            mavlink_local_port=v["mavlink_local_port"] or None,
            mavlink_remote_port=v["mavlink_remote_port"] or None,
            gcs_link=v["mavlink_gcs"],
            gcs_local_port=v["mavlink_gcs_local_port"] or None,
            gcs_remote_host=v["mavlink_gcs_remote_host"],
            gcs_remote_port=v["mavlink_gcs_remote_port"] or None,
            mavlink_signing_key_file=v["mavlink_signing_key_file"],
        )
        with config_check(self):
            cfg.validate()
            if self.stats_file:
                check_writable("stats_file", self.stats_file)
            try:
                self.runner = SimRunner(cfg, logger=None)
            except OSError as e:
                raise ValueError(
                    f"mavlink_bind_host / mavlink_local_port / mavlink_gcs_local_port: {e.strerror or e}"
                ) from None
        guard_parameters(self, SIM_NODE, self._apply_parameters)
        self._wall = rclpy.clock.Clock()
        # a reliable subscriber on a best-effort sensor topic receives nothing: say so instead of staying silent
        warn = {"incompatible_qos": self.on_incompatible_qos}
        self.scan_pub = lean_publisher(self, LaserScan, "scan", qos_profile_sensor_data, **warn)
        self.odom_pub = lean_publisher(self, Odometry, "sim/ground_truth/odom", qos_profile_sensor_data, **warn)
        self.episode_pub = lean_publisher(self, EpisodeEvent, "sim/episode", QoSProfile(depth=100))
        # the ends alone, for the onboard nodes that only reset on them: every step's event costs each reader a
        # delivery and the sim's publish more per reader
        self.episode_end_pub = lean_publisher(self, EpisodeEvent, "sim/episode_end", QoSProfile(depth=10))
        clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.clock_pub = lean_publisher(self, Clock, "/clock", clock_qos)
        goal_qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.goal_pub = lean_publisher(self, PoseStamped, "sim/goal", goal_qos)
        self.create_service(Trigger, "sim/reset", self.on_reset)
        self.latencies_ms: list[float] = []
        self._tick_stamp: Time | None = None
        self._scan_wall: float | None = None
        self._setpoints_seen = 0
        self.missed_steps = 0
        self.episodes_done = 0
        self._answered_step = -1
        self._policy_flying = False  # the answer to the current step came from a policy flying the vehicle
        self._waiting_since = time.monotonic()
        self._publish_goal()
        self._publish_observation(self.runner.first_scan())
        if self.clock_mode == "lockstep":
            self.create_subscription(AgentStep, "agent/step", self.on_agent_step, QoSProfile(depth=100))
            # the step is driven by the policy's answer (on_agent_step); this slower timer handles commands,
            # setpoints that arrive after their agent/step, and the timeout
            self.create_timer(0.01, self.lockstep_poll, clock=rclpy.clock.Clock())
        else:
            self.create_timer(self.runner.sim.dt, self.realtime_tick, clock=rclpy.clock.Clock())
            # between ticks, read MAVLink every 10 ms: commands are answered promptly, a setpoint is in before the
            # next tick uses it, and the latency needs no faster poll (kernel receive stamps). At 2 ms the poll
            # cost the sim a tenth of a core, which the rest of the graph then waited for on 2 cores
            self.create_timer(0.01, self.realtime_poll, clock=rclpy.clock.Clock())
        gcs = self.runner.gcs
        signing = self.runner.signing
        self.get_logger().info(
            f"sim_node: {world} ({self.clock_mode}), MAVLink on udp {self.runner.endpoint.local_address} "
            f"-> {self.runner.endpoint.remote_address}, ground station "
            + (f"{gcs.local_address} -> {gcs.remote_address}" if gcs else "off")
            + (
                ""
                if signing is None
                else f", signing {'on' if signing.active else 'off until a SETUP_SIGNING'} (key {signing.key_file})"
            )
        )

    def _apply_parameters(self, changes: dict) -> None:
        """Run-time changes of the parameters that are not read-only (their Param has checked them)."""
        self.lockstep_timeout = changes.get("lockstep_timeout", self.lockstep_timeout)
        self.max_episodes = changes.get("max_episodes", self.max_episodes)

    # ----------------------------------------------------------------------------------------- modes
    def realtime_tick(self) -> None:
        self._step()

    def realtime_poll(self) -> None:
        self.runner.poll_mavlink()
        self._note_setpoint()

    def _note_setpoint(self) -> None:
        """Scan-to-setpoint latency: from publishing a scan to the arrival (kernel receive stamp) of the first
        setpoint datagram after it."""
        n = self.runner.commander.counters["setpoints"]
        if n != self._setpoints_seen:
            self._setpoints_seen = n
            if self._scan_wall is not None:
                after = [t for t in self.runner.endpoint.setpoint_arrivals if t >= self._scan_wall]
                if after:
                    self.latencies_ms.append((after[0] - self._scan_wall) * 1e3)
                    self._scan_wall = None

    def on_incompatible_qos(self, event) -> None:
        self.get_logger().warning(
            f"a subscriber asked for a QoS this sensor topic does not offer (policy id {event.last_policy_kind}, "
            f"{event.total_count} so far): a RELIABLE subscription to a BEST_EFFORT topic receives nothing; "
            "subscribe with rclpy.qos.qos_profile_sensor_data",
            throttle_duration_sec=5.0,
        )

    def on_agent_step(self, msg: AgentStep) -> None:
        if int(msg.step) >= self._global_step():
            self._policy_flying = bool(msg.active)
        self._answered_step = max(self._answered_step, int(msg.step))
        if self._answered_step >= self._global_step():
            # the policy answered; its setpoint is on its way over MAVLink (bridge -> UDP): wait for it on the
            # socket instead of spinning a 1 ms timer
            deadline = time.monotonic() + 0.05
            while not self._setpoint_for_current_step() and time.monotonic() < deadline:
                self.runner.endpoint.wait_readable(deadline - time.monotonic())
                self.runner.poll_mavlink()
                self._note_setpoint()
            self.lockstep_poll()

    def _setpoint_for_current_step(self) -> bool:
        c, r = self.runner.commander, self.runner
        return c.last_setpoint_time is not None and c.last_setpoint_time >= r.time - 1e-6

    def lockstep_poll(self) -> None:
        r = self.runner
        r.poll_mavlink()
        self._note_setpoint()
        step_id = self._global_step()
        answered = self._answered_step >= step_id
        # the setpoint that answers step k arrives after the sim reached step k's time: wait for it too
        sp_ok = self._setpoint_for_current_step()
        timed_out = time.monotonic() - self._waiting_since > self.lockstep_timeout
        if (answered and sp_ok) or timed_out:
            if timed_out and not (answered and sp_ok):
                self.missed_steps += 1
                self.get_logger().warning(
                    f"lockstep: no answer to step {step_id} within {self.lockstep_timeout}s "
                    f"({self.missed_steps} missed so far); stepping with the last setpoint",
                    throttle_duration_sec=5.0,
                )
            self._step()
            self._waiting_since = time.monotonic()

    def _stamp(self) -> Time:
        """Lockstep: the sim time itself. Realtime: the wall clock at the start of the current tick (the instant
        the step's state is for), so the graph needs no use_sim_time (and /clock carries the same wall time for
        nodes that do use it). The bridge stamps this step's pose with its receive time (timesync NONE), which is
        never earlier: the delta and policy nodes find the odometry of a scan's instant as soon as it is in."""
        if self.clock_mode == "lockstep":
            return stamp_from_seconds(self.runner.time)
        return self._tick_stamp if self._tick_stamp is not None else self._wall.now().to_msg()

    def _global_step(self) -> int:
        return int(round(self.runner.time / self.runner.sim.dt))

    # ------------------------------------------------------------------------------------------ step
    def _step(self) -> None:
        self._tick_stamp = self._wall.now().to_msg()
        if self.max_episodes and self.episodes_done >= self.max_episodes:
            self.runner.poll_mavlink()
            return
        # lockstep: wait for the policy to fly (see the module docstring); a client that sends no agent/step
        # (e.g. MAVSDK on its own) starts the episode by arming, as in realtime
        start_allowed = self.clock_mode != "lockstep" or self._answered_step < 0 or self._policy_flying
        res = self.runner.tick(start_allowed)
        if res is None:  # not armed yet: the episode has not started, keep the sensors and the clock going
            self._publish_observation(self.runner.first_scan())
            return
        ev = EpisodeEvent()
        ev.header.stamp = self._stamp()
        ev.header.frame_id = "map"
        ev.episode, ev.step = res.episode, self._global_step()
        ev.reward = float(res.reward)
        t = res.terms
        ev.reward_goal, ev.reward_collision = float(t["goal"]), float(t["collision"])
        ev.reward_stability, ev.reward_smoothness, ev.reward_progress = (
            float(t["stability"]),
            float(t["smoothness"]),
            float(t["progress"]),
        )
        ev.collision, ev.goal_reached = bool(res.collision), bool(res.goal_reached)
        ev.terminated, ev.truncated = bool(res.terminated), bool(res.truncated)
        ev.distance_to_goal, ev.collisions = float(res.distance_to_goal), int(res.collisions)
        ranges = res.ranges
        if res.terminated or res.truncated:
            self.episodes_done += 1
            if not self.max_episodes or self.episodes_done < self.max_episodes:
                self.runner.new_episode()
                self._publish_goal()
                ranges = self.runner.first_scan()
        # this step's pose and attitude go out first: the delta and policy nodes wait for them, and over MAVLink
        # and the bridge they take longer than the scan over DDS
        self.runner.poll_mavlink()
        if ev.terminated or ev.truncated:
            self.episode_end_pub.publish(ev)
        self.episode_pub.publish(ev)
        self._publish_observation(ranges)

    def _publish_observation(self, ranges: np.ndarray) -> None:
        r = self.runner
        stamp = self._stamp()
        self.clock_pub.publish(Clock(clock=stamp))
        lc = r.sim.cfg.lidar
        scan = LaserScan()
        scan.header.stamp, scan.header.frame_id = stamp, self.frame_id
        scan.angle_min = float(lc.angle_min)
        scan.angle_increment = float(lc.angle_increment)
        scan.angle_max = float(lc.angle_min + lc.angle_increment * (lc.num_beams - 1))
        scan.time_increment = 0.0
        scan.scan_time = float(r.sim.dt)
        scan.range_min, scan.range_max = float(lc.range_min), float(lc.range_max)
        scan.ranges = float32_field(ranges)
        self.scan_pub.publish(scan)
        self._scan_wall = time.time()  # the clock of the kernel's receive stamps
        if not wanted(self.odom_pub):  # the ground truth is for tests and bags; nothing on a lane's step reads it
            return
        st = r.sim.state
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, "map", "base_link"
        odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z = (
            float(v) for v in st.position
        )
        odom.pose.pose.orientation = quaternion_from_rpy(st.roll, st.pitch, st.yaw)
        c, s = math.cos(st.yaw), math.sin(st.yaw)
        vx, vy, vz = (float(v) for v in st.velocity)
        odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = (
            c * vx + s * vy,
            -s * vx + c * vy,
            vz,
        )
        odom.twist.twist.angular.z = float(st.angular_velocity[2])
        self.odom_pub.publish(odom)

    def _publish_goal(self) -> None:
        """The episode's goal, for the policy's observation (a mission target, in a real deployment)."""
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = self._stamp(), "map"
        gx, gy, gz = self.runner.sim.spec.goal
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(gx), float(gy), float(gz)
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)

    def on_reset(self, request, response):
        self.runner.new_episode()
        self._publish_goal()
        self._publish_observation(self.runner.first_scan())
        response.success, response.message = True, f"episode {self.runner.episode}"
        return response

    def write_stats(self) -> None:
        if not self.stats_file:
            return
        import json
        import os

        lat = np.asarray(self.latencies_ms)
        stats = {
            "steps": self._global_step(),
            "missed_steps": self.missed_steps,
            "latency_samples": len(lat),
            "latency_ms_p50": float(np.percentile(lat, 50)) if len(lat) else None,
            "latency_ms_p99": float(np.percentile(lat, 99)) if len(lat) else None,
            "commander": dict(self.runner.commander.counters),
            "mavlink": dict(self.runner.endpoint.stats),
            "signing": dict(self.runner.signing.counters) if self.runner.signing is not None else None,
        }
        tmp = self.stats_file + ".tmp"
        with open(tmp, "w") as f:
            json.dump(stats, f, indent=1)
        os.replace(tmp, self.stats_file)

    def destroy_node(self):
        self.write_stats()
        self.runner.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(SimNode, args)


if __name__ == "__main__":
    sys.exit(main())
