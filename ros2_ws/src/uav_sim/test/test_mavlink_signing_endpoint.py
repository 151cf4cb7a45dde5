"""MAVLink 2 signing on the sim's PX4-like endpoint over real loopback UDP, with pymavlink as the key holder and as
the attacker: what is refused is counted and changes nothing; the key holder flies; SETUP_SIGNING provisions a key
only when none is set or when signed with the current one; the signing timestamp goes on rising across a restart."""

import os
import socket
import stat
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from kinematic_sitl import KinematicSitl, free_udp_port, wait_for  # noqa: E402
from uav_common import mavlink_signing as ms  # noqa: E402
from uav_common.mavlink_signing import PX4_UNSIGNED_ALLOWED, MavlinkSigner  # noqa: E402
from uav_sim.px4_commander import NavMode  # noqa: E402

mavutil.set_dialect("common")
KEY = bytes(range(100, 132))
OTHER_KEY = bytes(range(1, 33))
ARM = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196


def write_key(path, key=KEY, mode=0o600):
    path.write_bytes(key)
    path.chmod(mode)
    return str(path)


def sim_signer(path, **kw):
    """The signer as SimRunner builds it for sim_node's mavlink_signing_key_file."""
    return MavlinkSigner(str(path), provisionable=True, unsigned_allowed=PX4_UNSIGNED_ALLOWED, **kw)


class Holder:
    """A ground station on the sim's remote port; signs with ``key`` when given (pymavlink's own signing)."""

    def __init__(self, port, key=None):
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        if key is not None:
            self.m.setup_signing(key, link_id=5)
        self.acks = []
        self.latest = {}

    def drain(self, seconds=0.0):
        end = time.monotonic() + seconds
        while True:
            msg = self.m.recv_match(blocking=False)
            if msg is None:
                if time.monotonic() >= end:
                    return
                time.sleep(0.005)
                continue
            self.latest[msg.get_type()] = msg
            if msg.get_type() == "COMMAND_ACK":
                self.acks.append(msg)

    def command(self, cmd, *params, timeout=2.0):
        n0 = len(self.acks)
        self.m.mav.command_long_send(1, 1, cmd, 0, *(list(params) + [0.0] * (7 - len(params))))
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.drain(0.02)
            for a in self.acks[n0:]:
                if a.command == cmd:
                    return a.result
        return None

    def close(self):
        self.m.close()


class Attacker:
    """Raw frames from a socket of its own: unsigned, signed with another key, or bytes captured earlier."""

    def __init__(self, sim_address):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.target = sim_address

    def send(self, frame):
        self.sock.sendto(frame, self.target)

    def heard(self, seconds=0.5):
        """Message types that came back to this socket within ``seconds``."""
        rx = mavlink2.MAVLink(None)
        rx.robust_parsing = True
        got = set()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            got |= {m.get_type() for m in rx.parse_buffer(data) or []}
        return got

    def close(self):
        self.sock.close()


def encoder(key=None, timestamp=None):
    """pymavlink frames from system 255, signed with ``key`` (None: unsigned)."""
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 6
        mav.signing.timestamp = ms.timestamp_from_unix(time.time()) if timestamp is None else timestamp
    return mav


def arm_frame(mav, arm=1.0):
    return mav.command_long_encode(1, 1, ARM, 0, arm, 0, 0, 0, 0, 0, 0).pack(mav)


@pytest.fixture
def signed_sitl(tmp_path):
    port = free_udp_port()
    signer = sim_signer(write_key(tmp_path / "uav.key"))
    sitl = KinematicSitl(local_port=0, remote_port=port, signing=signer).start()
    yield sitl, port
    sitl.stop()


def test_unsigned_wrongly_signed_and_replayed_commands_are_refused_and_change_nothing(signed_sitl):
    sitl, port = signed_sitl
    ep, c = sitl.endpoint, sitl.commander
    holder = Holder(port, KEY)
    attacker = Attacker(("127.0.0.1", ep.local_address[1]))
    try:
        hb = holder.m.wait_heartbeat(timeout=5.0)
        assert hb is not None and hb.get_signed(), "the sim's telemetry is signed with the key"
        mode0, setpoints0 = c.mode, c.counters["setpoints"]

        # unsigned: arm, a mode change, velocity setpoints (what an unauthenticated client would fly with)
        plain = encoder()
        attacker.send(arm_frame(plain))
        attacker.send(plain.set_mode_encode(1, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 6 << 16).pack(plain))
        for _ in range(5):
            attacker.send(
                plain.set_position_target_local_ned_encode(0, 1, 1, 1, 1479, 0, 0, 0, 2.0, 0, 0, 0, 0, 0, 0, 0).pack(
                    plain
                )
            )
        # signed with another key
        attacker.send(arm_frame(encoder(OTHER_KEY)))
        assert "COMMAND_ACK" not in attacker.heard(0.6), "a refused command gets no answer"
        assert wait_for(lambda: ep.stats["signing_unsigned"] >= 7 and ep.stats["signing_bad_signature"] >= 1, 3.0)
        assert not c.armed and c.mode == mode0 and c.counters["setpoints"] == setpoints0
        assert c.counters["arm_requests"] == 0 and ep.stats["commands"] == 0

        # the key holder arms; its frame is captured on the way
        signed = encoder(KEY)
        captured = arm_frame(signed)
        holder.m.write(captured)
        assert wait_for(lambda: c.armed, 3.0)
        assert holder.command(ARM, 0, FORCE) == mavlink2.MAV_RESULT_ACCEPTED and not c.armed

        # the captured arm frame, replayed from elsewhere and from the holder's own socket
        attacker.send(captured)
        holder.m.write(captured)
        assert wait_for(lambda: ep.stats["signing_replayed"] >= 2, 3.0)
        time.sleep(0.3)
        assert not c.armed and c.counters["arm_requests"] == 2
        assert ep.stats["signing_unsigned"] >= 7 and ep.stats["signing_bad_signature"] == 1
        assert sitl.endpoint.signing.counters["replayed"] == ep.stats["signing_replayed"]
        # the attacker never became a partner: the telemetry goes to the key holder only
        assert ep.peers == [ep.remote_address]
        # and the holder goes on: OFFBOARD with a signed setpoint stream, armed, flying
        end = time.monotonic() + 0.6
        while time.monotonic() < end:
            holder.m.mav.set_position_target_local_ned_send(0, 1, 1, 1, 1479, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0)
            holder.drain(0.05)
        assert holder.command(mavlink2.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mavlink2.MAV_RESULT_ACCEPTED
        assert holder.command(ARM, 1) == mavlink2.MAV_RESULT_ACCEPTED
        x0 = sitl.snapshot().position[0]
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            holder.m.mav.set_position_target_local_ned_send(0, 1, 1, 1, 1479, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0)
            holder.drain(0.05)
        assert c.mode == NavMode.OFFBOARD and sitl.snapshot().position[0] - x0 > 0.5
    finally:
        holder.close()
        attacker.close()


def test_setup_signing_installs_a_key_when_none_is_set_and_then_only_from_the_key_holder(tmp_path):
    path = tmp_path / "uav.key"
    port = free_udp_port()
    sitl = KinematicSitl(local_port=0, remote_port=port, signing=sim_signer(path)).start()
    ep = sitl.endpoint
    holder = Holder(port)
    attacker = Attacker(("127.0.0.1", ep.local_address[1]))
    try:
        hb = holder.m.wait_heartbeat(timeout=5.0)
        assert hb is not None and not hb.get_header().incompat_flags & mavlink2.MAVLINK_IFLAG_SIGNED
        assert holder.command(ARM, 1) == mavlink2.MAV_RESULT_ACCEPTED  # no key yet: unsigned works, as in PX4
        # not while armed
        holder.m.mav.setup_signing_send(1, 1, list(KEY), ms.timestamp_from_unix(time.time()))
        assert wait_for(lambda: ep.signing.counters["setup_signing_refused"] == 1, 3.0)
        assert not path.exists() and not ep.signing.active
        assert holder.command(ARM, 0, FORCE) == mavlink2.MAV_RESULT_ACCEPTED
        # disarmed, no key yet: a SETUP_SIGNING with a key installs it
        holder.m.mav.setup_signing_send(1, 1, list(KEY), ms.timestamp_from_unix(time.time()))
        assert wait_for(lambda: path.exists(), 3.0)
        assert path.read_bytes() == KEY and stat.S_IMODE(path.stat().st_mode) == 0o600
        assert ep.signing.active
        holder.m.setup_signing(KEY, link_id=5)
        assert holder.command(ARM, 1) == mavlink2.MAV_RESULT_ACCEPTED  # signed now
        assert holder.command(ARM, 0, FORCE) == mavlink2.MAV_RESULT_ACCEPTED
        holder.latest.pop("HEARTBEAT", None)
        holder.drain(1.5)  # heartbeats come at 1 Hz
        assert holder.latest["HEARTBEAT"].get_signed()

        # a stranger's key, unsigned or signed with another key: refused, the key stays
        stranger = encoder()
        attacker.send(stranger.setup_signing_encode(1, 1, list(OTHER_KEY), 0).pack(stranger))
        forger = encoder(OTHER_KEY)
        attacker.send(forger.setup_signing_encode(1, 1, list(OTHER_KEY), 0).pack(forger))
        assert wait_for(lambda: ep.stats["signing_unsigned"] >= 1 and ep.stats["signing_bad_signature"] >= 1, 3.0)
        assert path.read_bytes() == KEY and ep.signing.counters["unsigned"] >= 1

        # the key holder changes the key (signed with the current one), then turns signing off
        holder.m.mav.setup_signing_send(1, 1, list(OTHER_KEY), ms.timestamp_from_unix(time.time()))
        assert wait_for(lambda: path.read_bytes() == OTHER_KEY, 3.0)
        holder.m.setup_signing(OTHER_KEY, link_id=5)
        assert holder.command(ARM, 1) == mavlink2.MAV_RESULT_ACCEPTED
        assert holder.command(ARM, 0, FORCE) == mavlink2.MAV_RESULT_ACCEPTED
        holder.m.mav.setup_signing_send(1, 1, [0] * 32, 0)
        assert wait_for(lambda: not path.exists(), 3.0)
        assert not ep.signing.active
    finally:
        holder.close()
        attacker.close()
        sitl.stop()


def test_the_signing_timestamp_after_a_restart_is_above_the_last_one_sent(tmp_path):
    """Also with the clock an hour back at the restart: the stored bound carries the timestamp over."""
    path = write_key(tmp_path / "uav.key")
    port = free_udp_port()
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", port))
    listener.settimeout(0.2)

    def stamps(seconds):
        out = []
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                data, _ = listener.recvfrom(65535)
            except socket.timeout:
                continue
            ts = ms.frame_timestamp(data)
            assert ts is not None, "everything the sim sends is signed"
            out.append(ts)
        return out

    try:
        first = KinematicSitl(local_port=0, remote_port=port, signing=sim_signer(path)).start()
        before = stamps(1.0)
        first.stop()
        assert before and before == sorted(before)
        behind = time.time() - 3600.0
        second = KinematicSitl(
            local_port=0, remote_port=port, signing=sim_signer(path, clock=lambda: behind + time.monotonic())
        ).start()
        after = stamps(0.5)
        second.stop()
        assert after and min(after) > max(before)
    finally:
        listener.close()


def test_a_key_file_open_to_others_is_refused(tmp_path):
    path = write_key(tmp_path / "uav.key", mode=0o644)
    with pytest.raises(ValueError, match=r"mavlink_signing_key_file .*mode 0644"):
        MavlinkSigner(path, name="mavlink_signing_key_file", provisionable=True)


def test_both_links_of_the_sim_sign_with_one_key_and_share_the_replay_check(tmp_path):
    """SimRunner as sim_node builds it: the offboard link (link id 1) and the ground-station link (link id 0) sign
    with the key, and a frame accepted on one link is a replay on the other."""
    from uav_sim.sim_runner import RunnerConfig, SimRunner

    with pytest.raises(ValueError, match="mavlink_signing_key_file .*mode 0644"):
        RunnerConfig(mavlink_signing_key_file=write_key(tmp_path / "open.key", mode=0o644)).validate()
    offboard_remote, gcs_remote = free_udp_port(), free_udp_port()
    cfg = RunnerConfig(
        mavlink_local_port=free_udp_port(),
        mavlink_remote_port=offboard_remote,
        gcs_local_port=free_udp_port(),
        gcs_remote_port=gcs_remote,
        mavlink_signing_key_file=write_key(tmp_path / "uav.key"),
    )
    runner = SimRunner(cfg)
    listeners = []
    for port in (offboard_remote, gcs_remote):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", port))
        s.setblocking(False)
        listeners.append(s)
    (tmp_path / "peer").mkdir()
    peer = MavlinkSigner(write_key(tmp_path / "peer" / "uav.key"))  # the other end, same key
    try:
        link_ids = [set(), set()]
        end = time.monotonic() + 2.0
        while time.monotonic() < end and not all(link_ids):
            runner.poll_mavlink()
            runner.time += 0.05
            for ids, s in zip(link_ids, listeners):
                try:
                    while True:
                        frame = s.recv(65535)
                        assert peer.check(frame) is None, "signed with the key, timestamps rising"
                        ids.add(frame[-13])
                except BlockingIOError:
                    pass
            time.sleep(0.01)
        assert link_ids == [{1}, {0}]
        frame = arm_frame(encoder(KEY))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(frame, ("127.0.0.1", cfg.mavlink_local_port))
            s.sendto(frame, ("127.0.0.1", cfg.gcs_local_port))
            time.sleep(0.2)
        runner.poll_mavlink()
        assert runner.commander.armed  # the first copy
        assert runner.endpoint.stats["signing_replayed"] + runner.gcs.stats["signing_replayed"] == 1
        assert runner.signing.counters["replayed"] == 1
    finally:
        for s in listeners:
            s.close()
        runner.close()
