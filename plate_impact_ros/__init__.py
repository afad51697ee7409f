"""Slamming loads on an elastic hull plate, as a ROS 2 package.

Subpackages
-----------
solver
    The hydroelastic impact model of Reinhard, Korobkin & Cooker (2012), pure numpy/scipy.
io
    File formats: rosbag2-layout MCAP bags, message definitions, CSV export. No rclpy needed
    to read or write a bag.
cli
    The ``plate-impact`` command line.

The ROS nodes are one module each (``slamming_node``, ``recorder_node``, ``replay_node``,
``demo``), each with a ``main()`` entry point.
"""

__version__ = '0.1.0'
