"""Test-wide settings and fixtures: DDS discovery stays on the loopback interface."""

import os
import time
from types import SimpleNamespace

import pytest

# Set before any rclpy context exists: with it Fast DDS sends nothing outside `lo`.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DISTRO', 'jazzy')

#: s: upper bound for discovery and delivery on a loaded 2-core machine
ROS_TIMEOUT = 15.0


@pytest.fixture
def ros():
    """Yield a fresh rclpy context with an executor: ``node``, ``spin_until``, ``spin_for``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def node(name, **kwargs):
        created = rclpy.create_node(name, context=context, **kwargs)
        executor.add_node(created)
        nodes.append(created)
        return created

    def spin_until(condition, what, timeout=ROS_TIMEOUT):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
            executor.spin_once(timeout_sec=0.002)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.002)

    yield SimpleNamespace(context=context, executor=executor, node=node,
                          spin_until=spin_until, spin_for=spin_for)
    executor.shutdown()
    for created in nodes:
        created.destroy_node()
    rclpy.shutdown(context=context)
