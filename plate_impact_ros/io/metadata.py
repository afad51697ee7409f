"""``metadata.yaml`` of a rosbag2 bag (version 9, as rosbag2 Jazzy writes and reads it).

The document has the single top key ``rosbag2_bagfile_information``; below it the keys come in
the order of rosbag2's ``convert<BagMetadata>::encode``: ``version, storage_identifier,
duration{nanoseconds}, starting_time{nanoseconds_since_epoch}, message_count,
topics_with_message_count[{topic_metadata{name, type, serialization_format,
offered_qos_profiles, type_description_hash}, message_count}], compression_format,
compression_mode, relative_file_paths, files[{path, starting_time, duration, message_count}],
custom_data, ros_distro``. In version 9 ``offered_qos_profiles`` is a sequence of maps (see
:mod:`plate_impact_ros.io.qos`). The same document without the top key is the MCAP metadata
record ``rosbag2`` / ``serialized_metadata``.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path

import yaml

from plate_impact_ros import safe_yaml
from plate_impact_ros.io import qos as qos_io

VERSION = 9
TOP_KEY = 'rosbag2_bagfile_information'
METADATA_FILE = 'metadata.yaml'
STORAGE_ID = 'mcap'
MAX_BYTES = 16 * 1024 * 1024  # a metadata.yaml of 10 000 topics is ~10 MB
MAX_NODES = 2_000_000         # YAML nodes with aliases expanded (~60 a topic)
# Keys whose absence makes rosbag2's decoder throw, by the version that introduced them.
REQUIRED_KEYS = (
    (1, ('version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
         'topics_with_message_count', 'relative_file_paths')),
    (3, ('compression_format', 'compression_mode')),
    (5, ('files',)),
    (6, ('custom_data',)),
    (8, ('ros_distro',)),
)


class MetadataError(ValueError):
    """A ``metadata.yaml`` (or ``rosbag2`` record) is not a valid rosbag2 document."""


@dataclass
class TopicInfo:
    """One topic of a bag: what rosbag2 calls ``TopicMetadata`` plus the message count."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list = field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0


@dataclass
class FileInfo:
    """One storage file of a bag (``files`` entry)."""

    path: str
    starting_time: int = 0
    duration: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """The contents of ``metadata.yaml``; times in ns since the epoch, durations in ns."""

    topics: list = field(default_factory=list)
    files: list = field(default_factory=list)
    starting_time: int = 0
    duration: int = 0
    message_count: int = 0
    storage_identifier: str = STORAGE_ID
    compression_format: str = ''
    compression_mode: str = ''
    custom_data: dict = None
    ros_distro: str = ''
    version: int = VERSION

    @property
    def relative_file_paths(self):
        """File names relative to the bag directory."""
        return [f.path for f in self.files]

    def topic(self, name):
        """Return the :class:`TopicInfo` called ``name``; ``KeyError`` if absent."""
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(name)


def default_ros_distro():
    """``ROS_DISTRO`` from the environment, as rosbag2 takes it; else the installed wheels'.

    A sourced ROS 2 install sets ``ROS_DISTRO``; the PyPI wheels do not, and name their
    distribution in the metapackage ``ros-<distro>-rclpy`` (``requirements.txt``: jazzy).
    '' if neither says.
    """
    distro = os.environ.get('ROS_DISTRO', '')
    if distro:
        return distro
    import importlib.metadata
    import re
    for dist in importlib.metadata.distributions():
        found = re.fullmatch(r'ros-([a-z]+)-rclpy', (dist.metadata['Name'] or '').lower())
        if found:
            return found[1]
    return ''


def to_dict(meta):
    """Return the document below the top key, keys in rosbag2's encode order."""
    return {
        'version': meta.version,
        'storage_identifier': meta.storage_identifier,
        'duration': {'nanoseconds': int(meta.duration)},
        'starting_time': {'nanoseconds_since_epoch': int(meta.starting_time)},
        'message_count': int(meta.message_count),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name,
                'type': t.type,
                'serialization_format': t.serialization_format,
                'offered_qos_profiles': [dict(p) for p in t.offered_qos_profiles],
                'type_description_hash': t.type_description_hash,
            }, 'message_count': int(t.message_count)} for t in meta.topics],
        'compression_format': meta.compression_format,
        'compression_mode': meta.compression_mode,
        'relative_file_paths': meta.relative_file_paths,
        'files': [{
            'path': f.path,
            'starting_time': {'nanoseconds_since_epoch': int(f.starting_time)},
            'duration': {'nanoseconds': int(f.duration)},
            'message_count': int(f.message_count),
        } for f in meta.files],
        'custom_data': dict(meta.custom_data) if meta.custom_data else None,
        'ros_distro': meta.ros_distro,
    }


def dump(meta, top_key=True):
    """YAML text of ``metadata.yaml`` (``top_key=False``: the ``serialized_metadata`` text)."""
    document = to_dict(meta)
    if top_key:
        document = {TOP_KEY: document}
    return yaml.dump(document, Dumper=_NoAliasDumper, default_flow_style=False,
                     sort_keys=False)


class _NoAliasDumper(yaml.SafeDumper):
    """``yaml.safe_dump`` without ``&id001`` anchors: repeated maps are written out again."""

    def ignore_aliases(self, data):
        """Never share a node through an alias (rosbag2 writes none either)."""
        return True


def write(meta, directory):
    """Write ``directory/metadata.yaml`` atomically (temporary file, then rename).

    Raises
    ------
    OSError
        If the file cannot be written; the message names the path.
    """
    path = Path(directory) / METADATA_FILE
    temporary = path.with_name(METADATA_FILE + '.tmp')
    try:
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(dump(meta))
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except OSError as error:
        raise OSError(error.errno, f'cannot write {path}: {error.strerror}') from error
    return path


def _ns(node, key, inner, where):
    try:
        return int(node[key][inner])
    except (KeyError, TypeError, ValueError):
        raise MetadataError(f'{where}: {key}.{inner} missing or not an integer') from None


def from_dict(document, where='metadata'):
    """Decode a rosbag2 metadata document; :class:`MetadataError` for anything malformed.

    See :func:`_from_dict`; every type error in the document is one ``MetadataError`` naming
    ``where``.
    """
    try:
        return _from_dict(document, where)
    except MetadataError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as error:
        raise MetadataError(f'{where}: malformed rosbag2 metadata '
                            f'({type(error).__name__}: {error})') from None


def _from_dict(document, where):
    """Decode a rosbag2 metadata document (with or without the top key), versions 1-9.

    Raises
    ------
    MetadataError
        If a key rosbag2 requires for the document's version is missing or malformed.
    """
    if not isinstance(document, dict):
        raise MetadataError(f'{where}: not a YAML map')
    if TOP_KEY in document:
        document = document[TOP_KEY]
    if not isinstance(document, dict) or 'version' not in document:
        raise MetadataError(f'{where}: no {TOP_KEY}.version; not a rosbag2 metadata document')
    version = int(document['version'])
    missing = [k for since, keys in REQUIRED_KEYS if version >= since for k in keys
               if k not in document]
    if missing:
        raise MetadataError(f'{where}: version {version} requires {", ".join(missing)}')
    topics = []
    for entry in document['topics_with_message_count'] or []:
        try:
            tm = entry['topic_metadata']
            profiles = tm.get('offered_qos_profiles', [])
            if version >= 9 and not isinstance(profiles, list):
                raise MetadataError(
                    f'{where}: offered_qos_profiles of {tm["name"]} must be a sequence in v9')
            if version >= 7 and 'type_description_hash' not in tm:
                raise MetadataError(f'{where}: topic {tm["name"]} has no type_description_hash')
            topics.append(TopicInfo(
                name=tm['name'], type=tm['type'],
                serialization_format=tm['serialization_format'],
                offered_qos_profiles=qos_io.load_profiles(profiles),
                type_description_hash=tm.get('type_description_hash', '') or '',
                message_count=int(entry['message_count'])))
        except (KeyError, TypeError, ValueError) as error:
            if isinstance(error, MetadataError):
                raise
            raise MetadataError(f'{where}: bad topic entry {entry!r}: {error}') from None
    files = []
    for entry in document.get('files') or []:
        files.append(FileInfo(
            path=entry['path'],
            starting_time=_ns(entry, 'starting_time', 'nanoseconds_since_epoch', where),
            duration=_ns(entry, 'duration', 'nanoseconds', where),
            message_count=int(entry['message_count'])))
    if not files:
        files = [FileInfo(path=p) for p in document['relative_file_paths'] or []]
    return BagMetadata(
        topics=topics, files=files,
        starting_time=_ns(document, 'starting_time', 'nanoseconds_since_epoch', where),
        duration=_ns(document, 'duration', 'nanoseconds', where),
        message_count=int(document['message_count']),
        storage_identifier=document['storage_identifier'],
        compression_format=document.get('compression_format', '') or '',
        compression_mode=document.get('compression_mode', '') or '',
        custom_data=document.get('custom_data') or None,
        ros_distro=document.get('ros_distro', '') or '',
        version=version)


def read(directory):
    """Read and decode ``directory/metadata.yaml``.

    Raises
    ------
    FileNotFoundError
        If there is no ``metadata.yaml``.
    MetadataError
        If it is not UTF-8 YAML (binary, aliases, over :data:`MAX_BYTES`) or not a valid
        rosbag2 document; one line naming the file.
    """
    path = Path(directory) / METADATA_FILE
    try:
        document = safe_yaml.load_file(path, MAX_BYTES, MAX_NODES)
    except safe_yaml.YAMLInputError as error:
        raise MetadataError(f'not a valid metadata file: {error}') from None
    return from_dict(document, str(path))
