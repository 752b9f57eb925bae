# motiond's Foxglove viewer against a client on the published @foxglove/ws-protocol library
# (node + npm; `npm ci` from the committed lockfile into the build tree). Skipped (77) only
# when node or npm is missing.
if(ANIM_BUILD_TESTS)
  add_test(NAME foxglove_client
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_foxglove_client.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  set_tests_properties(foxglove_client PROPERTIES LABELS integration TIMEOUT 180 SKIP_RETURN_CODE 77)
  # The same with a robot (config/robots/default_humanoid.toml): its channels against FK of the
  # ZeroMQ `joints` stream.
  add_test(NAME foxglove_client_robot
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_foxglove_client.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} robot)
  set_tests_properties(foxglove_client_robot PROPERTIES LABELS integration TIMEOUT 180
                       SKIP_RETURN_CODE 77)
endif()
