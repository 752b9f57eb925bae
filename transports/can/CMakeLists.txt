# anim_can: MIT/Damiao motor codec, candump logs, SocketCAN + simulated bus, simulated motors,
# the CAN Sink and the replay engine.
add_library(anim_can STATIC
  mit_codec.cpp candump.cpp can_error.cpp sim_bus.cpp socketcan_bus.cpp open_bus.cpp
  can_config.cpp sim_motor.cpp candump_recorder.cpp can_sink.cpp)
add_library(anim::can ALIAS anim_can)
target_link_libraries(anim_can PUBLIC anim::core tomlplusplus::tomlplusplus PRIVATE anim_warnings)

# Replay goes through the safety layer, so it lives in its own library.
add_library(anim_can_replay STATIC replay.cpp)
add_library(anim::can_replay ALIAS anim_can_replay)
target_link_libraries(anim_can_replay PUBLIC anim::can anim::safety PRIVATE anim_warnings)

# Pose-stream replay (motionctl recordings) through retargeting + safety onto CAN.
add_library(anim_can_pose_replay STATIC pose_replay.cpp)
add_library(anim::can_pose_replay ALIAS anim_can_pose_replay)
target_link_libraries(anim_can_pose_replay PUBLIC anim::can anim::safety anim::retarget_robot
                      PRIVATE nlohmann_json::nlohmann_json anim_warnings)
