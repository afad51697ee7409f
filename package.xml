<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>plate_impact_ros</name>
  <version>0.1.0</version>
  <description>
    Slamming loads on a high-speed vessel's hull plate: the elastic plate impact model of
    Reinhard, Korobkin and Cooker (2012) with early water detachment, run as a ROS 2 node,
    with MCAP recording and replay in the rosbag2 layout.
  </description>
  <maintainer email="maintainers@plate-impact-ros.invalid">plate_impact_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- the solver's compiled kernel (solver/kernel/: its one implementation; required) -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- plate-impact reproduce (figures of the reproduction report) -->
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosdep key of the foxglove mcap Python library (with zstd support) -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <!-- plate-impact sweep runs on dask.distributed and writes Parquet tables (pyarrow). rosdep
       has no key for dask, distributed or pyarrow (rosdistro rosdep/*.yaml, checked 2026-08):
       they are not declared here; install them from requirements.txt (pip) in a colcon
       workspace, e.g. pip install dask==2026.8.0 distributed==2026.8.0 pyarrow==26.0.1. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-flake8-docstrings</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
