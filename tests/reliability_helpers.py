"""Shared bits of the tests/test_reliability_*.py files: result notes for bench/reliability.md, UDP ports,
the UDP sockets a process group has bound, probe QoS, a supervised ``up fly`` and the nodes it started, and a
PX4 stand-in on the FCU end of a bridge's MAVLink link."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def note(test: str, kind: str, what: str, count: int, outcome: str, ok: bool = True, **extra) -> None:
    """One line of evidence for bench/reliability.md (``bench/reliability_table.py`` renders them). Written only
    when DELTANAV_RELIABILITY_JSONL names a file, so ordinary test runs leave the tree clean."""
    path = os.environ.get("DELTANAV_RELIABILITY_JSONL")
    if not path:
        return
    rec = dict(
        test=test,
        kind=kind,
        what=what,
        count=int(count),
        outcome=outcome,
        ok=bool(ok),
        time=time.strftime("%Y-%m-%dT%H:%M:%S"),
        **extra,
    )
    with open(path, "a") as f:
        f.write(json.dumps(rec, default=str) + "\n")


def start_up_fly(instance: int, logs: Path, console, *options: str) -> subprocess.Popen:
    """``./deltanav up fly`` with the baseline policy (seed 7, layout 2) in a session of its own, its output to
    the open file ``console``; ``options`` are further ``up`` options (``--restart on-failure``)."""
    return subprocess.Popen(
        [
            str(ROOT / "deltanav"),
            "up",
            "fly",
            "--policy",
            "baseline",
            "--seed",
            "7",
            "--layout",
            "2",
            "--instance",
            str(instance),
            *options,
            "--log-dir",
            str(logs),
            "--quiet",
        ],
        stdout=console,
        stderr=subprocess.STDOUT,
        env=dict(os.environ, DELTANAV_NO_SETUP="1"),
        start_new_session=True,
    )


def started_pids(console: str, label: str) -> list[int]:
    """The pids ``up`` reports for the starts of node ``label``, first start first."""
    return [int(p) for p in re.findall(rf"started {label} \(.*?\) pid (\d+)", console)]


def alive(pid: int) -> bool:
    """True for a live process (a zombie counts as dead)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


class FcuStandIn:
    """The FCU end of a bridge's link for tests without a simulator: real MAVLink 2 on loopback UDP, heartbeats as
    PX4's (OFFBOARD, armed) from any system id, and every message the bridge sends kept in ``got``."""

    def __init__(self, port: int, bridge_port: int):
        from pymavlink.dialects.v20 import common as mav

        self.mav = mav
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.peer = ("127.0.0.1", bridge_port)
        self.rx = mav.MAVLink(None)
        self.rx.robust_parsing = True
        self.got: list = []

    def heartbeat_bytes(self, sysid: int = 1) -> bytes:
        mav = self.mav
        packer = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
        base_mode = (
            mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
        )
        offboard = 6 << 16  # PX4 main mode 6 in the custom mode's third byte
        msg = mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base_mode, offboard, mav.MAV_STATE_ACTIVE, 3
        )
        return msg.pack(packer)

    def heartbeat(self, sysid: int = 1) -> None:
        self.send(self.heartbeat_bytes(sysid))

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.peer)

    def pump(self) -> None:
        """Parse whatever the bridge has sent since the last call."""
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            self.got += self.rx.parse_buffer(data) or []

    def of_type(self, name: str) -> list:
        return [m for m in self.got if m.get_type() == name]

    def close(self) -> None:
        self.sock.close()


def free_udp_ports(n: int) -> list[int]:
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def group_stats(pgid: int) -> dict[int, list[str]]:
    """pid -> the /proc/<pid>/stat fields after the command name (state, ppid, pgrp, ...) of every process in a
    process group."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            fields = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid:
            out[int(d)] = fields
    return out


def group_pids(pgid: int) -> list[int]:
    """Processes of a process group (./deltanav run starts the node in its own session)."""
    return list(group_stats(pgid))


def udp_binds(pids: list[int]) -> list[tuple[str, int]]:
    """(local address, port) of every IPv4/IPv6 UDP socket the processes hold (from /proc/net/udp*)."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    target = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    binds = []
    for table, v6 in (("/proc/net/udp", False), ("/proc/net/udp6", True)):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            if parts[9] not in inodes:
                continue
            hexaddr, hexport = parts[1].split(":")
            if v6:
                raw = bytes.fromhex(hexaddr)
                addr = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4)))
            else:
                addr = socket.inet_ntoa(bytes.fromhex(hexaddr)[::-1])
            binds.append((addr, int(hexport, 16)))
    return binds


def dds_port(port: int, domain: int) -> bool:
    """RTPS well-known ports of a domain (PB 7400, DG 250): discovery and user traffic, multicast and unicast."""
    base = 7400 + 250 * domain
    return base <= port < base + 250


def count_lines(text: str, needle: str) -> int:
    return sum(1 for line in text.splitlines() if needle in line)
