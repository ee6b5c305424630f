# The package as consumers see it (docs/usage.md, "Using it from CMake"). MODE:
#   package       installs the already-built depthavoid into a prefix, checks that the exported
#                 targets hold no absolute path, moves the prefix elsewhere, then builds and runs
#                 three consumers against the moved prefix: tests/consumer/full (find_package,
#                 depthavoid::depthavoid), tests/consumer/core (COMPONENTS core,
#                 depthavoid::core), whose link line must not name OpenCV's imgcodecs, calib3d,
#                 video or dnn, nor the other parts, and tests/consumer/io (COMPONENTS io,
#                 depthavoid::io: a PFM read without the stereo part), whose link line must not
#                 name calib3d, video or dnn, nor stereo, viz or sim.
#   subdirectory  builds tests/consumer/subdirectory, which add_subdirectory()s the source tree,
#                 with GTest, Google Benchmark, CLI11 and nlohmann-json unfindable: the core
#                 consumer and the io consumer, whose link lines are checked as above (the
#                 in-tree targets depthavoid::core and depthavoid::io).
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

# consumer NAME DIR [extra cmake args...]: configure, build, run.
function(consumer name dir)
  run("configuring the ${name} consumer" ${CMAKE_COMMAND} -S ${dir} -B ${WORK_DIR}/${name}
      -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release ${sanitize_flags} ${ARGN})
  run("building the ${name} consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/${name} --target consumer_${name}
      --parallel 2)
  run("running consumer_${name}" ${WORK_DIR}/${name}/consumer_${name})
  message(STATUS "consumer_${name} said: ${last_output}")
endfunction()

# check_link_line TARGET BUILD_DIR WHAT FORBIDDEN [MUST_NAME]: the link line of TARGET, built in
# BUILD_DIR, names none of FORBIDDEN (OpenCV modules, depthavoid parts) and names MUST_NAME when
# given. WHAT names the consumer in the messages.
function(check_link_line target build_dir what forbidden)
  file(GLOB_RECURSE link_files ${build_dir}/CMakeFiles/${target}.dir/link.txt)
  if(NOT link_files)
    message(FATAL_ERROR "no link line found for ${target}")
  endif()
  file(READ ${link_files} link_line)
  string(STRIP "${link_line}" link_line)
  message(STATUS "${target} link line: ${link_line}")
  foreach(name ${forbidden})
    string(FIND "${link_line}" "${name}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "the ${what} consumer links ${name}: ${link_line}")
    endif()
  endforeach()
  if(ARGC GREATER 4)
    string(FIND "${link_line}" "${ARGV4}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "the ${what} consumer does not link ${ARGV4}: ${link_line}")
    endif()
  endif()
endfunction()

# OpenCV modules and depthavoid parts the core and the io consumers must not link.
set(core_forbidden imgcodecs calib3d video dnn depthavoid_io depthavoid_stereo depthavoid_viz depthavoid_sim)
set(io_forbidden calib3d video dnn depthavoid_stereo depthavoid_viz depthavoid_sim)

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
  check_link_line(consumer_core ${WORK_DIR}/core core-only "${core_forbidden}" "${moved}")
  consumer(io ${SOURCE_DIR}/tests/consumer/io -DCMAKE_PREFIX_PATH=${moved})
  check_link_line(consumer_io ${WORK_DIR}/io io-only "${io_forbidden}" "${moved}")
elseif(MODE STREQUAL "subdirectory")
  consumer(subdirectory ${SOURCE_DIR}/tests/consumer/subdirectory -DDEPTHAVOID_SOURCE_DIR=${SOURCE_DIR}
           -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON
           -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON
           -DCMAKE_DISABLE_FIND_PACKAGE_pybind11=ON)
  check_link_line(consumer_subdirectory ${WORK_DIR}/subdirectory core-only "${core_forbidden}")
  run("building the in-tree io consumer" ${CMAKE_COMMAND} --build ${WORK_DIR}/subdirectory
      --target consumer_subdirectory_io --parallel 2)
  run("running consumer_subdirectory_io" ${WORK_DIR}/subdirectory/consumer_subdirectory_io)
  message(STATUS "consumer_subdirectory_io said: ${last_output}")
  check_link_line(consumer_subdirectory_io ${WORK_DIR}/subdirectory io-only "${io_forbidden}" "libdepthavoid_io.a")
else()
  message(FATAL_ERROR "MODE must be package or subdirectory, not '${MODE}'")
endif()
