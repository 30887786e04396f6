cmake_minimum_required(VERSION 3.16)
project(particle_organ_model)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)

option(POM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(POM_TSAN "Build with ThreadSanitizer" OFF)
if(POM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(POM_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

set(POM_ROS_DEPS
  roscpp std_msgs std_srvs geometry_msgs sensor_msgs shape_msgs visualization_msgs
  diagnostic_msgs diagnostic_updater tf2 tf2_ros tf2_eigen tf2_geometry_msgs resource_retriever roslib)

find_package(catkin REQUIRED COMPONENTS ${POM_ROS_DEPS} message_generation)
find_package(Eigen3 REQUIRED)
find_package(assimp REQUIRED)
find_package(DCMTK REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

add_message_files(DIRECTORY msg)
add_service_files(DIRECTORY srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs shape_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES particle_organ_model_core particle_organ_model_ros
  CATKIN_DEPENDS ${POM_ROS_DEPS} message_runtime
  DEPENDS EIGEN3)

# ---------------------------------------------------------------------------------------------
# The ROS-free core: standard library, Eigen, and (in .cpp files) assimp, DCMTK, yaml-cpp.
# src/core/<part>/ and include/particle_organ_model/core/<part>/ (docs/architecture.md).
file(GLOB_RECURSE POM_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/core/*.cpp)
add_library(particle_organ_model_core ${POM_CORE_SOURCES})
target_include_directories(particle_organ_model_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> ${EIGEN3_INCLUDE_DIR})
target_include_directories(particle_organ_model_core PRIVATE ${DCMTK_INCLUDE_DIRS})
target_link_libraries(particle_organ_model_core PRIVATE assimp::assimp ${DCMTK_LIBRARIES} yaml-cpp
  PUBLIC Threads::Threads)
target_compile_options(particle_organ_model_core PRIVATE -O3 -march=x86-64-v2)

# The default thorax phantom's generator (organ_tool phantom, its test); the node does not link it.
file(GLOB POM_PHANTOM_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/phantom/*.cpp)
add_library(particle_organ_model_phantom ${POM_PHANTOM_SOURCES})
target_link_libraries(particle_organ_model_phantom PUBLIC particle_organ_model_core)
target_compile_options(particle_organ_model_phantom PRIVATE -O3 -march=x86-64-v2)

# The LJ benchmark's specialised 12-6 kernel and fcc lattices (organ_tool bench lj, tests).
file(GLOB POM_LJ_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/lj_bench/*.cpp)
add_library(particle_organ_model_lj_bench ${POM_LJ_BENCH_SOURCES})
target_link_libraries(particle_organ_model_lj_bench PUBLIC particle_organ_model_core)
target_compile_options(particle_organ_model_lj_bench PRIVATE -O3 -march=x86-64-v2)

# ---------------------------------------------------------------------------------------------
# organ_tool: the command line (bench, inspect, reconstruct, simulate).
file(GLOB POM_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/tool/*.cpp)
add_executable(organ_tool ${POM_TOOL_SOURCES})
target_link_libraries(organ_tool particle_organ_model_core particle_organ_model_phantom
  particle_organ_model_lj_bench)

# ---------------------------------------------------------------------------------------------
# The ROS layer: conversions, markers, the node class; and the node executable.
file(GLOB POM_ROS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ros/*.cpp)
if(POM_ROS_SOURCES)
  add_library(particle_organ_model_ros ${POM_ROS_SOURCES})
  target_include_directories(particle_organ_model_ros PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> ${catkin_INCLUDE_DIRS})
  target_link_libraries(particle_organ_model_ros particle_organ_model_core ${catkin_LIBRARIES})
  add_dependencies(particle_organ_model_ros ${PROJECT_NAME}_generate_messages_cpp
    ${catkin_EXPORTED_TARGETS})
endif()
if(EXISTS ${PROJECT_SOURCE_DIR}/src/organ_model_node.cpp)
  add_executable(organ_model_node src/organ_model_node.cpp)
  target_link_libraries(organ_model_node particle_organ_model_ros)
endif()
# The gating example (README "Gating example"): a planning node that reads ~targets.
if(TARGET particle_organ_model_ros)
  add_executable(gating_node src/examples/gating_node.cpp)
  target_link_libraries(gating_node ${catkin_LIBRARIES})
  add_dependencies(gating_node ${PROJECT_NAME}_generate_messages_cpp)
  target_include_directories(gating_node PRIVATE ${catkin_INCLUDE_DIRS})
  install(TARGETS gating_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

install(TARGETS particle_organ_model_core particle_organ_model_phantom particle_organ_model_lj_bench
  organ_tool
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
if(TARGET organ_model_node)
  install(TARGETS particle_organ_model_ros organ_model_node
    ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
    RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---------------------------------------------------------------------------------------------
# Tests: one gtest per unit (test/unit/<part>/<unit>_test.cpp, mirroring src/core/<part>/), the
# tests across parts at the top of test/unit/, node tests in test/ros/.
if(CATKIN_ENABLE_TESTING)
  file(GLOB_RECURSE POM_UNIT_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/unit/*_test.cpp)
  foreach(test_src ${POM_UNIT_TESTS})
    get_filename_component(test_name ${test_src} NAME_WE)
    catkin_add_gtest(${test_name} ${test_src} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 600)
    target_link_libraries(${test_name} particle_organ_model_core particle_organ_model_phantom
      particle_organ_model_lj_bench gtest_main)
    target_include_directories(${test_name} PRIVATE ${PROJECT_SOURCE_DIR}/test/unit)
    target_compile_definitions(${test_name} PRIVATE
      POM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" POM_TOOL_PATH="$<TARGET_FILE:organ_tool>")
    add_dependencies(${test_name} organ_tool)
  endforeach()
  # The RTSTRUCT test builds its own DICOM files with DCMTK (shapes).
  if(TARGET rtstruct_test)
    target_include_directories(rtstruct_test PRIVATE ${DCMTK_INCLUDE_DIRS})
    target_link_libraries(rtstruct_test ${DCMTK_LIBRARIES})
  endif()
  # Every C++ file in the style of .clang-format (scripts/format lists the files that are not).
  add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/scripts/format)
  include(${PROJECT_SOURCE_DIR}/test/ros/tests.cmake OPTIONAL)
endif()

# Benchmarks are built apart from tests and never assert a time.
file(GLOB POM_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*_bench.cpp)
find_package(benchmark QUIET)
if(benchmark_FOUND)
  foreach(bench_src ${POM_BENCH_SOURCES})
    get_filename_component(bench_name ${bench_src} NAME_WE)
    add_executable(${bench_name} EXCLUDE_FROM_ALL ${bench_src})
    target_link_libraries(${bench_name} particle_organ_model_core benchmark::benchmark)
  endforeach()
endif()
