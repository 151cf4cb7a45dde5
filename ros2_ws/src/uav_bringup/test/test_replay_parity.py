"""Replay parity (docs/bags.md), with real processes.

A short flight of the real fly graph (sim, bridge, delta, the baseline policy flying, plus a learned GRU-delta
policy listening on the side with its setpoints remapped away) is recorded with ``record``; then the bag's
*inputs* are replayed with ``replay`` into fresh ``delta_node`` / ``policy_node`` processes and their outputs
are compared, message by message matched by header stamp, with the recorded outputs:

* ``scan`` + ``mavros/local_position/odom`` -> a fresh delta_node reproduces the recorded ``scan_delta``;
* ``scan``/``scan_delta`` + odom + ``mavros/state`` + ``sim/goal`` + ``sim/episode_end`` -> fresh policy nodes
  (baseline, and a GRU-delta checkpoint) reproduce the recorded ``mavros/setpoint_velocity/cmd_vel``;
* ``./deltanav up replay --bag BAG`` (player + delta + policy, no sim) runs end to end;
* ``replay`` given a bad bag (missing, empty, truncated, foreign, no metadata, corrupt metadata) fails
  with one clear line and a non-zero exit, never a traceback.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[3]
DELTANAV = str(ROOT / 'deltanav')
sys.path.insert(0, str(ROOT / 'tests'))
from graph_helpers import Graph, interrupt, probe_node, ros_params, spin_until  # noqa: E402

RECORDED = [
    '/scan',
    '/scan_delta',
    '/mavros/local_position/odom',
    '/mavros/setpoint_velocity/cmd_vel',
    '/learned/cmd_vel',
    '/sim/goal',
    '/sim/episode',
    '/sim/episode_end',
    '/mavros/state',
    '/clock',
    '/agent/step',
    '/learned/step',
]
POLICY_INPUTS = ['/scan', '/mavros/local_position/odom', '/mavros/state', '/sim/goal', '/sim/episode_end']
FLY_S = 6.0  # of OFFBOARD flight recorded
WARMUP = 3  # first matched messages skipped: the fresh node has no previous scan / pose before the bag's start
# Wait up to 0.3 s (default 0.05) for the odometry of a scan's instant, live and on replay: on this shared,
# loaded machine odometry is often later than one control period, and the nearest-pose fallback is the one
# timing-dependent rule of both nodes (see docs/bags.md, "Replay parity").
WAIT = ['-p', 'max_wait:=0.3']
# Share of the recorded messages that must be matched by the probe. That the nodes themselves drop nothing is
# checked on their own counters (delta_node logs them at exit); what the probe misses was lost by the
# best-effort transport to it, since it spins in this (loaded) process: 0.65-0.99 seen on a 2-core machine.
COVERAGE = 0.5
MAX_POSE_AGE = 0.1  # delta_node's default: a scan with no odometry this close cannot be registered


def _env() -> dict:
    return dict(os.environ, DELTANAV_NO_SETUP='1', PYTHONUNBUFFERED='1')


def free_udp_ports(n: int = 2) -> list[int]:
    """Ports for the sim <-> bridge MAVLink link: not PX4's defaults, which other graphs on this machine use."""
    import socket

    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(('127.0.0.1', 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def read_bag(bag: Path, topic: str) -> list:
    """Decoded messages of ``topic`` from the bag, in recorded order."""
    from rclpy.serialization import deserialize_message

    from uav_bringup import bag_io
    from uav_bringup.record import import_message_class

    with bag_io.BagReader(bag, repair=False) as rd:
        if topic not in rd.topics:
            return []
        cls = import_message_class(rd.topics[topic].msgtype)
        return [deserialize_message(data, cls) for _t, _ty, data, _ts in rd.messages(topics=[topic])]


def make_checkpoint(path: Path) -> Path:
    """A GRU-delta checkpoint with seeded random weights (a recurrent, non-trivial policy for parity)."""
    import torch

    from ppo_gru_agent.checkpoint import save_checkpoint
    from ppo_gru_agent.model import ModelConfig, RecurrentActorCritic
    from ppo_gru_agent.normalizer import RunningNormalizer

    torch.manual_seed(6)
    m = RecurrentActorCritic(ModelConfig(obs_dim=729))
    with torch.no_grad():
        m.actor_mean.weight.mul_(100.0)  # initialised with gain 0.01: scale to actions that span [-1, 1]
    save_checkpoint(
        path,
        m,
        RunningNormalizer(729),
        {"variant": "gru_delta", "name": "parity_gru_delta", "policy_env_kwargs": {"delta_lidar": True}},
    )
    return path


LEARNED_REMAPS = [
    '-r',
    '__node:=learned_policy',
    '-r',
    'mavros/setpoint_velocity/cmd_vel:=learned/cmd_vel',
    '-r',
    'agent/step:=learned/step',
    '-r',
    'mavros/set_mode:=learned/set_mode',
    '-r',
    'mavros/cmd/arming:=learned/arming',
]


@pytest.fixture(scope='module')
def flight(tmp_path_factory):
    """Record a short flight of the real graph. Returns (bag, checkpoint, logs dir)."""
    from mavros_msgs.msg import State
    from rclpy.qos import DurabilityPolicy, QoSProfile

    d = tmp_path_factory.mktemp('flight')
    ckpt = make_checkpoint(d / 'parity.safetensors')
    bag = d / 'bag'
    with Graph(d / 'logs') as g:
        rec = g.start('record', 'uav_bringup', 'record', *RECORDED, '-o', str(bag), '--progress-interval', '0')
        sim_port, bridge_port = free_udp_ports()
        g.start_sim(*ros_params(seed=7, layout=2, mavlink_local_port=sim_port, mavlink_remote_port=bridge_port))
        g.start_bridge('-p', f'fcu_url:=udp://:{bridge_port}@127.0.0.1:{sim_port}')
        g.start('delta', 'lidar_delta', 'delta_node', '--ros-args', *WAIT)
        g.start('policy', 'ppo_gru_agent', 'policy_node', '--ros-args', '-p', 'policy:=baseline', *WAIT)
        g.start(
            'learned', 'ppo_gru_agent', 'policy_node', '--ros-args', '-p', f'policy:={ckpt}', *WAIT, *LEARNED_REMAPS
        )
        with probe_node('parity_probe') as node:
            states = []
            node.create_subscription(
                State, 'mavros/state', states.append, QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            )
            ok = spin_until(node, lambda: states and states[-1].mode == 'OFFBOARD' and states[-1].armed, 90)
            assert ok, 'no OFFBOARD+armed:\n' + g.log('policy')[-2000:] + g.log('bridge')[-2000:]
            spin_until(node, lambda: False, FLY_S)
        interrupt(rec, 15.0)  # close the bag before the graph goes
        assert rec.returncode == 0, g.log('record')[-2000:]
    return bag, ckpt, d / 'logs'


class Probe:
    """Collects outputs of the nodes under test, keyed by header stamp (ns)."""

    def __init__(self, node, topics: dict):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)  # deep: no loss while we spin

        self.got = {name: {} for name in topics}
        for name, (cls, topic) in topics.items():
            node.create_subscription(
                cls, topic, lambda m, n=name: self.got[n].setdefault(stamp_ns(m.header.stamp), m), qos
            )


def match(recorded: list, replayed: dict) -> tuple[list, list]:
    """(pairs (rec, rep) matched by stamp, recorded stamps missing from the replay)."""
    pairs, missing = [], []
    for m in recorded:
        s = stamp_ns(m.header.stamp)
        (pairs.append((m, replayed[s])) if s in replayed else missing.append(s))
    return pairs, missing


@pytest.fixture(scope='module', params=[1.0, 3.0], ids=['rate1', 'rate3'])
def replayed(flight, request):
    """Replay the flight's inputs into a fresh delta node and fresh policy nodes; collect their outputs.
    At the recorded pace and three times faster: the outputs must depend on the stamped inputs only."""
    from geometry_msgs.msg import TwistStamped
    from uav_interfaces.msg import ScanDelta

    bag, ckpt, logs = flight
    rate = request.param
    logs = logs / f'replay_rate{rate:g}'
    with Graph(logs) as g:
        g.start('delta', 'lidar_delta', 'delta_node', '--ros-args', '-p', 'use_sim_time:=true', *WAIT)
        g.start(
            'policy',
            'ppo_gru_agent',
            'policy_node',
            '--ros-args',
            '-p',
            'policy:=baseline',
            '-p',
            'use_sim_time:=true',
            *WAIT,
        )
        # the learned policy reads the *recorded* scan_delta (replayed on /rec/scan_delta), so its parity does
        # not depend on the delta node's
        g.start(
            'learned',
            'ppo_gru_agent',
            'policy_node',
            '--ros-args',
            '-p',
            f'policy:={ckpt}',
            '-p',
            'use_sim_time:=true',
            *WAIT,
            *LEARNED_REMAPS,
            '-r',
            'scan_delta:=/rec/scan_delta',
        )
        with probe_node('parity_probe') as node:
            probe = Probe(
                node,
                {
                    'scan_delta': (ScanDelta, 'scan_delta'),
                    'cmd_vel': (TwistStamped, 'mavros/setpoint_velocity/cmd_vel'),
                    'learned': (TwistStamped, 'learned/cmd_vel'),
                },
            )
            from uav_interfaces.msg import AgentStep

            for key, topic in (('learned_step', 'learned/step'), ('step', 'agent/step')):
                probe.got[key] = {}
                node.create_subscription(
                    AgentStep, topic, lambda m, k=key: probe.got[k].setdefault(stamp_ns(m.header.stamp), m), 1000
                )
            spin_until(node, lambda: False, 2.0)
            rp = g.start(
                'replay',
                'uav_bringup',
                'replay',
                str(bag),
                '--clock',
                '--wait-for-subscribers',
                '30',
                '--rate',
                str(rate),
                '--topics',
                *POLICY_INPUTS,
                '/scan_delta',
                '--remap',
                '/scan_delta:=/rec/scan_delta',
            )
            spin_until(node, lambda: rp.poll() is not None, 120)
            assert rp.returncode == 0, g.log('replay')[-3000:]
            spin_until(node, lambda: False, 1.0)
    import json

    (logs / 'replayed_steps.json').write_text(
        json.dumps(  # for the diagnosis of a failure
            {k: {str(t): list(m.observation[-9:]) for t, m in probe.got[k].items()} for k in ('step', 'learned_step')}
        )
    )
    return probe.got, logs


def exit_counters(log: str) -> dict:
    """The counters delta_node logs when it exits."""
    import ast

    lines = [ln for ln in log.splitlines() if 'counters at exit:' in ln]
    assert lines, 'delta_node logged no counters at exit:\n' + log[-2000:]
    return ast.literal_eval(lines[-1].split('counters at exit:', 1)[1].strip())


def unposed_scans(bag: Path) -> int:
    """Scans of the bag with no odometry stamped within MAX_POSE_AGE of them."""
    odom = np.array(sorted(stamp_ns(m.header.stamp) for m in read_bag(bag, '/mavros/local_position/odom')))
    n = 0
    for m in read_bag(bag, '/scan'):
        s = stamp_ns(m.header.stamp)
        i = np.searchsorted(odom, s)
        near = [abs(int(odom[j]) - s) for j in (i - 1, i) if 0 <= j < len(odom)]
        n += not near or min(near) > MAX_POSE_AGE * 1e9
    return n


def _close(a, b, tol=1e-5) -> bool:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return a.shape == b.shape and bool(np.all((a == b) | (np.abs(a - b) <= tol)))  # inf == inf


def _report(name, recorded, pairs, missing, bad):
    return (
        f'{name}: {len(recorded)} recorded, {len(pairs)} matched by stamp, {len(missing)} missing, '
        f'{len(bad)} differ; first differing stamps {bad[:5]}'
    )


@pytest.mark.slow
def test_replay_into_delta_node_reproduces_scan_delta(flight, replayed):
    got, logs = replayed
    last_odom = max(stamp_ns(m.header.stamp) for m in read_bag(flight[0], '/mavros/local_position/odom'))
    # a scan after the bag's last odometry was answered live with odometry the bag does not hold
    scans = {stamp_ns(m.header.stamp) for m in read_bag(flight[0], '/scan')}
    recorded = [
        m
        for m in read_bag(flight[0], '/scan_delta')
        if stamp_ns(m.header.stamp) < last_odom and stamp_ns(m.header.stamp) in scans
    ]
    assert len(recorded) > 50
    pairs, missing = match(recorded, got['scan_delta'])
    bad = [
        stamp_ns(a.header.stamp)
        for a, b in pairs[WARMUP:]
        if not (
            _close(a.ranges, b.ranges)
            and _close(a.delta, b.delta)
            and _close(
                [a.ego_motion.x, a.ego_motion.y, a.ego_motion.theta, a.dt],
                [b.ego_motion.x, b.ego_motion.y, b.ego_motion.theta, b.dt],
                1e-6,
            )
        )
    ]
    msg = _report('scan_delta', recorded, pairs, missing, bad)
    # Exact, except where an odometry message was lost on its way to one of the two delta nodes (best effort;
    # the recorder got it) or came later than max_wait: that node then used other poses than the other one.
    # Such an event touches the scan and the next one or two (dt / ego motion), then the streams are in step.
    live_log = (flight[2] / 'delta.log').read_text(errors='replace')
    order = {stamp_ns(a.header.stamp): i for i, (a, _) in enumerate(pairs)}
    runs = []
    for s in bad:
        if runs and order[s] - order[runs[-1][-1]] == 1:
            runs[-1].append(s)
        else:
            runs.append([s])
    if bad:
        sys.stderr.write(msg + '\n')
    assert len(bad) <= 0.05 * len(pairs) and all(len(r) <= 3 for r in runs), (
        msg
        + f'\nruns {runs}\nlive delta log:\n{live_log[-2000:]}\nreplayed:\n{(logs / "delta.log").read_text()[-2000:]}'
    )
    assert len(pairs) >= COVERAGE * len(recorded), msg
    # The replayed node dropped only the scans the bag holds no odometry for (the sim scans before the bridge
    # is connected), and registered every other one it was sent, but for a scan whose odometry was lost on the way
    # (best effort, as above: up to one in a hundred)
    log = (logs / 'delta.log').read_text()
    counters = exit_counters(log)
    unposed = unposed_scans(flight[0])
    lost = max(1, int(0.01 * len(recorded)))
    assert counters['dropped_no_pose'] <= unposed + lost, f'{unposed} scans without odometry in the bag\n{log[-2000:]}'
    assert counters['published'] + counters['dropped_no_pose'] == counters['scans'], log[-2000:]
    assert any(np.any(np.abs(np.nan_to_num(np.asarray(a.delta), posinf=0.0)) > 0.05) for a, _ in pairs), (
        'the flight produced no delta at all: a vacuous comparison'
    )


def answers(bag: Path, topic: str) -> list:
    """The recorded setpoints that answered a scan of the bag (keep-alive holds are stamped with the node's
    clock instead), up to the bag's last odometry (a later scan was answered with odometry the bag lacks)."""
    scans = {stamp_ns(m.header.stamp) for m in read_bag(bag, '/scan')}
    last_odom = max(stamp_ns(m.header.stamp) for m in read_bag(bag, '/mavros/local_position/odom'))
    return [
        m for m in read_bag(bag, topic) if stamp_ns(m.header.stamp) in scans and stamp_ns(m.header.stamp) < last_odom
    ]


def observation_mismatches(bag: Path, topic: str, replayed_steps: dict) -> tuple[list, int]:
    """Stamps where the observation the live node built (its recorded agent/step) differs from the one the
    replayed node built (an input lost, best effort, on its way to one of them), or where one node counted
    the vehicle as flying and the other did not: the ``mavros/state`` that took effect at that scan's stamp
    reached one of them only after the scan (the node does not wait for it; it waits for odometry only).
    (stamps, steps compared)"""
    live = {stamp_ns(m.header.stamp): m for m in read_bag(bag, topic)}
    both = [s for s in sorted(live) if s in replayed_steps]
    return [
        s
        for s in both
        if not _close(live[s].observation, replayed_steps[s].observation, 1e-6)
        or live[s].active != replayed_steps[s].active
    ], len(both)


def _check_setpoints(recorded, replayed, name, logs, upto: int | None = None, exclude=()):
    """Every recorded setpoint that answered a scan (stamped before ``upto``, not in ``exclude``) is
    reproduced."""
    recorded = [
        m
        for m in recorded
        if (upto is None or stamp_ns(m.header.stamp) < upto) and stamp_ns(m.header.stamp) not in set(exclude)
    ]
    pairs, missing = match(recorded, replayed)
    bad = [
        stamp_ns(a.header.stamp)
        for a, b in pairs[WARMUP:]
        if not _close(
            [a.twist.linear.x, a.twist.linear.y, a.twist.linear.z, a.twist.angular.z],
            [b.twist.linear.x, b.twist.linear.y, b.twist.linear.z, b.twist.angular.z],
            1e-5,
        )
    ]
    msg = _report(name, recorded, pairs, missing, bad)
    assert not bad, msg + '\n' + (logs / f'{name}.log').read_text()[-2000:]
    assert len(pairs) >= COVERAGE * len(recorded), msg
    moving = [a for a, _ in pairs if abs(a.twist.linear.x) + abs(a.twist.linear.y) > 0.1]
    assert len(moving) > 20, f'{name}: only {len(moving)} flying setpoints compared: a vacuous comparison'


@pytest.mark.slow
def test_replay_into_policy_node_reproduces_setpoints(flight, replayed):
    got, logs = replayed
    # stateless: a step whose observation differs (an input lost to one node) affects that step only
    differ, n = observation_mismatches(flight[0], '/agent/step', got['step'])
    assert n > 50 and len(differ) <= 0.1 * n, f'{len(differ)} of {n} observations differ'
    _check_setpoints(
        answers(flight[0], '/mavros/setpoint_velocity/cmd_vel'), got['cmd_vel'], 'policy', logs, exclude=differ
    )


@pytest.mark.slow
def test_replay_into_learned_gru_policy_reproduces_setpoints(flight, replayed):
    got, logs = replayed
    # A recurrent policy's answer depends on every earlier input it acted on: if only one of the live and the
    # replayed node acted on an input the bag holds (the other missed it, best effort under load), their memories
    # differ from there on. agent/step (reliable) says which inputs each node acted on. An input neither acted on
    # (held for want of odometry) leaves both memories as they were.
    inputs = sorted(stamp_ns(m.header.stamp) for m in read_bag(flight[0], '/scan_delta'))
    live_steps = {stamp_ns(m.header.stamp): m for m in read_bag(flight[0], '/learned/step')}
    replayed_steps = got['learned_step']
    lo, hi = min(live_steps), max(live_steps)
    lost = [s for s in inputs if lo < s < hi and (s in live_steps) != (s in replayed_steps)]
    # and the observations both built (agent/step holds them): equal unless an odometry message was lost to one
    # of them; the memories differ from the first unequal one on
    differ_obs, n = observation_mismatches(flight[0], '/learned/step', replayed_steps)
    assert n > 50 and len(differ_obs) <= 0.1 * n, f'{len(differ_obs)} of {n} observations differ'
    lost = sorted(lost + differ_obs)
    # Each node resets its memory at its first flying scan, so what happened before that cannot differ after it
    first_flying = min((t for t, m in live_steps.items() if m.active), default=None)
    assert first_flying is not None, 'the live learned node never flew'
    replayed_first = min((t for t, m in replayed_steps.items() if m.active), default=None)
    assert replayed_first is not None, (
        'the replayed learned node never flew:\n' + (logs / 'learned.log').read_text()[-2000:]
    )
    if replayed_first != first_flying:
        # the mavros/state that took effect then reached one of them only after that scan: their memories were
        # reset at different scans, so there is nothing to compare in this flight; the stateless policy test
        # above still compares every setpoint.
        pytest.skip(
            f'learned: the live and the replayed node started flying at different scans '
            f'({first_flying}, {replayed_first})'
        )
    # (and before it every setpoint is a hold, whatever the memory)
    lost = [s for s in lost if s >= first_flying]
    if lost and lost[0] == first_flying:
        pytest.skip(f'learned: the first flying scan ({first_flying}) was lost by, or different in, one node')
    if lost:
        sys.stderr.write(
            f'learned: {len(lost)} input(s) lost by, or different in, the live or the replayed node '
            f'after the first flying scan (first at {lost[0]}): comparing the setpoints before it\n'
        )
    _check_setpoints(
        answers(flight[0], '/learned/cmd_vel'), got['learned'], 'learned', logs, upto=lost[0] if lost else None
    )


# ------------------------------------------------------------------------------- bad bags given to replay


def _tiny_bag(path: Path, storage: str = 'mcap') -> Path:
    from uav_bringup import bag_io

    store = bag_io.default_registry().store
    String = store.types['std_msgs/msg/String']
    with bag_io.BagWriter(path, storage) as w:
        w.add_topic('/chatter', 'std_msgs/msg/String')
        for i in range(50):
            w.write(
                '/chatter',
                1_000_000_000 + i * 10_000_000,
                bytes(store.serialize_cdr(String(f'm{i}'), 'std_msgs/msg/String')),
            )
    return path


def _storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))


def _bad_missing(tmp):
    return tmp / 'no_such_bag'


def _bad_empty_file(tmp):
    (tmp / 'empty.mcap').write_bytes(b'')
    return tmp / 'empty.mcap'


def _bad_storage_file_given(tmp):
    return _storage_file(_tiny_bag(tmp / 'b'))


def _bad_foreign_file(tmp):
    (tmp / 'notes.txt').write_text('not a bag\n')
    return tmp / 'notes.txt'


def _bad_empty_dir(tmp):
    (tmp / 'd').mkdir()
    return tmp / 'd'


def _bad_dir_without_metadata(tmp):
    bag = _tiny_bag(tmp / 'b')
    (bag / 'metadata.yaml').unlink()
    return bag


def _bad_corrupt_metadata(tmp):
    bag = _tiny_bag(tmp / 'b')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: [oops\n\x00\x01')
    return bag


def _bad_metadata_wrong_shape(tmp):
    bag = _tiny_bag(tmp / 'b')
    (bag / 'metadata.yaml').write_text('just: a mapping\n')
    return bag


def _bad_truncated_storage(tmp):
    bag = _tiny_bag(tmp / 'b')
    f = _storage_file(bag)
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    return bag


def _bad_empty_storage(tmp):
    bag = _tiny_bag(tmp / 'b')
    _storage_file(bag).write_bytes(b'')
    return bag


def _bad_foreign_storage(tmp):
    bag = _tiny_bag(tmp / 'b')
    _storage_file(bag).write_bytes(b'\x89PNG\r\n\x1a\n' + os.urandom(4000))
    return bag


def _bad_truncated_sqlite(tmp):
    bag = _tiny_bag(tmp / 'b', 'sqlite3')
    f = _storage_file(bag)
    f.write_bytes(f.read_bytes()[:700])
    return bag


BAD_BAGS = {name[5:]: fn for name, fn in globals().items() if name.startswith('_bad_')}


@pytest.mark.parametrize('case', sorted(BAD_BAGS))
def test_replay_bad_bag_fails_with_one_clear_line(case, tmp_path):
    bag = BAD_BAGS[case](tmp_path)
    r = subprocess.run(
        [DELTANAV, 'run', 'uav_bringup', 'replay', str(bag), '--delay', '0'],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    out = (r.stdout + r.stderr).strip()
    assert r.returncode != 0, f'{case}: exit 0\n{out}'
    assert 'Traceback' not in out, f'{case}: traceback\n{out}'
    lines = [ln for ln in out.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith('replay: error: ')]
    assert len(errors) == 1 and str(bag.name) in errors[0], f'{case}: expected one "replay: error:" line\n{out}'


# --------------------------------------------------------------------------------- ./deltanav up replay


@pytest.mark.slow
def test_up_replay_profile_runs_end_to_end(flight, tmp_path):
    """``./deltanav up replay --bag BAG``: player + delta + policy, no sim; the nodes answer the replayed
    inputs (the baseline's setpoints equal the recorded ones) and the set ends with the bag, status 0."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node
    from uav_interfaces.msg import ScanDelta

    bag = flight[0]
    rclpy.init()
    node = Node('parity_probe_up')
    probe = Probe(
        node, {'scan_delta': (ScanDelta, 'scan_delta'), 'cmd_vel': (TwistStamped, 'mavros/setpoint_velocity/cmd_vel')}
    )
    up = subprocess.Popen(
        [
            DELTANAV,
            'up',
            'replay',
            '--bag',
            str(bag),
            '--policy',
            'baseline',
            '--use-sim-time',
            '--replay-args',
            '--rate 2 --wait-for-subscribers 30',
            '--quiet',
            '--set',
            'delta.max_wait=0.3',
            '--set',
            'policy.max_wait=0.3',
            '--log-dir',
            str(tmp_path / 'logs'),
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        spin_until(node, lambda: up.poll() is not None, 120)
        spin_until(node, lambda: False, 0.5)
    finally:
        if up.poll() is None:
            interrupt(up, 15.0)
        node.destroy_node()
        rclpy.shutdown()
    out = up.stdout.read()
    logs = '\n'.join(f'--- {p.name}\n' + p.read_text(errors='replace')[-1500:] for p in (tmp_path / 'logs').glob('*'))
    assert up.returncode == 0, out[-3000:] + logs
    assert len(probe.got['scan_delta']) > 100, logs
    recorded = answers(bag, '/mavros/setpoint_velocity/cmd_vel')
    pairs, _missing = match(recorded, probe.got['cmd_vel'])
    assert len(pairs) >= COVERAGE * len(recorded), logs
    same = [
        _close(
            [a.twist.linear.x, a.twist.linear.y, a.twist.angular.z],
            [b.twist.linear.x, b.twist.linear.y, b.twist.angular.z],
        )
        for a, b in pairs[WARMUP:]
    ]
    assert sum(same) >= 0.95 * len(same), f'{len(same) - sum(same)} of {len(same)} setpoints differ'
