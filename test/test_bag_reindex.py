"""A truncated MCAP (recorder killed) is recovered by reindex with every complete chunk.

The expected messages are worked out from the intact file's own chunk index (which chunks end
before the cut), independently of the reindexer's record scan.
"""

import shutil

from mcap.reader import make_reader
import pytest
import yaml

from plate_impact_ros.io.bag_reader import BagFormatError, BagReader
from plate_impact_ros.io.bag_writer import BagWriter
from plate_impact_ros.io.reindex import reindex
from test_bag_support import cdr, mcap_messages, rosbags_messages, T0, text, wrench

WRENCH = 'geometry_msgs/msg/WrenchStamped'
STRING = 'std_msgs/msg/String'


def _intact(tmp_path, compression):
    """Write a bag of 40 messages in small chunks; return its file, records and chunks."""
    bag = tmp_path / 'intact'
    records = []
    # 300-byte chunks: a chunk closes after 3-5 wrenches, so there are about 10 chunks.
    with BagWriter(bag, compression=compression, chunk_size=300, ros_distro='jazzy') as writer:
        writer.add_topic('/slam/wrench', WRENCH)
        writer.add_topic('/trigger', STRING)
        for i in range(40):
            topic, message = ('/trigger', text(i)) if i % 4 == 3 else ('/slam/wrench', wrench(i))
            data = cdr(message)
            writer.write(topic, data, T0 + i * 1_000_000, T0 + i * 1_000_000 - 7)
            records.append((topic, data, T0 + i * 1_000_000, T0 + i * 1_000_000 - 7))
    path = bag / 'intact_0.mcap'
    with open(path, 'rb') as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 6
    return path, records, chunks


def _expected(records, chunks, cut):
    """Return the records of the chunks wholly before byte ``cut`` (log times are unique)."""
    complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
    return [r for r in records
            if any(c.message_start_time <= r[2] <= c.message_end_time for c in complete)]


def _truncated_bag(tmp_path, source, cut, name='killed'):
    bag = tmp_path / name
    bag.mkdir()
    (bag / f'{name}_0.mcap').write_bytes(source.read_bytes()[:cut])
    return bag


@pytest.mark.parametrize('compression', ['none', 'zstd'])
@pytest.mark.parametrize('where', ['mid_chunk', 'after_chunk', 'mid_index', 'header_only'])
def test_reindex_recovers_every_complete_chunk(tmp_path, compression, where):
    source, records, chunks = _intact(tmp_path, compression)
    k = len(chunks) // 2
    cut = {'mid_chunk': chunks[k].chunk_start_offset + chunks[k].chunk_length // 2,
           # right after chunk k-1 ends, before its message index records
           'after_chunk': chunks[k - 1].chunk_start_offset + chunks[k - 1].chunk_length,
           'mid_index': chunks[k].chunk_start_offset + chunks[k].chunk_length + 5,
           'header_only': chunks[0].chunk_start_offset + 3}[where]
    expected = _expected(records, chunks, cut)
    if where == 'header_only':
        assert expected == []
    else:
        assert 0 < len(expected) < len(records)
    bag = _truncated_bag(tmp_path, source, cut)
    damaged = (bag / 'killed_0.mcap').read_bytes()
    with pytest.raises(BagFormatError, match='reindex'):
        BagReader(bag)

    result = reindex(bag)

    assert result.recovered == {'killed_0.mcap': len(expected)}
    assert mcap_messages(bag / 'killed_0.mcap') == expected  # CRCs checked
    # the damaged original is kept, byte for byte
    assert (bag / 'killed_0.mcap.truncated').read_bytes() == damaged
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['message_count'] == len(expected)
    assert info['relative_file_paths'] == ['killed_0.mcap']
    assert info['ros_distro'] == 'jazzy'  # from the rosbag2 record written at open
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    if where == 'header_only':
        # the channel records travel in the first chunk, which never reached the disk
        assert counts == {}
    else:
        assert counts == {'/slam/wrench': sum(r[0] == '/slam/wrench' for r in expected),
                          '/trigger': sum(r[0] == '/trigger' for r in expected)}
    if expected:
        assert info['starting_time']['nanoseconds_since_epoch'] == expected[0][2]
        assert info['duration']['nanoseconds'] == expected[-1][2] - expected[0][2]
        decoded = rosbags_messages(bag)
        assert [(topic, ts) for topic, _t, _m, ts in decoded] == [
            (r[0], r[2]) for r in expected]


def test_reindex_of_complete_file_only_rewrites_metadata(tmp_path):
    source, records, _chunks = _intact(tmp_path, 'none')
    bag = tmp_path / 'copy'
    bag.mkdir()
    shutil.copy(source, bag / 'copy_0.mcap')
    original = (bag / 'copy_0.mcap').read_bytes()
    result = reindex(bag)
    assert (bag / 'copy_0.mcap').read_bytes() == original
    assert result.kept_originals == []
    written = yaml.safe_load((bag / 'metadata.yaml').read_text())
    intact = yaml.safe_load((source.parent / 'metadata.yaml').read_text())
    assert written == intact | {'rosbag2_bagfile_information': {
        **intact['rosbag2_bagfile_information'],
        'relative_file_paths': ['copy_0.mcap'],
        'files': [{**intact['rosbag2_bagfile_information']['files'][0],
                   'path': 'copy_0.mcap'}]}}
    assert mcap_messages(bag / 'copy_0.mcap') == records


def test_reindex_refuses_foreign_files(tmp_path):
    bag = tmp_path / 'foreign'
    bag.mkdir()
    (bag / 'foreign_0.mcap').write_text('this is not an MCAP file\n')
    with pytest.raises(BagFormatError, match='not an MCAP file'):
        reindex(bag)
    with pytest.raises(FileNotFoundError, match='no .mcap'):
        reindex(tmp_path)
    with pytest.raises(FileNotFoundError, match='does not exist'):
        reindex(tmp_path / 'nothing')
