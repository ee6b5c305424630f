cmake_minimum_required(VERSION 3.16)
project(depthavoid_subdirectory_consumer LANGUAGES CXX)
# depthavoid's source tree inside a robot's build: add_subdirectory (as FetchContent does). Only
# the library's own dependencies are needed; the test configures this with GTest, Google
# Benchmark, CLI11 and nlohmann-json made unfindable.
add_subdirectory(${DEPTHAVOID_SOURCE_DIR} depthavoid)
foreach(option DEPTHAVOID_BUILD_TESTS DEPTHAVOID_BUILD_BENCHMARKS DEPTHAVOID_BUILD_EXAMPLES DEPTHAVOID_BUILD_CLI)
  if(${option})
    message(FATAL_ERROR "${option} is ON in a subproject")
  endif()
endforeach()
add_executable(consumer_subdirectory ${CMAKE_CURRENT_SOURCE_DIR}/../core/main.cpp)
target_link_libraries(consumer_subdirectory PRIVATE depthavoid::core)
# The io part alone, in-tree: its link line (checked by run_consumer_test.cmake) names neither
# OpenCV calib3d nor video, nor depthavoid's stereo, viz or sim.
add_executable(consumer_subdirectory_io ${CMAKE_CURRENT_SOURCE_DIR}/../io/main.cpp)
target_link_libraries(consumer_subdirectory_io PRIVATE depthavoid::io)
