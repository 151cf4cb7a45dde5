"""record / replay end to end, with real processes: a publisher (LaserScan 20 Hz SensorDataQoS + ScanDelta),
`./deltanav run uav_bringup record ...`, `./deltanav run uav_bringup replay ...` and a subscriber.

Bags are checked with readers that are not ours: rosbags (decoding with the definitions stored in the bag)
and the mcap + mcap_ros2 libraries (and plain sqlite3 for .db3)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[3]
DELTANAV = str(ROOT / 'deltanav')
NODES = str(HERE / 'bag_test_nodes.py')
sys.path.insert(0, str(HERE))
from bag_test_nodes import expected_delta, expected_scan  # noqa: E402

RATE = 20.0
RECORD_S = 3.0


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(domain),
        RMW_IMPLEMENTATION='rmw_fastrtps_cpp',
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        DELTANAV_NO_SETUP='1',
        PYTHONUNBUFFERED='1',
    )
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


def wait_for(pred, timeout: float, what: str, proc=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f'process ended (rc {proc.returncode}) while waiting for {what}')
        time.sleep(0.1)
    raise AssertionError(f'timeout waiting for {what}')


class Procs:
    def __init__(self):
        self.procs = []

    def add(self, p):
        self.procs.append(p)
        return p

    def stop_all(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.fixture
def procs():
    ps = Procs()
    yield ps
    ps.stop_all()


def start_pub(procs: Procs, domain: int):
    p = procs.add(
        subprocess.Popen(
            [sys.executable, NODES, 'pub', '--rate', str(RATE)], env=ros_env(domain), stdout=subprocess.PIPE, text=True
        )
    )
    assert p.stdout.readline().strip() == 'ready'
    return p


def start_record(procs: Procs, domain: int, out: Path, *extra: str):
    log = out.parent / (out.name + '.record.log')
    f = open(log, 'w')
    p = procs.add(
        subprocess.Popen(
            [DELTANAV, 'run', 'uav_bringup', 'record', 'scan', 'scan_delta', '-o', str(out), *extra],
            env=ros_env(domain),
            stdout=f,
            stderr=subprocess.STDOUT,
        )
    )

    def subscribed():
        text = log.read_text()
        return 'recording /scan ' in text and 'recording /scan_delta ' in text

    wait_for(subscribed, 40, 'the recorder to subscribe', p)
    return p, log


def record_bag(procs, domain, out: Path, *extra, seconds=RECORD_S, stop='int'):
    start_pub(procs, domain)
    rec, log = start_record(procs, domain, out, *extra)
    time.sleep(seconds)
    if stop == 'kill':
        rec.kill()
        rec.wait(10)
        return log
    rec.send_signal(signal.SIGTERM if stop == 'term' else signal.SIGINT)
    assert rec.wait(30) == 0, log.read_text()
    return log


def meta(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


# ------------------------------------------------------------------------------- independent readers


def read_rosbags(bag: Path):
    """[(topic, ts, msg)] in bag order, decoded with the message definitions stored in the bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    out = []
    with Reader(bag) as r:
        for c in r.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        for c, ts, data in r.messages():
            out.append((c.topic, ts, store.deserialize_cdr(data, c.msgtype)))
    return out


def read_mcap_ros2(path: Path):
    """[(topic, log_time, msg)] decoded by mcap_ros2 from the schemas in the file, in log-time order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(ch.topic, msg.log_time, ros) for _, ch, msg, ros in reader.iter_decoded_messages(log_time_order=True)]


def check_scans(msgs):
    """msgs: [(topic, ts, msg)] -> the scan sequence numbers; checks contents, contiguity and the 20 Hz rate."""
    scans = [(ts, m) for t, ts, m in msgs if t == '/scan']
    deltas = [(ts, m) for t, ts, m in msgs if t == '/scan_delta']
    assert scans and deltas
    for ts, m in scans[:: max(1, len(scans) // 10)] + scans[-1:]:
        e = expected_scan(m.header.stamp.sec)
        assert m.header.frame_id == e['frame_id']
        assert m.range_max == pytest.approx(e['range_max']) and m.angle_min == pytest.approx(e['angle_min'])
        np.testing.assert_array_equal(np.asarray(m.ranges, np.float32), np.asarray(e['ranges'], np.float32))
    for ts, m in deltas[:: max(1, len(deltas) // 10)] + deltas[-1:]:
        e = expected_delta(m.header.stamp.sec)
        np.testing.assert_array_equal(np.asarray(m.delta, np.float32), np.asarray(e['delta'], np.float32))
        np.testing.assert_array_equal(np.asarray(m.ranges, np.float32), np.asarray(e['ranges'], np.float32))
        assert m.ego_motion.x == pytest.approx(e['ego_x']) and m.dt == pytest.approx(e['dt'])
    seq = [m.header.stamp.sec for _, m in scans]
    assert seq == list(range(seq[0], seq[0] + len(seq))), 'scans lost or reordered'
    stamps = [ts for ts, _ in scans]
    assert stamps == sorted(stamps)
    # these are receive times: under load a few scans arrive late and then in a burst (66 scans over 3.05 s once,
    # beside a training run), so the rate is read from the median interval; contiguity is checked above
    intervals = np.diff(np.asarray(stamps, dtype=np.int64)) / 1e9
    assert np.median(intervals) == pytest.approx(1.0 / RATE, rel=0.2), np.percentile(intervals, [5, 50, 95])
    span = (stamps[-1] - stamps[0]) / 1e9
    assert len(scans) == pytest.approx(RATE * span + 1, rel=0.25), (len(scans), span)
    return seq


# ------------------------------------------------------------------------------------------- tests


@pytest.fixture(scope='module')
def mcap_bag(tmp_path_factory):
    ps = Procs()
    out = tmp_path_factory.mktemp('bags') / 'scan_bag'
    try:
        log = record_bag(ps, 161, out)
        assert 'differs' not in log.read_text(), 'type hash of the .msg registry differs from rosidl\'s'
    finally:
        ps.stop_all()
    return out


def test_record_mcap_read_by_rosbags_and_mcap(mcap_bag):
    m = meta(mcap_bag)
    assert m['version'] == 9 and m['ros_distro'] == 'jazzy' and m['storage_identifier'] == 'mcap'
    assert m['custom_data']['deltanav_state'] == 'closed'
    topics = {t['topic_metadata']['name']: t for t in m['topics_with_message_count']}
    scan = topics['/scan']['topic_metadata']
    assert scan['type'] == 'sensor_msgs/msg/LaserScan'
    assert scan['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert topics['/scan_delta']['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    from rosbags.typesys import Stores, get_typestore

    assert scan['type_description_hash'] == get_typestore(Stores.ROS2_JAZZY).hash_rihs01('sensor_msgs/msg/LaserScan')
    assert topics['/scan_delta']['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    assert m['files'] and m['relative_file_paths'] == [f['path'] for f in m['files']]

    msgs = read_rosbags(mcap_bag)
    assert len(msgs) == m['message_count']
    seq = check_scans(msgs)
    assert len(seq) >= RATE * (RECORD_S - 0.5)
    assert len(seq) == topics['/scan']['message_count']

    mc = [x for f in m['relative_file_paths'] for x in read_mcap_ros2(mcap_bag / f)]
    assert len(mc) == len(msgs)
    assert check_scans(mc) == seq


def test_replay_rate_remap_clock(mcap_bag, procs, tmp_path):
    domain = 162
    bag = [(t, ts, m.header.stamp.sec) for t, ts, m in read_rosbags(mcap_bag)]
    scans = {i: ts for t, ts, i in bag if t == '/scan'}
    n_delta = sum(1 for t, _, _ in bag if t == '/scan_delta')
    span = (max(scans.values()) - min(scans.values())) / 1e9
    out = tmp_path / 'sub.jsonl'
    sub = procs.add(
        subprocess.Popen(
            [
                sys.executable,
                NODES,
                'sub',
                str(out),
                '--topic',
                '/scan_replayed:sensor_msgs/msg/LaserScan:be',
                '--topic',
                '/scan_delta:uav_interfaces/msg/ScanDelta:rel',
                '--topic',
                '/scan:sensor_msgs/msg/LaserScan:be',
                '--clock',
                '--use-sim-time',
                '--count',
                str(len(bag)),
                '--timeout',
                '60',
            ],
            env=ros_env(domain),
            stdout=subprocess.PIPE,
            text=True,
        )
    )
    assert sub.stdout.readline().strip() == 'ready'
    rep = subprocess.run(
        [
            DELTANAV,
            'run',
            'uav_bringup',
            'replay',
            str(mcap_bag),
            '--rate',
            '2.0',
            '--remap',
            '/scan:=/scan_replayed',
            '--clock',
            '100',
            '--wait-for-subscribers',
            '20',
        ],
        env=ros_env(domain),
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert rep.returncode == 0, rep.stderr
    sub.wait(15)
    recs = [json.loads(line) for line in out.read_text().splitlines()]
    got = [r for r in recs if r['topic'] == '/scan_replayed']
    assert not [r for r in recs if r['topic'] == '/scan'], 'remapped topic also published under its old name'
    assert len([r for r in recs if r['topic'] == '/scan_delta']) == n_delta  # reliable: all of them
    seq = [r['i'] for r in got]
    assert seq == sorted(seq) and len(set(seq)) == len(seq), 'order'
    assert len(got) >= 0.98 * len(scans)  # best effort on loopback
    played = got[-1]['mono'] - got[0]['mono']
    expected = (scans[seq[-1]] - scans[seq[0]]) / 1e9 / 2.0
    # receive times: a subscriber that stalls for a moment gets a backlog in a burst, which compresses the
    # received span, so the rate is read from the median interval and the span is held loosely
    recv = np.array([r['mono'] for r in got])
    recorded = np.array([scans[i] for i in seq]) / 1e9
    assert np.median(np.diff(recv) / np.diff(recorded)) == pytest.approx(1 / 2.0, rel=0.15)
    assert abs(played - expected) <= 0.35 * expected + 0.05, (played, expected, span)
    clocks = [r['clock'] for r in recs if r['topic'] == '/clock']
    assert len(clocks) >= 0.5 * 100 * expected
    assert clocks == sorted(clocks)
    # the clock runs over the bag's time line, which ends with its last message of any topic (often a scan_delta
    # a few ms after the last scan; a CI run failed when the bound was the last scan)
    stamps = [ts for _, ts, _ in bag]
    assert min(stamps) <= clocks[0] and clocks[-1] <= max(stamps) + 1
    # nodes with use_sim_time follow the bag time: `now` at receipt is the bag time the replay has reached at that
    # moment. A scan received on time has `now` ~ its recorded time; one a stalled subscriber gets late, in a
    # backlog, has `now` ahead of it by twice (rate 2) its lateness, read from its receive time against the
    # on-time majority.
    lag = (np.array([r['now'] for r in got]) / 1e9) - recorded
    lateness = (recv - recorded / 2.0) - np.median(recv - recorded / 2.0)
    assert np.median(np.abs(lag)) < 0.05, (np.median(np.abs(lag)), lag.max())
    assert np.abs(lag - 2.0 * lateness).max() < 0.1, np.abs(lag - 2.0 * lateness).max()


def test_record_sqlite3(procs, tmp_path):
    out = tmp_path / 'sq_bag'
    record_bag(procs, 163, out, '--storage', 'sqlite3', stop='term')  # SIGTERM closes cleanly too
    m = meta(out)
    assert m['storage_identifier'] == 'sqlite3' and m['relative_file_paths'] == ['sq_bag_0.db3']
    msgs = read_rosbags(out)
    assert len(msgs) == m['message_count']
    check_scans(msgs)
    conn = sqlite3.connect(out / 'sq_bag_0.db3')
    (n,) = conn.execute(
        "SELECT count(*) FROM messages JOIN topics ON topics.id = messages.topic_id WHERE topics.name = '/scan'"
    ).fetchone()
    (distro,) = conn.execute('SELECT ros_distro FROM schema').fetchone()
    conn.close()
    assert n == sum(1 for t, _, _ in msgs if t == '/scan') and distro == 'jazzy'


@pytest.mark.parametrize('split', [('--max-bag-size', '60000'), ('--max-bag-duration', '1')], ids=['size', 'duration'])
def test_split(procs, tmp_path, split):
    out = tmp_path / 'split_bag'
    record_bag(procs, 164 if split[0] == '--max-bag-size' else 165, out, *split)
    m = meta(out)
    files = m['relative_file_paths']
    assert len(files) >= 3, files
    assert sorted(p.name for p in out.glob('*.mcap')) == sorted(files)
    from mcap.reader import make_reader

    all_msgs, prev_end = [], 0
    for entry in m['files']:
        with open(out / entry['path'], 'rb') as f:
            summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics.message_count == entry['message_count']
        if split[0] == '--max-bag-size':
            assert (out / entry['path']).stat().st_size < 60000 + 20000
        msgs = read_mcap_ros2(out / entry['path'])
        assert len(msgs) == entry['message_count'] and msgs[0][1] >= prev_end
        prev_end = msgs[-1][1]
        all_msgs += msgs
    check_scans(all_msgs)
    assert len(read_rosbags(out)) == m['message_count'] == len(all_msgs)


def test_kill9_then_reindex(procs, tmp_path):
    out = tmp_path / 'crash_bag'
    t0 = time.monotonic()
    record_bag(procs, 166, out, seconds=RECORD_S, stop='kill')
    recorded_s = time.monotonic() - t0
    # before recovery: metadata.yaml exists (rewritten at every flush) and says the bag is unfinished
    m0 = meta(out)
    assert m0['custom_data']['deltanav_state'] == 'recording' and m0['message_count'] > 0
    # the mcap stream (no summary/footer yet) is readable up to the last complete chunk
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    n_stream = 0
    with open(out / 'crash_bag_0.mcap', 'rb') as f:
        try:
            for rec in StreamReader(f).records:
                n_stream += isinstance(rec, Message)
        except Exception:  # noqa: BLE001  the torn tail
            pass
    assert n_stream >= m0['message_count']
    # the documented recovery
    rc = subprocess.run(
        [DELTANAV, 'run', 'uav_bringup', 'record', '--reindex', str(out)],
        env=ros_env(166),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert rc.returncode == 0, rc.stderr
    m = meta(out)
    assert m['custom_data']['deltanav_state'] == 'closed' and m['message_count'] == n_stream
    msgs = read_rosbags(out)
    assert len(msgs) == m['message_count'] == len(read_mcap_ros2(out / 'crash_bag_0.mcap'))
    seq = check_scans(msgs)
    # at most ~1 s (the flush interval) is lost
    assert len(seq) >= RATE * (RECORD_S - 1.5), (len(seq), recorded_s)


def test_record_all_discovers_later_topics(procs, tmp_path):
    """-a started before any publisher: topics are picked up when they appear; /rosout is not recorded."""
    out = tmp_path / 'all_bag'
    log = tmp_path / 'all.log'
    with open(log, 'w') as f:
        rec = procs.add(
            subprocess.Popen(
                [DELTANAV, 'run', 'uav_bringup', 'record', '-a', '-o', str(out), '--ros-args', '-r', '__node:=rec_all'],
                env=ros_env(167),
                stdout=f,
                stderr=subprocess.STDOUT,
            )
        )
    wait_for(lambda: (out / 'metadata.yaml').exists(), 30, 'the bag to be created', rec)
    time.sleep(1.0)
    start_pub(procs, 167)
    wait_for(
        lambda: 'recording /scan_delta ' in log.read_text() and 'recording /scan ' in log.read_text(),
        40,
        'late topics to be discovered',
        rec,
    )
    time.sleep(2.0)
    rec.send_signal(signal.SIGINT)
    assert rec.wait(30) == 0, log.read_text()
    names = {t['topic_metadata']['name'] for t in meta(out)['topics_with_message_count']}
    assert {'/scan', '/scan_delta'} <= names and '/rosout' not in names and '/parameter_events' not in names
    check_scans(read_rosbags(out))
    assert '[record] ' in log.read_text()  # the progress line
