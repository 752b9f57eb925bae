add_executable(bench_retarget bench_retarget.cpp)
target_link_libraries(bench_retarget PRIVATE anim::retarget_robot anim::skeleton anim_warnings)
target_compile_definitions(bench_retarget PRIVATE ANIM_SHARED_DIR="${ANIM_SHARED_DIR}"
                                                  ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
