"""End to end: sim_node, the MAVROS-like bridge, delta_node and policy_node as separate processes, talking over
DDS and over real MAVLink on loopback, fly the vehicle in OFFBOARD towards the goal."""

import time

import pytest

from graph_helpers import Graph, mavlink_args, probe_node, ros_params, spin_until

pytestmark = pytest.mark.slow

SHIPPED_POLICY_SEED = (
    3_000_005  # the shipped gru_delta reaches the goal on it in process (0 collisions) and in lockstep
)
# (3,000,000 is one of its five corridor failures there and here)


def test_fly_graph_offboard_handshake_and_progress(tmp_path):
    from mavros_msgs.msg import State
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan
    from uav_interfaces.msg import AgentStep, EpisodeEvent, ScanDelta

    sim_port, bridge_port = mavlink_args(1)
    with Graph(tmp_path) as g:
        g.start_sim(*ros_params(seed=7, layout=2), *sim_port)
        g.start_bridge(*bridge_port)
        g.start("delta", "lidar_delta", "delta_node")
        g.start("policy", "ppo_gru_agent", "policy_node", "--ros-args", "-p", "policy:=baseline")
        with probe_node("probe") as node:
            seen = {"scan": [], "delta": [], "events": [], "steps": [], "state": []}
            node.create_subscription(
                LaserScan, "scan", lambda m: seen["scan"].append(time.monotonic()), qos_profile_sensor_data
            )
            node.create_subscription(
                ScanDelta, "scan_delta", lambda m: seen["delta"].append(m), qos_profile_sensor_data
            )
            node.create_subscription(EpisodeEvent, "sim/episode", lambda m: seen["events"].append(m), 100)
            node.create_subscription(AgentStep, "agent/step", lambda m: seen["steps"].append(m), 100)
            node.create_subscription(
                State,
                "mavros/state",
                lambda m: seen["state"].append(m),
                QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
            )
            ok = spin_until(
                node, lambda: seen["state"] and seen["state"][-1].mode == "OFFBOARD" and seen["state"][-1].armed, 60
            )
            assert ok, "no OFFBOARD+armed state:\n" + g.log("policy")[-2000:] + g.log("bridge")[-2000:]
            # the bridge reports armed from the FCU's heartbeat; the sim's first armed step (and event) can come
            # up to a tick later
            got_event = spin_until(node, lambda: seen["events"], 5.0)
            assert got_event, "no sim/episode event after arming:\n" + g.log("sim")[-2000:]
            d0 = seen["events"][-1].distance_to_goal
            seen["scan"].clear()
            spin_until(node, lambda: False, 8.0)
            assert seen["events"][-1].distance_to_goal < d0 - 3.0, "the vehicle did not fly towards the goal"
            rate = (len(seen["scan"]) - 1) / (seen["scan"][-1] - seen["scan"][0])
            assert 19.0 <= rate <= 21.0, rate  # 20 Hz +- 5 % of wall time
            assert seen["delta"] and len(seen["delta"][-1].delta) == 360
            assert any(s.active for s in seen["steps"])
            topics = dict(node.get_topic_names_and_types())
            for name, typ in {
                "/scan": "sensor_msgs/msg/LaserScan",
                "/scan_delta": "uav_interfaces/msg/ScanDelta",
                "/mavros/state": "mavros_msgs/msg/State",
                "/mavros/setpoint_velocity/cmd_vel": "geometry_msgs/msg/TwistStamped",
                "/mavros/local_position/odom": "nav_msgs/msg/Odometry",
                "/sim/ground_truth/odom": "nav_msgs/msg/Odometry",
                "/clock": "rosgraph_msgs/msg/Clock",
                "/sim/episode": "uav_interfaces/msg/EpisodeEvent",
                "/agent/step": "uav_interfaces/msg/AgentStep",
            }.items():
                assert typ in topics.get(name, []), f"{name}: {topics.get(name)}"


def shipped(name: str) -> bool:
    from ppo_gru_agent.checkpoint import CheckpointError
    from ppo_gru_agent.evaluate import shipped_checkpoint

    try:
        shipped_checkpoint(name)
        return True
    except CheckpointError:
        return False


# (policy, episode seed, must reach the goal): the baseline, and the shipped PPO-GRU-Delta policy on a seed it
# reached the goal on through this graph. A lockstep run is reproducible (the episode starts at the policy's
# first flying answer, whatever the handshake took: repeated runs of one seed end at the same distance after the
# same number of steps, and a seed's outcome in the graph is its outcome in process), so the outcome can be
# asserted for one seed.
LOCKSTEP_CASES = [("baseline", 2026, True), ("gru_delta", SHIPPED_POLICY_SEED, True)]


@pytest.mark.parametrize("policy,seed,must_reach_goal", LOCKSTEP_CASES)
def test_lockstep_graph_reaches_the_goal_with_every_step_answered(tmp_path, policy, seed, must_reach_goal):
    """Lockstep: every node on /clock; the sim advances only when the policy has answered the current step."""
    if policy != "baseline" and not shipped(policy):
        pytest.skip(f"no shipped {policy} checkpoint")
    from uav_interfaces.msg import AgentStep, EpisodeEvent

    sim_time = ["-p", "use_sim_time:=true"]
    wait = ["-p", "max_wait:=1.0"]  # as the lockstep profiles set it: a scan waits for the odometry of its step
    sim_port, bridge_port = mavlink_args(2)
    with Graph(tmp_path) as g:
        # the sim waits up to 5 s for each answer, as the train profile's does: on a loaded CI machine one answer
        # once took longer than the 0.5 s default, and the sim then stepped on with the last setpoint
        g.start_sim(*ros_params(clock_mode="lockstep", seed=seed, max_episodes=1, lockstep_timeout=5.0), *sim_port)
        g.start_bridge(*sim_time, "-p", "timesync_mode:=PASSTHROUGH", *bridge_port)
        g.start("delta", "lidar_delta", "delta_node", "--ros-args", *sim_time, *wait)
        g.start("policy", "ppo_gru_agent", "policy_node", "--ros-args", *sim_time, *wait, "-p", f"policy:={policy}")
        with probe_node("probe") as node:
            events, steps = [], []
            node.create_subscription(EpisodeEvent, "sim/episode", events.append, 1000)
            node.create_subscription(AgentStep, "agent/step", steps.append, 1000)
            done = spin_until(node, lambda: events and (events[-1].terminated or events[-1].truncated), 150)
            assert done, "episode did not end:\n" + g.log("sim")[-3000:] + g.log("policy")[-2000:]
            last = events[-1]
            if must_reach_goal:
                assert last.goal_reached and last.terminated, f"ended at {last.distance_to_goal:.2f} m from the goal"
            # each flown step was answered exactly once, and in order
            flown = [s.step for s in steps if s.active]
            assert flown == sorted(flown) and len(flown) == len(set(flown)) and len(flown) > 100
            gaps = sorted(set(range(flown[0], flown[-1] + 1)) - set(flown))
            inactive = [s.step for s in steps if not s.active and s.step in gaps]
            assert not gaps, (
                f"steps {gaps[:10]} of the flight were not answered as flying (answered, but not "
                f"flying: {inactive[:10]})\n" + g.log("policy")[-3000:] + g.log("sim")[-2000:]
            )
            ev_steps = [e.step for e in events]
            assert ev_steps == list(range(ev_steps[0], ev_steps[0] + len(ev_steps)))
            # and the sim never had to step without the answer once the policy flew
            missed = [
                ln
                for ln in g.log("sim").splitlines()
                if "lockstep: no answer to step" in ln and int(ln.split("no answer to step")[1].split()[0]) >= flown[0]
            ]
            assert not missed, "\n".join(missed[:5])
