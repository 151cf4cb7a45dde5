"""The sim's ground-station link, as PX4 SITL's: 18570+i streaming to 14550 on loopback, beside the offboard link.

A pymavlink listener on 14550 hears the sim_node process with no setup at all; the link can be moved or turned
off (parameters), two instances stream from their own ports, and the link answers commands and STATUSTEXT
like the offboard one (the same commander behind both)."""

import errno
import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from uav_sim.mavlink_endpoint import GCS_RATES_HZ, PX4_GCS_LOCAL_PORT, PX4_GCS_REMOTE_PORT, MavlinkEndpoint  # noqa: E402
from uav_sim.px4_commander import NavMode, Px4Commander, decode_custom_mode  # noqa: E402
from uav_sim.setpoints import VehicleState  # noqa: E402

mavutil.set_dialect("common")
ROOT = Path(__file__).resolve().parents[4]
INSTANCE = 31  # offboard 14611 -> 14571, ground station 18601 -> 14550: clear of the other tests' instances
PX4_STREAMS = {
    "HEARTBEAT",
    "SYS_STATUS",
    "ATTITUDE",
    "LOCAL_POSITION_NED",
    "GLOBAL_POSITION_INT",
    "HOME_POSITION",
    "BATTERY_STATUS",
    "EXTENDED_SYS_STATE",
}


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Listener:
    """A ground station's socket bound on ``port``, decoding with pymavlink and keeping each sender's address
    (several sims may stream to one port)."""

    def __init__(self, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(("127.0.0.1", port))
        except OSError as exc:
            self.sock.close()
            if exc.errno == errno.EADDRINUSE:
                pytest.skip(f"UDP {port} is taken on this machine (a ground station running?)")
            raise
        self.sock.settimeout(0.2)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)

    def collect(self, from_port: int, want: set[str], timeout: float) -> dict:
        """The latest message of each type that came from 127.0.0.1:from_port, until ``want`` are all in."""
        got: dict = {}
        end = time.monotonic() + timeout
        while time.monotonic() < end and not want <= set(got):
            try:
                data, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            if addr != ("127.0.0.1", from_port):
                continue
            for msg in self.mav.parse_buffer(data) or []:
                got[msg.get_type()] = msg
        return got

    def close(self):
        self.sock.close()


def start_sim(tmp_path: Path, name: str, *params: str) -> subprocess.Popen:
    log = open(tmp_path / f"{name}.log", "wb")
    args = ["--ros-args", "-r", f"__node:={name}"] + [a for p in params for a in ("-p", p)]
    return subprocess.Popen(
        [str(ROOT / "deltanav"), "run", "uav_sim", "sim_node", *args],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=dict(os.environ, DELTANAV_NO_SETUP="1"),
        start_new_session=True,
    )


def stop(*procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, 2)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, 9)
            p.wait(5)


def test_a_listener_on_14550_hears_the_sims_px4_heartbeats_without_setup(tmp_path):
    gcs = Listener(PX4_GCS_REMOTE_PORT)
    moved_port = free_udp_port()
    moved = Listener(moved_port)
    # instance 31 with every ground-station parameter at its default; instance 32 streams elsewhere; 33 has none
    sims = [
        start_sim(tmp_path, "sim_a", f"mavlink_instance:={INSTANCE}"),
        start_sim(tmp_path, "sim_b", f"mavlink_instance:={INSTANCE + 1}", f"mavlink_gcs_remote_port:={moved_port}"),
        start_sim(tmp_path, "sim_c", f"mavlink_instance:={INSTANCE + 2}", "mavlink_gcs:=false"),
    ]
    try:
        got = gcs.collect(PX4_GCS_LOCAL_PORT + INSTANCE, PX4_STREAMS, 60)
        logs = "\n".join((tmp_path / f"sim_{k}.log").read_text(errors="replace")[-800:] for k in "abc")
        assert PX4_STREAMS <= set(got), f"heard only {sorted(got)}\n{logs}"
        hb = got["HEARTBEAT"]
        assert (hb.type, hb.autopilot) == (mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4)
        assert hb.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert decode_custom_mode(hb.custom_mode) == NavMode.POSCTL.value[1:]  # the sim boots in POSCTL
        assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        assert got["BATTERY_STATUS"].battery_remaining == 100
        assert got["EXTENDED_SYS_STATE"].landed_state in (
            mavlink2.MAV_LANDED_STATE_ON_GROUND,
            mavlink2.MAV_LANDED_STATE_IN_AIR,
        )

        # the second sim streams from its own port to where it was told, not to 14550
        other = moved.collect(PX4_GCS_LOCAL_PORT + INSTANCE + 1, {"HEARTBEAT"}, 30)
        assert "HEARTBEAT" in other, (tmp_path / "sim_b.log").read_text(errors="replace")[-2000:]
        assert gcs.collect(PX4_GCS_LOCAL_PORT + INSTANCE + 1, {"HEARTBEAT"}, 2.0) == {}
        # the third has no ground-station link: its port is free, and 14550 hears nothing from it
        assert "ground station off" in (tmp_path / "sim_c.log").read_text(errors="replace")
        assert gcs.collect(PX4_GCS_LOCAL_PORT + INSTANCE + 2, {"HEARTBEAT"}, 1.0) == {}
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", PX4_GCS_LOCAL_PORT + INSTANCE + 2))
        assert all(p.poll() is None for p in sims)
    finally:
        stop(*sims)
        gcs.close()
        moved.close()


def test_gcs_link_rates_ports_and_shared_commander():
    """Both links serve one commander: a command on the ground-station link acts, and each link sends each
    STATUSTEXT once."""
    commander = Px4Commander(initial_mode=NavMode.POSCTL)
    gcs_port, off_port = free_udp_port(), free_udp_port()
    gcs = MavlinkEndpoint(commander, instance=INSTANCE + 3, link="gcs", remote_port=gcs_port)
    off = MavlinkEndpoint(commander, instance=INSTANCE + 3, local_port=0, remote_port=off_port)
    qgc = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255, source_component=190)
    api = mavutil.mavlink_connection(f"udpin:127.0.0.1:{off_port}", source_system=255, source_component=190)
    try:
        assert gcs.local_address == ("127.0.0.1", PX4_GCS_LOCAL_PORT + INSTANCE + 3)
        assert MavlinkEndpoint.__init__.__kwdefaults__["link"] == "offboard"
        assert GCS_RATES_HZ["HEARTBEAT"] == 1.0 and GCS_RATES_HZ["ATTITUDE"] == 15.0  # PX4's normal mode
        state = VehicleState(position=[1.5, 0.0, 1.5])
        commander.reset(state)
        t = 0.0
        texts = {"gcs": [], "off": []}
        acks = []

        def spin(seconds):
            nonlocal t
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                t += 0.01
                gcs.poll(t, state)
                off.poll(t, state)
                commander.update(t, state)
                for key, conn in (("gcs", qgc), ("off", api)):
                    while (m := conn.recv_match(blocking=False)) is not None:
                        if m.get_type() == "STATUSTEXT":
                            texts[key].append(m.text)
                        elif m.get_type() == "COMMAND_ACK" and key == "gcs":
                            acks.append(m)
                time.sleep(0.005)

        spin(0.2)
        qgc.mav.command_long_send(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        spin(0.5)
        assert acks and acks[-1].result == mavlink2.MAV_RESULT_ACCEPTED and commander.armed
        assert texts["gcs"].count("Armed by external command") == 1
        assert texts["off"].count("Armed by external command") == 1
    finally:
        for x in (gcs, off, qgc, api):
            x.close()
