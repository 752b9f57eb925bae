# anim_can: MIT/Damiao motor codec, candump logs, SocketCAN + simulated bus, simulated motors,
# the CAN Sink. Only bytes: the replays through the safety layer live in runtime/robot.
add_library(anim_can STATIC
  mit_codec.cpp candump.cpp can_error.cpp sim_bus.cpp socketcan_bus.cpp open_bus.cpp
  can_config.cpp sim_motor.cpp candump_recorder.cpp can_sink.cpp)
add_library(anim::can ALIAS anim_can)
target_link_libraries(anim_can PUBLIC anim::core tomlplusplus::tomlplusplus PRIVATE anim_warnings)

