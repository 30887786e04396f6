<?xml version="1.0"?>
<package format="3">
  <name>particle_organ_model</name>
  <version>0.1.0</version>
  <description>
    Particle-based volume model of organs for radiotherapy: reconstruction of organ volumes from
    closed boundaries (meshes, implicit shapes, CT contour stacks) with layered particles, and their
    animation under respiration (Jaillet, Shariat, Vandorpe: volume object modeling and animation
    with particle-based system). A ROS-free core library, the organ_tool command line and a ROS node.
  </description>
  <maintainer email="dev@particle-organ-model.invalid">particle_organ_model developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>shape_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>resource_retriever</depend>
  <depend>roslib</depend>
  <depend>eigen</depend>
  <depend>assimp</depend>
  <depend>dcmtk</depend>
  <depend>yaml-cpp</depend>

  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>xvfb</test_depend>
  <test_depend>imagemagick</test_depend>
</package>
