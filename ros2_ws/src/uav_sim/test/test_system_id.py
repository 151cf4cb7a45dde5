"""The sim's MAVLink system id: 1 by default, or PX4 SITL's 1 + instance (mavlink_system_id 0) on both links."""

import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from kinematic_sitl import free_udp_port  # noqa: E402
from uav_sim.sim_runner import RunnerConfig, SimRunner  # noqa: E402


def config(**kw) -> RunnerConfig:
    return RunnerConfig(mavlink_local_port=free_udp_port(), mavlink_remote_port=free_udp_port(), gcs_link=False, **kw)


def test_system_id_defaults_and_validation():
    assert RunnerConfig(mavlink_instance=3).system_id() == 1
    assert RunnerConfig(mavlink_instance=3, mavlink_system_id=0).system_id() == 4
    assert RunnerConfig(mavlink_instance=3, mavlink_system_id=42).system_id() == 42
    for bad in (-1, 256, 1.5):
        with pytest.raises(ValueError, match="mavlink_system_id"):
            RunnerConfig(mavlink_system_id=bad).validate()
    with pytest.raises(ValueError, match="more than 255"):
        RunnerConfig(mavlink_instance=255, mavlink_system_id=0).validate()


def test_px4_sitl_system_id_of_an_instance_is_the_one_heard_and_obeyed():
    cfg = config(mavlink_instance=2, mavlink_system_id=0)
    runner = SimRunner(cfg)
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{cfg.mavlink_remote_port}", source_system=255)
    try:

        def pump_until(pred, timeout=3.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                runner.tick()
                msg = m.recv_match(blocking=False)
                while msg is not None:
                    if pred(msg):
                        return msg
                    msg = m.recv_match(blocking=False)
                time.sleep(0.01)
            return None

        hb = pump_until(lambda msg: msg.get_type() == "HEARTBEAT")
        assert hb is not None and hb.get_srcSystem() == 3 and runner.endpoint.system_id == 3
        wrong = runner.endpoint.stats["wrong_target"]
        m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        pump_until(lambda msg: False, timeout=0.3)
        assert runner.endpoint.stats["wrong_target"] == wrong + 1 and not runner.commander.armed
        m.mav.command_long_send(3, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = pump_until(lambda msg: msg.get_type() == "COMMAND_ACK")
        assert ack is not None and ack.result == 0 and runner.commander.armed
    finally:
        m.close()
        runner.close()
