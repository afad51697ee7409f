"""Damaged bags: every tool gives one line with the bag and the cause, none calls them healthy.

The 40 variants are built here from the ventilated sample bag (5 chunks, as recorded) and
from the same messages rewritten in 64 kB chunks (20 each): a file of 8 bytes (the magic
only) and of 0 bytes, truncations at three places in the data and one in the
summary, bit flips in the header, at three places in chunk data, in a message index, in the
summary and in the footer, a falsified ``message_count`` (total and one topic), a binary, a
list-shaped and an alias-bomb ``metadata.yaml``, and a missing ``metadata.yaml`` or storage
file. ``bag info``, ``bag export`` and ``replay`` must exit 1 with exactly one
``error:`` line naming the bag and the cause, and no traceback; ``bag reindex`` must recover
what is intact (checked with the ``mcap`` package's own reader), exit 1 naming what it lost
when data is lost, and leave a bag that ``bag info`` then accepts with the true count.
"""

from pathlib import Path
import shutil
import subprocess
import sys

from mcap.reader import make_reader
import pytest
import yaml

from plate_impact_ros.cli import main as cli_main
from plate_impact_ros.io.bag_reader import BagReader
from plate_impact_ros.io.bag_writer import BagWriter
from test_bag_support import mcap_messages

SAMPLE = Path(__file__).resolve().parent.parent / 'bags' / 'steel_plate_ventilated'
NAME = SAMPLE.name
INFO = yaml.safe_load((SAMPLE / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
MESSAGES = INFO['message_count']
#: the first topic whose count is not the total's (falsified alone)
TOPIC_COUNT = next(topic['message_count'] for topic in INFO['topics_with_message_count']
                   if topic['message_count'] != MESSAGES)


@pytest.fixture(scope='module')
def chunked(tmp_path_factory):
    """Rewrite the sample bag's messages with 64 kB chunks (4 chunks)."""
    path = tmp_path_factory.mktemp('chunked') / NAME
    with BagReader(SAMPLE) as reader, BagWriter(path, chunk_size=64 * 1024,
                                                ros_distro='jazzy') as bag:
        for topic in reader.topics:
            bag.add_topic(topic.name, topic.type, topic.offered_qos_profiles,
                          topic.type_description_hash)
        for message in reader.messages():
            bag.write(message.topic, message.data, message.log_time, message.publish_time)
    return path


def _layout(mcap_path):
    """Chunk indexes and the summary start of an intact file (the mcap package's reader)."""
    with open(mcap_path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        stream.seek(-8 - 29 + 9, 2)
        summary_start = int.from_bytes(stream.read(8), 'little')
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    return chunks, summary_start


def _flip(data, position):
    damaged = bytearray(data)
    damaged[position] ^= 0x10
    return bytes(damaged)


def _variants(source):
    """Yield ``(label, kind, mcap bytes or None, metadata bytes or None)``.

    ``kind`` says what reindex can do: 'data' loses data, 'rebuilt' rewrites the file from an
    intact data section, 'metadata' only rewrites metadata.yaml, 'fatal' cannot reindex.
    """
    mcap_path = source / f'{NAME}_0.mcap'
    data = mcap_path.read_bytes()
    meta = (source / 'metadata.yaml').read_bytes()
    chunks, summary_start = _layout(mcap_path)
    yield '8 bytes', 'fatal', data[:8], meta
    yield '0 bytes', 'fatal', b'', meta
    # three places: the first three chunks, or a quarter, half and three quarters into one
    places = ([(k, c, 0.5) for k, c in enumerate(chunks[:3])] if len(chunks) > 2 else
              [(0, chunks[0], f) for f in (0.25, 0.5, 0.75)])
    for k, chunk, fraction in places:
        cut = chunk.chunk_start_offset + int(chunk.chunk_length * fraction)
        yield f'cut in chunk {k} at {fraction:g}', 'data', data[:cut], meta
    yield 'cut in the summary', 'rebuilt', data[:(summary_start + len(data)) // 2], meta
    yield 'flip in the header', 'rebuilt', _flip(data, 20), meta
    places = ([(k, chunks[k], 1 / 3) for k in (0, len(chunks) // 2, len(chunks) - 1)]
              if len(chunks) > 2 else [(0, chunks[0], f) for f in (0.1, 0.5, 0.9)])
    for k, chunk, fraction in places:
        inside = chunk.chunk_start_offset + chunk.chunk_length - int(
            chunk.compressed_size * fraction)
        yield f'flip in chunk {k} data at {fraction:.2g}', 'data', _flip(data, inside), meta
    index_at = chunks[0].chunk_start_offset + chunks[0].chunk_length + 20
    yield 'flip in a message index', 'rebuilt', _flip(data, index_at), meta
    yield 'flip in the summary', 'rebuilt', _flip(data, summary_start + 30), meta
    yield 'flip in the footer', 'rebuilt', _flip(data, len(data) - 8 - 12), meta
    text = meta.decode()
    yield 'message_count falsified', 'metadata', data, text.replace(
        f'message_count: {MESSAGES}\n', 'message_count: 1999\n', 1).encode()
    yield 'topic count falsified', 'metadata', data, text.replace(
        f'message_count: {TOPIC_COUNT}\n', f'message_count: {TOPIC_COUNT - 1}\n', 1).encode()
    yield 'binary metadata.yaml', 'metadata', data, bytes(range(256)) * 4
    yield 'metadata.yaml a list', 'metadata', data, b'- 1\n- 2\n'
    bomb = '\n'.join(['a: &a [x, x, x, x, x, x, x, x, x]'] + [
        f'{chr(97 + i)}: &{chr(97 + i)} [' + ', '.join([f'*{chr(96 + i)}'] * 9) + ']'
        for i in range(1, 9)])
    yield 'metadata.yaml alias bomb', 'metadata', data, bomb.encode()
    yield 'no metadata.yaml', 'metadata', data, None
    yield 'no storage file', 'fatal', None, meta


def _make(root, label, mcap, meta):
    bag = root / label.replace(' ', '_').replace('.', '_') / NAME
    bag.mkdir(parents=True)
    if mcap is not None:
        (bag / f'{NAME}_0.mcap').write_bytes(mcap)
    if meta is not None:
        (bag / 'metadata.yaml').write_bytes(meta)
    return bag


def _run(capsys, args):
    code = cli_main(args)          # a traceback would raise here and fail the test
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip().splitlines()


@pytest.mark.parametrize('base', ['sample', 'chunked'])
def test_damaged_bags_are_refused_with_one_line(tmp_path, capsys, chunked, base):
    source = SAMPLE if base == 'sample' else chunked
    results = []
    for label, kind, mcap, meta in _variants(source):
        bag = _make(tmp_path, label, mcap, meta)
        commands = [['bag', 'info', str(bag)],
                    ['bag', 'export', str(bag), '--csv', str(bag.parent / 'csv')],
                    ['replay', str(bag), '--rate', '1000']]
        for args in commands:
            code, out, err = _run(capsys, args)
            results.append((label, args[1], code, err))
            assert code == 1, (label, args, out, err)
            assert len(err) == 1 and err[0].startswith('error: cannot '), (label, args, err)
            assert str(bag) in err[0], (label, args, err)
            assert 'unexpected' not in err[0], (label, args, err)   # a named cause
            assert not (bag.parent / 'csv').exists() or not any((bag.parent / 'csv').iterdir())
    assert len(results) == 3 * 20


CAUSES = {
    '8 bytes': 'no readable MCAP header', '0 bytes': 'not an MCAP file',
    'message_count falsified': f'says message_count 1999 but the storage files hold {MESSAGES}',
    'topic count falsified': f'says {TOPIC_COUNT - 1} messages on',
    'binary metadata.yaml': 'not UTF-8 text', 'metadata.yaml a list': 'not a YAML map',
    'metadata.yaml alias bomb': 'expands to more than', 'no metadata.yaml': 'no metadata.yaml',
    'no storage file': 'is missing', 'flip in the summary': 'the summary section (byte',
    'flip in the footer': 'the summary section (byte',
    'flip in the header': 'has no readable MCAP header',
    'flip in a message index': 'the data section fails its CRC',
    # a cut anywhere ends the file before its summary and footer
    'cut in the summary': 'has no readable summary or footer',
}


def _cause(label):
    if label.startswith('cut in chunk'):
        return 'has no readable summary or footer'
    if label.startswith('flip in chunk'):        # the chunk's own CRC, named by its number
        return 'fails its check (CRCValidationError'
    return CAUSES[label]


def test_each_cause_is_named(tmp_path, capsys, chunked):
    # the message without the bag's path (its directory is named after the label, which
    # would otherwise put the expected words in every message)
    for label, _kind, mcap, meta in _variants(chunked):
        bag = _make(tmp_path, label, mcap, meta)
        code, _out, err = _run(capsys, ['bag', 'info', str(bag)])
        assert code == 1
        assert _cause(label) in err[0].replace(str(bag), '<bag>'), (label, err)


@pytest.mark.parametrize('base', ['sample', 'chunked'])
def test_reindex_recovers_what_is_intact_and_names_what_is_lost(
        tmp_path, capsys, chunked, base):
    source = SAMPLE if base == 'sample' else chunked
    intact = mcap_messages(source / f'{NAME}_0.mcap')
    assert len(intact) == MESSAGES
    chunks, _ = _layout(source / f'{NAME}_0.mcap')
    for label, kind, mcap, meta in _variants(source):
        bag = _make(tmp_path, label, mcap, meta)
        code, out, err = _run(capsys, ['bag', 'reindex', str(bag)])
        if kind == 'fatal':
            assert code == 1 and len(err) == 1 and str(bag) in err[0], (label, err)
            continue
        assert code == (1 if kind == 'data' else 0), (label, out, err)
        recovered = mcap_messages(bag / f'{NAME}_0.mcap')   # every CRC checked
        if kind == 'data':
            assert code == 1, (label, out, err)
            assert len(err) == 1 and str(bag) in err[0] and 'not recovered' in err[0], err
            # what is left are exactly the intact chunks' messages, in order
            lost = [c for c in chunks if not _chunk_intact(c, mcap, source)]
            assert lost, label
            kept = [m for m in intact if not any(
                c.message_start_time <= m[2] <= c.message_end_time for c in lost)]
            assert recovered == kept, label
            assert len(recovered) < MESSAGES
            assert (bag / f'{NAME}_0.mcap.truncated').read_bytes() == mcap   # kept
        else:
            assert code == 0, (label, out, err)
            assert recovered == intact, label
            if kind == 'rebuilt':
                assert 'note: ' in out and 'rebuilt' in out, (label, out)
        # the bag is consistent now: info checks every CRC and prints the true count
        code, out, err = _run(capsys, ['bag', 'info', str(bag)])
        assert code == 0, (label, err)
        assert f'Messages:          {len(recovered)}' in out


def _chunk_intact(chunk, damaged, source):
    """Whether the bytes of ``chunk`` in the damaged file equal the intact file's."""
    original = (source / f'{NAME}_0.mcap').read_bytes()
    start, end = chunk.chunk_start_offset, chunk.chunk_start_offset + chunk.chunk_length
    return len(damaged) >= end and damaged[start:end] == original[start:end]


def test_info_no_check_says_so(tmp_path, capsys):
    bag = tmp_path / NAME
    shutil.copytree(SAMPLE, bag)
    code, out, _err = _run(capsys, ['bag', 'info', '--no-check', str(bag)])
    assert code == 0
    assert out.rstrip().splitlines()[-1].startswith('Check:             not done (--no-check)')
    code, out, _err = _run(capsys, ['bag', 'info', str(bag)])
    assert code == 0 and 'Check:' not in out and f'Messages:          {MESSAGES}' in out


def test_command_line_has_no_traceback(tmp_path):
    """The installed entry point, in a process of its own, on the 8-byte and binary cases."""
    eight = _make(tmp_path, '8', SAMPLE.joinpath(f'{NAME}_0.mcap').read_bytes()[:8],
                  SAMPLE.joinpath('metadata.yaml').read_bytes())
    binary = _make(tmp_path, 'bin', SAMPLE.joinpath(f'{NAME}_0.mcap').read_bytes(),
                   bytes(range(256)))
    for bag in (eight, binary):
        for tool in ('info', 'reindex'):
            result = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bag', tool,
                                     str(bag)], capture_output=True, text=True, timeout=60)
            assert 'Traceback' not in result.stderr
            if bag is eight or tool == 'info':
                assert result.returncode == 1, result.stderr
                lines = result.stderr.strip().splitlines()
                assert len(lines) == 1 and str(bag) in lines[0], lines
            else:   # reindex rewrites the binary metadata.yaml from the intact data
                assert result.returncode == 0, result.stderr
