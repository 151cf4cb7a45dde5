"""Delta-LiDAR on real scans of the simulated world, plus the exact synthetic cases."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from lidar_delta.registration import ScanGeometry, clip_ranges, ego_motion, register_previous_scan, scan_delta
from uav_sim.lidar import LidarConfig
from uav_sim.setpoints import FlightSetpoint
from uav_sim.simulator import SimConfig, Simulator
from uav_sim.world import WorldConfig

GEOM = ScanGeometry()


def pose(sim):
    return np.array([sim.state.position[0], sim.state.position[1], sim.state.yaw])


def noiseless_sim(**world):
    return Simulator(SimConfig(world=WorldConfig(**world), lidar=LidarConfig(noise_std=0.0)))


def test_static_world_moving_turning_vehicle_gives_near_zero_delta():
    sim = noiseless_sim(num_dynamic_obstacles=0, layout=1)
    sim.reset(np.random.default_rng(0))
    prev, prev_pose = sim.scan(None), pose(sim)
    fractions = []
    for k in range(80):
        sim.step(FlightSetpoint(velocity=np.array([1.5, 0.8 * math.sin(k / 6), 0.0]), yaw_rate=0.6))
        cur, cur_pose = sim.scan(None), pose(sim)
        d = scan_delta(cur, prev, ego_motion(prev_pose, cur_pose), GEOM)
        # without registration the same pair differs a lot: the test would catch a no-op registration
        raw = clip_ranges(cur, 5.0) - clip_ranges(prev, 5.0)
        if k > 5:
            assert np.median(np.abs(raw)) > 3 * np.median(np.abs(d)) or np.median(np.abs(raw)) < 0.01
        fractions.append(np.mean(np.abs(d) < 0.05))
        assert np.median(np.abs(d)) < 0.01
        prev, prev_pose = cur, cur_pose
    # away from occlusion edges (a few beams per obstacle) the delta vanishes
    assert np.mean(fractions) > 0.93


def test_moving_obstacle_shows_a_clear_delta_at_its_bearing():
    sim = noiseless_sim(num_dynamic_obstacles=1, layout=0)
    spec = sim.reset(np.random.default_rng(4))
    mover = spec.movers[0]
    # hover 2 m before the mover's line, on its path's centre, so it crosses in front of the vehicle
    p = np.array([mover.shape.center[0] - 2.0, 0.5 * (mover.y_low + mover.y_high), 1.5])
    import pybullet as pb

    pb.resetBasePositionAndOrientation(sim.vehicle_id, p.tolist(), (0, 0, 0, 1), physicsClientId=sim.client)
    sim.state.position = p
    prev, prev_pose = sim.scan(None), pose(sim)
    hold = FlightSetpoint(position=p.copy())
    sim.step(hold)
    cur, cur_pose = sim.scan(None), pose(sim)
    d = scan_delta(cur, prev, ego_motion(prev_pose, cur_pose), GEOM)
    c = np.array(mover.shape_at(sim.state.time).center[:2]) - sim.state.position[:2]
    bearing = math.atan2(c[1], c[0]) - sim.state.yaw
    beam = int(round((bearing - GEOM.angle_min) / GEOM.angle_increment)) % GEOM.num_beams
    near = [(beam + k) % 360 for k in range(-15, 16)]
    far = np.setdiff1d(np.arange(360), [(beam + k) % 360 for k in range(-40, 41)])
    assert np.max(np.abs(d[near])) > 0.1
    assert np.percentile(np.abs(d[far]), 95) < 0.02


def test_pure_rotation_by_whole_beams_is_exact():
    rng = np.random.default_rng(0)
    prev = rng.uniform(0.5, 4.5, 360).astype(np.float32)
    prev[::17] = np.inf
    k = 7  # the vehicle turned left by 7 degrees: what was at bearing b is now at b - 7
    inc = np.array([0.0, 0.0, k * GEOM.angle_increment])
    cur = np.roll(prev, -k)
    reg = register_previous_scan(prev, inc, GEOM)
    assert np.allclose(reg[np.isfinite(reg)], cur[np.isfinite(reg)], atol=1e-5)
    assert np.array_equal(np.isinf(reg), np.isinf(cur))
    assert np.allclose(scan_delta(cur, prev, inc, GEOM), 0.0, atol=1e-5)


def test_real_pure_rotation_in_place():
    sim = noiseless_sim(num_dynamic_obstacles=0, layout=3)
    sim.reset(np.random.default_rng(1))
    prev, prev_pose = sim.scan(None), pose(sim)
    for _ in range(10):
        sim.step(FlightSetpoint(position=sim.state.position.copy(), yaw_rate=0.8))
    cur, cur_pose = sim.scan(None), pose(sim)
    inc = ego_motion(prev_pose, cur_pose)
    assert abs(inc[2]) > 0.2 and np.hypot(inc[0], inc[1]) < 0.01
    d = scan_delta(cur, prev, inc, GEOM)
    assert np.mean(np.abs(d) < 0.05) > 0.95


def test_infinite_beams():
    inf = np.full(360, np.inf)
    assert np.all(register_previous_scan(inf, np.array([0.3, 0.1, 0.2]), GEOM) == np.inf)
    assert np.all(scan_delta(inf, inf, np.array([0.3, 0.1, 0.2]), GEOM) == 0.0)
    # something appears where there was nothing: delta = r - range_max < 0
    cur = inf.copy()
    cur[10] = 2.0
    assert scan_delta(cur, inf, np.zeros(3), GEOM)[10] == pytest.approx(-3.0)
    # -inf (too close) and NaN are treated as 0, never propagate
    bad = cur.copy()
    bad[20], bad[30] = -np.inf, np.nan
    d = scan_delta(bad, cur, np.zeros(3), GEOM)
    assert np.all(np.isfinite(d))


def test_no_previous_scan_gives_zeros():
    assert np.all(scan_delta(np.full(360, 2.0), None, np.zeros(3), GEOM) == 0.0)


def test_nearest_return_wins_when_points_share_a_beam():
    prev = np.full(360, np.inf)
    prev[180] = 1.0  # a near point straight ahead (bearing 0)...
    prev[181] = 3.0  # ...and a far one 1 degree to the left
    # the vehicle moves 1.75 cm to the right: the near point's bearing grows by about 1 degree, the far one's by
    # about a third of that, so both land in beam 181, where the near one must win (it occludes the far one)
    reg = register_previous_scan(prev, np.array([0.0, -math.tan(math.radians(1.0)), 0.0]), GEOM)
    assert np.flatnonzero(np.isfinite(reg)).tolist() == [181]
    assert reg[181] == pytest.approx(1.0, abs=1e-3)


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-5, 5), st.floats(-5, 5), st.floats(-3.1, 3.1), st.floats(-5, 5), st.floats(-5, 5), st.floats(-3.1, 3.1)
)
def test_ego_motion_round_trip(x0, y0, t0, x1, y1, t1):
    inc = ego_motion(np.array([x0, y0, t0]), np.array([x1, y1, t1]))
    c, s = math.cos(t0), math.sin(t0)
    assert x0 + c * inc[0] - s * inc[1] == pytest.approx(x1, abs=1e-9)
    assert y0 + s * inc[0] + c * inc[1] == pytest.approx(y1, abs=1e-9)
    assert abs(math.remainder(t0 + inc[2] - t1, 2 * math.pi)) < 1e-9


def test_clip_ranges_rules_and_shape():
    r = np.array([[np.inf, -np.inf, np.nan], [0.5, 7.0, 0.0]], np.float32)
    out = clip_ranges(r, 5.0)
    assert out.dtype == np.float64 and out.shape == (2, 3)
    assert out.tolist() == [[5.0, 0.0, 0.0], [0.5, 5.0, 0.0]]
    assert r[0, 0] == np.inf  # the input is left alone


def test_registration_refuses_a_scan_of_another_geometry():
    with pytest.raises(ValueError, match="720 ranges"):
        register_previous_scan(np.ones(720), np.zeros(3), GEOM)
