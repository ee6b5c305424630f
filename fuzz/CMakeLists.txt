# libFuzzer targets of the readers and the chain (docs/fuzzing.md). Needs clang
# (-DCMAKE_CXX_COMPILER=clang++); .ci/fuzz builds them in build/fuzz and runs fuzz/run.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DEPTHAVOID_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ (compiler is ${CMAKE_CXX_COMPILER_ID})")
endif()

# The library parts the targets link, instrumented for coverage and checked by ASan and UBSan;
# any UB aborts (no recovery), so that libFuzzer reports it as a crash.
set(DEPTHAVOID_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# Clang's -Wconversion includes -Wsign-conversion, GCC's (the project's reference) does not; the
# core headers have int-to-size_t indexing it would turn into errors under -Werror.
# Appended to the project's warning flags (after -Wconversion, so that it takes effect).
target_compile_options(depthavoid_build_flags INTERFACE -Wno-sign-conversion)
foreach(part core stereo io)
  target_compile_options(depthavoid_${part} PRIVATE -fsanitize=fuzzer-no-link ${DEPTHAVOID_FUZZ_SANITIZE}
   )
  target_link_options(depthavoid_${part} INTERFACE -fsanitize=address,undefined)
endforeach()

set(DEPTHAVOID_FUZZ_TARGETS pfm kitti_png metric_png dimg middlebury opencv_calib geometry_yaml config chain)
# The targets of the stereo part's readers (load_calibration, read_opencv_stereo_calibration,
# FileConfig); the others link io alone.
set(DEPTHAVOID_FUZZ_STEREO_TARGETS middlebury opencv_calib config)
add_custom_target(depthavoid_fuzzers)
foreach(name ${DEPTHAVOID_FUZZ_TARGETS})
  set(fuzz_part depthavoid_io)
  if(name IN_LIST DEPTHAVOID_FUZZ_STEREO_TARGETS)
    set(fuzz_part depthavoid_stereo)
  endif()
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${DEPTHAVOID_FUZZ_SANITIZE})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  # png_reader.hpp: the io part's bounded PNG decoder (internal, not installed).
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src/io)
  target_link_libraries(fuzz_${name} PRIVATE ${fuzz_part} depthavoid_build_flags)
  add_dependencies(depthavoid_fuzzers fuzz_${name})
endforeach()

# Writes the seed corpora fuzz/corpus/<target>/ from the bundled data (run by hand when the seeds
# change: fuzz/make_seeds.sh). Not a fuzz target: plain ASan/UBSan.
add_executable(fuzz_make_seeds make_seeds.cpp)
target_compile_options(fuzz_make_seeds PRIVATE ${DEPTHAVOID_FUZZ_SANITIZE})
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
target_link_libraries(fuzz_make_seeds PRIVATE depthavoid_stereo depthavoid_build_flags)
