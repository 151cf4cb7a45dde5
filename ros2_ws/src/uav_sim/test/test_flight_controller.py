import math

import numpy as np

from uav_sim.flight_controller import GRAVITY, QuadrotorParams, VelocityController
from uav_sim.setpoints import FlightSetpoint


def fly(sp, seconds=3.0, dt=1 / 120):
    ctl = VelocityController(QuadrotorParams())
    pos, vel, yaw = np.array([0, 0, 1.5]), np.zeros(3), 0.0
    log = []
    for _ in range(int(seconds / dt)):
        v, yr = ctl.substep(sp, pos, vel, yaw, dt)
        vel = np.array(v)
        pos = pos + vel * dt
        yaw += yr * dt
        log.append((vel.copy(), ctl.roll, ctl.pitch))
    return pos, vel, yaw, log


def test_tracks_velocity_with_lag_and_pitches_forward():
    pos, vel, yaw, log = fly(FlightSetpoint(velocity=np.array([1.5, 0, 0])))
    assert abs(vel[0] - 1.5) < 0.15
    # accelerating forward needs nose-down pitch (positive in FLU) and no roll
    assert max(p for _, _, p in log[:60]) > 0.1 and max(abs(r) for _, r, _ in log) < 1e-6
    # the response lags: not there after one control period
    assert log[5][0][0] < 0.5


def test_limits_speed_tilt_and_acceleration():
    p = QuadrotorParams()
    _, vel, _, log = fly(FlightSetpoint(velocity=np.array([10.0, 10.0, 0])))
    assert math.hypot(vel[0], vel[1]) <= p.max_speed_xy * 1.05
    assert max(max(abs(r), abs(q)) for _, r, q in log) <= p.max_tilt + 1e-9
    assert max(math.tan(q) * GRAVITY for _, _, q in log) <= p.max_accel_xy * 1.01


def test_lateral_acceleration_rolls_right_side_down_for_negative_y():
    _, _, _, log = fly(FlightSetpoint(velocity=np.array([0, -1.0, 0])), seconds=0.3)
    assert log[-1][1] > 0.05  # FLU: positive roll lowers the right side -> accelerates towards -y


def test_position_hold_and_altitude_band():
    pos, vel, _, _ = fly(FlightSetpoint(position=np.array([1.0, -0.5, 1.5])), seconds=8.0)
    assert np.linalg.norm(pos - [1.0, -0.5, 1.5]) < 0.1
    pos, _, _, _ = fly(FlightSetpoint(velocity=np.array([0, 0, 1.0])), seconds=6.0)
    assert pos[2] <= QuadrotorParams().altitude_max + 0.1


def test_disarmed_vehicle_does_not_move():
    pos, vel, _, _ = fly(FlightSetpoint(velocity=np.array([1.0, 0, 0]), armed=False), seconds=1.0)
    assert np.allclose(vel, 0) and np.allclose(pos, [0, 0, 1.5])


def test_yaw_rate_tracking():
    _, _, yaw, _ = fly(FlightSetpoint(velocity=np.zeros(3), yaw_rate=0.5), seconds=2.0)
    assert 0.85 < yaw < 1.0


def test_compiled_hypot_is_cpythons_bit_for_bit():
    """The controller's speed and acceleration limits use flight_controller.hypot, which must round as
    math.hypot does (numba's own math.hypot does not, for ~0.6 % of inputs), edge cases included."""
    from uav_sim.flight_controller import hypot

    rng = np.random.default_rng(0)
    for scale in (1e-3, 3.0, 1e3):
        for a, b in rng.normal(0.0, scale, (20_000, 2)):
            assert hypot(a, b) == math.hypot(a, b), (a, b)
    for a, b in ((0.0, 0.0), (-0.0, 3.0), (3.0, 4.0), (math.inf, 1.0), (1.0, -math.inf), (2.0, 1e-300)):
        assert hypot(a, b) == math.hypot(a, b)
    assert math.isnan(hypot(math.nan, 1.0))
