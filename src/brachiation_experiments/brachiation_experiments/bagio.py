"""Reading and writing rosbag2 bags with rosbags (pure Python; no rosbag2 / ros2 CLI needed).

The typestore is Jazzy's plus our ``brachiation_msgs`` types, registered from their ``.msg`` text so
that the type hashes match the ones rclpy advertises.
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Iterator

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


def read_messages(path: Path, topics: list[str] | None = None
                  ) -> Iterator[tuple[str, int, object]]:
    """Yield ``(topic, receive_time_ns, message)`` for ``topics`` (all when None), in time order.

    Topic names are absolute in a bag; relative names in ``topics`` are taken from the root
    (``joint_states`` means ``/joint_states``).
    """
    store = typestore()
    wanted = None if topics is None else {t if t.startswith('/') else '/' + t for t in topics}
    try:
        reader = Reader(Path(path))
        reader.open()  # opens the storage files: fails on a missing or corrupt one
    except Exception as error:  # rosbags raises several types for unreadable bags
        raise BagError(f'cannot open bag {path}: {error}') from error
    try:
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not connections:
            return  # rosbags reads every connection when given none
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield connection.topic, timestamp, store.deserialize_cdr(raw, connection.msgtype)
    finally:
        reader.close()
