"""The bag writer produces rosbag2 Jazzy's MCAP layout, read back by independent readers.

No ROS context: the messages are serialized with rclpy.serialization and the QoS profiles are
built from rclpy.qos objects, which both work without rclpy.init().
"""

import os
import subprocess
import sys
import textwrap

from mcap.reader import make_reader
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
import yaml

from plate_impact_ros.io import qos as qos_io
from plate_impact_ros.io.bag_writer import BagExistsError, BagWriter
from plate_impact_ros.io.reindex import reindex
from test_bag_support import cdr, mcap_messages, rosbags_messages, T0, text, wrench

WRENCH = 'geometry_msgs/msg/WrenchStamped'
STRING = 'std_msgs/msg/String'
WRENCH_HASH = 'RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77'
# rosbag2's convert<BagMetadata>::encode order (ros-interfaces.md 2.2).
ENCODE_ORDER = ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                'topics_with_message_count', 'compression_format', 'compression_mode',
                'relative_file_paths', 'files', 'custom_data', 'ros_distro']
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']


def _write_sample(path, compression='none', chunk_size=1024 * 1024):
    """Return (expected records, QoS maps); 6 wrenches and 3 strings, interleaved."""
    reliable = qos_io.profile_to_dict(QoSProfile(depth=10))
    latched = qos_io.profile_to_dict(
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    sensor = qos_io.profile_to_dict(qos_profile_sensor_data)
    expected = []
    with BagWriter(path, compression=compression, chunk_size=chunk_size,
                   ros_distro='jazzy', custom_data={'case': 'steel'}) as bag:
        bag.add_topic('/slam/wrench', WRENCH, [reliable, sensor])
        bag.add_topic('/trigger', STRING, [latched])
        for i in range(6):
            data = cdr(wrench(i))
            # log (receive) time 1 ms after the publish (send) time
            bag.write('/slam/wrench', data, T0 + i * 10_000_000 + 1_000_000,
                      T0 + i * 10_000_000)
            expected.append(('/slam/wrench', data, T0 + i * 10_000_000 + 1_000_000,
                             T0 + i * 10_000_000))
            if i % 2:
                data = cdr(text(i))
                bag.write('/trigger', data, T0 + i * 10_000_000 + 5_000_000)
                expected.append(('/trigger', data, T0 + i * 10_000_000 + 5_000_000,
                                 T0 + i * 10_000_000 + 5_000_000))
    return expected, (reliable, latched, sensor)


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_mcap_records_are_rosbag2s(tmp_path, compression):
    bag = tmp_path / 'impact'
    expected, (reliable, latched, sensor) = _write_sample(bag, compression)
    assert sorted(os.listdir(bag)) == ['impact_0.mcap', 'metadata.yaml']
    path = bag / 'impact_0.mcap'
    # every record, CRCs validated (chunks and data section)
    assert mcap_messages(path) == expected
    with open(path, 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {WRENCH, STRING}
        assert all(s.encoding == 'ros2msg' for s in schemas.values())
        assert schemas[WRENCH].data.decode().count('\nMSG: ') == 4
        channels = {c.topic: c for c in summary.channels.values()}
        assert {c.message_encoding for c in channels.values()} == {'cdr'}
        wrench_meta = channels['/slam/wrench'].metadata
        assert set(wrench_meta) == {'offered_qos_profiles', 'topic_type_hash'}
        assert wrench_meta['topic_type_hash'] == WRENCH_HASH
        assert yaml.safe_load(wrench_meta['offered_qos_profiles']) == [reliable, sensor]
        assert wrench_meta['offered_qos_profiles'].startswith(
            '- history: keep_last\n  depth: 10\n')
        assert yaml.safe_load(channels['/trigger'].metadata['offered_qos_profiles']) == [latched]
        stats = summary.statistics
        assert stats.message_count == 9 and stats.schema_count == 2 and stats.channel_count == 2
        assert stats.channel_message_counts == {channels['/slam/wrench'].id: 6,
                                                channels['/trigger'].id: 3}
        assert stats.message_start_time == T0 + 1_000_000
        assert stats.message_end_time == T0 + 50_000_000 + 5_000_000
        assert summary.chunk_indexes and all(
            c.compression == ('' if compression == 'none' else compression)
            for c in summary.chunk_indexes)
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    # the rosbag2 record at open (empty) and at close (the metadata.yaml document)
    assert len(records) == 2
    assert yaml.safe_load(records[0].metadata['serialized_metadata'])['message_count'] == 0
    final = yaml.safe_load(records[1].metadata['serialized_metadata'])
    on_disk = yaml.safe_load((bag / 'metadata.yaml').read_text())
    assert final == on_disk['rosbag2_bagfile_information']


def test_metadata_yaml_is_version_9_in_encode_order(tmp_path):
    bag = tmp_path / 'impact'
    _expected, (reliable, latched, sensor) = _write_sample(bag)
    document = yaml.safe_load((bag / 'metadata.yaml').read_text())
    assert list(document) == ['rosbag2_bagfile_information']
    info = document['rosbag2_bagfile_information']
    assert list(info) == ENCODE_ORDER
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 9
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0 + 1_000_000}
    assert info['duration'] == {'nanoseconds': 54_000_000}
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert topics['/slam/wrench']['message_count'] == 6
    assert topics['/trigger']['message_count'] == 3
    meta = topics['/slam/wrench']['topic_metadata']
    assert list(meta) == ['name', 'type', 'serialization_format', 'offered_qos_profiles',
                          'type_description_hash']
    assert meta['type'] == WRENCH and meta['serialization_format'] == 'cdr'
    assert meta['type_description_hash'] == WRENCH_HASH
    # v9: a sequence of maps with string policies, keys in rosbag2's order
    assert meta['offered_qos_profiles'] == [reliable, sensor]
    assert list(meta['offered_qos_profiles'][0]) == QOS_KEYS
    assert meta['offered_qos_profiles'][1]['reliability'] == 'best_effort'
    latched_map = topics['/trigger']['topic_metadata']['offered_qos_profiles'][0]
    assert latched_map['durability'] == 'transient_local' and latched_map['depth'] == 1
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['relative_file_paths'] == ['impact_0.mcap']
    assert info['files'] == [{'path': 'impact_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0 + 1_000_000},
                              'duration': {'nanoseconds': 54_000_000}, 'message_count': 9}]
    assert info['custom_data'] == {'case': 'steel'} and info['ros_distro'] == 'jazzy'


def test_rosbags_decodes_every_message(tmp_path):
    bag = tmp_path / 'impact'
    _write_sample(bag, 'zstd')
    read = rosbags_messages(bag)
    wrenches = [m for topic, _t, m, _ts in read if topic == '/slam/wrench']
    strings = [m.data for topic, _t, m, _ts in read if topic == '/trigger']
    assert [w.wrench.force.z for w in wrenches] == [1000.0 + 0.5 * i for i in range(6)]
    assert [w.wrench.torque.y for w in wrenches] == [-2.25 * i for i in range(6)]
    assert [(w.header.stamp.sec, w.header.stamp.nanosec) for w in wrenches] == [
        (100 + i, 1000 * i) for i in range(6)]
    assert {w.header.frame_id for w in wrenches} == {'plate'}
    assert strings == ['trigger 1', 'trigger 3', 'trigger 5']


def test_infinite_durations_as_rosbag2_writes_them():
    from rclpy.duration import Infinite
    profile = qos_io.profile_to_dict(QoSProfile(depth=5, deadline=Infinite))
    assert profile['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert qos_io.duration_from_dict(profile['deadline']) == 2 ** 63 - 1


def test_existing_bag_is_never_overwritten(tmp_path):
    bag = tmp_path / 'impact'
    _write_sample(bag)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    with pytest.raises(BagExistsError, match='already exists'):
        BagWriter(bag)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagExistsError):
        BagWriter(tmp_path / 'empty')
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    assert list((tmp_path / 'empty').iterdir()) == []


def test_bad_options_name_the_parameter(tmp_path):
    with pytest.raises(ValueError, match='compression'):
        BagWriter(tmp_path / 'a', compression='gzip')
    with pytest.raises(ValueError, match='flush_period'):
        BagWriter(tmp_path / 'b', flush_period=-1)
    assert not (tmp_path / 'a').exists() and not (tmp_path / 'b').exists()
    with BagWriter(tmp_path / 'c') as bag:
        with pytest.raises(KeyError, match='/nowhere'):
            bag.write('/nowhere', b'\x00\x01\x00\x00', T0)
        bag.add_topic('/t', STRING)
        with pytest.raises(ValueError, match='already recorded with type'):
            bag.add_topic('/t', WRENCH)


def test_disk_error_is_raised_with_the_path(tmp_path):
    """A real write failure: the file-size limit (EFBIG) stands in for a full disk."""
    script = textwrap.dedent(f"""
        import resource, signal
        from plate_impact_ros.io.bag_writer import BagWriter, BagWriteError
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
        bag = BagWriter({str(tmp_path / 'full')!r}, flush_period=0)
        bag.add_topic('/t', 'std_msgs/msg/String')
        try:
            for i in range(10000):
                bag.write('/t', bytes(100), 1000 + i)
        except BagWriteError as error:
            print('BagWriteError', i, error)
        else:
            print('no error')
        """)
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('BagWriteError'), result.stdout + result.stderr
    assert str(tmp_path / 'full' / 'full_0.mcap') in result.stdout
    # it failed near the 20 kB limit: ~100 messages of 100 B plus record overhead
    written = int(result.stdout.split()[1])
    assert 20 < written < 200
    # Nothing that reached the disk is lost: flush_period=0 completed a chunk per message, so
    # reindex recovers every message before the failing one (and that one too if only its
    # message index was cut off).
    result = reindex(tmp_path / 'full')
    recovered = mcap_messages(tmp_path / 'full' / 'full_0.mcap')
    assert len(recovered) in (written, written + 1)
    assert recovered == [('/t', bytes(100), 1000 + i, 1000 + i) for i in range(len(recovered))]
    assert result.metadata.message_count == len(recovered)


@pytest.mark.parametrize('environment, distro', [(None, 'jazzy'), ('rolling', 'rolling')])
def test_the_ros_distro_of_a_bag_without_one_given(tmp_path, monkeypatch, environment, distro):
    # rosbag2 takes $ROS_DISTRO; where it is unset (the PyPI wheels, outside make), the
    # installed wheels' metapackage ros-<distro>-rclpy names it (requirements.txt: jazzy)
    if environment is None:
        monkeypatch.delenv('ROS_DISTRO', raising=False)
    else:
        monkeypatch.setenv('ROS_DISTRO', environment)
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/trigger', STRING, [qos_io.profile_to_dict(QoSProfile(depth=1))])
    document = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert document['rosbag2_bagfile_information']['ros_distro'] == distro
