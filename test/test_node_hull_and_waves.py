"""The slamming node with a hull-held plate, in regular waves and on the simulator's surface.

Same in-process harness as the other node tests (``node_harness.py``: a real rclpy context,
real topics and services, cheap solver settings).
"""

import math
import time

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from node_harness import BASE_NS, harness, odometry_msg, problem_and_settings, values_of

from plate_impact_ros.solver import solve

pytestmark = pytest.mark.ros

__all__ = ['harness']  # the fixture, re-used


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
    values = h.trigger_on(msg)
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
