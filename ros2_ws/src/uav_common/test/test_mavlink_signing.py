"""The signing core on its own: key files, the timestamp across restarts, the check of incoming frames, and the
SETUP_SIGNING rules. Frames are built and signed by pymavlink, as the other end of a link would."""

import os
import stat

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from uav_common import mavlink_signing as ms  # noqa: E402
from uav_common.mavlink_signing import MavlinkSigner  # noqa: E402

KEY = bytes(range(1, 33))


def key_file(folder, key=KEY, mode=0o600, text=False):
    path = folder / "uav.key"
    path.write_bytes(key.hex().encode() + b"\n" if text else key)
    path.chmod(mode)
    return str(path)


class Capture:
    def __init__(self):
        self.frames = []

    def write(self, buf):
        self.frames.append(bytes(buf))


def sender(key=KEY, timestamp=None, link_id=0, system=255, component=190):
    """A pymavlink end that signs with ``key`` (None: unsigned) from ``timestamp`` (default: now)."""
    out = Capture()
    mav = mavlink2.MAVLink(out, srcSystem=system, srcComponent=component)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = ms.timestamp_from_unix(__import__("time").time()) if timestamp is None else timestamp
    return mav, out


def arm_frame(mav, out):
    mav.command_long_send(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    return out.frames[-1]


def test_key_file_formats_and_modes(tmp_path):
    assert ms.read_key_file(key_file(tmp_path), "k") == KEY
    assert ms.read_key_file(key_file(tmp_path, text=True), "k") == KEY
    assert ms.read_key_file(key_file(tmp_path, mode=0o400), "k") == KEY
    for mode in (0o644, 0o640, 0o604, 0o660):
        with pytest.raises(ValueError, match=f"k .*mode {mode:04o}.*expected 0600"):
            ms.read_key_file(key_file(tmp_path, mode=mode), "k")
    with pytest.raises(ValueError, match="32 raw bytes or 64 hexadecimal digits"):
        ms.read_key_file(key_file(tmp_path, key=KEY[:31]), "k")
    with pytest.raises(ValueError, match="all zeros"):
        ms.read_key_file(key_file(tmp_path, key=bytes(32)), "k")
    with pytest.raises(ValueError, match="no such file"):
        ms.read_key_file(str(tmp_path / "missing"), "k")
    with pytest.raises(ValueError, match="no such file"):
        MavlinkSigner(str(tmp_path / "missing"), name="k")
    # the autopilot side may start before a key is provisioned, in a folder it can write
    assert not MavlinkSigner(str(tmp_path / "missing"), name="k", provisionable=True).active
    with pytest.raises(ValueError, match="does not exist"):
        MavlinkSigner(str(tmp_path / "no" / "key"), name="k", provisionable=True)
    (tmp_path / "uav.key.timestamp").write_text("yesterday\n")
    with pytest.raises(ValueError, match="not a signing timestamp"):
        MavlinkSigner(key_file(tmp_path), name="k")


def test_outgoing_frames_are_signed_and_the_timestamp_never_goes_back_across_restarts(tmp_path):
    path = key_file(tmp_path)
    now = [1_700_000_000.0]
    first = MavlinkSigner(path, clock=lambda: now[0])
    out = Capture()
    mav = mavlink2.MAVLink(out, srcSystem=1, srcComponent=1)
    first.attach(mav, 3)
    for _ in range(5):
        mav.heartbeat_send(2, 12, 0, 0, 3)
    stamps = [ms.frame_timestamp(f) for f in out.frames]
    assert stamps == sorted(set(stamps)) and stamps[0] == ms.timestamp_from_unix(now[0])
    assert all(f[-13] == 3 for f in out.frames)  # the link id
    assert first.counters["timestamp_writes"] == 1  # one bound per 10 s, not one write per message
    assert stat.S_IMODE(os.stat(path + ".timestamp").st_mode) == 0o600
    (tmp_path / "peer").mkdir()
    receiver = MavlinkSigner(key_file(tmp_path / "peer"), clock=lambda: now[0])  # the other end, same key
    assert [receiver.check(f) for f in out.frames] == [None] * 5

    # a restart with the clock an hour back: the first timestamp is still above the last one sent
    now[0] -= 3600.0
    again = MavlinkSigner(path, clock=lambda: now[0])
    out2 = Capture()
    mav2 = mavlink2.MAVLink(out2, srcSystem=1, srcComponent=1)
    again.attach(mav2, 3)
    mav2.heartbeat_send(2, 12, 0, 0, 3)
    assert ms.frame_timestamp(out2.frames[0]) > stamps[-1]
    assert receiver.check(out2.frames[0]) is None  # the same stream goes on

    # the timestamp follows the clock when it moves on, and the bound moves ahead of it before it is reached
    now[0] += 7200.0
    mav2.heartbeat_send(2, 12, 0, 0, 3)
    assert ms.frame_timestamp(out2.frames[-1]) == ms.timestamp_from_unix(now[0])
    assert int(open(path + ".timestamp").read()) > ms.frame_timestamp(out2.frames[-1])


def test_check_refuses_unsigned_wrong_key_and_replayed_frames(tmp_path):
    signer = MavlinkSigner(key_file(tmp_path), unsigned_allowed=ms.PX4_UNSIGNED_ALLOWED)
    mav, out = sender()
    signed = arm_frame(mav, out)
    assert signer.check(signed) is None
    assert signer.check(signed) == "replayed"
    assert signer.check(arm_frame(*sender(key=None))) == "unsigned"
    assert signer.check(arm_frame(*sender(key=bytes(range(2, 34))))) == "bad_signature"
    tampered = bytearray(arm_frame(mav, out))
    tampered[14] ^= 0x01  # a payload byte (the CRC no longer matters: the signature covers it)
    assert signer.check(bytes(tampered)) == "bad_signature"
    assert signer.check(arm_frame(mav, out)) is None  # the holder's next message is fine
    # HEARTBEAT (and RADIO_STATUS) may come unsigned, as PX4 accepts them
    hb, hb_out = sender(key=None)
    hb.heartbeat_send(6, 8, 0, 0, 4)
    assert signer.check(hb_out.frames[-1]) is None
    assert signer.counters["unsigned"] == 1 and signer.counters["bad_signature"] == 2
    assert signer.counters["replayed"] == 1 and signer.counters["unsigned_allowed"] == 1
    # a stream first seen with a timestamp more than a minute old is a replay
    stale = arm_frame(*sender(timestamp=signer.next_timestamp - 61 * ms.TICKS_PER_SECOND, link_id=9))
    assert signer.check(stale) == "replayed"
    assert (
        signer.check(arm_frame(*sender(timestamp=signer.next_timestamp - 50 * ms.TICKS_PER_SECOND, link_id=8))) is None
    )
    # nothing is checked while no key is active
    assert MavlinkSigner(str(tmp_path / "other.key"), provisionable=True).check(arm_frame(*sender(key=None))) is None


def test_a_forged_frame_with_a_future_timestamp_does_not_block_the_real_sender(tmp_path):
    """pymavlink's own check moves the stream's timestamp before it compares the signature; this one does not."""
    signer = MavlinkSigner(key_file(tmp_path))
    mav, out = sender(link_id=2)
    assert signer.check(arm_frame(mav, out)) is None
    forger, forged_out = sender(key=bytes(range(3, 35)), timestamp=ms.MAX_TIMESTAMP - 10, link_id=2)
    assert signer.check(arm_frame(forger, forged_out)) == "bad_signature"
    assert signer.check(arm_frame(mav, out)) is None


def test_setup_signing_rules(tmp_path):
    path = str(tmp_path / "uav.key")
    signer = MavlinkSigner(path, provisionable=True)
    assert signer.setup_signing(KEY, 0, armed=True) == (False, "SETUP_SIGNING refused: the vehicle is armed")
    assert not os.path.exists(path)
    done, what = signer.setup_signing(KEY, ms.timestamp_from_unix(2_000_000_000), armed=False)
    assert done and "installed" in what and signer.active
    assert open(path, "rb").read() == KEY and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert signer.next_timestamp >= ms.timestamp_from_unix(2_000_000_000)  # the initial timestamp is a floor
    assert not signer.setup_signing(KEY[:31], 0, armed=False)[0]
    assert not signer.setup_signing(bytes(32), 5, armed=False)[0]  # an all-zero key that does not turn signing off
    assert signer.counters["setup_signing_refused"] == 3
    assert signer.setup_signing(bytes(range(5, 37)), 0, armed=False)[1].startswith("SETUP_SIGNING: key changed")
    assert MavlinkSigner(path).active  # a restart finds the new key
    assert signer.setup_signing(bytes(32), 0, armed=False)[0] and not signer.active and not os.path.exists(path)
    bridge_side = MavlinkSigner(key_file(tmp_path))
    assert bridge_side.setup_signing(KEY, 0, armed=False) == (
        False,
        "SETUP_SIGNING refused: this end does not take keys over MAVLink",
    )


def test_nothing_is_sent_when_the_timestamp_bound_cannot_be_stored(tmp_path, monkeypatch):
    signer = MavlinkSigner(key_file(tmp_path))
    out = Capture()
    mav = mavlink2.MAVLink(out, srcSystem=1, srcComponent=1)
    signer.attach(mav, 0)

    def full(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ms, "write_private_file", full)
    mav.heartbeat_send(2, 12, 0, 0, 3)
    assert out.frames == [] and signer.counters["not_sent"] == 1
