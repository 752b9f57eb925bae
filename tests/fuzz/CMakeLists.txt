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

  # anim_add_fuzzer(<name> SOURCES ... [LIBS ...] SEEDS <dir> MAX_LEN <bytes>): the same bounded
  # run as fuzz_bvh, with UBSan made fatal so libFuzzer stops on (and saves) the input.
  function(anim_add_fuzzer name)
    cmake_parse_arguments(F "" "SEEDS;MAX_LEN" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${F_SOURCES})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                                           -fno-sanitize-recover=undefined -g)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE ${F_LIBS} anim_warnings)
    set(_c ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
    file(MAKE_DIRECTORY ${_c})
    add_test(NAME ${name}
             COMMAND ${name} -max_total_time=20 -timeout=5 -rss_limit_mb=2048 -max_len=${F_MAX_LEN}
                     ${_c} ${CMAKE_CURRENT_SOURCE_DIR}/${F_SEEDS})
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endfunction()

  # Parsers of files users and tools hand us. The TOML loaders link Debian's toml++ shared library
  # as the daemon does, not the header-only build: toml++ 3.3.0 itself reaches
  # __builtin_unreachable on some non-ASCII input (marzer/tomlplusplus#190, #295; fixed upstream
  # after 3.3.0), which UBSan would report on the first such input.
  set(_can ${CMAKE_SOURCE_DIR}/transports/can)
  set(_safety ${CMAKE_SOURCE_DIR}/runtime/safety)
  anim_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp ${_can}/candump.cpp
                  SEEDS candump_seeds MAX_LEN 4096)
  anim_add_fuzzer(fuzz_npy SOURCES fuzz_npy.cpp ${CMAKE_SOURCE_DIR}/runtime/core/npy.cpp
                  SEEDS npy_seeds MAX_LEN 4096)
  anim_add_fuzzer(fuzz_safety_config
                  SOURCES fuzz_safety_config.cpp ${_safety}/safety_params.cpp
                          ${_safety}/joint_limits.cpp
                  LIBS tomlplusplus::tomlplusplus PkgConfig::URDFDOM SEEDS safety_config_seeds MAX_LEN 8192)
  anim_add_fuzzer(fuzz_can_config
                  SOURCES fuzz_can_config.cpp ${_can}/can_config.cpp ${_can}/mit_codec.cpp
                  LIBS tomlplusplus::tomlplusplus SEEDS can_config_seeds MAX_LEN 8192)
endif()
