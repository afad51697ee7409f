"""The recorder under SIGKILL and write errors, with real processes, signals and file limits.

* SIGKILL in the middle of a 200 Hz stream, with the default flush interval (0.25 s): the bag,
  reindexed, holds every message sent up to at most the flush interval (plus delivery slack)
  before the kill, in order, read back by the ``mcap`` package's reader;
* a file-size limit (``RLIMIT_FSIZE``, SIGXFSZ ignored so that ``write`` raises ``EFBIG``) in
  a child process whose node records and goes on publishing: the recording stops with one
  ERROR naming the file and the cause, no traceback, the node's own traffic goes on, and the
  bag is recovered by reindex;
* the bag directory removed while recording: the next flush stops the recording with the
  cause; ``close`` does not raise;
* the standalone recorder under a file-size limit exits 1 with the cause, no traceback.
"""

import json
import os
from pathlib import Path
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from plate_impact_ros.io.bag_writer import DEFAULT_FLUSH_PERIOD
from plate_impact_ros.io.recorder import TopicRecorder
from plate_impact_ros.io.reindex import reindex
from plate_impact_ros.node_parameters import NODE_PARAMETERS
from test_bag_support import mcap_messages, messages_on_disk

pytestmark = pytest.mark.ros
#: s: delivery and executor delay on a loaded 2-core machine, beyond the flush interval
SLACK = 0.25


def _env(tmp_path):
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
                ROS_LOG_DIR=str(tmp_path / 'ros_log'))


def test_flush_interval_default_and_node_parameter(ros, tmp_path):
    spec = NODE_PARAMETERS['record.flush_interval']
    assert spec.default == DEFAULT_FLUSH_PERIOD == 0.25 and spec.unit == 's'
    plain = TopicRecorder(ros.node('plain'), tmp_path / 'a', topics=['/x'])
    assert plain.flush_period == 0.25
    plain.close()
    node = ros.node('configured', parameter_overrides=[
        Parameter('record.flush_interval', Parameter.Type.DOUBLE, 0.05)],
        automatically_declare_parameters_from_overrides=True)
    configured = TopicRecorder(node, tmp_path / 'b', topics=['/x'])
    assert configured.flush_period == 0.05
    configured.close()


def test_sigkill_loses_at_most_the_flush_interval(ros, tmp_path):
    bag = tmp_path / 'killed'
    process = subprocess.Popen(
        [sys.executable, '-m', 'plate_impact_ros.recorder_node', '--topics', '/kill/chat',
         '-o', str(bag)], env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        node = ros.node('kill_talker')
        publisher = node.create_publisher(String, '/kill/chat', 100)
        ros.spin_until(lambda: publisher.get_subscription_count() == 1,
                       'the recorder process to subscribe', timeout=30)
        # matched both ways: probes every 50 ms until one is on disk (any sent before the
        # recorder's reader matched the publisher are not delivered; bounded at 30 s)
        probes = 0
        deadline = time.monotonic() + 30.0
        while messages_on_disk(bag / 'killed_0.mcap') == 0:
            assert time.monotonic() < deadline, 'the recorder never wrote a probe'
            publisher.publish(String(data=f'probe {probes}'))
            probes += 1
            ros.spin_for(0.05)
        sent, stamps = [], []
        start = time.monotonic()
        while time.monotonic() - start < 2.0:       # 200 Hz for 2 s, killed in the stream
            message = String(data=f'kill test {len(sent)}')
            publisher.publish(message)
            sent.append(message)
            stamps.append(time.monotonic())
            ros.executor.spin_once(timeout_sec=0.005)
        killed_at = time.monotonic()
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    result = subprocess.run([sys.executable, '-m', 'plate_impact_ros', 'bag', 'reindex',
                             str(bag)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr     # nothing on disk was damaged
    recovered = [deserialize_message(r[1], String) for r in mcap_messages(bag / 'killed_0.mcap')]
    recovered = [m for m in recovered if not m.data.startswith('probe ')]
    assert recovered == sent[:len(recovered)]        # in order, none missing before the cut
    assert len(sent) > 200
    first_lost = stamps[len(recovered)] if len(recovered) < len(sent) else killed_at
    lost_window = killed_at - first_lost
    assert lost_window <= DEFAULT_FLUSH_PERIOD + SLACK, (
        f'lost the last {lost_window:.3f} s ({len(sent) - len(recovered)} of {len(sent)})')


CHILD = textwrap.dedent('''
    import json, resource, signal, sys, time
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from plate_impact_ros.io.recorder import TopicRecorder

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)        # so that write() raises EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (__LIMIT__, __LIMIT__))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('busy', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    publisher = node.create_publisher(String, '/fs/data', 100)
    seen = []
    node.create_subscription(String, '/fs/data', lambda m: seen.append(m.data), 100)
    errors = []
    recorder = TopicRecorder(node, __BAG__, topics=['/fs/data'], flush_period=0.05,
                             on_error=errors.append)
    deadline = time.monotonic() + 10
    while not recorder.recorded_topics and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    settle = time.monotonic() + 0.5
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.01)
    published, after = 0, None
    # ~200 kB/s: the limit is reached after ~1.5 s; then 150 messages more (the node going on),
    # however slow the machine (bounded at 60 s)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and (after is None or published < after[0] + 150):
        publisher.publish(String(data=f'{published:06d} ' + 'x' * 1000))
        published += 1
        if errors and after is None:
            after = (published, len(seen))
        stop = time.monotonic() + 0.005
        while time.monotonic() < stop:
            executor.spin_once(timeout_sec=0.001)
    for _ in range(50):
        executor.spin_once(timeout_sec=0.01)
    metadata = recorder.close()
    print(json.dumps({'errors': [str(e) for e in errors], 'error': str(recorder.error),
                      'published': published, 'seen': len(seen), 'after': after}))
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
''')


def test_file_size_limit_stops_recording_and_the_node_goes_on(tmp_path):
    bag = tmp_path / 'full'
    script = CHILD.replace("__LIMIT__", str(300_000)).replace("__BAG__", repr(str(bag)))
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            timeout=120, env=_env(tmp_path))
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert len(report['errors']) == 1 and report['errors'][0] == report['error']
    assert 'File too large' in report['error'] and str(bag / 'full_0.mcap') in report['error']
    stopped = [line for line in result.stderr.splitlines() if 'recording stopped' in line]
    assert len(stopped) == 1 and 'ERROR' in stopped[0] and 'File too large' in stopped[0]
    # the node went on publishing and receiving its own topic after the error
    published_then, seen_then = report['after']
    assert report['published'] - published_then > 100
    assert report['seen'] - seen_then > 100
    # what reached the disk is recovered, in order: all but the chunk the limit cut (about one
    # flush interval, 0.05 s = 10 kB here) of the ~285 messages that fit in 300 kB
    outcome = reindex(bag)
    payloads = [deserialize_message(r[1], String).data
                for r in mcap_messages(bag / 'full_0.mcap')]
    assert payloads == [f'{i:06d} ' + 'x' * 1000 for i in range(len(payloads))]
    assert len(payloads) > 200
    assert outcome.metadata.message_count == len(payloads)
    assert len(outcome.losses) == 1 and 'the file ends inside a record' in outcome.losses[0]


def test_removed_bag_directory_stops_recording(ros, tmp_path):
    node = ros.node('removed')
    publisher = node.create_publisher(String, '/rm/chat', 10)
    errors = []
    recorder = TopicRecorder(node, tmp_path / 'gone', topics=['/rm/chat'], flush_period=0.05,
                             on_error=errors.append)
    ros.spin_until(lambda: recorder.recorded_topics == ['/rm/chat'], 'the subscription')
    for i in range(5):
        publisher.publish(String(data=f'rm {i}'))
    ros.spin_until(lambda: recorder.message_count == 5, 'five messages recorded')
    shutil.rmtree(tmp_path / 'gone')
    ros.spin_until(lambda: errors, 'the recorder to notice')
    assert 'was removed while recording' in str(recorder.error)
    assert str(tmp_path / 'gone' / 'gone_0.mcap') in str(recorder.error)
    assert recorder.recorded_topics == []          # subscriptions dropped
    publisher.publish(String(data='after'))         # nothing raises in the executor
    ros.spin_for(0.2)
    assert recorder.close().message_count == 5      # no exception from a shutdown path
    assert recorder.close().message_count == 5      # idempotent
    assert errors == [recorder.error]
    assert not (tmp_path / 'gone').exists()         # nothing recreated half-way


def test_standalone_recorder_reports_a_full_disk(ros, tmp_path):
    bag = tmp_path / 'limited'

    def limit():   # in the child before exec: the recorder itself ignores SIGXFSZ
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))

    process = subprocess.Popen(
        [sys.executable, '-m', 'plate_impact_ros.recorder_node', '--topics', '/lim/chat',
         '-o', str(bag)], env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, preexec_fn=limit)
    try:
        node = ros.node('lim_talker')
        publisher = node.create_publisher(String, '/lim/chat', 100)
        ros.spin_until(lambda: publisher.get_subscription_count() == 1,
                       'the recorder process to subscribe', timeout=30)
        end = time.monotonic() + 20
        while process.poll() is None and time.monotonic() < end:
            publisher.publish(String(data='y' * 1000))
            ros.executor.spin_once(timeout_sec=0.002)
        out, err = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 1, err            # not -SIGXFSZ: the limit is an error
    assert 'Traceback' not in err
    assert 'File too large' in err and str(bag / 'limited_0.mcap') in err
    assert Path(bag / 'limited_0.mcap').stat().st_size <= 60_000
