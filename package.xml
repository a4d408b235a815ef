<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>track_twin</name>
  <version>0.1.0</version>
  <description>Digital twin of a ballasted high-speed railway track section: vehicle/track
    dynamics (Timoshenko rail on discrete supports, Hertz contact, HHT-alpha), track irregularity
    (PSD synthesis, EN 13848 quality) and ballast settlement (Guerin law) as ROS 2 nodes.</description>
  <maintainer email="track-twin@example.invalid">track_twin developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>track_twin_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
