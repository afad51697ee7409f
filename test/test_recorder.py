"""The recorder, with real rclpy contexts and publishers, writes bags independent readers read.

In-process tests attach :class:`TopicRecorder` to a node (as the slamming node does); the
subprocess tests run the standalone ``recorder`` node and stop it with SIGINT, SIGTERM and
SIGKILL.
"""

import os
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
import yaml

from plate_impact_ros.io.bag_reader import BagFormatError, BagReader
from plate_impact_ros.io.recorder import TopicRecorder
from test_bag_support import (mcap_messages, messages_on_disk, rosbags_messages, text,
                              wrench)

pytestmark = pytest.mark.ros
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 15.0  # s: upper bound for discovery and delivery on a loaded 2-core machine


def _talker(ros):
    talker = ros.node('talker')
    return (talker, talker.create_publisher(WrenchStamped, '/slam/wrench', 10),
            talker.create_publisher(String, '/trigger', LATCHED))


def test_recorded_bag_holds_exactly_what_was_published(ros, tmp_path):
    _talker_node, wrench_pub, trigger_pub = _talker(ros)
    trigger_pub.publish(text(0))  # latched before the recorder exists
    recorder_node = ros.node('recorder_under_test')
    recorder = TopicRecorder(recorder_node, tmp_path / 'bag',
                             topics=['/slam/wrench', 'trigger'], flush_period=0.2)
    ros.spin_until(lambda: recorder.recorded_topics == ['/slam/wrench', '/trigger']
                   and wrench_pub.get_subscription_count() == 1, 'the recorder to subscribe')
    # the transient-local offer is matched, so the latched message arrives
    ros.spin_until(lambda: recorder.message_count == 1, 'the latched trigger')
    sent = {'/slam/wrench': [], '/trigger': [text(0)]}
    windows = []
    for i in range(20):
        before = time.time_ns()
        wrench_pub.publish(wrench(i))
        windows.append((before, time.time_ns()))
        sent['/slam/wrench'].append(wrench(i))
        if i % 5 == 4:
            trigger_pub.publish(text(i))
            sent['/trigger'].append(text(i))
        ros.executor.spin_once(timeout_sec=0.005)
    ros.spin_until(lambda: recorder.message_count == 25, 'all 25 messages')
    received_by = time.time_ns()
    metadata = recorder.close()
    assert recorder.closed

    assert {t.name: t.message_count for t in metadata.topics} == {'/slam/wrench': 20,
                                                                  '/trigger': 5}
    records = mcap_messages(tmp_path / 'bag' / 'bag_0.mcap')
    # The same messages in the same order. (Bytes are not compared with serialize_message():
    # it leaves CDR padding bytes uninitialised, while the wire carries zeros.)
    types = {'/slam/wrench': WrenchStamped, '/trigger': String}
    for topic in sent:
        assert [deserialize_message(r[1], types[topic]) for r in records
                if r[0] == topic] == sent[topic]
    wrench_records = [r for r in records if r[0] == '/slam/wrench']
    for (before, after), (_topic, _data, log_time, publish_time) in zip(windows,
                                                                        wrench_records):
        assert before <= publish_time <= after  # rmw source timestamp, taken in publish()
        assert publish_time <= log_time <= received_by  # receive time
    decoded = [m for topic, _t, m, _ts in rosbags_messages(tmp_path / 'bag')
               if topic == '/slam/wrench']
    assert [m.wrench.force.z for m in decoded] == [wrench(i).wrench.force.z for i in range(20)]
    assert [m.header.stamp.sec for m in decoded] == list(range(100, 120))

    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topics = {t['topic_metadata']['name']: t for t in
              info['rosbag2_bagfile_information']['topics_with_message_count']}
    assert info['rosbag2_bagfile_information']['message_count'] == 25
    trigger_qos = topics['/trigger']['topic_metadata']['offered_qos_profiles']
    wrench_qos = topics['/slam/wrench']['topic_metadata']['offered_qos_profiles']
    # one publisher each; the offered policies as discovery reports them
    assert [(q['reliability'], q['durability']) for q in trigger_qos] == [
        ('reliable', 'transient_local')]
    assert [(q['reliability'], q['durability']) for q in wrench_qos] == [('reliable', 'volatile')]
    assert topics['/slam/wrench']['topic_metadata']['type_description_hash'].startswith('RIHS01_')


def test_all_topics_mode_skips_ros_internals_and_hidden_topics(ros, tmp_path):
    talker, wrench_pub, trigger_pub = _talker(ros)
    hidden = talker.create_publisher(String, '/_hidden/thing', 10)
    recorder = TopicRecorder(ros.node('recorder_all'), tmp_path / 'all')
    ros.spin_until(lambda: recorder.recorded_topics == ['/slam/wrench', '/trigger'],
                   'both topics to be discovered')
    ros.spin_until(lambda: wrench_pub.get_subscription_count() == 1
                   and trigger_pub.get_subscription_count() == 1, 'the subscriptions to match')
    wrench_pub.publish(wrench(1))
    trigger_pub.publish(text(2))
    hidden.publish(text(3))
    ros.spin_until(lambda: recorder.message_count == 2, 'two messages')
    # give a wrongly recorded hidden or /rosout message the chance to arrive
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        ros.executor.spin_once(timeout_sec=0.01)
    metadata = recorder.close()
    assert sorted(t.name for t in metadata.topics) == ['/slam/wrench', '/trigger']
    assert metadata.message_count == 2


def test_log_time_follows_sim_time(ros, tmp_path):
    talker, wrench_pub, _trigger = _talker(ros)
    clock_pub = talker.create_publisher(Clock, '/clock', 10)
    node = ros.node('recorder_sim', parameter_overrides=[Parameter('use_sim_time', value=True)])
    recorder = TopicRecorder(node, tmp_path / 'sim', topics=['/slam/wrench'])
    sim = Clock()
    sim.clock.sec, sim.clock.nanosec = 42, 5

    def clock_set():
        clock_pub.publish(sim)
        return node.get_clock().now().nanoseconds == 42_000_000_005

    ros.spin_until(clock_set, 'the node clock to follow /clock')
    ros.spin_until(lambda: wrench_pub.get_subscription_count() == 1, 'the subscription')
    before = time.time_ns()
    wrench_pub.publish(wrench(0))
    ros.spin_until(lambda: recorder.message_count == 1, 'the message')
    recorder.close()
    [(_topic, _data, log_time, publish_time)] = mcap_messages(tmp_path / 'sim' / 'sim_0.mcap')
    assert log_time == 42_000_000_005  # the sim time at reception
    assert publish_time >= before  # the send time stays the wall-clock source timestamp


def test_recorder_refuses_bad_periods_and_existing_bags(ros, tmp_path):
    node = ros.node('recorder_bad')
    with pytest.raises(ValueError, match='flush_period'):
        TopicRecorder(node, tmp_path / 'x', flush_period=0)
    (tmp_path / 'exists').mkdir()
    (tmp_path / 'exists' / 'keep.txt').write_text('precious')
    with pytest.raises(FileExistsError, match='already exists'):
        TopicRecorder(node, tmp_path / 'exists')
    assert (tmp_path / 'exists' / 'keep.txt').read_text() == 'precious'


# -- the standalone node in a subprocess ------------------------------------------------------

def _start_recorder(bag, *extra):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    return subprocess.Popen(
        [sys.executable, '-m', 'plate_impact_ros.recorder_node', '--topics', '/sig/chat',
         '-o', str(bag), *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)


def _publish_to_subprocess(ros, count, mcap_path):
    """Publish ``count`` reliable strings once the recorder subprocess has subscribed.

    Returns once the recorder has them on disk (delivered and flushed), however loaded the
    machine (bounded at 30 s): a signal after that must lose none of them.
    """
    node = ros.node('sig_talker')
    publisher = node.create_publisher(String, '/sig/chat', 10)
    ros.spin_until(lambda: publisher.get_subscription_count() == 1,
                   'the recorder process to subscribe', timeout=30)
    sent = []
    for i in range(count):
        message = String(data=f'signal test {i}')
        publisher.publish(message)
        sent.append(message)
        ros.executor.spin_once(timeout_sec=0.01)
    ros.spin_until(lambda: messages_on_disk(mcap_path) >= count,
                   'the recorder to flush the messages', timeout=30)
    return sent


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGTERM])
def test_signal_leaves_a_complete_readable_bag(ros, tmp_path, stop_signal):
    bag = tmp_path / 'signalled'
    process = _start_recorder(bag, '--flush-period', '0.1')
    try:
        sent = _publish_to_subprocess(ros, 20, bag / 'signalled_0.mcap')
        process.send_signal(stop_signal)
        out, err = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 0, err
    assert 'recorded 20 messages' in out
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'signalled_0.mcap']
    assert [deserialize_message(r[1], String)
            for r in mcap_messages(bag / 'signalled_0.mcap')] == sent
    assert [m.data for _topic, _t, m, _ts in rosbags_messages(bag)] == [
        f'signal test {i}' for i in range(20)]


def test_killed_recorder_is_recovered_by_bag_reindex(ros, tmp_path):
    bag = tmp_path / 'killed'
    process = _start_recorder(bag, '--flush-period', '0.1')
    try:
        sent = _publish_to_subprocess(ros, 20, bag / 'killed_0.mcap')
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagFormatError, match='reindex'):
        BagReader(bag)
    result = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bag', 'reindex',
                             str(bag)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'killed_0.mcap: 20 messages' in result.stdout
    assert [deserialize_message(r[1], String)
            for r in mcap_messages(bag / 'killed_0.mcap')] == sent
    assert len(rosbags_messages(bag)) == 20


def test_standalone_recorder_never_overwrites(tmp_path):
    bag = tmp_path / 'taken'
    bag.mkdir()
    (bag / 'taken_0.mcap').write_bytes(b'previous recording')
    process = _start_recorder(bag)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 1
    assert 'already exists' in err
    assert (bag / 'taken_0.mcap').read_bytes() == b'previous recording'
    assert os.listdir(bag) == ['taken_0.mcap']
