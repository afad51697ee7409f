"""File formats: rosbag2-layout MCAP bags, message definitions, CSV export.

Pure modules (no rclpy; a bag can be written and read without a ROS context):
``msgdefs`` (ros2msg schema text, RIHS01 hashes), ``qos`` (v9 QoS maps), ``metadata``
(``metadata.yaml``), ``bag_writer``, ``bag_reader``, ``reindex``, ``info``.

Modules over rclpy: ``recorder`` (:class:`~plate_impact_ros.io.recorder.TopicRecorder`, attach
to any node), ``player`` (:class:`~plate_impact_ros.io.player.BagPlayer`), ``export`` (CSV, uses
``rclpy.serialization`` without a context).
"""
