"""The rclpy side of :mod:`uav_common.parameters`, and the ``main()`` every deltanav node runs.

* :func:`declare_parameters`: each :class:`~uav_common.parameters.Param` declared with a ``ParameterDescriptor``
  (description, range or allowed values, read-only); a refused value raises :class:`ConfigError` before the node
  opens a socket or creates a publisher of its own.
* :func:`config_check`: the plain core's ``validate()`` inside it; its ``ValueError`` becomes a :class:`ConfigError`.
* :func:`guard_parameters`: a set-parameters callback that checks a run-time change the same way and refuses it
  with the reason, leaving the node as it was.
* :func:`wanted`: a publisher has subscribers (telemetry nobody reads is not built).
* :func:`lean_publisher`, :func:`shed_event_handlers`: no QoS-event handler where it can report nothing, since
  each one is a waitable the executor walks on every wake-up; :func:`float32_field`: a ``float32[]`` field without
  rosidl's per-element check.
* :func:`run_node`: init, spin, a clean stop on SIGINT / SIGTERM, exit code 2 and one log line on a
  :class:`ConfigError`; :func:`run_nodes`: the same for several nodes on one executor (a component container,
  ``uav_bringup container``).
"""

from __future__ import annotations

import array
import contextlib
import signal
import sys
import threading
from typing import Any, Callable, Iterable

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration, Infinite
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, ReliabilityPolicy

from .executor import CachedWaitSetExecutor
from .parameters import ConfigError, Param, by_name

_INT64_MAX = 2**63 - 1
_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "bool": Parameter.Type.BOOL,
    "string": Parameter.Type.STRING,
    "string_array": Parameter.Type.STRING_ARRAY,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
}


class NodeConfigError(ConfigError):
    """A :class:`ConfigError` raised while a node was being built (``node`` is that half-built node)."""

    def __init__(self, message: str, node: Node | None = None):
        super().__init__(message)
        self.node = node


def descriptor(p: Param) -> ParameterDescriptor:
    d = ParameterDescriptor(description=p.description, read_only=p.read_only, type=_TYPES[p.type].value)
    if p.choices or p.nonempty or p.default is None:
        d.additional_constraints = p.allowed() + (f"; unset: {p.unset}" if p.default is None and p.unset else "")
    if p.type == "double" and (p.min is not None or p.max is not None):
        lo = float(p.min) if p.min is not None else -sys.float_info.max
        hi = float(p.max) if p.max is not None else sys.float_info.max
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    elif p.type == "integer" and (p.min is not None or p.max is not None):
        lo = int(p.min) if p.min is not None else -_INT64_MAX
        hi = int(p.max) if p.max is not None else _INT64_MAX
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
    return d


def declare_parameters(node: Node, params: Iterable[Param]) -> dict[str, Any]:
    """Declare ``params`` on ``node``; returns ``{name: value}``. A value given on the command line (or in a
    parameter file) that ``Param.check`` refuses raises :class:`NodeConfigError`; an integer given for a double
    parameter is taken as that number."""
    overrides = getattr(node, "_parameter_overrides", {})
    values = {}
    for p in params:
        given = overrides.get(p.name)
        if given is not None and given.type_ != Parameter.Type.NOT_SET:
            value = given.value
            if isinstance(value, (bytes, bytearray)) or (
                isinstance(value, (list, tuple)) and not all(isinstance(v, str) for v in value)
            ):
                value = list(value)
            reason = p.check(value)
            if reason:
                raise NodeConfigError(reason, node)
            if p.type == "double" and given.type_ == Parameter.Type.INTEGER:
                overrides[p.name] = Parameter(p.name, value=float(value))
        try:
            if p.default is None:
                declared = node.declare_parameter(p.name, _TYPES[p.type], descriptor(p))
            else:
                default = list(p.default) if isinstance(p.default, tuple) else p.default
                declared = node.declare_parameter(p.name, default, descriptor(p))
        except ParameterException as e:
            raise NodeConfigError(f"{p.name}: {e} (expected {p.allowed()})", node) from None
        values[p.name] = declared.value
    return values


@contextlib.contextmanager
def config_check(node: Node):
    """Around the node's core configuration: its ``ValueError`` is a configuration error of this node."""
    try:
        yield
    except NodeConfigError:
        raise
    except (ValueError, OSError) as e:
        raise NodeConfigError(str(e), node) from None


def guard_parameters(node: Node, params: Iterable[Param], apply: Callable[[dict[str, Any]], None]) -> None:
    """Run-time changes: each new value checked by its ``Param``, then ``apply({name: value})``, which validates
    the changed core configuration and only then adopts it; a ``ValueError`` refuses the change with its message."""
    known = by_name(list(params))

    def on_set(parameters: list[Parameter]) -> SetParametersResult:
        changes = {}
        for q in parameters:
            p = known.get(q.name)
            if p is None:
                continue
            reason = p.check(q.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            changes[q.name] = q.value
        if changes:
            try:
                apply(changes)
            except ValueError as e:
                return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def stamp_seconds(stamp) -> float:
    """A ``builtin_interfaces/Time`` as seconds (the key the nodes match scans, odometry and steps by)."""
    return stamp.sec + stamp.nanosec * 1e-9


def float32_field(values) -> array.array:
    """A ``float32[]`` message field from any array of numbers: rosidl's setter checks every element of a list in
    Python (tens of microseconds for a scan), but only the typecode of an ``array('f')``. Values are cast as
    numpy's ``astype(float32)`` casts them (out of range: +-inf, NaN stays NaN)."""
    return array.array("f", np.asarray(values, dtype=np.float32).tobytes())


def stamp_from_seconds(seconds: float) -> Time:
    """Seconds as a ``builtin_interfaces/Time``, to the nearest nanosecond. Rounded as a whole, so that 2.9999999999
    is 3 s and 0 ns (rounding the fraction alone gives 10^9 ns, which wraps to 2 s if taken modulo a second)."""
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def wanted(publisher) -> bool:
    """Someone subscribes to ``publisher`` (DDS has matched a reader): only then is its message worth building, since
    one nobody reads still costs its construction and serialisation. A subscriber not matched yet misses it, as it
    would miss anything published before it was discovered."""
    return publisher.get_subscription_count() > 0


def lean_publisher(node: Node, msg_type, topic: str, qos, **event_callbacks):
    """``node.create_publisher`` without rclpy's default QoS-event handlers, with those ``event_callbacks`` given
    (``incompatible_qos=...``, as ``PublisherEventCallbacks`` names them). Each event handler is a waitable that the
    node's executor walks on every wake-up, so a node with many publishers pays for them on every step; an
    incompatible QoS is still reported, by the default handler of the subscription on the other side (rclpy and
    rclcpp subscriptions have one)."""
    events = PublisherEventCallbacks(use_default_callbacks=False, **event_callbacks)
    return node.create_publisher(msg_type, topic, qos, event_callbacks=events)


def accepts_every_publisher(qos) -> bool:
    """A subscription QoS that no publisher's QoS is incompatible with (best effort, volatile, no deadline,
    automatic liveliness with no lease): an incompatible-QoS event can never fire on it."""
    return (
        qos.reliability == ReliabilityPolicy.BEST_EFFORT
        and qos.durability == DurabilityPolicy.VOLATILE
        and qos.deadline in (Duration(), Infinite)
        and qos.liveliness in (LivelinessPolicy.AUTOMATIC, LivelinessPolicy.SYSTEM_DEFAULT)
        and qos.liveliness_lease_duration in (Duration(), Infinite)
    )


def shed_event_handlers(node: Node) -> int:
    """Remove the QoS-event handlers of ``node`` that :func:`lean_publisher` cannot reach, as :func:`run_nodes` does
    for every node it builds: those of rclpy's own ``/parameter_events`` publisher, and those of each subscription
    that accepts every publisher (``/clock``'s and the sensor-QoS inputs), whose incompatible-QoS event cannot
    fire and whose incompatible-type event the publisher's side reports too. Reliable and transient-local
    subscriptions keep theirs: a best-effort publisher never reaches them, and they say so. Returns how many went."""
    removed = 0

    def shed(entity) -> None:
        nonlocal removed
        for handler in list(entity.event_handlers):
            entity.event_handlers.remove(handler)  # destroy_* walks this list to remove them again
            node.remove_waitable(handler)
            handler.destroy()
            removed += 1

    for publisher in node.publishers:
        if publisher.topic_name == "/parameter_events":
            shed(publisher)
    for subscription in node.subscriptions:
        if accepts_every_publisher(subscription.qos_profile):
            shed(subscription)
    return removed


def spin_nodes(nodes: list[Node], executor: rclpy.executors.Executor | None = None) -> None:
    """Spin ``nodes`` on one single-threaded executor (``executor``, or a new :class:`CachedWaitSetExecutor`) until shutdown. A node's
    ``start_helpers()``, where it has one, runs first and returns the function that stops what it started
    (executors of its own in other threads: work that blocks, kept off the shared executor)."""
    executor = executor or CachedWaitSetExecutor()
    stops = []
    try:
        for node in nodes:
            executor.add_node(node)
            start = getattr(node, "start_helpers", None)
            if start is not None:
                stops.append(start())
        executor.spin()
    finally:
        for stop in reversed(stops):
            stop()


_stopping = False  # the nodes of this process are being destroyed: a signal no longer interrupts


def _interrupt_unless_stopping(signum, frame) -> None:
    if not _stopping:
        raise KeyboardInterrupt


def stop_on_sigterm_as_on_sigint() -> None:
    """SIGTERM raises KeyboardInterrupt in the main thread, as SIGINT does, until the nodes are being destroyed;
    call it before ``rclpy.init``, which keeps this handler and chains its own to it. rclpy's handler alone wakes
    the executors first and shuts the context down after: an executor woken in between finds the context still
    valid and waits again, and one with no timer of its own (the bridge's setpoint executor with no FCU traffic)
    never wakes to see it shut down. A SIGTERM that comes during the clean-up (the supervisor's, after its
    SIGINT) only shuts the context down, as rclpy's handler does, so the clean-up runs to its end."""
    signal.signal(signal.SIGTERM, _interrupt_unless_stopping)


def run_node(
    make_node: Callable[[], Node], args: list[str] | None = None, spin: Callable[[Node], int | None] | None = None
) -> int:
    """``rclpy.init``, build the node, spin it (``spin(node)``, default :func:`spin_nodes`) until SIGINT / SIGTERM or
    the spin returns, then destroy it and shut down. Returns the exit code: ``spin``'s, 0 on a signal, 2 on a
    :class:`ConfigError` (logged in one line under the node's name)."""
    return run_nodes([make_node], args, (lambda nodes: spin(nodes[0])) if spin else None)


def run_nodes(
    makers: list[Callable[[], Node]],
    args: list[str] | None = None,
    spin: Callable[[list[Node]], int | None] | None = None,
) -> int:
    """:func:`run_node` for several nodes in one process (a component container): built in order, spun together
    (default :func:`spin_nodes`: one executor), destroyed in reverse order. A :class:`ConfigError` of any of them
    stops them all with exit code 2."""
    global _stopping
    _stopping = False  # a process may run nodes more than once (tests)
    if spin is None and threading.current_thread() is threading.main_thread():
        stop_on_sigterm_as_on_sigint()
    rclpy.init(args=args)
    nodes: list[Node] = []
    code = 0
    try:
        # the executor exists before any node says it is up: a SIGINT sent on that word, landing inside the
        # executor's constructor, left a half-built executor whose __del__ printed an ignored AttributeError
        executor = CachedWaitSetExecutor() if spin is None else None
        for make in makers:
            nodes.append(make())
            shed_event_handlers(nodes[-1])
        code = int((spin(nodes) if spin else spin_nodes(nodes, executor)) or 0)
    except ConfigError as e:
        half_built = getattr(e, "node", None)
        failed = makers[min(len(nodes), len(makers) - 1)]
        name = half_built.get_name() if half_built is not None else getattr(failed, "__name__", "node")
        rclpy.logging.get_logger(name).error(f"bad configuration: {e}")
        if half_built is not None and half_built not in nodes:
            Node.destroy_node(half_built)
        code = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
        # else: SIGTERM shut the context down while spin was building its wait set (rclpy#398): a clean stop
    finally:
        _stopping = True
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return code
