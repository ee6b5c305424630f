# One GoogleTest executable per tests/test_*.cpp, registered with ctest through gtest_discover_tests.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(depthavoid_test_support INTERFACE)
target_include_directories(depthavoid_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(depthavoid_test_support INTERFACE
  DEPTHAVOID_DATA_DIR="${DEPTHAVOID_DATA_DIR}"
  DEPTHAVOID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET depthavoid_cli)
  # End-to-end tests run the command itself.
  target_compile_definitions(depthavoid_test_support INTERFACE
    DEPTHAVOID_CLI_PATH="$<TARGET_FILE:depthavoid_cli>")
endif()
target_link_libraries(depthavoid_test_support INTERFACE depthavoid GTest::gtest GTest::gtest_main
  depthavoid_build_flags)

file(GLOB DEPTHAVOID_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${DEPTHAVOID_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE depthavoid_test_support)
  if(TARGET depthavoid_cli)
    add_dependencies(${name} depthavoid_cli)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# The package as consumers see it (tests/consumer/run_consumer_test.cmake): installed, moved and
# found (all of it, and core alone), and as a subdirectory without the test tools.
foreach(mode package subdirectory)
  add_test(NAME consumer_${mode}
    COMMAND ${CMAKE_COMMAND}
      -DMODE=${mode}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_${mode}
      -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
      -DSANITIZE=${DEPTHAVOID_SANITIZE}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
  set_tests_properties(consumer_${mode} PROPERTIES TIMEOUT 900)
endforeach()

# The decision JSON is read back with the JSON library the command uses (header-only).
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(test_decision_json PRIVATE nlohmann_json::nlohmann_json)
# And the evaluation's summary JSON.
target_link_libraries(test_evaluation PRIVATE nlohmann_json::nlohmann_json)
