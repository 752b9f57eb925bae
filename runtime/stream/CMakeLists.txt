# anim_stream: timeline, rolling-window planner, generator worker, interpolating publisher, the
# tick loop's timing statistics.
# No LibTorch here: the model is behind the WindowGenerator interface.
add_library(anim_stream STATIC
  timeline.cpp align.cpp interpolate.cpp committed_buffer.cpp stream_core.cpp
  generator_worker.cpp publisher.cpp tick_timing.cpp timing_histogram.cpp periodic_builder.cpp
  fake_generator.cpp)
add_library(anim::stream ALIAS anim_stream)
target_link_libraries(anim_stream PUBLIC anim::core Threads::Threads PRIVATE anim_warnings)
