"""Property-based tests (hypothesis) of the pure cores the nodes rely on, with bad input in the mix: observation
building (uav_sim.observation via ppo_gru_agent.onboard), odometry parsing, the MAVLink setpoint path
(offboard_bridge.fcu_link -> real MAVLink v2 bytes on loopback -> uav_sim endpoint -> PX4 commander, ENU -> NED
-> ENU), Delta-LiDAR over a garbage stream, the stamp gate. (Frames, reward and registration round trips
have their own property tests in their packages.)"""

import math
import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reliability_helpers import free_udp_ports

N = 360
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=32)
finite = st.floats(-1e3, 1e3)


def _scan(base, spikes):
    r = np.full(N, base, dtype=np.float32)
    for i, v in spikes:
        r[i] = v
    return r.tolist()


scans = st.builds(_scan, st.floats(0.0, 8.0), st.lists(st.tuples(st.integers(0, N - 1), anyfloat), max_size=40))
quick = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@quick
@given(
    scans,
    st.tuples(finite, finite, finite),
    st.floats(-math.pi, math.pi),
    st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-5, 5)),
    st.tuples(finite, finite, finite),
)
def test_observation_is_finite_and_in_bounds_for_any_scan(ranges, pos, yaw, vel, goal):
    from ppo_gru_agent.onboard import ObservationAssembler, VehicleOdometry
    from uav_sim.observation import OBSERVATION_BOUNDS, observation_layout

    q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    od = VehicleOdometry.from_odometry_fields(1.0, *pos, *q, *vel)
    assert od is not None
    for delta_lidar in (False, True):
        asm = ObservationAssembler(delta_lidar)
        delta = np.clip(np.nan_to_num(np.asarray(ranges, float), nan=0.0), -5.0, 5.0) if delta_lidar else None
        obs = asm.build(ranges, delta, od, np.asarray(goal))
        assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
        i = 0
        for name, n in observation_layout(delta_lidar):
            lo, hi = OBSERVATION_BOUNDS[name]
            assert np.all(obs[i : i + n] >= lo - 1e-6) and np.all(obs[i : i + n] <= hi + 1e-6), name
            i += n
        r = np.asarray(ranges, float)
        bad = np.isnan(r) | (r < 0)
        assert np.allclose(obs[:N][bad], 1.0)  # NaN / negative -> no return -> range_max


@quick
@given(st.lists(anyfloat, min_size=11, max_size=11))
def test_odometry_parsing_rejects_or_gives_finite_values(vals):
    from ppo_gru_agent.onboard import VehicleOdometry

    od = VehicleOdometry.from_odometry_fields(*vals)
    if od is None:
        q = vals[4:8]
        assert not all(math.isfinite(v) for v in vals[1:]) or abs(math.sqrt(sum(x * x for x in q)) - 1.0) > 0.1
        return
    assert all(math.isfinite(v) for v in (od.roll, od.pitch, od.yaw)) and np.all(np.isfinite(od.velocity))
    assert abs(od.yaw) <= math.pi + 1e-9 and abs(od.pitch) <= math.pi / 2 + 1e-9
    # the body -> world rotation keeps the speed
    assert math.isclose(
        np.linalg.norm(od.velocity), math.sqrt(sum(v * v for v in vals[8:])), rel_tol=1e-6, abs_tol=1e-6
    )


class _Wire:
    """FcuLink (MAVROS side) and the sim's MavlinkEndpoint (PX4 side) on loopback, driven by hand."""

    pair = None

    @classmethod
    def get(cls):
        if cls.pair is None:
            from offboard_bridge.fcu_link import FcuLink
            from uav_sim.mavlink_endpoint import MavlinkEndpoint
            from uav_sim.px4_commander import Px4Commander

            sim_port, link_port = free_udp_ports(2)
            cmd = Px4Commander()
            ep = MavlinkEndpoint(cmd, local_port=sim_port, remote_port=link_port)
            link = FcuLink(f"udp://127.0.0.1:{link_port}@127.0.0.1:{sim_port}")
            cls.pair = (link, ep, cmd)
        return cls.pair


@quick
@given(
    st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-10, 10)),
    st.floats(-20, 20),
    st.floats(-math.pi, math.pi),
)
def test_velocity_setpoint_over_mavlink_arrives_in_enu_clipped_to_px4_limits(v, yaw_rate, yaw):
    from uav_sim.setpoints import VehicleState

    link, ep, cmd = _Wire.get()
    state = VehicleState(position=np.array([1.0, 0.0, 1.5]), yaw=yaw)
    n0 = cmd.counters["setpoints"]
    link.send_velocity(list(v), yaw_rate)
    end = time.monotonic() + 2.0
    while cmd.counters["setpoints"] == n0 and time.monotonic() < end:
        ep.poll(time.monotonic(), state)
    assert cmd.counters["setpoints"] == n0 + 1, "the setpoint did not arrive"
    sp = cmd.last_setpoint
    p = cmd.params
    want = np.array(v, dtype=np.float32).astype(float)  # MAVLink carries float32
    h = math.hypot(want[0], want[1])
    if h > p.MPC_XY_VEL_MAX:
        want[:2] *= p.MPC_XY_VEL_MAX / h
    want[2] = min(max(want[2], -p.MPC_Z_VEL_MAX_DN), p.MPC_Z_VEL_MAX_UP)
    assert np.allclose(sp.velocity, want, atol=1e-4), (sp.velocity, want)
    lim = math.radians(p.MC_YAWRATE_MAX)
    assert math.isclose(sp.yaw_rate, max(-lim, min(lim, float(np.float32(yaw_rate)))), abs_tol=1e-4)


@quick
@given(
    st.lists(
        st.tuples(st.floats(-5, 5), st.integers(0, 3), scans, anyfloat, st.floats(0.5, 1.5)), min_size=1, max_size=8
    )
)
def test_delta_stream_never_raises_and_outputs_are_finite(steps):
    from lidar_delta.registration import ScanGeometry
    from lidar_delta.stream import DeltaStream

    s = DeltaStream(ScanGeometry(N, -math.pi, 2 * math.pi / N, 5.0))
    t = 100.0
    for dt, geom, ranges, x, qw in steps:
        t += dt
        s.add_pose(t, x, 0.0, 0.0, 0.0, 0.0, qw)
        n = (N, N, N - 1, N + 1)[geom]
        r = (ranges + ranges)[:n]
        res, _ = s.add_scan(t, r, -math.pi if geom else 0.5, 2 * math.pi / N)
        if res is not None:
            assert (
                np.all(np.isfinite(res.ranges))
                and np.all(np.isfinite(res.delta))
                and np.all(np.isfinite(res.ego_motion))
            )
            assert np.all(np.abs(res.delta) <= 5.0) and np.all((res.ranges >= 0) & (res.ranges <= 5.0))
    assert s.counters["scans"] == len(steps)


@quick
@given(st.lists(st.floats(-100, 100), min_size=1, max_size=40))
def test_stamp_gate_only_lets_newer_stamps_or_clock_resets_through(stamps):
    from ppo_gru_agent.onboard import StampGate

    g, last = StampGate(clock_jump_back=1.0), None
    for s in stamps:
        ok = g.accept(s)
        if last is None:
            assert ok
        else:
            assert ok == (s > last or s < last - 1.0)
        if ok:
            last = s
