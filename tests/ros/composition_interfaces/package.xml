<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>composition_interfaces</name>
  <version>2.0.3</version>
  <description>
    Test-environment build of the composition_interfaces services (no wheel of it is on PyPI),
    with the ROS 2 Jazzy field lists: launch_ros imports them, `ros2 launch` needs launch_ros.
  </description>
  <maintainer email="biped_dynamics@example.com">biped_dynamics developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>rcl_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
