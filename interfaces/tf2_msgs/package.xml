<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.0.0</version>
  <description>
    TFMessage alone, defined by multileg_ros from its published field list, for a virtual
    environment that no wheel gives tf2_msgs.  On a ROS 2 install the distribution's tf2_msgs
    is used, and this package is never built (interfaces/COLCON_IGNORE).
  </description>
  <maintainer email="maintainers@multileg-ros.invalid">multileg_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
