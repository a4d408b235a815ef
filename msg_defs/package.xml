<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>track_twin_msgs</name>
  <version>0.1.0</version>
  <description>Interfaces of the track_twin digital twin of a ballasted high-speed railway track:
    track geometry, train passage (wheel-rail contact forces), track response, ballast settlement,
    EN 13848 track quality and live vehicle state, measured field data (track-geometry surveys,
    wayside sensor samples, train events), plus services to query and reset the twin.
    SI units; vertical displacements and forces positive DOWN, levels positive UP.</description>
  <maintainer email="track-twin@example.invalid">track_twin developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
