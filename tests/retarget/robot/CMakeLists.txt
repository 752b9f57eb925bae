anim_add_test(test_robot_model SANITIZE SOURCES test_robot_model.cpp LIBS anim::retarget_robot LABELS unit)
anim_add_test(test_retarget_config SANITIZE SOURCES test_retarget_config.cpp LIBS anim::retarget_robot
              LABELS unit)
anim_add_test(test_retarget_solver SANITIZE SOURCES test_retarget_solver.cpp LIBS anim::retarget_robot
              LABELS unit)
anim_add_test(test_retarget_mocap SANITIZE SOURCES test_retarget_mocap.cpp
              LIBS anim::retarget_robot anim::skeleton LABELS integration)
# Own executable: it replaces malloc to count allocations.
anim_add_test(test_retarget_alloc SOURCES test_retarget_alloc.cpp LIBS anim::retarget_robot
              LABELS unit)
