"""MAVSDK (the mavsdk 4.x wheel, native library) flies the emulated PX4 in OFFBOARD velocity mode."""

import time

import pytest

mavsdk = pytest.importorskip("mavsdk")

from kinematic_sitl import KinematicSitl, free_udp_port, wait_for  # noqa: E402


def test_mavsdk_arm_and_offboard_velocity():
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
    from mavsdk.plugins.telemetry import FlightMode, Telemetry

    port = free_udp_port()
    sitl = KinematicSitl(local_port=0, remote_port=port).start()
    drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        drone.add_any_connection(f"udpin://127.0.0.1:{port}")  # as MAVSDK's udpin://0.0.0.0:14540
        system = drone.first_autopilot(8.0)
        assert system is not None and system.is_connected()
        action, offboard, telemetry = Action(system), Offboard(system), Telemetry(system)
        action.arm()
        assert wait_for(telemetry.armed, 3.0)
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 90.0))
        offboard.start()
        assert wait_for(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 3.0)
        x0 = sitl.snapshot().position[0]
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 90.0))  # east 1 m/s, facing east
        time.sleep(2.0)
        st = sitl.snapshot()
        assert st.position[0] - x0 == pytest.approx(2.0, abs=0.5)  # ENU +x = NED east
        assert abs(st.yaw) < 0.1  # NED yaw 90 deg = ENU yaw 0
        pv = telemetry.position_velocity_ned()
        assert pv.velocity.east_m_s == pytest.approx(1.0, abs=0.15)
        offboard.stop()  # MAVSDK switches to Hold
        assert wait_for(lambda: telemetry.flight_mode() == FlightMode.HOLD, 3.0)
    finally:
        drone.destroy()
        sitl.stop()
