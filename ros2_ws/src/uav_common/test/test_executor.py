"""CachedWaitSetExecutor runs what rclpy's SingleThreadedExecutor runs: subscriptions, timers, services and
clients, guard conditions, QoS events, coroutines, timeouts, entities made and destroyed while spinning, and a
shutdown from another thread; and it gathers the entities again only when they change."""

import threading
import time

import pytest
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32
from std_srvs.srv import Trigger
from uav_common.executor import CachedWaitSetExecutor

EXECUTORS = [CachedWaitSetExecutor, SingleThreadedExecutor]  # rclpy's own: the reference each case must match


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def spin_in_thread(executor):
    t = threading.Thread(target=executor.spin, daemon=True)
    t.start()
    return t


def wait_until(predicate, timeout=5.0) -> bool:
    end = time.monotonic() + timeout
    while not predicate() and time.monotonic() < end:
        time.sleep(0.01)
    return predicate()


def node_on(make_executor, context, name):
    node = Node(name, context=context)
    executor = make_executor(context=context)
    executor.add_node(node)
    return node, executor


def stop(executor, thread, nodes):
    executor.shutdown()
    thread.join(5.0)
    assert not thread.is_alive(), "spin() did not return after shutdown()"
    for n in nodes:
        n.destroy_node()


@pytest.mark.parametrize("make_executor", EXECUTORS)
def test_every_kind_of_entity_is_served(context, make_executor):
    node, ex = node_on(make_executor, context, "served")
    got = {"msgs": [], "timer": 0, "guard": 0, "response": None, "qos_event": 0}
    node.create_subscription(Int32, "numbers", lambda m: got["msgs"].append(m.data), 100)
    pub = node.create_publisher(Int32, "numbers", 100)
    node.create_timer(0.01, lambda: got.__setitem__("timer", got["timer"] + 1))
    guard = node.create_guard_condition(lambda: got.__setitem__("guard", got["guard"] + 1))
    node.create_service(Trigger, "ping", lambda req, res: setattr(res, "message", "pong") or res)
    client = node.create_client(Trigger, "ping")
    # a best-effort publisher against a reliable subscription: the incompatible-QoS event is a waitable
    node.create_subscription(
        Int32,
        "strict",
        lambda m: None,
        QoSProfile(depth=1),
        event_callbacks=rclpy.event_handler.SubscriptionEventCallbacks(
            incompatible_qos=lambda e: got.__setitem__("qos_event", got["qos_event"] + 1)
        ),
    )
    node.create_publisher(Int32, "strict", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    thread = spin_in_thread(ex)
    try:
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        for i in range(20):
            pub.publish(Int32(data=i))
        guard.trigger()
        assert client.wait_for_service(5.0)
        future = client.call_async(Trigger.Request())
        future.add_done_callback(lambda f: got.__setitem__("response", f.result().message))
        assert wait_until(lambda: len(got["msgs"]) == 20 and got["response"] and got["guard"] and got["qos_event"]), got
        assert got["msgs"] == list(range(20))
        assert got["response"] == "pong" and got["guard"] == 1 and got["timer"] > 0
    finally:
        stop(ex, thread, [node])


@pytest.mark.parametrize("make_executor", EXECUTORS)
def test_entities_made_and_destroyed_while_spinning(context, make_executor):
    node, ex = node_on(make_executor, context, "changing")
    pub = node.create_publisher(Int32, "numbers", 10)
    first, second = [], []
    sub = node.create_subscription(Int32, "numbers", lambda m: first.append(m.data), 10)
    other = Node("added", context=context)
    thread = spin_in_thread(ex)
    try:
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        pub.publish(Int32(data=1))
        assert wait_until(lambda: first == [1])
        node.destroy_subscription(sub)  # from another thread than the spinning one, as rclpy allows
        node.create_subscription(Int32, "numbers", lambda m: second.append(m.data), 10)
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        pub.publish(Int32(data=2))
        assert wait_until(lambda: second == [2])
        assert first == [1]
        # a second node added while spinning is served too
        late = []
        other.create_subscription(Int32, "numbers", lambda m: late.append(m.data), 10)
        ex.add_node(other)
        assert wait_until(lambda: pub.get_subscription_count() == 2)
        pub.publish(Int32(data=3))
        assert wait_until(lambda: late == [3] and second == [2, 3])
    finally:
        stop(ex, thread, [node, other])


@pytest.mark.parametrize("make_executor", EXECUTORS)
def test_a_coroutine_callback_awaits_a_service_call(context, make_executor):
    node, ex = node_on(make_executor, context, "awaiting")
    # the subscription's coroutine holds the default (mutually exclusive) group while it awaits: the service and
    # the response are served from another group
    others = ReentrantCallbackGroup()
    node.create_service(Trigger, "ping", lambda req, res: setattr(res, "message", "pong") or res, callback_group=others)
    client = node.create_client(Trigger, "ping", callback_group=others)
    answers, numbers = [], []
    pub = node.create_publisher(Int32, "numbers", 10)

    async def on_number(msg):
        numbers.append(msg.data)
        answers.append((await client.call_async(Trigger.Request())).message)

    node.create_subscription(Int32, "numbers", on_number, 10)
    thread = spin_in_thread(ex)
    try:
        assert client.wait_for_service(5.0) and wait_until(lambda: pub.get_subscription_count() == 1)
        for i in range(3):
            pub.publish(Int32(data=i))
            assert wait_until(lambda: len(answers) == i + 1)
        assert answers == ["pong"] * 3 and numbers == [0, 1, 2]
    finally:
        stop(ex, thread, [node])


@pytest.mark.parametrize("make_executor", EXECUTORS)
def test_spin_once_with_a_timeout_returns_after_it(context, make_executor):
    node, ex = node_on(make_executor, context, "idle")
    t0 = time.monotonic()
    ex.spin_once(timeout_sec=0.2)
    assert 0.15 < time.monotonic() - t0 < 2.0
    t0 = time.monotonic()
    ex.spin_once(timeout_sec=0.0)
    assert time.monotonic() - t0 < 1.0
    ex.shutdown()
    node.destroy_node()


def test_the_entities_are_gathered_again_only_when_they_change(context):
    node, ex = node_on(CachedWaitSetExecutor, context, "steady")
    pub = node.create_publisher(Int32, "numbers", 10)
    got = []
    node.create_subscription(Int32, "numbers", lambda m: got.append(m.data), 100)
    thread = spin_in_thread(ex)
    try:
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        assert wait_until(lambda: ex.plans_built >= 1)
        built = ex.plans_built
        for i in range(50):
            pub.publish(Int32(data=i))
            time.sleep(0.002)
        assert wait_until(lambda: len(got) == 50)
        assert ex.plans_built == built, "50 callbacks rebuilt the wait set"
        node.create_timer(10.0, lambda: None)
        assert wait_until(lambda: ex.plans_built == built + 1)
    finally:
        stop(ex, thread, [node])


@pytest.mark.parametrize("make_executor", EXECUTORS)
def test_a_callbacks_exception_leaves_spin_once(context, make_executor):
    def on_number(msg):
        raise RuntimeError(f"bad number {msg.data}")

    node, ex = node_on(make_executor, context, "failing")
    node.create_subscription(Int32, "numbers", on_number, 10)
    pub = node.create_publisher(Int32, "numbers", 10)
    try:
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        pub.publish(Int32(data=7))
        with pytest.raises(RuntimeError, match="bad number 7"):
            for _ in range(50):
                ex.spin_once(timeout_sec=0.1)
    finally:
        ex.shutdown()
        node.destroy_node()


def test_a_plain_callback_wakes_the_executor_once(context):
    """rclpy's handler triggers the executor's guard condition twice per callback, so each message costs a second
    wait that finds nothing ready; a plain callback called in place costs the one wait that found its message."""
    node, ex = node_on(CachedWaitSetExecutor, context, "quiet")
    pub = node.create_publisher(Int32, "numbers", 10)
    got = []
    node.create_subscription(Int32, "numbers", lambda m: got.append(m.data), 100)
    waits = []
    wait = ex._wait

    def counted(*args, **kwargs):
        ready = wait(*args, **kwargs)
        waits.append(len(ready or ()))
        return ready

    ex._wait = counted
    thread = spin_in_thread(ex)
    try:
        assert wait_until(lambda: pub.get_subscription_count() == 1)
        assert wait_until(lambda: len(waits) >= 1)
        for i in range(40):
            n = len(waits)
            pub.publish(Int32(data=i))
            assert wait_until(lambda: len(got) == i + 1)
            assert wait_until(lambda: len(waits) > n)
            time.sleep(0.005)
        empty = waits.count(0)
        assert got == list(range(40))
        assert empty <= 10, f"{empty} of {len(waits)} waits found nothing ready"
    finally:
        stop(ex, thread, [node])
