"""bridge_node as MAVROS 2 lays itself out, over real DDS and real MAVLink on loopback: plugin nodes under
``<ns>/mavros`` with MAVROS's parameters and defaults, a MAVROS px4_config.yaml loaded with ``--params-file``, the
setpoint topics on the wire (a pymavlink socket stands in for the FCU), and the plugin topics carrying the sim's
values (sim_node on a PX4 SITL port pair of its own)."""

import contextlib
import math
import os

import pytest

from graph_helpers import ROOT, Graph, call_service, probe_node, spin_until
from reliability_helpers import FcuStandIn, free_udp_ports

pytestmark = pytest.mark.slow
os.environ.setdefault("MAVLINK20", "1")

PX4_CONFIG = ROOT / "ros2_ws" / "src" / "offboard_bridge" / "config" / "px4_config.yaml"
INSTANCE = 6  # the sim binds 14586 and sends to 14546 (other graph tests use 1 to 4)
NS = "/mavros_layout"


def _get_parameters(node, fq_node: str, names: list[str]) -> dict:
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = node.create_client(GetParameters, f"{fq_node}/get_parameters")
    reply = call_service(node, client, GetParameters.Request(names=names), timeout=20.0)
    return {n: parameter_value_to_python(v) for n, v in zip(names, reply.values)}


def test_plugin_nodes_px4_config_and_setpoints_on_the_wire(tmp_path):
    from geometry_msgs.msg import PoseStamped
    from mavros_msgs.msg import AttitudeTarget, StatusText
    from rclpy.qos import qos_profile_sensor_data

    fcu_port, bridge_port = free_udp_ports(2)
    with contextlib.closing(FcuStandIn(fcu_port, bridge_port)) as fcu, Graph(tmp_path) as g:
        g.start_bridge(
            "-r",
            f"__ns:={NS}",
            "-r",
            "__node:=bridge",
            "-p",
            f"fcu_url:=udp://127.0.0.1:{bridge_port}@127.0.0.1:{fcu_port}",
            "--params-file",
            str(PX4_CONFIG),
        )
        with probe_node("probe_layout") as node:
            plugins = {"sys", "time", "cmd", "local_position", "imu", "setpoint_velocity", "setpoint_position"}
            plugins |= {"setpoint_raw", "global_position", "home_position", "param"}

            def present():
                return {n for n, ns in node.get_node_names_and_namespaces() if ns == f"{NS}/mavros"}

            assert spin_until(node, lambda: plugins <= present(), 30), (present(), g.log("bridge")[-2000:])
            # MAVROS's defaults, on MAVROS's node names
            got = _get_parameters(node, f"{NS}/mavros/setpoint_velocity", ["mav_frame"])
            assert got == {"mav_frame": "LOCAL_NED"}
            got = _get_parameters(node, f"{NS}/mavros/local_position", ["frame_id", "tf.send", "tf.child_frame_id"])
            assert got == {"frame_id": "map", "tf.send": False, "tf.child_frame_id": "base_link"}
            assert _get_parameters(node, f"{NS}/mavros/time", ["timesync_mode"]) == {"timesync_mode": "MAVLINK"}
            assert _get_parameters(node, f"{NS}/mavros/sys", ["min_voltage"]) == {"min_voltage": [10.0]}
            # px4_config.yaml's own values (MAVROS's code defaults differ: 0.0 and unset)
            assert _get_parameters(node, f"{NS}/mavros/time", ["timesync_rate"]) == {"timesync_rate": 10.0}
            assert _get_parameters(node, f"{NS}/mavros/setpoint_raw", ["thrust_scaling"]) == {"thrust_scaling": 1.0}

            pos = node.create_publisher(PoseStamped, f"{NS}/mavros/setpoint_position/local", qos_profile_sensor_data)
            att = node.create_publisher(AttitudeTarget, f"{NS}/mavros/setpoint_raw/attitude", qos_profile_sensor_data)
            text = node.create_publisher(StatusText, f"{NS}/mavros/statustext/send", qos_profile_sensor_data)
            yaw_enu = 0.3
            p = PoseStamped()
            p.pose.position.x, p.pose.position.y, p.pose.position.z = 2.0, -1.0, 1.5
            p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw_enu / 2), math.cos(yaw_enu / 2)
            a = AttitudeTarget()
            a.type_mask = AttitudeTarget.IGNORE_ROLL_RATE | AttitudeTarget.IGNORE_PITCH_RATE
            a.orientation.w, a.body_rate.z, a.thrust = 1.0, 0.5, 0.6  # thrust goes only with thrust_scaling set

            def exchange():
                fcu.heartbeat()
                pos.publish(p)
                att.publish(a)
                text.publish(StatusText(severity=6, text="hello FCU"))
                fcu.pump()
                return all(
                    fcu.of_type(t) for t in ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET", "STATUSTEXT")
                )

            assert spin_until(node, exchange, 20), ([m.get_type() for m in fcu.got][-20:], g.log("bridge")[-2000:])
            sp = fcu.of_type("SET_POSITION_TARGET_LOCAL_NED")[-1]
            assert sp.type_mask == 2552 and sp.coordinate_frame == 1  # position + yaw, MAV_FRAME_LOCAL_NED
            assert (sp.x, sp.y, sp.z) == pytest.approx((-1.0, 2.0, -1.5))  # ENU -> NED
            assert sp.yaw == pytest.approx(math.pi / 2 - yaw_enu, abs=1e-5)
            at = fcu.of_type("SET_ATTITUDE_TARGET")[-1]
            assert at.thrust == pytest.approx(0.6) and at.type_mask == 3
            assert at.body_yaw_rate == pytest.approx(-0.5)  # FLU -> FRD
            q_ned = list(at.q)  # level, facing east in ENU = facing east in NED: yaw +90 deg about down
            assert abs(q_ned[0]) == pytest.approx(math.sqrt(0.5), abs=1e-5)
            assert abs(q_ned[3]) == pytest.approx(math.sqrt(0.5), abs=1e-5)
            st = fcu.of_type("STATUSTEXT")[-1]
            assert st.severity == 6 and st.text.rstrip("\x00") == "hello FCU"

            # the FCU's STATUSTEXTs at several severities: each logged at its level and published on statustext/recv
            recv = []
            node.create_subscription(StatusText, f"{NS}/mavros/statustext/recv", recv.append, qos_profile_sensor_data)
            packer = fcu.mav.MAVLink(None, srcSystem=1, srcComponent=1)
            said = [(6, "info from the FCU"), (4, "warning from the FCU"), (2, "critical from the FCU")]

            def tell():
                fcu.heartbeat()
                for severity, words in said:
                    fcu.send(packer.statustext_encode(severity, words.encode()).pack(packer))
                return {m.text for m in recv} >= {w for _, w in said}

            assert spin_until(node, tell, 20), ([m.text for m in recv], g.log("bridge")[-2000:])
            log = g.log("bridge")
            assert "callback error" not in log, log[-2000:]
            for level, words in (("INFO", "info"), ("WARN", "warning"), ("ERROR", "critical")):
                assert any(
                    f"[{level}]" in line and f"FCU: {words} from the FCU" in line for line in log.splitlines()
                ), log[-2000:]


def test_plugin_topics_carry_the_sims_values_and_the_param_plugin_mirrors_its_parameters(tmp_path):
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from mavros_msgs.msg import AttitudeTarget, HomePosition, PositionTarget, State, StatusText, TimesyncStatus
    from mavros_msgs.srv import ParamPull, ParamSetV2, SetMode
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import BatteryState, Imu, NavSatFix
    from std_msgs.msg import Float64
    from uav_sim.mavlink_endpoint import PX4_SITL_HOME

    from tf2_msgs.msg import TFMessage

    latched = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    # a MAVROS-style parameter file of its own: local_position broadcasts /tf; TIMESYNC at 20 Hz, the offset used
    # after 20 samples (MAVROS: 500), round trips up to 50 ms accepted (a loaded test machine)
    tf_on = tmp_path / "tf_on.yaml"
    tf_on.write_text(
        "/**/local_position:\n  ros__parameters:\n    tf.send: true\n"
        "/**/time:\n  ros__parameters:\n    timesync_rate: 20.0\n    convergence_window: 20\n    max_rtt_sample: 50\n"
    )
    with Graph(tmp_path) as g:
        g.start_sim(
            "-r",
            f"__ns:={NS}",
            "-p",
            f"mavlink_instance:={INSTANCE}",
            "-p",
            "num_dynamic_obstacles:=0",
            "-p",
            "layout:=0",
        )
        g.start_bridge(
            "-r",
            f"__ns:={NS}",
            "-p",
            f"fcu_url:=udp://127.0.0.1:{14540 + INSTANCE}@127.0.0.1:{14580 + INSTANCE}",
            "--params-file",
            str(tf_on),
        )
        with probe_node("probe_plugin_topics") as node:
            got: dict = {}

            def keep(key):
                return lambda m: got.setdefault(key, []).append(m)

            node.create_subscription(State, f"{NS}/mavros/state", keep("state"), latched)
            node.create_subscription(HomePosition, f"{NS}/mavros/home_position/home", keep("home"), latched)
            node.create_subscription(Odometry, f"{NS}/sim/ground_truth/odom", keep("truth"), qos_profile_sensor_data)
            node.create_subscription(TFMessage, "/tf", keep("tf"), QoSProfile(depth=100))
            for topic, msg_type in (
                ("battery", BatteryState),
                ("global_position/global", NavSatFix),
                ("global_position/rel_alt", Float64),
                ("global_position/compass_hdg", Float64),
                ("statustext/recv", StatusText),
                ("setpoint_raw/target_local", PositionTarget),
                ("setpoint_raw/target_attitude", AttitudeTarget),
                ("imu/data_raw", Imu),
                ("timesync_status", TimesyncStatus),
                ("local_position/pose", PoseStamped),
            ):
                node.create_subscription(msg_type, f"{NS}/mavros/{topic}", keep(topic), qos_profile_sensor_data)
            assert spin_until(node, lambda: any(s.connected for s in got.get("state", [])), 60), g.log("bridge")
            wanted = (
                "home",
                "battery",
                "global_position/global",
                "global_position/rel_alt",
                "truth",
                "tf",
                "imu/data_raw",
            )

            def arrived():  # and a BATTERY_STATUS (0.5 Hz), which replaces SYS_STATUS's battery (no cells)
                return all(got.get(k) for k in wanted) and any(b.cell_voltage for b in got["battery"])

            assert spin_until(node, arrived, 30), (list(got), g.log("bridge")[-2000:])
            home = got["home"][-1]
            assert home.geo.latitude == pytest.approx(PX4_SITL_HOME[0], abs=1e-6)
            assert home.geo.longitude == pytest.approx(PX4_SITL_HOME[1], abs=1e-6)
            assert home.geo.altitude == pytest.approx(PX4_SITL_HOME[2], abs=0.01)
            battery = [b for b in got["battery"] if b.cell_voltage][-1]
            assert got["battery"][0].voltage == pytest.approx(4 * 4.05, abs=0.01)  # SYS_STATUS's, until then
            assert battery.voltage == pytest.approx(4 * 4.05, abs=0.01)  # the sim's 4 cells at 4.05 V
            assert battery.percentage == pytest.approx(1.0) and len(battery.cell_voltage) == 4
            fix = got["global_position/global"][-1]
            assert fix.header.frame_id == "base_link"  # global_position's child_frame_id, as MAVROS stamps it
            assert fix.latitude == pytest.approx(PX4_SITL_HOME[0], abs=1e-4)
            assert fix.longitude == pytest.approx(PX4_SITL_HOME[1], abs=1e-4)
            truth = got["truth"][-1].pose.pose.position  # the sim's own pose (ENU, home frame)
            assert got["global_position/rel_alt"][-1].data == pytest.approx(truth.z - home.position.z, abs=0.05)
            assert home.position.z == pytest.approx(0.0, abs=0.05)
            imu = got["imu/data_raw"][-1]  # HIGHRES_IMU of the vehicle still on its stand, in FLU as MAVROS turns it
            assert imu.linear_acceleration.z == pytest.approx(9.80665, abs=0.01), imu
            assert abs(imu.linear_acceleration.x) < 0.01 and abs(imu.angular_velocity.z) < 1e-3, imu
            tf = got["tf"][-1].transforms[0]  # map -> base_link, the local position
            assert (tf.header.frame_id, tf.child_frame_id) == ("map", "base_link")
            assert tf.transform.translation.x == pytest.approx(truth.x, abs=0.05)
            assert tf.transform.translation.z == pytest.approx(truth.z, abs=0.05)

            # the commander refuses OFFBOARD without a setpoint stream and says so in a STATUSTEXT
            set_mode = node.create_client(SetMode, f"{NS}/mavros/set_mode")
            assert call_service(node, set_mode, SetMode.Request(custom_mode="OFFBOARD")).mode_sent
            assert spin_until(node, lambda: got.get("statustext/recv"), 20), g.log("bridge")[-2000:]
            said = got["statustext/recv"][-1]
            assert "OFFBOARD" in said.text and said.severity == 2  # MAV_SEVERITY_CRITICAL

            # the setpoint the FCU holds comes back on setpoint_raw/target_local (POSITION_TARGET_LOCAL_NED), in ENU
            cmd_vel = node.create_publisher(
                TwistStamped, f"{NS}/mavros/setpoint_velocity/cmd_vel", qos_profile_sensor_data
            )
            twist = TwistStamped()
            twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z = 1.0, 0.5, 0.2

            def target_echoed():
                cmd_vel.publish(twist)
                return got.get("setpoint_raw/target_local")

            assert spin_until(node, target_echoed, 20), g.log("bridge")[-2000:]
            target = got["setpoint_raw/target_local"][-1]
            assert target.type_mask == 1479 and target.coordinate_frame == 1  # velocity + yaw rate, LOCAL_NED
            assert (target.velocity.x, target.velocity.y, target.velocity.z) == pytest.approx((1.0, 0.5, 0.2))
            # an attitude setpoint (setpoint_raw/attitude -> SET_ATTITUDE_TARGET) comes back on target_attitude
            # (ATTITUDE_TARGET), ENU/FLU again: level, yaw 0.3 rad from east, 0.2 rad/s about up
            attitude = node.create_publisher(
                AttitudeTarget, f"{NS}/mavros/setpoint_raw/attitude", qos_profile_sensor_data
            )
            a = AttitudeTarget(type_mask=AttitudeTarget.IGNORE_ROLL_RATE | AttitudeTarget.IGNORE_PITCH_RATE)
            a.orientation.z, a.orientation.w = math.sin(0.15), math.cos(0.15)
            a.body_rate.z = 0.2

            def attitude_echoed():
                attitude.publish(a)
                return got.get("setpoint_raw/target_attitude")

            assert spin_until(node, attitude_echoed, 20), g.log("bridge")[-2000:]
            echo = got["setpoint_raw/target_attitude"][-1]
            q = echo.orientation
            assert (q.w, q.x, q.y, q.z) == pytest.approx((math.cos(0.15), 0.0, 0.0, math.sin(0.15)), abs=1e-5)
            assert echo.body_rate.z == pytest.approx(0.2) and echo.type_mask & 3 == 3, echo

            # param/pull fills the param node's ROS parameters with the FCU's; param/set changes one on the FCU
            pull = node.create_client(ParamPull, f"{NS}/mavros/param/pull")
            res = call_service(node, pull, ParamPull.Request(force_pull=False), timeout=60)
            assert res.success and res.param_received > 10, res
            vmax = _get_parameters(node, f"{NS}/mavros/param", ["MPC_XY_VEL_MAX"])["MPC_XY_VEL_MAX"]
            assert isinstance(vmax, float) and vmax > 0
            set_param = node.create_client(ParamSetV2, f"{NS}/mavros/param/set")
            req = ParamSetV2.Request(param_id="MPC_XY_VEL_MAX")
            req.value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=vmax - 0.5)
            res = call_service(node, set_param, req)
            assert res.success and res.value.double_value == pytest.approx(vmax - 0.5), res
            now = _get_parameters(node, f"{NS}/mavros/param", ["MPC_XY_VEL_MAX"])["MPC_XY_VEL_MAX"]
            assert now == pytest.approx(vmax - 0.5)
            # a ROS parameter set on the param node goes to the FCU: a forced pull reads it back from there
            ros_set = node.create_client(SetParameters, f"{NS}/mavros/param/set_parameters")
            res = call_service(
                node,
                ros_set,
                SetParameters.Request(parameters=[Parameter("MPC_XY_VEL_MAX", value=3.0).to_parameter_msg()]),
            )
            assert res.results[0].successful, res
            assert call_service(node, pull, ParamPull.Request(force_pull=True), timeout=60).success
            now = _get_parameters(node, f"{NS}/mavros/param", ["MPC_XY_VEL_MAX"])["MPC_XY_VEL_MAX"]
            assert now == pytest.approx(3.0)

            # timesync_mode MAVLINK (MAVROS's default) with TIMESYNC on: once the offset has converged, FCU data is
            # stamped with its FCU time moved onto this clock, so a pose stamp less the offset falls on the sim's
            # 50 ms steps to the microsecond (a receive-time stamp would not)
            assert spin_until(node, lambda: len(got.get("timesync_status", [])) >= 60, 30), g.log("bridge")[-2000:]
            status = got["timesync_status"]
            assert all(0 <= s.round_trip_time_ms < 1000 for s in status), [s.round_trip_time_ms for s in status]
            assert status[-1].estimated_offset_ns == pytest.approx(status[-1].observed_offset_ns, abs=25e6)
            got["local_position/pose"] = []
            assert spin_until(node, lambda: len(got["local_position/pose"]) >= 10, 20), g.log("bridge")[-2000:]
            offsets = {s.estimated_offset_ns for s in got["timesync_status"]}

            def on_the_fcu_steps(stamp) -> bool:
                ns = stamp.sec * 10**9 + stamp.nanosec
                return any(abs((ns - o + 25_000_000) % 50_000_000 - 25_000_000) < 20_000 for o in offsets)

            poses = got["local_position/pose"][:10]
            assert sum(on_the_fcu_steps(p.header.stamp) for p in poses) >= 9, [p.header.stamp for p in poses]
