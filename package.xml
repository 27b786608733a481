<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>multileg_ros</name>
  <version>0.2.0</version>
  <description>
    Simulation of the springy multi-link body of multi-legged walkers (centipedes, millipedes)
    driven by constant, direct-wave or retrograde-wave leg forces: a pure numpy/scipy core,
    rclpy nodes that integrate and publish the body and drive it with a gait, bag recording
    and offline analysis of the recorded runs.
  </description>
  <maintainer email="maintainers@multileg-ros.invalid">multileg_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- TF for RViz, and ROS 2's simulator standard; in a virtual environment of the wheels,
       where no wheel provides them, `multileg interfaces build` builds both. -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>simulation_interfaces</exec_depend>
  <!-- rviz:=true of walk.launch.xml; rviz2 itself stays optional (apt install
       ros-$ROS_DISTRO-rviz2), so that a headless install pulls in no GUI stack. -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Animations: GIFs by Pillow; MP4s where an ffmpeg is installed (rosdep key ffmpeg,
       optional: multileg animate says what to install when none is found). -->
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- The suite: pytest, its files run in parallel by pytest-xdist (pytest.ini); the URDF
       check (yourdfpy, a pip key); the colcon build of the install test; vermin has no rosdep
       key, so its test needs `pip install vermin`. -->
  <test_depend>action_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-yourdfpy-pip</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>

  <!-- The documentation site (docs/, built by Sphinx as rosdoc2 does); numpydoc and the
       theme have no rosdep key: pip install -e '.[docs]'. -->
  <doc_depend>python3-sphinx</doc_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
