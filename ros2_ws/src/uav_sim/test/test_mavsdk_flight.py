"""A flight as a MAVSDK user writes it, against the simulator alone (SimRunner, no ROS) with the ground start:
read the telemetry, get and set parameters, arm, take off to MIS_TAKEOFF_ALT, go to a point, land, disarm."""

import math
import threading
import time

import pytest

mavsdk = pytest.importorskip("mavsdk")

from kinematic_sitl import free_udp_port, wait_for  # noqa: E402
from uav_sim.mavlink_endpoint import PX4_SITL_HOME  # noqa: E402
from uav_sim.sim_runner import RunnerConfig, SimRunner  # noqa: E402
from uav_sim.simulator import SimConfig  # noqa: E402
from uav_sim.world import WorldConfig  # noqa: E402

EARTH_RADIUS = 6378137.0


class RealtimeSim:
    """SimRunner ticking at its control rate on the wall clock, in a thread (as sim_node's realtime mode)."""

    def __init__(self, cfg: RunnerConfig):
        self.runner = SimRunner(cfg)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="realtime-sim", daemon=True)

    def _run(self):
        dt = self.runner.sim.dt
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                self.runner.tick()
            next_t += dt
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def position(self):
        """The true position (ENU), as the simulator has it."""
        with self._lock:
            return self.runner.sim.state.position.copy()

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.runner.close()


def received(getter, field, timeout=5.0):
    """The latest value of a telemetry getter once ``field`` holds a number (MAVSDK reports NaN until then)."""
    assert wait_for(lambda: math.isfinite(getattr(getter(), field)), timeout), f"no {field} within {timeout} s"
    return getter()


def test_mavsdk_take_off_go_to_and_land_from_the_ground():
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.param import Param
    from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

    port = free_udp_port()
    cfg = RunnerConfig(
        sim=SimConfig(world=WorldConfig(obstacle_fraction=0.0, num_dynamic_obstacles=0), ground_start=True),
        max_episode_steps=100_000,
        mavlink_local_port=free_udp_port(),
        mavlink_remote_port=port,
        gcs_link=False,
    )
    drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    with RealtimeSim(cfg) as sim:
        try:
            drone.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = drone.first_autopilot(8.0)
            assert system is not None and system.is_connected()
            action, param, telemetry = Action(system), Param(system), Telemetry(system)

            # what a user reads first: position, attitude, battery, home, flight mode; on the ground, disarmed
            home = received(telemetry.home, "latitude_deg")
            assert (home.latitude_deg, home.longitude_deg) == pytest.approx(PX4_SITL_HOME[:2], abs=1e-6)
            assert home.absolute_altitude_m == pytest.approx(PX4_SITL_HOME[2], abs=0.01)
            pos = received(telemetry.position, "relative_altitude_m")
            assert pos.relative_altitude_m == pytest.approx(0.0, abs=0.01)
            assert (pos.latitude_deg, pos.longitude_deg) == pytest.approx((home.latitude_deg, home.longitude_deg))
            att = received(telemetry.attitude_euler, "yaw_deg")
            assert att.roll_deg == pytest.approx(0.0, abs=0.1) and att.pitch_deg == pytest.approx(0.0, abs=0.1)
            assert att.yaw_deg == pytest.approx(90.0, abs=0.5)  # the sim starts facing +x, east
            assert received(telemetry.battery, "remaining_percent").remaining_percent == pytest.approx(100.0, abs=1.0)
            assert telemetry.flight_mode() == FlightMode.POSCTL
            assert not telemetry.armed() and telemetry.landed_state() == LandedState.ON_GROUND

            # parameters under PX4's names
            assert param.get_param_float("COM_OF_LOSS_T") == pytest.approx(1.0)
            param.set_param_float("COM_OF_LOSS_T", 0.5)
            assert param.get_param_float("COM_OF_LOSS_T") == pytest.approx(0.5)
            assert sim.runner.commander.params.COM_OF_LOSS_T == pytest.approx(0.5)
            action.set_takeoff_altitude(3.0)  # MAVSDK writes MIS_TAKEOFF_ALT
            assert param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(3.0)
            assert action.get_takeoff_altitude() == pytest.approx(3.0)

            # arm, take off to MIS_TAKEOFF_ALT: AUTO.TAKEOFF, then Hold
            action.arm()
            assert wait_for(telemetry.armed, 3.0)
            action.takeoff()
            assert wait_for(lambda: telemetry.flight_mode() == FlightMode.TAKEOFF, 3.0)
            assert wait_for(lambda: telemetry.landed_state() == LandedState.TAKING_OFF, 5.0)
            assert wait_for(lambda: telemetry.flight_mode() == FlightMode.HOLD, 15.0)
            assert telemetry.position().relative_altitude_m == pytest.approx(3.0, abs=0.15)
            # the mode comes in a HEARTBEAT, the landed state in an EXTENDED_SYS_STATE (5 Hz): either may come first
            assert wait_for(lambda: telemetry.landed_state() == LandedState.IN_AIR, 2.0) and telemetry.in_air()
            assert sim.position()[2] == pytest.approx(3.0, abs=0.15)

            # go to a point 4 m east and 1 m north, 0.5 m higher
            lat = home.latitude_deg + math.degrees(1.0 / EARTH_RADIUS)
            lon = home.longitude_deg + math.degrees(4.0 / (EARTH_RADIUS * math.cos(math.radians(home.latitude_deg))))
            start = sim.position()
            action.goto_location(lat, lon, home.absolute_altitude_m + 3.5, 45.0)  # facing north-east
            assert wait_for(lambda: abs(sim.position()[0] - start[0] - 4.0) < 0.15, 15.0)
            time.sleep(1.0)
            here = sim.position()
            assert here.tolist() == pytest.approx([start[0] + 4.0, start[1] + 1.0, 3.5], abs=0.15)
            assert telemetry.flight_mode() == FlightMode.HOLD
            assert telemetry.attitude_euler().yaw_deg == pytest.approx(45.0, abs=2.0)

            # land: AUTO.LAND, touch-down, disarmed after COM_DISARM_LAND
            action.land()
            assert wait_for(lambda: telemetry.flight_mode() == FlightMode.LAND, 3.0)
            assert wait_for(lambda: telemetry.landed_state() == LandedState.LANDING, 3.0)
            assert wait_for(lambda: not telemetry.armed(), 20.0)
            assert telemetry.landed_state() == LandedState.ON_GROUND and not telemetry.in_air()
            assert sim.position()[2] == pytest.approx(0.0, abs=1e-9)
            assert sim.position()[:2].tolist() == pytest.approx(here[:2].tolist(), abs=0.2)
            assert sim.runner.commander.counters["auto_disarm_land"] == 1
        finally:
            drone.destroy()
