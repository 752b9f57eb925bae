anim_add_test(test_foxglove_protocol SOURCES test_foxglove_protocol.cpp LIBS anim::foxglove_protocol)
anim_add_test(test_foxglove_server SOURCES test_foxglove_server.cpp LIBS anim::foxglove
              LABELS integration)
