cmake_minimum_required(VERSION 3.16)
project(depthavoid_core_consumer LANGUAGES CXX)
# Only the chain: Eigen and OpenCV core/imgproc, nothing of io, stereo, viz or sim.
find_package(depthavoid CONFIG REQUIRED COMPONENTS core)
add_executable(consumer_core main.cpp)
target_link_libraries(consumer_core PRIVATE depthavoid::core)
