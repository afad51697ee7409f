"""The reader returns what was written, and refuses foreign or damaged files clearly."""

from mcap.reader import make_reader
from mcap.writer import Writer
import pytest

from plate_impact_ros.io.bag_reader import BagFormatError, BagReader
from plate_impact_ros.io.bag_writer import BagWriter
from test_bag_support import cdr, T0, text, wrench

WRENCH = 'geometry_msgs/msg/WrenchStamped'


def _bag(tmp_path, compression='none', name='bag'):
    records = []
    with BagWriter(tmp_path / name, compression=compression) as writer:
        writer.add_topic('/slam/wrench', WRENCH)
        writer.add_topic('/trigger', 'std_msgs/msg/String')
        # written out of log-time order on purpose: the reader sorts by log time
        for i in (0, 2, 1, 4, 3):
            data = cdr(wrench(i))
            writer.write('/slam/wrench', data, T0 + i * 1000, T0 + i * 1000 - 1)
            records.append(('/slam/wrench', data, T0 + i * 1000, T0 + i * 1000 - 1))
        writer.write('/trigger', cdr(text(9)), T0 + 2500)
        records.append(('/trigger', cdr(text(9)), T0 + 2500, T0 + 2500))
    return tmp_path / name, sorted(records, key=lambda r: r[2])


def _read(path, **kwargs):
    with BagReader(path) as reader:
        return [(m.topic, m.data, m.log_time, m.publish_time)
                for m in reader.messages(**kwargs)]


def test_directory_and_single_file_read_the_same(tmp_path):
    bag, records = _bag(tmp_path)
    assert _read(bag) == records
    assert _read(bag / 'bag_0.mcap') == records
    assert _read(bag, topics=['/trigger']) == [r for r in records if r[0] == '/trigger']
    assert _read(bag, start_time=T0 + 2000) == [r for r in records if r[2] >= T0 + 2000]
    with BagReader(bag / 'bag_0.mcap') as reader:  # metadata from the summary alone
        topics = {t.name: t.message_count for t in reader.topics}
        assert topics == {'/slam/wrench': 5, '/trigger': 1}
        assert reader.metadata.starting_time == T0 and reader.metadata.duration == 4000
        assert reader.schemas[WRENCH].encoding == 'ros2msg'


def test_foreign_files_are_refused_clearly(tmp_path):
    text_file = tmp_path / 'notes.txt'
    text_file.write_text('hello\n')
    with pytest.raises(BagFormatError, match='not an MCAP file'):
        BagReader(text_file)
    with pytest.raises(FileNotFoundError, match='does not exist'):
        BagReader(tmp_path / 'missing')
    other = tmp_path / 'other.mcap'
    with open(other, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros1', library='test')
        writer.finish()
    with pytest.raises(BagFormatError, match="profile 'ros1', not a ROS 2 bag"):
        BagReader(other)
    empty_dir = tmp_path / 'no_metadata'
    empty_dir.mkdir()
    with pytest.raises(BagFormatError, match='no metadata.yaml.*reindex'):
        BagReader(empty_dir)
    bad_yaml = tmp_path / 'bad_yaml'
    bad_yaml.mkdir()
    (bad_yaml / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 9\n')
    with pytest.raises(BagFormatError, match='requires storage_identifier'):
        BagReader(bad_yaml)


def test_truncated_file_points_to_reindex(tmp_path):
    bag, _records = _bag(tmp_path)
    path = bag / 'bag_0.mcap'
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(BagFormatError, match='bag reindex'):
        BagReader(bag)


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_corrupted_chunk_is_an_error_not_garbage(tmp_path, compression):
    bag, _records = _bag(tmp_path, compression)
    path = bag / 'bag_0.mcap'
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[0]
    # a byte in the middle of the chunk's (compressed) records
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(BagFormatError, match='corrupted'):
        _read(bag)
