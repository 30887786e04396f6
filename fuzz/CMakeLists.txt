# libFuzzer targets for the core's input parsers (built by scripts/fuzz, never by the catkin
# build). A separate small project: it compiles the ROS-free core sources directly with
# clang -fsanitize=fuzzer-no-link,address,undefined and links each target with -fsanitize=fuzzer.
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz -j2
cmake_minimum_required(VERSION 3.16)
project(particle_organ_model_fuzz CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

get_filename_component(POM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
find_package(Eigen3 REQUIRED)
find_package(assimp REQUIRED)
find_package(DCMTK REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

set(POM_SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# The whole core, instrumented (coverage for libFuzzer, ASan, UBSan).
file(GLOB_RECURSE POM_CORE_SOURCES CONFIGURE_DEPENDS ${POM_ROOT}/src/core/*.cpp)
add_library(pom_core_fuzz STATIC ${POM_CORE_SOURCES})
target_include_directories(pom_core_fuzz PUBLIC ${POM_ROOT}/include ${EIGEN3_INCLUDE_DIR})
target_include_directories(pom_core_fuzz PRIVATE ${DCMTK_INCLUDE_DIRS})
target_compile_options(pom_core_fuzz PUBLIC ${POM_SAN} -fsanitize=fuzzer-no-link)
target_link_libraries(pom_core_fuzz PUBLIC assimp::assimp ${DCMTK_LIBRARIES} yaml-cpp
  Threads::Threads)

# One executable per fuzz/<name>_fuzz.cpp.
file(GLOB POM_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(src ${POM_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} pom_core_fuzz)
  target_link_options(${name} PRIVATE ${POM_SAN} -fsanitize=fuzzer)
endforeach()
