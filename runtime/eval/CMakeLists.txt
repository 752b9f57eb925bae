# anim_eval_metrics: torch-free evaluation helpers (FID/diversity statistics, JSON files, list
# parsing); re-exports the jerk metrics of runtime/metrics.
add_library(anim_eval_metrics STATIC cli_util.cpp stats.cpp json_io.cpp)
add_library(anim::eval_metrics ALIAS anim_eval_metrics)
target_link_libraries(anim_eval_metrics PUBLIC anim::metrics anim::core nlohmann_json::nlohmann_json PRIVATE anim_warnings tomlplusplus::tomlplusplus Eigen3::Eigen)

# anim_eval: the evaluator network (LibTorch), protocol and report. Needs the data module
# (added before us: folders are added in sorted order).
if(TARGET anim::data)
  add_library(anim_eval STATIC evaluator.cpp protocol.cpp real_stats.cpp)
  add_library(anim::eval ALIAS anim_eval)
  target_link_libraries(anim_eval PUBLIC anim::eval_metrics anim::core ${TORCH_LIBRARIES} PRIVATE anim::data anim_warnings)
  target_precompile_headers(anim_eval REUSE_FROM anim_torch_pch)
  set_source_files_properties(protocol.cpp real_stats.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  # The report runner needs the generator (runtime/generate, added after us; resolved at generate time).
  target_sources(anim_eval PRIVATE runner.cpp)
  target_link_libraries(anim_eval PRIVATE anim::generate anim::render)
  target_compile_definitions(anim_eval PRIVATE ANIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
else()
  message(STATUS "runtime/eval: anim::data not available yet, anim_eval not built")
endif()
