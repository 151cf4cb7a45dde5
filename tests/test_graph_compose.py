"""The fly profile composed (``--compose``: bridge, delta and policy in one ``uav_bringup container`` process on one
executor, the sim apart) flies as the separate one does, and the graph cannot tell the two apart: the same node
names and namespaces, parameters, publishers and subscriptions."""

import time

import pytest

from graph_helpers import Graph, graph_snapshot, spin_until, start_profile

pytestmark = pytest.mark.slow

INSTANCE = 4  # MAVLink port pair of its own (other graph tests use 1 and 2)
# the shipped gru_delta reaches the goal on this seed with 0 collisions (test_graph_fly), so the 8 s window
# measures flight towards the goal, not a stall against an obstacle
SHIPPED_POLICY_SEED = 3_000_005
NAMESPACE = "compose"
VEHICLE_NODES = [f"/{NAMESPACE}/{n}" for n in ("bridge", "mavros/cmd", "mavros/sys", "delta", "policy")]


def _profile(compose: bool):
    from uav_bringup.profiles import build

    return build(
        "fly",
        {
            "namespace": NAMESPACE,
            "instance": INSTANCE,
            "policy": "gru_delta",
            "seed": SHIPPED_POLICY_SEED,
            "compose": compose,
        },
    )


def _probe(name):
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    return Node(name)


def _close(node):
    import rclpy

    node.destroy_node()
    rclpy.shutdown()


def test_composed_fly_graph_flies_and_matches_the_separate_one(tmp_path):
    from mavros_msgs.msg import State
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from uav_interfaces.msg import EpisodeEvent

    separate, composed = _profile(False), _profile(True)
    assert [n.label for n in composed.nodes] == [f"{NAMESPACE}/sim", f"{NAMESPACE}/vehicle"]

    with Graph(tmp_path / "separate") as g:
        start_profile(g, separate)
        node = _probe("probe_separate")
        try:
            want = graph_snapshot(node, VEHICLE_NODES)
        finally:
            _close(node)

    with Graph(tmp_path / "composed") as g:
        start_profile(g, composed)
        assert len(g.procs) == 2  # the sim, and one process for the three vehicle-side nodes
        node = _probe("probe_composed")
        seen = {"events": [], "state": []}
        node.create_subscription(EpisodeEvent, f"/{NAMESPACE}/sim/episode", seen["events"].append, 100)
        node.create_subscription(
            State,
            f"/{NAMESPACE}/mavros/state",
            seen["state"].append,
            QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
        )
        try:
            got = graph_snapshot(node, VEHICLE_NODES)
            ok = spin_until(
                node, lambda: seen["state"] and seen["state"][-1].mode == "OFFBOARD" and seen["state"][-1].armed, 60
            )
            log = g.log(f"{NAMESPACE}.vehicle")
            assert ok, "no OFFBOARD+armed state:\n" + log[-3000:]
            assert spin_until(node, lambda: seen["events"], 5.0), "no sim/episode event after arming"
            first, t0 = seen["events"][-1], time.monotonic()
            n0 = len(seen["events"])
            spin_until(node, lambda: False, 8.0)
            window = seen["events"][n0:]
            # it flew towards the goal: 3 m closer within the episode it was in, or that episode reached the goal
            closer = [e.distance_to_goal for e in window if e.episode == first.episode]
            reached = any(e.goal_reached for e in window if e.episode == first.episode)
            assert reached or (closer and min(closer) < first.distance_to_goal - 3.0), (
                "the composed vehicle did not fly towards the goal"
            )
            assert g.procs[f"{NAMESPACE}.vehicle"].poll() is None, log[-3000:]
            assert time.monotonic() - t0 >= 8.0
        finally:
            _close(node)

    assert got.keys() == want.keys()
    for fq in VEHICLE_NODES:
        assert got[fq]["parameters"] == want[fq]["parameters"], fq
        assert got[fq]["publishers"] == want[fq]["publishers"], fq
        assert got[fq]["subscriptions"] == want[fq]["subscriptions"], fq
        assert got[fq]["services"] == want[fq]["services"], fq
    # the parameters the profile gives each node arrived (values as the profile set them)
    for spec in separate.nodes:
        fq = spec.fully_qualified_name
        if got.get(fq, {}).get("parameters") is not None:
            for key, value in spec.parameters.items():
                assert got[fq]["parameters"][key] == value, (fq, key)
