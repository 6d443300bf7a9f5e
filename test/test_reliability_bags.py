"""A recorder that dies leaves a bag that can be recovered, losing at most the last 0.25 s.

Issue 22: ``kill -9`` of ``brachiation-run`` after 9 s left a 7.8 MB MCAP without
``metadata.yaml`` that neither ``brachiation-analyze`` nor an MCAP reader opened. Now the
recorder writes its chunk out every ``FLUSH_PERIOD_NS`` and ``reindex_bag`` (``brachiation-record
--reindex``, ``brachiation-analyze --reindex``) rebuilds an unfinished bag.
"""
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from rosbags.rosbag2 import Reader

from brachiation_experiments.bagio import (FLUSH_PERIOD_NS, BagError, bag_is_unfinished,
                                           flush_writer, open_writer, read_messages, reindex_bag,
                                           typestore)
from conftest import REPO_ROOT


TOPIC, TYPE = '/joint_states', 'sensor_msgs/msg/JointState'


def _status_bytes():
    """One JointState serialized by rosbags (rclpy's serializer pads an empty float64[])."""
    import numpy as np

    store = typestore()
    JointState, Header, Time = (store.types[name] for name in (
        TYPE, 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time'))
    msg = JointState(header=Header(stamp=Time(sec=1, nanosec=2), frame_id='x'),
                     name=['joint1', 'joint2'], position=np.array([1.0, 2.0]),
                     velocity=np.array([3.0, 4.0]), effort=np.array([1.0, 2.0]))
    return bytes(store.serialize_cdr(msg, TYPE))


def _crash_copy(bag, into):
    """What a kill -9 leaves: the files as they are now, no close() (no metadata.yaml)."""
    shutil.copytree(bag, into)
    return into


def test_a_flushed_bag_is_recovered_whole_and_an_unflushed_chunk_is_what_is_lost(tmp_path):
    from rosbags.typesys import Stores, get_typestore  # noqa: F401 - the store is bagio's

    writer = open_writer(tmp_path / 'bag')
    connection = writer.add_connection(TOPIC, TYPE, typestore=typestore())
    raw = _status_bytes()
    for k in range(300):
        writer.write(connection, 1_000_000 * k, raw)
    flush_writer(writer)
    for k in range(300, 310):          # still in memory when the process dies
        writer.write(connection, 1_000_000 * k, raw)
    crashed = _crash_copy(tmp_path / 'bag', tmp_path / 'crashed')
    writer.close()
    assert bag_is_unfinished(crashed) and not bag_is_unfinished(tmp_path / 'bag')
    with pytest.raises(BagError):
        list(read_messages(crashed))
    result = reindex_bag(crashed)
    assert result.counts == {TOPIC: 300}
    assert (result.start_ns, result.end_ns) == (0, 299_000_000)
    messages = list(read_messages(crashed))
    assert len(messages) == 300 and messages[-1][1] == 299_000_000
    assert messages[0][2].effort.tolist() == [1.0, 2.0]
    # a finished bag is not "reindexed" (nothing to do, nothing touched)
    with pytest.raises(BagError, match='not an unfinished'):
        reindex_bag(tmp_path / 'bag')


def test_a_record_cut_in_the_middle_is_dropped_and_the_rest_kept(tmp_path):
    writer = open_writer(tmp_path / 'bag')
    connection = writer.add_connection(TOPIC, TYPE, typestore=typestore())
    raw = _status_bytes()
    for k in range(100):
        writer.write(connection, k, raw)
    flush_writer(writer)
    size = (tmp_path / 'bag' / 'bag.mcap').stat().st_size
    for k in range(100, 200):
        writer.write(connection, k, raw)
    flush_writer(writer)
    crashed = _crash_copy(tmp_path / 'bag', tmp_path / 'crashed')
    writer.close()
    mcap = crashed / 'bag.mcap'
    with mcap.open('r+b') as handle:        # the second chunk half on disk
        handle.truncate(size + (mcap.stat().st_size - size) // 2)
    result = reindex_bag(crashed)
    assert result.counts == {TOPIC: 100} and result.discarded_bytes > 0
    assert len(list(read_messages(crashed))) == 100


def test_the_mcap_reader_opens_a_reindexed_bag(tmp_path):
    from mcap.reader import make_reader

    writer = open_writer(tmp_path / 'bag')
    connection = writer.add_connection(TOPIC, TYPE, typestore=typestore())
    for k in range(10):
        writer.write(connection, k, _status_bytes())
    flush_writer(writer)
    crashed = _crash_copy(tmp_path / 'bag', tmp_path / 'crashed')
    writer.close()
    reindex_bag(crashed)
    with (crashed / 'crashed.mcap').open('rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == 10
    reader = Reader(crashed)
    reader.open()
    assert reader.message_count == 10
    reader.close()


def test_brachiation_record_killed_leaves_a_bag_that_reindex_recovers(tmp_path, domain_id):
    """The recorder process itself, kill -9 while a publisher sends at 1 kHz: after
    ``--reindex`` the bag holds every message up to at most 1 s before the kill."""
    bag = tmp_path / 'bag'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    publisher = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=env,
                                 stdout=subprocess.PIPE, text=True)
    recorder = subprocess.Popen([sys.executable, '-m', 'brachiation_experiments.recorder',
                                 'chatter', '--out', str(bag)], env=env, cwd=REPO_ROOT,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert publisher.stdout.readline().strip() == 'publishing'
        deadline = time.monotonic() + 120
        while not (bag / 'bag.mcap').exists() or (bag / 'bag.mcap').stat().st_size < 50_000:
            assert time.monotonic() < deadline and recorder.poll() is None, 'no recording'
            time.sleep(0.1)
        time.sleep(1.0)
        killed_ns = time.time_ns()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=30)
    finally:
        for process in (publisher, recorder):
            if process.poll() is None:
                process.kill()
                process.wait(timeout=30)
    assert bag_is_unfinished(bag)
    code = subprocess.run([sys.executable, '-m', 'brachiation_experiments.recorder',
                           '--reindex', str(bag)], capture_output=True, text=True, timeout=120)
    assert code.returncode == 0, code.stderr
    stamps = [t for _, t, _ in read_messages(bag)]
    assert stamps, 'nothing recovered'
    lost_s = (killed_ns - stamps[-1]) * 1e-9
    assert lost_s <= 1.0, f'{lost_s:.3f} s lost (flush period {FLUSH_PERIOD_NS * 1e-9} s)'


PUBLISHER = """
import rclpy, time
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('chatter_22')
pub = node.create_publisher(String, 'chatter', 10)
print('publishing', flush=True)
k = 0
while rclpy.ok():
    pub.publish(String(data='x' * 200 + str(k)))
    k += 1
    time.sleep(0.001)
"""
