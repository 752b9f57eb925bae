# libFuzzer targets; only with -DANIM_BUILD_FUZZ=ON and clang. The parser sources are compiled
# into the fuzzer so they get coverage instrumentation.
if(ANIM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(WARNING "ANIM_BUILD_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); fuzz targets skipped")
    return()
  endif()
  # anim_add_fuzzer(<name> SOURCES ... [LIBS ...] [SEEDS <dir>] MAX_LEN <bytes> RUNS <n>): a
  # bounded CI run with ASan and UBSan fatal, so libFuzzer stops on (and saves) the input. A
  # fixed -seed and a fixed number of inputs (-runs, 5-16 s each here; the time cap only
  # shortens it on a slower machine) make CI replay nearly the search that passed in
  # development (not bit-exactly: coverage feedback also depends on heap addresses), instead of
  # a new random one per run. Open-ended searches: run the binary by hand without -seed
  # (docs/data.md).
  function(anim_add_fuzzer name)
    cmake_parse_arguments(F "" "SEEDS;MAX_LEN;RUNS" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${F_SOURCES})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                                           -fno-sanitize-recover=undefined -g)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE ${F_LIBS} anim_warnings)
    # New inputs go to the build-dir corpus; the seeds in the source tree stay read-only.
    set(_c ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
    set(_dirs ${_c})
    if(F_SEEDS)
      list(APPEND _dirs ${CMAKE_CURRENT_SOURCE_DIR}/${F_SEEDS})
    endif()
    # The build-dir corpus is emptied first: a corpus left by an earlier run would change the
    # search and make the run unreproducible.
    add_test(NAME ${name}_reset COMMAND ${CMAKE_COMMAND} -E rm -rf ${_c})
    add_test(NAME ${name}_mkdir COMMAND ${CMAKE_COMMAND} -E make_directory ${_c})
    set_tests_properties(${name}_reset PROPERTIES LABELS fuzz FIXTURES_SETUP ${name}_rm)
    set_tests_properties(${name}_mkdir PROPERTIES LABELS fuzz FIXTURES_SETUP ${name}_dir
                                                  FIXTURES_REQUIRED ${name}_rm)
    add_test(NAME ${name}
             COMMAND ${name} -seed=1 -runs=${F_RUNS} -max_total_time=60 -timeout=5
                     -rss_limit_mb=2048 -max_len=${F_MAX_LEN} ${_dirs})
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 120
                                            FIXTURES_REQUIRED "${name}_rm;${name}_dir")
  endfunction()

  set(_sk ${CMAKE_SOURCE_DIR}/runtime/skeleton)
  anim_add_fuzzer(fuzz_bvh
                  SOURCES fuzz_bvh.cpp ${_sk}/bvh_read.cpp ${_sk}/bvh_write.cpp ${_sk}/skeleton.cpp
                          ${_sk}/fk.cpp
                  LIBS Eigen3::Eigen SEEDS bvh_seeds MAX_LEN 65536 RUNS 800000)
  # The daemon's command codec: msgpack from any client on the network.
  set(_mp ${CMAKE_SOURCE_DIR}/transports/msgpack)
  anim_add_fuzzer(fuzz_command
                  SOURCES fuzz_command.cpp ${_mp}/value.cpp ${_mp}/command_codec.cpp
                          ${_mp}/frame_codec.cpp
                  LIBS msgpackc-cxx SEEDS command_seeds MAX_LEN 70000 RUNS 60000)
  # The daemon's status and joints encoders (what every subscriber parses): round trips.
  anim_add_fuzzer(fuzz_status_joints
                  SOURCES fuzz_status_joints.cpp ${_mp}/value.cpp ${_mp}/joints_codec.cpp
                          ${_mp}/status_codec.cpp
                  LIBS msgpackc-cxx SEEDS status_joints_seeds MAX_LEN 16384 RUNS 100000)

  # The Foxglove viewer's JSON ops: text frames from any WebSocket client.
  anim_add_fuzzer(fuzz_foxglove_op
                  SOURCES fuzz_foxglove_op.cpp ${CMAKE_SOURCE_DIR}/transports/foxglove/protocol.cpp
                  LIBS nlohmann_json::nlohmann_json SEEDS foxglove_op_seeds MAX_LEN 4096 RUNS 200000)
  # The viewer page's HTTP side: request targets, Host/Origin, JSON command bodies.
  set(_fx ${CMAKE_SOURCE_DIR}/transports/foxglove)
  anim_add_fuzzer(fuzz_viewer_http
                  SOURCES fuzz_viewer_http.cpp ${_fx}/http_api.cpp ${_fx}/protocol.cpp
                          ${_mp}/value.cpp ${_mp}/command_codec.cpp
                  LIBS nlohmann_json::nlohmann_json msgpackc-cxx SEEDS viewer_http_seeds
                  MAX_LEN 4096 RUNS 30000)

  # Parsers of files users and tools hand us. The TOML loaders link Debian's toml++ shared library
  # as the daemon does, not the header-only build: toml++ 3.3.0 itself reaches
  # __builtin_unreachable on some non-ASCII input (marzer/tomlplusplus#190, #295; fixed upstream
  # after 3.3.0), which UBSan would report on the first such input.
  set(_can ${CMAKE_SOURCE_DIR}/transports/can)
  set(_safety ${CMAKE_SOURCE_DIR}/runtime/safety)
  anim_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp ${_can}/candump.cpp
                  SEEDS candump_seeds MAX_LEN 4096 RUNS 200000)
  anim_add_fuzzer(fuzz_npy SOURCES fuzz_npy.cpp ${CMAKE_SOURCE_DIR}/runtime/core/npy.cpp
                  SEEDS npy_seeds MAX_LEN 4096 RUNS 1000000)
  anim_add_fuzzer(fuzz_safety_config
                  SOURCES fuzz_safety_config.cpp ${_safety}/safety_params.cpp
                          ${_safety}/joint_limits.cpp
                  LIBS tomlplusplus::tomlplusplus PkgConfig::URDFDOM SEEDS safety_config_seeds
                  MAX_LEN 8192 RUNS 150000)
  # CURVE key files and the client allowlist (transports/zmq/curve_keys.cpp): text users edit
  # and clients hand in.
  anim_add_fuzzer(fuzz_curve_keys
                  SOURCES fuzz_curve_keys.cpp ${CMAKE_SOURCE_DIR}/transports/zmq/curve_keys.cpp
                  LIBS cppzmq SEEDS curve_keys_seeds MAX_LEN 4096 RUNS 200000)
  anim_add_fuzzer(fuzz_can_config
                  SOURCES fuzz_can_config.cpp ${_can}/can_config.cpp ${_can}/mit_codec.cpp
                  LIBS tomlplusplus::tomlplusplus SEEDS can_config_seeds MAX_LEN 8192 RUNS 400000)
endif()
