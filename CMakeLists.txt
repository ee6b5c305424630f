cmake_minimum_required(VERSION 3.16)
project(depthavoid VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Stereo depth-image obstacle avoidance: flight corridors in a disparity pyramid")

# Tests, benchmarks and examples are on by default only when depthavoid is the top-level project,
# so that add_subdirectory() or FetchContent users get just the library.
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(DEPTHAVOID_TOP_LEVEL ON)
else()
  set(DEPTHAVOID_TOP_LEVEL OFF)
endif()
option(DEPTHAVOID_BUILD_TESTS "Build the GoogleTest suite" ${DEPTHAVOID_TOP_LEVEL})
option(DEPTHAVOID_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ${DEPTHAVOID_TOP_LEVEL})
option(DEPTHAVOID_BUILD_EXAMPLES "Build the example programs" ${DEPTHAVOID_TOP_LEVEL})
option(DEPTHAVOID_BUILD_CLI "Build the depthavoid command (needs CLI11 and nlohmann-json)" ${DEPTHAVOID_TOP_LEVEL})
option(DEPTHAVOID_BUILD_PYTHON "Build the Python module (needs pybind11 and NumPy)" OFF)
option(DEPTHAVOID_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
set(DEPTHAVOID_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(DEPTHAVOID_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang; docs/fuzzing.md)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc video calib3d imgcodecs)
find_package(Threads REQUIRED)
# libyaml parses the YAML of the io part (src/io/yaml.cpp); Debian: libyaml-dev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)

# ---- the library: five parts, dependencies pointing down ---------------------------------------
#   core    the chain (depth image, cleaning, pyramid, corridor, selectors, cost, ObstacleAvoider,
#           StereoCamera, the pipelined runner); Eigen + OpenCV core/imgproc + threads
#   io      depth files, calibration readers (no             core + OpenCV imgcodecs + libyaml
#           rectification), the avoider's config YAML,
#           decision JSON, depth files on disk
#   stereo  matcher adapters, rectification, calibrations    io + OpenCV calib3d/video
#           for matching, image pairs on disk, FileConfig
#   viz     pictures of the chain                             core
#   sim     the closed-loop simulator                         stereo (its matcher; io's scene files)
# depthavoid::depthavoid is all of them (docs/usage.md, "Using it from CMake").
set(DEPTHAVOID_COMPONENTS core io stereo viz sim)
set(DEPTHAVOID_core_SOURCES src/core/depth_image.cpp src/core/goal.cpp src/core/obstacle_avoider.cpp src/core/pipeline.cpp
  src/core/tracker.cpp src/core/evaluation.cpp)
set(DEPTHAVOID_core_LINK Eigen3::Eigen opencv_core opencv_imgproc Threads::Threads)
set(DEPTHAVOID_io_SOURCES src/io/binary_file.cpp src/io/calibration.cpp src/io/config_io.cpp src/io/decision_json.cpp
    src/io/depth_io.cpp src/io/png_reader.cpp src/io/sequences.cpp src/io/yaml.cpp)
set(DEPTHAVOID_io_LINK depthavoid_core opencv_imgcodecs)
# stereo's sources include three of io's internal headers (src/io/calibration_text.hpp,
# config_visitor.hpp, directory.hpp): what the two parts share of the readers, not installed.
set(DEPTHAVOID_stereo_SOURCES src/stereo/calibration.cpp src/stereo/file_config.cpp src/stereo/image_pair_sequence.cpp
  src/stereo/rectifier.cpp src/stereo/stereo_matcher.cpp)
set(DEPTHAVOID_stereo_LINK depthavoid_io opencv_calib3d opencv_video)
set(DEPTHAVOID_viz_SOURCES src/viz/visualize.cpp src/viz/evaluation_view.cpp)
set(DEPTHAVOID_viz_LINK depthavoid_core)
set(DEPTHAVOID_sim_SOURCES src/sim/flight.cpp src/sim/plot.cpp src/sim/renderer.cpp src/sim/scene.cpp)
set(DEPTHAVOID_sim_LINK depthavoid_stereo)

foreach(component ${DEPTHAVOID_COMPONENTS})
  set(target depthavoid_${component})
  add_library(${target} ${DEPTHAVOID_${component}_SOURCES})
  add_library(depthavoid::${component} ALIAS ${target})
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES
    EXPORT_NAME ${component}
    CXX_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${DEPTHAVOID_${component}_LINK})
endforeach()
# libyaml is linked privately: not in the headers. The libraries are static, so consumers link it
# too; the package config finds it for them (cmake/depthavoidConfig.cmake.in).
target_link_libraries(depthavoid_io PRIVATE PkgConfig::YAML)
# The metric depth conversion's row loop is branch-free; without FP traps (which the library
# never enables) GCC and Clang vectorise its float comparisons.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/core/depth_image.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
endif()

add_library(depthavoid INTERFACE)
add_library(depthavoid::depthavoid ALIAS depthavoid)
set_target_properties(depthavoid PROPERTIES EXPORT_NAME depthavoid)
foreach(component ${DEPTHAVOID_COMPONENTS})
  target_link_libraries(depthavoid INTERFACE depthavoid_${component})
endforeach()

# Warnings and sanitizers for everything built here (not exported to consumers).
add_library(depthavoid_build_flags INTERFACE)
target_compile_options(depthavoid_build_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  $<$<BOOL:${DEPTHAVOID_WARNINGS_AS_ERRORS}>:-Werror>)
if(DEPTHAVOID_SANITIZE)
  target_compile_options(depthavoid_build_flags INTERFACE
    -fsanitize=${DEPTHAVOID_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(depthavoid_build_flags INTERFACE -fsanitize=${DEPTHAVOID_SANITIZE})
endif()
foreach(component ${DEPTHAVOID_COMPONENTS})
  target_link_libraries(depthavoid_${component} PRIVATE $<BUILD_INTERFACE:depthavoid_build_flags>)
endforeach()

set(DEPTHAVOID_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/examples/data")

if(DEPTHAVOID_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(depthavoid_cli src/cli/main.cpp src/cli/simulate.cpp src/cli/evaluate.cpp)
  set_target_properties(depthavoid_cli PROPERTIES OUTPUT_NAME depthavoid)
  target_link_libraries(depthavoid_cli PRIVATE depthavoid CLI11::CLI11 nlohmann_json::nlohmann_json
    depthavoid_build_flags)
  install(TARGETS depthavoid_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

if(DEPTHAVOID_BUILD_TESTS OR DEPTHAVOID_BUILD_PYTHON)
  enable_testing()
endif()
if(DEPTHAVOID_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(DEPTHAVOID_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(DEPTHAVOID_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(DEPTHAVOID_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(DEPTHAVOID_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---- install and package --------------------------------------------------------------------
set(DEPTHAVOID_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/depthavoid)
install(TARGETS depthavoid depthavoid_core depthavoid_io depthavoid_stereo depthavoid_viz depthavoid_sim
  EXPORT depthavoidTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/depthavoid DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT depthavoidTargets NAMESPACE depthavoid:: DESTINATION ${DEPTHAVOID_CMAKE_DIR})
configure_package_config_file(cmake/depthavoidConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/depthavoidConfig.cmake
  INSTALL_DESTINATION ${DEPTHAVOID_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/depthavoidConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/depthavoidConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/depthavoidConfigVersion.cmake
  DESTINATION ${DEPTHAVOID_CMAKE_DIR})
