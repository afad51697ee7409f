"""The in-process harness of the slamming node's tests: the node, a probe, one executor.

A real rclpy context of its own per harness, the node under test with cheap solver settings
(``CHEAP``: rigid plate M = 2, coarse step, short t_end) mounted as ``MOUNT``, and a probe
node that subscribes to every output topic and holds the clients of the node's services; a
thread spins both. The ``harness`` fixture makes them and closes them after the test. The
helpers build odometry on the tests' own clock (``BASE_NS``) and the direct solver runs
that the node's outputs are compared with.
"""

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Empty
from std_srvs.srv import Trigger

from plate_impact_ros import conversions as conv
from plate_impact_ros import parameters
from plate_impact_ros.slamming_node import SlammingNode, SUMMARY_QOS
from plate_impact_ros.solver import ImpactProblem, solve, SolverSettings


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

    def descend(self):
        """Publish the tests' straight descent, on their own clock (from ``BASE_NS``).

        A level hull at 25 m/s forward and 6 m/s down, its trailing edge (hull z = -0.5) 0.3
        m above the water at the first sample: it crosses z = 0 at 0.05 s. 21 samples 10 ms
        apart, published 5 ms apart.
        """
        for k in range(21):
            t = 0.01 * k
            self.odometry.publish(odometry_msg(BASE_NS + k * 10_000_000, 0.8 - 6.0 * t,
                                               x=25.0 * t))
            time.sleep(0.005)

    def trigger_on(self, msg):
        """Publish one odometry sample, trigger an impact on it; return its status's values.

        Waits until the node has the sample, asserts that the trigger service accepts, and
        waits for the one new impact status.
        """
        samples = self.node.counts().get('odometry_samples', 0)
        before = len(self.impact_statuses())
        self.odometry.publish(msg)
        assert self.wait_for(
            lambda: self.node.counts().get('odometry_samples', 0) >= samples + 1)
        response = self.call(self.trigger, Trigger.Request())
        assert response.success, response.message
        assert self.wait_for(lambda: len(self.impact_statuses()) == before + 1)
        return values_of(self.impact_statuses()[before])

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


#: a slower solve (smaller step, longer t_end: ~0.4 s with the compiled kernel, 15000
#: samples) so that triggers arrive while it is busy; every 250th sample published (the
#: publishing of every sample, not the solve, is what takes time: 3000 samples took 5-6 s on
#: an idle machine, and a wait of WAIT must be 10 times the work it waits for)
SLOW_SOLVE = {'solver.t_end': 0.3, 'solver.dt_max': 2e-5}


def problem_and_settings(**overrides):
    values = parameters.resolve(dict(CHEAP, **overrides))
    return ImpactProblem.from_parameters(values), SolverSettings.from_parameters(values)
