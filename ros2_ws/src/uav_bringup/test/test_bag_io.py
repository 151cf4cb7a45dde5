"""bag_io in process (no ROS graph): type hashes, splitting, sqlite3, crash repair at any cut point."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import yaml

from uav_bringup import bag_io

HERE = Path(__file__).resolve().parent
SRC = HERE.parents[1]


def _generated_hashes():
    """type -> RIHS01 hash from the rosidl-generated type descriptions (share/<pkg>/msg/*.json)."""
    out = {}
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        for pkg in bag_io.WORKSPACE_MSG_PACKAGES:
            for j in (Path(prefix) / 'share' / pkg / 'msg').glob('*.json'):
                h = json.loads(j.read_text())['type_hashes'][0]
                out[h['type_name']] = h['hash_string']
    return out


def test_workspace_types_hash_like_rosidl():
    hashes = _generated_hashes()
    if not hashes:
        pytest.skip('workspace not built (no generated type descriptions)')
    reg = bag_io.TypeRegistry()
    for name, expected in hashes.items():
        assert reg.definition(name)[1] == expected, name


def test_registry_from_source_tree_only(tmp_path):
    reg = bag_io.TypeRegistry(search_dirs=[SRC])
    msgdef, h = reg.definition('uav_interfaces/ScanDelta')
    assert h.startswith('RIHS01_') and 'float32[] delta' in msgdef and 'MSG: geometry_msgs/Pose2D' in msgdef
    with pytest.raises(KeyError):
        reg.definition('no_such_pkg/msg/Nothing')


def _scan_bytes(i: int) -> bytes:
    store = bag_io.default_registry().store
    LaserScan = store.types['sensor_msgs/msg/LaserScan']
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    import numpy as np

    msg = LaserScan(
        Header(Time(i, 0), 'laser'),
        -3.14,
        3.14,
        0.0174,
        0.0,
        0.05,
        0.06,
        5.0,
        np.full(360, 1.0 + i * 0.01, np.float32),
        np.zeros(0, np.float32),
    )
    return bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/LaserScan'))


def _write(path, storage='mcap', n=200, **kw):
    w = bag_io.BagWriter(path, storage, **kw)
    w.add_topic('/scan', 'sensor_msgs/msg/LaserScan', [bag_io.make_qos('keep_last', 5, 'best_effort')])
    for i in range(n):
        w.write('/scan', 1_000_000_000_000 + i * 50_000_000, _scan_bytes(i))
    return w


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_split_and_read_back(tmp_path, storage):
    w = _write(tmp_path / 'b', storage, max_bag_size=100_000)
    w.close()
    m = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert len(m['relative_file_paths']) >= 3 and m['message_count'] == 200
    assert sum(f['message_count'] for f in m['files']) == 200
    with bag_io.BagReader(tmp_path / 'b') as r:
        got = list(r.messages())
        assert r.topics['/scan'].offered_qos[0].reliability.name == 'BEST_EFFORT'
    assert [ts for _, _, _, ts in got] == sorted(ts for _, _, _, ts in got)
    assert [d for _, _, d, _ in got] == [_scan_bytes(i) for i in range(200)]


def test_split_by_duration(tmp_path):
    w = _write(tmp_path / 'b', n=100, max_bag_duration=1.0)  # 5 s of messages
    w.close()
    assert len(w.files) == 5 and all(f.count == 20 for f in w.files)


def test_refuses_existing_bag(tmp_path):
    _write(tmp_path / 'b', n=1).close()
    with pytest.raises(FileExistsError):
        bag_io.BagWriter(tmp_path / 'b')


def test_repair_at_any_cut(tmp_path):
    """A crash can leave the last mcap cut anywhere: reindex keeps every complete chunk before the cut."""
    w = _write(tmp_path / 'src', n=120, flush_interval=0.0, chunk_size=20_000)
    w._file.f.flush()  # as a killed process leaves it: no summary, no footer
    data = (tmp_path / 'src' / 'src_0.mcap').read_bytes()
    meta = (tmp_path / 'src' / 'metadata.yaml').read_text()
    last = -1
    for cut in list(range(200, len(data), max(1, len(data) // 23))) + [len(data)]:
        bag = tmp_path / f'cut{cut}'
        bag.mkdir()
        (bag / f'cut{cut}_0.mcap').write_bytes(data[:cut])
        (bag / 'metadata.yaml').write_text(meta)
        assert bag_io.bag_state(bag) == 'recording'
        bag_io.reindex(bag, verbose=False)
        with bag_io.BagReader(bag, repair=False) as r:
            got = [d for _, _, d, _ in r.messages()]
        assert got == [_scan_bytes(i) for i in range(len(got))]
        assert len(got) >= last
        last = len(got)
    assert last == 120
    w.close()


def test_reindex_without_metadata(tmp_path):
    _write(tmp_path / 'b', 'sqlite3', n=30).close()
    os.remove(tmp_path / 'b' / 'metadata.yaml')
    assert bag_io.bag_state(tmp_path / 'b') == 'missing'
    with bag_io.BagReader(tmp_path / 'b') as r:  # repairs on open
        assert r.message_count == 30


def test_metadata_during_recording_matches_disk(tmp_path):
    w = _write(tmp_path / 'b', n=50, flush_interval=0.0)
    m = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert m['custom_data']['deltanav_state'] == 'recording' and m['message_count'] >= 49
    copy = tmp_path / 'copy'
    shutil.copytree(tmp_path / 'b', copy)
    w.close()
    bag_io.reindex(copy, verbose=False)
    assert bag_io.BagReader(copy, repair=False).message_count >= m['message_count']
