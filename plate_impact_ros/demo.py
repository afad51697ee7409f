"""The node demo: a hull descending onto calm water, the slamming node, a summary.

``plate-impact demo`` (``make demo``) or ``ros2 run plate_impact_ros demo``: a built-in
scenario node publishes the odometry of a level hull moving forward at U and descending at V
with the plate mounted at the impact angle, so that the slamming node detects the touchdown
at the parameters file's ``impact.*`` conditions, solves it and publishes; the demo collects
what was published and prints a short summary. The default file is
``config/hull_panel.yaml``: a bottom panel of a fast craft clamped between two frames,
moving with the hull (``docs/supported_plate.md``); ``--config config/steel_plate.yaml`` is
the paper's free steel plate (eps = 8 deg, U = 25 m/s, V = 6 m/s).
"""

import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from plate_impact_ros import parameters
from plate_impact_ros.io.bag_reader import BagReader
from plate_impact_ros.share import package_file
from plate_impact_ros.slamming_node import ALL_PARAMETERS, SlammingNode, SUMMARY_QOS
from plate_impact_ros.solver import kernel

#: the scenario's defaults: the paper's steel-plate impact (Figs. 2-6)
ANGLE_DEG, FORWARD_SPEED, DESCENT_SPEED = 8.0, 25.0, 6.0

#: the demo's parameters file: the clamped bottom panel of a fast craft
DEFAULT_CONFIG = 'config/hull_panel.yaml'

#: the demo publishes every n-th solver sample (unless publish.every is given): the hull
#: panel's solve has ~13000 samples, and publishing each (6 messages) would take ~30 s
DEMO_PUBLISH_EVERY = 10

#: free-surface profiles for the markers every 0.05 L/U (5 ms at the paper's case)
FREE_SURFACE_INTERVAL = 0.05

#: trailing edge of the plate in the hull frame of the scenario [m]
TRAILING_EDGE = (-2.0, 0.0, -0.5)


class DescentScenario(Node):
    """Publish ``odometry`` of a level hull at constant forward and descent speed.

    The hull frame is level (identity orientation); its origin moves at ``(U, 0, -V)`` in
    the odometry frame and the twist (hull frame) is ``(U, 0, -V)``. The plate's trailing
    edge starts ``start_height`` above the water level.
    """

    def __init__(self, forward_speed=FORWARD_SPEED, descent_speed=DESCENT_SPEED,
                 start_height=1.5, rate=100.0, water_level=0.0, **kwargs):
        super().__init__('descent_scenario', **kwargs)
        self.forward_speed = float(forward_speed)
        self.descent_speed = float(descent_speed)
        self.z0 = water_level + start_height - TRAILING_EDGE[2]
        self.publisher_ = self.create_publisher(Odometry, 'odometry', 10)
        self.start_ = None
        self.published = 0
        self.active = True
        self.timer_ = self.create_timer(1.0 / rate, self._publish)

    def _publish(self):
        if not self.active:
            return
        now = self.get_clock().now()
        if self.start_ is None:
            self.start_ = now
        elapsed = (now - self.start_).nanoseconds * 1e-9
        msg = Odometry()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        msg.pose.pose.position.x = self.forward_speed * elapsed
        msg.pose.pose.position.z = self.z0 - self.descent_speed * elapsed
        msg.pose.pose.orientation.w = 1.0
        msg.twist.twist.linear.x = self.forward_speed
        msg.twist.twist.linear.z = -self.descent_speed
        self.publisher_.publish(msg)
        self.published += 1


def scenario_values(config=None):
    """Return the node's parameter values of the demo's parameters file, as read.

    ``config`` defaults to :data:`DEFAULT_CONFIG`; a file that cannot be read raises
    ``ParameterError``; the values are checked by :func:`checked_scenario`.
    """
    return parameters.read_parameters_file(config or package_file(DEFAULT_CONFIG),
                                           'slamming_node')


def checked_scenario(config=None, extra=None):
    """Return the node's complete parameter set of the demo, checked; raise ``ParameterError``.

    The defaults, the parameters file's values (``config``, default :data:`DEFAULT_CONFIG`)
    and ``extra`` over them. A name the node does not have is refused, as ``--set`` refuses
    it (the node itself would ignore it, and a misspelt parameter would leave its default
    in force unseen); so is a value outside its range and a set the solver cannot solve
    (``node_parameters.check_values``, the node's own check at ``set_parameters``). What a
    dump of a running node holds beside them (rclpy's ``use_sim_time``, ``record.topics``,
    ``qos_overrides.*``: ``parameters.node_only``) passes unchecked in the file, as the node
    takes it; ``extra`` (``--set``, typed by the table) holds the table's names only.
    """
    from plate_impact_ros.node_parameters import check_values
    where = f'parameters file {config}' if config else f'the package\'s {DEFAULT_CONFIG}'
    values = parameters.defaults(ALL_PARAMETERS)
    for source, mapping in ((where, scenario_values(config)), ('--set', extra or {})):
        for name, value in mapping.items():
            if name not in ALL_PARAMETERS:
                if source == where and parameters.node_only(name):   # a dump's, outside it
                    values[name] = value
                    continue
                raise parameters.ParameterError(
                    f'{source}: unknown node parameter {name!r} (see '
                    'plate_impact_ros/node_parameters.py for the names)')
            try:
                values[name] = ALL_PARAMETERS[name].check(value)
            except parameters.ParameterError as error:
                raise parameters.ParameterError(f'{source}: {error}') from None
    reasons = check_values(values)
    if reasons:
        raise parameters.ParameterError(reasons)
    return values


def node_overrides(config=None, angle_deg=ANGLE_DEG, extra=None):
    """``Parameter`` overrides for the slamming node: a parameters file plus the mounting.

    The plate is mounted at ``angle_deg`` on the level hull of the scenario, so the detected
    eps equals ``angle_deg``; ``extra`` (``{name: value}``) wins over everything.
    """
    values = scenario_values(config)
    values.update({'plate.inclination_deg': angle_deg,
                   'publish.free_surface_interval': FREE_SURFACE_INTERVAL,
                   'plate.trailing_edge_x': TRAILING_EDGE[0],
                   'plate.trailing_edge_y': TRAILING_EDGE[1],
                   'plate.trailing_edge_z': TRAILING_EDGE[2],
                   'impact.angle_deg': angle_deg})
    values.update(extra or {})
    overrides = []
    for name, value in values.items():
        spec = ALL_PARAMETERS.get(name)
        overrides.append(Parameter(name, value=spec.check(value) if spec else value))
    return overrides


def count_bag(path):
    """Read a bag back (:class:`plate_impact_ros.io.bag_reader.BagReader`): ``{topic: n}``."""
    counts = {}
    with BagReader(path) as reader:
        for message in reader.messages():
            counts[message.topic] = counts.get(message.topic, 0) + 1
    return counts


def prepare_kernel(out=print):
    """Compile the solver's kernels, or load them from numba's cache, and say so.

    On a fresh install whose cache is empty numba compiles them (20-60 s on a 2-core
    machine, more when it is loaded), afterwards it loads them (about a second). Returns the
    seconds it took (0.0 without numba).
    """
    if not kernel.AVAILABLE:
        out('demo: numba is not installed: the solver cannot run (requirements.txt pins it)')
        return 0.0
    out('demo: compiling the solver kernel, once per install (loaded from numba\'s cache '
        'afterwards) ...')
    seconds = kernel.warm_up()
    how = 'compiled' if kernel.compiled_in_process() else 'loaded from the cache'
    out(f'demo: solver kernel ready ({how}): done in {seconds:.1f} s')
    return seconds


def run_demo(config=None, extra=None, timeout=50.0, out=print,
             record_directory='out/demo_bags'):
    """Run scenario + slamming node until the impact is solved; return a result dict.

    The scenario descends at the file's ``impact.vertical_speed`` and moves at its
    ``impact.horizontal_speed`` with the plate at ``impact.angle_deg`` (``extra`` included).

    Parameters
    ----------
    config : str, optional
        ROS parameters file for the node (default: the package's ``hull_panel.yaml``).
    extra : dict, optional
        Further node parameters ``{name: value}`` (for instance ``solver.modes``).
    timeout : float
        Wall-clock limit [s] for the touchdown and the solve, counted from after the solver
        kernel is ready (``prepare_kernel``).
    out : callable
        Where the summary lines go.
    record_directory : str or None
        Parent directory of the bag the node records (None: no recording).

    Returns
    -------
    dict
        ``status`` (the impact's ``DiagnosticStatus`` or None), ``wrenches`` (received
        ``WrenchStamped`` count), ``odometry`` (published samples), ``elapsed`` [s] (from
        after the kernel was ready), ``kernel_seconds`` (``prepare_kernel``),
        ``bag`` (path or None), ``bag_counts`` (``{topic: messages}`` read back from it).
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    kernel_seconds = prepare_kernel(out)   # before the scenario's clock: no limit counts it
    context = rclpy.context.Context()
    rclpy.init(context=context)
    started = time.monotonic()
    result = {'status': None, 'wrenches': 0, 'odometry': 0, 'bag': None, 'bag_counts': {},
              'kernel_seconds': kernel_seconds}
    extra = dict(extra or {})
    extra.setdefault('publish.every', DEMO_PUBLISH_EVERY)
    conditions = checked_scenario(config, extra)     # complete: the defaults for the rest
    angle = conditions['impact.angle_deg']
    forward = conditions['impact.horizontal_speed']
    descent = conditions['impact.vertical_speed']
    if record_directory is not None:
        extra.setdefault('record.enabled', True)
        extra.setdefault('record.directory', str(record_directory))
    nodes = []
    executor = SingleThreadedExecutor(context=context)
    try:
        slamming = SlammingNode(context=context, parameter_overrides=node_overrides(
            config, angle_deg=angle, extra=extra))
        scenario = DescentScenario(forward_speed=forward, descent_speed=descent,
                                   context=context)
        listener = rclpy.create_node('demo_listener', context=context)
        nodes = [slamming, scenario, listener]
        done = threading.Event()

        def on_summary(msg):
            for status in msg.status:
                if status.name.startswith('slamming_node: impact'):
                    result['status'] = status
                    done.set()

        def on_wrench(msg):
            result['wrenches'] += 1

        listener.create_subscription(DiagnosticArray, 'slamming/impact_summary', on_summary,
                                     SUMMARY_QOS)
        listener.create_subscription(WrenchStamped, 'slamming/wrench', on_wrench, 1000)
        for node in nodes:
            executor.add_node(node)
        scenario.active = False
        recorder = slamming.recorder_
        ready = time.monotonic() + 3.0
        while recorder is not None and time.monotonic() < ready and \
                '/odometry' not in recorder.recorded_topics:
            executor.spin_once(timeout_sec=0.05)  # the bag gets the odometry from the start
        scenario.active = True
        supports = conditions['plate.supports']
        plate = ('the free plate' if supports == 'free' else
                 f'a {conditions["plate.length"]:g} m panel, {supports} edges, '
                 f'{conditions["impact.motion"]} motion')
        out(f'demo: hull descending at V = {descent:g} m/s, forward U = {forward:g} m/s, '
            f'{plate} at {angle:g} deg; waiting for the touchdown ...')
        deadline = started + timeout
        while not done.is_set() and time.monotonic() < deadline and context.ok():
            executor.spin_once(timeout_sec=0.05)
            if result['status'] is None and slamming.counts().get('touchdowns'):
                scenario.active = False   # the touchdown is in: the scenario has done its job
        # let the last published samples arrive
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle and context.ok():
            executor.spin_once(timeout_sec=0.05)
        result['odometry'] = scenario.published
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()   # the slamming node closes its bag here
        rclpy.try_shutdown(context=context)
    if nodes and nodes[0].bags:
        result['bag'] = nodes[0].bags[-1]
        result['bag_counts'] = count_bag(result['bag'])
    result['elapsed'] = time.monotonic() - started
    _print_summary(result, out)
    return result


def _print_summary(result, out):
    status = result['status']
    if status is None:
        out(f'demo: no impact solved within the time limit ({result["elapsed"]:.1f} s)')
        return
    values = {kv.key: kv.value for kv in status.values}
    level = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}[status.level[0]]
    if 'yield_ratio' not in values:   # the solver raised: nothing computed
        out(f'demo: impact not solved ({level}): {status.message}')
        return
    ratio = float(values['yield_ratio'])
    out(f"demo: touchdown detected: eps = {float(values['eps_deg']):.3f} deg, "
        f"U = {float(values['U']):.3f} m/s, V = {float(values['V']):.3f} m/s "
        f"(source {values['source']})")
    out(f"demo: solved in {float(values['solver_wall_time']):.2f} s, "
        f"{values['samples']} samples to t = {float(values['t_reached']):.4f} L/U "
        f"({1e3 * float(values['duration']):.1f} ms), stop: {values['stop_reason']}")
    out(f"demo: peak force {float(values['peak_force']) / 1e3:.1f} kN per metre of span "
        f"at {1e3 * float(values['peak_force_time']):.2f} ms")
    out(f"demo: peak stress {float(values['peak_stress']) / 1e6:.1f} MPa at s = "
        f"{float(values['peak_stress_position']):.2f}, {100 * ratio:.1f} % of the yield "
        f"stress {float(values['yield_stress']) / 1e6:.0f} MPa "
        f"({'below' if ratio < 1 else 'ABOVE'} yield); status {level}")
    if 'peak_support_stress' in values:
        shear = float(values['peak_support_shear_per_span']) / 1e3
        moment = float(values['peak_support_moment_per_span']) / 1e3
        out(f'demo: the supports receive up to {shear:.1f} kN per metre of span, bending '
            f"moment {moment:.2f} kN m per metre, stress there "
            f"{float(values['peak_support_stress']) / 1e6:.1f} MPa")
    t0 = values.get('t0_separation', 'none')
    if t0 not in ('none', 'nan'):
        out(f"demo: water separates from the trailing edge at t0 = {float(t0):.4f} L/U; "
            f"{values.get('switches', '0')} regime switches")
    out(f"demo: {result['wrenches']} wrench messages received on slamming/wrench")
    if result['bag']:
        counts = result['bag_counts']
        topics = ', '.join(f'{topic} {n}' for topic, n in sorted(counts.items()))
        out(f"demo: bag written: {result['bag']} ({sum(counts.values())} messages read back: "
            f'{topics})')
    else:
        out('demo: no bag written (recording off)')
    out(f'demo: finished in {result["elapsed"]:.1f} s')


def main(args=None):
    """Run the demo once (``ros2 run plate_impact_ros demo``)."""
    try:
        result = run_demo()
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    return 0 if result['status'] is not None and result['status'].level[0] < 2 else 1


if __name__ == '__main__':
    raise SystemExit(main())
