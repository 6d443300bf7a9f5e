"""A recorded run shows the robot: markers and robot description in the bag (decoded the way
Foxglove decodes MCAP), animation.gif beside the plots, and brachiation-animate on the bag."""
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from brachiation_model.kinematics import link_points, planar_to_world
from conftest import CONFIG_DIR, acquire_domain_id, release_domain_id

DURATION = 0.4  # [s] of simulated time: 13 marker arrays at 30 Hz, 6 animation frames (80 ms)
SCENARIO = {
    'name': 'viz_test', 'description': 'short run for the visualisation tests',
    'duration': DURATION, 'control_period': 0.001, 'time_mode': 'lockstep',
    'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                  {'t': 0.2, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}],
}


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    """One short lockstep run of the three nodes over DDS, with its outputs (shared)."""
    from brachiation_experiments.run import run_scenario
    from brachiation_experiments.scenario import validate_scenario

    domain, lock = acquire_domain_id()
    try:
        scenario = validate_scenario(SCENARIO)
        result = run_scenario(scenario, tmp_path_factory.mktemp('viz') / 'run', progress=False,
                              domain_id=domain)
    finally:
        release_domain_id(lock)
    return scenario, result


def _mcap_messages(bag_path: Path, topics):
    """``[(topic, decoded)]`` read and decoded by Foxglove's mcap + mcap_ros2 libraries."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = bag_path.glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        decoded = [(channel.topic, message)
                   for _, channel, _, message in reader.iter_decoded_messages(topics=topics)]
    return summary, decoded


PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def _fields(text: str, package: str) -> list[str]:
    """Field and constant lines of a .msg text, comments and blank lines dropped, with types of
    the same package qualified (``MultiArrayLayout`` -> ``std_msgs/MultiArrayLayout``) and
    field defaults dropped (rosbags writes none; they are not part of the CDR layout)."""
    fields = []
    for line in text.splitlines():
        line = re.sub(r'\s+', ' ', line.split('#')[0]).strip()
        if not line:
            continue
        kind, _, rest = line.partition(' ')
        base = re.split(r'[\[<]', kind)[0]
        if base not in PRIMITIVES and '/' not in base:
            kind = f'{package}/{kind}'
        if '=' not in rest:   # a field: its default value does not change the wire format
            rest = rest.split(' ')[0]
        fields.append(f'{kind} {rest}')
    return fields


def test_mcap_schemas_are_the_standard_ros2msg_definitions(recorded_run):
    _, result = recorded_run
    summary, _ = _mcap_messages(result.bag_path, [])
    share = Path(sys.prefix) / 'share'
    schemas = {schema.name: schema for schema in summary.schemas.values()}
    channels = {channel.topic: channel for channel in summary.channels.values()}
    for topic, type_name in (('/robot_markers', 'visualization_msgs/msg/MarkerArray'),
                             ('/robot_description', 'std_msgs/msg/String'),
                             ('/ground_truth/joint_states', 'sensor_msgs/msg/JointState')):
        channel = channels[topic]
        schema = summary.schemas[channel.schema_id]
        assert (schema.name, schema.encoding, channel.message_encoding) == \
            (type_name, 'ros2msg', 'cdr'), topic
    for schema in schemas.values():
        if schema.name.startswith('brachiation_msgs/'):
            continue
        sections = schema.data.decode().split('=' * 80 + '\n')
        package, _, name = schema.name.split('/')
        expected = {f'{package}/{name}': sections[0]}
        for section in sections[1:]:
            header, _, body = section.partition('\n')
            assert header.startswith('MSG: '), header
            expected[header[5:]] = body
        for type_name, body in expected.items():
            package, name = type_name.split('/')
            msg_file = share / package / 'msg' / f'{name}.msg'
            assert _fields(body, package) == _fields(msg_file.read_text(), package), \
                f'{schema.name}: section {type_name} differs from {msg_file}'


def test_bag_has_the_robot_markers_and_description(recorded_run):
    from brachiation_experiments.bag_analysis import run_data_from_bag
    from brachiation_model.urdf import robot_urdf

    scenario, result = recorded_run
    _, messages = _mcap_messages(result.bag_path, ['/robot_markers', '/robot_description'])
    descriptions = [m.data for topic, m in messages if topic == '/robot_description']
    assert descriptions == [robot_urdf(scenario.plant_params())]
    arrays = [m for topic, m in messages if topic == '/robot_markers']
    assert len(arrays) == round(DURATION * 30) + 1, 'one array per 1/30 s of simulated time'
    run = run_data_from_bag(result.bag_path)
    for k, array in enumerate(arrays):
        links = [m for m in array.markers if m.id == 1][0]
        stamp = links.header.stamp.sec + 1e-9 * links.header.stamp.nanosec
        assert stamp == pytest.approx(k / 30, abs=1.1e-3), 'stamped with simulated time'
        assert links.header.frame_id == 'world'
        row = int(np.argmin(np.abs(run.t - stamp)))
        assert abs(run.t[row] - stamp) < 1e-9, 'a ground-truth sample at the same stamp'
        pivot, elbow, gripper, tail = planar_to_world(
            link_points(run.x[row, 0::2], scenario.plant_params()))
        points = np.array([[p.x, p.y, p.z] for p in links.points])
        np.testing.assert_allclose(points, [pivot, elbow, elbow, gripper, elbow, tail],
                                   atol=1e-12)


def test_run_writes_the_animation(recorded_run):
    _, result = recorded_run
    gif = result.out_dir / 'animation.gif'
    with Image.open(gif) as image:
        assert image.format == 'GIF' and image.size == (480, 360)
        assert image.n_frames == int(DURATION / 0.08 + 1e-9) + 1, 'a frame every 80 ms, from 0'
        assert image.info['duration'] == 80, 'played at real time'
        image.seek(image.n_frames - 1)
        assert len(np.unique(np.asarray(image.convert('RGB')).reshape(-1, 3), axis=0)) > 8, \
            'something drawn'
    assert gif.stat().st_size < 200_000
    assert '![robot](animation.gif)' in (result.out_dir / 'report.md').read_text()
    import imageio_ffmpeg   # pinned: the MP4 beside the GIF, the same frames at the same rate

    mp4 = result.out_dir / 'animation.mp4'
    assert mp4.read_bytes()[4:8] == b'ftyp', 'an MP4 container'
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert frames == image.n_frames and abs(seconds - image.n_frames * 0.08) < 0.1


def test_animation_worker_writes_what_the_parent_writes(recorded_run, tmp_path, monkeypatch):
    """The GIF/MP4 that write_run_outputs gets from its worker process (a free core) are byte
    for byte the ones rendered in the parent, and a failing worker raises with its error."""
    from brachiation_experiments import run_outputs as report
    from brachiation_experiments.bag_analysis import run_data_from_bag

    scenario, result = recorded_run
    monkeypatch.setattr(report, 'a_core_is_free', lambda: True)
    out = tmp_path / 'worker'
    out.mkdir()
    report.write_run_outputs(scenario, result.bag_path, out)
    assert not list(out.glob('*.pickle')), 'the job file is removed'
    assert '![robot](animation.gif)' in (out / 'report.md').read_text()
    parent = tmp_path / 'parent.gif'
    report._render_animation(run_data_from_bag(result.bag_path), scenario.plant_params(), parent,
                             report.run_title(scenario))
    assert (out / 'animation.gif').read_bytes() == parent.read_bytes()
    assert (out / 'animation.mp4').read_bytes() == parent.with_suffix('.mp4').read_bytes()
    worker = report.AnimationWorker(tmp_path)
    worker.submit('not', 'a', 'run', 'title')
    with pytest.raises(RuntimeError, match='animation worker failed'):
        worker.wait()


def test_animate_command_on_the_bag(recorded_run, tmp_path, capsys):
    from brachiation_experiments.animation import main

    _, result = recorded_run
    out = tmp_path / 'slow.gif'
    assert main([str(result.bag_path), '--out', str(out), '--start', '0.1', '--end', '0.3',
                 '--speed', '0.5', '--estimate']) == 0
    assert 'lengths from robot_description' in capsys.readouterr().out
    with Image.open(out) as image:
        assert image.n_frames == 6, '0.2 s at half speed, 80 ms a frame: 0.1, 0.14, ... 0.3'
    assert main([str(result.bag_path), '--out', str(tmp_path / 'x.gif'), '--start', '5']) == 2
    assert 'empty time window' in capsys.readouterr().err
    assert main([str(tmp_path / 'no_bag'), '--out', str(tmp_path / 'y.gif')]) == 2
    error = capsys.readouterr().err
    assert 'no_bag' in error and 'metadata.yaml' in error
    assert main([str(result.bag_path), '--out', str(tmp_path / 'z.gif'), '--speed', '0']) == 2
    assert '--speed' in capsys.readouterr().err


def test_foxglove_layout_uses_recorded_topics():
    import json

    from brachiation_experiments.graph import TOPIC_TYPES

    layout = json.loads((CONFIG_DIR / 'foxglove' / 'brachiation.json').read_text())
    panels = layout['configById']
    assert {key.split('!')[0] for key in panels} >= {'3D', 'Plot', 'RawMessages'}
    recorded = {'/' + topic for topic in TOPIC_TYPES}
    three_d = next(config for key, config in panels.items() if key.startswith('3D!'))
    assert set(three_d['topics']) <= recorded and '/robot_markers' in three_d['topics']
    assert three_d['followTf'] == 'world'
    paths = [path['value'] for config in panels.values() for path in config.get('paths', [])]
    paths += [config['topicPath'] for config in panels.values() if 'topicPath' in config]
    for path in paths:
        assert path.split('.')[0] in recorded, f'{path}: topic not recorded by brachiation-run'
    placed = re.findall(r'"([^"]+![^"]+)"', json.dumps(layout['layout']))
    assert set(placed) == set(panels), 'every panel is placed in the layout tree'


def test_the_plots_envelope_keeps_every_buckets_extremes_in_time_order():
    from brachiation_experiments.run_outputs import envelope

    rng = np.random.default_rng(3)
    t = np.arange(40_001) * 1e-3
    y = np.cumsum(rng.normal(size=t.size))
    y[1000:1300] = np.nan                      # a gap
    t_kept, y_kept = envelope(t, y, buckets=1500)
    assert len(t_kept) <= 3000 and np.all(np.diff(t_kept) > 0)
    size = -(-t.size // 1500)
    for start in range(0, t.size, size):
        chunk = y[start:start + size]
        kept = y_kept[(t_kept >= t[start]) & (t_kept <= t[min(start + size, t.size) - 1])]
        if np.all(np.isnan(chunk)):
            assert np.all(np.isnan(kept))
        else:
            assert np.nanmax(chunk) in kept and np.nanmin(chunk) in kept
    short_t, short_y = envelope(t[:5000], y[:5000], buckets=1500)
    assert short_t is t[:5000].base or np.array_equal(short_t, t[:5000])
    np.testing.assert_array_equal(short_y, y[:5000])
