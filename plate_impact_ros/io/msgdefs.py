r"""Message definitions for MCAP schemas (``ros2msg``) and REP-2011 type hashes (RIHS01).

rosbag2 stores with every topic type the full definition text: the type's own ``.msg`` file,
then each dependency once, preceded by a line of 80 ``=`` and a line ``MSG: <dep>``. This
module assembles that text exactly as rosbag2 Jazzy's ``LocalMessageDefinitionSource`` does:

* the text of ``<share>/<pkg>/msg/<Type>.msg`` is used as it is, comments included;
* dependencies are the matches of ``(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+``
  that are not primitive types, a bare name getting the current package as prefix, kept in a
  sorted set;
* depth first, each dependency not seen before adds ``"\n" + "=" * 80 + "\nMSG: " + dep +
  "\n" + text(dep)``, where ``dep`` is written as it appears in the field
  (``std_msgs/Header``, without ``/msg/``);
* with no ``.msg`` file the same is done with ``.idl`` files and ``IDL:`` delimiters
  (encoding ``ros2idl``); an unparseable type name, or one with no definition installed,
  gives encoding ``unknown`` and no text.

Files are found through :func:`plate_impact_ros.share.share_dir`, so this works with the PyPI
wheels and without ``AMENT_PREFIX_PATH``. The RIHS01 hash is not computed here but read from
the ``<Type>.json`` type description that rosidl installs next to the ``.msg`` file.
No rclpy is needed.
"""

import functools
import importlib
import json
import re

from plate_impact_ros.share import share_dir, ShareNotFoundError

DELIMITER = '=' * 80 + '\n'
MSG_FIELD_TYPE_REGEX = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
IDL_FIELD_TYPE_REGEX = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'})
# rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH.
MAX_RECURSION_DEPTH = 50
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_2 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})$')
_TYPE_3 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')


class DefinitionNotFoundError(LookupError):
    """No definition file (``.msg``/``.idl``/``.json``) for a type was found."""


class TypeNameError(ValueError):
    """A type name is not of the form ``pkg/Type`` or ``pkg/msg/Type``."""


class TypeNotInstalledError(LookupError):
    """The Python module of a message type is not installed."""


def split_type_name(type_name):
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, namespace, Type)``.

    Parameters
    ----------
    type_name : str
        ROS type name, e.g. ``'geometry_msgs/msg/WrenchStamped'`` or ``'std_msgs/Header'``.

    Returns
    -------
    tuple of str
        Package, interface namespace (``'msg'`` when absent) and type.

    Raises
    ------
    TypeNameError
        If the name has neither form.
    """
    match = _TYPE_2.match(type_name)
    if match:
        return match.group(1), 'msg', match.group(2)
    match = _TYPE_3.match(type_name)
    if match:
        return match.groups()
    raise TypeNameError(
        f'type name {type_name!r} is not of the form package/msg/Type or package/Type')


def _interface_file(type_name, extension):
    package, namespace, name = split_type_name(type_name)
    relative = f'{namespace}/{name}{extension}'
    try:
        directory = share_dir(package, relative)
    except ShareNotFoundError as error:
        raise DefinitionNotFoundError(str(error)) from None
    return directory / relative


@functools.lru_cache(maxsize=None)
def _read_text(type_name, extension):
    # newline='' keeps the bytes as rosbag2's std::ifstream reads them (no \r\n translation).
    with open(_interface_file(type_name, extension), encoding='utf-8', newline='') as stream:
        return stream.read()


def parse_dependencies(text, package, extension='.msg'):
    """Return the sorted dependency names of a definition text, as rosbag2 finds them.

    Parameters
    ----------
    text : str
        Contents of a ``.msg`` (or ``.idl``) file.
    package : str
        The package the file belongs to; a bare field type ``Vector3`` becomes
        ``package/Vector3``.
    extension : str
        ``'.msg'`` or ``'.idl'``.

    Returns
    -------
    list of str
        Dependency names in ``std::set`` order (byte-wise sorted), each once.
    """
    if extension == '.idl':
        return sorted({m.group(1) for m in IDL_FIELD_TYPE_REGEX.finditer(text)})
    found = set()
    for match in MSG_FIELD_TYPE_REGEX.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


def _full_text(root, extension, tag):
    seen = set()

    def append(type_name, depth):
        if depth <= 0:
            raise RecursionError(f'reached max recursion depth resolving definition of {root}')
        text = _read_text(type_name, extension)
        package = split_type_name(type_name)[0]
        parts = [text]
        for dep in parse_dependencies(text, package, extension):
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{DELIMITER}{tag}: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(root, MAX_RECURSION_DEPTH)


@functools.lru_cache(maxsize=None)
def message_definition(type_name):
    """Return ``(encoding, text)`` of the MCAP schema rosbag2 writes for a type.

    Parameters
    ----------
    type_name : str
        ROS type name, e.g. ``'geometry_msgs/msg/WrenchStamped'``.

    Returns
    -------
    tuple of str
        ``('ros2msg', text)`` from the ``.msg`` files; ``('ros2idl', text)`` when only
        ``.idl`` files exist; ``('unknown', '')`` when the name cannot be understood or
        no definition is installed (rosbag2 then also writes ``unknown``).
    """
    try:
        split_type_name(type_name)
    except TypeNameError:
        return 'unknown', ''
    try:
        return 'ros2msg', _full_text(type_name, '.msg', 'MSG')
    except DefinitionNotFoundError:
        pass
    try:
        text = _full_text(type_name, '.idl', 'IDL')
    except DefinitionNotFoundError:
        return 'unknown', ''
    return 'ros2idl', f'{DELIMITER}IDL: {type_name}\n{text}'


def clear_cache():
    """Forget the definition files read so far (after installing or changing packages)."""
    for cached in (_read_text, message_definition, type_hash):
        cached.cache_clear()


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """Return the RIHS01 type description hash (REP-2011) of a type.

    Read from ``<share>/<pkg>/msg/<Type>.json`` (``type_hashes[]``, entry whose
    ``type_name`` is the type), which rosidl generates for every installed interface.

    Parameters
    ----------
    type_name : str
        ROS type name, ``'pkg/msg/Type'`` (``'pkg/Type'`` is accepted).

    Returns
    -------
    str
        ``'RIHS01_<64 hex digits>'``.

    Raises
    ------
    DefinitionNotFoundError
        If the ``.json`` file or the entry is missing.
    """
    package, namespace, name = split_type_name(type_name)
    full_name = f'{package}/{namespace}/{name}'
    path = _interface_file(full_name, '.json')
    with open(path, encoding='utf-8') as stream:
        description = json.load(stream)
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == full_name:
            return entry['hash_string']
    raise DefinitionNotFoundError(f'{path} has no type hash for {full_name}')


def type_hash_or_empty(type_name):
    """Return :func:`type_hash`, or ``''`` (what rosbag2 writes) if none is installed."""
    try:
        return type_hash(type_name)
    except (DefinitionNotFoundError, TypeNameError, OSError, ValueError):
        return ''


def message_class(type_name):
    """Import the generated Python class of a message type (``pkg/msg/Type``).

    Raises
    ------
    TypeNotInstalledError
        If the type's package or class cannot be imported (or the name is malformed).
    """
    try:
        package, namespace, name = split_type_name(type_name)
        return getattr(importlib.import_module(f'{package}.{namespace}'), name)
    except (ImportError, AttributeError, TypeNameError) as error:
        raise TypeNotInstalledError(
            f'message type {type_name!r} is not installed ({error})') from None
