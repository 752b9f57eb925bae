add_executable(bench_stream bench_stream.cpp)
target_link_libraries(bench_stream PRIVATE anim::engine CLI11::CLI11 anim_warnings)
target_compile_definitions(bench_stream PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Random-weight bundle with the default architecture (timing only, before models/default exists).
add_executable(make_random_bundle make_random_bundle.cpp)
target_link_libraries(make_random_bundle PRIVATE anim_generate anim_text anim_model anim_skeleton
                      ${TORCH_LIBRARIES} anim_warnings)
add_executable(bench_window bench_window.cpp)
target_link_libraries(bench_window PRIVATE anim::engine CLI11::CLI11 anim_warnings)
# Torch-free: the publisher tick with the CAN path on (bench/results/stream.md, "Tick").
add_executable(bench_tick bench_tick.cpp)
target_link_libraries(bench_tick PRIVATE anim::stream anim::can CLI11::CLI11 anim_warnings)
# Torch-free: the publisher's hand-over of one pose to the viewer's ring (bench/results/viewer.md).
add_executable(bench_viewer_push bench_viewer_push.cpp)
target_link_libraries(bench_viewer_push PRIVATE anim::foxglove_protocol CLI11::CLI11 anim_warnings)
# The daemon's whole tick (Runtime with the robot path and CAN on; bench/results/stream.md).
add_executable(bench_runtime_tick bench_runtime_tick.cpp)
target_link_libraries(bench_runtime_tick PRIVATE anim::engine anim::can CLI11::CLI11 anim_warnings)
target_compile_definitions(bench_runtime_tick PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
