"""MAVLink 2 message signing for one end of a link (docs/design.md section 10). Plain Python: no ROS, no pymavlink.

What it does, for the sim's MAVLink endpoint and the bridge's FCU link alike:

* The key file: 32 raw bytes, or 64 hexadecimal digits as text (white space around them ignored). A file that
  group or others may read or write (mode bits 0o077; 0600 is what is expected) is refused, as is an all-zero key,
  which MAVLink reserves for "signing off".
* Outgoing: :meth:`MavlinkSigner.attach` makes a pymavlink ``MAVLink`` object sign everything it sends (its own
  ``signing.secret_key`` / ``sign_outgoing`` / ``link_id`` / ``timestamp``), behind one lock so that two threads
  never sign with the same timestamp. The timestamp is in 10 us units since 2015-01-01 00:00 UTC, 48 bits. Each
  message gets ``max(previous + 1, wall clock)``, so it follows the clock and only runs ahead in bursts.
* The timestamp never goes back across restarts: ``<key file>.timestamp`` (decimal text, mode 0600) holds a bound
  that no timestamp sent so far reaches. Before a message would reach it, a bound 10 s further is written
  (atomically), so about one write every 10 s. At start the first timestamp is ``max(wall clock, stored bound)``,
  which is above everything sent before, even when the clock has gone back; it runs at most 10 s ahead of the
  clock, well inside the minute a peer gives a new stream.
* Incoming: :meth:`MavlinkSigner.check` takes the frame's bytes and gives the reason to drop it, or None. With a key
  active a frame must be signed with it (a few messages may be let in unsigned: ``unsigned_allowed``, PX4's list on
  the autopilot side) and carry a timestamp above the last one of its stream (link id, system, component); a stream
  not seen before is accepted when its timestamp is at most one minute behind this end's own. The signature is
  checked first, so a forged frame never moves a stream's timestamp. (pymavlink's own check stores the stream
  timestamp before it compares the signature, which would let a forged frame with a far-future timestamp block the
  real sender; so pymavlink's receive side is left with no key and this check runs on its frames.)
* Provisioning (:meth:`MavlinkSigner.setup_signing`, the SETUP_SIGNING message; the autopilot side only): with no key
  yet, a SETUP_SIGNING with a key installs it (the key file is written, mode 0600); once a key is active, only a
  SETUP_SIGNING that passed :meth:`check` (signed with the current key) changes or clears it; never while armed.

Refused frames are counted (:attr:`MavlinkSigner.counters`) and logged at most once per 5 s per reason.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import threading
import time
from typing import Callable, Iterable

KEY_LENGTH = 32
SIGNATURE_BLOCK_LENGTH = 13
"""link id (1 byte), timestamp (6 bytes, little-endian), signature (6 bytes)."""
MAVLINK2_MAGIC = 0xFD
IFLAG_SIGNED = 0x01
MAVLINK2_HEADER_LENGTH = 10
EPOCH_2015_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC in Unix seconds: where signing timestamps count from."""
TICKS_PER_SECOND = 100_000
"""Signing timestamps count 10 us units."""
MAX_TIMESTAMP = 2**48 - 1
NEW_STREAM_WINDOW_TICKS = 60 * TICKS_PER_SECOND
"""A stream not seen before is accepted when its timestamp is at most this much behind this end's own."""
TIMESTAMP_RESERVE_TICKS = 10 * TICKS_PER_SECOND
"""How far beyond the latest timestamp sent the stored bound is put: how often it is written, and how far ahead of
the clock the first timestamp after a restart may be."""
MAX_STREAMS = 64
"""Streams (link id, system, component) remembered; a signed frame of one more is refused."""
MSG_ID_HEARTBEAT = 0
MSG_ID_RADIO_STATUS = 109
PX4_UNSIGNED_ALLOWED = frozenset({MSG_ID_HEARTBEAT, MSG_ID_RADIO_STATUS})
"""What PX4 accepts unsigned with signing on, on a link that is not a traffic receiver."""
REFUSALS = ("unsigned", "bad_signature", "replayed")
"""The reasons :meth:`MavlinkSigner.check` gives (and the keys of its counters)."""
LOG_PERIOD_S = 5.0


def timestamp_from_unix(seconds: float) -> int:
    """Unix time (s) -> signing timestamp (10 us units since 2015-01-01 UTC); 0 before 2015."""
    return max(0, int((seconds - EPOCH_2015_UNIX_S) * TICKS_PER_SECOND))


def timestamp_file(key_file: str) -> str:
    """Where the timestamp bound of ``key_file`` is kept: next to it."""
    return key_file + ".timestamp"


def frame_timestamp(frame: bytes) -> int | None:
    """The signing timestamp of a signed MAVLink 2 frame, None for an unsigned one."""
    if len(frame) < MAVLINK2_HEADER_LENGTH + 2 + SIGNATURE_BLOCK_LENGTH or frame[0] != MAVLINK2_MAGIC:
        return None
    if not frame[2] & IFLAG_SIGNED:
        return None
    return int.from_bytes(frame[-12:-6], "little")


def _is_blank(key: bytes) -> bool:
    return not any(key)


def parse_key(data: bytes, where: str) -> bytes:
    """A key file's content -> the 32-byte key; ValueError naming ``where`` otherwise."""
    if len(data) == KEY_LENGTH:
        key = bytes(data)
    else:
        text = data.strip()
        try:
            key = bytes.fromhex(text.decode("ascii")) if len(text) == 2 * KEY_LENGTH else b""
        except (UnicodeDecodeError, ValueError):
            key = b""
        if len(key) != KEY_LENGTH:
            raise ValueError(
                f"{where}: expected {KEY_LENGTH} raw bytes or {2 * KEY_LENGTH} hexadecimal digits, "
                f"found {len(data)} bytes that are neither"
            )
    if _is_blank(key):
        raise ValueError(f"{where}: the key is all zeros, which MAVLink reserves for signing off")
    return key


def read_key_file(path: str, name: str) -> bytes:
    """The key in ``path``; a ValueError naming the parameter ``name`` when the file is missing, unreadable, open
    to group or others (mode & 0o077), or not a key."""
    where = f"{name} {path!r}"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except OSError as e:
        raise ValueError(f"{where}: {e.strerror}") from None
    if not os.path.isfile(path):
        raise ValueError(f"{where} is not a regular file")
    mode = st.st_mode & 0o777
    if mode & 0o077:
        raise ValueError(f"{where}: mode {mode:04o} lets other users at the key; expected 0600 (chmod 600 {path})")
    try:
        with open(path, "rb") as f:
            data = f.read(4 * KEY_LENGTH + 1)
    except OSError as e:
        raise ValueError(f"{where}: {e.strerror}") from None
    return parse_key(data, where)


def read_timestamp_bound(path: str, where: str) -> int:
    """The stored bound (0 when there is none yet); ValueError when the file is there but not a number."""
    try:
        with open(path, "rb") as f:
            text = f.read(64).strip()
    except FileNotFoundError:
        return 0
    except OSError as e:
        raise ValueError(f"{where}: {path}: {e.strerror}") from None
    if not text.isdigit() or int(text) > MAX_TIMESTAMP:
        raise ValueError(
            f"{where}: {path} holds {text[:20]!r}, not a signing timestamp; remove it only if the clock is right"
        )
    return int(text)


def write_private_file(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename) with mode 0600."""
    tmp = f"{path}.tmp{os.getpid()}"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        os.replace(tmp, path)
    except OSError:
        os.unlink(tmp)
        raise


def check_key_file(path: str, name: str, *, may_be_absent: bool) -> None:
    """Everything :class:`MavlinkSigner` would refuse at start, as a ValueError naming the parameter ``name``:
    a bad key file, a bad timestamp file, a folder where the timestamp (or a provisioned key) cannot be written."""
    where = f"{name} {path!r}"
    folder = os.path.dirname(os.path.abspath(path))
    if not (may_be_absent and not os.path.lexists(path)):
        read_key_file(path, name)
    elif not os.path.isdir(folder):
        raise ValueError(f"{where}: folder {folder} does not exist")
    read_timestamp_bound(timestamp_file(path), where)
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{where}: folder {folder} is not writable (the signing timestamp is kept there)")


class MavlinkSigner:
    """The signing state of one end: key, outgoing timestamp, incoming streams, counters. Thread-safe.

    :param key_file: the key file (see the module docstring).
    :param name: the parameter that named it, for error messages.
    :param provisionable: the key file may be absent (signing stays off until :meth:`setup_signing` installs a key)
        and SETUP_SIGNING is obeyed; the autopilot side. Otherwise the file must hold a key.
    :param unsigned_allowed: message ids accepted unsigned while signing is on.
    :param clock: Unix time in seconds (tests give one that goes back).
    """

    def __init__(
        self,
        key_file: str,
        *,
        name: str = "signing key file",
        provisionable: bool = False,
        unsigned_allowed: Iterable[int] = (),
        clock: Callable[[], float] = time.time,
        logger: logging.Logger | None = None,
    ):
        check_key_file(key_file, name, may_be_absent=provisionable)
        self.key_file = key_file
        self.name = name
        self.provisionable = provisionable
        self.unsigned_allowed = frozenset(int(i) for i in unsigned_allowed)
        self._clock = clock
        self._logger = logger or logging.getLogger("uav_common.mavlink_signing")
        self._lock = threading.Lock()
        self._key: bytes | None = read_key_file(key_file, name) if os.path.lexists(key_file) else None
        self._timestamp_path = timestamp_file(key_file)
        self._bound = read_timestamp_bound(self._timestamp_path, f"{name} {key_file!r}")
        self._next = max(self._bound, timestamp_from_unix(clock()))
        self._streams: dict[tuple[int, int, int], int] = {}
        self._last_log: dict[str, float] = {}
        self.counters: dict[str, int] = {reason: 0 for reason in REFUSALS}
        self.counters.update(
            signed_accepted=0, unsigned_allowed=0, setup_signing_refused=0, timestamp_writes=0, not_sent=0
        )
        if self._key is None:
            self._logger.warning(
                "MAVLink signing: no key in %s yet; messages are accepted unsigned until a SETUP_SIGNING installs one",
                key_file,
            )
        else:
            self._logger.info("MAVLink signing on (key %s); unsigned messages are refused", key_file)

    @property
    def active(self) -> bool:
        """A key is in use: outgoing messages are signed, incoming ones checked."""
        return self._key is not None

    @property
    def next_timestamp(self) -> int:
        """The lowest timestamp this end sends next; new incoming streams are measured against it."""
        return self._next

    # ------------------------------------------------------------------ outgoing

    def claim_timestamp(self, previous: int = 0) -> int:
        """The timestamp of the next outgoing message (above ``previous``, the link's last, and every timestamp
        handed out before), the stored bound moved on first when it would be reached."""
        with self._lock:
            ts = max(self._next, int(previous), timestamp_from_unix(self._clock()))
            if ts >= self._bound:
                self._store_bound(ts + TIMESTAMP_RESERVE_TICKS)
            self._next = ts + 1
            return ts

    def _store_bound(self, bound: int) -> None:
        write_private_file(self._timestamp_path, f"{bound}\n".encode())
        self._bound = bound
        self.counters["timestamp_writes"] += 1

    def attach(self, mav, link_id: int) -> None:
        """Make the pymavlink ``MAVLink`` object ``mav`` sign what it sends while a key is active (``mav.send`` is
        wrapped: every ``*_send`` goes through it). ``link_id`` (0-255) names this link in the signatures."""
        send_unsigned = mav.send
        signing = mav.signing
        lock = threading.Lock()

        def send(msg, force_mavlink1: bool = False) -> None:
            with lock:
                key = self._key
                if key is not None:
                    try:
                        timestamp = self.claim_timestamp(signing.timestamp)
                    except OSError as e:  # the bound cannot be stored: sending could reuse a timestamp later
                        self._refuse_send(e)
                        return
                    signing.secret_key = key
                    signing.link_id = int(link_id) & 0xFF
                    signing.sign_outgoing = True
                    signing.timestamp = timestamp
                else:
                    signing.sign_outgoing = False
                send_unsigned(msg, force_mavlink1=force_mavlink1)

        mav.send = send

    def _refuse_send(self, error: OSError) -> None:
        with self._lock:
            self.counters["not_sent"] += 1
            now = time.monotonic()
            due = now - self._last_log.get("not_sent", -LOG_PERIOD_S) >= LOG_PERIOD_S
            if due:
                self._last_log["not_sent"] = now
        if due:
            self._logger.error(
                "MAVLink signing: cannot store the timestamp in %s (%s): messages are not sent (%d so far)",
                self._timestamp_path,
                error.strerror or error,
                self.counters["not_sent"],
            )

    # ------------------------------------------------------------------ incoming

    def check(self, frame: bytes, origin: str = "") -> str | None:
        """Why the MAVLink frame ``frame`` (its bytes, signature block included) is refused (one of
        :data:`REFUSALS`), or None to accept it. Counts and logs the refusal."""
        key = self._key
        if key is None:
            return None
        frame = bytes(frame)
        v2 = len(frame) >= MAVLINK2_HEADER_LENGTH and frame[0] == MAVLINK2_MAGIC
        msg_id = int.from_bytes(frame[7:10], "little") if v2 else (frame[5] if len(frame) > 5 else -1)
        ts = frame_timestamp(frame)
        if ts is None:
            if msg_id in self.unsigned_allowed:
                with self._lock:
                    self.counters["unsigned_allowed"] += 1
                return None
            return self._refuse("unsigned", msg_id, frame, origin)
        expected = hashlib.sha256(key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(expected, frame[-6:]):
            return self._refuse("bad_signature", msg_id, frame, origin)
        stream = (frame[-13], frame[5], frame[6])
        with self._lock:
            last = self._streams.get(stream)
            if last is not None:
                fresh = ts > last
            else:
                fresh = ts + NEW_STREAM_WINDOW_TICKS >= self._next and len(self._streams) < MAX_STREAMS
            if fresh:
                self._streams[stream] = ts
                self._next = max(self._next, ts + 1)
                self.counters["signed_accepted"] += 1
        return None if fresh else self._refuse("replayed", msg_id, frame, origin)

    def _refuse(self, reason: str, msg_id: int, frame: bytes, origin: str) -> str:
        with self._lock:
            self.counters[reason] += 1
            now = time.monotonic()
            due = now - self._last_log.get(reason, -LOG_PERIOD_S) >= LOG_PERIOD_S
            if due:
                self._last_log[reason] = now
            counts = ", ".join(f"{r} {self.counters[r]}" for r in REFUSALS)
        if due:
            at = 5 if frame[:1] == bytes([MAVLINK2_MAGIC]) else 3  # where the system and component ids are
            sender = f"sys {frame[at]} comp {frame[at + 1]}" if len(frame) > at + 1 else "?"
            self._logger.warning(
                "MAVLink message %d from %s%s dropped: %s (signing on; dropped so far: %s)",
                msg_id,
                sender,
                f" at {origin}" if origin else "",
                reason.replace("_", " "),
                counts,
            )
        return reason

    # ------------------------------------------------------------------ provisioning (SETUP_SIGNING)

    def setup_signing(self, secret_key: bytes, initial_timestamp: int, *, armed: bool) -> tuple[bool, str]:
        """Obey a SETUP_SIGNING that reached this end (with a key active it passed :meth:`check`, so it is signed
        with that key). An all-zero key and timestamp turns signing off (the key file is removed); another key is
        installed (the key file written). Refused while ``armed``, and on an end that is not ``provisionable``.
        Returns (done, what happened)."""
        key = bytes(secret_key)
        initial_timestamp = int(initial_timestamp)
        reason = None
        if not self.provisionable:
            reason = "this end does not take keys over MAVLink"
        elif armed:
            reason = "the vehicle is armed"
        elif len(key) != KEY_LENGTH:
            reason = f"the key has {len(key)} bytes, not {KEY_LENGTH}"
        elif initial_timestamp > MAX_TIMESTAMP:
            reason = "the initial timestamp does not fit 48 bits"
        elif _is_blank(key) and initial_timestamp != 0:
            reason = "an all-zero key"
        if reason is not None:
            with self._lock:
                self.counters["setup_signing_refused"] += 1
            return False, f"SETUP_SIGNING refused: {reason}"
        if _is_blank(key):
            if self._key is None:
                return True, "SETUP_SIGNING: signing is already off"
            try:
                os.unlink(self.key_file)
            except FileNotFoundError:
                pass
            with self._lock:
                self._key = None
                self._streams.clear()
            return True, f"SETUP_SIGNING: signing off, key file {self.key_file} removed"
        write_private_file(self.key_file, key)
        with self._lock:
            rotated = self._key is not None
            self._key = key
            self._streams.clear()
            self._next = max(self._next, initial_timestamp)
        return True, f"SETUP_SIGNING: key {'changed' if rotated else 'installed'} ({self.key_file}); signing on"


__all__ = [
    "KEY_LENGTH",
    "MAX_TIMESTAMP",
    "MavlinkSigner",
    "PX4_UNSIGNED_ALLOWED",
    "REFUSALS",
    "TICKS_PER_SECOND",
    "check_key_file",
    "frame_timestamp",
    "parse_key",
    "read_key_file",
    "timestamp_file",
    "timestamp_from_unix",
]
