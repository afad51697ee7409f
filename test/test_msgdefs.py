"""ros2msg definition text and RIHS01 hashes, against rosbag2's own test oracle and rosbags."""

import pytest
from rosbags.typesys import get_typestore, get_types_from_msg, Stores

from plate_impact_ros.io import msgdefs

SEP = '=' * 80 + '\n'
# The types the package records (ros-interfaces.md 3.8) plus the odometry and the clock.
RECORDED_TYPES = [
    'geometry_msgs/msg/WrenchStamped', 'geometry_msgs/msg/PointStamped',
    'sensor_msgs/msg/PointCloud2', 'visualization_msgs/msg/MarkerArray',
    'diagnostic_msgs/msg/DiagnosticArray', 'nav_msgs/msg/Odometry',
    'rosgraph_msgs/msg/Clock', 'std_msgs/msg/String',
]

# rosbag2_test_msgdefs, as far as the oracle in rosbag2's
# test_local_message_definition_source.cpp@jazzy needs it.
BASIC_IDL = ('module rosbag2_test_msgdefs {\n  module msg {\n    struct BasicIdl {\n'
             '        float x;\n    };\n  };\n};\n')
COMPLEX_IDL = ('#include "rosbag2_test_msgdefs/msg/BasicIdl.idl"\n\n'
               'module rosbag2_test_msgdefs {\n  module msg {\n    struct ComplexIdl {\n'
               '      rosbag2_test_msgdefs::msg::BasicIdl a;\n    };\n  };\n};\n')
DEPENDS_ON_IDL_IDL = (
    '// generated from rosidl_adapter/resource/msg.idl.em\n'
    '// with input from rosbag2_test_msgdefs/msg/ComplexMsgDependsOnIdl.msg\n'
    '// generated code does not contain a copyright notice\n\n'
    '#include "rosbag2_test_msgdefs/msg/BasicIdl.idl"\n\n'
    'module rosbag2_test_msgdefs {\n  module msg {\n    struct ComplexMsgDependsOnIdl {\n'
    '      rosbag2_test_msgdefs::msg::BasicIdl a;\n    };\n  };\n};\n')
FAKE_FILES = {
    'msg/BasicMsg.msg': 'float32 c\n',
    'msg/ComplexMsg.msg': 'rosbag2_test_msgdefs/BasicMsg b\n',
    'msg/BasicIdl.idl': BASIC_IDL,
    'msg/ComplexIdl.idl': COMPLEX_IDL,
    'msg/ComplexMsgDependsOnIdl.msg': 'BasicIdl a\n',
    'msg/ComplexMsgDependsOnIdl.idl': DEPENDS_ON_IDL_IDL,
}


@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    # An installed package rosbag2_test_msgdefs, found through the ament index.
    index = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'rosbag2_test_msgdefs').write_text('')
    for relative, text in FAKE_FILES.items():
        path = tmp_path / 'share' / 'rosbag2_test_msgdefs' / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    msgdefs.clear_cache()
    yield
    msgdefs.clear_cache()


def test_oracle_msg_dependencies(fake_package):
    encoding, text = msgdefs.message_definition('rosbag2_test_msgdefs/ComplexMsg')
    assert encoding == 'ros2msg'
    assert text == ('rosbag2_test_msgdefs/BasicMsg b\n\n' + SEP
                    + 'MSG: rosbag2_test_msgdefs/BasicMsg\nfloat32 c\n')


def test_oracle_idl_dependencies(fake_package):
    encoding, text = msgdefs.message_definition('rosbag2_test_msgdefs/msg/ComplexIdl')
    assert encoding == 'ros2idl'
    assert text == (SEP + 'IDL: rosbag2_test_msgdefs/msg/ComplexIdl\n' + COMPLEX_IDL + '\n'
                    + SEP + 'IDL: rosbag2_test_msgdefs/msg/BasicIdl\n' + BASIC_IDL)


def test_oracle_msg_with_idl_dependency_falls_back_to_idl(fake_package):
    encoding, text = msgdefs.message_definition(
        'rosbag2_test_msgdefs/msg/ComplexMsgDependsOnIdl')
    assert encoding == 'ros2idl'
    assert text == (SEP + 'IDL: rosbag2_test_msgdefs/msg/ComplexMsgDependsOnIdl\n'
                    + DEPENDS_ON_IDL_IDL + '\n'
                    + SEP + 'IDL: rosbag2_test_msgdefs/msg/BasicIdl\n' + BASIC_IDL)


def test_oracle_bad_name_gives_unknown(fake_package):
    encoding, text = msgdefs.message_definition(
        'rosbag2_test_msgdefs/action/BasicAction_SetGoal_Request')
    assert (encoding, text) == ('unknown', '')
    assert msgdefs.message_definition('not a type') == ('unknown', '')


def test_oracle_idl_includes():
    sample = ('\n#include "rosbag2_test_msgdefs/msg/BasicIdlA.idl"\n\n'
              '#include <rosbag2_test_msgdefs/msg/BasicIdlB.idl>\n\nmodule x {};\n')
    assert msgdefs.parse_dependencies(sample, '', '.idl') == [
        'rosbag2_test_msgdefs/msg/BasicIdlA', 'rosbag2_test_msgdefs/msg/BasicIdlB']


def test_msg_dependencies_skip_primitives_comments_and_constants():
    text = ('# Vector3 in a comment is no field\nuint8 MODE=1\nstring<=5 short\n'
            'Point[] points\nstd_msgs/Header header\nfloat64[36] covariance\n')
    assert msgdefs.parse_dependencies(text, 'geometry_msgs') == [
        'geometry_msgs/Point', 'std_msgs/Header']


def test_wrench_stamped_sections_depth_first_in_sorted_order(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    msgdefs.clear_cache()
    encoding, text = msgdefs.message_definition('geometry_msgs/msg/WrenchStamped')
    assert encoding == 'ros2msg'
    sections = text.split('\n' + SEP)
    own = msgdefs.share_dir('geometry_msgs', 'msg/WrenchStamped.msg')
    assert sections[0] == (own / 'msg' / 'WrenchStamped.msg').read_text()
    # WrenchStamped -> {geometry_msgs/Wrench, std_msgs/Header} (sorted); Wrench -> Vector3
    # (bare name, package prefix added); Header -> builtin_interfaces/Time.
    headers = [s.split('\n', 1)[0] for s in sections[1:]]
    assert headers == ['MSG: geometry_msgs/Wrench', 'MSG: geometry_msgs/Vector3',
                       'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    time_msg = msgdefs.share_dir('builtin_interfaces', 'msg/Time.msg') / 'msg' / 'Time.msg'
    assert sections[4].split('\n', 1)[1] == time_msg.read_text()


def test_wrench_stamped_hash_is_the_official_one():
    assert msgdefs.type_hash('geometry_msgs/msg/WrenchStamped') == (
        'RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77')
    assert msgdefs.type_hash_or_empty('no_such_msgs/msg/Nothing') == ''


@pytest.mark.parametrize('type_name', RECORDED_TYPES)
def test_rosbags_parses_our_text_to_the_jazzy_types_and_hash(type_name):
    """Our text, parsed by rosbags, gives Jazzy's field definitions and the .json hash."""
    encoding, text = msgdefs.message_definition(type_name)
    assert encoding == 'ros2msg'
    parsed = get_types_from_msg(text, type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(parsed)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for name, fields in parsed.items():
        assert fields == jazzy.fielddefs[name], name
    assert store.hash_rihs01(type_name) == msgdefs.type_hash(type_name)
    assert jazzy.hash_rihs01(type_name) == msgdefs.type_hash(type_name)


def test_message_class_and_bad_names():
    from geometry_msgs.msg import WrenchStamped
    assert msgdefs.message_class('geometry_msgs/msg/WrenchStamped') is WrenchStamped
    with pytest.raises(msgdefs.TypeNotInstalledError, match='no_such_msgs'):
        msgdefs.message_class('no_such_msgs/msg/Nothing')
    with pytest.raises(msgdefs.TypeNameError, match='package/msg/Type'):
        msgdefs.split_type_name('WrenchStamped')
