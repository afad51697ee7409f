"""The slamming node with sim time and paced publishing, a solver failure, hull wrench, bag.

Same in-process harness as the other node tests (``node_harness.py``: a real rclpy context,
real topics).
"""

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from node_harness import direct_solution, harness, MOUNT, odometry_msg, values_of

from plate_impact_ros import conversions as conv

pytestmark = pytest.mark.ros
__all__ = ['harness']  # the fixture, re-used

T0_NS = 100 * 10 ** 9  # sim time at the trigger


def publish_clock(h, ns):
    h.clock.publish(Clock(clock=conv.time_msg(ns)))
    assert h.wait_for(lambda: h.node.get_clock().now().nanoseconds == ns), 'clock not taken'


def test_paced_publishing_follows_the_sim_clock_and_reports_lag(harness):
    h = harness(**{'use_sim_time': True, 'publish.mode': 'paced',
                   'impact.source': 'parameters'})
    h.clock = h.probe.create_publisher(Clock, '/clock', 10)
    publish_clock(h, T0_NS)
    response = h.call(h.trigger, Trigger.Request())
    assert response.success, response.message
    reference = direct_solution()
    stamps = np.rint(reference.physical_time * 1e9).astype(np.int64) + T0_NS
    # the clock stands still at T0: every sample lies after T0, so nothing may appear
    time.sleep(1.0)
    assert h.messages('wrench') == []
    # 4 ms of sim time later exactly the samples stamped up to then appear
    publish_clock(h, T0_NS + 4_000_000)
    due = int(np.count_nonzero(stamps <= T0_NS + 4_000_000))
    assert 0 < due < len(stamps)
    assert h.wait_for(lambda: len(h.messages('wrench')) >= due)
    time.sleep(0.5)
    wrenches = h.messages('wrench')
    assert len(wrenches) == due
    assert all(conv.stamp_ns(w.header.stamp) <= T0_NS + 4_000_000 for w in wrenches)
    # a jump to T0 + 1 s releases the rest, all late; the first of them the most
    publish_clock(h, T0_NS + 10 ** 9)
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    # the status and the last samples travel on different topics, so the status may be
    # taken first: wait for the samples too (a lost sample still fails the comparison)
    h.wait_for(lambda: len(h.messages('wrench')) >= len(stamps))
    wrenches = h.messages('wrench')
    assert [conv.stamp_ns(w.header.stamp) for w in wrenches] == stamps.tolist()
    values = values_of(h.impact_statuses()[0])
    assert values['publish_mode'] == 'paced'
    expected_lag = (T0_NS + 10 ** 9 - stamps[due]) * 1e-9
    # the lag is measured on the sim clock, which stands at T0 + 1 s while the rest goes out
    assert float(values['publish_lag_max']) == pytest.approx(expected_lag, abs=1e-9)


def test_solver_failure_is_reported_and_the_node_carries_on(harness):
    # a plate nearly parallel to the water (0.15 deg) hitting it slowly forward and fast down:
    # every condition is inside the parameter table, but chi = V/(eps U) ~ 8e4 is far
    # outside the solver's range, so solve() raises
    h = harness(**{'plate.inclination_deg': 0.15})
    now = h.node.get_clock().now().nanoseconds
    h.odometry.publish(odometry_msg(now, 5.0, forward=0.2, descent=40.0))
    assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) == 1)
    response = h.call(h.trigger, Trigger.Request())
    assert response.success, response.message
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    status = h.impact_statuses()[0]
    assert status.level == b'\x02' and 'solver raised' in status.message
    assert 'chi' in status.message
    assert h.messages('wrench') == []
    # the node carries on: the next impact (from the parameters) is solved and published
    h.node.set_parameters([Parameter('impact.source', value='parameters')])
    assert h.call(h.trigger, Trigger.Request()).success
    assert h.wait_for(lambda: len(h.impact_statuses()) == 2)
    # solved: the harness's solver.t_end = 0.1 cuts it (a WARN that says so), not a failure
    second = h.impact_statuses()[1]
    assert second.level == b'\x01' and second.message.startswith('cut at solver.t_end: ')
    assert h.node.counts()['failed_impacts'] == 1
    assert h.wait_for(lambda: len(h.messages('wrench')) == len(direct_solution().t))


def test_touchdown_recorded_to_a_bag_read_back_by_rosbags(harness, tmp_path):
    h = harness(**{'record.enabled': True, 'record.directory': str(tmp_path),
                   'output.hull_wrench': True})
    recorder = h.node.recorder_
    assert h.wait_for(lambda: '/odometry' in recorder.recorded_topics)
    h.descend()
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    n = len(direct_solution().t)
    assert h.wait_for(lambda: len(h.messages('wrench')) == n)
    time.sleep(0.3)
    bag = h.node.stop_recording()
    assert bag is not None and bag.startswith(str(tmp_path))
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts, hull = {}, []
    with Reader(bag) as reader:
        for connection, _time, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == '/slamming/wrench_hull':
                hull.append(typestore.deserialize_cdr(raw, connection.msgtype))
    # every sample of the burst is in the bag (back-pressure), and the odometry that led to it
    for topic in ('/slamming/wrench', '/slamming/wrench_hull', '/slamming/stress',
                  '/slamming/separation_point', '/slamming/turnover_point',
                  '/slamming/markers'):
        assert counts.get(topic) == n, (topic, counts)
    assert counts['/odometry'] == 21
    assert counts['/slamming/impact_summary'] == 1
    # the hull wrench: the plate force turned by the inclination (8 deg), in base_link
    plate = h.messages('wrench')
    b = math.radians(MOUNT['plate.inclination_deg'])
    assert all(w.header.frame_id == 'base_link' for w in hull)
    np.testing.assert_allclose([w.wrench.force.z for w in hull],
                               [w.wrench.force.z * math.cos(b) for w in plate], rtol=1e-12)
    np.testing.assert_allclose([w.wrench.force.x for w in hull],
                               [-w.wrench.force.z * math.sin(b) for w in plate], rtol=1e-12)


def test_recording_a_subset_of_topics_keeps_every_sample_without_timeouts(harness, tmp_path):
    h = harness(**{'record.enabled': True, 'record.directory': str(tmp_path),
                   'record.topics': ['slamming/wrench'], 'impact.source': 'parameters'})
    recorder = h.node.recorder_
    assert h.wait_for(lambda: '/slamming/wrench' in recorder.recorded_topics)
    assert h.call(h.trigger, Trigger.Request()).success
    n = len(direct_solution().t)
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    bag = h.node.stop_recording()
    with Reader(bag) as reader:
        topics = [connection.topic for connection, _t, _raw in reader.messages()]
    assert topics == ['/slamming/wrench'] * n
    # the wait counts only recorded topics: with one of five recorded it never times out
    assert h.node.counts().get('recorder_timeouts', 0) == 0


def test_paced_load_stream_keeps_to_the_clock_when_the_samples_lag(harness):
    # paced, on a sim clock running at real time (published here at ~500 Hz), with every one
    # of ~1000 samples on the per-sample topics: building their messages (~1 ms a sample)
    # makes those lag the clock by about a second (measured 1.37 s; a precondition: more than
    # 0.3 s). The load stream's last messages, which complete only when the solve ends, then
    # go out by the clock, late by no more than the solve itself (the impact starts at the
    # trigger, impact.source = parameters: ~0.16 s measured), not behind the samples (before:
    # 0.91 s late, with them). No load message may be later than half the samples' lag
    # (measured 0.12-0.2 of it; before, about 1)
    import threading
    from geometry_msgs.msg import WrenchStamped
    from plate_impact_ros.sample_publishing import LOAD_QOS, RESULTS_QOS
    h = harness(**{'use_sim_time': True, 'publish.mode': 'paced',
                   'impact.source': 'parameters', 'solver.dt_max': 1e-4,
                   'solver.t_end': 0.1, 'publish.every': 1})
    h.clock = h.probe.create_publisher(Clock, '/clock', 10)
    publish_clock(h, T0_NS)
    start = time.monotonic()

    def sim_now():                       # the sim clock the tick thread publishes
        return T0_NS + int((time.monotonic() - start) * 1e9)

    arrivals = {'load': [], 'wrench': []}
    for key, topic, qos in (('load', 'slamming/load', LOAD_QOS),
                            ('wrench', 'slamming/wrench', RESULTS_QOS)):
        h.probe.create_subscription(
            WrenchStamped, topic, lambda m, key=key: arrivals[key].append(
                (sim_now(), conv.stamp_ns(m.header.stamp))), qos)
    running = threading.Event()
    running.set()

    def tick():
        while running.is_set():
            h.clock.publish(Clock(clock=conv.time_msg(sim_now())))
            time.sleep(0.002)

    clock = threading.Thread(target=tick)
    clock.start()
    try:
        assert h.call(h.trigger, Trigger.Request()).success
        assert h.wait_for(lambda: len(h.impact_statuses()) == 1, timeout=60.0)
        assert h.wait_for(lambda: h.messages('load') and
                          h.messages('load')[-1].wrench.force.z == 0.0)   # the closing zero
    finally:
        running.clear()
        clock.join()
    values = values_of(h.impact_statuses()[0])
    assert values['publish_mode'] == 'paced'
    samples_lag = max(arrival - stamp for arrival, stamp in arrivals['wrench']) * 1e-9
    assert samples_lag > 0.3                                # the samples lagged
    load_late = max(arrival - stamp for arrival, stamp in arrivals['load']) * 1e-9
    assert load_late < 0.5 * samples_lag, (load_late, samples_lag)
