"""Reading and writing rosbag2 bags with rosbags (pure Python; no rosbag2 / ros2 CLI needed).

The typestore is Jazzy's plus our ``brachiation_msgs`` types, registered from their ``.msg`` text so
that the type hashes match the ones rclpy advertises.
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Iterable, Iterator, NamedTuple

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

CUSTOM_PACKAGE = 'brachiation_msgs'
STORAGE_PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
BAG_VERSION = 9  # what Jazzy's rosbag2 writes


class BagError(RuntimeError):
    """A bag that cannot be opened, or lacks a topic an analysis needs."""


def _custom_msg_dir() -> Path:
    """``share/brachiation_msgs/msg`` of the installed package (colcon install or venv prefix)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(CUSTOM_PACKAGE)) / 'msg'
    except (ImportError, LookupError, ValueError, OSError):
        # No ament index in the environment (a plain venv): the messages live in its prefix.
        return Path(sys.prefix) / 'share' / CUSTOM_PACKAGE / 'msg'


@functools.lru_cache(maxsize=1)
def typestore():
    """Jazzy's typestore with the ``brachiation_msgs`` messages registered (built once)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(_custom_msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{CUSTOM_PACKAGE}/msg/{path.stem}'))
    store.register(types)
    return store


def bag_directory(path: Path) -> Path:
    """The bag directory meant by ``path``: ``path`` itself when it holds ``metadata.yaml``, or
    the ``bag/`` of a run directory (``brachiation-run --out DIR`` writes ``DIR/bag``).

    Raises
    ------
    BagError
        Neither is a bag directory; the message says which directory to give.
    """
    path = Path(path)
    if (path / 'metadata.yaml').is_file() or not path.is_dir():
        return path   # a bag, or a path the reader's own error describes
    if (path / 'bag' / 'metadata.yaml').is_file():
        return path / 'bag'
    raise BagError(f'{path} is not a bag directory (no metadata.yaml in it nor in {path / "bag"}); '
                   'give the bag directory of a run, e.g. out/demo/bag')


def open_writer(path: Path, storage: str = 'mcap') -> Writer:
    """An opened rosbags ``Writer`` for a new bag directory ``path`` (must not exist)."""
    if storage not in STORAGE_PLUGINS:
        raise BagError(f"storage must be one of {sorted(STORAGE_PLUGINS)}, got {storage!r}")
    writer = Writer(Path(path), version=BAG_VERSION, storage_plugin=STORAGE_PLUGINS[storage])
    writer.open()
    return writer


def read_raw(path: Path, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[object, int, bytes]]:
    """Yield ``(connection, receive_time_ns, serialized message)`` for ``topics`` (all when
    None), in time order; ``connection.topic`` and ``connection.msgtype`` name topic and type.

    Topic names are absolute in a bag; relative names in ``topics`` are taken from the root
    (``joint_states`` means ``/joint_states``).

    Raises
    ------
    BagError
        The bag cannot be opened or read (a missing or corrupt storage file).
    """
    wanted = None if topics is None else {t if t.startswith('/') else '/' + t for t in topics}
    try:
        reader = Reader(Path(path))
        reader.open()  # opens the storage files: fails on a missing or corrupt one
    except Exception as error:  # rosbags raises several types for unreadable bags
        raise BagError(f'cannot open bag {path}: {error}') from error
    try:
        connections = [c for c in reader.connections
                       if wanted is None or '/' + c.topic.lstrip('/') in wanted]
        if not connections:
            return  # rosbags reads every connection when given none
        try:
            yield from reader.messages(connections=connections)
        except Exception as error:  # rosbags raises several types for damaged chunks
            raise BagError(f'cannot read bag {path}: {error}') from error
    finally:
        reader.close()


def read_messages(path: Path, topics: list[str] | None = None
                  ) -> Iterator[tuple[str, int, object]]:
    """Yield ``(topic, receive_time_ns, message)`` for ``topics`` (all when None), in time order
    (:func:`read_raw`, each message deserialized)."""
    store = typestore()
    for connection, timestamp, raw in read_raw(path, topics):
        yield connection.topic, timestamp, store.deserialize_cdr(raw, connection.msgtype)


# --- a bag that survives a crash: flushed chunks, and the recovery of an unfinished bag ---------
FLUSH_PERIOD_NS = 250_000_000
"""Longest a recorded message waits in memory before it is on disk [ns] (MCAP, see
:func:`flush_writer`): a crash (``kill -9``) loses at most this much, plus what DDS still holds."""


def flush_writer(writer: Writer) -> None:
    """Close the MCAP chunk being filled and hand the file's buffer to the OS.

    rosbags' MCAP writer keeps messages in memory until a chunk holds 1 MiB (about 1.2 s of a
    1 kHz loop) and writes the chunk index, the schemas' summary and ``metadata.yaml`` only in
    ``close()``. After this call every message written so far is a complete chunk record in the
    file, which :func:`reindex_bag` recovers if the process never reaches ``close()``.
    A no-op for sqlite3 storage (its rows are written at once) and for an empty chunk.
    """
    storage = writer.storage
    chunk = getattr(storage, 'chunk', None)
    if chunk is None:          # not MCAP
        return
    if chunk.msgs:
        storage.close_chunk()
    storage.bio.flush()


class ReindexResult(NamedTuple):
    """What :func:`reindex_bag` recovered: messages per topic, the time span of the receive
    stamps [ns], and the bytes of the unfinished file that held no complete record."""

    counts: dict
    start_ns: int
    end_ns: int
    discarded_bytes: int


def bag_is_unfinished(path: Path) -> bool:
    """True for a bag directory with an ``.mcap`` file but no ``metadata.yaml`` (the recorder
    died before ``close()``)."""
    path = Path(path)
    return path.is_dir() and not (path / 'metadata.yaml').exists() and \
        any(path.glob('*.mcap'))


def _complete_records(mcap_path: Path):
    """``(schemas, channels, messages, end_offset)`` of every complete record of an MCAP file
    whose writer died: records are read in order until the first one that is cut short."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels, messages = {}, {}, []
    with mcap_path.open('rb') as stream:
        reader = StreamReader(stream, record_size_limit=1 << 30)
        good_end = 0
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                good_end = stream.tell()
        except Exception:   # noqa: BLE001 - the truncated tail: mcap raises several types there
            pass
    return schemas, channels, messages, good_end


def reindex_bag(path: Path) -> ReindexResult:
    """Rebuild an unfinished MCAP bag (``ros2 bag reindex`` for rosbags' writer).

    Reads every complete record of the bag's ``.mcap`` file (:func:`_complete_records`; the
    chunk the writer was filling when it died is lost: at most :data:`FLUSH_PERIOD_NS` with
    :func:`flush_writer`), writes them as a finished bag (summary, indices, ``metadata.yaml``)
    into a scratch directory beside it, checks that it opens with the same message count, and only then
    replaces the unfinished bag with it.

    Raises
    ------
    BagError
        Not an unfinished MCAP bag, or nothing recoverable in it.
    """
    import shutil

    path = Path(path)
    if not bag_is_unfinished(path):
        raise BagError(f'{path} is not an unfinished MCAP bag (a directory with an .mcap file '
                       'and no metadata.yaml)')
    files = sorted(path.glob('*.mcap'))
    store = typestore()
    scratch = path.with_name(f'.{path.name}.reindexing')   # beside it: the same file system
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir()
    staging = scratch / path.name           # the same name: the same file names inside
    counts: dict = {}
    start, end, discarded = 2**63 - 1, 0, 0
    writer = Writer(staging, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        connections = {}
        for mcap_path in files:
            schemas, channels, messages, good_end = _complete_records(mcap_path)
            discarded += mcap_path.stat().st_size - good_end
            for message in messages:
                channel = channels.get(message.channel_id)
                if channel is None:
                    continue
                if channel.topic not in connections:
                    msgtype = schemas[channel.schema_id].name if channel.schema_id in schemas \
                        else None
                    if msgtype is None or msgtype not in store.fielddefs:
                        continue          # a type this suite cannot describe: not recovered
                    connections[channel.topic] = writer.add_connection(
                        channel.topic, msgtype, typestore=store)
                    counts[channel.topic] = 0
                writer.write(connections[channel.topic], message.log_time, message.data)
                counts[channel.topic] += 1
                start, end = min(start, message.log_time), max(end, message.log_time)
    except BaseException:
        writer.close()
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    writer.close()
    total = sum(counts.values())
    reader = Reader(staging)
    reader.open()
    written = reader.message_count
    reader.close()
    if written != total:
        shutil.rmtree(scratch, ignore_errors=True)
        raise BagError(f'reindexing {path}: wrote {written} messages of {total}')
    shutil.rmtree(path)
    staging.rename(path)
    scratch.rmdir()
    return ReindexResult(counts, start if total else 0, end, discarded)
