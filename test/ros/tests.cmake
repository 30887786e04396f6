# Tests of the ROS layer (included by CMakeLists.txt when present).
#  - gtests without a ROS master: conversions, markers, path security, options;
#  - rostests (each .test file starts its own master, with a time limit): the node itself;
#  - the headless rviz check (test/ros/rviz_check) of both shipped rviz configs.
set(POM_ROS_GTESTS msg_conversion_test markers_test path_security_test node_options_test node_probe_test
  target_prediction_test)
foreach(t ${POM_ROS_GTESTS})
  catkin_add_gtest(${t} ${PROJECT_SOURCE_DIR}/test/ros/${t}.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  target_link_libraries(${t} particle_organ_model_ros ${GTEST_MAIN_LIBRARIES})
endforeach()

# Node integration tests: each .test file runs under its own rostest master.
find_package(rostest REQUIRED)
if(TARGET organ_model_node)
  add_rostest_gtest(node_test ${PROJECT_SOURCE_DIR}/test/ros/node.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_test.cpp)
  target_link_libraries(node_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(node_test organ_model_node)

  add_rostest_gtest(bad_config_test ${PROJECT_SOURCE_DIR}/test/ros/bad_config.test
    ${PROJECT_SOURCE_DIR}/test/ros/bad_config_test.cpp)
  target_link_libraries(bad_config_test ${GTEST_LIBRARIES})
  target_compile_definitions(bad_config_test PRIVATE
    POM_NODE_PATH="$<TARGET_FILE:organ_model_node>" POM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(bad_config_test organ_model_node)

  # The corpus of bad inputs (test/corpus/manifest.tsv) and the node-only bad inputs through three
  # nodes; every published message checked for NaN/Inf.
  add_rostest_gtest(node_corpus_test ${PROJECT_SOURCE_DIR}/test/ros/node_corpus.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_corpus_test.cpp)
  target_link_libraries(node_corpus_test particle_organ_model_ros ${GTEST_LIBRARIES})
  target_compile_definitions(node_corpus_test PRIVATE POM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(node_corpus_test organ_model_node)

  # BUSY and publishing during a reconstruction, made deterministic by ~test_hold_reconstructions.
  add_rostest_gtest(node_busy_test ${PROJECT_SOURCE_DIR}/test/ros/node_busy.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_busy_test.cpp)
  target_link_libraries(node_busy_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(node_busy_test organ_model_node)

  # Limits on a request's size and time, stricter surfaces, recovery of a frozen World.
  add_rostest_gtest(node_load_test ${PROJECT_SOURCE_DIR}/test/ros/node_load.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_load_test.cpp)
  target_link_libraries(node_load_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(node_load_test organ_model_node)
  add_rostest_gtest(node_reliability_test ${PROJECT_SOURCE_DIR}/test/ros/node_reliability.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_reliability_test.cpp)
  target_link_libraries(node_reliability_test particle_organ_model_ros ${GTEST_LIBRARIES})
  # The SIGTERM test starts a node of its own.
  target_compile_definitions(node_reliability_test PRIVATE
    POM_NODE_BINARY="$<TARGET_FILE:organ_model_node>"
    POM_CORPUS_CONFIG="${PROJECT_SOURCE_DIR}/test/ros/node_corpus.yaml")
  add_dependencies(node_reliability_test organ_model_node)

  # Inputs from outside: ~follow_tf, ~obstacle_poses in another frame, ~add/remove_particles.
  add_rostest_gtest(node_inputs_test ${PROJECT_SOURCE_DIR}/test/ros/node_inputs.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_inputs_test.cpp)
  target_link_libraries(node_inputs_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(node_inputs_test organ_model_node)

  # Planning targets: ~targets and ~compute_motion_envelope on a drifting ball (closed forms).
  add_rostest_gtest(node_targets_test ${PROJECT_SOURCE_DIR}/test/ros/node_targets.test
    ${PROJECT_SOURCE_DIR}/test/ros/node_targets_test.cpp)
  target_link_libraries(node_targets_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(node_targets_test organ_model_node)

  # launch/phantom.launch as shipped: every organ of the phantom published, finite, breathing.
  add_rostest_gtest(phantom_launch_test ${PROJECT_SOURCE_DIR}/test/ros/phantom_launch.test
    ${PROJECT_SOURCE_DIR}/test/ros/phantom_launch_test.cpp)
  target_link_libraries(phantom_launch_test particle_organ_model_ros ${GTEST_LIBRARIES})
  add_dependencies(phantom_launch_test organ_model_node)

  # Headless rviz screenshot check of both shipped rviz configs (test/ros/rviz_check): Xvfb, Mesa
  # software GL, ImageMagick. A missing display stack fails the test.
  add_test(NAME rviz_check COMMAND ${PROJECT_SOURCE_DIR}/test/ros/rviz_check
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(rviz_check PROPERTIES TIMEOUT 1500)
endif()

# The publishing benchmark's client (test/ros/node_bench.py runs it): built apart from the tests.
add_executable(node_bench_client EXCLUDE_FROM_ALL ${PROJECT_SOURCE_DIR}/test/ros/node_bench_client.cpp)
target_link_libraries(node_bench_client particle_organ_model_ros)

# The gating example on a Lujan-driven target (the test publishes ~targets from the closed form).
if(TARGET gating_node)
  add_rostest_gtest(gating_test ${PROJECT_SOURCE_DIR}/test/ros/gating.test
    ${PROJECT_SOURCE_DIR}/test/ros/gating_test.cpp)
  target_link_libraries(gating_test ${catkin_LIBRARIES} ${GTEST_LIBRARIES})
  add_dependencies(gating_test gating_node ${PROJECT_NAME}_generate_messages_cpp)
endif()
# The gating example on the real node's ~targets (a target carried by Lujan-driven planes).
if(TARGET gating_node AND TARGET organ_model_node)
  add_rostest_gtest(gating_real_test ${PROJECT_SOURCE_DIR}/test/ros/gating_real.test
    ${PROJECT_SOURCE_DIR}/test/ros/gating_real_test.cpp)
  target_link_libraries(gating_real_test ${catkin_LIBRARIES} ${GTEST_LIBRARIES})
  add_dependencies(gating_real_test gating_node organ_model_node
    ${PROJECT_NAME}_generate_messages_cpp)
endif()
