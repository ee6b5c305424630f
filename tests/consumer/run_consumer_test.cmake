# The package as consumers see it (docs/usage.md, "Using it from CMake"). MODE:
#   package       installs the already-built depthavoid into a prefix, checks that the exported
#                 targets hold no absolute path, moves the prefix elsewhere, then builds and runs
#                 two consumers against the moved prefix: tests/consumer/full (find_package,
#                 depthavoid::depthavoid) and tests/consumer/core (COMPONENTS core,
#                 depthavoid::core), whose link line must not name OpenCV's imgcodecs, calib3d,
#                 video or dnn, nor the other parts.
#   subdirectory  builds tests/consumer/subdirectory, which add_subdirectory()s the source tree,
#                 with GTest, Google Benchmark, CLI11 and nlohmann-json unfindable.
file(REMOVE_RECURSE ${WORK_DIR})
# A library built with sanitizers needs their runtimes in whatever links it.
set(sanitize_flags "")
if(SANITIZE)
  set(sanitize_flags -DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE} -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE})
endif()

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

# consumer NAME DIR PREFIX_OR_EMPTY [extra cmake args...]: configure, build, run.
function(consumer name dir)
  run("configuring the ${name} consumer" ${CMAKE_COMMAND} -S ${dir} -B ${WORK_DIR}/${name}
      -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release ${sanitize_flags} ${ARGN})
  run("building the ${name} consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/${name} --target consumer_${name}
      --parallel 2)
  run("running consumer_${name}" ${WORK_DIR}/${name}/consumer_${name})
  message(STATUS "consumer_${name} said: ${last_output}")
endfunction()

if(MODE STREQUAL "package")
  set(installed ${WORK_DIR}/installed)
  set(moved ${WORK_DIR}/moved/elsewhere)
  run("installing into ${installed}" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${installed})
  file(GLOB_RECURSE exported ${installed}/*/cmake/depthavoid/*.cmake)
  if(NOT exported)
    message(FATAL_ERROR "no package files under ${installed}")
  endif()
  foreach(f ${exported})
    file(READ ${f} text)
    foreach(absolute ${installed} ${SOURCE_DIR} ${BUILD_DIR} /usr/include /usr/local/include)
      string(FIND "${text}" "${absolute}" at)
      if(NOT at EQUAL -1)
        message(FATAL_ERROR "${f} holds the absolute path ${absolute}: the package is not relocatable")
      endif()
    endforeach()
  endforeach()
  file(MAKE_DIRECTORY ${WORK_DIR}/moved)
  file(RENAME ${installed} ${moved})
  if(EXISTS ${installed})
    message(FATAL_ERROR "the prefix was not moved")
  endif()
  consumer(full ${SOURCE_DIR}/tests/consumer/full -DCMAKE_PREFIX_PATH=${moved})
  consumer(core ${SOURCE_DIR}/tests/consumer/core -DCMAKE_PREFIX_PATH=${moved})
  file(GLOB_RECURSE link_files ${WORK_DIR}/core/CMakeFiles/consumer_core.dir/link.txt)
  if(NOT link_files)
    message(FATAL_ERROR "no link line found for consumer_core")
  endif()
  file(READ ${link_files} link_line)
  string(STRIP "${link_line}" link_line)
  message(STATUS "consumer_core link line: ${link_line}")
  foreach(module imgcodecs calib3d video dnn)
    string(FIND "${link_line}" "${module}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "the core-only consumer links OpenCV ${module}: ${link_line}")
    endif()
  endforeach()
  foreach(part depthavoid_io depthavoid_stereo depthavoid_viz depthavoid_sim)
    string(FIND "${link_line}" "${part}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "the core-only consumer links ${part}: ${link_line}")
    endif()
  endforeach()
  string(FIND "${link_line}" "${moved}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the core-only consumer does not link from the moved prefix ${moved}: ${link_line}")
  endif()
elseif(MODE STREQUAL "subdirectory")
  consumer(subdirectory ${SOURCE_DIR}/tests/consumer/subdirectory -DDEPTHAVOID_SOURCE_DIR=${SOURCE_DIR}
           -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON
           -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON
           -DCMAKE_DISABLE_FIND_PACKAGE_pybind11=ON)
else()
  message(FATAL_ERROR "MODE must be package or subdirectory, not '${MODE}'")
endif()
