<?xml version="1.0"?>
<package format="3">
  <name>px4_msgs</name>
  <version>2.0.1</version>
  <description>The PX4 v1.16.0 uORB messages that quadsil's PX4 adapter speaks (a subset of PX4's px4_msgs)</description>
  <maintainer email="quadsil@example.com">quadsil</maintainer>
  <license>BSD 3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
