# The Python module `depthavoid` (pybind11): one extension module, depthavoid.<abi>.so, built into
# this directory of the build tree (build/<dir>/python) and installed into a site directory under
# the install prefix. docs/python.md describes it.

# The first python3 on PATH may lack NumPy (pyenv, a bare virtualenv): unless the user chose an
# interpreter (-DPython3_EXECUTABLE=...), take the first of these that imports NumPy, which the
# module needs at run time.
if(NOT Python3_EXECUTABLE)
  foreach(candidate python3 /usr/bin/python3 /usr/local/bin/python3)
    execute_process(COMMAND ${candidate} -c "import sys, numpy; print(sys.executable, end='')"
      RESULT_VARIABLE _da_python_result OUTPUT_VARIABLE _da_python_path ERROR_QUIET)
    if(_da_python_result EQUAL 0 AND EXISTS "${_da_python_path}")
      set(Python3_EXECUTABLE "${_da_python_path}" CACHE FILEPATH "Python interpreter of the depthavoid module")
      break()
    endif()
  endforeach()
endif()
find_package(Python3 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
# pybind11 uses the Python3 found above (its FindPython mode).
find_package(pybind11 CONFIG REQUIRED)
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy"
  RESULT_VARIABLE _da_numpy_result OUTPUT_QUIET ERROR_QUIET)
if(NOT _da_numpy_result EQUAL 0)
  message(WARNING "depthavoid Python module: ${Python3_EXECUTABLE} cannot import numpy, which the module "
                  "needs at run time; choose another interpreter with -DPython3_EXECUTABLE=...")
endif()
message(STATUS "depthavoid Python module: ${Python3_EXECUTABLE} (Python ${Python3_VERSION})")

# pybind11 adds -flto unless told otherwise: a long serial link on a small machine for little gain.
if(NOT DEFINED CMAKE_INTERPROCEDURAL_OPTIMIZATION)
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
endif()
pybind11_add_module(depthavoid_python MODULE
  src/module.cpp
  src/numpy_mat.cpp
  src/bind_geometry.cpp
  src/bind_depth.cpp
  src/bind_steps.cpp
  src/bind_avoider.cpp
  src/bind_stereo.cpp)
set_target_properties(depthavoid_python PROPERTIES
  OUTPUT_NAME depthavoid
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  CXX_EXTENSIONS OFF
  CXX_VISIBILITY_PRESET hidden)
target_compile_features(depthavoid_python PRIVATE cxx_std_17)
target_link_libraries(depthavoid_python PRIVATE depthavoid::depthavoid)
target_compile_options(depthavoid_python PRIVATE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  $<$<BOOL:${DEPTHAVOID_WARNINGS_AS_ERRORS}>:-Werror>)

# ---- install ---------------------------------------------------------------------------------
set(DEPTHAVOID_PYTHON_INSTALL_DIR
  "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
  CACHE STRING "Where the Python module is installed, relative to the install prefix")
# A shared libdepthavoid is found from the module's own directory.
file(RELATIVE_PATH _da_python_to_lib "/prefix/${DEPTHAVOID_PYTHON_INSTALL_DIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(depthavoid_python PROPERTIES INSTALL_RPATH "$ORIGIN/${_da_python_to_lib}")
install(TARGETS depthavoid_python LIBRARY DESTINATION ${DEPTHAVOID_PYTHON_INSTALL_DIR})

# ---- tests -----------------------------------------------------------------------------------
# The top-level CMakeLists.txt enables testing only with DEPTHAVOID_BUILD_TESTS; enabling it here
# too lets `ctest --test-dir <build>/python` run the Python suite without the C++ tests.
enable_testing()
set(_da_python_test_env
  "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}"
  "DEPTHAVOID_DATA_DIR=${CMAKE_SOURCE_DIR}/examples/data"
  "DEPTHAVOID_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
  "PYTHONDONTWRITEBYTECODE=1")
# The tests marked `cli` compare with the depthavoid command; without it (DEPTHAVOID_BUILD_CLI=OFF)
# they are deselected.
set(_da_pytest_select)
if(TARGET depthavoid_cli)
  list(APPEND _da_python_test_env "DEPTHAVOID_CLI=$<TARGET_FILE:depthavoid_cli>")
else()
  set(_da_pytest_select -m "not cli")
endif()
add_test(NAME python_tests
  COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${_da_pytest_select}
          ${CMAKE_CURRENT_SOURCE_DIR}/tests)
set_tests_properties(python_tests PROPERTIES ENVIRONMENT "${_da_python_test_env}" TIMEOUT 300)
