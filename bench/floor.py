"""The rclpy floor of one training lane: the lane's per-step message pattern between nodes that do no work.

One lane of the ``train`` profile in lockstep (namespace ``uav0``, ``/clock`` remapped to ``/uav0/clock``) moves,
per env step, the messages below; these stand-in nodes create the same publishers and subscriptions (types, QoS,
depths, names, ``use_sim_time`` where the real node has it: bridge and policy) and move messages of the same sizes
in the same order, but compute nothing:

* sim: ``sim/episode`` (EpisodeEvent; ``sim/episode_end`` exists, the floor has no episode ends), ``/uav0/clock``, ``scan`` (LaserScan, 360 beams), one UDP datagram to the
  bridge standing in for the MAVLink telemetry; it takes step k+1 when ``agent/step`` k arrives;
* bridge: on that datagram (in a reader thread, as FcuLink) ``mavros/local_position/odom``; on ``cmd_vel`` one UDP
  datagram back (the setpoint); its other MAVROS publishers exist and stay silent, nobody subscribes;
* delta: on scan + odometry of a step, ``scan_delta`` (360 ranges + 360 deltas);
* policy: on scan_delta + odometry, ``cmd_vel`` then ``agent/step`` (the observation of the variant's size);
* trainer: subscribes ``agent/step`` and ``sim/episode`` of the lane (reliable, deep), publishes ``/agent/policy``.

``python bench/floor.py --nodes sim,bridge,... --counter FILE --port P --obs-dim D [--executor rclpy|cached]`` runs
the named stand-ins in one process on one executor (rclpy's ``SingleThreadedExecutor``, or the
``CachedWaitSetExecutor`` the real nodes spin on); the sim writes its step count into ``FILE`` (8 bytes, memory-mapped: no system call per
step) for ``bench/run.py floor``, which starts the processes in a layout and reads their CPU time.
"""

from __future__ import annotations

import argparse
import array
import mmap
import socket
import struct
import sys
import threading
from pathlib import Path

NS = "uav0"
BEAMS = 360
TELEMETRY_BYTES = 28 + 12 + 28 + 12  # LOCAL_POSITION_NED + ATTITUDE, each with MAVLink v2 framing
SETPOINT_BYTES = 53 + 12  # SET_POSITION_TARGET_LOCAL_NED with framing
LAYOUTS = {
    "separate": [["sim"], ["bridge"], ["delta"], ["policy"], ["trainer"]],
    "composed": [["sim"], ["bridge", "delta", "policy"], ["trainer"]],
    "one_process": [["sim", "bridge", "delta", "policy", "trainer"]],
}
"""Process layouts: each as the real lane runs (``up train``, ``up train --compose``), and everything in one."""
EXECUTORS = ("rclpy", "cached")


def stamp_key(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def make_nodes(names: list[str], counter: Path, port: int, obs_dim: int):
    from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
    from mavros_msgs.msg import ExtendedState, PositionTarget, State
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, LaserScan
    from uav_interfaces.msg import AgentStep, EpisodeEvent, PolicyWeights, ScanDelta

    sensor_in = QoSProfile(
        depth=20, reliability=qos_profile_sensor_data.reliability, durability=qos_profile_sensor_data.durability
    )
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    state_qos = QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    clock_remap = ["--ros-args", "-r", f"/clock:=/{NS}/clock"]

    from uav_common.node import lean_publisher  # publishers made as the real nodes make them

    def node(name, sim_time=True, extra_remaps=()):
        args = clock_remap + [x for a, b in extra_remaps for x in ("-r", f"{a}:={b}")]
        return Node(
            name, namespace=f"/{NS}", cli_args=args, parameter_overrides=[Parameter("use_sim_time", value=sim_time)]
        )

    class Sim:
        def __init__(self):
            self.n = node("sim", sim_time=False)
            self.clock = lean_publisher(
                self.n, Clock, f"/{NS}/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
            )
            self.scan_pub = lean_publisher(self.n, LaserScan, "scan", qos_profile_sensor_data)
            lean_publisher(self.n, Odometry, "sim/ground_truth/odom", qos_profile_sensor_data)  # nobody listens
            self.episode = lean_publisher(self.n, EpisodeEvent, "sim/episode", QoSProfile(depth=100))
            lean_publisher(self.n, EpisodeEvent, "sim/episode_end", QoSProfile(depth=10))  # no episode ends here
            goal = lean_publisher(self.n, PoseStamped, "sim/goal", latched)
            goal.publish(PoseStamped())
            self.n.create_subscription(AgentStep, "agent/step", self.on_step, QoSProfile(depth=100))
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", port + 1))
            self.sock.setblocking(False)
            fd = open(counter, "r+b")
            self.count = mmap.mmap(fd.fileno(), 8)
            self.k = 0
            self.telemetry = bytes(TELEMETRY_BYTES)
            self.ranges = array.array("f", [5.0] * BEAMS)
            self.n.create_timer(0.5, self.kick)  # (re)starts the chain until the first answer comes

        def kick(self):
            if self.k == 0:
                self.publish_step()

        def on_step(self, msg):
            if msg.step == self.k:
                self.k += 1
                self.count[:8] = struct.pack("<q", self.k)
                self.publish_step()

        def publish_step(self):
            try:
                while True:  # the setpoints that came in (the real sim polls its MAVLink socket each step)
                    self.sock.recv(512)
            except BlockingIOError:
                pass
            sec, nsec = divmod(self.k * 50_000_000, 1_000_000_000)
            self.sock.sendto(struct.pack("<q", self.k) + self.telemetry[8:], ("127.0.0.1", port))
            ev = EpisodeEvent()
            ev.header.stamp.sec, ev.header.stamp.nanosec = sec, nsec
            ev.step = self.k
            self.episode.publish(ev)
            c = Clock()
            c.clock.sec, c.clock.nanosec = sec, nsec
            self.clock.publish(c)
            scan = LaserScan()
            scan.header.stamp = c.clock
            scan.ranges = self.ranges
            self.scan_pub.publish(scan)

    class Bridge:
        def __init__(self):
            from offboard_bridge.bridge_node import GIL_SWITCH_INTERVAL_S

            sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)  # as the real bridge sets it in whatever process hosts it
            self.n = node("bridge")
            lean_publisher(self.n, State, "mavros/state", state_qos).publish(State(connected=True))
            lean_publisher(self.n, ExtendedState, "mavros/extended_state", state_qos)
            self.odom = lean_publisher(self.n, Odometry, "mavros/local_position/odom", qos_profile_sensor_data)
            for typ, topic in (
                (PoseStamped, "pose"),
                (TwistStamped, "velocity_local"),
                (TwistStamped, "velocity_body"),
            ):
                lean_publisher(self.n, typ, f"mavros/local_position/{topic}", qos_profile_sensor_data)
            lean_publisher(self.n, Imu, "mavros/imu/data", qos_profile_sensor_data)
            self.n.create_subscription(
                TwistStamped, "mavros/setpoint_velocity/cmd_vel", self.on_cmd, qos_profile_sensor_data
            )
            self.n.create_subscription(
                Twist, "mavros/setpoint_velocity/cmd_vel_unstamped", lambda m: None, qos_profile_sensor_data
            )
            self.n.create_subscription(
                PositionTarget, "mavros/setpoint_raw/local", lambda m: None, qos_profile_sensor_data
            )
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", port))
            self.setpoint = bytes(SETPOINT_BYTES)
            threading.Thread(target=self.read, daemon=True).start()

        def read(self):
            while True:
                k = struct.unpack("<q", self.sock.recv(512)[:8])[0]
                sec, nsec = divmod(k * 50_000_000, 1_000_000_000)
                m = Odometry()
                m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
                self.odom.publish(m)

        def on_cmd(self, msg):
            self.sock.sendto(self.setpoint, ("127.0.0.1", port + 1))

    class WaitsForOdometry:
        """Holds each input message until the odometry of its stamp has come, then handles the pair, oldest first
        (as the real delta and policy nodes wait for the pose of a scan's instant)."""

        def __init__(self):
            self.pending, self.odoms = {}, set()

        def on_input(self, msg):
            self.pending[stamp_key(msg.header.stamp)] = msg
            self.flush()

        def on_odom(self, msg):
            self.odoms.add(stamp_key(msg.header.stamp))
            self.flush()

        def flush(self):
            for key in sorted(k for k in self.pending if k in self.odoms):
                msg = self.pending.pop(key)
                self.odoms.discard(key)
                self.handle(key, msg)

    class Delta(WaitsForOdometry):
        def __init__(self):
            super().__init__()
            self.n = node("delta", sim_time=False)
            self.pub = lean_publisher(self.n, ScanDelta, "scan_delta", qos_profile_sensor_data)
            self.n.create_subscription(LaserScan, "scan", self.on_input, sensor_in)
            self.n.create_subscription(Odometry, "mavros/local_position/odom", self.on_odom, sensor_in)
            self.n.create_subscription(EpisodeEvent, "sim/episode_end", lambda m: None, QoSProfile(depth=10))

        def handle(self, key, scan):
            out = ScanDelta()
            out.header = scan.header
            out.ranges = scan.ranges
            out.delta = scan.ranges
            self.pub.publish(out)

    class Policy(WaitsForOdometry):
        def __init__(self):
            super().__init__()
            self.n = node("policy", extra_remaps=[("agent/policy", "/agent/policy")])
            self.cmd = lean_publisher(self.n, TwistStamped, "mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data)
            self.step = lean_publisher(self.n, AgentStep, "agent/step", QoSProfile(depth=100))
            self.n.create_subscription(
                State, "mavros/state", lambda m: None, QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            )
            self.n.create_subscription(Odometry, "mavros/local_position/odom", self.on_odom, sensor_in)
            self.n.create_subscription(PoseStamped, "sim/goal", lambda m: None, latched)
            self.n.create_subscription(EpisodeEvent, "sim/episode_end", lambda m: None, QoSProfile(depth=10))
            self.n.create_subscription(PolicyWeights, "agent/policy", lambda m: None, latched)
            self.n.create_subscription(ScanDelta, "scan_delta", self.on_input, sensor_in)
            self.obs = array.array("f", [0.5] * obs_dim)
            self.action = array.array("f", [0.1] * 4)

        def handle(self, key, delta):
            cmd = TwistStamped()
            cmd.header.stamp = delta.header.stamp
            self.cmd.publish(cmd)
            rec = AgentStep()
            rec.header.stamp = delta.header.stamp
            rec.step = round(key / 50_000_000)
            rec.observation, rec.action = self.obs, self.action
            self.step.publish(rec)

    class Trainer:
        def __init__(self):
            self.n = node("trainer", sim_time=False)
            lean_publisher(self.n, PolicyWeights, "/agent/policy", latched).publish(PolicyWeights(version=1))
            qos = QoSProfile(depth=20000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
            self.n.create_subscription(AgentStep, f"/{NS}/agent/step", lambda m: None, qos)
            self.n.create_subscription(EpisodeEvent, f"/{NS}/sim/episode", lambda m: None, qos)

    kinds = {"sim": Sim, "bridge": Bridge, "delta": Delta, "policy": Policy, "trainer": Trainer}
    return [kinds[name]() for name in names]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="stand-in nodes of one lane's message pattern (see the module docstring)")
    ap.add_argument("--nodes", required=True, help="comma-separated: sim, bridge, delta, policy, trainer")
    ap.add_argument("--counter", type=Path, required=True, help="8-byte file the sim writes its step count into")
    ap.add_argument("--port", type=int, required=True, help="UDP port of the bridge (the sim's is port + 1)")
    ap.add_argument("--obs-dim", type=int, required=True, help="floats in AgentStep.observation")
    ap.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="rclpy",
        help="rclpy: its SingleThreadedExecutor (the floor of rclpy itself); cached: the nodes' CachedWaitSetExecutor",
    )
    args = ap.parse_args(argv)
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init()
    from uav_common.executor import CachedWaitSetExecutor
    from uav_common.node import shed_event_handlers

    stand_ins = make_nodes(args.nodes.split(","), args.counter, args.port, args.obs_dim)
    executor = CachedWaitSetExecutor() if args.executor == "cached" else SingleThreadedExecutor()
    for s in stand_ins:
        shed_event_handlers(s.n)  # as run_nodes does for the real nodes
        executor.add_node(s.n)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
