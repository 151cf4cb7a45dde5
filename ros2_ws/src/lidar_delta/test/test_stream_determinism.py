"""DeltaStream gives the same deltas for the same stamped inputs, whatever their arrival order (replay parity)."""

import math

import numpy as np

from lidar_delta.registration import ScanGeometry
from lidar_delta.stream import DeltaStream

G = ScanGeometry(360, -math.pi, 2 * math.pi / 360, 5.0)


def _inputs(n=12):
    scans = [(1.0 + 0.05 * k, np.full(360, 3.0 - 0.01 * k)) for k in range(n)]
    poses = [(1.0 + 0.05 * k + 0.004, 0.07 * k + 0.0028, 0.0) for k in range(n)]  # 4 ms after each scan
    return scans, poses


def _run(events, reset=None):
    s = DeltaStream(G)
    out = []
    for kind, wall, item in events:
        if kind == 'scan':
            s.submit_scan(wall, item[0], item[1], G.angle_min, G.angle_increment)
        elif kind == 'pose':
            t, x, y = item
            s.add_pose(t, x, y, 0.0, 0.0, 0.0, 1.0)
        else:
            s.reset_at(item)
        out += [r for r, _ in s.ready_results(wall) if r is not None]
    out += [r for r, _ in s.ready_results(1e9) if r is not None]
    return [(r.stamp, tuple(np.round(r.ego_motion, 12)), round(r.dt, 12), r.delta.tobytes()) for r in out], s


def test_arrival_order_does_not_matter():
    scans, poses = _inputs()
    early = [('pose', p[0] - 0.003, p) for p in poses] + [('scan', s[0], s) for s in scans]  # odometry first
    late = [('scan', s[0], s) for s in scans] + [('pose', p[0] + 0.02, p) for p in poses]  # odometry 20 ms late
    a, sa = _run(sorted(early, key=lambda e: e[1]))
    b, sb = _run(sorted(late, key=lambda e: e[1]))
    assert a == b and len(a) == len(scans)
    assert sa.counters['pose_timeouts'] == sb.counters['pose_timeouts'] == 0


def test_episode_reset_applies_by_stamp_not_by_arrival():
    scans, poses = _inputs()
    base = [('pose', p[0], p) for p in poses] + [('scan', s[0] + 0.001, s) for s in scans]
    t_reset = scans[6][0] - 0.01  # between scan 5 and scan 6
    before = sorted(base + [('reset', t_reset - 0.02, t_reset)], key=lambda e: e[1])
    after = sorted(base + [('reset', scans[6][0] + 0.002, t_reset)], key=lambda e: e[1])  # arrives after scan 6
    a, sa = _run(before)
    b, sb = _run(after)
    assert a == b and sa.counters['episode_resets'] == sb.counters['episode_resets'] == 1
    k6 = [r for r in a if abs(r[0] - scans[6][0]) < 1e-9][0]
    assert k6[2] == 0.0  # the first scan of the new episode: no delta across the reset
