# The Bullet soft-body driver of ./scripts/bench (docs/bench.md). A project of its own, built by
# scripts/bench into build-bench/bullet only when Debian's libbullet-dev is installed
# (./scripts/bench --with-peers); never linked into the package's libraries.
cmake_minimum_required(VERSION 3.16)
project(pom_bench_bullet CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
add_executable(bullet_liver bullet_liver.cpp)
target_compile_options(bullet_liver PRIVATE -Wall -Wextra)
target_link_libraries(bullet_liver PRIVATE PkgConfig::BULLET)
