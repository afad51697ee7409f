"""The PyPI ROS 2 wheels work here: a real context, publisher and subscriber exchange messages."""

import time

from geometry_msgs.msg import WrenchStamped
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

pytestmark = pytest.mark.ros


@pytest.fixture
def context():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_wrench_stamped_roundtrip(context):
    node = rclpy.create_node('smoke_wrench', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received = []
    node.create_subscription(WrenchStamped, 'smoke/wrench', received.append, 10)
    publisher = node.create_publisher(WrenchStamped, 'smoke/wrench', 10)
    assert rclpy.get_rmw_implementation_identifier() == 'rmw_fastrtps_cpp'

    deadline = time.monotonic() + 10.0
    sent = 0
    while len(received) < 3 and time.monotonic() < deadline:
        msg = WrenchStamped()
        msg.header.frame_id = 'plate'
        msg.wrench.force.z = 1000.0 + sent
        publisher.publish(msg)
        sent += 1
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()

    assert len(received) >= 3, f'received {len(received)} of {sent} messages in 10 s'
    assert received[0].header.frame_id == 'plate'
    forces = [m.wrench.force.z for m in received]
    assert forces == sorted(forces) and all(f >= 1000.0 for f in forces)
