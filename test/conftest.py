"""Test-wide settings: DDS discovery stays on the loopback interface."""

import os

# Set before any rclpy context exists: with it Fast DDS sends nothing outside `lo`.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DISTRO', 'jazzy')
