anim_add_test(test_replay SANITIZE TSAN SOURCES test_replay.cpp LIBS anim::can_replay LABELS integration)
anim_add_test(test_replay_safety SANITIZE TSAN SOURCES test_replay_safety.cpp LIBS anim::can_replay
              LABELS integration)
anim_add_test(test_can_e2e SANITIZE TSAN SOURCES test_can_e2e.cpp LIBS anim::can_replay LABELS integration)
if(TARGET test_can_e2e)
  add_dependencies(test_can_e2e simmotors)
endif()
anim_add_test(test_pose_replay SANITIZE TSAN SOURCES test_pose_replay.cpp
              LIBS anim::can_pose_replay anim::skeleton LABELS integration)
anim_add_test(test_bringup SANITIZE SOURCES test_bringup.cpp LIBS anim::robot_bringup anim::safety)
