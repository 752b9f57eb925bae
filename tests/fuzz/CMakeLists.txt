# libFuzzer targets; only with -DANIM_BUILD_FUZZ=ON and clang. The parser sources are compiled
# into the fuzzer so they get coverage instrumentation.
if(ANIM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "ANIM_BUILD_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); fuzz targets skipped")
    return()
  endif()
  set(_sk ${CMAKE_SOURCE_DIR}/retarget/skeleton)
  add_executable(fuzz_bvh fuzz_bvh.cpp ${_sk}/bvh_read.cpp ${_sk}/bvh_write.cpp ${_sk}/skeleton.cpp
                          ${_sk}/fk.cpp)
  target_compile_options(fuzz_bvh PRIVATE -fsanitize=fuzzer,address -g)
  target_link_options(fuzz_bvh PRIVATE -fsanitize=fuzzer,address)
  target_link_libraries(fuzz_bvh PRIVATE Eigen3::Eigen anim_warnings)
  # Bounded CI run: new inputs go to the build-dir corpus; the seeds in the source tree stay read-only.
  set(_corpus ${CMAKE_CURRENT_BINARY_DIR}/fuzz_bvh_corpus)
  file(MAKE_DIRECTORY ${_corpus})
  add_test(NAME fuzz_bvh
           COMMAND fuzz_bvh -max_total_time=20 -timeout=5 -rss_limit_mb=2048 -max_len=65536
                   ${_corpus} ${CMAKE_CURRENT_SOURCE_DIR}/bvh_seeds)
  set_tests_properties(fuzz_bvh PROPERTIES LABELS fuzz TIMEOUT 120)
  # Other modules' fuzzers (daemon command codec), kept in their own file by their owner.
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_command.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz_command.cmake)
  endif()
endif()
