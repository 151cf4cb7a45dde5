"""Every executable, run as a real process with the values of ``bad_input_table``: a refused value exits 2 with
one line naming it and no traceback, an accepted one starts; a run-time parameter change is refused the same way.

The processes of a test run in parallel (a few at a time): most of their time is the Python start.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from graph_helpers import exit_code_within, start_process
from kinematic_sitl import free_udp_port
from bad_input_table import CASES, CLI_EXECUTABLES, DESIGN, NODE_EXECUTABLES, Case, docs_section, replace_section

ROOT = Path(__file__).resolve().parent.parent
INSTALL = ROOT / "ros2_ws" / "install"
PARALLEL = 4
STARTED_AFTER_S = 8.0
"""An accepted value whose process gives no ready line counts as started when it is still running after this."""


def write_scan_bag(path: Path, n: int = 10) -> Path:
    """A real rosbag2 bag (mcap) of ``n`` LaserScan messages on /scan, 20 Hz apart."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import LaserScan
    from uav_bringup import bag_io

    with bag_io.BagWriter(path) as w:
        w.add_topic("/scan", "sensor_msgs/msg/LaserScan", [bag_io.make_qos("keep_last", 5, "best_effort")])
        for i in range(n):
            scan = LaserScan(angle_increment=0.0174533, range_min=0.1, range_max=30.0, ranges=[5.0 + 0.01 * i] * 360)
            scan.header.frame_id = "base_link"
            w.write("/scan", 1_000_000_000_000 + i * 50_000_000, serialize_message(scan))
    return path


def write_key_files(tmp: Path) -> None:
    """The MAVLink signing key files of ``{key}``, ``{key_0644}`` and ``{key_short}``."""
    for name, size, mode in (("uav.key", 32, 0o600), ("open.key", 32, 0o644), ("short.key", 16, 0o600)):
        path = tmp / name
        path.write_bytes(os.urandom(size))
        path.chmod(mode)


def command(case: Case, tmp: Path) -> list[str]:
    if any("{bag}" in a for a in case.args):
        write_scan_bag(tmp / "scans")
    if any("{key" in a for a in case.args):
        write_key_files(tmp)
    subst = {
        "{key_0644}": str(tmp / "open.key"),
        "{key_short}": str(tmp / "short.key"),
        "{key}": str(tmp / "uav.key"),
        "{bag}": str(tmp / "scans"),
        "{tmp}": str(tmp),
        "{text}": str(ROOT / "README.md"),
        "{port}": str(free_udp_port()),
        "{port2}": str(free_udp_port()),
        "{port3}": str(free_udp_port()),
    }
    args = []
    for a in case.args:
        for k, v in subst.items():
            a = a.replace(k, v)
        args.append(a)
    if case.node:
        pkg = NODE_EXECUTABLES[case.exe]
        return [str(INSTALL / pkg / "lib" / pkg / case.exe), *args]
    how, what = CLI_EXECUTABLES[case.exe]
    if how == "-m":
        return [sys.executable, "-m", what, *args]
    if how == "script":
        return [sys.executable, str(ROOT / what), *args]
    return [str(INSTALL / how / "lib" / how / what), *args]


def run_case(case: Case, tmp: Path) -> str | None:
    """None if the case behaves, else what went wrong (with the output)."""
    tmp.mkdir(parents=True, exist_ok=True)
    cmd = command(case, tmp)
    env = dict(os.environ, PYTHONUNBUFFERED="1", RCUTILS_LOGGING_BUFFERED_STREAM="0")
    proc = start_process(cmd, cwd=tmp, env=env)
    lines: list[str] = []

    def read():
        for line in proc.stdout:
            lines.append(line)

    with ThreadPoolExecutor(1) as reader:
        reader.submit(read)
        if case.valid:
            ready = re.compile(case.ready) if case.ready else None
            deadline = time.monotonic() + (60.0 if ready else STARTED_AFTER_S)
            while proc.poll() is None and time.monotonic() < deadline:
                if ready and any(ready.search(x) for x in lines):
                    break
                time.sleep(0.1)
            started = proc.poll() is None
            if started:
                os.killpg(proc.pid, signal.SIGTERM)
            rc = exit_code_within(proc, 30)
        else:
            rc = exit_code_within(proc, 90)
    out = "".join(lines)
    where = f"{case.id()}\n$ {' '.join(cmd)}\n{out[-3000:]}"
    if "Traceback (most recent call last)" in out:
        return f"traceback: {where}"
    if case.valid:
        if not started and rc != 0:
            return f"did not start (exit {rc}): {where}"
        if started and case.node and rc != 0:
            return f"did not stop cleanly on SIGTERM (exit {rc}): {where}"
        return None
    if rc != 2:
        return f"exit code {rc}, expected 2: {where}"
    named = [x for x in out.splitlines() if case.names in x and case.shows in x]
    if not named:
        return f"no line names {case.names!r} {case.shows!r}: {where}"
    return None


def check(cases: list[Case], tmp_path: Path) -> None:
    with ThreadPoolExecutor(PARALLEL) as pool:
        problems = [r for r in pool.map(lambda ic: run_case(ic[1], tmp_path / str(ic[0])), enumerate(cases)) if r]
    assert not problems, f"{len(problems)} of {len(cases)} cases:\n\n" + "\n\n".join(problems)


def test_refused_values_core(tmp_path):
    check([c for c in CASES if c.core and not c.valid], tmp_path)


def test_accepted_values_start_core(tmp_path):
    check([c for c in CASES if c.core and c.valid], tmp_path)


@pytest.mark.slow
def test_every_value_of_the_table(tmp_path):
    check([c for c in CASES if not c.core], tmp_path)


def test_table_covers_every_executable_and_parameter():
    from bad_input_table import node_parameters

    exes = {c.exe for c in CASES}
    assert set(NODE_EXECUTABLES) | set(CLI_EXECUTABLES) <= exes
    for exe in [*NODE_EXECUTABLES, *CLI_EXECUTABLES]:
        assert any(c.exe == exe and c.valid for c in CASES), f"{exe}: no accepted case"
    for exe in NODE_EXECUTABLES:
        assert any(c.exe == exe and c.core and not c.valid for c in CASES), exe
        declared = {q.name for q in node_parameters(exe)}
        for c in CASES:
            if c.exe == exe and not c.valid:
                assert any(n in declared for n in (c.names, c.names.split(".")[-1]) if n) or any(
                    c.names in d for d in declared
                ), (exe, c.names)


def test_declared_bounds_are_consistent():
    """Every default and bound of a declared parameter is accepted, a value just beyond a bound is refused."""
    from bad_input_table import node_parameters

    for exe in NODE_EXECUTABLES:
        for q in node_parameters(exe):
            assert q.check(q.default) is None, (exe, q.name)
            if q.type in ("integer", "double"):
                for bound, step in ((q.min, -1), (q.max, 1)):
                    if bound is not None:
                        assert q.check(bound) is None and q.check(bound + step * (1 if q.type == "integer" else 1e-3))
    from uav_sim import parameters as sp
    from uav_sim.simulator import CASTERS

    assert sp.CASTERS == CASTERS


def test_design_doc_matches_the_table():
    text = DESIGN.read_text()
    assert replace_section(text, docs_section()) == text, (
        "docs/design.md's parameter section is stale: python tests/bad_input_table.py --write-docs"
    )


def test_a_refused_run_time_change_leaves_the_node_unchanged(tmp_path):
    """delta_node: max_pose_age -1 (the core refuses it) and max_wait -5 (out of the declared range) are refused
    with the reason, the values stay; a valid change is taken; a read-only one is refused."""
    import rclpy
    import rclpy.executors
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    ns = f"bad_input_{os.getpid()}"
    exe = INSTALL / "lidar_delta" / "lib" / "lidar_delta" / "delta_node"
    proc = start_process([str(exe), "--ros-args", "-r", f"__ns:=/{ns}"])
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bad_input_client", context=ctx)
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    try:
        set_cli = node.create_client(SetParameters, f"/{ns}/delta_node/set_parameters")
        get_cli = node.create_client(GetParameters, f"/{ns}/delta_node/get_parameters")
        assert set_cli.wait_for_service(timeout_sec=60) and get_cli.wait_for_service(timeout_sec=10)

        def call(cli, req):
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(node, fut, executor=executor, timeout_sec=10)
            assert fut.done()
            return fut.result()

        def set_param(name, value):
            v = (
                ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
                if isinstance(value, float)
                else ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
            )
            return call(set_cli, SetParameters.Request(parameters=[ParameterMsg(name=name, value=v)])).results[0]

        def get(name):
            return call(get_cli, GetParameters.Request(names=[name])).values[0]

        r = set_param("max_pose_age", -1.0)
        assert not r.successful and "max_pose_age" in r.reason
        assert get("max_pose_age").double_value == 0.1
        r = set_param("max_wait", -5.0)
        assert not r.successful and "max_wait" in r.reason
        assert get("max_wait").double_value == 0.05
        r = set_param("num_beams", 100)
        assert not r.successful and "read-only" in r.reason
        assert get("num_beams").integer_value == 360
        assert set_param("max_pose_age", 0.2).successful
        assert get("max_pose_age").double_value == 0.2
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        os.killpg(proc.pid, signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out
