# anim_engine: the Runtime wiring generator -> stream -> sinks, config loading, the model
# adapter (FlowMDM bundle -> WindowGenerator).
set(ENGINE_SOURCES runtime.cpp tick_loop.cpp config.cpp reload_diff.cpp robot_path.cpp host_tuning.cpp)
if(EXISTS ${CMAKE_SOURCE_DIR}/runtime/generate/bundle.hpp)
  list(APPEND ENGINE_SOURCES model_generator.cpp)
  set(ENGINE_HAS_MODEL ON)
else()
  list(APPEND ENGINE_SOURCES model_generator_unavailable.cpp)
  set(ENGINE_HAS_MODEL OFF)
endif()
add_library(anim_engine STATIC ${ENGINE_SOURCES})
add_library(anim::engine ALIAS anim_engine)
target_link_libraries(anim_engine PUBLIC anim::stream anim::zmq anim::msgpack anim::core anim::foxglove
                      PRIVATE tomlplusplus::tomlplusplus anim_warnings anim::retarget_robot
                      anim::retarget_avatar anim::safety anim::can anim::vmc anim::robot_bringup)
if(ENGINE_HAS_MODEL)
  target_link_libraries(anim_engine PRIVATE anim_generate anim_diffusion anim_model anim_text
                        anim_skeleton ${TORCH_LIBRARIES})
  set_source_files_properties(model_generator.cpp PROPERTIES COMPILE_OPTIONS "-Wno-unused-parameter")
endif()
