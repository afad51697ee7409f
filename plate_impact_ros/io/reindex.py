"""Recover a bag whose recorder was killed: the equivalent of ``ros2 bag reindex``.

A recorder killed outright (SIGKILL, power loss) leaves ``NAME/NAME_0.mcap`` without its
summary and footer, and no ``metadata.yaml``. Every chunk the recorder flushed is complete on
disk (see :class:`~plate_impact_ros.io.bag_writer.BagWriter`, ``flush_period``).
:func:`reindex` reads each storage file record by record, keeps every schema, channel,
``rosbag2`` metadata record and message up to the first incomplete or corrupted record (a
chunk counts only if its CRC matches), and

* if the file was complete (summary present), leaves it untouched;
* otherwise writes the recovered records to a new, complete MCAP file under the original
  name (same schemas, channel metadata, times, chunk compression) and keeps the damaged
  original beside it as ``NAME_0.mcap.truncated``: nothing is deleted;

then writes ``metadata.yaml`` (version 9) for all storage files. No rclpy is needed.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path
import re

from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap.writer import Writer
import yaml

from plate_impact_ros.io import metadata as meta_io
from plate_impact_ros.io import qos as qos_io
from plate_impact_ros.io.bag_reader import _check_magic, _McapFile, BagFormatError, READ_ERRORS
from plate_impact_ros.io.bag_writer import (COMPRESSIONS, LIBRARY, METADATA_KEY,
                                            METADATA_RECORD, PROFILE)

TRUNCATED_SUFFIX = '.truncated'


@dataclass
class Recovered:
    """What could be read from one storage file."""

    path: Path
    complete: bool = False
    stop_reason: str = ''
    compression: str = ''
    schemas: dict = field(default_factory=dict)    # id -> Schema
    channels: dict = field(default_factory=dict)   # id -> Channel
    messages: list = field(default_factory=list)   # Message records in file order
    rosbag2_documents: list = field(default_factory=list)


@dataclass
class ReindexResult:
    """Outcome of :func:`reindex`: the metadata written and, per file, what was recovered."""

    metadata: meta_io.BagMetadata
    recovered: dict = field(default_factory=dict)  # file name -> messages recovered
    kept_originals: list = field(default_factory=list)


def _take(result, record):
    if isinstance(record, Schema):
        result.schemas[record.id] = record
    elif isinstance(record, Channel):
        result.channels[record.id] = record
    elif isinstance(record, Message):
        result.messages.append(record)
    elif isinstance(record, Metadata) and record.name == METADATA_RECORD:
        if METADATA_KEY in record.metadata:
            result.rosbag2_documents.append(record.metadata[METADATA_KEY])


def scan(path):
    """Read an MCAP file's records in order until the first incomplete or corrupted one.

    Parameters
    ----------
    path : path-like
        The storage file.

    Returns
    -------
    Recovered
        ``complete`` is True if the data section ended with its DataEnd record.

    Raises
    ------
    BagFormatError
        If the file is not MCAP, or not of the ``ros2`` profile.
    """
    path = Path(path)
    _check_magic(path)
    result = Recovered(path=path)
    with open(path, 'rb') as stream:
        records = iter(StreamReader(stream, skip_magic=False, emit_chunks=True).records)
        while True:
            try:
                record = next(records)
            except StopIteration:
                result.stop_reason = 'end of file without footer'
                break
            except READ_ERRORS as error:
                result.stop_reason = f'incomplete record ({type(error).__name__}: {error})'
                break
            if isinstance(record, Header):
                if record.profile != PROFILE:
                    raise BagFormatError(f'{path} is an MCAP file with profile '
                                         f'{record.profile!r}, not a ROS 2 bag')
            elif isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except READ_ERRORS as error:
                    result.stop_reason = f'corrupted chunk ({error})'
                    break
                result.compression = result.compression or record.compression
                for item in inner:
                    _take(result, item)
            elif isinstance(record, (DataEnd, Footer)):
                result.complete = True
                break
            else:
                _take(result, record)
    return result


def _compression_name(mcap_name):
    return {'': 'none', 'zstd': 'zstd', 'lz4': 'lz4'}.get(mcap_name, 'none')


def _last_document(recovered):
    for text in reversed(recovered.rosbag2_documents):
        try:
            return meta_io.from_dict(yaml.safe_load(text))
        except (meta_io.MetadataError, yaml.YAMLError):
            continue
    return None


def _write_recovered(recovered, target):
    """Write the recovered records as a complete MCAP file ``target``; return its metadata."""
    topics, counts = {}, {}
    first = last = None
    with open(target, 'xb') as stream:
        writer = Writer(stream, compression=COMPRESSIONS[_compression_name(recovered.compression)],
                        enable_crcs=True, enable_data_crcs=True)
        writer.start(profile=PROFILE, library=LIBRARY)
        schema_ids, channel_ids = {}, {}
        for old_id, schema in recovered.schemas.items():
            schema_ids[old_id] = writer.register_schema(schema.name, schema.encoding, schema.data)
        for old_id, channel in recovered.channels.items():
            channel_ids[old_id] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids.get(channel.schema_id, 0),
                dict(channel.metadata))
            schema = recovered.schemas.get(channel.schema_id)
            topics[channel.topic] = meta_io.TopicInfo(
                name=channel.topic, type=schema.name if schema else '',
                serialization_format=channel.message_encoding,
                offered_qos_profiles=qos_io.load_profiles(
                    channel.metadata.get('offered_qos_profiles', '')),
                type_description_hash=channel.metadata.get('topic_type_hash', ''))
            counts[old_id] = 0
        for message in recovered.messages:
            if message.channel_id not in channel_ids:
                continue  # its channel record was lost: the message cannot be interpreted
            writer.add_message(channel_ids[message.channel_id], message.log_time,
                               message.data, message.publish_time, message.sequence)
            counts[message.channel_id] += 1
            first = message.log_time if first is None else min(first, message.log_time)
            last = message.log_time if last is None else max(last, message.log_time)
        for old_id, channel in recovered.channels.items():
            topics[channel.topic].message_count += counts[old_id]
        total = sum(counts.values())
        previous = _last_document(recovered)
        meta = meta_io.BagMetadata(
            topics=list(topics.values()), starting_time=first or 0,
            duration=(last - first) if total else 0, message_count=total,
            files=[meta_io.FileInfo(recovered.path.name, first or 0,
                                    (last - first) if total else 0, total)],
            ros_distro=previous.ros_distro if previous else meta_io.default_ros_distro(),
            custom_data=previous.custom_data if previous else None)
        writer.add_metadata(METADATA_RECORD, {METADATA_KEY: meta_io.dump(meta, top_key=False)})
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    return meta


def _file_index(path):
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _merge(parts):
    topics = {}
    for part in parts:
        for topic in part.topics:
            if topic.name in topics:
                topics[topic.name].message_count += topic.message_count
            else:
                topics[topic.name] = meta_io.TopicInfo(**vars(topic))
    files = [f for part in parts for f in part.files]
    counted = [f for f in files if f.message_count]
    start = min((f.starting_time for f in counted), default=0)
    end = max((f.starting_time + f.duration for f in counted), default=0)
    distros = [p.ros_distro for p in parts if p.ros_distro]
    custom = next((p.custom_data for p in parts if p.custom_data), None)
    return meta_io.BagMetadata(
        topics=list(topics.values()), files=files, starting_time=start,
        duration=end - start if counted else 0,
        message_count=sum(f.message_count for f in files),
        ros_distro=distros[0] if distros else meta_io.default_ros_distro(), custom_data=custom)


def reindex(bag_dir):
    """Recover the storage files of a bag directory and write its ``metadata.yaml``.

    Parameters
    ----------
    bag_dir : path-like
        The bag directory ``NAME`` (holding ``NAME_0.mcap``).

    Returns
    -------
    ReindexResult

    Raises
    ------
    FileNotFoundError
        If the directory or its ``.mcap`` files do not exist.
    BagFormatError
        If a storage file is not a ROS 2 MCAP file.
    OSError
        On a disk error, naming the file.
    """
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise FileNotFoundError(f'bag directory {bag_dir} does not exist (reindex takes the '
                                'bag directory, not a file)')
    files = sorted(bag_dir.glob('*.mcap'), key=_file_index)
    if not files:
        raise FileNotFoundError(f'no .mcap storage file in {bag_dir}')
    parts, result = [], ReindexResult(metadata=None)
    for path in files:
        try:
            complete = _McapFile(path)
        except BagFormatError:
            complete = None
        if complete is not None:
            try:
                topics = complete.topics()
                stats = complete.summary.statistics
            finally:
                complete.close()
            start = stats.message_start_time if stats.message_count else 0
            duration = stats.message_end_time - start if stats.message_count else 0
            previous = _last_document(scan(path))
            parts.append(meta_io.BagMetadata(
                topics=topics, starting_time=start, duration=duration,
                message_count=stats.message_count,
                files=[meta_io.FileInfo(path.name, start, duration, stats.message_count)],
                ros_distro=previous.ros_distro if previous else '',
                custom_data=previous.custom_data if previous else None))
            result.recovered[path.name] = stats.message_count
            continue
        recovered = scan(path)
        temporary = path.with_name(path.name + '.recovering')
        original = path.with_name(path.name + TRUNCATED_SUFFIX)
        if original.exists():
            raise FileExistsError(f'{original} exists; move it away before reindexing again')
        try:
            part = _write_recovered(recovered, temporary)
            os.replace(path, original)
            os.replace(temporary, path)
        except OSError as error:
            raise OSError(error.errno, f'reindex of {path} failed: {error.strerror or error}') \
                from error
        parts.append(part)
        result.recovered[path.name] = part.message_count
        result.kept_originals.append(original)
    result.metadata = _merge(parts)
    meta_io.write(result.metadata, bag_dir)
    return result
