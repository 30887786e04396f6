# Tests of the ROS layer (included by CMakeLists.txt when present).
#  - gtests without a ROS master: conversions, markers, path security, options;
#  - rostests (each .test file starts its own master, with a time limit): the node itself;
#  - the headless rviz check (test/ros/rviz_check), run only when POM_FULL_TESTS=1.
set(POM_ROS_GTESTS msg_conversion_test markers_test path_security_test node_options_test)
foreach(t ${POM_ROS_GTESTS})
  catkin_add_gtest(${t} ${PROJECT_SOURCE_DIR}/test/ros/${t}.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  target_link_libraries(${t} particle_organ_model_ros ${GTEST_MAIN_LIBRARIES})
endforeach()
