# Safety layer: joint limits, PJ monitor, jerk-limited limiter, watchdog, GPIO e-stop/enable.
# No torch; the per-frame path is RT-safe.
add_library(anim_safety STATIC
  joint_limits.cpp
  safety_params.cpp
  jerk_monitor.cpp
  braking.cpp
  limiter.cpp
  state_machine.cpp
  gpiod_backend.cpp
  safety_layer.cpp
  offline_filter.cpp)
add_library(anim::safety ALIAS anim_safety)
target_link_libraries(anim_safety
  PUBLIC anim::core
  PRIVATE anim_warnings tomlplusplus::tomlplusplus PkgConfig::URDFDOM PkgConfig::GPIOD)
