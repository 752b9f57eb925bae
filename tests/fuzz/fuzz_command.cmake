# fuzz_command (daemon developer): to be include()d from tests/fuzz/CMakeLists.txt inside the
# ANIM_BUILD_FUZZ + clang block:  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz_command.cmake)
# The codec sources are compiled in so they get coverage instrumentation.
set(_mp ${CMAKE_SOURCE_DIR}/transports/msgpack)
add_executable(fuzz_command ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_command.cpp ${_mp}/value.cpp
                            ${_mp}/command_codec.cpp ${_mp}/frame_codec.cpp)
target_compile_options(fuzz_command PRIVATE -fsanitize=fuzzer,address,undefined -g)
target_link_options(fuzz_command PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_command PRIVATE msgpackc-cxx anim_warnings)
set(_cmd_corpus ${CMAKE_CURRENT_BINARY_DIR}/fuzz_command_corpus)
file(MAKE_DIRECTORY ${_cmd_corpus})
add_test(NAME fuzz_command
         COMMAND fuzz_command -max_total_time=20 -timeout=5 -rss_limit_mb=2048 -max_len=70000 ${_cmd_corpus})
set_tests_properties(fuzz_command PROPERTIES LABELS fuzz TIMEOUT 120)
