"""The bridge's FCU link with MAVLink 2 signing against the sim's endpoint (the kinematic SITL stand-in), over
real loopback UDP: both ends signing, the bridge connects, arms, switches to OFFBOARD and flies; an FCU that does
not sign, or signs with another key, is never believed."""

import time

import pytest

from offboard_bridge.fcu_link import FcuLink

ks = pytest.importorskip("kinematic_sitl")
from uav_common.mavlink_signing import PX4_UNSIGNED_ALLOWED, MavlinkSigner  # noqa: E402

KEY = bytes(range(7, 39))


def key_file(folder, key=KEY):
    folder.mkdir(exist_ok=True)
    path = folder / "uav.key"
    path.write_bytes(key)
    path.chmod(0o600)
    return str(path)


def sitl_with_key(path, port):
    signer = MavlinkSigner(path, provisionable=True, unsigned_allowed=PX4_UNSIGNED_ALLOWED)
    return ks.KinematicSitl(local_port=0, remote_port=port, signing=signer).start()


def test_bridge_link_arms_and_flies_through_the_signed_link(tmp_path):
    port = ks.free_udp_port()
    # each end keeps its own copy of the key (and its own timestamp file next to it)
    sitl = sitl_with_key(key_file(tmp_path / "fcu"), port)
    link = FcuLink(f"udp://:{port}@127.0.0.1:14557", signing_key_file=key_file(tmp_path / "bridge")).start()
    try:
        assert link.wait_connected(5.0)
        assert link.arming(True, timeout=2.0) == (True, 0)

        def stream(v, dur, until=None):
            end = time.monotonic() + dur
            while time.monotonic() < end and not (until and until()):
                link.send_velocity(v, 0.0)
                time.sleep(0.05)

        stream([0, 0, 0], 0.4)
        assert link.set_mode("OFFBOARD") is True
        stream([0, 0, 0], 3.0, until=lambda: link.state.mode == "OFFBOARD")  # the mode shows in the 1 Hz heartbeat
        assert link.state.mode == "OFFBOARD" and link.state.armed, (link.stats, sitl.endpoint.stats)
        x0 = sitl.snapshot().position[0]
        stream([1.0, 0, 0], 1.5)
        assert sitl.snapshot().position[0] - x0 > 0.8
        ep = sitl.endpoint
        refused = {k: v for k, v in ep.stats.items() if k.startswith("signing_")}
        assert refused == {"signing_unsigned": 0, "signing_bad_signature": 0, "signing_replayed": 0}, refused
        assert link.stats["signing_unsigned"] == link.stats["signing_bad_signature"] == 0
        assert link.stats["signing_replayed"] == 0
        assert link.signing.counters["signed_accepted"] > 20 and ep.signing.counters["signed_accepted"] > 20
    finally:
        link.close()
        sitl.stop()


def test_bridge_link_believes_no_unsigned_or_wrongly_signed_fcu(tmp_path):
    port = ks.free_udp_port()
    unsigned_sitl = ks.KinematicSitl(local_port=0, remote_port=port).start()
    link = FcuLink(f"udp://:{port}@127.0.0.1:14557", signing_key_file=key_file(tmp_path / "bridge")).start()
    try:
        assert not link.wait_connected(1.5)
        assert link.stats["signing_unsigned"] > 0 and link.stats["heartbeats"] == 0
    finally:
        link.close()
        unsigned_sitl.stop()

    port = ks.free_udp_port()
    other = sitl_with_key(key_file(tmp_path / "fcu", bytes(range(40, 72))), port)
    link = FcuLink(f"udp://:{port}@127.0.0.1:14557", signing_key_file=key_file(tmp_path / "bridge")).start()
    try:
        assert not link.wait_connected(1.5)
        assert link.arming(True, timeout=0.5) == (False, 4)  # no answer: the FCU refused it too
        assert link.stats["signing_bad_signature"] > 0 and link.stats["heartbeats"] == 0
        assert other.endpoint.stats["signing_bad_signature"] > 0 and not other.commander.armed
    finally:
        link.close()
        other.stop()
