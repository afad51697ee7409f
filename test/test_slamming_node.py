"""The slamming node in a real rclpy context: odometry in, impacts, services, parameters.

Real publishers, subscribers and service clients in the same process (no launch, no mocks).
The solver runs with cheap settings (rigid plate M = 2, coarse step, short t_end) so that the
whole file stays within a few tens of seconds.
"""

import math
import os
import signal
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Empty
from std_srvs.srv import Trigger

from plate_impact_ros import conversions as conv
from plate_impact_ros import parameters
from plate_impact_ros.share import package_file
from plate_impact_ros.slamming_node import ALL_PARAMETERS, SlammingNode, SUMMARY_QOS
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings

pytestmark = pytest.mark.ros

#: cheap solver settings: rigid plate (no dry period to resolve), coarse step, 0.1 L/U
CHEAP = {'solver.modes': 2, 'solver.dt_max': 5e-3, 'solver.t_end': 0.1,
         'solver.ventilation': False}
MOUNT = {'plate.trailing_edge_x': -2.0, 'plate.trailing_edge_y': 0.0,
         'plate.trailing_edge_z': -0.5, 'plate.inclination_deg': 8.0, 'plate.span': 2.0}
WAIT = 20.0  # s: generous upper bound for one cheap solve plus delivery on a loaded machine


class Harness:
    """The node under test, a probe node with subscribers and clients, one spinning executor."""

    def __init__(self, overrides):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        # the tests stamp odometry on their own clock (from 1000 s), not the node's
        values = dict(CHEAP, **MOUNT, **{'kinematics.max_clock_offset': 0.0})
        values.update(overrides)
        self.node = SlammingNode(context=self.context, parameter_overrides=[
            Parameter(name, value=value) for name, value in values.items()])
        self.probe = rclpy.create_node('probe', context=self.context)
        self.received = {'wrench': [], 'separation': [], 'turnover': [], 'stress': [],
                         'diagnostics': [], 'summary': [], 'hull': [], 'load': [],
                         'load_hull': [], 'load_world': []}
        self._lock = threading.Lock()
        for key, kind, topic, qos in (
                ('wrench', WrenchStamped, 'slamming/wrench', 1000),
                ('hull', WrenchStamped, 'slamming/wrench_hull', 1000),
                ('load', WrenchStamped, 'slamming/load', 1000),
                ('load_hull', WrenchStamped, 'slamming/load_hull', 1000),
                ('load_world', WrenchStamped, 'slamming/load_world', 1000),
                ('separation', PointStamped, 'slamming/separation_point', 1000),
                ('turnover', PointStamped, 'slamming/turnover_point', 1000),
                ('stress', PointCloud2, 'slamming/stress', 1000),
                ('diagnostics', DiagnosticArray, '/diagnostics', 100),
                ('summary', DiagnosticArray, 'slamming/impact_summary', SUMMARY_QOS)):
            self.probe.create_subscription(kind, topic, self._keep(key), qos)
        self.odometry = self.probe.create_publisher(Odometry, 'odometry', 10)
        self.trigger_topic = self.probe.create_publisher(Empty, 'impact_trigger', 10)
        self.trigger = self.probe.create_client(Trigger, 'trigger_impact')
        self.set_parameters = self.probe.create_client(SetParameters,
                                                       'slamming_node/set_parameters')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self._spinning = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        assert self.trigger.wait_for_service(timeout_sec=10.0)
        self.wait_for(lambda: self.odometry.get_subscription_count() >= 1)

    def _keep(self, key):
        def callback(msg):
            with self._lock:
                self.received[key].append(msg)
        return callback

    def messages(self, key):
        with self._lock:
            return list(self.received[key])

    def wait_for(self, predicate, timeout=WAIT):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.02)
        return predicate()

    def call(self, client, request):
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        assert done.wait(WAIT), 'service call timed out'
        return future.result()

    def statuses(self, prefix):
        return [s for msg in self.messages('diagnostics') for s in msg.status
                if s.name.startswith(prefix)]

    def impact_statuses(self):
        return self.statuses('slamming_node: impact')

    def _spin(self):
        while self._spinning:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        # the spinning thread leaves its loop before the executor shuts down (a callback
        # in progress while rclpy shuts an executor down can find its guard condition gone)
        self._spinning = False
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def harness(request):
    created = []

    def make(**overrides):
        h = Harness(overrides)
        created.append(h)
        return h
    yield make
    for h in created:
        h.close()


def odometry_msg(stamp_ns, z, forward=25.0, descent=6.0, x=0.0, quaternion=(0, 0, 0, 1)):
    msg = Odometry()
    msg.header.stamp = conv.time_msg(stamp_ns)
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x = float(x)
    msg.pose.pose.position.z = float(z)
    (msg.pose.pose.orientation.x, msg.pose.pose.orientation.y, msg.pose.pose.orientation.z,
     msg.pose.pose.orientation.w) = (float(q) for q in quaternion)
    msg.twist.twist.linear.x = float(forward)
    msg.twist.twist.linear.z = -float(descent)
    return msg


def values_of(status):
    return {kv.key: kv.value for kv in status.values}


def direct_solution(eps_deg=8.0, U=25.0, V=6.0):
    values = parameters.resolve(dict(CHEAP, **{
        'impact.angle_deg': eps_deg, 'impact.horizontal_speed': U,
        'impact.vertical_speed': V}))
    return solve(ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values))


BASE_NS = 1000 * 10 ** 9  # odometry stamps start at 1000 s (exact in float seconds)


@pytest.mark.parametrize('horizon, source', [(None, 'predicted touchdown'),
                                             (0.0, 'touchdown')])
def test_descending_odometry_gives_one_impact_matching_the_solver(harness, horizon, source):
    # by default the touchdown is predicted and solved ahead (kinematics.prediction_horizon
    # 0.3 s); with the horizon 0 it is solved at the crossing: the same impact either way
    h = harness(**({} if horizon is None else {'kinematics.prediction_horizon': horizon}))
    # level hull, 25 m/s forward, 6 m/s down; trailing edge (hull z = -0.5) starts 0.3 m
    # above the water: it crosses z = 0 at 0.05 s. Samples every 10 ms for 0.2 s.
    for k in range(21):
        t = 0.01 * k
        h.odometry.publish(odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * t, x=25.0 * t))
        time.sleep(0.005)
    assert h.wait_for(lambda: h.messages('summary')), 'no impact summary published'
    reference = direct_solution()
    n = len(reference.t)
    assert h.wait_for(lambda: len(h.messages('wrench')) >= n)
    time.sleep(0.3)  # anything extra (a second impact) would arrive by now
    assert h.node.counts().get('accepted_impacts') == 1
    assert len(h.impact_statuses()) == 1
    status = h.impact_statuses()[0]
    values = values_of(status)
    assert values['source'] == source and values['stop_reason'] == reference.stop_reason
    # detected (or predicted: extrapolated linearly) conditions: exact up to rounding
    # (linear motion, printed with 6 digits)
    assert float(values['eps_deg']) == pytest.approx(8.0, rel=1e-6)
    assert (float(values['U']), float(values['V'])) == pytest.approx((25.0, 6.0), rel=1e-6)

    wrenches = h.messages('wrench')
    assert len(wrenches) == n  # every solver sample, delivered reliably, nothing else
    start_ns = BASE_NS + 50_000_000  # the crossing, interpolated exactly (linear motion)
    offsets = np.array([conv.stamp_ns(w.header.stamp) - start_ns for w in wrenches])
    expected = np.rint(reference.physical_time * 1e9)
    # stamps follow t L/U: the crossing time in float seconds is exact to ~1e-13 s, so the
    # only difference is the 1 ns rounding of the interpolated start
    np.testing.assert_allclose(offsets, expected, atol=1.0)
    force = np.array([w.wrench.force.z for w in wrenches])
    torque = np.array([w.wrench.torque.y for w in wrenches])
    span = MOUNT['plate.span']
    # eps from atan2(sin, cos) of 8 deg is 8 deg to ~1e-16: the node solved the same problem,
    # so the loads agree to rounding (rtol 1e-9 leaves room for the eps round trip only)
    np.testing.assert_allclose(force, reference.force_per_span * span, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(torque, -reference.moment_per_span * span, rtol=1e-9,
                               atol=1e-6)
    assert all(w.header.frame_id == 'plate' for w in wrenches)
    assert float(values['peak_force']) == pytest.approx(reference.peak_force()[0] * span,
                                                        rel=1e-5)
    # contact points: separation at c1 L, turnover at c2 L
    turnover = h.messages('turnover')
    assert len(turnover) == n
    np.testing.assert_allclose([p.point.x for p in turnover], reference.c2 * 2.5, rtol=1e-9)


def test_service_with_no_kinematics_fails_cleanly_then_both_sources_work(harness):
    h = harness()
    response = h.call(h.trigger, Trigger.Request())
    assert not response.success and 'no kinematics' in response.message
    assert h.node.counts().get('accepted_impacts', 0) == 0

    # source = parameters: eps, U, V from impact.* (here a different case than the default)
    result = h.node.set_parameters([Parameter('impact.source', value='parameters'),
                                    Parameter('impact.angle_deg', value=10.0)])
    assert all(r.successful for r in result)
    response = h.call(h.trigger, Trigger.Request())
    assert response.success, response.message
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    values = values_of(h.impact_statuses()[0])
    assert values['source'] == 'parameters' and float(values['eps_deg']) == 10.0

    # source = kinematics: one good sample of a hull pitched 2 deg nose-up, well above water
    h.node.set_parameters([Parameter('impact.source', value='kinematics')])
    pitch = math.radians(2.0)
    quaternion = (0.0, math.sin(-pitch / 2), 0.0, math.cos(-pitch / 2))
    now_ns = h.node.get_clock().now().nanoseconds
    h.odometry.publish(odometry_msg(now_ns, 5.0, forward=20.0, descent=4.0,
                                    quaternion=quaternion))
    assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) >= 1)
    response = h.call(h.trigger, Trigger.Request())
    assert response.success, response.message
    assert h.wait_for(lambda: len(h.impact_statuses()) == 2)
    values = values_of(h.impact_statuses()[1])
    assert values['source'] == 'kinematics'
    # the plate's angle to the water is inclination + pitch = 10 deg; U and V are the
    # trailing edge's: with no rotation rate they are the hull's velocity turned by the pitch
    assert float(values['eps_deg']) == pytest.approx(10.0, rel=1e-6)
    assert float(values['U']) == pytest.approx(20.0 * math.cos(pitch)
                                               + 4.0 * math.sin(pitch), rel=1e-6)
    assert float(values['V']) == pytest.approx(4.0 * math.cos(pitch)
                                               - 20.0 * math.sin(pitch), rel=1e-6)


def double_param(name, value):
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=value))


def test_out_of_range_and_inconsistent_parameters_are_refused(harness):
    h = harness()
    request = SetParameters.Request(parameters=[double_param('plate.length', -1.0)])
    result = h.call(h.set_parameters, request).results[0]
    assert not result.successful and 'plate.length' in result.reason
    assert h.node.get_parameter('plate.length').value == 2.5

    # within the table's range [4, 1000] but the solver needs >= 10 steps per period
    before = h.node.get_parameter('solver.steps_per_period').value
    request = SetParameters.Request(parameters=[
        double_param('solver.steps_per_period', 5.0)])
    result = h.call(h.set_parameters, request).results[0]
    assert not result.successful and 'steps_per_period' in result.reason
    assert h.node.get_parameter('solver.steps_per_period').value == before

    result = h.node.set_parameters([Parameter('publish.mode', value='sideways')])[0]
    assert not result.successful and 'burst, paced' in result.reason
    assert h.node.get_parameter('publish.mode').value == 'burst'

    result = h.node.set_parameters([Parameter('water.level', value=0.25)])[0]
    assert result.successful
    assert h.node.get_parameter('water.level').value == 0.25


def test_nan_odometry_is_reported_and_not_solved(harness):
    h = harness()
    h.odometry.publish(odometry_msg(BASE_NS, math.nan))
    assert h.wait_for(lambda: h.statuses('slamming_node: kinematics'))
    status = h.statuses('slamming_node: kinematics')[0]
    assert status.level == DiagnosticStatus.WARN
    assert 'pose.position is not finite' in status.message
    response = h.call(h.trigger, Trigger.Request())
    assert not response.success and 'no kinematics' in response.message
    counts = h.node.counts()
    assert counts['rejected_samples'] == 1 and counts.get('accepted_impacts', 0) == 0
    assert not h.impact_statuses()
    h.node.publish_health()
    assert h.wait_for(lambda: h.statuses('slamming_node: health'))
    health = values_of(h.statuses('slamming_node: health')[-1])
    assert health['rejected_samples'] == '1'


#: a slower solve (smaller step, longer t_end: ~0.4 s with the compiled kernel, 15000
#: samples) so that triggers arrive while it is busy; every 250th sample published (the
#: publishing of every sample, not the solve, is what takes time: 3000 samples took 5-6 s on
#: an idle machine, and a wait of WAIT must be 10 times the work it waits for)
SLOW_SOLVE = {'solver.t_end': 0.3, 'solver.dt_max': 2e-5}
SLOW = dict(SLOW_SOLVE, **{'impact.source': 'parameters', 'queue.depth': 1,
                           'publish.every': 250})


def test_a_burst_of_triggers_respects_the_queue_bound(harness):
    h = harness(**SLOW)
    futures = [h.trigger.call_async(Trigger.Request()) for _ in range(5)]
    for _ in range(3):
        h.trigger_topic.publish(Empty())
    assert h.wait_for(lambda: all(f.done() for f in futures))
    responses = [f.result() for f in futures]
    refused = [r for r in responses if not r.success]
    assert h.node.wait_idle(WAIT)
    assert h.wait_for(lambda: len(h.impact_statuses()) == 2)
    counts = h.node.counts()
    # 8 triggers (5 service calls, 3 topic messages, in whatever order the executor takes
    # them) arrive within milliseconds of a ~0.4 s solve: one solving + one queued, 6 refused
    assert counts['accepted_impacts'] == 2 and counts['solved_impacts'] == 2
    assert counts['refused_triggers'] == 6
    assert len(refused) >= 3
    assert all('queue full (queue.depth = 1)' in r.message for r in refused)
    time.sleep(0.3)
    assert len(h.impact_statuses()) == 2  # the refused ones are never solved later


def test_parameter_changes_apply_from_the_next_impact_only(harness):
    h = harness(**SLOW)
    assert h.call(h.trigger, Trigger.Request()).success
    # while impact 1 is being solved: a new angle and span, then impact 2
    result = h.node.set_parameters([Parameter('impact.angle_deg', value=10.0),
                                    Parameter('plate.span', value=4.0)])
    assert all(r.successful for r in result)
    assert h.node.busy
    assert h.call(h.trigger, Trigger.Request()).success
    assert h.node.wait_idle(WAIT)
    assert h.wait_for(lambda: len(h.impact_statuses()) == 2)
    first, second = (values_of(s) for s in h.impact_statuses())
    assert float(first['eps_deg']) == 8.0 and float(second['eps_deg']) == 10.0
    # the first impact keeps the span it was triggered with (2 m), the second has 4 m
    reference = solve(*problem_and_settings(**SLOW_SOLVE))
    peak = reference.peak_force()[0]
    assert float(first['peak_force']) == pytest.approx(2.0 * peak, rel=1e-8)
    reference = solve(*problem_and_settings(**dict(SLOW_SOLVE, **{'impact.angle_deg': 10.0})))
    peak = reference.peak_force()[0]
    assert float(second['peak_force']) == pytest.approx(4.0 * peak, rel=1e-8)


def problem_and_settings(**overrides):
    values = parameters.resolve(dict(CHEAP, **overrides))
    return ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values)


def test_parameter_descriptors_over_the_describe_service(harness):
    h = harness()
    client = h.probe.create_client(DescribeParameters, 'slamming_node/describe_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    names = sorted(parameters.IMPACT_PARAMETERS) + ['plate.span', 'water.level',
                                                    'queue.depth', 'publish.mode']
    descriptors = h.call(client, DescribeParameters.Request(names=names)).descriptors
    for name, descriptor in zip(names, descriptors):
        spec = ALL_PARAMETERS[name]
        assert descriptor.name == name and descriptor.description == spec.describe()
        if spec.unit:
            assert f'[{spec.unit}]' in descriptor.description
        if spec.type is float:
            (fp_range,) = descriptor.floating_point_range
            assert (fp_range.from_value, fp_range.to_value) == (spec.low, spec.high)
        elif spec.type is int:
            (int_range,) = descriptor.integer_range
            assert (int_range.from_value, int_range.to_value) == (spec.low, spec.high)
    assert 'burst, paced' in descriptors[-1].additional_constraints


def test_steel_plate_yaml_is_a_parameters_file_for_the_node():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = SlammingNode(context=context, cli_args=[
            '--ros-args', '--params-file', str(package_file('config/steel_plate.yaml'))])
        file_values = parameters.read_parameters_file(package_file('config/steel_plate.yaml'))
        assert file_values
        for name, value in file_values.items():
            assert node.get_parameter(name).value == value, name
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_health_status_is_published_periodically(harness):
    h = harness(**{'diagnostics.period': 0.1})
    assert h.wait_for(lambda: len(h.statuses('slamming_node: health')) >= 3, timeout=5.0)
    status = h.statuses('slamming_node: health')[-1]
    # no odometry yet with impact.source = kinematics: WARN, saying so
    assert status.level == DiagnosticStatus.WARN and 'no odometry' in status.message
    values = values_of(status)
    assert values['busy'] == 'False' and values['kinematics_age'] == 'inf'


def test_console_script_main_serves_and_stops_cleanly_on_sigint():
    # `ros2 run plate_impact_ros slamming_node` runs main(); here the same module as a process
    process = subprocess.Popen(
        [sys.executable, '-m', 'plate_impact_ros.slamming_node', '--ros-args',
         '-r', '__ns:=/main_test', '-p', 'impact.source:=parameters',
         '-p', 'solver.modes:=2', '-p', 'solver.t_end:=0.05', '-p', 'solver.dt_max:=0.005'],
        env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        probe = rclpy.create_node('main_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        wrenches = []
        probe.create_subscription(WrenchStamped, '/main_test/slamming/wrench', wrenches.append,
                                  1000)
        client = probe.create_client(Trigger, '/main_test/trigger_impact')
        assert client.wait_for_service(timeout_sec=WAIT), 'the node process did not come up'
        # a volatile topic only delivers once matched: wait for the process's publisher
        deadline = time.monotonic() + WAIT
        while probe.count_publishers('/main_test/slamming/wrench') < 1 and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # the publisher side matches the subscription a little later
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=WAIT)
        assert future.result().success, future.result().message
        n = len(direct_solution_with(**{'solver.t_end': 0.05, 'solver.dt_max': 0.005}).t)
        deadline = time.monotonic() + WAIT
        while len(wrenches) < n and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert len(wrenches) == n
        executor.shutdown()
        probe.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=WAIT)
    assert process.returncode == 0, output
    assert 'Traceback' not in output, output


def direct_solution_with(**overrides):
    return solve(*problem_and_settings(**dict({'solver.modes': 2}, **overrides)))


def test_touchdown_outside_the_theory_is_reported_and_not_solved(harness):
    # the plate mounted at 25 deg: the trailing edge crosses the water going down and
    # forward, but the angle is beyond the small-angle theory (20 deg)
    h = harness(**{'plate.inclination_deg': 25.0})
    for k in range(21):
        t = 0.01 * k
        h.odometry.publish(odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * t, x=25.0 * t))
        time.sleep(0.005)
    assert h.wait_for(lambda: h.statuses('slamming_node: touchdown'))
    status = h.statuses('slamming_node: touchdown')[0]
    assert status.level == DiagnosticStatus.ERROR
    assert 'touchdown not solved: angle too large' in status.message
    assert float(values_of(status)['eps_deg']) == pytest.approx(25.0, rel=1e-8)
    time.sleep(0.3)
    counts = h.node.counts()
    assert counts['rejected_impacts'] == 1 and counts.get('accepted_impacts', 0) == 0
    assert not h.impact_statuses() and not h.messages('wrench')


def test_a_hull_held_plate_turns_with_the_hull_and_loads_it(harness):
    # a clamped plate in prescribed motion: a bad supports value is refused by name and the
    # old one kept; a trigger from the kinematics of a hull pitching nose up at 0.2 rad/s
    # solves the impact with impact.pitch_rate = 0.2 (d eps/dt) and publishes, as the hull
    # wrench, what the plate transmits to the hull (not the water's force on it)
    h = harness(**{'plate.supports': 'clamped', 'impact.motion': 'prescribed',
                   'output.hull_wrench': True, 'solver.modes': 4})
    result = h.node.set_parameters([Parameter('plate.supports', value='welded')])[0]
    assert not result.successful and 'free, clamped, pinned' in result.reason
    assert h.node.get_parameter('plate.supports').value == 'clamped'
    now_ns = h.node.get_clock().now().nanoseconds
    msg = odometry_msg(now_ns, 5.0)
    msg.twist.twist.angular.y = -0.2                     # nose up (REP-103: y left)
    h.odometry.publish(msg)
    assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) >= 1)
    response = h.call(h.trigger, Trigger.Request())
    assert response.success, response.message
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    values = values_of(h.impact_statuses()[0])
    assert values['source'] == 'kinematics'
    # the trailing edge (-2, 0, -0.5) of the turning hull: v = (25, 0, -6) + w x p_te
    assert (float(values['U']), float(values['V'])) == pytest.approx((25.1, 6.4), rel=1e-6)
    reference = solve(*problem_and_settings(**dict({
        'plate.supports': 'clamped', 'impact.motion': 'prescribed', 'solver.modes': 4,
        'impact.pitch_rate': 0.2, 'impact.horizontal_speed': 25.1,
        'impact.vertical_speed': 6.4})))
    assert float(values['peak_force']) == pytest.approx(reference.peak_force()[0] * 2.0,
                                                        rel=1e-6)
    assert float(values['peak_support_stress']) == pytest.approx(
        reference.peak_support()[0], rel=1e-6)
    n = len(reference.t)
    assert h.wait_for(lambda: len(h.messages('hull')) >= n)
    hull = h.messages('hull')
    magnitude = np.array([math.hypot(w.wrench.force.x, w.wrench.force.z) for w in hull])
    np.testing.assert_allclose(magnitude, np.abs(reference.transmitted_force_per_span) * 2.0,
                               rtol=1e-6, atol=1e-6 * np.abs(magnitude).max())
    # and that is not the water's force on the plate (the plate's inertia takes a part)
    water = np.abs(reference.force_per_span) * 2.0
    assert np.abs(magnitude - water).max() > 0.01 * water.max()


def test_regular_head_waves_impact_at_the_analytic_phase_with_relative_eps_u_v(harness):
    # a level hull at 15 m/s and constant height in regular head seas (1 m, 6 s, deep
    # water, towards -x): the trailing edge, 0.5 m above the mean level, is met by the
    # rising surface where eta = 0.5; the node, fed real odometry at 100 Hz, must detect it
    # at that phase and solve the impact relative to the tilted, moving surface there
    omega = 2.0 * math.pi / 6.0
    k = omega ** 2 / 9.81
    encounter = omega + 15.0 * k
    base = BASE_NS * 1e-9
    # the wave phase theta = -k x - omega t + phi at the trailing edge x = 15 tau - 2,
    # t = base + tau is pi - encounter tau with this phi: a trough under it at tau = 0
    # (the detector arms), the rising surface through eta = 0.5 at encounter tau = 2 pi / 3
    phi = (math.pi - 2.0 * k + omega * base) % (2.0 * math.pi)
    # (solved at the touchdown: this test is about its detection, not its prediction)
    h = harness(**{'water.waves': 'regular', 'waves.amplitude': 1.0, 'waves.period': 6.0,
                   'waves.heading_deg': 180.0, 'waves.phase_deg': math.degrees(phi),
                   'kinematics.prediction_horizon': 0.0})
    start = 2.0 * math.pi / 3.0 / encounter
    steps = int((start + 0.5) / 0.01) + 1
    for n in range(steps):
        tau = 0.01 * n
        h.odometry.publish(odometry_msg(BASE_NS + n * 10_000_000, 1.0, forward=15.0,
                                        descent=0.0, x=15.0 * tau))
        time.sleep(0.002)
    assert h.wait_for(lambda: len(h.impact_statuses()) >= 1), 'no impact solved'
    time.sleep(0.3)
    assert len(h.impact_statuses()) == 1
    values = values_of(h.impact_statuses()[0])
    assert values['source'] == 'touchdown' and values['surface_source'] == 'regular'
    # the closed form of the surface there, theta = pi / 3 (deep-water Airy wave towards -x,
    # docs/waves.md): eta_x = a k sin(theta), u = -a omega cos(theta), w = a omega sin(theta)
    theta = math.pi / 3.0
    slope = k * math.sin(theta)
    u, w = -omega * math.cos(theta), omega * math.sin(theta)
    alpha = math.atan(slope)
    eps = math.radians(8.0) - alpha
    U = (15.0 - u) * math.cos(alpha) - w * math.sin(alpha)
    V = (15.0 - u) * math.sin(alpha) + w * math.cos(alpha)
    # within 0.5 %: the node interpolates between 10 ms samples (error ~ (omega_e dt)^2)
    assert float(values['eps_deg']) == pytest.approx(math.degrees(eps), rel=5e-3)
    assert float(values['U']) == pytest.approx(U, rel=5e-3)
    assert float(values['V']) == pytest.approx(V, rel=5e-3)
    assert float(values['start']) == pytest.approx(base + start, abs=1e-4)
    assert float(values['wave_elevation']) == pytest.approx(0.5, rel=5e-3)
    assert float(values['wave_slope_deg']) == pytest.approx(math.degrees(alpha), rel=5e-3)
    assert float(values['surface_velocity_z']) == pytest.approx(w, rel=5e-3)
    # calm water at the same height would see no impact at all: the wave made it
    assert float(values['V']) > 2.0 and float(values['eps_deg']) < 3.0


def test_the_simulators_water_surface_overrides_the_field_while_fresh(harness):
    # water_surface (nav_msgs/Odometry): a surface point, a frame whose z axis is the
    # normal (tilted 4 deg about y: the surface rises towards +x) and the particle velocity
    # in that frame; a trigger from the kinematics takes the relative eps, U, V against it;
    # when it is older than kinematics.max_age the node's own (calm) field is back
    from scipy.spatial.transform import Rotation
    h = harness(**{'kinematics.max_age': 0.5})
    tilt = Rotation.from_euler('y', -math.radians(4.0))
    surface = Odometry()
    surface.header.frame_id = surface.child_frame_id = 'odom'
    surface.pose.pose.position.z = 0.2
    (surface.pose.pose.orientation.x, surface.pose.pose.orientation.y,
     surface.pose.pose.orientation.z, surface.pose.pose.orientation.w) = tilt.as_quat()
    surface.twist.twist.linear.x, surface.twist.twist.linear.z = -0.5, 0.8   # surface frame
    publisher = h.probe.create_publisher(Odometry, 'water_surface', 10)
    assert h.wait_for(lambda: publisher.get_subscription_count() >= 1)
    publisher.publish(surface)
    assert h.wait_for(lambda: h.node.counts().get('water_surface_samples', 0) >= 1)
    now_ns = h.node.get_clock().now().nanoseconds
    h.odometry.publish(odometry_msg(now_ns, 5.0))     # level hull, 25 m/s forward, 6 m/s down
    assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) >= 1)
    h.node.set_parameters([Parameter('impact.source', value='kinematics')])
    assert h.call(h.trigger, Trigger.Request()).success
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    values = values_of(h.impact_statuses()[0])
    assert values['surface_source'] == 'water_surface'
    # the trailing edge's velocity (25, 0, -6) relative to the water, in the tilted plane
    alpha = math.radians(4.0)
    water = tilt.apply([-0.5, 0.0, 0.8])
    relative = np.array([25.0, 0.0, -6.0]) - water
    along = np.array([math.cos(alpha), 0.0, math.sin(alpha)])
    normal = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
    assert float(values['eps_deg']) == pytest.approx(8.0 - 4.0, rel=1e-6)
    assert float(values['U']) == pytest.approx(relative @ along, rel=1e-6)
    assert float(values['V']) == pytest.approx(-(relative @ normal), rel=1e-6)
    assert float(values['wave_slope_deg']) == pytest.approx(4.0, rel=1e-6)
    # stale after kinematics.max_age: the calm field again
    time.sleep(0.6)
    h.odometry.publish(odometry_msg(h.node.get_clock().now().nanoseconds, 5.0))
    assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) >= 2)
    assert h.call(h.trigger, Trigger.Request()).success
    assert h.wait_for(lambda: len(h.impact_statuses()) == 2)
    values = values_of(h.impact_statuses()[1])
    assert values['surface_source'] == 'calm'
    assert float(values['eps_deg']) == pytest.approx(8.0, rel=1e-6)
    # a surface whose normal points down is rejected and counted
    surface.pose.pose.orientation.x, surface.pose.pose.orientation.w = 1.0, 0.0
    surface.pose.pose.orientation.y = surface.pose.pose.orientation.z = 0.0
    publisher.publish(surface)
    assert h.wait_for(lambda: h.node.counts().get('rejected_water_surface', 0) >= 1)


def test_the_load_stream_delivers_the_impulse_at_its_rate_and_ends_with_zero(harness):
    # a hull yawed 30 deg and pitched 2 deg nose-up touches down; the load stream at 2 kHz:
    # one message per 0.5 ms from the touchdown, each the mean over its interval, so that a
    # simulator applying each for 0.5 ms receives the impact's impulse and angular impulse
    # (the solver's trapezoidal integrals, 1e-6); a zero closes it; the world frame is the
    # hull frame turned by the hull's attitude
    from scipy.spatial.transform import Rotation
    h = harness(**{'publish.rate': 2000.0})
    attitude = Rotation.from_euler('zy', [math.radians(30.0), -math.radians(2.0)])
    quaternion = attitude.as_quat()
    heading = attitude.apply([1.0, 0.0, 0.0])
    for k in range(21):
        t = 0.01 * k
        msg = odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * t, forward=25.0,
                           quaternion=quaternion)
        msg.twist.twist.linear.x, msg.twist.twist.linear.z = attitude.inv().apply(
            [25.0 * heading[0], 25.0 * heading[1], -6.0])[[0, 2]]
        msg.twist.twist.linear.y = attitude.inv().apply(
            [25.0 * heading[0], 25.0 * heading[1], -6.0])[1]
        msg.pose.pose.position.x, msg.pose.pose.position.y = 25.0 * t * heading[:2]
        h.odometry.publish(msg)
        time.sleep(0.005)
    assert h.wait_for(lambda: h.impact_statuses()), 'no impact'
    values = values_of(h.impact_statuses()[0])
    n = int(values['samples'])
    assert h.wait_for(lambda: len(h.messages('wrench')) >= n)
    loads = h.messages('load')
    start = conv.stamp_ns(loads[0].header.stamp)
    touchdown = int(round(float(values['start']) * 1e9))
    # on the clock's common 0.5 ms grid (several plates add up stamp by stamp), from the
    # grid point at or before the touchdown
    assert start % 500_000 == 0 and start <= touchdown < start + 500_000
    offsets = np.array([conv.stamp_ns(m.header.stamp) - start for m in loads])
    assert np.array_equal(offsets, np.arange(len(loads)) * 500_000)
    force = np.array([m.wrench.force.z for m in loads])
    torque = np.array([m.wrench.torque.y for m in loads])
    assert force[-1] == 0.0 and torque[-1] == 0.0 and force[:-1].max() > 0.0
    wrenches = h.messages('wrench')
    t = np.array([conv.stamp_ns(w.header.stamp) - touchdown for w in wrenches]) * 1e-9
    impulse = np.trapezoid([w.wrench.force.z for w in wrenches], t)
    angular = np.trapezoid([w.wrench.torque.y for w in wrenches], t)
    # the solver's first sample is at t_start = 1e-6 L/U (0.1 us), stamped to the ns
    assert force.sum() * 0.5e-3 == pytest.approx(impulse, rel=1e-6)
    assert torque.sum() * 0.5e-3 == pytest.approx(angular, rel=1e-6)
    # one message per solver sample, applied for 0.5 ms each, would have delivered the wrong
    # impulse: its samples are not 0.5 ms apart (measured 1.16 times the impulse with
    # etd4's 59 samples in 10 ms here, more than twice with Heun's 237)
    assert len(wrenches) * 0.5e-3 * np.mean([w.wrench.force.z for w in wrenches]) > \
        1.1 * impulse
    hull, world = h.messages('load_hull'), h.messages('load_world')
    assert len(hull) == len(world) == len(loads)
    for a, b in zip(hull[::9], world[::9]):
        np.testing.assert_allclose(
            attitude.apply([a.wrench.force.x, a.wrench.force.y, a.wrench.force.z]),
            [b.wrench.force.x, b.wrench.force.y, b.wrench.force.z], atol=1e-6)
        np.testing.assert_allclose(
            attitude.apply([a.wrench.torque.x, a.wrench.torque.y, a.wrench.torque.z]),
            [b.wrench.torque.x, b.wrench.torque.y, b.wrench.torque.z], atol=1e-6)
    assert world[0].header.frame_id == 'odom' and hull[0].header.frame_id == 'base_link'


def test_instances_in_namespaces_name_their_statuses_apart():
    # two slamming nodes on one hull (namespaces bow and stern): their /diagnostics statuses
    # carry the node's full name and a hardware_id, so a monitor tells them apart
    context = rclpy.context.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        values = dict(CHEAP, **MOUNT)
        for namespace in ('bow', 'stern'):
            nodes.append(SlammingNode(context=context, namespace=namespace,
                                      parameter_overrides=[
                                          Parameter(name, value=value)
                                          for name, value in values.items()]))
        statuses = [node.health_status() for node in nodes]
        assert [s.name for s in statuses] == ['bow/slamming_node: health',
                                              'stern/slamming_node: health']
        assert [s.hardware_id for s in statuses] == ['/bow/slamming_node',
                                                     '/stern/slamming_node']
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def test_a_predicted_touchdown_is_solved_ahead_and_published_from_the_crossing(harness):
    # kinematics.prediction_horizon: the trailing edge closing on the water at 6 m/s is
    # predicted to touch down 40 ms after the second sample; the impact is solved then and
    # published from the crossing, which the straight descent makes exactly the predicted
    # one: the same stamps and loads as the impact solved at the touchdown
    h = harness(**{'kinematics.prediction_horizon': 0.3})
    for k in range(21):
        t = 0.01 * k
        h.odometry.publish(odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * t, x=25.0 * t))
        time.sleep(0.005)
    assert h.wait_for(lambda: h.impact_statuses()), 'no impact'
    reference = direct_solution()
    n = len(reference.t)
    assert h.wait_for(lambda: len(h.messages('wrench')) >= n)
    time.sleep(0.3)
    statuses = h.impact_statuses()
    assert len(statuses) == 1 and h.node.counts().get('accepted_impacts') == 1
    values = values_of(statuses[0])
    assert values['source'] == 'predicted touchdown'
    assert h.node.counts().get('discarded_predictions', 0) == 0
    start_ns = BASE_NS + 50_000_000           # the crossing of the straight descent
    first = conv.stamp_ns(h.messages('load')[0].header.stamp)   # its grid point (1 ms)
    assert first % 1_000_000 == 0 and first <= start_ns + 1 < first + 1_000_000
    assert abs(int(round(float(values['start']) * 1e9)) - start_ns) <= 1
    force = np.array([w.wrench.force.z for w in h.messages('wrench')])
    # the predicted eps, U, V of a straight descent are the touchdown's to round-off
    np.testing.assert_allclose(force, reference.force_per_span * MOUNT['plate.span'],
                               rtol=1e-9, atol=1e-6)


def test_a_solved_prediction_is_released_by_the_clock_before_the_crossing(harness):
    # on sim time: three samples of a straight descent put the crossing at T0 + 0.2 s (two
    # predictions that agree: a steady one); the impact is solved ahead and held; with no
    # further odometry, the node's clock reaching the crossing less kinematics.release_lead
    # (20 ms) releases its load stream, stamped from the crossing: a simulator gets it
    # before it needs it
    from rosgraph_msgs.msg import Clock
    h = harness(**{'use_sim_time': True})
    clock = h.probe.create_publisher(Clock, '/clock', 10)
    t0 = 100 * 10 ** 9

    def at(ns):
        clock.publish(Clock(clock=conv.time_msg(ns)))
        assert h.wait_for(lambda: h.node.get_clock().now().nanoseconds == ns)
    at(t0)
    for k in range(3):          # the trailing edge 1.2, 1.14 and 1.08 m above the water
        h.odometry.publish(odometry_msg(t0 + k * 10_000_000, 1.7 - 0.06 * k, x=0.25 * k))
        assert h.wait_for(lambda: h.node.counts().get('odometry_samples', 0) == k + 1)
        at(t0 + (k + 1) * 10_000_000)
    crossing = t0 + 200_000_000
    assert h.wait_for(lambda: h.node.counts().get('accepted_impacts') == 1)
    time.sleep(1.0)             # solved by now (a cheap case), held: nothing published
    assert h.messages('load') == []
    at(crossing - 21_000_000)
    time.sleep(0.5)
    assert h.messages('load') == []
    at(crossing - 19_000_000)
    assert h.wait_for(lambda: h.impact_statuses()), 'not released'
    values = values_of(h.impact_statuses()[0])
    assert values['source'] == 'predicted touchdown'
    assert int(round(float(values['start']) * 1e9)) == crossing
    assert h.wait_for(lambda: h.messages('load'))
    first = conv.stamp_ns(h.messages('load')[0].header.stamp)
    assert first == crossing                      # on the 1 ms grid
    assert float(values['load_lead_min']) >= 0.019 - 1e-9


def test_a_prediction_the_conditions_move_away_from_is_replaced(harness):
    # the hull descends at 6 m/s, is predicted to touch down, then slows to 3 m/s: the
    # impact solved ahead (V = 6 m/s) is discarded at the next prediction (V = 3 m/s), which
    # is solved ahead in its place and confirmed by the touchdown
    h = harness(**{'kinematics.prediction_horizon': 0.3})
    z = 0.8
    for k in range(30):
        descent = 6.0 if k < 3 else 3.0
        h.odometry.publish(odometry_msg(BASE_NS + k * 10_000_000, z, descent=descent,
                                        x=0.25 * k))
        z -= descent * 0.01
        time.sleep(0.005)
    assert h.wait_for(lambda: h.node.counts().get('discarded_predictions', 0) == 1)
    assert h.wait_for(lambda: len(h.impact_statuses()) == 1)
    values = values_of(h.impact_statuses()[0])
    assert values['source'] == 'predicted touchdown'
    assert float(values['V']) == pytest.approx(3.0, rel=1e-6)
    assert h.node.counts().get('accepted_impacts') == 2       # the two predictions


def test_two_plates_on_one_hull_add_up_in_the_load_sum(tmp_path):
    # a bow and a stern plate (two slamming nodes in their namespaces, the stern plate 3 cm
    # lower and shorter: it touches down 5 ms first) on one descending hull; load_sum adds
    # their hull-frame
    # load streams stamp by stamp: the total's impulse is the sum of the plates' (1e-9),
    # on the common grid
    from plate_impact_ros.load_sum_node import LoadSum
    context = rclpy.context.Context()
    rclpy.init(context=context)
    values = dict(CHEAP, **MOUNT, **{'kinematics.max_clock_offset': 0.0})   # own clock
    plates = {'bow': {'plate.trailing_edge_x': 2.0, 'plate.trailing_edge_z': -0.5},
              'stern': {'plate.trailing_edge_x': -3.0, 'plate.trailing_edge_z': -0.53,
                        'plate.length': 2.0}}
    nodes, received = [], {'bow': [], 'stern': [], 'total': []}
    executor = SingleThreadedExecutor(context=context)
    try:
        for namespace, mounting in plates.items():
            nodes.append(SlammingNode(context=context, namespace=namespace,
                                      parameter_overrides=[
                                          Parameter(name, value=value) for name, value in
                                          dict(values, **mounting).items()]))
        nodes.append(LoadSum(context=context, parameter_overrides=[
            Parameter('inputs', value=['bow/slamming/load_hull', 'stern/slamming/load_hull'])]))
        probe = rclpy.create_node('probe', context=context)
        nodes.append(probe)
        for key, topic in (('bow', 'bow/slamming/load_hull'),
                           ('stern', 'stern/slamming/load_hull'),
                           ('total', 'slamming/load_hull_total')):
            probe.create_subscription(WrenchStamped, topic,
                                      lambda msg, key=key: received[key].append(msg), 1000)
        odometry = [probe.create_publisher(Odometry, f'{ns}/odometry', 10) for ns in plates]
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + WAIT
        while any(p.get_subscription_count() < 1 for p in odometry) and \
                time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for k in range(25):
            for publisher in odometry:
                publisher.publish(odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * 0.01 * k,
                                               x=0.25 * k))
            executor.spin_once(timeout_sec=0.005)

        def closed(key):
            return received[key] and received[key][-1].wrench.force.z == 0.0 and \
                len(received[key]) > 3
        while not (closed('bow') and closed('stern')) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # every input message handled by load_sum and every total it sent received (one
        # callback a spin: on a loaded machine hundreds are still waiting here)
        total_node = nodes[2]
        while time.monotonic() < deadline and not (
                total_node.received == len(received['bow']) + len(received['stern'])
                and len(received['total']) == total_node.published):
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
    assert closed('bow') and closed('stern')

    def by_stamp(messages):
        # the latest message of each stamp (a stamp is published again as plates add up)
        table = {}
        for msg in messages:
            table[conv.stamp_ns(msg.header.stamp)] = np.array([
                msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.y])
        return table
    bow, stern, total = (by_stamp(received[key]) for key in ('bow', 'stern', 'total'))
    assert min(stern) < min(bow)                        # the stern plate touches first
    assert all(stamp % 1_000_000 == 0 for stamp in total)          # the 1 kHz common grid
    assert set(total) == set(bow) | set(stern)
    for key in ('bow', 'stern'):
        assert np.abs(sum((bow if key == 'bow' else stern).values())).max() > 0.0
    impulse = (sum(bow.values()) + sum(stern.values())) * 1e-3
    assert np.allclose(sum(total.values()) * 1e-3, impulse, rtol=1e-9, atol=1e-9)
    # where only one plate is loaded the total is that plate's
    only_stern = min(stern)
    assert only_stern not in bow
    assert np.allclose(total[only_stern], stern[only_stern], rtol=1e-12, atol=1e-12)
    # and where both are (5 ms of the two 10 ms impacts overlap), their sum
    both = set(bow) & set(stern)
    assert len(both) >= 3
    for stamp in both:
        assert np.allclose(total[stamp], bow[stamp] + stern[stamp], rtol=1e-12, atol=1e-9)


def test_the_load_stream_goes_out_while_the_solver_runs(harness):
    # a long solve (0.3 L/U at steps of at most 2e-5: ~15000 samples): the load stream's
    # intervals are published as the solver hands out its samples, most of them before it
    # has finished, and the stream is the one built from the finished solution
    # (on sim time: the start, printed in seconds, is exact at 100 s, not at the wall clock)
    from rosgraph_msgs.msg import Clock
    from plate_impact_ros.load_messages import load_stream_msgs
    h = harness(**dict(SLOW_SOLVE, **{'impact.source': 'parameters', 'publish.every': 250,
                                      'publish.rate': 2000.0, 'use_sim_time': True}))
    clock = h.probe.create_publisher(Clock, '/clock', 10)
    clock.publish(Clock(clock=conv.time_msg(100 * 10 ** 9 + 123_456)))
    assert h.wait_for(lambda: h.node.get_clock().now().nanoseconds == 100 * 10 ** 9 + 123_456)
    assert h.call(h.trigger, Trigger.Request()).success
    assert h.wait_for(lambda: h.impact_statuses(), timeout=60.0), 'no impact'
    values = values_of(h.impact_statuses()[0])
    loads = h.messages('load')
    reference = parameters.resolve(dict(CHEAP, **SLOW_SOLVE))
    solution = solve(ImpactProblem.from_parameters(reference),
                     SolverSettings.from_parameters(reference))
    start = int(round(float(values['start']) * 1e9))
    batch = load_stream_msgs(solution, start, 2000.0, MOUNT['plate.span'],
                             ('plate', 'base_link', 'odom'), (-2.0, 0.0, -0.5),
                             math.radians(8.0))[0]
    assert h.wait_for(lambda: len(h.messages('load')) >= len(batch))
    loads = h.messages('load')
    assert [conv.stamp_ns(m.header.stamp) for m in loads] == \
        [conv.stamp_ns(m.header.stamp) for m in batch]
    force = np.array([m.wrench.force.z for m in loads])
    want = np.array([m.wrench.force.z for m in batch])
    # the same samples and integrals; an interval's end on a sample evaluated from either
    # side of it (load_stream.IntervalStream): 8 eps (intervals) of the largest load
    assert np.max(np.abs(force - want)) <= 8 * np.finfo(float).eps * len(want) * \
        np.max(np.abs(want))
    streamed = int(values['load_stamps_streamed'])
    # published before the solver finished: all but the intervals of its last blocks (60 of
    # 62 measured: the solve takes ~0.3 s, a block of 128 samples ~3 ms; at least half
    # allows for a worker thread starved for 0.15 s)
    assert streamed >= 0.5 * len(loads), (streamed, len(loads))
