"""Replay publishes a bag's bytes in order, with the recorded spacing and QoS (real rclpy).

Timing tolerance. The arrivals, measured with the rmw receive timestamp, are compared with the
recorded log-time offsets divided by the rate, both counted from the first message; their
differences are taken less their median (the first arrival's own delay), the deviations.
The player sleeps in steps of at most 5 ms towards an absolute schedule, so a message that
the machine's load delays moves only its own arrival, and only later: with the second core
busy, one message of the recorded test came 30 ms late while the median deviation was
2.3 ms. So:

* the median |deviation| is within SPACING_TOLERANCE (5 ms): a rate off by 10 % makes it
  10-15 ms over the recorded test's 0.42-0.58 s and 7.5 ms over the rate test's 0.25 s;
* no message is early by more than MESSAGE_TOLERANCE (15 ms, below the smallest gap of
  20 ms), and at most LATE_ALLOWED (2) are late by more, each by at most LOAD_DELAY (0.1 s),
  a loaded machine's delay of one message.

A gap too short or too long moves every message after it against those before it, so it
fails one of these unless it is within the first or the last two gaps, where the one or two
messages it moves look like messages the load delayed.
"""

import statistics
import threading
import time

from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from plate_impact_ros.cli import main as cli_main
from plate_impact_ros.io import qos as qos_io
from plate_impact_ros.io.bag_reader import BagFormatError
from plate_impact_ros.io.bag_writer import BagWriter
from plate_impact_ros.io.player import BagPlayer, offer_qos, PlaybackError
from plate_impact_ros.io.recorder import TopicRecorder
from test_bag_support import cdr, mcap_messages, T0, text, wrench

pytestmark = pytest.mark.ros
SPACING_TOLERANCE = 0.005  # s: the median |deviation| (module docstring)
MESSAGE_TOLERANCE = 0.015  # s: one message's deviation, early or late (module docstring)
LATE_ALLOWED = 2           # messages later than MESSAGE_TOLERANCE, delayed by the load
LOAD_DELAY = 0.1           # s: the latest one of them (module docstring)
TIMEOUT = 15.0  # s: discovery and delivery bound on a loaded machine
WRENCH = 'geometry_msgs/msg/WrenchStamped'
STRING = 'std_msgs/msg/String'
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _listen(node, topic, msg_type=WrenchStamped, qos=100):
    """Subscribe raw; return the list that collects (bytes, rmw receive time in ns)."""
    got = []
    node.create_subscription(msg_type, topic, lambda data, info: got.append(
        (data, info['received_timestamp'])), qos, raw=True)
    return got


def _play(ros, player, done_when, what):
    """Run ``player.play()`` in a thread while spinning; return the number it published."""
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault('count', player.play()))
    thread.start()
    try:
        ros.spin_until(lambda: done_when() and not thread.is_alive(), what)
    finally:
        player.stop()
        thread.join(timeout=TIMEOUT)
    return result['count']


def _wait_matched(ros, player, topics):
    ros.spin_until(lambda: all(player.publishers[t].get_subscription_count() >= 1
                               for t in topics), 'the listener to match the player')


def _synthetic_bag(path, offsets_ms, topic='/replay/a', other=None):
    """Write wrenches at ``offsets_ms`` after T0 (and strings on ``other`` in between)."""
    with BagWriter(path) as bag:
        bag.add_topic(topic, WRENCH, [qos_io.profile_to_dict(QoSProfile(depth=10))])
        if other:
            bag.add_topic(other, STRING)
        for i, offset in enumerate(offsets_ms):
            bag.write(topic, cdr(wrench(i)), T0 + offset * 1_000_000)
            if other:
                bag.write(other, cdr(text(i)), T0 + offset * 1_000_000 + 1)
    return [(r[1], r[2]) for r in mcap_messages(path / f'{path.name}_0.mcap') if r[0] == topic]


def _assert_spacing(received, recorded, rate):
    got = [(t - received[0][1]) * 1e-9 for _d, t in received]
    want = [(t - recorded[0][1]) * 1e-9 / rate for _d, t in recorded]
    lag = [g - w for g, w in zip(got, want)]
    offset = statistics.median(lag)
    deviation = [x - offset for x in lag]
    typical = statistics.median(abs(d) for d in deviation)
    late = [d for d in deviation if d > MESSAGE_TOLERANCE]
    assert (typical <= SPACING_TOLERANCE and min(deviation) >= -MESSAGE_TOLERANCE
            and len(late) <= LATE_ALLOWED and max(deviation) <= LOAD_DELAY), (
        f'spacing off: median deviation {typical * 1e3:.1f} ms, deviations (ms) '
        f'{[round(d * 1e3, 1) for d in deviation]}: {got} vs {want}')


def test_the_spacing_check_takes_a_delayed_message_and_refuses_a_wrong_spacing():
    # the recorded offsets and the arrivals of a replay with the second core busy (s)
    want = [0.0, 0.03346, 0.09166, 0.16087, 0.18260, 0.29434, 0.31802, 0.35175, 0.40161,
            0.43887, 0.49828, 0.58484]
    loaded = [0.0, 0.02266, 0.07786, 0.14930, 0.20345, 0.28224, 0.30828, 0.34235, 0.39397,
              0.42513, 0.50032, 0.57608]

    def passes(arrivals, rate=1.0):
        as_ns = [(b'', round(x * 1e9)) for x in arrivals]
        try:
            _assert_spacing(as_ns, [(b'', round(x * 1e9)) for x in want], rate)
        except AssertionError:
            return False
        return True

    assert passes(want) and passes(loaded)          # one message 30 ms late: the load
    assert passes([x / 2 for x in want], rate=2.0)
    assert not passes(want, rate=2.0)               # the recorded spacing where twice the rate
    assert not any(passes([x * scale for x in want]) for scale in (0.9, 1.1))
    assert not passes([0.0] * len(want))            # all at once
    for k in range(1, len(want)):                   # one gap dropped, one doubled
        gap = want[k] - want[k - 1]
        dropped = passes([x - gap * (i >= k) for i, x in enumerate(want)])
        doubled = passes([x + gap * (i >= k) for i, x in enumerate(want)])
        assert dropped == (k <= 2) and doubled == (k >= len(want) - 2), k  # the ends: docstring


def test_record_then_replay_gives_same_bytes_order_and_spacing(ros, tmp_path):
    talker = ros.node('talker')
    publisher = talker.create_publisher(WrenchStamped, '/slam/wrench', 10)
    recorder = TopicRecorder(ros.node('recorder'), tmp_path / 'rec', topics=['/slam/wrench'])
    ros.spin_until(lambda: publisher.get_subscription_count() == 1, 'the recorder')
    gaps = [0.0, 0.02, 0.02, 0.06, 0.02, 0.1, 0.02, 0.02, 0.04, 0.02, 0.02, 0.08]
    for i, gap in enumerate(gaps):
        ros.spin_for(gap)
        publisher.publish(wrench(i))
    ros.spin_until(lambda: recorder.message_count == len(gaps), 'the recording')
    recorder.close()
    recorded = [(r[1], r[2]) for r in mcap_messages(tmp_path / 'rec' / 'rec_0.mcap')]

    listener = ros.node('listener')
    got = _listen(listener, '/slam/wrench')
    player = BagPlayer(ros.node('player'), tmp_path / 'rec')
    _wait_matched(ros, player, ['/slam/wrench'])
    count = _play(ros, player, lambda: len(got) == len(gaps), 'the replayed messages')
    player.close()
    assert count == len(gaps)
    assert [d for d, _t in got] == [d for d, _t in recorded]  # same bytes, same order
    _assert_spacing(got, recorded, rate=1.0)


def test_rate_and_topic_selection(ros, tmp_path):
    recorded = _synthetic_bag(tmp_path / 'bag', [0, 100, 200, 300, 400, 500],
                              other='/replay/b')
    listener = ros.node('listener')
    got_a = _listen(listener, '/replay/a')
    got_b = _listen(listener, '/replay/b', String)
    player = BagPlayer(ros.node('player'), tmp_path / 'bag', rate=2.0, topics=['/replay/a'])
    assert list(player.publishers) == ['/replay/a']
    _wait_matched(ros, player, ['/replay/a'])
    _play(ros, player, lambda: len(got_a) == 6, 'six messages')
    ros.spin_for(0.1)
    player.close()
    assert [d for d, _t in got_a] == [d for d, _t in recorded]
    _assert_spacing(got_a, recorded, rate=2.0)  # 50 ms apart instead of 100 ms
    assert got_b == []


def test_start_offset_skips_the_beginning(ros, tmp_path):
    recorded = _synthetic_bag(tmp_path / 'bag', [0, 100, 200, 300, 400, 500])
    got = _listen(ros.node('listener'), '/replay/a')
    player = BagPlayer(ros.node('player'), tmp_path / 'bag', start_offset=0.25)
    _wait_matched(ros, player, ['/replay/a'])
    start = time.time_ns()
    _play(ros, player, lambda: len(got) == 3, 'the last three messages')
    player.close()
    assert [d for d, _t in got] == [d for d, _t in recorded[3:]]
    # the three (300, 400, 500 ms) come 50, 150, 250 ms after the start point (250 ms): the
    # median of their lags (one message the load delays does not move it) not early, and
    # late by at most 20 ms, the player's start in its thread included (the bound this test
    # had on the first message alone)
    lags = [(t - start) * 1e-9 - (r - recorded[0][1]) * 1e-9 + 0.25
            for (_d, t), (_r, r) in zip(got, recorded[3:])]
    assert -SPACING_TOLERANCE <= statistics.median(lags) <= MESSAGE_TOLERANCE + 0.005, lags
    _assert_spacing(got, recorded[3:], rate=1.0)


def test_loop_repeats_the_bag(ros, tmp_path):
    recorded = _synthetic_bag(tmp_path / 'bag', [0, 20, 40])
    got = _listen(ros.node('listener'), '/replay/a')
    player = BagPlayer(ros.node('player'), tmp_path / 'bag', loop=True)
    _wait_matched(ros, player, ['/replay/a'])
    thread = threading.Thread(target=player.play)
    thread.start()
    try:
        ros.spin_until(lambda: len(got) >= 7, 'seven messages (more than two passes)')
    finally:
        player.stop()
        thread.join(timeout=TIMEOUT)
    player.close()
    assert not thread.is_alive()
    data = [d for d, _t in recorded]
    assert [d for d, _t in got[:6]] == data + data
    assert got[6][0] == data[0]


def test_clock_is_published_with_bag_time(ros, tmp_path):
    _synthetic_bag(tmp_path / 'bag', [0, 100, 200, 300])
    clocks = []
    listener = ros.node('listener')
    listener.create_subscription(Clock, '/clock', clocks.append, 100)
    player = BagPlayer(ros.node('player'), tmp_path / 'bag', clock_frequency=50.0)
    ros.spin_until(lambda: player._clock_publisher.get_subscription_count() == 1,
                   'the /clock listener')
    _play(ros, player, lambda: True, 'the playback')
    ros.spin_for(0.1)
    player.close()
    times = [c.clock.sec * 10 ** 9 + c.clock.nanosec for c in clocks]
    # 0.3 s at 50 Hz is 15 ticks; allow for scheduling losses on a loaded machine
    assert len(times) >= 10
    assert times == sorted(times)
    assert T0 <= times[0] <= T0 + 25_000_000  # the first tick at (or near) the bag start
    assert T0 + 250_000_000 <= times[-1] <= T0 + 325_000_000  # the last near the end (300 ms)


def test_recorded_qos_is_offered_again(ros, tmp_path):
    latched = qos_io.profile_to_dict(LATCHED)
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/replay/latched', STRING, [latched])
        bag.add_topic('/replay/mixed', STRING,
                      [latched, qos_io.profile_to_dict(qos_profile_sensor_data)])
        for i in range(3):
            bag.write('/replay/latched', cdr(text(i)), T0 + i * 1000)
    player = BagPlayer(ros.node('player'), tmp_path / 'bag')
    player.play()
    # a subscriber that joins after the playback still gets the latched messages
    late = _listen(ros.node('late'), '/replay/latched', String,
                   QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    ros.spin_until(lambda: len(late) == 3, 'the latched messages')
    assert [d for d, _t in late] == [r[1] for r in mcap_messages(tmp_path / 'bag' / 'bag_0.mcap')]
    info = ros.node('probe').get_publishers_info_by_topic('/replay/mixed')
    # offers that disagree fall back to the default (reliable, volatile)
    assert [int(i.qos_profile.durability) for i in info] == [int(DurabilityPolicy.VOLATILE)]
    player.close()
    assert offer_qos([latched]).depth == 10  # history: keep last 10, as rosbag2 re-offers


def test_bad_options_are_refused_with_the_option_name(ros, tmp_path):
    _synthetic_bag(tmp_path / 'bag', [0, 100])
    node = ros.node('player')
    for kwargs, match in [({'rate': 0}, '--rate'), ({'start_offset': -1}, '--start-offset'),
                          ({'start_offset': 5}, '--start-offset 5 s is not before the end'),
                          ({'topics': ['/nope']}, r"--topics \['/nope'\] not in the bag"),
                          ({'clock_frequency': -1}, '--clock')]:
        with pytest.raises(PlaybackError, match=match):
            BagPlayer(node, tmp_path / 'bag', **kwargs)


def test_replay_command_plays_a_bag(ros, tmp_path):
    """``plate-impact replay`` (the replay node, in its own context) reaches a subscriber."""
    recorded = _synthetic_bag(tmp_path / 'bag', [0, 30, 60, 90])
    got = _listen(ros.node('listener'), '/replay/a')
    codes = []
    # --delay leaves the player's publisher time to be discovered before the first message
    thread = threading.Thread(target=lambda: codes.append(cli_main(
        ['replay', str(tmp_path / 'bag'), '--delay', '1.5', '--clock', '20'])))
    thread.start()
    try:
        ros.spin_until(lambda: len(got) == 4 and not thread.is_alive(), 'the replayed bag')
    finally:
        thread.join(timeout=TIMEOUT)
    assert codes == [0]
    assert [d for d, _t in got] == [d for d, _t in recorded]
    _assert_spacing(got, recorded, rate=1.0)


def test_replay_command_gives_clear_errors(tmp_path, capsys):
    foreign = tmp_path / 'photo.jpg'
    foreign.write_bytes(b'\xff\xd8\xff\xe0 not a bag')
    assert cli_main(['replay', str(foreign)]) == 1
    assert 'is not an MCAP file' in capsys.readouterr().err
    assert cli_main(['replay', str(tmp_path / 'missing')]) == 1
    assert 'does not exist' in capsys.readouterr().err
    _synthetic_bag(tmp_path / 'bag', [0, 100, 200])
    path = tmp_path / 'bag' / 'bag_0.mcap'
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside the (only) chunk
    path.write_bytes(bytes(data))
    assert cli_main(['replay', str(tmp_path / 'bag')]) == 1
    assert 'corrupted' in capsys.readouterr().err


def test_corrupted_bag_is_refused_before_play(ros, tmp_path):
    _synthetic_bag(tmp_path / 'bag', [0, 100])
    path = tmp_path / 'bag' / 'bag_0.mcap'
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF
    path.write_bytes(bytes(data))
    # refused before anything is published: the whole bag is checked first
    with pytest.raises(BagFormatError, match='corrupted.*chunk 1 .*fails its check'):
        BagPlayer(ros.node('player'), tmp_path / 'bag')
    # unchecked, the damaged chunk still stops playback with the error, not garbage
    player = BagPlayer(ros.node('player_unchecked'), tmp_path / 'bag', verify=False)
    with pytest.raises(BagFormatError, match='corrupted'):
        player.play()
    player.close()
