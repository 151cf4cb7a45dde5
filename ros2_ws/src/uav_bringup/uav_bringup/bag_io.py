"""rosbag2 (format version 9) bag writing, reading and repair; plain Python, no rclpy.

What is written is what ``ros2 bag record`` of ROS 2 Jazzy writes:

* a bag is a directory ``<bag>/`` holding ``metadata.yaml`` and one or more storage files
  ``<bag>_0.mcap``, ``<bag>_1.mcap``, ... (or ``.db3`` for the sqlite3 storage), in split order;
* ``metadata.yaml`` has ``version: 9``, ``ros_distro: jazzy``, per topic the type, ``cdr``, the
  publishers' ``offered_qos_profiles`` (a YAML list with ``keep_last``/``reliable``/... names, the v9
  form) and the ``type_description_hash`` (RIHS01), and one ``files`` entry per storage file;
* mcap files use the ``ros2`` profile: a ``ros2msg`` schema holding the full message definition
  (dependencies included, so Foxglove and ``mcap_ros2`` decode our own types), a ``cdr`` channel per
  topic with ``offered_qos_profiles`` and ``topic_type_hash`` metadata, chunks with message indexes, a
  summary section and a ``rosbag2`` metadata record;
* sqlite3 files have the schema of rosbag2's sqlite3 plugin (schema version 4).

Message definitions and hashes come from the rosbags Jazzy typestore; types it does not know (our
``uav_interfaces`` and ``mavros_msgs``, any other package) are registered from their ``.msg`` files,
found under ``share/<pkg>/msg`` of every prefix on ``AMENT_PREFIX_PATH`` or in the source workspace.

Crash safety. rosbag2 writes ``metadata.yaml`` only when it closes a bag. :class:`BagWriter` instead

1. writes ``metadata.yaml`` as soon as the bag is opened, then flushes the storage at least every
   ``flush_interval`` seconds (mcap: the open chunk is closed and written; sqlite3: the transaction is
   committed) and rewrites ``metadata.yaml`` atomically (temp file + rename) right after each flush, at
   each split and at close, so it always describes exactly the data that is on disk;
2. marks an unfinished bag with ``custom_data: {deltanav_state: recording}`` (``closed`` once closed).

After ``kill -9`` (or a power cut before the last flush), everything up to the last flush is on disk,
but the last mcap file has no summary/footer (some readers, rosbags among them, refuse it) and a sqlite3
file may hold a hot journal. :func:`reindex` repairs that: it rewrites each unfinished mcap file into a
finalized one (every complete chunk and record kept, a truncated tail dropped), rolls back the sqlite3
journal, and rebuilds ``metadata.yaml`` from the storage files themselves (it also works when
``metadata.yaml`` is missing). Users run ``./deltanav run uav_bringup record --reindex <bag>`` (or
``python -m uav_bringup.bag_io reindex <bag>``); ``replay`` does it automatically for a bag still
marked ``recording``. ``ros2 bag reindex <bag>`` of a full ROS 2 install rebuilds ``metadata.yaml`` too.
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import sqlite3
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import yaml

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROS_DISTRO = 'jazzy'
BAG_VERSION = 9
STORAGES = {'mcap': '.mcap', 'sqlite3': '.db3'}
WORKSPACE_MSG_PACKAGES = ('uav_interfaces', 'mavros_msgs')
STATE_KEY = 'deltanav_state'
WRITER_ID = 'deltanav.uav_bringup.bag_io'

_MAX_TIME = 2**63 - 1
_INFINITE = QosTime(9223372036, 854775807)  # RMW_DURATION_INFINITE
_LOWER = str.lower


# ----------------------------------------------------------------------------------------- types


def _msg_search_dirs() -> list[Path]:
    """share/ directories that may hold <pkg>/msg/*.msg, most specific first."""
    dirs: list[Path] = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share')
    for env in ('VIRTUAL_ENV', 'CONDA_PREFIX'):
        if os.environ.get(env):
            dirs.append(Path(os.environ[env]) / 'share')
    dirs.append(Path(sys.prefix) / 'share')
    # the source workspace (ros2_ws/src/<pkg>/msg), for use without an install space
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / 'uav_interfaces' / 'msg').is_dir():
            dirs.append(parent)
            break
    return dirs


class TypeRegistry:
    """The rosbags Jazzy typestore plus types registered from .msg files on demand."""

    def __init__(self, search_dirs: Sequence[Path] | None = None, preload: Iterable[str] = WORKSPACE_MSG_PACKAGES):
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.search_dirs = [Path(d) for d in (search_dirs if search_dirs is not None else _msg_search_dirs())]
        self._done_packages: set[str] = set()
        for pkg in preload:
            self.register_package(pkg)

    def _package_msg_dir(self, pkg: str) -> Path | None:
        for base in self.search_dirs:
            cand = base / pkg / 'msg'
            if cand.is_dir() and any(cand.glob('*.msg')):
                return cand
        return None

    def register_package(self, pkg: str) -> bool:
        """Register every .msg of a package whose types the store lacks (and their dependencies)."""
        if pkg in self._done_packages:
            return True
        msg_dir = self._package_msg_dir(pkg)
        if msg_dir is None:
            return False
        self._done_packages.add(pkg)
        types: dict = {}
        for msg in sorted(msg_dir.glob('*.msg')):
            name = f'{pkg}/msg/{msg.stem}'
            if name not in self.store.fielddefs:
                types.update(get_types_from_msg(msg.read_text(encoding='utf-8'), name))
        if not types:
            return True
        # dependencies from other packages first
        for deps in _referenced_packages(types):
            if deps != pkg:
                self.register_package(deps)
        self.store.register(types)
        return True

    def ensure(self, msgtype: str) -> None:
        """Make sure ``pkg/msg/Name`` is known, registering its package from .msg files if needed."""
        msgtype = normalize_msgtype(msgtype)
        if msgtype in self.store.fielddefs:
            return
        pkg = msgtype.split('/')[0]
        self.register_package(pkg)
        if msgtype not in self.store.fielddefs:
            raise KeyError(f'message type {msgtype!r} is unknown: no {pkg}/msg/*.msg found under {self.search_dirs}')

    def definition(self, msgtype: str) -> tuple[str, str]:
        """(full ros2msg definition text with dependencies, RIHS01 type hash)."""
        msgtype = normalize_msgtype(msgtype)
        self.ensure(msgtype)
        msgdef, _ = self.store.generate_msgdef(msgtype, ros_version=2)
        return msgdef, self.store.hash_rihs01(msgtype)


def _referenced_packages(types: dict) -> set[str]:
    pkgs: set[str] = set()

    def walk(node):
        if isinstance(node, str):
            if node.count('/') == 2:
                pkgs.add(node.split('/')[0])
        elif isinstance(node, (tuple, list)):
            for x in node:
                walk(x)

    walk(list(types.values()))
    return pkgs


def normalize_msgtype(msgtype: str) -> str:
    """'pkg/Name' -> 'pkg/msg/Name'."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return msgtype


_REGISTRY: TypeRegistry | None = None


def default_registry() -> TypeRegistry:
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = TypeRegistry()
    return _REGISTRY


# ------------------------------------------------------------------------------------------- QoS


def make_qos(
    history: str | int = 'keep_last',
    depth: int = 10,
    reliability: str | int = 'reliable',
    durability: str | int = 'volatile',
    deadline_ns: int | None = None,
    lifespan_ns: int | None = None,
    liveliness: str | int = 'automatic',
    liveliness_lease_duration_ns: int | None = None,
    avoid_ros_namespace_conventions: bool = False,
) -> Qos:
    """A rosbags Qos from names ('keep_last', 'best_effort', ...) or rmw enum values; durations in ns
    (None or >= 2**63-1: infinite)."""

    def enum(cls, v):
        return cls(v) if isinstance(v, int) else cls.__members__[v.upper()]

    def dur(ns):
        if ns is None or ns >= _MAX_TIME or ns < 0:
            return _INFINITE
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        enum(QosHistory, history),
        int(depth),
        enum(QosReliability, reliability),
        enum(QosDurability, durability),
        dur(deadline_ns),
        dur(lifespan_ns),
        enum(QosLiveliness, liveliness),
        dur(liveliness_lease_duration_ns),
        bool(avoid_ros_namespace_conventions),
    )


def qos_to_yaml_string(qos: Sequence[Qos]) -> str:
    """The string form stored in the storage files (mcap channel metadata, sqlite3 topics table)."""
    if not qos:
        return ''
    return yaml.safe_dump(dump_qos_v9(list(qos)), sort_keys=False, default_flow_style=False).strip()


# ------------------------------------------------------------------------------------------ topics


@dataclass
class TopicInfo:
    name: str
    msgtype: str
    msgdef: str
    type_hash: str
    offered_qos: list = field(default_factory=list)
    serialization_format: str = 'cdr'
    count: int = 0


@dataclass
class FileInfo:
    path: str
    start: int = _MAX_TIME
    end: int = 0
    count: int = 0

    def as_yaml(self) -> dict:
        start = self.start if self.count else 0
        return {
            'path': self.path,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': max(0, self.end - self.start) if self.count else 0},
            'message_count': self.count,
        }


def build_metadata(storage: str, topics: Sequence[TopicInfo], files: Sequence[FileInfo], custom: dict) -> dict:
    start = min((f.start for f in files if f.count), default=0)
    end = max((f.end for f in files if f.count), default=start)
    count = sum(f.count for f in files)
    return {
        'rosbag2_bagfile_information': {
            'version': BAG_VERSION,
            'storage_identifier': storage,
            'duration': {'nanoseconds': max(0, end - start) if count else 0},
            'starting_time': {'nanoseconds_since_epoch': start if count else 0},
            'message_count': count,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.msgtype,
                        'serialization_format': t.serialization_format,
                        'offered_qos_profiles': dump_qos_v9(list(t.offered_qos)),
                        'type_description_hash': t.type_hash,
                    },
                    'message_count': t.count,
                }
                for t in topics
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path for f in files],
            'files': [f.as_yaml() for f in files],
            # never empty: rosbag2 parses custom_data as a map
            'custom_data': {str(k): str(v) for k, v in custom.items()} or {'writer': WRITER_ID},
            'ros_distro': ROS_DISTRO,
        }
    }


def write_metadata_atomic(bag: Path, metadata: dict, fsync: bool = False) -> None:
    text = yaml.safe_dump(metadata, sort_keys=False, default_flow_style=False)
    tmp = bag / '.metadata.yaml.tmp'
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(text)
        f.flush()
        if fsync:
            os.fsync(f.fileno())
    os.replace(tmp, bag / 'metadata.yaml')


# ----------------------------------------------------------------------------------------- storage


class _McapFile:
    def __init__(self, path: Path, compression: str | None, chunk_size: int):
        from mcap.writer import CompressionType, Writer

        self.path = path
        self.f = open(path, 'xb')
        comp = {
            None: CompressionType.NONE,
            '': CompressionType.NONE,
            'none': CompressionType.NONE,
            'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4,
        }[compression]
        self.w = Writer(self.f, chunk_size=chunk_size, compression=comp)
        self.w.start(profile='ros2', library=WRITER_ID)
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.seq: dict[int, int] = {}
        self.pending = 0

    def add_topic(self, t: TopicInfo) -> None:
        sid = self.schemas.get(t.msgtype)
        if sid is None:
            sid = self.w.register_schema(name=t.msgtype, encoding='ros2msg', data=t.msgdef.encode())
            self.schemas[t.msgtype] = sid
        cid = self.w.register_channel(
            topic=t.name,
            message_encoding=t.serialization_format,
            schema_id=sid,
            metadata={'offered_qos_profiles': qos_to_yaml_string(t.offered_qos), 'topic_type_hash': t.type_hash},
        )
        self.channels[t.name] = cid
        self.seq[cid] = 0

    def write(self, topic: str, ts: int, data: bytes) -> None:
        cid = self.channels[topic]
        self.seq[cid] += 1
        self.w.add_message(channel_id=cid, log_time=ts, data=bytes(data), publish_time=ts, sequence=self.seq[cid])
        self.pending += len(data) + 31

    def flush(self) -> None:
        self.w.flush()
        self.pending = 0

    def size(self) -> int:
        return self.f.tell() + self.pending

    def close(self, metadata: dict) -> None:
        self.w.add_metadata(
            'rosbag2',
            {
                'serialized_metadata': yaml.safe_dump(metadata['rosbag2_bagfile_information'], sort_keys=False),
                'ROS_DISTRO': ROS_DISTRO,
            },
        )
        self.w.finish()
        self.f.flush()
        os.fsync(self.f.fileno())
        self.f.close()


_SQLITE_SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
  serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL, type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
  encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""


class _Sqlite3File:
    def __init__(self, path: Path):
        self.path = path
        if path.exists():
            raise FileExistsError(path)
        self.conn = sqlite3.connect(str(path), isolation_level=None)
        self.conn.execute('PRAGMA journal_mode=DELETE')
        (self.page_size,) = self.conn.execute('PRAGMA page_size').fetchone()
        self.conn.executescript(_SQLITE_SCHEMA)
        self.conn.execute('INSERT INTO schema(schema_version, ros_distro) VALUES (4, ?)', (ROS_DISTRO,))
        self.ids: dict[str, int] = {}
        self.types: set[str] = set()
        self.pending = 0
        self.conn.execute('BEGIN')

    def add_topic(self, t: TopicInfo) -> None:
        if t.msgtype not in self.types:
            self.conn.execute(
                'INSERT INTO message_definitions(topic_type, encoding, encoded_message_definition,'
                ' type_description_hash) VALUES (?, ?, ?, ?)',
                (t.msgtype, 'ros2msg', t.msgdef, t.type_hash),
            )
            self.types.add(t.msgtype)
        tid = len(self.ids) + 1
        self.conn.execute(
            'INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)',
            (tid, t.name, t.msgtype, t.serialization_format, qos_to_yaml_string(t.offered_qos), t.type_hash),
        )
        self.ids[t.name] = tid

    def write(self, topic: str, ts: int, data: bytes) -> None:
        self.conn.execute(
            'INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)', (self.ids[topic], ts, bytes(data))
        )
        self.pending += len(data) + 24

    def flush(self) -> None:
        self.conn.execute('COMMIT')
        self.conn.execute('BEGIN')
        self.pending = 0

    def size(self) -> int:
        # pages of the database including the open transaction (blobs take more than their length)
        (pages,) = self.conn.execute('PRAGMA page_count').fetchone()
        return pages * self.page_size

    def close(self, metadata: dict) -> None:
        self.conn.execute(
            'INSERT INTO metadata(metadata_version, metadata) VALUES (?, ?)',
            (BAG_VERSION, yaml.safe_dump(metadata['rosbag2_bagfile_information'], sort_keys=False)),
        )
        self.conn.execute('COMMIT')
        self.conn.close()


# ------------------------------------------------------------------------------------------ writer


def default_bag_name() -> str:
    return time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


class BagWriter:
    """Write a rosbag2 v9 bag; see the module docstring for the format and crash-safety guarantees.

    ``max_bag_size`` (bytes) and ``max_bag_duration`` (seconds of message time) split the bag into
    several storage files (0: no limit); a file holds at least one message.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        storage: str = 'mcap',
        *,
        max_bag_size: int = 0,
        max_bag_duration: float = 0.0,
        flush_interval: float = 1.0,
        compression: str | None = None,
        chunk_size: int = 1024 * 1024,
        registry: TypeRegistry | None = None,
        custom_data: dict | None = None,
    ):
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {sorted(STORAGES)}, not {storage!r}')
        if compression and storage != 'mcap':
            raise ValueError('compression is supported with the mcap storage only (chunk compression)')
        self.path = Path(path)
        self.storage = storage
        self.max_bag_size = int(max_bag_size or 0)
        self.max_bag_duration_ns = int(float(max_bag_duration or 0) * 1e9)
        self.flush_interval = float(flush_interval)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.registry = registry
        self.custom = dict(custom_data or {})
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._file = None
        self._last_flush = time.monotonic()
        self._dirty = False
        self.closed = False
        self._open()

    # -- lifecycle
    def _open(self) -> None:
        if self.path.exists() and any(self.path.iterdir()):
            raise FileExistsError(f'{self.path} exists and is not empty; not overwriting')
        self.path.mkdir(parents=True, exist_ok=True)
        self.custom.setdefault('writer', WRITER_ID)
        self.custom[STATE_KEY] = 'recording'
        self.custom['deltanav_recorder'] = f'{socket.gethostname()}:{os.getpid()}'
        self._new_file()

    def _new_file(self) -> None:
        name = f'{self.path.name}_{len(self.files)}{STORAGES[self.storage]}'
        fpath = self.path / name
        if self.storage == 'mcap':
            self._file = _McapFile(fpath, self.compression, self.chunk_size)
        else:
            self._file = _Sqlite3File(fpath)
        self.files.append(FileInfo(name))
        for t in self.topics.values():
            self._file.add_topic(t)
        self._flush(force_metadata=True)

    def metadata(self) -> dict:
        return build_metadata(self.storage, list(self.topics.values()), self.files, self.custom)

    def _flush(self, force_metadata: bool = False) -> None:
        if self._dirty or force_metadata:
            self._file.flush()
            write_metadata_atomic(self.path, self.metadata())
            self._dirty = False
        self._last_flush = time.monotonic()

    def flush(self) -> None:
        """Make everything written so far durable against a process crash (and update metadata.yaml)."""
        self._flush(force_metadata=True)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self.custom[STATE_KEY] = 'closed'
        self.custom.pop('deltanav_recorder', None)
        self._file.close(self.metadata())
        write_metadata_atomic(self.path, self.metadata(), fsync=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- topics and messages
    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        *,
        msgdef: str | None = None,
        type_hash: str | None = None,
        serialization_format: str = 'cdr',
    ) -> TopicInfo:
        """Declare a topic (idempotent for the same name and type)."""
        msgtype = normalize_msgtype(msgtype)
        if name in self.topics:
            t = self.topics[name]
            if t.msgtype != msgtype:
                raise ValueError(f'topic {name} already recorded with type {t.msgtype}, not {msgtype}')
            return t
        if msgdef is None or type_hash is None:
            reg = self.registry or default_registry()
            msgdef, type_hash = reg.definition(msgtype)
        t = TopicInfo(name, msgtype, msgdef, type_hash, list(offered_qos), serialization_format)
        self.topics[name] = t
        self._file.add_topic(t)
        self._flush(force_metadata=True)
        return t

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write one serialized (CDR) message received at ``timestamp_ns``."""
        if self.closed:
            raise RuntimeError('bag is closed')
        t = self.topics[topic]
        cur = self.files[-1]
        if cur.count and (
            (self.max_bag_size and self._file.size() >= self.max_bag_size)
            or (self.max_bag_duration_ns and timestamp_ns - cur.start >= self.max_bag_duration_ns)
        ):
            self.split()
            cur = self.files[-1]
        self._file.write(topic, timestamp_ns, data)
        t.count += 1
        cur.count += 1
        cur.start = min(cur.start, timestamp_ns)
        cur.end = max(cur.end, timestamp_ns)
        self._dirty = True
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self._flush()

    def poll(self) -> None:
        """Call periodically when messages are rare: flushes if flush_interval has passed."""
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self._flush()

    def split(self) -> None:
        """Close the current storage file and continue in a new one."""
        self._file.close(self.metadata())
        self._new_file()

    @property
    def message_count(self) -> int:
        return sum(f.count for f in self.files)

    @property
    def size_bytes(self) -> int:
        total = 0
        for f in self.files[:-1]:
            try:
                total += (self.path / f.path).stat().st_size
            except OSError:
                pass
        return total + (self._file.size() if not self.closed else (self.path / self.files[-1].path).stat().st_size)

    @property
    def duration_ns(self) -> int:
        starts = [f.start for f in self.files if f.count]
        return max(f.end for f in self.files if f.count) - min(starts) if starts else 0


# ----------------------------------------------------------------------------------------- reindex


def _storage_files(bag: Path) -> list[Path]:
    def key(p: Path):
        m = re.search(r'_(\d+)$', p.stem)
        return (int(m.group(1)) if m else -1, p.name)

    files = [p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3') and p.is_file()]
    return sorted(files, key=key)


def _mcap_is_finalized(path: Path) -> bool:
    from mcap.reader import make_reader

    try:
        with open(path, 'rb') as f:
            f.seek(-8, 2)
            if f.read(8) != b'\x89MCAP0\r\n':
                return False
            f.seek(0)
            summary = make_reader(f).get_summary()
            return summary is not None and summary.statistics is not None
    except Exception:
        return False


def _repair_mcap(path: Path) -> None:
    """Rewrite an unfinished mcap file into a finalized one, keeping every complete record."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import CompressionType, Writer

    tmp = path.with_name(path.name + '.repair')
    with open(path, 'rb') as src, open(tmp, 'wb') as dst:
        w = Writer(dst, compression=CompressionType.NONE)
        w.start(profile='ros2', library=WRITER_ID + ' (reindex)')
        schema_map: dict[int, int] = {}
        schemas: dict[int, Schema] = {}
        channel_map: dict[int, int] = {}
        try:
            for rec in StreamReader(src, skip_magic=False, emit_chunks=False, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                    if rec.id not in schema_map:
                        schema_map[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel):
                    if rec.id not in channel_map:
                        sid = schema_map.get(rec.schema_id, 0)
                        channel_map[rec.id] = w.register_channel(rec.topic, rec.message_encoding, sid, rec.metadata)
                elif isinstance(rec, Message):
                    if rec.channel_id in channel_map:
                        w.add_message(
                            channel_map[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence
                        )
        except Exception as exc:  # noqa: BLE001  a truncated or corrupt tail
            sys.stderr.write(
                f'[bag_io] {path.name}: stopped at a truncated/corrupt record ({type(exc).__name__}: '
                f'{exc}); everything before it is kept\n'
            )
        w.finish()
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)


def _scan_mcap(path: Path) -> tuple[list[TopicInfo], FileInfo]:
    from mcap.reader import make_reader

    fi = FileInfo(path.name)
    topics: dict[int, TopicInfo] = {}
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = dict(summary.statistics.channel_message_counts) if summary and summary.statistics else {}
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            qos = parse_qos(ch.metadata.get('offered_qos_profiles', '') or '')
            topics[cid] = TopicInfo(
                ch.topic,
                sch.name if sch else '',
                sch.data.decode() if sch else '',
                ch.metadata.get('topic_type_hash', ''),
                qos,
                ch.message_encoding,
                int(counts.get(cid, 0)),
            )
        st = summary.statistics
        if st and st.message_count:
            fi.count, fi.start, fi.end = st.message_count, st.message_start_time, st.message_end_time
    return list(topics.values()), fi


def _scan_sqlite(path: Path) -> tuple[list[TopicInfo], FileInfo]:
    fi = FileInfo(path.name)
    conn = sqlite3.connect(str(path))  # read-write: rolls back a hot journal left by a crash
    try:
        conn.execute('SELECT count(*) FROM sqlite_master').fetchone()
        defs = {}
        try:
            for ttype, text, thash in conn.execute(
                'SELECT topic_type, encoded_message_definition, type_description_hash FROM message_definitions'
            ):
                defs[ttype] = (text, thash)
        except sqlite3.OperationalError:
            pass
        topics = []
        for tid, name, ttype, fmt, qos, thash in conn.execute(
            'SELECT id, name, type, serialization_format, offered_qos_profiles, type_description_hash FROM topics'
        ):
            (n,) = conn.execute('SELECT count(*) FROM messages WHERE topic_id = ?', (tid,)).fetchone()
            topics.append(TopicInfo(name, ttype, defs.get(ttype, ('', ''))[0], thash, parse_qos(qos or ''), fmt, n))
        n, lo, hi = conn.execute('SELECT count(*), min(timestamp), max(timestamp) FROM messages').fetchone()
        if n:
            fi.count, fi.start, fi.end = n, lo, hi
    finally:
        conn.close()
    return topics, fi


def bag_state(bag: str | os.PathLike) -> str:
    """'closed', 'recording' (unfinished: still recording or crashed), or 'missing' (no metadata.yaml)."""
    meta = Path(bag) / 'metadata.yaml'
    if not meta.exists():
        return 'missing'
    try:
        info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    except Exception:
        return 'missing'
    custom = info.get('custom_data') or {}
    return custom.get(STATE_KEY, 'closed')


def recorder_alive(bag: str | os.PathLike) -> bool:
    """True when the bag is marked recording by a process that still runs on this host."""
    try:
        info = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        host, pid = (info.get('custom_data') or {}).get('deltanav_recorder', ':').rsplit(':', 1)
        if host != socket.gethostname() or not pid:
            return False
        os.kill(int(pid), 0)
        stat = Path(f'/proc/{pid}/stat')
        return not (stat.exists() and ') Z ' in stat.read_text())
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False


def reindex(bag: str | os.PathLike, *, verbose: bool = True) -> dict:
    """Repair an unfinished bag (after a crash / kill -9) and rebuild its metadata.yaml from the storage.

    Returns the new metadata. Safe to run on a bag that is fine (it is then only rewritten)."""
    bag = Path(bag)
    files = _storage_files(bag)
    if not files:
        raise FileNotFoundError(f'{bag}: no .mcap or .db3 storage files')
    storages = {p.suffix for p in files}
    if len(storages) != 1:
        raise ValueError(f'{bag}: mixed storage files {sorted(storages)}')
    storage = 'mcap' if '.mcap' in storages else 'sqlite3'
    old_custom = {}
    try:
        old_custom = dict(
            yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information'].get('custom_data') or {}
        )
    except Exception:
        pass
    topics: dict[str, TopicInfo] = {}
    infos: list[FileInfo] = []
    for p in files:
        if storage == 'mcap':
            if not _mcap_is_finalized(p):
                if verbose:
                    sys.stderr.write(f'[bag_io] {p.name}: unfinished mcap (no summary), finalizing it\n')
                _repair_mcap(p)
            ts, fi = _scan_mcap(p)
        else:
            ts, fi = _scan_sqlite(p)
        for t in ts:
            if t.name in topics:
                topics[t.name].count += t.count
            else:
                topics[t.name] = t
        infos.append(fi)
    old_custom.pop('deltanav_recorder', None)
    old_custom[STATE_KEY] = 'closed'
    old_custom['reindexed'] = 'true'
    meta = build_metadata(storage, list(topics.values()), infos, old_custom)
    write_metadata_atomic(bag, meta, fsync=True)
    if verbose:
        b = meta['rosbag2_bagfile_information']
        sys.stderr.write(
            f'[bag_io] {bag}: {b["message_count"]} messages in {len(infos)} file(s), '
            f'{len(topics)} topic(s); metadata.yaml rebuilt\n'
        )
    return meta


# ------------------------------------------------------------------------------------------ reader


@dataclass
class BagTopic:
    name: str
    msgtype: str
    count: int
    offered_qos: list  # of rosbags Qos
    type_hash: str


class BagReader:
    """Read a rosbag2 bag (any storage rosbags reads, split or not) for replay.

    ``messages()`` yields ``(topic, msgtype, raw_cdr_bytes, recv_timestamp_ns)`` in time order."""

    def __init__(self, bag: str | os.PathLike, *, repair: bool = True):
        from rosbags.rosbag2 import Reader

        self.path = Path(bag)
        if repair and bag_state(self.path) in ('recording', 'missing') and not recorder_alive(self.path):
            reindex(self.path)
        self._reader = Reader(self.path)
        self._reader.open()
        self.topics: dict[str, BagTopic] = {}
        for c in self._reader.connections:
            qos = list(getattr(c.ext, 'offered_qos_profiles', []) or [])
            if c.topic in self.topics:
                self.topics[c.topic].count += c.msgcount
            else:
                self.topics[c.topic] = BagTopic(c.topic, c.msgtype, c.msgcount, qos, c.digest)

    @property
    def start_time(self) -> int:
        return self._reader.start_time

    @property
    def end_time(self) -> int:
        return self._reader.end_time

    @property
    def message_count(self) -> int:
        return self._reader.message_count

    def messages(
        self, topics: Iterable[str] | None = None, start: int | None = None, stop: int | None = None
    ) -> Iterator[tuple[str, str, bytes, int]]:
        wanted = set(topics) if topics else None
        conns = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        for conn, ts, data in self._reader.messages(connections=conns, start=start, stop=stop):
            yield conn.topic, conn.msgtype, bytes(data), ts

    def close(self) -> None:
        self._reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------------------------- CLI


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m uav_bringup.bag_io', description='rosbag2 bag tools')
    sub = ap.add_subparsers(dest='cmd', required=True)
    r = sub.add_parser('reindex', help='repair a bag after a crash and rebuild metadata.yaml')
    r.add_argument('bag')
    i = sub.add_parser('info', help='print a summary of a bag')
    i.add_argument('bag')
    a = ap.parse_args(argv)
    if a.cmd == 'reindex':
        reindex(a.bag)
        return 0
    with BagReader(a.bag, repair=False) as rd:
        dur = (rd.end_time - rd.start_time) / 1e9 if rd.message_count else 0.0
        print(f'bag: {a.bag}\nstate: {bag_state(a.bag)}\nmessages: {rd.message_count}\nduration: {dur:.3f} s')
        for t in rd.topics.values():
            rel = t.offered_qos[0].reliability.name.lower() if t.offered_qos else '?'
            print(f'  {t.name}  {t.msgtype}  {t.count} msgs  ({rel})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
