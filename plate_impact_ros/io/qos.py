"""QoS profiles as rosbag2 (metadata version 9) writes them: maps with string policy names.

A profile is a plain dict with the keys of rosbag2's ``convert<Rosbag2QoS>::encode``, in its
order: ``history, depth, reliability, durability, deadline{sec,nsec}, lifespan{sec,nsec},
liveliness, liveliness_lease_duration{sec,nsec}, avoid_ros_namespace_conventions``. Policies
are the names of ``rmw/qos_string_conversions.c`` (``keep_last``, ``reliable``,
``transient_local``, ``automatic``, ...), or ``unknown``. Durations are split into ``sec`` and
``nsec``; "infinite" is ``sec: 9223372036, nsec: 854775807``.

Pure Python: :func:`profile_to_dict` reads any object with the attributes of
``rclpy.qos.QoSProfile`` (policies as ints or int enums, durations with ``.nanoseconds``), so
no rclpy import is needed here. :func:`from_v8` reads the integer enums of version 8 bags.
"""

import yaml

HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
               4: 'best_available'}
DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
              4: 'best_available'}
LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
              5: 'best_available'}
POLICIES = {'history': HISTORY, 'reliability': RELIABILITY, 'durability': DURABILITY,
            'liveliness': LIVELINESS}
DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')
KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
        'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
INFINITE_NS = 2 ** 63 - 1


def duration_to_dict(nanoseconds):
    """Split a duration in ns into rosbag2's ``{sec, nsec}`` map."""
    return {'sec': int(nanoseconds) // 10 ** 9, 'nsec': int(nanoseconds) % 10 ** 9}


def duration_from_dict(value):
    """Return the duration in ns of a ``{sec, nsec}`` map (Foxy-era infinities mapped)."""
    sec, nsec = int(value['sec']), int(value['nsec'])
    if (sec, nsec) in ((0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)):
        return INFINITE_NS
    return min(sec * 10 ** 9 + nsec, INFINITE_NS)


def profile_to_dict(profile):
    """Return the v9 map of a QoS profile.

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile or similar
        Object with ``history, depth, reliability, durability, deadline, lifespan,
        liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions``.

    Returns
    -------
    dict
        Keys in rosbag2's encode order, policies as strings.
    """
    out = {}
    for key in KEYS:
        value = getattr(profile, key)
        if key in POLICIES:
            out[key] = POLICIES[key].get(int(value), 'unknown')
        elif key in DURATIONS:
            out[key] = duration_to_dict(getattr(value, 'nanoseconds', value))
        elif key == 'depth':
            out[key] = int(value)
        else:
            out[key] = bool(value)
    return out


def policy_value(key, name):
    """Return the rmw integer of a policy name (``'reliable'`` -> 1); ints pass through."""
    if isinstance(name, int):
        return name
    for number, text in POLICIES[key].items():
        if text == name:
            return number
    raise ValueError(f'QoS {key} {name!r} is not one of {sorted(POLICIES[key].values())}')


def from_v8(profile):
    """Return the v9 map of a profile written with version 8 integer enums (or v9 strings)."""
    out = dict(profile)
    for key, names in POLICIES.items():
        if key in out and not isinstance(out[key], str):
            out[key] = names.get(int(out[key]), 'unknown')
    return out


def dump_profiles(profiles):
    """YAML text of a QoS sequence, as ``serialize_rclcpp_qos_vector`` (``YAML::Dump``) makes it.

    This is the MCAP channel metadata ``offered_qos_profiles``: block style, no trailing
    newline, an empty sequence as ``[]``.
    """
    if not profiles:
        return '[]'
    return yaml.safe_dump([dict(p) for p in profiles], default_flow_style=False,
                          sort_keys=False).rstrip('\n')


def load_profiles(text):
    """Parse ``offered_qos_profiles`` text (v8 ints or v9 strings) into v9 maps."""
    if text is None or text == '':
        return []
    loaded = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(loaded, list):
        raise ValueError(f'offered_qos_profiles must be a YAML sequence, got {type(loaded)}')
    return [from_v8(p) for p in loaded]


def effectively_same(profiles):
    """Whether all profiles agree on the policies that decide compatibility.

    rosbag2's ``all_profiles_effectively_same``: reliability, durability, deadline, liveliness
    and liveliness lease duration (history and lifespan excluded).
    """
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    first = profiles[0]
    return all(all(p[k] == first[k] for k in keys) for p in profiles[1:])
