"""``plate-impact bag info`` prints ros2 bag info's layout; ``bag export`` writes CSV files."""

import csv
import json
import time

import pytest
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from plate_impact_ros.cli import main as cli_main
from plate_impact_ros.io.bag_writer import BagWriter
from plate_impact_ros.io.export import export_csv, ExportError
from plate_impact_ros.io.info import format_time_point
from test_bag_support import cdr, T0, text, wrench

WRENCH = 'geometry_msgs/msg/WrenchStamped'


@pytest.fixture
def utc(monkeypatch):
    monkeypatch.setenv('TZ', 'UTC')
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


def _array(i):
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label='node', size=3, stride=3)]
    message.data = [0.5 * i, -1.0, 2.0 ** -i]
    return message


def _bag(path):
    with BagWriter(path, ros_distro='jazzy') as bag:
        bag.add_topic('/trigger', 'std_msgs/msg/String')
        bag.add_topic('/slam/wrench', WRENCH)
        bag.add_topic('/slam/deflection', 'std_msgs/msg/Float64MultiArray')
        bag.add_topic('/add_two_ints/_service_event', 'example_interfaces/srv/AddTwoInts_Event',
                      type_description_hash='', definition=('unknown', ''))
        for i in range(3):
            bag.write('/slam/wrench', cdr(wrench(i)), T0 + 1_000_000 + i * 20_000_000,
                      T0 + i * 20_000_000)
            bag.write('/slam/deflection', cdr(_array(i)), T0 + 2_000_000 + i * 20_000_000)
        bag.write('/trigger', cdr(text(7)), T0 + 55_000_000)
        for i in range(2):
            bag.write('/add_two_ints/_service_event', b'\x00\x01\x00\x00', T0 + 3_000_000 + i)
    return path


def test_bag_info_prints_ros2_bag_info_layout(tmp_path, capsys, utc):
    bag = _bag(tmp_path / 'impact')
    size = (bag / 'impact_0.mcap').stat().st_size
    assert cli_main(['bag', 'info', str(bag)]) == 0
    pad = ' ' * 19
    assert capsys.readouterr().out == '\n'.join([
        '',
        'Files:             impact_0.mcap',
        f'Bag size:          {size / 1024:.1f} KiB',
        'Storage id:        mcap',
        'ROS Distro:        jazzy',
        'Duration:          0.054000000s',
        'Start:             Nov 14 2023 22:13:20.001000000 (1700000000.001000000)',
        'End:               Nov 14 2023 22:13:20.055000000 (1700000000.055000000)',
        'Messages:          7',
        'Topic information: Topic: /slam/deflection | Type: std_msgs/msg/Float64MultiArray | '
        'Count: 3 | Serialization Format: cdr',
        f'{pad}Topic: /slam/wrench | Type: {WRENCH} | Count: 3 | Serialization Format: cdr',
        f'{pad}Topic: /trigger | Type: std_msgs/msg/String | Count: 1 | '
        'Serialization Format: cdr',
        'Service:           1',
        'Service information: Service: /add_two_ints | Type: example_interfaces/srv/AddTwoInts'
        ' | Event Count: 2 | Serialization Format: cdr',
    ]) + '\n'


def test_time_points_pad_the_day_like_strftime_e(utc):
    assert format_time_point(1_704_412_800_000_000_007) == (
        'Jan  5 2024 00:00:00.000000007 (1704412800.000000007)')


def test_bag_info_errors(tmp_path, capsys):
    (tmp_path / 'notes.txt').write_text('x')
    assert cli_main(['bag', 'info', str(tmp_path / 'notes.txt')]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err


def test_export_writes_one_csv_per_topic(tmp_path, capsys):
    bag = _bag(tmp_path / 'impact')
    out = tmp_path / 'csv'
    topics = ['/slam/wrench', '/slam/deflection', '/trigger']
    assert cli_main(['bag', 'export', str(bag), '--csv', str(out), '--topics', *topics]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        'slam__deflection.csv', 'slam__wrench.csv', 'trigger.csv']
    with open(out / 'slam__wrench.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert list(rows[0])[:6] == ['log_time_ns', 'publish_time_ns', 't_s', 'header.stamp.sec',
                                 'header.stamp.nanosec', 'header.frame_id']
    assert [float(r['wrench.force.z']) for r in rows] == [1000.0, 1000.5, 1001.0]
    assert [float(r['wrench.torque.y']) for r in rows] == [0.0, -2.25, -4.5]
    assert [int(r['header.stamp.sec']) for r in rows] == [100, 101, 102]
    assert {r['header.frame_id'] for r in rows} == {'plate'}
    assert [int(r['log_time_ns']) for r in rows] == [T0 + 1_000_000 + i * 20_000_000
                                                     for i in range(3)]
    assert [int(r['publish_time_ns']) for r in rows] == [T0 + i * 20_000_000 for i in range(3)]
    assert [r['t_s'] for r in rows] == ['0.000000000', '0.020000000', '0.040000000']
    with open(out / 'slam__deflection.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [json.loads(r['data']) for r in rows] == [[0.5 * i, -1.0, 2.0 ** -i]
                                                     for i in range(3)]
    assert json.loads(rows[0]['layout.dim']) == [{'label': 'node', 'size': 3, 'stride': 3}]
    with open(out / 'trigger.csv', newline='') as stream:
        assert [r['data'] for r in csv.DictReader(stream)] == ['trigger 7']
    assert '/slam/wrench: 3 rows' in capsys.readouterr().out
    # never overwrites
    assert cli_main(['bag', 'export', str(bag), '--csv', str(out), '--topics', '/trigger']) == 1
    assert 'not overwriting' in capsys.readouterr().err


def test_export_names_what_cannot_be_decoded(tmp_path):
    bag = _bag(tmp_path / 'impact')
    with pytest.raises(ExportError, match='example_interfaces/srv/AddTwoInts_Event'):
        export_csv(bag, tmp_path / 'out')
    with pytest.raises(ExportError, match="topics \\['/nope'\\] are not in bag"):
        export_csv(bag, tmp_path / 'out', topics=['/nope'])
    assert not (tmp_path / 'out').exists()
