# Data benchmarks: corpus parse + FK throughput, dataset build wall time.
add_executable(bench_data_corpus bench_corpus.cpp)
target_link_libraries(bench_data_corpus PRIVATE anim::data anim_warnings)
target_compile_definitions(bench_data_corpus PRIVATE ANIM_SHARED_DIR="${ANIM_SHARED_DIR}")
add_executable(bench_data_build bench_build.cpp)
target_link_libraries(bench_data_build PRIVATE anim::data anim_warnings)
target_compile_definitions(bench_data_build PRIVATE ANIM_SHARED_DIR="${ANIM_SHARED_DIR}")
