"""Helpers for end-to-end tests: real node processes started with ``./deltanav run``, and a probe node."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


class Graph:
    """A set of node processes, each with its own log, all stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(self, log_dir: Path):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, pkg: str, exe: str, *args: str) -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "wb")
        p = subprocess.Popen(
            [str(ROOT / "deltanav"), "run", pkg, exe, *args],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=dict(os.environ, DELTANAV_NO_SETUP="1", PYTHONUNBUFFERED="1"),
            start_new_session=True,
        )
        self.procs[name] = p
        return p

    def start_sim(self, *ros_args: str) -> subprocess.Popen:
        """The sim node (uav_sim sim_node) as ``sim``, with these ``--ros-args``."""
        return self.start("sim", "uav_sim", "sim_node", "--ros-args", *ros_args)

    def start_bridge(self, *ros_args: str) -> subprocess.Popen:
        """The MAVROS emulation (offboard_bridge bridge_node) as ``bridge``, with these ``--ros-args``."""
        return self.start("bridge", "offboard_bridge", "bridge_node", "--ros-args", *ros_args)

    def kill(self, name: str, sig=signal.SIGKILL) -> None:
        p = self.procs[name]
        os.killpg(p.pid, sig)
        p.wait(10)

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def stop(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 8
        for p in self.procs.values():
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def start_process(cmd: list[str], **popen_kwargs) -> subprocess.Popen:
    """``cmd`` in a process group of its own, stdout and stderr together as text on ``proc.stdout``."""
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True, **popen_kwargs
    )


def exit_code_within(proc: subprocess.Popen, timeout: float) -> int | None:
    """``proc``'s exit code, or None when it outlasts ``timeout`` (its process group is then killed)."""
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return None


def interrupt(proc: subprocess.Popen, timeout: float = 30.0) -> None:
    """Ctrl-C for ``proc``'s process group (started with ``start_new_session``), SIGKILL if it outlasts ``timeout``."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


@contextlib.contextmanager
def probe_node(name: str):
    """rclpy started and a node of this name for a test's own subscriptions and calls; both gone on exit."""
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node(name)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()


def spin_until(node, predicate, timeout: float) -> bool:
    import rclpy

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def call_service(node, client, request, timeout: float = 30.0):
    """The response of one service call from a probe node, waiting for the service first; fails on a timeout."""
    import rclpy

    assert client.wait_for_service(timeout_sec=timeout), client.srv_name
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    assert future.done(), client.srv_name
    return future.result()


def ros_params(**values) -> list[str]:
    """``-p NAME:=VALUE`` node arguments, one pair per keyword, in order."""
    return [arg for name, value in values.items() for arg in ("-p", f"{name}:={value}")]


def mavlink_args(instance: int) -> tuple[list[str], list[str]]:
    """ROS parameter arguments for a sim_node on PX4 SITL instance N and a bridge pointed at it.

    Each test uses its own instance so that test runs in parallel do not share UDP ports.
    """
    sim = ["-p", f"mavlink_instance:={instance}"]
    bridge = ["-p", f"fcu_url:=udp://127.0.0.1:{14540 + instance}@127.0.0.1:{14557 + instance}"]
    return sim, bridge


def start_profile(g: Graph, profile) -> None:
    """Every node of a built profile (uav_bringup.profiles), each as ``./deltanav run`` with the command line the
    supervisor gives it."""
    for spec in profile.nodes:
        g.start(spec.label.replace("/", "."), spec.package, spec.executable, *spec.arguments, *spec.ros_args())


def graph_snapshot(node, fq_names: list[str], timeout: float = 60.0) -> dict:
    """What the graph says of each node in ``fq_names`` (e.g. ``/uav0/policy``): its parameters (name -> value, over
    its parameter services; None without them), publishers, subscriptions and services (name -> types). Waits for every
    node to be up."""
    import rclpy
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    present = lambda: {f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces()}  # noqa: E731
    assert spin_until(node, lambda: set(fq_names) <= present(), timeout), (fq_names, present())
    out = {}
    for fq in fq_names:
        ns, _, name = fq.rpartition("/")
        ns = ns or "/"

        # discovery of a node's endpoints can trail its name by a moment: the lists must be stable for 2 s
        def endpoints():
            return tuple(
                sorted((topic, sorted(types)) for topic, types in get(name, ns))
                for get in (
                    node.get_publisher_names_and_types_by_node,
                    node.get_subscriber_names_and_types_by_node,
                    node.get_service_names_and_types_by_node,
                )
            )

        last, stable_since = None, time.monotonic()
        while time.monotonic() - stable_since < 2.0:
            now = endpoints()
            if now != last:
                last, stable_since = now, time.monotonic()
            rclpy.spin_once(node, timeout_sec=0.1)
        pubs, subs, services = (dict(x) for x in last)
        params = None
        if f"{fq}/list_parameters" in services:
            names = sorted(
                call_service(
                    node, node.create_client(ListParameters, f"{fq}/list_parameters"), ListParameters.Request(), timeout
                ).result.names
            )
            values = call_service(
                node,
                node.create_client(GetParameters, f"{fq}/get_parameters"),
                GetParameters.Request(names=names),
                timeout,
            )
            params = {k: parameter_value_to_python(v) for k, v in zip(names, values.values)}
        out[fq] = {"parameters": params, "publishers": pubs, "subscriptions": subs, "services": services}
    return out
