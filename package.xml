<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pitchstab_ros</name>
  <version>0.1.0</version>
  <description>
    In-flight pitch stability monitor for accelerating and decelerating aircraft, missiles and
    re-entry bodies (Laitone's criteria): warns before the angle-of-attack oscillation diverges.
  </description>
  <maintainer email="pitchstab@example.com">pitchstab_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 packages the code imports (rclpy and the message packages of its topics), and the
       message packages of the input types chosen by inputs.<name>.type (docs/interface.md). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <!-- Python libraries by their rosdep keys. rosbags, mcap, mcap-ros2-support, zstandard, lz4
       and rich (the bag format and the console) are installed by pip from setup.py's
       install_requires: not all of them have rosdep keys. -->
  <!-- the forecast tick's optional compiled kernel (pitchstab_ros/physics/_native*.c): the Python
       headers; without them the build goes on and the tick runs on numpy -->
  <build_depend>python3-dev</build_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-mpmath</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pitchstab_campaign (setup.py's [campaign] extra): Dask distributed and pyarrow. Install
       them with pip (pip install 'pitchstab_ros[campaign]'): the apt packages, where a
       distribution has them, lag the versions the campaign is tested with, and pyarrow has no
       rosdep key. -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <!-- Tests: pytest (with pytest-timeout, pytest-xdist, hypothesis and colcon from setup.py's
       [test] extra). -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
