cmake_minimum_required(VERSION 3.16)
project(depthavoid_io_consumer LANGUAGES CXX)
# Depth files and the avoider's config without the stereo part: core and io, OpenCV
# core/imgproc/imgcodecs and libyaml; no OpenCV calib3d, video or dnn, no depthavoid stereo, viz or sim.
find_package(depthavoid CONFIG REQUIRED COMPONENTS io)
add_executable(consumer_io main.cpp)
target_link_libraries(consumer_io PRIVATE depthavoid::io)
