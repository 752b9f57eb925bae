# Daemon-level tests: motiond + motionctl as processes, and the Python subscriber example.
anim_add_test(test_integration_motiond SOURCES test_motiond.cpp LIBS anim::zmq anim::msgpack anim::core
              LABELS integration)
if(ANIM_BUILD_TESTS)
  add_dependencies(test_integration_motiond motiond motionctl)
  add_test(NAME python_subscriber_example
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_python_subscriber.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_subscriber_example PROPERTIES LABELS integration TIMEOUT 60)
endif()
# CURVE on both sockets: keygen, the allowlist, the refusals (docs/protocol.md "Security").
anim_add_test(test_integration_curve SOURCES test_motiond_curve.cpp
              LIBS anim::zmq anim::msgpack anim::core LABELS integration)
if(ANIM_BUILD_TESTS)
  add_dependencies(test_integration_curve motiond motionctl)
  add_test(NAME python_subscriber_curve
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_python_subscriber_curve.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_SOURCE_DIR})
  set_tests_properties(python_subscriber_curve PROPERTIES LABELS integration TIMEOUT 60)
endif()
# Robot path end to end: motiond -> retarget -> safety -> CAN -> simmotors, record + replay.
if(ANIM_BUILD_TESTS)
  add_test(NAME robot_path_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_robot_e2e.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} 10)
  set_tests_properties(robot_path_e2e PROPERTIES LABELS integration TIMEOUT 60)
endif()

# Raw frames typed at the CLI reach the motors without the safety layer: on a real bus that
# needs --raw (the refusal comes before the bus is opened, so it is checked here without one).
if(ANIM_BUILD_TESTS)
  add_test(NAME motion_can_send_real_bus_needs_raw
           COMMAND $<TARGET_FILE:motion> can send --bus socketcan:can0 "001#FFFFFFFFFFFFFFFC")
  set_tests_properties(motion_can_send_real_bus_needs_raw PROPERTIES LABELS integration
                       PASS_REGULAR_EXPRESSION "add --raw to send them anyway")
endif()
