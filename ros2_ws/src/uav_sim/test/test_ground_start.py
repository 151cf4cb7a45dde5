"""The ground start: the simulator's vehicle starts landed, takes off to MIS_TAKEOFF_ALT, lands and disarms."""

import numpy as np
import pytest

from uav_sim.px4_commander import (
    MAV_LANDED_STATE_IN_AIR,
    MAV_LANDED_STATE_LANDING,
    MAV_LANDED_STATE_ON_GROUND,
    MAV_LANDED_STATE_TAKEOFF,
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    NavMode,
    Px4Commander,
)
from uav_sim.simulator import GROUND_Z, SimConfig, Simulator
from uav_sim.world import WorldConfig


@pytest.fixture
def flight():
    sim = Simulator(SimConfig(world=WorldConfig(obstacle_fraction=0.0, num_dynamic_obstacles=0), ground_start=True))
    sim.reset(np.random.default_rng(0))
    commander = Px4Commander(initial_mode=NavMode.POSCTL)
    commander.reset(sim.state)
    yield sim, commander
    sim.close()


def fly(sim, commander, seconds, until=None):
    """Step the simulator behind the commander for up to ``seconds`` (sim time), or until ``until()`` holds."""
    for _ in range(int(round(seconds / sim.dt))):
        sim.step(commander.update(sim.state.time, sim.state))
        if until is not None and until():
            return True
    return until is None


def test_default_start_is_on_the_stand():
    sim = Simulator(SimConfig())
    try:
        spec = sim.reset(np.random.default_rng(0))
        assert sim.state.position.tolist() == list(spec.start) and spec.start[2] == pytest.approx(1.5)
    finally:
        sim.close()


def test_take_off_hold_land_and_disarm(flight):
    sim, c = flight
    assert sim.state.position[2] == GROUND_Z and c.home[2] == GROUND_Z
    assert c.landed_state == MAV_LANDED_STATE_ON_GROUND
    assert c.handle_arm(True, sim.state.time) == MAV_RESULT_ACCEPTED
    assert c.landed and c.landed_state == MAV_LANDED_STATE_ON_GROUND  # armed on the ground: still landed
    fly(sim, c, 1.0)
    assert sim.state.position[2] == GROUND_Z  # POSCTL with centred sticks stays on the ground
    assert c.handle_takeoff(sim.state.time) == MAV_RESULT_ACCEPTED
    assert fly(sim, c, 2.0, until=lambda: not c.landed)  # as PX4's: on the ground until the land detector says not
    assert c.landed_state == MAV_LANDED_STATE_TAKEOFF
    assert fly(sim, c, 10.0, until=lambda: c.mode is NavMode.AUTO_LOITER)
    assert sim.state.position[2] == pytest.approx(GROUND_Z + c.params.MIS_TAKEOFF_ALT, abs=0.15)
    assert c.landed_state == MAV_LANDED_STATE_IN_AIR
    z = sim.state.position[2]
    fly(sim, c, 3.0)  # Hold keeps the altitude
    assert sim.state.position[2] == pytest.approx(z, abs=0.1)
    assert c.handle_land(sim.state.time) == MAV_RESULT_ACCEPTED
    fly(sim, c, 0.5)
    assert c.landed_state == MAV_LANDED_STATE_LANDING
    assert fly(sim, c, 15.0, until=lambda: c.landed)
    assert sim.state.position[2] == GROUND_Z and c.armed
    t_landed = sim.state.time
    assert fly(sim, c, 5.0, until=lambda: not c.armed)
    assert sim.state.time - t_landed == pytest.approx(c.params.COM_DISARM_LAND, abs=0.15)
    assert c.counters["auto_disarm_land"] == 1 and c.landed_state == MAV_LANDED_STATE_ON_GROUND


def test_armed_on_the_ground_disarms_after_com_disarm_prflt(flight):
    sim, c = flight
    c.handle_arm(True, sim.state.time)
    assert fly(sim, c, c.params.COM_DISARM_PRFLT + 1.0, until=lambda: not c.armed)
    assert c.counters["auto_disarm_preflight"] == 1


def test_reposition_flies_to_the_point_and_holds(flight):
    sim, c = flight
    assert c.handle_reposition(0.0, (5.0, 1.0, 2.0)) == MAV_RESULT_TEMPORARILY_REJECTED  # not in the air
    c.handle_arm(True, sim.state.time)
    c.handle_takeoff(sim.state.time)
    assert fly(sim, c, 10.0, until=lambda: c.mode is NavMode.AUTO_LOITER)
    x0, y0, _ = sim.state.position.tolist()
    assert c.handle_reposition(sim.state.time, (x0 + 4.0, y0 + 1.0, None), yaw=0.5) == MAV_RESULT_ACCEPTED
    fly(sim, c, 15.0)
    assert sim.state.position[:2] == pytest.approx([x0 + 4.0, y0 + 1.0], abs=0.1)
    assert sim.state.position[2] == pytest.approx(c.params.MIS_TAKEOFF_ALT, abs=0.15)
    assert sim.state.yaw == pytest.approx(0.5, abs=0.05)
    assert c.mode is NavMode.AUTO_LOITER


def test_rtl_returns_home_and_lands(flight):
    sim, c = flight
    c.params.RTL_RETURN_ALT = 4.0
    c.handle_arm(True, sim.state.time)
    c.handle_takeoff(sim.state.time)
    assert fly(sim, c, 10.0, until=lambda: c.mode is NavMode.AUTO_LOITER)
    x0, y0, _ = sim.state.position.tolist()
    c.handle_reposition(sim.state.time, (x0 + 3.0, y0, None))
    fly(sim, c, 10.0)
    assert c.handle_set_mode(NavMode.AUTO_RTL, sim.state.time) == MAV_RESULT_ACCEPTED
    peak = []
    assert fly(sim, c, 40.0, until=lambda: peak.append(sim.state.position[2]) or not c.armed)
    assert max(peak) == pytest.approx(4.0, abs=0.25)  # climbed to RTL_RETURN_ALT first
    assert sim.state.position.tolist() == pytest.approx([x0, y0, GROUND_Z], abs=0.35)
