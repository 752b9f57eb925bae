# CAN benchmarks: encode + bus send throughput for 29 joints, pose -> simulated motor latency,
# replay timing accuracy.
add_executable(bench_can bench_can.cpp)
target_link_libraries(bench_can PRIVATE anim::can anim::can_replay anim_warnings)
target_compile_definitions(bench_can PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
