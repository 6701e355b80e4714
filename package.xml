<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_dynamics</name>
  <version>0.1.0</version>
  <description>Kinematics and dynamics of legged robots, live, as a ROS 2 Jazzy node (ros2-client + RustDDS), the demo gait and the biped CLI.</description>
  <maintainer email="biped_dynamics@example.com">biped_dynamics developers</maintainer>
  <license>Apache-2.0</license>

  <!-- The node speaks these types itself (ros2-client, no rcl): nothing ROS is needed to
       build it. At run time: the services' interface package (ros2 interface/service
       call), the launch file's launch_ros, and the message packages a user echoes. -->
  <exec_depend>biped_dynamics_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
